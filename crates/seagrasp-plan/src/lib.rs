//! `seagrasp-plan`: motion planning among obstacles discovered while moving (paper 2, §5.2).
//!
//! The paper's arm used MoveIt with OMPL's RRT-Connect, FCL collision checks and an OctoMap
//! filled by the laser scanner. This crate does the same job in OMPL's split, each part
//! replaceable on its own:
//!
//! - [`space`]: the [`StateSpace`] trait (bounds, distance, interpolation, sampling) and the
//!   bounded joint space [`JointSpace`] (OMPL's `RealVectorStateSpace`).
//! - [`validity`]: the [`StateValidityChecker`] trait and OMPL's discrete motion validator
//!   ([`DiscreteMotionValidator`]: an edge is valid when its states at a fixed resolution are).
//! - [`robot`] and [`collision`]: the arm (optional prismatic gantry axes + a DH arm from
//!   `seagrasp-arm`) as one capsule per link, checked against a bit grid of the octree's occupied
//!   (optionally unknown) voxels and against static boxes — overlap tests only, no distance
//!   queries in the planner's inner loop ([`ArmCollisionChecker`]).
//! - [`planner`] and [`rrt_connect`]: the [`Planner`] trait, termination conditions and
//!   RRT-Connect with OMPL's semantics ([`RrtConnect`]).
//! - [`path`]: shortcutting and interpolation; [`trajectory`]: a trapezoidal time
//!   parameterisation within joint velocity and acceleration limits.
//! - [`execute`]: stepping the arm along the trajectory while scans ([`ScanSource`]) update the
//!   map, stopping and replanning when the rest of the path becomes invalid (paper 2, Fig. 14).
//!
//! The scan sources of the simulator (paper 2's laser scanner on a pan-tilt head, a ray-casting
//! depth sensor), the §5.2 way-point experiment and the benchmark problems shared with the
//! OMPL + FCL peer are experiments: they live in `seagrasp-experiments` (`waypoints`,
//! `problems`), since this crate never depends on the simulator.

#![warn(missing_docs)]

pub mod collision;
pub mod execute;
pub mod path;
pub mod planner;
pub mod robot;
pub mod rrt_connect;
pub mod space;
pub mod trajectory;
pub mod validity;

pub use collision::{ArmCollisionChecker, Capsule, Obb, VoxelGrid, VoxelGridOptions};
pub use execute::{ExecutionConfig, ExecutionReport, Executor, Scan, ScanSource};
pub use planner::{GoalSampler, GoalState, PlanStats, Planner, Solution, Termination};
pub use robot::{PlanningRobot, PrismaticAxis, RobotData};
pub use rrt_connect::RrtConnect;
pub use space::{JointSpace, StateSpace};
pub use trajectory::{JointLimits, Trajectory};
pub use validity::{DiscreteMotionValidator, StateValidityChecker};

use seagrasp_arm::ArmError;
use seagrasp_map::MapError;

/// Errors of the planning crate. Every variant names the offending input.
///
/// `PartialEq` compares a `Map` cause by its `Display` text.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum PlanError {
    /// A state or vector of the wrong length.
    #[error("{what}: expected {expected} values, got {got}")]
    Dimension {
        /// Which input.
        what: &'static str,
        /// Dimension of the space or robot.
        expected: usize,
        /// Length given.
        got: usize,
    },
    /// A NaN or infinite number.
    #[error("{what}[{index}] is not finite ({value})")]
    NonFinite {
        /// Which input.
        what: &'static str,
        /// Index of the offending entry.
        index: usize,
        /// The value given.
        value: f64,
    },
    /// A parameter out of its range.
    #[error("{field} = {value}: {reason}")]
    Param {
        /// Parameter name (with index where it is one of many, e.g. `link_radii_m[3]`).
        field: String,
        /// The value given.
        value: f64,
        /// The valid range.
        reason: &'static str,
    },
    /// The start state is outside the bounds or in collision.
    #[error("start state is invalid: {reason}")]
    InvalidStart {
        /// Why.
        reason: &'static str,
    },
    /// No valid goal state could be found (outside the bounds or in collision).
    #[error("goal state is invalid: {reason}")]
    InvalidGoal {
        /// Why.
        reason: &'static str,
    },
    /// The planner stopped (time, iterations or cancel) without a solution.
    #[error(
        "no solution after {iterations} iterations and {elapsed_s:.3} s (stopped by {stopped_by})"
    )]
    NoSolution {
        /// Iterations run.
        iterations: usize,
        /// Wall time spent, seconds.
        elapsed_s: f64,
        /// Which termination condition fired: `"time"`, `"iterations"` or `"cancel"`.
        stopped_by: &'static str,
    },
    /// Degenerate geometry (e.g. a box with a zero or negative extent).
    #[error("degenerate geometry: {what}")]
    Degenerate {
        /// What is degenerate.
        what: String,
    },
    /// A scan source failed.
    #[error("scan failed: {reason}")]
    Scan {
        /// The source's explanation.
        reason: String,
    },
    /// The kinematics failed (wrong model/data, non-finite joint values).
    #[error(transparent)]
    Arm(#[from] ArmError),
    /// The map rejected a query or an insertion.
    #[error("map: {0}")]
    Map(#[source] seagrasp_geometry::Cause),
}

impl From<MapError> for PlanError {
    fn from(e: MapError) -> Self {
        PlanError::Map(seagrasp_geometry::Cause::new(e))
    }
}

/// Checks that every entry of `values` is finite.
pub(crate) fn check_finite(what: &'static str, values: &[f64]) -> Result<(), PlanError> {
    match values.iter().position(|v| !v.is_finite()) {
        Some(index) => Err(PlanError::NonFinite {
            what,
            index,
            value: values[index],
        }),
        None => Ok(()),
    }
}

/// Checks a state's length and finiteness.
pub fn check_state(what: &'static str, q: &[f64], dim: usize) -> Result<(), PlanError> {
    if q.len() != dim {
        return Err(PlanError::Dimension {
            what,
            expected: dim,
            got: q.len(),
        });
    }
    check_finite(what, q)
}
