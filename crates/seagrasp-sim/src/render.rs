//! The end-effector camera's renderer: a depth-buffered triangle rasteriser with underwater
//! image formation.
//!
//! Written by hand because no maintained Rust crate does CPU rasterisation with the per-pixel
//! quantities the water model needs (range, normal, world position) without a GPU; it is a
//! few hundred lines and renders a 640 × 480 frame of the default scene in a few milliseconds.
//!
//! Pipeline per frame:
//! 1. Rasterise every triangle (near-plane clipped) into an *ideal pinhole canvas* with the
//!    camera's focal lengths, large enough to cover the distorted image: depth test, perspective-
//!    correct normals, material ids.
//! 2. Shade each canvas pixel: Lambert + Blinn–Phong from the lamp (inverse-square fall-off,
//!    `cos^m` beam, attenuation `exp(−β^D d)` from lamp to surface), hemispherical ambient light
//!    attenuated by the water above the surface, then the Akkaynak–Treibitz model
//!    ([`crate::water`]) along the line of sight.
//! 3. Resample into the distorted output image through a precomputed map (each output pixel's
//!    undistorted ray → canvas position, bilinear), so a scene point lands exactly where
//!    [`CameraModel::project`](seagrasp_geometry::CameraModel::project) puts it.
//! 4. Optional Gaussian blur, then shot + read noise (seeded), sRGB encoding to 8 bits.

use crate::camera::CameraConfig;
use crate::mesh::TriMesh;
use crate::scene::{Material, Scene};
use crate::SimError;
use image::RgbImage;
use nalgebra::{Isometry3, Point3, Vector3};
use rand::{RngCore, SeedableRng};
use rayon::prelude::*;
use seagrasp_geometry::Pose;

/// Near clipping distance, metres.
const NEAR_M: f32 = 0.005;
/// Range resolution of the attenuation look-up tables, metres.
const LUT_STEP_M: f32 = 0.001;
/// Longest range kept in the look-up tables, metres (beyond it `exp` is evaluated).
const LUT_MAX_M: f32 = 40.0;

/// A linear-radiance RGB image (fractions of full scale, before noise and encoding).
#[derive(Debug, Clone, PartialEq)]
pub struct LinearImage {
    /// Width, pixels.
    pub width: u32,
    /// Height, pixels.
    pub height: u32,
    /// Row-major pixels.
    pub data: Vec<[f32; 3]>,
}

impl LinearImage {
    /// The pixel at column `u`, row `v`.
    pub fn get(&self, u: u32, v: u32) -> [f32; 3] {
        self.data[(v * self.width + u) as usize]
    }
}

#[derive(Debug, Clone, Copy)]
struct Canvas {
    w: usize,
    h: usize,
    fx: f32,
    fy: f32,
    cx: f32,
    cy: f32,
}

#[derive(Debug, Clone)]
struct AttenuationLut {
    beta_d: [f32; 3],
    beta_b: [f32; 3],
    /// Per range step: `exp(−β^D r)` and `1 − exp(−β^B r)` for R, G, B.
    table: Vec<[f32; 6]>,
}

impl AttenuationLut {
    fn new(beta_d: [f32; 3], beta_b: [f32; 3]) -> Self {
        let n = (LUT_MAX_M / LUT_STEP_M) as usize + 1;
        let table = (0..n)
            .map(|i| {
                let r = i as f32 * LUT_STEP_M;
                let d = beta_d.map(|b| (-b * r).exp());
                let k = beta_b.map(|b| 1.0 - (-b * r).exp());
                [d[0], d[1], d[2], k[0], k[1], k[2]]
            })
            .collect();
        Self {
            beta_d,
            beta_b,
            table,
        }
    }
    /// Direct transmittance and backscatter fraction at range `r` (metres, ≥ 0).
    #[inline]
    fn at(&self, r: f32) -> [f32; 6] {
        // `r` is a range (≥ 0).
        let i = round_to_index((r * (1.0 / LUT_STEP_M)).min(LUT_MAX_M / LUT_STEP_M + 1.0)) as usize;
        match self.table.get(i) {
            Some(v) if r < LUT_MAX_M => *v,
            _ => {
                let d = self.beta_d.map(|b| (-b * r).exp());
                let k = self.beta_b.map(|b| 1.0 - (-b * r).exp());
                [d[0], d[1], d[2], k[0], k[1], k[2]]
            }
        }
    }
}

/// Pixels shaded per chunk: small enough to stay in L1, long enough to vectorise.
const CHUNK: usize = 64;

/// Per-frame constants of the shading pass (optical frame unless noted).
struct ShadeContext {
    /// Rows of `world_from_optical`'s rotation.
    r: [[f32; 3]; 3],
    /// `world_from_optical`'s translation.
    t: [f32; 3],
    /// World up.
    up: [f32; 3],
    /// Lamp position.
    lamp: [f32; 3],
    lamp_i: f32,
    beam_m: f32,
    beam_int: Option<i32>,
    /// World z of the water surface.
    surface_z: f32,
}

/// Geometry of one chunk of pixels, structure-of-arrays so the loops vectorise.
struct ChunkGeometry {
    valid: [bool; CHUNK],
    range: [f32; CHUNK],
    lamp_path: [f32; CHUNK],
    above: [f32; CHUNK],
    wx: [f32; CHUNK],
    wy: [f32; CHUNK],
    lit: [f32; CHUNK],
    e_lamp: [f32; CHUNK],
    hemi: [f32; CHUNK],
    nh: [f32; CHUNK],
    // Gathered inputs.
    z: [f32; CHUNK],
    n: [[f32; CHUNK]; 3],
    rx: [f32; CHUNK],
    ry: [f32; CHUNK],
    rl: [f32; CHUNK],
}

impl Default for ChunkGeometry {
    fn default() -> Self {
        Self {
            valid: [false; CHUNK],
            range: [0.0; CHUNK],
            lamp_path: [0.0; CHUNK],
            above: [0.0; CHUNK],
            wx: [0.0; CHUNK],
            wy: [0.0; CHUNK],
            lit: [0.0; CHUNK],
            e_lamp: [0.0; CHUNK],
            hemi: [0.0; CHUNK],
            nh: [0.0; CHUNK],
            z: [0.0; CHUNK],
            n: [[0.0; CHUNK]; 3],
            rx: [0.0; CHUNK],
            ry: [0.0; CHUNK],
            rl: [1.0; CHUNK],
        }
    }
}

impl ChunkGeometry {
    fn compute(&mut self, rays: &[PixelRay], depth: &[f32], normal: &[[f32; 3]], c: &ShadeContext) {
        // Gather (scalar); a short last chunk is padded with invalid pixels so the arithmetic
        // below always runs over the whole fixed-size chunk (constant trip count: it vectorises).
        for k in 0..CHUNK {
            let ray = rays.get(k).copied().unwrap_or(PixelRay {
                x: 0.0,
                y: 0.0,
                len: 1.0,
                canvas_idx: u32::MAX,
            });
            self.rx[k] = ray.x;
            self.ry[k] = ray.y;
            self.rl[k] = ray.len;
            let idx = ray.canvas_idx as usize;
            match (depth.get(idx), normal.get(idx)) {
                (Some(&z), Some(n)) if z.is_finite() => {
                    self.valid[k] = true;
                    self.z[k] = z;
                    self.n[0][k] = n[0];
                    self.n[1][k] = n[1];
                    self.n[2][k] = n[2];
                }
                _ => {
                    self.valid[k] = false;
                    self.z[k] = 1.0;
                    self.n[0][k] = 0.0;
                    self.n[1][k] = 0.0;
                    self.n[2][k] = -1.0;
                }
            }
        }
        // Branch-free arithmetic over the chunk.
        let beam2 = match c.beam_int {
            Some(2) => 2,
            Some(1) => 1,
            _ => 0,
        };
        for k in 0..CHUNK {
            let z = self.z[k];
            let p = [self.rx[k] * z, self.ry[k] * z, z];
            let range = z * self.rl[k];
            let (mut nx, mut ny, mut nz) = (self.n[0][k], self.n[1][k], self.n[2][k]);
            let inv_n = 1.0 / (nx * nx + ny * ny + nz * nz).max(1e-30).sqrt();
            // Face the camera.
            let sign = if nx * p[0] + ny * p[1] + nz * p[2] > 0.0 {
                -inv_n
            } else {
                inv_n
            };
            nx *= sign;
            ny *= sign;
            nz *= sign;
            let l = [c.lamp[0] - p[0], c.lamp[1] - p[1], c.lamp[2] - p[2]];
            let dl2 = l[0] * l[0] + l[1] * l[1] + l[2] * l[2];
            let inv_dl = 1.0 / dl2.max(1e-12).sqrt();
            let cos_i = ((nx * l[0] + ny * l[1] + nz * l[2]) * inv_dl).max(0.0);
            let cos_b = (-l[2] * inv_dl).max(0.0);
            let beam = if beam2 == 2 {
                cos_b * cos_b
            } else if beam2 == 1 {
                cos_b
            } else {
                1.0 // cos^0, and general exponents applied below
            };
            let e_lamp = c.lamp_i * beam * inv_dl * inv_dl;
            self.e_lamp[k] = e_lamp;
            self.lit[k] = cos_i * e_lamp;
            self.range[k] = range;
            self.lamp_path[k] = dl2 * inv_dl + range;
            self.hemi[k] = 0.5 + 0.5 * (nx * c.up[0] + ny * c.up[1] + nz * c.up[2]);
            let wz = c.r[2][0] * p[0] + c.r[2][1] * p[1] + c.r[2][2] * p[2] + c.t[2];
            self.above[k] = (c.surface_z - wz).max(0.0);
            self.wx[k] = c.r[0][0] * p[0] + c.r[0][1] * p[1] + c.r[0][2] * p[2] + c.t[0];
            self.wy[k] = c.r[1][0] * p[0] + c.r[1][1] * p[1] + c.r[1][2] * p[2] + c.t[1];
            // Blinn–Phong half vector between the lamp and the view direction.
            let inv_r = 1.0 / range.max(1e-12);
            let h = [
                l[0] * inv_dl - p[0] * inv_r,
                l[1] * inv_dl - p[1] * inv_r,
                l[2] * inv_dl - p[2] * inv_r,
            ];
            let inv_h = 1.0 / (h[0] * h[0] + h[1] * h[1] + h[2] * h[2]).max(1e-30).sqrt();
            self.nh[k] = ((nx * h[0] + ny * h[1] + nz * h[2]) * inv_h).max(0.0);
        }
        let len = rays.len().min(CHUNK);
        // Beam profiles other than cos^0..2 (rare: configured lamps).
        if !matches!(c.beam_int, Some(0..=2)) {
            for k in 0..len {
                let z = self.z[k];
                let l = [
                    c.lamp[0] - self.rx[k] * z,
                    c.lamp[1] - self.ry[k] * z,
                    c.lamp[2] - z,
                ];
                let dl = (l[0] * l[0] + l[1] * l[1] + l[2] * l[2]).max(1e-12).sqrt();
                let beam = (-l[2] / dl).max(0.0).powf(c.beam_m);
                self.e_lamp[k] *= beam;
                self.lit[k] *= beam;
            }
        }
    }
}

/// A material prepared for shading: albedo already divided by π (Lambert), checker tile as
/// its inverse size.
#[derive(Debug, Clone, Copy)]
struct ShadeMaterial {
    albedo: [f32; 3],
    specular: f32,
    shininess: f32,
    checker: Option<([f32; 3], f32)>,
    emissive: [f32; 3],
}

#[derive(Clone, Copy)]
struct Vert {
    p: [f32; 3],
    n: [f32; 3],
}

/// One band of canvas rows: depth, normal and material slices.
type CanvasBand<'a> = ((&'a mut [f32], &'a mut [[f32; 3]]), &'a mut [u16]);

/// A triangle set up for rasterisation: per-vertex 1/z, the three edge functions (each equal
/// to one barycentric coordinate), per-vertex normals, material id and its pixel bounds.
#[derive(Debug, Clone, Copy)]
struct ScreenTri {
    iz: [f32; 3],
    e: [[f32; 3]; 3],
    n: [[f32; 3]; 3],
    id: u16,
    /// `[min x, max x, min y, max y]` of covered pixel centres, clamped to the canvas.
    bounds: [f32; 4],
}

impl ScreenTri {
    /// Rasterises the rows `y0..y1` of this triangle into a band of the canvas whose first row
    /// is `y0` (depth test, perspective-correct normal, material id).
    fn raster(
        &self,
        w: usize,
        y0: usize,
        y1: usize,
        depth: &mut [f32],
        normal: &mut [[f32; 3]],
        material: &mut [u16],
    ) {
        let [minx, maxx, miny, maxy] = self.bounds;
        let ya = (miny as usize).max(y0);
        let yb = (maxy as usize + 1).min(y1);
        let [e0, e1, e2] = self.e;
        let iz = self.iz;
        let n = self.n;
        for y in ya..yb {
            let fy = y as f32;
            // The span of this row where all three edge functions are ≥ 0, solved per edge
            // (e(x) = A x + C ≥ 0), so large triangles cost nothing outside themselves.
            let (mut lo, mut hi) = (minx, maxx);
            for e in [e0, e1, e2] {
                let cst = e[1] * fy + e[2];
                if e[0] > 0.0 {
                    lo = lo.max((-cst / e[0]).ceil());
                } else if e[0] < 0.0 {
                    hi = hi.min((-cst / e[0]).floor());
                } else if cst < 0.0 {
                    hi = lo - 1.0;
                }
            }
            if lo > hi {
                continue;
            }
            let (x0, x1) = (lo as i32 as usize, hi as i32 as usize);
            let mut b0 = e0[0] * lo + e0[1] * fy + e0[2];
            let mut b1 = e1[0] * lo + e1[1] * fy + e1[2];
            let mut b2 = e2[0] * lo + e2[1] * fy + e2[2];
            let row = (y - y0) * w;
            for x in x0..=x1 {
                // Rounding at the span ends can leave a barycentric a hair below zero.
                let w0 = b0.max(0.0) * iz[0];
                let w1 = b1.max(0.0) * iz[1];
                let w2 = b2.max(0.0) * iz[2];
                let z = 1.0 / (w0 + w1 + w2);
                let idx = row + x;
                if z < depth[idx] {
                    depth[idx] = z;
                    normal[idx] = [
                        w0 * n[0][0] + w1 * n[1][0] + w2 * n[2][0],
                        w0 * n[0][1] + w1 * n[1][1] + w2 * n[2][1],
                        w0 * n[0][2] + w1 * n[1][2] + w2 * n[2][2],
                    ];
                    material[idx] = self.id;
                }
                b0 += e0[0];
                b1 += e1[0];
                b2 += e2[0];
            }
        }
    }
}

/// An output pixel's line of sight: undistorted normalised coordinates `(x, y)` (the ray is
/// `(x, y, 1)` in the optical frame), `√(1 + x² + y²)`, and the nearest canvas pixel
/// (`u32::MAX` outside the distortion model's valid field).
#[derive(Debug, Clone, Copy)]
struct PixelRay {
    x: f32,
    y: f32,
    len: f32,
    canvas_idx: u32,
}

/// Renders camera frames of a [`Scene`]. Holds its buffers, so one renderer per camera and
/// thread renders without allocating.
#[derive(Debug, Clone)]
pub struct Renderer {
    config: CameraConfig,
    canvas: Canvas,
    /// For each output pixel: its undistorted ray and the canvas pixel it samples.
    rays: Vec<PixelRay>,
    depth: Vec<f32>,
    normal: Vec<[f32; 3]>,
    material: Vec<u16>,
    output: LinearImage,
    lut: Option<AttenuationLut>,
    srgb: Vec<u8>,
    scratch: Vec<[f32; 3]>,
    tris: Vec<ScreenTri>,
    pts: Vec<[f32; 3]>,
    nrm: Vec<[f32; 3]>,
    unit_sphere: TriMesh,
    parallel: bool,
}

fn to_f32(v: [f64; 3]) -> [f32; 3] {
    v.map(|x| x as f32)
}

impl Renderer {
    /// A renderer for `config`.
    ///
    /// # Errors
    /// [`SimError::InvalidParameter`] for an invalid camera configuration.
    pub fn new(config: CameraConfig) -> Result<Self, SimError> {
        if let Some((field, value, reason)) = config.invalid_field() {
            return Err(SimError::InvalidParameter {
                name: format!("camera.{field}"),
                value,
                reason,
            });
        }
        let k = config.model.intrinsics;
        let (w, h) = (k.width_px as usize, k.height_px as usize);
        // Undistorted normalised coordinates of every output pixel.
        let mut und = Vec::with_capacity(w * h);
        let (mut xmin, mut xmax, mut ymin, mut ymax) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
        for v in 0..h {
            for u in 0..w {
                let (xd, yd) = config
                    .model
                    .pixel_to_normalized(&seagrasp_geometry::Point2::new(u as f64, v as f64));
                let r = config.model.distortion.undistort(xd, yd).ok();
                if let Some((x, y)) = r {
                    xmin = xmin.min(x);
                    xmax = xmax.max(x);
                    ymin = ymin.min(y);
                    ymax = ymax.max(y);
                }
                und.push(r);
            }
        }
        // The canvas covers every output ray (capped at 3× the output size per direction).
        let xspan = (xmax - xmin).min(3.0 * w as f64 / k.fx_px);
        let yspan = (ymax - ymin).min(3.0 * h as f64 / k.fy_px);
        let xmin = xmin.max(-1.5 * w as f64 / k.fx_px);
        let ymin = ymin.max(-1.5 * h as f64 / k.fy_px);
        let canvas = Canvas {
            w: (xspan * k.fx_px).ceil() as usize + 4,
            h: (yspan * k.fy_px).ceil() as usize + 4,
            fx: k.fx_px as f32,
            fy: k.fy_px as f32,
            // Same fractional part as the output's principal point, so near the image centre
            // (and everywhere without distortion) canvas and output pixel grids coincide.
            cx: ((-xmin * k.fx_px + 1.0).ceil() + k.cx_px.rem_euclid(1.0)) as f32,
            cy: ((-ymin * k.fy_px + 1.0).ceil() + k.cy_px.rem_euclid(1.0)) as f32,
        };
        let rays = und
            .into_iter()
            .map(|r| match r {
                Some((x, y)) => {
                    let cu = (x * k.fx_px + f64::from(canvas.cx)).round();
                    let cv = (y * k.fy_px + f64::from(canvas.cy)).round();
                    let inside = cu >= 0.0
                        && cv >= 0.0
                        && (cu as usize) < canvas.w
                        && (cv as usize) < canvas.h;
                    PixelRay {
                        x: x as f32,
                        y: y as f32,
                        len: (1.0 + x * x + y * y).sqrt() as f32,
                        canvas_idx: if inside {
                            (cv as usize * canvas.w + cu as usize) as u32
                        } else {
                            u32::MAX
                        },
                    }
                }
                None => PixelRay {
                    x: 0.0,
                    y: 0.0,
                    len: 1.0,
                    canvas_idx: u32::MAX,
                },
            })
            .collect();
        let n = canvas.w * canvas.h;
        let srgb = (0..4096)
            .map(|i| {
                let l = i as f64 / 4095.0;
                let s = if l <= 0.003_130_8 {
                    12.92 * l
                } else {
                    1.055 * l.powf(1.0 / 2.4) - 0.055
                };
                (s * 255.0).round().clamp(0.0, 255.0) as u8
            })
            .collect();
        Ok(Self {
            config,
            canvas,
            rays,
            depth: vec![f32::INFINITY; n],
            normal: vec![[0.0; 3]; n],
            material: vec![0; n],
            output: LinearImage {
                width: k.width_px,
                height: k.height_px,
                data: vec![[0.0; 3]; w * h],
            },
            lut: None,
            srgb,
            scratch: Vec::new(),
            tris: Vec::new(),
            pts: Vec::new(),
            nrm: Vec::new(),
            unit_sphere: TriMesh::uv_sphere(1.0, 16, 8),
            parallel: false,
        })
    }

    /// The camera configuration.
    pub fn config(&self) -> &CameraConfig {
        &self.config
    }

    /// Renders on all of rayon's threads (`true`) or on the calling thread only (`false`, the
    /// default). The frames are bit-identical either way.
    pub fn set_parallel(&mut self, parallel: bool) {
        self.parallel = parallel;
    }

    /// Sets the exposure of the next renders (the camera's automatic exposure drives it).
    /// Non-finite or non-positive values are ignored.
    pub fn set_exposure(&mut self, exposure: f64) {
        if exposure.is_finite() && exposure > 0.0 {
            self.config.exposure = exposure;
        }
    }

    /// The `q` quantile (`0 ≤ q ≤ 1`) of the brightest channel over the pixels of the last
    /// linear render (exposure applied, before noise; 1 = full scale), from every fifth pixel:
    /// what an automatic exposure meters. `None` before the first render.
    pub fn brightness_quantile(&self, q: f64) -> Option<f64> {
        let mut v: Vec<f32> = self
            .output
            .data
            .iter()
            .step_by(5)
            .map(|p| p[0].max(p[1]).max(p[2]))
            .collect();
        if v.is_empty() || !(0.0..=1.0).contains(&q) {
            return None;
        }
        let k = ((v.len() - 1) as f64 * q).round() as usize;
        let (_, x, _) = v.select_nth_unstable_by(k, f32::total_cmp);
        Some(f64::from(*x))
    }

    /// Renders the noise-free linear radiance image seen from `world_from_optical`.
    pub fn render_linear(&mut self, scene: &Scene, world_from_optical: &Pose) -> &LinearImage {
        self.rasterize(scene, world_from_optical);
        self.shade(scene, world_from_optical);
        if self.config.blur_sigma_px > 0.0 {
            self.blur();
        }
        &self.output
    }

    /// Renders a full 8-bit sRGB frame with sensor noise drawn from `seed`.
    pub fn render(&mut self, scene: &Scene, world_from_optical: &Pose, seed: u64) -> RgbImage {
        self.render_linear(scene, world_from_optical);
        self.encode(seed)
    }

    /// Optical-frame depth (z, metres) of the canvas pixel nearest the undistorted projection
    /// of normalised coordinates `(x, y)`, if a surface was hit there in the last render.
    pub fn depth_at_normalized(&self, x: f64, y: f64) -> Option<f64> {
        let c = &self.canvas;
        let u = (x as f32 * c.fx + c.cx).round();
        let v = (y as f32 * c.fy + c.cy).round();
        if u < 0.0 || v < 0.0 || u >= c.w as f32 || v >= c.h as f32 {
            return None;
        }
        let d = self.depth[v as usize * c.w + u as usize];
        d.is_finite().then_some(f64::from(d))
    }

    fn rasterize(&mut self, scene: &Scene, world_from_optical: &Pose) {
        self.tris.clear();
        let optical_from_world = world_from_optical.inverse();
        let pool = &scene.pool;
        let (hl, hw) = (pool.length_m / 2.0, pool.width_m / 2.0);
        let cxp = pool.centre_x_m;
        // Pool: floor (material 0), walls (1), surface (2).
        let floor = TriMesh::quad(pool.length_m, pool.width_m);
        let floor_pose = Isometry3::translation(cxp, 0.0, 0.0);
        self.setup_mesh(&floor, &(optical_from_world * floor_pose), 0);
        let surface_pose = Isometry3::new(
            Vector3::new(cxp, 0.0, pool.depth_m),
            Vector3::x() * std::f64::consts::PI,
        );
        self.setup_mesh(&floor, &(optical_from_world * surface_pose), 2);
        let end_wall = TriMesh::quad(pool.depth_m, pool.width_m);
        for (x, angle) in [
            (cxp + hl, -std::f64::consts::FRAC_PI_2),
            (cxp - hl, std::f64::consts::FRAC_PI_2),
        ] {
            let pose = Isometry3::new(
                Vector3::new(x, 0.0, pool.depth_m / 2.0),
                Vector3::y() * angle,
            );
            self.setup_mesh(&end_wall, &(optical_from_world * pose), 1);
        }
        let side_wall = TriMesh::quad(pool.length_m, pool.depth_m);
        for (y, angle) in [
            (hw, std::f64::consts::FRAC_PI_2),
            (-hw, -std::f64::consts::FRAC_PI_2),
        ] {
            let pose = Isometry3::new(
                Vector3::new(cxp, y, pool.depth_m / 2.0),
                Vector3::x() * angle,
            );
            self.setup_mesh(&side_wall, &(optical_from_world * pose), 1);
        }
        for (i, obj) in scene.objects.iter().enumerate() {
            let id = (3 + i) as u16;
            self.setup_mesh(&obj.mesh, &(optical_from_world * obj.pose), id);
        }
        let marker_id = (3 + scene.objects.len()) as u16;
        let unit_sphere = std::mem::take(&mut self.unit_sphere);
        for obj in &scene.objects {
            for m in &obj.markers {
                let c = obj.pose * Point3::from(m.offset_m);
                // Unit sphere scaled by the radius: a similarity, so normals stay unit.
                let mut pose = optical_from_world * Isometry3::translation(c.x, c.y, c.z);
                let scale = m.radius_m;
                pose.translation.vector /= scale;
                self.setup_mesh_scaled(&unit_sphere, &pose, scale as f32, marker_id);
            }
        }
        self.unit_sphere = unit_sphere;
        // Rasterise: bands of rows, each owning its slice of the canvas, every band walking the
        // triangles that overlap it. Bands are independent, so they can run on several threads,
        // and the result does not depend on how many do.
        let w = self.canvas.w;
        let band_rows = if self.parallel {
            32
        } else {
            self.canvas.h.max(1)
        };
        let tris = &self.tris;
        let bands = self
            .depth
            .chunks_mut(band_rows * w)
            .zip(self.normal.chunks_mut(band_rows * w))
            .zip(self.material.chunks_mut(band_rows * w))
            .enumerate();
        let work = |(b, ((depth, normal), material)): (usize, CanvasBand<'_>)| {
            depth.fill(f32::INFINITY);
            let y0 = b * band_rows;
            let y1 = y0 + depth.len() / w;
            for t in tris {
                t.raster(w, y0, y1, depth, normal, material);
            }
        };
        if self.parallel {
            bands.par_bridge().for_each(work);
        } else {
            bands.for_each(work);
        }
    }

    fn setup_mesh(&mut self, mesh: &TriMesh, optical_from_object: &Isometry3<f64>, id: u16) {
        self.setup_mesh_scaled(mesh, optical_from_object, 1.0, id);
    }

    /// Transforms a mesh (positions scaled by `scale` after the rigid transform's rotation:
    /// `p ↦ scale · (R p + t)`), clips its triangles at the near plane and sets them up for
    /// rasterisation.
    fn setup_mesh_scaled(
        &mut self,
        mesh: &TriMesh,
        optical_from_object: &Isometry3<f64>,
        scale: f32,
        id: u16,
    ) {
        let m = optical_from_object.to_homogeneous().map(|x| x as f32);
        let xf = |p: &Point3<f64>| -> [f32; 3] {
            let (x, y, z) = (p.x as f32, p.y as f32, p.z as f32);
            [
                scale * (m[(0, 0)] * x + m[(0, 1)] * y + m[(0, 2)] * z + m[(0, 3)]),
                scale * (m[(1, 0)] * x + m[(1, 1)] * y + m[(1, 2)] * z + m[(1, 3)]),
                scale * (m[(2, 0)] * x + m[(2, 1)] * y + m[(2, 2)] * z + m[(2, 3)]),
            ]
        };
        let rot = |n: &Vector3<f64>| -> [f32; 3] {
            let (x, y, z) = (n.x as f32, n.y as f32, n.z as f32);
            [
                m[(0, 0)] * x + m[(0, 1)] * y + m[(0, 2)] * z,
                m[(1, 0)] * x + m[(1, 1)] * y + m[(1, 2)] * z,
                m[(2, 0)] * x + m[(2, 1)] * y + m[(2, 2)] * z,
            ]
        };
        self.pts.clear();
        self.pts.extend(mesh.positions.iter().map(xf));
        self.nrm.clear();
        if let Some(ns) = &mesh.normals {
            self.nrm.extend(ns.iter().map(rot));
        }
        let smooth = mesh.normals.is_some();
        for t in &mesh.triangles {
            let (a, b, c) = (t[0] as usize, t[1] as usize, t[2] as usize);
            let (pa, pb, pc) = (self.pts[a], self.pts[b], self.pts[c]);
            let verts = if smooth {
                [
                    Vert {
                        p: pa,
                        n: self.nrm[a],
                    },
                    Vert {
                        p: pb,
                        n: self.nrm[b],
                    },
                    Vert {
                        p: pc,
                        n: self.nrm[c],
                    },
                ]
            } else {
                // Flat face normal from the transformed vertices (orientation does not matter:
                // shading turns normals towards the camera).
                let e1 = [pb[0] - pa[0], pb[1] - pa[1], pb[2] - pa[2]];
                let e2 = [pc[0] - pa[0], pc[1] - pa[1], pc[2] - pa[2]];
                let n = [
                    e1[1] * e2[2] - e1[2] * e2[1],
                    e1[2] * e2[0] - e1[0] * e2[2],
                    e1[0] * e2[1] - e1[1] * e2[0],
                ];
                [Vert { p: pa, n }, Vert { p: pb, n }, Vert { p: pc, n }]
            };
            self.clip_and_setup(verts, id);
        }
    }

    fn clip_and_setup(&mut self, v: [Vert; 3], id: u16) {
        let inside = v.map(|x| x.p[2] > NEAR_M);
        let count = inside.iter().filter(|&&b| b).count();
        if count == 3 {
            self.setup_triangle(&v, id);
            return;
        }
        if count == 0 {
            return;
        }
        // Sutherland–Hodgman against z = NEAR_M.
        let mut poly: [Vert; 4] = [v[0]; 4];
        let mut n = 0;
        for i in 0..3 {
            let (a, b) = (v[i], v[(i + 1) % 3]);
            let (ia, ib) = (inside[i], inside[(i + 1) % 3]);
            if ia {
                poly[n] = a;
                n += 1;
            }
            if ia != ib {
                let t = (NEAR_M - a.p[2]) / (b.p[2] - a.p[2]);
                let lerp = |x: [f32; 3], y: [f32; 3]| {
                    [
                        x[0] + t * (y[0] - x[0]),
                        x[1] + t * (y[1] - x[1]),
                        x[2] + t * (y[2] - x[2]),
                    ]
                };
                poly[n] = Vert {
                    p: lerp(a.p, b.p),
                    n: lerp(a.n, b.n),
                };
                n += 1;
            }
        }
        for k in 1..n.saturating_sub(1) {
            self.setup_triangle(&[poly[0], poly[k], poly[k + 1]], id);
        }
    }

    fn setup_triangle(&mut self, v: &[Vert; 3], id: u16) {
        let c = self.canvas;
        let s: [[f32; 3]; 3] = v.map(|x| {
            let iz = 1.0 / x.p[2];
            [c.fx * x.p[0] * iz + c.cx, c.fy * x.p[1] * iz + c.cy, iz]
        });
        let area =
            (s[1][0] - s[0][0]) * (s[2][1] - s[0][1]) - (s[1][1] - s[0][1]) * (s[2][0] - s[0][0]);
        if area.is_nan() || area.abs() <= 1e-9 {
            return;
        }
        let minx = s[0][0].min(s[1][0]).min(s[2][0]).ceil().max(0.0);
        let maxx = s[0][0]
            .max(s[1][0])
            .max(s[2][0])
            .floor()
            .min(c.w as f32 - 1.0);
        let miny = s[0][1].min(s[1][1]).min(s[2][1]).ceil().max(0.0);
        let maxy = s[0][1]
            .max(s[1][1])
            .max(s[2][1])
            .floor()
            .min(c.h as f32 - 1.0);
        if minx > maxx || miny > maxy {
            return;
        }
        let inv_area = 1.0 / area;
        // Edge function e_i(p) = A_i x + B_i y + C_i for the edge opposite vertex i, scaled so
        // that e_i is vertex i's barycentric coordinate.
        let edge = |a: usize, b: usize| {
            let ea = s[a][1] - s[b][1];
            let eb = s[b][0] - s[a][0];
            let ec = s[a][0] * s[b][1] - s[a][1] * s[b][0];
            [ea * inv_area, eb * inv_area, ec * inv_area]
        };
        self.tris.push(ScreenTri {
            iz: [s[0][2], s[1][2], s[2][2]],
            e: [edge(1, 2), edge(2, 0), edge(0, 1)],
            n: v.map(|x| x.n),
            id,
            bounds: [minx, maxx, miny, maxy],
        });
    }

    fn shade(&mut self, scene: &Scene, world_from_optical: &Pose) {
        let water = &scene.water;
        let beta_d = to_f32(water.beta_d_per_m);
        let beta_b = to_f32(water.beta_b_per_m);
        if self
            .lut
            .as_ref()
            .is_none_or(|l| l.beta_d != beta_d || l.beta_b != beta_b)
        {
            self.lut = Some(AttenuationLut::new(beta_d, beta_b));
        }
        let Some(lut) = self.lut.as_ref() else {
            return;
        };
        let veil = to_f32(water.veiling_light);
        let exposure = self.config.exposure as f32;
        let mut materials: Vec<Material> =
            vec![scene.pool.floor, scene.pool.walls, scene.pool.surface];
        materials.extend(scene.objects.iter().map(|o| o.material));
        materials.push(Material::silver());
        let mats: Vec<ShadeMaterial> = materials
            .iter()
            .map(|m| ShadeMaterial {
                albedo: to_f32(m.albedo).map(|a| a / std::f32::consts::PI),
                specular: m.specular as f32,
                shininess: m.shininess as f32,
                checker: m.checker.map(|(a, t)| {
                    (
                        to_f32(a).map(|x| x / std::f32::consts::PI),
                        1.0 / t.max(1e-6) as f32,
                    )
                }),
                emissive: to_f32(m.emissive),
            })
            .collect();
        let rot = world_from_optical.rotation.to_rotation_matrix();
        let r = rot.matrix().map(|x| x as f32);
        let t = world_from_optical.translation.vector.map(|x| x as f32);
        // World up in the optical frame: third row of R.
        let up = [r[(2, 0)], r[(2, 1)], r[(2, 2)]];
        let lamp_body = Vector3::from(self.config.lamp.offset_m);
        let lamp = seagrasp_geometry::frames::xforward_from_optical()
            .inverse_transform_vector(&lamp_body)
            .map(|x| x as f32);
        let lamp_i = self.config.lamp.intensity as f32;
        let beam_m = self.config.lamp.beam_exponent as f32;
        let beam_int =
            (beam_m.fract() == 0.0 && (0.0..=16.0).contains(&beam_m)).then_some(beam_m as i32);
        let ambient = to_f32(scene.ambient);
        let surface_z = scene.pool.depth_m as f32;
        let veil_exposed = veil.map(|b| b * exposure);
        let ctx = ShadeContext {
            r: [
                [r[(0, 0)], r[(0, 1)], r[(0, 2)]],
                [r[(1, 0)], r[(1, 1)], r[(1, 2)]],
                [r[(2, 0)], r[(2, 1)], r[(2, 2)]],
            ],
            t: [t[0], t[1], t[2]],
            up,
            lamp: [lamp[0], lamp[1], lamp[2]],
            lamp_i,
            beam_m,
            beam_int,
            surface_z,
        };
        let (all_rays, depth, normal, material) =
            (&self.rays, &self.depth, &self.normal, &self.material);
        // Blocks of output pixels (whole chunks), shaded independently: on one thread or many.
        let block = CHUNK * 80;
        let work = |(b, outs): (usize, &mut [[f32; 3]])| {
            let mut geo = ChunkGeometry::default();
            let start = b * block;
            let rays_block = &all_rays[start..start + outs.len()];
            for (outs, rays) in outs.chunks_mut(CHUNK).zip(rays_block.chunks(CHUNK)) {
                // Pass 1 (branch-free, vectorisable): geometry of every pixel in the chunk.
                geo.compute(rays, depth, normal, &ctx);
                // Pass 2 (scalar): materials, look-ups, colour. (Bounding the slice by CHUNK
                // lets the compiler drop the bounds checks on the chunk arrays.)
                let len = outs.len().min(rays.len()).min(CHUNK);
                for (k, (out_px, ray)) in outs[..len].iter_mut().zip(&rays[..len]).enumerate() {
                    if !geo.valid[k] {
                        *out_px = veil_exposed;
                        continue;
                    }
                    let idx = ray.canvas_idx as usize;
                    let m = &mats[material[idx] as usize];
                    let albedo = match m.checker {
                        Some((a2, inv_tile)) => {
                            let parity =
                                fast_floor(geo.wx[k] * inv_tile) + fast_floor(geo.wy[k] * inv_tile);
                            if parity & 1 == 0 {
                                m.albedo
                            } else {
                                a2
                            }
                        }
                        None => m.albedo,
                    };
                    let spec = if m.specular > 0.0 && geo.lit[k] > 0.0 {
                        m.specular * geo.nh[k].powf(m.shininess) * (m.shininess + 8.0)
                            / (8.0 * std::f32::consts::PI)
                    } else {
                        0.0
                    };
                    // Three look-ups: the line of sight (direct + backscatter), the lamp's
                    // round trip lamp → surface → camera, and the downwelling path from the
                    // surface.
                    let los = lut.at(geo.range[k]);
                    let lamp_path = lut.at(geo.lamp_path[k]);
                    let amb_t = lut.at(geo.above[k]);
                    let lit = geo.lit[k];
                    let spec_e = spec * geo.e_lamp[k];
                    let hemi = geo.hemi[k];
                    let mut out = [0.0f32; 3];
                    for ch in 0..3 {
                        let unlit = albedo[ch] * ambient[ch] * hemi * amb_t[ch] + m.emissive[ch];
                        let direct = unlit * los[ch] + (albedo[ch] * lit + spec_e) * lamp_path[ch];
                        out[ch] = (direct + veil[ch] * los[3 + ch]) * exposure;
                    }
                    *out_px = out;
                }
            }
        };
        if self.parallel {
            self.output
                .data
                .par_chunks_mut(block)
                .enumerate()
                .for_each(work);
        } else {
            self.output
                .data
                .chunks_mut(block)
                .enumerate()
                .for_each(work);
        }
    }

    fn blur(&mut self) {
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

    fn encode(&self, seed: u64) -> RgbImage {
        let read2 = (self.config.read_noise * self.config.read_noise) as f32;
        let shot = self.config.shot_noise as f32;
        let noisy = read2 > 0.0 || shot > 0.0;
        let normals = gaussian_table();
        let srgb = &self.srgb;
        let mut img = RgbImage::new(self.output.width, self.output.height);
        let row_len = 3 * self.output.width as usize;
        let src = self.output.data.as_flattened();
        // Each row has its own generator (Xoshiro256++, rand's SmallRng: noise needs speed, not
        // cryptographic quality) seeded from the frame seed and the row, so rows can be encoded
        // in any order on any number of threads with identical results.
        let work = |(row, (src, dst)): (usize, (&[f32], &mut [u8]))| {
            let mut rng = rand::rngs::SmallRng::seed_from_u64(
                seed ^ (row as u64 + 1).wrapping_mul(0x9E37_79B9_7F4A_7C15),
            );
            const N: usize = 64;
            let mut g = [0.0f32; N];
            let mut q = [0i32; N];
            for (src, dst) in src.chunks(N).zip(dst.chunks_mut(N)) {
                if noisy {
                    // One 64-bit draw gives five 12-bit indices into a table of standard normal
                    // quantiles (4096 entries: 16 KiB, stays in L1).
                    for five in g.chunks_mut(5) {
                        let bits = rng.next_u64();
                        for (j, gj) in five.iter_mut().enumerate() {
                            *gj = normals[((bits >> (12 * j)) & 0xfff) as usize];
                        }
                    }
                }
                // Shot + read noise, σ² = read² + shot·s, then quantisation to 12 bits
                // (vectorisable: fixed trip count, no branches).
                let mut buf = [0.0f32; N];
                buf[..src.len()].copy_from_slice(src);
                for k in 0..N {
                    let v = buf[k];
                    let noise = if noisy {
                        (read2 + shot * v.max(0.0)).sqrt() * g[k]
                    } else {
                        0.0
                    };
                    q[k] = round_to_index((v + noise).clamp(0.0, 1.0) * 4095.0);
                }
                for (d, &qk) in dst.iter_mut().zip(&q) {
                    *d = srgb[(qk as usize).min(4095)];
                }
            }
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

/// 4096 standard normal quantiles `Φ⁻¹((i + ½)/4096)`, computed once (indexing is random, so
/// no shuffle is needed). The tails are truncated at ±3.5σ; the table's variance is 0.996.
fn gaussian_table() -> &'static [f32] {
    static TABLE: std::sync::OnceLock<Vec<f32>> = std::sync::OnceLock::new();
    TABLE.get_or_init(|| {
        (0..4096)
            .map(|i| inverse_normal_cdf((f64::from(i) + 0.5) / 4096.0) as f32)
            .collect()
    })
}

/// Φ⁻¹(p) by Acklam's rational approximation (relative error < 1.2e-9) — a dozen lines, so no
/// statistics crate for it.
fn inverse_normal_cdf(p: f64) -> f64 {
    const A: [f64; 6] = [
        -3.969683028665376e1,
        2.209460984245205e2,
        -2.759285104469687e2,
        1.383_577_518_672_69e2,
        -3.066479806614716e1,
        2.506628277459239,
    ];
    const B: [f64; 5] = [
        -5.447609879822406e1,
        1.615858368580409e2,
        -1.556989798598866e2,
        6.680131188771972e1,
        -1.328068155288572e1,
    ];
    const C: [f64; 6] = [
        -7.784894002430293e-3,
        -3.223964580411365e-1,
        -2.400758277161838,
        -2.549732539343734,
        4.374664141464968,
        2.938163982698783,
    ];
    const D: [f64; 4] = [
        7.784695709041462e-3,
        3.224671290700398e-1,
        2.445134137142996,
        3.754408661907416,
    ];
    let p_low = 0.02425;
    if p < p_low {
        let q = (-2.0 * p.ln()).sqrt();
        (((((C[0] * q + C[1]) * q + C[2]) * q + C[3]) * q + C[4]) * q + C[5])
            / ((((D[0] * q + D[1]) * q + D[2]) * q + D[3]) * q + 1.0)
    } else if p <= 1.0 - p_low {
        let q = p - 0.5;
        let r = q * q;
        (((((A[0] * r + A[1]) * r + A[2]) * r + A[3]) * r + A[4]) * r + A[5]) * q
            / (((((B[0] * r + B[1]) * r + B[2]) * r + B[3]) * r + B[4]) * r + 1.0)
    } else {
        -inverse_normal_cdf(1.0 - p)
    }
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

/// `floor(x)` as an integer without a libm call (x86-64's baseline has no SSE4.1 `roundss`).
#[inline]
fn fast_floor(x: f32) -> i64 {
    let i = x as i32 as i64;
    if (i as f32) > x {
        i - 1
    } else {
        i
    }
}

/// Decodes an 8-bit sRGB value to linear [0, 1] (for measurements on rendered frames).
pub fn srgb_to_linear(v: u8) -> f64 {
    let s = f64::from(v) / 255.0;
    if s <= 0.04045 {
        s / 12.92
    } else {
        ((s + 0.055) / 1.055).powf(2.4)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gaussian_table_has_unit_variance_and_known_quantiles() {
        let t = gaussian_table();
        let n = t.len() as f64;
        let mean: f64 = t.iter().map(|&x| f64::from(x)).sum::<f64>() / n;
        let var: f64 = t.iter().map(|&x| f64::from(x).powi(2)).sum::<f64>() / n;
        assert!(mean.abs() < 1e-6);
        assert!((var - 1.0).abs() < 5e-3, "variance {var}");
        // Φ⁻¹(0.975) = 1.959964, Φ⁻¹(0.5) = 0.
        assert!((inverse_normal_cdf(0.975) - 1.959_964).abs() < 1e-6);
        assert!(inverse_normal_cdf(0.5).abs() < 1e-12);
        assert!((inverse_normal_cdf(0.001) + 3.090_232).abs() < 1e-5);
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

    #[test]
    fn fast_floor_matches_floor() {
        for x in [-2.5f32, -2.0, -0.1, 0.0, 0.3, 1.0, 7.9] {
            assert_eq!(fast_floor(x), x.floor() as i64);
        }
    }
}
