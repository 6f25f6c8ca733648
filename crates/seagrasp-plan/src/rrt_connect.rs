//! RRT-Connect (Kuffner & LaValle 2000) with the semantics of OMPL's `geometric::RRTConnect`.

use std::time::Instant;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use crate::planner::{GoalSampler, PlanStats, Planner, Solution, Termination};
use crate::space::StateSpace;
use crate::validity::{DiscreteMotionValidator, StateValidityChecker};
use crate::PlanError;

/// A tree of states stored flat (`dim` values a node) with parent links.
#[derive(Debug, Clone, Default)]
struct Tree {
    dim: usize,
    states: Vec<f64>,
    parent: Vec<usize>,
}

const ROOT: usize = usize::MAX;

impl Tree {
    fn new(dim: usize) -> Self {
        Self {
            dim,
            ..Self::default()
        }
    }

    fn len(&self) -> usize {
        self.parent.len()
    }

    fn state(&self, i: usize) -> &[f64] {
        &self.states[i * self.dim..(i + 1) * self.dim]
    }

    fn add(&mut self, q: &[f64], parent: usize) -> usize {
        self.states.extend_from_slice(q);
        self.parent.push(parent);
        self.parent.len() - 1
    }

    /// Nearest node by linear scan (OMPL uses GNAT; trees here have at most a few thousand
    /// nodes, where the scan over a contiguous array is as fast).
    fn nearest(&self, space: &dyn StateSpace, q: &[f64]) -> usize {
        let mut best = (0, f64::INFINITY);
        for i in 0..self.len() {
            let d = space.distance(self.state(i), q);
            if d < best.1 {
                best = (i, d);
            }
        }
        best.0
    }

    /// States from the root to node `i`.
    fn path_to(&self, mut i: usize) -> Vec<Vec<f64>> {
        let mut out = Vec::new();
        while i != ROOT {
            out.push(self.state(i).to_vec());
            i = self.parent[i];
        }
        out.reverse();
        out
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Grow {
    Trapped,
    Advanced,
    Reached,
}

/// RRT-Connect as in OMPL: two trees, one rooted at the start and one at goal samples; each
/// iteration grows one tree by at most `range` toward a uniform sample and then greedily
/// connects the other tree toward the new node; the trees swap roles every iteration. New goal
/// states are sampled while the goal tree has fewer than twice as many nodes as goal samples.
/// Edges of the start tree are validated from parent to child, those of the goal tree from child
/// to parent (so every edge is checked in the direction the robot will move along it).
///
/// Deterministic: the random stream comes from the seed given to [`RrtConnect::new`] and
/// continues across `solve` calls.
#[derive(Debug, Clone)]
pub struct RrtConnect {
    /// Longest edge added in one extension (OMPL's `range`); `None` = 0.2 × the space's maximum
    /// extent (OMPL's default through `SelfConfig`).
    pub range: Option<f64>,
    rng: ChaCha8Rng,
}

impl RrtConnect {
    /// A planner drawing its random numbers from `seed`.
    pub fn new(seed: u64) -> Self {
        Self {
            range: None,
            rng: ChaCha8Rng::seed_from_u64(seed),
        }
    }

    /// Sets the range (see the field).
    pub fn with_range(mut self, range: f64) -> Self {
        self.range = Some(range);
        self
    }

    #[allow(clippy::too_many_arguments)]
    fn grow(
        space: &dyn StateSpace,
        checker: &mut dyn StateValidityChecker,
        motion: &mut DiscreteMotionValidator,
        tree: &mut Tree,
        is_start_tree: bool,
        target: &[f64],
        range: f64,
        buf: &mut [f64],
    ) -> (Grow, usize) {
        let near = tree.nearest(space, target);
        let d = space.distance(tree.state(near), target);
        let mut reach = true;
        if d > range {
            space.interpolate(tree.state(near), target, range / d, buf);
            if space.distance(tree.state(near), buf) == 0.0 {
                return (Grow::Trapped, near);
            }
            reach = false;
        } else {
            buf.copy_from_slice(target);
        }
        let ok = if is_start_tree {
            motion.check_motion(space, checker, tree.state(near), buf)
        } else {
            checker.is_valid(buf) && motion.check_motion(space, checker, buf, tree.state(near))
        };
        if !ok {
            return (Grow::Trapped, near);
        }
        let id = tree.add(buf, near);
        (if reach { Grow::Reached } else { Grow::Advanced }, id)
    }
}

impl Planner for RrtConnect {
    fn solve(
        &mut self,
        space: &dyn StateSpace,
        checker: &mut dyn StateValidityChecker,
        motion: &mut DiscreteMotionValidator,
        start: &[f64],
        goal: &mut dyn GoalSampler,
        term: &Termination,
    ) -> Result<Solution, PlanError> {
        let t0 = Instant::now();
        let dim = space.dimension();
        crate::check_state("start", start, dim)?;
        if !space.satisfies_bounds(start) {
            return Err(PlanError::InvalidStart {
                reason: "outside the joint bounds",
            });
        }
        if !checker.is_valid(start) {
            return Err(PlanError::InvalidStart {
                reason: "in collision",
            });
        }
        let range = match self.range {
            Some(r) if r.is_finite() && r > 0.0 => r,
            Some(r) => {
                return Err(PlanError::Param {
                    field: "range".into(),
                    value: r,
                    reason: "must be a positive finite distance",
                })
            }
            None => 0.2 * space.maximum_extent(),
        };
        let (edges0, states0) = (motion.edges_checked, motion.states_checked);
        let mut t_start = Tree::new(dim);
        let mut t_goal = Tree::new(dim);
        t_start.add(start, ROOT);
        let mut goal_samples = 0usize;
        let mut goal_attempts = 0usize;
        let max_goal = goal.max_sample_count();
        let mut sample = vec![0.0; dim];
        let mut buf = vec![0.0; dim];
        let mut target = vec![0.0; dim];
        let mut grow_start = true;
        let mut iterations = 0usize;
        let stats = |iterations, ts: &Tree, tg: &Tree, m: &DiscreteMotionValidator| PlanStats {
            iterations,
            tree_sizes: [ts.len(), tg.len()],
            edges_checked: m.edges_checked - edges0,
            states_checked: m.states_checked - states0,
            elapsed_s: t0.elapsed().as_secs_f64(),
        };
        loop {
            if let Some(by) = term.stopped_by(t0, iterations) {
                return Err(PlanError::NoSolution {
                    iterations,
                    elapsed_s: t0.elapsed().as_secs_f64(),
                    stopped_by: by,
                });
            }
            // New goal states (OMPL: while the goal tree is empty, or has fewer than twice as
            // many nodes as goal samples).
            if (t_goal.len() == 0 || goal_samples < t_goal.len() / 2) && goal_samples < max_goal {
                goal_attempts += 1;
                if goal.sample_goal(&mut self.rng, &mut sample)
                    && sample.len() == dim
                    && sample.iter().all(|v| v.is_finite())
                    && space.satisfies_bounds(&sample)
                    && checker.is_valid(&sample)
                {
                    t_goal.add(&sample, ROOT);
                    goal_samples += 1;
                }
                if t_goal.len() == 0 && goal_attempts >= max_goal.min(100) {
                    return Err(PlanError::InvalidGoal {
                        reason: "no goal sample is within the bounds and collision-free",
                    });
                }
            }
            if t_goal.len() == 0 {
                continue;
            }
            iterations += 1;
            space.sample_uniform(&mut self.rng, &mut sample);
            let (tree, other) = if grow_start {
                (&mut t_start, &mut t_goal)
            } else {
                (&mut t_goal, &mut t_start)
            };
            let (gs, added) = Self::grow(
                space, checker, motion, tree, grow_start, &sample, range, &mut buf,
            );
            if gs != Grow::Trapped {
                target.copy_from_slice(tree.state(added));
                let mut gsc = Grow::Advanced;
                let mut last = 0;
                while gsc == Grow::Advanced {
                    let (g, id) = Self::grow(
                        space,
                        checker,
                        motion,
                        other,
                        !grow_start,
                        &target,
                        range,
                        &mut buf,
                    );
                    gsc = g;
                    last = id;
                }
                if gsc == Grow::Reached {
                    let (mut sm, mut gm) = if grow_start {
                        (added, last)
                    } else {
                        (last, added)
                    };
                    // Step back once to avoid the duplicated connection state (as OMPL does).
                    if t_start.parent[sm] != ROOT {
                        sm = t_start.parent[sm];
                    } else {
                        gm = t_goal.parent[gm];
                    }
                    let mut path = t_start.path_to(sm);
                    let mut g = t_goal.path_to(gm);
                    g.reverse();
                    path.extend(g);
                    return Ok(Solution {
                        path,
                        stats: stats(iterations, &t_start, &t_goal, motion),
                    });
                }
            }
            grow_start = !grow_start;
        }
    }
}
