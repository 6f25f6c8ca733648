//! Steps 1–3 of [`SeagraspEstimator`](super::SeagraspEstimator) up to the refinement:
//! observability checks, the linear least-squares start and the two-sample hypotheses the
//! robust (MSAC) start scores.

use super::{is_positive, SeagraspConfig};
use crate::model::{Pinhole, Pre};
use crate::RangingError;
use nalgebra::{Cholesky, Matrix5, Vector5};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use seagrasp_geometry::Vector3;

/// Checks that at least two camera positions are `min_baseline_m` apart.
pub(crate) fn check_baseline(pre: &[Pre], min_baseline_m: f64) -> Result<(), RangingError> {
    let p0 = pre.first().map(|s| s.p).unwrap_or_else(Vector3::zeros);
    let max_baseline_m = pre.iter().map(|s| (s.p - p0).norm()).fold(0.0, f64::max);
    if max_baseline_m < min_baseline_m {
        return Err(RangingError::NoDistinctPositions {
            max_baseline_m,
            threshold_m: min_baseline_m,
        });
    }
    Ok(())
}

/// Base-frame direction of the ray through the box centre of `s`.
fn ray(pin: &Pinhole, s: &Pre) -> Vector3 {
    let local = Vector3::new(
        1.0,
        (s.meas[0] - pin.cx) / pin.fx,
        (s.meas[1] - pin.cy) / pin.fy,
    );
    (s.rt.transpose() * local).normalize()
}

/// Depth needs triangulation (non-parallel rays) or a scale cue (a size change).
pub(super) fn check_depth_cue(
    pin: &Pinhole,
    cfg: &SeagraspConfig,
    pre: &[Pre],
) -> Result<(), RangingError> {
    let Some(first) = pre.first() else {
        return Ok(());
    };
    let d0 = ray(pin, first);
    let mut max_angle = 0.0_f64;
    let mut max_size = 0.0_f64;
    for s in pre {
        let d = ray(pin, s);
        max_angle = max_angle.max(d0.cross(&d).norm().atan2(d0.dot(&d)));
        let dw = (s.meas[2] / first.meas[2]).ln().abs();
        let dh = (s.meas[3] / first.meas[3]).ln().abs();
        max_size = max_size.max(dw).max(dh);
    }
    if max_angle < cfg.min_ray_angle_rad && max_size < cfg.min_relative_size_change {
        return Err(RangingError::DepthUnobservable {
            max_ray_angle_rad: max_angle,
            max_relative_size_change: max_size,
        });
    }
    Ok(())
}

/// Linear least squares for θ = (P, W, H) on the samples `idx`, reweighted once by the depths.
///
/// Multiplying the model by the depth X = aᵀ(P − p) makes every measurement linear in θ:
/// `(b − ū·a)ᵀP = (b − ū·a)ᵀp` (ū = (u − cx)/fx), `(c − v̄·a)ᵀP = (c − v̄·a)ᵀp`,
/// `w·aᵀP − fx·W = w·aᵀp`, `h·aᵀP − fy·H = h·aᵀp`. Their residuals are the pixel residuals
/// times X/fx, X/fy, X, X, so rows are weighted by fx/(σX), fy/(σX), 1/(σX), 1/(σX), with X = 1
/// in the first pass and the first pass's depths in the second.
pub(super) fn linear_solve(
    pin: &Pinhole,
    sig: &[f64; 4],
    pre: &[Pre],
    idx: &[usize],
) -> Option<Vector5<f64>> {
    let mut theta: Option<Vector5<f64>> = None;
    for _pass in 0..2 {
        let mut n = Matrix5::<f64>::zeros();
        let mut g = Vector5::<f64>::zeros();
        for &k in idx {
            let s = &pre[k];
            let depth = theta.map_or(1.0, |t| s.depth(&t));
            let depth = if depth.is_finite() && depth > 1e-6 {
                depth
            } else {
                1.0
            };
            let a = s.rt.row(0).transpose();
            let b = s.rt.row(1).transpose();
            let c = s.rt.row(2).transpose();
            let ub = (s.meas[0] - pin.cx) / pin.fx;
            let vb = (s.meas[1] - pin.cy) / pin.fy;
            let gu = b - a * ub;
            let gv = c - a * vb;
            let rows: [(Vector5<f64>, f64, f64); 4] = [
                (
                    Vector5::new(gu.x, gu.y, gu.z, 0.0, 0.0),
                    gu.dot(&s.p),
                    pin.fx / (sig[0] * depth),
                ),
                (
                    Vector5::new(gv.x, gv.y, gv.z, 0.0, 0.0),
                    gv.dot(&s.p),
                    pin.fy / (sig[1] * depth),
                ),
                (
                    Vector5::new(
                        s.meas[2] * a.x,
                        s.meas[2] * a.y,
                        s.meas[2] * a.z,
                        -pin.fx,
                        0.0,
                    ),
                    s.meas[2] * a.dot(&s.p),
                    1.0 / (sig[2] * depth),
                ),
                (
                    Vector5::new(
                        s.meas[3] * a.x,
                        s.meas[3] * a.y,
                        s.meas[3] * a.z,
                        0.0,
                        -pin.fy,
                    ),
                    s.meas[3] * a.dot(&s.p),
                    1.0 / (sig[3] * depth),
                ),
            ];
            for (row, rhs, wt) in rows {
                let w2 = wt * wt;
                n += row * row.transpose() * w2;
                g += row * (rhs * w2);
            }
        }
        let solved = Cholesky::new(n)?.solve(&g);
        if !solved.iter().all(|v| v.is_finite()) {
            return None;
        }
        theta = Some(solved);
    }
    theta
}

/// Pairs (i, j) for the two-sample hypotheses.
pub(super) fn hypothesis_pairs(n: usize, max: usize, seed: u64) -> Vec<(usize, usize)> {
    let total = n * (n - 1) / 2;
    if total <= max {
        let mut v = Vec::with_capacity(total);
        for i in 0..n {
            for j in i + 1..n {
                v.push((i, j));
            }
        }
        return v;
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..max)
        .map(|_| {
            let i = rng.random_range(0..n);
            let j = (i + 1 + rng.random_range(0..n - 1)) % n;
            (i.min(j), i.max(j))
        })
        .collect()
}

/// Error explaining why no starting point was found.
pub(super) fn diagnose(pin: &Pinhole, sig: &[f64; 4], pre: &[Pre]) -> RangingError {
    let all: Vec<usize> = (0..pre.len()).collect();
    match linear_solve(pin, sig, pre, &all) {
        None => RangingError::IllConditioned {
            reciprocal_condition: 0.0,
        },
        Some(t) if !(t[3] > 0.0 && t[4] > 0.0) => RangingError::NonPhysicalEstimate {
            width_m: t[3],
            height_m: t[4],
        },
        Some(t) => match pre
            .iter()
            .enumerate()
            .find(|(_, s)| !is_positive(s.depth(&t)))
        {
            Some((index, s)) => RangingError::ObjectBehindCamera {
                index,
                depth_m: s.depth(&t),
            },
            None => RangingError::IllConditioned {
                reciprocal_condition: 0.0,
            },
        },
    }
}
