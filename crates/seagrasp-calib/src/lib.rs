//! # seagrasp-calib
//!
//! Calibration of seagrasp's sensors, following §4 of paper 2 (*3D Laser Scanner for
//! Underwater Manipulation*):
//!
//! * [`chessboard`]: chessboard detection with sub-pixel corners on rendered or real photos
//!   (blur, uneven light); partial or missing boards are rejected with a reason;
//! * [`camera`]: §4.1.1 in-air camera calibration: Zhang's closed form ([`zhang`]), then
//!   Levenberg–Marquardt refinement of `fx, fy, cx, cy, k1, k2, p1, p2, k3` and every board pose
//!   with the `levenberg-marquardt` crate; RMS reprojection error exactly as OpenCV's
//!   `calibrateCamera` defines it, per-view errors and parameter standard deviations;
//! * [`pose`]: rotation-vector helpers and the pose of a planar target seen by a calibrated
//!   camera (homography start, reprojection-error refinement);
//! * [`handeye`]: §4.2 scanner-to-arm calibration, Eqs. (3)–(4): a marker on the end-effector,
//!   the two kinematic chains and nonlinear least squares over the constant unknown transforms,
//!   for a camera fixed to the arm base and for a camera on a pan-tilt head, started from a
//!   closed-form (Park–Martin) hand-eye solution.
//!
//! The scanner's own four-step calibration (§4.1.2–4.1.5) builds on this crate and arrives with
//! the scanner model.

// `!(x > y)` is used on purpose: it is also true for NaN, which must be rejected too.
#![allow(clippy::neg_cmp_op_on_partial_ord)]
#![warn(missing_docs)]

pub mod camera;
pub mod chessboard;
pub mod handeye;
pub mod pose;
pub mod zhang;

pub use camera::{calibrate_camera, CalibrationOptions, CameraCalibration, View};
pub use chessboard::{detect_chessboard, BoardRejection, BoardSpec, DetectorConfig};
pub use handeye::{
    calibrate_fixed_mount, calibrate_pan_tilt, FixedMountResult, HandEyeObservation, PanTiltResult,
};
pub use pose::{estimate_planar_pose, PlanarPose};

/// Matching 2-D board points and image points of one view: `(board (X, Y), pixels)`.
pub type PointPairs = (Vec<[f64; 2]>, Vec<[f64; 2]>);

/// Errors of the calibration routines.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CalibError {
    /// Fewer usable views than the estimation needs.
    #[error(
        "{what}: {usable} usable view(s), need at least {required}{}",
        rejected_list(rejected)
    )]
    TooFewViews {
        /// What was being estimated.
        what: &'static str,
        /// Views that could be used.
        usable: usize,
        /// Views needed.
        required: usize,
        /// Views rejected, with the reason: `(name, reason)`.
        rejected: Vec<(String, String)>,
    },
    /// The views do not constrain the parameters (e.g. all boards parallel).
    #[error("degenerate view set: {reason}")]
    DegenerateViews {
        /// What is missing.
        reason: String,
    },
    /// The arm (or pan-tilt) motions do not constrain the unknown transforms.
    #[error("degenerate motion set: {reason}")]
    DegenerateMotion {
        /// What is missing.
        reason: String,
    },
    /// An input value is invalid.
    #[error("invalid {field} = {value}: {reason}")]
    InvalidInput {
        /// The field.
        field: String,
        /// Its value.
        value: String,
        /// Why.
        reason: String,
    },
    /// A nonlinear refinement failed.
    #[error("{what}: Levenberg–Marquardt failed: {reason}")]
    NotConverged {
        /// What was being refined.
        what: &'static str,
        /// The solver's termination reason.
        reason: String,
    },
    /// Geometry failure (distortion not invertible, point behind the camera, …).
    #[error(transparent)]
    Geometry(#[from] seagrasp_geometry::GeometryError),
    /// The arm model rejected a joint vector.
    #[error(transparent)]
    Arm(#[from] seagrasp_arm::ArmError),
}

fn rejected_list(rejected: &[(String, String)]) -> String {
    if rejected.is_empty() {
        return String::new();
    }
    let mut s = String::from("; rejected: ");
    for (i, (name, reason)) in rejected.iter().take(8).enumerate() {
        if i > 0 {
            s.push_str("; ");
        }
        s.push_str(&format!("{name}: {reason}"));
    }
    if rejected.len() > 8 {
        s.push_str(&format!("; … and {} more", rejected.len() - 8));
    }
    s
}
