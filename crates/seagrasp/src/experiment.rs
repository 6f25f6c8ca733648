//! `seagrasp experiment …`: paper 1's case studies on the simulator, reproducible by seed,
//! trials in parallel.

use anyhow::{bail, Result};
use clap::{Args, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};
use rayon::prelude::*;
use seagrasp_experiments::case_study::{
    distance_rmse, footprint_summary, run_trial, CaseConfig, DistanceRow, TrialRecord,
};
use serde_json::json;
use std::time::Instant;

#[derive(Debug, Subcommand)]
pub enum ExperimentCommand {
    /// Case study 1: distance estimation (half fish with a marker, half skeletons).
    Distance(CaseArgs),
    /// Case study 2: autonomous grasping (Base → Search → Distance → Grasp → Retrieve).
    Grasp(CaseArgs),
    /// Paper 2, §5.1: the prism's 200 mm edge and 64° angle measured from simulated scans.
    Prism(crate::args::prism::PrismArgs),
    /// Bias and spread of the laser-line peak estimators on synthetic stripes.
    Peaks(crate::args::prism::PeaksArgs),
    /// Paper 2, Fig. 2: scans per second against angular resolution (the frame-rate model).
    Framerate(crate::args::prism::FramerateArgs),
    /// Paper 2, §5.2: the 8-DoF gantry + arm cycling three way-points among unknown obstacles.
    Waypoints(crate::args::waypoints::WaypointsArgs),
}

#[derive(Debug, Args)]
pub struct CaseArgs {
    /// Number of trials.
    #[arg(long, default_value_t = 12)]
    trials: usize,
    /// Seed of the whole experiment (trial k uses seed·1000 + k).
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Largest water turbidity drawn per trial (0 = the clean lab pool).
    #[arg(long, default_value_t = 0.2)]
    turbidity_max: f64,
    /// Turn on fault injection in the detector (dropouts, false positives, inflated boxes).
    #[arg(long)]
    faults: bool,
    /// Run only these trial indices (comma-separated, each below --trials): reproduces chosen
    /// trials of a larger run exactly, since trial k depends only on the seed and k.
    #[arg(long, value_delimiter = ',')]
    only: Vec<usize>,
    /// Machine-readable output.
    #[arg(long)]
    json: bool,
}

pub fn run(cmd: ExperimentCommand) -> Result<()> {
    let (args, grasp) = match cmd {
        ExperimentCommand::Distance(a) => (a, false),
        ExperimentCommand::Grasp(a) => (a, true),
        ExperimentCommand::Prism(a) => return crate::prism_cmd::run_prism(a),
        ExperimentCommand::Peaks(a) => return crate::prism_cmd::run_peaks(a),
        ExperimentCommand::Framerate(a) => return crate::prism_cmd::run_framerate(a),
        ExperimentCommand::Waypoints(a) => return crate::waypoints_cmd::run(a),
    };
    if args.trials == 0 {
        bail!("--trials must be at least 1");
    }
    if !(args.turbidity_max.is_finite() && (0.0..=3.0).contains(&args.turbidity_max)) {
        bail!(
            "--turbidity-max must be in [0, 3], got {}",
            args.turbidity_max
        );
    }
    let cfg = args.config();
    cfg.validate()?;
    if let Some(k) = args.only.iter().find(|&&k| k >= args.trials) {
        bail!("--only: trial {k} is not below --trials {}", args.trials);
    }
    let indices: Vec<usize> = if args.only.is_empty() {
        (0..args.trials).collect()
    } else {
        args.only.clone()
    };
    let bar = if args.json {
        ProgressBar::hidden()
    } else {
        ProgressBar::new(indices.len() as u64)
    };
    bar.set_style(
        ProgressStyle::with_template("{spinner} trials [{bar:40}] {pos}/{len} {elapsed}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let wall = Instant::now();
    let records: Vec<TrialRecord> = indices
        .into_par_iter()
        .map(|k| {
            let r = run_trial(&cfg, grasp, k).map_err(anyhow::Error::from);
            bar.inc(1);
            r
        })
        .collect::<Result<Vec<_>>>()?;
    bar.finish_and_clear();
    let wall_s = wall.elapsed().as_secs_f64();
    let rmse = |pick: fn(&DistanceRow) -> Option<f64>, class: Option<&str>| {
        distance_rmse(&records, pick, class)
    };
    let table = |pick: fn(&DistanceRow) -> Option<f64>| {
        json!({
            "fish": rmse(pick, Some("fish")),
            "skeleton": rmse(pick, Some("fish_skeleton")),
            "total": rmse(pick, None),
        })
    };
    let successes = records.iter().filter(|r| r.success).count();
    let sim_s: f64 = records.iter().map(|r| r.sim_time_s).sum();
    let report = json!({
        "experiment": if grasp { "grasp" } else { "distance" },
        "trials": records.len(),
        "seed": args.seed,
        "faults": args.faults,
        "successes": if grasp { Some(successes) } else { None },
        "completed": records.iter().filter(|r| r.ok).count(),
        "rmse_m": { "paper": table(|d| d.1), "seagrasp": table(|d| d.2) },
        "footprint": footprint_summary(&records),
        "wall_time_s": wall_s,
        "sim_time_s": sim_s,
        "realtime_factor": sim_s / wall_s.max(1e-9),
        "per_trial": records,
    });
    if args.json {
        println!("{report}");
    } else {
        let f = |v: &serde_json::Value| {
            v.as_f64()
                .map_or("—".to_string(), |x| format!("{:.1} mm", 1e3 * x))
        };
        println!(
            "{} trials (seed {}){}",
            records.len(),
            args.seed,
            if args.faults { ", faults on" } else { "" }
        );
        if grasp {
            println!("  grasped and retrieved: {successes}/{}", records.len());
        }
        println!("  distance RMSE       fish        skeleton    total");
        for (name, key) in [("paper (Eqs. 1–9)", "paper"), ("seagrasp", "seagrasp")] {
            let t = &report["rmse_m"][key];
            println!(
                "  {name:<18} {:<11} {:<11} {}",
                f(&t["fish"]),
                f(&t["skeleton"]),
                f(&t["total"])
            );
        }
        let fp = &report["footprint"];
        if let (Some(l), Some(h)) = (
            fp["length_rmse_m"].as_f64(),
            fp["heading_median_error_rad"].as_f64(),
        ) {
            println!(
                "  seagrasp footprint: length RMSE {:.1} mm, median heading error {:.1}°",
                1e3 * l,
                h.to_degrees()
            );
        }
        println!(
            "  simulated {sim_s:.0} s in {wall_s:.1} s wall ({:.1}× real time over all cores)",
            sim_s / wall_s.max(1e-9)
        );
        for r in records.iter().filter(|r| !r.ok) {
            println!(
                "  trial {} ({}): {}",
                r.trial,
                r.class,
                r.error.as_deref().unwrap_or("")
            );
        }
    }
    Ok(())
}

impl CaseArgs {
    /// The experiment's configuration.
    fn config(&self) -> CaseConfig {
        CaseConfig {
            trials: self.trials,
            seed: self.seed,
            turbidity_max: self.turbidity_max,
            faults: self.faults,
        }
    }
}
