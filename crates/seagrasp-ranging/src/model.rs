//! The measurement model shared by the estimators and the Cramér–Rao bound.
//!
//! An object with centre `P` (base frame), width `W` and height `H`, seen by a camera with pose
//! `base_from_camera = (R, p)`, has camera-frame-8 coordinates `(X, Y, Z) = Rᵀ(P − p)` and gives
//! the box
//!
//! ```text
//! u = cx + fx·Y/X,   v = cy + fy·Z/X,   w = fx·W/X,   h = fy·H/X.
//! ```

use crate::{BoxPx, RangingError};
use nalgebra::{Matrix3, Vector5};
use seagrasp_geometry::{CameraModel, Point3, Pose, Vector3};
use serde::{Deserialize, Serialize};

/// Smallest depth (metres) at which the model is evaluated; closer or behind is "behind".
pub(crate) const MIN_DEPTH_M: f64 = 1e-9;

/// The pinhole part of a camera model (the estimators assume undistorted boxes).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Pinhole {
    pub fx: f64,
    pub fy: f64,
    pub cx: f64,
    pub cy: f64,
}

impl Pinhole {
    /// Validates `camera` and takes its intrinsics.
    pub fn from_camera(camera: &CameraModel) -> Result<Self, RangingError> {
        camera
            .validate()
            .map_err(|source| RangingError::InvalidCamera { source })?;
        let k = &camera.intrinsics;
        Ok(Self {
            fx: k.fx_px,
            fy: k.fy_px,
            cx: k.cx_px,
            cy: k.cy_px,
        })
    }
}

/// Standard deviations of the box measurements, pixels: the noise model of
/// [`crate::SeagraspEstimator`] and [`crate::cramer_rao_bound`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NoiseModel {
    /// σ of the centre column u, pixels.
    pub u_px: f64,
    /// σ of the centre row v, pixels.
    pub v_px: f64,
    /// σ of the width w, pixels.
    pub w_px: f64,
    /// σ of the height h, pixels.
    pub h_px: f64,
}

impl Default for NoiseModel {
    /// 1 px on every component.
    fn default() -> Self {
        Self::isotropic(1.0)
    }
}

impl NoiseModel {
    /// The same σ (pixels) on u, v, w and h.
    pub fn isotropic(sigma_px: f64) -> Self {
        Self {
            u_px: sigma_px,
            v_px: sigma_px,
            w_px: sigma_px,
            h_px: sigma_px,
        }
    }

    /// Checks that every σ is finite and positive.
    ///
    /// # Errors
    /// [`RangingError::InvalidConfig`] naming the first bad σ.
    pub fn validate(&self) -> Result<(), RangingError> {
        for (name, value) in [
            ("noise.u_px", self.u_px),
            ("noise.v_px", self.v_px),
            ("noise.w_px", self.w_px),
            ("noise.h_px", self.h_px),
        ] {
            if !(value.is_finite() && value > 0.0) {
                return Err(RangingError::InvalidConfig {
                    name,
                    value,
                    reason: "noise standard deviation must be finite and positive",
                });
            }
        }
        Ok(())
    }

    pub(crate) fn as_array(&self) -> [f64; 4] {
        [self.u_px, self.v_px, self.w_px, self.h_px]
    }
}

/// An object as the estimators see it: a box-shaped object of width `width_m` (along the
/// camera's y axis, image columns) and height `height_m` (along z, image rows) facing the camera,
/// with its centre at `center_base_m` in the arm's base frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObjectParams {
    /// Object centre in the base frame, metres.
    pub center_base_m: Point3,
    /// Width, metres.
    pub width_m: f64,
    /// Height, metres.
    pub height_m: f64,
}

impl ObjectParams {
    /// Checks that the centre is finite and the size finite and positive.
    ///
    /// # Errors
    /// [`RangingError::InvalidObject`] naming the first bad field.
    pub fn validate(&self) -> Result<(), RangingError> {
        if let Some(v) = self.center_base_m.coords.iter().find(|v| !v.is_finite()) {
            return Err(RangingError::InvalidObject {
                field: "center_base_m",
                value: *v,
                reason: "centre must be finite",
            });
        }
        for (field, value) in [("width_m", self.width_m), ("height_m", self.height_m)] {
            if !(value.is_finite() && value > 0.0) {
                return Err(RangingError::InvalidObject {
                    field,
                    value,
                    reason: "size must be finite and positive",
                });
            }
        }
        Ok(())
    }

    pub(crate) fn to_theta(self) -> Vector5<f64> {
        let c = self.center_base_m;
        Vector5::new(c.x, c.y, c.z, self.width_m, self.height_m)
    }
}

/// The box the measurement model predicts for `object` seen from `base_from_camera` (module
/// docs of the crate: `u = cx + fx·Y/X`, `v = cy + fy·Z/X`, `w = fx·W/X`, `h = fy·H/X`, the
/// pinhole form of paper 1's Eq. (1)).
///
/// # Errors
/// [`RangingError::InvalidCamera`], [`RangingError::InvalidObject`],
/// [`RangingError::BehindCamera`] if the centre's depth is not positive.
pub fn predict_box(
    camera: &CameraModel,
    base_from_camera: &Pose,
    object: &ObjectParams,
) -> Result<BoxPx, RangingError> {
    let pin = Pinhole::from_camera(camera)?;
    object.validate()?;
    let pre = Pre::new(base_from_camera, &BoxPx::new(0.0, 0.0, 1.0, 1.0));
    match eval(&pin, &pre, &object.to_theta()) {
        Some(e) => Ok(BoxPx::new(e.pred[0], e.pred[1], e.pred[2], e.pred[3])),
        None => Err(RangingError::BehindCamera {
            depth_m: pre.depth(&object.to_theta()),
        }),
    }
}

/// A sample prepared for fast evaluation: camera position, `Rᵀ` (rows = the camera's x, y, z axes
/// in the base frame) and the measurements `[u, v, w, h]`.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Pre {
    pub p: Vector3,
    pub rt: Matrix3<f64>,
    pub meas: [f64; 4],
}

impl Pre {
    pub fn new(pose: &Pose, b: &BoxPx) -> Self {
        Self {
            p: pose.translation.vector,
            rt: pose.rotation.to_rotation_matrix().matrix().transpose(),
            meas: [b.u_px, b.v_px, b.w_px, b.h_px],
        }
    }

    /// The camera's optical axis (frame-8 x) in the base frame.
    pub fn axis(&self) -> Vector3 {
        self.rt.row(0).transpose()
    }

    /// Depth of `theta`'s centre along this camera's optical axis.
    pub fn depth(&self, theta: &Vector5<f64>) -> f64 {
        let pc = Vector3::new(theta[0], theta[1], theta[2]);
        self.axis().dot(&(pc - self.p))
    }

    /// Depth of the centre (the first three components of `theta`) along this camera's axis.
    pub fn centre_depth<const N: usize>(&self, theta: &nalgebra::SVector<f64, N>) -> f64 {
        let pc = Vector3::new(theta[0], theta[1], theta[2]);
        self.axis().dot(&(pc - self.p))
    }

    pub fn from_sample(s: &crate::Sample) -> Self {
        Self::new(&s.base_from_camera, &s.box_px)
    }
}

/// The model's prediction `[u, v, w, h]` and its Jacobian `∂pred/∂θ`, θ = (Px, Py, Pz, W, H).
#[derive(Debug, Clone, Copy)]
pub(crate) struct Eval {
    pub pred: [f64; 4],
    pub jac: [[f64; 5]; 4],
}

/// Evaluates the model; `None` if the centre is not in front of the camera.
pub(crate) fn eval(pin: &Pinhole, pre: &Pre, theta: &Vector5<f64>) -> Option<Eval> {
    let d = Vector3::new(theta[0], theta[1], theta[2]) - pre.p;
    let q = pre.rt * d;
    let (x, y, z) = (q.x, q.y, q.z);
    if !(x > MIN_DEPTH_M && x.is_finite()) {
        return None;
    }
    let (w, h) = (theta[3], theta[4]);
    let inv = 1.0 / x;
    let a = pre.rt.row(0);
    let b = pre.rt.row(1);
    let c = pre.rt.row(2);
    let pred = [
        pin.cx + pin.fx * y * inv,
        pin.cy + pin.fy * z * inv,
        pin.fx * w * inv,
        pin.fy * h * inv,
    ];
    let du = (b - a * (y * inv)) * (pin.fx * inv);
    let dv = (c - a * (z * inv)) * (pin.fy * inv);
    let dw = a * (-pin.fx * w * inv * inv);
    let dh = a * (-pin.fy * h * inv * inv);
    let jac = [
        [du[0], du[1], du[2], 0.0, 0.0],
        [dv[0], dv[1], dv[2], 0.0, 0.0],
        [dw[0], dw[1], dw[2], pin.fx * inv, 0.0],
        [dh[0], dh[1], dh[2], 0.0, pin.fy * inv],
    ];
    Some(Eval { pred, jac })
}
