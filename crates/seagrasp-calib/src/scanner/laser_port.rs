//! §4.1.4 of paper 2: the laser viewport.

use super::camera_port::{pixel_dirs, port_from, refracted_pose};
use super::helpers::*;
use super::scoring::*;
use super::*;
use crate::CalibError;
use nalgebra::DVector;
use seagrasp_geometry::{Ray, Vector3};
use seagrasp_scanner::triangulate::triangulate_ray_ray;
use seagrasp_scanner::{PoseRpy, Scanner, ScannerModel};
use std::time::Instant;

// ---------------------------------------------------------------------------------------------
// §4.1.4

/// A stripe pixel under water: its refracted ray and the distance along it to the target (the
/// star of Fig. 8).
#[derive(Debug, Clone, Copy)]
pub(super) struct WaterPoint {
    step: i32,
    ray: Ray,
    depth_m: f64,
}

/// Pentagon-minus-star distances along the camera rays (Fig. 8); 5 cm where the camera ray
/// meets no laser ray of its step.
pub(super) fn laser_residuals(scanner: &Scanner, pts: &[WaterPoint]) -> DVector<f64> {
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
