//! The crate's error type.

use std::path::PathBuf;

/// Everything that can go wrong in `seagrasp-vehicle`.
///
/// Every `Display` message names the offending input (file, field path, value, index). Causes
/// are kept in `source` fields as [`seagrasp_geometry::Cause`] (so the error stays `Clone` and
/// `PartialEq`: causes compare by their messages).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum VehicleError {
    /// A vehicle file (TOML) could not be parsed, or parsed but failed validation.
    #[error("vehicle config '{source_name}': field '{field}': {message}")]
    Config {
        /// Where the text came from (file path or a caller-chosen label).
        source_name: String,
        /// Path of the offending field, e.g. `thrusters[2].time_constant_s`.
        field: String,
        /// What is wrong, including the offending value.
        message: String,
        /// The TOML parser's or serialiser's error, when one caused this.
        #[source]
        source: Option<seagrasp_geometry::Cause>,
    },
    /// A vehicle file could not be read.
    #[error("cannot read vehicle config '{path}': {source}")]
    Io {
        /// The file that could not be read.
        path: PathBuf,
        /// The operating system's error.
        #[source]
        source: seagrasp_geometry::Cause,
    },
    /// A [`crate::VehicleParams`] built in code is inconsistent (see [`crate::VehicleModel::new`]).
    #[error("invalid vehicle model: field '{field}' = {value}: {reason}")]
    InvalidModel {
        /// Path of the offending field, in the TOML notation (`hydrodynamics.added_mass[2]`).
        field: String,
        /// The offending value, formatted.
        value: String,
        /// Why it is invalid.
        reason: String,
    },
    /// A thrust vector has the wrong number of entries.
    #[error("expected {expected} thruster values, got {got}")]
    ThrusterCount {
        /// The vehicle's number of thrusters.
        expected: usize,
        /// Number of entries given.
        got: usize,
    },
    /// An input number is NaN or infinite.
    #[error("{what}[{index}] is not finite ({value})")]
    NonFinite {
        /// Which input (e.g. `"wrench"`, `"velocity_body"`).
        what: &'static str,
        /// Index of the offending entry (0 for scalars).
        index: usize,
        /// The offending value.
        value: f64,
    },
    /// A numeric parameter is out of its valid range.
    #[error("invalid {name} = {value}: {reason}")]
    InvalidParameter {
        /// Parameter name.
        name: &'static str,
        /// The value given.
        value: f64,
        /// Why it is invalid.
        reason: &'static str,
    },
}

/// Checks that every entry of `values` is finite.
pub(crate) fn check_finite(what: &'static str, values: &[f64]) -> Result<(), VehicleError> {
    match values.iter().enumerate().find(|(_, v)| !v.is_finite()) {
        Some((index, &value)) => Err(VehicleError::NonFinite { what, index, value }),
        None => Ok(()),
    }
}
