//! Shading: the geometry of every output pixel from the visibility buffer (range, normal, lamp
//! and ambient terms), then its colour under the lamp, the ambient light and the water, chunk
//! by chunk in structure-of-arrays form so the loops vectorise.

use super::fastmath::{exp_approx, floor_i32, ln_approx};
use super::noise::NoiseRng;
use super::raster::{CanvasView, MISS};
use super::rays::RayChunk;
use super::{Renderer, CHUNK};
use crate::scene::{Material, Scene};
use image::RgbImage;
use nalgebra::Vector3;
use rayon::prelude::*;
use seagrasp_geometry::Pose;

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
    /// Material index (`u16::MAX` for pixels that hit nothing).
    mat: [u16; CHUNK],
    range: [f32; CHUNK],
    lamp_path: [f32; CHUNK],
    above: [f32; CHUNK],
    wx: [f32; CHUNK],
    wy: [f32; CHUNK],
    lit: [f32; CHUNK],
    e_lamp: [f32; CHUNK],
    hemi: [f32; CHUNK],
    nh: [f32; CHUNK],
    /// Nearest triangle of each pixel, as gathered from the visibility buffer.
    tri: [u32; CHUNK],
    /// Its planes' coefficients (see [`ScreenTri::plane`](super::raster::ScreenTri::plane)):
    /// `coef[plane][coefficient][pixel]` (filled only for chunks that see more than one
    /// triangle).
    coef: [[[f32; CHUNK]; 3]; 4],
    /// 1/z, then z after the arithmetic pass.
    z: [f32; CHUNK],
    n: [[f32; CHUNK]; 3],
}

impl Default for ChunkGeometry {
    fn default() -> Self {
        Self {
            valid: [false; CHUNK],
            mat: [u16::MAX; CHUNK],
            range: [0.0; CHUNK],
            lamp_path: [0.0; CHUNK],
            above: [0.0; CHUNK],
            wx: [0.0; CHUNK],
            wy: [0.0; CHUNK],
            lit: [0.0; CHUNK],
            e_lamp: [0.0; CHUNK],
            hemi: [0.0; CHUNK],
            nh: [0.0; CHUNK],
            tri: [MISS; CHUNK],
            coef: [[[0.0; CHUNK]; 3]; 4],
            z: [0.0; CHUNK],
            n: [[0.0; CHUNK]; 3],
        }
    }
}

impl ChunkGeometry {
    /// Geometry of the chunk of output pixels `rays`.
    fn compute(&mut self, rays: RayChunk<'_>, canvas: CanvasView<'_>, c: &ShadeContext) {
        #[cfg(target_arch = "x86_64")]
        if seagrasp_geometry::simd::avx2() {
            // SAFETY: the CPU supports AVX2 (checked at run time just above).
            unsafe { self.compute_avx2(rays, canvas, c) };
            return;
        }
        self.compute_impl(rays, canvas, c);
    }

    /// [`ChunkGeometry::compute`] compiled for AVX2 (bit-identical: no FMA).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn compute_avx2(&mut self, rays: RayChunk<'_>, canvas: CanvasView<'_>, c: &ShadeContext) {
        self.compute_impl(rays, canvas, c);
    }

    /// 1/z, normal and validity of every pixel of the chunk from the plane coefficients
    /// `coef(plane, coefficient, pixel)`. Where nothing was hit (1/z = 0): z = 1, normal
    /// (0, 0, −1), no material (branch-free selects, vectorisable).
    #[inline(always)]
    fn planes_at(&mut self, rays: RayChunk<'_>, coef: impl Fn(usize, usize, usize) -> f32) {
        for k in 0..CHUNK {
            let uv = rays.canvas_uv[k];
            let fx = (uv & 0xffff) as i32 as f32;
            let fy = (uv >> 16) as i32 as f32;
            let eval = |p: usize| coef(p, 0, k) * fx + (coef(p, 1, k) * fy + coef(p, 2, k));
            let (iz, nx, ny, nz) = (eval(0), eval(1), eval(2), eval(3));
            let valid = iz > 0.0;
            self.valid[k] = valid;
            self.mat[k] = if valid { self.mat[k] } else { u16::MAX };
            self.z[k] = if valid { iz } else { 1.0 };
            self.n[0][k] = if valid { nx } else { 0.0 };
            self.n[1][k] = if valid { ny } else { 0.0 };
            self.n[2][k] = if valid { nz } else { -1.0 };
        }
    }

    #[inline(always)]
    fn compute_impl(&mut self, rays: RayChunk<'_>, canvas: CanvasView<'_>, c: &ShadeContext) {
        let CanvasView { w, tri, tris } = canvas;
        // Gather the nearest triangles (scalar, but without branches: every index is in
        // bounds, pixels outside the distortion model's field index the canvas's sentinel
        // pixel, which nothing is ever drawn into).
        for (k, &uv) in rays.canvas_uv.iter().enumerate() {
            let idx = (uv >> 16) as usize * w + (uv & 0xffff) as usize;
            self.tri[k] = tri.get(idx).copied().unwrap_or(MISS);
        }
        // Their planes and materials. A miss has all-zero planes, so 1/z = 0 there as for the
        // rasteriser's cleared canvas.
        let lookup = |t: u32| {
            tris.get(t as usize)
                .map_or(([[0.0; 3]; 4], u16::MAX), |s| (s.plane, s.id))
        };
        // 1/z and the perspective-weighted normal, evaluated as `ScreenTri::raster_impl` does
        // (`A x + (B y + C)`: the same operations in the same order, so bit-identical), with
        // the planes of one triangle where the chunk sees only that one (most chunks: the
        // pool's quads are two triangles each), else per pixel.
        let first = self.tri[0];
        if self.tri.iter().fold(true, |u, &t| u & (t == first)) {
            let (plane, id) = lookup(first);
            self.mat = [id; CHUNK];
            self.planes_at(rays, |p, c, _| plane[p][c]);
        } else {
            for k in 0..CHUNK {
                let (plane, id) = lookup(self.tri[k]);
                for (coef, p) in self.coef.iter_mut().zip(&plane) {
                    for (c, &v) in coef.iter_mut().zip(p) {
                        c[k] = v;
                    }
                }
                self.mat[k] = id;
            }
            // (A copy, so that `planes_at` may write the other fields.)
            let coef = self.coef;
            self.planes_at(rays, |p, c, k| coef[p][c][k]);
        }
        let RayChunk {
            x: rx,
            y: ry,
            len: rl,
            ..
        } = rays;
        // Branch-free arithmetic over the chunk.
        let beam2 = match c.beam_int {
            Some(2) => 2,
            Some(1) => 1,
            _ => 0,
        };
        for k in 0..CHUNK {
            let z = 1.0 / self.z[k];
            self.z[k] = z;
            let p = [rx[k] * z, ry[k] * z, z];
            let range = z * rl[k];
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
        // Beam profiles other than cos^0..2 (rare: configured lamps).
        if !matches!(c.beam_int, Some(0..=2)) {
            for k in 0..CHUNK {
                let z = self.z[k];
                let l = [c.lamp[0] - rx[k] * z, c.lamp[1] - ry[k] * z, c.lamp[2] - z];
                let dl = (l[0] * l[0] + l[1] * l[1] + l[2] * l[2]).max(1e-12).sqrt();
                let beam = (-l[2] / dl).max(0.0).powf(c.beam_m);
                self.e_lamp[k] *= beam;
                self.lit[k] *= beam;
            }
        }
    }
}

/// A material prepared for shading: albedo already divided by π (Lambert), the checker's
/// second albedo (equal to the first without a checker) and inverse tile size (0 without a
/// checker: every pixel is then an "even" tile), and the Blinn–Phong factor
/// `specular · (shininess + 8) / 8π` (0 for matte materials).
#[derive(Debug, Clone, Copy, Default)]
struct ShadeMaterial {
    albedo: [f32; 3],
    albedo2: [f32; 3],
    inv_tile: f32,
    spec_coef: f32,
    shininess: f32,
    emissive: [f32; 3],
}

/// Per-frame constants of the colour pass.
struct ColourContext {
    /// `−β^D` and `−β^B` per channel, 1/m.
    neg_beta_d: [f32; 3],
    neg_beta_b: [f32; 3],
    veil: [f32; 3],
    ambient: [f32; 3],
    exposure: f32,
    veil_exposed: [f32; 3],
}

/// Materials of one chunk of pixels, gathered into structure-of-arrays form so the colour loop
/// vectorises.
struct ChunkShading {
    albedo: [[f32; CHUNK]; 3],
    albedo2: [[f32; CHUNK]; 3],
    emissive: [[f32; CHUNK]; 3],
    inv_tile: [f32; CHUNK],
    /// The Blinn–Phong factor, then (after [`ChunkShading::gather`]) the whole specular
    /// reflectance `factor · (n·h)^shininess` (0 where the lamp does not light the surface).
    spec: [f32; CHUNK],
    shininess: [f32; CHUNK],
    /// Whether any material of the chunk emits light.
    any_emissive: bool,
}

impl Default for ChunkShading {
    fn default() -> Self {
        Self {
            albedo: [[0.0; CHUNK]; 3],
            albedo2: [[0.0; CHUNK]; 3],
            emissive: [[0.0; CHUNK]; 3],
            inv_tile: [0.0; CHUNK],
            spec: [0.0; CHUNK],
            shininess: [1.0; CHUNK],
            any_emissive: false,
        }
    }
}

impl ChunkShading {
    /// Gathers the materials of the chunk (scalar), then evaluates the specular lobe
    /// (branch-free, vectorisable; only in chunks that contain a specular material).
    /// `mats` ends with an all-zero material used for pixels that hit nothing.
    fn gather(&mut self, geo: &ChunkGeometry, mats: &[ShadeMaterial]) {
        let last = mats.len() - 1;
        let first = geo.mat[0];
        let uniform = geo.mat.iter().fold(true, |u, &m| u & (m == first));
        let any_spec;
        if uniform {
            // One material over the whole chunk (the common case): broadcast it.
            let m = &mats[(first as usize).min(last)];
            for ch in 0..3 {
                self.albedo[ch] = [m.albedo[ch]; CHUNK];
                self.albedo2[ch] = [m.albedo2[ch]; CHUNK];
                self.emissive[ch] = [m.emissive[ch]; CHUNK];
            }
            self.inv_tile = [m.inv_tile; CHUNK];
            self.spec = [m.spec_coef; CHUNK];
            self.shininess = [m.shininess; CHUNK];
            any_spec = m.spec_coef > 0.0;
            self.any_emissive = m.emissive != [0.0; 3];
        } else {
            let (mut spec, mut emit) = (false, false);
            for k in 0..CHUNK {
                let m = &mats[(geo.mat[k] as usize).min(last)];
                for ch in 0..3 {
                    self.albedo[ch][k] = m.albedo[ch];
                    self.albedo2[ch][k] = m.albedo2[ch];
                    self.emissive[ch][k] = m.emissive[ch];
                }
                self.inv_tile[k] = m.inv_tile;
                self.spec[k] = m.spec_coef;
                self.shininess[k] = m.shininess;
                spec |= m.spec_coef > 0.0;
                emit |= m.emissive != [0.0; 3];
            }
            any_spec = spec;
            self.any_emissive = emit;
        }
        if any_spec {
            for k in 0..CHUNK {
                // (n·h)^s = exp(s ln(n·h)); n·h = 0 gives exp(−69 s) = 0.
                let p = exp_approx(self.shininess[k] * ln_approx(geo.nh[k]));
                let lit = if geo.lit[k] > 0.0 { 1.0 } else { 0.0 };
                self.spec[k] *= p * lit;
            }
        }
    }

    /// Colour of every pixel of the chunk into `out` (at most [`CHUNK`] pixels; branch-free,
    /// vectorisable, into a local array that provably aliases nothing it reads): Lambert + Blinn–Phong
    /// from the lamp attenuated over its round trip, ambient attenuated along the downwelling
    /// path and the line of sight, emission attenuated along the line of sight, and backscatter.
    // Not inlined: as a function of its own, `out` keeps its no-alias guarantee and the loops
    // vectorise without run-time overlap checks.
    #[inline(never)]
    fn colour(&self, geo: &ChunkGeometry, c: &ColourContext, out: &mut [[f32; 3]]) {
        #[cfg(target_arch = "x86_64")]
        if seagrasp_geometry::simd::avx2() {
            // SAFETY: the CPU supports AVX2 (checked at run time just above).
            unsafe { self.colour_avx2(geo, c, out) };
            return;
        }
        self.colour_impl(geo, c, out);
    }

    /// [`ChunkShading::colour`] compiled for AVX2 (8 lanes instead of SSE2's 4; no FMA, so
    /// every operation rounds exactly as in the portable build: bit-identical results).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn colour_avx2(&self, geo: &ChunkGeometry, c: &ColourContext, out: &mut [[f32; 3]]) {
        self.colour_impl(geo, c, out);
    }

    #[inline(always)]
    fn colour_impl(&self, geo: &ChunkGeometry, c: &ColourContext, pixels: &mut [[f32; 3]]) {
        let mut out = [[0.0f32; CHUNK]; 3];
        // All-ones where the checker tile is odd (second albedo), as a bit mask: selecting by
        // bits keeps the loops below free of data-dependent addresses and branches, so they
        // vectorise.
        let mut odd = [0u32; CHUNK];
        let mut valid = [0u32; CHUNK];
        for k in 0..CHUNK {
            let parity = (floor_i32(geo.wx[k] * self.inv_tile[k])
                + floor_i32(geo.wy[k] * self.inv_tile[k]))
                & 1;
            odd[k] = 0u32.wrapping_sub(parity as u32);
            valid[k] = 0u32.wrapping_sub(u32::from(geo.valid[k]));
        }
        for (ch, out) in out.iter_mut().enumerate() {
            if self.any_emissive {
                self.colour_channel::<true>(geo, c, ch, &odd, &valid, out);
            } else {
                self.colour_channel::<false>(geo, c, ch, &odd, &valid, out);
            }
        }
        for (k, px) in pixels.iter_mut().enumerate().take(CHUNK) {
            *px = [out[0][k], out[1][k], out[2][k]];
        }
    }

    /// One channel of [`ChunkShading::colour`]; `EMISSIVE == false` skips the emission term
    /// (every material of the chunk has none).
    #[inline(always)]
    fn colour_channel<const EMISSIVE: bool>(
        &self,
        geo: &ChunkGeometry,
        c: &ColourContext,
        ch: usize,
        odd: &[u32; CHUNK],
        valid: &[u32; CHUNK],
        out: &mut [f32; CHUNK],
    ) {
        let (nbd, nbb) = (c.neg_beta_d[ch], c.neg_beta_b[ch]);
        let (ambient, veil, exposure) = (c.ambient[ch], c.veil[ch], c.exposure);
        let veil_exposed = c.veil_exposed[ch].to_bits();
        let (albedo1, albedo2, emissive) =
            (&self.albedo[ch], &self.albedo2[ch], &self.emissive[ch]);
        for k in 0..CHUNK {
            let albedo =
                f32::from_bits((albedo1[k].to_bits() & !odd[k]) | (albedo2[k].to_bits() & odd[k]));
            let range = geo.range[k];
            // Transmittances: ambient light down from the surface and on to the camera, the
            // lamp's round trip lamp → surface → camera, and the line of sight (for emission
            // and backscatter).
            let t_ambient = exp_approx(nbd * (geo.above[k] + range));
            let t_lamp = exp_approx(nbd * geo.lamp_path[k]);
            let back = 1.0 - exp_approx(nbb * range);
            let emitted = if EMISSIVE {
                emissive[k] * exp_approx(nbd * range)
            } else {
                0.0
            };
            let direct = albedo * (ambient * geo.hemi[k] * t_ambient + geo.lit[k] * t_lamp)
                + self.spec[k] * geo.e_lamp[k] * t_lamp
                + emitted;
            let v = (direct + veil * back) * exposure;
            // Pixels that hit nothing see the veiling light.
            out[k] = f32::from_bits((v.to_bits() & valid[k]) | (veil_exposed & !valid[k]));
        }
    }
}

fn to_f32(v: [f64; 3]) -> [f32; 3] {
    v.map(|x| x as f32)
}

impl Renderer {
    /// Shades every output pixel into the linear image (`frame` = `None`), or, with
    /// `frame` = `Some((seed, image))`, straight into the 8-bit `image` (sensor noise from
    /// `seed`, as [`Renderer::encode`] would add it), block by block, leaving the linear image
    /// as it was. Fills `meter` either way.
    pub(super) fn shade(
        &mut self,
        scene: &Scene,
        world_from_optical: &Pose,
        frame: Option<(u64, &mut RgbImage)>,
    ) {
        let water = &scene.water;
        let beta_d = to_f32(water.beta_d_per_m);
        let beta_b = to_f32(water.beta_b_per_m);
        let veil = to_f32(water.veiling_light);
        let exposure = self.config.exposure as f32;
        let mut materials: Vec<Material> =
            vec![scene.pool.floor, scene.pool.walls, scene.pool.surface];
        materials.extend(scene.objects.iter().map(|o| o.material));
        materials.push(Material::silver());
        let inv_pi = 1.0 / std::f32::consts::PI;
        let mut mats: Vec<ShadeMaterial> = materials
            .iter()
            .map(|m| {
                let albedo = to_f32(m.albedo).map(|a| a * inv_pi);
                let (albedo2, inv_tile) = match m.checker {
                    Some((a, t)) => (to_f32(a).map(|x| x * inv_pi), 1.0 / t.max(1e-6) as f32),
                    None => (albedo, 0.0),
                };
                let shininess = m.shininess as f32;
                ShadeMaterial {
                    albedo,
                    albedo2,
                    inv_tile,
                    spec_coef: m.specular as f32 * (shininess + 8.0) / (8.0 * std::f32::consts::PI),
                    shininess,
                    emissive: to_f32(m.emissive),
                }
            })
            .collect();
        // Pixels that hit nothing.
        mats.push(ShadeMaterial::default());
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
        let surface_z = scene.pool.depth_m as f32;
        let cctx = ColourContext {
            neg_beta_d: beta_d.map(|b| -b),
            neg_beta_b: beta_b.map(|b| -b),
            veil,
            ambient: to_f32(scene.ambient),
            exposure,
            veil_exposed: veil.map(|b| b * exposure),
        };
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
        let rays = &self.rays;
        let canvas = CanvasView {
            w: self.canvas.w,
            tri: &self.tri,
            tris: &self.tris,
        };
        // Blocks of output pixels, shaded independently: on one thread or many. Whole rows (so
        // a block can be encoded as soon as it is shaded), whole chunks, and a multiple of 5
        // pixels (so each block meters its own slice of `meter`); about 5000 pixels.
        let w = self.output.width as usize;
        let unit = w / gcd(w, 5 * CHUNK) * (5 * CHUNK);
        let block = unit * (5120 / unit).max(1);
        self.meter.resize(self.output.data.len().div_ceil(5), 0.0);
        let shade_block = |b: usize, outs: &mut [[f32; 3]], meter: &mut [f32]| {
            let mut geo = ChunkGeometry::default();
            let mut sh = ChunkShading::default();
            let start = b * block;
            for (c, outs) in outs.chunks_mut(CHUNK).enumerate() {
                let off = c * CHUNK;
                // (Rays are padded to whole chunks, so this always finds them.)
                let Some(rays) = rays.chunk(start + off) else {
                    break;
                };
                // Pass 1 (branch-free, vectorisable): geometry of every pixel in the chunk.
                geo.compute(rays, canvas, &ctx);
                // Pass 2: gather the materials (scalar), then colour (vectorisable).
                sh.gather(&geo, &mats);
                sh.colour(&geo, &cctx, outs);
                // Every fifth pixel of the image (block offsets are multiples of 5).
                for i in (off.div_ceil(5) * 5..off + outs.len()).step_by(5) {
                    let k = (i - off).min(CHUNK - 1);
                    if let Some(m) = meter.get_mut(i / 5) {
                        let p = outs[k];
                        *m = p[0].max(p[1]).max(p[2]);
                    }
                }
            }
        };
        match frame {
            None => {
                let work = |(b, (outs, meter)): (usize, (&mut [[f32; 3]], &mut [f32]))| {
                    shade_block(b, outs, meter);
                };
                if self.parallel {
                    self.output
                        .data
                        .par_chunks_mut(block)
                        .zip(self.meter.par_chunks_mut(block / 5))
                        .enumerate()
                        .for_each(work);
                } else {
                    self.output
                        .data
                        .chunks_mut(block)
                        .zip(self.meter.chunks_mut(block / 5))
                        .enumerate()
                        .for_each(work);
                }
            }
            Some((seed, img)) => {
                // Each block is encoded while it is in cache, from a block-sized buffer: the
                // linear image never goes through memory.
                let noise = self.sensor_noise();
                let srgb = &self.srgb;
                // (The buffer is allocated once per thread and frame, not per block.)
                let work =
                    |outs: &mut Vec<[f32; 3]>,
                     (b, (dst, meter)): (usize, (&mut [u8], &mut [f32]))| {
                        let outs = &mut outs[..dst.len() / 3];
                        shade_block(b, outs, meter);
                        let rows = outs.as_flattened().chunks(3 * w).zip(dst.chunks_mut(3 * w));
                        for (r, (src, dst)) in rows.enumerate() {
                            let row = (b * block / w + r) as u64;
                            noise.encode_row(NoiseRng::new(seed, row), src, dst, srgb);
                        }
                    };
                let buffer = || vec![[0.0f32; 3]; block];
                if self.parallel {
                    img.par_chunks_mut(3 * block)
                        .zip(self.meter.par_chunks_mut(block / 5))
                        .enumerate()
                        .for_each_init(buffer, work);
                } else {
                    let mut outs = buffer();
                    img.chunks_mut(3 * block)
                        .zip(self.meter.chunks_mut(block / 5))
                        .enumerate()
                        .for_each(|item| work(&mut outs, item));
                }
            }
        }
    }
}

/// Greatest common divisor (Euclid).
fn gcd(a: usize, b: usize) -> usize {
    if b == 0 {
        a
    } else {
        gcd(b, a % b)
    }
}
