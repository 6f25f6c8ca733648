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
//! * [`scanner`]: the laser scanner's four steps (§4.1.1–4.1.4) and its cones (§4.1.5): in-air
//!   camera, in-air laser (per-step planes, galvanometer axis, ρ, laser plane, refinement),
//!   camera viewport and laser viewport from underwater views, one elliptic cone per step.

// `!(x > y)` is used on purpose: it is also true for NaN, which must be rejected too.
#![allow(clippy::neg_cmp_op_on_partial_ord)]
#![warn(missing_docs)]

pub mod camera;
pub mod camera_file;
pub mod chessboard;
pub mod handeye;
pub mod io;
pub mod lm;
pub mod pose;
pub mod scanner;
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
#[non_exhaustive]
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
    /// Too few galvanometer steps could be used (§4.1.2).
    #[error(
        "{what}: {usable} usable galvanometer step(s), need at least {required}{}",
        rejected_list(rejected)
    )]
    TooFewSteps {
        /// What was being estimated.
        what: &'static str,
        /// Steps that could be used.
        usable: usize,
        /// Steps needed.
        required: usize,
        /// Steps left out, with the reason.
        rejected: Vec<(String, String)>,
    },
    /// No laser stripe in any frame of a data set.
    #[error("{what}: no laser stripe found in any of the {frames} stripe frame(s)")]
    NoStripe {
        /// What was being estimated.
        what: &'static str,
        /// Frames looked at.
        frames: usize,
    },
    /// The scanner model rejected a parameter or a ray could not be traced.
    #[error(transparent)]
    Scanner(#[from] seagrasp_scanner::ScannerError),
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
