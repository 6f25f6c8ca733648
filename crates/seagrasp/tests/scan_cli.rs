//! `seagrasp scan` and `seagrasp experiment prism|peaks|framerate`, run as a user would.
#![allow(clippy::unwrap_used, clippy::print_stdout)] // tests, benches and examples may

use seagrasp_scanner::PointCloud;
use serde_json::Value;
use std::process::Command;

fn run(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_seagrasp"))
        .args(args)
        .output()
        .expect("run seagrasp")
}

fn json_of(args: &[&str]) -> Value {
    let out = run(args);
    assert!(
        out.status.success(),
        "seagrasp {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("JSON on stdout")
}

#[test]
fn scan_writes_a_readable_cloud_frames_png_and_model() {
    let dir = std::env::temp_dir().join(format!("seagrasp-scan-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let ply = dir.join("cloud.ply");
    let png = dir.join("cloud.png");
    let frames = dir.join("frames");
    let model = dir.join("scanner.toml");
    let p = |x: &std::path::Path| x.to_str().unwrap().to_string();
    let (ply_s, png_s, frames_s, model_s) = (p(&ply), p(&png), p(&frames), p(&model));
    let v = json_of(&[
        "scan",
        "--scene",
        "prism",
        "--out",
        &ply_s,
        "--steps",
        "24",
        "--frames",
        &frames_s,
        "--png",
        &png_s,
        "--save-model",
        &model_s,
        "--json",
    ]);
    let n = v["points"].as_u64().unwrap() as usize;
    assert!(n > 5000, "{v}");
    assert_eq!(v["frames"], 24);
    assert_eq!(PointCloud::load_ply(&ply).unwrap().len(), n);
    assert_eq!(std::fs::read_dir(&frames).unwrap().count(), 24);
    assert!(std::fs::metadata(&png).unwrap().len() > 10_000);
    assert!(
        v["cone_vs_ray_ray_m"]["max"].as_f64().unwrap() < 1e-4,
        "{v}"
    );
    // The saved model loads back; a bad value is named with its field.
    let text = std::fs::read_to_string(&model).unwrap();
    let bad = dir.join("bad.toml");
    std::fs::write(&bad, text.replace("n_water = 1.333", "n_water = 0.5")).unwrap();
    let out = run(&[
        "scan",
        "--scene",
        "prism",
        "--out",
        &ply_s,
        "--model",
        bad.to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success() && err.contains("media.n_water") && !err.contains("panicked"),
        "{err}"
    );
    let out = run(&[
        "scan",
        "--scene",
        "prism",
        "--out",
        &p(&dir.join("c.xyz")),
        "--steps",
        "2",
    ]);
    assert!(!out.status.success() && String::from_utf8_lossy(&out.stderr).contains(".ply or .pcd"));
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn prism_experiment_json_has_the_paper_fields() {
    let out = run(&[
        "experiment",
        "prism",
        "--poses",
        "1",
        "--steps",
        "40",
        "--json",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    // The keys in the order.
    assert!(out
        .stdout
        .starts_with(b"{\"poses\":1,\"edge_error_mm\":{\"mean\":"));
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["poses"], 1);
    assert!(v["edge_error_mm"]["mean"].as_f64().unwrap() < 1.0, "{v}");
    assert!(v["angle_error_deg"]["mean"].as_f64().unwrap() < 0.2, "{v}");
    assert!(v["edge_error_mm"]["sd"].is_number() && v["angle_error_deg"]["sd"].is_number());
}

#[test]
fn framerate_and_peaks_experiments() {
    let v = json_of(&["experiment", "framerate", "--json"]);
    let rows = v["rows"].as_array().unwrap();
    let full = rows[0]["scan_rate_hz"].as_f64().unwrap();
    assert!((full - 0.09).abs() < 0.005, "{full}");
    assert!(v["step_deg_for_6hz"].as_f64().unwrap() < 1.0);
    let v = json_of(&["experiment", "peaks", "--trials", "200", "--json"]);
    assert_eq!(v["rows"].as_array().unwrap().len(), 21);
}
