//! # seagrasp-scanner
//!
//! The underwater 3-D laser scanner of paper 2 (Palomer, Ridao, Youakim, Ribas, Forest,
//! Petillot, *3D Laser Scanner for Underwater Manipulation*, Sensors 2018):
//!
//! * [`model`]: the ray model of §3.1 — laser pose `{C}t{L}`, a laser line of given aperture,
//!   the mirror–galvanometer `Π = {ρ, δ, {C}t{M}}`, the laser and camera viewports
//!   `Ω = {π, t}` with refractive indices, and the camera (pinhole + k1–k3, p1–p2).
//!   [`ScannerModel`] is the serialisable parameter set (TOML); [`Scanner`] is the validated,
//!   immutable, precomputed form that traces rays (Pinocchio's model/data split: there is no
//!   mutable data here, every query is a pure function of the model).
//! * [`cone`]: the elliptic cone of §4.1.5, Eqs. (1)–(2), fitted per mirror step to points
//!   sampled on the traced laser rays, with a closed-form ray–cone intersection.
//! * [`triangulate`]: (a) the paper's ray–ray triangulation, minimising the distance between the
//!   refracted camera ray `r_{u,2}` and the laser ray `r_{α,3}` over `α`; (b) intersection with
//!   the step's cone.
//! * [`peaks`]: line extraction — per image row, sub-pixel peak estimators (centre of mass,
//!   Gaussian three-point log fit, Blais–Rioux) with thresholds against backscatter.
//! * [`measure`]: a recorded stripe frame to points — peaks, camera rays, triangulation.
//! * [`cloud`]: point clouds with intensity, step and pixel, written as PLY (ASCII and binary)
//!   and PCD.
//! * [`planes`]: robust plane fits (MSAC + least-squares refinement) for measuring objects in
//!   clouds, as the prism test of §5.1 does.
//! * [`timing`]: the frame-rate model behind Fig. 2 (scan rate against angular resolution).
//!
//! Frames: `{C}` is the camera's optical frame (z forward, x along image columns, y along image
//! rows); everything the model returns is expressed in `{C}`, metres and radians.

pub mod cloud;
pub mod cone;
pub mod measure;
pub mod model;
pub mod peaks;
pub mod planes;
pub mod timing;
pub mod triangulate;

pub use cloud::{CloudPoint, PointCloud};
pub use cone::{ConeFitError, EllipticCone};
pub use measure::{measure_frame, FramePoints, Triangulation};
pub use model::{
    CameraPath, LaserLine, LaserPath, Media, MirrorGalvo, PoseRpy, Scanner, ScannerModel,
    StepRange, Viewport,
};
pub use triangulate::{ConeTable, Triangulated};

use seagrasp_geometry::GeometryError;

/// Everything that can go wrong in the scanner crate.
///
/// Causes are kept in `source` fields as [`seagrasp_geometry::Cause`] (so the error stays `Clone`
/// and `PartialEq`: causes compare by their messages); `Cause::downcast_ref` reaches the
/// underlying error (e.g. a `std::io::Error` and its kind).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ScannerError {
    /// A model parameter is out of range.
    #[error("scanner model: invalid {field} = {value}: {reason}")]
    InvalidModel {
        /// Field path, like `laser_port.thickness_m`.
        field: String,
        /// The offending value.
        value: String,
        /// Why it is invalid.
        reason: String,
    },
    /// A model file could not be read, parsed or written.
    #[error("scanner model file {path}: field '{field}': {message}")]
    ModelFile {
        /// The path (or source name).
        path: String,
        /// Field path, where known.
        field: String,
        /// What went wrong.
        message: String,
        /// The TOML parser's or serialiser's error.
        #[source]
        source: Option<seagrasp_geometry::Cause>,
    },
    /// The laser ray misses the finite mirror.
    #[error("laser ray α = {alpha_rad} rad misses the mirror at step {step} (hit at {u_m:.4}, {w_m:.4} m in the mirror plane)")]
    MissesMirror {
        /// Mirror step.
        step: i32,
        /// Ray angle in the laser frame.
        alpha_rad: f64,
        /// Hit coordinate along the rotation axis, metres (infinite if no hit).
        u_m: f64,
        /// Hit coordinate across the rotation axis, metres.
        w_m: f64,
    },
    /// A ray could not be traced through one stage of the optical path (the ray is parallel to
    /// an interface, the interface is behind it, or total internal reflection).
    #[error("ray tracing failed at {stage}: {source}")]
    Trace {
        /// Which interface: `mirror`, `laser port inner`, `camera port outer`, …
        stage: &'static str,
        /// The geometric failure.
        #[source]
        source: GeometryError,
    },
    /// The camera model rejected a pixel or a point.
    #[error("camera: {source}")]
    Camera {
        /// The failure.
        #[source]
        source: GeometryError,
    },
    /// Forward projection through the flat port did not converge.
    #[error("forward projection of ({x_m}, {y_m}, {z_m}) m through the camera port did not converge (residual {residual_m:e} m)")]
    ProjectionNotConverged {
        /// Point x in `{C}`.
        x_m: f64,
        /// Point y in `{C}`.
        y_m: f64,
        /// Point z in `{C}`.
        z_m: f64,
        /// Remaining distance between the traced ray and the point, metres.
        residual_m: f64,
    },
    /// No laser ray of this step meets the camera ray (the pixel cannot be lit by that step).
    #[error(
        "no laser ray of step {step} meets the camera ray (closest approach {distance_m:e} m)"
    )]
    NoLaserRay {
        /// Mirror step.
        step: i32,
        /// Smallest ray–ray distance found over the aperture, metres.
        distance_m: f64,
    },
    /// The camera ray does not meet the step's cone on its lit half.
    #[error("camera ray misses the elliptic cone of step {step}")]
    MissesCone {
        /// Mirror step.
        step: i32,
    },
    /// No cone was fitted for this step.
    #[error("no elliptic cone for step {step} (the table covers steps {first}..={last})")]
    NoConeForStep {
        /// Requested step.
        step: i32,
        /// First step of the table.
        first: i32,
        /// Last step of the table.
        last: i32,
    },
    /// Cone fitting failed (§4.1.5).
    #[error("elliptic cone fit for step {step} failed: {source}")]
    ConeFit {
        /// Mirror step.
        step: i32,
        /// Why.
        #[source]
        source: cone::ConeFitError,
    },
    /// Too few points or a degenerate point set for a fit.
    #[error("degenerate data for {what}: {reason}")]
    Degenerate {
        /// What was being fitted or computed.
        what: &'static str,
        /// Why it is degenerate.
        reason: String,
    },
    /// An argument is out of range.
    #[error("invalid {name} = {value}: {reason}")]
    InvalidArgument {
        /// Argument name.
        name: &'static str,
        /// The value.
        value: String,
        /// Why.
        reason: &'static str,
    },
    /// Reading or writing a file failed.
    #[error("{path}: {message}")]
    Io {
        /// The path.
        path: String,
        /// The OS or format error.
        message: String,
        /// The OS error, when one caused this (`None` for a malformed file).
        #[source]
        source: Option<seagrasp_geometry::Cause>,
    },
}
