//! Chessboard detection with sub-pixel corners.
//!
//! Written here because no maintained Rust crate detects chessboards (imageproc has corner
//! detectors, not X-junction grids). The pipeline works on real photos as well as rendered
//! boards:
//!
//! 1. **Saddle response**: the image is smoothed (Gaussian σ) and the negative Hessian
//!    determinant `−(IxxIyy − Ixy²)` is taken; an X-junction is a saddle of the intensity, so it
//!    is strongly positive there, ≈ 0 along edges and negative on blobs. Local maxima above a
//!    fraction of the strongest response are candidates; the relative threshold makes the
//!    detector indifferent to the overall exposure.
//! 2. **X-junction check**: around each candidate a ring of 24 samples must alternate
//!    bright–dark–bright–dark (exactly four transitions, with hysteresis) with enough
//!    contrast relative to the ring's own mean, which rejects L-corners at the board's outline,
//!    edges and texture under uneven light.
//! 3. **Sub-pixel refinement** (the gradient-orthogonality method of OpenCV's `cornerSubPix`):
//!    every gradient `g` near the corner `q` is orthogonal to `p − q`, so
//!    `q = (Σ w g gᵀ)⁻¹ Σ w g gᵀ p`, iterated on bilinearly resampled windows.
//! 4. **Grid growth**: from a seed and its two nearest non-collinear neighbours the grid is grown
//!    cell by cell, predicting each next corner by quadratic extrapolation along rows and columns
//!    (which follows perspective and lens distortion); the grid must be a complete
//!    `cols × rows` rectangle, otherwise the board is rejected as partial with the count found.
//! 5. **Ordering**: corners are returned row-major (`j` outer over `rows`, `i` inner over
//!    `cols`), so corner `(i, j)` is object point `(i·s, j·s, 0)`, right-handed with z into the
//!    board. When `cols + rows` is odd the colour of the squares fixes the 180° ambiguity (the
//!    squares on the diagonal of corner `(0, 0)` are the dark ones); otherwise it remains (it
//!    does not matter for camera calibration).
//! 6. Corners are refined again with a window sized from the local grid spacing.

use image::GrayImage;
use seagrasp_geometry::Point2;
use serde::{Deserialize, Serialize};
use std::collections::HashMap;

/// The board to look for: inner corners and square size.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct BoardSpec {
    /// Inner corners along the board's x axis (OpenCV's `patternSize.width`).
    pub cols: u32,
    /// Inner corners along the board's y axis (`patternSize.height`).
    pub rows: u32,
    /// Square side, metres.
    pub square_m: f64,
}

impl BoardSpec {
    /// The inner corners in the board frame, in detection order (row-major).
    pub fn object_points(&self) -> Vec<seagrasp_geometry::Point3> {
        let s = self.square_m;
        (0..self.rows)
            .flat_map(|j| {
                (0..self.cols).map(move |i| {
                    seagrasp_geometry::Point3::new(f64::from(i) * s, f64::from(j) * s, 0.0)
                })
            })
            .collect()
    }

    /// Checks `cols, rows ≥ 2` (and at least 3 × 2) and a positive finite square.
    ///
    /// # Errors
    /// [`crate::CalibError::InvalidInput`] naming the field.
    pub fn validate(&self) -> Result<(), crate::CalibError> {
        if self.cols < 2 || self.rows < 2 || self.cols * self.rows < 6 {
            return Err(crate::CalibError::InvalidInput {
                field: "board".to_owned(),
                value: format!("{}x{}", self.cols, self.rows),
                reason: "need at least 3×2 inner corners".to_owned(),
            });
        }
        if !(self.square_m.is_finite() && self.square_m > 0.0) {
            return Err(crate::CalibError::InvalidInput {
                field: "square_m".to_owned(),
                value: self.square_m.to_string(),
                reason: "square size must be positive and finite".to_owned(),
            });
        }
        Ok(())
    }
}

/// Detector settings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct DetectorConfig {
    /// Smoothing σ of the saddle response, pixels. A second pass at twice this σ is tried when
    /// the first finds no board (strongly blurred or high-resolution photos).
    pub smoothing_sigma_px: f64,
    /// Candidates must exceed this fraction of the strongest saddle response.
    pub relative_threshold: f64,
    /// Minimum bright–dark contrast on the check ring, fraction of the ring's mean intensity.
    pub min_relative_contrast: f64,
    /// Radius of the check ring, pixels.
    pub ring_radius_px: f64,
}

impl Default for DetectorConfig {
    fn default() -> Self {
        Self {
            smoothing_sigma_px: 1.5,
            relative_threshold: 0.01,
            min_relative_contrast: 0.25,
            ring_radius_px: 4.0,
        }
    }
}

/// Why an image gave no usable board.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum BoardRejection {
    /// The image is too small to hold a board.
    #[error("image {width}×{height} is too small")]
    TooSmall {
        /// Width, pixels.
        width: u32,
        /// Height, pixels.
        height: u32,
    },
    /// No X-junctions were found at all.
    #[error("no chessboard corners found")]
    NoCorners,
    /// Corners were found but not a complete grid of the expected size.
    #[error(
        "partial board: the largest corner grid is {found_cols}×{found_rows} ({found} corners) of the expected {cols}×{rows}; the board is partly outside the image, occluded or too oblique"
    )]
    Partial {
        /// Columns of the largest grid found.
        found_cols: u32,
        /// Rows of the largest grid found.
        found_rows: u32,
        /// Corners in it.
        found: usize,
        /// Expected inner corners along x.
        cols: u32,
        /// Expected inner corners along y.
        rows: u32,
    },
    /// A grid larger than the board was found: the board size given is wrong.
    #[error("found a {found_cols}×{found_rows} corner grid, larger than the expected {cols}×{rows}: check --board")]
    LargerGrid {
        /// Columns found.
        found_cols: u32,
        /// Rows found.
        found_rows: u32,
        /// Expected columns.
        cols: u32,
        /// Expected rows.
        rows: u32,
    },
    /// Sub-pixel refinement failed at a corner (flat or saturated window).
    #[error("sub-pixel refinement failed at corner ({i}, {j})")]
    Refinement {
        /// Column index.
        i: u32,
        /// Row index.
        j: u32,
    },
}

/// A grey image as `f32` in `[0, 1]`.
#[derive(Debug, Clone)]
pub(crate) struct GrayF {
    pub(crate) w: usize,
    pub(crate) h: usize,
    pub(crate) data: Vec<f32>,
}

impl GrayF {
    pub(crate) fn from_image(img: &GrayImage) -> Self {
        Self {
            w: img.width() as usize,
            h: img.height() as usize,
            data: img.as_raw().iter().map(|&v| f32::from(v) / 255.0).collect(),
        }
    }

    #[inline]
    fn at(&self, x: usize, y: usize) -> f32 {
        self.data[y * self.w + x]
    }

    /// Bilinear sample with clamped edges.
    #[inline]
    pub(crate) fn sample(&self, x: f64, y: f64) -> f64 {
        let xc = x.clamp(0.0, (self.w - 1) as f64);
        let yc = y.clamp(0.0, (self.h - 1) as f64);
        let x0 = (xc.floor() as usize).min(self.w.saturating_sub(2));
        let y0 = (yc.floor() as usize).min(self.h.saturating_sub(2));
        let fx = xc - x0 as f64;
        let fy = yc - y0 as f64;
        let a = f64::from(self.at(x0, y0));
        let b = f64::from(self.at(x0 + 1, y0));
        let c = f64::from(self.at(x0, y0 + 1));
        let d = f64::from(self.at(x0 + 1, y0 + 1));
        a * (1.0 - fx) * (1.0 - fy) + b * fx * (1.0 - fy) + c * (1.0 - fx) * fy + d * fx * fy
    }

    fn blurred(&self, sigma: f64) -> Self {
        let radius = (3.0 * sigma).ceil().max(1.0) as isize;
        let kernel: Vec<f32> = (-radius..=radius)
            .map(|i| (-(i * i) as f64 / (2.0 * sigma * sigma)).exp() as f32)
            .collect();
        let sum: f32 = kernel.iter().sum();
        let kernel: Vec<f32> = kernel.iter().map(|k| k / sum).collect();
        let (w, h) = (self.w, self.h);
        let mut tmp = vec![0.0f32; w * h];
        for y in 0..h {
            let row = &self.data[y * w..(y + 1) * w];
            for x in 0..w {
                let r = radius as usize;
                tmp[y * w + x] = if x >= r && x + r < w {
                    // Interior: no clamping, so the loop vectorises.
                    row[x - r..=x + r]
                        .iter()
                        .zip(&kernel)
                        .map(|(a, k)| a * k)
                        .sum()
                } else {
                    kernel
                        .iter()
                        .enumerate()
                        .map(|(k, kv)| {
                            let xx = (x as isize + k as isize - radius).clamp(0, w as isize - 1);
                            kv * row[xx as usize]
                        })
                        .sum()
                };
            }
        }
        let mut out = vec![0.0f32; w * h];
        for y in 0..h {
            for (k, kv) in kernel.iter().enumerate() {
                let yy = (y as isize + k as isize - radius).clamp(0, h as isize - 1) as usize;
                let src = &tmp[yy * w..(yy + 1) * w];
                let dst = &mut out[y * w..(y + 1) * w];
                for x in 0..w {
                    dst[x] += kv * src[x];
                }
            }
        }
        Self { w, h, data: out }
    }
}

/// Detects the inner corners of a `board.cols × board.rows` chessboard.
///
/// Returns the sub-pixel corners in the order of [`BoardSpec::object_points`] (module docs).
///
/// # Errors
/// A [`BoardRejection`] saying why no complete board was found.
pub fn detect_chessboard(
    img: &GrayImage,
    board: &BoardSpec,
    config: &DetectorConfig,
) -> Result<Vec<Point2>, BoardRejection> {
    if img.width() < 16 || img.height() < 16 {
        return Err(BoardRejection::TooSmall {
            width: img.width(),
            height: img.height(),
        });
    }
    let raw = GrayF::from_image(img);
    let first = detect_at_scale(&raw, board, config, config.smoothing_sigma_px);
    match first {
        Ok(c) => Ok(c),
        Err(e @ BoardRejection::LargerGrid { .. }) => Err(e),
        Err(e) => {
            let second = detect_at_scale(&raw, board, config, 2.0 * config.smoothing_sigma_px);
            match (second, &e) {
                (Ok(c), _) => Ok(c),
                // Report the more informative of the two failures (the larger partial grid).
                (
                    Err(BoardRejection::Partial { found: f2, .. }),
                    BoardRejection::Partial { found: f1, .. },
                ) if f2 <= *f1 => Err(e),
                (Err(e2 @ BoardRejection::Partial { .. }), _) => Err(e2),
                (Err(_), _) => Err(e),
            }
        }
    }
}

fn detect_at_scale(
    raw: &GrayF,
    board: &BoardSpec,
    config: &DetectorConfig,
    sigma: f64,
) -> Result<Vec<Point2>, BoardRejection> {
    let smooth = raw.blurred(sigma.max(0.5));
    let candidates = saddle_candidates(&smooth, config, (sigma * 2.0).ceil() as usize + 2);
    let ring = config.ring_radius_px.max(sigma * 2.0);
    let mut points: Vec<Point2> = candidates
        .into_iter()
        .filter(|p| is_x_junction(&smooth, p, ring, config.min_relative_contrast))
        // A first, coarse refinement on the smoothed image (noise would make a small window on
        // the raw image wander); the final one on the raw image uses the grid spacing.
        .filter_map(|p| refine_corner(&smooth, &p, (2.0 * sigma).ceil().max(3.0) as i32))
        .collect();
    dedup_points(&mut points, 2.0);
    if points.len() < 4 {
        return Err(BoardRejection::NoCorners);
    }
    let (grid, nx, ny) = grow_best_grid(&smooth, &points, board)?;
    let expected = (board.cols as usize, board.rows as usize);
    // Map grid indices to board indices.
    let mut ordered = vec![Point2::origin(); expected.0 * expected.1];
    let transpose = !(nx == expected.0 && ny == expected.1);
    for (&(gi, gj), &idx) in &grid {
        let (bi, bj) = if transpose { (gj, gi) } else { (gi, gj) };
        ordered[bj * expected.0 + bi] = points[idx];
    }
    let (cols, rows) = expected;
    let at = |o: &[Point2], i: usize, j: usize| o[j * cols + i];
    // Right-handed: image cross product of +i and +j steps positive (v down).
    let (ci, cj) = (cols / 2, rows / 2);
    let (i0, i1) = if ci + 1 < cols {
        (ci, ci + 1)
    } else {
        (ci - 1, ci)
    };
    let (j0, j1) = if cj + 1 < rows {
        (cj, cj + 1)
    } else {
        (cj - 1, cj)
    };
    let du = at(&ordered, i1, j0) - at(&ordered, i0, j0);
    let dv = at(&ordered, i0, j1) - at(&ordered, i0, j0);
    if du.x * dv.y - du.y * dv.x < 0.0 {
        let flipped: Vec<Point2> = (0..rows)
            .flat_map(|j| (0..cols).map(move |i| (i, j)))
            .map(|(i, j)| at(&ordered, i, rows - 1 - j))
            .collect();
        ordered = flipped;
    }
    if (cols + rows) % 2 == 1 {
        // Cell (a, b) between corners (a, b) and (a+1, b+1) is dark when a + b is even.
        let (mut even, mut odd, mut ne, mut no) = (0.0, 0.0, 0usize, 0usize);
        for b in 0..rows - 1 {
            for a in 0..cols - 1 {
                let c = (at(&ordered, a, b).coords
                    + at(&ordered, a + 1, b).coords
                    + at(&ordered, a, b + 1).coords
                    + at(&ordered, a + 1, b + 1).coords)
                    / 4.0;
                let v = raw.sample(c.x, c.y);
                if (a + b) % 2 == 0 {
                    even += v;
                    ne += 1;
                } else {
                    odd += v;
                    no += 1;
                }
            }
        }
        if ne > 0 && no > 0 && even / ne as f64 > odd / no as f64 {
            ordered.reverse();
        }
    }
    // Final refinement with a window sized from the local spacing.
    let mut out = Vec::with_capacity(ordered.len());
    for j in 0..rows {
        for i in 0..cols {
            let p = at(&ordered, i, j);
            let mut spacing = f64::INFINITY;
            // Nearest other corner, diagonals included: on an oblique board the short
            // diagonal of the rhombus-shaped squares is shorter than the grid step.
            for (di, dj) in [
                (-1i64, 0i64),
                (1, 0),
                (0, -1),
                (0, 1),
                (-1, -1),
                (1, 1),
                (-1, 1),
                (1, -1),
            ] {
                let (ii, jj) = (i as i64 + di, j as i64 + dj);
                if ii >= 0 && jj >= 0 && (ii as usize) < cols && (jj as usize) < rows {
                    spacing = spacing.min((at(&ordered, ii as usize, jj as usize) - p).norm());
                }
            }
            let hw = (0.5 * spacing).floor().clamp(2.0, 11.0) as i32;
            // A window that reaches past the outer squares (strong foreshortening along the
            // other axis) can fail; smaller windows are tried before giving up.
            let q = [hw, (hw / 2).max(2), 2]
                .iter()
                .find_map(|&h| refine_corner(raw, &p, h))
                .ok_or(BoardRejection::Refinement {
                    i: i as u32,
                    j: j as u32,
                })?;
            out.push(q);
        }
    }
    Ok(out)
}

/// Local maxima of the saddle response above the relative threshold, strongest first.
fn saddle_candidates(img: &GrayF, config: &DetectorConfig, border: usize) -> Vec<Point2> {
    let (w, h) = (img.w, img.h);
    let mut resp = vec![0.0f32; w * h];
    let mut max_r = 0.0f32;
    for y in 1..h - 1 {
        for x in 1..w - 1 {
            let c = img.at(x, y);
            let ixx = img.at(x + 1, y) - 2.0 * c + img.at(x - 1, y);
            let iyy = img.at(x, y + 1) - 2.0 * c + img.at(x, y - 1);
            let ixy = (img.at(x + 1, y + 1) - img.at(x + 1, y - 1) - img.at(x - 1, y + 1)
                + img.at(x - 1, y - 1))
                / 4.0;
            let r = ixy * ixy - ixx * iyy;
            resp[y * w + x] = r;
            max_r = max_r.max(r);
        }
    }
    if max_r <= 0.0 {
        return Vec::new();
    }
    let thr = max_r * config.relative_threshold as f32;
    let b = border.max(2);
    let mut out: Vec<(f32, Point2)> = Vec::new();
    let nms = 2isize;
    for y in b..h.saturating_sub(b) {
        for x in b..w.saturating_sub(b) {
            let r = resp[y * w + x];
            if r <= thr {
                continue;
            }
            let mut is_max = true;
            'n: for dy in -nms..=nms {
                for dx in -nms..=nms {
                    if dx == 0 && dy == 0 {
                        continue;
                    }
                    let o = resp[(y as isize + dy) as usize * w + (x as isize + dx) as usize];
                    // Ties broken by position so a plateau yields one maximum.
                    if o > r || (o == r && (dy, dx) < (0, 0)) {
                        is_max = false;
                        break 'n;
                    }
                }
            }
            if is_max {
                out.push((r, Point2::new(x as f64, y as f64)));
            }
        }
    }
    out.sort_by(|a, b| b.0.total_cmp(&a.0));
    out.truncate(4000);
    out.into_iter().map(|(_, p)| p).collect()
}

/// A ring of samples around `p` alternates bright/dark exactly twice each.
fn is_x_junction(img: &GrayF, p: &Point2, radius: f64, min_contrast: f64) -> bool {
    const N: usize = 24;
    let mut s = [0.0f64; N];
    for (k, v) in s.iter_mut().enumerate() {
        let a = std::f64::consts::TAU * k as f64 / N as f64;
        *v = img.sample(p.x + radius * a.cos(), p.y + radius * a.sin());
    }
    let mean = s.iter().sum::<f64>() / N as f64;
    let (lo, hi) = s
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), &v| {
            (l.min(v), h.max(v))
        });
    if !(mean > 0.0) || (hi - lo) < min_contrast * mean.max(0.02) {
        return false;
    }
    let band = 0.2 * (hi - lo);
    let mut signs: Vec<i8> = Vec::with_capacity(N);
    for &v in &s {
        if v > mean + band {
            signs.push(1);
        } else if v < mean - band {
            signs.push(-1);
        }
    }
    if signs.len() < N / 2 {
        return false;
    }
    let transitions = (0..signs.len())
        .filter(|&k| signs[k] != signs[(k + 1) % signs.len()])
        .count();
    // The two bright and the two dark sectors must also face each other (an X, not a T).
    if transitions != 4 {
        return false;
    }
    let opposite_agree = (0..N / 2)
        .filter(|&k| (s[k] - mean).signum() == (s[k + N / 2] - mean).signum())
        .count();
    opposite_agree >= N / 2 - 4
}

/// Gradient-orthogonality sub-pixel refinement (OpenCV's `cornerSubPix` criterion) in a
/// `(2hw+1)²` window with Gaussian weights; `None` if the window is flat or the estimate
/// leaves the window.
pub(crate) fn refine_corner(img: &GrayF, p0: &Point2, hw: i32) -> Option<Point2> {
    let mut q = *p0;
    let sigma2 = 2.0 * (f64::from(hw) * 0.7).powi(2);
    // 30 iterations or a step below 1e-3 px, as OpenCV's calibration tutorial runs cornerSubPix.
    for _ in 0..30 {
        let (mut a, mut b, mut c, mut bx, mut by) = (0.0, 0.0, 0.0, 0.0, 0.0);
        for dy in -hw..=hw {
            for dx in -hw..=hw {
                let (x, y) = (q.x + f64::from(dx), q.y + f64::from(dy));
                let gx = (img.sample(x + 1.0, y) - img.sample(x - 1.0, y)) * 0.5;
                let gy = (img.sample(x, y + 1.0) - img.sample(x, y - 1.0)) * 0.5;
                let w = (-(f64::from(dx * dx + dy * dy)) / sigma2).exp();
                let (gxx, gxy, gyy) = (w * gx * gx, w * gx * gy, w * gy * gy);
                a += gxx;
                b += gxy;
                c += gyy;
                bx += gxx * x + gxy * y;
                by += gxy * x + gyy * y;
            }
        }
        let det = a * c - b * b;
        if !(det.is_finite() && det > 1e-12 * (a + c).powi(2).max(1e-30)) {
            return None;
        }
        let nx = (c * bx - b * by) / det;
        let ny = (-b * bx + a * by) / det;
        let step = ((nx - q.x).powi(2) + (ny - q.y).powi(2)).sqrt();
        q = Point2::new(nx, ny);
        if (q - p0).norm() > f64::from(hw).max(2.0)
            || q.x < 1.0
            || q.y < 1.0
            || q.x > (img.w - 2) as f64
            || q.y > (img.h - 2) as f64
        {
            return None;
        }
        if step < 1e-3 {
            break;
        }
    }
    Some(q)
}

fn dedup_points(points: &mut Vec<Point2>, min_dist: f64) {
    let mut kept: Vec<Point2> = Vec::with_capacity(points.len());
    for p in points.iter() {
        if kept.iter().all(|k| (k - p).norm() >= min_dist) {
            kept.push(*p);
        }
    }
    *points = kept;
}

type Grid = HashMap<(i64, i64), usize>;
/// Grid position `(i, j)` from 0 → index into the candidate points.
type BoardGrid = HashMap<(usize, usize), usize>;

/// Tries seeds near the centroid of the candidates and keeps the largest grid.
fn grow_best_grid(
    img: &GrayF,
    points: &[Point2],
    board: &BoardSpec,
) -> Result<(BoardGrid, usize, usize), BoardRejection> {
    let (cols, rows) = (board.cols as usize, board.rows as usize);
    let centroid = points
        .iter()
        .fold(nalgebra::Vector2::zeros(), |a, p| a + p.coords)
        / points.len() as f64;
    let mut by_centre: Vec<usize> = (0..points.len()).collect();
    by_centre.sort_by(|&a, &b| {
        (points[a].coords - centroid)
            .norm()
            .total_cmp(&(points[b].coords - centroid).norm())
    });
    // Seeds: the strongest saddles first (`points` is in response order; on a cluttered photo
    // the board's high-contrast corners lead), then those nearest the centroid.
    let mut seeds: Vec<usize> = (0..points.len().min(30)).collect();
    seeds.extend(by_centre.iter().copied().filter(|&k| k >= 30).take(20));
    let mut best: Option<(Grid, usize, usize, usize)> = None; // grid, nx, ny, filled
    for &seed in &seeds {
        let Some(grid) = grow_from(img, points, seed) else {
            continue;
        };
        let (nx, ny, filled) = grid_extent(&grid);
        let complete = filled == nx * ny;
        if complete && ((nx == cols && ny == rows) || (nx == rows && ny == cols)) {
            let (imin, jmin) = grid_min(&grid);
            let g = grid
                .iter()
                .map(|(&(i, j), &v)| (((i - imin) as usize, (j - jmin) as usize), v))
                .collect();
            return Ok((g, nx, ny));
        }
        if complete && nx * ny > cols * rows && nx >= cols.min(rows) && ny >= cols.min(rows) {
            return Err(BoardRejection::LargerGrid {
                found_cols: nx as u32,
                found_rows: ny as u32,
                cols: cols as u32,
                rows: rows as u32,
            });
        }
        if best.as_ref().is_none_or(|b| filled > b.3) {
            best = Some((grid, nx, ny, filled));
        }
    }
    match best {
        Some((_, nx, ny, filled)) => {
            // The grid's axes are arbitrary: report the extent in the board's orientation.
            let (nx, ny) = if (nx >= ny) == (cols >= rows) {
                (nx, ny)
            } else {
                (ny, nx)
            };
            Err(BoardRejection::Partial {
                found_cols: nx as u32,
                found_rows: ny as u32,
                found: filled,
                cols: cols as u32,
                rows: rows as u32,
            })
        }
        None => Err(BoardRejection::NoCorners),
    }
}

fn grid_min(grid: &Grid) -> (i64, i64) {
    grid.keys()
        .fold((i64::MAX, i64::MAX), |(a, b), &(i, j)| (a.min(i), b.min(j)))
}

fn grid_extent(grid: &Grid) -> (usize, usize, usize) {
    let (imin, jmin) = grid_min(grid);
    let (imax, jmax) = grid
        .keys()
        .fold((i64::MIN, i64::MIN), |(a, b), &(i, j)| (a.max(i), b.max(j)));
    (
        (imax - imin + 1) as usize,
        (jmax - jmin + 1) as usize,
        grid.len(),
    )
}

fn nearest_unused(points: &[Point2], used: &[bool], target: &Point2, radius: f64) -> Option<usize> {
    let mut best: Option<(usize, f64)> = None;
    for (k, p) in points.iter().enumerate() {
        if used[k] {
            continue;
        }
        let d = (p - target).norm();
        if d < radius && best.is_none_or(|b| d < b.1) {
            best = Some((k, d));
        }
    }
    best.map(|b| b.0)
}

/// Intensity step across the midpoint of segment `p`–`q`: large when the segment runs along an
/// edge between a dark and a bright square (grid neighbours), small across a square's centre
/// (diagonal neighbours).
fn edge_strength(img: &GrayF, p: &Point2, q: &Point2) -> f64 {
    let d = q - p;
    let n = nalgebra::Vector2::new(-d.y, d.x) * 0.2;
    let m = p + d * 0.5;
    (img.sample(m.x + n.x, m.y + n.y) - img.sample(m.x - n.x, m.y - n.y)).abs()
}

fn grow_from(img: &GrayF, points: &[Point2], seed: usize) -> Option<Grid> {
    let s = points[seed];
    let mut near: Vec<(usize, f64)> = points
        .iter()
        .enumerate()
        .filter(|&(k, _)| k != seed)
        .map(|(k, p)| (k, (p - s).norm()))
        .collect();
    near.sort_by(|a, b| a.1.total_cmp(&b.1));
    near.truncate(8);
    // Grid neighbours are joined by an edge between a dark and a bright square; diagonal
    // neighbours (which can be nearer on an oblique board) are not.
    let strengths: Vec<f64> = near
        .iter()
        .map(|&(k, _)| edge_strength(img, &s, &points[k]))
        .collect();
    let e_max = strengths.iter().copied().fold(0.0, f64::max);
    if e_max < 0.02 {
        return None;
    }
    let edges: Vec<(usize, f64)> = near
        .iter()
        .zip(&strengths)
        .filter(|(_, &e)| e > 0.5 * e_max)
        .map(|(&n, _)| n)
        .collect();
    let &(a, la) = edges.first()?;
    let d1 = points[a] - s;
    let (b, _) = edges.iter().skip(1).copied().find(|&(k, lk)| {
        let d = points[k] - s;
        let cos = d.dot(&d1) / (lk * la);
        cos.abs() < 0.95 && lk / la < 3.0
    })?;
    let d2 = points[b] - s;
    let mut used = vec![false; points.len()];
    used[seed] = true;
    used[a] = true;
    used[b] = true;
    let tol = 0.3 * la.min(d2.norm());
    let c = nearest_unused(points, &used, &(s + d1 + d2), tol)?;
    used[c] = true;
    let mut grid: Grid = HashMap::new();
    grid.insert((0, 0), seed);
    grid.insert((1, 0), a);
    grid.insert((0, 1), b);
    grid.insert((1, 1), c);
    loop {
        let mut added = false;
        let keys: Vec<(i64, i64)> = grid.keys().copied().collect();
        for (i, j) in keys {
            for (di, dj) in [(1i64, 0i64), (-1, 0), (0, 1), (0, -1)] {
                let target = (i + di, j + dj);
                if grid.contains_key(&target) {
                    continue;
                }
                let Some(&prev) = grid.get(&(i - di, j - dj)) else {
                    continue;
                };
                let p0 = points[grid[&(i, j)]];
                let p1 = points[prev];
                let step = (p0 - p1).norm();
                let pred = match grid.get(&(i - 2 * di, j - 2 * dj)) {
                    Some(&pp) => {
                        let p2 = points[pp];
                        Point2::from(3.0 * p0.coords - 3.0 * p1.coords + p2.coords)
                    }
                    None => Point2::from(2.0 * p0.coords - p1.coords),
                };
                if let Some(k) = nearest_unused(points, &used, &pred, 0.3 * step) {
                    used[k] = true;
                    grid.insert(target, k);
                    added = true;
                }
            }
        }
        if !added {
            break;
        }
    }
    Some(grid)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A synthetic axis-aligned board image: corner (i, j) at (x0 + i·s, y0 + j·s), rendered
    /// with 8×8 supersampling so corners are exact at sub-pixel offsets.
    fn synthetic(cols: u32, rows: u32, s: f64, x0: f64, y0: f64, w: u32, h: u32) -> GrayImage {
        let mut img = GrayImage::new(w, h);
        for v in 0..h {
            for u in 0..w {
                let mut acc = 0.0f64;
                for sy in 0..8 {
                    for sx in 0..8 {
                        let x = f64::from(u) - 0.5 + (f64::from(sx) + 0.5) / 8.0;
                        let y = f64::from(v) - 0.5 + (f64::from(sy) + 0.5) / 8.0;
                        let ix = ((x - x0) / s).floor();
                        let iy = ((y - y0) / s).floor();
                        let on = ix >= -1.0
                            && iy >= -1.0
                            && ix <= f64::from(cols) - 1.0
                            && iy <= f64::from(rows) - 1.0;
                        acc += if on && (ix + iy).rem_euclid(2.0) == 0.0 {
                            20.0
                        } else {
                            220.0
                        };
                    }
                }
                img.put_pixel(u, v, image::Luma([(acc / 64.0).round() as u8]));
            }
        }
        img
    }

    #[test]
    fn finds_axis_aligned_corners_to_sub_pixel() {
        let (x0, y0, s) = (30.3, 25.7, 17.0);
        let img = synthetic(6, 5, s, x0, y0, 200, 160);
        let board = BoardSpec {
            cols: 6,
            rows: 5,
            square_m: 0.02,
        };
        let c = detect_chessboard(&img, &board, &DetectorConfig::default()).unwrap();
        assert_eq!(c.len(), 30);
        for j in 0..5 {
            for i in 0..6 {
                let p = c[j * 6 + i];
                let (ex, ey) = (x0 + i as f64 * s, y0 + j as f64 * s);
                assert!(
                    (p.x - ex).abs() < 0.05 && (p.y - ey).abs() < 0.05,
                    "corner ({i},{j}) at {p:?}, expected ({ex}, {ey})"
                );
            }
        }
    }

    #[test]
    fn colour_fixes_the_half_turn() {
        // The same board rotated by 180° in the image: corner (0, 0) is still the one whose
        // diagonal squares are dark, now at the bottom right.
        let (x0, y0, s) = (30.3, 25.7, 17.0);
        let img = synthetic(6, 5, s, x0, y0, 200, 160);
        let rot = image::imageops::rotate180(&img);
        let board = BoardSpec {
            cols: 6,
            rows: 5,
            square_m: 0.02,
        };
        let c = detect_chessboard(&rot, &board, &DetectorConfig::default()).unwrap();
        let expected = Point2::new(199.0 - x0, 159.0 - y0);
        assert!(
            (c[0] - expected).norm() < 0.05,
            "{:?} vs {expected:?}",
            c[0]
        );
    }

    #[test]
    fn partial_board_is_rejected_with_counts() {
        // Board extends past the right edge: only some columns are inside.
        let img = synthetic(9, 6, 20.0, 60.0, 30.0, 200, 180);
        let board = BoardSpec {
            cols: 9,
            rows: 6,
            square_m: 0.02,
        };
        match detect_chessboard(&img, &board, &DetectorConfig::default()) {
            Err(BoardRejection::Partial {
                found_cols,
                found_rows,
                ..
            }) => {
                assert!(
                    found_cols < 9 && found_rows == 6,
                    "{found_cols}×{found_rows}"
                );
            }
            other => panic!("expected a partial board, got {other:?}"),
        }
    }

    #[test]
    fn blank_image_has_no_corners() {
        let img = GrayImage::from_pixel(100, 80, image::Luma([128]));
        let board = BoardSpec {
            cols: 4,
            rows: 3,
            square_m: 0.02,
        };
        assert_eq!(
            detect_chessboard(&img, &board, &DetectorConfig::default()),
            Err(BoardRejection::NoCorners)
        );
    }
}
