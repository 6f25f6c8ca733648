//! The object's pose over successive scans: each scan's cluster is registered from the current
//! estimate ([`crate::icp::register`]) and the result fused with it in the error state — a
//! Kalman update on the 6-vector `(δt, δθ)` of the object-frame right perturbation, which is
//! the information filter's sum of information matrices `P⁻¹ + Σ⁻¹` written in covariance form
//! — with a χ² gate on the innovation.
//!
//! Why fusion rather than accumulating points in a voxel map and re-registering: a bad scan
//! (a wrong cluster, a registration caught in a local minimum) is gated out instead of being
//! baked into the map; memory stays constant; the navigation drift between scans is the
//! process noise added before each update rather than a smear in the map. The price: each
//! scan's covariance is optimistic where the model and the scene differ systematically (every
//! scan shares the model's error), so the fused covariance shrinks as 1/N; set
//! [`TrackerConfig::process_noise`] to keep it honest.

use crate::icp::{register, IcpConfig, Registration};
use crate::model::ModelCloud;
use crate::{CloudError, Matrix6, Point3, Pose};
use nalgebra::Vector6;

/// Tracker settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackerConfig {
    /// Registration settings (the global start runs only for the first scan or a reset).
    pub icp: IcpConfig,
    /// Covariance added to the estimate before each update (navigation drift, the object
    /// settling), object frame, m² / rad².
    pub process_noise: Matrix6,
    /// χ² gate on the innovation's squared Mahalanobis distance (6 degrees of freedom;
    /// 22.46 is the 99.9 % point).
    pub gate_chi2: f64,
    /// A registration with a smaller inlier fraction is rejected outright.
    pub min_inlier_fraction: f64,
    /// After this many rejections in a row the tracker restarts from the next registration
    /// with the global start (the object moved, or the estimate was wrong).
    pub max_rejections: usize,
}

impl Default for TrackerConfig {
    fn default() -> Self {
        Self {
            icp: IcpConfig::default(),
            process_noise: Matrix6::from_diagonal(&Vector6::new(
                1e-6, 1e-6, 1e-6, 1e-5, 1e-5, 1e-5,
            )),
            gate_chi2: 22.46,
            min_inlier_fraction: 0.5,
            max_rejections: 3,
        }
    }
}

/// What one scan did to the estimate.
#[derive(Debug, Clone, PartialEq)]
pub struct TrackUpdate {
    /// The scan's registration.
    pub registration: Registration,
    /// Whether it was fused.
    pub accepted: bool,
    /// Squared Mahalanobis distance of the innovation (0 for the first scan).
    pub mahalanobis2: f64,
    /// Whether the estimate was (re)started from this scan alone.
    pub restarted: bool,
}

/// The fused pose estimate of one object.
#[derive(Debug, Clone, PartialEq)]
pub struct PoseTracker {
    config: TrackerConfig,
    estimate: Option<(Pose, Matrix6)>,
    rejections: usize,
}

impl PoseTracker {
    /// A tracker with no estimate yet.
    pub fn new(config: TrackerConfig) -> Self {
        Self {
            config,
            estimate: None,
            rejections: 0,
        }
    }

    /// Forgets the estimate: the next registration starts it again.
    pub fn reset(&mut self) {
        self.estimate = None;
        self.rejections = 0;
    }

    /// Replaces the settings (e.g. a new floor hint for the next scan); the estimate is kept.
    pub fn set_config(&mut self, config: TrackerConfig) {
        self.config = config;
    }

    /// The current `world_from_object` and its covariance (object frame, `(δt, δθ)`), if any.
    pub fn estimate(&self) -> Option<(Pose, Matrix6)> {
        self.estimate
    }

    /// Registers the scan's object cluster (world frame) from the current estimate, or by the
    /// global start when there is none, and fuses it ([`Self::fuse`]).
    ///
    /// # Errors
    /// As [`register`]; the estimate is unchanged then.
    pub fn update(
        &mut self,
        model: &ModelCloud,
        scene: &[Point3],
    ) -> Result<TrackUpdate, CloudError> {
        let initial = self.estimate.map(|e| e.0);
        let registration = register(model, scene, initial, &self.config.icp)?;
        Ok(self.fuse(registration))
    }

    /// Fuses a registration: the first (or the first after a reset) becomes the estimate;
    /// later ones pass the inlier and χ² gates and are fused by the Kalman update
    /// `K = P (P + Σ)⁻¹`, `ε = K z`, `P ← (I − K) P` with `P` the estimate's covariance plus
    /// the process noise and `z = (t, θ)` of `estimate⁻¹ · registration.pose`.
    pub fn fuse(&mut self, registration: Registration) -> TrackUpdate {
        let good = registration.inlier_fraction >= self.config.min_inlier_fraction;
        let Some((pose, p)) = self.estimate else {
            if good {
                self.estimate = Some((registration.pose, registration.covariance));
            }
            return TrackUpdate {
                accepted: good,
                mahalanobis2: 0.0,
                restarted: good,
                registration,
            };
        };
        let p = p + self.config.process_noise;
        let d = pose.inverse() * registration.pose;
        let z = Vector6::new(
            d.translation.vector.x,
            d.translation.vector.y,
            d.translation.vector.z,
            d.rotation.scaled_axis().x,
            d.rotation.scaled_axis().y,
            d.rotation.scaled_axis().z,
        );
        let s = p + registration.covariance;
        let Some(s_inv) = s.try_inverse() else {
            return self.reject(pose, p, registration, f64::INFINITY);
        };
        let m2 = (z.transpose() * s_inv * z)[0];
        if !good || m2.is_nan() || m2 > self.config.gate_chi2 {
            return self.reject(pose, p, registration, m2);
        }
        let k = p * s_inv;
        let e = k * z;
        let fused = pose
            * Pose::new(
                e.fixed_rows::<3>(0).into_owned(),
                e.fixed_rows::<3>(3).into_owned(),
            );
        let pf = (Matrix6::identity() - k) * p;
        self.estimate = Some((fused, (pf + pf.transpose()) / 2.0));
        self.rejections = 0;
        TrackUpdate {
            registration,
            accepted: true,
            mahalanobis2: m2,
            restarted: false,
        }
    }

    fn reject(
        &mut self,
        pose: Pose,
        p: Matrix6,
        registration: Registration,
        m2: f64,
    ) -> TrackUpdate {
        self.rejections += 1;
        self.estimate = if self.rejections >= self.config.max_rejections {
            self.rejections = 0;
            None
        } else {
            Some((pose, p))
        };
        TrackUpdate {
            registration,
            accepted: false,
            mahalanobis2: m2,
            restarted: false,
        }
    }
}
