//! Step 4 of [`SeagraspEstimator`](super::SeagraspEstimator): the χ² of a sample, a
//! Levenberg–Marquardt solver for the small whitened least-squares problems of both object
//! models, and the facing-camera refinement with its outlier re-classification.

use super::{count, start::diagnose, SeagraspConfig};
use crate::model::{eval, Pinhole, Pre};
use crate::RangingError;
use nalgebra::{Cholesky, Matrix5, SMatrix, SVector, Vector5};

/// Normalised squared residual of one sample, +∞ if the object is behind its camera.
pub(super) fn chi2(pin: &Pinhole, sig: &[f64; 4], s: &Pre, theta: &Vector5<f64>) -> f64 {
    match eval(pin, s, theta) {
        Some(e) => (0..4)
            .map(|c| ((s.meas[c] - e.pred[c]) / sig[c]).powi(2))
            .sum(),
        None => f64::INFINITY,
    }
}

/// Normal equations `JᵀJ`, gradient `Jᵀr` and cost `rᵀr` of the whitened residuals over the
/// inliers; `None` if an inlier is behind its camera.
fn normal_equations(
    pin: &Pinhole,
    sig: &[f64; 4],
    pre: &[Pre],
    inliers: &[bool],
    theta: &Vector5<f64>,
) -> Option<(Matrix5<f64>, Vector5<f64>, f64)> {
    let mut n = Matrix5::<f64>::zeros();
    let mut g = Vector5::<f64>::zeros();
    let mut cost = 0.0;
    for (s, _) in pre.iter().zip(inliers).filter(|(_, &inl)| inl) {
        let e = eval(pin, s, theta)?;
        for (c, sc) in sig.iter().enumerate() {
            let r = (s.meas[c] - e.pred[c]) / sc;
            // Jacobian of the whitened residual: −∂pred/∂θ / σ.
            let j = Vector5::from_iterator(e.jac[c].iter().map(|v| -v / sc));
            n += j * j.transpose();
            g += j * r;
            cost += r * r;
        }
    }
    Some((n, g, cost))
}

pub(crate) struct LmResult<const N: usize> {
    pub theta: SVector<f64, N>,
    pub normal: SMatrix<f64, N, N>,
    pub cost: f64,
    pub iterations: usize,
    pub converged: bool,
}

/// Levenberg–Marquardt (Marquardt's diagonal scaling) from `theta0` on the whitened least-squares
/// problem whose normal equations `(JᵀJ, Jᵀr, rᵀr)` `normal_equations` returns (`None` where
/// the model cannot be evaluated, e.g. an inlier behind its camera: such steps are rejected like
/// steps that increase the cost). Written by hand rather than with the `levenberg-marquardt`
/// crate because these problems are tiny (5–6 unknowns) and the cost of a step is dominated by
/// the model, which we evaluate once per step for the normal equations directly.
pub(crate) fn levenberg_marquardt_with<const N: usize>(
    normal_equations: impl Fn(&SVector<f64, N>) -> Option<(SMatrix<f64, N, N>, SVector<f64, N>, f64)>,
    theta0: SVector<f64, N>,
    max_iterations: usize,
) -> Option<LmResult<N>> {
    let mut theta = theta0;
    let (mut normal, mut grad, mut cost) = normal_equations(&theta)?;
    let mut lambda = 1e-3;
    let mut converged = false;
    let mut iterations = 0;
    while iterations < max_iterations {
        iterations += 1;
        let mut damped = normal;
        for d in 0..N {
            damped[(d, d)] += lambda * normal[(d, d)].max(1e-300);
        }
        let Some(ch) = Cholesky::new(damped) else {
            lambda *= 10.0;
            if lambda > 1e16 {
                converged = true;
                break;
            }
            continue;
        };
        let delta = ch.solve(&(-grad));
        let candidate = theta + delta;
        match normal_equations(&candidate) {
            Some((n2, g2, c2)) if c2 <= cost && c2.is_finite() => {
                let small = delta.norm() <= 1e-12 * (theta.norm() + 1e-12);
                theta = candidate;
                normal = n2;
                grad = g2;
                cost = c2;
                lambda = (lambda * 0.1).max(1e-12);
                if small || cost == 0.0 {
                    converged = true;
                    break;
                }
            }
            _ => {
                lambda *= 10.0;
                if lambda > 1e16 {
                    // No step decreases the cost any more: a minimum to machine precision.
                    converged = true;
                    break;
                }
            }
        }
    }
    Some(LmResult {
        theta,
        normal,
        cost,
        iterations,
        converged,
    })
}

/// Levenberg–Marquardt of the facing-camera model on the inliers from `theta0`.
fn levenberg_marquardt(
    pin: &Pinhole,
    sig: &[f64; 4],
    pre: &[Pre],
    inliers: &[bool],
    theta0: Vector5<f64>,
    max_iterations: usize,
) -> Option<LmResult<5>> {
    levenberg_marquardt_with(
        |t| normal_equations(pin, sig, pre, inliers, t),
        theta0,
        max_iterations,
    )
}

/// Step 3 of [`SeagraspEstimator`](super::SeagraspEstimator) for the facing-camera model:
/// Levenberg–Marquardt on the inliers of `theta0`, re-classification, repeated until the inlier
/// set is stable. The first classification is generous (4·thr) because a two-sample start
/// predicts the other boxes only roughly.
pub(super) fn refine_facing(
    pin: &Pinhole,
    cfg: &SeagraspConfig,
    pre: &[Pre],
    theta0: &Vector5<f64>,
    keep_all: bool,
) -> Result<(Vec<bool>, LmResult<5>), RangingError> {
    let n = pre.len();
    let sig = cfg.noise.as_array();
    let thr = cfg.outlier_chi2;
    let classify = |t: &Vector5<f64>, limit: f64| -> Vec<bool> {
        pre.iter().map(|s| chi2(pin, &sig, s, t) <= limit).collect()
    };
    let too_few = |inl: &[bool]| RangingError::TooFewInliers {
        inliers: count(inl),
        required: 2,
    };
    let theta0 = *theta0;
    let mut inliers = classify(&theta0, 4.0 * thr);
    if count(&inliers) < 2 {
        if !keep_all {
            return Err(too_few(&inliers));
        }
        inliers = vec![true; n];
    }
    let mut theta = theta0;
    let mut result = None;
    for _round in 0..10 {
        let lm = levenberg_marquardt(pin, &sig, pre, &inliers, theta, cfg.max_iterations)
            .ok_or_else(|| diagnose(pin, &sig, pre))?;
        theta = lm.theta;
        let next = classify(&theta, thr);
        let stable = next == inliers;
        result = Some(lm);
        if stable {
            break;
        }
        if count(&next) < 2 {
            if !keep_all {
                return Err(too_few(&next));
            }
            // Too few samples to tell which is wrong: fit them all (stable by definition).
            if inliers.iter().all(|&b| b) {
                break;
            }
            inliers = vec![true; n];
            result = None;
            continue;
        }
        inliers = next;
        result = None;
    }
    let lm = match result {
        Some(lm) => lm,
        None => levenberg_marquardt(pin, &sig, pre, &inliers, theta, cfg.max_iterations)
            .ok_or_else(|| diagnose(pin, &sig, pre))?,
    };
    Ok((inliers, lm))
}
