//! State validity (OMPL's `StateValidityChecker`) and discrete edge validation (OMPL's
//! `DiscreteMotionValidator`).

use std::collections::VecDeque;

use crate::space::StateSpace;
use crate::PlanError;

/// Decides whether one state is valid (collision-free, within whatever constraints the
/// application has). OMPL's `isValid` is `const`; here it takes `&mut self` so a checker can own
/// its kinematics workspace (Pinocchio's `Data`) and counters without interior mutability.
pub trait StateValidityChecker {
    /// `true` when `q` is valid. `q` has the dimension of the space being planned in.
    fn is_valid(&mut self, q: &[f64]) -> bool;
}

impl<F: FnMut(&[f64]) -> bool> StateValidityChecker for F {
    fn is_valid(&mut self, q: &[f64]) -> bool {
        self(q)
    }
}

/// OMPL's `DiscreteMotionValidator`: the straight edge from `a` to `b` is valid when `b` is and
/// the `n − 1` interior states at fractions `j / n` are, `n = ceil(distance / resolution)`;
/// interior states are checked midpoint-first (the breadth-first bisection order of OMPL), so a
/// colliding edge is usually rejected after few checks. `a` is assumed valid (it is a tree node).
#[derive(Debug, Clone)]
pub struct DiscreteMotionValidator {
    resolution: f64,
    buffer: Vec<f64>,
    queue: VecDeque<(usize, usize)>,
    /// Edges checked so far.
    pub edges_checked: u64,
    /// States checked so far (edge interiors and end states).
    pub states_checked: u64,
}

impl DiscreteMotionValidator {
    /// A validator checking states at most `resolution` apart (in the space's distance units).
    pub fn new(resolution: f64) -> Result<Self, PlanError> {
        if !(resolution.is_finite() && resolution > 0.0) {
            return Err(PlanError::Param {
                field: "resolution".into(),
                value: resolution,
                reason: "must be a positive finite distance",
            });
        }
        Ok(Self {
            resolution,
            buffer: Vec::new(),
            queue: VecDeque::new(),
            edges_checked: 0,
            states_checked: 0,
        })
    }

    /// OMPL's default: `fraction` (OMPL: 0.01) of the space's maximum extent.
    pub fn from_fraction(space: &dyn StateSpace, fraction: f64) -> Result<Self, PlanError> {
        if !(fraction.is_finite() && fraction > 0.0 && fraction <= 1.0) {
            return Err(PlanError::Param {
                field: "longest_valid_segment_fraction".into(),
                value: fraction,
                reason: "must be in (0, 1]",
            });
        }
        Self::new(fraction * space.maximum_extent())
    }

    /// The longest distance between two consecutive checked states.
    pub fn resolution(&self) -> f64 {
        self.resolution
    }

    /// Number of segments the edge `a → b` is cut into (OMPL's `validSegmentCount`, at least 1).
    pub fn segment_count(&self, space: &dyn StateSpace, a: &[f64], b: &[f64]) -> usize {
        let n = (space.distance(a, b) / self.resolution).ceil();
        if n.is_finite() && n >= 1.0 {
            n as usize
        } else {
            1
        }
    }

    /// Whether the edge `a → b` is valid (see the type docs).
    pub fn check_motion(
        &mut self,
        space: &dyn StateSpace,
        checker: &mut dyn StateValidityChecker,
        a: &[f64],
        b: &[f64],
    ) -> bool {
        self.edges_checked += 1;
        self.states_checked += 1;
        if !checker.is_valid(b) {
            return false;
        }
        let n = self.segment_count(space, a, b);
        if n < 2 {
            return true;
        }
        self.buffer.resize(a.len(), 0.0);
        self.queue.clear();
        self.queue.push_back((1, n - 1));
        while let Some((lo, hi)) = self.queue.pop_front() {
            let mid = (lo + hi) / 2;
            space.interpolate(a, b, mid as f64 / n as f64, &mut self.buffer);
            self.states_checked += 1;
            if !checker.is_valid(&self.buffer) {
                return false;
            }
            if lo < mid {
                self.queue.push_back((lo, mid - 1));
            }
            if hi > mid {
                self.queue.push_back((mid + 1, hi));
            }
        }
        true
    }

    /// The longest valid prefix of the edge `a → b`: the fraction of the last valid checked
    /// state, scanning from `a` in order (OMPL's `checkMotion` with `lastValid`). Returns 1 when
    /// the whole edge is valid.
    pub fn last_valid_fraction(
        &mut self,
        space: &dyn StateSpace,
        checker: &mut dyn StateValidityChecker,
        a: &[f64],
        b: &[f64],
    ) -> f64 {
        self.edges_checked += 1;
        let n = self.segment_count(space, a, b);
        self.buffer.resize(a.len(), 0.0);
        for j in 1..=n {
            let t = j as f64 / n as f64;
            space.interpolate(a, b, t, &mut self.buffer);
            self.states_checked += 1;
            if !checker.is_valid(&self.buffer) {
                return (j - 1) as f64 / n as f64;
            }
        }
        1.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::JointSpace;

    #[test]
    fn checks_every_state_of_a_valid_edge_once() {
        let space = JointSpace::new(vec![0.0], vec![10.0]).unwrap();
        let mut seen = Vec::new();
        let mut checker = |q: &[f64]| {
            seen.push(q[0]);
            true
        };
        let mut v = DiscreteMotionValidator::new(0.1).unwrap();
        assert!(v.check_motion(&space, &mut checker, &[0.0], &[1.0]));
        // n = 10 segments: the end state plus interior states 0.1 … 0.9, each once.
        seen.sort_by(f64::total_cmp);
        let expected: Vec<f64> = (1..=10).map(|j| j as f64 / 10.0).collect();
        assert_eq!(seen.len(), 10);
        for (s, e) in seen.iter().zip(&expected) {
            assert!((s - e).abs() < 1e-12);
        }
    }

    #[test]
    fn finds_a_thin_obstacle_and_the_last_valid_prefix() {
        let space = JointSpace::new(vec![0.0], vec![10.0]).unwrap();
        // Invalid in [0.62, 0.66]: only the state at 0.65 (of 0.05 steps) falls inside.
        let mut checker = |q: &[f64]| !(0.62..=0.66).contains(&q[0]);
        let mut v = DiscreteMotionValidator::new(0.05).unwrap();
        assert!(!v.check_motion(&space, &mut checker, &[0.0], &[1.0]));
        let f = v.last_valid_fraction(&space, &mut checker, &[0.0], &[1.0]);
        assert!((f - 0.6).abs() < 1e-12, "{f}");
        // At a coarser resolution (0.1) the thin obstacle slips between the checked states:
        // the documented limitation of discrete edge checking.
        let mut coarse = DiscreteMotionValidator::new(0.1).unwrap();
        assert!(coarse.check_motion(&space, &mut checker, &[0.0], &[1.0]));
        assert!(DiscreteMotionValidator::new(0.0).is_err());
    }
}
