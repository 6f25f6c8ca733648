//! Simulated scanning with the laser scanner of paper 2 ([`seagrasp_scanner`]).
//!
//! For every mirror step the laser fan is sampled densely in `α`; each ray `r_{α,3}` is cast
//! into the scene; the lit point is kept if the camera sees it — its pixel comes from the
//! forward projection through the flat port ([`Scanner::solve_water_direction`]), and the
//! refracted line of sight `r_{u,2}` from the port to the point must be free (occlusion) and
//! meet the surface from its front. The frame is then rendered as a camera would record it:
//!
//! * the stripe: every lit sample splats a Gaussian whose width is the laser sheet's
//!   thickness seen on the surface plus the lens blur, so the summed stripe has a Gaussian
//!   cross-profile; its peak radiance is `gain · albedo · cos θᵢ · e^{−β_D (d_L + d_C)} / d_L`
//!   (a line source spreads as `1/d_L`; Lambertian surface; direct-signal attenuation of the
//!   Akkaynak–Treibitz model on the laser's path `d_L` and the camera's `d_C`, green channel
//!   for a 532 nm laser);
//! * backscatter: the water along each laser ray scatters light back towards the camera,
//!   `∝ β_B e^{−β_D (s + d_C)} ds`, a faint broad glow along the beam;
//! * ambient light (a narrow-band filter leaves little), laser speckle (multiplicative,
//!   Gamma-distributed with `speckle_looks` looks, i.e. contrast `1/√looks`), shot noise
//!   (variance `shot_noise · signal`), read noise, 8-bit quantisation and saturation.
//!
//! Every random quantity takes the seed; a frame's noise depends only on (seed, step, row).

use crate::raycast::SceneRaycaster;
use crate::scene::Scene;
use crate::water::WaterOptics;
use crate::SimError;
use image::GrayImage;
use nalgebra::{Point3, Unit, Vector3};
use rand::rngs::SmallRng;
use rand::{RngCore, SeedableRng};
use rand_distr::{Distribution, Gamma};
use rayon::prelude::*;
use seagrasp_geometry::{Point2, Pose, Ray};
use seagrasp_scanner::Scanner;
use serde::{Deserialize, Serialize};

/// Image formation settings of the scanner camera.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StripeConfig {
    /// Peak stripe level of a white surface at normal incidence, 1 m of laser path and no
    /// attenuation, digital numbers.
    pub gain_dn: f64,
    /// Lens blur σ, pixels.
    pub psf_sigma_px: f64,
    /// Scale of the backscatter glow (phase function × collection), dimensionless.
    pub backscatter_scale: f64,
    /// Uniform ambient level after the laser-line filter, digital numbers.
    pub ambient_dn: f64,
    /// Speckle looks (≥ 1; `f64::INFINITY` disables speckle).
    pub speckle_looks: f64,
    /// Shot-noise variance per DN of signal.
    pub shot_noise: f64,
    /// Read-noise σ, digital numbers.
    pub read_noise_dn: f64,
    /// Laser samples per image row's worth of the fan.
    pub samples_per_row: f64,
}

impl Default for StripeConfig {
    fn default() -> Self {
        Self {
            gain_dn: 250.0,
            psf_sigma_px: 0.8,
            backscatter_scale: 0.05,
            ambient_dn: 6.0,
            speckle_looks: 25.0,
            shot_noise: 0.25,
            read_noise_dn: 1.2,
            samples_per_row: 3.0,
        }
    }
}

impl StripeConfig {
    /// Noise-free rendering (for tests of the geometry).
    pub fn noiseless() -> Self {
        Self {
            speckle_looks: f64::INFINITY,
            shot_noise: 0.0,
            read_noise_dn: 0.0,
            ..Self::default()
        }
    }
}

/// One lit, visible point of a frame (the simulator's ground truth).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LitPoint {
    /// Laser ray angle.
    pub alpha_rad: f64,
    /// The point in the camera frame `{C}`.
    pub point_c: Point3<f64>,
    /// Its exact (sub-pixel) image position.
    pub pixel: Point2,
    /// Peak stripe level there, digital numbers (before noise).
    pub level_dn: f64,
    /// Cross-profile σ of the stripe there, pixels.
    pub sigma_px: f64,
}

/// The scanner placed in a scene.
#[derive(Debug, Clone)]
pub struct ScanSimulator {
    scanner: Scanner,
    raycaster: SceneRaycaster,
    water: WaterOptics,
    world_from_camera: Pose,
    config: StripeConfig,
    seed: u64,
}

impl ScanSimulator {
    /// Places `scanner` at `world_from_camera` (its optical frame `{C}`) in `scene`.
    ///
    /// # Errors
    /// [`SimError::InvalidParameter`] for a bad stripe configuration.
    pub fn new(
        scanner: Scanner,
        scene: &Scene,
        world_from_camera: Pose,
        config: StripeConfig,
        seed: u64,
    ) -> Result<Self, SimError> {
        let bad = |name: &str, v: f64| SimError::InvalidParameter {
            name: format!("stripe.{name}"),
            value: v.to_string(),
            reason: "out of range".into(),
        };
        for (name, v, ok) in [
            ("gain_dn", config.gain_dn, config.gain_dn >= 0.0),
            (
                "psf_sigma_px",
                config.psf_sigma_px,
                config.psf_sigma_px > 0.0 && config.psf_sigma_px < 10.0,
            ),
            (
                "backscatter_scale",
                config.backscatter_scale,
                config.backscatter_scale >= 0.0,
            ),
            ("ambient_dn", config.ambient_dn, config.ambient_dn >= 0.0),
            ("shot_noise", config.shot_noise, config.shot_noise >= 0.0),
            (
                "read_noise_dn",
                config.read_noise_dn,
                config.read_noise_dn >= 0.0,
            ),
            (
                "samples_per_row",
                config.samples_per_row,
                config.samples_per_row >= 0.5 && config.samples_per_row <= 20.0,
            ),
        ] {
            if !(v.is_finite() && ok) {
                return Err(bad(name, v));
            }
        }
        if config.speckle_looks.is_nan() || config.speckle_looks < 1.0 {
            return Err(bad("speckle_looks", config.speckle_looks));
        }
        Ok(Self {
            scanner,
            raycaster: SceneRaycaster::new(scene),
            water: scene.water,
            world_from_camera,
            config,
            seed,
        })
    }

    /// The scanner.
    pub fn scanner(&self) -> &Scanner {
        &self.scanner
    }

    /// `world_from_camera`.
    pub fn world_from_camera(&self) -> &Pose {
        &self.world_from_camera
    }

    /// Moves the scanner to `world_from_camera` (a scanner on a moving head: the scene's ray
    /// caster is kept, only the pose changes).
    pub fn set_world_from_camera(&mut self, world_from_camera: Pose) {
        self.world_from_camera = world_from_camera;
    }

    /// Replaces the moving bodies the scanner sees (a robot arm's links as capsules, world
    /// frame), e.g. before every frame of a scanner whose own arm swings through its view.
    pub fn set_capsules(&mut self, capsules: Vec<crate::raycast::Capsule>) {
        self.raycaster.set_capsules(capsules);
    }

    /// Takes the scene's objects again after they moved (the moving bodies are kept).
    pub fn update_scene(&mut self, scene: &Scene) {
        let capsules = self.raycaster.capsules().to_vec();
        self.raycaster = SceneRaycaster::new(scene);
        self.raycaster.set_capsules(capsules);
        self.water = scene.water;
    }

    /// Replaces the noise seed (so that successive scans from a moving head draw new noise).
    pub fn set_seed(&mut self, seed: u64) {
        self.seed = seed;
    }

    fn beta_d(&self) -> f64 {
        self.water.beta_d_per_m[1]
    }

    /// The lit points of `step` that the camera sees, in fan order.
    pub fn lit_points(&self, step: i32) -> Vec<LitPoint> {
        let s = &self.scanner;
        let cam = s.camera();
        let h = f64::from(cam.intrinsics.height_px);
        let n = (self.config.samples_per_row * h).ceil() as usize;
        let (a0, a1) = s.alpha_range();
        let mut out = Vec::with_capacity(n);
        let mut guess: Option<(f64, f64)> = None;
        let beta = self.beta_d();
        let n_w = s.model().media.n_water;
        let sheet_sigma = s.model().laser.sheet_half_width_m / 2.0;
        let fx = cam.intrinsics.fx_px;
        let mut prev_dir: Option<Vector3<f64>> = None;
        for k in 0..n {
            let alpha = a0 + (a1 - a0) * (k as f64 + 0.5) / n as f64;
            let Ok(path) = s.trace_laser(step, alpha) else {
                continue;
            };
            let r3 = *path.in_water();
            let r3w = r3.transformed(&self.world_from_camera);
            let Some(hit) = self.raycaster.cast(&r3w, 1e-9) else {
                continue;
            };
            let p_c = self.world_from_camera.inverse_transform_point(&hit.point);
            let Some((x, y, pixel)) = visible_pixel(s, &p_c, &mut guess) else {
                continue;
            };
            let Ok(cpath) = s.trace_camera_direction(Unit::new_normalize(Vector3::new(x, y, 1.0)))
            else {
                continue;
            };
            let r2 = cpath.in_water();
            let o2w = self.world_from_camera * r2.origin;
            let to_p = hit.point - o2w;
            let d_c = to_p.norm();
            // The surface must face the camera, and nothing may stand in between.
            if hit.normal.dot(&to_p) >= 0.0 {
                continue;
            }
            let Ok(sight) = Ray::new(o2w, to_p) else {
                continue;
            };
            if let Some(block) = self.raycaster.cast(&sight, 1e-9) {
                if block.t_m < d_c - 1e-6 {
                    continue;
                }
            }
            let cos_i = -hit.normal.dot(&r3w.direction);
            let d_l = hit.t_m;
            let level =
                self.config.gain_dn * hit.albedo[1] * cos_i.max(0.0) * (-beta * (d_l + d_c)).exp()
                    / d_l.max(0.05);
            // Stripe width: the sheet's σ seen on the surface, perpendicular to the lit line,
            // projected to pixels (first order, apparent range d_C / n_w + air path).
            let sheet_n = match prev_dir {
                Some(d) => {
                    let nrm = r3.direction.cross(&(r3.direction.into_inner() - d));
                    self.world_from_camera.rotation
                        * nrm.try_normalize(1e-15).unwrap_or(Vector3::x())
                }
                None => self.world_from_camera.rotation * Vector3::x(),
            };
            prev_dir = Some(r3.direction.into_inner());
            let line = hit.normal.cross(&sheet_n);
            let across = hit
                .normal
                .cross(&line)
                .try_normalize(1e-12)
                .unwrap_or(Vector3::zeros());
            let c = across.dot(&sheet_n).abs().max(0.05);
            let disp = across * (sheet_sigma / c);
            let view = to_p / d_c;
            let lateral = (disp - view * disp.dot(&view)).norm();
            let range_equiv = d_c / n_w + r2.origin.coords.norm();
            let sigma_c = fx * lateral / range_equiv;
            let sigma = (sigma_c * sigma_c + self.config.psf_sigma_px.powi(2))
                .sqrt()
                .min(6.0);
            out.push(LitPoint {
                alpha_rad: alpha,
                point_c: p_c,
                pixel,
                level_dn: level,
                sigma_px: sigma,
            });
        }
        out
    }

    /// Backscatter glow samples along the beam: (pixel, level, σ).
    fn backscatter(&self, step: i32) -> Vec<(Point2, f64, f64)> {
        let s = &self.scanner;
        let beta_b = self.water.beta_b_per_m[1];
        if self.config.backscatter_scale <= 0.0 || beta_b <= 0.0 {
            return Vec::new();
        }
        let beta = self.beta_d();
        let (a0, a1) = s.alpha_range();
        let mut out = Vec::new();
        let rays = 32;
        let along = 24;
        for k in 0..rays {
            let alpha = a0 + (a1 - a0) * (k as f64 + 0.5) / rays as f64;
            let Ok(path) = s.trace_laser(step, alpha) else {
                continue;
            };
            let r3 = *path.in_water();
            let end = self
                .raycaster
                .cast(&r3.transformed(&self.world_from_camera), 1e-9)
                .map_or(3.0, |h| h.t_m.min(3.0));
            let ds = end / along as f64;
            let mut guess = None;
            for j in 0..along {
                let t = (j as f64 + 0.5) * ds;
                let q = r3.at(t);
                // Cheap reject: far outside the in-water pinhole field of view.
                if q.z <= 0.0 || (q.x / q.z).abs() > 0.6 || (q.y / q.z).abs() > 0.5 {
                    continue;
                }
                let Some((_, _, pixel)) = visible_pixel(s, &q, &mut guess) else {
                    continue;
                };
                let d_c = q.coords.norm();
                let level = self.config.gain_dn
                    * self.config.backscatter_scale
                    * beta_b
                    * (-beta * (t + d_c)).exp()
                    * ds
                    / t.max(0.05)
                    * 40.0;
                out.push((pixel, level, 4.0));
            }
        }
        out
    }

    /// Renders the camera frame of `step` (8-bit, the scanner camera is monochrome behind a
    /// laser-line filter).
    pub fn render_frame(&self, step: i32) -> GrayImage {
        let lit = self.lit_points(step);
        self.render_from(step, &lit)
    }

    fn render_from(&self, step: i32, lit: &[LitPoint]) -> GrayImage {
        let cam = self.scanner.camera();
        let (w, h) = (
            cam.intrinsics.width_px as usize,
            cam.intrinsics.height_px as usize,
        );
        let mut stripe = vec![0f32; w * h];
        let mut glow = vec![0f32; w * h];
        // Stripe splats, each weighted by its share of the line (spacing to the neighbours).
        for (k, p) in lit.iter().enumerate() {
            let prev = if k > 0 { Some(lit[k - 1].pixel) } else { None };
            let next = lit.get(k + 1).map(|q| q.pixel);
            let gap = |q: Option<Point2>| q.map(|q| (q - p.pixel).norm()).filter(|g| *g < 3.0);
            let spacing = match (gap(prev), gap(next)) {
                (Some(a), Some(b)) => (a + b) / 2.0,
                (Some(a), None) | (None, Some(a)) => a,
                (None, None) => 0.0,
            };
            if spacing <= 0.0 {
                continue;
            }
            let weight = p.level_dn * spacing / (std::f64::consts::TAU.sqrt() * p.sigma_px);
            splat(&mut stripe, w, h, p.pixel, weight, p.sigma_px);
        }
        for (px, level, sigma) in self.backscatter(step) {
            splat(&mut glow, w, h, px, level, sigma);
        }
        let c = self.config;
        let gamma = c
            .speckle_looks
            .is_finite()
            .then(|| Gamma::new(c.speckle_looks, 1.0 / c.speckle_looks).ok())
            .flatten();
        let seed = self.seed ^ (u64::from(step as u32) << 20);
        let mut out = vec![0u8; w * h];
        let table = normal_table();
        out.par_chunks_mut(w)
            .zip(stripe.par_chunks(w).zip(glow.par_chunks(w)))
            .enumerate()
            .for_each(|(v, (row, (srow, grow)))| {
                let mut rng =
                    SmallRng::seed_from_u64(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ v as u64);
                for ((o, &s), &g) in row.iter_mut().zip(srow).zip(grow) {
                    let mut signal = f64::from(s);
                    if signal > 0.05 {
                        if let Some(gm) = &gamma {
                            signal *= gm.sample(&mut rng);
                        }
                    }
                    signal += f64::from(g) + c.ambient_dn;
                    let mut sd2 = c.read_noise_dn * c.read_noise_dn;
                    sd2 += c.shot_noise * signal;
                    let noise = if sd2 > 0.0 {
                        let z = f64::from(table[(rng.next_u32() >> 20) as usize]);
                        z * sd2.sqrt()
                    } else {
                        0.0
                    };
                    *o = (signal + noise).round().clamp(0.0, 255.0) as u8;
                }
            });
        GrayImage::from_raw(w as u32, h as u32, out).unwrap_or_default()
    }
}

/// The scanner's optical frame `{C}` at `eye` looking at `target`, rolled so that its `x`
/// axis (the baseline: the laser is on the `+x` side) is as close to `x_hint` as possible.
/// Falls back to another hint when `x_hint` is along the line of sight.
pub fn look_at(eye: Point3<f64>, target: Point3<f64>, x_hint: Vector3<f64>) -> Pose {
    let z = (target - eye).try_normalize(1e-12).unwrap_or(Vector3::z());
    let x = [x_hint, Vector3::x(), Vector3::y()]
        .iter()
        .find_map(|h| (h - z * h.dot(&z)).try_normalize(1e-6))
        .unwrap_or(Vector3::x());
    let y = z.cross(&x);
    let r = nalgebra::Rotation3::from_matrix_unchecked(nalgebra::Matrix3::from_columns(&[x, y, z]));
    Pose::from_parts(
        nalgebra::Translation3::from(eye.coords),
        nalgebra::UnitQuaternion::from_rotation_matrix(&r),
    )
}

/// Forward projection of `p` (in `{C}`) warm-started from (and updating) `guess`: the
/// undistorted normalised direction and the pixel, if it falls inside the image.
fn visible_pixel(
    s: &Scanner,
    p: &Point3<f64>,
    guess: &mut Option<(f64, f64)>,
) -> Option<(f64, f64, Point2)> {
    let cam = s.camera();
    let Ok((x, y)) = s.solve_water_direction(p, *guess) else {
        *guess = None;
        return None;
    };
    *guess = Some((x, y));
    let (xd, yd) = cam.distortion.distort(x, y);
    let pixel = cam.normalized_to_pixel(xd, yd);
    cam.contains(&pixel).then_some((x, y, pixel))
}

/// Adds an isotropic Gaussian of peak `amp` and width `sigma` at `c` (pixel centres at
/// integers), out to 3σ, as the outer product of its row and column factors.
fn splat(buf: &mut [f32], w: usize, h: usize, c: Point2, amp: f64, sigma: f64) {
    let r = (3.0 * sigma).ceil() as i64;
    let (cu, cv) = (c.x.round() as i64, c.y.round() as i64);
    let inv = -0.5 / (sigma * sigma);
    let (u0, u1) = ((cu - r).max(0), (cu + r).min(w as i64 - 1));
    if u0 > u1 {
        return;
    }
    let wu: Vec<f32> = (u0..=u1)
        .map(|u| {
            let du = u as f64 - c.x;
            (du * du * inv).exp() as f32
        })
        .collect();
    for v in (cv - r).max(0)..=(cv + r).min(h as i64 - 1) {
        let dv = v as f64 - c.y;
        let a = (amp * (dv * dv * inv).exp()) as f32;
        let row = &mut buf[v as usize * w + u0 as usize..=v as usize * w + u1 as usize];
        for (o, k) in row.iter_mut().zip(&wu) {
            *o += a * k;
        }
    }
}

/// 4096 standard-normal quantiles, `Φ⁻¹((k + ½)/4096)`: drawing an index uniformly gives a
/// (finely discretised) normal deviate for a few nanoseconds, what a per-pixel sensor noise
/// over 1.3 Mpixel frames needs. The quantiles come from bisection on `erfc`-free
/// `Φ` computed by the series of Abramowitz & Stegun 26.2.17 (|error| < 7.5e-8).
fn normal_table() -> &'static [f32; 4096] {
    static TABLE: std::sync::OnceLock<[f32; 4096]> = std::sync::OnceLock::new();
    TABLE.get_or_init(|| {
        let phi = |x: f64| {
            let t = 1.0 / (1.0 + 0.231_641_9 * x.abs());
            let poly = t
                * (0.319_381_530
                    + t * (-0.356_563_782
                        + t * (1.781_477_937 + t * (-1.821_255_978 + t * 1.330_274_429))));
            let tail = (-0.5 * x * x).exp() / (2.0 * std::f64::consts::PI).sqrt() * poly;
            if x >= 0.0 {
                1.0 - tail
            } else {
                tail
            }
        };
        let mut t = [0f32; 4096];
        for (k, v) in t.iter_mut().enumerate() {
            let p = (k as f64 + 0.5) / 4096.0;
            let (mut lo, mut hi) = (-6.0f64, 6.0f64);
            for _ in 0..60 {
                let mid = 0.5 * (lo + hi);
                if phi(mid) < p {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            *v = (0.5 * (lo + hi)) as f32;
        }
        t
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use seagrasp_scanner::ScannerModel;

    /// The scanner 0.6 m above the empty pool's floor, looking straight down.
    fn above_floor() -> ScanSimulator {
        let scene = Scene::builtin("pool-empty").unwrap();
        // Optical z down (−z world), x along world x, y = z × x = −y world.
        let rot = nalgebra::UnitQuaternion::from_rotation_matrix(
            &nalgebra::Rotation3::from_matrix_unchecked(nalgebra::Matrix3::new(
                1.0, 0.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0, -1.0,
            )),
        );
        let pose = Pose::from_parts(nalgebra::Translation3::new(1.0, 0.0, 0.6), rot);
        let s = Scanner::new(ScannerModel::default()).unwrap();
        ScanSimulator::new(s, &scene, pose, StripeConfig::default(), 5).unwrap()
    }

    #[test]
    fn lit_points_lie_on_the_floor_and_project_where_the_backward_trace_says() {
        let sim = above_floor();
        let lit = sim.lit_points(0);
        assert!(lit.len() > 1000, "{}", lit.len());
        for p in lit.iter().step_by(97) {
            let w = sim.world_from_camera() * p.point_c;
            assert!(w.z.abs() < 1e-9);
            // Backward trace of the forward-projected pixel passes through the point.
            let r = *sim.scanner().trace_pixel(&p.pixel).unwrap().in_water();
            assert!(r.distance_to_point(&p.point_c) < 1e-9);
        }
    }

    #[test]
    fn occluded_points_are_not_lit() {
        // A box between the scanner and the floor hides part of the floor from the camera
        // but not from the laser: no lit point may be hidden behind it.
        let mut scene = Scene::builtin("pool-empty").unwrap();
        scene.objects.push(crate::scene::SceneObject {
            name: "blocker".into(),
            class: crate::ObjectClass::Other,
            mesh: std::sync::Arc::new(crate::TriMesh::cuboid(Vector3::new(0.05, 0.4, 0.3))),
            material: crate::scene::Material::matte([0.5; 3]),
            pose: nalgebra::Isometry3::translation(1.07, 0.0, 0.15),
            markers: vec![],
            length_m: None,
        });
        let sim0 = above_floor();
        let sim = ScanSimulator::new(
            sim0.scanner().clone(),
            &scene,
            *sim0.world_from_camera(),
            StripeConfig::default(),
            5,
        )
        .unwrap();
        let rc = SceneRaycaster::new(&scene);
        // Step 700 lands just beyond the box: the laser reaches the floor, the camera's line
        // of sight to it runs through the box.
        let ray = sim
            .scanner()
            .trace_laser(700, 0.0)
            .unwrap()
            .in_water()
            .transformed(sim.world_from_camera());
        let landing = rc.cast(&ray, 1e-9).unwrap();
        assert!(landing.point.z.abs() < 1e-9);
        assert!(sim.lit_points(700).iter().all(|p| p.alpha_rad.abs() > 0.1));
        assert!(sim0
            .lit_points(700)
            .iter()
            .any(|p| p.alpha_rad.abs() < 0.01));
        // Step −160: partly on the box top, partly on the floor beside it, all seen.
        let lit = sim.lit_points(-160);
        assert!(lit.len() > 1000);
        for p in &lit {
            let r = *sim.scanner().trace_pixel(&p.pixel).unwrap().in_water();
            let rw = r.transformed(sim.world_from_camera());
            let hit = rc.cast(&rw, 1e-9).unwrap();
            let target = sim.world_from_camera() * p.point_c;
            assert!((hit.point - target).norm() < 1e-6);
        }
    }
}
