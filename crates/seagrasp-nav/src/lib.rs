//! # seagrasp-nav
//!
//! What the vehicle knows of its own pose: an extended Kalman filter fusing a Doppler velocity
//! log (DVL), an attitude and heading reference system (AHRS), a pressure depth sensor and
//! absolute position fixes (paper 2 §5.3: "visual markers placed on the floor of the water tank
//! were used for accurate visual-based navigation"; at sea a USBL). It is the navigator the
//! Girona group runs on Girona 500 (Ribas, Palomeras, Ridao, Carreras, Mallios, "Girona 500 AUV:
//! from survey to intervention", IEEE/ASME Trans. Mechatronics 17(1), 2012, §IV; the
//! `cola2_nav` EKF): position integrated from DVL body velocities rotated by the AHRS attitude,
//! depth measured directly, absolute updates bounding the drift.
//!
//! * [`Navigator`] ([`filter`]): the filter. State, models and gating are documented there.
//! * [`NavConfig`] ([`config`]): noise densities, sensor σ and the gate probability.
//! * The measurement types ([`measurement`]): [`DvlMeasurement`], [`AhrsMeasurement`],
//!   [`DepthMeasurement`], [`FixMeasurement`]. They carry the same fields as
//!   `seagrasp-hal`'s readings; the crate does not depend on the HAL (it is a layer-1
//!   algorithm crate), so the mission converts.
//! * [`NavEstimate`]: the pose, velocities and covariance, with [`NavEstimate::pose`] as a
//!   [`seagrasp_geometry::Pose`] (`world_from_body`).
//! * [`chi2`]: χ² quantiles for the Mahalanobis gates.
//!
//! Frames (Fossen): world north-east-down (x north, y east, z down), body x forward, y
//! starboard, z down; attitude as roll–pitch–yaw, zyx (`R = Rz(ψ) Ry(θ) Rx(φ)`). Metres,
//! seconds, radians.
//!
//! The filter never reads the simulator's truth: it takes only measurements. Bad input (NaN,
//! non-positive σ, timestamps older than the filter) is a [`NavError`], never a panic or a NaN
//! state.

pub mod chi2;
pub mod config;
pub mod filter;
pub mod measurement;

pub use config::NavConfig;
pub use filter::{NavCovariance, NavEstimate, Navigator, ProcessSummary, UpdateOutcome};
pub use measurement::{AhrsMeasurement, DepthMeasurement, DvlMeasurement, FixMeasurement};

/// Errors of the navigator.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum NavError {
    /// A configuration value is out of range.
    #[error("invalid navigator config {name} = {value}: {reason}")]
    InvalidConfig {
        /// The parameter.
        name: &'static str,
        /// Its value.
        value: f64,
        /// Why it is rejected.
        reason: &'static str,
    },
    /// A measurement has a NaN or infinite value, or a non-positive σ.
    #[error("invalid {sensor} measurement at t = {t_s} s: {field} = {value}")]
    InvalidMeasurement {
        /// Which sensor.
        sensor: &'static str,
        /// Time stamp of the measurement.
        t_s: f64,
        /// The offending field.
        field: &'static str,
        /// Its value.
        value: f64,
    },
    /// A measurement (or a prediction target) is older than the filter's time: the filter does
    /// not go back in time.
    #[error("{sensor} at t = {t_s} s is older than the filter time {filter_t_s} s")]
    OutOfOrder {
        /// Which sensor (or `"predict_to"`).
        sensor: &'static str,
        /// Its time stamp.
        t_s: f64,
        /// The filter's current time.
        filter_t_s: f64,
    },
    /// The filter has not been initialised: it needs an AHRS reading, a depth reading and then
    /// a position fix.
    #[error("navigator not initialised (waiting for {missing})")]
    NotInitialised {
        /// What it is still waiting for.
        missing: &'static str,
    },
    /// An innovation covariance was not positive definite (a numerical failure; the state is
    /// left unchanged).
    #[error("innovation covariance of the {sensor} update is not positive definite")]
    Numerical {
        /// Which update.
        sensor: &'static str,
    },
}
