//! State spaces (OMPL's `StateSpace`): bounds, distance, interpolation and uniform sampling.

use rand::Rng;

use crate::PlanError;

/// A configuration space the planners work in (OMPL's `ompl::base::StateSpace`). States are
/// plain `f64` slices of length [`StateSpace::dimension`].
pub trait StateSpace {
    /// Number of coordinates of a state.
    fn dimension(&self) -> usize;
    /// Distance between two states (a metric: symmetric, zero only for equal states, triangle
    /// inequality).
    fn distance(&self, a: &[f64], b: &[f64]) -> f64;
    /// Writes the state a fraction `t ∈ [0, 1]` of the way from `a` to `b` into `out`
    /// (`t = 0` gives `a`, `t = 1` gives `b`).
    fn interpolate(&self, a: &[f64], b: &[f64], t: f64, out: &mut [f64]);
    /// Whether `q` lies within the space's bounds.
    fn satisfies_bounds(&self, q: &[f64]) -> bool;
    /// Clamps `q` into the bounds.
    fn enforce_bounds(&self, q: &mut [f64]);
    /// Draws a state uniformly within the bounds into `out`.
    fn sample_uniform(&self, rng: &mut dyn rand::RngCore, out: &mut [f64]);
    /// The largest distance between two states of the space (OMPL's `getMaximumExtent`).
    fn maximum_extent(&self) -> f64;
}

/// A box of joint values with the Euclidean metric (OMPL's `RealVectorStateSpace`): revolute
/// joints with limits (no wrap-around) and prismatic axes alike.
#[derive(Debug, Clone, PartialEq)]
pub struct JointSpace {
    lower: Vec<f64>,
    upper: Vec<f64>,
}

impl JointSpace {
    /// A space with per-coordinate bounds `lower[i] < upper[i]` (radians or metres). Errors: length
    /// mismatch, non-finite or inverted bounds (naming the coordinate).
    pub fn new(lower: Vec<f64>, upper: Vec<f64>) -> Result<Self, PlanError> {
        if lower.len() != upper.len() {
            return Err(PlanError::Dimension {
                what: "upper bounds",
                expected: lower.len(),
                got: upper.len(),
            });
        }
        if lower.is_empty() {
            return Err(PlanError::Dimension {
                what: "joint space bounds (need at least one coordinate)",
                expected: 1,
                got: 0,
            });
        }
        crate::check_finite("lower bounds", &lower)?;
        crate::check_finite("upper bounds", &upper)?;
        for (i, (l, u)) in lower.iter().zip(&upper).enumerate() {
            if l >= u {
                return Err(PlanError::Param {
                    field: format!("bounds[{i}].upper"),
                    value: *u,
                    reason: "must be greater than the lower bound",
                });
            }
        }
        Ok(Self { lower, upper })
    }

    /// Lower bounds.
    pub fn lower(&self) -> &[f64] {
        &self.lower
    }

    /// Upper bounds.
    pub fn upper(&self) -> &[f64] {
        &self.upper
    }
}

impl StateSpace for JointSpace {
    fn dimension(&self) -> usize {
        self.lower.len()
    }

    fn distance(&self, a: &[f64], b: &[f64]) -> f64 {
        a.iter()
            .zip(b)
            .map(|(x, y)| (x - y) * (x - y))
            .sum::<f64>()
            .sqrt()
    }

    fn interpolate(&self, a: &[f64], b: &[f64], t: f64, out: &mut [f64]) {
        for ((o, x), y) in out.iter_mut().zip(a).zip(b) {
            *o = x + t * (y - x);
        }
    }

    fn satisfies_bounds(&self, q: &[f64]) -> bool {
        q.len() == self.lower.len()
            && q.iter()
                .zip(self.lower.iter().zip(&self.upper))
                .all(|(v, (l, u))| *v >= *l && *v <= *u)
    }

    fn enforce_bounds(&self, q: &mut [f64]) {
        for (v, (l, u)) in q.iter_mut().zip(self.lower.iter().zip(&self.upper)) {
            *v = v.clamp(*l, *u);
        }
    }

    fn sample_uniform(&self, rng: &mut dyn rand::RngCore, out: &mut [f64]) {
        for (o, (l, u)) in out.iter_mut().zip(self.lower.iter().zip(&self.upper)) {
            *o = rng.random_range(*l..=*u);
        }
    }

    fn maximum_extent(&self) -> f64 {
        self.distance(&self.lower, &self.upper)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn bounds_are_checked() {
        assert!(matches!(
            JointSpace::new(vec![0.0, 1.0], vec![1.0, 1.0]),
            Err(PlanError::Param { ref field, .. }) if field == "bounds[1].upper"
        ));
        assert!(JointSpace::new(vec![0.0], vec![f64::NAN]).is_err());
        assert!(JointSpace::new(vec![0.0], vec![1.0, 2.0]).is_err());
    }

    #[test]
    fn distance_interpolation_extent_by_hand() {
        let s = JointSpace::new(vec![-1.0, -2.0], vec![2.0, 2.0]).unwrap();
        assert!((s.distance(&[0.0, 0.0], &[3.0, 4.0]) - 5.0).abs() < 1e-12);
        let mut out = [0.0; 2];
        s.interpolate(&[0.0, 1.0], &[2.0, -1.0], 0.25, &mut out);
        assert_eq!(out, [0.5, 0.5]);
        assert!((s.maximum_extent() - 5.0).abs() < 1e-12);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        for _ in 0..100 {
            s.sample_uniform(&mut rng, &mut out);
            assert!(s.satisfies_bounds(&out));
        }
        let mut q = [5.0, -5.0];
        s.enforce_bounds(&mut q);
        assert_eq!(q, [2.0, -2.0]);
    }
}
