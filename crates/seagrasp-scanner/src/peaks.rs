//! Line extraction: the laser stripe's sub-pixel position in every image row.
//!
//! The stripe runs roughly along the image columns (the laser sheet contains the camera's `y`
//! axis), so each row crosses it once. Per row:
//!
//! 1. the row's maximum `m` and mean `μ` (vectorised passes over the 8-bit pixels); if
//!    `m − μ` is below `min_contrast_dn` the row has **no peak** (the stripe is too weak to
//!    stand out of the backscatter veil and noise);
//! 2. runs of pixels at or above half height `μ + (m − μ)/2`; runs closer than
//!    `merge_gap_px` are merged, runs wider than `max_width_px` are rejected (backscatter
//!    glow and glare are broad, a focused stripe is narrow);
//! 3. each surviving run is a peak candidate at its brightest pixel; **several** candidates
//!    are reported as such, and [`extract_rows`] keeps the strongest only if it is clearly
//!    stronger (`dominance` × the runner-up), otherwise drops the row as ambiguous;
//! 4. the sub-pixel position from the local background-subtracted profile with one of three
//!    estimators ([`PeakEstimator`]).

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use serde::{Deserialize, Serialize};

/// Sub-pixel peak estimators (Fisher & Naidu's comparison, 1996, covers all three).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum PeakEstimator {
    /// Centre of mass of the background-subtracted window `i ± half_window`.
    CentreOfMass,
    /// Parabola through the logarithms of the three samples around the maximum: exact for a
    /// sampled Gaussian, `δ = ½ (ln f₋ − ln f₊) / (ln f₋ − 2 ln f₀ + ln f₊)`.
    Gaussian,
    /// Blais & Rioux (1986): the zero crossing of the fourth-order derivative filter
    /// `g(i) = f(i−2) + f(i−1) − f(i+1) − f(i+2)`, linearly interpolated.
    BlaisRioux,
}

impl std::fmt::Display for PeakEstimator {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl PeakEstimator {
    /// All estimators.
    pub const ALL: [PeakEstimator; 3] = [Self::CentreOfMass, Self::Gaussian, Self::BlaisRioux];

    /// Kebab-case name.
    pub fn name(self) -> &'static str {
        match self {
            Self::CentreOfMass => "centre-of-mass",
            Self::Gaussian => "gaussian",
            Self::BlaisRioux => "blais-rioux",
        }
    }
}

/// Line-extraction parameters.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ExtractConfig {
    /// The sub-pixel estimator.
    pub estimator: PeakEstimator,
    /// Smallest `max − mean` of a row for it to have a peak, digital numbers.
    pub min_contrast_dn: f64,
    /// Widest half-height run accepted as a stripe, pixels.
    pub max_width_px: usize,
    /// Runs separated by fewer dark pixels than this are one peak.
    pub merge_gap_px: usize,
    /// Half window of the centre-of-mass estimator, pixels.
    pub half_window_px: usize,
    /// The strongest of several peaks is kept if it is this many times the runner-up.
    pub dominance: f64,
}

impl Default for ExtractConfig {
    fn default() -> Self {
        Self {
            estimator: PeakEstimator::Gaussian,
            min_contrast_dn: 25.0,
            max_width_px: 14,
            merge_gap_px: 2,
            half_window_px: 3,
            dominance: 1.5,
        }
    }
}

/// One peak candidate in a row.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Peak {
    /// Sub-pixel position along the row (pixel centres at integers), pixels.
    pub position_px: f64,
    /// Height above the row mean, digital numbers.
    pub amplitude_dn: f64,
    /// Width of the half-height run, pixels.
    pub width_px: usize,
}

/// What a row contains.
#[derive(Debug, Clone, PartialEq)]
pub enum RowPeaks {
    /// No stripe in this row.
    None,
    /// Exactly one stripe.
    One(Peak),
    /// Several candidates (inter-reflections, an occlusion edge), strongest first.
    Many(Vec<Peak>),
}

/// One extracted detection: row and sub-pixel column.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Detection {
    /// Image row `v`, pixels.
    pub row: u32,
    /// Sub-pixel column `u`, pixels.
    pub column_px: f64,
    /// Peak height above the row mean, digital numbers.
    pub amplitude_dn: f64,
}

/// Sub-pixel position of the peak at sample `i` of `profile` above background `bg`.
/// Returns `None` when the window leaves the profile or the estimator is undefined there.
pub fn subpixel(
    profile: &[f32],
    i: usize,
    bg: f32,
    estimator: PeakEstimator,
    half_window: usize,
) -> Option<f64> {
    let n = profile.len();
    let at = |k: usize| f64::from(profile[k] - bg);
    match estimator {
        PeakEstimator::CentreOfMass => {
            if i < half_window || i + half_window >= n {
                return None;
            }
            let (mut s, mut sx) = (0.0, 0.0);
            for k in i - half_window..=i + half_window {
                let w = at(k).max(0.0);
                s += w;
                sx += w * k as f64;
            }
            (s > 0.0).then(|| sx / s)
        }
        PeakEstimator::Gaussian => {
            if i == 0 || i + 1 >= n {
                return None;
            }
            let l = |k: usize| at(k).max(0.5).ln();
            let (a, b, c) = (l(i - 1), l(i), l(i + 1));
            let den = a - 2.0 * b + c;
            if den >= 0.0 {
                return None;
            }
            let d = 0.5 * (a - c) / den;
            (d.abs() <= 1.0).then_some(i as f64 + d)
        }
        PeakEstimator::BlaisRioux => {
            if i < 3 || i + 3 >= n {
                return None;
            }
            let g = |j: usize| at(j - 2) + at(j - 1) - at(j + 1) - at(j + 2);
            let (gm, g0, gp) = (g(i - 1), g(i), g(i + 1));
            // g < 0 left of the peak, > 0 right of it.
            let (j, ga, gb) = if g0 <= 0.0 {
                (i, g0, gp)
            } else {
                (i - 1, gm, g0)
            };
            if !(ga <= 0.0 && gb > 0.0) {
                return None;
            }
            Some(j as f64 + ga / (ga - gb))
        }
    }
}

/// Finds the peak candidates of one 8-bit row.
pub fn find_peaks(row: &[u8], config: &ExtractConfig) -> RowPeaks {
    let n = row.len();
    if n == 0 {
        return RowPeaks::None;
    }
    let max = row.iter().copied().max().unwrap_or(0);
    let sum: u32 = row.iter().map(|&v| u32::from(v)).sum();
    let mean = sum as f64 / n as f64;
    if f64::from(max) - mean < config.min_contrast_dn {
        return RowPeaks::None;
    }
    let thr = (mean + (f64::from(max) - mean) / 2.0).ceil().min(255.0) as u8;
    // Runs at or above the threshold, skipping 32-pixel chunks that lie wholly below it.
    let mut runs: Vec<(usize, usize)> = Vec::new();
    let mut start: Option<usize> = None;
    let mut last_end = 0usize;
    let mut k = 0usize;
    while k < n {
        let end = (k + 32).min(n);
        let chunk = &row[k..end];
        if start.is_none() && chunk.iter().copied().max().unwrap_or(0) < thr {
            k = end;
            continue;
        }
        for (off, &v) in chunk.iter().enumerate() {
            let idx = k + off;
            match (start, v >= thr) {
                (None, true) => {
                    if let Some(prev) = runs.last_mut() {
                        if idx - last_end <= config.merge_gap_px {
                            start = Some(prev.0);
                            runs.pop();
                            continue;
                        }
                    }
                    start = Some(idx);
                }
                (Some(s), false) => {
                    runs.push((s, idx));
                    last_end = idx;
                    start = None;
                }
                _ => {}
            }
        }
        k = end;
    }
    if let Some(s) = start {
        runs.push((s, n));
    }
    let mut peaks: Vec<Peak> = Vec::new();
    for (s, e) in runs {
        let width = e - s;
        if width > config.max_width_px {
            continue;
        }
        let (mut best, mut bv) = (s, 0u8);
        for (i, &v) in row[s..e].iter().enumerate() {
            if v > bv {
                bv = v;
                best = s + i;
            }
        }
        // Local background: the lowest sample within the window's reach either side.
        let reach = config.half_window_px.max(3) + 3;
        let lo = best.saturating_sub(reach);
        let hi = (best + reach + 1).min(n);
        let bg = row[lo..hi].iter().copied().min().unwrap_or(0);
        let prof: Vec<f32> = row[lo..hi].iter().map(|&v| f32::from(v)).collect();
        if let Some(p) = subpixel(
            &prof,
            best - lo,
            f32::from(bg),
            config.estimator,
            config.half_window_px,
        ) {
            peaks.push(Peak {
                position_px: p + lo as f64,
                amplitude_dn: f64::from(bv) - mean,
                width_px: width,
            });
        }
    }
    peaks.sort_by(|a, b| b.amplitude_dn.total_cmp(&a.amplitude_dn));
    match peaks.len() {
        0 => RowPeaks::None,
        1 => RowPeaks::One(peaks[0]),
        _ => RowPeaks::Many(peaks),
    }
}

/// Extracts the stripe from an 8-bit image of `width` columns stored row-major, one
/// detection per row at most (module docs for the multiple-peak policy).
pub fn extract_rows(pixels: &[u8], width: usize, config: &ExtractConfig) -> Vec<Detection> {
    if width == 0 {
        return Vec::new();
    }
    let mut out = Vec::new();
    for (v, row) in pixels.chunks_exact(width).enumerate() {
        let peak = match find_peaks(row, config) {
            RowPeaks::None => continue,
            RowPeaks::One(p) => p,
            RowPeaks::Many(ps) => {
                if ps[0].amplitude_dn >= config.dominance * ps[1].amplitude_dn {
                    ps[0]
                } else {
                    continue;
                }
            }
        };
        out.push(Detection {
            row: v as u32,
            column_px: peak.position_px,
            amplitude_dn: peak.amplitude_dn,
        });
    }
    out
}

/// Bias and spread of one estimator on synthetic stripes.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct EstimatorStats {
    /// The estimator.
    pub estimator: PeakEstimator,
    /// Gaussian σ of the stripe cross-profile, pixels.
    pub sigma_px: f64,
    /// Additive noise σ, digital numbers.
    pub noise_dn: f64,
    /// Mean error (estimate − truth), pixels.
    pub bias_px: f64,
    /// Standard deviation of the error, pixels.
    pub sd_px: f64,
    /// Largest absolute error, pixels.
    pub max_abs_px: f64,
    /// Profiles on which the estimator gave no answer.
    pub failures: usize,
    /// Profiles tried.
    pub trials: usize,
}

/// Synthetic-profile experiment: a Gaussian stripe of peak `amplitude_dn` over
/// `background_dn`, centre uniformly random in a pixel (the known sub-pixel truth), sampled at
/// pixel centres, with additive Gaussian noise `noise_dn` and 8-bit quantisation; each
/// estimator runs through [`find_peaks`] as in a scan.
pub fn measure_estimators(
    sigma_px: f64,
    amplitude_dn: f64,
    background_dn: f64,
    noise_dn: f64,
    trials: usize,
    seed: u64,
) -> Vec<EstimatorStats> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let noise = (noise_dn.is_finite() && noise_dn > 0.0)
        .then(|| Normal::new(0.0, noise_dn).ok())
        .flatten();
    let n = 64usize;
    let mut errors: Vec<Vec<f64>> = vec![Vec::new(); 3];
    let mut failures = [0usize; 3];
    let mut row = vec![0u8; n];
    for _ in 0..trials {
        let x0 = 31.0 + rng.random::<f64>();
        for (j, px) in row.iter_mut().enumerate() {
            let d = (j as f64 - x0) / sigma_px;
            let n = noise.map_or(0.0, |g| g.sample(&mut rng));
            let v = background_dn + amplitude_dn * (-0.5 * d * d).exp() + n;
            *px = v.round().clamp(0.0, 255.0) as u8;
        }
        for (k, est) in PeakEstimator::ALL.iter().enumerate() {
            let cfg = ExtractConfig {
                estimator: *est,
                min_contrast_dn: 5.0,
                max_width_px: n,
                half_window_px: (2.0 * sigma_px).ceil() as usize,
                ..ExtractConfig::default()
            };
            match find_peaks(&row, &cfg) {
                RowPeaks::One(p) => errors[k].push(p.position_px - x0),
                RowPeaks::Many(ps) => errors[k].push(ps[0].position_px - x0),
                RowPeaks::None => failures[k] += 1,
            }
        }
    }
    PeakEstimator::ALL
        .iter()
        .enumerate()
        .map(|(k, est)| {
            let e = &errors[k];
            let m = e.len().max(1) as f64;
            let bias = e.iter().sum::<f64>() / m;
            let var = e.iter().map(|x| (x - bias).powi(2)).sum::<f64>() / (m - 1.0).max(1.0);
            EstimatorStats {
                estimator: *est,
                sigma_px,
                noise_dn,
                bias_px: bias,
                sd_px: var.sqrt(),
                max_abs_px: e.iter().fold(0.0f64, |a, x| a.max(x.abs())),
                failures: failures[k],
                trials,
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn gaussian(n: usize, x0: f64, sigma: f64, amp: f64) -> Vec<f32> {
        (0..n)
            .map(|j| (amp * (-0.5 * ((j as f64 - x0) / sigma).powi(2)).exp()) as f32)
            .collect()
    }

    #[test]
    fn gaussian_estimator_is_exact_on_a_sampled_gaussian() {
        for x0 in [10.0, 10.23, 10.5, 10.77] {
            let p = gaussian(21, x0, 1.6, 200.0);
            let i = (x0.round()) as usize;
            let e = subpixel(&p, i, 0.0, PeakEstimator::Gaussian, 3).unwrap();
            // f32 samples: exact up to single-precision logarithms.
            assert!((e - x0).abs() < 1e-4, "{e} vs {x0}");
        }
    }

    #[test]
    fn symmetric_profiles_give_the_centre_for_every_estimator() {
        // Centred on a pixel: CoM and Gaussian exact by symmetry.
        let p = gaussian(21, 10.0, 1.5, 200.0);
        for est in [PeakEstimator::CentreOfMass, PeakEstimator::Gaussian] {
            assert!((subpixel(&p, 10, 0.0, est, 4).unwrap() - 10.0).abs() < 1e-9);
        }
        // Centred between pixels: Blais–Rioux's g(10) = −g(11), zero crossing at 10.5.
        let p = gaussian(21, 10.5, 1.5, 200.0);
        let e = subpixel(&p, 10, 0.0, PeakEstimator::BlaisRioux, 3).unwrap();
        assert!((e - 10.5).abs() < 1e-9, "{e}");
    }

    #[test]
    fn rows_without_with_and_with_two_peaks() {
        let cfg = ExtractConfig::default();
        let mut row = vec![20u8; 200];
        assert_eq!(find_peaks(&row, &cfg), RowPeaks::None);
        for (j, v) in gaussian(200, 60.3, 1.5, 180.0).iter().enumerate() {
            row[j] = (20.0 + v).round() as u8;
        }
        let RowPeaks::One(p) = find_peaks(&row, &cfg) else {
            panic!("expected one peak")
        };
        assert!((p.position_px - 60.3).abs() < 0.05, "{p:?}");
        for (j, v) in gaussian(200, 140.0, 1.5, 150.0).iter().enumerate() {
            row[j] = row[j].saturating_add(v.round() as u8);
        }
        let RowPeaks::Many(ps) = find_peaks(&row, &cfg) else {
            panic!("expected two peaks")
        };
        assert_eq!(ps.len(), 2);
        // 180 vs 150 is not dominant at 1.5: the row is dropped as ambiguous.
        assert!(extract_rows(&row, 200, &cfg).is_empty());
        // A broad backscatter glow is no stripe.
        let glow: Vec<u8> = gaussian(200, 100.0, 20.0, 120.0)
            .iter()
            .map(|v| (10.0 + v) as u8)
            .collect();
        assert_eq!(find_peaks(&glow, &cfg), RowPeaks::None);
    }

    #[test]
    fn noisy_estimators_are_unbiased_to_a_few_hundredths() {
        let stats = measure_estimators(1.5, 150.0, 15.0, 2.0, 400, 7);
        for s in &stats {
            assert!(s.bias_px.abs() < 0.03, "{s:?}");
            assert!(s.sd_px < 0.1 && s.failures == 0, "{s:?}");
        }
    }
}
