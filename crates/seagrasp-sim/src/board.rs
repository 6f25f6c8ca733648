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
use rand::rngs::SmallRng;
use rand::{Rng, SeedableRng};
use rand_distr::StandardNormal;
use rayon::prelude::*;
use seagrasp_geometry::{CameraModel, Point2, Point3, Pose};
use seagrasp_scanner::Scanner;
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

/// Renders chessboards through one camera.
#[derive(Debug, Clone)]
pub struct BoardRenderer {
    camera: CameraModel,
    imaging: BoardImaging,
}

impl BoardRenderer {
    /// A renderer for `camera` with `imaging.supersample²` sub-samples per pixel.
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
        Ok(Self { camera, imaging })
    }

    /// The pixel rectangle `(u0, v0, u1, v1)` (inclusive) outside which the board cannot
    /// appear: its outline sampled densely and projected, padded for blur; the whole image if
    /// any outline point is behind the camera.
    fn board_bounds(
        &self,
        board: &ChessboardTarget,
        pose: &Pose,
        port: Option<&Scanner>,
    ) -> (usize, usize, usize, usize) {
        let (w, h) = (
            self.camera.intrinsics.width_px as usize,
            self.camera.intrinsics.height_px as usize,
        );
        let s = board.square_m;
        let (x0, y0) = (-s - board.margin_m, -s - board.margin_m);
        let (x1, y1) = (
            f64::from(board.cols) * s + board.margin_m,
            f64::from(board.rows) * s + board.margin_m,
        );
        let (mut umin, mut vmin, mut umax, mut vmax) = (
            f64::INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NEG_INFINITY,
        );
        const N: usize = 64;
        for k in 0..=N {
            let f = k as f64 / N as f64;
            for p in [
                Point3::new(x0 + f * (x1 - x0), y0, 0.0),
                Point3::new(x0 + f * (x1 - x0), y1, 0.0),
                Point3::new(x0, y0 + f * (y1 - y0), 0.0),
                Point3::new(x1, y0 + f * (y1 - y0), 0.0),
            ] {
                let projected = match port {
                    Some(sc) => sc.project_water_point(&(pose * p)).ok(),
                    None => self.camera.project(&(pose * p)).ok(),
                };
                match projected {
                    Some(px) if px.x.is_finite() && px.y.is_finite() => {
                        umin = umin.min(px.x);
                        umax = umax.max(px.x);
                        vmin = vmin.min(px.y);
                        vmax = vmax.max(px.y);
                    }
                    _ => return (0, 0, w - 1, h - 1),
                }
            }
        }
        // A board reaching far outside the image may fold under strong distortion: render all.
        if umin < -(w as f64)
            || vmin < -(h as f64)
            || umax > 2.0 * w as f64
            || vmax > 2.0 * h as f64
        {
            return (0, 0, w - 1, h - 1);
        }
        let pad = 4.0 + 4.0 * self.imaging.blur_sigma_px;
        let clamp = |x: f64, hi: usize| (x.max(0.0) as usize).min(hi);
        (
            clamp((umin - pad).floor(), w - 1),
            clamp((vmin - pad).floor(), h - 1),
            clamp((umax + pad).ceil(), w - 1),
            clamp((vmax + pad).ceil(), h - 1),
        )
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
        self.render_impl(board, camera_from_board, seed, None)
    }

    /// As [`Self::render`] for a board **under water**, seen through the scanner's flat camera
    /// port (paper 2, §3.1 and §4.1.3): every sub-sample's ray is refracted on both port
    /// interfaces ([`Scanner::trace_camera_direction`]) before it meets the board.
    /// `camera_from_board` is in the scanner's optical frame `{C}`; the renderer's camera
    /// should be the scanner's.
    pub fn render_through_port(
        &self,
        board: &ChessboardTarget,
        camera_from_board: &Pose,
        seed: u64,
        scanner: &Scanner,
    ) -> GrayImage {
        self.render_impl(board, camera_from_board, seed, Some(scanner))
    }

    fn render_impl(
        &self,
        board: &ChessboardTarget,
        camera_from_board: &Pose,
        seed: u64,
        port: Option<&Scanner>,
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
        let (u0, v0, u1, v1) = self.board_bounds(board, camera_from_board, port);
        let cam = &self.camera;
        let mut radiance = vec![bg; w * h];
        radiance
            .par_chunks_mut(w)
            .enumerate()
            .filter(|(v, _)| (v0..=v1).contains(v))
            .for_each(|(v, row)| {
                for (u, out) in row.iter_mut().enumerate().take(u1 + 1).skip(u0) {
                    // Undistort the pixel centre by Newton's method, then reach the sub-samples
                    // through the inverse Jacobian of the distortion there: the sub-samples are
                    // within half a pixel, so the second-order error is ~k1·(0.5/f)² ≈ 1e-8 in
                    // normalised units (1e-5 px), and one Newton solve serves s² rays.
                    let (xd, yd) = cam.pixel_to_normalized(&Point2::new(u as f64, v as f64));
                    let Ok((xc, yc)) = cam.distortion.undistort(xd, yd) else {
                        continue;
                    };
                    let (_, [[a, b], [c, d]]) = cam.distortion.distort_with_jacobian(xc, yc);
                    let det = a * d - b * c;
                    if det.abs() < 1e-12 {
                        continue;
                    }
                    let (ia, ib, ic, id) = (d / det, -b / det, -c / det, a / det);
                    let mut acc = 0.0f32;
                    for sv in 0..s {
                        for su in 0..s {
                            let du = ((su as f64 + 0.5) / s as f64 - 0.5) / cam.intrinsics.fx_px;
                            let dv = ((sv as f64 + 0.5) / s as f64 - 0.5) / cam.intrinsics.fy_px;
                            let x = xc + ia * du + ib * dv;
                            let y = yc + ic * du + id * dv;
                            // Ray (x, y, 1) from the centre, or its refracted part in
                            // water, into the board frame.
                            let (o, d) = match port {
                                None => (o, r * nalgebra::Vector3::new(x, y, 1.0)),
                                Some(sc) => {
                                    let dir = nalgebra::Unit::new_normalize(
                                        nalgebra::Vector3::new(x, y, 1.0),
                                    );
                                    let Ok(path) = sc.trace_camera_direction(dir) else {
                                        acc += bg;
                                        continue;
                                    };
                                    let w = path.in_water();
                                    ((inv * w.origin).coords, r * w.direction.into_inner())
                                }
                            };
                            let lambda = if d.z.abs() > 1e-12 { -o.z / d.z } else { -1.0 };
                            acc += if lambda > 0.0 {
                                board
                                    .reflectance(o.x + lambda * d.x, o.y + lambda * d.y)
                                    .unwrap_or(bg)
                            } else {
                                bg
                            };
                        }
                    }
                    *out = acc / (s * s) as f32;
                }
            });
        if self.imaging.blur_sigma_px > 0.0 {
            // Outside the padded board rectangle the image is the constant background, which
            // blurring leaves unchanged.
            gaussian_blur(
                &mut radiance,
                w,
                (u0, v0, u1, v1),
                self.imaging.blur_sigma_px,
            );
        }
        let mut rng = SmallRng::seed_from_u64(seed);
        let lv = self.imaging.light_variation.max(0.0);
        let angle: f64 = rng.random_range(0.0..std::f64::consts::TAU);
        let (ga, gb) = (angle.cos(), angle.sin());
        let diag = ((w * w + h * h) as f64).sqrt();
        let read2 = self.imaging.read_noise.max(0.0).powi(2);
        let shot = self.imaging.shot_noise.max(0.0);
        let mut img = GrayImage::new(w as u32, h as u32);
        for (k, px) in img.as_mut().iter_mut().enumerate() {
            let (u, v) = (k % w, k / w);
            let du = u as f64 - w as f64 / 2.0;
            let dv = v as f64 - h as f64 / 2.0;
            let gradient = 1.0 + lv * (ga * du + gb * dv) / diag;
            let r2 = (du * du + dv * dv) / (diag * diag / 4.0);
            let vignette = 1.0 - lv * 0.5 * r2;
            let signal = f64::from(radiance[k]) * self.imaging.exposure * gradient * vignette;
            // Read and shot noise are independent Gaussians: one draw of their summed variance.
            let sigma = (read2 + shot * signal.max(0.0)).sqrt();
            let n: f64 = rng.sample(StandardNormal);
            *px = ((signal + sigma * n).clamp(0.0, 1.0) * 255.0).round() as u8;
        }
        img
    }
}

/// Separable Gaussian blur of the rectangle `(u0, v0, u1, v1)` of a row-major image of width
/// `w`, edges clamped to the rectangle.
fn gaussian_blur(img: &mut [f32], w: usize, rect: (usize, usize, usize, usize), sigma: f64) {
    let (u0, v0, u1, v1) = rect;
    let (rw, rh) = (u1 + 1 - u0, v1 + 1 - v0);
    let radius = (3.0 * sigma).ceil() as isize;
    let kernel: Vec<f32> = (-radius..=radius)
        .map(|i| (-(i * i) as f64 / (2.0 * sigma * sigma)).exp() as f32)
        .collect();
    let sum: f32 = kernel.iter().sum();
    let kernel: Vec<f32> = kernel.iter().map(|k| k / sum).collect();
    let at = |x: isize, lim: usize| x.clamp(0, lim as isize - 1) as usize;
    let mut tmp = vec![0.0f32; rw * rh];
    for y in 0..rh {
        for x in 0..rw {
            tmp[y * rw + x] = kernel
                .iter()
                .enumerate()
                .map(|(k, kv)| {
                    kv * img[(v0 + y) * w + u0 + at(x as isize + k as isize - radius, rw)]
                })
                .sum();
        }
    }
    for y in 0..rh {
        for x in 0..rw {
            img[(v0 + y) * w + u0 + x] = kernel
                .iter()
                .enumerate()
                .map(|(k, kv)| kv * tmp[at(y as isize + k as isize - radius, rh) * rw + x])
                .sum();
        }
    }
}

/// Draws a board pose that keeps every inner corner (plus a square of margin) inside the image
/// at least `border_px` from its edge: distance uniform in `range_m`, the board tilted up to
/// `max_tilt_rad` away from facing the camera (angle between its normal and the line of sight
/// to its centre) about a random axis, rotated about its normal up to ±30°, and placed so its
/// centre lands at a random image position. Tries up to 200 draws.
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
        // Centre direction: a random point of the image.
        let k = &camera.intrinsics;
        let u = rng.random_range(0.1..0.9) * f64::from(k.width_px);
        let v = rng.random_range(0.1..0.9) * f64::from(k.height_px);
        let Ok(dir) = camera.unproject(&Point2::new(u, v)) else {
            continue;
        };
        // Tilt relative to the line of sight, so `max_tilt_rad` bounds the viewing obliquity.
        let los = UnitQuaternion::rotation_between(&Vector3::z(), &dir.into_inner())
            .unwrap_or_else(UnitQuaternion::identity);
        let rot = los
            * UnitQuaternion::from_axis_angle(&axis, tilt)
            * UnitQuaternion::from_axis_angle(&Vector3::z_axis(), spin);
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

    #[test]
    fn board_through_the_port_lands_where_the_refracted_projection_says() {
        // Under water the board appears where the flat-port forward projection puts it, not
        // where the in-air pinhole would (the squares are ~1/3 larger).
        let sc = Scanner::new(seagrasp_scanner::ScannerModel {
            camera: camera(),
            ..Default::default()
        })
        .unwrap();
        let b = ChessboardTarget {
            cols: 5,
            rows: 4,
            square_m: 0.03,
            margin_m: 0.02,
        };
        let r = BoardRenderer::new(
            camera(),
            BoardImaging {
                read_noise: 0.0,
                shot_noise: 0.0,
                light_variation: 0.0,
                ..Default::default()
            },
        )
        .unwrap();
        let pose = Pose::translation(-0.06, -0.045, 0.6);
        let img = r.render_through_port(&b, &pose, 1, &sc);
        let at = |x: f64, y: f64| {
            let p = sc
                .project_water_point(&(pose * Point3::new(x, y, 0.0)))
                .unwrap();
            img.get_pixel(p.x.round() as u32, p.y.round() as u32).0[0]
        };
        assert!(at(0.015, 0.015) < 40, "black square");
        assert!(at(0.045, 0.015) > 180, "white square");
        assert!(at(0.105, 0.045) < 40, "black square (3, 1)");
        // The in-air projection of the far corner square's centre misses it: refraction matters.
        let p = camera()
            .project(&(pose * Point3::new(0.135, 0.105, 0.0)))
            .unwrap();
        let q = sc
            .project_water_point(&(pose * Point3::new(0.135, 0.105, 0.0)))
            .unwrap();
        assert!((p - q).norm() > 5.0, "{p} vs {q}");
    }
}
