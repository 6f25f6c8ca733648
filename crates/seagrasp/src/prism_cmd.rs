//! `seagrasp experiment prism|peaks|framerate`: paper 2's experiments with the laser scanner.
//! The experiments themselves are in [`seagrasp_experiments::prism_experiment`] and
//! [`seagrasp_experiments::scanner_studies`]; this module parses, calls and reports.

use crate::args::prism::{FramerateArgs, PeaksArgs, PrismArgs};
use crate::output::{emit, JsonLayout, KeyOrder, Report};
use crate::scan_cmd::{bar, cloud_png, load_scanner, triangulation_kind};
use anyhow::{bail, Result};
use indicatif::ProgressBar;
use seagrasp_experiments::prism::PrismPoseResult;
use seagrasp_experiments::prism_experiment::{
    run_prism_experiment, MeanSd, PrismConfig, PrismProgress, PrismSummary, PAPER_ANGLE_ERROR_DEG,
    PAPER_EDGE_ERROR_MM,
};
use seagrasp_experiments::scanner_studies::{
    frame_rate_table, peak_study, FrameRateTable, PeakStudy,
};
use seagrasp_scanner::peaks::ExtractConfig;
use seagrasp_scanner::StepRange;
use seagrasp_sim::laser_scan::StripeConfig;
use serde::Serialize;
use serde_json::json;
use std::fmt::Write;
use std::time::Instant;

/// Edge and angle errors as the JSON prints them (keys alphabetical).
#[derive(Debug, Serialize)]
struct Errors {
    angle_error_deg: MeanSd,
    edge_error_mm: MeanSd,
}

impl From<PrismSummary> for Errors {
    fn from(s: PrismSummary) -> Self {
        Self {
            angle_error_deg: s.angle_error_deg,
            edge_error_mm: s.edge_error_mm,
        }
    }
}

/// `experiment prism`: the per-pose results and their summary (keys in this order).
#[derive(Debug, Serialize)]
pub struct PrismReport {
    poses: usize,
    edge_error_mm: MeanSd,
    angle_error_deg: MeanSd,
    paper: Errors,
    method: String,
    estimator: &'static str,
    steps: u32,
    noise: bool,
    wall_time_s: f64,
    calibrated: bool,
    calibration: Option<serde_json::Value>,
    design_model: Option<Errors>,
    per_pose: Vec<PrismPoseResult>,
}

impl Report for PrismReport {
    fn key_order(&self) -> KeyOrder {
        KeyOrder::Declared
    }

    fn write_text(&self, out: &mut String) -> std::fmt::Result {
        if let Some(c) = &self.calibration {
            writeln!(
                out,
                "scanner calibrated first (paper 2 §4.1) on simulated data of the as-built scanner:"
            )?;
            for st in c["steps"].as_array().into_iter().flatten() {
                writeln!(
                    out,
                    "  §{} {}",
                    st["section"].as_str().unwrap_or(""),
                    st["name"].as_str().unwrap_or("")
                )?;
                if let Some(errs) = st["errors"].as_object() {
                    for (n, e) in errs {
                        writeln!(
                            out,
                            "      {n:55} error {:.5}",
                            e["error"].as_f64().unwrap_or(f64::NAN)
                        )?;
                    }
                }
            }
        }
        writeln!(
            out,
            "prism test (paper 2, §5.1), {} poses, {} lines per scan, {} triangulation{}:",
            self.poses,
            self.steps,
            self.method,
            if self.calibrated {
                ", calibrated model"
            } else {
                ""
            }
        )?;
        for r in &self.per_pose {
            writeln!(
                out,
                "  pose {:2}: {:.2} m, {:6} points, edge {:.3} mm (error {:.3} mm), angle {:.4}° (error {:.4}°)",
                r.pose,
                r.distance_m,
                r.points,
                r.measurement.edge_m * 1e3,
                r.edge_error_m * 1e3,
                r.measurement.apex_angle_rad.to_degrees(),
                r.angle_error_rad.to_degrees()
            )?;
        }
        let (e, a) = (self.edge_error_mm, self.angle_error_deg);
        writeln!(
            out,
            "edge error  {:.3} ± {:.3} mm   (paper: 0.53 ± 0.27 mm)",
            e.mean, e.sd
        )?;
        writeln!(
            out,
            "angle error {:.4} ± {:.4}°  (paper: 0.072 ± 0.015°)",
            a.mean, a.sd
        )?;
        if let Some(d) = &self.design_model {
            writeln!(
                out,
                "with the uncalibrated design model instead: edge error {:.3} mm, angle error {:.4}° (mean)",
                d.edge_error_mm.mean, d.angle_error_deg.mean
            )?;
        }
        Ok(())
    }
}

/// Shows the experiment's progress on stderr (hidden with `--json`).
struct PrismBars {
    json: bool,
    bar: ProgressBar,
}

impl PrismBars {
    fn on(&mut self, p: PrismProgress) {
        match p {
            PrismProgress::RenderingCalibrationData => {
                self.bar = bar(1, self.json, "rendering the calibration data");
            }
            PrismProgress::Calibrating => self.bar.set_message("calibrating (§4.1.1–4.1.5)"),
            PrismProgress::Calibrated | PrismProgress::PosesDone => self.bar.finish_and_clear(),
            PrismProgress::PosesStarted { poses, design } => {
                let what = if design {
                    "prism poses, design model"
                } else {
                    "prism poses"
                };
                self.bar = bar(poses as u64, self.json, what);
            }
            PrismProgress::PoseDone => self.bar.inc(1),
        }
    }
}

/// Runs `experiment prism`.
pub fn run_prism(args: PrismArgs) -> Result<()> {
    emit(&prism(&args)?, args.json)
}

fn prism(args: &PrismArgs) -> Result<PrismReport> {
    let poses = args.poses.unwrap_or(if args.calibrated { 4 } else { 10 });
    if poses == 0 || poses > 100 {
        bail!("--poses must be in 1..=100, got {poses}");
    }
    if args.steps < 20 || args.steps > 2251 {
        bail!("--steps must be in 20..=2251, got {}", args.steps);
    }
    let config = PrismConfig {
        design: load_scanner(&args.model)?,
        poses,
        steps: StepRange::centred(1125, args.steps)?,
        method: triangulation_kind(args.method),
        stripe: if args.noiseless {
            StripeConfig::noiseless()
        } else {
            StripeConfig::default()
        },
        extract: ExtractConfig {
            estimator: args.estimator.peak(),
            ..ExtractConfig::default()
        },
        seed: args.seed,
        calibrated: args.calibrated,
        compare_design: args.compare_design,
    };
    let wall = Instant::now();
    let mut bars = PrismBars {
        json: args.json,
        bar: ProgressBar::hidden(),
    };
    let run = run_prism_experiment(&config, |p| bars.on(p))?;
    if let Some(p) = &args.png {
        let scan = run.pose0_scan(&config)?;
        cloud_png(
            &scan.cloud,
            &run.truth,
            p,
            "prism, pose 0 — distance to the floor",
        )?;
    }
    let calibration = run.calibration.as_ref().map(|c| {
        json!({
            "as_built_seed": c.as_built_seed,
            "data": {"air_camera_views": c.air_camera_views, "water_camera_views": c.water_camera_views,
                     "air_laser_poses": c.air_laser_poses, "water_laser_poses": c.water_laser_poses,
                     "steps_per_pose": c.steps_per_pose, "images_rejected": c.images_rejected.len()},
            "steps": crate::scanner_calib_cmd::reports_json(&c.steps),
            "time_s": {"render": c.render_s, "detect_and_calibrate": c.detect_and_calibrate_s},
        })
    });
    Ok(PrismReport {
        poses,
        edge_error_mm: run.summary.edge_error_mm,
        angle_error_deg: run.summary.angle_error_deg,
        paper: Errors {
            angle_error_deg: PAPER_ANGLE_ERROR_DEG,
            edge_error_mm: PAPER_EDGE_ERROR_MM,
        },
        method: format!("{:?}", args.method),
        estimator: args.estimator.peak().name(),
        steps: args.steps,
        noise: !args.noiseless,
        wall_time_s: wall.elapsed().as_secs_f64(),
        calibrated: args.calibrated,
        calibration,
        design_model: run
            .design_model
            .as_deref()
            .map(|r| PrismSummary::of(r).into()),
        per_pose: run.per_pose,
    })
}

/// `experiment peaks`: the peak-estimator study.
#[derive(Debug, Serialize)]
#[serde(transparent)]
pub struct PeaksReport(PeakStudy);

impl Report for PeaksReport {
    fn json_layout(&self) -> JsonLayout {
        JsonLayout::Pretty
    }

    fn write_text(&self, out: &mut String) -> std::fmt::Result {
        writeln!(out, "peak estimators on Gaussian stripes (peak 150 DN over 15 DN, 8-bit, truth uniform in the pixel):")?;
        writeln!(
            out,
            "  {:15} {:>6} {:>7} {:>10} {:>9} {:>9} {:>5}",
            "estimator", "σ px", "noise", "bias px", "sd px", "max px", "fail"
        )?;
        for r in &self.0.rows {
            writeln!(
                out,
                "  {:15} {:6.1} {:7.1} {:10.4} {:9.4} {:9.4} {:5}",
                r.estimator.name(),
                r.sigma_px,
                r.noise_dn,
                r.bias_px,
                r.sd_px,
                r.max_abs_px,
                r.failures
            )?;
        }
        Ok(())
    }
}

/// Runs `experiment peaks`.
pub fn run_peaks(args: PeaksArgs) -> Result<()> {
    if args.trials < 10 {
        bail!("--trials must be at least 10, got {}", args.trials);
    }
    emit(&PeaksReport(peak_study(args.trials, args.seed)?), args.json)
}

/// `experiment framerate`: the frame-rate model's table.
#[derive(Debug, Serialize)]
#[serde(transparent)]
pub struct FramerateReport(FrameRateTable);

impl Report for FramerateReport {
    fn json_layout(&self) -> JsonLayout {
        JsonLayout::Pretty
    }

    fn write_text(&self, out: &mut String) -> std::fmt::Result {
        writeln!(out, "frame-rate model (paper 2, Fig. 2): 200 fps camera, 1 ms exposure, galvo 0.2 ms + 0.3 ms/°, 18° range, 10 ms fly-back")?;
        for r in &self.0.rows {
            writeln!(
                out,
                "  step {:6.3}°: {:5} lines, {:.2} ms/line ({}), {:7.3} scans/s",
                r.step_rad.to_degrees(),
                r.lines,
                r.line_time_s * 1e3,
                if r.camera_bound {
                    "camera-bound"
                } else {
                    "galvo-bound"
                },
                r.scan_rate_hz
            )?;
        }
        if let Some(s) = self.0.step_deg_for_6hz {
            writeln!(out, "  6 scans/s from {s:.3}° steps on")?;
        }
        Ok(())
    }
}

/// Runs `experiment framerate`.
pub fn run_framerate(args: FramerateArgs) -> Result<()> {
    emit(&FramerateReport(frame_rate_table()), args.json)
}
