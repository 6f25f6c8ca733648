//! Loading and saving [`ArmModel`]s as TOML.
//!
//! ```toml
//! name = "my-arm"
//! [[joints]]
//! name = "q1"
//! lower_rad = -3.14
//! upper_rad = 3.14
//! max_velocity_rad_s = 0.6
//! [[rows]]
//! d_m = 0.1454
//! theta_offset_rad = 0.0
//! a_m = 0.0
//! alpha_rad = 0.0
//! joint = 0          # optional: index of the joint driving this row
//! scale = 1.0        # optional, default 1
//! # or: gripper = true
//! [gripper]          # optional
//! closed_rad = 0.0
//! open_rad = 1.05
//! max_velocity_rad_s = 0.8
//! [frames]           # optional
//! camera = 0
//! [[links]]          # optional: inertia and buoyancy, see ArmInertia
//! frame = 2
//! mass_kg = 10.0
//! com_m = [-0.22, 0.0, 0.0]
//! inertia_kg_m2 = [0.0125, 0.163, 0.163]
//! displaced_volume_m3 = 0.0062
//! cob_m = [-0.22, 0.0, 0.0]   # optional, default com_m
//! ```

use std::collections::BTreeMap;
use std::path::Path;

use serde::{Deserialize, Serialize};

use nalgebra::Vector3;

use crate::{
    ArmError, ArmInertia, ArmModel, DhRow, DhVariable, GripperSpec, JointSpec, LinkInertia, Row,
};

#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawModel {
    name: String,
    joints: Vec<RawJoint>,
    rows: Vec<RawRow>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    gripper: Option<RawGripper>,
    #[serde(default)]
    frames: BTreeMap<String, usize>,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    links: Vec<RawLink>,
}

#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawLink {
    frame: usize,
    mass_kg: f64,
    com_m: [f64; 3],
    inertia_kg_m2: [f64; 3],
    #[serde(default)]
    displaced_volume_m3: f64,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    cob_m: Option<[f64; 3]>,
}

#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawJoint {
    name: String,
    lower_rad: f64,
    upper_rad: f64,
    max_velocity_rad_s: f64,
}

#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawRow {
    d_m: f64,
    theta_offset_rad: f64,
    a_m: f64,
    alpha_rad: f64,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    joint: Option<usize>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    gripper: Option<bool>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    scale: Option<f64>,
}

#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawGripper {
    closed_rad: f64,
    open_rad: f64,
    max_velocity_rad_s: f64,
}

fn config_error(source: &str, field: impl Into<String>, message: impl Into<String>) -> ArmError {
    ArmError::Config {
        source_name: source.to_owned(),
        field: field.into(),
        message: message.into(),
        source: None,
    }
}

/// [`config_error`] caused by the parser's error `cause`.
fn config_error_from(
    source: &str,
    field: impl Into<String>,
    message: impl Into<String>,
    cause: impl std::error::Error + Send + Sync + 'static,
) -> ArmError {
    ArmError::Config {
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
    let join = |name: &str| {
        if base.is_empty() {
            name.to_owned()
        } else {
            format!("{base}.{name}")
        }
    };
    for prefix in ["missing field `", "unknown field `"] {
        if let Some(rest) = message.strip_prefix(prefix) {
            if let Some(end) = rest.find('`') {
                let name = &rest[..end];
                let already = base == name || base.ends_with(&format!(".{name}"));
                let field = if already { base.clone() } else { join(name) };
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

impl ArmModel {
    /// Parses and validates an arm model from TOML text. `source` names the text in errors
    /// (usually the file path).
    ///
    /// Every error is [`ArmError::Config`] naming `source`, the field path (e.g. `rows[3].a_m`)
    /// and the offending value: syntax errors (with line and column), missing or unknown fields,
    /// wrong types, and the semantic checks of [`ArmModel::validate`].
    pub fn from_toml_str(text: &str, source: &str) -> Result<ArmModel, ArmError> {
        Self::from_toml_str_with_inertia(text, source).map(|(model, _)| model)
    }

    /// Like [`ArmModel::from_toml_str`], also returning the optional `[[links]]` section as an
    /// [`ArmInertia`] (`None` when the file has none), validated against the model
    /// ([`ArmInertia::validate`]); errors are [`ArmError::Config`] naming `source`, the field
    /// (`links[2].mass_kg`) and the value. `cob_m` defaults to `com_m`, `displaced_volume_m3`
    /// to 0.
    pub fn from_toml_str_with_inertia(
        text: &str,
        source: &str,
    ) -> Result<(ArmModel, Option<ArmInertia>), ArmError> {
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
        let mut raw: RawModel = serde_path_to_error::deserialize(de).map_err(|e| {
            let path = e.path().to_string();
            let (field, message) = field_and_message(&path, e.inner().message().trim_end());
            config_error_from(source, field, message, e)
        })?;
        let links = std::mem::take(&mut raw.links);
        let model = from_raw(raw, source)?;
        let to_config = |e| match e {
            ArmError::InvalidModel {
                field,
                value,
                reason,
            } => config_error(source, field, format!("{reason} (got {value})")),
            other => other,
        };
        model.validate().map_err(to_config)?;
        if links.is_empty() {
            return Ok((model, None));
        }
        let inertia = ArmInertia {
            links: links
                .into_iter()
                .map(|l| LinkInertia {
                    frame: l.frame,
                    mass_kg: l.mass_kg,
                    com_m: Vector3::from(l.com_m),
                    inertia_kg_m2: Vector3::from(l.inertia_kg_m2),
                    displaced_volume_m3: l.displaced_volume_m3,
                    cob_m: Vector3::from(l.cob_m.unwrap_or(l.com_m)),
                })
                .collect(),
        };
        inertia.validate(&model).map_err(to_config)?;
        Ok((model, Some(inertia)))
    }

    /// Reads and parses an arm model file (see [`ArmModel::from_toml_str`]); errors name the path.
    pub fn from_toml_file(path: &Path) -> Result<ArmModel, ArmError> {
        let text = std::fs::read_to_string(path).map_err(|e| ArmError::Io {
            path: path.to_owned(),
            source: seagrasp_geometry::Cause::new(e),
        })?;
        Self::from_toml_str(&text, &path.display().to_string())
    }

    /// Serialises the model in the TOML format read by [`ArmModel::from_toml_str`]. Numbers are
    /// written with round-trip precision, so reading the text back gives an equal model.
    pub fn to_toml_string(&self) -> Result<String, ArmError> {
        self.to_toml_string_with_inertia(None)
    }

    /// [`ArmModel::to_toml_string`] with an `[[links]]` section for `inertia` (read back by
    /// [`ArmModel::from_toml_str_with_inertia`]).
    pub fn to_toml_string_with_inertia(
        &self,
        inertia: Option<&ArmInertia>,
    ) -> Result<String, ArmError> {
        let mut raw_rows = Vec::with_capacity(self.rows.len());
        for (i, row) in self.rows.iter().enumerate() {
            let Some(r) = row.as_dh() else {
                return Err(ArmError::Config {
                    source_name: self.name.clone(),
                    field: format!("rows[{i}]"),
                    message: "a URDF joint has no DH form: write this arm as URDF \
                              (`ArmModel::to_urdf_string`, `seagrasp arm show --urdf`)"
                        .to_owned(),
                    source: None,
                });
            };
            let (joint, gripper, scale) = match r.variable {
                DhVariable::Fixed => (None, None, None),
                DhVariable::Joint { index, scale } => {
                    (Some(index), None, (scale != 1.0).then_some(scale))
                }
                DhVariable::Gripper { scale } => {
                    (None, Some(true), (scale != 1.0).then_some(scale))
                }
            };
            raw_rows.push(RawRow {
                d_m: r.d_m,
                theta_offset_rad: r.theta_offset_rad,
                a_m: r.a_m,
                alpha_rad: r.alpha_rad,
                joint,
                gripper,
                scale,
            });
        }
        let raw = RawModel {
            links: inertia
                .map(|i| {
                    i.links
                        .iter()
                        .map(|l| RawLink {
                            frame: l.frame,
                            mass_kg: l.mass_kg,
                            com_m: l.com_m.into(),
                            inertia_kg_m2: l.inertia_kg_m2.into(),
                            displaced_volume_m3: l.displaced_volume_m3,
                            cob_m: Some(l.cob_m.into()),
                        })
                        .collect()
                })
                .unwrap_or_default(),
            name: self.name.clone(),
            joints: self
                .joints
                .iter()
                .map(|j| RawJoint {
                    name: j.name.clone(),
                    lower_rad: j.lower_rad,
                    upper_rad: j.upper_rad,
                    max_velocity_rad_s: j.max_velocity_rad_s,
                })
                .collect(),
            rows: raw_rows,
            gripper: self.gripper.as_ref().map(|g| RawGripper {
                closed_rad: g.closed_rad,
                open_rad: g.open_rad,
                max_velocity_rad_s: g.max_velocity_rad_s,
            }),
            frames: self.named_frames.clone(),
        };
        toml::to_string(&raw).map_err(|e| ArmError::Config {
            source_name: self.name.clone(),
            field: "<document>".to_owned(),
            message: format!("cannot serialise: {e}"),
            source: Some(seagrasp_geometry::Cause::new(e)),
        })
    }
}

fn from_raw(raw: RawModel, source: &str) -> Result<ArmModel, ArmError> {
    let mut rows = Vec::with_capacity(raw.rows.len());
    for (i, r) in raw.rows.into_iter().enumerate() {
        let variable = match (r.joint, r.gripper.unwrap_or(false), r.scale) {
            (Some(_), true, _) => {
                return Err(config_error(
                    source,
                    format!("rows[{i}].gripper"),
                    "a row is driven either by a joint or by the gripper, not both (got joint and gripper = true)",
                ))
            }
            (Some(index), false, scale) => DhVariable::Joint {
                index,
                scale: scale.unwrap_or(1.0),
            },
            (None, true, scale) => DhVariable::Gripper {
                scale: scale.unwrap_or(1.0),
            },
            (None, false, Some(scale)) => {
                return Err(config_error(
                    source,
                    format!("rows[{i}].scale"),
                    format!("scale given for a fixed row (got {scale}); add `joint = N` or `gripper = true`"),
                ))
            }
            (None, false, None) => DhVariable::Fixed,
        };
        rows.push(Row::Dh(DhRow {
            d_m: r.d_m,
            theta_offset_rad: r.theta_offset_rad,
            a_m: r.a_m,
            alpha_rad: r.alpha_rad,
            variable,
        }));
    }
    Ok(ArmModel {
        name: raw.name,
        rows,
        joints: raw
            .joints
            .into_iter()
            .map(|j| JointSpec {
                name: j.name,
                lower_rad: j.lower_rad,
                upper_rad: j.upper_rad,
                max_velocity_rad_s: j.max_velocity_rad_s,
            })
            .collect(),
        gripper: raw.gripper.map(|g| GripperSpec {
            closed_rad: g.closed_rad,
            open_rad: g.open_rad,
            max_velocity_rad_s: g.max_velocity_rad_s,
        }),
        named_frames: raw.frames,
    })
}
