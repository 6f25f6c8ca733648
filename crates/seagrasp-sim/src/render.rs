//! The end-effector camera's renderer: a depth-buffered triangle rasteriser with underwater
//! image formation.
//!
//! Written by hand because no maintained Rust crate does CPU rasterisation with the per-pixel
//! quantities the water model needs (range, normal, world position) without a GPU; it is a
//! few hundred lines and renders a 640 × 480 frame of the default scene in a few milliseconds.
//!
//! Pipeline per frame:
//! 1. Rasterise every triangle (near-plane clipped) into an *ideal pinhole canvas* with the
//!    camera's focal lengths, large enough to cover the distorted image: depth test into a
//!    *visibility buffer* (the nearest triangle per canvas pixel).
//! 2. For each output pixel, through a precomputed map (its undistorted ray → nearest canvas
//!    pixel), so a scene point lands exactly where
//!    [`CameraModel::project`](seagrasp_geometry::CameraModel::project) puts it: evaluate the
//!    visible triangle's planes there (1/z, perspective-correct normal, material), then shade:
//!    Lambert + Blinn–Phong from the lamp (inverse-square fall-off, `cos^m` beam, attenuation
//!    `exp(−β^D d)` from lamp to surface), hemispherical ambient light attenuated by the water
//!    above the surface, then the Akkaynak–Treibitz model ([`crate::water`]) along the line of
//!    sight.
//! 3. Optional Gaussian blur, then shot + read noise (seeded), sRGB encoding to 8 bits (without
//!    blur, block by block as the pixels are shaded).
//!
//! Speed: the per-pixel loops work on fixed-size structure-of-arrays chunks, branch-free, so
//! the compiler vectorises them (SSE2 at the x86-64 baseline; the same code compiled for AVX2
//! where the CPU has it, bit-identical, see `dispatch`). Exponentials and specular powers are
//! polynomial approximations (relative error < 1e-6 over the pool's ranges, < 3e-6 for the
//! powers; see `exp_approx`, `ln_approx`), the noise deviates are standardised sums of four
//! random bytes (variance exactly 1, support ±3.45σ; see `unit_noise`).

use crate::camera::CameraConfig;
use crate::mesh::TriMesh;
use crate::scene::{Material, Scene};
use crate::SimError;
use image::RgbImage;
use nalgebra::{Isometry3, Point3, Vector3};
use rayon::prelude::*;
use seagrasp_geometry::Pose;

/// Near clipping distance, metres.
const NEAR_M: f32 = 0.005;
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

#[derive(Debug, Clone, Copy, PartialEq)]
struct Canvas {
    w: usize,
    h: usize,
    fx: f32,
    fy: f32,
    cx: f32,
    cy: f32,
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
    /// Its planes' coefficients (see [`ScreenTri::plane`]): `coef[plane][coefficient][pixel]`
    /// (filled only for chunks that see more than one triangle).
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

/// The rasterised canvas as shading reads it: a visibility buffer. Each canvas pixel holds the
/// index of the nearest triangle ([`MISS`] where nothing was hit); shading evaluates that
/// triangle's planes at the pixel, which gives exactly the values the rasteriser compared and
/// would have stored (same operations in the same order), from 4 bytes per pixel instead of
/// the 18 of 1/z, normal and material.
#[derive(Clone, Copy)]
struct CanvasView<'a> {
    /// Canvas width, pixels.
    w: usize,
    /// Nearest triangle per canvas pixel, then the sentinel pixel (always [`MISS`]).
    tri: &'a [u32],
    tris: &'a [ScreenTri],
}

/// The visibility buffer's value where no triangle was hit.
const MISS: u32 = u32::MAX;

/// One full chunk of output pixels' lines of sight (see [`Rays`]).
#[derive(Clone, Copy)]
struct RayChunk<'a> {
    x: &'a [f32; CHUNK],
    y: &'a [f32; CHUNK],
    len: &'a [f32; CHUNK],
    canvas_uv: &'a [u32; CHUNK],
}

impl ChunkGeometry {
    /// Geometry of the chunk of output pixels `rays`.
    fn compute(&mut self, rays: RayChunk<'_>, canvas: CanvasView<'_>, c: &ShadeContext) {
        #[cfg(target_arch = "x86_64")]
        if dispatch::avx2() {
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
        if dispatch::avx2() {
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

/// Run-time selection of a wider instruction set for the hot vectorised loops. The portable
/// build targets x86-64's baseline (SSE2, 4 lanes); where the CPU has AVX2 the same Rust code,
/// compiled with `#[target_feature(enable = "avx2")]`, runs 8 lanes wide. Rust never contracts
/// `a * b + c` into a fused multiply-add and FMA is not enabled, so both builds perform the same
/// IEEE operations in the same order: frames are bit-identical either way (test
/// `avx2_and_portable_paths_render_identical_frames`).
mod dispatch {
    #[cfg(test)]
    thread_local! {
        /// Tests force the portable path on their thread to compare it with the AVX2 one.
        pub(super) static FORCE_PORTABLE: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
    }

    /// Whether to take the AVX2 paths.
    #[cfg(target_arch = "x86_64")]
    #[inline]
    pub(super) fn avx2() -> bool {
        #[cfg(test)]
        if FORCE_PORTABLE.with(std::cell::Cell::get) {
            return false;
        }
        std::is_x86_feature_detected!("avx2")
    }
}

/// `eˣ` for `x` ≤ 88, flushed to 0 below −80 (absolute error < e⁻⁸⁰ ≈ 1.8e-35 there; it keeps
/// subnormal numbers, which are slow, out of the products that use it), branch-free and
/// without a libm call so that it vectorises: `eˣ = 2ⁿ 2ᶠ` with `t = x log₂e`, `n = round(t)`,
/// `f = t − n` ∈ [−½, ½], and a degree-5 minimax polynomial for `2ᶠ` (relative error 2.3e-7 in
/// `f32` arithmetic; coefficients fitted for this function). Rounding `t` adds up to
/// |t| · 2⁻²⁴ ln 2 relative: the total stays below 1e-6 for |x| ≤ 10 (every range the pool
/// produces) and below 6e-6 down to −80 (unit test `exp_approx_matches_exp`). The 1 mm range
/// look-up table it replaces was off by up to β · 0.5 mm (≈ 1e-4 relative).
#[inline]
fn exp_approx(x: f32) -> f32 {
    // 1.5 · 2²³: adding it rounds to the nearest integer and leaves it in the low mantissa bits.
    const MAGIC: f32 = 12_582_912.0;
    let keep = if x >= -80.0 { 1.0 } else { 0.0 };
    let t = x.clamp(-80.0, 88.0) * std::f32::consts::LOG2_E;
    let tm = t + MAGIC;
    let n = tm - MAGIC;
    let ni = tm.to_bits() as i32 - MAGIC.to_bits() as i32;
    let f = t - n;
    let p = ((((1.327_647_1e-3 * f + 9.675_542e-3) * f + 5.550_713e-2) * f + 2.402_212e-1) * f
        + 6.931_469_4e-1)
        * f
        + 1.000_000_1;
    p * f32::from_bits(((ni + 127) << 23) as u32) * keep
}

/// `ln x` for finite `x` > 0 (values below 1e-30, zero included, are taken as 1e-30), branch-free
/// and without a libm call: `x = m 2ᵉ` with `m` ∈ [√½, √2), `ln m = 2 atanh u`,
/// `u = (m − 1)/(m + 1)`, |u| ≤ 0.172, by its series to `u⁹` (truncation < 1e-9). Error
/// ≤ 1.2e-7 (absolute where |ln x| ≤ 1, relative beyond), and the specular powers
/// `x^s = exp(s ln x)` built from it have relative error ≤ 3e-6 wherever `x^s` ≥ 1e-6, for
/// the scene shininesses 1, 30 and 60 (unit test `ln_approx_matches_ln_and_gives_accurate_powers`).
#[inline]
fn ln_approx(x: f32) -> f32 {
    let bits = x.max(1e-30).to_bits();
    let e = (bits >> 23) as i32 - 127;
    let m = f32::from_bits((bits & 0x007f_ffff) | 0x3f80_0000);
    let big = m > std::f32::consts::SQRT_2;
    let m = if big { 0.5 * m } else { m };
    let e = if big { e + 1 } else { e };
    let u = (m - 1.0) / (m + 1.0);
    let u2 = u * u;
    let s = (((u2 * (1.0 / 9.0) + 1.0 / 7.0) * u2 + 1.0 / 5.0) * u2 + 1.0 / 3.0) * u2 + 1.0;
    2.0 * u * s + e as f32 * std::f32::consts::LN_2
}

/// `floor(x)` as an integer for |x| < 2²², branch-free and vectorisable (x86-64's baseline
/// has no SSE4.1 `roundps`, `f32::floor` is a libm call there, and `as i32` saturates, which
/// does not vectorise): adding 1.5 · 2²³ rounds to the nearest integer and leaves it in the
/// low mantissa bits; one is subtracted where that rounded up.
#[inline]
fn floor_i32(x: f32) -> i32 {
    const MAGIC: f32 = 12_582_912.0;
    let t = x + MAGIC;
    let rounded = t - MAGIC;
    (t.to_bits() as i32 - MAGIC.to_bits() as i32) - i32::from(rounded > x)
}

#[derive(Clone, Copy)]
struct Vert {
    p: [f32; 3],
    n: [f32; 3],
}

/// One band of canvas rows: depth and visibility slices.
struct CanvasBand<'a> {
    /// 1/z.
    depth: &'a mut [f32],
    /// Index of the nearest triangle.
    tri: &'a mut [u32],
}

/// A triangle set up for rasterisation: the three edge functions (each equal to one
/// barycentric coordinate), the planes of 1/z and of the perspective-weighted normal over the
/// canvas, material id and its pixel bounds.
#[derive(Debug, Clone, Copy)]
struct ScreenTri {
    e: [[f32; 3]; 3],
    /// `1/z`, then the three components of `Σᵢ bᵢ n_i / z_i` (the normal interpolated
    /// perspective-correctly, up to the factor `z` that normalisation removes), each an affine
    /// function `A x + B y + C` of the canvas position: the barycentrics `bᵢ` are, and so are
    /// these sums of them. Evaluating planes needs no division per pixel.
    plane: [[f32; 3]; 4],
    id: u16,
    /// `[min x, max x, min y, max y]` of covered pixel centres, clamped to the canvas.
    bounds: [f32; 4],
}

impl ScreenTri {
    /// Rasterises the rows `y0..y1` of this triangle into a band of the canvas whose first row
    /// is `y0` (depth test, perspective-correct normal, material id).
    fn raster(&self, index: u32, w: usize, y0: usize, y1: usize, band: &mut CanvasBand<'_>) {
        #[cfg(target_arch = "x86_64")]
        if dispatch::avx2() {
            // SAFETY: the CPU supports AVX2 (checked at run time just above).
            unsafe { self.raster_avx2(index, w, y0, y1, band) };
            return;
        }
        self.raster_impl(index, w, y0, y1, band);
    }

    /// [`ScreenTri::raster`] compiled for AVX2 (bit-identical: no FMA).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn raster_avx2(&self, index: u32, w: usize, y0: usize, y1: usize, band: &mut CanvasBand<'_>) {
        self.raster_impl(index, w, y0, y1, band);
    }

    #[inline(always)]
    fn raster_impl(&self, index: u32, w: usize, y0: usize, y1: usize, band: &mut CanvasBand<'_>) {
        let [minx, maxx, miny, maxy] = self.bounds;
        let ya = (miny as usize).max(y0);
        let yb = (maxy as usize + 1).min(y1);
        let [e0, e1, e2] = self.e;
        let plane = self.plane;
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
            let base = plane[0][1] * fy + plane[0][2];
            let row = (y - y0) * w;
            let span = row + x0..row + x1 + 1;
            let fragments = band.depth[span.clone()].iter_mut().zip(&mut band.tri[span]);
            // Branch-free (selects), so it vectorises.
            for (i, (d, t)) in fragments.enumerate() {
                let fx = (x0 + i) as i32 as f32;
                let iz = plane[0][0] * fx + base;
                // Larger 1/z is nearer.
                let nearer = iz > *d;
                *d = if nearer { iz } else { *d };
                *t = if nearer { index } else { *t };
            }
        }
    }
}

/// Every output pixel's line of sight, structure-of-arrays: undistorted normalised coordinates
/// `(x, y)` (the ray is `(x, y, 1)` in the optical frame), `√(1 + x² + y²)`, and the nearest
/// canvas pixel `(u, v)` packed as `u | v << 16` (the canvas's sentinel pixel `(0, h)`, never
/// drawn into, outside the distortion model's valid field). Padded with such misses to a whole number of [`CHUNK`]s, so shading only
/// ever sees full chunks.
#[derive(Debug, Clone, Default, PartialEq)]
struct Rays {
    x: Vec<f32>,
    y: Vec<f32>,
    len: Vec<f32>,
    canvas_uv: Vec<u32>,
}

impl Rays {
    /// Appends one ray.
    fn push(&mut self, x: f32, y: f32, len: f32, canvas_uv: u32) {
        self.x.push(x);
        self.y.push(y);
        self.len.push(len);
        self.canvas_uv.push(canvas_uv);
    }

    /// The full chunk of rays starting at pixel `start` (`None` past the end).
    fn chunk(&self, start: usize) -> Option<RayChunk<'_>> {
        let end = start.checked_add(CHUNK)?;
        Some(RayChunk {
            x: self.x.get(start..end)?.try_into().ok()?,
            y: self.y.get(start..end)?.try_into().ok()?,
            len: self.len.get(start..end)?.try_into().ok()?,
            canvas_uv: self.canvas_uv.get(start..end)?.try_into().ok()?,
        })
    }
}

/// Renders camera frames of a [`Scene`]. Holds its buffers, so one renderer per camera and
/// thread renders without allocating.
#[derive(Debug, Clone)]
pub struct Renderer {
    config: CameraConfig,
    canvas: Canvas,
    /// For each output pixel: its undistorted ray and the canvas pixel it samples.
    rays: Rays,
    /// Canvas inverse depth 1/z (0 where nothing was hit), then one sentinel pixel (always 0:
    /// rasterisation covers only the canvas before it).
    depth: Vec<f32>,
    /// Visibility buffer: index into `tris` of the nearest triangle ([`MISS`] where nothing was
    /// hit), then the sentinel pixel (always [`MISS`]).
    tri: Vec<u32>,
    output: LinearImage,
    /// 12-bit linear value → 8-bit sRGB.
    srgb: Box<[u8; 4096]>,
    scratch: Vec<[f32; 3]>,
    /// Brightest channel of every fifth pixel of the last linear render, for the automatic
    /// exposure (filled while shading, where the pixels are in cache).
    meter: Vec<f32>,
    tris: Vec<ScreenTri>,
    pts: Vec<[f32; 3]>,
    nrm: Vec<[f32; 3]>,
    unit_sphere: TriMesh,
    parallel: bool,
}

fn to_f32(v: [f64; 3]) -> [f32; 3] {
    v.map(|x| x as f32)
}

/// The canvas and the per-pixel ray tables of a camera model, computed once per process and
/// model: building them undistorts every pixel (tens of milliseconds for 640 × 480), and
/// experiments build a renderer per trial with the same camera. A memo of the pure function
/// [`compute_ray_tables`]: the same tables whether they come from the memo or not.
fn ray_tables(model: &seagrasp_geometry::CameraModel) -> Result<(Canvas, Rays), SimError> {
    type Memo = Vec<(seagrasp_geometry::CameraModel, Canvas, Rays)>;
    static MEMO: std::sync::Mutex<Memo> = std::sync::Mutex::new(Vec::new());
    if let Ok(memo) = MEMO.lock() {
        if let Some((_, canvas, rays)) = memo.iter().find(|(m, _, _)| m == model) {
            return Ok((*canvas, rays.clone()));
        }
    }
    let (canvas, rays) = compute_ray_tables(model)?;
    if let Ok(mut memo) = MEMO.lock() {
        // A few cameras at most per process (the arm's, a calibration camera).
        if memo.len() >= 4 {
            memo.remove(0);
        }
        memo.push((*model, canvas, rays.clone()));
    }
    Ok((canvas, rays))
}

/// The canvas covering a camera model's distorted field of view and each output pixel's
/// undistorted ray and canvas pixel (for [`Renderer::new`]).
fn compute_ray_tables(model: &seagrasp_geometry::CameraModel) -> Result<(Canvas, Rays), SimError> {
    let k = model.intrinsics;
    let (w, h) = (k.width_px as usize, k.height_px as usize);
    // Undistorted normalised coordinates of every output pixel.
    let mut und = Vec::with_capacity(w * h);
    let (mut xmin, mut xmax, mut ymin, mut ymax) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
    for v in 0..h {
        for u in 0..w {
            let (xd, yd) =
                model.pixel_to_normalized(&seagrasp_geometry::Point2::new(u as f64, v as f64));
            let r = model.distortion.undistort(xd, yd).ok();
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
    if canvas.w > 0xffff || canvas.h >= 0xffff {
        return Err(SimError::InvalidParameter {
            name: "camera.model.intrinsics".into(),
            value: format!("{} × {} canvas pixels", canvas.w, canvas.h),
            reason: "the renderer's canvas is limited to 65535 × 65534 pixels".into(),
        });
    }
    let sentinel = (canvas.h as u32) << 16;
    let mut rays = Rays::default();
    for r in und {
        match r {
            Some((x, y)) => {
                let cu = (x * k.fx_px + f64::from(canvas.cx)).round();
                let cv = (y * k.fy_px + f64::from(canvas.cy)).round();
                let inside =
                    cu >= 0.0 && cv >= 0.0 && (cu as usize) < canvas.w && (cv as usize) < canvas.h;
                rays.push(
                    x as f32,
                    y as f32,
                    (1.0 + x * x + y * y).sqrt() as f32,
                    if inside {
                        cu as u32 | (cv as u32) << 16
                    } else {
                        sentinel
                    },
                );
            }
            None => rays.push(0.0, 0.0, 1.0, sentinel),
        }
    }
    while rays.x.len() % CHUNK != 0 {
        rays.push(0.0, 0.0, 1.0, sentinel);
    }
    Ok((canvas, rays))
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
        let (canvas, rays) = ray_tables(&config.model)?;
        let n = canvas.w * canvas.h;
        let srgb = Box::new(std::array::from_fn(|i| {
            let l = i as f64 / 4095.0;
            let s = if l <= 0.003_130_8 {
                12.92 * l
            } else {
                1.055 * l.powf(1.0 / 2.4) - 0.055
            };
            (s * 255.0).round().clamp(0.0, 255.0) as u8
        }));
        Ok(Self {
            config,
            canvas,
            rays,
            depth: vec![0.0; n + 1],
            tri: vec![MISS; n + 1],
            output: LinearImage {
                width: k.width_px,
                height: k.height_px,
                data: vec![[0.0; 3]; w * h],
            },
            srgb,
            scratch: Vec::new(),
            meter: Vec::new(),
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
    fn meter_from_output(&mut self) {
        self.meter.clear();
        let samples = self.output.data.iter().step_by(5);
        self.meter.extend(samples.map(|p| p[0].max(p[1]).max(p[2])));
    }

    /// Renders the noise-free linear radiance image seen from `world_from_optical`.
    pub fn render_linear(&mut self, scene: &Scene, world_from_optical: &Pose) -> &LinearImage {
        self.rasterize(scene, world_from_optical);
        self.shade(scene, world_from_optical, None);
        if self.config.blur_sigma_px > 0.0 {
            self.blur();
            self.meter_from_output();
        }
        &self.output
    }

    /// Renders a full 8-bit sRGB frame with sensor noise drawn from `seed`: the frame
    /// [`Renderer::render_linear`] followed by noise and encoding gives, bit for bit. Without
    /// blur the linear image is encoded block by block as it is shaded and not kept (the
    /// renderer's linear image is then the one of the last [`Renderer::render_linear`]).
    pub fn render(&mut self, scene: &Scene, world_from_optical: &Pose, seed: u64) -> RgbImage {
        if self.config.blur_sigma_px > 0.0 {
            self.render_linear(scene, world_from_optical);
            return self.encode(seed);
        }
        self.rasterize(scene, world_from_optical);
        let mut img = RgbImage::new(self.output.width, self.output.height);
        self.shade(scene, world_from_optical, Some((seed, &mut img)));
        img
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
        let iz = self.depth[v as usize * c.w + u as usize];
        (iz > 0.0).then(|| 1.0 / f64::from(iz))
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
        let band_len = band_rows * w;
        // The canvas without its sentinel pixel.
        let n = w * self.canvas.h;
        let bands = self.depth[..n]
            .chunks_mut(band_len)
            .zip(self.tri[..n].chunks_mut(band_len))
            .map(|(depth, tri)| CanvasBand { depth, tri })
            .enumerate();
        let work = |(b, mut band): (usize, CanvasBand<'_>)| {
            band.depth.fill(0.0);
            band.tri.fill(MISS);
            let y0 = b * band_rows;
            let y1 = y0 + band.depth.len() / w;
            // (Fewer than 2³² triangles: each takes far more than a byte of memory.)
            for (i, t) in tris.iter().enumerate() {
                t.raster(i as u32, w, y0, y1, &mut band);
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
        let e = [edge(1, 2), edge(2, 0), edge(0, 1)];
        // Σᵢ wᵢ eᵢ for per-vertex weights w: an affine function's coefficients.
        let plane_of = |w: [f32; 3]| -> [f32; 3] {
            std::array::from_fn(|j| w[0] * e[0][j] + w[1] * e[1][j] + w[2] * e[2][j])
        };
        let iz = [s[0][2], s[1][2], s[2][2]];
        let weighted = |c: usize| plane_of([0, 1, 2].map(|i| iz[i] * v[i].n[c]));
        self.tris.push(ScreenTri {
            e,
            plane: [plane_of(iz), weighted(0), weighted(1), weighted(2)],
            id,
            bounds: [minx, maxx, miny, maxy],
        });
    }

    /// Shades every output pixel into the linear image (`frame` = `None`), or, with
    /// `frame` = `Some((seed, image))`, straight into the 8-bit `image` (sensor noise from
    /// `seed`, as [`Renderer::encode`] would add it), block by block, leaving the linear image
    /// as it was. Fills `meter` either way.
    fn shade(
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

    /// The sensor's noise parameters.
    fn sensor_noise(&self) -> SensorNoise {
        let read2 = (self.config.read_noise * self.config.read_noise) as f32;
        let shot = self.config.shot_noise as f32;
        SensorNoise {
            read2,
            shot,
            noisy: read2 > 0.0 || shot > 0.0,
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
struct SensorNoise {
    read2: f32,
    shot: f32,
    /// Whether either is non-zero.
    noisy: bool,
}

impl SensorNoise {
    /// Adds noise to one row of linear values, quantises them to 12 bits and encodes them as
    /// 8-bit sRGB through the `srgb` table (4096 entries).
    fn encode_row(&self, rng: NoiseRng, src: &[f32], dst: &mut [u8], srgb: &[u8; 4096]) {
        #[cfg(target_arch = "x86_64")]
        if dispatch::avx2() {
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
struct NoiseRng {
    s: [[u32; NOISE_LANES]; 4],
}

impl NoiseRng {
    /// Generators for one image row of the frame `seed`, each lane seeded by SplitMix64 from
    /// the seed, the row and the lane (never all-zero: SplitMix64 outputs are a bijection of
    /// distinct inputs, and a zero pair is replaced).
    fn new(seed: u64, row: u64) -> Self {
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

/// Greatest common divisor (Euclid).
fn gcd(a: usize, b: usize) -> usize {
    if b == 0 {
        a
    } else {
        gcd(b, a % b)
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

    /// The memo hands out exactly what computing the tables gives, for the first and any
    /// later renderer of a camera.
    #[test]
    fn memoised_ray_tables_equal_computed_ones() {
        let model = CameraConfig::default().model;
        let fresh = compute_ray_tables(&model).expect("tables");
        for _ in 0..2 {
            let (canvas, rays) = ray_tables(&model).expect("tables");
            assert_eq!(canvas, fresh.0);
            assert_eq!(rays, fresh.1);
        }
    }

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

    #[test]
    fn avx2_and_portable_paths_render_identical_frames() {
        // On a CPU without AVX2 both renders take the portable path (and trivially agree).
        let scene = Scene::builtin("pool-both").unwrap();
        let pose = Isometry3::new(Vector3::new(0.2, 0.05, 0.35), Vector3::new(0.3, 1.7, 0.2));
        let mut r = Renderer::new(scene.camera).unwrap();
        let render = |r: &mut Renderer| {
            let linear: Vec<u32> = r
                .render_linear(&scene, &pose)
                .data
                .as_flattened()
                .iter()
                .map(|x| x.to_bits())
                .collect();
            (linear, r.encode(11), r.render(&scene, &pose, 11))
        };
        let wide = render(&mut r);
        dispatch::FORCE_PORTABLE.with(|f| f.set(true));
        let portable = render(&mut r);
        dispatch::FORCE_PORTABLE.with(|f| f.set(false));
        assert!(wide.0 == portable.0, "linear images differ");
        assert!(wide.1 == portable.1, "encoded frames differ");
        assert!(wide.2 == portable.2, "rendered frames differ");
    }

    #[test]
    fn render_encodes_exactly_what_render_linear_shades() {
        // `render` shades and encodes block by block; `render_linear` + `encode` go through
        // the whole linear image. Same frames and same meter, serial and parallel, for the
        // default camera and for an odd size (blocks and rows not multiples of the chunk, rays
        // padded), with and without blur; the linear image is left as `render_linear` made it.
        let scene = Scene::builtin("pool-both").unwrap();
        let pose = Isometry3::new(Vector3::new(0.2, 0.05, 0.35), Vector3::new(0.3, 1.7, 0.2));
        let mut odd = scene.camera;
        let k = &mut odd.model.intrinsics;
        (k.width_px, k.height_px, k.cx_px, k.cy_px) = (333, 251, 165.3, 124.8);
        for camera in [scene.camera, odd] {
            for blur in [0.0, 0.8] {
                for parallel in [false, true] {
                    let mut camera = camera;
                    camera.blur_sigma_px = blur;
                    let mut r = Renderer::new(camera).unwrap();
                    r.set_parallel(parallel);
                    let linear = r.render_linear(&scene, &pose).clone();
                    let meter = r.meter.clone();
                    let expected = r.encode(7);
                    let what = format!(
                        "{} px wide, blur {blur}, parallel {parallel}",
                        camera.model.intrinsics.width_px
                    );
                    assert!(
                        r.render(&scene, &pose, 7) == expected,
                        "{what}: frames differ"
                    );
                    assert!(r.meter == meter, "{what}: meters differ");
                    assert!(r.output == linear, "{what}: linear image changed");
                }
            }
        }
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
    fn floor_i32_matches_floor() {
        for x in [
            -2.5f32,
            -2.0,
            -0.1,
            -0.0,
            0.0,
            0.3,
            0.5,
            1.5,
            1.0,
            7.9,
            -1e6 - 0.5,
            4e6,
        ] {
            assert_eq!(floor_i32(x), x.floor() as i32, "{x}");
        }
    }

    #[test]
    fn exp_approx_matches_exp() {
        // Over every argument the shading uses (−β r ≤ 0; down to the flush at −80) and a bit
        // above zero, against f64 `exp`.
        let (mut worst_pool, mut worst) = (0.0f64, 0.0f64);
        let n = 400_000;
        for i in 0..=n {
            let x = -80.0 + 83.0 * f64::from(i) / f64::from(n);
            let x32 = x as f32;
            let exact = f64::from(x32).exp();
            let rel = (f64::from(exp_approx(x32)) / exact - 1.0).abs();
            worst = worst.max(rel);
            if x32.abs() <= 10.0 {
                worst_pool = worst_pool.max(rel);
            }
        }
        eprintln!("exp_approx: max relative error {worst_pool:e} (|x| ≤ 10), {worst:e} (all)");
        assert!(worst_pool < 1e-6, "max relative error {worst_pool:e}");
        assert!(worst < 6e-6, "max relative error {worst:e}");
        assert!((exp_approx(0.0) - 1.0).abs() < 2e-7);
        // Below −80: flushed to zero.
        assert_eq!(exp_approx(-80.5), 0.0);
        assert_eq!(exp_approx(f32::NEG_INFINITY), 0.0);
    }

    #[test]
    fn ln_approx_matches_ln_and_gives_accurate_powers() {
        let mut worst = 0.0f64;
        let n = 200_000;
        for i in 1..=n {
            // 1e-6 … 1 (the range of n·h), log-spaced.
            let x = (10f64.powf(-6.0 * f64::from(i) / f64::from(n))) as f32;
            // Absolute error near 1, relative error further out.
            let exact = f64::from(x).ln();
            let err = (f64::from(ln_approx(x)) - exact).abs() / exact.abs().max(1.0);
            worst = worst.max(err);
        }
        eprintln!("ln_approx: max error {worst:e}");
        assert!(
            worst < 2e-7,
            "max error (absolute, relative beyond |ln x| = 1) {worst:e}"
        );
        assert_eq!(ln_approx(1.0), 0.0);
        assert!(ln_approx(0.0) < -69.0);
        assert_eq!(exp_approx(30.0 * ln_approx(0.0)), 0.0);
        // Specular powers as the shading evaluates them, for the shininesses of the scene
        // materials, where the lobe is not negligible (x^s ≥ 1e-6).
        for s in [1.0f32, 30.0, 60.0] {
            let mut worst = 0.0f64;
            for i in 0..=n {
                let x = (f64::from(i) / f64::from(n)) as f32;
                let exact = f64::from(x).powf(f64::from(s));
                if exact >= 1e-6 {
                    let approx = f64::from(exp_approx(s * ln_approx(x)));
                    worst = worst.max((approx / exact - 1.0).abs());
                }
            }
            eprintln!("x^{s}: max relative error {worst:e}");
            assert!(worst < 1e-5, "shininess {s}: max relative error {worst:e}");
        }
    }
}
