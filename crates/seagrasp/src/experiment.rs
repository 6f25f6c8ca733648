//! `seagrasp experiment …`: paper 1's case studies on the simulator, reproducible by seed,
//! trials in parallel.

use crate::args::experiment::{CaseArgs, ExperimentCommand};
use crate::output::{emit, Report};
use anyhow::{bail, Result};
use indicatif::{ProgressBar, ProgressStyle};
use seagrasp_experiments::case_study::{run_case, CaseConfig, CaseReport};
use serde::Serialize;
use std::fmt::Write;

/// Runs `seagrasp experiment …`.
pub fn run(cmd: ExperimentCommand) -> Result<()> {
    let (args, grasp) = match cmd {
        ExperimentCommand::Distance(a) => (a, false),
        ExperimentCommand::Grasp(a) => (a, true),
        ExperimentCommand::Prism(a) => return crate::prism_cmd::run_prism(a),
        ExperimentCommand::Peaks(a) => return crate::prism_cmd::run_peaks(a),
        ExperimentCommand::Framerate(a) => return crate::prism_cmd::run_framerate(a),
        ExperimentCommand::Waypoints(a) => return crate::waypoints_cmd::run(a),
        ExperimentCommand::Amphora(a) => return crate::amphora_cmd::run_experiment(a),
        ExperimentCommand::Tracking(a) => return crate::tracking_cmd::run(a),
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
    let report = run_case(&cfg, grasp, &indices, &|| bar.inc(1))?;
    bar.finish_and_clear();
    emit(&CaseText(report), args.json)
}

/// The case-study report, with its text form.
#[derive(Debug, Serialize)]
#[serde(transparent)]
struct CaseText(CaseReport);

impl Report for CaseText {
    fn write_text(&self, out: &mut String) -> std::fmt::Result {
        let r = &self.0;
        let f = |v: Option<f64>| v.map_or("—".to_string(), |x| format!("{:.1} mm", 1e3 * x));
        writeln!(
            out,
            "{} trials (seed {}){}",
            r.trials,
            r.seed,
            if r.faults { ", faults on" } else { "" }
        )?;
        if let Some(s) = r.successes {
            writeln!(out, "  grasped and retrieved: {s}/{}", r.trials)?;
        }
        writeln!(out, "  distance RMSE       fish        skeleton    total")?;
        for (name, t) in [
            ("paper (Eqs. 1–9)", &r.rmse_m.paper),
            ("seagrasp", &r.rmse_m.seagrasp),
        ] {
            writeln!(
                out,
                "  {name:<18} {:<11} {:<11} {}",
                f(t.fish),
                f(t.skeleton),
                f(t.total)
            )?;
        }
        if let Some(fp) = &r.footprint {
            writeln!(
                out,
                "  seagrasp footprint: length RMSE {:.1} mm, median heading error {:.1}°",
                1e3 * fp.length_rmse_m,
                fp.heading_median_error_rad.to_degrees()
            )?;
        }
        writeln!(
            out,
            "  simulated {:.0} s in {:.1} s wall ({:.1}× real time over all cores)",
            r.sim_time_s, r.wall_time_s, r.realtime_factor
        )?;
        for t in r.per_trial.iter().filter(|t| !t.ok) {
            writeln!(
                out,
                "  trial {} ({}): {}",
                t.trial,
                t.class,
                t.error.as_deref().unwrap_or("")
            )?;
        }
        Ok(())
    }
}

impl CaseArgs {
    /// The experiment's configuration.
    fn config(&self) -> CaseConfig {
        CaseConfig {
            trials: self.trials,
            seed: self.seed,
            turbidity_max: self.turbidity_max,
            faults: self.faults,
            detector: self.detector.clone(),
        }
    }
}
