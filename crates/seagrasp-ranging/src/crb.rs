//! Cramér–Rao lower bounds of the box measurement model.

use crate::model::{eval, NoiseModel, ObjectParams, Pinhole, Pre};
use crate::plane::{eval_plane, plane_derived, PlaneBasis, Theta6};
use crate::seagrasp::reciprocal_condition;
use crate::types::check_pose;
use crate::{BoxPx, RangingError};
use nalgebra::{Cholesky, Matrix3, Matrix5, SMatrix, Vector5};
use seagrasp_geometry::{CameraModel, Point3, Pose, Vector3};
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
    let pres = checked_poses(poses)?;
    let sig = noise.as_array();
    let theta: Vector5<f64> = truth.to_theta();
    let mut fisher = Matrix5::<f64>::zeros();
    let mut last_rt = Matrix3::<f64>::identity();
    for (index, pre) in pres.iter().enumerate() {
        let e = eval(&pin, pre, &theta).ok_or(RangingError::ObjectBehindCamera {
            index,
            depth_m: pre.depth(&theta),
        })?;
        for (c, s) in sig.iter().enumerate() {
            let j = Vector5::from_iterator(e.jac[c].iter().map(|v| v / s));
            fisher += j * j.transpose();
        }
        last_rt = pre.rt;
    }
    Ok(bounds_from(invert_fisher(fisher)?, &last_rt))
}

/// The poses of a bound, checked (at least two, all finite) and prepared for evaluation.
fn checked_poses(poses: &[Pose]) -> Result<Vec<Pre>, RangingError> {
    if poses.len() < 2 {
        return Err(RangingError::TooFewSamples {
            got: poses.len(),
            required: 2,
        });
    }
    poses
        .iter()
        .enumerate()
        .map(|(index, pose)| {
            check_pose(pose).map_err(|(field, value, reason)| RangingError::InvalidSample {
                index,
                field,
                value,
                reason,
            })?;
            Ok(Pre::new(pose, &BoxPx::new(0.0, 0.0, 1.0, 1.0)))
        })
        .collect()
}

/// `F⁻¹`, or [`RangingError::IllConditioned`] for a (numerically) singular `F`.
fn invert_fisher<const N: usize>(
    fisher: SMatrix<f64, N, N>,
) -> Result<SMatrix<f64, N, N>, RangingError> {
    let rcond = reciprocal_condition(&fisher);
    let singular = RangingError::IllConditioned {
        reciprocal_condition: rcond,
    };
    if rcond < 1e-14 {
        return Err(singular);
    }
    Ok(Cholesky::new(fisher).ok_or(singular)?.inverse())
}

/// The bounds from the covariance of (P, W, H), in the frame `last_rt` (Rᵀ of the last pose).
fn bounds_from(covariance: Matrix5<f64>, last_rt: &Matrix3<f64>) -> Bounds {
    let std = |i: usize| covariance[(i, i)].max(0.0).sqrt();
    let cov_p: Matrix3<f64> = covariance.fixed_view::<3, 3>(0, 0).into_owned();
    let cov_cam = last_rt * cov_p * last_rt.transpose();
    let cam_std = cov_cam.diagonal().map(|v| v.max(0.0).sqrt());
    Bounds {
        width_std_m: std(3),
        height_std_m: std(4),
        distance_std_m: cam_std.x,
        position_base_std_m: Vector3::new(std(0), std(1), std(2)),
        position_camera_std_m: cam_std,
        covariance,
    }
}

/// A flat elliptical object lying on a plane: the truth of [`crate::ObjectModel::OnPlane`] for [`cramer_rao_bound_on_plane`] and [`predict_box_on_plane`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PlaneObject {
    /// Centre of the ellipse, base frame, metres.
    pub center_base_m: Point3,
    /// Full length of the axis along `long_axis_base`, metres.
    pub length_m: f64,
    /// Full length of the other axis, metres.
    pub width_m: f64,
    /// Direction of the `length_m` axis, base frame (projected onto the plane; need not be unit).
    pub long_axis_base: Vector3,
    /// Normal of the plane, base frame (need not be unit).
    pub up_base: Vector3,
}

impl PlaneObject {
    /// θ = (P, A, B, ψ) in the plane basis of `pre`; errors for bad fields.
    fn theta(&self, pre: &[Pre]) -> Result<(PlaneBasis, Theta6), RangingError> {
        let bad = |field, value, reason| RangingError::InvalidObject {
            field,
            value,
            reason,
        };
        if let Some(v) = self.center_base_m.coords.iter().find(|v| !v.is_finite()) {
            return Err(bad("center_base_m", *v, "centre must be finite"));
        }
        for (field, value) in [("length_m", self.length_m), ("width_m", self.width_m)] {
            if !(value.is_finite() && value > 0.0) {
                return Err(bad(field, value, "size must be finite and positive"));
            }
        }
        let basis = PlaneBasis::from_cameras(self.up_base, pre).ok_or(bad(
            "up_base",
            self.up_base.norm(),
            "the plane normal must be a finite non-zero vector (its norm is given)",
        ))?;
        let axis = self.long_axis_base - basis.up * basis.up.dot(&self.long_axis_base);
        let (c, s) = (axis.dot(&basis.e1), axis.dot(&basis.e2));
        if !(c.is_finite() && s.is_finite() && c.hypot(s) > 1e-12) {
            return Err(bad(
                "long_axis_base",
                c.hypot(s),
                "the long axis must have a finite non-zero component in the plane",
            ));
        }
        let c3 = self.center_base_m;
        Ok((
            basis,
            Theta6::new(c3.x, c3.y, c3.z, self.length_m, self.width_m, s.atan2(c)),
        ))
    }
}

/// The box the plane model predicts for `object` seen from `base_from_camera` (exact: the
/// bounding box of the ellipse's image, from its dual conic; module docs of `plane`).
///
/// # Errors
/// [`RangingError::InvalidCamera`], [`RangingError::InvalidObject`],
/// [`RangingError::BehindCamera`] if part of the ellipse is not in front of the camera (the
/// depth of its centre is given).
pub fn predict_box_on_plane(
    camera: &CameraModel,
    base_from_camera: &Pose,
    object: &PlaneObject,
) -> Result<BoxPx, RangingError> {
    let pin = Pinhole::from_camera(camera)?;
    let pre = Pre::new(base_from_camera, &BoxPx::new(0.0, 0.0, 1.0, 1.0));
    let (basis, theta) = object.theta(std::slice::from_ref(&pre))?;
    match eval_plane(&pin, &pre, &basis, &theta) {
        Some(e) => Ok(BoxPx::new(e.pred[0], e.pred[1], e.pred[2], e.pred[3])),
        None => Err(RangingError::BehindCamera {
            depth_m: pre.centre_depth(&theta),
        }),
    }
}

/// The Cramér–Rao bound of the plane model ([`crate::ObjectModel::OnPlane`]) for cameras at
/// `poses` looking at `truth`: as [`cramer_rao_bound`], with the Fisher information of the six
/// unknowns (P, A, B, ψ). `width_std_m` and `height_std_m` bound the footprint's extents along
/// the last image's column and row directions on the plane (the estimate's `width_m`,
/// `height_m`); `covariance` is that of (P, those extents).
///
/// # Errors
/// As [`cramer_rao_bound`]; [`RangingError::IllConditioned`] also when the heading is not
/// observable (a round footprint, or a camera looking straight down).
pub fn cramer_rao_bound_on_plane(
    camera: &CameraModel,
    poses: &[Pose],
    truth: &PlaneObject,
    noise: &NoiseModel,
) -> Result<Bounds, RangingError> {
    let pin = Pinhole::from_camera(camera)?;
    noise.validate()?;
    let pre = checked_poses(poses)?;
    let (basis, theta) = truth.theta(&pre)?;
    let sig = noise.as_array();
    let mut fisher = SMatrix::<f64, 6, 6>::zeros();
    for (index, s) in pre.iter().enumerate() {
        let e = eval_plane(&pin, s, &basis, &theta).ok_or(RangingError::ObjectBehindCamera {
            index,
            depth_m: s.centre_depth(&theta),
        })?;
        for (c, sc) in sig.iter().enumerate() {
            let j = Theta6::from_iterator(e.jac[c].iter().map(|v| v / sc));
            fisher += j * j.transpose();
        }
    }
    let cov6 = invert_fisher(fisher)?;
    let last = pre[pre.len() - 1];
    let (_, g) = plane_derived(&basis, &theta, &last);
    Ok(bounds_from(g * cov6 * g.transpose(), &last.rt))
}
