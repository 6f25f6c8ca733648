//! `seagrasp calibrate …` and `seagrasp sim calibration-data`, run as a user would.
#![allow(clippy::unwrap_used, clippy::print_stdout)] // tests, benches and examples may

use seagrasp_experiments::calibration::{calibration_board, calibration_camera, camera_views};
use seagrasp_geometry::Pose;
use seagrasp_sim::board::{BoardImaging, BoardRenderer};
use std::path::{Path, PathBuf};
mod common;

use common::{fails_cleanly, json};

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("seagrasp-calib-cli-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

#[test]
fn camera_calibration_json_and_files() {
    let dir = tmp("views");
    let views = camera_views(
        &calibration_camera(),
        &calibration_board(),
        &BoardImaging::default(),
        8,
        5,
    )
    .unwrap();
    for v in &views {
        v.image.save(dir.join(&v.name)).unwrap();
    }
    let out = tmp("out");
    let v = json(&[
        "calibrate",
        "camera",
        "--images",
        s(&dir),
        "--board",
        "9x6",
        "--square",
        "0.025",
        "--out",
        s(&out),
        "--json",
    ]);
    let truth = calibration_camera().intrinsics;
    let fx = v["fx"].as_f64().unwrap();
    assert!((fx - truth.fx_px).abs() / truth.fx_px < 5e-3, "fx {fx}");
    assert!(v["rms_px"].as_f64().unwrap() < 0.2);
    assert_eq!(v["dist"].as_array().unwrap().len(), 5);
    assert_eq!(v["views_used"].as_u64(), Some(8));
    for f in [
        "camera_info.yaml",
        "opencv.yaml",
        "camera.toml",
        "residuals.png",
        "coverage.png",
        "report.json",
    ] {
        assert!(out.join(f).is_file(), "{f} missing");
    }
    // The written camera_info is what the JSON reported.
    let text = std::fs::read_to_string(out.join("camera_info.yaml")).unwrap();
    assert!(text.contains(&format!("{fx:?}")), "{text}");
}

#[test]
fn bad_camera_inputs_name_what_is_missing() {
    let empty = tmp("empty");
    fails_cleanly(
        &[
            "calibrate",
            "camera",
            "--images",
            s(&empty),
            "--board",
            "9x6",
            "--square",
            "0.025",
        ],
        &["no PNG or JPEG images", s(&empty)],
    );
    fails_cleanly(
        &[
            "calibrate",
            "camera",
            "--images",
            s(&empty),
            "--board",
            "9by6",
            "--square",
            "0.025",
        ],
        &["--board", "COLSxROWS"],
    );
    fails_cleanly(
        &[
            "calibrate",
            "camera",
            "--images",
            s(&empty),
            "--board",
            "9x6",
            "--square",
            "-1",
        ],
        &["square"],
    );
    // No usable board: blank images.
    let blank = tmp("blank");
    for i in 0..3 {
        image::GrayImage::from_pixel(320, 240, image::Luma([90]))
            .save(blank.join(format!("b{i}.png")))
            .unwrap();
    }
    fails_cleanly(
        &[
            "calibrate",
            "camera",
            "--images",
            s(&blank),
            "--board",
            "9x6",
            "--square",
            "0.025",
        ],
        &[
            "0 usable view(s), need at least 3",
            "b0.png: no chessboard corners found",
        ],
    );
    // Too few views.
    let few = tmp("few");
    let views = camera_views(
        &calibration_camera(),
        &calibration_board(),
        &BoardImaging::default(),
        2,
        9,
    )
    .unwrap();
    for v in &views {
        v.image.save(few.join(&v.name)).unwrap();
    }
    fails_cleanly(
        &[
            "calibrate",
            "camera",
            "--images",
            s(&few),
            "--board",
            "9x6",
            "--square",
            "0.025",
        ],
        &["2 usable view(s), need at least 3"],
    );
    // Wrong board size: the 9×6 board looked for as 5×4 is a larger grid.
    fails_cleanly(
        &[
            "calibrate",
            "camera",
            "--images",
            s(&few),
            "--board",
            "5x4",
            "--square",
            "0.025",
        ],
        &["larger than the expected 5×4"],
    );
    // Degenerate: every view parallel to the image plane.
    let par = tmp("parallel");
    let cam = calibration_camera();
    let r = BoardRenderer::new(cam, BoardImaging::default()).unwrap();
    for i in 0..4u32 {
        let pose = Pose::translation(
            -0.12 + 0.02 * f64::from(i),
            -0.07,
            0.4 + 0.05 * f64::from(i),
        );
        r.render(&calibration_board(), &pose, u64::from(i))
            .save(par.join(format!("p{i}.png")))
            .unwrap();
    }
    fails_cleanly(
        &[
            "calibrate",
            "camera",
            "--images",
            s(&par),
            "--board",
            "9x6",
            "--square",
            "0.025",
        ],
        &["degenerate view set", "parallel"],
    );
}

#[test]
fn simulated_data_sets_and_arm_calibration() {
    let dir = tmp("data");
    let m = json(&[
        "sim",
        "calibration-data",
        "--out",
        s(&dir),
        "--views",
        "8",
        "--marker-poses",
        "18",
        "--skip-scanner",
        "--json",
    ]);
    assert_eq!(m["datasets"]["camera"]["images"].as_u64(), Some(8));
    assert!(
        dir.join("arm-fixed/samples.csv").is_file()
            && dir.join("arm-pantilt/pan_tilt.toml").is_file()
    );
    let v = json(&[
        "calibrate",
        "arm",
        "--data",
        s(&dir.join("arm-fixed")),
        "--json",
    ]);
    assert_eq!(v["observations"].as_u64(), Some(18));
    let e = &v["error_vs_truth"]["base_from_camera"];
    // Few poses here (the library's tests check the 1 mm / 0.1° requirement with 40): the CLI
    // must still land within a few millimetres.
    assert!(e["translation_mm"].as_f64().unwrap() < 3.0, "{v}");
    assert!(e["rotation_deg"].as_f64().unwrap() < 0.3, "{v}");
    let bad = tmp("arm-bad");
    fails_cleanly(&["calibrate", "arm", "--data", s(&bad)], &["setup.json"]);
}
