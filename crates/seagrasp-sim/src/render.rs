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
    direct: Vec<[f32; 3]>,
    back: Vec<[f32; 3]>,
}

impl AttenuationLut {
    fn new(beta_d: [f32; 3], beta_b: [f32; 3]) -> Self {
        let n = (LUT_MAX_M / LUT_STEP_M) as usize + 1;
        let mut direct = Vec::with_capacity(n);
        let mut back = Vec::with_capacity(n);
        for i in 0..n {
            let r = i as f32 * LUT_STEP_M;
            direct.push(beta_d.map(|b| (-b * r).exp()));
            back.push(beta_b.map(|b| 1.0 - (-b * r).exp()));
        }
        Self {
            beta_d,
            beta_b,
            direct,
            back,
        }
    }
    #[inline]
    fn direct(&self, r: f32) -> [f32; 3] {
        let i = (r / LUT_STEP_M + 0.5) as usize;
        match self.direct.get(i) {
            Some(v) => *v,
            None => self.beta_d.map(|b| (-b * r).exp()),
        }
    }
    #[inline]
    fn back(&self, r: f32) -> [f32; 3] {
        let i = (r / LUT_STEP_M + 0.5) as usize;
        match self.back.get(i) {
            Some(v) => *v,
            None => self.beta_b.map(|b| 1.0 - (-b * r).exp()),
        }
    }
}

#[derive(Clone, Copy)]
struct Vert {
    p: [f32; 3],
    n: [f32; 3],
}

/// Renders camera frames of a [`Scene`]. Holds its buffers, so one renderer per camera and
/// thread renders without allocating.
#[derive(Debug, Clone)]
pub struct Renderer {
    config: CameraConfig,
    canvas: Canvas,
    /// For each output pixel, its canvas position (`None` = outside the distortion model).
    remap: Option<Vec<Option<[f32; 2]>>>,
    ray_len: Vec<f32>,
    depth: Vec<f32>,
    normal: Vec<[f32; 3]>,
    material: Vec<u16>,
    radiance: Vec<[f32; 3]>,
    output: LinearImage,
    lut: Option<AttenuationLut>,
    srgb: Vec<u8>,
    scratch: Vec<[f32; 3]>,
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
        let (canvas, remap) = if config.model.distortion.is_zero() {
            (
                Canvas {
                    w,
                    h,
                    fx: k.fx_px as f32,
                    fy: k.fy_px as f32,
                    cx: k.cx_px as f32,
                    cy: k.cy_px as f32,
                },
                None,
            )
        } else {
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
            // Cap the canvas at 3× the output size in each direction.
            let xspan = (xmax - xmin).min(3.0 * w as f64 / k.fx_px);
            let yspan = (ymax - ymin).min(3.0 * h as f64 / k.fy_px);
            let xmin = xmin.max(-1.5 * w as f64 / k.fx_px);
            let ymin = ymin.max(-1.5 * h as f64 / k.fy_px);
            let cw = (xspan * k.fx_px).ceil() as usize + 4;
            let ch = (yspan * k.fy_px).ceil() as usize + 4;
            let canvas = Canvas {
                w: cw,
                h: ch,
                fx: k.fx_px as f32,
                fy: k.fy_px as f32,
                cx: (-xmin * k.fx_px + 1.5) as f32,
                cy: (-ymin * k.fy_px + 1.5) as f32,
            };
            let remap = und
                .into_iter()
                .map(|r| {
                    r.map(|(x, y)| {
                        [
                            (x * k.fx_px) as f32 + canvas.cx,
                            (y * k.fy_px) as f32 + canvas.cy,
                        ]
                    })
                })
                .collect();
            (canvas, Some(remap))
        };
        let n = canvas.w * canvas.h;
        let mut ray_len = Vec::with_capacity(n);
        for v in 0..canvas.h {
            for u in 0..canvas.w {
                let x = (u as f32 - canvas.cx) / canvas.fx;
                let y = (v as f32 - canvas.cy) / canvas.fy;
                ray_len.push((1.0 + x * x + y * y).sqrt());
            }
        }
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
            remap,
            ray_len,
            depth: vec![f32::INFINITY; n],
            normal: vec![[0.0; 3]; n],
            material: vec![0; n],
            radiance: vec![[0.0; 3]; n],
            output: LinearImage {
                width: k.width_px,
                height: k.height_px,
                data: vec![[0.0; 3]; w * h],
            },
            lut: None,
            srgb,
            scratch: Vec::new(),
        })
    }

    /// The camera configuration.
    pub fn config(&self) -> &CameraConfig {
        &self.config
    }

    /// Renders the noise-free linear radiance image seen from `world_from_optical`.
    pub fn render_linear(&mut self, scene: &Scene, world_from_optical: &Pose) -> &LinearImage {
        self.rasterize(scene, world_from_optical);
        self.shade(scene, world_from_optical);
        self.resample(scene);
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
        self.depth.fill(f32::INFINITY);
        let optical_from_world = world_from_optical.inverse();
        let pool = &scene.pool;
        let (hl, hw) = (pool.length_m / 2.0, pool.width_m / 2.0);
        let cxp = pool.centre_x_m;
        // Pool: floor (material 0), walls (1), surface (2).
        let floor = TriMesh::quad(pool.length_m, pool.width_m);
        let floor_pose = Isometry3::translation(cxp, 0.0, 0.0);
        self.draw_mesh(&floor, &(optical_from_world * floor_pose), 0);
        let surface_pose = Isometry3::new(
            Vector3::new(cxp, 0.0, pool.depth_m),
            Vector3::x() * std::f64::consts::PI,
        );
        self.draw_mesh(&floor, &(optical_from_world * surface_pose), 2);
        let walls = [
            (
                pool.width_m,
                Vector3::new(cxp + hl, 0.0, pool.depth_m / 2.0),
                -std::f64::consts::FRAC_PI_2,
            ),
            (
                pool.width_m,
                Vector3::new(cxp - hl, 0.0, pool.depth_m / 2.0),
                std::f64::consts::FRAC_PI_2,
            ),
        ];
        for (len, centre, angle) in walls {
            let wall = TriMesh::quad(pool.depth_m, len);
            let pose = Isometry3::new(centre, Vector3::y() * angle);
            self.draw_mesh(&wall, &(optical_from_world * pose), 1);
        }
        for (centre, angle) in [
            (
                Vector3::new(cxp, hw, pool.depth_m / 2.0),
                std::f64::consts::FRAC_PI_2,
            ),
            (
                Vector3::new(cxp, -hw, pool.depth_m / 2.0),
                -std::f64::consts::FRAC_PI_2,
            ),
        ] {
            let wall = TriMesh::quad(pool.length_m, pool.depth_m);
            let pose = Isometry3::new(centre, Vector3::x() * angle);
            self.draw_mesh(&wall, &(optical_from_world * pose), 1);
        }
        let marker_mesh = TriMesh::uv_sphere(1.0, 16, 8);
        for (i, obj) in scene.objects.iter().enumerate() {
            let id = (3 + i) as u16;
            self.draw_mesh(&obj.mesh, &(optical_from_world * obj.pose), id);
        }
        let marker_id = (3 + scene.objects.len()) as u16;
        for obj in &scene.objects {
            for m in &obj.markers {
                let c = obj.pose * Point3::from(m.offset_m);
                let pose = Isometry3::translation(c.x, c.y, c.z);
                let mut mesh = marker_mesh.clone();
                mesh.scale(m.radius_m);
                self.draw_mesh(&mesh, &(optical_from_world * pose), marker_id);
            }
        }
    }

    fn draw_mesh(&mut self, mesh: &TriMesh, optical_from_object: &Isometry3<f64>, id: u16) {
        let m = optical_from_object.to_homogeneous().map(|x| x as f32);
        let xf = |p: &Point3<f64>| -> [f32; 3] {
            let (x, y, z) = (p.x as f32, p.y as f32, p.z as f32);
            [
                m[(0, 0)] * x + m[(0, 1)] * y + m[(0, 2)] * z + m[(0, 3)],
                m[(1, 0)] * x + m[(1, 1)] * y + m[(1, 2)] * z + m[(1, 3)],
                m[(2, 0)] * x + m[(2, 1)] * y + m[(2, 2)] * z + m[(2, 3)],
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
        let pts: Vec<[f32; 3]> = mesh.positions.iter().map(xf).collect();
        let normals: Option<Vec<[f32; 3]>> =
            mesh.normals.as_ref().map(|ns| ns.iter().map(rot).collect());
        for (ti, t) in mesh.triangles.iter().enumerate() {
            let (a, b, c) = (t[0] as usize, t[1] as usize, t[2] as usize);
            let verts = match &normals {
                Some(ns) => [
                    Vert {
                        p: pts[a],
                        n: ns[a],
                    },
                    Vert {
                        p: pts[b],
                        n: ns[b],
                    },
                    Vert {
                        p: pts[c],
                        n: ns[c],
                    },
                ],
                None => {
                    let n = rot(&mesh.face_normal(ti));
                    [
                        Vert { p: pts[a], n },
                        Vert { p: pts[b], n },
                        Vert { p: pts[c], n },
                    ]
                }
            };
            self.clip_and_draw(verts, id);
        }
    }

    fn clip_and_draw(&mut self, v: [Vert; 3], id: u16) {
        let inside = v.map(|x| x.p[2] > NEAR_M);
        let count = inside.iter().filter(|&&b| b).count();
        if count == 3 {
            self.draw_triangle(&v, id);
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
            self.draw_triangle(&[poly[0], poly[k], poly[k + 1]], id);
        }
    }

    fn draw_triangle(&mut self, v: &[Vert; 3], id: u16) {
        let c = self.canvas;
        let s: [[f32; 3]; 3] = v.map(|x| {
            let iz = 1.0 / x.p[2];
            [c.fx * x.p[0] * iz + c.cx, c.fy * x.p[1] * iz + c.cy, iz]
        });
        let area =
            (s[1][0] - s[0][0]) * (s[2][1] - s[0][1]) - (s[1][1] - s[0][1]) * (s[2][0] - s[0][0]);
        if !(area.abs() > 1e-9) {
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
        // Edge function e_i(p) = A_i x + B_i y + C_i for the edge opposite vertex i.
        let edge = |a: usize, b: usize| {
            let ea = s[a][1] - s[b][1];
            let eb = s[b][0] - s[a][0];
            let ec = s[a][0] * s[b][1] - s[a][1] * s[b][0];
            (ea * inv_area, eb * inv_area, ec * inv_area)
        };
        let e0 = edge(1, 2);
        let e1 = edge(2, 0);
        let e2 = edge(0, 1);
        let n = v.map(|x| x.n);
        let (x0, x1) = (minx as usize, maxx as usize);
        for y in miny as usize..=maxy as usize {
            let fy = y as f32;
            let mut b0 = e0.0 * minx + e0.1 * fy + e0.2;
            let mut b1 = e1.0 * minx + e1.1 * fy + e1.2;
            let mut b2 = e2.0 * minx + e2.1 * fy + e2.2;
            let row = y * c.w;
            for x in x0..=x1 {
                if b0 >= 0.0 && b1 >= 0.0 && b2 >= 0.0 {
                    let iz = b0 * s[0][2] + b1 * s[1][2] + b2 * s[2][2];
                    let z = 1.0 / iz;
                    let idx = row + x;
                    if z < self.depth[idx] {
                        self.depth[idx] = z;
                        let w0 = b0 * s[0][2];
                        let w1 = b1 * s[1][2];
                        let w2 = b2 * s[2][2];
                        self.normal[idx] = [
                            w0 * n[0][0] + w1 * n[1][0] + w2 * n[2][0],
                            w0 * n[0][1] + w1 * n[1][1] + w2 * n[2][1],
                            w0 * n[0][2] + w1 * n[1][2] + w2 * n[2][2],
                        ];
                        self.material[idx] = id;
                    }
                }
                b0 += e0.0;
                b1 += e1.0;
                b2 += e2.0;
            }
        }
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
        let mats: Vec<([f32; 3], f32, f32, Option<([f32; 3], f32)>, [f32; 3])> = materials
            .iter()
            .map(|m| {
                (
                    to_f32(m.albedo).map(|a| a / std::f32::consts::PI),
                    m.specular as f32,
                    m.shininess as f32,
                    m.checker
                        .map(|(a, t)| (to_f32(a).map(|x| x / std::f32::consts::PI), t as f32)),
                    to_f32(m.emissive),
                )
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
        let c = self.canvas;
        for v in 0..c.h {
            for u in 0..c.w {
                let idx = v * c.w + u;
                let z = self.depth[idx];
                if !z.is_finite() {
                    self.radiance[idx] = veil.map(|b| b * exposure);
                    continue;
                }
                let xn = (u as f32 - c.cx) / c.fx;
                let yn = (v as f32 - c.cy) / c.fy;
                let p = [xn * z, yn * z, z];
                let range = z * self.ray_len[idx];
                let mut n = self.normal[idx];
                let nl = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
                if nl > 0.0 {
                    n = n.map(|x| x / nl);
                }
                if n[0] * p[0] + n[1] * p[1] + n[2] * p[2] > 0.0 {
                    n = n.map(|x| -x);
                }
                let (albedo, ks, shin, checker, emissive) = mats[self.material[idx] as usize];
                let world_z = r[(2, 0)] * p[0] + r[(2, 1)] * p[1] + r[(2, 2)] * p[2] + t[2];
                let albedo = match checker {
                    Some((a2, tile)) => {
                        let wx = r[(0, 0)] * p[0] + r[(0, 1)] * p[1] + r[(0, 2)] * p[2] + t[0];
                        let wy = r[(1, 0)] * p[0] + r[(1, 1)] * p[1] + r[(1, 2)] * p[2] + t[1];
                        let parity = ((wx / tile).floor() as i64 + (wy / tile).floor() as i64) & 1;
                        if parity == 0 {
                            albedo
                        } else {
                            a2
                        }
                    }
                    None => albedo,
                };
                // Lamp.
                let l = [lamp[0] - p[0], lamp[1] - p[1], lamp[2] - p[2]];
                let dl2 = l[0] * l[0] + l[1] * l[1] + l[2] * l[2];
                let dl = dl2.sqrt();
                let ld = l.map(|x| x / dl);
                let cos_i = (n[0] * ld[0] + n[1] * ld[1] + n[2] * ld[2]).max(0.0);
                let cos_b = (-ld[2]).max(0.0);
                let beam = match beam_int {
                    Some(k) => cos_b.powi(k),
                    None => cos_b.powf(beam_m),
                };
                let lamp_t = lut.direct(dl);
                let e_lamp = lamp_i * beam / dl2;
                let spec = if ks > 0.0 && cos_i > 0.0 {
                    let pl = range;
                    let vd = p.map(|x| -x / pl);
                    let h = [ld[0] + vd[0], ld[1] + vd[1], ld[2] + vd[2]];
                    let hl = (h[0] * h[0] + h[1] * h[1] + h[2] * h[2]).sqrt();
                    let nh = ((n[0] * h[0] + n[1] * h[1] + n[2] * h[2]) / hl).max(0.0);
                    ks * nh.powf(shin) * (shin + 8.0) / (8.0 * std::f32::consts::PI)
                } else {
                    0.0
                };
                let hemi = 0.5 + 0.5 * (n[0] * up[0] + n[1] * up[1] + n[2] * up[2]);
                let amb_t = lut.direct((surface_z - world_z).max(0.0));
                let td = lut.direct(range);
                let tb = lut.back(range);
                let mut out = [0.0f32; 3];
                for ch in 0..3 {
                    let e = e_lamp * lamp_t[ch];
                    let j = albedo[ch] * (e * cos_i + ambient[ch] * hemi * amb_t[ch])
                        + spec * e
                        + emissive[ch];
                    out[ch] = (j * td[ch] + veil[ch] * tb[ch]) * exposure;
                }
                self.radiance[idx] = out;
            }
        }
    }

    fn resample(&mut self, scene: &Scene) {
        let c = self.canvas;
        let exposure = self.config.exposure as f32;
        let veil = to_f32(scene.water.veiling_light).map(|b| b * exposure);
        match &self.remap {
            None => self.output.data.copy_from_slice(&self.radiance),
            Some(map) => {
                for (o, m) in self.output.data.iter_mut().zip(map) {
                    *o = match m {
                        Some([x, y])
                            if *x >= 0.0
                                && *y >= 0.0
                                && *x < (c.w - 1) as f32
                                && *y < (c.h - 1) as f32 =>
                        {
                            let (x0, y0) = (x.floor(), y.floor());
                            let (fx, fy) = (x - x0, y - y0);
                            let i = y0 as usize * c.w + x0 as usize;
                            let (a, b, cc, d) = (
                                self.radiance[i],
                                self.radiance[i + 1],
                                self.radiance[i + c.w],
                                self.radiance[i + c.w + 1],
                            );
                            let mut px = [0.0; 3];
                            for ch in 0..3 {
                                px[ch] = (a[ch] * (1.0 - fx) + b[ch] * fx) * (1.0 - fy)
                                    + (cc[ch] * (1.0 - fx) + d[ch] * fx) * fy;
                            }
                            px
                        }
                        _ => veil,
                    };
                }
            }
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
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let read = self.config.read_noise as f32;
        let shot = self.config.shot_noise as f32;
        let noisy = read > 0.0 || shot > 0.0;
        let mut img = RgbImage::new(self.output.width, self.output.height);
        for (px, lin) in img.pixels_mut().zip(&self.output.data) {
            let mut out = [0u8; 3];
            for ch in 0..3 {
                let mut s = lin[ch];
                if noisy {
                    // Approximately normal deviate: Irwin–Hall sum of four 16-bit uniforms
                    // (mean 2, variance 1/3), standardised; one u64 per sample keeps noise a
                    // small fraction of the frame time (a Ziggurat draw costs 3–4× more).
                    let b = rng.next_u64();
                    let sum: f32 = (0..4)
                        .map(|k| ((b >> (16 * k)) & 0xffff) as f32)
                        .sum::<f32>()
                        / 65536.0;
                    let g = (sum - 2.0) * 3f32.sqrt();
                    let sigma = (read * read + shot * s.max(0.0)).sqrt();
                    s += sigma * g;
                }
                let i = (s.clamp(0.0, 1.0) * 4095.0 + 0.5) as usize;
                out[ch] = self.srgb[i.min(4095)];
            }
            *px = image::Rgb(out);
        }
        img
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
