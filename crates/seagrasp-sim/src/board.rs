//! Rendered chessboard calibration targets: a planar, printed board seen through a
//! [`CameraModel`] with lens distortion, supersampled (box filter over each pixel's area),
//! then blurred, unevenly lit and noisy, at seeded poses.
//!
//! The board frame has its origin at inner corner `(0, 0)`, x along the `cols` direction,
//! y along the `rows` direction and z into the board (away from a camera that sees its front).
//! Inner corner `(i, j)` is at `(i·s, j·s, 0)` for square size `s`. Square `(ix, iy)` covers
//! `[ix·s, (ix+1)·s) × [iy·s, (iy+1)·s)` for `ix ∈ −1..=cols−1`, `iy ∈ −1..=rows−1`, and is black
//! when `ix + iy` is even, so both squares on the diagonal of inner corner `(0, 0)` are black.
//! A white margin surrounds the squares.
//!
//! Rendering is analytic ray casting (each sub-sample's undistorted ray is intersected with the
//! board plane and the printed pattern is looked up exactly) because the triangle rasteriser
//! in [`crate::render`] shades flat materials, not printed textures; this also makes the
//! rendered corners exact to the supersampling, which is what a calibration test needs.

use crate::SimError;
use image::GrayImage;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use rayon::prelude::*;
use seagrasp_geometry::{CameraModel, Point2, Point3, Pose};
use serde::{Deserialize, Serialize};

/// A printed chessboard.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ChessboardTarget {
    /// Inner corners along the board's x axis.
    pub cols: u32,
    /// Inner corners along the board's y axis.
    pub rows: u32,
    /// Square side, metres.
    pub square_m: f64,
    /// White margin around the outer squares, metres.
    pub margin_m: f64,
}

impl ChessboardTarget {
    /// Checks sizes: at least 2 × 2 inner corners, positive finite square and non-negative margin.
    ///
    /// # Errors
    /// [`SimError::InvalidParameter`] naming the field.
    pub fn validate(&self) -> Result<(), SimError> {
        let bad = |name: &str, value: String, reason: &str| SimError::InvalidParameter {
            name: name.to_owned(),
            value,
            reason: reason.to_owned(),
        };
        if self.cols < 2 {
            return Err(bad("cols", self.cols.to_string(), "need ≥ 2 inner corners"));
        }
        if self.rows < 2 {
            return Err(bad("rows", self.rows.to_string(), "need ≥ 2 inner corners"));
        }
        if !(self.square_m.is_finite() && self.square_m > 0.0) {
            return Err(bad(
                "square_m",
                self.square_m.to_string(),
                "must be positive and finite",
            ));
        }
        if !(self.margin_m.is_finite() && self.margin_m >= 0.0) {
            return Err(bad(
                "margin_m",
                self.margin_m.to_string(),
                "must be ≥ 0 and finite",
            ));
        }
        Ok(())
    }

    /// The inner corners in the board frame, row-major (`j` outer, `i` inner).
    pub fn corners(&self) -> Vec<Point3> {
        let s = self.square_m;
        (0..self.rows)
            .flat_map(|j| {
                (0..self.cols).map(move |i| Point3::new(f64::from(i) * s, f64::from(j) * s, 0.0))
            })
            .collect()
    }

    /// The board's centre in the board frame.
    pub fn centre(&self) -> Point3 {
        Point3::new(
            f64::from(self.cols - 1) * self.square_m / 2.0,
            f64::from(self.rows - 1) * self.square_m / 2.0,
            0.0,
        )
    }

    /// Reflectance of the print at board coordinates `(x, y)` (metres): 0.04 (black), 0.85
    /// (white), or `None` off the board.
    pub fn reflectance(&self, x: f64, y: f64) -> Option<f32> {
        let s = self.square_m;
        let (lo_x, hi_x) = (-s - self.margin_m, f64::from(self.cols) * s + self.margin_m);
        let (lo_y, hi_y) = (-s - self.margin_m, f64::from(self.rows) * s + self.margin_m);
        if !(x >= lo_x && x < hi_x && y >= lo_y && y < hi_y) {
            return None;
        }
        let ix = (x / s).floor();
        let iy = (y / s).floor();
        let inside = ix >= -1.0
            && iy >= -1.0
            && ix <= f64::from(self.cols) - 1.0
            && iy <= f64::from(self.rows) - 1.0;
        if inside && (ix + iy).rem_euclid(2.0) == 0.0 {
            Some(0.04)
        } else {
            Some(0.85)
        }
    }
}

/// Image degradations of a rendered board.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BoardImaging {
    /// Sub-samples per pixel along each axis (box filter over the pixel area).
    pub supersample: u32,
    /// Gaussian blur σ, pixels (defocus).
    pub blur_sigma_px: f64,
    /// Peak-to-peak relative variation of the illumination across the image (a random linear
    /// gradient per view) plus vignetting of the same size at the corners.
    pub light_variation: f64,
    /// Mean exposure: a white square under mean light reads this fraction of full scale.
    pub exposure: f64,
    /// Read noise σ, fraction of full scale.
    pub read_noise: f64,
    /// Shot noise: σ² = shot_noise · signal.
    pub shot_noise: f64,
    /// Reflectance of the background around the board.
    pub background: f32,
}

impl Default for BoardImaging {
    fn default() -> Self {
        Self {
            supersample: 3,
            blur_sigma_px: 0.7,
            light_variation: 0.4,
            exposure: 0.9,
            read_noise: 0.006,
            shot_noise: 0.0004,
            background: 0.3,
        }
    }
}

/// Renders chessboards through one camera; the undistorted ray of every sub-sample is computed
/// once here and reused for every view.
#[derive(Debug, Clone)]
pub struct BoardRenderer {
    camera: CameraModel,
    imaging: BoardImaging,
    /// Per sub-sample: undistorted normalised `(x, y)`, or NaN where the model has no inverse.
    rays: Vec<[f32; 2]>,
}

impl BoardRenderer {
    /// Precomputes the rays of `camera` for `imaging.supersample²` sub-samples per pixel.
    ///
    /// # Errors
    /// [`SimError::InvalidParameter`] for an invalid camera or a supersampling outside 1..=8.
    pub fn new(camera: CameraModel, imaging: BoardImaging) -> Result<Self, SimError> {
        camera.validate()?;
        if !(1..=8).contains(&imaging.supersample) {
            return Err(SimError::InvalidParameter {
                name: "supersample".to_owned(),
                value: imaging.supersample.to_string(),
                reason: "must be in 1..=8".to_owned(),
            });
        }
        let (w, h) = (camera.intrinsics.width_px, camera.intrinsics.height_px);
        let s = imaging.supersample;
        let rays = (0..h * s)
            .into_par_iter()
            .flat_map_iter(|sv| {
                (0..w * s).map(move |su| {
                    let u = (f64::from(su) + 0.5) / f64::from(s) - 0.5;
                    let v = (f64::from(sv) + 0.5) / f64::from(s) - 0.5;
                    let (xd, yd) = camera.pixel_to_normalized(&Point2::new(u, v));
                    match camera.distortion.undistort(xd, yd) {
                        Ok((x, y)) => [x as f32, y as f32],
                        Err(_) => [f32::NAN, f32::NAN],
                    }
                })
            })
            .collect();
        Ok(Self {
            camera,
            imaging,
            rays,
        })
    }

    /// The camera.
    pub fn camera(&self) -> &CameraModel {
        &self.camera
    }

    /// Renders `board` at `camera_from_board` (maps board coordinates into the optical frame)
    /// as an 8-bit grey image; `seed` draws the light gradient and the noise.
    pub fn render(
        &self,
        board: &ChessboardTarget,
        camera_from_board: &Pose,
        seed: u64,
    ) -> GrayImage {
        let (w, h) = (
            self.camera.intrinsics.width_px as usize,
            self.camera.intrinsics.height_px as usize,
        );
        let s = self.imaging.supersample as usize;
        let inv = camera_from_board.inverse();
        let rot = inv.rotation.to_rotation_matrix();
        let r = rot.matrix();
        let o = inv.translation.vector;
        let bg = self.imaging.background;
        let mut radiance: Vec<f32> = (0..h)
            .into_par_iter()
            .flat_map_iter(|v| {
                (0..w).map(move |u| {
                    let mut acc = 0.0f32;
                    for sv in 0..s {
                        let row = (v * s + sv) * w * s;
                        for su in 0..s {
                            let [x, y] = self.rays[row + u * s + su];
                            if x.is_nan() {
                                acc += bg;
                                continue;
                            }
                            let (x, y) = (f64::from(x), f64::from(y));
                            // Ray direction (x, y, 1) into the board frame.
                            let d = r * nalgebra::Vector3::new(x, y, 1.0);
                            let lambda = if d.z.abs() > 1e-12 { -o.z / d.z } else { -1.0 };
                            let refl = if lambda > 0.0 {
                                board
                                    .reflectance(o.x + lambda * d.x, o.y + lambda * d.y)
                                    .unwrap_or(bg)
                            } else {
                                bg
                            };
                            acc += refl;
                        }
                    }
                    acc / (s * s) as f32
                })
            })
            .collect();
        if self.imaging.blur_sigma_px > 0.0 {
            radiance = gaussian_blur(&radiance, w, h, self.imaging.blur_sigma_px);
        }
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let lv = self.imaging.light_variation.max(0.0);
        let angle: f64 = rng.random_range(0.0..std::f64::consts::TAU);
        let (ga, gb) = (angle.cos(), angle.sin());
        let diag = ((w * w + h * h) as f64).sqrt();
        let read = Normal::new(0.0, self.imaging.read_noise.max(0.0)).ok();
        let mut img = GrayImage::new(w as u32, h as u32);
        for v in 0..h {
            for u in 0..w {
                let du = u as f64 - w as f64 / 2.0;
                let dv = v as f64 - h as f64 / 2.0;
                let gradient = 1.0 + lv * (ga * du + gb * dv) / diag;
                let r2 = (du * du + dv * dv) / (diag * diag / 4.0);
                let vignette = 1.0 - lv * 0.5 * r2;
                let signal =
                    f64::from(radiance[v * w + u]) * self.imaging.exposure * gradient * vignette;
                let shot = (self.imaging.shot_noise.max(0.0) * signal.max(0.0)).sqrt();
                let n = read.as_ref().map_or(0.0, |d| d.sample(&mut rng))
                    + shot * standard_normal(&mut rng);
                let value = ((signal + n).clamp(0.0, 1.0) * 255.0).round() as u8;
                img.put_pixel(u as u32, v as u32, image::Luma([value]));
            }
        }
        img
    }
}

fn standard_normal(rng: &mut ChaCha8Rng) -> f64 {
    rand_distr::StandardNormal.sample(rng)
}

/// Separable Gaussian blur with clamped edges.
fn gaussian_blur(src: &[f32], w: usize, h: usize, sigma: f64) -> Vec<f32> {
    let radius = (3.0 * sigma).ceil() as isize;
    let kernel: Vec<f32> = (-radius..=radius)
        .map(|i| (-(i * i) as f64 / (2.0 * sigma * sigma)).exp() as f32)
        .collect();
    let sum: f32 = kernel.iter().sum();
    let kernel: Vec<f32> = kernel.iter().map(|k| k / sum).collect();
    let mut tmp = vec![0.0f32; w * h];
    for v in 0..h {
        for u in 0..w {
            let mut acc = 0.0;
            for (k, kv) in kernel.iter().enumerate() {
                let uu = (u as isize + k as isize - radius).clamp(0, w as isize - 1) as usize;
                acc += kv * src[v * w + uu];
            }
            tmp[v * w + u] = acc;
        }
    }
    let mut out = vec![0.0f32; w * h];
    for v in 0..h {
        for u in 0..w {
            let mut acc = 0.0;
            for (k, kv) in kernel.iter().enumerate() {
                let vv = (v as isize + k as isize - radius).clamp(0, h as isize - 1) as usize;
                acc += kv * tmp[vv * w + u];
            }
            out[v * w + u] = acc;
        }
    }
    out
}

/// Draws a board pose that keeps every inner corner (plus a square of margin) inside the image
/// at least `border_px` from its edge: distance uniform in `range_m`, the board tilted up to
/// `max_tilt_rad` about a random in-plane axis, rotated about its normal up to ±30°, and
/// placed so its centre lands at a random image position. Tries up to 200 draws.
///
/// # Errors
/// [`SimError::InvalidParameter`] if no draw fits (board too large for the range).
pub fn random_board_pose(
    camera: &CameraModel,
    board: &ChessboardTarget,
    range_m: (f64, f64),
    max_tilt_rad: f64,
    border_px: f64,
    rng: &mut impl Rng,
) -> Result<Pose, SimError> {
    use nalgebra::{Translation3, UnitQuaternion, Vector3};
    let s = board.square_m;
    let outline = [
        Point3::new(-s, -s, 0.0),
        Point3::new(f64::from(board.cols) * s, -s, 0.0),
        Point3::new(-s, f64::from(board.rows) * s, 0.0),
        Point3::new(f64::from(board.cols) * s, f64::from(board.rows) * s, 0.0),
    ];
    let c = board.centre();
    for _ in 0..200 {
        let dist = rng.random_range(range_m.0..=range_m.1);
        let tilt = rng.random_range(0.0..=max_tilt_rad);
        let axis_angle: f64 = rng.random_range(0.0..std::f64::consts::TAU);
        let spin = rng.random_range(-0.5..0.5);
        let axis =
            nalgebra::Unit::new_normalize(Vector3::new(axis_angle.cos(), axis_angle.sin(), 0.0));
        let rot = UnitQuaternion::from_axis_angle(&axis, tilt)
            * UnitQuaternion::from_axis_angle(&Vector3::z_axis(), spin);
        // Centre direction: a random point of the image.
        let k = &camera.intrinsics;
        let u = rng.random_range(0.1..0.9) * f64::from(k.width_px);
        let v = rng.random_range(0.1..0.9) * f64::from(k.height_px);
        let Ok(dir) = camera.unproject(&Point2::new(u, v)) else {
            continue;
        };
        let centre_cam = dir.into_inner() * (dist / dir.z);
        let t = centre_cam - rot * c.coords;
        let pose = Pose::from_parts(Translation3::from(t), rot);
        let fits = outline.iter().all(|p| {
            camera.project(&(pose * p)).is_ok_and(|px| {
                px.x >= border_px
                    && px.y >= border_px
                    && px.x <= f64::from(k.width_px) - 1.0 - border_px
                    && px.y <= f64::from(k.height_px) - 1.0 - border_px
            })
        });
        if fits {
            return Ok(pose);
        }
    }
    Err(SimError::InvalidParameter {
        name: "range_m".to_owned(),
        value: format!("{range_m:?}"),
        reason: "no board pose within 200 draws keeps the whole board in the image".to_owned(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use seagrasp_geometry::{BrownConrady, PinholeIntrinsics};

    fn camera() -> CameraModel {
        CameraModel {
            intrinsics: PinholeIntrinsics {
                width_px: 160,
                height_px: 120,
                fx_px: 150.0,
                fy_px: 150.0,
                cx_px: 79.5,
                cy_px: 59.5,
            },
            distortion: BrownConrady {
                k1: -0.1,
                ..Default::default()
            },
        }
    }

    #[test]
    fn reflectance_pattern() {
        let b = ChessboardTarget {
            cols: 4,
            rows: 3,
            square_m: 0.1,
            margin_m: 0.05,
        };
        // Square (0, 0) is black, (1, 0) white, (-1, -1) black, margin white, outside None.
        assert_eq!(b.reflectance(0.05, 0.05), Some(0.04));
        assert_eq!(b.reflectance(0.15, 0.05), Some(0.85));
        assert_eq!(b.reflectance(-0.05, -0.05), Some(0.04));
        assert_eq!(b.reflectance(-0.12, 0.05), Some(0.85));
        assert_eq!(b.reflectance(-0.2, 0.05), None);
    }

    #[test]
    fn board_centre_projects_where_the_camera_model_says() {
        // A board seen frontally: the pixel at the projection of a black square's centre is dark,
        // that of a white square's centre bright (distortion included).
        let cam = camera();
        let b = ChessboardTarget {
            cols: 5,
            rows: 4,
            square_m: 0.04,
            margin_m: 0.02,
        };
        let r = BoardRenderer::new(
            cam,
            BoardImaging {
                read_noise: 0.0,
                shot_noise: 0.0,
                light_variation: 0.0,
                ..Default::default()
            },
        )
        .unwrap();
        let pose = Pose::translation(-0.08, -0.06, 0.5);
        let img = r.render(&b, &pose, 1);
        let at = |x: f64, y: f64| {
            let p = cam.project(&(pose * Point3::new(x, y, 0.0))).unwrap();
            img.get_pixel(p.x.round() as u32, p.y.round() as u32).0[0]
        };
        assert!(at(0.02, 0.02) < 40, "black square");
        assert!(at(0.06, 0.02) > 180, "white square");
        assert!(at(0.14, 0.06) < 40, "black square (3, 1)");
    }
}
