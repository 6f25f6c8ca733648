//! Paper 1's size and distance estimator (§IV, Eqs. (1)–(13)), implemented as written, with
//! the documented fixes of its known slips.

use crate::model::Pinhole;
use crate::samples::SampleBuffer;
use crate::types::validate_samples;
use crate::{ObjectEstimate, RangeEstimator, RangingError, Sample};
use seagrasp_geometry::{CameraModel, Point3, Vector3};
use serde::{Deserialize, Serialize};

/// Thresholds of [`PaperEstimator`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PaperConfig {
    /// Camera positions closer than this (metres) count as the same position. Default 1 mm.
    pub min_baseline_m: f64,
    /// A pair of samples whose axial displacement |Δx_ij| is below this (metres) is skipped:
    /// Eqs. (4)–(5) need motion along the optical axis. Default 1 mm.
    pub min_axial_displacement_m: f64,
    /// A pair whose widths or heights differ by no more than this (pixels) is skipped: Eqs.
    /// (4)–(5) divide by `w_i − w_j` and `h_i − h_j`. Default 1e-6 px.
    pub min_size_change_px: f64,
}

impl Default for PaperConfig {
    fn default() -> Self {
        Self {
            min_baseline_m: 1e-3,
            min_axial_displacement_m: 1e-3,
            min_size_change_px: 1e-6,
        }
    }
}

impl PaperConfig {
    /// Checks that every threshold is finite and non-negative.
    ///
    /// # Errors
    /// [`RangingError::InvalidConfig`] naming the first bad threshold.
    pub fn validate(&self) -> Result<(), RangingError> {
        for (name, value) in [
            ("min_baseline_m", self.min_baseline_m),
            ("min_axial_displacement_m", self.min_axial_displacement_m),
            ("min_size_change_px", self.min_size_change_px),
        ] {
            if !(value.is_finite() && value >= 0.0) {
                return Err(RangingError::InvalidConfig {
                    name,
                    value,
                    reason: "threshold must be finite and non-negative",
                });
            }
        }
        Ok(())
    }
}

/// The result of [`PaperEstimator`]: the object's size from all pairs and its position seen from
/// one sample (the latest unless asked otherwise).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PaperEstimate {
    /// Ŵ, the mean of Eq. (4) over the used pairs (Eq. (6)), metres.
    pub width_m: f64,
    /// Ĥ, the mean of Eq. (5) (with heights) over the used pairs (Eq. (7)), metres.
    pub height_m: f64,
    /// Eq. (9): the distance along the optical axis of sample `sample_index`, metres.
    pub distance_m: f64,
    /// `(x, y, z)` of the object in that sample's camera frame 8 (x from Eq. (9), y and z from
    /// the pinhole form of Eqs. (10)–(13)), metres.
    pub position_camera_m: Vector3,
    /// The same point in the arm's base frame, `base_from_camera · (x, y, z)` (Eq. (16)), metres.
    pub position_base_m: Point3,
    /// The sample the position refers to.
    pub sample_index: usize,
    /// Number of samples n_s.
    pub n_samples: usize,
    /// Pairs that entered the means (pairs without axial motion or size change are skipped).
    pub pairs_used: usize,
    /// n_c = (n_s² − n_s)/2, Eq. (8).
    pub pairs_total: usize,
}

/// Running sums over pairs, shared by the incremental and the batch paths.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
struct PairSums {
    sum_width_m: f64,
    sum_height_m: f64,
    pairs_used: usize,
    pairs_with_axial_motion: usize,
    max_baseline_m: f64,
    max_abs_axial_m: f64,
}

impl PairSums {
    /// Adds the pair (i, j), i earlier than j.
    fn add(&mut self, pin: &Pinhole, cfg: &PaperConfig, si: &Sample, sj: &Sample) {
        let pi = si.base_from_camera.translation.vector;
        let pj = sj.base_from_camera.translation.vector;
        let baseline = (pj - pi).norm();
        self.max_baseline_m = self.max_baseline_m.max(baseline);
        // Δx_ij = x_j − x_i, the change of the distance to the object along the optical axis of
        // sample i: moving towards the object (along +a_i) decreases x.
        let axis_i = si.base_from_camera.rotation * Vector3::x();
        let dx = -(pj - pi).dot(&axis_i);
        self.max_abs_axial_m = self.max_abs_axial_m.max(dx.abs());
        if dx.abs() < cfg.min_axial_displacement_m || baseline < cfg.min_baseline_m {
            return;
        }
        self.pairs_with_axial_motion += 1;
        let (wi, wj) = (si.box_px.w_px, sj.box_px.w_px);
        let (hi, hj) = (si.box_px.h_px, sj.box_px.h_px);
        if (wi - wj).abs() <= cfg.min_size_change_px || (hi - hj).abs() <= cfg.min_size_change_px {
            return;
        }
        // Eq. (4), f = fx.
        let width = wj * wi * dx / (pin.fx * (wi - wj));
        // Eq. (5) with the heights (the paper's text repeats the widths, a known slip), f = fy.
        let height = hj * hi * dx / (pin.fy * (hi - hj));
        self.sum_width_m += width;
        self.sum_height_m += height;
        self.pairs_used += 1;
    }
}

/// Eqs. (9)–(13): distance and position of the object seen from `sample`, given Ŵ and Ĥ.
///
/// Eq. (9) with `f = fx` for the width term and `f = fy` for the height term:
/// `x = (Ŵ·fx/w + Ĥ·fy/h)/2`. Eqs. (10)–(13), written consistently, are the pinhole model
/// `y = x·(u − cx)/fx`, `z = x·(v − cy)/fy` (see the crate docs for the derivation).
fn locate(pin: &Pinhole, width_m: f64, height_m: f64, sample: &Sample) -> (f64, Vector3, Point3) {
    let b = &sample.box_px;
    let x = 0.5 * (width_m * pin.fx / b.w_px + height_m * pin.fy / b.h_px);
    let y = x * (b.u_px - pin.cx) / pin.fx;
    let z = x * (b.v_px - pin.cy) / pin.fy;
    let cam = Vector3::new(x, y, z);
    let base = sample.base_from_camera * Point3::from(cam);
    (x, cam, base)
}

fn finish(
    pin: &Pinhole,
    cfg: &PaperConfig,
    sums: &PairSums,
    samples: &[Sample],
    index: usize,
) -> Result<PaperEstimate, RangingError> {
    let n = samples.len();
    if n < 2 {
        return Err(RangingError::TooFewSamples {
            got: n,
            required: 2,
        });
    }
    let sample = samples
        .get(index)
        .ok_or(RangingError::SampleIndexOutOfRange { index, len: n })?;
    if sums.max_baseline_m < cfg.min_baseline_m {
        return Err(RangingError::NoDistinctPositions {
            max_baseline_m: sums.max_baseline_m,
            threshold_m: cfg.min_baseline_m,
        });
    }
    if sums.pairs_with_axial_motion == 0 {
        return Err(RangingError::NoAxialMotion {
            max_axial_displacement_m: sums.max_abs_axial_m,
            threshold_m: cfg.min_axial_displacement_m,
        });
    }
    if sums.pairs_used == 0 {
        return Err(RangingError::NoSizeChange {
            pairs_with_axial_motion: sums.pairs_with_axial_motion,
            threshold_px: cfg.min_size_change_px,
        });
    }
    // Eqs. (6)–(7) as intended: the mean over unordered pairs {i, j}. (The paper's double sum
    // over i and j ≠ i visits every unordered pair twice but divides by n_c, the number of
    // unordered pairs, Eq. (8); taken literally it would double the size.)
    let used = sums.pairs_used as f64;
    let width_m = sums.sum_width_m / used;
    let height_m = sums.sum_height_m / used;
    if !(width_m.is_finite() && height_m.is_finite() && width_m > 0.0 && height_m > 0.0) {
        return Err(RangingError::NonPhysicalEstimate { width_m, height_m });
    }
    let (distance_m, position_camera_m, position_base_m) = locate(pin, width_m, height_m, sample);
    Ok(PaperEstimate {
        width_m,
        height_m,
        distance_m,
        position_camera_m,
        position_base_m,
        sample_index: index,
        n_samples: n,
        pairs_used: sums.pairs_used,
        pairs_total: n * (n - 1) / 2,
    })
}

/// Paper 1's estimator (§IV), incremental: push samples as the arm stops at each position and
/// ask for an estimate after each, as the mission's Distance mode does.
///
/// For every pair (i, j), i pushed before j, the displacement along the optical axis of sample i,
/// `Δx_ij = −(p_j − p_i)·a_i`, gives `Ŵ_ij` by Eq. (4) (with `f = fx`) and `Ĥ_ij` by Eq. (5)
/// (with the heights and `f = fy`); the size is their mean over all pairs, Eqs. (6)–(8); the
/// distance of the latest (or any) sample follows from Eq. (9) and the lateral offsets from the
/// pinhole form of Eqs. (10)–(13). Pairs with |Δx_ij| below
/// [`PaperConfig::min_axial_displacement_m`] or without a change of w and h are skipped (the
/// paper does not say what to do with them; [`PaperEstimate::pairs_used`] reports how many
/// remained). Each push costs O(n) and every estimate O(1): the pair sums are kept.
///
/// The estimator assumes what the paper assumes: the object is fixed, the camera keeps its
/// orientation and moves along its optical axis, and the object is centred (off-axis objects are
/// fine as long as the orientation is kept).
#[derive(Debug, Clone)]
pub struct PaperEstimator {
    pin: Pinhole,
    config: PaperConfig,
    samples: SampleBuffer,
    sums: PairSums,
}

impl PaperEstimator {
    /// An empty estimator for `camera` (its pinhole intrinsics; boxes must be undistorted).
    ///
    /// # Errors
    /// [`RangingError::InvalidCamera`] or [`RangingError::InvalidConfig`].
    pub fn new(camera: &CameraModel, config: PaperConfig) -> Result<Self, RangingError> {
        config.validate()?;
        Ok(Self {
            pin: Pinhole::from_camera(camera)?,
            config,
            samples: SampleBuffer::new(),
            sums: PairSums::default(),
        })
    }

    /// Adds a sample, pairing it with every earlier one. On error the estimator is unchanged.
    ///
    /// # Errors
    /// [`RangingError::InvalidSample`] or [`RangingError::TimeNotIncreasing`].
    pub fn push(&mut self, sample: Sample) -> Result<(), RangingError> {
        self.samples.push(sample)?;
        if let Some((latest, earlier)) = self.samples.split_last() {
            for e in earlier {
                self.sums.add(&self.pin, &self.config, e, latest);
            }
        }
        Ok(())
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
        self.sums = PairSums::default();
    }

    /// The configuration.
    pub fn config(&self) -> &PaperConfig {
        &self.config
    }

    /// The estimate with the position seen from the latest sample.
    ///
    /// # Errors
    /// [`RangingError::TooFewSamples`], [`RangingError::NoDistinctPositions`],
    /// [`RangingError::NoAxialMotion`], [`RangingError::NoSizeChange`],
    /// [`RangingError::NonPhysicalEstimate`].
    pub fn estimate(&self) -> Result<PaperEstimate, RangingError> {
        self.estimate_for_sample(self.samples.len().saturating_sub(1))
    }

    /// The estimate with the position seen from sample `index` (Eq. (9) uses its box).
    ///
    /// # Errors
    /// As [`Self::estimate`], and [`RangingError::SampleIndexOutOfRange`].
    pub fn estimate_for_sample(&self, index: usize) -> Result<PaperEstimate, RangingError> {
        finish(
            &self.pin,
            &self.config,
            &self.sums,
            self.samples.as_slice(),
            index,
        )
    }
}

impl RangeEstimator for PaperEstimator {
    fn push(&mut self, sample: Sample) -> Result<(), RangingError> {
        PaperEstimator::push(self, sample)
    }

    fn samples(&self) -> &[Sample] {
        PaperEstimator::samples(self)
    }

    fn object_estimate(&self) -> Result<ObjectEstimate, RangingError> {
        let e = self.estimate()?;
        Ok(ObjectEstimate {
            width_m: e.width_m,
            height_m: e.height_m,
            distance_m: e.distance_m,
            position_base_m: e.position_base_m,
            position_std_m: None,
            footprint_m: None,
        })
    }

    fn clear(&mut self) {
        self.samples.clear();
        self.sums = PairSums::default();
    }
}

/// Paper 1's estimator on a whole sequence at once (see [`PaperEstimator`]), position seen from
/// the latest sample. Gives the same result as pushing the samples one by one.
///
/// # Errors
/// As [`PaperEstimator::new`], [`PaperEstimator::push`] and [`PaperEstimator::estimate`].
pub fn paper_estimate(
    camera: &CameraModel,
    config: &PaperConfig,
    samples: &[Sample],
) -> Result<PaperEstimate, RangingError> {
    paper_estimate_for_sample(camera, config, samples, samples.len().saturating_sub(1))
}

/// [`paper_estimate`] with the position seen from sample `index`.
///
/// # Errors
/// As [`paper_estimate`], and [`RangingError::SampleIndexOutOfRange`].
pub fn paper_estimate_for_sample(
    camera: &CameraModel,
    config: &PaperConfig,
    samples: &[Sample],
    index: usize,
) -> Result<PaperEstimate, RangingError> {
    config.validate()?;
    let pin = Pinhole::from_camera(camera)?;
    validate_samples(samples)?;
    let mut sums = PairSums::default();
    for (i, si) in samples.iter().enumerate() {
        for sj in &samples[i + 1..] {
            sums.add(&pin, config, si, sj);
        }
    }
    finish(&pin, config, &sums, samples, index)
}
