//! `seagrasp calibrate scanner` (paper 2, §4.1).
//!
//! The data set is read with [`seagrasp_calib::io::load_scanner_data`]; its layout (`DIR/scanner/`
//! of `sim calibration-data`) is documented in [`seagrasp_experiments::calibration_data`]:
//! `rig.toml` (the design model: specifications that are not calibrated and starting values),
//! `board.json`, `air-camera/`, `air-laser/`, `water-camera/`, `water-laser/`, and `truth.toml`
//! (scoring only; absent for real data).

use crate::args::calib::ScannerArgs;
use crate::calib_cmd::{spinner, Rejected};
use crate::output::{emit, Report};
use anyhow::{anyhow, bail, Context, Result};
use seagrasp_calib::io::{load_scanner_data, read_board};
use seagrasp_calib::scanner::{
    calibrate_scanner, ScannerCalibOptions, ScannerCalibration, StepReport,
};
use seagrasp_scanner::ScannerModel;
use serde::Serialize;
use serde_json::json;
use std::fmt::Write;
use std::path::PathBuf;
use std::time::Instant;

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

/// The reports for people.
pub fn write_reports(out: &mut String, steps: &[StepReport]) -> std::fmt::Result {
    for r in steps {
        let start = r
            .initial_residual
            .map(|v| format!(" (start {v:.4})"))
            .unwrap_or_default();
        writeln!(
            out,
            "§{} {}: {} = {:.4}{start}; {} observations, {} views/steps, {:.2} s",
            r.section, r.name, r.residual_name, r.residual, r.observations, r.views_used, r.time_s
        )?;
        for (n, why) in r.rejected.iter().take(6) {
            writeln!(out, "    left out {n}: {why}")?;
        }
        if r.rejected.len() > 6 {
            writeln!(out, "    … and {} more left out", r.rejected.len() - 6)?;
        }
        for e in &r.errors {
            writeln!(out, "    {:55} error {:.5}", e.name, e.error)?;
        }
    }
    Ok(())
}

/// Wall-clock timings of `calibrate scanner`, seconds.
#[derive(Debug, Serialize)]
pub struct ScannerTimes {
    load_and_detect: f64,
    calibrate: f64,
}

/// `calibrate scanner`: every step's report and the calibrated model.
#[derive(Debug, Serialize)]
pub struct ScannerReport {
    data: String,
    steps: serde_json::Value,
    images_rejected: Vec<Rejected>,
    truth: bool,
    model: ScannerModel,
    time_s: ScannerTimes,
    /// The steps, for the text.
    #[serde(skip)]
    step_reports: Vec<StepReport>,
    /// Views and target poses used: in-air and underwater camera, in-air and underwater laser.
    #[serde(skip)]
    counts: [usize; 4],
    /// `--out`.
    #[serde(skip)]
    out: Option<PathBuf>,
}

impl Report for ScannerReport {
    fn write_text(&self, out: &mut String) -> std::fmt::Result {
        let [ac, wc, al, wl] = self.counts;
        writeln!(
            out,
            "scanner calibration (paper 2 §4.1) of {}: {ac} + {wc} chessboard views, {al} + {wl} target poses",
            self.data
        )?;
        for r in &self.images_rejected {
            writeln!(out, "  rejected {}: {}", r.image, r.reason)?;
        }
        write_reports(out, &self.step_reports)?;
        if !self.truth {
            writeln!(out, "  (no truth.toml: parameter errors not scored)")?;
        }
        let t = &self.time_s;
        writeln!(
            out,
            "  time: loading and detection {:.2} s, calibration {:.2} s",
            t.load_and_detect, t.calibrate
        )?;
        if let Some(p) = &self.out {
            writeln!(out, "  wrote the calibrated model to {}", p.display())?;
        }
        Ok(())
    }
}

/// Runs `seagrasp calibrate scanner`.
pub fn run(a: ScannerArgs) -> Result<()> {
    emit(&scanner(&a)?, a.json)
}

fn scanner(a: &ScannerArgs) -> Result<ScannerReport> {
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
    // The image size is the images', the design's only when there are none.
    let k = nominal.camera.intrinsics;
    let (data, rejected) = load_scanner_data(&dir, board, (k.width_px, k.height_px))?;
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
    // After the model: a camera Kalibr cannot hold (k3 ≠ 0) fails the run with the model kept.
    if let Some(path) = &a.camchain {
        let text = seagrasp_calib::camera_file::to_kalibr_camchain(
            &cal.model.camera,
            "/scanner/image_raw",
        )
        .with_context(|| format!("--camchain {}", path.display()))?;
        seagrasp_calib::camera_file::write(path, &text)?;
    }
    Ok(ScannerReport {
        data: dir.display().to_string(),
        steps: reports_json(&cal.steps),
        images_rejected: rejected
            .into_iter()
            .map(|(image, reason)| Rejected { image, reason })
            .collect(),
        truth: truth.is_some(),
        model: cal.model,
        time_s: ScannerTimes {
            load_and_detect: t_load,
            calibrate: t_cal,
        },
        step_reports: cal.steps,
        counts: [
            data.air_camera.len(),
            data.water_camera.len(),
            data.air_laser.len(),
            data.water_laser.len(),
        ],
        out: a.out.clone(),
    })
}
