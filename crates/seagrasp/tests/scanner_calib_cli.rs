//! `seagrasp sim calibration-data --scanner-only` and `seagrasp calibrate scanner`, run as a
//! user would (paper 2, §4.1).
#![allow(clippy::unwrap_used, clippy::print_stdout)] // tests, benches and examples may

use seagrasp_scanner::ScannerModel;
use std::path::{Path, PathBuf};
mod common;

use common::{fails_cleanly, json};

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!(
        "seagrasp-scanner-cli-{}-{name}",
        std::process::id()
    ));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// The reference scanner at half resolution, so the rendering stays quick.
fn small_design(dir: &Path) -> PathBuf {
    let mut m = ScannerModel::default();
    let k = &mut m.camera.intrinsics;
    k.width_px = 640;
    k.height_px = 512;
    k.fx_px = 700.0;
    k.fy_px = 700.0;
    k.cx_px = 319.5;
    k.cy_px = 255.5;
    let p = dir.join("design.toml");
    m.save_toml(&p).unwrap();
    p
}

#[test]
fn scanner_data_set_and_calibration() {
    let work = tmp("work");
    let design = small_design(&work);
    let dir = work.join("data");
    let m = json(&[
        "sim",
        "calibration-data",
        "--out",
        s(&dir),
        "--scanner-only",
        "--scanner-model",
        s(&design),
        "--scanner-views",
        "8",
        "--scanner-poses",
        "6",
        "--scanner-steps",
        "9",
        "--json",
    ]);
    // 8 + 8 boards, 6 + 6 targets × (board + 9 stripes).
    assert_eq!(
        m["datasets"]["scanner"]["images"].as_u64(),
        Some(16 + 12 * 10)
    );
    for f in [
        "rig.toml",
        "truth.toml",
        "board.json",
        "air-laser/frames.csv",
        "water-laser/pose_05/step_+1000.png",
        "water-camera/board_007.png",
    ] {
        assert!(dir.join("scanner").join(f).is_file(), "{f}");
    }
    let out = work.join("calibrated.toml");
    let v = json(&[
        "calibrate",
        "scanner",
        "--data",
        s(&dir),
        "--out",
        s(&out),
        "--json",
    ]);
    let steps = v["steps"].as_array().unwrap();
    let sections: Vec<&str> = steps
        .iter()
        .map(|r| r["section"].as_str().unwrap())
        .collect();
    assert_eq!(sections, ["4.1.1", "4.1.2", "4.1.3", "4.1.4", "4.1.5"]);
    assert!(
        steps[0]["rms_reprojection_px"].as_f64().unwrap() < 0.2,
        "{v}"
    );
    // Scored against truth.toml: few views here, so loose bounds (the library's tests hold the
    // stated tolerances on more data).
    let e = |i: usize, n: &str| steps[i]["errors"][n]["error"].as_f64().unwrap();
    assert!(e(0, "fx_px") < 3.0, "{v}");
    assert!(e(1, "rho_udeg_per_step") < 40.0, "{v}");
    assert!(
        e(1, "outgoing_light_plane_rms_mm (gauge-free, 0.4-0.9 m)") < 1.0,
        "{v}"
    );
    assert!(e(2, "camera_port_normal_deg") < 1.0, "{v}");
    assert!(e(3, "laser_port_offset_mm") < 3.0, "{v}");
    // The written model loads, and is the one reported.
    let cal = ScannerModel::from_toml_file(&out).unwrap();
    let reported: ScannerModel = serde_json::from_value(v["model"].clone()).unwrap();
    assert!((cal.mirror.step_rad - reported.mirror.step_rad).abs() < 1e-15);
    let truth = ScannerModel::from_toml_file(&dir.join("scanner/truth.toml")).unwrap();
    assert!((cal.mirror.step_rad / truth.mirror.step_rad - 1.0).abs() < 5e-3);
    // The calibration fits k3 (≠ 0 here), which Kalibr's radtan model cannot hold: --camchain
    // is refused by name, after the model was written.
    std::fs::remove_file(&out).unwrap();
    let camchain = work.join("camchain.yaml");
    common::fails_cleanly(
        &[
            "calibrate",
            "scanner",
            "--data",
            s(&dir),
            "--out",
            s(&out),
            "--camchain",
            s(&camchain),
        ],
        &["--camchain", "distortion.k3", "radtan"],
    );
    assert!(cal.camera.distortion.k3 != 0.0);
    assert!(out.is_file() && !camchain.exists());
}

#[test]
fn bad_scanner_folders_name_what_is_missing() {
    let empty = tmp("empty");
    fails_cleanly(
        &["calibrate", "scanner", "--data", s(&empty)],
        &["rig.toml", "air-camera"],
    );
    // A rig and a board but no images: the camera step says it has no views.
    let bare = tmp("bare");
    small_design(&bare);
    std::fs::rename(bare.join("design.toml"), bare.join("rig.toml")).unwrap();
    std::fs::write(
        bare.join("board.json"),
        r#"{"cols": 9, "rows": 6, "square_m": 0.025}"#,
    )
    .unwrap();
    for d in ["air-camera", "water-camera", "air-laser", "water-laser"] {
        std::fs::create_dir_all(bare.join(d)).unwrap();
        std::fs::write(
            bare.join(d).join("frames.csv"),
            "view,board_image,stripe_image,step\n",
        )
        .unwrap();
    }
    fails_cleanly(
        &["calibrate", "scanner", "--data", s(&bare)],
        &["0 usable view(s)", "camera calibration"],
    );
    // A frames.csv whose step is not a number names the file, line and field.
    std::fs::write(
        bare.join("air-laser/frames.csv"),
        "view,board_image,stripe_image,step\npose_00,pose_00/board.png,pose_00/s.png,ten\n",
    )
    .unwrap();
    fails_cleanly(
        &["calibrate", "scanner", "--data", s(&bare)],
        &["frames.csv line 2", "step", "ten"],
    );
    let bad_board = tmp("bad-board");
    small_design(&bad_board);
    std::fs::rename(bad_board.join("design.toml"), bad_board.join("rig.toml")).unwrap();
    std::fs::write(
        bad_board.join("board.json"),
        r#"{"cols": 1, "rows": 6, "square_m": 0.025}"#,
    )
    .unwrap();
    fails_cleanly(
        &["calibrate", "scanner", "--data", s(&bad_board)],
        &["board.json", "1x6"],
    );
}

#[test]
fn prism_with_the_calibrated_model() {
    // The half-resolution design keeps this quick; the prism is measured with the model
    // calibrated on simulated data of the scanner as built, the scene rendered with the truth.
    let work = tmp("prism");
    let design = small_design(&work);
    let v = json(&[
        "experiment",
        "prism",
        "--calibrated",
        "--model",
        s(&design),
        "--poses",
        "1",
        "--steps",
        "60",
        "--json",
    ]);
    assert_eq!(v["calibrated"], true);
    let steps = v["calibration"]["steps"].as_array().unwrap();
    assert_eq!(steps.len(), 5);
    assert_eq!(
        steps[4]["views_used"].as_u64(),
        Some(60),
        "one cone per scan line"
    );
    assert!(v["edge_error_mm"]["mean"].as_f64().unwrap() < 1.0, "{v}");
    assert!(v["angle_error_deg"]["mean"].as_f64().unwrap() < 0.2, "{v}");
}
