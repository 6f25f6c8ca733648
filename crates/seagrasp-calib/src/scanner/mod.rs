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

use crate::camera::{CalibrationOptions, View};
use crate::chessboard::{detect_chessboard, BoardSpec, DetectorConfig};
use crate::CalibError;
use image::GrayImage;
use rayon::prelude::*;
use seagrasp_geometry::Point2;
use seagrasp_scanner::cone::ConeFitConfig;
use seagrasp_scanner::peaks::{extract_rows, ExtractConfig};
use seagrasp_scanner::{ConeTable, ScannerModel, StepRange};
use serde::Serialize;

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

mod camera_port;
mod cones;
mod helpers;
mod in_air_camera;
mod in_air_laser;
mod laser_port;
mod scoring;

pub use camera_port::camera_port;
pub use cones::fit_cones;
pub use in_air_camera::in_air_camera;
pub use in_air_laser::{in_air_laser, InAirLaser};
pub use laser_port::laser_port;
pub use scoring::gauge_fixed;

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
