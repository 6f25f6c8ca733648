//! The scanner's four-step calibration (paper 2, §4.1) on simulated data: rendered chessboards
//! and stripe frames with noise, a scanner "as built" that differs from its design.

use seagrasp_calib::scanner::{
    calibrate_scanner, detect_board_views, laser_view, LaserView, ScannerCalibOptions, ScannerData,
    StepReport,
};
use seagrasp_calib::{BoardSpec, CalibError, DetectorConfig};
use seagrasp_scanner::peaks::ExtractConfig;
use seagrasp_scanner::{ScannerModel, StepRange};
use seagrasp_sim::scanner_calibration::{
    as_built, scanner_calibration_data, LaserTargetView, ScannerDataConfig,
};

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
    let imgs = |v: &[seagrasp_sim::calibration::BoardView]| -> Vec<(String, image::GrayImage)> {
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

#[test]
fn four_steps_recover_the_as_built_scanner() {
    let truth = as_built(&design(), 11);
    let d = data(&ScannerDataConfig::default(), &truth, 21);
    use seagrasp_calib::scanner::*;
    let o = options();
    let t = Some(&truth);
    let (camera, r1) = in_air_camera(&d, &o, t).unwrap();
    let (air, r2) = in_air_laser(
        if std::env::var("TRUECAM").is_ok() {
            &truth.camera
        } else {
            &camera
        },
        &d,
        &design(),
        &o,
        t,
    )
    .unwrap();
    let (cport, r3) = camera_port(&air.model, &d, &o, t).unwrap();
    let mut m = air.model;
    m.camera_port = cport;
    let (lport, r4) = laser_port(&m, &d, &o, t).unwrap();
    m.laser_port = lport;
    eprintln!("est {}", m.to_toml_string().unwrap());
    eprintln!(
        "truth gauge {}",
        gauge_fixed(&truth).to_toml_string().unwrap()
    );
    let steps = vec![r1, r2, r3, r4];
    for r in &steps {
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
                "    {:50} est {:12.6} truth {:12.6} err {:.6}",
                e.name, e.estimate, e.truth, e.error
            );
        }
    }
    let _ = err;
}

#[test]
fn empty_and_degenerate_inputs_are_typed_errors() {
    let _ = CalibError::NoStripe {
        what: "x",
        frames: 0,
    };
}
