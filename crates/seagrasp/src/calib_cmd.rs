//! `seagrasp calibrate camera|arm` and `seagrasp sim calibration-data`.
//!
//! The data sets are read with [`seagrasp_calib::io`] and written with
//! [`seagrasp_experiments::calibration_data`] (which documents their layout); camera files are
//! [`seagrasp_calib::camera_file`]'s.

use crate::args::calib::{ArmArgs, CameraArgs};
pub use crate::args::calib::{CalibrateCommand, CalibrationDataArgs};
use crate::output::{emit, KeyOrder, Report};
use anyhow::{anyhow, bail, Context, Result};
use indicatif::{ProgressBar, ProgressStyle};
use seagrasp_calib::camera::calibrate_from_images;
use seagrasp_calib::camera_file;
use seagrasp_calib::handeye::pose_error;
use seagrasp_calib::io::{load_image_folder, read_json, DataError, HandEyeData};
use seagrasp_calib::{
    calibrate_fixed_mount, calibrate_pan_tilt, BoardSpec, CalibrationOptions, CameraCalibration,
    DetectorConfig,
};
use seagrasp_experiments::calibration::calibration_board;
use seagrasp_experiments::calibration_data::{
    write_calibration_data, CalibrationDataSpec, Manifest, ScannerDataSpec,
};
use seagrasp_geometry::{CameraModel, Pose};
use serde::Serialize;
use serde_json::json;
use std::collections::BTreeMap;
use std::fmt::Write;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Runs `seagrasp calibrate …`.
pub fn run(cmd: CalibrateCommand) -> Result<()> {
    match cmd {
        CalibrateCommand::Camera(a) => emit(&camera(&a)?, a.json),
        CalibrateCommand::Arm(a) => emit(&arm(&a)?, a.json),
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

/// Loads every PNG/JPEG of `dir` (sorted by name) as grey images; at least one.
fn load_images(dir: &Path) -> Result<Vec<(String, image::GrayImage)>> {
    let images = load_image_folder(dir).map_err(|e| match e {
        DataError::ReadFolder { dir, source } => anyhow::Error::new(source).context(format!(
            "--images {}: cannot read the folder",
            dir.display()
        )),
        e => e.into(),
    })?;
    if images.is_empty() {
        bail!(
            "--images {}: no PNG or JPEG images in the folder",
            dir.display()
        );
    }
    Ok(images)
}

/// A spinner on stderr (hidden with `--json`).
pub fn spinner(json: bool, msg: &str) -> ProgressBar {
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

/// An image left out, and why.
#[derive(Debug, Serialize)]
pub struct Rejected {
    /// The image.
    pub image: String,
    /// Why it was left out.
    pub reason: String,
}

fn rejected_list(rejected: &[(String, String)]) -> Vec<Rejected> {
    rejected
        .iter()
        .map(|(n, r)| Rejected {
            image: n.clone(),
            reason: r.clone(),
        })
        .collect()
}

/// One view's RMS reprojection error.
#[derive(Debug, Serialize)]
pub struct ViewRms {
    image: String,
    rms_px: f64,
}

/// Wall-clock timings of `calibrate camera`, seconds.
#[derive(Debug, Serialize)]
pub struct CameraTimes {
    load: f64,
    detect_and_calibrate: f64,
    calibrate_only: f64,
}

/// `calibrate camera`: intrinsics, distortion, their standard deviations and the views.
#[derive(Debug, Serialize)]
pub struct CameraReport {
    rms_px: f64,
    fx: f64,
    fy: f64,
    cx: f64,
    cy: f64,
    dist: [f64; 5],
    std_dev: BTreeMap<String, f64>,
    width: u32,
    height: u32,
    views_used: usize,
    per_view_rms_px: Vec<ViewRms>,
    rejected: Vec<Rejected>,
    time_s: CameraTimes,
    /// Corners used (text only).
    #[serde(skip)]
    n_points: usize,
    /// Standard deviations in the order fx fy cx cy k1 k2 p1 p2 k3 (text only).
    #[serde(skip)]
    sigma: [f64; 9],
    /// The output folder (text only).
    #[serde(skip)]
    out: Option<PathBuf>,
}

impl Report for CameraReport {
    fn write_text(&self, out: &mut String) -> std::fmt::Result {
        writeln!(
            out,
            "camera calibration: {} views used, {} rejected, {} corners",
            self.views_used,
            self.rejected.len(),
            self.n_points
        )?;
        for r in &self.rejected {
            writeln!(out, "  rejected {}: {}", r.image, r.reason)?;
        }
        writeln!(out, "  RMS reprojection error {:.4} px", self.rms_px)?;
        let s = &self.sigma;
        let d = &self.dist;
        writeln!(
            out,
            "  fx {:.3} ± {:.3}  fy {:.3} ± {:.3} px",
            self.fx, s[0], self.fy, s[1]
        )?;
        writeln!(
            out,
            "  cx {:.3} ± {:.3}  cy {:.3} ± {:.3} px",
            self.cx, s[2], self.cy, s[3]
        )?;
        writeln!(
            out,
            "  k1 {:.5} ± {:.5}  k2 {:.5} ± {:.5}  k3 {:.5} ± {:.5}",
            d[0], s[4], d[1], s[5], d[4], s[8]
        )?;
        writeln!(
            out,
            "  p1 {:.6} ± {:.6}  p2 {:.6} ± {:.6}",
            d[2], s[6], d[3], s[7]
        )?;
        let t = &self.time_s;
        writeln!(
            out,
            "  time: detection + calibration {:.3} s, calibration alone {:.3} s (loading {:.3} s)",
            t.detect_and_calibrate, t.calibrate_only, t.load
        )?;
        for v in &self.per_view_rms_px {
            writeln!(out, "  {:<24} {:.4} px", v.image, v.rms_px)?;
        }
        if let Some(dir) = &self.out {
            writeln!(
                out,
                "  wrote camera_info.yaml, opencv.yaml, camera.toml, residuals.png, coverage.png, report.json to {}",
                dir.display()
            )?;
        }
        Ok(())
    }
}

/// Writes the files of `calibrate camera --out`.
fn write_camera_files(out: &Path, cal: &CameraCalibration, rejected: &[Rejected]) -> Result<()> {
    let c = &cal.camera;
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
    camera_file::write(&out.join("camera.toml"), &camera_file::to_toml(c)?)?;
    crate::calib_plot::residuals(&out.join("residuals.png"), cal)?;
    crate::calib_plot::coverage(&out.join("coverage.png"), cal)?;
    let report = json!({
        "calibration": cal,
        "rejected": rejected,
    });
    camera_file::write(
        &out.join("report.json"),
        &serde_json::to_string_pretty(&report)?,
    )?;
    Ok(())
}

/// `calibrate camera`.
fn camera(a: &CameraArgs) -> Result<CameraReport> {
    let board = parse_board(&a.board, a.square)?;
    let (cal, rejected, [t_load, t_total, t_solve]) = calibrate_folder(&a.images, &board, a.json)?;
    let rejected = rejected_list(&rejected);
    if let Some(out) = &a.out {
        write_camera_files(out, &cal, &rejected)?;
    }
    let k = &cal.camera.intrinsics;
    let d = &cal.camera.distortion;
    let std_names = ["fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2", "k3"];
    Ok(CameraReport {
        rms_px: cal.rms_px,
        fx: k.fx_px,
        fy: k.fy_px,
        cx: k.cx_px,
        cy: k.cy_px,
        dist: [d.k1, d.k2, d.p1, d.p2, d.k3],
        std_dev: std_names
            .iter()
            .zip(cal.std_dev)
            .map(|(n, s)| ((*n).to_owned(), s))
            .collect(),
        width: k.width_px,
        height: k.height_px,
        views_used: cal.views.len(),
        per_view_rms_px: cal
            .views
            .iter()
            .map(|v| ViewRms {
                image: v.name.clone(),
                rms_px: v.rms_px,
            })
            .collect(),
        rejected,
        time_s: CameraTimes {
            load: t_load,
            detect_and_calibrate: t_total,
            calibrate_only: t_solve,
        },
        n_points: cal.n_points,
        sigma: cal.std_dev,
        out: a.out.clone(),
    })
}

/// A transform as position and roll–pitch–yaw.
#[derive(Debug, Serialize)]
pub struct PoseOut {
    rpy_rad: [f64; 3],
    xyz_m: [f64; 3],
}

fn pose_out(p: &Pose) -> PoseOut {
    let (r, pi, y) = p.rotation.euler_angles();
    let v = &p.translation.vector;
    PoseOut {
        rpy_rad: [r, pi, y],
        xyz_m: [v[0], v[1], v[2]],
    }
}

/// A transform's error against the simulator's truth, least squares and closed form.
#[derive(Debug, Serialize)]
pub struct PoseErrorOut {
    closed_form_rotation_deg: f64,
    closed_form_translation_mm: f64,
    rotation_deg: f64,
    translation_mm: f64,
}

/// `calibrate arm`: the constant transforms of the mount.
#[derive(Debug, Serialize)]
pub struct ArmReport {
    mount: String,
    observations: usize,
    rejected: Vec<Rejected>,
    rms_m: f64,
    closed_form_rms_m: f64,
    transforms: BTreeMap<String, PoseOut>,
    error_vs_truth: Option<BTreeMap<String, PoseErrorOut>>,
    time_s: f64,
}

impl Report for ArmReport {
    fn write_text(&self, out: &mut String) -> std::fmt::Result {
        writeln!(
            out,
            "scanner-to-arm calibration ({}): {} observations, {} images rejected",
            self.mount,
            self.observations,
            self.rejected.len()
        )?;
        for r in &self.rejected {
            writeln!(out, "  rejected {}: {}", r.image, r.reason)?;
        }
        writeln!(
            out,
            "  Eq. (3) point error RMS: closed form {:.3} mm → least squares {:.3} mm",
            self.closed_form_rms_m * 1e3,
            self.rms_m * 1e3
        )?;
        for (name, v) in &self.transforms {
            let v = serde_json::to_string(v).map_err(|_| std::fmt::Error)?;
            writeln!(out, "  {name}: {v}")?;
        }
        if let Some(errors) = &self.error_vs_truth {
            writeln!(out, "  error against the simulator's truth (scoring only):")?;
            for (name, v) in errors {
                writeln!(
                    out,
                    "    {name}: {:.3} mm, {:.4}° (closed form {:.3} mm, {:.4}°)",
                    v.translation_mm,
                    v.rotation_deg,
                    v.closed_form_translation_mm,
                    v.closed_form_rotation_deg
                )?;
            }
        }
        Ok(())
    }
}

/// `calibrate arm`.
fn arm(a: &ArmArgs) -> Result<ArmReport> {
    let data = HandEyeData::read(&a.data)?;
    let dir = &data.dir;
    let camera: CameraModel = match &a.camera {
        Some(p) => camera_file::load(p)?,
        None => {
            let cam_dir = dir.join(&data.setup.camera_images);
            let board: BoardSpec = read_json(&cam_dir.join("board.json"))?;
            let (cal, _, _) = calibrate_folder(&cam_dir, &board, a.json)?;
            cal.camera
        }
    };
    let pb = if a.json {
        ProgressBar::hidden()
    } else {
        ProgressBar::new(data.samples.len() as u64)
    };
    let (obs, rejected) = data.observations(&camera, &DetectorConfig::default(), || pb.inc(1))?;
    pb.finish_and_clear();
    let setup = &data.setup;
    let object = setup.marker.object_points();
    let t0 = Instant::now();
    let truth = data.truth.as_ref();
    let mut transforms = BTreeMap::new();
    let mut errors = BTreeMap::new();
    let mut add = |name: &str, est: &Pose, cf: &Pose, truth: Option<&Pose>| {
        transforms.insert(name.to_owned(), pose_out(est));
        if let Some(t) = truth {
            let (dt, dr) = pose_error(est, t);
            let (ct, cr) = pose_error(cf, t);
            errors.insert(
                name.to_owned(),
                PoseErrorOut {
                    closed_form_rotation_deg: cr.to_degrees(),
                    closed_form_translation_mm: ct * 1e3,
                    rotation_deg: dr.to_degrees(),
                    translation_mm: dt * 1e3,
                },
            );
        }
    };
    let (rms, cf_rms) = match &data.pan_tilt {
        None => {
            let r = calibrate_fixed_mount(&data.arm, setup.ee_frame, &obs, &object)
                .map_err(|e| anyhow!("{}: {e}", dir.display()))?;
            add(
                "base_from_camera",
                &r.base_from_camera,
                &r.closed_form.0,
                truth.map(|t| &t.base_from_camera),
            );
            add(
                "ee_from_marker",
                &r.ee_from_marker,
                &r.closed_form.1,
                truth.map(|t| &t.ee_from_marker),
            );
            (r.rms_m, r.closed_form_rms_m)
        }
        Some(pt) => {
            let head = setup.head_frame.unwrap_or(pt.max_frame());
            let r = calibrate_pan_tilt(&data.arm, setup.ee_frame, pt, head, &obs, &object)
                .map_err(|e| anyhow!("{}: {e}", dir.display()))?;
            add(
                "t3_ee_from_marker",
                &r.ee_from_marker,
                &r.closed_form.0,
                truth.map(|t| &t.ee_from_marker),
            );
            add(
                "t4_base_from_pan_tilt",
                &r.base_from_pan_tilt,
                &r.closed_form.1,
                truth.and_then(|t| t.base_from_pan_tilt.as_ref()),
            );
            add(
                "t6_pan_tilt_from_camera",
                &r.pan_tilt_from_camera,
                &r.closed_form.2,
                truth.and_then(|t| t.pan_tilt_from_camera.as_ref()),
            );
            (r.rms_m, r.closed_form_rms_m)
        }
    };
    let t_solve = t0.elapsed().as_secs_f64();
    Ok(ArmReport {
        mount: setup.mount.clone(),
        observations: obs.len(),
        rejected: rejected_list(&rejected),
        rms_m: rms,
        closed_form_rms_m: cf_rms,
        transforms,
        error_vs_truth: truth.map(|_| errors),
        time_s: t_solve,
    })
}

/// `sim calibration-data`: the manifest written (what `--json` prints), and what the text
/// names.
#[derive(Debug, Serialize)]
pub struct CalibrationDataReport {
    #[serde(flatten)]
    manifest: Manifest,
    #[serde(skip)]
    out: PathBuf,
    #[serde(skip)]
    scanner_only: bool,
    #[serde(skip)]
    board: BoardSpec,
}

impl Report for CalibrationDataReport {
    /// The manifest's fields and its data sets (a `BTreeMap`) are declared in alphabetical
    /// order, so this is the sorted order without the detour through `serde_json::Value`.
    fn key_order(&self) -> KeyOrder {
        KeyOrder::Declared
    }

    fn write_text(&self, out: &mut String) -> std::fmt::Result {
        let dir = &self.out;
        if self.scanner_only {
            writeln!(
                out,
                "wrote {} scanner calibration images to {}",
                self.manifest.images("scanner"),
                dir.join("scanner").display()
            )?;
            return writeln!(
                out,
                "  try: seagrasp calibrate scanner --data {}",
                dir.display()
            );
        }
        writeln!(
            out,
            "wrote {} chessboard views, {} fixed-mount and {} pan-tilt marker images to {}",
            self.manifest.images("camera"),
            self.manifest.images("arm-fixed"),
            self.manifest.images("arm-pantilt"),
            dir.display()
        )?;
        let b = &self.board;
        writeln!(
            out,
            "  try: seagrasp calibrate camera --images {} --board {}x{} --square {}",
            dir.join("camera").display(),
            b.cols,
            b.rows,
            b.square_m
        )?;
        writeln!(
            out,
            "       seagrasp calibrate arm --data {}",
            dir.join("arm-fixed").display()
        )?;
        writeln!(
            out,
            "       seagrasp calibrate scanner --data {}",
            dir.display()
        )
    }
}

/// `seagrasp sim calibration-data`.
pub fn run_calibration_data(a: CalibrationDataArgs) -> Result<()> {
    let report = calibration_data(&a)?;
    emit(&report, a.json)
}

fn calibration_data(a: &CalibrationDataArgs) -> Result<CalibrationDataReport> {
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
    let spec = CalibrationDataSpec {
        views: a.views,
        marker_poses: a.marker_poses,
        scanner: ScannerDataSpec {
            views: a.scanner_views,
            poses: a.scanner_poses,
            steps: a.scanner_steps,
            design: match &a.scanner_model {
                Some(p) => seagrasp_scanner::ScannerModel::from_toml_file(p)?,
                None => seagrasp_scanner::ScannerModel::default(),
            },
        },
        scanner_only: a.scanner_only,
        skip_scanner: a.skip_scanner,
        seed: a.seed,
    };
    let mut pb: Option<ProgressBar> = None;
    let manifest = write_calibration_data(&a.out, &spec, |msg| match &pb {
        Some(p) => p.set_message(msg.to_owned()),
        None => pb = Some(spinner(a.json, msg)),
    });
    if let Some(p) = &pb {
        p.finish_and_clear();
    }
    let manifest = manifest.with_context(|| format!("--out {}", a.out.display()))?;
    let b = calibration_board();
    Ok(CalibrationDataReport {
        manifest,
        out: a.out.clone(),
        scanner_only: a.scanner_only,
        board: BoardSpec {
            cols: b.cols,
            rows: b.rows,
            square_m: b.square_m,
        },
    })
}
