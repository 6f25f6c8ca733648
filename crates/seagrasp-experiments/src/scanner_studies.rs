//! Two of paper 2's scanner studies without a scene: the bias and spread of the laser-line peak
//! estimators on synthetic stripes (`seagrasp experiment peaks`) and the frame-rate model's
//! scans per second against angular resolution (paper 2, Fig. 2; `experiment framerate`).

use crate::ExperimentError;
use seagrasp_scanner::peaks::{measure_estimators, EstimatorStats};
use seagrasp_scanner::timing::{FrameRateModel, ScanTiming};
use serde::Serialize;

/// The `(stripe σ px, noise σ DN)` settings of the peak study, in order.
pub const PEAK_SETTINGS: [(f64, f64); 7] = [
    (0.8, 0.0),
    (0.8, 2.0),
    (1.2, 0.0),
    (1.2, 2.0),
    (2.0, 2.0),
    (3.0, 2.0),
    (1.2, 8.0),
];

/// Peak of the synthetic stripes over the background, digital numbers.
pub const PEAK_AMPLITUDE_DN: f64 = 150.0;

/// Background of the synthetic stripes, digital numbers.
pub const PEAK_BACKGROUND_DN: f64 = 15.0;

/// The result of [`peak_study`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PeakStudy {
    /// Stripe peak over the background, digital numbers.
    pub amplitude_dn: f64,
    /// Background, digital numbers.
    pub background_dn: f64,
    /// One row per estimator and setting ([`PEAK_SETTINGS`] in order, the estimators within).
    pub rows: Vec<EstimatorStats>,
}

/// Bias and spread of every peak estimator on `trials` synthetic profiles per setting of
/// [`PEAK_SETTINGS`] (Gaussian stripes, 8-bit, truth uniform in the pixel), seeded.
///
/// # Errors
/// [`ExperimentError::InvalidArgument`] for fewer than 10 trials.
pub fn peak_study(trials: usize, seed: u64) -> Result<PeakStudy, ExperimentError> {
    if trials < 10 {
        return Err(ExperimentError::InvalidArgument {
            field: "trials",
            value: trials.to_string(),
            reason: "must be at least 10".into(),
        });
    }
    let mut rows = Vec::new();
    for (sigma, noise) in PEAK_SETTINGS {
        rows.extend(measure_estimators(
            sigma,
            PEAK_AMPLITUDE_DN,
            PEAK_BACKGROUND_DN,
            noise,
            trials,
            seed,
        ));
    }
    Ok(PeakStudy {
        amplitude_dn: PEAK_AMPLITUDE_DN,
        background_dn: PEAK_BACKGROUND_DN,
        rows,
    })
}

/// The mechanical steps of the frame-rate table, degrees.
pub const FRAME_RATE_STEPS_DEG: [f64; 8] = [0.008, 0.016, 0.04, 0.08, 0.16, 0.3, 0.6, 1.0];

/// The result of [`frame_rate_table`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FrameRateTable {
    /// The hardware timing figures.
    pub model: FrameRateModel,
    /// The model's prediction at each step of [`FRAME_RATE_STEPS_DEG`].
    pub rows: Vec<ScanTiming>,
    /// The finest step that still gives 6 scans per second, degrees.
    pub step_deg_for_6hz: Option<f64>,
}

/// Paper 2's Fig. 2 from the default [`FrameRateModel`]: scans per second at the steps of
/// [`FRAME_RATE_STEPS_DEG`], and the step for 6 scans per second.
pub fn frame_rate_table() -> FrameRateTable {
    let model = FrameRateModel::default();
    let rows = FRAME_RATE_STEPS_DEG
        .iter()
        .filter_map(|d| model.timing(d.to_radians()))
        .collect();
    FrameRateTable {
        model,
        rows,
        step_deg_for_6hz: model.step_for_rate(6.0).map(f64::to_degrees),
    }
}
