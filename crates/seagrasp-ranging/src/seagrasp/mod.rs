//! seagrasp's estimator: a robust maximum-likelihood fit of the object's centre and size to all
//! boxes, over the full 3-D camera poses, with uncertainties.
//!
//! The steps listed on [`SeagraspEstimator`] live in one file each: `start` (observability,
//! the linear start and the two-sample hypotheses of the robust start), `lm` (χ²,
//! Levenberg–Marquardt and the facing-camera refinement), `plane_fit` (the
//! [`ObjectModel::OnPlane`] refinement), `covariance` (condition number, residuals and the
//! assembled estimate with its covariance); `config` and `estimate` hold the public types.

mod config;
mod covariance;
mod estimate;
mod lm;
mod plane_fit;
mod start;

pub use config::{ObjectModel, SeagraspConfig, CHI2_4DOF_999};
pub use estimate::{Footprint, Measured, SeagraspEstimate};

pub(crate) use covariance::reciprocal_condition;

use crate::model::{eval, Pinhole, Pre};
use crate::samples::SampleBuffer;
use crate::types::validate_samples;
use crate::{ObjectEstimate, RangeEstimator, RangingError, Sample};
use covariance::{assemble, rms_px, FitSummary};
use lm::{chi2, refine_facing};
use nalgebra::{Cholesky, Vector5};
use plane_fit::plane_fit;
use seagrasp_geometry::{CameraModel, Vector3};
use start::{check_baseline, check_depth_cue, diagnose, hypothesis_pairs, linear_solve};

/// seagrasp's estimator, incremental: push samples and estimate after each. Every estimate
/// re-solves the full problem, so it equals [`seagrasp_estimate`] on the same samples.
///
/// The model (crate docs): each box `(u, v, w, h)` is the pinhole projection of an object of
/// centre P (base frame), width W and height H facing the camera, plus Gaussian noise of the
/// [`NoiseModel`](crate::NoiseModel). The estimator
///
/// 1. checks observability (two distinct positions; rays not all parallel or boxes changing
///    size),
/// 2. solves a linear least-squares problem (every measurement is linear in (P, W, H) once
///    multiplied by the depth: `w·X = fx·W`, `Y − X·(u − cx)/fx = 0`, …), reweighted once by
///    the depths, on all samples and on two-sample subsets, and keeps the one that explains
///    most samples (MSAC score, truncated at [`SeagraspConfig::outlier_chi2`]),
/// 3. refines it by Levenberg–Marquardt on the inliers, re-classifies every sample by its χ²
///    and repeats until the inlier set is stable,
/// 4. reports the covariance `s²·(JᵀΣ⁻¹J)⁻¹` and derived standard deviations.
#[derive(Debug, Clone)]
pub struct SeagraspEstimator {
    pin: Pinhole,
    config: SeagraspConfig,
    samples: SampleBuffer,
}

impl SeagraspEstimator {
    /// An empty estimator for `camera` (its pinhole intrinsics; boxes must be undistorted).
    ///
    /// # Errors
    /// [`RangingError::InvalidCamera`] or [`RangingError::InvalidConfig`].
    pub fn new(camera: &CameraModel, config: SeagraspConfig) -> Result<Self, RangingError> {
        config.validate()?;
        Ok(Self {
            pin: Pinhole::from_camera(camera)?,
            config,
            samples: SampleBuffer::new(),
        })
    }

    /// Adds a sample. On error the estimator is unchanged.
    ///
    /// # Errors
    /// [`RangingError::InvalidSample`] or [`RangingError::TimeNotIncreasing`].
    pub fn push(&mut self, sample: Sample) -> Result<(), RangingError> {
        self.samples.push(sample)
    }

    /// The samples pushed so far.
    pub fn samples(&self) -> &[Sample] {
        self.samples.as_slice()
    }

    /// Number of samples pushed.
    pub fn len(&self) -> usize {
        self.samples.len()
    }

    /// True if no sample was pushed.
    pub fn is_empty(&self) -> bool {
        self.samples.is_empty()
    }

    /// Forgets all samples.
    pub fn clear(&mut self) {
        self.samples.clear();
    }

    /// The configuration.
    pub fn config(&self) -> &SeagraspConfig {
        &self.config
    }

    /// Fits all samples pushed so far.
    ///
    /// # Errors
    /// [`RangingError::TooFewSamples`], [`RangingError::NoDistinctPositions`],
    /// [`RangingError::DepthUnobservable`], [`RangingError::NonPhysicalEstimate`],
    /// [`RangingError::ObjectBehindCamera`], [`RangingError::TooFewInliers`],
    /// [`RangingError::IllConditioned`].
    pub fn estimate(&self) -> Result<SeagraspEstimate, RangingError> {
        fit(&self.pin, &self.config, self.samples.as_slice())
    }
}

impl RangeEstimator for SeagraspEstimator {
    fn push(&mut self, sample: Sample) -> Result<(), RangingError> {
        SeagraspEstimator::push(self, sample)
    }

    fn samples(&self) -> &[Sample] {
        SeagraspEstimator::samples(self)
    }

    fn object_estimate(&self) -> Result<ObjectEstimate, RangingError> {
        let e = self.estimate()?;
        Ok(ObjectEstimate {
            width_m: e.width_m.value,
            height_m: e.height_m.value,
            distance_m: e.distance_m.value,
            position_base_m: e.position_base_m,
            position_std_m: Some(e.position_base_std_m.into()),
            footprint_m: e
                .footprint
                .map(|f| [f.length_m.value, f.width_m.value])
                .filter(|[l, w]| l.is_finite() && w.is_finite() && *l > 0.0 && *w > 0.0),
        })
    }

    fn clear(&mut self) {
        self.samples.clear();
    }
}

/// seagrasp's estimator on a whole sequence (see [`SeagraspEstimator`]).
///
/// # Errors
/// As [`SeagraspEstimator::new`], [`SeagraspEstimator::push`] and
/// [`SeagraspEstimator::estimate`].
pub fn seagrasp_estimate(
    camera: &CameraModel,
    config: &SeagraspConfig,
    samples: &[Sample],
) -> Result<SeagraspEstimate, RangingError> {
    config.validate()?;
    let pin = Pinhole::from_camera(camera)?;
    validate_samples(samples)?;
    fit(&pin, config, samples)
}

/// True for a number strictly above zero (false for NaN).
fn is_positive(x: f64) -> bool {
    x > 0.0
}

fn count(v: &[bool]) -> usize {
    v.iter().filter(|&&b| b).count()
}

/// The whole fit (the steps listed on [`SeagraspEstimator`]).
fn fit(
    pin: &Pinhole,
    cfg: &SeagraspConfig,
    samples: &[Sample],
) -> Result<SeagraspEstimate, RangingError> {
    let n = samples.len();
    if n < 2 {
        return Err(RangingError::TooFewSamples {
            got: n,
            required: 2,
        });
    }
    let pre: Vec<Pre> = samples.iter().map(Pre::from_sample).collect();
    check_baseline(&pre, cfg.min_baseline_m)?;
    check_depth_cue(pin, cfg, &pre)?;
    let sig = cfg.noise.as_array();
    let thr = cfg.outlier_chi2;

    // Robust start: MSAC over the all-sample and the two-sample linear solutions.
    let msac = |t: &Vector5<f64>| -> f64 {
        pre.iter()
            .map(|s| chi2(pin, &sig, s, t).min(thr))
            .sum::<f64>()
    };
    let plausible = |t: &Vector5<f64>, idx: &[usize]| -> bool {
        t[3] > 0.0 && t[4] > 0.0 && idx.iter().all(|&k| pre[k].depth(t) > 0.0)
    };
    let mut best: Option<(f64, Vector5<f64>)> = None;
    let mut consider = |t: Vector5<f64>, idx: &[usize]| {
        if plausible(&t, idx) {
            let score = msac(&t);
            if best.as_ref().is_none_or(|(b, _)| score < *b) {
                best = Some((score, t));
            }
        }
    };
    let all: Vec<usize> = (0..n).collect();
    if let Some(t) = linear_solve(pin, &sig, &pre, &all) {
        consider(t, &[]);
    }
    if n > 2 {
        for (i, j) in hypothesis_pairs(n, cfg.max_hypotheses, cfg.seed) {
            if let Some(t) = linear_solve(pin, &sig, &pre, &[i, j]) {
                consider(t, &[i, j]);
            }
        }
    }
    let Some((_, theta0)) = best else {
        return Err(diagnose(pin, &sig, &pre));
    };

    // Refine on the inliers, re-classify, repeat until the inlier set is stable.
    let keep_all = n < cfg.min_samples_to_reject;
    let facing = refine_facing(pin, cfg, &pre, &theta0, keep_all);
    if let ObjectModel::OnPlane { up_base } = cfg.object_model {
        // The facing-camera fit only starts the plane fit. Where it leaves too few inliers (its
        // model cannot explain an oblique footprint), the plane fit starts from all samples
        // and classifies them itself.
        let up = Vector3::from(up_base);
        let start = match &facing {
            Ok((inliers, lm)) => Some((lm.theta, inliers.clone())),
            Err(RangingError::TooFewInliers { .. }) => Some((theta0, vec![true; n])),
            Err(_) => None,
        };
        if let Some((theta, inliers)) = start {
            if let Some(estimate) = plane_fit(pin, cfg, &pre, &inliers, &theta, up, keep_all) {
                return Ok(estimate);
            }
        }
    }
    let (inliers, lm) = facing?;
    let theta = lm.theta;
    let (width, height) = (theta[3], theta[4]);
    if !(width.is_finite() && height.is_finite() && width > 0.0 && height > 0.0) {
        return Err(RangingError::NonPhysicalEstimate {
            width_m: width,
            height_m: height,
        });
    }
    let last = n - 1;
    let depth_last = pre[last].depth(&theta);
    if !is_positive(depth_last) {
        return Err(RangingError::ObjectBehindCamera {
            index: last,
            depth_m: depth_last,
        });
    }

    // Covariance.
    let rcond = reciprocal_condition(&lm.normal);
    if rcond < 1.0 / cfg.max_condition_number {
        return Err(RangingError::IllConditioned {
            reciprocal_condition: rcond,
        });
    }
    let n_inliers = count(&inliers);
    let m = 4 * n_inliers;
    let variance_factor = lm.cost / (m as f64 - 5.0);
    let inverse = Cholesky::new(lm.normal)
        .ok_or(RangingError::IllConditioned {
            reciprocal_condition: rcond,
        })?
        .inverse();
    let covariance = if cfg.scale_covariance {
        inverse * variance_factor
    } else {
        inverse
    };
    let rms_residual_px = rms_px(&pre, &inliers, |s| eval(pin, s, &theta).map(|e| e.pred));
    Ok(assemble(
        &pre[last],
        &theta,
        covariance,
        FitSummary {
            inliers,
            rms_residual_px,
            variance_factor,
            iterations: lm.iterations,
            converged: lm.converged,
            sample_index: last,
        },
        ObjectModel::FacingCamera,
        None,
    ))
}
