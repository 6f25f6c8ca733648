//! `seagrasp experiment amphora` and `seagrasp bench amphora`: paper 2 §5.3, Girona 500 with
//! the ECA ARM 5E grasping an amphora, over randomised trials
//! ([`seagrasp_experiments::amphora`]).

use crate::args::bench::AmphoraBenchArgs;
use crate::args::experiment::AmphoraArgs;
use crate::experiment::{run_logged, write_report};
use crate::output::{emit, Report};
use anyhow::{bail, Result};
use indicatif::ProgressBar;
use seagrasp_experiments::amphora::{
    amphora_bench, run_amphora_trials, summarise, AmphoraBench, AmphoraExperiment, AmphoraReport,
    TrialResult,
};
use seagrasp_experiments::trial_log::merge_logs;
use serde::Serialize;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// The experiment's report with its text form.
#[derive(Debug, Serialize)]
#[serde(transparent)]
pub struct AmphoraText(pub AmphoraReport);

impl Report for AmphoraText {
    fn write_text(&self, out: &mut String) -> std::fmt::Result {
        let r = &self.0;
        let l = &r.localization_error;
        let f = |v: f64, digits: usize| {
            if v.is_finite() {
                format!("{v:.digits$}")
            } else {
                "—".to_string()
            }
        };
        writeln!(
            out,
            "{} trials: {} grasped and surfaced, {} collisions before the claw closed",
            r.trials, r.successes, r.collisions
        )?;
        writeln!(
            out,
            "  amphora localisation at the final approach: {} mm median ({} max) relative to the vehicle, {}° yaw median ({} max); {} mm median in the tank frame",
            f(l.position_mm.median, 1),
            f(l.position_mm.max, 1),
            f(l.yaw_deg.median, 2),
            f(l.yaw_deg.max, 2),
            f(l.world_position_mm.median, 1)
        )?;
        writeln!(
            out,
            "  claw error at closing: {} mm median ({} max); time to grasp {} s median",
            f(r.grasp_error_mm.median, 1),
            f(r.grasp_error_mm.max, 1),
            f(r.time_to_grasp_s.median, 1)
        )?;
        for t in r
            .per_trial
            .iter()
            .filter(|t| !t.success || t.collisions > 0)
        {
            writeln!(
                out,
                "  seed {}: {}{}",
                t.setup.seed,
                t.failure.as_deref().unwrap_or("grasped"),
                t.first_collision
                    .as_ref()
                    .map(|c| format!("; collision: {c}"))
                    .unwrap_or_default()
            )?;
        }
        Ok(())
    }
}

/// Runs `seagrasp experiment amphora`: the trials (of `--shard`, continuing the log with
/// `--resume`), one line per finished trial in `--out`.
pub fn run_experiment(a: AmphoraArgs) -> Result<()> {
    if a.trials == 0 {
        bail!("--trials must be at least 1");
    }
    if !(a.current_max.is_finite() && (0.0..=1.0).contains(&a.current_max)) {
        bail!("--current-max must be in [0, 1] m/s, got {}", a.current_max);
    }
    let exp = AmphoraExperiment {
        trials: a.trials,
        seed: a.seed,
        current_max_m_s: a.current_max,
        parallel: true,
    };
    let header = exp.log_header(a.log.shard);
    let run = run_logged(
        &a.log,
        &header,
        &header.indices(),
        a.json,
        &|todo, stop, done| run_amphora_trials(&exp, todo, stop, done),
    )?;
    let mut lines = run.lines;
    lines.sort_by_key(|l| l.trial);
    let report = AmphoraText(summarise(lines.into_iter().map(|l| l.record).collect()));
    write_report(run.report_path.as_deref(), &report)?;
    emit(&report, a.json)
}

/// `seagrasp experiment merge` of amphora logs: the report of every trial, as the unsharded
/// run prints it (written to `report_path` too, when given).
pub fn merge(files: &[PathBuf], report_path: Option<&Path>, json: bool) -> Result<()> {
    let merged = merge_logs::<TrialResult>(files)?;
    let report = AmphoraText(summarise(
        merged.lines.into_iter().map(|l| l.record).collect(),
    ));
    write_report(report_path, &report)?;
    emit(&report, json)
}

/// `bench amphora`: simulated time over CPU time.
#[derive(Debug, Serialize)]
#[serde(transparent)]
pub struct AmphoraBenchText(pub AmphoraBench);

impl Report for AmphoraBenchText {
    fn write_text(&self, out: &mut String) -> std::fmt::Result {
        let b = &self.0;
        writeln!(
            out,
            "{} amphora trials: {:.1} s simulated in {:.1} s CPU ({:.1}× real time on one core), {:.2} ms CPU per stripe frame",
            b.trials, b.sim_time_s, b.cpu_time_s, b.realtime_factor_one_core, b.cpu_ms_per_frame
        )?;
        for t in &b.per_trial {
            writeln!(
                out,
                "  seed {}: {:.1} s in {:.1} s CPU ({:.1}×), {} frames, {}",
                t.seed,
                t.sim_time_s,
                t.cpu_time_s,
                t.realtime_factor_one_core,
                t.frames,
                if t.success { "grasped" } else { "not grasped" }
            )?;
        }
        Ok(())
    }
}

/// Runs `seagrasp bench amphora`.
pub fn run_bench(a: AmphoraBenchArgs) -> Result<()> {
    if a.trials == 0 {
        bail!("--trials must be at least 1");
    }
    let bar = if a.json {
        ProgressBar::hidden()
    } else {
        ProgressBar::new(a.trials as u64)
    };
    let b = amphora_bench(a.trials, a.seed, |_| bar.inc(1))?;
    bar.finish_and_clear();
    emit(&AmphoraBenchText(b), a.json)
}
