//! The laser scanner's calibration, paper 2 §4.1: four steps that estimate the ray model of §3.1
//! ([`ScannerModel`]), then the elliptic cones of §4.1.5.
//!
//! 1. [`in_air_camera`] (§4.1.1): chessboard views → Zhang + Levenberg–Marquardt
//!    ([`crate::camera`]).
//! 2. [`in_air_laser`] (§4.1.2): a planar target at `m` poses (its pose from the chessboard on
//!    it), the stripe of `n` galvanometer steps on each. Every stripe pixel's ray meets its
//!    target plane in a 3-D point; a plane `π̂_{s_j}` is fitted to the points of each step; the
//!    galvanometer axis is the mean direction of the intersection lines of consecutive planes,
//!    its position the mean of their points in the plane through the camera centre normal to
//!    it, `ρ` the mean angle between consecutive planes (a mirror turned by `θ` turns the beam
//!    by `2θ`, so `ρ = angle / (2 Δs)`); the laser plane `π̂_l` is the mean of the planes
//!    reflected back on the mirror; then the whole of `Π = {ρ, δ, {C}t{M}}` and `π̂_l` is refined
//!    by Levenberg–Marquardt on the paper's error — the distance along each pixel's ray between
//!    its target point and its intersection with `π̂_l` reflected on the mirror at its step.
//!    Finally the laser frame `{C}t{L}` is placed on `π̂_l` with the paper's axes (`z_L` the
//!    plane's normal, `y_L ⊥ z_L` and the normal of `π̂_{s_0}`). (The axis point is the
//!    least-squares meeting point of all the step planes rather than the mean of consecutive
//!    pairs' intersections: planes 2–4° apart meet in badly conditioned lines.)
//! 3. [`camera_port`] (§4.1.3): underwater chessboard views; the camera viewport
//!    `Ω_C = {π_C, t_C}` and every board pose by Levenberg–Marquardt on the distance between each
//!    corner and the ray of its pixel refracted on both interfaces (Fig. 7).
//! 4. [`laser_port`] (§4.1.4): underwater target poses with stripes; each target's pose by the
//!    same minimisation with `Ω_C` fixed, each stripe pixel's refracted ray meets the target in
//!    the "star" point; the laser viewport `Ω_L` by Levenberg–Marquardt on the distance between
//!    the star and the "pentagon" — the ray–ray triangulation of the pixel with the laser rays of
//!    its step (Fig. 8); the laser's distance from the mirror is refined with it.
//! 5. [`fit_cones`] (§4.1.5): one elliptic cone per operating step from the calibrated model.
//!
//! Each step returns a [`StepReport`]: its residual (RMS, unit in the name), and, when the true
//! model is given (simulation), the error of every parameter it recovered.
//!
//! **What the data cannot tell apart, and how it is fixed.** Turning the mirror's zero position
//! by `β` about the galvanometer axis while turning the laser by `2β` about the same axis leaves
//! every ray after the mirror unchanged (a reflection on a plane through the axis composed with a
//! rotation about it is the reflection on the rotated plane; the mirror's offset `δ` breaks this
//! only by `2δβ`, hundredths of a millimetre). The split is a gauge, not a measurement: it is
//! fixed by taking the laser plane to contain the camera's `x` axis (the projector shoots along
//! the baseline, as in the paper's Fig. 3), and the truth is brought to the same gauge before it
//! is compared ([`gauge_fixed`]). The laser's focal point along its central ray is seen in air
//! only through the ends of the projected lines (§4.1.2); when the line overfills the image, as
//! with the reference scanner (a 45° fan, a 40° camera), no end is seen: the design distance
//! between laser and mirror (the `nominal` model) is the starting value and §4.1.4 refines it
//! with the laser viewport, where refraction makes it (weakly) visible. Two more quantities are
//! not separable from the data and come from the design: the mirror's offset `δ` (it trades
//! with the axis position along the mirror normal; they differ only in the second order of the
//! ±8° sweep) and each viewport's thickness (to first order only `offset + 0.17 t` shows).
//!
//! The in-air steps are meant for the scanner with its viewports off (camera, galvanometer and
//! laser on the bench); the viewports are the only thing the underwater steps add.

use crate::camera::{calibrate_camera, CalibrationOptions, View};
use crate::chessboard::{detect_chessboard, BoardSpec, DetectorConfig};
use crate::pose::{estimate_planar_pose, pose_from_vectors, vectors_from_pose};
use crate::CalibError;
use image::GrayImage;
use nalgebra::{DVector, Matrix3, Rotation3, UnitQuaternion};
use rayon::prelude::*;
use seagrasp_geometry::{BrownConrady, CameraModel, Point2, Point3, Pose, Ray, Vector3};
use seagrasp_scanner::cone::ConeFitConfig;
use seagrasp_scanner::peaks::{extract_rows, ExtractConfig};
use seagrasp_scanner::triangulate::triangulate_ray_ray;
use seagrasp_scanner::{ConeTable, PoseRpy, Scanner, ScannerModel, StepRange, Viewport};
use serde::Serialize;
use std::time::Instant;

/// The detected stripe of one frame: the galvanometer step it was taken at and one sub-pixel
/// stripe position per image row.
#[derive(Debug, Clone, PartialEq)]
pub struct StripeFrame {
    /// Name for reports (file name).
    pub name: String,
    /// Galvanometer step `s` (the mirror is at `s ρ`).
    pub step: i32,
    /// Stripe pixels `(u, v)`.
    pub pixels: Vec<Point2>,
}

/// One pose of the planar target: its chessboard corners and its stripe frames.
#[derive(Debug, Clone, PartialEq)]
pub struct LaserView {
    /// Name for reports.
    pub name: String,
    /// The chessboard's corners in the order of [`BoardSpec::object_points`].
    pub board_corners: Vec<Point2>,
    /// One frame per galvanometer step.
    pub frames: Vec<StripeFrame>,
}

/// Everything the four steps consume.
#[derive(Debug, Clone, PartialEq)]
pub struct ScannerData {
    /// The chessboard (on the camera views and on the laser target).
    pub board: BoardSpec,
    /// Image width, pixels.
    pub width_px: u32,
    /// Image height, pixels.
    pub height_px: u32,
    /// §4.1.1: in-air chessboard views.
    pub air_camera: Vec<View>,
    /// §4.1.2: in-air target poses.
    pub air_laser: Vec<LaserView>,
    /// §4.1.3: underwater chessboard views.
    pub water_camera: Vec<View>,
    /// §4.1.4: underwater target poses.
    pub water_laser: Vec<LaserView>,
}

/// Options of [`calibrate_scanner`].
#[derive(Debug, Clone, PartialEq)]
pub struct ScannerCalibOptions {
    /// The camera calibration's options (§4.1.1).
    pub camera: CalibrationOptions,
    /// Fewest target poses for each laser step (§4.1.2, §4.1.4).
    pub min_laser_views: usize,
    /// Fewest galvanometer steps with a fitted plane (§4.1.2).
    pub min_steps: usize,
    /// Fewest stripe pixels for a frame to be used.
    pub min_stripe_pixels: usize,
    /// Stripe pixels used per frame (evenly spaced along the stripe).
    pub points_per_frame: usize,
    /// Smallest spread of target-plane orientations, degrees (below it: all parallel).
    pub min_target_spread_deg: f64,
    /// The operating steps whose cones are fitted (§4.1.5).
    pub cone_steps: StepRange,
    /// How each cone is fitted.
    pub cone_fit: ConeFitConfig,
}

impl Default for ScannerCalibOptions {
    /// 2 target poses per step, 3 steps, 20 stripe pixels per frame, 40 pixels used, 3° of
    /// target spread, cones for the reference scanner's 226-line scan (±1125 steps).
    fn default() -> Self {
        Self {
            camera: CalibrationOptions::default(),
            min_laser_views: 2,
            min_steps: 3,
            min_stripe_pixels: 20,
            points_per_frame: 40,
            min_target_spread_deg: 3.0,
            cone_steps: StepRange {
                first: -1125,
                stride: 10,
                count: 226,
            },
            cone_fit: ConeFitConfig::default(),
        }
    }
}

/// One recovered parameter against the truth (simulation only). Units are in the name.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ParameterError {
    /// Parameter and unit, e.g. `fx_px`, `mirror_axis_deg`.
    pub name: String,
    /// The estimate (for angles between directions: 0).
    pub estimate: f64,
    /// The truth (for angles between directions: 0).
    pub truth: f64,
    /// `|estimate − truth|`, or the angle between estimated and true direction.
    pub error: f64,
}

/// What one calibration step did.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StepReport {
    /// Paper section, e.g. `4.1.2`.
    pub section: &'static str,
    /// What the step estimates.
    pub name: &'static str,
    /// Name and unit of the residual, e.g. `rms_reprojection_px`.
    pub residual_name: &'static str,
    /// The residual after the step (RMS).
    pub residual: f64,
    /// The residual at the step's starting point (closed form or design values), same unit.
    pub initial_residual: Option<f64>,
    /// Observations used (corners, stripe points, sampled cone points).
    pub observations: usize,
    /// Views (or steps, for the cones) used.
    pub views_used: usize,
    /// Views or frames left out, with the reason.
    pub rejected: Vec<(String, String)>,
    /// Parameter errors against the truth, when it is known.
    pub errors: Vec<ParameterError>,
    /// Wall time, seconds.
    pub time_s: f64,
}

/// The result of [`calibrate_scanner`].
#[derive(Debug, Clone)]
pub struct ScannerCalibration {
    /// The calibrated model.
    pub model: ScannerModel,
    /// The cones of the operating steps (§4.1.5).
    pub cones: ConeTable,
    /// One report per step, in order.
    pub steps: Vec<StepReport>,
}

/// Extracts the stripe of a frame: one sub-pixel peak per row ([`extract_rows`]).
pub fn stripe_pixels(image: &GrayImage, config: &ExtractConfig) -> Vec<Point2> {
    extract_rows(image.as_raw(), image.width() as usize, config)
        .iter()
        .map(|d| Point2::new(d.column_px, f64::from(d.row)))
        .collect()
}

/// Detects the chessboard in each image (in parallel): the usable views, and the rejected ones
/// with the reason.
pub fn detect_board_views(
    images: &[(String, GrayImage)],
    board: &BoardSpec,
    detector: &DetectorConfig,
) -> (Vec<View>, Vec<(String, String)>) {
    crate::camera::detect_views(images, board, detector, None)
}

/// A laser view from its chessboard image and its stripe frames `(name, step, image)`.
///
/// # Errors
/// `(view name, reason)` when the board is not found.
pub fn laser_view(
    name: &str,
    board_image: &GrayImage,
    frames: &[(String, i32, &GrayImage)],
    board: &BoardSpec,
    detector: &DetectorConfig,
    extract: &ExtractConfig,
) -> Result<LaserView, (String, String)> {
    let corners = detect_chessboard(board_image, board, detector)
        .map_err(|e| (name.to_owned(), format!("chessboard: {e}")))?;
    let frames = frames
        .par_iter()
        .map(|(n, step, img)| StripeFrame {
            name: n.clone(),
            step: *step,
            pixels: stripe_pixels(img, extract),
        })
        .collect();
    Ok(LaserView {
        name: name.to_owned(),
        board_corners: corners,
        frames,
    })
}

// ---------------------------------------------------------------------------------------------
// Small geometric helpers.

fn angle_between(a: &Vector3, b: &Vector3) -> f64 {
    a.cross(b).norm().atan2(a.dot(b))
}

/// Angle between two lines (sign of the directions ignored).
fn line_angle(a: &Vector3, b: &Vector3) -> f64 {
    let t = angle_between(a, b);
    t.min(std::f64::consts::PI - t)
}

/// Least-squares plane `n·p = d` of points: normal, offset, RMS distance and the ratio of the
/// two larger spreads (≈ 0 for collinear points).
fn fit_plane(points: &[Point3]) -> Option<(Vector3, f64, f64, f64)> {
    if points.len() < 3 {
        return None;
    }
    let c = points.iter().fold(Vector3::zeros(), |a, p| a + p.coords) / points.len() as f64;
    let mut cov = Matrix3::zeros();
    for p in points {
        let d = p.coords - c;
        cov += d * d.transpose();
    }
    let eig = cov.symmetric_eigen();
    let mut idx = [0usize, 1, 2];
    idx.sort_by(|&a, &b| eig.eigenvalues[a].total_cmp(&eig.eigenvalues[b]));
    let n = eig.eigenvectors.column(idx[0]).into_owned();
    let (l1, l2) = (eig.eigenvalues[idx[2]], eig.eigenvalues[idx[1]]);
    if !(l1 > 0.0) {
        return None;
    }
    let rms = (eig.eigenvalues[idx[0]].max(0.0) / points.len() as f64).sqrt();
    Some((n, n.dot(&c), rms, (l2 / l1).max(0.0).sqrt()))
}

/// [`fit_plane`] with outliers removed: refits on the points within `max(4 σ, 0.3 mm)` of the
/// plane, `σ` from the median absolute residual, five times. Returns the plane, the spread ratio
/// and which points were kept.
fn robust_plane(points: &[Point3]) -> Option<(Vector3, f64, f64, Vec<bool>)> {
    let mut keep = vec![true; points.len()];
    let mut fit = fit_plane(points)?;
    for _ in 0..5 {
        let res: Vec<f64> = points
            .iter()
            .map(|p| (fit.0.dot(&p.coords) - fit.1).abs())
            .collect();
        let mut sorted: Vec<f64> = res
            .iter()
            .zip(&keep)
            .filter(|(_, k)| **k)
            .map(|(r, _)| *r)
            .collect();
        sorted.sort_by(f64::total_cmp);
        let mad = sorted.get(sorted.len() / 2).copied().unwrap_or(0.0);
        let threshold = (4.0 * 1.4826 * mad).max(3e-4);
        keep = res.iter().map(|r| *r <= threshold).collect();
        let kept: Vec<Point3> = points
            .iter()
            .zip(&keep)
            .filter(|(_, k)| **k)
            .map(|(p, _)| *p)
            .collect();
        fit = fit_plane(&kept)?;
    }
    Some((fit.0, fit.1, fit.3, keep))
}

/// Reflection of the plane `n·p = d` on the mirror `m·p = c` (`m` unit).
fn reflect_plane(n: &Vector3, d: f64, m: &Vector3, c: f64) -> (Vector3, f64) {
    let k = n.dot(m);
    (n - m * (2.0 * k), d - 2.0 * k * c)
}

/// The point where three planes meet, if they do.
fn three_planes(p: [(Vector3, f64); 3]) -> Option<Point3> {
    let a = Matrix3::from_rows(&[p[0].0.transpose(), p[1].0.transpose(), p[2].0.transpose()]);
    let x = a.lu().solve(&Vector3::new(p[0].1, p[1].1, p[2].1))?;
    x.iter().all(|v| v.is_finite()).then(|| Point3::from(x))
}

fn pose_from_axes(origin: Vector3, x: Vector3, y: Vector3, z: Vector3) -> Pose {
    let m = Matrix3::from_columns(&[x.normalize(), y.normalize(), z.normalize()]);
    Pose::from_parts(
        nalgebra::Translation3::from(origin),
        UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(m)),
    )
}

// ---------------------------------------------------------------------------------------------
// A least-squares problem with a forward-difference Jacobian, in scaled parameters.

/// Minimises `Σ f(x)²` from `x0`; returns the solution and the RMS residual.
///
/// `levenberg-marquardt` needs a Jacobian and the residuals here go through ray tracing,
/// refraction and a 1-D root finder: forward differences ([`crate::lm::forward_difference`])
/// in parameters scaled to unit size (step 1e-6 of the scale), columns evaluated in parallel.
fn least_squares(
    what: &'static str,
    f: &(dyn Fn(&[f64]) -> DVector<f64> + Sync),
    x0: &[f64],
    scale: &[f64],
) -> Result<(Vec<f64>, f64), CalibError> {
    let unscaled =
        |x: &DVector<f64>| -> Vec<f64> { x.iter().zip(scale).map(|(v, s)| v * s).collect() };
    let scaled = |x: &DVector<f64>| f(&unscaled(x));
    let sol = crate::lm::minimize(
        what,
        DVector::from_iterator(x0.len(), x0.iter().zip(scale).map(|(v, s)| v / s)),
        Some(200),
        &|x| {
            let r = scaled(x);
            r.iter().all(|v| v.is_finite()).then_some(r)
        },
        &|x| {
            let j = crate::lm::forward_difference(&scaled, x, 1e-6);
            j.iter().all(|v| v.is_finite()).then_some(j)
        },
    )?;
    let x = unscaled(&sol.x);
    let r = f(&x);
    Ok((x, rms(&r)))
}

fn rms(r: &DVector<f64>) -> f64 {
    if r.is_empty() {
        return 0.0;
    }
    (r.norm_squared() / r.len() as f64).sqrt()
}

// ---------------------------------------------------------------------------------------------
// §4.1.1

/// §4.1.1: the in-air camera from chessboard views ([`calibrate_camera`]): the camera views and
/// the boards of the in-air laser targets.
///
/// # Errors
/// As [`calibrate_camera`] (too few views, all boards parallel, …).
pub fn in_air_camera(
    data: &ScannerData,
    options: &ScannerCalibOptions,
    truth: Option<&ScannerModel>,
) -> Result<(CameraModel, StepReport), CalibError> {
    let t0 = Instant::now();
    // Every in-air chessboard view serves: the camera views and the laser targets' boards.
    let n_targets = data.board.object_points().len();
    let views: Vec<View> = data
        .air_camera
        .iter()
        .cloned()
        .chain(
            data.air_laser
                .iter()
                .filter(|v| v.board_corners.len() == n_targets)
                .map(|v| View {
                    name: format!("{} (laser target)", v.name),
                    corners: v.board_corners.clone(),
                }),
        )
        .collect();
    let cal = calibrate_camera(
        data.width_px,
        data.height_px,
        &data.board,
        &views,
        &options.camera,
    )?;
    let mut errors = Vec::new();
    if let Some(t) = truth {
        let (e, k) = (&cal.camera, &t.camera);
        let pairs = [
            ("fx_px", e.intrinsics.fx_px, k.intrinsics.fx_px),
            ("fy_px", e.intrinsics.fy_px, k.intrinsics.fy_px),
            ("cx_px", e.intrinsics.cx_px, k.intrinsics.cx_px),
            ("cy_px", e.intrinsics.cy_px, k.intrinsics.cy_px),
            ("k1", e.distortion.k1, k.distortion.k1),
            ("k2", e.distortion.k2, k.distortion.k2),
            ("k3", e.distortion.k3, k.distortion.k3),
            ("p1", e.distortion.p1, k.distortion.p1),
            ("p2", e.distortion.p2, k.distortion.p2),
        ];
        errors = pairs
            .iter()
            .map(|&(n, a, b)| ParameterError {
                name: n.to_owned(),
                estimate: a,
                truth: b,
                error: (a - b).abs(),
            })
            .collect();
    }
    let report = StepReport {
        section: "4.1.1",
        name: "in-air camera: fx, fy, cx, cy, k1-k3, p1-p2",
        residual_name: "rms_reprojection_px",
        residual: cal.rms_px,
        initial_residual: None,
        observations: cal.n_points,
        views_used: cal.views.len(),
        rejected: Vec::new(),
        errors,
        time_s: t0.elapsed().as_secs_f64(),
    };
    Ok((cal.camera, report))
}

// ---------------------------------------------------------------------------------------------
// §4.1.2

/// A stripe pixel's ray (unit direction from the camera centre, in air) and the distance along
/// it to its target plane.
#[derive(Debug, Clone, Copy)]
struct AirPoint {
    step: i32,
    dir: Vector3,
    depth_m: f64,
}

/// `count` evenly spaced elements of `v`.
fn spread<T: Copy>(v: &[T], count: usize) -> Vec<T> {
    if v.len() <= count || count == 0 {
        return v.to_vec();
    }
    (0..count)
        .map(|k| v[k * (v.len() - 1) / (count - 1).max(1)])
        .collect()
}

/// Checks that the target planes are not all parallel.
fn check_target_spread(normals: &[Vector3], min_deg: f64, what: &str) -> Result<(), CalibError> {
    let mut spread_rad: f64 = 0.0;
    for a in normals {
        for b in normals {
            spread_rad = spread_rad.max(line_angle(a, b));
        }
    }
    if spread_rad.to_degrees() < min_deg {
        return Err(CalibError::DegenerateViews {
            reason: format!(
                "{what}: the {} target planes are all parallel (largest angle between them {:.2}°, need ≥ {min_deg}°): tilt the target differently between poses",
                normals.len(),
                spread_rad.to_degrees()
            ),
        });
    }
    Ok(())
}

/// The planar model of the in-air laser (§4.1.2): the mirror frame (`x_M` the axis, `z_M` the
/// mirror normal at step 0), `ρ`, `δ` and the laser plane `n_l · p = d_l`.
#[derive(Debug, Clone, Copy)]
struct PlaneModel {
    rot_m: Rotation3<f64>,
    origin: Vector3,
    rho: f64,
    delta: f64,
    n_l: Vector3,
    d_l: f64,
}

impl PlaneModel {
    fn mirror(&self, step: i32) -> (Vector3, f64) {
        let th = f64::from(step) * self.rho;
        let m = self.rot_m * Vector3::new(0.0, -th.sin(), th.cos());
        (m, m.dot(&self.origin) + self.delta)
    }
    /// The plane of the light leaving the mirror at `step`.
    fn out_plane(&self, step: i32) -> (Vector3, f64) {
        let (m, c) = self.mirror(step);
        reflect_plane(&self.n_l, self.d_l, &m, c)
    }
    fn residuals(&self, pts: &[AirPoint]) -> DVector<f64> {
        DVector::from_iterator(
            pts.len(),
            pts.iter().map(|p| {
                let (n, d) = self.out_plane(p.step);
                let den = n.dot(&p.dir);
                if den.abs() < 1e-9 {
                    1.0
                } else {
                    d / den - p.depth_m
                }
            }),
        )
    }
    /// Parameters `[ω (3), t_y, t_z, ρ, t_l, d_l]` relative to `self` (laser normal
    /// `(0, cos t_l, sin t_l)`: the gauge, see the module docs); `δ` is kept.
    fn with_params(&self, x: &[f64]) -> Self {
        let rot = self.rot_m * Rotation3::from_scaled_axis(Vector3::new(x[0], x[1], x[2]));
        Self {
            rot_m: rot,
            origin: self.origin + self.rot_m * Vector3::new(0.0, x[3], x[4]),
            rho: x[5],
            delta: self.delta,
            n_l: Vector3::new(0.0, x[6].cos(), x[6].sin()),
            d_l: x[7],
        }
    }
}

/// The result of §4.1.2: the in-air model (the nominal's ports and specifications kept) and the
/// fitted planes of the steps.
#[derive(Debug, Clone)]
pub struct InAirLaser {
    /// The model with the calibrated camera, mirror–galvanometer and laser pose.
    pub model: ScannerModel,
    /// `(step, normal, offset)` of every fitted plane `π̂_{s_j}`.
    pub step_planes: Vec<(i32, Vector3, f64)>,
}

/// Stripe frames seen, and those with enough stripe pixels to use.
#[derive(Debug, Default)]
struct StripeCount {
    frames: usize,
    with_stripe: usize,
}

/// The frames of `v` with at least `min_stripe_pixels` stripe pixels; the others are recorded
/// in `rejected` with the reason, and all are counted in `count`.
fn stripe_frames<'a>(
    v: &'a LaserView,
    options: &ScannerCalibOptions,
    count: &mut StripeCount,
    rejected: &mut Vec<(String, String)>,
) -> Vec<&'a StripeFrame> {
    let mut usable = Vec::with_capacity(v.frames.len());
    for f in &v.frames {
        count.frames += 1;
        if f.pixels.len() < options.min_stripe_pixels {
            rejected.push((
                format!("{}/{}", v.name, f.name),
                format!(
                    "{} stripe pixels, need {}",
                    f.pixels.len(),
                    options.min_stripe_pixels
                ),
            ));
        } else {
            count.with_stripe += 1;
            usable.push(f);
        }
    }
    usable
}

/// The laser steps' shared checks: enough target views with a pose, and some stripe at all.
fn check_laser_views(
    what: &'static str,
    views: usize,
    stripes: &StripeCount,
    options: &ScannerCalibOptions,
    rejected: &[(String, String)],
) -> Result<(), CalibError> {
    if views < options.min_laser_views {
        return Err(CalibError::TooFewViews {
            what,
            usable: views,
            required: options.min_laser_views,
            rejected: rejected.to_vec(),
        });
    }
    if stripes.with_stripe == 0 {
        return Err(CalibError::NoStripe {
            what,
            frames: stripes.frames,
        });
    }
    Ok(())
}

/// §4.1.2: the mirror–galvanometer `Π = {ρ, δ, {C}t{M}}` and the laser pose `{C}t{L}` from
/// in-air stripes on target planes (module docs). `nominal` gives the specifications (laser
/// aperture, mirror size, media) and the design laser–mirror distance.
///
/// # Errors
/// [`CalibError::TooFewViews`] when fewer than `min_laser_views` targets are found;
/// [`CalibError::DegenerateViews`] for parallel targets or collinear stripe points;
/// [`CalibError::NoStripe`] when no frame has a stripe; [`CalibError::TooFewSteps`] when fewer
/// than `min_steps` steps can be fitted; [`CalibError::NotConverged`].
pub fn in_air_laser(
    camera: &CameraModel,
    data: &ScannerData,
    nominal: &ScannerModel,
    options: &ScannerCalibOptions,
    truth: Option<&ScannerModel>,
) -> Result<(InAirLaser, StepReport), CalibError> {
    let t0 = Instant::now();
    let object = data.board.object_points();
    let mut rejected = Vec::new();
    let mut normals = Vec::new();
    let mut points: Vec<AirPoint> = Vec::new();
    let mut stripes = StripeCount::default();
    for v in &data.air_laser {
        let pose = match estimate_planar_pose(camera, &object, &v.board_corners) {
            Ok(p) => p.camera_from_target,
            Err(e) => {
                rejected.push((v.name.clone(), format!("target pose: {e}")));
                continue;
            }
        };
        let n = pose.rotation * Vector3::z();
        let d = n.dot(&pose.translation.vector);
        normals.push(n);
        for f in stripe_frames(v, options, &mut stripes, &mut rejected) {
            for px in spread(&f.pixels, options.points_per_frame) {
                let Ok(dir) = camera.unproject(&px) else {
                    continue;
                };
                let den = n.dot(&dir);
                if den.abs() < 1e-6 || d / den <= 0.0 {
                    continue;
                }
                points.push(AirPoint {
                    step: f.step,
                    dir: dir.into_inner(),
                    depth_m: d / den,
                });
            }
        }
    }
    check_laser_views(
        "in-air laser calibration (§4.1.2)",
        normals.len(),
        &stripes,
        options,
        &rejected,
    )?;
    check_target_spread(
        &normals,
        options.min_target_spread_deg,
        "in-air laser (§4.1.2)",
    )?;
    // Plane per step.
    let mut steps: Vec<i32> = points.iter().map(|p| p.step).collect();
    steps.sort_unstable();
    steps.dedup();
    let mut planes: Vec<(i32, Vector3, f64)> = Vec::new();
    let mut step_rejected = Vec::new();
    let mut inlier = vec![true; points.len()];
    for &s in &steps {
        let idx: Vec<usize> = (0..points.len()).filter(|&i| points[i].step == s).collect();
        let pts: Vec<Point3> = idx
            .iter()
            .map(|&i| Point3::from(points[i].dir * points[i].depth_m))
            .collect();
        match robust_plane(&pts) {
            Some((n, d, ratio, keep)) if ratio > 0.05 => {
                for (k, &i) in idx.iter().enumerate() {
                    inlier[i] = keep[k];
                }
                planes.push((s, n, d));
            }
            Some((_, _, ratio, _)) => {
                idx.iter().for_each(|&i| inlier[i] = false);
                step_rejected.push((
                    format!("step {s}"),
                    format!("stripe points nearly collinear (spread ratio {ratio:.3}): the targets of this step lie in one plane"),
                ))
            }
            None => {
                idx.iter().for_each(|&i| inlier[i] = false);
                step_rejected.push((format!("step {s}"), "fewer than 3 points".to_owned()))
            }
        }
    }
    let outliers = inlier.iter().filter(|k| !**k).count();
    if outliers > 0 {
        rejected.push((
            "stripe points".to_owned(),
            format!("{outliers} off their step's plane (background, reflections)"),
        ));
    }
    let points: Vec<AirPoint> = points
        .iter()
        .zip(&inlier)
        .filter(|(_, k)| **k)
        .map(|(p, _)| *p)
        .collect();
    if planes.len() < options.min_steps.max(2) {
        return Err(CalibError::TooFewSteps {
            what: "in-air laser calibration (§4.1.2)",
            usable: planes.len(),
            required: options.min_steps.max(2),
            rejected: step_rejected,
        });
    }
    rejected.extend(step_rejected);
    // Consistent normal orientation: towards +z… of the camera at the first, then each like its
    // predecessor.
    if planes[0].1.x < 0.0 {
        planes[0].1 = -planes[0].1;
        planes[0].2 = -planes[0].2;
    }
    for j in 1..planes.len() {
        if planes[j].1.dot(&planes[j - 1].1) < 0.0 {
            planes[j].1 = -planes[j].1;
            planes[j].2 = -planes[j].2;
        }
    }
    // Galvanometer axis: mean direction of the consecutive intersection lines.
    let mut axis = Vector3::zeros();
    for w in planes.windows(2) {
        let l = w[0].1.cross(&w[1].1);
        let l = l * (f64::from(w[1].0 - w[0].0)).signum();
        axis += l.normalize();
    }
    let axis = axis
        .try_normalize(1e-12)
        .ok_or_else(|| CalibError::DegenerateViews {
            reason: "in-air laser (§4.1.2): the step planes do not rotate about a common axis"
                .to_owned(),
        })?;
    // Axis point: where the step planes meet, in the plane a·p = 0 through the camera centre —
    // the least-squares point of all of them rather than the mean of consecutive pairs'
    // intersections (planes 2–4° apart meet in badly conditioned lines; all of them together
    // span the whole sweep).
    let mut ata = axis * axis.transpose() * 1e3;
    let mut atb = Vector3::zeros();
    let mut rho_sum = 0.0;
    for &(_, n, d) in &planes {
        ata += n * n.transpose();
        atb += n * d;
    }
    for w in planes.windows(2) {
        rho_sum += angle_between(&w[0].1, &w[1].1) / (2.0 * f64::from(w[1].0 - w[0].0).abs());
    }
    let origin = ata
        .lu()
        .solve(&atb)
        .filter(|x| x.iter().all(|v| v.is_finite()))
        .ok_or_else(|| CalibError::DegenerateViews {
            reason: "in-air laser (§4.1.2): the step planes do not meet in a line".to_owned(),
        })?;
    let rho = rho_sum / (planes.len() - 1) as f64;
    // The mirror's zero angle φ (the gauge: the laser plane reflected back contains x_C) and
    // the branch whose light comes from the design's side of the mirror.
    let m_ref = (planes[0].1 - axis * planes[0].1.dot(&axis)).normalize();
    let y_ref = axis.cross(&m_ref);
    let rot_for = |phi: f64| -> Rotation3<f64> {
        let z = m_ref * phi.cos() + y_ref * phi.sin();
        Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[axis, z.cross(&axis), z]))
    };
    let back_reflected = |phi: f64| -> (Vector3, f64) {
        let pm = PlaneModel {
            rot_m: rot_for(phi),
            origin,
            rho,
            delta: nominal.mirror.surface_offset_m,
            n_l: Vector3::z(),
            d_l: 0.0,
        };
        let mut n_sum = Vector3::zeros();
        let mut d_sum = 0.0;
        let (n0, _) = {
            let (m, c) = pm.mirror(planes[0].0);
            reflect_plane(&planes[0].1, planes[0].2, &m, c)
        };
        for &(s, n, d) in &planes {
            let (m, c) = pm.mirror(s);
            let (nl, dl) = reflect_plane(&n, d, &m, c);
            let sg = nl.dot(&n0).signum();
            n_sum += nl * sg;
            d_sum += dl * sg;
        }
        let norm = n_sum.norm();
        (n_sum / norm, d_sum / norm)
    };
    let g = |phi: f64| back_reflected(phi).0.x;
    let mut roots = Vec::new();
    let n_scan = 720;
    let pi = std::f64::consts::PI;
    for i in 0..n_scan {
        let (mut a, mut b) = (
            -pi + 2.0 * pi * i as f64 / n_scan as f64,
            -pi + 2.0 * pi * (i + 1) as f64 / n_scan as f64,
        );
        let (mut ga, gb) = (g(a), g(b));
        if ga.signum() == gb.signum() {
            continue;
        }
        for _ in 0..60 {
            let m = 0.5 * (a + b);
            let gm = g(m);
            if gm.signum() == ga.signum() {
                a = m;
                ga = gm;
            } else {
                b = m;
            }
        }
        roots.push(0.5 * (a + b));
    }
    // The outgoing light at the first step goes into the scene (+z); the mirror faces it, and
    // the incoming light comes from the design laser's side.
    let out_dir = {
        let o = axis.cross(&planes[0].1).normalize();
        if o.z < 0.0 {
            -o
        } else {
            o
        }
    };
    let f_nominal = nominal.camera_from_laser.to_pose().translation.vector;
    let mut best: Option<(f64, PlaneModel, Vector3)> = None;
    for phi in roots {
        let rot_m = rot_for(phi);
        let (n_l, d_l) = back_reflected(phi);
        let pm = PlaneModel {
            rot_m,
            origin,
            rho,
            delta: nominal.mirror.surface_offset_m,
            n_l,
            d_l,
        };
        let (m, _) = pm.mirror(planes[0].0);
        if m.dot(&out_dir) <= 0.0 {
            continue;
        }
        let d_in = out_dir - m * (2.0 * out_dir.dot(&m));
        let side = (origin - f_nominal).dot(&d_in);
        if best.as_ref().is_none_or(|b| side > b.0) {
            best = Some((side, pm, d_in));
        }
    }
    let Some((_, closed, _)) = best else {
        return Err(CalibError::DegenerateViews {
            reason: "in-air laser (§4.1.2): no mirror orientation reflects the step planes back onto one laser plane containing the camera x axis".to_owned(),
        });
    };
    // Refinement of Π and π_l on the paper's error.
    let t_l0 = closed.n_l.z.atan2(closed.n_l.y);
    let x0 = [0.0, 0.0, 0.0, 0.0, 0.0, closed.rho, t_l0, closed.d_l];
    let initial_rms = rms(&closed.residuals(&points));
    let f = |x: &[f64]| closed.with_params(x).residuals(&points);
    let scale = [
        1e-2,
        1e-2,
        1e-2,
        1e-3,
        1e-3,
        rho.abs().max(1e-9),
        1e-2,
        1e-3,
    ];
    let (x, refined_rms) = least_squares("in-air laser refinement (§4.1.2)", &f, &x0, &scale)?;
    let pm = closed.with_params(&x);
    // Laser frame on π_l: z_L its normal, y_L ⊥ z_L and the normal of π̂_{s_0}, x_L towards the
    // mirror, at the design distance from the mirror's hit line.
    let (m0, c0) = pm.mirror(0);
    let (ns0, _) = pm.out_plane(0);
    let axis = pm.rot_m * Vector3::x();
    let mut y_l = pm.n_l.cross(&ns0).normalize();
    if y_l.dot(&axis) < 0.0 {
        y_l = -y_l;
    }
    let out0 = {
        let o = axis.cross(&ns0).normalize();
        if o.z < 0.0 {
            -o
        } else {
            o
        }
    };
    let d_in = out0 - m0 * (2.0 * out0.dot(&m0));
    let x_l = (d_in - y_l * d_in.dot(&y_l)).normalize();
    let z_l = x_l.cross(&y_l);
    let hit = three_planes([(pm.n_l, pm.d_l), (m0, c0), (axis, axis.dot(&pm.origin))]).ok_or(
        CalibError::DegenerateViews {
            reason: "in-air laser (§4.1.2): the laser plane is parallel to the mirror".to_owned(),
        },
    )?;
    let nominal_distance = {
        let cm = nominal
            .mirror
            .camera_from_mirror
            .to_pose()
            .translation
            .vector;
        (f_nominal - cm).norm()
    };
    let focal = hit.coords - x_l * nominal_distance;
    let mut model = *nominal;
    model.camera = *camera;
    model.mirror.camera_from_mirror = PoseRpy::from_pose(&pose_from_axes(
        pm.origin,
        axis,
        pm.rot_m * Vector3::y(),
        pm.rot_m * Vector3::z(),
    ));
    model.mirror.step_rad = pm.rho;
    model.mirror.surface_offset_m = pm.delta;
    model.camera_from_laser = PoseRpy::from_pose(&pose_from_axes(focal, x_l, y_l, z_l));
    let mut errors = Vec::new();
    if let Some(t) = truth {
        errors = in_air_laser_errors(&model, t, &planes);
    }
    let report = StepReport {
        section: "4.1.2",
        name: "in-air laser: galvanometer axis, rho, delta, mirror pose, laser plane and pose",
        residual_name: "rms_along_ray_mm",
        residual: refined_rms * 1e3,
        initial_residual: Some(initial_rms * 1e3),
        observations: points.len(),
        views_used: normals.len(),
        rejected,
        errors,
        time_s: t0.elapsed().as_secs_f64(),
    };
    Ok((
        InAirLaser {
            model,
            step_planes: planes,
        },
        report,
    ))
}

/// `model` with its mirror's zero angle and its laser turned about the galvanometer axis (by
/// `β` and `2β`) so that the laser plane contains the camera's `x` axis — the gauge of
/// [`in_air_laser`] (module docs). Every ray after the mirror is unchanged up to `2δβ`.
pub fn gauge_fixed(model: &ScannerModel) -> ScannerModel {
    let cm = model.mirror.camera_from_mirror.to_pose();
    let cl = model.camera_from_laser.to_pose();
    let a = cm.rotation * Vector3::x();
    let a_unit = nalgebra::Unit::new_normalize(a);
    let n = cl.rotation * Vector3::z();
    let f = |psi: f64| (UnitQuaternion::from_axis_angle(&a_unit, psi) * n).x;
    let pi = std::f64::consts::PI;
    let mut best: Option<f64> = None;
    let n_scan = 720;
    for i in 0..n_scan {
        let (mut lo, mut hi) = (
            -pi / 2.0 + pi * i as f64 / n_scan as f64,
            -pi / 2.0 + pi * (i + 1) as f64 / n_scan as f64,
        );
        let (mut flo, fhi) = (f(lo), f(hi));
        if flo.signum() == fhi.signum() {
            continue;
        }
        for _ in 0..60 {
            let m = 0.5 * (lo + hi);
            let fm = f(m);
            if fm.signum() == flo.signum() {
                lo = m;
                flo = fm;
            } else {
                hi = m;
            }
        }
        let r = 0.5 * (lo + hi);
        if best.is_none_or(|b| r.abs() < b.abs()) {
            best = Some(r);
        }
    }
    let Some(psi) = best else {
        return *model;
    };
    let turn = UnitQuaternion::from_axis_angle(&a_unit, psi);
    let half = UnitQuaternion::from_axis_angle(&a_unit, psi / 2.0);
    let centre = cm.translation.vector;
    let mut out = *model;
    out.mirror.camera_from_mirror =
        PoseRpy::from_pose(&Pose::from_parts(cm.translation, half * cm.rotation));
    out.camera_from_laser = PoseRpy::from_pose(&Pose::from_parts(
        nalgebra::Translation3::from(centre + turn * (cl.translation.vector - centre)),
        turn * cl.rotation,
    ));
    out
}

fn perr(name: &str, estimate: f64, truth: f64) -> ParameterError {
    ParameterError {
        name: name.to_owned(),
        estimate,
        truth,
        error: (estimate - truth).abs(),
    }
}

fn dir_err(name: &str, a: &Vector3, b: &Vector3) -> ParameterError {
    ParameterError {
        name: name.to_owned(),
        estimate: 0.0,
        truth: 0.0,
        error: angle_between(a, b).to_degrees(),
    }
}

/// The point of the line `(p, d)` nearest the origin.
fn nearest_to_origin(p: &Vector3, d: &Vector3) -> Vector3 {
    let d = d.normalize();
    p - d * p.dot(&d)
}

fn in_air_laser_errors(
    est: &ScannerModel,
    truth: &ScannerModel,
    planes: &[(i32, Vector3, f64)],
) -> Vec<ParameterError> {
    let t = gauge_fixed(truth);
    let (em, tm) = (
        est.mirror.camera_from_mirror.to_pose(),
        t.mirror.camera_from_mirror.to_pose(),
    );
    let (el, tl) = (
        est.camera_from_laser.to_pose(),
        t.camera_from_laser.to_pose(),
    );
    let ea = em.rotation * Vector3::x();
    let ta = tm.rotation * Vector3::x();
    let axis_point_err = (nearest_to_origin(&em.translation.vector, &ea)
        - nearest_to_origin(&tm.translation.vector, &ta))
    .norm();
    let mut out = vec![
        perr(
            "rho_udeg_per_step",
            est.mirror.step_rad.to_degrees() * 1e6,
            t.mirror.step_rad.to_degrees() * 1e6,
        ),
        perr(
            "delta_mm",
            est.mirror.surface_offset_m * 1e3,
            t.mirror.surface_offset_m * 1e3,
        ),
        dir_err("mirror_axis_deg", &ea, &ta),
        ParameterError {
            name: "mirror_axis_position_mm".to_owned(),
            estimate: 0.0,
            truth: 0.0,
            error: axis_point_err * 1e3,
        },
        dir_err(
            "mirror_normal_step0_deg (gauge-fixed)",
            &(em.rotation * Vector3::z()),
            &(tm.rotation * Vector3::z()),
        ),
        dir_err(
            "laser_plane_normal_deg (gauge-fixed)",
            &(el.rotation * Vector3::z()),
            &(tl.rotation * Vector3::z()),
        ),
        ParameterError {
            name: "laser_focal_point_mm (gauge-fixed)".to_owned(),
            estimate: 0.0,
            truth: 0.0,
            error: (el.translation.vector - tl.translation.vector).norm() * 1e3,
        },
    ];
    // Gauge-free: the light leaving the mirror, true rays sampled 0.4–0.9 m out against the
    // estimated light plane, at every calibrated step.
    if let (Ok(es), Ok(ts)) = (
        Scanner::new(est.with_transparent_ports()),
        Scanner::new(truth.with_transparent_ports()),
    ) {
        let mut sq = 0.0;
        let mut n = 0usize;
        let mut worst: f64 = 0.0;
        let mut ang = 0.0;
        for &(s, _, _) in planes {
            let mut pts = Vec::new();
            for k in 0..7 {
                let alpha = -0.3 + 0.1 * f64::from(k);
                let Ok(p) = ts.trace_laser(s, alpha) else {
                    continue;
                };
                for tt in [0.4, 0.65, 0.9] {
                    pts.push(p.in_water().at(tt));
                }
            }
            let Some((n_t, _, _, _)) = fit_plane(&pts) else {
                continue;
            };
            let mut est_pts = Vec::new();
            for k in 0..7 {
                let alpha = -0.3 + 0.1 * f64::from(k);
                if let Ok(p) = es.trace_laser(s, alpha) {
                    for tt in [0.4, 0.65, 0.9] {
                        est_pts.push(p.in_water().at(tt));
                    }
                }
            }
            let Some((n_e, d_e, _, _)) = fit_plane(&est_pts) else {
                continue;
            };
            ang += line_angle(&n_t, &n_e);
            for p in &pts {
                let e = n_e.dot(&p.coords) - d_e;
                sq += e * e;
                n += 1;
                worst = worst.max(e.abs());
            }
        }
        if n > 0 {
            out.push(ParameterError {
                name: "outgoing_light_plane_rms_mm (gauge-free, 0.4-0.9 m)".to_owned(),
                estimate: 0.0,
                truth: 0.0,
                error: (sq / n as f64).sqrt() * 1e3,
            });
            out.push(ParameterError {
                name: "outgoing_light_plane_max_mm".to_owned(),
                estimate: 0.0,
                truth: 0.0,
                error: worst * 1e3,
            });
            out.push(ParameterError {
                name: "outgoing_light_plane_angle_deg (mean over steps)".to_owned(),
                estimate: 0.0,
                truth: 0.0,
                error: (ang / planes.len() as f64).to_degrees(),
            });
        }
    }
    out
}

/// In-air version of a model: viewports removed, air outside (the bench of §4.1.2).
trait TransparentPorts {
    fn with_transparent_ports(&self) -> ScannerModel;
}

impl TransparentPorts for ScannerModel {
    fn with_transparent_ports(&self) -> ScannerModel {
        let mut m = *self;
        m.media.n_water = m.media.n_air;
        for p in [&mut m.laser_port, &mut m.camera_port] {
            p.thickness_m = 0.0;
            p.n_material = m.media.n_air;
        }
        m
    }
}

// ---------------------------------------------------------------------------------------------
// §4.1.3 and the refracted board pose of §4.1.4.

/// A viewport from 3 parameters relative to `base`: the normal tilted by `(x0, x1)` in its
/// tangent plane and the offset `x2`; thickness and material are `base`'s.
fn port_from(base: &Viewport, x: &[f64]) -> Viewport {
    let n0 = Vector3::from(base.normal).normalize();
    let e1 = n0
        .cross(&Vector3::x())
        .try_normalize(1e-9)
        .unwrap_or_else(|| n0.cross(&Vector3::y()).normalize());
    let e2 = n0.cross(&e1);
    let n = (n0 + e1 * x[0] + e2 * x[1]).normalize();
    Viewport {
        normal: [n.x, n.y, n.z],
        offset_m: x[2],
        thickness_m: base.thickness_m,
        n_material: base.n_material,
    }
}

/// The scanner with `camera_port` replaced, if valid.
fn with_camera_port(model: &ScannerModel, port: Viewport) -> Option<Scanner> {
    let mut m = *model;
    m.camera_port = port;
    Scanner::new(m).ok()
}

/// Ray-to-corner offsets (Fig. 7): for each corner, the 3-vector from its refracted pixel ray
/// to the corner; 1 m where a ray cannot be traced.
fn corner_offsets(
    scanner: &Scanner,
    dirs: &[Vector3],
    object: &[Point3],
    pose: &Pose,
    out: &mut Vec<f64>,
) {
    for (d, x) in dirs.iter().zip(object) {
        let p = pose * x;
        match scanner.trace_camera_direction(nalgebra::Unit::new_unchecked(*d)) {
            Ok(path) => {
                let r = path.in_water();
                let v = p - r.origin;
                let e = v - r.direction.into_inner() * v.dot(&r.direction);
                out.extend_from_slice(&[e.x, e.y, e.z]);
            }
            Err(_) => out.extend_from_slice(&[1.0, 1.0, 1.0]),
        }
    }
}

/// Undistorted unit ray directions of pixels.
fn pixel_dirs(camera: &CameraModel, pixels: &[Point2]) -> Result<Vec<Vector3>, CalibError> {
    pixels
        .iter()
        .map(|p| Ok(camera.unproject(p)?.into_inner()))
        .collect()
}

/// First guess of an underwater board pose: the pinhole with focal lengths × `n_water/n_air`
/// on the undistorted corners.
fn water_pose_guess(
    model: &ScannerModel,
    object: &[Point3],
    dirs: &[Vector3],
) -> Result<Pose, CalibError> {
    let r = model.media.n_water / model.media.n_air;
    let k = model.camera.intrinsics;
    let mut cam = model.camera;
    cam.distortion = BrownConrady::default();
    cam.intrinsics.fx_px *= r;
    cam.intrinsics.fy_px *= r;
    let px: Vec<Point2> = dirs
        .iter()
        .map(|d| {
            Point2::new(
                cam.intrinsics.fx_px * d.x / d.z + k.cx_px,
                cam.intrinsics.fy_px * d.y / d.z + k.cy_px,
            )
        })
        .collect();
    Ok(estimate_planar_pose(&cam, object, &px)?.camera_from_target)
}

/// The pose of a board under water with the camera port known (the minimisation of §4.1.3 with
/// `Ω_C` fixed, as §4.1.4 prescribes).
fn refracted_pose(
    scanner: &Scanner,
    object: &[Point3],
    dirs: &[Vector3],
) -> Result<(Pose, f64), CalibError> {
    let init = water_pose_guess(scanner.model(), object, dirs)?;
    let (w0, t0) = vectors_from_pose(&init);
    let f = |x: &[f64]| {
        let pose = pose_from_vectors(
            &Vector3::new(x[0], x[1], x[2]),
            &Vector3::new(x[3], x[4], x[5]),
        );
        let mut r = Vec::with_capacity(3 * dirs.len());
        corner_offsets(scanner, dirs, object, &pose, &mut r);
        DVector::from_vec(r)
    };
    let x0 = [w0.x, w0.y, w0.z, t0.x, t0.y, t0.z];
    let (x, r) = least_squares(
        "underwater target pose (§4.1.4)",
        &f,
        &x0,
        &[1e-2, 1e-2, 1e-2, 1e-3, 1e-3, 1e-3],
    )?;
    Ok((
        pose_from_vectors(
            &Vector3::new(x[0], x[1], x[2]),
            &Vector3::new(x[3], x[4], x[5]),
        ),
        r,
    ))
}

fn port_errors(prefix: &str, est: &Viewport, truth: &Viewport) -> Vec<ParameterError> {
    vec![
        dir_err(
            &format!("{prefix}_normal_deg"),
            &Vector3::from(est.normal),
            &Vector3::from(truth.normal),
        ),
        perr(
            &format!("{prefix}_offset_mm"),
            est.offset_m * 1e3,
            truth.offset_m * 1e3,
        ),
        perr(
            &format!("{prefix}_thickness_mm"),
            est.thickness_m * 1e3,
            truth.thickness_m * 1e3,
        ),
    ]
}

/// §4.1.3: the camera viewport `Ω_C` and every board pose from underwater chessboard views,
/// minimising the distance between each corner and its pixel's ray refracted on both
/// interfaces (Fig. 7). The camera is `model`'s (from §4.1.1); the viewport starts from
/// `model.camera_port` (the design).
///
/// # Errors
/// [`CalibError::TooFewViews`] below `options.camera.min_views`; [`CalibError::DegenerateViews`]
/// when the boards are all parallel; [`CalibError::NotConverged`].
pub fn camera_port(
    model: &ScannerModel,
    data: &ScannerData,
    options: &ScannerCalibOptions,
    truth: Option<&ScannerModel>,
) -> Result<(Viewport, StepReport), CalibError> {
    let t0 = Instant::now();
    let required = options.camera.min_views.max(2);
    if data.water_camera.len() < required {
        return Err(CalibError::TooFewViews {
            what: "camera viewport calibration (§4.1.3)",
            usable: data.water_camera.len(),
            required,
            rejected: Vec::new(),
        });
    }
    let object = data.board.object_points();
    let design = Scanner::new(*model)?;
    let mut dirs = Vec::new();
    let mut poses = Vec::new();
    let mut rejected = Vec::new();
    for v in &data.water_camera {
        if v.corners.len() != object.len() {
            rejected.push((
                v.name.clone(),
                format!("{} corners, board has {}", v.corners.len(), object.len()),
            ));
            continue;
        }
        let d = pixel_dirs(&model.camera, &v.corners)?;
        match refracted_pose(&design, &object, &d) {
            Ok((p, _)) => {
                poses.push(p);
                dirs.push(d);
            }
            Err(e) => rejected.push((v.name.clone(), e.to_string())),
        }
    }
    if poses.len() < required {
        return Err(CalibError::TooFewViews {
            what: "camera viewport calibration (§4.1.3)",
            usable: poses.len(),
            required,
            rejected,
        });
    }
    let normals: Vec<Vector3> = poses.iter().map(|p| p.rotation * Vector3::z()).collect();
    check_target_spread(
        &normals,
        options.camera.min_tilt_spread_deg,
        "camera viewport (§4.1.3)",
    )?;
    let base = model.camera_port;
    let nv = poses.len();
    let residual = |x: &[f64]| -> DVector<f64> {
        let port = port_from(&base, &x[..3]);
        let n = 3 * object.len() * nv;
        let Some(sc) = with_camera_port(model, port) else {
            return DVector::from_element(n, 1.0);
        };
        let mut r = Vec::with_capacity(n);
        for (v, d) in dirs.iter().enumerate() {
            let p = &x[3 + 6 * v..3 + 6 * v + 6];
            let pose = pose_from_vectors(
                &Vector3::new(p[0], p[1], p[2]),
                &Vector3::new(p[3], p[4], p[5]),
            );
            corner_offsets(&sc, d, &object, &pose, &mut r);
        }
        DVector::from_vec(r)
    };
    let mut x0 = vec![0.0, 0.0, base.offset_m];
    let mut scale = vec![1e-2, 1e-2, 1e-3];
    for p in &poses {
        let (w, t) = vectors_from_pose(p);
        x0.extend_from_slice(&[w.x, w.y, w.z, t.x, t.y, t.z]);
        scale.extend_from_slice(&[1e-2, 1e-2, 1e-2, 1e-3, 1e-3, 1e-3]);
    }
    let initial = rms(&residual(&x0));
    let (x, r) = least_squares("camera viewport (§4.1.3)", &residual, &x0, &scale)?;
    let port = port_from(&base, &x[..3]);
    // RMS of the 3-D distance (the residual has 3 components per corner).
    let to_distance = 3f64.sqrt() * 1e3;
    let report = StepReport {
        section: "4.1.3",
        name: "camera viewport: normal and offset (and the board poses); thickness from the design",
        residual_name: "rms_ray_to_corner_mm",
        residual: r * to_distance,
        initial_residual: Some(initial * to_distance),
        observations: object.len() * nv,
        views_used: nv,
        rejected,
        errors: truth
            .map(|t| port_errors("camera_port", &port, &t.camera_port))
            .unwrap_or_default(),
        time_s: t0.elapsed().as_secs_f64(),
    };
    Ok((port, report))
}

// ---------------------------------------------------------------------------------------------
// §4.1.4

/// A stripe pixel under water: its refracted ray and the distance along it to the target (the
/// star of Fig. 8).
#[derive(Debug, Clone, Copy)]
struct WaterPoint {
    step: i32,
    ray: Ray,
    depth_m: f64,
}

/// Pentagon-minus-star distances along the camera rays (Fig. 8); 5 cm where the camera ray
/// meets no laser ray of its step.
fn laser_residuals(scanner: &Scanner, pts: &[WaterPoint]) -> DVector<f64> {
    let r: Vec<f64> = pts
        .par_iter()
        .map(|p| match triangulate_ray_ray(scanner, p.step, &p.ray) {
            Ok(t) => (t.point - p.ray.origin).dot(&p.ray.direction) - p.depth_m,
            Err(_) => 0.05,
        })
        .collect();
    DVector::from_vec(r)
}

/// §4.1.4: the laser viewport `Ω_L` from underwater stripes on target planes, with everything
/// else fixed (module docs, Fig. 8). The viewport starts from `model.laser_port` (the design).
/// The laser's distance from the mirror along its central ray, which the in-air data could not
/// give (no line ends in view, see the module docs), is refined with it: under water the
/// refraction of each ray depends on its direction in the sheet, so the virtual source becomes
/// (weakly) visible. Returns `model` with the new viewport and laser position.
///
/// # Errors
/// [`CalibError::TooFewViews`], [`CalibError::NoStripe`], [`CalibError::DegenerateViews`] as for
/// [`in_air_laser`]; [`CalibError::NotConverged`].
pub fn laser_port(
    model: &ScannerModel,
    data: &ScannerData,
    options: &ScannerCalibOptions,
    truth: Option<&ScannerModel>,
) -> Result<(ScannerModel, StepReport), CalibError> {
    let t0 = Instant::now();
    let object = data.board.object_points();
    let scanner = Scanner::new(*model)?;
    let mut rejected = Vec::new();
    let mut normals = Vec::new();
    let mut pts: Vec<WaterPoint> = Vec::new();
    let mut stripes = StripeCount::default();
    for v in &data.water_laser {
        if v.board_corners.len() != object.len() {
            rejected.push((
                v.name.clone(),
                "chessboard corner count differs from the board".to_owned(),
            ));
            continue;
        }
        let dirs = pixel_dirs(&model.camera, &v.board_corners)?;
        let pose = match refracted_pose(&scanner, &object, &dirs) {
            Ok((p, _)) => p,
            Err(e) => {
                rejected.push((v.name.clone(), format!("target pose: {e}")));
                continue;
            }
        };
        let n = pose.rotation * Vector3::z();
        let d = n.dot(&pose.translation.vector);
        normals.push(n);
        for f in stripe_frames(v, options, &mut stripes, &mut rejected) {
            for px in spread(&f.pixels, options.points_per_frame) {
                let Ok(path) = scanner.trace_pixel(&px) else {
                    continue;
                };
                let ray = *path.in_water();
                let den = n.dot(&ray.direction);
                if den.abs() < 1e-6 {
                    continue;
                }
                let t = (d - n.dot(&ray.origin.coords)) / den;
                if t > 0.0 {
                    pts.push(WaterPoint {
                        step: f.step,
                        ray,
                        depth_m: t,
                    });
                }
            }
        }
    }
    check_laser_views(
        "laser viewport calibration (§4.1.4)",
        normals.len(),
        &stripes,
        options,
        &rejected,
    )?;
    check_target_spread(
        &normals,
        options.min_target_spread_deg,
        "laser viewport (§4.1.4)",
    )?;
    let base = model.laser_port;
    let laser0 = model.camera_from_laser.to_pose();
    let x_l = laser0.rotation * Vector3::x();
    let with = |x: &[f64]| -> ScannerModel {
        let mut m = *model;
        m.laser_port = port_from(&base, &x[..3]);
        if x.len() > 3 {
            let mut p = laser0;
            p.translation.vector -= x_l * x[3];
            m.camera_from_laser = PoseRpy::from_pose(&p);
        }
        m
    };
    let residual = |x: &[f64]| -> DVector<f64> {
        match Scanner::new(with(x)) {
            Ok(sc) => laser_residuals(&sc, &pts),
            Err(_) => DVector::from_element(pts.len(), 0.05),
        }
    };
    let x0 = [0.0, 0.0, base.offset_m, 0.0];
    let initial = rms(&residual(&x0));
    let (x, r) = least_squares(
        "laser viewport (§4.1.4)",
        &residual,
        &x0,
        &[1e-2, 1e-2, 1e-3, 1e-3],
    )?;
    let port = port_from(&base, &x[..3]);
    let refined = with(&x);
    let report = StepReport {
        section: "4.1.4",
        name: "laser viewport: normal and offset (thickness from the design); laser focal distance",
        residual_name: "rms_star_to_pentagon_mm",
        residual: r * 1e3,
        initial_residual: Some(initial * 1e3),
        observations: pts.len(),
        views_used: normals.len(),
        rejected,
        errors: truth
            .map(|t| {
                let mut e = port_errors("laser_port", &port, &t.laser_port);
                let g = gauge_fixed(t)
                    .camera_from_laser
                    .to_pose()
                    .translation
                    .vector;
                let f = |m: &ScannerModel| {
                    (m.camera_from_laser.to_pose().translation.vector - g).norm() * 1e3
                };
                e.push(ParameterError {
                    name: "laser_focal_point_mm (gauge-fixed, after §4.1.4)".to_owned(),
                    estimate: 0.0,
                    truth: 0.0,
                    error: f(&refined),
                });
                e
            })
            .unwrap_or_default(),
        time_s: t0.elapsed().as_secs_f64(),
    };
    Ok((refined, report))
}

// ---------------------------------------------------------------------------------------------
// §4.1.5

/// §4.1.5: one elliptic cone per step of `steps`, fitted to points sampled on the calibrated
/// model's laser rays in water (Eqs. 1–2, [`ConeTable::fit_steps`]); in parallel. With the
/// truth, the report scores the cones against the **true** light: the offset of points sampled
/// on the true rays (0.4–1.2 m) from the calibrated cones.
///
/// # Errors
/// [`CalibError::Scanner`] when a cone cannot be fitted.
pub fn fit_cones(
    model: &ScannerModel,
    steps: &StepRange,
    config: &ConeFitConfig,
    truth: Option<&ScannerModel>,
) -> Result<(ConeTable, StepReport), CalibError> {
    let t0 = Instant::now();
    let scanner = Scanner::new(*model)?;
    let fitted = ConeTable::fit_steps(&scanner, steps, config)?;
    let n_pts: usize = fitted.iter().map(|f| f.2.points).sum();
    let sq: f64 = fitted
        .iter()
        .map(|f| f.2.rms_m * f.2.rms_m * f.2.points as f64)
        .sum();
    let mut errors = Vec::new();
    if let Some(t) = truth {
        let ts = Scanner::new(*t)?;
        let (a0, a1) = ts.alpha_range();
        let mut esq = 0.0;
        let mut en = 0usize;
        let mut worst: f64 = 0.0;
        for f in fitted.iter().step_by(15) {
            for k in 0..9 {
                let alpha = a0 + (a1 - a0) * (0.1 + 0.8 * f64::from(k) / 8.0);
                let Ok(p) = ts.trace_laser(f.0, alpha) else {
                    continue;
                };
                for j in 0..5 {
                    let q = p.in_water().at(0.4 + 0.2 * f64::from(j));
                    let e = f.1.offset(&q);
                    esq += e * e;
                    en += 1;
                    worst = worst.max(e.abs());
                }
            }
        }
        if en > 0 {
            errors.push(ParameterError {
                name: "true_light_to_cone_rms_mm (0.4-1.2 m)".to_owned(),
                estimate: 0.0,
                truth: 0.0,
                error: (esq / en as f64).sqrt() * 1e3,
            });
            errors.push(ParameterError {
                name: "true_light_to_cone_max_mm".to_owned(),
                estimate: 0.0,
                truth: 0.0,
                error: worst * 1e3,
            });
        }
    }
    let report = StepReport {
        section: "4.1.5",
        name: "elliptic cones, one per operating step (Eqs. 1-2)",
        residual_name: "rms_cone_fit_mm",
        residual: (sq / n_pts.max(1) as f64).sqrt() * 1e3,
        initial_residual: None,
        observations: n_pts,
        views_used: fitted.len(),
        rejected: Vec::new(),
        errors,
        time_s: t0.elapsed().as_secs_f64(),
    };
    Ok((ConeTable::from_fitted(fitted), report))
}

/// Runs §4.1.1–4.1.5 in order. `nominal` is the design model: it gives what is not calibrated
/// (refractive indices, the laser's aperture and wavelength, the mirror's size, the laser–mirror
/// distance) and the viewports' starting values. With `truth` (simulation), every report scores
/// its parameters.
///
/// # Errors
/// The first failing step's error.
pub fn calibrate_scanner(
    data: &ScannerData,
    nominal: &ScannerModel,
    options: &ScannerCalibOptions,
    truth: Option<&ScannerModel>,
) -> Result<ScannerCalibration, CalibError> {
    nominal.validate()?;
    let (camera, r1) = in_air_camera(data, options, truth)?;
    let (air, r2) = in_air_laser(&camera, data, nominal, options, truth)?;
    let (cport, r3) = camera_port(&air.model, data, options, truth)?;
    let mut m = air.model;
    m.camera_port = cport;
    let (m, r4) = laser_port(&m, data, options, truth)?;
    let (cones, r5) = fit_cones(&m, &options.cone_steps, &options.cone_fit, truth)?;
    Ok(ScannerCalibration {
        model: m,
        cones,
        steps: vec![r1, r2, r3, r4, r5],
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn plane_fit_and_reflection_hand_computed() {
        let pts = [
            Point3::new(0.0, 0.0, 1.0),
            Point3::new(1.0, 0.0, 1.0),
            Point3::new(0.0, 1.0, 1.0),
            Point3::new(1.0, 1.0, 1.0),
        ];
        let (n, d, r, ratio) = fit_plane(&pts).unwrap();
        assert!((n.z.abs() - 1.0).abs() < 1e-12 && (d * n.z - 1.0).abs() < 1e-12);
        assert!(r < 1e-12 && (ratio - 1.0).abs() < 1e-12);
        // z = 1 reflected on the mirror x = 0.5 … stays z = 1; x = 0 reflected on x = 0.5 is
        // x = 1.
        let (n2, d2) = reflect_plane(&Vector3::x(), 0.0, &Vector3::x(), 0.5);
        assert!((n2 + Vector3::x()).norm() < 1e-12 && (d2 + 1.0).abs() < 1e-12);
        let collinear = [
            Point3::new(0.0, 0.0, 1.0),
            Point3::new(1.0, 0.0, 1.0),
            Point3::new(2.0, 0.0, 1.0),
        ];
        assert!(fit_plane(&collinear).unwrap().3 < 1e-9);
    }

    #[test]
    fn plane_model_matches_traced_light() {
        let m = gauge_fixed(&ScannerModel::default());
        let cm = m.mirror.camera_from_mirror.to_pose();
        let cl = m.camera_from_laser.to_pose();
        let n_l = cl.rotation * Vector3::z();
        let pm = PlaneModel {
            rot_m: cm.rotation.to_rotation_matrix(),
            origin: cm.translation.vector,
            rho: m.mirror.step_rad,
            delta: m.mirror.surface_offset_m,
            n_l,
            d_l: n_l.dot(&cl.translation.vector),
        };
        let s = Scanner::new(m.with_transparent_ports()).unwrap();
        for step in [-1000, 0, 600] {
            let (n, d) = pm.out_plane(step);
            for alpha in [-0.3, 0.1] {
                let r = *s.trace_laser(step, alpha).unwrap().in_water();
                for t in [0.3, 0.9] {
                    let e = n.dot(&r.at(t).coords) - d;
                    assert!(e.abs() < 1e-9, "step {step}: {e}");
                }
            }
        }
    }

    #[test]
    fn gauge_fixed_model_sends_the_same_light() {
        // A laser tilted out of the gauge: turning mirror by β and laser by 2β changes no ray
        // after the mirror beyond 2δβ.
        let mut m = ScannerModel::default();
        let cl = m.camera_from_laser.to_pose();
        m.camera_from_laser = PoseRpy::from_pose(&Pose::from_parts(
            cl.translation,
            UnitQuaternion::from_euler_angles(0.0, 0.03, 0.0) * cl.rotation,
        ));
        let g = gauge_fixed(&m);
        let n = g.camera_from_laser.to_pose().rotation * Vector3::z();
        assert!(n.x.abs() < 1e-9, "gauge condition {}", n.x);
        assert!(
            (g.camera_from_laser.to_pose().translation.vector - cl.translation.vector).norm()
                > 1e-4
        );
        let (a, b) = (
            Scanner::new(m.with_transparent_ports()).unwrap(),
            Scanner::new(g.with_transparent_ports()).unwrap(),
        );
        for s in [-1000, 0, 700] {
            for alpha in [-0.3, 0.0, 0.2] {
                let ra = *a.trace_laser(s, alpha).unwrap().in_water();
                let rb = *b.trace_laser(s, alpha).unwrap().in_water();
                assert!((ra.direction.into_inner() - rb.direction.into_inner()).norm() < 1e-4);
                assert!(rb.distance_to_point(&ra.at(0.8)) < 1e-4);
            }
        }
    }
}
