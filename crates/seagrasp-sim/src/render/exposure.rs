//! Metering for the automatic exposure: quantiles of the brightest channel of the last linear
//! render.

use super::fastmath::floor_i32;
use super::Renderer;

impl Renderer {
    /// The `q` quantile (`0 ≤ q ≤ 1`) of the brightest channel over the pixels of the last
    /// linear render (exposure applied, before noise; 1 = full scale), from every fifth pixel:
    /// what an automatic exposure meters. `None` before the first render.
    ///
    /// Exact (the order statistic of rank `round((n − 1) q)` by `f32::total_cmp`): a histogram
    /// of 4096 bins over [0, 1) plus one for everything ≥ 1 finds the bin holding that rank,
    /// and only the samples in that bin are then ordered.
    pub fn brightness_quantile(&self, q: f64) -> Option<f64> {
        const BINS: usize = 4096;
        // Monotonic in `v` (so bins hold consecutive ranks; `v · 4096` is exact): negative
        // values go to bin 0, values ≥ 1 and NaN (ordered last by `total_cmp`) to the last bin.
        let bin = |v: f32| {
            let x = v * BINS as f32;
            let x = if x < BINS as f32 {
                x.max(0.0)
            } else {
                BINS as f32
            };
            floor_i32(x) as usize
        };
        let values = &self.meter;
        if values.is_empty() || !(0.0..=1.0).contains(&q) {
            return None;
        }
        let rank = ((values.len() - 1) as f64 * q).round() as usize;
        // Runs of equal bins (large uniform areas) are counted in a register before they are
        // added, so they do not serialise on one counter in memory.
        let mut hist = vec![0usize; BINS + 1];
        let (mut current, mut run) = (0usize, 0usize);
        for &v in values {
            let b = bin(v).min(BINS);
            if b == current {
                run += 1;
            } else {
                hist[current] += run;
                (current, run) = (b, 1);
            }
        }
        hist[current] += run;
        let mut below = 0usize;
        let mut target = BINS;
        for (b, &count) in hist.iter().enumerate() {
            if below + count > rank {
                target = b;
                break;
            }
            below += count;
        }
        let mut in_bin: Vec<f32> = values
            .iter()
            .copied()
            .filter(|&v| bin(v) == target)
            .collect();
        let k = rank.checked_sub(below)?;
        if k >= in_bin.len() {
            return None;
        }
        let (_, x, _) = in_bin.select_nth_unstable_by(k, f32::total_cmp);
        Some(f64::from(*x))
    }

    /// Refills `meter` from `output` (after a blur).
    pub(super) fn meter_from_output(&mut self) {
        self.meter.clear();
        let samples = self.output.data.iter().step_by(5);
        self.meter.extend(samples.map(|p| p[0].max(p[1]).max(p[2])));
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::Scene;
    use nalgebra::{Isometry3, Vector3};

    /// Asserts that `r.brightness_quantile(q)` is the sample of rank `round((n − 1) q)` of the
    /// brightest channels of every fifth pixel of `r`'s output, sorted.
    fn assert_quantiles_match_sorting(r: &Renderer, qs: &[f64], what: &str) {
        let mut sorted: Vec<f32> = r
            .output
            .data
            .iter()
            .step_by(5)
            .map(|p| p[0].max(p[1]).max(p[2]))
            .collect();
        sorted.sort_by(f32::total_cmp);
        for &q in qs {
            let k = ((sorted.len() - 1) as f64 * q).round() as usize;
            assert_eq!(
                r.brightness_quantile(q),
                Some(f64::from(sorted[k])),
                "{what}, q {q}"
            );
        }
    }

    #[test]
    fn brightness_quantile_equals_sorting_the_samples() {
        use rand::{Rng, SeedableRng};
        let camera = Scene::builtin("pool-fish").unwrap().camera;
        let mut r = Renderer::new(camera).unwrap();
        let mut rng = rand::rngs::SmallRng::seed_from_u64(3);
        // Dark, bright, overexposed (> 1), a few negative, many exact ties.
        for scale in [0.01f32, 0.7, 3.0] {
            for p in r.output.data.iter_mut() {
                let mut v = [0.0f32; 3];
                for x in &mut v {
                    *x = match rng.random_range(0..10) {
                        0 => 0.25,
                        1 => -0.001,
                        _ => rng.random::<f32>() * scale,
                    };
                }
                *p = v;
            }
            r.meter_from_output();
            let qs = [0.0, 0.01, 0.3, 0.5, 0.9, 0.97, 0.99, 0.999, 1.0];
            assert_quantiles_match_sorting(&r, &qs, &format!("scale {scale}"));
        }
        // Metered while shading (and after a blur): the same samples of the rendered image.
        let scene = Scene::builtin("pool-fish").unwrap();
        let pose = Isometry3::new(Vector3::new(0.1, 0.0, 0.4), Vector3::y() * 1.9);
        for blur in [0.0, 1.0] {
            let mut camera = scene.camera;
            camera.blur_sigma_px = blur;
            let mut r = Renderer::new(camera).unwrap();
            r.render_linear(&scene, &pose);
            assert_quantiles_match_sorting(&r, &[0.0, 0.5, 0.99, 1.0], &format!("blur {blur}"));
        }
        assert_eq!(r.brightness_quantile(1.5), None);
        assert_eq!(r.brightness_quantile(f64::NAN), None);
    }
}
