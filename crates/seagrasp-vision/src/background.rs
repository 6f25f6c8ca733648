//! The coarse background (water and pool floor) model of the classical detector.
//!
//! The image is cut into square cells. For each cell, robust statistics of the pixels not
//! excluded as foreground are kept: the median of two chroma coordinates and of log-luminance,
//! and a noise scale from the median absolute difference of pixels three columns apart (so tile
//! edges and smooth gradients do not inflate it). Cells with too few background pixels are
//! filled from their neighbours. Per pixel, the chroma background and noise are interpolated
//! bilinearly between cell centres; the luminance reference is an *upper envelope*: the
//! brightest cell median of each 3 × 3 cell neighbourhood, so the brighter tile of the
//! checkerboard floor is the reference near tile edges and a darker tile never makes the
//! lighter one look like foreground.

/// Per-pixel features the background model is estimated from (row-major planes).
#[derive(Debug, Clone, Default)]
pub(crate) struct Planes {
    pub width: usize,
    pub height: usize,
    /// Blue-minus-red chroma `(B − R) / (R + G + B)`.
    pub br: Vec<f32>,
    /// Green-minus-magenta chroma `(2G − R − B) / (R + G + B)`.
    pub gm: Vec<f32>,
    /// Natural log of luminance `R + G + B` (linear).
    pub ln_l: Vec<f32>,
}

/// The cell grid.
#[derive(Debug, Clone)]
pub(crate) struct CellModel {
    pub cell: usize,
    pub nx: usize,
    pub ny: usize,
    pub br: Vec<f32>,
    pub gm: Vec<f32>,
    /// Median log-luminance of the cell.
    pub ln_l: Vec<f32>,
    /// Log-luminance of the cell's brighter tile (see [`light_level`]).
    pub ln_hi: Vec<f32>,
    /// Upper envelope of log-luminance (see [`CellModel::compute_envelope`]).
    pub env: Vec<f32>,
    pub sigma_br: Vec<f32>,
    pub sigma_l: Vec<f32>,
    pub valid: Vec<bool>,
    /// The per-cell statistics this model was built from (for [`CellModel::re_estimate`]).
    raw: RawCells,
}

/// Horizontal interpolation of a [`CellModel`]'s maps `[br, env, σ_br, σ_l]` for every column
/// of the image, at every cell row (row-major, `ny × width` per map).
pub(crate) struct Columns {
    rows: [Vec<f32>; 4],
}

/// Per-cell statistics of the background samples, before smoothing, outlier rejection and
/// filling.
#[derive(Debug, Clone)]
struct RawCells {
    cell: usize,
    nx: usize,
    ny: usize,
    br: Vec<f32>,
    gm: Vec<f32>,
    ln_l: Vec<f32>,
    ln_hi: Vec<f32>,
    sigma_br: Vec<f32>,
    sigma_l: Vec<f32>,
    valid: Vec<bool>,
}

/// Robust noise floor for the chroma noise scale (after smoothing), and for log-luminance.
const MIN_SIGMA_BR: f32 = 0.004;
const MIN_SIGMA_L: f32 = 0.01;
/// Chroma difference between neighbouring background cells that is never an object.
const CELL_CHROMA_TOLERANCE: f32 = 0.035;

/// The element of rank `len / 2` (0 for an empty slice); may reorder `v`.
fn median(v: &mut [f32]) -> f32 {
    if v.is_empty() {
        return 0.0;
    }
    let mid = v.len() / 2;
    // Short slices (every per-cell statistic) select on order-preserving integer keys on the
    // stack: integer comparisons instead of `total_cmp`, the same element.
    const SHORT: usize = 128;
    if v.len() <= SHORT {
        let mut keys = [0u32; SHORT];
        for (k, &x) in keys.iter_mut().zip(v.iter()) {
            *k = ordered_bits(x);
        }
        let keys = &mut keys[..v.len()];
        if keys.len() <= 32 {
            // Sorting networks (the standard library's small sort) beat selection here.
            keys.sort_unstable();
            return from_ordered_bits(keys[mid]);
        }
        let (_, m, _) = keys.select_nth_unstable(mid);
        return from_ordered_bits(*m);
    }
    let (_, m, _) = v.select_nth_unstable_by(mid, f32::total_cmp);
    *m
}

impl CellModel {
    /// Estimates the model from `planes`, skipping pixels where `exclude` is non-zero (when
    /// given). Returns `None` if no cell has enough background pixels.
    pub fn estimate(planes: &Planes, cell: usize, exclude: Option<&[u8]>) -> Option<CellModel> {
        Self::from_raw(Self::raw_cells(planes, cell, exclude, None))
    }

    /// As [`CellModel::estimate`], re-using `previous`'s per-cell statistics for every cell
    /// whose samples `exclude` does not touch (they would come out the same), so a second
    /// pass with a few objects masked costs a fraction of the first. Bit-identical to
    /// `estimate(planes, previous.cell, Some(exclude))` when `previous` was estimated from
    /// the same planes with nothing excluded.
    pub fn re_estimate(planes: &Planes, previous: &CellModel, exclude: &[u8]) -> Option<CellModel> {
        Self::from_raw(Self::raw_cells(
            planes,
            previous.cell,
            Some(exclude),
            Some(&previous.raw),
        ))
    }

    /// Per-cell statistics before any neighbourhood processing.
    fn raw_cells(
        planes: &Planes,
        cell: usize,
        exclude: Option<&[u8]>,
        reuse: Option<&RawCells>,
    ) -> RawCells {
        let (w, h) = (planes.width, planes.height);
        let cell = cell.max(4);
        // Samples on every `step`-th row and column: 8 × 8 of them in a whole cell whose side
        // is a multiple of 8 (plenty for the medians, a fraction of the work).
        let step = (cell / 8).max(1);
        let nx = w.div_ceil(cell);
        let ny = h.div_ceil(cell);
        let n = nx * ny;
        let mut m = match reuse {
            Some(r) if r.cell == cell && r.nx == nx && r.ny == ny => r.clone(),
            _ => RawCells {
                cell,
                nx,
                ny,
                br: vec![0.0; n],
                gm: vec![0.0; n],
                ln_l: vec![0.0; n],
                ln_hi: vec![0.0; n],
                sigma_br: vec![0.0; n],
                sigma_l: vec![0.0; n],
                valid: vec![false; n],
            },
        };
        let reusing = reuse.is_some_and(|r| r.cell == cell && r.nx == nx && r.ny == ny);
        let mut s_br = Vec::with_capacity(cell * cell);
        let mut s_gm = Vec::with_capacity(cell * cell);
        let mut s_l = Vec::with_capacity(cell * cell);
        let mut d_br = Vec::with_capacity(cell * cell);
        let mut d_l = Vec::with_capacity(cell * cell);
        let mut keys = Vec::with_capacity(cell * cell);
        const LAG: usize = 3;
        for cy in 0..ny {
            for cx in 0..nx {
                let (u0, v0) = (cx * cell, cy * cell);
                let (u1, v1) = ((u0 + cell).min(w), (v0 + cell).min(h));
                // A cell none of whose samples (nor their lagged partners) is excluded has the
                // statistics it had without exclusion.
                if reusing {
                    let touched = exclude.is_some_and(|e| {
                        (v0..v1).step_by(step).any(|v| {
                            e[v * w + u0..v * w + (u1 + LAG).min(w)]
                                .iter()
                                .any(|&x| x != 0)
                        })
                    });
                    if !touched {
                        continue;
                    }
                }
                s_br.clear();
                s_gm.clear();
                s_l.clear();
                d_br.clear();
                d_l.clear();
                let mut total = 0usize;
                for v in (v0..v1).step_by(step) {
                    for u in (u0..u1).step_by(step) {
                        total += 1;
                        let i = v * w + u;
                        if exclude.is_some_and(|e| e[i] != 0) {
                            continue;
                        }
                        s_br.push(planes.br[i]);
                        s_gm.push(planes.gm[i]);
                        s_l.push(planes.ln_l[i]);
                        if u + LAG < w && exclude.is_none_or(|e| e[i + LAG] == 0) {
                            d_br.push((planes.br[i] - planes.br[i + LAG]).abs());
                            d_l.push((planes.ln_l[i] - planes.ln_l[i + LAG]).abs());
                        }
                    }
                }
                let k = cy * nx + cx;
                // A cell needs a third of its samples to be background.
                if total == 0 || s_br.len() * 3 < total || d_br.len() < 4 {
                    m.valid[k] = false;
                    for map in [
                        &mut m.br,
                        &mut m.gm,
                        &mut m.ln_l,
                        &mut m.ln_hi,
                        &mut m.sigma_br,
                        &mut m.sigma_l,
                    ] {
                        map[k] = 0.0;
                    }
                    continue;
                }
                m.valid[k] = true;
                let scale = 1.4826 / std::f32::consts::SQRT_2;
                let sigma_br = median(&mut d_br) * scale;
                let sigma_l = median(&mut d_l) * scale;
                let (ln_hi, ln_median) = light_level(&s_l, &s_br, sigma_l, sigma_br, &mut keys);
                m.ln_hi[k] = ln_hi;
                m.br[k] = median(&mut s_br);
                m.gm[k] = median(&mut s_gm);
                m.ln_l[k] = ln_median;
                m.sigma_br[k] = sigma_br;
                m.sigma_l[k] = sigma_l;
            }
        }
        m
    }

    /// The model from per-cell statistics: smoothed noise scales, outlier cells rejected,
    /// gaps filled, the envelope.
    fn from_raw(raw: RawCells) -> Option<CellModel> {
        if !raw.valid.iter().any(|&v| v) {
            return None;
        }
        let mut m = CellModel {
            cell: raw.cell,
            nx: raw.nx,
            ny: raw.ny,
            br: raw.br.clone(),
            gm: raw.gm.clone(),
            ln_l: raw.ln_l.clone(),
            ln_hi: raw.ln_hi.clone(),
            env: vec![0.0; raw.nx * raw.ny],
            sigma_br: raw.sigma_br.clone(),
            sigma_l: raw.sigma_l.clone(),
            valid: raw.valid.clone(),
            raw,
        };
        m.smooth_sigmas();
        m.reject_outlier_cells();
        m.fill_invalid();
        m.compute_envelope();
        Some(m)
    }

    /// Marks cells whose chroma departs from their surroundings by more than about six noise
    /// scales of a cell median (an object covering most of a cell), so the fill step replaces
    /// them. The surroundings are the median over the 9 × 9 cell neighbourhood (every second
    /// cell) of the chroma
    /// after removing a robust cubic trend over the image: detrending keeps smooth gradients
    /// (near lamp-lit floor to far veiling light) from looking like objects, the wide median
    /// keeps objects up to a third of the neighbourhood (a skull seen from 0.3 m) from hiding
    /// themselves.
    fn reject_outlier_cells(&mut self) {
        const R: usize = 4;
        let (nx, ny) = (self.nx, self.ny);
        let mut reject = vec![false; nx * ny];
        let trend_br = robust_trend(&self.br, &self.valid, nx, ny);
        let trend_gm = robust_trend(&self.gm, &self.valid, nx, ny);
        let res_br: Vec<f32> = self.br.iter().zip(&trend_br).map(|(a, b)| a - b).collect();
        let res_gm: Vec<f32> = self.gm.iter().zip(&trend_gm).map(|(a, b)| a - b).collect();
        let mut nb_br = Vec::with_capacity((R + 1).pow(2));
        let mut nb_gm = Vec::with_capacity((R + 1).pow(2));
        for cy in 0..ny {
            for cx in 0..nx {
                let k = cy * nx + cx;
                if !self.valid[k] {
                    continue;
                }
                nb_br.clear();
                nb_gm.clear();
                // Every second cell of the 9 × 9 neighbourhood: the same reach, a quarter of
                // the work.
                for y in (cy.saturating_sub(R)..(cy + R + 1).min(ny)).step_by(2) {
                    for x in (cx.saturating_sub(R)..(cx + R + 1).min(nx)).step_by(2) {
                        let j = y * nx + x;
                        if self.valid[j] {
                            nb_br.push(res_br[j]);
                            nb_gm.push(res_gm[j]);
                        }
                    }
                }
                if nb_br.len() < 6 {
                    continue;
                }
                // A cell median of ~30 effective samples has about a quarter of the pixel noise:
                // 1.5 pixel σ is ~6 σ of the median. Real background chroma varies by a few
                // hundredths between neighbouring cells (tiles): hence the floor.
                let s = self.sigma_br[k];
                let dbr = (res_br[k] - median(&mut nb_br)).abs();
                let dgm = (res_gm[k] - median(&mut nb_gm)).abs();
                if dbr.max(dgm) > (1.5 * s).max(CELL_CHROMA_TOLERANCE) {
                    reject[k] = true;
                }
            }
        }
        for (v, r) in self.valid.iter_mut().zip(reject) {
            if r {
                *v = false;
            }
        }
    }

    /// Fills invalid cells with the mean of their valid 8-neighbours, growing inwards; the
    /// brighter-tile level takes the neighbours' maximum instead (where an object hides the
    /// floor, assume the brighter tile, so floor between ribs never looks bright).
    fn fill_invalid(&mut self) {
        let (nx, ny) = (self.nx, self.ny);
        let mut known = self.valid.clone();
        loop {
            let mut updates = Vec::new();
            for cy in 0..ny {
                for cx in 0..nx {
                    let k = cy * nx + cx;
                    if known[k] {
                        continue;
                    }
                    let mut acc = [0.0f32; 5];
                    let mut hi = f32::NEG_INFINITY;
                    let mut n = 0.0f32;
                    for y in cy.saturating_sub(1)..(cy + 2).min(ny) {
                        for x in cx.saturating_sub(1)..(cx + 2).min(nx) {
                            let j = y * nx + x;
                            if known[j] {
                                acc[0] += self.br[j];
                                acc[1] += self.gm[j];
                                acc[2] += self.ln_l[j];
                                acc[3] += self.sigma_br[j];
                                acc[4] += self.sigma_l[j];
                                hi = hi.max(self.ln_hi[j]);
                                n += 1.0;
                            }
                        }
                    }
                    if n > 0.0 {
                        updates.push((k, acc.map(|a| a / n), hi));
                    }
                }
            }
            if updates.is_empty() {
                break;
            }
            for (k, a, hi) in updates {
                self.br[k] = a[0];
                self.gm[k] = a[1];
                self.ln_l[k] = a[2];
                self.sigma_br[k] = a[3];
                self.sigma_l[k] = a[4];
                self.ln_hi[k] = hi;
                known[k] = true;
            }
        }
    }

    /// Replaces each valid cell's noise scales by the median over the valid cells of its 5 × 5
    /// neighbourhood (cells on edges or with residual structure would otherwise dull the
    /// detector locally), with a floor.
    fn smooth_sigmas(&mut self) {
        let (nx, ny) = (self.nx, self.ny);
        let mut sb = self.sigma_br.clone();
        let mut sl = self.sigma_l.clone();
        let mut a = Vec::with_capacity(25);
        let mut b = Vec::with_capacity(25);
        for cy in 0..ny {
            for cx in 0..nx {
                if !self.valid[cy * nx + cx] {
                    continue;
                }
                a.clear();
                b.clear();
                for y in cy.saturating_sub(2)..(cy + 3).min(ny) {
                    for x in cx.saturating_sub(2)..(cx + 3).min(nx) {
                        if self.valid[y * nx + x] {
                            a.push(self.sigma_br[y * nx + x]);
                            b.push(self.sigma_l[y * nx + x]);
                        }
                    }
                }
                sb[cy * nx + cx] = median(&mut a).max(MIN_SIGMA_BR);
                sl[cy * nx + cx] = median(&mut b).max(MIN_SIGMA_L);
            }
        }
        self.sigma_br = sb;
        self.sigma_l = sl;
    }

    /// The luminance envelope: a robust cubic trend of the cell medians over the image (the
    /// lamp's fall-off, the fade into veiling light) plus the largest residual of the cells'
    /// brighter-tile levels in the 3 × 3 cell neighbourhood: the brighter tile level near a
    /// tile edge, even where the brighter tile covers only a sliver of a cell.
    fn compute_envelope(&mut self) {
        let (nx, ny) = (self.nx, self.ny);
        let trend = robust_trend(&self.ln_l, &self.valid, nx, ny);
        for cy in 0..ny {
            for cx in 0..nx {
                let mut best = f32::NEG_INFINITY;
                for y in cy.saturating_sub(1)..(cy + 2).min(ny) {
                    for x in cx.saturating_sub(1)..(cx + 2).min(nx) {
                        let j = y * nx + x;
                        best = best.max(self.ln_hi[j] - trend[j]);
                    }
                }
                let k = cy * nx + cx;
                self.env[k] = trend[k] + best;
            }
        }
    }

    /// The same model on the grid of every second pixel row and column (cells of half the
    /// size in that grid's pixels; the interpolation nodes move by a quarter of a full-
    /// resolution pixel, which is immaterial for the coarse exclusion pass it serves).
    pub fn halved(&self) -> CellModel {
        let mut m = self.clone();
        m.cell = (self.cell / 2).max(2);
        m
    }

    /// Bilinear interpolation weights along one axis for pixel coordinate `p`: the lower cell
    /// index, the upper one and the weight of the upper one.
    #[inline]
    fn axis(&self, p: usize, n: usize) -> (usize, usize, f32) {
        let f = (p as f32 + 0.5) / self.cell as f32 - 0.5;
        if f <= 0.0 || n < 2 {
            return (0, 0, 0.0);
        }
        let i0 = f as usize;
        if i0 + 1 >= n {
            return (n - 1, n - 1, 0.0);
        }
        (i0, i0 + 1, f - i0 as f32)
    }

    /// Bilinear interpolation of the per-pixel maps `[br, env, σ_br, σ_l]` along one image row
    /// into `out` (each `width` long), from `xs` (made by [`CellModel::columns`] of this model
    /// for this width): the maps are already interpolated along x at every cell row, so a row
    /// is one blend of two of those per value, a loop the compiler vectorises (the same
    /// operations in the same order as the pixel-by-pixel formula: bit-identical).
    #[inline(always)]
    pub fn row(&self, v: usize, width: usize, xs: &Columns, out: &mut [Vec<f32>; 4]) {
        let (y0, y1, wy) = self.axis(v, self.ny);
        for (map, o) in xs.rows.iter().zip(out.iter_mut()) {
            o.resize(width, 0.0);
            let (r0, r1) = (
                &map[y0 * width..(y0 + 1) * width],
                &map[y1 * width..(y1 + 1) * width],
            );
            for (dst, (&a, &b)) in o.iter_mut().zip(r0.iter().zip(r1)) {
                *dst = a + wy * (b - a);
            }
        }
    }

    /// The horizontal interpolation of the maps `[br, env, σ_br, σ_l]` at every column and
    /// cell row, for [`CellModel::row`].
    pub fn columns(&self, width: usize) -> Columns {
        let mut runs: Vec<(usize, usize, usize, usize)> = Vec::new();
        let mut wx = Vec::with_capacity(width);
        for u in 0..width {
            let (x0, x1, w) = self.axis(u, self.nx);
            wx.push(w);
            match runs.last_mut() {
                Some(run) if run.2 == x0 && run.3 == x1 => run.1 = u + 1,
                _ => runs.push((u, u + 1, x0, x1)),
            }
        }
        let maps: [&Vec<f32>; 4] = [&self.br, &self.env, &self.sigma_br, &self.sigma_l];
        let rows = maps.map(|map| {
            let mut out = vec![0.0f32; self.ny * width];
            for (y, o) in out.chunks_exact_mut(width.max(1)).enumerate().take(self.ny) {
                let r = &map[y * self.nx..(y + 1) * self.nx];
                // Runs of columns between the same two cell centres share their two corner
                // values.
                for &(start, end, x0, x1) in &runs {
                    let (a0, d0) = (r[x0], r[x1] - r[x0]);
                    for (dst, &w) in o[start..end].iter_mut().zip(&wx[start..end]) {
                        *dst = a0 + w * d0;
                    }
                }
            }
            out
        });
        Columns { rows }
    }

    /// The background's `[br, gm, median ln L, env]` at pixel `(u, v)` (bilinear), for the few
    /// pixels that need them.
    #[cfg(test)]
    pub fn at(&self, u: usize, v: usize) -> [f32; 4] {
        self.at_axes(self.x_axis(u), self.y_axis(v))
    }

    /// The interpolation nodes and weight of column `u` (see [`CellModel::at_axes`]).
    pub fn x_axis(&self, u: usize) -> (usize, usize, f32) {
        self.axis(u, self.nx)
    }

    /// The interpolation nodes and weight of row `v` (see [`CellModel::at_axes`]).
    pub fn y_axis(&self, v: usize) -> (usize, usize, f32) {
        self.axis(v, self.ny)
    }

    /// [`CellModel::at`] from a column's and a row's interpolation nodes (computed once for
    /// many pixels).
    #[inline]
    pub fn at_axes(&self, x: (usize, usize, f32), y: (usize, usize, f32)) -> [f32; 4] {
        let ((x0, x1, wx), (y0, y1, wy)) = (x, y);
        let lerp = |m: &[f32]| {
            let a = m[y0 * self.nx + x0] + wx * (m[y0 * self.nx + x1] - m[y0 * self.nx + x0]);
            let b = m[y1 * self.nx + x0] + wx * (m[y1 * self.nx + x1] - m[y1 * self.nx + x0]);
            a + wy * (b - a)
        };
        [
            lerp(&self.br),
            lerp(&self.gm),
            lerp(&self.ln_l),
            lerp(&self.env),
        ]
    }
}

/// The brighter background level among a cell's samples `(ln L, chroma)`: if the samples
/// split (Otsu) into two luminance clusters far apart compared with the noise, with at least
/// a tenth of the samples in the brighter one and the same chroma in both (two floor tiles,
/// not an object on a tile), the median of the brighter cluster; otherwise the median of all.
/// Returns that level and the median of all the samples' ln L.
fn light_level(
    ln_l: &[f32],
    br: &[f32],
    sigma_l: f32,
    sigma_br: f32,
    keys: &mut Vec<u64>,
) -> (f32, f32) {
    // Sort the samples by ln L as packed integer keys (order-preserving bits of ln L above
    // the chroma's bits): one `u64` sort, several times faster than sorting `(f32, f32)`
    // pairs through a comparator.
    keys.clear();
    keys.extend(
        ln_l.iter()
            .zip(br)
            .map(|(&l, &b)| (u64::from(ordered_bits(l)) << 32) | u64::from(b.to_bits())),
    );
    keys.sort_unstable();
    let n = keys.len();
    if n == 0 {
        return (0.0, 0.0);
    }
    let key_l = |k: u64| from_ordered_bits((k >> 32) as u32);
    let key_br = |k: u64| f32::from_bits(k as u32);
    let all_median = key_l(keys[n / 2]);
    if n < 10 {
        return (all_median, all_median);
    }
    // Otsu on the sorted values: maximise n_lo n_hi (mean_hi − mean_lo)².
    let total: f64 = keys.iter().map(|&k| f64::from(key_l(k))).sum();
    let (mut best, mut split, mut acc) = (0.0f64, 0usize, 0.0f64);
    for i in 1..n {
        acc += f64::from(key_l(keys[i - 1]));
        let (a, b) = (i as f64, (n - i) as f64);
        let d = (total - acc) / b - acc / a;
        let score = a * b * d * d;
        if score > best {
            best = score;
            split = i;
        }
    }
    let n_hi = n - split;
    if split == 0 || n_hi * 10 < n {
        return (all_median, all_median);
    }
    let (lo, hi) = keys.split_at(split);
    let mean = |s: &[u64]| s.iter().map(|&k| key_l(k)).sum::<f32>() / s.len() as f32;
    if mean(hi) - mean(lo) < 4.0 * sigma_l.max(MIN_SIGMA_L) {
        return (all_median, all_median);
    }
    let med_br = |s: &[u64]| {
        let mut v: Vec<f32> = s.iter().map(|&p| key_br(p)).collect();
        median(&mut v)
    };
    if (med_br(hi) - med_br(lo)).abs() > (1.2 * sigma_br).max(CELL_CHROMA_TOLERANCE) {
        return (all_median, all_median);
    }
    (key_l(hi[hi.len() / 2]), all_median)
}

/// The bits of a finite `f32` as a `u32` whose unsigned order is the numbers' order.
#[inline]
fn ordered_bits(x: f32) -> u32 {
    let b = x.to_bits();
    if b >> 31 == 1 {
        !b
    } else {
        b | 0x8000_0000
    }
}

/// Inverse of [`ordered_bits`].
#[inline]
fn from_ordered_bits(k: u32) -> f32 {
    f32::from_bits(if k >> 31 == 1 { k & 0x7fff_ffff } else { !k })
}

/// A cubic polynomial in the normalised cell coordinates fitted to `values` by iteratively
/// reweighted least squares (Tukey's biweight on residuals scaled by their MAD), evaluated at
/// every cell. Falls back to the median of the valid values if the fit is singular.
fn robust_trend(values: &[f32], valid: &[bool], nx: usize, ny: usize) -> Vec<f32> {
    const TERMS: usize = 10;
    let basis = |cx: usize, cy: usize| -> [f64; TERMS] {
        let x = if nx > 1 {
            2.0 * cx as f64 / (nx - 1) as f64 - 1.0
        } else {
            0.0
        };
        let y = if ny > 1 {
            2.0 * cy as f64 / (ny - 1) as f64 - 1.0
        } else {
            0.0
        };
        [
            1.0,
            x,
            y,
            x * x,
            x * y,
            y * y,
            x * x * x,
            x * x * y,
            x * y * y,
            y * y * y,
        ]
    };
    let mut vals: Vec<f32> = values
        .iter()
        .zip(valid)
        .filter(|(_, v)| **v)
        .map(|(x, _)| *x)
        .collect();
    let fallback = vec![median(&mut vals); nx * ny];
    if vals.len() < 3 * TERMS {
        return fallback;
    }
    let cells: Vec<(usize, [f64; TERMS], f64)> = (0..nx * ny)
        .filter(|&k| valid[k])
        .map(|k| (k, basis(k % nx, k / nx), f64::from(values[k])))
        .collect();
    // Each cell's basis products φ_i φ_j (upper triangle), once: the weighted normal
    // equations of every iteration are then a weighted sum of them (the same products in the
    // same order as accumulating w·φφᵀ, a quarter of the work).
    const UPPER: usize = TERMS * (TERMS + 1) / 2;
    let products: Vec<[f64; UPPER]> = cells
        .iter()
        .map(|(_, phi, _)| {
            let mut p = [0.0; UPPER];
            let mut k = 0;
            for i in 0..TERMS {
                for j in i..TERMS {
                    p[k] = phi[i] * phi[j];
                    k += 1;
                }
            }
            p
        })
        .collect();
    let mut weights = vec![1.0f64; cells.len()];
    let mut coef = nalgebra::SVector::<f64, TERMS>::zeros();
    for _ in 0..6 {
        let mut upper = [0.0f64; UPPER];
        let mut atb = nalgebra::SVector::<f64, TERMS>::zeros();
        for (((_, phi, y), p), w) in cells.iter().zip(&products).zip(&weights) {
            for (a, b) in upper.iter_mut().zip(p) {
                *a += b * w;
            }
            let yw = y * w;
            for (a, b) in atb.iter_mut().zip(phi) {
                *a += b * yw;
            }
        }
        let mut ata = nalgebra::SMatrix::<f64, TERMS, TERMS>::zeros();
        let mut k = 0;
        for i in 0..TERMS {
            for j in i..TERMS {
                ata[(i, j)] = upper[k];
                ata[(j, i)] = upper[k];
                k += 1;
            }
        }
        // A whisper of ridge regularisation keeps sparse or collinear cell sets solvable.
        ata += nalgebra::SMatrix::<f64, TERMS, TERMS>::identity() * 1e-6;
        let Some(sol) = ata.cholesky().map(|c| c.solve(&atb)) else {
            return fallback;
        };
        coef = sol;
        let mut res: Vec<f32> = cells
            .iter()
            .map(|(_, phi, y)| {
                let f: f64 = phi.iter().zip(coef.iter()).map(|(a, b)| a * b).sum();
                (y - f).abs() as f32
            })
            .collect();
        let scale = (f64::from(median(&mut res.clone())) * 1.4826).max(1e-3);
        for (w, r) in weights.iter_mut().zip(res.drain(..)) {
            let u = f64::from(r) / (4.685 * scale);
            *w = if u < 1.0 { (1.0 - u * u).powi(2) } else { 0.0 };
        }
    }
    (0..nx * ny)
        .map(|k| {
            let phi = basis(k % nx, k / nx);
            phi.iter().zip(coef.iter()).map(|(a, b)| a * b).sum::<f64>() as f32
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn planes(w: usize, h: usize, f: impl Fn(usize, usize) -> (f32, f32, f32)) -> Planes {
        let mut p = Planes {
            width: w,
            height: h,
            br: vec![0.0; w * h],
            gm: vec![0.0; w * h],
            ln_l: vec![0.0; w * h],
        };
        for v in 0..h {
            for u in 0..w {
                let (a, b, c) = f(u, v);
                p.br[v * w + u] = a;
                p.gm[v * w + u] = b;
                p.ln_l[v * w + u] = c;
            }
        }
        p
    }

    #[test]
    fn a_uniform_background_is_recovered_and_an_object_is_rejected() {
        // A flat background with a deterministic ±0.01 ripple, and a 40 × 40 strongly blue
        // square that covers whole cells.
        let p = planes(160, 120, |u, v| {
            let ripple = if (u * 7 + v * 13) % 5 < 2 {
                0.01
            } else {
                -0.01
            };
            if (60..100).contains(&u) && (40..80).contains(&v) {
                (0.5, 0.0, -1.0)
            } else {
                (0.05 + ripple, -0.02, -2.0 + ripple)
            }
        });
        let m = CellModel::estimate(&p, 16, None).unwrap();
        for k in 0..m.nx * m.ny {
            assert!((m.br[k] - 0.05).abs() < 0.015, "cell {k}: {}", m.br[k]);
            assert!((m.ln_l[k] + 2.0).abs() < 0.015, "cell {k}: {}", m.ln_l[k]);
        }
        let mut out: [Vec<f32>; 4] = Default::default();
        m.row(80, 160, &m.columns(160), &mut out);
        assert!((out[0][60] - 0.05).abs() < 0.015);
        assert!((m.at(60, 80)[0] - 0.05).abs() < 0.015);
    }

    /// The vectorised rows are the pixel-by-pixel bilinear interpolation, bit for bit.
    #[test]
    fn rows_match_the_per_pixel_interpolation() {
        let p = planes(150, 70, |u, v| {
            let (x, y) = (u as f32 / 150.0, v as f32 / 70.0);
            (
                0.1 * x - 0.05 * y * y,
                0.02 * x * y,
                -2.0 + 0.3 * x + 0.2 * (7.0 * y).sin(),
            )
        });
        let m = CellModel::estimate(&p, 16, None).unwrap();
        let xs = m.columns(150);
        let mut out: [Vec<f32>; 4] = Default::default();
        for v in 0..70 {
            m.row(v, 150, &xs, &mut out);
            for (u, (row_br, row_env)) in out[0].iter().zip(&out[1]).enumerate() {
                let [br, _, _, env] = m.at(u, v);
                assert_eq!(row_br.to_bits(), br.to_bits(), "br at ({u}, {v})");
                assert_eq!(row_env.to_bits(), env.to_bits(), "env at ({u}, {v})");
            }
        }
    }

    #[test]
    fn the_envelope_takes_the_brighter_of_two_tiles() {
        // Left half dark (ln L = −2.3), right half light (−2.0).
        let p = planes(128, 64, |u, _| (0.0, 0.0, if u < 64 { -2.3 } else { -2.0 }));
        let m = CellModel::estimate(&p, 16, None).unwrap();
        // The cell just left of the edge has the light tile in its neighbourhood: its envelope
        // is much nearer the light level than its own (dark) median. (Not exactly the light
        // level: with a single edge in the image the cubic trend bends across it, and the
        // neighbour's offset is transferred along that slope.)
        assert!((m.ln_l[3] + 2.3).abs() < 1e-6);
        assert!(m.env[3] > -2.15, "{}", m.env[3]);
        // Far from the edge it is its own tile.
        assert!((m.env[0] + 2.3).abs() < 0.1, "{}", m.env[0]);
    }

    #[test]
    fn re_estimating_with_a_mask_equals_estimating_with_it() {
        let p = planes(200, 150, |u, v| {
            let n = ((u * 31 + v * 17) % 11) as f32 * 0.002;
            if (50..90).contains(&u) && (30..70).contains(&v) {
                (0.4, 0.1, -1.2 + n)
            } else {
                (
                    0.02 + n + 0.0005 * u as f32,
                    -0.01 - n,
                    -2.0 + 0.003 * v as f32 + n,
                )
            }
        });
        let first = CellModel::estimate(&p, 16, None).unwrap();
        let mut ex = vec![0u8; 200 * 150];
        for v in 25..75 {
            for u in 45..95 {
                ex[v * 200 + u] = 1;
            }
        }
        let direct = CellModel::estimate(&p, 16, Some(&ex)).unwrap();
        let reused = CellModel::re_estimate(&p, &first, &ex).unwrap();
        for (name, a, b) in [
            ("br", &direct.br, &reused.br),
            ("gm", &direct.gm, &reused.gm),
            ("ln_l", &direct.ln_l, &reused.ln_l),
            ("env", &direct.env, &reused.env),
            ("sigma_br", &direct.sigma_br, &reused.sigma_br),
            ("sigma_l", &direct.sigma_l, &reused.sigma_l),
        ] {
            assert_eq!(a, b, "{name}");
        }
        assert_eq!(direct.valid, reused.valid);
        // And the mask mattered: the object's cells are out of the statistics.
        assert_ne!(first.valid, direct.valid);
    }

    #[test]
    fn fully_excluded_image_has_no_model() {
        let p = planes(32, 32, |_, _| (0.0, 0.0, 0.0));
        let ex = vec![1u8; 32 * 32];
        assert!(CellModel::estimate(&p, 16, Some(&ex)).is_none());
    }
}
