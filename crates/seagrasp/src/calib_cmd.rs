//! `seagrasp calibrate camera|arm` and `seagrasp sim calibration-data`.
//!
//! Data-set layout written by `sim calibration-data --out DIR` (one folder per data set, so the
//! scanner's data sets can be added beside them):
//!
//! ```text
//! DIR/manifest.json            what is in DIR
//! DIR/camera/board_NNN.png     chessboard views (§4.1.1)
//! DIR/camera/board.json        {"cols", "rows", "square_m"}
//! DIR/camera/truth.json        true camera and board poses (scoring only)
//! DIR/arm-fixed/               marker on the wrist, camera fixed to the arm base (§4.2)
//! DIR/arm-pantilt/             the same with the camera on a pan-tilt head
//!   marker_H_NNN.png           marker images (H = head configuration)
//!   samples.csv                image,q1,q2,q3,q4[,pan,tilt]: encoder readings, radians
//!   setup.json                 mount, arm, marker frame, marker board, camera data set
//!   arm.toml, pan_tilt.toml    the kinematic models (seagrasp arm TOML)
//!   truth.json                 true transforms (scoring only)
//! DIR/scanner/                 the laser scanner's four data sets (§4.1), see scanner_calib_cmd
//! ```

use crate::camera_file;
use anyhow::{anyhow, bail, Context, Result};
use clap::{Args, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};
use seagrasp_arm::ArmModel;
use seagrasp_calib::camera::calibrate_from_images;
use seagrasp_calib::handeye::pose_error;
use seagrasp_calib::{
    calibrate_fixed_mount, calibrate_pan_tilt, detect_chessboard, estimate_planar_pose, BoardSpec,
    CalibrationOptions, CameraCalibration, DetectorConfig, HandEyeObservation,
};
use seagrasp_experiments::calibration::{
    calibration_board, calibration_camera, camera_views, hand_eye_dataset, Mount,
};
use seagrasp_geometry::{CameraModel, Pose};
use seagrasp_sim::board::BoardImaging;
use serde::{Deserialize, Serialize};
use serde_json::json;
use std::path::{Path, PathBuf};
use std::time::Instant;

#[derive(Debug, Subcommand)]
pub enum CalibrateCommand {
    /// In-air camera calibration from chessboard images (paper 2 §4.1.1): detection with
    /// sub-pixel corners, Zhang's closed form, Levenberg–Marquardt on intrinsics, k1–k3,
    /// p1–p2 and board poses.
    Camera(CameraArgs),
    /// Scanner(camera)-to-arm calibration from marker images and joint readings (paper 2 §4.2,
    /// Eqs. 3–4), fixed or pan-tilt mount, as written by `sim calibration-data`.
    Arm(ArmArgs),
    /// The laser scanner's four-step calibration (paper 2 §4.1.1–4.1.4) and its cones (§4.1.5)
    /// from a data set of `sim calibration-data` (or real images in its layout).
    Scanner(crate::scanner_calib_cmd::ScannerArgs),
}

#[derive(Debug, Args)]
pub struct CameraArgs {
    /// Folder of chessboard images (PNG or JPEG).
    #[arg(long)]
    images: PathBuf,
    /// Inner corners, COLSxROWS (e.g. 9x6, as OpenCV's patternSize).
    #[arg(long)]
    board: String,
    /// Square size, metres.
    #[arg(long)]
    square: f64,
    /// Output folder for camera_info.yaml, opencv.yaml, camera.toml, residuals.png,
    /// coverage.png and report.json.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Machine-readable output.
    #[arg(long)]
    json: bool,
}

#[derive(Debug, Args)]
pub struct ArmArgs {
    /// A hand-eye data set folder (`arm-fixed` or `arm-pantilt` of `sim calibration-data`).
    #[arg(long)]
    data: PathBuf,
    /// Calibrated camera (ROS/OpenCV YAML or seagrasp TOML). Default: calibrate it from the
    /// chessboard folder named in the data set's setup.json.
    #[arg(long)]
    camera: Option<PathBuf>,
    /// Machine-readable output.
    #[arg(long)]
    json: bool,
}

#[derive(Debug, Args)]
pub struct CalibrationDataArgs {
    /// Output folder.
    #[arg(long)]
    out: PathBuf,
    /// Chessboard views to render.
    #[arg(long, default_value_t = 20)]
    views: usize,
    /// Marker images for the fixed mount (the pan-tilt set takes a sixth of this per head
    /// configuration, six configurations).
    #[arg(long, default_value_t = 40)]
    marker_poses: usize,
    /// Chessboard views of each scanner camera set (in air, under water).
    #[arg(long, default_value_t = 12)]
    scanner_views: usize,
    /// Target poses of each scanner laser set (in air, under water).
    #[arg(long, default_value_t = 6)]
    scanner_poses: usize,
    /// Galvanometer steps per target pose (evenly from −1000 to 1000).
    #[arg(long, default_value_t = 9)]
    scanner_steps: usize,
    /// The scanner's design model (ScannerModel TOML); the built-in reference scanner otherwise.
    #[arg(long)]
    scanner_model: Option<PathBuf>,
    /// Only the scanner data set (no camera and arm sets).
    #[arg(long, conflicts_with = "skip_scanner")]
    scanner_only: bool,
    /// No scanner data set (only the camera and arm sets).
    #[arg(long)]
    skip_scanner: bool,
    /// Seed of every random draw.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Machine-readable output.
    #[arg(long)]
    json: bool,
}

pub fn run(cmd: CalibrateCommand) -> Result<()> {
    match cmd {
        CalibrateCommand::Camera(a) => run_camera(a),
        CalibrateCommand::Arm(a) => run_arm(a),
        CalibrateCommand::Scanner(a) => crate::scanner_calib_cmd::run(a),
    }
}

/// Parses `COLSxROWS`.
fn parse_board(s: &str, square: f64) -> Result<BoardSpec> {
    let (c, r) = s
        .split_once(['x', 'X'])
        .ok_or_else(|| anyhow!("--board '{s}': expected COLSxROWS inner corners, e.g. 9x6"))?;
    let cols: u32 = c
        .trim()
        .parse()
        .map_err(|_| anyhow!("--board '{s}': '{c}' is not a whole number of columns"))?;
    let rows: u32 = r
        .trim()
        .parse()
        .map_err(|_| anyhow!("--board '{s}': '{r}' is not a whole number of rows"))?;
    let b = BoardSpec {
        cols,
        rows,
        square_m: square,
    };
    b.validate().map_err(|e| anyhow!("--board/--square: {e}"))?;
    Ok(b)
}

/// Loads every PNG/JPEG of `dir` (sorted by name) as grey images.
fn load_images(dir: &Path) -> Result<Vec<(String, image::GrayImage)>> {
    let entries = std::fs::read_dir(dir)
        .with_context(|| format!("--images {}: cannot read the folder", dir.display()))?;
    let mut paths: Vec<PathBuf> = entries
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            p.extension()
                .and_then(|e| e.to_str())
                .is_some_and(|e| matches!(e.to_ascii_lowercase().as_str(), "png" | "jpg" | "jpeg"))
        })
        .collect();
    paths.sort();
    if paths.is_empty() {
        bail!(
            "--images {}: no PNG or JPEG images in the folder",
            dir.display()
        );
    }
    paths
        .iter()
        .map(|p| {
            let img = image::open(p)
                .with_context(|| format!("reading image {}", p.display()))?
                .to_luma8();
            let name = p
                .file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_default();
            Ok((name, img))
        })
        .collect()
}

fn spinner(json: bool, msg: &str) -> ProgressBar {
    if json {
        return ProgressBar::hidden();
    }
    let pb = ProgressBar::new_spinner();
    if let Ok(style) = ProgressStyle::with_template("{spinner} {msg} [{elapsed}]") {
        pb.set_style(style);
    }
    pb.set_message(msg.to_owned());
    pb.enable_steady_tick(std::time::Duration::from_millis(120));
    pb
}

/// A folder's calibration, its rejected images `(name, reason)` and timings `[load, detect and
/// calibrate, calibrate only]` in seconds.
type FolderCalibration = (CameraCalibration, Vec<(String, String)>, [f64; 3]);

/// Camera calibration of a folder; returns the calibration, rejected images and timings.
fn calibrate_folder(dir: &Path, board: &BoardSpec, json: bool) -> Result<FolderCalibration> {
    let t0 = Instant::now();
    let images = load_images(dir)?;
    let t_load = t0.elapsed().as_secs_f64();
    let pb = spinner(
        json,
        &format!("detecting and calibrating on {} images", images.len()),
    );
    let t1 = Instant::now();
    let result = calibrate_from_images(
        &images,
        board,
        &DetectorConfig::default(),
        &CalibrationOptions::default(),
    );
    pb.finish_and_clear();
    let t_total = t1.elapsed().as_secs_f64();
    let (cal, rejected) = result.map_err(|e| {
        anyhow!(
            "camera calibration of {} (board {}x{}, {} m squares): {e}",
            dir.display(),
            board.cols,
            board.rows,
            board.square_m
        )
    })?;
    // Time the solve alone (closed form + LM) on the detected corners, for benchmarks.
    let views: Vec<seagrasp_calib::View> = cal
        .views
        .iter()
        .map(|v| seagrasp_calib::View {
            name: v.name.clone(),
            corners: v
                .residuals
                .iter()
                .map(|(p, _)| seagrasp_geometry::Point2::new(p[0], p[1]))
                .collect(),
        })
        .collect();
    let t2 = Instant::now();
    let (w, h) = (
        cal.camera.intrinsics.width_px,
        cal.camera.intrinsics.height_px,
    );
    seagrasp_calib::calibrate_camera(w, h, board, &views, &CalibrationOptions::default())?;
    let t_solve = t2.elapsed().as_secs_f64();
    Ok((cal, rejected, [t_load, t_total, t_solve]))
}

fn run_camera(a: CameraArgs) -> Result<()> {
    let board = parse_board(&a.board, a.square)?;
    let (cal, rejected, [t_load, t_total, t_solve]) = calibrate_folder(&a.images, &board, a.json)?;
    let c = &cal.camera;
    let k = &c.intrinsics;
    let d = &c.distortion;
    if let Some(out) = &a.out {
        std::fs::create_dir_all(out)
            .with_context(|| format!("--out {}: cannot create the folder", out.display()))?;
        camera_file::write(
            &out.join("camera_info.yaml"),
            &camera_file::to_ros_yaml(c, "camera"),
        )?;
        camera_file::write(
            &out.join("opencv.yaml"),
            &camera_file::to_opencv_yaml(c, cal.rms_px),
        )?;
        camera_file::write(
            &out.join("camera.toml"),
            &toml::to_string(c).context("serialising the camera")?,
        )?;
        crate::calib_plot::residuals(&out.join("residuals.png"), &cal)?;
        crate::calib_plot::coverage(&out.join("coverage.png"), &cal)?;
        let report = json!({
            "calibration": cal,
            "rejected": rejected.iter().map(|(n, r)| json!({"image": n, "reason": r})).collect::<Vec<_>>(),
        });
        camera_file::write(
            &out.join("report.json"),
            &serde_json::to_string_pretty(&report)?,
        )?;
    }
    let std_names = ["fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2", "k3"];
    if a.json {
        let v = json!({
            "rms_px": cal.rms_px,
            "fx": k.fx_px, "fy": k.fy_px, "cx": k.cx_px, "cy": k.cy_px,
            "dist": [d.k1, d.k2, d.p1, d.p2, d.k3],
            "std_dev": std_names.iter().zip(cal.std_dev).map(|(n, s)| (n.to_string(), json!(s))).collect::<serde_json::Map<_, _>>(),
            "width": k.width_px, "height": k.height_px,
            "views_used": cal.views.len(),
            "per_view_rms_px": cal.views.iter().map(|v| json!({"image": v.name, "rms_px": v.rms_px})).collect::<Vec<_>>(),
            "rejected": rejected.iter().map(|(n, r)| json!({"image": n, "reason": r})).collect::<Vec<_>>(),
            "time_s": {"load": t_load, "detect_and_calibrate": t_total, "calibrate_only": t_solve},
        });
        println!("{v}");
        return Ok(());
    }
    println!(
        "camera calibration: {} views used, {} rejected, {} corners",
        cal.views.len(),
        rejected.len(),
        cal.n_points
    );
    for (n, r) in &rejected {
        println!("  rejected {n}: {r}");
    }
    println!("  RMS reprojection error {:.4} px", cal.rms_px);
    let s = &cal.std_dev;
    println!(
        "  fx {:.3} ± {:.3}  fy {:.3} ± {:.3} px",
        k.fx_px, s[0], k.fy_px, s[1]
    );
    println!(
        "  cx {:.3} ± {:.3}  cy {:.3} ± {:.3} px",
        k.cx_px, s[2], k.cy_px, s[3]
    );
    println!(
        "  k1 {:.5} ± {:.5}  k2 {:.5} ± {:.5}  k3 {:.5} ± {:.5}",
        d.k1, s[4], d.k2, s[5], d.k3, s[8]
    );
    println!(
        "  p1 {:.6} ± {:.6}  p2 {:.6} ± {:.6}",
        d.p1, s[6], d.p2, s[7]
    );
    println!(
        "  time: detection + calibration {:.3} s, calibration alone {:.3} s (loading {:.3} s)",
        t_total, t_solve, t_load
    );
    for v in &cal.views {
        println!("  {:<24} {:.4} px", v.name, v.rms_px);
    }
    if let Some(out) = &a.out {
        println!(
            "  wrote camera_info.yaml, opencv.yaml, camera.toml, residuals.png, coverage.png, report.json to {}",
            out.display()
        );
    }
    Ok(())
}

/// `setup.json` of a hand-eye data set.
#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct ArmSetup {
    /// `fixed` or `pan_tilt`.
    mount: String,
    /// Arm model file (relative to the data set).
    arm_model: String,
    /// Arm frame carrying the marker.
    ee_frame: usize,
    /// Pan-tilt model file, for `pan_tilt`.
    pan_tilt_model: Option<String>,
    /// Pan-tilt frame carrying the camera.
    head_frame: Option<usize>,
    /// The marker chessboard.
    marker: BoardSpec,
    /// Chessboard folder of the same camera (relative), for calibrating it.
    camera_images: String,
}

#[derive(Debug, Serialize, Deserialize)]
struct Truth {
    ee_from_marker: Pose,
    base_from_camera: Pose,
    base_from_pan_tilt: Option<Pose>,
    pan_tilt_from_camera: Option<Pose>,
}

fn read_json<T: serde::de::DeserializeOwned>(path: &Path) -> Result<T> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    let mut de = serde_json::Deserializer::from_str(&text);
    serde_path_to_error::deserialize(&mut de)
        .map_err(|e| anyhow!("{}: field '{}': {}", path.display(), e.path(), e.inner()))
}

fn pose_json(p: &Pose) -> serde_json::Value {
    let (r, pi, y) = p.rotation.euler_angles();
    json!({"xyz_m": p.translation.vector.as_slice(), "rpy_rad": [r, pi, y]})
}

fn run_arm(a: ArmArgs) -> Result<()> {
    let dir = &a.data;
    let setup: ArmSetup = read_json(&dir.join("setup.json"))?;
    let arm = ArmModel::from_toml_file(&dir.join(&setup.arm_model))?;
    let camera: CameraModel = match &a.camera {
        Some(p) => camera_file::load(p)?,
        None => {
            let cam_dir = dir.join(&setup.camera_images);
            let board: BoardSpec = read_json(&cam_dir.join("board.json"))?;
            let (cal, _, _) = calibrate_folder(&cam_dir, &board, a.json)?;
            cal.camera
        }
    };
    let csv_path = dir.join("samples.csv");
    let mut rdr = csv::Reader::from_path(&csv_path)
        .with_context(|| format!("reading {}", csv_path.display()))?;
    let n_arm = arm.dof();
    let pan_tilt = match (&setup.mount[..], &setup.pan_tilt_model) {
        ("fixed", _) => None,
        ("pan_tilt", Some(f)) => Some(ArmModel::from_toml_file(&dir.join(f))?),
        ("pan_tilt", None) => bail!(
            "{}: field 'pan_tilt_model' is missing for mount = pan_tilt",
            dir.join("setup.json").display()
        ),
        (m, _) => bail!(
            "{}: field 'mount' = {m}: expected 'fixed' or 'pan_tilt'",
            dir.join("setup.json").display()
        ),
    };
    let n_pt = pan_tilt.as_ref().map_or(0, ArmModel::dof);
    let object = setup.marker.object_points();
    let mut obs = Vec::new();
    let mut rejected = Vec::new();
    let records: Vec<csv::StringRecord> = rdr
        .records()
        .collect::<Result<_, _>>()
        .with_context(|| format!("reading {}", csv_path.display()))?;
    let pb = if a.json {
        ProgressBar::hidden()
    } else {
        ProgressBar::new(records.len() as u64)
    };
    for (line, rec) in records.iter().enumerate() {
        pb.inc(1);
        if rec.len() != 1 + n_arm + n_pt {
            bail!(
                "{} line {}: expected image name and {} joint values, got {} fields",
                csv_path.display(),
                line + 2,
                n_arm + n_pt,
                rec.len()
            );
        }
        let vals: Vec<f64> = rec
            .iter()
            .skip(1)
            .map(|s| {
                s.trim().parse::<f64>().map_err(|_| {
                    anyhow!(
                        "{} line {}: '{s}' is not a number",
                        csv_path.display(),
                        line + 2
                    )
                })
            })
            .collect::<Result<_>>()?;
        let name = &rec[0];
        let img = image::open(dir.join(name))
            .with_context(|| format!("reading marker image {}", dir.join(name).display()))?
            .to_luma8();
        let corners = match detect_chessboard(&img, &setup.marker, &DetectorConfig::default()) {
            Ok(c) => c,
            Err(e) => {
                rejected.push((name.to_owned(), e.to_string()));
                continue;
            }
        };
        let pose = match estimate_planar_pose(&camera, &object, &corners) {
            Ok(p) => p,
            Err(e) => {
                rejected.push((name.to_owned(), e.to_string()));
                continue;
            }
        };
        obs.push(HandEyeObservation {
            arm_q: vals[..n_arm].to_vec(),
            pan_tilt_q: vals[n_arm..].to_vec(),
            camera_from_marker: pose.camera_from_target,
        });
    }
    pb.finish_and_clear();
    let t0 = Instant::now();
    let truth: Option<Truth> = if dir.join("truth.json").exists() {
        Some(read_json(&dir.join("truth.json"))?)
    } else {
        None
    };
    let mut results = serde_json::Map::new();
    let mut errors = serde_json::Map::new();
    let mut add = |name: &str, est: &Pose, cf: &Pose, truth: Option<&Pose>| {
        results.insert(name.to_owned(), pose_json(est));
        if let Some(t) = truth {
            let (dt, dr) = pose_error(est, t);
            let (ct, cr) = pose_error(cf, t);
            errors.insert(
                name.to_owned(),
                json!({"translation_mm": dt * 1e3, "rotation_deg": dr.to_degrees(),
                       "closed_form_translation_mm": ct * 1e3, "closed_form_rotation_deg": cr.to_degrees()}),
            );
        }
    };
    let (rms, cf_rms) = match &pan_tilt {
        None => {
            let r = calibrate_fixed_mount(&arm, setup.ee_frame, &obs, &object)
                .map_err(|e| anyhow!("{}: {e}", dir.display()))?;
            add(
                "base_from_camera",
                &r.base_from_camera,
                &r.closed_form.0,
                truth.as_ref().map(|t| &t.base_from_camera),
            );
            add(
                "ee_from_marker",
                &r.ee_from_marker,
                &r.closed_form.1,
                truth.as_ref().map(|t| &t.ee_from_marker),
            );
            (r.rms_m, r.closed_form_rms_m)
        }
        Some(pt) => {
            let head = setup.head_frame.unwrap_or(pt.max_frame());
            let r = calibrate_pan_tilt(&arm, setup.ee_frame, pt, head, &obs, &object)
                .map_err(|e| anyhow!("{}: {e}", dir.display()))?;
            add(
                "t3_ee_from_marker",
                &r.ee_from_marker,
                &r.closed_form.0,
                truth.as_ref().map(|t| &t.ee_from_marker),
            );
            add(
                "t4_base_from_pan_tilt",
                &r.base_from_pan_tilt,
                &r.closed_form.1,
                truth.as_ref().and_then(|t| t.base_from_pan_tilt.as_ref()),
            );
            add(
                "t6_pan_tilt_from_camera",
                &r.pan_tilt_from_camera,
                &r.closed_form.2,
                truth.as_ref().and_then(|t| t.pan_tilt_from_camera.as_ref()),
            );
            (r.rms_m, r.closed_form_rms_m)
        }
    };
    let t_solve = t0.elapsed().as_secs_f64();
    if a.json {
        let v = json!({
            "mount": setup.mount,
            "observations": obs.len(),
            "rejected": rejected.iter().map(|(n, r)| json!({"image": n, "reason": r})).collect::<Vec<_>>(),
            "rms_m": rms, "closed_form_rms_m": cf_rms,
            "transforms": results,
            "error_vs_truth": if truth.is_some() { serde_json::Value::Object(errors) } else { serde_json::Value::Null },
            "time_s": t_solve,
        });
        println!("{v}");
        return Ok(());
    }
    println!(
        "scanner-to-arm calibration ({}): {} observations, {} images rejected",
        setup.mount,
        obs.len(),
        rejected.len()
    );
    for (n, r) in &rejected {
        println!("  rejected {n}: {r}");
    }
    println!(
        "  Eq. (3) point error RMS: closed form {:.3} mm → least squares {:.3} mm",
        cf_rms * 1e3,
        rms * 1e3
    );
    for (name, v) in &results {
        println!("  {name}: {v}");
    }
    if truth.is_some() {
        println!("  error against the simulator's truth (scoring only):");
        for (name, v) in &errors {
            println!(
                "    {name}: {:.3} mm, {:.4}° (closed form {:.3} mm, {:.4}°)",
                v["translation_mm"].as_f64().unwrap_or(f64::NAN),
                v["rotation_deg"].as_f64().unwrap_or(f64::NAN),
                v["closed_form_translation_mm"].as_f64().unwrap_or(f64::NAN),
                v["closed_form_rotation_deg"].as_f64().unwrap_or(f64::NAN)
            );
        }
    }
    Ok(())
}

fn save_png(img: &image::GrayImage, path: &Path) -> Result<()> {
    img.save(path)
        .with_context(|| format!("writing {}", path.display()))
}

fn write_hand_eye(
    dir: &Path,
    mount: Mount,
    n_per_head: usize,
    camera: &CameraModel,
    seed: u64,
) -> Result<usize> {
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let ds = hand_eye_dataset(mount, camera, &BoardImaging::default(), n_per_head, seed)?;
    let mut csv = String::from("image,q1,q2,q3,q4");
    if ds.pan_tilt.is_some() {
        csv.push_str(",pan,tilt");
    }
    csv.push('\n');
    for s in &ds.samples {
        save_png(&s.image, &dir.join(&s.name))?;
        let vals: Vec<String> = s
            .arm_q
            .iter()
            .chain(&s.pan_tilt_q)
            .map(|v| format!("{v:?}"))
            .collect();
        csv.push_str(&format!("{},{}\n", s.name, vals.join(",")));
    }
    camera_file::write(&dir.join("samples.csv"), &csv)?;
    camera_file::write(&dir.join("arm.toml"), &ds.arm.to_toml_string()?)?;
    if let Some(pt) = &ds.pan_tilt {
        camera_file::write(&dir.join("pan_tilt.toml"), &pt.to_toml_string()?)?;
    }
    let setup = ArmSetup {
        mount: match mount {
            Mount::Fixed => "fixed",
            Mount::PanTilt => "pan_tilt",
        }
        .to_owned(),
        arm_model: "arm.toml".to_owned(),
        ee_frame: ds.ee_frame,
        pan_tilt_model: ds.pan_tilt.as_ref().map(|_| "pan_tilt.toml".to_owned()),
        head_frame: ds.pan_tilt.as_ref().map(|_| ds.head_frame),
        marker: BoardSpec {
            cols: ds.marker.cols,
            rows: ds.marker.rows,
            square_m: ds.marker.square_m,
        },
        camera_images: "../camera".to_owned(),
    };
    camera_file::write(
        &dir.join("setup.json"),
        &serde_json::to_string_pretty(&setup)?,
    )?;
    let truth = Truth {
        ee_from_marker: ds.truth.ee_from_marker,
        base_from_camera: ds.truth.base_from_camera,
        base_from_pan_tilt: ds.truth.base_from_pan_tilt,
        pan_tilt_from_camera: ds.truth.pan_tilt_from_camera,
    };
    camera_file::write(
        &dir.join("truth.json"),
        &serde_json::to_string_pretty(&truth)?,
    )?;
    Ok(ds.samples.len())
}

/// `seagrasp sim calibration-data`.
pub fn run_calibration_data(a: CalibrationDataArgs) -> Result<()> {
    if a.views == 0 || a.marker_poses == 0 {
        bail!("--views and --marker-poses must be at least 1");
    }
    if a.scanner_views < 3 || a.scanner_poses < 2 || a.scanner_steps < 3 {
        bail!(
            "--scanner-views must be at least 3, --scanner-poses at least 2 and --scanner-steps at least 3 (got {}, {}, {})",
            a.scanner_views,
            a.scanner_poses,
            a.scanner_steps
        );
    }
    let scanner_spec = crate::scanner_calib_cmd::ScannerDataSpec {
        views: a.scanner_views,
        poses: a.scanner_poses,
        steps: a.scanner_steps,
        design: match &a.scanner_model {
            Some(p) => seagrasp_scanner::ScannerModel::from_toml_file(p)?,
            None => seagrasp_scanner::ScannerModel::default(),
        },
    };
    if a.scanner_only {
        let pb = spinner(a.json, "rendering the scanner data set");
        let n = crate::scanner_calib_cmd::write_scanner_data(
            &a.out.join("scanner"),
            &scanner_spec,
            a.seed + 3,
        )?;
        pb.finish_and_clear();
        let manifest = json!({
            "seed": a.seed,
            "datasets": {
                "scanner": {"kind": "laser scanner, four steps (§4.1.1–4.1.4)", "images": n},
            }
        });
        camera_file::write(
            &a.out.join("manifest.json"),
            &serde_json::to_string_pretty(&manifest)?,
        )?;
        if a.json {
            println!("{manifest}");
        } else {
            println!(
                "wrote {n} scanner calibration images to {}",
                a.out.join("scanner").display()
            );
            println!(
                "  try: seagrasp calibrate scanner --data {}",
                a.out.display()
            );
        }
        return Ok(());
    }
    let camera = calibration_camera();
    let board = calibration_board();
    let cam_dir = a.out.join("camera");
    std::fs::create_dir_all(&cam_dir).with_context(|| {
        format!(
            "--out {}: cannot create {}",
            a.out.display(),
            cam_dir.display()
        )
    })?;
    let pb = spinner(a.json, "rendering chessboard views");
    let views = camera_views(&camera, &board, &BoardImaging::default(), a.views, a.seed)?;
    for v in &views {
        save_png(&v.image, &cam_dir.join(&v.name))?;
    }
    camera_file::write(
        &cam_dir.join("board.json"),
        &serde_json::to_string_pretty(&BoardSpec {
            cols: board.cols,
            rows: board.rows,
            square_m: board.square_m,
        })?,
    )?;
    let poses: Vec<_> = views
        .iter()
        .map(|v| json!({"image": v.name, "camera_from_board": v.camera_from_board}))
        .collect();
    camera_file::write(
        &cam_dir.join("truth.json"),
        &serde_json::to_string_pretty(&json!({"camera": camera, "board": board, "views": poses}))?,
    )?;
    pb.set_message("rendering the fixed-mount marker set");
    let n_fixed = write_hand_eye(
        &a.out.join("arm-fixed"),
        Mount::Fixed,
        a.marker_poses,
        &camera,
        a.seed + 1,
    )?;
    pb.set_message("rendering the pan-tilt marker set");
    let per_head = a.marker_poses.div_ceil(6).max(3);
    let n_pt = write_hand_eye(
        &a.out.join("arm-pantilt"),
        Mount::PanTilt,
        per_head,
        &camera,
        a.seed + 2,
    )?;
    pb.set_message("rendering the scanner data set");
    let n_scanner = if a.skip_scanner {
        0
    } else {
        crate::scanner_calib_cmd::write_scanner_data(
            &a.out.join("scanner"),
            &scanner_spec,
            a.seed + 3,
        )?
    };
    pb.finish_and_clear();
    let manifest = json!({
        "seed": a.seed,
        "datasets": {
            "camera": {"kind": "chessboard views (paper 2 §4.1.1)", "images": views.len()},
            "arm-fixed": {"kind": "hand-eye, camera fixed to the arm base (§4.2)", "images": n_fixed},
            "arm-pantilt": {"kind": "hand-eye, camera on a pan-tilt head (§4.2)", "images": n_pt},
            "scanner": {"kind": "laser scanner, four steps (§4.1.1–4.1.4)", "images": n_scanner},
        }
    });
    camera_file::write(
        &a.out.join("manifest.json"),
        &serde_json::to_string_pretty(&manifest)?,
    )?;
    if a.json {
        println!("{manifest}");
    } else {
        println!(
            "wrote {} chessboard views, {n_fixed} fixed-mount and {n_pt} pan-tilt marker images to {}",
            views.len(),
            a.out.display()
        );
        println!(
            "  try: seagrasp calibrate camera --images {} --board {}x{} --square {}",
            cam_dir.display(),
            board.cols,
            board.rows,
            board.square_m
        );
        println!(
            "       seagrasp calibrate arm --data {}",
            a.out.join("arm-fixed").display()
        );
        println!(
            "       seagrasp calibrate scanner --data {}",
            a.out.display()
        );
    }
    Ok(())
}
