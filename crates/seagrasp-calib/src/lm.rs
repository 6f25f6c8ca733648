//! The one adapter to the `levenberg-marquardt` crate: a least-squares problem given by two
//! closures over a dynamic parameter vector (residuals and Jacobian), minimised with the
//! crate's MINPACK-style Levenberg–Marquardt, and the numeric Jacobians the ray-traced and
//! pose-chain residuals use. Used by the camera calibration (§4.1.1), the planar pose, the
//! hand-eye calibration (Eqs. 3–4) and the scanner calibration (§4.1.2–4.1.4).

use crate::CalibError;
use levenberg_marquardt::{LeastSquaresProblem, LevenbergMarquardt};
use nalgebra::{storage::Owned, DMatrix, DVector, Dyn};
use rayon::prelude::*;

/// Residuals `r(x)` of a problem; `None` when they cannot be evaluated at `x` (the minimiser
/// then shrinks its step).
pub type ResidualsFn<'a> = dyn Fn(&DVector<f64>) -> Option<DVector<f64>> + 'a;

/// Jacobian `∂r/∂x` of a problem; `None` when it cannot be evaluated at `x`.
pub type JacobianFn<'a> = dyn Fn(&DVector<f64>) -> Option<DMatrix<f64>> + 'a;

/// The minimum found by [`minimize`].
#[derive(Debug, Clone, PartialEq)]
pub struct Solution {
    /// The parameters at the minimum.
    pub x: DVector<f64>,
    /// The objective `½ Σ r²` at the minimum.
    pub objective: f64,
    /// Why the minimiser stopped (the `Debug` form of the crate's termination reason).
    pub termination: String,
    /// Residual evaluations the minimiser made.
    pub evaluations: usize,
}

/// A least-squares problem from closures.
struct Problem<'a> {
    x: DVector<f64>,
    residuals: &'a ResidualsFn<'a>,
    jacobian: &'a JacobianFn<'a>,
}

impl LeastSquaresProblem<f64, Dyn, Dyn> for Problem<'_> {
    type ResidualStorage = Owned<f64, Dyn>;
    type JacobianStorage = Owned<f64, Dyn, Dyn>;
    type ParameterStorage = Owned<f64, Dyn>;
    fn set_params(&mut self, x: &DVector<f64>) {
        self.x.copy_from(x);
    }
    fn params(&self) -> DVector<f64> {
        self.x.clone()
    }
    fn residuals(&self) -> Option<DVector<f64>> {
        (self.residuals)(&self.x)
    }
    fn jacobian(&self) -> Option<DMatrix<f64>> {
        (self.jacobian)(&self.x)
    }
}

/// Minimises `½ Σ r(x)²` from `x0` with the crate's Levenberg–Marquardt (its default
/// tolerances; `patience` evaluations per parameter instead of the crate's 100 when given).
///
/// # Errors
/// [`CalibError::NotConverged`] (named `what`) when the minimiser reports a usage issue or its
/// objective is not finite.
pub fn minimize(
    what: &'static str,
    x0: DVector<f64>,
    patience: Option<usize>,
    residuals: &ResidualsFn<'_>,
    jacobian: &JacobianFn<'_>,
) -> Result<Solution, CalibError> {
    let problem = Problem {
        x: x0,
        residuals,
        jacobian,
    };
    let lm = match patience {
        Some(p) => LevenbergMarquardt::new().with_patience(p),
        None => LevenbergMarquardt::new(),
    };
    let (problem, report) = lm.minimize(problem);
    let termination = format!("{:?}", report.termination);
    if report.termination.was_usage_issue() || !report.objective_function.is_finite() {
        return Err(CalibError::NotConverged {
            what,
            reason: termination,
        });
    }
    Ok(Solution {
        x: problem.x,
        objective: report.objective_function,
        termination,
        evaluations: report.number_of_evaluations,
    })
}

/// Forward-difference Jacobian of `f` at `x`: column `i` is `(f(x + h eᵢ) − f(x)) / h`,
/// the columns evaluated in parallel (rayon).
pub fn forward_difference(
    f: &(dyn Fn(&DVector<f64>) -> DVector<f64> + Sync),
    x: &DVector<f64>,
    h: f64,
) -> DMatrix<f64> {
    let r0 = f(x);
    let cols: Vec<DVector<f64>> = (0..x.len())
        .into_par_iter()
        .map(|i| {
            let mut x = x.clone();
            x[i] += h;
            (f(&x) - &r0) / h
        })
        .collect();
    DMatrix::from_columns(&cols)
}

/// Central-difference Jacobian of `f` at `x`: column `i` is
/// `(f(x + h eᵢ) − f(x − h eᵢ)) / (2h)`, the columns evaluated in order.
pub fn central_difference(
    f: &dyn Fn(&DVector<f64>) -> DVector<f64>,
    x: &DVector<f64>,
    h: f64,
) -> DMatrix<f64> {
    let r0 = f(x);
    let mut j = DMatrix::zeros(r0.len(), x.len());
    for c in 0..x.len() {
        let mut pp = x.clone();
        let mut pm = x.clone();
        pp[c] += h;
        pm[c] -= h;
        let d = (f(&pp) - f(&pm)) / (2.0 * h);
        j.set_column(c, &d);
    }
    j
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fits_a_line_and_numeric_jacobians_match_the_analytic_one() {
        // r_i = a t_i + b − y_i for y = 2 t + 1.
        let t = [0.0, 1.0, 2.0, 3.0];
        let r = |x: &DVector<f64>| {
            DVector::from_iterator(4, t.iter().map(|t| x[0] * t + x[1] - (2.0 * t + 1.0)))
        };
        let jac = DMatrix::from_fn(4, 2, |i, c| if c == 0 { t[i] } else { 1.0 });
        let x0 = DVector::from_vec(vec![0.0, 0.0]);
        let fwd = forward_difference(&r, &x0, 1e-6);
        let ctr = central_difference(&r, &x0, 1e-6);
        assert!((fwd - &jac).amax() < 1e-6 && (ctr - &jac).amax() < 1e-6);
        let sol = minimize("line", x0, Some(200), &|x| Some(r(x)), &|_| {
            Some(jac.clone())
        })
        .unwrap();
        assert!((sol.x[0] - 2.0).abs() < 1e-9 && (sol.x[1] - 1.0).abs() < 1e-9);
        assert!(sol.objective < 1e-18);
        let nan = |_: &DVector<f64>| Some(DVector::from_element(4, f64::NAN));
        let err = minimize("bad", DVector::zeros(2), None, &nan, &|_| Some(jac.clone()));
        assert!(matches!(
            err,
            Err(CalibError::NotConverged { what: "bad", .. })
        ));
    }
}
