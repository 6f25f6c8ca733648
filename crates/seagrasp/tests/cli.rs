//! The `seagrasp` binary, run as a user would.
#![allow(clippy::unwrap_used, clippy::print_stdout)] // tests, benches and examples may

use serde_json::Value;
use std::path::PathBuf;
mod common;

use common::{fails_cleanly, json, seagrasp};

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("seagrasp-cli-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn vec3(v: &Value) -> [f64; 3] {
    let a = v.as_array().unwrap();
    [
        a[0].as_f64().unwrap(),
        a[1].as_f64().unwrap(),
        a[2].as_f64().unwrap(),
    ]
}

#[test]
fn fk_json_matches_table_ii_by_hand() {
    // At q = 0 the arm is stretched along base x: frame 8 sits at x = 50.1 + 112 + 80 + 50.1·0
    // … = 0.395 m (see seagrasp-arm's FK tests for the row-by-row derivation), y = −0.025,
    // z = 0.1454 + 0.08 = 0.2254; its x axis is base x, y = −y, z = −z.
    let v = json(&["arm", "fk", "--q", "0,0,0,0", "--frame", "camera", "--json"]);
    assert_eq!(v["frame"], 8);
    let p = vec3(&v["position"]);
    for (a, b) in p.iter().zip([0.395, -0.025, 0.2254]) {
        assert!((a - b).abs() < 1e-12, "{p:?}");
    }
    let r = v["rotation"].as_array().unwrap();
    let expected = [[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]];
    for (row, e) in r.iter().zip(expected) {
        for (a, b) in vec3(row).iter().zip(e) {
            assert!((a - b).abs() < 1e-12);
        }
    }
    // Frame numbers work too; the gripper option moves frame 10 on its 40 mm circle.
    let g0 = vec3(&json(&["arm", "fk", "--q", "0,0,0,0", "--frame", "10", "--json"])["position"]);
    let g1 = vec3(
        &json(&[
            "arm",
            "fk",
            "--q",
            "0,0,0,0",
            "--frame",
            "10",
            "--gripper",
            "0.6",
            "--json",
        ])["position"],
    );
    let d = ((g0[0] - g1[0]).powi(2) + (g0[1] - g1[1]).powi(2) + (g0[2] - g1[2]).powi(2)).sqrt();
    // Chord of a 40 mm circle for a 0.3 rad turn: 2 · 0.04 · sin(0.15).
    assert!((d - 2.0 * 0.04 * 0.15f64.sin()).abs() < 1e-9, "{d}");
}

#[test]
fn a_urdf_arm_gives_the_same_fk_json_at_its_link_frames() {
    // SeaArm-2's shipped URDF against its DH preset, link names as frames; and the URDF the
    // CLI writes read back by the CLI.
    let urdf = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../seagrasp-arm/arms/seaarm2.urdf"
    );
    let written = tmp("urdf").join("seaarm2.urdf");
    let text = seagrasp(&["arm", "show", "--urdf"]);
    assert!(text.status.success());
    std::fs::write(&written, &text.stdout).unwrap();
    let q = "0.3,0.9,-1.4,0.5";
    let fk = |arm: &str, frame: &str| {
        json(&[
            "arm",
            "fk",
            "--arm",
            arm,
            "--q",
            q,
            "--gripper",
            "0.7",
            "--frame",
            frame,
            "--json",
        ])
    };
    for frame in ["camera", "gripper"] {
        let dh = fk("seaarm2", frame);
        for file in [urdf, written.to_str().unwrap()] {
            let u = fk(file, frame);
            assert_eq!(u["frame_name"], frame);
            for (a, b) in vec3(&u["position"]).iter().zip(vec3(&dh["position"])) {
                assert!((a - b).abs() < 1e-12);
            }
            for (ra, rb) in u["rotation"]
                .as_array()
                .unwrap()
                .iter()
                .zip(dh["rotation"].as_array().unwrap())
            {
                for (a, b) in vec3(ra).iter().zip(vec3(rb)) {
                    assert!((a - b).abs() < 1e-12);
                }
            }
        }
    }
    // An unknown link is refused naming the valid ones; --tip on a TOML arm is refused.
    fails_cleanly(
        &["arm", "fk", "--arm", urdf, "--q", q, "--frame", "nowhere"],
        &["camera"],
    );
    fails_cleanly(&["arm", "fk", "--q", q, "--tip", "x"], &["URDF arms only"]);
    std::fs::remove_file(written).unwrap();
}

#[test]
fn jacobian_json_matches_finite_differences_of_fk_json() {
    let q = [0.2, 0.5, -0.9, 0.3];
    let qs = |q: &[f64]| {
        q.iter()
            .map(|v| format!("{v}"))
            .collect::<Vec<_>>()
            .join(",")
    };
    let v = json(&[
        "arm",
        "jacobian",
        "--q",
        &qs(&q),
        "--frame",
        "gripper",
        "--json",
    ]);
    let j = v["jacobian"].as_array().unwrap();
    assert_eq!(j.len(), 6);
    assert_eq!(j[0].as_array().unwrap().len(), 4);
    let h = 1e-6;
    for col in 0..4 {
        let (mut qp, mut qm) = (q, q);
        qp[col] += h;
        qm[col] -= h;
        let pp = vec3(
            &json(&["arm", "fk", "--q", &qs(&qp), "--frame", "gripper", "--json"])["position"],
        );
        let pm = vec3(
            &json(&["arm", "fk", "--q", &qs(&qm), "--frame", "gripper", "--json"])["position"],
        );
        for row in 0..3 {
            let fd = (pp[row] - pm[row]) / (2.0 * h);
            let jv = j[row][col].as_f64().unwrap();
            assert!(
                (fd - jv).abs() < 1e-6,
                "J[{row}][{col}] = {jv}, finite difference {fd}"
            );
        }
    }
}

#[test]
fn bad_arguments_give_clear_errors_not_panics() {
    fails_cleanly(&["arm", "fk", "--q", "0,0", "--frame", "camera"], &["4"]);
    fails_cleanly(&["arm", "fk", "--q", "0,abc,0,0"], &["abc"]);
    fails_cleanly(
        &["arm", "fk", "--q", "0,0,0,0", "--frame", "elbow"],
        &["elbow"],
    );
    fails_cleanly(&["arm", "fk", "--q", "0,0,0,0", "--frame", "42"], &["42"]);
    fails_cleanly(
        &["arm", "fk", "--arm", "no-such-arm.toml", "--q", "0,0,0,0"],
        &["no-such-arm.toml"],
    );
    fails_cleanly(
        &["sim", "render", "--scene", "atlantis"],
        &["atlantis", "pool-fish"],
    );
    fails_cleanly(&["sim", "render", "--q", "0,9,0,0"], &["limits"]);
    let dir = tmp("badscene");
    let bad = dir.join("bad.toml");
    std::fs::write(
        &bad,
        "[camera.model.intrinsics]\nwidth_px = -640\nheight_px = 480\nfx_px = 500.0\nfy_px = 500.0\ncx_px = 320.0\ncy_px = 240.0\n",
    )
    .unwrap();
    let bad_s = bad.display().to_string();
    fails_cleanly(
        &["sim", "render", "--scene", &bad_s],
        &["bad.toml", "camera.model.intrinsics.width_px", "-640"],
    );
    std::fs::write(&bad, "[[objects]]\nkind = \"fish\"\nlength_m = -0.2\n").unwrap();
    fails_cleanly(
        &["sim", "render", "--scene", &bad_s],
        &["bad.toml", "objects[0].length_m", "-0.2"],
    );
    let arm = dir.join("arm.toml");
    std::fs::write(&arm, "name = \"x\"\n[[joints]]\nname = \"q1\"\nlower_rad = 1.0\nupper_rad = \"two\"\nmax_velocity_rad_s = 1.0\n").unwrap();
    fails_cleanly(
        &["arm", "fk", "--arm", &arm.display().to_string(), "--q", "0"],
        &["arm.toml", "upper_rad", "two"],
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn scenes_and_render() {
    let v = json(&["sim", "scenes", "--json"]);
    let names: Vec<&str> = v["scenes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s["name"].as_str().unwrap())
        .collect();
    assert!(names.contains(&"pool-fish") && names.contains(&"pool-skeleton"));
    let dir = tmp("render");
    let out = dir.join("f.png");
    let v = json(&[
        "sim",
        "render",
        "--scene",
        "pool-fish",
        "--out",
        &out.display().to_string(),
        "--json",
    ]);
    assert_eq!(v["width_px"], 640);
    let img = image::open(&out).unwrap();
    assert_eq!((img.width(), img.height()), (640, 480));
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn demo_writes_frames_telemetry_plot_and_report() {
    let dir = tmp("demo");
    let v = json(&["demo", "--out", &dir.display().to_string(), "--json"]);
    assert_eq!(v["ok"], true);
    let modes: Vec<&str> = v["modes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|m| m["mode"].as_str().unwrap())
        .collect();
    assert_eq!(modes, ["base", "search", "distance", "grasp", "retrieve"]);
    assert!(v["sim_time_s"].as_f64().unwrap() > 10.0);
    assert!(v["frames_written"].as_u64().unwrap() >= 10);
    // The fish was grasped (the fingers stopped on it) and deposited (not held at the end).
    assert!(v["gripper_closed_at_rad"].as_f64().unwrap() > 0.05, "{v}");
    assert!(v["held_at_end"].is_null());
    // seagrasp's last distance estimate within 2 cm of the truth.
    let d = v["distance_m"].as_array().unwrap().last().unwrap().clone();
    assert!(
        (d["seagrasp"].as_f64().unwrap() - d["true"].as_f64().unwrap()).abs() < 0.02,
        "{d}"
    );
    for f in [
        "telemetry.csv",
        "joint_velocities.png",
        "end_effector.png",
        "distance.png",
        "report.json",
    ] {
        assert!(dir.join(f).exists(), "{f} missing");
    }
    let frames = std::fs::read_dir(dir.join("frames")).unwrap().count() as u64;
    assert_eq!(frames, v["frames_written"].as_u64().unwrap());
    let csv = std::fs::read_to_string(dir.join("telemetry.csv")).unwrap();
    assert!(csv.starts_with("t_s,mode,q1_rad"));
    assert!(csv.lines().count() > 500);
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn estimate_recovers_size_and_distance_from_exact_boxes() {
    // Camera looking along base +x (frame 8 at q = 0 orientation: x fwd, y = −y_base,
    // z = −z_base → quaternion (w, x, y, z) = (0, 1, 0, 0)), stepping towards an object 0.25 m
    // wide and 0.07 m high centred at (1.0, 0.05, 0.2). fx = fy = 500, cx = 320, cy = 240.
    let dir = tmp("estimate");
    let cam = dir.join("cam.toml");
    std::fs::write(
        &cam,
        "[intrinsics]\nwidth_px = 640\nheight_px = 480\nfx_px = 500.0\nfy_px = 500.0\ncx_px = 320.0\ncy_px = 240.0\n",
    )
    .unwrap();
    let (w, h, p) = (0.25, 0.07, [1.0, 0.05, 0.2]);
    let mut csv = String::from("t_s,x,y,z,qw,qx,qy,qz,u,v,w,h\n");
    for k in 0..6 {
        let cx = 0.2 + 0.08 * f64::from(k);
        let (cy, cz) = (0.0, 0.2);
        // In frame 8: X = p.x − cx, Y = −(p.y − cy), Z = −(p.z − cz).
        let (x, y, z) = (p[0] - cx, -(p[1] - cy), -(p[2] - cz));
        let (u, v) = (320.0 + 500.0 * y / x, 240.0 + 500.0 * z / x);
        csv += &format!(
            "{k},{cx},{cy},{cz},0,1,0,0,{u},{v},{},{}\n",
            500.0 * w / x,
            500.0 * h / x
        );
    }
    let samples = dir.join("samples.csv");
    std::fs::write(&samples, csv).unwrap();
    let v = json(&[
        "estimate",
        "--samples",
        &samples.display().to_string(),
        "--camera",
        &cam.display().to_string(),
        "--json",
    ]);
    assert_eq!(v["samples"], 6);
    for est in ["paper", "seagrasp"] {
        let e = &v[est];
        assert!(
            (e["width_m"].as_f64().unwrap() - w).abs() < 1e-9,
            "{est}: {e}"
        );
        assert!(
            (e["height_m"].as_f64().unwrap() - h).abs() < 1e-9,
            "{est}: {e}"
        );
        // Latest camera at x = 0.6: 0.4 m to the object.
        assert!(
            (e["distance_m"].as_f64().unwrap() - 0.4).abs() < 1e-9,
            "{est}: {e}"
        );
        let pos = vec3(&e["position_m"]);
        for (a, b) in pos.iter().zip(p) {
            assert!((a - b).abs() < 1e-9, "{est}: {pos:?}");
        }
    }
    assert!(v["seagrasp"]["distance_sd_m"].as_f64().is_some());
    // A bad row names the file, the line and the column.
    std::fs::write(
        &samples,
        "x,y,z,qw,qx,qy,qz,u,v,w,h\n0,0,0,1,0,0,0,320,240,abc,10\n",
    )
    .unwrap();
    fails_cleanly(
        &[
            "estimate",
            "--samples",
            &samples.display().to_string(),
            "--camera",
            &cam.display().to_string(),
        ],
        &["samples.csv", "line 2", "'w'", "abc"],
    );
    // One sample is degenerate for both estimators.
    std::fs::write(
        &samples,
        "x,y,z,qw,qx,qy,qz,u,v,w,h\n0,0,0,1,0,0,0,320,240,50,10\n",
    )
    .unwrap();
    fails_cleanly(
        &[
            "estimate",
            "--samples",
            &samples.display().to_string(),
            "--camera",
            &cam.display().to_string(),
        ],
        &["no estimate"],
    );
    // ROS camera_info YAML works too.
    let yaml = dir.join("cam.yaml");
    std::fs::write(&yaml, "image_width: 640\nimage_height: 480\ncamera_name: c\ncamera_matrix:\n  rows: 3\n  cols: 3\n  data: [500.0, 0.0, 320.0, 0.0, 500.0, 240.0, 0.0, 0.0, 1.0]\ndistortion_model: plumb_bob\ndistortion_coefficients:\n  rows: 1\n  cols: 5\n  data: [0.0, 0.0, 0.0, 0.0, 0.0]\n").unwrap();
    let out = seagrasp(&[
        "estimate",
        "--samples",
        &samples.display().to_string(),
        "--camera",
        &yaml.display().to_string(),
    ]);
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("no estimate"),
        "yaml camera loads, then the single sample fails"
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn estimate_on_plane_fits_a_footprint() {
    // A camera looking straight down (frame 8: x = −z_base, y = −y_base, z = −x_base; the
    // rotation by π about (1, 0, −1)/√2, quaternion (0, 1/√2, 0, −1/√2)) descends over a flat
    // ellipse on the floor: semi-axes 0.09 m along heading 0.5 rad and 0.025 m across, centre
    // (0.4, 0.1, 0.01). Seen straight down every outline point is at the same depth X, so the
    // box is the ellipse's base-frame extent scaled by 500/X: along base y (image u)
    // 2·√(a²sin²ψ + b²cos²ψ), along base x (image v) 2·√(a²cos²ψ + b²sin²ψ).
    let dir = tmp("estimate_plane");
    let cam = dir.join("cam.toml");
    std::fs::write(
        &cam,
        "[intrinsics]\nwidth_px = 640\nheight_px = 480\nfx_px = 500.0\nfy_px = 500.0\ncx_px = 320.0\ncy_px = 240.0\n",
    )
    .unwrap();
    let (a, b, psi, p) = (0.09f64, 0.025f64, 0.5f64, [0.4, 0.1, 0.01]);
    let ext_y = 2.0 * ((a * psi.sin()).powi(2) + (b * psi.cos()).powi(2)).sqrt();
    let ext_x = 2.0 * ((a * psi.cos()).powi(2) + (b * psi.sin()).powi(2)).sqrt();
    let r = std::f64::consts::FRAC_1_SQRT_2;
    let mut csv = String::from("x,y,z,qw,qx,qy,qz,u,v,w,h\n");
    for k in 0..5 {
        let c = [0.39 + 0.004 * f64::from(k), 0.1, 0.5 - 0.05 * f64::from(k)];
        let (x, y, z) = (c[2] - p[2], -(p[1] - c[1]), -(p[0] - c[0]));
        let (u, v) = (320.0 + 500.0 * y / x, 240.0 + 500.0 * z / x);
        csv += &format!(
            "{},{},{},0,{r},0,{},{u},{v},{},{}\n",
            c[0],
            c[1],
            c[2],
            -r,
            500.0 * ext_y / x,
            500.0 * ext_x / x
        );
    }
    let samples = dir.join("samples.csv");
    std::fs::write(&samples, csv).unwrap();
    let args = |plane: &str| {
        vec![
            "estimate".to_string(),
            "--samples".into(),
            samples.display().to_string(),
            "--camera".into(),
            cam.display().to_string(),
            "--on-plane".into(),
            plane.into(),
        ]
    };
    let mut with_json = args("0,0,1");
    with_json.push("--json".into());
    let refs: Vec<&str> = with_json.iter().map(String::as_str).collect();
    let v = json(&refs);
    let e = &v["seagrasp"];
    assert_eq!(e["model"], "on_plane", "{e}");
    // Latest camera 0.3 m above the floor, 0.29 m above the centre.
    assert!(
        (e["distance_m"].as_f64().unwrap() - 0.29).abs() < 1e-6,
        "{e}"
    );
    let pos = vec3(&e["position_m"]);
    for (x, y) in pos.iter().zip(p) {
        assert!((x - y).abs() < 1e-6, "{pos:?}");
    }
    assert!((e["width_m"].as_f64().unwrap() - ext_y).abs() < 1e-6, "{e}");
    assert!(
        (e["height_m"].as_f64().unwrap() - ext_x).abs() < 1e-6,
        "{e}"
    );
    assert!(e["footprint"]["length_m"].as_f64().is_some(), "{e}");
    // A zero normal is refused, naming the option.
    let bad = args("0,0,0");
    let refs: Vec<&str> = bad.iter().map(String::as_str).collect();
    fails_cleanly(&refs, &["--on-plane", "non-zero"]);
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn grasp_experiment_reports_successes_and_both_estimators() {
    let v = json(&[
        "experiment",
        "grasp",
        "--trials",
        "2",
        "--seed",
        "3",
        "--json",
    ]);
    assert_eq!(v["trials"], 2);
    assert_eq!(v["per_trial"].as_array().unwrap().len(), 2);
    assert!(v["successes"].as_u64().is_some());
    for est in ["paper", "seagrasp"] {
        assert!(v["rmse_m"][est].get("total").is_some(), "{v}");
    }
    // The footprint (on-the-floor model) of every completed trial, against the true length
    // (0.15–0.22 m objects): within a few centimetres, its heading within a few degrees.
    let fp = &v["footprint"];
    assert!(fp["length_rmse_m"].as_f64().unwrap() < 0.04, "{fp}");
    assert!(
        fp["heading_median_error_rad"].as_f64().unwrap() < 0.15,
        "{fp}"
    );
    // Same seed, same result: trial 1 re-run alone with --only is the same trial.
    let w = json(&[
        "experiment",
        "grasp",
        "--trials",
        "2",
        "--seed",
        "3",
        "--only",
        "1",
        "--json",
    ]);
    assert_eq!(w["trials"], 1);
    assert_eq!(v["per_trial"][1], w["per_trial"][0]);
    fails_cleanly(&["experiment", "grasp", "--trials", "0"], &["trials"]);
    fails_cleanly(
        &["experiment", "grasp", "--trials", "2", "--only", "0,5"],
        &["--only", "5"],
    );
}

#[test]
fn waypoints_runs_with_either_sensor_and_rejects_an_unknown_one() {
    // The laser scanner is the default.
    for (sensor, flags) in [("laser", &[][..]), ("depth", &["--sensor", "depth"][..])] {
        let mut args = vec![
            "experiment",
            "waypoints",
            "--cycles",
            "1",
            "--seed",
            "1",
            "--json",
        ];
        args.extend_from_slice(flags);
        let v = json(&args);
        assert_eq!(v["sensor"], sensor);
        assert_eq!(v["legs_reached"], 3, "{v}");
        assert_eq!(v["collisions"], 0, "{v}");
        assert!(v["scans"].as_u64().unwrap() > 10, "{v}");
        assert!(v["points_per_scan"].as_f64().unwrap() > 100.0, "{v}");
    }
    fails_cleanly(
        &["experiment", "waypoints", "--sensor", "sonar"],
        &["sonar"],
    );
}

#[test]
fn sim_dataset_writes_a_yolo_set_and_refuses_bad_flags() {
    let dir = tmp("dataset");
    let out = dir.join("set");
    let o = out.display().to_string();
    let v = json(&[
        "sim", "dataset", "--out", &o, "--images", "5", "--seed", "2", "--format", "jpeg", "--json",
    ]);
    assert_eq!(
        (v["images"].as_u64(), v["train"].as_u64(), v["val"].as_u64()),
        (Some(5), Some(4), Some(1))
    );
    assert!(out.join("images/val/000004.jpg").is_file());
    assert!(out.join("labels/train/000000.txt").is_file());
    assert!(std::fs::read_to_string(out.join("data.yaml"))
        .unwrap()
        .contains("  1: fish_skeleton"));
    let base = ["sim", "dataset", "--out", &o];
    let with = |extra: &[&'static str]| [&base[..], extra].concat();
    fails_cleanly(&with(&["--images", "0"]), &["--images 0"]);
    fails_cleanly(&with(&["--turbidity-max", "-1"]), &["--turbidity-max -1"]);
    fails_cleanly(&with(&["--turbidity-max", "NaN"]), &["--turbidity-max NaN"]);
    fails_cleanly(
        &with(&["--scenes", "atlantis"]),
        &["--scenes atlantis", "pool-fish"],
    );
    // An --out that cannot be created: below a regular file.
    let file = dir.join("file");
    std::fs::write(&file, b"x").unwrap();
    let below = file.join("set").display().to_string();
    fails_cleanly(
        &["sim", "dataset", "--out", &below, "--images", "1"],
        &["--out", "file"],
    );
    std::fs::remove_dir_all(&dir).ok();
}
