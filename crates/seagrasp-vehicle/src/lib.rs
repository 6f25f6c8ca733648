//! # seagrasp-vehicle
//!
//! The dynamics of an underwater vehicle, with the Girona 500 AUV (the vehicle of paper 2's
//! §5.3 UVMS) as a preset, and the algorithms on them: thrust allocation and body-velocity
//! control. The simulator (`seagrasp-sim`'s `vehicle` module) integrates this model; it is not
//! here.
//!
//! * [`VehicleParams`] / [`VehicleModel`]: the immutable, validated parameter set (TOML in and
//!   out with errors naming file, field and value; [`config`]); [`VehicleModel::girona500`]
//!   parses the embedded `vehicles/girona500.toml`, whose numbers are UWSim's
//!   (`uji-ros-pkg/underwater_simulation`, `underwater_vehicle_dynamics/config/dynamics_g500.yaml`).
//! * Fossen's 6-DOF model (Fossen 2011, *Handbook of Marine Craft Hydrodynamics and Motion
//!   Control*), Eq. 7.190 `M ν̇ + C(ν)ν + D(ν)ν + g(η) = τ` with `M = M_RB + M_A`
//!   ([`VehicleModel::mass_matrix`], Eq. 3.44), `C = C_RB + C_A` in the skew form of Thm 3.2 /
//!   Eq. 6.43 ([`VehicleModel::coriolis`]), `D = D_L + D_Q|ν|` ([`VehicleModel::damping`]),
//!   `g(η)` from the weight at r_G and the buoyancy at r_B ([`VehicleModel::restoring`],
//!   Eq. 4.6), and a water current through the relative velocity `ν_r = ν − ν_c` in the
//!   hydrodynamic terms (§10.3; [`VehicleModel::acceleration`]).
//! * Kinematics `η̇ = J(η)ν` with a unit quaternion ([`kinematics`]) and one RK4 step
//!   ([`VehicleModel::rk4_step`]) on the state [`VehicleState`].
//! * The thrusters' allocation matrix B built from their positions and directions
//!   ([`VehicleModel::allocation_matrix`]) and the [`Allocator`] (weighted pseudo-inverse,
//!   saturation by uniform scaling).
//! * [`BodyVelocityController`]: PI on u, v, w, r with damping and restoring feed-forward.
//!
//! Frames are Fossen's: NED world (x north, y east, z down) and body (x forward, y starboard,
//! z down); wrenches `[X Y Z K M N]` in the body frame, SI units.

pub mod allocation;
pub mod config;
pub mod control;
mod error;
pub mod model;
pub mod state;

pub use allocation::{Allocation, Allocator};
pub use control::{BodyVelocityController, BodyVelocityGains, ControlOutput};
pub use error::VehicleError;
pub use model::{
    coriolis_from_inertia, skew, HydrodynamicsParams, HydrostaticsParams, RigidBodyParams,
    ThrusterConfig, VehicleModel, VehicleParams, GIRONA500_TOML,
};
pub use state::{kinematics, StateDerivative, VehicleState};
