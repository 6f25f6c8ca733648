//! Step 5 of [`SeagraspEstimator`](super::SeagraspEstimator): conditioning, residuals and the
//! estimate assembled from θ = (P, W, H) and its covariance, with the standard deviations
//! derived from it.

use super::{count, Footprint, Measured, ObjectModel, SeagraspEstimate};
use crate::model::Pre;
use nalgebra::{Matrix3, Matrix5, SMatrix, Vector5};
use seagrasp_geometry::{Point3, Vector3};

/// Reciprocal condition number of the information matrix scaled to unit diagonal.
pub(crate) fn reciprocal_condition<const N: usize>(n: &SMatrix<f64, N, N>) -> f64 {
    let d = n.diagonal();
    if !d.iter().all(|v| v.is_finite() && *v > 0.0) {
        return 0.0;
    }
    let s = d.map(|v| 1.0 / v.sqrt());
    // Dynamic storage: nalgebra's symmetric eigen-decomposition is not available for a generic
    // const dimension.
    let scaled = nalgebra::DMatrix::<f64>::from_fn(N, N, |i, j| n[(i, j)] * s[i] * s[j]);
    let eig = scaled.symmetric_eigenvalues();
    let (lo, hi) = eig.iter().fold((f64::INFINITY, 0.0_f64), |(lo, hi), &v| {
        (lo.min(v), hi.max(v))
    });
    if hi > 0.0 && lo.is_finite() {
        (lo / hi).max(0.0)
    } else {
        0.0
    }
}

/// Root-mean-square box residual (u, v, w, h pooled) of the inliers under `predict`, pixels.
pub(super) fn rms_px(
    pre: &[Pre],
    inliers: &[bool],
    predict: impl Fn(&Pre) -> Option<[f64; 4]>,
) -> f64 {
    let mut ss = 0.0;
    let mut m = 0usize;
    for (s, _) in pre.iter().zip(inliers).filter(|(_, &b)| b) {
        if let Some(pred) = predict(s) {
            ss += (0..4).map(|c| (s.meas[c] - pred[c]).powi(2)).sum::<f64>();
        }
        m += 4;
    }
    (ss / m.max(1) as f64).sqrt()
}

/// What a fit reports besides its parameters and covariance.
pub(super) struct FitSummary {
    pub(super) inliers: Vec<bool>,
    pub(super) rms_residual_px: f64,
    pub(super) variance_factor: f64,
    pub(super) iterations: usize,
    pub(super) converged: bool,
    pub(super) sample_index: usize,
}

/// The estimate from θ = (P, W, H) and its covariance (either model), the distance and camera-
/// frame position taken in the latest sample `last`.
pub(super) fn assemble(
    last: &Pre,
    theta: &Vector5<f64>,
    covariance: Matrix5<f64>,
    fit: FitSummary,
    object_model: ObjectModel,
    footprint: Option<Footprint>,
) -> SeagraspEstimate {
    let std = |i: usize| covariance[(i, i)].max(0.0).sqrt();
    let cov_p: Matrix3<f64> = covariance.fixed_view::<3, 3>(0, 0).into_owned();
    let rt = last.rt;
    let centre = Vector3::new(theta[0], theta[1], theta[2]);
    let position_camera_m = rt * (centre - last.p);
    let cov_cam = rt * cov_p * rt.transpose();
    SeagraspEstimate {
        width_m: Measured {
            value: theta[3],
            std: std(3),
        },
        height_m: Measured {
            value: theta[4],
            std: std(4),
        },
        distance_m: Measured {
            value: position_camera_m.x,
            std: cov_cam[(0, 0)].max(0.0).sqrt(),
        },
        position_base_m: Point3::from(centre),
        position_base_std_m: Vector3::new(std(0), std(1), std(2)),
        position_camera_m,
        position_camera_std_m: cov_cam.diagonal().map(|v| v.max(0.0).sqrt()),
        covariance,
        n_inliers: count(&fit.inliers),
        inliers: fit.inliers,
        rms_residual_px: fit.rms_residual_px,
        variance_factor: fit.variance_factor,
        iterations: fit.iterations,
        converged: fit.converged,
        sample_index: fit.sample_index,
        object_model,
        footprint,
    }
}
