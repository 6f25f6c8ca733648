//! The [`Detector`] trait and the classical (no-learning) detector of the blue fish and the
//! off-white fish skeleton. The pipeline and the classifier's features are described in the
//! crate documentation.

use crate::background::{CellModel, Planes};
use crate::types::{BoxPx, Class, Detection, APPEARANCE_LEN, OUTLINE_MAX};
use crate::VisionError;
use image::{GrayImage, RgbImage};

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

/// Number of entries of [`ComponentFeatures::vector`] (and of each weight row).
pub const FEATURE_LEN: usize = 8;

/// Weights of the classical detector's three-way linear classifier (fish, fish skeleton,
/// clutter): each class logit is `weights · ComponentFeatures::vector()`, clutter's logit is
/// 0, and the probabilities are their softmax.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ClassifierWeights {
    /// Fish, in the order of [`ComponentFeatures::vector`].
    pub fish: [f64; FEATURE_LEN],
    /// Fish skeleton, same order.
    pub skeleton: [f64; FEATURE_LEN],
}

impl Default for ClassifierWeights {
    fn default() -> Self {
        // Fitted by `examples/fit_classifier.rs` (multinomial logistic regression on 320
        // seeded rendered views disjoint from the tests' views).
        Self {
            fish: [1.294, 2.338, -1.117, -3.238, 0.930, 4.369, -3.104, -2.376],
            skeleton: [6.803, -1.020, -5.772, -11.693, 1.291, -2.450, 0.144, -3.598],
        }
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

/// Shape and appearance features of one connected foreground component (the classifier's
/// input; see the crate docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ComponentFeatures {
    /// Foreground pixels in the component.
    pub area_px: u32,
    /// Fraction of them that are blue (chroma towards blue beyond the background); the rest
    /// are bright or warm (bone, the silver marker).
    pub blue_fraction: f64,
    /// Solidity: foreground pixels / area of their convex hull.
    pub solidity: f64,
    /// Thickness: (pixels / boundary pixels) / √(hull area): ≈ 0.15–0.3 for a solid blob,
    /// ≈ 0.02–0.06 for ribs on a spine, whatever the distance.
    pub thickness: f64,
    /// Elongation √(λ₁/λ₂) of the pixel scatter (1 for a disc).
    pub elongation: f64,
    /// Mean blue chroma excess `(B − R)/(R + G + B)` over the background (negative: warm).
    pub mean_blue: f64,
    /// Mean log-luminance excess over the background's envelope.
    pub mean_bright: f64,
    /// Extent: foreground pixels / bounding-box area.
    pub extent: f64,
}

impl ComponentFeatures {
    /// The classifier's input: `[1, blue_fraction, solidity, thickness, ln elongation,
    /// mean_blue, mean_bright, extent]`.
    pub fn vector(&self) -> [f64; FEATURE_LEN] {
        [
            1.0,
            self.blue_fraction,
            self.solidity,
            self.thickness,
            self.elongation.clamp(1.0, 50.0).ln(),
            self.mean_blue,
            self.mean_bright,
            self.extent,
        ]
    }

    /// Class probabilities `[fish, fish skeleton, clutter]` under `weights` (softmax).
    pub fn probabilities(&self, weights: &ClassifierWeights) -> [f64; 3] {
        let x = self.vector();
        let dot = |w: &[f64; FEATURE_LEN]| w.iter().zip(&x).map(|(a, b)| a * b).sum::<f64>();
        let logits = [dot(&weights.fish), dot(&weights.skeleton), 0.0];
        let m = logits.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let e = logits.map(|l| (l - m).exp());
        let s: f64 = e.iter().sum();
        e.map(|x| x / s)
    }
}

/// A component found in the last image, with its features and classification (for
/// inspection and evaluation).
#[derive(Debug, Clone, PartialEq)]
pub struct Candidate {
    /// Its bounding box.
    pub bbox: BoxPx,
    /// Its features.
    pub features: ComponentFeatures,
    /// `[fish, fish skeleton, clutter]` probabilities.
    pub probabilities: [f64; 3],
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

fn srgb_lut() -> [f32; 256] {
    let mut lut = [0.0f32; 256];
    for (i, l) in lut.iter_mut().enumerate() {
        let s = i as f64 / 255.0;
        *l = if s <= 0.04045 {
            s / 12.92
        } else {
            ((s + 0.055) / 1.055).powf(2.4)
        } as f32;
    }
    lut
}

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

    /// Linearises (sRGB decoding) and smooths the image (binomial 3 × 3), then writes the
    /// chroma and log-luminance planes into `planes` (its buffers re-used).
    fn planes(&mut self, image: &RgbImage, planes: &mut Planes) {
        #[cfg(target_arch = "x86_64")]
        if dispatch::avx2() {
            // SAFETY: the CPU supports AVX2 (checked at run time just above).
            unsafe { self.planes_avx2(image, planes) };
            return;
        }
        self.planes_impl(image, planes);
    }

    /// [`ClassicalDetector::planes`] compiled for AVX2 (bit-identical: no FMA).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn planes_avx2(&mut self, image: &RgbImage, planes: &mut Planes) {
        self.planes_impl(image, planes);
    }

    #[inline(always)]
    fn planes_impl(&mut self, image: &RgbImage, planes: &mut Planes) {
        let (w, h) = (image.width() as usize, image.height() as usize);
        // Row by row, so everything but the output stays in cache: a ring of the last three
        // horizontally blurred rows per channel, then the vertical pass and the chroma and
        // log-luminance of one row. (The same operations in the same order as whole-plane
        // passes: the result is identical.)
        let [ring, decoded, blurred] = &mut self.scratch;
        ring.resize(9 * w, 0.0);
        decoded.resize(3 * w, 0.0);
        blurred.resize(3 * w, 0.0);
        planes.width = w;
        planes.height = h;
        for buf in [&mut planes.br, &mut planes.gm, &mut planes.ln_l] {
            buf.resize(w * h, 0.0);
        }
        let raw: &[u8] = image.as_raw();
        let lut = &self.lut;
        // Decodes row `v` and blurs it horizontally ([1 2 1]/4, edges replicated) into ring
        // slot `v % 3` (channel c at `(3 · slot + c) · w`).
        let horizontal = |v: usize, ring: &mut [f32], decoded: &mut [f32]| {
            let (r, rest) = decoded.split_at_mut(w);
            let (g, b) = rest.split_at_mut(w);
            for (px, (r, (g, b))) in raw[3 * v * w..3 * (v + 1) * w]
                .chunks_exact(3)
                .zip(r.iter_mut().zip(g.iter_mut().zip(b.iter_mut())))
            {
                *r = lut[usize::from(px[0])];
                *g = lut[usize::from(px[1])];
                *b = lut[usize::from(px[2])];
            }
            let slot = v % 3;
            for (c, row) in decoded.chunks_exact(w).enumerate() {
                let out = &mut ring[(3 * slot + c) * w..(3 * slot + c + 1) * w];
                out[0] = 0.25 * (row[0] + row[1.min(w - 1)]) + 0.5 * row[0];
                // The interior as one slice loop, which vectorises.
                for ((o, c), (l, r)) in out[1..w - 1]
                    .iter_mut()
                    .zip(&row[1..w - 1])
                    .zip(row[..w - 2].iter().zip(&row[2..]))
                {
                    *o = 0.25 * (l + r) + 0.5 * c;
                }
                out[w - 1] = 0.25 * (row[w - 2] + row[w - 1]) + 0.5 * row[w - 1];
            }
        };
        horizontal(0, ring, decoded);
        for v in 0..h {
            if v + 1 < h {
                horizontal(v + 1, ring, decoded);
            }
            // Vertical [1 2 1]/4, edges replicated.
            let (up, mid, dn) = (v.saturating_sub(1) % 3, v % 3, (v + 1).min(h - 1) % 3);
            for (c, out) in blurred.chunks_exact_mut(w).enumerate() {
                let row = |slot: usize| &ring[(3 * slot + c) * w..(3 * slot + c + 1) * w];
                let (a, b, m) = (row(up), row(dn), row(mid));
                for (o, ((a, b), m)) in out.iter_mut().zip(a.iter().zip(b).zip(m)) {
                    *o = 0.25 * (a + b) + 0.5 * m;
                }
            }
            let (rs, rest) = blurred.split_at(w);
            let (gs, bs) = rest.split_at(w);
            let outs = planes.br[v * w..(v + 1) * w]
                .iter_mut()
                .zip(planes.gm[v * w..(v + 1) * w].iter_mut())
                .zip(planes.ln_l[v * w..(v + 1) * w].iter_mut());
            for (((br, gm), ln_l), ((&r, &g), &b)) in outs.zip(rs.iter().zip(gs).zip(bs)) {
                let l = r + g + b + 1e-4;
                let inv = 1.0 / l;
                *br = (b - r) * inv;
                *gm = (2.0 * g - r - b) * inv;
                *ln_l = fast_ln(l);
            }
        }
    }

    /// Per-pixel foreground class (0, [`PX_BLUE`] or [`PX_BONE`]) after hysteresis, given the
    /// background model.
    fn classify_pixels(&mut self, planes: &Planes, model: &CellModel) -> Vec<u8> {
        #[cfg(target_arch = "x86_64")]
        if dispatch::avx2() {
            // SAFETY: the CPU supports AVX2 (checked at run time just above).
            return unsafe { self.classify_avx2(planes, model) };
        }
        self.classify_impl(planes, model)
    }

    /// [`ClassicalDetector::classify_pixels`] compiled for AVX2 (bit-identical: no FMA).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn classify_avx2(&mut self, planes: &Planes, model: &CellModel) -> Vec<u8> {
        self.classify_impl(planes, model)
    }

    #[inline(always)]
    fn classify_impl(&mut self, planes: &Planes, model: &CellModel) -> Vec<u8> {
        let (w, h) = (planes.width, planes.height);
        let c = self.config;
        let xs = model.columns(w);
        let mut px = vec![0u8; w * h];
        let mut z_blue = vec![0.0f32; w];
        let mut z_bone = vec![0.0f32; w];
        for v in 0..h {
            model.row(v, w, &xs, &mut self.bg);
            let [bg_br, env, s_br, s_l] = &self.bg;
            let (br, ln_l) = (
                &planes.br[v * w..(v + 1) * w],
                &planes.ln_l[v * w..(v + 1) * w],
            );
            // Branch-free (vectorised: f32 in, f32 out) scores of the whole row, then the rare
            // foreground pixels picked out.
            // (Zipped slices of one length: no bounds checks, so the loop vectorises.)
            let inputs = br
                .iter()
                .zip(ln_l)
                .zip(bg_br.iter().zip(env))
                .zip(s_br.iter().zip(s_l));
            for ((zb_out, zw_out), (((&br, &ln_l), (&bg_br, &env)), (&s_br, &s_l))) in
                z_blue.iter_mut().zip(z_bone.iter_mut()).zip(inputs)
            {
                let e_b = br - bg_br;
                let e_l = ln_l - env;
                let z_b = e_b / s_br;
                let z_l = e_l / s_l;
                // Blue: chroma towards blue.
                *zb_out = if e_b > c.min_blue_excess { z_b } else { 0.0 };
                // Bone / marker: brighter than the envelope and/or warmer than the background
                // (and never much darker than the envelope).
                let bright = if e_l > c.min_bright_excess { z_l } else { 0.0 };
                let warm = if -e_b > c.min_warm_excess && e_l > -0.1 {
                    -z_b
                } else {
                    0.0
                };
                let (bp, wp) = (bright.max(0.0), warm.max(0.0));
                *zw_out = (bp * bp + wp * wp).sqrt();
            }
            // Branch-free too: the pixel's class is the stronger score's (blue on a tie), kept
            // if at least weak, flagged if strong.
            for (p, (&zb, &zw)) in px[v * w..(v + 1) * w]
                .iter_mut()
                .zip(z_blue.iter().zip(&z_bone))
            {
                let z = zb.max(zw);
                let class = if zb >= zw { PX_BLUE } else { PX_BONE };
                let flag = if z >= c.strong_sigma { PX_STRONG } else { 0 };
                *p = if z >= c.weak_sigma { class | flag } else { 0 };
            }
        }
        // Hysteresis: keep weak pixels 8-connected to a strong one through weak pixels of the
        // same class: the same-class components that contain a strong pixel.
        let classes: Vec<u8> = px.iter().map(|&p| p & !PX_STRONG).collect();
        let (runs, n) = label_runs(&classes, w, h);
        let mut strong = vec![false; n + 1];
        for r in &runs {
            let row = &px[r.v as usize * w..(r.v as usize + 1) * w];
            if row[r.u0 as usize..=r.u1 as usize]
                .iter()
                .any(|&p| p & PX_STRONG != 0)
            {
                strong[r.label as usize] = true;
            }
        }
        let mut keep = vec![0u8; w * h];
        for r in runs.iter().filter(|r| strong[r.label as usize]) {
            let start = r.v as usize * w;
            keep[start + r.u0 as usize..=start + r.u1 as usize].fill(r.value);
        }
        keep
    }
}

/// Running statistics of one component.
#[derive(Debug, Clone)]
struct CompStats {
    n: u32,
    n_blue: u32,
    n_boundary: u32,
    u0: u32,
    u1: u32,
    v0: u32,
    v1: u32,
    su: f64,
    sv: f64,
    suu: f64,
    svv: f64,
    suv: f64,
    sum_blue: f64,
    sum_bright: f64,
    hist: [f32; APPEARANCE_LEN],
    /// Per row: the row, its leftmost and its rightmost column.
    rows: Vec<(u32, u32, u32)>,
}

impl CompStats {
    fn new() -> Self {
        Self {
            n: 0,
            n_blue: 0,
            n_boundary: 0,
            u0: u32::MAX,
            u1: 0,
            v0: u32::MAX,
            v1: 0,
            su: 0.0,
            sv: 0.0,
            suu: 0.0,
            svv: 0.0,
            suv: 0.0,
            sum_blue: 0.0,
            sum_bright: 0.0,
            hist: [0.0; APPEARANCE_LEN],
            rows: Vec::new(),
        }
    }

    /// Convex hull of the component's pixel squares (from each row's extremes).
    ///
    /// Andrew's monotone chain on the corners in doubled integer coordinates, so every
    /// orientation test is exact: imageproc's `convex_hull` sorts `f64` points by angle with a
    /// comparator that is not a total order for collinear corners and can panic.
    fn hull(&self) -> Vec<imageproc::point::Point<f64>> {
        let mut pts: Vec<(i64, i64)> = self
            .rows
            .iter()
            .flat_map(|&(v, a, b)| {
                let (v, a, b) = (2 * i64::from(v), 2 * i64::from(a), 2 * i64::from(b));
                [
                    (a - 1, v - 1),
                    (a - 1, v + 1),
                    (b + 1, v - 1),
                    (b + 1, v + 1),
                ]
            })
            .collect();
        monotone_chain(&mut pts)
            .into_iter()
            .map(|(x, y)| imageproc::point::Point::new(x as f64 / 2.0, y as f64 / 2.0))
            .collect()
    }

    /// Area of the convex hull (at least the pixel count).
    fn hull_area(hull: &[imageproc::point::Point<f64>], n_px: u32) -> f64 {
        let n = hull.len();
        if n < 3 {
            return f64::from(n_px);
        }
        let mut a = 0.0;
        for i in 0..n {
            let p = hull[i];
            let q = hull[(i + 1) % n];
            a += p.x * q.y - q.x * p.y;
        }
        (0.5 * a.abs()).max(f64::from(n_px))
    }

    /// The hull reduced to at most [`OUTLINE_MAX`] vertices (Visvalingam–Whyatt: repeatedly drop
    /// the vertex spanning the smallest triangle with its neighbours, never one touching the
    /// box), normalised to the box.
    fn outline(hull: &[imageproc::point::Point<f64>], bbox: &BoxPx) -> Vec<[f32; 2]> {
        let mut pts: Vec<(f64, f64)> = hull.iter().map(|p| (p.x, p.y)).collect();
        let [l, t, r, b] = bbox.corners();
        let touches = |p: &(f64, f64)| {
            (p.0 - l).abs() < 1e-9
                || (p.0 - r).abs() < 1e-9
                || (p.1 - t).abs() < 1e-9
                || (p.1 - b).abs() < 1e-9
        };
        while pts.len() > OUTLINE_MAX {
            let n = pts.len();
            let mut best: Option<(f64, usize)> = None;
            for i in 0..n {
                let p = pts[i];
                if touches(&p) {
                    continue;
                }
                let a = pts[(i + n - 1) % n];
                let c = pts[(i + 1) % n];
                let area = ((a.0 - p.0) * (c.1 - p.1) - (c.0 - p.0) * (a.1 - p.1)).abs();
                if best.is_none_or(|(ba, _)| area < ba) {
                    best = Some((area, i));
                }
            }
            match best {
                Some((_, i)) => {
                    pts.remove(i);
                }
                // Every vertex touches the box: drop the one whose removal keeps the most
                // extent (the later of two on the same side).
                None => {
                    pts.remove(n / 2);
                }
            }
        }
        let (hw, hh) = (0.5 * bbox.w_px, 0.5 * bbox.h_px);
        pts.iter()
            .map(|&(x, y)| {
                [
                    if hw > 0.0 {
                        ((x - bbox.u_px) / hw) as f32
                    } else {
                        0.0
                    },
                    if hh > 0.0 {
                        ((y - bbox.v_px) / hh) as f32
                    } else {
                        0.0
                    },
                ]
            })
            .collect()
    }

    fn features(&self, hull: &[imageproc::point::Point<f64>]) -> ComponentFeatures {
        let n = f64::from(self.n.max(1));
        let hull = Self::hull_area(hull, self.n);
        let mu = self.su / n;
        let mv = self.sv / n;
        // Second moments of the pixel squares (a pixel alone has variance 1/12 per axis).
        let cuu = self.suu / n - mu * mu + 1.0 / 12.0;
        let cvv = self.svv / n - mv * mv + 1.0 / 12.0;
        let cuv = self.suv / n - mu * mv;
        let tr = cuu + cvv;
        let det = (cuu * cvv - cuv * cuv).max(0.0);
        let disc = (0.25 * tr * tr - det).max(0.0).sqrt();
        let l1 = 0.5 * tr + disc;
        let l2 = (0.5 * tr - disc).max(1e-9);
        ComponentFeatures {
            area_px: self.n,
            blue_fraction: f64::from(self.n_blue) / n,
            solidity: (n / hull).clamp(0.0, 1.0),
            thickness: (n / f64::from(self.n_boundary.max(1))) / hull.sqrt().max(1.0),
            elongation: (l1 / l2).sqrt(),
            mean_blue: self.sum_blue / n,
            mean_bright: self.sum_bright / n,
            extent: n / self.bbox().area().max(1.0),
        }
    }

    fn bbox(&self) -> BoxPx {
        BoxPx::from_corners(
            f64::from(self.u0) - 0.5,
            f64::from(self.v0) - 0.5,
            f64::from(self.u1) + 0.5,
            f64::from(self.v1) + 0.5,
        )
    }

    fn appearance(&self) -> [f32; APPEARANCE_LEN] {
        let norm = self.hist.iter().map(|x| x * x).sum::<f32>().sqrt();
        if norm > 0.0 {
            self.hist.map(|x| x / norm)
        } else {
            self.hist
        }
    }
}

/// Run-time selection of AVX2 for the per-pixel loops (the planes and the pixel scores): the
/// portable build targets x86-64's baseline (SSE2, 4 lanes); where the CPU has AVX2 the same
/// code runs 8 lanes wide. Rust never contracts `a * b + c` into a fused multiply-add and FMA
/// is not enabled, so both perform the same IEEE operations in the same order: detections are
/// identical either way (test `avx2_and_portable_paths_detect_identically`).
mod dispatch {
    #[cfg(test)]
    thread_local! {
        /// Tests force the portable path on their thread to compare it with the AVX2 one.
        pub(super) static FORCE_PORTABLE: std::cell::Cell<bool> =
            const { std::cell::Cell::new(false) };
    }

    /// Whether to take the AVX2 paths.
    #[cfg(target_arch = "x86_64")]
    #[inline]
    pub(super) fn avx2() -> bool {
        #[cfg(test)]
        if FORCE_PORTABLE.with(std::cell::Cell::get) {
            return false;
        }
        std::is_x86_feature_detected!("avx2")
    }
}

/// A horizontal run of equal non-zero pixels of one row (`u0..=u1`), their value and their
/// component's label.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Run {
    v: u32,
    u0: u32,
    u1: u32,
    value: u8,
    label: u32,
}

/// 8-connected components of equal non-zero pixels of a `w × h` mask (of a binary mask: its
/// foreground components), as runs in raster order with labels `1..=n` numbered in the raster
/// order of each component's first pixel (as imageproc's `connected_components` numbers them;
/// checked against it in the tests), and `n`. Written by hand because imageproc labels pixel by pixel with a union–find forest the
/// size of the image, allocated per call; on runs the work and memory scale with the
/// foreground's outline instead.
fn label_runs(mask: &[u8], w: usize, h: usize) -> (Vec<Run>, usize) {
    let mut runs: Vec<Run> = Vec::new();
    // Index of each row's first run (and one past the last row's).
    let mut row_start = Vec::with_capacity(h + 1);
    for (v, row) in mask.chunks_exact(w).take(h).enumerate() {
        row_start.push(runs.len());
        let mut u = 0;
        while u < w {
            if row[u] == 0 {
                u += 1;
                continue;
            }
            let (u0, value) = (u, row[u]);
            while u < w && row[u] == value {
                u += 1;
            }
            runs.push(Run {
                v: v as u32,
                u0: u0 as u32,
                u1: (u - 1) as u32,
                value,
                label: 0,
            });
        }
    }
    row_start.push(runs.len());
    fn find(parent: &mut [u32], mut x: u32) -> u32 {
        while parent[x as usize] != x {
            let p = parent[x as usize];
            parent[x as usize] = parent[p as usize];
            x = p;
        }
        x
    }
    let mut parent: Vec<u32> = (0..runs.len() as u32).collect();
    for v in 1..row_start.len().saturating_sub(1) {
        let (prev, cur) = (
            row_start[v - 1]..row_start[v],
            row_start[v]..row_start[v + 1],
        );
        let mut q = prev.start;
        for r in cur {
            let (a, b) = (runs[r].u0, runs[r].u1);
            // Skip runs of the row above that end before this one starts (8-connected:
            // touching diagonally counts).
            while q < prev.end && runs[q].u1 + 1 < a {
                q += 1;
            }
            let mut k = q;
            while k < prev.end && runs[k].u0 <= b + 1 {
                if runs[k].value != runs[r].value {
                    k += 1;
                    continue;
                }
                let (ra, rb) = (find(&mut parent, r as u32), find(&mut parent, k as u32));
                if ra != rb {
                    // The earlier run's root wins, so roots stay the first run of a component.
                    let (lo, hi) = (ra.min(rb), ra.max(rb));
                    parent[hi as usize] = lo;
                }
                k += 1;
            }
        }
    }
    let mut label_of_root = vec![0u32; runs.len()];
    let mut n = 0u32;
    for (i, run) in runs.iter_mut().enumerate() {
        let root = find(&mut parent, i as u32) as usize;
        if label_of_root[root] == 0 {
            n += 1;
            label_of_root[root] = n;
        }
        run.label = label_of_root[root];
    }
    (runs, n as usize)
}

/// Every second row and column of the classification planes (`br`, `ln L`; `gm` is left
/// empty), and the background model re-expressed on that grid (half the cell size, which
/// must be even).
fn subsample(planes: &Planes, model: &CellModel) -> (Planes, CellModel) {
    let (w, h) = (planes.width, planes.height);
    let (cw, ch) = (w.div_ceil(2), h.div_ceil(2));
    let pick = |src: &[f32]| -> Vec<f32> {
        let mut out = vec![0.0; cw * ch];
        for (o, row) in out.chunks_exact_mut(cw).zip(src.chunks_exact(w).step_by(2)) {
            for (o, pair) in o.iter_mut().zip(row.chunks(2)) {
                *o = pair[0];
            }
        }
        out
    };
    let coarse = Planes {
        width: cw,
        height: ch,
        br: pick(&planes.br),
        gm: Vec::new(),
        ln_l: pick(&planes.ln_l),
    };
    (coarse, model.halved())
}

/// The full-resolution mask of a mask on the grid of every second row and column (each
/// coarse pixel covers its 2 × 2 block).
fn upsample(coarse: &[u8], cw: usize, w: usize, h: usize) -> Vec<u8> {
    let mut out = vec![0u8; w * h];
    for (rows, src) in out.chunks_mut(2 * w).zip(coarse.chunks_exact(cw)) {
        let (first, second) = rows.split_at_mut(w.min(rows.len()));
        for (pair, &c) in first.chunks_mut(2).zip(src) {
            pair.fill(c);
        }
        if !second.is_empty() {
            second.copy_from_slice(first);
        }
    }
    out
}

/// Natural logarithm of a positive, normal `x`, branch-free so per-pixel loops vectorise
/// (libm's `logf` is a call per pixel). `x = m·2^e` with `m ∈ [√½, √2)`, then
/// `ln m = 2 atanh(s)`, `s = (m − 1)/(m + 1)`, `|s| ≤ 0.172`, by its series to `s⁹`: the
/// truncation error is below `2|s|¹¹/11 < 7·10⁻¹⁰`, so the result is within a few f32 ulps
/// of `f32::ln` (checked over twelve decades in the tests).
#[inline]
fn fast_ln(x: f32) -> f32 {
    let bits = x.to_bits() as i32;
    // Exponent such that the mantissa lands in [√½, √2): offset by the bits of √½.
    let e = (bits - 0x3f35_04f3) >> 23;
    let m = f32::from_bits((bits - (e << 23)) as u32);
    let s = (m - 1.0) / (m + 1.0);
    let s2 = s * s;
    let series = s2 * (1.0 / 3.0 + s2 * (1.0 / 5.0 + s2 * (1.0 / 7.0 + s2 * (1.0 / 9.0))));
    // Split ln 2 so e·ln 2 stays exact in f32 for |e| < 2⁸.
    e as f32 * 0.693_145_75 + (2.0 * s + 2.0 * s * series + e as f32 * 1.428_606_8e-6)
}

/// Dilation of the non-zero pixels of `px` by a `(2r + 1)²` square (L∞ radius `r`), as 0/1.
/// Small radii OR shifted copies of whole rows, then of whole images (`4r` vectorised passes,
/// separable); larger ones use running counts, O(pixels) whatever `r`.
fn dilate_square(px: &[u8], w: usize, h: usize, r: usize) -> Vec<u8> {
    if r <= 8 {
        return dilate_square_shifted(px, w, h, r);
    }
    dilate_square_counts(px, w, h, r)
}

/// [`dilate_square`] by ORing shifted copies (rows, then columns), clipped at the border.
fn dilate_square_shifted(px: &[u8], w: usize, h: usize, r: usize) -> Vec<u8> {
    let src: Vec<u8> = px.iter().map(|&p| u8::from(p != 0)).collect();
    let mut rows = src.clone();
    for (dst, b) in rows.chunks_exact_mut(w).zip(src.chunks_exact(w)) {
        for k in 1..=r.min(w.saturating_sub(1)) {
            for (d, &s) in dst[..w - k].iter_mut().zip(&b[k..]) {
                *d |= s;
            }
            for (d, &s) in dst[k..].iter_mut().zip(&b[..w - k]) {
                *d |= s;
            }
        }
    }
    let mut out = rows.clone();
    let n = w * h;
    for k in 1..=r.min(h.saturating_sub(1)) {
        let off = k * w;
        for (d, &s) in out[..n - off].iter_mut().zip(&rows[off..]) {
            *d |= s;
        }
        for (d, &s) in out[off..].iter_mut().zip(&rows[..n - off]) {
            *d |= s;
        }
    }
    out
}

/// [`dilate_square`] by running counts along rows then columns.
fn dilate_square_counts(px: &[u8], w: usize, h: usize, r: usize) -> Vec<u8> {
    let mut rows = vec![0u8; w * h];
    for v in 0..h {
        let src = &px[v * w..(v + 1) * w];
        let dst = &mut rows[v * w..(v + 1) * w];
        let mut count = src[..r.min(w)].iter().filter(|&&p| p != 0).count();
        for u in 0..w {
            if u + r < w && src[u + r] != 0 {
                count += 1;
            }
            if u > r && src[u - r - 1] != 0 {
                count -= 1;
            }
            dst[u] = u8::from(count > 0);
        }
    }
    // Columns: one running count per column, advanced a whole row at a time (sequential
    // memory access, vectorised), not column by column down the image.
    let mut out = vec![0u8; w * h];
    let mut count = vec![0u32; w];
    for row in rows.chunks_exact(w).take(r.min(h)) {
        for (c, &p) in count.iter_mut().zip(row) {
            *c += u32::from(p);
        }
    }
    for v in 0..h {
        if v + r < h {
            for (c, &p) in count.iter_mut().zip(&rows[(v + r) * w..(v + r + 1) * w]) {
                *c += u32::from(p);
            }
        }
        if v > r {
            for (c, &p) in count.iter_mut().zip(&rows[(v - r - 1) * w..(v - r) * w]) {
                *c -= u32::from(p);
            }
        }
        for (o, &c) in out[v * w..(v + 1) * w].iter_mut().zip(&count) {
            *o = u8::from(c > 0);
        }
    }
    out
}

/// Morphological closing of the non-zero pixels of `px` by a `(2r + 1)²` square (dilation,
/// then erosion, windows clipped at the image border): imageproc's `close` with the L∞ norm
/// (checked against it in the tests), by running counts instead of two distance transforms.
fn close_square(px: &[u8], w: usize, h: usize, r: usize) -> Vec<u8> {
    let dilated = dilate_square(px, w, h, r);
    let holes: Vec<u8> = dilated.iter().map(|&p| u8::from(p == 0)).collect();
    dilate_square(&holes, w, h, r)
        .into_iter()
        .map(|p| u8::from(p == 0))
        .collect()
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
        let mut stats: Vec<CompStats> = (0..=n_labels).map(|_| CompStats::new()).collect();
        // Runs are in raster order, so pixels are visited in raster order, as a scan would.
        let x_axes: Vec<_> = (x0..=x1).map(|u| model.x_axis(u)).collect();
        for run in &runs {
            let v = y0 + run.v as usize;
            let y_axis = model.y_axis(v);
            for u in x0 + run.u0 as usize..=x0 + run.u1 as usize {
                let i = v * w + u;
                let (l, p) = (run.label as usize, px[i]);
                if p == 0 {
                    continue;
                }
                let Some(s) = stats.get_mut(l) else { continue };
                let (uf, vf) = (u as f64, v as f64);
                s.n += 1;
                if p == PX_BLUE {
                    s.n_blue += 1;
                }
                let boundary = u == 0
                    || v == 0
                    || u + 1 == w
                    || v + 1 == h
                    || px[i - 1] == 0
                    || px[i + 1] == 0
                    || px[i - w] == 0
                    || px[i + w] == 0;
                s.n_boundary += u32::from(boundary);
                s.u0 = s.u0.min(u as u32);
                s.u1 = s.u1.max(u as u32);
                s.v0 = s.v0.min(v as u32);
                s.v1 = s.v1.max(v as u32);
                s.su += uf;
                s.sv += vf;
                s.suu += uf * uf;
                s.svv += vf * vf;
                s.suv += uf * vf;
                let [bg_br, bg_gm, bg_ln_l, env] = model.at_axes(x_axes[u - x0], y_axis);
                let e_b = planes.br[i] - bg_br;
                let e_l = planes.ln_l[i] - env;
                s.sum_blue += f64::from(e_b);
                s.sum_bright += f64::from(e_l);
                // Appearance: chroma direction relative to the background (4 sectors) ×
                // darker / brighter than the background median, weighted by chroma magnitude.
                let e_g = planes.gm[i] - bg_gm;
                let mag = (e_b * e_b + e_g * e_g).sqrt();
                let sector = if e_b.abs() >= e_g.abs() {
                    if e_b >= 0.0 {
                        0
                    } else {
                        2
                    }
                } else if e_g >= 0.0 {
                    1
                } else {
                    3
                };
                let brighter = usize::from(planes.ln_l[i] > bg_ln_l);
                s.hist[sector * 2 + brighter] += mag + 0.01;
                match s.rows.last_mut() {
                    Some((rv, _, b)) if *rv == v as u32 => *b = u as u32,
                    _ => s.rows.push((v as u32, u as u32, u as u32)),
                }
            }
        }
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
    use imageproc::distance_transform::Norm;
    use rand::{Rng, SeedableRng};

    fn binary_image(w: u32, h: u32, px: &[u8]) -> GrayImage {
        GrayImage::from_raw(
            w,
            h,
            px.iter().map(|&p| if p != 0 { 255 } else { 0 }).collect(),
        )
        .unwrap_or_else(|| GrayImage::new(w, h))
    }

    #[test]
    fn avx2_and_portable_paths_detect_identically() {
        for with_ellipse in [false, true] {
            let img = synthetic(with_ellipse);
            let mut fast = ClassicalDetector::default();
            let a = fast.detect(&img).expect("detects");
            let mut portable = ClassicalDetector::default();
            dispatch::FORCE_PORTABLE.with(|f| f.set(true));
            let b = portable.detect(&img).expect("detects");
            dispatch::FORCE_PORTABLE.with(|f| f.set(false));
            assert_eq!(a, b);
            assert_eq!(fast.foreground_mask(), portable.foreground_mask());
            assert_eq!(fast.planes.ln_l, portable.planes.ln_l);
            assert_eq!(fast.planes.br, portable.planes.br);
        }
    }

    #[test]
    fn run_labelling_matches_imageproc() {
        use image::Luma;
        use imageproc::region_labelling::{connected_components, Connectivity};
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        for (case, density) in [0.2, 0.45, 0.6, 0.8]
            .into_iter()
            .cycle()
            .take(40)
            .enumerate()
        {
            let (w, h) = (rng.random_range(1..40usize), rng.random_range(1..30usize));
            let px: Vec<u8> = (0..w * h)
                .map(|_| u8::from(rng.random_bool(density)))
                .collect();
            let (runs, n) = label_runs(&px, w, h);
            let mut ours = vec![0u32; w * h];
            for r in &runs {
                for u in r.u0..=r.u1 {
                    ours[r.v as usize * w + u as usize] = r.label;
                }
            }
            let theirs = connected_components(
                &binary_image(w as u32, h as u32, &px),
                Connectivity::Eight,
                Luma([0u8]),
            );
            assert_eq!(ours, theirs.into_raw(), "case {case}: {w} × {h}");
            assert_eq!(n as u32, ours.iter().copied().max().unwrap_or(0));
        }
    }

    /// Touching runs of different values are different components.
    #[test]
    fn run_labelling_separates_values() {
        // 1 1 2 .
        // . . 2 1
        // . 1 . .
        let px = [1, 1, 2, 0, 0, 0, 2, 1, 0, 1, 0, 0];
        let (runs, n) = label_runs(&px, 4, 3);
        let label = |v: u32, u: u32| {
            runs.iter()
                .find(|r| r.v == v && r.u0 <= u && u <= r.u1)
                .map(|r| r.label)
        };
        assert_eq!(n, 4);
        assert_eq!(label(0, 0), Some(1));
        assert_eq!(label(0, 2), Some(2));
        assert_eq!(label(1, 2), Some(2));
        // The 1 at row 1, column 3 touches only 2s (and the first 1s only through them); the 1
        // at row 2, column 1 is two rows below the first 1s: each is its own component.
        assert_eq!(label(1, 3), Some(3));
        assert_eq!(label(2, 1), Some(4));
    }

    #[test]
    fn upsampling_covers_each_coarse_pixels_block_odd_sizes_included() {
        // 2 × 2 coarse pixels onto 3 × 3: the last row and column are half blocks.
        let out = upsample(&[1, 2, 3, 4], 2, 3, 3);
        assert_eq!(out, vec![1, 1, 2, 1, 1, 2, 3, 3, 4]);
        let out = upsample(&[5, 6], 2, 4, 2);
        assert_eq!(out, vec![5, 5, 6, 6, 5, 5, 6, 6]);
    }

    #[test]
    fn fast_ln_matches_ln_over_twelve_decades() {
        let mut worst = 0.0f64;
        let mut x = 1e-6f32;
        while x < 1e6 {
            let exact = f64::from(x).ln();
            let err = (f64::from(fast_ln(x)) - exact).abs();
            // Absolute error against the f64 logarithm (the values near ln 1 = 0 matter in
            // absolute terms: they are luminance excesses against thresholds of a few 0.01).
            worst = worst.max(err);
            x *= 1.000_37;
        }
        assert!(worst < 3e-6, "worst absolute error {worst:e}");
        assert_eq!(fast_ln(1.0), 0.0);
        assert!((fast_ln(std::f32::consts::E) - 1.0).abs() < 1e-6);
    }

    #[test]
    fn square_dilation_matches_imageproc() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let (w, h) = (37usize, 23usize);
        let px: Vec<u8> = (0..w * h)
            .map(|_| u8::from(rng.random::<f64>() < 0.03))
            .collect();
        for r in [0usize, 1, 3, 8, 9, 12, 40] {
            let ours = dilate_square(&px, w, h, r);
            assert_eq!(
                ours,
                dilate_square_counts(&px, w, h, r),
                "r {r}: the two methods"
            );
            let mut theirs = binary_image(w as u32, h as u32, &px);
            imageproc::morphology::dilate_mut(&mut theirs, Norm::LInf, r as u8);
            for (i, (a, b)) in ours.iter().zip(theirs.as_raw()).enumerate() {
                assert_eq!(*a != 0, *b != 0, "r {r}, pixel {i}");
            }
        }
    }

    #[test]
    fn square_closing_matches_imageproc() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let (w, h) = (41usize, 29usize);
        for density in [0.05, 0.3, 0.7] {
            let px: Vec<u8> = (0..w * h)
                .map(|_| u8::from(rng.random::<f64>() < density))
                .collect();
            for r in [1usize, 2, 4] {
                let ours = close_square(&px, w, h, r);
                let mut theirs = binary_image(w as u32, h as u32, &px);
                imageproc::morphology::close_mut(&mut theirs, Norm::LInf, r as u8);
                for (i, (a, b)) in ours.iter().zip(theirs.as_raw()).enumerate() {
                    assert_eq!(*a != 0, *b != 0, "density {density}, r {r}, pixel {i}");
                }
            }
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

/// Convex hull (counter-clockwise in image coordinates, no collinear vertices) of integer
/// points by Andrew's monotone chain; exact, O(n log n).
fn monotone_chain(pts: &mut Vec<(i64, i64)>) -> Vec<(i64, i64)> {
    pts.sort_unstable();
    pts.dedup();
    if pts.len() < 3 {
        return pts.clone();
    }
    let cross = |o: (i64, i64), a: (i64, i64), b: (i64, i64)| {
        (a.0 - o.0) * (b.1 - o.1) - (a.1 - o.1) * (b.0 - o.0)
    };
    let mut hull: Vec<(i64, i64)> = Vec::with_capacity(2 * pts.len());
    for &p in pts.iter() {
        while hull.len() >= 2 && cross(hull[hull.len() - 2], hull[hull.len() - 1], p) <= 0 {
            hull.pop();
        }
        hull.push(p);
    }
    let lower = hull.len() + 1;
    for &p in pts.iter().rev().skip(1) {
        while hull.len() >= lower && cross(hull[hull.len() - 2], hull[hull.len() - 1], p) <= 0 {
            hull.pop();
        }
        hull.push(p);
    }
    hull.pop();
    hull
}

#[cfg(test)]
mod hull_tests {
    use super::monotone_chain;

    #[test]
    fn monotone_chain_of_a_square_with_collinear_and_interior_points() {
        let mut pts = vec![
            (0, 0),
            (1, 0),
            (2, 0),
            (2, 1),
            (2, 2),
            (1, 2),
            (0, 2),
            (0, 1),
            (1, 1),
            (1, 1),
        ];
        let h = monotone_chain(&mut pts);
        assert_eq!(h, vec![(0, 0), (2, 0), (2, 2), (0, 2)]);
        // Shoelace area 4.
        let a: i64 = (0..h.len())
            .map(|i| {
                let (p, q) = (h[i], h[(i + 1) % h.len()]);
                p.0 * q.1 - q.0 * p.1
            })
            .sum();
        assert_eq!(a.abs(), 8);
        let mut line = vec![(0, 0), (1, 1), (2, 2), (3, 3)];
        assert_eq!(monotone_chain(&mut line).len(), 2);
    }
}
