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
use std::sync::Arc;

/// Everything that can go wrong in the scanner crate.
///
/// Causes are kept in `source` fields behind an [`Arc`] (so the error stays `Clone`); in the
/// [`std::error::Error::source`] chain that `Arc` is the node. `PartialEq` compares causes by
/// their `Display` text.
#[derive(Debug, Clone, thiserror::Error)]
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
        source: Option<Arc<dyn std::error::Error + Send + Sync>>,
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
        source: Option<Arc<std::io::Error>>,
    },
}

/// Whether two optional causes are the same error: both absent, or the same text.
fn same_cause<T: std::fmt::Display + ?Sized>(a: Option<&T>, b: Option<&T>) -> bool {
    match (a, b) {
        (None, None) => true,
        (Some(a), Some(b)) => a.to_string() == b.to_string(),
        _ => false,
    }
}

impl PartialEq for ScannerError {
    fn eq(&self, other: &Self) -> bool {
        use ScannerError as E;
        match (self, other) {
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
                E::ModelFile {
                    path: p1,
                    field: f1,
                    message: m1,
                    source: s1,
                },
                E::ModelFile {
                    path: p2,
                    field: f2,
                    message: m2,
                    source: s2,
                },
            ) => p1 == p2 && f1 == f2 && m1 == m2 && same_cause(s1.as_deref(), s2.as_deref()),
            (
                E::MissesMirror {
                    step: s1,
                    alpha_rad: a1,
                    u_m: u1,
                    w_m: w1,
                },
                E::MissesMirror {
                    step: s2,
                    alpha_rad: a2,
                    u_m: u2,
                    w_m: w2,
                },
            ) => s1 == s2 && a1 == a2 && u1 == u2 && w1 == w2,
            (
                E::Trace {
                    stage: t1,
                    source: s1,
                },
                E::Trace {
                    stage: t2,
                    source: s2,
                },
            ) => t1 == t2 && s1 == s2,
            (E::Camera { source: s1 }, E::Camera { source: s2 }) => s1 == s2,
            (
                E::ProjectionNotConverged {
                    x_m: x1,
                    y_m: y1,
                    z_m: z1,
                    residual_m: r1,
                },
                E::ProjectionNotConverged {
                    x_m: x2,
                    y_m: y2,
                    z_m: z2,
                    residual_m: r2,
                },
            ) => x1 == x2 && y1 == y2 && z1 == z2 && r1 == r2,
            (
                E::NoLaserRay {
                    step: s1,
                    distance_m: d1,
                },
                E::NoLaserRay {
                    step: s2,
                    distance_m: d2,
                },
            ) => s1 == s2 && d1 == d2,
            (E::MissesCone { step: s1 }, E::MissesCone { step: s2 }) => s1 == s2,
            (
                E::NoConeForStep {
                    step: s1,
                    first: f1,
                    last: l1,
                },
                E::NoConeForStep {
                    step: s2,
                    first: f2,
                    last: l2,
                },
            ) => s1 == s2 && f1 == f2 && l1 == l2,
            (
                E::ConeFit {
                    step: s1,
                    source: c1,
                },
                E::ConeFit {
                    step: s2,
                    source: c2,
                },
            ) => s1 == s2 && c1 == c2,
            (
                E::Degenerate {
                    what: w1,
                    reason: r1,
                },
                E::Degenerate {
                    what: w2,
                    reason: r2,
                },
            ) => w1 == w2 && r1 == r2,
            (
                E::InvalidArgument {
                    name: n1,
                    value: v1,
                    reason: r1,
                },
                E::InvalidArgument {
                    name: n2,
                    value: v2,
                    reason: r2,
                },
            ) => n1 == n2 && v1 == v2 && r1 == r2,
            (
                E::Io {
                    path: p1,
                    message: m1,
                    source: s1,
                },
                E::Io {
                    path: p2,
                    message: m2,
                    source: s2,
                },
            ) => p1 == p2 && m1 == m2 && same_cause(s1.as_deref(), s2.as_deref()),
            _ => false,
        }
    }
}
