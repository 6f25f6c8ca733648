//! The sensor: optional Gaussian blur, shot and read noise from a vectorisable generator, and
//! quantisation and sRGB encoding to 8 bits.

use super::Renderer;
use image::RgbImage;
use rayon::prelude::*;

impl Renderer {
    /// The sensor's noise parameters.
    pub(super) fn sensor_noise(&self) -> SensorNoise {
        let read2 = (self.config.read_noise * self.config.read_noise) as f32;
        let shot = self.config.shot_noise as f32;
        SensorNoise {
            read2,
            shot,
            noisy: read2 > 0.0 || shot > 0.0,
        }
    }

    /// Blurs the linear image with the configured Gaussian (separable, edges replicated).
    pub(super) fn blur(&mut self) {
        let sigma = self.config.blur_sigma_px as f32;
        let radius = (3.0 * sigma).ceil() as i64;
        let kernel: Vec<f32> = (-radius..=radius)
            .map(|i| (-(i * i) as f32 / (2.0 * sigma * sigma)).exp())
            .collect();
        let sum: f32 = kernel.iter().sum();
        let kernel: Vec<f32> = kernel.iter().map(|k| k / sum).collect();
        let (w, h) = (self.output.width as i64, self.output.height as i64);
        self.scratch.resize(self.output.data.len(), [0.0; 3]);
        for pass in 0..2 {
            let (src, dst) = if pass == 0 {
                (&self.output.data, &mut self.scratch)
            } else {
                (&self.scratch, &mut self.output.data)
            };
            for y in 0..h {
                for x in 0..w {
                    let mut acc = [0.0f32; 3];
                    for (k, wk) in kernel.iter().enumerate() {
                        let o = k as i64 - radius;
                        let (sx, sy) = if pass == 0 {
                            ((x + o).clamp(0, w - 1), y)
                        } else {
                            (x, (y + o).clamp(0, h - 1))
                        };
                        let p = src[(sy * w + sx) as usize];
                        for ch in 0..3 {
                            acc[ch] += wk * p[ch];
                        }
                    }
                    dst[(y * w + x) as usize] = acc;
                }
            }
        }
    }

    /// The linear image with sensor noise from `seed`, encoded to 8-bit sRGB.
    pub(super) fn encode(&self, seed: u64) -> RgbImage {
        let noise = self.sensor_noise();
        let srgb = &self.srgb;
        let mut img = RgbImage::new(self.output.width, self.output.height);
        let row_len = 3 * self.output.width as usize;
        let src = self.output.data.as_flattened();
        // Each row has its own generator seeded from the frame seed and the row, so rows can be
        // encoded in any order on any number of threads with identical results.
        let work = |(row, (src, dst)): (usize, (&[f32], &mut [u8]))| {
            noise.encode_row(NoiseRng::new(seed, row as u64), src, dst, srgb);
        };
        let dst: &mut [u8] = &mut img;
        if self.parallel {
            src.par_chunks(row_len)
                .zip(dst.par_chunks_mut(row_len))
                .enumerate()
                .for_each(work);
        } else {
            src.chunks(row_len)
                .zip(dst.chunks_mut(row_len))
                .enumerate()
                .for_each(work);
        }
        img
    }
}

/// The sensor's noise parameters: σ² = `read2` + `shot` · s.
#[derive(Clone, Copy)]
pub(super) struct SensorNoise {
    read2: f32,
    shot: f32,
    /// Whether either is non-zero.
    noisy: bool,
}

impl SensorNoise {
    /// Adds noise to one row of linear values, quantises them to 12 bits and encodes them as
    /// 8-bit sRGB through the `srgb` table (4096 entries).
    pub(super) fn encode_row(&self, rng: NoiseRng, src: &[f32], dst: &mut [u8], srgb: &[u8; 4096]) {
        #[cfg(target_arch = "x86_64")]
        if seagrasp_geometry::simd::avx2() {
            // SAFETY: the CPU supports AVX2 (checked at run time just above).
            unsafe { self.encode_row_avx2(rng, src, dst, srgb) };
            return;
        }
        self.encode_row_impl(rng, src, dst, srgb);
    }

    /// [`SensorNoise::encode_row`] compiled for AVX2 (bit-identical: no FMA).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn encode_row_avx2(&self, rng: NoiseRng, src: &[f32], dst: &mut [u8], srgb: &[u8; 4096]) {
        self.encode_row_impl(rng, src, dst, srgb);
    }

    #[inline(always)]
    fn encode_row_impl(&self, mut rng: NoiseRng, src: &[f32], dst: &mut [u8], srgb: &[u8; 4096]) {
        let (read2, shot) = (self.read2, self.shot);
        let mut bits = [0u32; NOISE_CHUNK];
        let mut q = [0i32; NOISE_CHUNK];
        let mut buf = [0.0f32; NOISE_CHUNK];
        for (src, dst) in src.chunks(NOISE_CHUNK).zip(dst.chunks_mut(NOISE_CHUNK)) {
            if self.noisy {
                rng.fill(&mut bits);
            }
            // Shot + read noise, σ² = read² + shot·s, then quantisation to 12 bits
            // (vectorisable: fixed trip count, no branches). Without noise `bits` stay 0
            // and σ = 0, so the noise term is exactly 0.
            let src: &[f32; NOISE_CHUNK] = match src.try_into() {
                Ok(full) => full,
                Err(_) => {
                    buf[..src.len()].copy_from_slice(src);
                    &buf
                }
            };
            for k in 0..NOISE_CHUNK {
                let v = src[k];
                let noise = (read2 + shot * v.max(0.0)).sqrt() * unit_noise(bits[k]);
                q[k] = round_to_index((v + noise).clamp(0.0, 1.0) * 4095.0);
            }
            for (d, &qk) in dst.iter_mut().zip(&q) {
                // (`q` ∈ [0, 4095] for every non-NaN value; the mask only spares the bounds check.)
                *d = srgb[(qk & 4095) as usize];
            }
        }
    }
}

/// Values encoded per chunk (a multiple of [`NOISE_LANES`]).
const NOISE_CHUNK: usize = 64;
/// Independent generators stepped in lockstep.
const NOISE_LANES: usize = 16;

/// The sensor-noise generator: [`NOISE_LANES`] xoshiro128++ generators (Blackman & Vigna; 32-bit
/// state words, shifts, rotations and additions only) in structure-of-arrays form, stepped in
/// lockstep so the compiler vectorises them (rand's generators are one 64-bit stream: serial).
/// Hand-written because no maintained crate offers a vectorisable multi-lane generator on
/// stable Rust. Noise needs speed and independence, not cryptographic quality.
pub(super) struct NoiseRng {
    s: [[u32; NOISE_LANES]; 4],
}

impl NoiseRng {
    /// Generators for one image row of the frame `seed`, each lane seeded by SplitMix64 from
    /// the seed, the row and the lane (never all-zero: SplitMix64 outputs are a bijection of
    /// distinct inputs, and a zero pair is replaced).
    pub(super) fn new(seed: u64, row: u64) -> Self {
        let mut sm = seed ^ (row + 1).wrapping_mul(0x9E37_79B9_7F4A_7C15);
        let mut next = || {
            // SplitMix64 (Steele, Lea & Flood).
            sm = sm.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = sm;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            z ^ (z >> 31)
        };
        let mut s = [[0u32; NOISE_LANES]; 4];
        for l in 0..NOISE_LANES {
            let (a, b) = (next(), next());
            let (a, b) = if a == 0 && b == 0 { (1, 0) } else { (a, b) };
            for (word, w) in
                s.iter_mut()
                    .zip([a as u32, (a >> 32) as u32, b as u32, (b >> 32) as u32])
            {
                word[l] = w;
            }
        }
        Self { s }
    }

    /// Fills `out` with 32-bit outputs, lane-interleaved.
    #[inline(always)]
    fn fill(&mut self, out: &mut [u32; NOISE_CHUNK]) {
        let [s0, s1, s2, s3] = &mut self.s;
        for block in out.chunks_exact_mut(NOISE_LANES) {
            for l in 0..NOISE_LANES {
                block[l] = s0[l].wrapping_add(s3[l]).rotate_left(7).wrapping_add(s0[l]);
                let t = s1[l] << 9;
                s2[l] ^= s0[l];
                s3[l] ^= s1[l];
                s1[l] ^= s2[l];
                s0[l] ^= s3[l];
                s2[l] ^= t;
                s3[l] = s3[l].rotate_left(11);
            }
        }
    }
}

/// Standard deviation of the sum of four independent uniform bytes, `√(4 (256² − 1)/12)`.
const BYTE_SUM_SD: f32 = 147.800_54;

/// A zero-mean, unit-variance, Gaussian-like deviate from 32 random bits: the sum `S` of their
/// four bytes (Irwin–Hall with n = 4, discrete), standardised, `(S − 510) / √(65535/3)`.
/// Mean 0 and variance 1 exactly (test `unit_noise_is_standardised_irwin_hall`); support
/// ±510/147.8 = ±3.4506 (truncation at 3.45σ; excess kurtosis −0.3 against the Gaussian's 0).
/// Branch-free and vectorisable, unlike a table of normal quantiles or a Box–Muller transform.
#[inline]
fn unit_noise(bits: u32) -> f32 {
    let pairs = (bits & 0x00ff_00ff) + ((bits >> 8) & 0x00ff_00ff);
    let sum = (pairs & 0xffff) + (pairs >> 16);
    (sum as i32 - 510) as f32 * (1.0 / BYTE_SUM_SD)
}

/// Rounds `x` ∈ [0, 2²²) to the nearest integer without a float-to-int conversion: adding 2²³
/// puts the integer part in the mantissa bits. Branch-free and vectorisable, unlike `as i32`
/// (whose saturating semantics cost a compare-and-select chain per value). Values outside the
/// range (and NaN) give garbage but in-range-checked indices at every call site.
#[inline]
fn round_to_index(x: f32) -> i32 {
    const MAGIC: f32 = 8_388_608.0; // 2²³
    ((x + MAGIC).to_bits() & 0x007f_ffff) as i32
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unit_noise_is_standardised_irwin_hall() {
        // The exact distribution of the sum of four uniform bytes, by convolution.
        let mut dist = vec![1.0f64];
        for _ in 0..4 {
            let mut next = vec![0.0; dist.len() + 255];
            for (i, p) in dist.iter().enumerate() {
                for b in 0..256 {
                    next[i + b] += p / 256.0;
                }
            }
            dist = next;
        }
        let value = |sum: u32| {
            // Four bytes with this sum (spread over the bytes), through `unit_noise`.
            let b = [sum.min(255), sum.saturating_sub(255).min(255), 0, 0];
            let b2 = sum - b[0] - b[1];
            let bits = b[0] | (b[1] << 8) | (b2.min(255) << 16) | ((b2 - b2.min(255)) << 24);
            f64::from(unit_noise(bits))
        };
        let mean: f64 = dist
            .iter()
            .enumerate()
            .map(|(s, p)| p * value(s as u32))
            .sum();
        let var: f64 = dist
            .iter()
            .enumerate()
            .map(|(s, p)| p * value(s as u32).powi(2))
            .sum();
        assert!(mean.abs() < 1e-7, "mean {mean:e}");
        assert!((var - 1.0).abs() < 1e-6, "variance {var}");
        assert!((value(1020) - 3.4506).abs() < 1e-4 && (value(0) + 3.4506).abs() < 1e-4);
        // Byte sums are taken from all four bytes.
        assert_eq!(unit_noise(0xff00_0000), unit_noise(0x0000_00ff));
        assert_eq!(unit_noise(0x0101_0101), unit_noise(0x0000_0004));
    }

    #[test]
    fn noise_generator_gives_independent_unit_deviates() {
        // 2²⁰ deviates from 8 rows' generators: sample mean and variance within a few standard
        // errors (fixed seed: deterministic), lag-1 and cross-row correlations near zero.
        let rows: Vec<Vec<f64>> = (0..8)
            .map(|row| {
                let mut rng = NoiseRng::new(42, row);
                let mut bits = [0u32; NOISE_CHUNK];
                let mut v = Vec::new();
                for _ in 0..(1 << 17) / NOISE_CHUNK {
                    rng.fill(&mut bits);
                    v.extend(bits.iter().map(|&b| f64::from(unit_noise(b))));
                }
                v
            })
            .collect();
        let all: Vec<f64> = rows.concat();
        let n = all.len() as f64;
        let mean = all.iter().sum::<f64>() / n;
        let var = all.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n;
        // Standard errors: 1/√n for the mean, √(2 − 0.3)/√n for the variance (kurtosis 2.7).
        assert!(mean.abs() < 5.0 / n.sqrt(), "mean {mean}");
        assert!(
            (var - 1.0).abs() < 5.0 * 1.7f64.sqrt() / n.sqrt(),
            "variance {var}"
        );
        let corr = |a: &[f64], b: &[f64]| {
            a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>() / a.len() as f64
        };
        let r0 = &rows[0];
        assert!(corr(&r0[1..], &r0[..r0.len() - 1]).abs() < 0.015);
        assert!(corr(&r0[16..], &r0[..r0.len() - 16]).abs() < 0.015);
        assert!(corr(&rows[0], &rows[1]).abs() < 0.015);
        // Same seed and row: same stream; other seed: other stream.
        let mut a = NoiseRng::new(42, 3);
        let mut b = NoiseRng::new(42, 3);
        let mut c = NoiseRng::new(43, 3);
        let (mut x, mut y, mut z) = (
            [0u32; NOISE_CHUNK],
            [0u32; NOISE_CHUNK],
            [0u32; NOISE_CHUNK],
        );
        a.fill(&mut x);
        b.fill(&mut y);
        c.fill(&mut z);
        assert_eq!(x, y);
        assert_ne!(x, z);
    }

    #[test]
    fn round_to_index_rounds_to_nearest() {
        for (x, i) in [
            (0.0f32, 0),
            (0.49, 0),
            (0.51, 1),
            (4094.6, 4095),
            (4095.0, 4095),
            (123.4, 123),
        ] {
            assert_eq!(round_to_index(x), i, "{x}");
        }
    }
}
