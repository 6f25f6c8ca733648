//! Per-pixel foreground classes: blue and bone scores against the background model in units
//! of its noise scale, then hysteresis; and the half-resolution grid of the first pass.

use super::morphology::label_runs;
use super::{ClassicalDetector, PX_BLUE, PX_BONE, PX_STRONG};
use crate::background::{CellModel, Planes};

impl ClassicalDetector {
    /// Per-pixel foreground class (0, [`PX_BLUE`] or [`PX_BONE`]) after hysteresis, given the
    /// background model.
    pub(super) fn classify_pixels(&mut self, planes: &Planes, model: &CellModel) -> Vec<u8> {
        #[cfg(target_arch = "x86_64")]
        if seagrasp_geometry::simd::avx2() {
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

/// Every second row and column of the classification planes (`br`, `ln L`; `gm` is left
/// empty), and the background model re-expressed on that grid (half the cell size, which
/// must be even).
pub(super) fn subsample(planes: &Planes, model: &CellModel) -> (Planes, CellModel) {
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
pub(super) fn upsample(coarse: &[u8], cw: usize, w: usize, h: usize) -> Vec<u8> {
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn upsampling_covers_each_coarse_pixels_block_odd_sizes_included() {
        // 2 × 2 coarse pixels onto 3 × 3: the last row and column are half blocks.
        let out = upsample(&[1, 2, 3, 4], 2, 3, 3);
        assert_eq!(out, vec![1, 1, 2, 1, 1, 2, 3, 3, 4]);
        let out = upsample(&[5, 6], 2, 4, 2);
        assert_eq!(out, vec![5, 5, 6, 6, 5, 5, 6, 6]);
    }
}
