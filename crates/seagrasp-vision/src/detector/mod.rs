//! The [`Detector`] trait and the classical (no-learning) detector of the blue fish and the
//! off-white fish skeleton. The pipeline and the classifier's features are described in the
//! crate documentation.
//!
//! One file per stage: `planes` (sRGB decoding, smoothing, chroma and log-luminance),
//! `scores` (pixel scores against the background model and hysteresis), `morphology`
//! (dilation, closing and run-labelled connected components) and `classifier` (component
//! statistics, features, convex hull and outline, the linear classifier).
//!
//! The per-pixel loops of `planes` and `scores` run 8 lanes wide where the CPU has AVX2
//! ([`seagrasp_geometry::simd`]): the same code and the same IEEE operations, so detections
//! are identical either way (test `avx2_and_portable_paths_detect_identically`).

mod classifier;
mod morphology;
mod planes;
mod scores;

pub use classifier::{Candidate, ClassifierWeights, ComponentFeatures, FEATURE_LEN};

use crate::background::{CellModel, Planes};
use crate::types::{Class, Detection};
use crate::VisionError;
use classifier::{component_stats, CompStats};
use image::{GrayImage, RgbImage};
use morphology::{close_square, dilate_square, label_runs};
use planes::srgb_lut;
use scores::{subsample, upsample};

/// Anything that turns an image into detections.
pub trait Detector {
    /// Detects fish and fish skeletons in `image`.
    ///
    /// # Errors
    /// Implementation-specific; [`ClassicalDetector`] rejects empty or oversized images.
    fn detect(&mut self, image: &RgbImage) -> Result<Vec<Detection>, VisionError>;
}

impl<D: Detector + ?Sized> Detector for Box<D> {
    fn detect(&mut self, image: &RgbImage) -> Result<Vec<Detection>, VisionError> {
        (**self).detect(image)
    }
}

/// Parameters of [`ClassicalDetector`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ClassicalConfig {
    /// Side of a background cell, pixels (sampled on every `cell_px / 8`-th row and column).
    /// 24 by default: on 200 seeded views each (seeds 1 and 5) the same recall as 16 (all
    /// 200 objects at IoU ≥ 0.7) with the same median IoU (0.980) and one stray detection in
    /// the 400 views against none, at ~60 % of the cost.
    pub cell_px: u32,
    /// Hysteresis: a foreground region must contain a pixel at least this many noise scales
    /// away from the background …
    pub strong_sigma: f32,
    /// … and consists of connected pixels at least this many noise scales away.
    pub weak_sigma: f32,
    /// Minimum blue chroma excess `(B − R)/(R + G + B)` over the background for a blue pixel.
    pub min_blue_excess: f32,
    /// Minimum log-luminance excess over the background's upper envelope for a bright pixel.
    pub min_bright_excess: f32,
    /// Minimum warm chroma excess (negative blue) for a warm pixel.
    pub min_warm_excess: f32,
    /// Radius of the morphological closing that joins fragments (L∞, pixels).
    pub close_radius_px: u8,
    /// Components with fewer foreground pixels are dropped.
    pub min_area_px: u32,
    /// Detections below this confidence are dropped.
    pub min_confidence: f64,
    /// The classifier.
    pub weights: ClassifierWeights,
}

impl Default for ClassicalConfig {
    fn default() -> Self {
        Self {
            cell_px: 24,
            strong_sigma: 6.0,
            weak_sigma: 3.0,
            min_blue_excess: 0.03,
            min_bright_excess: 0.06,
            min_warm_excess: 0.04,
            close_radius_px: 2,
            min_area_px: 120,
            min_confidence: 0.2,
            weights: ClassifierWeights::default(),
        }
    }
}

impl ClassicalConfig {
    fn validate(&self) -> Result<(), VisionError> {
        let bad = |name: &'static str, value: f64, reason: &'static str| {
            Err(VisionError::InvalidParameter {
                name,
                value,
                reason,
            })
        };
        if !(4..=128).contains(&self.cell_px) {
            return bad("cell_px", f64::from(self.cell_px), "must be in [4, 128]");
        }
        for (name, v) in [
            ("strong_sigma", self.strong_sigma),
            ("weak_sigma", self.weak_sigma),
            ("min_blue_excess", self.min_blue_excess),
            ("min_bright_excess", self.min_bright_excess),
            ("min_warm_excess", self.min_warm_excess),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return bad(name, f64::from(v), "must be finite and ≥ 0");
            }
        }
        if self.weak_sigma > self.strong_sigma {
            return bad(
                "weak_sigma",
                f64::from(self.weak_sigma),
                "must not exceed strong_sigma",
            );
        }
        if !(self.min_confidence.is_finite() && (0.0..=1.0).contains(&self.min_confidence)) {
            return bad("min_confidence", self.min_confidence, "must be in [0, 1]");
        }
        if self
            .weights
            .fish
            .iter()
            .chain(&self.weights.skeleton)
            .any(|w| !w.is_finite())
        {
            return bad("weights", f64::NAN, "classifier weights must be finite");
        }
        Ok(())
    }
}

/// The classical detector: background model, hysteresis thresholds on chroma and luminance
/// excess, morphology, connected components and a shape + colour classifier (crate docs).
///
/// It keeps its buffers between frames, so one detector per camera stream.
#[derive(Debug, Clone)]
pub struct ClassicalDetector {
    config: ClassicalConfig,
    lut: [f32; 256],
    candidates: Vec<Candidate>,
    mask: GrayImage,
    /// One row of the background's per-pixel maps `[br, env, σ_br, σ_l]`.
    bg: [Vec<f32>; 4],
    /// Scratch rows of [`ClassicalDetector::planes`] (the blur's ring of rows, a decoded row,
    /// a blurred row), kept between frames so a frame allocates nothing there.
    scratch: [Vec<f32>; 3],
    /// The last frame's planes, their buffers re-used by the next.
    planes: Planes,
}

/// Per-pixel classes of the foreground masks.
const PX_BLUE: u8 = 1;
const PX_BONE: u8 = 2;
/// Bit set on strong (seed) pixels during hysteresis.
const PX_STRONG: u8 = 4;

impl Default for ClassicalDetector {
    fn default() -> Self {
        Self::with_valid_config(ClassicalConfig::default())
    }
}

impl ClassicalDetector {
    /// A detector with `config`.
    ///
    /// # Errors
    /// [`VisionError::InvalidParameter`] for an out-of-range parameter.
    pub fn new(config: ClassicalConfig) -> Result<Self, VisionError> {
        config.validate()?;
        Ok(Self::with_valid_config(config))
    }

    fn with_valid_config(config: ClassicalConfig) -> Self {
        Self {
            config,
            lut: srgb_lut(),
            candidates: Vec::new(),
            mask: GrayImage::new(0, 0),
            bg: Default::default(),
            scratch: Default::default(),
            planes: Planes::default(),
        }
    }

    /// The configuration.
    pub fn config(&self) -> &ClassicalConfig {
        &self.config
    }

    /// Every component of the last image that passed the minimum area, with its features and
    /// class probabilities, whether it became a detection or not.
    pub fn candidates(&self) -> &[Candidate] {
        &self.candidates
    }

    /// The last image's foreground mask after morphology (255 foreground).
    pub fn foreground_mask(&self) -> &GrayImage {
        &self.mask
    }
}

impl Detector for ClassicalDetector {
    fn detect(&mut self, image: &RgbImage) -> Result<Vec<Detection>, VisionError> {
        let (wu, hu) = image.dimensions();
        if wu < 8 || hu < 8 {
            return Err(VisionError::ImageSize {
                width_px: wu,
                height_px: hu,
                reason: "the detector needs at least 8 × 8 pixels",
            });
        }
        if u64::from(wu) * u64::from(hu) > 1 << 26 {
            return Err(VisionError::ImageSize {
                width_px: wu,
                height_px: hu,
                reason: "more than 2^26 pixels",
            });
        }
        let mut planes = std::mem::take(&mut self.planes);
        self.planes(image, &mut planes);
        let result = self.detect_planes(&planes);
        self.planes = planes;
        result
    }
}

impl ClassicalDetector {
    /// [`Detector::detect`] on the image's planes.
    fn detect_planes(&mut self, planes: &Planes) -> Result<Vec<Detection>, VisionError> {
        let (w, h) = (planes.width, planes.height);
        let (wu, hu) = (w as u32, h as u32);
        let cfg = self.config;
        let cell = cfg.cell_px as usize;
        self.candidates.clear();
        // Pass 1 on all pixels; pass 2 with the pass-1 foreground (dilated by half a cell)
        // excluded from the background statistics.
        let Some(model1) = CellModel::estimate(planes, cell, None) else {
            self.mask = GrayImage::new(wu, hu);
            return Ok(Vec::new());
        };
        // Pass 1 only feeds the exclusion mask, which is dilated by half a cell: classify
        // every second row and column (a quarter of the pixels) and dilate on that grid
        // (whole-resolution for an odd cell side, which has no exact half).
        let exclude = if cell % 2 == 0 {
            let (coarse, coarse_model) = subsample(planes, &model1);
            let px1 = self.classify_pixels(&coarse, &coarse_model);
            upsample(
                &dilate_square(&px1, coarse.width, coarse.height, cell.div_ceil(4)),
                coarse.width,
                w,
                h,
            )
        } else {
            let px1 = self.classify_pixels(planes, &model1);
            dilate_square(&px1, w, h, cell / 2)
        };
        // With nothing to exclude the second estimate would reproduce the first exactly.
        let model = if exclude.iter().any(|&e| e != 0) {
            CellModel::re_estimate(planes, &model1, &exclude).unwrap_or(model1)
        } else {
            model1
        };
        let px = self.classify_pixels(planes, &model);

        // Everything from here on works in the foreground's bounding box, grown by twice the
        // closing radius: the closing cannot reach further (its dilation adds `r`, and the
        // erosion of a pixel within `r` of the foreground looks `r` further), so the result
        // is the same as on the whole image, at the cost of the foreground's extent.
        let r = usize::from(cfg.close_radius_px);
        let mut extent: Option<[usize; 4]> = None;
        for (v, row) in px.chunks_exact(w).enumerate() {
            if let (Some(a), Some(b)) = (
                row.iter().position(|&p| p != 0),
                row.iter().rposition(|&p| p != 0),
            ) {
                extent = Some(match extent {
                    Some([x0, x1, y0, _]) => [x0.min(a), x1.max(b), y0, v],
                    None => [a, b, v, v],
                });
            }
        }
        let Some([x0, x1, y0, y1]) = extent else {
            self.mask = GrayImage::new(wu, hu);
            return Ok(Vec::new());
        };
        let (x0, y0) = (x0.saturating_sub(2 * r), y0.saturating_sub(2 * r));
        let (x1, y1) = ((x1 + 2 * r).min(w - 1), (y1 + 2 * r).min(h - 1));
        let (cw, ch) = (x1 - x0 + 1, y1 - y0 + 1);
        let mut crop = Vec::with_capacity(cw * ch);
        for row in px.chunks_exact(w).skip(y0).take(ch) {
            crop.extend_from_slice(&row[x0..=x1]);
        }
        // Morphology: close to join fragments (thin ribs onto the spine, noisy edges).
        let closed = if r > 0 {
            close_square(&crop, cw, ch, r)
        } else {
            crop
        };
        let mut mask = GrayImage::new(wu, hu);
        for (dst, src) in mask
            .chunks_exact_mut(w)
            .skip(y0)
            .zip(closed.chunks_exact(cw))
        {
            for (d, &s) in dst[x0..=x1].iter_mut().zip(src) {
                *d = if s != 0 { 255 } else { 0 };
            }
        }
        let (runs, n_labels) = label_runs(&closed, cw, ch);
        let stats = component_stats(&runs, n_labels, [x0, y0, x1], &px, planes, &model);
        let mut out = Vec::new();
        for s in stats.iter().skip(1) {
            if s.n < cfg.min_area_px {
                continue;
            }
            let hull = s.hull();
            let features = s.features(&hull);
            let p = features.probabilities(&cfg.weights);
            let bbox = s.bbox();
            self.candidates.push(Candidate {
                bbox,
                features,
                probabilities: p,
            });
            let (class, conf) = if p[0] >= p[1] {
                (Class::Fish, p[0])
            } else {
                (Class::FishSkeleton, p[1])
            };
            if conf >= p[2] && conf >= cfg.min_confidence {
                out.push(Detection {
                    bbox,
                    class,
                    confidence: conf,
                    appearance: s.appearance(),
                    outline: CompStats::outline(&hull, &bbox),
                });
            }
        }
        out.sort_by(|a, b| b.confidence.total_cmp(&a.confidence));
        self.mask = mask;
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::types::BoxPx;
    use rand::{Rng, SeedableRng};

    #[test]
    fn avx2_and_portable_paths_detect_identically() {
        for with_ellipse in [false, true] {
            let img = synthetic(with_ellipse);
            let mut fast = ClassicalDetector::default();
            let a = fast.detect(&img).expect("detects");
            let mut portable = ClassicalDetector::default();
            let b =
                seagrasp_geometry::simd::with_portable(|| portable.detect(&img)).expect("detects");
            assert_eq!(a, b);
            assert_eq!(fast.foreground_mask(), portable.foreground_mask());
            assert_eq!(fast.planes.ln_l, portable.planes.ln_l);
            assert_eq!(fast.planes.br, portable.planes.br);
        }
    }

    /// A noisy grey-blue floor with a saturated blue ellipse (semi-axes 60 × 18 px) centred at
    /// (300, 200).
    fn synthetic(with_ellipse: bool) -> RgbImage {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        RgbImage::from_fn(640, 480, |u, v| {
            let (x, y) = ((f64::from(u) - 300.0) / 60.0, (f64::from(v) - 200.0) / 18.0);
            let base = if with_ellipse && x * x + y * y <= 1.0 {
                [40.0, 110.0, 200.0]
            } else {
                // Brighter towards the bottom like a lamp-lit floor.
                let g = 90.0 + 40.0 * f64::from(v) / 480.0;
                [g * 0.85, g, g * 1.05]
            };
            image::Rgb(base.map(|c: f64| (c + rng.random_range(-4.0..4.0)).clamp(0.0, 255.0) as u8))
        })
    }

    #[test]
    fn finds_a_blue_ellipse_and_nothing_on_a_plain_floor() {
        let mut det = ClassicalDetector::default();
        assert!(det.detect(&synthetic(false)).unwrap().is_empty());
        let dets = det.detect(&synthetic(true)).unwrap();
        assert_eq!(dets.len(), 1, "{dets:?}");
        let d = &dets[0];
        assert_eq!(d.class, Class::Fish);
        // The ellipse covers columns 240..=360 and rows 182..=218.
        let expect = BoxPx::from_corners(239.5, 181.5, 360.5, 218.5);
        for (a, b) in d.bbox.corners().iter().zip(expect.corners()) {
            assert!((a - b).abs() <= 2.0, "{:?} vs {:?}", d.bbox, expect);
        }
        assert!(d.confidence > 0.5);
        // Its descriptor: in linear RGB the ellipse is (0.021, 0.155, 0.578), L = 0.754, the
        // floor near it ≈ (0.09, 0.13, 0.14), L ≈ 0.36; chroma excess (B − R)/L ≈ +0.6 beats
        // the green–magenta excess ≈ −0.44, and it is brighter: bin "blue, brighter" (1).
        assert!(d.appearance[1] > 0.9, "{:?}", d.appearance);
    }

    #[test]
    fn rejects_bad_images_and_configs() {
        let mut det = ClassicalDetector::default();
        assert!(matches!(
            det.detect(&RgbImage::new(4, 100)),
            Err(VisionError::ImageSize { .. })
        ));
        for c in [
            ClassicalConfig {
                cell_px: 2,
                ..ClassicalConfig::default()
            },
            ClassicalConfig {
                weak_sigma: 9.0,
                ..ClassicalConfig::default()
            },
            ClassicalConfig {
                min_confidence: 1.5,
                ..ClassicalConfig::default()
            },
            ClassicalConfig {
                min_blue_excess: f32::NAN,
                ..ClassicalConfig::default()
            },
        ] {
            assert!(ClassicalDetector::new(c).is_err());
        }
        // A uniform image has no foreground.
        let flat = RgbImage::from_pixel(64, 48, image::Rgb([80, 100, 110]));
        assert!(det.detect(&flat).unwrap().is_empty());
        // Odd shapes and contents do not panic.
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        for (w, h) in [(8, 8), (9, 500), (700, 9), (33, 17)] {
            let noise = RgbImage::from_fn(w, h, |_, _| image::Rgb(rng.random()));
            assert!(det.detect(&noise).is_ok());
            assert!(det.detect(&RgbImage::new(w, h)).is_ok());
        }
    }
}
