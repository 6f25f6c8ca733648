//! Components as the classifier sees them: running statistics of their pixels, convex hull,
//! outline and features, and the three-way linear classifier.

use super::morphology::Run;
use super::PX_BLUE;
use crate::background::{CellModel, Planes};
use crate::types::{BoxPx, APPEARANCE_LEN, OUTLINE_MAX};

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

/// Running statistics of one component.
#[derive(Debug, Clone)]
pub(super) struct CompStats {
    /// Pixels.
    pub(super) n: u32,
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
    pub(super) fn hull(&self) -> Vec<imageproc::point::Point<f64>> {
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
    pub(super) fn outline(hull: &[imageproc::point::Point<f64>], bbox: &BoxPx) -> Vec<[f32; 2]> {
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

    pub(super) fn features(&self, hull: &[imageproc::point::Point<f64>]) -> ComponentFeatures {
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

    pub(super) fn bbox(&self) -> BoxPx {
        BoxPx::from_corners(
            f64::from(self.u0) - 0.5,
            f64::from(self.v0) - 0.5,
            f64::from(self.u1) + 0.5,
            f64::from(self.v1) + 0.5,
        )
    }

    pub(super) fn appearance(&self) -> [f32; APPEARANCE_LEN] {
        let norm = self.hist.iter().map(|x| x * x).sum::<f32>().sqrt();
        if norm > 0.0 {
            self.hist.map(|x| x / norm)
        } else {
            self.hist
        }
    }
}

/// Statistics of every component of a closed mask's `runs` (index = label, `0..=n_labels`;
/// index 0 collects nothing). The runs' coordinates are relative to the crop whose top-left
/// pixel is `(x0, y0)` and whose last column is `x1`; `px` holds the full image's pixel
/// classes (pixels the closing added are 0 there and contribute nothing), and `planes` and
/// `model` give each pixel's excesses over the background.
pub(super) fn component_stats(
    runs: &[Run],
    n_labels: usize,
    [x0, y0, x1]: [usize; 3],
    px: &[u8],
    planes: &Planes,
    model: &CellModel,
) -> Vec<CompStats> {
    let (w, h) = (planes.width, planes.height);
    let mut stats: Vec<CompStats> = (0..=n_labels).map(|_| CompStats::new()).collect();
    // Runs are in raster order, so pixels are visited in raster order, as a scan would.
    let x_axes: Vec<_> = (x0..=x1).map(|u| model.x_axis(u)).collect();
    for run in runs {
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
            let (bin, weight) = crate::types::appearance_bin(e_b, e_g, planes.ln_l[i] > bg_ln_l);
            s.hist[bin] += weight;
            match s.rows.last_mut() {
                Some((rv, _, b)) if *rv == v as u32 => *b = u as u32,
                _ => s.rows.push((v as u32, u as u32, u as u32)),
            }
        }
    }
    stats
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
