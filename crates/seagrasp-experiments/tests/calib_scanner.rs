//! The scanner's four-step calibration (paper 2, §4.1) on simulated data: rendered chessboards
//! and stripe frames with noise, a scanner "as built" that differs from its design.
#![allow(clippy::unwrap_used, clippy::print_stdout)] // tests, benches and examples may

use seagrasp_calib::scanner::{
    calibrate_scanner, camera_port, detect_board_views, in_air_laser, laser_port, laser_view,
    LaserView, ScannerCalibOptions, ScannerData, StepReport,
};
use seagrasp_calib::{BoardSpec, CalibError, DetectorConfig};
use seagrasp_experiments::scanner_calibration::{
    as_built, scanner_calibration_data, LaserTargetView, ScannerDataConfig,
};
use seagrasp_scanner::peaks::ExtractConfig;
use seagrasp_scanner::{ScannerModel, StepRange};
use std::sync::OnceLock;

/// The reference scanner at half resolution (640 × 512, fx = 700 px): the same fields of view,
/// a quarter of the pixels, so the test stays fast.
fn design() -> ScannerModel {
    let mut m = ScannerModel::default();
    let k = &mut m.camera.intrinsics;
    k.width_px = 640;
    k.height_px = 512;
    k.fx_px = 700.0;
    k.fy_px = 700.0;
    k.cx_px = 319.5;
    k.cy_px = 255.5;
    m
}

fn to_laser_views(views: &[LaserTargetView], board: &BoardSpec) -> Vec<LaserView> {
    views
        .iter()
        .filter_map(|v| {
            let frames: Vec<(String, i32, &image::GrayImage)> = v
                .frames
                .iter()
                .map(|(s, img)| (format!("step_{s}"), *s, img))
                .collect();
            laser_view(
                &v.name,
                &v.board_image,
                &frames,
                board,
                &DetectorConfig::default(),
                &ExtractConfig::default(),
            )
            .ok()
        })
        .collect()
}

fn data(config: &ScannerDataConfig, truth: &ScannerModel, seed: u64) -> ScannerData {
    let d = scanner_calibration_data(truth, config, seed).unwrap();
    let board = BoardSpec {
        cols: d.board.cols,
        rows: d.board.rows,
        square_m: d.board.square_m,
    };
    let imgs =
        |v: &[seagrasp_experiments::calibration::BoardView]| -> Vec<(String, image::GrayImage)> {
            v.iter()
                .map(|b| (b.name.clone(), b.image.clone()))
                .collect()
        };
    let (air_camera, _) =
        detect_board_views(&imgs(&d.air_camera), &board, &DetectorConfig::default());
    let (water_camera, _) =
        detect_board_views(&imgs(&d.water_camera), &board, &DetectorConfig::default());
    ScannerData {
        board,
        width_px: truth.camera.intrinsics.width_px,
        height_px: truth.camera.intrinsics.height_px,
        air_camera,
        air_laser: to_laser_views(&d.air_laser, &board),
        water_camera,
        water_laser: to_laser_views(&d.water_laser, &board),
    }
}

fn options() -> ScannerCalibOptions {
    ScannerCalibOptions {
        cone_steps: StepRange::centred(1125, 12).unwrap(),
        ..ScannerCalibOptions::default()
    }
}

fn err(report: &StepReport, name: &str) -> f64 {
    report
        .errors
        .iter()
        .find(|e| e.name.starts_with(name))
        .unwrap_or_else(|| panic!("no {name} in {:?}", report.errors))
        .error
}

/// The data set shared by the tests (rendering it takes a few seconds): the half-resolution
/// scanner as built with seed 11, 12 + 12 boards, 6 + 6 targets × 9 steps, noise on.
fn shared() -> &'static (ScannerModel, ScannerData) {
    static DATA: OnceLock<(ScannerModel, ScannerData)> = OnceLock::new();
    DATA.get_or_init(|| {
        let truth = as_built(&design(), 11);
        let d = data(&ScannerDataConfig::default(), &truth, 21);
        (truth, d)
    })
}

fn print(r: &StepReport) {
    eprintln!(
        "§{} {}: {} = {:.4} (start {:?}), {} obs, {} views, {:.2} s",
        r.section,
        r.name,
        r.residual_name,
        r.residual,
        r.initial_residual,
        r.observations,
        r.views_used,
        r.time_s
    );
    for e in &r.errors {
        eprintln!(
            "    {:55} est {:12.6} truth {:12.6} err {:.6}",
            e.name, e.estimate, e.truth, e.error
        );
    }
}

#[test]
fn four_steps_recover_the_as_built_scanner() {
    let (truth, d) = shared();
    let cal = calibrate_scanner(d, &design(), &options(), Some(truth)).unwrap();
    cal.steps.iter().for_each(print);
    let [r1, r2, r3, r4, r5] = &cal.steps[..] else {
        panic!("five reports");
    };
    // §4.1.1 — at half resolution, 12 views and the 6 targets' boards.
    assert!(r1.residual < 0.15, "rms {} px", r1.residual);
    assert!(err(r1, "fx_px") < 0.001 * 700.0 && err(r1, "fy_px") < 0.001 * 700.0);
    assert!(err(r1, "cx_px") < 1.0 && err(r1, "cy_px") < 1.0);
    // §4.1.2. At half resolution the camera's residual errors (a few tenths of a pixel in the
    // principal point, the usual k2–k3 trade) tilt the step planes by ~0.03°, and the axis,
    // found where planes 4° apart meet, amplifies that ~10×: the axis and the plane normals are
    // held to tenths of a degree, the light that leaves the mirror (what triangulation uses) to
    // tenths of a millimetre. The focal point's distance is the design's (module docs): not
    // asserted. The full-size camera does better (ARCHITECTURE.md).
    assert!(r2.residual < r2.initial_residual.unwrap() + 1e-9);
    assert!(err(r2, "rho_udeg") / 7987.0 < 3e-3, "rho");
    assert!(err(r2, "mirror_axis_deg") < 0.6);
    assert!(err(r2, "mirror_normal_step0_deg") < 0.5);
    assert!(err(r2, "laser_plane_normal_deg") < 0.8);
    assert!(err(r2, "mirror_axis_position_mm") < 4.0);
    assert!(err(r2, "outgoing_light_plane_rms_mm") < 0.4);
    // §4.1.3 and §4.1.4: the viewports' normals and offsets (thicknesses are the design's).
    assert!(err(r3, "camera_port_normal_deg") < 0.3);
    assert!(err(r3, "camera_port_offset_mm") < 2.0);
    assert!(r3.residual < 0.1, "ray-to-corner {} mm", r3.residual);
    assert!(err(r4, "laser_port_normal_deg") < 0.5);
    assert!(err(r4, "laser_port_offset_mm") < 1.0);
    assert!(r4.residual < r4.initial_residual.unwrap());
    // §4.1.5: the cones of the calibrated model against the true light in water.
    assert_eq!(r5.views_used, 12);
    assert!(r5.residual < 0.05, "cone fit {} mm", r5.residual);
    assert!(err(r5, "true_light_to_cone_rms_mm") < 1.0);
}

#[test]
fn no_views_too_few_views_and_too_few_steps_are_named() {
    let (truth, d) = shared();
    let o = options();
    // No usable views at all (an empty folder).
    let empty = ScannerData {
        air_camera: Vec::new(),
        air_laser: Vec::new(),
        water_camera: Vec::new(),
        water_laser: Vec::new(),
        ..d.clone()
    };
    let e = calibrate_scanner(&empty, &design(), &o, None).unwrap_err();
    assert!(
        matches!(e, CalibError::TooFewViews { usable: 0, .. }),
        "{e}"
    );
    // One target pose only.
    let one = ScannerData {
        air_laser: d.air_laser[..1].to_vec(),
        ..d.clone()
    };
    let e = in_air_laser(&truth.camera, &one, &design(), &o, None).unwrap_err();
    assert!(
        matches!(
            e,
            CalibError::TooFewViews {
                usable: 1,
                required: 2,
                ..
            }
        ),
        "{e}"
    );
    assert!(e.to_string().contains("§4.1.2"), "{e}");
    // Stripes at two galvanometer steps only.
    let mut two = d.clone();
    for v in &mut two.air_laser {
        v.frames.retain(|f| f.step == 0 || f.step == 250);
    }
    let e = in_air_laser(&truth.camera, &two, &design(), &o, None).unwrap_err();
    assert!(
        matches!(
            e,
            CalibError::TooFewSteps {
                usable: 2,
                required: 3,
                ..
            }
        ),
        "{e}"
    );
    // No stripe anywhere (laser off).
    let mut dark = d.clone();
    for v in dark.air_laser.iter_mut().chain(dark.water_laser.iter_mut()) {
        for f in &mut v.frames {
            f.pixels.clear();
        }
    }
    let e = in_air_laser(&truth.camera, &dark, &design(), &o, None).unwrap_err();
    assert!(matches!(e, CalibError::NoStripe { frames: 54, .. }), "{e}");
    let e = laser_port(truth, &dark, &o, None).unwrap_err();
    assert!(matches!(e, CalibError::NoStripe { .. }), "{e}");
}

#[test]
fn parallel_targets_are_a_degenerate_pose_set() {
    let (truth, d) = shared();
    let o = options();
    // The same target pose three times: every target plane parallel.
    let same = ScannerData {
        air_laser: vec![d.air_laser[0].clone(); 3],
        water_laser: vec![d.water_laser[0].clone(); 3],
        water_camera: vec![d.water_camera[0].clone(); 4],
        ..d.clone()
    };
    let e = in_air_laser(&truth.camera, &same, &design(), &o, None).unwrap_err();
    assert!(matches!(e, CalibError::DegenerateViews { .. }), "{e}");
    assert!(e.to_string().contains("parallel"), "{e}");
    let e = laser_port(truth, &same, &o, None).unwrap_err();
    assert!(matches!(e, CalibError::DegenerateViews { .. }), "{e}");
    let e = camera_port(truth, &same, &o, None).unwrap_err();
    assert!(matches!(e, CalibError::DegenerateViews { .. }), "{e}");
}

#[test]
fn calibration_is_deterministic() {
    let (truth, d) = shared();
    let o = ScannerCalibOptions {
        cone_steps: StepRange::centred(1000, 3).unwrap(),
        ..options()
    };
    let a = calibrate_scanner(d, &design(), &o, Some(truth)).unwrap();
    let b = calibrate_scanner(d, &design(), &o, Some(truth)).unwrap();
    assert_eq!(a.model, b.model);
}
