//! Path post-processing: length, shortcutting (OMPL's `PathSimplifier::reduceVertices`) and
//! interpolation (OMPL's `PathGeometric::interpolate`).

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::space::StateSpace;
use crate::validity::{DiscreteMotionValidator, StateValidityChecker};

/// Sum of the distances between consecutive states.
pub fn path_length(space: &dyn StateSpace, path: &[Vec<f64>]) -> f64 {
    path.windows(2).map(|w| space.distance(&w[0], &w[1])).sum()
}

/// Random shortcutting (OMPL's `reduceVertices`): pick two states `i < j − 1` of the path (at
/// most `max_step` apart in index, `None` = the whole path); if the straight edge between them
/// is valid, drop the states between. Stops after `max_attempts` attempts or `max_empty` attempts
/// in a row without a change. Never lengthens the path (triangle inequality) and keeps its end
/// states. Deterministic in `seed`.
pub fn shortcut(
    space: &dyn StateSpace,
    checker: &mut dyn StateValidityChecker,
    motion: &mut DiscreteMotionValidator,
    path: &mut Vec<Vec<f64>>,
    max_attempts: usize,
    seed: u64,
) -> usize {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut removed = 0;
    let max_empty = path.len().max(10);
    let mut empty = 0;
    for _ in 0..max_attempts {
        if path.len() < 3 || empty >= max_empty {
            break;
        }
        let n = path.len();
        let i = rng.random_range(0..n - 2);
        let j = rng.random_range(i + 2..n);
        if motion.check_motion(space, checker, &path[i], &path[j]) {
            path.drain(i + 1..j);
            removed += j - i - 1;
            empty = 0;
        } else {
            empty += 1;
        }
    }
    removed
}

/// Inserts states so no edge is longer than `max_step` (OMPL's `interpolate` with a state count
/// from the resolution); the edges keep their geometry. A non-positive `max_step` leaves the path.
pub fn interpolate(space: &dyn StateSpace, path: &[Vec<f64>], max_step: f64) -> Vec<Vec<f64>> {
    let mut out = Vec::with_capacity(path.len());
    let Some(first) = path.first() else {
        return out;
    };
    out.push(first.clone());
    for w in path.windows(2) {
        let d = space.distance(&w[0], &w[1]);
        let n = if max_step > 0.0 && d.is_finite() {
            (d / max_step).ceil().max(1.0) as usize
        } else {
            1
        };
        for k in 1..=n {
            let mut q = vec![0.0; w[0].len()];
            space.interpolate(&w[0], &w[1], k as f64 / n as f64, &mut q);
            out.push(q);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::JointSpace;

    #[test]
    fn shortcut_straightens_a_detour_in_free_space_and_keeps_ends() {
        let space = JointSpace::new(vec![-5.0; 2], vec![5.0; 2]).unwrap();
        let mut path: Vec<Vec<f64>> = vec![
            vec![0.0, 0.0],
            vec![1.0, 2.0],
            vec![2.0, -2.0],
            vec![3.0, 2.0],
            vec![4.0, 0.0],
        ];
        let before = path_length(&space, &path);
        let mut v = DiscreteMotionValidator::new(0.05).unwrap();
        let mut free = |_: &[f64]| true;
        shortcut(&space, &mut free, &mut v, &mut path, 100, 3);
        assert_eq!(path, vec![vec![0.0, 0.0], vec![4.0, 0.0]]);
        assert!(path_length(&space, &path) < before);
    }

    #[test]
    fn interpolation_bounds_the_step_and_stays_on_the_edges() {
        let space = JointSpace::new(vec![-5.0; 2], vec![5.0; 2]).unwrap();
        let path = vec![vec![0.0, 0.0], vec![1.0, 0.0], vec![1.0, 0.35]];
        let out = interpolate(&space, &path, 0.1);
        assert_eq!(out.len(), 1 + 10 + 4);
        for w in out.windows(2) {
            assert!(space.distance(&w[0], &w[1]) <= 0.1 + 1e-12);
        }
        assert!((path_length(&space, &out) - 1.35).abs() < 1e-12);
        assert_eq!(out.last().unwrap(), &vec![1.0, 0.35]);
    }
}
