//! The synthetic benchmark scan of issue 6: a seabed plane and a pipe seen by a laser scanner
//! 1.5 m above the seabed, 317 × 317 = 100,489 rays, ranges 1.5 m (straight down) to 1.9 m (the
//! corners) on the seabed and shorter on the pipe.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

/// Geometry and sampling of the scan. The seabed is the plane `z = 0`; the pipe is a cylinder
/// along y with its axis at `(pipe_axis_x_m, pipe_axis_z_m)`; the sensor is at `(0, 0, h)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SeabedPipeScan {
    /// Sensor height above the seabed, metres.
    pub sensor_height_m: f64,
    /// Rays per side of the square grid.
    pub grid: usize,
    /// Longest range, to the seabed at the grid's corners, metres.
    pub corner_range_m: f64,
    /// Pipe radius, metres.
    pub pipe_radius_m: f64,
    /// x of the pipe axis, metres.
    pub pipe_axis_x_m: f64,
    /// z of the pipe axis (0 = half buried), metres.
    pub pipe_axis_z_m: f64,
    /// Standard deviation of Gaussian range noise, metres (0 for none).
    pub range_noise_m: f64,
    /// Seed of the noise.
    pub seed: u64,
}

impl Default for SeabedPipeScan {
    fn default() -> Self {
        Self {
            sensor_height_m: 1.5,
            grid: 317,
            corner_range_m: 1.9,
            pipe_radius_m: 0.1,
            pipe_axis_x_m: 0.3,
            pipe_axis_z_m: 0.0,
            range_noise_m: 0.001,
            seed: 1,
        }
    }
}

impl SeabedPipeScan {
    /// Sensor origin, metres.
    pub fn origin(&self) -> [f32; 3] {
        [0.0, 0.0, self.sensor_height_m as f32]
    }

    /// The end points (map frame, `f32` as OctoMap's point clouds), row by row.
    pub fn points(&self) -> Vec<[f32; 3]> {
        let h = self.sensor_height_m;
        let half = ((self.corner_range_m.powi(2) - h * h) / 2.0)
            .max(0.0)
            .sqrt();
        let n = self.grid.max(1);
        let mut rng = ChaCha8Rng::seed_from_u64(self.seed);
        // σ = 0 gives N(0, 0) = 0; Normal::new only fails for a negative or NaN σ
        let noise = Normal::new(0.0, self.range_noise_m.max(0.0)).ok();
        let mut out = Vec::with_capacity(n * n);
        for j in 0..n {
            for i in 0..n {
                let f = |k: usize| {
                    if n == 1 {
                        0.0
                    } else {
                        -half + 2.0 * half * k as f64 / (n - 1) as f64
                    }
                };
                let (tx, ty) = (f(i), f(j));
                let d = [tx, ty, -h];
                let len = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
                let d = [d[0] / len, d[1] / len, d[2] / len];
                let mut t = len; // the seabed
                                 // cylinder (x - ax)² + (z - az)² = r², ray x = d0 t, z = h + d2 t
                let (ox, oz) = (-self.pipe_axis_x_m, h - self.pipe_axis_z_m);
                let a = d[0] * d[0] + d[2] * d[2];
                let b = 2.0 * (ox * d[0] + oz * d[2]);
                let c = ox * ox + oz * oz - self.pipe_radius_m.powi(2);
                let disc = b * b - 4.0 * a * c;
                if a > 0.0 && disc >= 0.0 {
                    let t_hit = (-b - disc.sqrt()) / (2.0 * a);
                    // the buried part of the pipe is below the seabed and never seen
                    if t_hit > 0.0 && t_hit < t && h + d[2] * t_hit >= 0.0 {
                        t = t_hit;
                    }
                }
                if let Some(nz) = &noise {
                    t += nz.sample(&mut rng);
                }
                out.push([(d[0] * t) as f32, (d[1] * t) as f32, (h + d[2] * t) as f32]);
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_scan_has_the_issue_numbers() {
        let s = SeabedPipeScan {
            range_noise_m: 0.0,
            ..Default::default()
        };
        let p = s.points();
        assert_eq!(p.len(), 100_489);
        let o = s.origin();
        let range = |q: &[f32; 3]| {
            (((q[0] - o[0]).powi(2) + (q[1] - o[1]).powi(2) + (q[2] - o[2]).powi(2)) as f64).sqrt()
        };
        let max = p.iter().map(range).fold(0.0, f64::max);
        assert!((max - 1.9).abs() < 1e-5, "{max}");
        // the central ray (158, 158) looks straight down at the seabed: range 1.5
        assert!((range(&p[158 * 317 + 158]) - 1.5).abs() < 1e-6);
        // points on the pipe lie on the cylinder, above the seabed
        let on_pipe = p.iter().filter(|q| q[2] > 1e-4).count();
        assert!(on_pipe > 1000, "{on_pipe}");
        for q in p.iter().filter(|q| q[2] > 1e-4) {
            let r = ((q[0] as f64 - 0.3).powi(2) + (q[2] as f64).powi(2)).sqrt();
            assert!((r - 0.1).abs() < 1e-5, "{r}");
        }
    }
}
