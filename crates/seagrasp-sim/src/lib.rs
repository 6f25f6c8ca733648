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
//!   ground truth of every pose (the papers' motion capture);
//! * [`vehicle`]: the Girona 500 vehicle (`seagrasp-vehicle`'s model) integrated with RK4,
//!   first-order thruster lag and saturation, a water current and an external wrench (not yet
//!   part of [`world`]).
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
pub mod faults;
pub mod grasp;
pub mod gripper;
pub mod laser_scan;
pub mod mesh;
pub mod nav_sensors;
pub mod raycast;
pub mod referee;
pub mod render;
pub mod scene;
pub mod uvms;
pub mod vehicle;
pub mod water;
pub mod world;

pub use camera::{AutoExposure, CameraConfig};
pub use faults::{FaultRecord, FaultySim, HardwareFaults};
pub use mesh::TriMesh;
pub use referee::{RefereeConfig, RefereeReport};
pub use render::Renderer;
pub use scene::{ObjectClass, Scene, SceneObject};
pub use vehicle::{SimVehicle, SimVehicleConfig};
pub use water::WaterOptics;
pub use world::{GraspAttempt, GroundTruth, SimConfig, SimWorld};

/// Errors of the simulator.
///
/// Causes are kept in `source` fields as [`seagrasp_geometry::Cause`] (so the error stays `Clone`
/// and `PartialEq`: causes compare by their messages); `Cause::downcast_ref` reaches the
/// underlying error (e.g. a `std::io::Error` and its kind).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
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
        source: Option<seagrasp_geometry::Cause>,
    },
    /// A file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The path.
        path: String,
        /// The OS error.
        #[source]
        source: seagrasp_geometry::Cause,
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
        source: Option<seagrasp_geometry::Cause>,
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
