//! The result of [`SeagraspEstimator`](super::SeagraspEstimator): values with standard
//! deviations, the covariance and, for [`ObjectModel::OnPlane`], the fitted footprint.

use super::ObjectModel;
use crate::model::ObjectParams;
use nalgebra::Matrix5;
use seagrasp_geometry::{Point3, Pose, Vector3};
use serde::{Deserialize, Serialize};

/// A value with its standard deviation (same unit).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Measured {
    /// The estimate.
    pub value: f64,
    /// Its standard deviation (1σ).
    pub std: f64,
}

/// The result of [`SeagraspEstimator`](super::SeagraspEstimator).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SeagraspEstimate {
    /// Object width W (along image columns), metres.
    pub width_m: Measured,
    /// Object height H (along image rows), metres.
    pub height_m: Measured,
    /// Distance to the object's centre along the optical axis of the latest sample, metres
    /// (the quantity of paper 1's Eq. (9)).
    pub distance_m: Measured,
    /// Object centre P in the arm's base frame, metres.
    pub position_base_m: Point3,
    /// Standard deviations of `position_base_m` per base axis, metres.
    pub position_base_std_m: Vector3,
    /// Object centre in the latest sample's camera frame 8 (x = `distance_m`), metres.
    pub position_camera_m: Vector3,
    /// Standard deviations of `position_camera_m` per camera axis, metres.
    pub position_camera_std_m: Vector3,
    /// Covariance of (Px, Py, Pz, W, H), base frame, m².
    pub covariance: Matrix5<f64>,
    /// Per sample: true if it was used in the fit, false if it was rejected as an outlier.
    pub inliers: Vec<bool>,
    /// Number of inlier samples.
    pub n_inliers: usize,
    /// Root-mean-square of the inliers' box residuals (u, v, w, h pooled), pixels.
    pub rms_residual_px: f64,
    /// `χ²/(m − 5)` of the fit (≈ 1 when the noise model is right); the covariance is scaled by
    /// it if [`SeagraspConfig::scale_covariance`](super::SeagraspConfig::scale_covariance).
    pub variance_factor: f64,
    /// Levenberg–Marquardt iterations of the final fit.
    pub iterations: usize,
    /// False if the final fit stopped at `max_iterations` before its step became negligible.
    pub converged: bool,
    /// Index of the latest sample (the one `distance_m` and `position_camera_m` refer to).
    pub sample_index: usize,
    /// The model whose fit is reported: the configured one, or
    /// [`ObjectModel::FacingCamera`] where the plane fit could not be made.
    pub object_model: ObjectModel,
    /// With [`ObjectModel::OnPlane`]: the fitted footprint. `width_m` and `height_m` are then
    /// its extents along the latest image's columns and rows projected onto the plane.
    pub footprint: Option<Footprint>,
}

/// The ellipse fitted by [`ObjectModel::OnPlane`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Footprint {
    /// Length of the long axis, metres.
    pub length_m: Measured,
    /// Length of the short axis, metres.
    pub width_m: Measured,
    /// Direction of the long axis, base frame (unit, in the plane; the sign is arbitrary).
    pub long_axis_base: Vector3,
    /// Standard deviation of the long axis' heading in the plane, radians.
    pub heading_std_rad: f64,
}

impl SeagraspEstimate {
    /// The fitted object (centre in the base frame, width, height).
    pub fn object(&self) -> ObjectParams {
        ObjectParams {
            center_base_m: self.position_base_m,
            width_m: self.width_m.value,
            height_m: self.height_m.value,
        }
    }

    /// Distance along the optical axis of a camera at `base_from_camera` (e.g. any sample, or
    /// a planned pose), with its standard deviation propagated from the covariance.
    pub fn distance_for_pose(&self, base_from_camera: &Pose) -> Measured {
        let axis = base_from_camera.rotation * Vector3::x();
        let value = axis.dot(&(self.position_base_m.coords - base_from_camera.translation.vector));
        let cov = self.covariance.fixed_view::<3, 3>(0, 0).into_owned();
        Measured {
            value,
            std: (axis.dot(&(cov * axis))).max(0.0).sqrt(),
        }
    }
}
