//! The [`ObjectModel::OnPlane`](super::ObjectModel::OnPlane) refinement: a flat ellipse on a
//! plane of known normal fitted from the facing-camera solution, with its own outlier
//! re-classification, covariance and footprint.

use super::covariance::{assemble, reciprocal_condition, rms_px, FitSummary};
use super::lm::{levenberg_marquardt_with, LmResult};
use super::{count, is_positive, Footprint, Measured, SeagraspConfig, SeagraspEstimate};
use crate::model::{Pinhole, Pre};
use crate::plane::{
    eval_plane, plane_chi2, plane_derived, plane_normal_equations, PlaneBasis, Theta6,
};
use nalgebra::{Cholesky, Matrix5, SMatrix, Vector5};
use seagrasp_geometry::Vector3;

/// The plane-model refinement of [`ObjectModel::OnPlane`](super::ObjectModel::OnPlane) from the
/// facing-camera solution `theta5` and its inliers.
///
/// The axis lengths are fitted as logarithms, so they stay positive, and a one-sided penalty
/// keeps the footprint no thinner than [`MIN_FOOTPRINT_ASPECT`] (a noisy fit of a thin object
/// otherwise runs to a line segment, where the box no longer depends on the short axis). The
/// cost has local minima in the heading ψ: after a fit from ψ = 0 (where the facing-camera
/// width and height are the extents across and along the view), seven more headings kπ/8 are
/// tried, each started with the axis lengths that reproduce those two extents, by a short fit
/// (30 iterations); the best is refined to convergence. Then the samples are re-classified by their χ² under the plane
/// model until the inlier set is stable. `None` (the caller falls back to the facing-camera
/// fit) if no fit can be made or it is ill-conditioned.
pub(super) fn plane_fit(
    pin: &Pinhole,
    cfg: &SeagraspConfig,
    pre: &[Pre],
    inliers: &[bool],
    theta5: &Vector5<f64>,
    up: Vector3,
    keep_all: bool,
) -> Option<SeagraspEstimate> {
    let sig = cfg.noise.as_array();
    let basis = PlaneBasis::from_cameras(up, pre)?;
    let lm = |inl: &[bool], t0: Theta6, iterations: usize| {
        levenberg_marquardt_with(
            |tl| {
                let t = from_log_axes(tl);
                let (n, g, c) = plane_normal_equations(pin, &sig, pre, inl, &basis, &t)?;
                // Chain rule: ∂/∂ln A = A·∂/∂A.
                let d = Theta6::new(1.0, 1.0, 1.0, t[3], t[4], 1.0);
                let mut n = SMatrix::<f64, 6, 6>::from_fn(|i, j| n[(i, j)] * d[i] * d[j]);
                let mut g = g.component_mul(&d);
                let mut c = c;
                // The aspect wall: r = (ln(B/A) − ln ρ_min)/w where B/A < ρ_min (and the same
                // with A and B swapped), zero elsewhere.
                for sign in [1.0, -1.0] {
                    let r = (sign * (tl[4] - tl[3]) - MIN_FOOTPRINT_ASPECT.ln()) / ASPECT_WALL;
                    if r < 0.0 {
                        let mut j = Theta6::zeros();
                        j[3] = -sign / ASPECT_WALL;
                        j[4] = sign / ASPECT_WALL;
                        n += j * j.transpose();
                        g += j * r;
                        c += r * r;
                    }
                }
                Some((n, g, c))
            },
            t0,
            iterations,
        )
    };
    // A start in the fitted parametrisation (axes floored at 0.1 mm before the logarithm).
    let log_start = |p: &[f64], a: f64, b: f64, psi: f64| {
        Theta6::new(p[0], p[1], p[2], a.max(1e-4).ln(), b.max(1e-4).ln(), psi)
    };
    // From the facing-camera inliers, and from all samples: the facing model can reject good
    // samples of an oblique footprint that the plane model explains. The result with the lower
    // MSAC score over all samples (χ² truncated at the outlier threshold) wins.
    let fit_from = |inl: Vec<bool>| -> Option<(LmResult<6>, Vec<bool>)> {
        let mut inl = inl;
        let first = lm(
            &inl,
            log_start(theta5.as_slice(), theta5[3].abs(), theta5[4].abs(), 0.0),
            cfg.max_iterations,
        )?;
        let (across, along) = (first.theta[3].exp(), first.theta[4].exp());
        let centre = [first.theta[0], first.theta[1], first.theta[2]];
        let mut best = first;
        let mut best_start: Option<LmResult<6>> = None;
        for k in 1..8 {
            let psi0 = f64::from(k) * std::f64::consts::FRAC_PI_8;
            // Axis lengths whose extents across and along the view are `across` and `along`:
            // across² = A²c² + B²s², along² = A²s² + B²c², solved for A², B² (clamped).
            let (s, c) = psi0.sin_cos();
            let (c2, s2) = (c * c, s * s);
            let det = c2 - s2;
            let floor = (0.1 * across.max(along)).powi(2);
            let (a2, b2) = if det.abs() > 0.2 {
                (
                    ((across * across * c2 - along * along * s2) / det).max(floor),
                    ((along * along * c2 - across * across * s2) / det).max(floor),
                )
            } else {
                let m = (across * across + along * along) / 2.0;
                (m, floor.max(m * 0.1))
            };
            if let Some(r) = lm(&inl, log_start(&centre, a2.sqrt(), b2.sqrt(), psi0), 30) {
                if best_start.as_ref().is_none_or(|b| r.cost < b.cost) {
                    best_start = Some(r);
                }
            }
        }
        if let Some(start) = best_start {
            if start.cost < best.cost {
                if let Some(r) = lm(&inl, start.theta, cfg.max_iterations) {
                    if r.cost < best.cost {
                        best = r;
                    }
                }
            }
        }
        for _round in 0..5 {
            let theta = from_log_axes(&best.theta);
            let next: Vec<bool> = pre
                .iter()
                .map(|s| plane_chi2(pin, &sig, s, &basis, &theta) <= cfg.outlier_chi2)
                .collect();
            if next == inl {
                break;
            }
            let next = if count(&next) >= 2 {
                next
            } else if keep_all {
                vec![true; pre.len()]
            } else {
                break;
            };
            if next == inl {
                break;
            }
            inl = next;
            best = lm(&inl, best.theta, cfg.max_iterations)?;
        }
        Some((best, inl))
    };
    let mut candidates = vec![fit_from(inliers.to_vec())];
    if inliers.iter().any(|&b| !b) {
        candidates.push(fit_from(vec![true; pre.len()]));
    }
    let msac = |r: &LmResult<6>| -> f64 {
        let theta = from_log_axes(&r.theta);
        pre.iter()
            .map(|s| plane_chi2(pin, &sig, s, &basis, &theta).min(cfg.outlier_chi2))
            .sum()
    };
    let (best, inl) = candidates
        .into_iter()
        .flatten()
        .min_by(|(a, _), (b, _)| msac(a).total_cmp(&msac(b)))?;
    // Back to (P, A, B, ψ), with the normal equations of that parametrisation.
    let theta = from_log_axes(&best.theta);
    let (normal, _, cost) = plane_normal_equations(pin, &sig, pre, &inl, &basis, &theta)?;
    let result = LmResult {
        theta,
        normal,
        cost,
        iterations: best.iterations,
        converged: best.converged,
    };
    plane_estimate(pin, cfg, pre, &basis, inl, result)
}

/// The thinnest footprint the plane model represents, short axis over long axis. Without it a
/// noisy fit of a thin object can run to a line segment (the short axis to zero), which the
/// boxes barely distinguish from a thin ellipse; 1:10 is thinner than any fish or skeleton
/// seen from above.
const MIN_FOOTPRINT_ASPECT: f64 = 0.1;

/// Stiffness of the aspect wall: a footprint 5 % (in ln) thinner than the minimum costs as much
/// as a 1σ box residual.
const ASPECT_WALL: f64 = 0.05;

/// (P, ln A, ln B, ψ) → (P, A, B, ψ).
fn from_log_axes(t: &Theta6) -> Theta6 {
    Theta6::new(t[0], t[1], t[2], t[3].exp(), t[4].exp(), t[5])
}

/// Builds the estimate of a plane fit (covariance, extents along the latest image axes,
/// footprint); `None` if it is not physical or ill-conditioned.
fn plane_estimate(
    pin: &Pinhole,
    cfg: &SeagraspConfig,
    pre: &[Pre],
    basis: &PlaneBasis,
    inliers: Vec<bool>,
    lm: LmResult<6>,
) -> Option<SeagraspEstimate> {
    // The axes are positive by construction (fitted as logarithms); they can still overflow.
    let theta = lm.theta;
    if !(theta.iter().all(|v| v.is_finite()) && theta[3] > 0.0 && theta[4] > 0.0) {
        return None;
    }
    let last = pre.len().checked_sub(1)?;
    let depth_last = pre[last].centre_depth(&theta);
    if !is_positive(depth_last) {
        return None;
    }
    // The heading is unobservable for a round footprint, and a thin footprint's short axis
    // can run to zero (the fit reaches the boundary of the model): give their information a
    // floor, as weak priors (heading σ = π/2; each axis σ = its own length, i.e. ln A ± 1), so
    // that the covariance of the other parameters stays defined.
    let mut normal = lm.normal;
    normal[(3, 3)] += 1.0 / (theta[3] * theta[3]);
    normal[(4, 4)] += 1.0 / (theta[4] * theta[4]);
    normal[(5, 5)] += 1.0 / std::f64::consts::FRAC_PI_2.powi(2);
    let rcond = reciprocal_condition(&normal);
    if rcond < 1.0 / cfg.max_condition_number {
        return None;
    }
    let n_inliers = count(&inliers);
    let m = 4 * n_inliers;
    let variance_factor = if m > 6 {
        lm.cost / (m as f64 - 6.0)
    } else {
        1.0
    };
    let inverse = Cholesky::new(normal)?.inverse();
    let cov6 = if cfg.scale_covariance {
        inverse * variance_factor
    } else {
        inverse
    };
    // (P, extents along the latest image's column and row axes on the plane) and their
    // covariance.
    let (theta5, g) = plane_derived(basis, &theta, &pre[last]);
    let covariance: Matrix5<f64> = g * cov6 * g.transpose();
    let std6 = |i: usize| cov6[(i, i)].max(0.0).sqrt();
    let rms_residual_px = rms_px(pre, &inliers, |s| {
        eval_plane(pin, s, basis, &theta).map(|e| e.pred)
    });
    let (d1, d2) = basis.axes(theta[5]);
    let (length, width_fp, axis) = if theta[3] >= theta[4] {
        ((theta[3], std6(3)), (theta[4], std6(4)), d1)
    } else {
        ((theta[4], std6(4)), (theta[3], std6(3)), d2)
    };
    let footprint = Footprint {
        length_m: Measured {
            value: length.0,
            std: length.1,
        },
        width_m: Measured {
            value: width_fp.0,
            std: width_fp.1,
        },
        long_axis_base: axis,
        heading_std_rad: std6(5),
    };
    Some(assemble(
        &pre[last],
        &theta5,
        covariance,
        FitSummary {
            inliers,
            rms_residual_px,
            variance_factor,
            iterations: lm.iterations,
            converged: lm.converged,
            sample_index: last,
        },
        cfg.object_model,
        Some(footprint),
    ))
}
