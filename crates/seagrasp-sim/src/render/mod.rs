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
//! where the CPU has it, bit-identical, see [`seagrasp_geometry::simd`]). Exponentials and
//! specular powers are polynomial approximations (relative error < 1e-6 over the pool's
//! ranges, < 3e-6 for the powers; see `fastmath`), the noise deviates are standardised sums of
//! four random bytes (variance exactly 1, support ±3.45σ; see `noise`).
//!
//! One file per stage: `rays` (the per-pixel ray tables and their memo), `raster` (clipping,
//! triangle set-up, the rasteriser and its visibility buffer), `shade` (geometry and colour of
//! chunks of pixels), `exposure` (metering), `noise` (blur, sensor noise and sRGB encoding) and
//! `fastmath` (branch-free `exp`, `ln`, `floor`); `visibility` reads the visibility buffer back
//! per output pixel (which object each pixel shows: ground truth for labelling).

mod exposure;
mod fastmath;
mod noise;
mod raster;
mod rays;
mod shade;
mod visibility;

use crate::camera::CameraConfig;
use crate::mesh::TriMesh;
use crate::scene::Scene;
use crate::SimError;
use image::RgbImage;
use raster::{ScreenTri, MISS};
use rays::{ray_tables, Rays};
use seagrasp_geometry::Pose;
pub use visibility::{PixelExtent, VisibilityMap, Visible};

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
    /// Number of scene objects in the last rasterised scene (for [`Renderer::visibility`]).
    last_objects: usize,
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
            last_objects: 0,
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
    use nalgebra::{Isometry3, Vector3};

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
        let portable = seagrasp_geometry::simd::with_portable(|| render(&mut r));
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
}
