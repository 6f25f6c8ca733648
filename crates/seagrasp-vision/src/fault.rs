//! Seeded fault injection around any [`Detector`], for robustness runs of the tracker and the
//! missions built on it.

use crate::detector::Detector;
use crate::types::{BoxPx, Class, Detection, APPEARANCE_LEN};
use crate::VisionError;
use image::RgbImage;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Poisson};

/// What faults to inject, and how often.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FaultConfig {
    /// Probability that each real detection is dropped.
    pub dropout_probability: f64,
    /// Mean number of false positives per frame (Poisson).
    pub false_positive_rate: f64,
    /// Sizes of false-positive boxes as fractions of the image's width and height: uniform in
    /// this range.
    pub false_positive_size: (f64, f64),
    /// Confidence of false positives: uniform in this range.
    pub false_positive_confidence: (f64, f64),
    /// Probability that each surviving real detection's box is inflated.
    pub inflate_probability: f64,
    /// Scale factor of an inflated box's width and height (about its centre): uniform in this
    /// range.
    pub inflate_scale: (f64, f64),
}

impl Default for FaultConfig {
    /// A moderate robustness profile: 10 % dropouts, 0.05 false positives per frame, 10 % of
    /// boxes inflated by 10–40 % (like a marker merged into the box).
    fn default() -> Self {
        Self {
            dropout_probability: 0.1,
            false_positive_rate: 0.05,
            false_positive_size: (0.05, 0.3),
            false_positive_confidence: (0.3, 0.9),
            inflate_probability: 0.1,
            inflate_scale: (1.1, 1.4),
        }
    }
}

impl FaultConfig {
    /// No faults at all (the wrapped detector's output passes through unchanged).
    pub fn none() -> Self {
        Self {
            dropout_probability: 0.0,
            false_positive_rate: 0.0,
            inflate_probability: 0.0,
            ..Self::default()
        }
    }

    /// Checks every probability, rate and range.
    ///
    /// # Errors
    /// [`VisionError::InvalidParameter`] naming the first bad field.
    pub fn validate(&self) -> Result<(), VisionError> {
        let bad = |name: &'static str, value: f64, reason: &'static str| {
            Err(VisionError::InvalidParameter {
                name,
                value,
                reason,
            })
        };
        for (name, p) in [
            ("dropout_probability", self.dropout_probability),
            ("inflate_probability", self.inflate_probability),
        ] {
            if !(p.is_finite() && (0.0..=1.0).contains(&p)) {
                return bad(name, p, "must be a probability in [0, 1]");
            }
        }
        if !(self.false_positive_rate.is_finite()
            && (0.0..=1000.0).contains(&self.false_positive_rate))
        {
            return bad(
                "false_positive_rate",
                self.false_positive_rate,
                "must be in [0, 1000] per frame",
            );
        }
        let ranges = [
            ("false_positive_size", self.false_positive_size, 0.0, 1.0),
            (
                "false_positive_confidence",
                self.false_positive_confidence,
                0.0,
                1.0,
            ),
            ("inflate_scale", self.inflate_scale, 0.0, 100.0),
        ];
        for (name, (lo, hi), min, max) in ranges {
            if !(lo.is_finite() && hi.is_finite() && min <= lo && lo <= hi && hi <= max) {
                return bad(name, lo, "needs min ≤ lo ≤ hi ≤ max (finite)");
            }
        }
        Ok(())
    }
}

/// Counts of what the injector did.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
pub struct FaultStats {
    /// Frames processed.
    pub frames: u64,
    /// Detections from the wrapped detector.
    pub real_detections: u64,
    /// Of those, dropped.
    pub dropped: u64,
    /// Of those kept, inflated.
    pub inflated: u64,
    /// False positives added.
    pub false_positives: u64,
}

/// Wraps a detector and corrupts its output, reproducibly from a seed.
#[derive(Debug, Clone)]
pub struct FaultInjector<D> {
    inner: D,
    config: FaultConfig,
    rng: ChaCha8Rng,
    stats: FaultStats,
}

impl<D: Detector> FaultInjector<D> {
    /// Wraps `inner`; the faults are drawn from `seed`.
    ///
    /// # Errors
    /// [`VisionError::InvalidParameter`] for a probability outside [0, 1], a negative rate or an
    /// inverted range.
    pub fn new(inner: D, config: FaultConfig, seed: u64) -> Result<Self, VisionError> {
        config.validate()?;
        Ok(Self {
            inner,
            config,
            rng: ChaCha8Rng::seed_from_u64(seed),
            stats: FaultStats::default(),
        })
    }

    /// What has been injected so far.
    pub fn stats(&self) -> &FaultStats {
        &self.stats
    }

    /// The wrapped detector.
    pub fn inner(&self) -> &D {
        &self.inner
    }

    /// The wrapped detector, mutable.
    pub fn inner_mut(&mut self) -> &mut D {
        &mut self.inner
    }

    /// Unwraps.
    pub fn into_inner(self) -> D {
        self.inner
    }

    fn uniform(&mut self, (lo, hi): (f64, f64)) -> f64 {
        if hi > lo {
            self.rng.random_range(lo..hi)
        } else {
            lo
        }
    }

    /// Applies the faults to one frame's detections (`width × height` image).
    pub fn corrupt(
        &mut self,
        detections: Vec<Detection>,
        width: u32,
        height: u32,
    ) -> Vec<Detection> {
        let c = self.config;
        self.stats.frames += 1;
        let mut out = Vec::with_capacity(detections.len());
        for mut d in detections {
            self.stats.real_detections += 1;
            // One draw per decision, always made, so the fault sequence depends only on the
            // seed and the number of detections.
            let drop = self.rng.random::<f64>() < c.dropout_probability;
            let inflate = self.rng.random::<f64>() < c.inflate_probability;
            let scale = self.uniform(c.inflate_scale);
            if drop {
                self.stats.dropped += 1;
                continue;
            }
            if inflate {
                self.stats.inflated += 1;
                d.bbox.w_px *= scale;
                d.bbox.h_px *= scale;
            }
            out.push(d);
        }
        let n_fp = if c.false_positive_rate > 0.0 {
            Poisson::new(c.false_positive_rate).map_or(0.0, |p| p.sample(&mut self.rng)) as u64
        } else {
            0
        };
        let (w, h) = (f64::from(width), f64::from(height));
        for _ in 0..n_fp {
            let bw = self.uniform(c.false_positive_size) * w;
            let bh = self.uniform(c.false_positive_size) * h;
            let u = self.uniform((bw / 2.0 - 0.5, (w - bw / 2.0 - 0.5).max(bw / 2.0 - 0.5)));
            let v = self.uniform((bh / 2.0 - 0.5, (h - bh / 2.0 - 0.5).max(bh / 2.0 - 0.5)));
            let class = if self.rng.random::<bool>() {
                Class::Fish
            } else {
                Class::FishSkeleton
            };
            let confidence = self.uniform(c.false_positive_confidence);
            let mut appearance = [0.0f32; APPEARANCE_LEN];
            for a in &mut appearance {
                *a = self.rng.random::<f32>();
            }
            let n = appearance
                .iter()
                .map(|x| x * x)
                .sum::<f32>()
                .sqrt()
                .max(1e-6);
            appearance = appearance.map(|x| x / n);
            out.push(Detection {
                bbox: BoxPx::new(u, v, bw, bh),
                class,
                confidence,
                appearance,
                outline: Vec::new(),
            });
            self.stats.false_positives += 1;
        }
        out
    }
}

impl<D: Detector> Detector for FaultInjector<D> {
    fn detect(&mut self, image: &RgbImage) -> Result<Vec<Detection>, VisionError> {
        let dets = self.inner.detect(image)?;
        Ok(self.corrupt(dets, image.width(), image.height()))
    }
}
