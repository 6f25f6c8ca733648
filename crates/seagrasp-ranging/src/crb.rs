//! Cramér–Rao lower bounds of the box measurement model.

use crate::model::{eval, NoiseModel, ObjectParams, Pinhole, Pre};
use crate::seagrasp::reciprocal_condition;
use crate::types::check_pose;
use crate::{BoxPx, RangingError};
use nalgebra::{Cholesky, Matrix3, Matrix5, Vector5};
use seagrasp_geometry::{CameraModel, Pose, Vector3};
use serde::{Deserialize, Serialize};

/// Lower bounds on the standard deviations of any unbiased estimator of the object from the
/// boxes seen at the given poses (1σ, metres).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Bounds {
    /// Bound on σ(W), metres.
    pub width_std_m: f64,
    /// Bound on σ(H), metres.
    pub height_std_m: f64,
    /// Bound on σ of the distance along the optical axis of the last pose, metres.
    pub distance_std_m: f64,
    /// Bounds on σ of the centre's base-frame coordinates, metres.
    pub position_base_std_m: Vector3,
    /// Bounds on σ of the centre's coordinates in the last pose's camera frame 8, metres.
    pub position_camera_std_m: Vector3,
    /// The inverse Fisher information of (Px, Py, Pz, W, H), m².
    pub covariance: Matrix5<f64>,
}

/// The Cramér–Rao bound of the measurement model that [`crate::SeagraspEstimator`] fits
/// (boxes `u = cx + fx·Y/X`, `v = cy + fy·Z/X`, `w = fx·W/X`, `h = fy·H/X` with independent
/// Gaussian noise of σ = `noise`), for cameras at `poses` (base frame, frame-8 axes) looking at
/// the object `truth`.
///
/// The Fisher information is `F = Σ_k J_kᵀ Σ⁻¹ J_k` with `J_k` the Jacobian of sample k's box
/// with respect to (P, W, H) at the true parameters; the bounds are the square roots of the
/// diagonal of `F⁻¹` and of `gᵀF⁻¹g` for derived quantities (`g` = gradient of the distance
/// along the last pose's optical axis, or of the camera-frame coordinates). Only the poses
/// matter; the boxes are those the model predicts.
///
/// # Errors
/// [`RangingError::InvalidCamera`], [`RangingError::InvalidConfig`] (noise),
/// [`RangingError::InvalidObject`], [`RangingError::InvalidSample`] (a non-finite pose),
/// [`RangingError::TooFewSamples`] (fewer than 2 poses), [`RangingError::ObjectBehindCamera`],
/// [`RangingError::IllConditioned`] (singular Fisher information).
pub fn cramer_rao_bound(
    camera: &CameraModel,
    poses: &[Pose],
    truth: &ObjectParams,
    noise: &NoiseModel,
) -> Result<Bounds, RangingError> {
    let pin = Pinhole::from_camera(camera)?;
    noise.validate()?;
    truth.validate()?;
    if poses.len() < 2 {
        return Err(RangingError::TooFewSamples {
            got: poses.len(),
            required: 2,
        });
    }
    let sig = noise.as_array();
    let theta: Vector5<f64> = truth.to_theta();
    let mut fisher = Matrix5::<f64>::zeros();
    let mut last_rt = Matrix3::<f64>::identity();
    for (index, pose) in poses.iter().enumerate() {
        check_pose(pose).map_err(|(field, value, reason)| RangingError::InvalidSample {
            index,
            field,
            value,
            reason,
        })?;
        let pre = Pre::new(pose, &BoxPx::new(0.0, 0.0, 1.0, 1.0));
        let e = eval(&pin, &pre, &theta).ok_or(RangingError::ObjectBehindCamera {
            index,
            depth_m: pre.depth(&theta),
        })?;
        for (c, s) in sig.iter().enumerate() {
            let j = Vector5::from_iterator(e.jac[c].iter().map(|v| v / s));
            fisher += j * j.transpose();
        }
        last_rt = pre.rt;
    }
    let rcond = reciprocal_condition(&fisher);
    if rcond < 1e-14 {
        return Err(RangingError::IllConditioned {
            reciprocal_condition: rcond,
        });
    }
    let covariance = Cholesky::new(fisher)
        .ok_or(RangingError::IllConditioned {
            reciprocal_condition: rcond,
        })?
        .inverse();
    let std = |i: usize| covariance[(i, i)].max(0.0).sqrt();
    let cov_p: Matrix3<f64> = covariance.fixed_view::<3, 3>(0, 0).into_owned();
    let cov_cam = last_rt * cov_p * last_rt.transpose();
    let cam_std = cov_cam.diagonal().map(|v| v.max(0.0).sqrt());
    Ok(Bounds {
        width_std_m: std(3),
        height_std_m: std(4),
        distance_std_m: cam_std.x,
        position_base_std_m: Vector3::new(std(0), std(1), std(2)),
        position_camera_std_m: cam_std,
        covariance,
    })
}
