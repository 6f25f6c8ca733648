//! # seagrasp-sim
//!
//! The simulated world every seagrasp algorithm runs on until real hardware is plugged in:
//!
//! * [`scene`]: the pool (floor, walls), objects as triangle meshes ([`mesh`]: a procedural fish
//!   and fish skeleton of any size, silver marker spheres, OBJ/STL files), the water and the
//!   arm's placement; built-in scenes and TOML scene files;
//! * [`arm`]: SeaArm-2 joints that track commanded velocities through a first-order servo lag,
//!   with velocity and position limits and quantised, noisy encoders;
//! * [`gripper`]: a PWM-driven, force-limited gripper;
//! * [`render`]: the end-effector camera, a depth-buffered rasteriser with underwater image
//!   formation ([`water`], the revised Akkaynak–Treibitz model), lamp fall-off, lens distortion,
//!   sensor noise and blur;
//! * [`laser_scan`]: the laser scanner of paper 2 in a scene — laser/mesh intersection
//!   ([`raycast`]), occlusion along the refracted line of sight, forward projection through the
//!   flat port, stripe frames with attenuation, backscatter, speckle and noise;
//! * [`board`]: chessboards and markers rendered as a camera sees them, in air or through the
//!   scanner's flat port (the raw material of the calibration data sets);
//! * [`world`]: all of it on a simulated clock, implementing the `seagrasp-hal` traits, with
//!   ground truth of every pose (the papers' motion capture).
//!
//! The simulator renders what sensors record and stops there: peaks, triangulation, plane fits
//! and the experiments that score them against ground truth live in `seagrasp-scanner` and
//! `seagrasp-experiments`.
//!
//! Every random quantity takes a seed.

pub mod arm;
pub mod board;
pub mod camera;
pub mod config;
pub mod grasp;
pub mod gripper;
pub mod laser_scan;
pub mod mesh;
pub mod raycast;
pub mod render;
pub mod scene;
pub mod water;
pub mod world;

pub use camera::{AutoExposure, CameraConfig};
pub use mesh::TriMesh;
pub use render::Renderer;
pub use scene::{ObjectClass, Scene, SceneObject};
pub use water::WaterOptics;
pub use world::{GraspAttempt, GroundTruth, SimConfig, SimWorld};

/// Errors of the simulator.
///
/// Causes are kept in `source` fields behind an [`Arc`](std::sync::Arc) (so the error stays `Clone`); in the
/// [`std::error::Error::source`] chain that `Arc` is the node. `PartialEq` compares causes by
/// their `Display` text.
#[derive(Debug, Clone, thiserror::Error)]
#[non_exhaustive]
pub enum SimError {
    /// A configuration file (or text) is malformed.
    #[error("config '{source_name}': field '{field}'{}: {message}", if value.is_empty() { String::new() } else { format!(" = {value}") })]
    Config {
        /// File name (or other source description).
        source_name: String,
        /// Field path, like `objects[2].length_m`.
        field: String,
        /// The offending value, where known.
        value: String,
        /// What is wrong.
        message: String,
        /// The error that caused this (the TOML parser's, or the mesh loader's), if any.
        #[source]
        source: Option<std::sync::Arc<dyn std::error::Error + Send + Sync>>,
    },
    /// A file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The path.
        path: String,
        /// The OS error.
        #[source]
        source: std::sync::Arc<std::io::Error>,
    },
    /// A mesh file could not be parsed.
    #[error("mesh file {path}: {message}")]
    MeshFormat {
        /// The path.
        path: String,
        /// Parser message.
        message: String,
        /// The parser's error, if one caused this.
        #[source]
        source: Option<std::sync::Arc<dyn std::error::Error + Send + Sync>>,
    },
    /// A mesh is unusable.
    #[error("mesh '{name}': {reason}")]
    InvalidMesh {
        /// Mesh or file name.
        name: String,
        /// What is wrong.
        reason: String,
    },
    /// A parameter is out of range.
    #[error("invalid {name} = {value}: {reason}")]
    InvalidParameter {
        /// Parameter name.
        name: String,
        /// The value.
        value: String,
        /// Why.
        reason: String,
    },
    /// No built-in scene has this name (and no such file exists).
    #[error("unknown scene '{name}' (built-in scenes: {valid}; or give a .toml file)")]
    UnknownScene {
        /// The name given.
        name: String,
        /// Valid names.
        valid: String,
    },
    /// The arm model rejected something.
    #[error(transparent)]
    Arm(#[from] seagrasp_arm::ArmError),
    /// Geometry failure.
    #[error(transparent)]
    Geometry(#[from] seagrasp_geometry::GeometryError),
}

/// Whether two optional causes are the same error: both absent, or the same text.
fn same_cause(
    a: Option<&(dyn std::error::Error + Send + Sync)>,
    b: Option<&(dyn std::error::Error + Send + Sync)>,
) -> bool {
    match (a, b) {
        (None, None) => true,
        (Some(a), Some(b)) => a.to_string() == b.to_string(),
        _ => false,
    }
}

impl PartialEq for SimError {
    fn eq(&self, other: &Self) -> bool {
        use SimError as E;
        match (self, other) {
            (
                E::Config {
                    source_name: n1,
                    field: f1,
                    value: v1,
                    message: m1,
                    source: s1,
                },
                E::Config {
                    source_name: n2,
                    field: f2,
                    value: v2,
                    message: m2,
                    source: s2,
                },
            ) => {
                n1 == n2
                    && f1 == f2
                    && v1 == v2
                    && m1 == m2
                    && same_cause(s1.as_deref(), s2.as_deref())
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
            ) => p1 == p2 && s1.to_string() == s2.to_string(),
            (
                E::MeshFormat {
                    path: p1,
                    message: m1,
                    source: s1,
                },
                E::MeshFormat {
                    path: p2,
                    message: m2,
                    source: s2,
                },
            ) => p1 == p2 && m1 == m2 && same_cause(s1.as_deref(), s2.as_deref()),
            (
                E::InvalidMesh {
                    name: n1,
                    reason: r1,
                },
                E::InvalidMesh {
                    name: n2,
                    reason: r2,
                },
            ) => n1 == n2 && r1 == r2,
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
            (
                E::UnknownScene {
                    name: n1,
                    valid: v1,
                },
                E::UnknownScene {
                    name: n2,
                    valid: v2,
                },
            ) => n1 == n2 && v1 == v2,
            (E::Arm(a), E::Arm(b)) => a == b,
            (E::Geometry(a), E::Geometry(b)) => a == b,
            _ => false,
        }
    }
}
