//! # seagrasp-arm
//!
//! Kinematics and velocity control of serial arms described by a standard Denavit–Hartenberg
//! table, with the SeaArm-2 manipulator of paper 1 (Section V.A, Table II) as a preset.
//!
//! ## Model / data split
//!
//! As in Pinocchio, the arm is described by an immutable [`ArmModel`] (DH rows, joint limits,
//! gripper, named frames) and every computation writes into a mutable [`ArmData`] created once
//! from the model. The hot path — [`forward_kinematics`], [`frame_jacobian`] /
//! [`ArmData::update_jacobian`] and [`VelocityController::joint_velocities`] — writes into
//! preallocated buffers and never allocates. `ArmModel::fk` and `ArmModel::jacobian` are
//! allocating conveniences for tools.
//!
//! ## Frames
//!
//! Frame 0 is the base; frame `k` is reached after applying rows `1..=k`, so
//! `data.frames()[k]` is `T_0^k`. For SeaArm-2 frame 8 is the camera and frame 10 the point
//! midway between the gripper fingers. All poses are [`seagrasp_geometry::Pose`]s
//! (`base_from_frame`), lengths in metres, angles in radians.
//!
//! ## Equations of paper 1 implemented here
//!
//! * Eq. (14): one DH row, `T_{i-1}^i = Rz(θ_i)·Tz(d_i)·Tx(a_i)·Rx(α_i)` ([`DhRow::transform`],
//!   [`dh_matrix`]).
//! * Eq. (15): the chain `T_0^n = T_0^1 ··· T_{n-1}^n` ([`forward_kinematics`]).
//! * Eq. (16): mapping a point from a frame into the base ([`ArmData::point_to_base`]).
//! * Eq. (17): `σ̇ = J(q) q̇` with the geometric frame Jacobian ([`frame_jacobian`]).
//! * Eq. (18): `q̇_r = J† σ̇_r` ([`VelocityController::joint_velocities`]).
//! * Eq. (19): damped least squares `J† = Jᵀ(J·Jᵀ + λI)⁻¹` ([`dls_pseudo_inverse`]).
//! * Eq. (20): `σ̇_r = γ(σ̇_d − σ̇)` ([`ReferenceLaw::PaperVelocityError`]); the default
//!   [`ReferenceLaw::PositionFeedback`] instead feeds back the pose error,
//!   `σ̇_r = σ̇_d + γ e`, which is what drives a frame to a target pose.
//!
//! ## Vehicle–manipulator systems
//!
//! * [`ArmModel::eca_arm5e`] (`arms/eca_arm5e.toml`): the ECA/CSIP ARM 5E of the Girona 500,
//!   DH rows derived from UWSim's `g500ARM5.urdf`; [`ArmInertia`] (the optional `[[links]]`
//!   TOML section): mass, CoM, inertia, displaced volume and CoB per body.
//! * [`floating`]: Pinocchio's root joint — [`floating::UvmsModel`] (arm + mount, fixed or
//!   floating vehicle) and [`floating::UvmsData`]: world poses and the `6 × (6 + n)` world
//!   Jacobian over `[ν; q̇]`, the 8 controlled columns `[u, v, w, r, q̇1..q̇4]` of the Girona 500.
//! * [`dynamics`]: recursive Newton–Euler — the wrench the arm exerts on the vehicle, with
//!   weight and buoyancy.
//! * [`task_priority`]: recursive null-space task priority with damped least squares and
//!   Moe et al.'s set-based tasks (joint limits), velocity limits by uniform scaling.
//!
//! ## Example
//!
//! ```
//! use seagrasp_arm::{forward_kinematics, ArmData, ArmModel};
//!
//! let model = ArmModel::seaarm2();
//! let mut data = ArmData::new(&model);
//! forward_kinematics(&model, &mut data, &[0.0; 4], 0.0)?;
//! let camera = data.frame(model.frame_index("camera")?)?;
//! assert!((camera.translation.x - 0.395).abs() < 1e-12);
//! # Ok::<(), seagrasp_arm::ArmError>(())
//! ```

#![deny(missing_docs)]

pub mod bodies;
mod config;
mod control;
pub mod dynamics;
mod error;
pub mod floating;
pub mod ik;
mod inertia;
mod kinematics;
mod model;
pub mod task_priority;
pub mod urdf;

pub use control::{
    dls_pseudo_inverse, pose_error, ReferenceLaw, Saturation, TaskRows, TaskTarget,
    VelocityController, PIVOT_RTOL,
};
pub use error::ArmError;
pub use inertia::{ArmInertia, LinkInertia};
pub use kinematics::{forward_kinematics, frame_jacobian, ArmData};
pub use model::{
    dh_matrix, ArmModel, DhRow, DhVariable, GripperSpec, JointSpec, Row, UrdfMotion, UrdfRow,
};
