//! The navigator's measurement types: the fields of `seagrasp-hal`'s `DvlReading`,
//! `AhrsReading`, `DepthReading` and `PositionFix`, without depending on the HAL (the mission
//! converts, field for field). Frames: body x forward, y starboard, z down; world
//! north-east-down; attitude zyx roll–pitch–yaw (Fossen).

use crate::NavError;
use serde::{Deserialize, Serialize};

/// A DVL bottom-track velocity: the vehicle's velocity over the ground in the body frame
/// (the HAL's `DvlReading`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct DvlMeasurement {
    /// Time stamp, seconds.
    pub t_s: f64,
    /// `[u, v, w]`, body frame, m/s.
    pub velocity_body_m_s: [f64; 3],
}

/// An AHRS attitude and body rates (the HAL's `AhrsReading`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct AhrsMeasurement {
    /// Time stamp, seconds.
    pub t_s: f64,
    /// `[roll φ, pitch θ, yaw ψ]` of the body in NED, zyx, radians. The yaw carries the
    /// AHRS's slowly drifting heading bias, which the filter estimates.
    pub rpy_rad: [f64; 3],
    /// Body rates `[p, q, r]`, rad/s.
    pub angular_rate_rad_s: [f64; 3],
}

/// A pressure-sensor depth (the HAL's `DepthReading`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct DepthMeasurement {
    /// Time stamp, seconds.
    pub t_s: f64,
    /// NED z of the vehicle origin, metres (positive down).
    pub depth_m: f64,
}

/// An absolute position fix (the HAL's `PositionFix`: a floor marker seen by the down-looking
/// camera, paper 2 §5.3, or a USBL).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FixMeasurement {
    /// Time stamp, seconds.
    pub t_s: f64,
    /// `[north, east]` of the vehicle origin, metres.
    pub north_east_m: [f64; 2],
    /// Yaw ψ of the body, radians, when the source gives one (a marker does). Its σ is
    /// [`crate::NavConfig::fix_yaw_sigma_rad`].
    pub yaw_rad: Option<f64>,
    /// One-σ accuracy of the position, metres (> 0).
    pub sigma_m: f64,
}

fn finite(sensor: &'static str, t_s: f64, field: &'static str, v: f64) -> Result<(), NavError> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(NavError::InvalidMeasurement {
            sensor,
            t_s,
            field,
            value: v,
        })
    }
}

impl DvlMeasurement {
    /// Checks every value is finite.
    ///
    /// # Errors
    /// [`NavError::InvalidMeasurement`].
    pub fn validate(&self) -> Result<(), NavError> {
        finite("DVL", self.t_s, "t_s", self.t_s)?;
        for v in self.velocity_body_m_s {
            finite("DVL", self.t_s, "velocity_body_m_s", v)?;
        }
        Ok(())
    }
}

impl AhrsMeasurement {
    /// Checks every value is finite and pitch is inside (−90°, 90°) (the zyx singularity).
    ///
    /// # Errors
    /// [`NavError::InvalidMeasurement`].
    pub fn validate(&self) -> Result<(), NavError> {
        finite("AHRS", self.t_s, "t_s", self.t_s)?;
        for v in self.rpy_rad {
            finite("AHRS", self.t_s, "rpy_rad", v)?;
        }
        for v in self.angular_rate_rad_s {
            finite("AHRS", self.t_s, "angular_rate_rad_s", v)?;
        }
        if self.rpy_rad[1].abs() >= 0.5 * std::f64::consts::PI - 1e-6 {
            return Err(NavError::InvalidMeasurement {
                sensor: "AHRS",
                t_s: self.t_s,
                field: "pitch (at ±90° the zyx angles are singular)",
                value: self.rpy_rad[1],
            });
        }
        Ok(())
    }
}

impl DepthMeasurement {
    /// Checks every value is finite.
    ///
    /// # Errors
    /// [`NavError::InvalidMeasurement`].
    pub fn validate(&self) -> Result<(), NavError> {
        finite("depth", self.t_s, "t_s", self.t_s)?;
        finite("depth", self.t_s, "depth_m", self.depth_m)
    }
}

impl FixMeasurement {
    /// Checks every value is finite and σ is positive.
    ///
    /// # Errors
    /// [`NavError::InvalidMeasurement`].
    pub fn validate(&self) -> Result<(), NavError> {
        finite("fix", self.t_s, "t_s", self.t_s)?;
        for v in self.north_east_m {
            finite("fix", self.t_s, "north_east_m", v)?;
        }
        if let Some(y) = self.yaw_rad {
            finite("fix", self.t_s, "yaw_rad", y)?;
        }
        if !(self.sigma_m.is_finite() && self.sigma_m > 0.0) {
            return Err(NavError::InvalidMeasurement {
                sensor: "fix",
                t_s: self.t_s,
                field: "sigma_m",
                value: self.sigma_m,
            });
        }
        Ok(())
    }
}
