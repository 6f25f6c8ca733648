//! The navigator's parameters: process-noise densities and sensor σ. The defaults match the
//! sensor classes `seagrasp-sim`'s `nav_sensors` simulates (and which its docs justify); on
//! hardware they come from the devices' datasheets.

use crate::NavError;
use serde::{Deserialize, Serialize};

/// Parameters of [`crate::Navigator`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct NavConfig {
    /// White-acceleration density of the constant-velocity model, m/s^(3/2): the body
    /// velocity random-walks by this × √dt (the vehicle's unmodelled accelerations).
    pub velocity_random_walk_m_s_per_sqrt_s: f64,
    /// Random-walk density of the AHRS heading bias, rad/√s (default 1°/√h, the magnetometer
    /// heading drift assumed in `seagrasp-sim`'s AHRS).
    pub yaw_bias_random_walk_rad_per_sqrt_s: f64,
    /// One-σ white noise of the AHRS `[roll, pitch, yaw]`, radians.
    pub ahrs_sigma_rpy_rad: [f64; 3],
    /// How long one AHRS reading's error persists, seconds (its sample period): white attitude
    /// noise of σ held for this long rotates the DVL velocity into a position error of variance
    /// `|∂(R v)/∂rpy|² σ² τ` per second, which is added to the position's process noise.
    pub attitude_noise_correlation_s: f64,
    /// White noise floor of each DVL velocity component, m/s.
    pub dvl_sigma_m_s: f64,
    /// Speed-proportional part of the DVL σ (fraction of the measured speed); the two add in
    /// quadrature.
    pub dvl_sigma_fraction: f64,
    /// One-σ depth-sensor noise, metres.
    pub depth_sigma_m: f64,
    /// One-σ of a fix's yaw, radians (the HAL's `PositionFix` carries only the position σ).
    pub fix_yaw_sigma_rad: f64,
    /// Probability inside the Mahalanobis gates: a measurement whose NIS exceeds the χ²
    /// quantile at this probability is rejected (default 0.999).
    pub gate_probability: f64,
    /// One-σ of the initial body velocity when no DVL reading has arrived, m/s.
    pub initial_velocity_sigma_m_s: f64,
    /// One-σ of the initial heading bias when the first fix has no yaw, radians.
    pub initial_yaw_bias_sigma_rad: f64,
    /// After this many consecutive gated fixes the next fix resets the position (and the bias
    /// when it carries a yaw) instead of being tested (0 = never): the filter's way back from
    /// a divergence the gate would otherwise lock in.
    pub max_consecutive_fix_rejections: u32,
}

impl Default for NavConfig {
    fn default() -> Self {
        let deg = std::f64::consts::PI / 180.0;
        Self {
            velocity_random_walk_m_s_per_sqrt_s: 0.02,
            yaw_bias_random_walk_rad_per_sqrt_s: 1.0 * deg / 60.0,
            ahrs_sigma_rpy_rad: [0.1 * deg, 0.1 * deg, 0.3 * deg],
            attitude_noise_correlation_s: 0.05,
            dvl_sigma_m_s: 0.0015,
            dvl_sigma_fraction: 0.003,
            depth_sigma_m: 0.01,
            fix_yaw_sigma_rad: 0.5 * deg,
            gate_probability: 0.999,
            initial_velocity_sigma_m_s: 0.5,
            initial_yaw_bias_sigma_rad: 5.0 * deg,
            max_consecutive_fix_rejections: 10,
        }
    }
}

impl NavConfig {
    /// Checks every value: σ and densities finite and positive (the bias and velocity random
    /// walks and the attitude correlation may be zero), the gate probability in (0, 1).
    ///
    /// # Errors
    /// [`NavError::InvalidConfig`] naming the first bad value.
    pub fn validate(&self) -> Result<(), NavError> {
        let non_negative = [
            (
                "velocity_random_walk_m_s_per_sqrt_s",
                self.velocity_random_walk_m_s_per_sqrt_s,
            ),
            (
                "yaw_bias_random_walk_rad_per_sqrt_s",
                self.yaw_bias_random_walk_rad_per_sqrt_s,
            ),
            (
                "attitude_noise_correlation_s",
                self.attitude_noise_correlation_s,
            ),
            ("ahrs_sigma_rpy_rad[0]", self.ahrs_sigma_rpy_rad[0]),
            ("ahrs_sigma_rpy_rad[1]", self.ahrs_sigma_rpy_rad[1]),
            ("dvl_sigma_fraction", self.dvl_sigma_fraction),
        ];
        for (name, value) in non_negative {
            if !(value.is_finite() && value >= 0.0) {
                return Err(NavError::InvalidConfig {
                    name,
                    value,
                    reason: "must be finite and ≥ 0",
                });
            }
        }
        let positive = [
            ("ahrs_sigma_rpy_rad[2]", self.ahrs_sigma_rpy_rad[2]),
            ("dvl_sigma_m_s", self.dvl_sigma_m_s),
            ("depth_sigma_m", self.depth_sigma_m),
            ("fix_yaw_sigma_rad", self.fix_yaw_sigma_rad),
            (
                "initial_velocity_sigma_m_s",
                self.initial_velocity_sigma_m_s,
            ),
            (
                "initial_yaw_bias_sigma_rad",
                self.initial_yaw_bias_sigma_rad,
            ),
        ];
        for (name, value) in positive {
            if !(value.is_finite() && value > 0.0) {
                return Err(NavError::InvalidConfig {
                    name,
                    value,
                    reason: "must be finite and > 0",
                });
            }
        }
        let p = self.gate_probability;
        if !(p > 0.0 && p < 1.0) {
            return Err(NavError::InvalidConfig {
                name: "gate_probability",
                value: p,
                reason: "must be inside (0, 1)",
            });
        }
        Ok(())
    }
}
