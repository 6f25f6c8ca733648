//! Settings of [`SeagraspEstimator`](super::SeagraspEstimator) and the object models it fits.

use crate::model::NoiseModel;
use crate::RangingError;
use seagrasp_geometry::Vector3;
use serde::{Deserialize, Serialize};

/// The 99.9 % quantile of the χ² distribution with 4 degrees of freedom.
pub const CHI2_4DOF_999: f64 = 18.467_4;

/// Settings of [`SeagraspEstimator`](super::SeagraspEstimator).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SeagraspConfig {
    /// Standard deviations of the box measurements (pixels) that weight the residuals.
    pub noise: NoiseModel,
    /// A sample whose normalised squared residual `Σ ((meas − pred)/σ)²` over its four box
    /// components exceeds this is an outlier and is left out of the fit. Default
    /// [`CHI2_4DOF_999`] (a 0.1 % false-rejection rate under the noise model).
    pub outlier_chi2: f64,
    /// Camera positions closer than this (metres) count as the same position. Default 1 mm.
    pub min_baseline_m: f64,
    /// Rays through the box centres within this angle (radians) of the first count as parallel.
    /// Default 1e-6 rad.
    pub min_ray_angle_rad: f64,
    /// Boxes whose |ln(w_k/w_0)| and |ln(h_k/h_0)| stay below this count as the same size.
    /// Default 1e-6.
    pub min_relative_size_change: f64,
    /// Levenberg–Marquardt iterations per fit. Default 1000 (the plane model's heading and axis
    /// lengths trade off along a shallow valley when the camera looks nearly straight down).
    pub max_iterations: usize,
    /// With fewer samples than this, no sample can be singled out as the outlier (every
    /// two-sample hypothesis explains its own pair exactly): if outlier rejection would leave
    /// fewer than two inliers, all samples are fitted instead and the scaled covariance
    /// (see `scale_covariance`) carries the misfit. 0 always rejects. Default 4.
    pub min_samples_to_reject: usize,
    /// Two-sample hypotheses tried by the robust initialisation: all pairs if there are at most
    /// this many, otherwise this many pairs drawn with `seed`. 0 disables the robust start (the
    /// linear least-squares start is always tried). Default 128.
    pub max_hypotheses: usize,
    /// Seed of the pair sampling (used only with more than `max_hypotheses` pairs).
    pub seed: u64,
    /// Scale the covariance by the residual variance factor `χ²/(m − 5)` (true, default) or
    /// trust the noise model as given (false).
    pub scale_covariance: bool,
    /// Fits whose scaled information matrix has a condition number above this are refused as
    /// ill-conditioned. Default 1e12.
    pub max_condition_number: f64,
    /// The shape the object is assumed to have. Default [`ObjectModel::FacingCamera`], which
    /// holds for any object seen roughly head-on; [`ObjectModel::OnPlane`] for flat objects
    /// lying on the floor and seen obliquely (the grasp mission's case).
    pub object_model: ObjectModel,
}

/// The object model [`SeagraspEstimator`](super::SeagraspEstimator) fits.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum ObjectModel {
    /// A W × H rectangle facing the camera at the depth of its centre (crate docs): five
    /// unknowns (P, W, H).
    #[default]
    FacingCamera,
    /// A flat elliptical footprint lying on a plane whose normal is `up_base` (base frame; need
    /// not be unit): six unknowns (P, the two axis lengths and the heading), boxes predicted
    /// exactly from the dual conic of the ellipse's image (module `plane`). The facing-camera
    /// fit, with its outlier rejection, is the starting point; if the plane fit cannot be
    /// made (ill-conditioned, the ellipse crossing the image plane) the facing-camera result is
    /// reported and [`SeagraspEstimate::object_model`](super::SeagraspEstimate::object_model)
    /// says so.
    OnPlane {
        /// Normal of the plane the object lies on, base frame.
        up_base: [f64; 3],
    },
}

impl ObjectModel {
    /// An object lying on a floor perpendicular to the base frame's z axis.
    pub fn on_base_floor() -> Self {
        Self::OnPlane {
            up_base: [0.0, 0.0, 1.0],
        }
    }
}

impl Default for SeagraspConfig {
    fn default() -> Self {
        Self {
            noise: NoiseModel::default(),
            outlier_chi2: CHI2_4DOF_999,
            min_baseline_m: 1e-3,
            min_ray_angle_rad: 1e-6,
            min_relative_size_change: 1e-6,
            max_iterations: 1000,
            min_samples_to_reject: 4,
            max_hypotheses: 128,
            seed: 0,
            scale_covariance: true,
            max_condition_number: 1e12,
            object_model: ObjectModel::FacingCamera,
        }
    }
}

impl SeagraspConfig {
    /// Checks every field.
    ///
    /// # Errors
    /// [`RangingError::InvalidConfig`] naming the first bad field.
    pub fn validate(&self) -> Result<(), RangingError> {
        self.noise.validate()?;
        let bad = |name, value, reason| RangingError::InvalidConfig {
            name,
            value,
            reason,
        };
        if !(self.outlier_chi2.is_finite() && self.outlier_chi2 > 0.0) {
            return Err(bad(
                "outlier_chi2",
                self.outlier_chi2,
                "must be finite and positive",
            ));
        }
        for (name, value) in [
            ("min_baseline_m", self.min_baseline_m),
            ("min_ray_angle_rad", self.min_ray_angle_rad),
            ("min_relative_size_change", self.min_relative_size_change),
        ] {
            if !(value.is_finite() && value >= 0.0) {
                return Err(bad(
                    name,
                    value,
                    "threshold must be finite and non-negative",
                ));
            }
        }
        if self.max_iterations == 0 {
            return Err(bad("max_iterations", 0.0, "must be at least 1"));
        }
        if !(self.max_condition_number.is_finite() && self.max_condition_number > 1.0) {
            return Err(bad(
                "max_condition_number",
                self.max_condition_number,
                "must be finite and above 1",
            ));
        }
        if let ObjectModel::OnPlane { up_base } = self.object_model {
            let norm = Vector3::from(up_base).norm();
            if !(norm.is_finite() && norm > 1e-12) {
                return Err(bad(
                    "object_model.up_base",
                    norm,
                    "the plane normal must be a finite non-zero vector (its norm is given)",
                ));
            }
        }
        Ok(())
    }
}
