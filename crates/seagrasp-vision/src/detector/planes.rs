//! The detector's input planes: sRGB decoded to linear RGB, smoothed (binomial 3 × 3), then
//! two chroma coordinates and the log-luminance of every pixel.

use super::ClassicalDetector;
use crate::background::Planes;
use image::RgbImage;

pub(super) fn srgb_lut() -> [f32; 256] {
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

impl ClassicalDetector {
    /// Linearises (sRGB decoding) and smooths the image (binomial 3 × 3), then writes the
    /// chroma and log-luminance planes into `planes` (its buffers re-used).
    pub(super) fn planes(&mut self, image: &RgbImage, planes: &mut Planes) {
        #[cfg(target_arch = "x86_64")]
        if seagrasp_geometry::simd::avx2() {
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

#[cfg(test)]
mod tests {
    use super::*;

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
}
