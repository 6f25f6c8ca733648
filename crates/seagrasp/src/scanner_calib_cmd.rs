//! `seagrasp calibrate scanner` and the scanner part of `seagrasp sim calibration-data`
//! (paper 2, §4.1).
//!
//! Layout of a scanner data set (`DIR/scanner/` of `sim calibration-data`):
//!
//! ```text
//! rig.toml                 the design model (ScannerModel TOML): specifications that are not
//!                          calibrated (refractive indices, port thicknesses, laser aperture,
//!                          mirror size and δ, laser–mirror distance) and starting values
//! board.json               {"cols", "rows", "square_m"} of the chessboard
//! air-camera/board_NNN.png       §4.1.1 in-air chessboard views
//! air-laser/frames.csv           §4.1.2: view,board_image,stripe_image,step (one row per frame)
//! air-laser/pose_NN/board.png    the target's chessboard
//! air-laser/pose_NN/step_±SSSS.png  the stripe at galvanometer step S
//! water-camera/, water-laser/    §4.1.3 and §4.1.4, the same under water
//! truth.toml               the true model (scoring only; absent for real data)
//! ```

use crate::camera_file;
use anyhow::{anyhow, bail, Context, Result};
use clap::Args;
use image::GrayImage;
use indicatif::{ProgressBar, ProgressStyle};
use seagrasp_calib::scanner::{
    calibrate_scanner, detect_board_views, laser_view, LaserView, ScannerCalibOptions,
    ScannerCalibration, ScannerData, StepReport,
};
use seagrasp_calib::{BoardSpec, DetectorConfig};
use seagrasp_experiments::calibration::BoardView;
use seagrasp_experiments::scanner_calibration::{
    as_built, scanner_calibration_data, LaserTargetView, ScannerCalibrationData, ScannerDataConfig,
};
use seagrasp_scanner::peaks::ExtractConfig;
use seagrasp_scanner::ScannerModel;
use serde_json::json;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

#[derive(Debug, Args)]
pub struct ScannerArgs {
    /// A scanner data set folder (`DIR/scanner` of `sim calibration-data`, or `DIR` itself).
    #[arg(long)]
    data: PathBuf,
    /// Write the calibrated model (ScannerModel TOML) here.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Machine-readable output.
    #[arg(long)]
    json: bool,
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

fn board_spec(d: &ScannerCalibrationData) -> BoardSpec {
    BoardSpec {
        cols: d.board.cols,
        rows: d.board.rows,
        square_m: d.board.square_m,
    }
}

fn save_png(img: &GrayImage, path: &Path) -> Result<()> {
    img.save(path)
        .with_context(|| format!("writing {}", path.display()))
}

fn write_boards(dir: &Path, views: &[BoardView]) -> Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    for v in views {
        save_png(&v.image, &dir.join(&v.name))?;
    }
    Ok(())
}

fn write_laser(dir: &Path, views: &[LaserTargetView]) -> Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let mut csv = String::from("view,board_image,stripe_image,step\n");
    for v in views {
        let vd = dir.join(&v.name);
        std::fs::create_dir_all(&vd).with_context(|| format!("creating {}", vd.display()))?;
        save_png(&v.board_image, &vd.join("board.png"))?;
        for (s, img) in &v.frames {
            let name = format!("step_{s:+05}.png");
            save_png(img, &vd.join(&name))?;
            csv.push_str(&format!(
                "{},{}/board.png,{}/{name},{s}\n",
                v.name, v.name, v.name
            ));
        }
    }
    camera_file::write(&dir.join("frames.csv"), &csv)
}

/// Options of the simulated scanner data set.
pub struct ScannerDataSpec {
    /// Chessboard views per camera set.
    pub views: usize,
    /// Target poses per laser set.
    pub poses: usize,
    /// Galvanometer steps per target pose.
    pub steps: usize,
    /// The design model (the truth is it "as built").
    pub design: ScannerModel,
}

/// The data-set configuration of `spec`: `steps` evenly from −1000 to 1000.
pub fn data_config(spec: &ScannerDataSpec) -> ScannerDataConfig {
    let n = spec.steps.max(1);
    let steps = if n == 1 {
        vec![0]
    } else {
        (0..n)
            .map(|k| -1000 + (2000 * k / (n - 1)) as i32)
            .collect()
    };
    ScannerDataConfig {
        air_camera_views: spec.views,
        air_laser_poses: spec.poses,
        water_camera_views: spec.views,
        water_laser_poses: spec.poses,
        steps,
        ..ScannerDataConfig::default()
    }
}

/// Renders and writes `DIR/scanner/`; returns the number of images.
pub fn write_scanner_data(dir: &Path, spec: &ScannerDataSpec, seed: u64) -> Result<usize> {
    let truth = as_built(&spec.design, seed);
    let d = scanner_calibration_data(&truth, &data_config(spec), seed)?;
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    write_boards(&dir.join("air-camera"), &d.air_camera)?;
    write_boards(&dir.join("water-camera"), &d.water_camera)?;
    write_laser(&dir.join("air-laser"), &d.air_laser)?;
    write_laser(&dir.join("water-laser"), &d.water_laser)?;
    camera_file::write(
        &dir.join("board.json"),
        &serde_json::to_string_pretty(&board_spec(&d))?,
    )?;
    spec.design.save_toml(&dir.join("rig.toml"))?;
    truth.save_toml(&dir.join("truth.toml"))?;
    let frames: usize = d
        .air_laser
        .iter()
        .chain(&d.water_laser)
        .map(|v| 1 + v.frames.len())
        .sum();
    Ok(d.air_camera.len() + d.water_camera.len() + frames)
}

fn load_image(path: &Path) -> Result<GrayImage> {
    Ok(image::open(path)
        .with_context(|| format!("reading image {}", path.display()))?
        .to_luma8())
}

/// Chessboard images of a folder, sorted by name.
fn load_folder(dir: &Path) -> Result<Vec<(String, GrayImage)>> {
    let entries = std::fs::read_dir(dir)
        .with_context(|| format!("{}: cannot read the folder", dir.display()))?;
    let mut paths: Vec<PathBuf> = entries
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            p.extension()
                .and_then(|e| e.to_str())
                .is_some_and(|e| matches!(e.to_ascii_lowercase().as_str(), "png" | "jpg" | "jpeg"))
        })
        .collect();
    paths.sort();
    paths
        .iter()
        .map(|p| {
            let name = p
                .file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_default();
            Ok((name, load_image(p)?))
        })
        .collect()
}

/// A laser folder: `frames.csv` and the images it names.
fn load_laser(
    dir: &Path,
    board: &BoardSpec,
    rejected: &mut Vec<(String, String)>,
) -> Result<Vec<LaserView>> {
    let csv_path = dir.join("frames.csv");
    let mut rdr = csv::Reader::from_path(&csv_path)
        .with_context(|| format!("reading {}", csv_path.display()))?;
    let mut by_view: BTreeMap<String, (String, Vec<(String, i32)>)> = BTreeMap::new();
    for (line, rec) in rdr.records().enumerate() {
        let rec = rec.with_context(|| format!("reading {}", csv_path.display()))?;
        if rec.len() != 4 {
            bail!(
                "{} line {}: expected view,board_image,stripe_image,step, got {} fields",
                csv_path.display(),
                line + 2,
                rec.len()
            );
        }
        let step: i32 = rec[3].trim().parse().map_err(|_| {
            anyhow!(
                "{} line {}: field 'step' = '{}' is not a whole number of galvanometer steps",
                csv_path.display(),
                line + 2,
                &rec[3]
            )
        })?;
        let e = by_view
            .entry(rec[0].to_owned())
            .or_insert_with(|| (rec[1].to_owned(), Vec::new()));
        e.1.push((rec[2].to_owned(), step));
    }
    let mut out = Vec::new();
    for (name, (board_image, frames)) in by_view {
        let board_img = load_image(&dir.join(&board_image))?;
        let imgs: Vec<(String, i32, GrayImage)> = frames
            .iter()
            .map(|(f, s)| Ok((f.clone(), *s, load_image(&dir.join(f))?)))
            .collect::<Result<_>>()?;
        let refs: Vec<(String, i32, &GrayImage)> =
            imgs.iter().map(|(f, s, i)| (f.clone(), *s, i)).collect();
        match laser_view(
            &name,
            &board_img,
            &refs,
            board,
            &DetectorConfig::default(),
            &ExtractConfig::default(),
        ) {
            Ok(v) => out.push(v),
            Err(e) => rejected.push(e),
        }
    }
    Ok(out)
}

fn read_board(path: &Path) -> Result<BoardSpec> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    let mut de = serde_json::Deserializer::from_str(&text);
    let b: BoardSpec = serde_path_to_error::deserialize(&mut de)
        .map_err(|e| anyhow!("{}: field '{}': {}", path.display(), e.path(), e.inner()))?;
    b.validate()
        .map_err(|e| anyhow!("{}: {e}", path.display()))?;
    Ok(b)
}

/// Reports as JSON: per step its residual and parameter errors.
pub fn reports_json(steps: &[StepReport]) -> serde_json::Value {
    serde_json::Value::Array(
        steps
            .iter()
            .map(|r| {
                json!({
                    "section": r.section,
                    "name": r.name,
                    r.residual_name: r.residual,
                    "initial_residual": r.initial_residual,
                    "observations": r.observations,
                    "views_used": r.views_used,
                    "rejected": r.rejected.iter().map(|(n, w)| json!({"item": n, "reason": w})).collect::<Vec<_>>(),
                    "errors": r.errors.iter().map(|e| (e.name.clone(), json!({"estimate": e.estimate, "truth": e.truth, "error": e.error}))).collect::<serde_json::Map<_, _>>(),
                    "time_s": r.time_s,
                })
            })
            .collect(),
    )
}

/// Prints the reports for people.
pub fn print_reports(steps: &[StepReport]) {
    for r in steps {
        let start = r
            .initial_residual
            .map(|v| format!(" (start {v:.4})"))
            .unwrap_or_default();
        println!(
            "§{} {}: {} = {:.4}{start}; {} observations, {} views/steps, {:.2} s",
            r.section, r.name, r.residual_name, r.residual, r.observations, r.views_used, r.time_s
        );
        for (n, why) in r.rejected.iter().take(6) {
            println!("    left out {n}: {why}");
        }
        if r.rejected.len() > 6 {
            println!("    … and {} more left out", r.rejected.len() - 6);
        }
        for e in &r.errors {
            println!("    {:55} error {:.5}", e.name, e.error);
        }
    }
}

pub fn run(a: ScannerArgs) -> Result<()> {
    let dir = if a.data.join("scanner").join("rig.toml").exists() {
        a.data.join("scanner")
    } else {
        a.data.clone()
    };
    let rig = dir.join("rig.toml");
    if !rig.exists() {
        bail!(
            "--data {}: no rig.toml (the design model) in the folder; expected the layout of `seagrasp sim calibration-data` (DIR/scanner/rig.toml, board.json, air-camera/, air-laser/, water-camera/, water-laser/)",
            a.data.display()
        );
    }
    let nominal = ScannerModel::from_toml_file(&rig)?;
    let board = read_board(&dir.join("board.json"))?;
    let truth = if dir.join("truth.toml").exists() {
        Some(ScannerModel::from_toml_file(&dir.join("truth.toml"))?)
    } else {
        None
    };
    let t0 = Instant::now();
    let pb = spinner(a.json, "loading images, detecting boards and stripes");
    let det = DetectorConfig::default();
    let mut rejected = Vec::new();
    let air_images = load_folder(&dir.join("air-camera"))?;
    // The image size is the images', the design's only when there are none.
    let (width_px, height_px) = air_images.first().map_or(
        (
            nominal.camera.intrinsics.width_px,
            nominal.camera.intrinsics.height_px,
        ),
        |(_, i)| i.dimensions(),
    );
    let (air_camera, r) = detect_board_views(&air_images, &board, &det);
    rejected.extend(r);
    let (water_camera, r) =
        detect_board_views(&load_folder(&dir.join("water-camera"))?, &board, &det);
    rejected.extend(r);
    let air_laser = load_laser(&dir.join("air-laser"), &board, &mut rejected)?;
    let water_laser = load_laser(&dir.join("water-laser"), &board, &mut rejected)?;
    let data = ScannerData {
        board,
        width_px,
        height_px,
        air_camera,
        air_laser,
        water_camera,
        water_laser,
    };
    let t_load = t0.elapsed().as_secs_f64();
    pb.set_message("calibrating (§4.1.1–4.1.5)");
    let t1 = Instant::now();
    let cal: ScannerCalibration = calibrate_scanner(
        &data,
        &nominal,
        &ScannerCalibOptions::default(),
        truth.as_ref(),
    )
    .map_err(|e| anyhow!("scanner calibration of {}: {e}", dir.display()))?;
    pb.finish_and_clear();
    let t_cal = t1.elapsed().as_secs_f64();
    if let Some(out) = &a.out {
        cal.model.save_toml(out)?;
    }
    if a.json {
        let v = json!({
            "data": dir.display().to_string(),
            "steps": reports_json(&cal.steps),
            "images_rejected": rejected.iter().map(|(n, w)| json!({"image": n, "reason": w})).collect::<Vec<_>>(),
            "truth": truth.is_some(),
            "model": cal.model,
            "time_s": {"load_and_detect": t_load, "calibrate": t_cal},
        });
        println!("{v}");
        return Ok(());
    }
    println!(
        "scanner calibration (paper 2 §4.1) of {}: {} + {} chessboard views, {} + {} target poses",
        dir.display(),
        data.air_camera.len(),
        data.water_camera.len(),
        data.air_laser.len(),
        data.water_laser.len()
    );
    for (n, w) in &rejected {
        println!("  rejected {n}: {w}");
    }
    print_reports(&cal.steps);
    if truth.is_none() {
        println!("  (no truth.toml: parameter errors not scored)");
    }
    println!("  time: loading and detection {t_load:.2} s, calibration {t_cal:.2} s");
    if let Some(out) = &a.out {
        println!("  wrote the calibrated model to {}", out.display());
    }
    Ok(())
}
