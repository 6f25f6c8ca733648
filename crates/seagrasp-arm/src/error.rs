//! The crate's error type.

use std::path::PathBuf;
use std::sync::Arc;

/// Everything that can go wrong in `seagrasp-arm`.
///
/// Every variant carries named fields so callers can react programmatically, and every `Display`
/// message names the offending input (file, field path, value, index) so a user can fix it.
///
/// Causes are kept in `source` fields behind an [`Arc`] (so the error stays `Clone`); in the
/// [`std::error::Error::source`] chain that `Arc` is the node, e.g. downcast an `Io` cause with
/// `downcast_ref::<Arc<std::io::Error>>()`. `PartialEq` compares causes by their `Display` text.
#[derive(Debug, Clone, thiserror::Error)]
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
        source: Option<Arc<dyn std::error::Error + Send + Sync>>,
    },
    /// An arm configuration file could not be read.
    #[error("cannot read arm config '{path}': {source}")]
    Io {
        /// The file that could not be read.
        path: PathBuf,
        /// The operating system's error.
        #[source]
        source: Arc<std::io::Error>,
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

/// Whether two causes are the same error: the same allocation or the same text.
fn same_cause(
    a: &(dyn std::error::Error + Send + Sync),
    b: &(dyn std::error::Error + Send + Sync),
) -> bool {
    std::ptr::addr_eq(a, b) || a.to_string() == b.to_string()
}

impl PartialEq for ArmError {
    fn eq(&self, other: &Self) -> bool {
        use ArmError as E;
        match (self, other) {
            (
                E::Config {
                    source_name: n1,
                    field: f1,
                    message: m1,
                    source: s1,
                },
                E::Config {
                    source_name: n2,
                    field: f2,
                    message: m2,
                    source: s2,
                },
            ) => {
                n1 == n2
                    && f1 == f2
                    && m1 == m2
                    && match (s1, s2) {
                        (None, None) => true,
                        (Some(a), Some(b)) => same_cause(a.as_ref(), b.as_ref()),
                        _ => false,
                    }
            }
            (
                E::Io {
                    path: p1,
                    source: s1,
                },
                E::Io {
                    path: p2,
                    source: s2,
                },
            ) => p1 == p2 && same_cause(s1.as_ref(), s2.as_ref()),
            (
                E::InvalidModel {
                    field: f1,
                    value: v1,
                    reason: r1,
                },
                E::InvalidModel {
                    field: f2,
                    value: v2,
                    reason: r2,
                },
            ) => f1 == f2 && v1 == v2 && r1 == r2,
            (
                E::JointCount {
                    expected: e1,
                    got: g1,
                },
                E::JointCount {
                    expected: e2,
                    got: g2,
                },
            ) => e1 == e2 && g1 == g2,
            (
                E::NonFinite {
                    what: w1,
                    index: i1,
                    value: v1,
                },
                E::NonFinite {
                    what: w2,
                    index: i2,
                    value: v2,
                },
            ) => w1 == w2 && i1 == i2 && v1 == v2,
            (
                E::UnknownFrame {
                    spec: s1,
                    max_frame: m1,
                    valid_names: v1,
                },
                E::UnknownFrame {
                    spec: s2,
                    max_frame: m2,
                    valid_names: v2,
                },
            ) => s1 == s2 && m1 == m2 && v1 == v2,
            (
                E::FrameOutOfRange {
                    frame: f1,
                    max_frame: m1,
                },
                E::FrameOutOfRange {
                    frame: f2,
                    max_frame: m2,
                },
            ) => f1 == f2 && m1 == m2,
            (
                E::BufferSize {
                    what: w1,
                    expected: e1,
                    got: g1,
                },
                E::BufferSize {
                    what: w2,
                    expected: e2,
                    got: g2,
                },
            ) => w1 == w2 && e1 == e2 && g1 == g2,
            (
                E::DataMismatch {
                    data_rows: a1,
                    data_dof: b1,
                    model_rows: c1,
                    model_dof: d1,
                },
                E::DataMismatch {
                    data_rows: a2,
                    data_dof: b2,
                    model_rows: c2,
                    model_dof: d2,
                },
            ) => a1 == a2 && b1 == b2 && c1 == c2 && d1 == d2,
            (E::NotComputed, E::NotComputed) => true,
            (
                E::Singular {
                    row: r1,
                    pivot: p1,
                    tolerance: t1,
                },
                E::Singular {
                    row: r2,
                    pivot: p2,
                    tolerance: t2,
                },
            ) => r1 == r2 && p1 == p2 && t1 == t2,
            (
                E::InvalidParameter {
                    name: n1,
                    value: v1,
                    reason: r1,
                },
                E::InvalidParameter {
                    name: n2,
                    value: v2,
                    reason: r2,
                },
            ) => n1 == n2 && v1 == v2 && r1 == r2,
            _ => false,
        }
    }
}
