//! `seagrasp experiment prism|peaks|framerate`: paper 2's experiments with the laser scanner.

use crate::scan_cmd::{bar, cloud_png, fit_cones, load_scanner, Estimator, Method};
use anyhow::{bail, Result};
use clap::Args;
use seagrasp_experiments::prism::{prism_setup, run_prism_pose_measured, PrismPoseResult};
use seagrasp_scanner::peaks::{measure_estimators, ExtractConfig};
use seagrasp_scanner::timing::FrameRateModel;
use seagrasp_scanner::Scanner;
use seagrasp_scanner::StepRange;
use seagrasp_scanner::Triangulation;
use seagrasp_sim::laser_scan::{ScanSimulator, StripeConfig};
use serde_json::json;
use std::path::PathBuf;
use std::time::Instant;

#[derive(Debug, Args)]
pub struct PrismArgs {
    /// Prism poses (the paper uses 10; default 10, or 4 with --calibrated).
    #[arg(long)]
    poses: Option<usize>,
    /// Lines per scan.
    #[arg(long, default_value_t = 226)]
    steps: u32,
    /// Triangulation method.
    #[arg(long, value_enum, default_value = "cone")]
    method: Method,
    /// Sub-pixel peak estimator.
    #[arg(long, value_enum, default_value = "gaussian")]
    estimator: Estimator,
    /// Scanner model (TOML); the built-in reference scanner otherwise.
    #[arg(long)]
    model: Option<PathBuf>,
    /// Noise-free frames (no speckle, shot or read noise).
    #[arg(long)]
    noiseless: bool,
    /// Seed of the poses and the noise.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// A picture of pose 0's cloud coloured by distance to the floor (paper 2, Fig. 12).
    #[arg(long)]
    png: Option<PathBuf>,
    /// Calibrate first (paper 2 §4.1): simulated calibration data (12 + 12 chessboard views,
    /// 6 + 6 target poses × 9 galvanometer steps, noise on, seeded) of the scanner "as built"
    /// (the design model with seeded manufacturing errors), the four steps and the cones; the
    /// prism is then rendered with the as-built scanner and measured with the calibrated model.
    #[arg(long)]
    calibrated: bool,
    /// With --calibrated: also measure every pose with the uncalibrated design model, to show
    /// what the calibration is worth (doubles the run time).
    #[arg(long, requires = "calibrated")]
    compare_design: bool,
    /// Machine-readable output.
    #[arg(long)]
    json: bool,
}

/// The calibrated measuring model of `--calibrated`: (true scanner, calibrated scanner, its
/// cones, the calibration report as JSON).
fn calibrate_for_prism(
    design: &seagrasp_scanner::ScannerModel,
    steps: &StepRange,
    seed: u64,
    json_out: bool,
) -> Result<(
    Scanner,
    Scanner,
    seagrasp_scanner::ConeTable,
    serde_json::Value,
)> {
    use crate::scanner_calib_cmd::{data_config, data_from_sim, reports_json, ScannerDataSpec};
    use seagrasp_calib::scanner::{calibrate_scanner, ScannerCalibOptions};
    use seagrasp_experiments::scanner_calibration::{as_built, scanner_calibration_data};
    let t0 = Instant::now();
    let truth = as_built(design, seed);
    let spec = ScannerDataSpec {
        views: 12,
        poses: 6,
        steps: 9,
        design: *design,
    };
    let pb = crate::scan_cmd::bar(1, json_out, "rendering the calibration data");
    let d = scanner_calibration_data(&truth, &data_config(&spec), seed)?;
    let t_render = t0.elapsed().as_secs_f64();
    pb.set_message("calibrating (§4.1.1–4.1.5)");
    let (data, rejected) = data_from_sim(&d);
    let options = ScannerCalibOptions {
        cone_steps: *steps,
        ..ScannerCalibOptions::default()
    };
    let cal = calibrate_scanner(&data, design, &options, Some(&truth))
        .map_err(|e| anyhow::anyhow!("scanner calibration: {e}"))?;
    pb.finish_and_clear();
    let report = json!({
        "as_built_seed": seed,
        "data": {"air_camera_views": data.air_camera.len(), "water_camera_views": data.water_camera.len(),
                 "air_laser_poses": data.air_laser.len(), "water_laser_poses": data.water_laser.len(),
                 "steps_per_pose": spec.steps, "images_rejected": rejected.len()},
        "steps": reports_json(&cal.steps),
        "time_s": {"render": t_render, "detect_and_calibrate": t0.elapsed().as_secs_f64() - t_render},
    });
    Ok((
        Scanner::new(truth)?,
        Scanner::new(cal.model)?,
        cal.cones,
        report,
    ))
}

fn mean_sd(v: &[f64]) -> (f64, f64) {
    let n = v.len().max(1) as f64;
    let m = v.iter().sum::<f64>() / n;
    let var = v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0).max(1.0);
    (m, var.sqrt())
}

pub fn run_prism(args: PrismArgs) -> Result<()> {
    let poses = args.poses.unwrap_or(if args.calibrated { 4 } else { 10 });
    if poses == 0 || poses > 100 {
        bail!("--poses must be in 1..=100, got {poses}");
    }
    if args.steps < 20 || args.steps > 2251 {
        bail!("--steps must be in 20..=2251, got {}", args.steps);
    }
    let scanner = load_scanner(&args.model)?;
    let steps = StepRange::centred(1125, args.steps)?;
    let wall = Instant::now();
    let (truth, measure, method, calibration) = if args.calibrated {
        let (truth, measure, cones, report) =
            calibrate_for_prism(scanner.model(), &steps, args.seed, args.json)?;
        let method = match args.method {
            Method::Cone => Triangulation::Cones(cones),
            Method::RayRay => Triangulation::RayRay,
        };
        (truth, measure, method, Some(report))
    } else {
        let method = match args.method {
            Method::Cone => Triangulation::Cones(fit_cones(&scanner, &steps)?),
            Method::RayRay => Triangulation::RayRay,
        };
        (scanner.clone(), scanner.clone(), method, None)
    };
    let scanner = truth;
    let stripe = if args.noiseless {
        StripeConfig::noiseless()
    } else {
        StripeConfig::default()
    };
    let extract = ExtractConfig {
        estimator: args.estimator.peak(),
        ..ExtractConfig::default()
    };
    let pb = bar(poses as u64, args.json, "prism poses");
    let mut results: Vec<PrismPoseResult> = Vec::with_capacity(poses);
    for k in 0..poses {
        results.push(run_prism_pose_measured(
            &scanner, &measure, k, args.seed, &steps, &stripe, &extract, &method,
        )?);
        pb.inc(1);
    }
    pb.finish_and_clear();
    // The same frames measured with the design model (uncalibrated), for comparison.
    let design_results: Option<Vec<PrismPoseResult>> = if args.compare_design {
        let design = load_scanner(&args.model)?;
        let method = match args.method {
            Method::Cone => Triangulation::Cones(fit_cones(&design, &steps)?),
            Method::RayRay => Triangulation::RayRay,
        };
        let pb = bar(poses as u64, args.json, "prism poses, design model");
        let mut out = Vec::with_capacity(poses);
        for k in 0..poses {
            out.push(run_prism_pose_measured(
                &scanner, &design, k, args.seed, &steps, &stripe, &extract, &method,
            )?);
            pb.inc(1);
        }
        pb.finish_and_clear();
        Some(out)
    } else {
        None
    };
    if let Some(p) = &args.png {
        let setup = prism_setup(0, args.seed);
        let sim = ScanSimulator::new(
            scanner.clone(),
            &setup.scene,
            setup.world_from_camera,
            stripe,
            args.seed,
        )?;
        let scan = seagrasp_experiments::scan::scan_measured(
            &sim,
            &steps,
            &extract,
            &method,
            &measure,
            &|_, _| {},
        );
        cloud_png(
            &scan.cloud,
            &scanner,
            p,
            "prism, pose 0 — distance to the floor",
        )?;
    }
    let edge: Vec<f64> = results.iter().map(|r| r.edge_error_m * 1e3).collect();
    let angle: Vec<f64> = results
        .iter()
        .map(|r| r.angle_error_rad.to_degrees())
        .collect();
    let (em, es) = mean_sd(&edge);
    let (am, asd) = mean_sd(&angle);
    // A struct, so that the keys come out in this order.
    #[derive(serde::Serialize)]
    struct MeanSd {
        mean: f64,
        sd: f64,
    }
    #[derive(serde::Serialize)]
    struct Report<'a> {
        poses: usize,
        edge_error_mm: MeanSd,
        angle_error_deg: MeanSd,
        paper: serde_json::Value,
        method: String,
        estimator: &'static str,
        steps: u32,
        noise: bool,
        wall_time_s: f64,
        calibrated: bool,
        calibration: Option<serde_json::Value>,
        design_model: Option<serde_json::Value>,
        per_pose: &'a [PrismPoseResult],
    }
    let report = Report {
        poses,
        edge_error_mm: MeanSd { mean: em, sd: es },
        angle_error_deg: MeanSd { mean: am, sd: asd },
        paper: json!({"edge_error_mm": {"mean": 0.53, "sd": 0.27}, "angle_error_deg": {"mean": 0.072, "sd": 0.015}}),
        method: format!("{:?}", args.method),
        estimator: args.estimator.peak().name(),
        steps: args.steps,
        noise: !args.noiseless,
        wall_time_s: wall.elapsed().as_secs_f64(),
        calibrated: args.calibrated,
        calibration,
        design_model: design_results.as_ref().map(|r| {
            let e: Vec<f64> = r.iter().map(|r| r.edge_error_m * 1e3).collect();
            let a: Vec<f64> = r.iter().map(|r| r.angle_error_rad.to_degrees()).collect();
            let ((em, es), (am, asd)) = (mean_sd(&e), mean_sd(&a));
            json!({"edge_error_mm": {"mean": em, "sd": es}, "angle_error_deg": {"mean": am, "sd": asd}})
        }),
        per_pose: &results,
    };
    if args.json {
        println!("{}", serde_json::to_string(&report)?);
    } else {
        if let Some(c) = &report.calibration {
            println!("scanner calibrated first (paper 2 §4.1) on simulated data of the as-built scanner:");
            for st in c["steps"].as_array().into_iter().flatten() {
                println!(
                    "  §{} {}",
                    st["section"].as_str().unwrap_or(""),
                    st["name"].as_str().unwrap_or("")
                );
                if let Some(errs) = st["errors"].as_object() {
                    for (n, e) in errs {
                        println!(
                            "      {n:55} error {:.5}",
                            e["error"].as_f64().unwrap_or(f64::NAN)
                        );
                    }
                }
            }
        }
        println!(
            "prism test (paper 2, §5.1), {} poses, {} lines per scan, {:?} triangulation{}:",
            poses,
            args.steps,
            args.method,
            if args.calibrated {
                ", calibrated model"
            } else {
                ""
            }
        );
        for r in &results {
            println!(
                "  pose {:2}: {:.2} m, {:6} points, edge {:.3} mm (error {:.3} mm), angle {:.4}° (error {:.4}°)",
                r.pose,
                r.distance_m,
                r.points,
                r.measurement.edge_m * 1e3,
                r.edge_error_m * 1e3,
                r.measurement.apex_angle_rad.to_degrees(),
                r.angle_error_rad.to_degrees()
            );
        }
        println!("edge error  {em:.3} ± {es:.3} mm   (paper: 0.53 ± 0.27 mm)");
        println!("angle error {am:.4} ± {asd:.4}°  (paper: 0.072 ± 0.015°)");
        if let Some(d) = &report.design_model {
            println!(
                "with the uncalibrated design model instead: edge error {:.3} mm, angle error {:.4}° (mean)",
                d["edge_error_mm"]["mean"].as_f64().unwrap_or(f64::NAN),
                d["angle_error_deg"]["mean"].as_f64().unwrap_or(f64::NAN)
            );
        }
    }
    Ok(())
}

#[derive(Debug, Args)]
pub struct PeaksArgs {
    /// Synthetic profiles per setting.
    #[arg(long, default_value_t = 4000)]
    trials: usize,
    /// Seed.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Machine-readable output.
    #[arg(long)]
    json: bool,
}

pub fn run_peaks(args: PeaksArgs) -> Result<()> {
    if args.trials < 10 {
        bail!("--trials must be at least 10, got {}", args.trials);
    }
    let mut rows = Vec::new();
    for (sigma, noise) in [
        (0.8, 0.0),
        (0.8, 2.0),
        (1.2, 0.0),
        (1.2, 2.0),
        (2.0, 2.0),
        (3.0, 2.0),
        (1.2, 8.0),
    ] {
        rows.extend(measure_estimators(
            sigma,
            150.0,
            15.0,
            noise,
            args.trials,
            args.seed,
        ));
    }
    if args.json {
        println!(
            "{}",
            serde_json::to_string_pretty(
                &json!({"amplitude_dn": 150.0, "background_dn": 15.0, "rows": rows})
            )?
        );
    } else {
        println!("peak estimators on Gaussian stripes (peak 150 DN over 15 DN, 8-bit, truth uniform in the pixel):");
        println!(
            "  {:15} {:>6} {:>7} {:>10} {:>9} {:>9} {:>5}",
            "estimator", "σ px", "noise", "bias px", "sd px", "max px", "fail"
        );
        for r in rows {
            println!(
                "  {:15} {:6.1} {:7.1} {:10.4} {:9.4} {:9.4} {:5}",
                r.estimator.name(),
                r.sigma_px,
                r.noise_dn,
                r.bias_px,
                r.sd_px,
                r.max_abs_px,
                r.failures
            );
        }
    }
    Ok(())
}

#[derive(Debug, Args)]
pub struct FramerateArgs {
    /// Machine-readable output.
    #[arg(long)]
    json: bool,
}

pub fn run_framerate(args: FramerateArgs) -> Result<()> {
    let m = FrameRateModel::default();
    let rows: Vec<_> = [0.008, 0.016, 0.04, 0.08, 0.16, 0.3, 0.6, 1.0]
        .iter()
        .filter_map(|d: &f64| m.timing(d.to_radians()))
        .collect();
    let step6 = m.step_for_rate(6.0).map(f64::to_degrees);
    if args.json {
        println!(
            "{}",
            serde_json::to_string_pretty(
                &json!({"model": m, "rows": rows, "step_deg_for_6hz": step6})
            )?
        );
    } else {
        println!("frame-rate model (paper 2, Fig. 2): 200 fps camera, 1 ms exposure, galvo 0.2 ms + 0.3 ms/°, 18° range, 10 ms fly-back");
        for r in &rows {
            println!(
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
            );
        }
        if let Some(s) = step6 {
            println!("  6 scans/s from {s:.3}° steps on");
        }
    }
    Ok(())
}
