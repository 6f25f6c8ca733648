//! The planner interface (OMPL's `Planner`, `Goal`, `PlannerTerminationCondition`).

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use crate::space::StateSpace;
use crate::validity::{DiscreteMotionValidator, StateValidityChecker};
use crate::PlanError;

/// A goal region that can be sampled (OMPL's `GoalSampleableRegion`).
pub trait GoalSampler {
    /// Draws a goal state into `out`; `false` when no more goal states can be produced.
    fn sample_goal(&mut self, rng: &mut dyn rand::RngCore, out: &mut [f64]) -> bool;
    /// The largest number of distinct goal states this goal can produce (`usize::MAX` if
    /// unbounded). RRT-Connect stops asking once it has this many.
    fn max_sample_count(&self) -> usize;
}

/// A single goal state (OMPL's `GoalState`).
#[derive(Debug, Clone, PartialEq)]
pub struct GoalState(pub Vec<f64>);

impl GoalSampler for GoalState {
    fn sample_goal(&mut self, _rng: &mut dyn rand::RngCore, out: &mut [f64]) -> bool {
        out.copy_from_slice(&self.0);
        true
    }

    fn max_sample_count(&self) -> usize {
        1
    }
}

/// When to give up (OMPL's `PlannerTerminationCondition`): any condition that is set and met
/// stops the planner.
#[derive(Debug, Clone, Default)]
pub struct Termination {
    /// Wall-time budget.
    pub max_time: Option<Duration>,
    /// Iteration budget (one iteration = one random sample).
    pub max_iterations: Option<usize>,
    /// Set from another thread to cancel.
    pub cancel: Option<Arc<AtomicBool>>,
}

impl Termination {
    /// A time budget only.
    pub fn time(max_time: Duration) -> Self {
        Self {
            max_time: Some(max_time),
            ..Self::default()
        }
    }

    /// An iteration budget only (fully deterministic under a fixed seed).
    pub fn iterations(max_iterations: usize) -> Self {
        Self {
            max_iterations: Some(max_iterations),
            ..Self::default()
        }
    }

    /// Which condition is met after `iterations` iterations since `start`, if any.
    pub fn stopped_by(&self, start: Instant, iterations: usize) -> Option<&'static str> {
        if let Some(c) = &self.cancel {
            if c.load(Ordering::Relaxed) {
                return Some("cancel");
            }
        }
        if let Some(n) = self.max_iterations {
            if iterations >= n {
                return Some("iterations");
            }
        }
        if let Some(t) = self.max_time {
            if start.elapsed() >= t {
                return Some("time");
            }
        }
        None
    }
}

/// Statistics of one planning query.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct PlanStats {
    /// Random samples drawn.
    pub iterations: usize,
    /// Nodes in the start and goal trees at the end.
    pub tree_sizes: [usize; 2],
    /// Edges checked by the motion validator.
    pub edges_checked: u64,
    /// States checked by the validity checker.
    pub states_checked: u64,
    /// Wall time, seconds.
    pub elapsed_s: f64,
}

/// A solution path (straight edges between its states) with statistics.
#[derive(Debug, Clone, PartialEq)]
pub struct Solution {
    /// The states from start to goal.
    pub path: Vec<Vec<f64>>,
    /// How the search went.
    pub stats: PlanStats,
}

/// A geometric planner (OMPL's `ompl::base::Planner`), independent of the state space and the
/// validity checker it is given.
pub trait Planner {
    /// Plans from `start` to a state of `goal`; edges are validated by `motion`.
    /// Errors: invalid start or goal, or [`PlanError::NoSolution`] when `term` fires first.
    fn solve(
        &mut self,
        space: &dyn StateSpace,
        checker: &mut dyn StateValidityChecker,
        motion: &mut DiscreteMotionValidator,
        start: &[f64],
        goal: &mut dyn GoalSampler,
        term: &Termination,
    ) -> Result<Solution, PlanError>;
}
