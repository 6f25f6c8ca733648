//! Loading and saving [`VehicleModel`]s as TOML. The format is [`VehicleParams`] field for
//! field; `vehicles/girona500.toml` is the reference, with its sources cited:
//!
//! ```toml
//! name = "my-vehicle"
//! gravity_m_s2 = 9.81
//! water_density_kg_m3 = 1000.0
//! [rigid_body]
//! mass_kg = 98.0
//! centre_of_gravity_m = [0.0, 0.0, 0.05]
//! inertia_kg_m2 = [[8.0, 0.0, 0.0], [0.0, 8.0, 0.0], [0.0, 0.0, 8.0]]
//! [hydrostatics]
//! displaced_sphere_radius_m = 0.286
//! centre_of_buoyancy_m = [0.0, 0.0, 0.0]
//! extra_buoyancy_n = 0.0
//! [hydrodynamics]
//! added_mass = [49.0, 49.0, 49.0, 0.0, 0.0, 0.0]
//! linear_damping = [0.0, 0.0, 0.0, 130.0, 130.0, 130.0]
//! quadratic_damping = [148.0, 148.0, 148.0, 180.0, 180.0, 180.0]
//! [[thrusters]]
//! name = "sway"
//! position_m = [0.0, 0.0, 0.0]
//! direction = [0.0, 1.0, 0.0]
//! min_thrust_n = -150.0
//! max_thrust_n = 150.0
//! time_constant_s = 0.2
//! ```

use std::path::Path;

use crate::{VehicleError, VehicleModel, VehicleParams};

fn config_error(
    source: &str,
    field: impl Into<String>,
    message: impl Into<String>,
) -> VehicleError {
    VehicleError::Config {
        source_name: source.to_owned(),
        field: field.into(),
        message: message.into(),
        source: None,
    }
}

fn config_error_from(
    source: &str,
    field: impl Into<String>,
    message: impl Into<String>,
    cause: impl std::error::Error + Send + Sync + 'static,
) -> VehicleError {
    VehicleError::Config {
        source_name: source.to_owned(),
        field: field.into(),
        message: message.into(),
        source: Some(seagrasp_geometry::Cause::new(cause)),
    }
}

/// 1-based line and column of byte offset `pos` in `text`.
fn line_col(text: &str, pos: usize) -> (usize, usize) {
    let before = text.get(..pos).unwrap_or(text);
    let line = before.matches('\n').count() + 1;
    let col = before
        .rfind('\n')
        .map_or(before.len(), |nl| before.len() - nl - 1)
        + 1;
    (line, col)
}

/// Turns a serde error at `path` into a field path and message. serde reports a missing or
/// unknown field at the enclosing struct; move the field name into the path.
fn field_and_message(path: &str, message: &str) -> (String, String) {
    let base = if path == "." || path.is_empty() {
        String::new()
    } else {
        path.to_owned()
    };
    for prefix in ["missing field `", "unknown field `"] {
        if let Some(rest) = message.strip_prefix(prefix) {
            if let Some(end) = rest.find('`') {
                let name = &rest[..end];
                let already = base == name || base.ends_with(&format!(".{name}"));
                let field = if already {
                    base.clone()
                } else if base.is_empty() {
                    name.to_owned()
                } else {
                    format!("{base}.{name}")
                };
                return (field, message.to_owned());
            }
        }
    }
    let field = if base.is_empty() {
        "<document>".to_owned()
    } else {
        base
    };
    (field, message.to_owned())
}

impl VehicleModel {
    /// Parses and validates a vehicle from TOML text. `source` names the text in errors
    /// (usually the file path).
    ///
    /// # Errors
    /// [`VehicleError::Config`] naming `source`, the field path (e.g.
    /// `thrusters[1].time_constant_s`) and the offending value: syntax errors (with line and
    /// column), missing or unknown fields, wrong types, and the checks of [`VehicleModel::new`].
    pub fn from_toml_str(text: &str, source: &str) -> Result<VehicleModel, VehicleError> {
        let de = toml::Deserializer::parse(text).map_err(|e| {
            let at = e
                .span()
                .map(|s| {
                    let (l, c) = line_col(text, s.start);
                    format!(" (line {l}, column {c})")
                })
                .unwrap_or_default();
            let message = format!("{}{at}", e.message().trim_end());
            config_error_from(source, "<document>", message, e)
        })?;
        let params: VehicleParams = serde_path_to_error::deserialize(de).map_err(|e| {
            let path = e.path().to_string();
            let (field, message) = field_and_message(&path, e.inner().message().trim_end());
            config_error_from(source, field, message, e)
        })?;
        VehicleModel::new(params).map_err(|e| match e {
            VehicleError::InvalidModel {
                field,
                value,
                reason,
            } => config_error(source, field, format!("{reason} (got {value})")),
            other => other,
        })
    }

    /// Reads and parses a vehicle file (see [`VehicleModel::from_toml_str`]); errors name the
    /// path.
    ///
    /// # Errors
    /// [`VehicleError::Io`] when the file cannot be read, otherwise as
    /// [`VehicleModel::from_toml_str`].
    pub fn from_toml_file(path: &Path) -> Result<VehicleModel, VehicleError> {
        let text = std::fs::read_to_string(path).map_err(|e| VehicleError::Io {
            path: path.to_owned(),
            source: seagrasp_geometry::Cause::new(e),
        })?;
        Self::from_toml_str(&text, &path.display().to_string())
    }

    /// Serialises the model in the TOML format read by [`VehicleModel::from_toml_str`]
    /// (round-trip precision: reading it back gives an equal model; comments are not kept).
    ///
    /// # Errors
    /// [`VehicleError::Config`] if the serialiser fails.
    pub fn to_toml_string(&self) -> Result<String, VehicleError> {
        toml::to_string(self.params()).map_err(|e| VehicleError::Config {
            source_name: self.name().to_owned(),
            field: "<document>".to_owned(),
            message: format!("cannot serialise: {e}"),
            source: Some(seagrasp_geometry::Cause::new(e)),
        })
    }
}
