//! The crate's error type.

use std::path::PathBuf;

/// Everything that can go wrong in `seagrasp-arm`.
///
/// Every variant carries named fields so callers can react programmatically, and every `Display`
/// message names the offending input (file, field path, value, index) so a user can fix it.
///
/// Causes are kept in `source` fields as [`seagrasp_geometry::Cause`] (so the error stays `Clone`
/// and `PartialEq`: causes compare by their messages); `Cause::downcast_ref` reaches the
/// underlying error (e.g. a `std::io::Error` and its kind).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ArmError {
    /// An arm configuration (TOML) could not be parsed, or parsed but failed validation.
    #[error("arm config '{source_name}': field '{field}': {message}")]
    Config {
        /// Where the text came from (file path or a caller-chosen label).
        source_name: String,
        /// Path of the offending field inside the document, e.g. `rows[3].a_m`.
        field: String,
        /// What is wrong, including the offending value.
        message: String,
        /// The TOML parser's or serialiser's error, when one caused this (`None` for the
        /// semantic checks).
        #[source]
        source: Option<seagrasp_geometry::Cause>,
    },
    /// An arm configuration file could not be read.
    #[error("cannot read arm config '{path}': {source}")]
    Io {
        /// The file that could not be read.
        path: PathBuf,
        /// The operating system's error.
        #[source]
        source: seagrasp_geometry::Cause,
    },
    /// An [`crate::ArmModel`] built in code is inconsistent (see [`crate::ArmModel::validate`]).
    #[error("invalid arm model: field '{field}' = {value}: {reason}")]
    InvalidModel {
        /// Path of the offending field, in the same notation as the TOML format (`joints[1].lower_rad`).
        field: String,
        /// The offending value, formatted.
        value: String,
        /// Why it is invalid.
        reason: String,
    },
    /// A joint vector has the wrong number of entries.
    #[error("expected {expected} joint values, got {got}")]
    JointCount {
        /// The arm's number of joints (degrees of freedom).
        expected: usize,
        /// Number of entries given.
        got: usize,
    },
    /// An input number is NaN or infinite.
    #[error("{what}[{index}] is not finite ({value})")]
    NonFinite {
        /// Which input (e.g. `"q"`, `"gripper_rad"`, `"target.twist"`).
        what: &'static str,
        /// Index of the offending entry (0 for scalars).
        index: usize,
        /// The offending value.
        value: f64,
    },
    /// A frame specification (name or number) does not name a frame of this arm.
    #[error("unknown frame '{spec}': valid frames are numbers 0..={max_frame} or the names [{valid_names}]")]
    UnknownFrame {
        /// The specification as given.
        spec: String,
        /// Largest valid frame index (= number of DH rows).
        max_frame: usize,
        /// The arm's frame names with their indices, comma separated.
        valid_names: String,
    },
    /// A frame index is larger than the number of DH rows.
    #[error("frame {frame} is out of range: this arm has frames 0..={max_frame}")]
    FrameOutOfRange {
        /// The index given.
        frame: usize,
        /// Largest valid frame index (= number of DH rows).
        max_frame: usize,
    },
    /// An output buffer has the wrong size.
    #[error("{what} has size {got}, expected {expected}")]
    BufferSize {
        /// Which buffer.
        what: &'static str,
        /// Required size (columns or entries).
        expected: usize,
        /// Size given.
        got: usize,
    },
    /// An [`crate::ArmData`] was created for a different model (row or joint count differs).
    #[error(
        "ArmData was built for {data_rows} rows / {data_dof} joints but the model has {model_rows} rows / {model_dof} joints"
    )]
    DataMismatch {
        /// DH rows the data was built for.
        data_rows: usize,
        /// Joints the data was built for.
        data_dof: usize,
        /// DH rows of the model passed in.
        model_rows: usize,
        /// Joints of the model passed in.
        model_dof: usize,
    },
    /// A quantity that needs forward kinematics was requested before
    /// [`crate::forward_kinematics`] ran on this [`crate::ArmData`].
    #[error("forward kinematics has not been computed on this ArmData yet")]
    NotComputed,
    /// `J·Jᵀ + λI` is (numerically) singular, so Eq. (19) of paper 1 has no solution.
    #[error(
        "J·Jᵀ + λI is singular (pivot {pivot:e} at row {row} is below tolerance {tolerance:e}); use damping λ > 0"
    )]
    Singular {
        /// Row of the Cholesky factorisation where the pivot vanished.
        row: usize,
        /// The pivot found.
        pivot: f64,
        /// The tolerance it had to exceed.
        tolerance: f64,
    },
    /// A computation met degenerate geometry or numerics (e.g. an SVD that did not converge).
    #[error("degenerate {what}: {reason}")]
    Degenerate {
        /// What was being computed.
        what: &'static str,
        /// Why it failed.
        reason: String,
    },
    /// A task of the task-priority controller is malformed.
    #[error("task {index} ('{name}'): {reason}")]
    InvalidTask {
        /// Position of the task in the list.
        index: usize,
        /// The task's name.
        name: String,
        /// What is wrong, with the offending sizes or values.
        reason: String,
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
