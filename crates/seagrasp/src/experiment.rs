//! `seagrasp experiment …`: paper 1's case studies on the simulator, reproducible by seed,
//! trials in parallel; the trial logs every experiment of independent trials writes
//! (`--out`), continues (`--resume`) and splits (`--shard K/N`), and their merge.

use crate::args::experiment::{CaseArgs, ExperimentCommand, MergeArgs, TrialLogArgs};
use crate::output::{emit, Report};
use anyhow::{bail, Context, Result};
use indicatif::{ProgressBar, ProgressStyle};
use seagrasp_experiments::case_study::{
    case_report, run_case_trials, CaseConfig, CaseReport, TrialRecord,
};
use seagrasp_experiments::trial_log::{
    merge_logs, open_log, read_header, LogHeader, LogLine, TrialWriter,
};
use seagrasp_experiments::ExperimentError;
use serde::de::DeserializeOwned;
use serde::Serialize;
use std::fmt::Write;
use std::path::{Path, PathBuf};

/// Runs `seagrasp experiment …`.
pub fn run(cmd: ExperimentCommand) -> Result<()> {
    let (args, grasp) = match cmd {
        ExperimentCommand::Distance(a) => (a, false),
        ExperimentCommand::Grasp(a) => (a, true),
        ExperimentCommand::Prism(a) => {
            no_shard(
                "prism",
                a.shard.as_deref(),
                "its poses are one study of plane fits",
            )?;
            return crate::prism_cmd::run_prism(a);
        }
        ExperimentCommand::Peaks(a) => {
            no_shard(
                "peaks",
                a.shard.as_deref(),
                "its synthetic stripes take seconds",
            )?;
            return crate::prism_cmd::run_peaks(a);
        }
        ExperimentCommand::Framerate(a) => {
            no_shard(
                "framerate",
                a.shard.as_deref(),
                "it is a table of a model, no trials",
            )?;
            return crate::prism_cmd::run_framerate(a);
        }
        ExperimentCommand::Waypoints(a) => {
            no_shard(
                "waypoints",
                a.shard.as_deref(),
                "its cycles share one map and run in sequence",
            )?;
            return crate::waypoints_cmd::run(a);
        }
        ExperimentCommand::Amphora(a) => return crate::amphora_cmd::run_experiment(a),
        ExperimentCommand::Tracking(a) => {
            no_shard(
                "tracking",
                a.shard.as_deref(),
                "HOTA, IDF1 and MOTA combine all its sequences' frames, and it writes one MOT folder",
            )?;
            return crate::tracking_cmd::run(a);
        }
        ExperimentCommand::Merge(a) => return run_merge(&a),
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
    let cfg = args.config()?;
    cfg.validate()?;
    if let Some(k) = args.only.iter().find(|&&k| k >= args.trials) {
        bail!("--only: trial {k} is not below --trials {}", args.trials);
    }
    let header = cfg.log_header(grasp, args.log.shard);
    let indices: Vec<usize> = if args.only.is_empty() {
        header.indices()
    } else {
        args.only.clone()
    };
    let run = run_logged(
        &args.log,
        &header,
        &indices,
        args.json,
        &|todo, stop, done| run_case_trials(&cfg, grasp, todo, stop, done),
    )?;
    let records = run.lines.into_iter().map(|l| l.record).collect();
    let report = CaseText(case_report(&cfg, grasp, records, run.wall_s));
    write_report(run.report_path.as_deref(), &report)?;
    emit(&report, args.json)
}

/// One finished trial as `--live` publishes it on `/experiment/trials`.
#[derive(Serialize)]
struct LiveTrial<'a, R> {
    trial: usize,
    wall_s: f64,
    record: &'a R,
}

/// The trials a run ends with: those of its log's earlier runs and its own.
pub struct LoggedRun<R> {
    /// Every finished trial, earlier ones first.
    pub lines: Vec<LogLine<R>>,
    /// This run's wall-clock time, seconds.
    pub wall_s: f64,
    /// Where the report goes (with `--out`).
    pub report_path: Option<PathBuf>,
}

/// The trials to hand a runner, a stop check and the hook that logs each finished trial.
pub type Runner<'a, R> = dyn Fn(
        &[usize],
        &(dyn Fn() -> bool + Sync),
        &(dyn Fn(usize, f64, &R) -> Result<(), ExperimentError> + Sync),
    ) -> Result<Vec<LogLine<R>>, ExperimentError>
    + 'a;

/// Runs the trials `indices` of the experiment `header` describes with `run`, logging each
/// finished trial to `--out` (continuing the log with `--resume`: its trials are not run
/// again), stopping early on SIGINT / SIGTERM (the finished trials logged; an error that exits
/// with status 130), with a progress bar unless `json`.
pub fn run_logged<R: Serialize + DeserializeOwned + Send>(
    log: &TrialLogArgs,
    header: &LogHeader,
    indices: &[usize],
    json: bool,
    run: &Runner<'_, R>,
) -> Result<LoggedRun<R>> {
    let suffix = log
        .shard
        .map_or(String::new(), |s| format!("-{}-of-{}", s.index, s.count));
    let (writer, done, report_path) = match &log.out {
        Some(dir) => {
            std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
            let path = dir.join(format!("trials{suffix}.jsonl"));
            let opened = open_log::<R>(&path, header, log.resume)?;
            if log.resume {
                eprintln!(
                    "resuming {}: {} of {} trials already finished{}",
                    path.display(),
                    opened.done.len(),
                    indices.len(),
                    if opened.torn_tail {
                        " (a torn last line dropped)"
                    } else {
                        ""
                    }
                );
            }
            let report = dir.join(format!("report{suffix}.json"));
            (Some(opened.writer), opened.done, Some(report))
        }
        None => (None, Vec::new(), None),
    };
    let finished: std::collections::BTreeSet<usize> = done.iter().map(|l| l.trial).collect();
    let todo: Vec<usize> = indices
        .iter()
        .copied()
        .filter(|k| !finished.contains(k))
        .collect();
    let bar = if json {
        ProgressBar::hidden()
    } else {
        ProgressBar::new(indices.len() as u64)
    };
    bar.set_style(
        ProgressStyle::with_template("{spinner} trials [{bar:40}] {pos}/{len} {elapsed}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    bar.set_position(done.len() as u64);
    let live = match &log.live {
        Some(addr) => {
            let (host, port) = crate::live_addr(addr)?;
            let (feed, port) =
                seagrasp_record::LiveFeed::serve(&host, port, &["/experiment/trials"])?;
            eprintln!("live: ws://{host}:{port} (each finished trial on /experiment/trials)");
            crate::wait_for_client(|| feed.ready(), log.live_wait_s);
            Some(feed)
        }
        None => None,
    };
    let wall = std::time::Instant::now();
    let log_one = |k: usize, wall_s: f64, r: &R| -> Result<(), ExperimentError> {
        if let Some(w) = &writer {
            w.write(k, wall_s, r)?;
        }
        if let Some(feed) = &live {
            // A live client missing a trial is no reason to stop the experiment.
            let t_ns = wall.elapsed().as_nanos() as u64;
            let line = LiveTrial {
                trial: k,
                wall_s,
                record: r,
            };
            let _ = feed.json("/experiment/trials", t_ns, &line);
        }
        bar.inc(1);
        Ok(())
    };
    let new = run(&todo, &crate::interrupt::requested, &log_one)?;
    let wall_s = wall.elapsed().as_secs_f64();
    bar.finish_and_clear();
    let total = done.len() + new.len();
    if crate::interrupt::requested() && new.len() < todo.len() {
        let kept =
            writer
                .as_ref()
                .map_or(" (no --out: not logged)".to_string(), |w: &TrialWriter| {
                    format!(
                        ", logged in {}: the same command with --resume continues",
                        w.path().display()
                    )
                });
        bail!(
            "{}: {total} of {} trials finished{kept}",
            crate::interrupt::REASON,
            indices.len()
        );
    }
    let mut lines = done;
    lines.extend(new);
    Ok(LoggedRun {
        lines,
        wall_s,
        report_path,
    })
}

/// Refuses `--shard` for an experiment that has no independent trials to split, saying why.
fn no_shard(experiment: &str, shard: Option<&str>, why: &str) -> Result<()> {
    if let Some(s) = shard {
        bail!(
            "--shard {s}: experiment {experiment} cannot be sharded ({why}); \
             distance, grasp and amphora can"
        );
    }
    Ok(())
}

/// Writes `report` as pretty JSON to `path`, when there is one.
pub fn write_report(path: Option<&Path>, report: &impl Serialize) -> Result<()> {
    if let Some(path) = path {
        std::fs::write(path, serde_json::to_string_pretty(report)?)
            .with_context(|| format!("writing {}", path.display()))?;
    }
    Ok(())
}

/// `seagrasp experiment merge FILES…`: the report of the merged trial logs, as the unsharded
/// run prints it; the wall time is the sum of the trials' own times (one thread each).
fn run_merge(a: &MergeArgs) -> Result<()> {
    let first = a
        .files
        .first()
        .context("experiment merge needs at least one trial log")?;
    let header = read_header(first)?;
    let report_path = a.out.as_ref().map(|d| d.join("report.json"));
    if let Some(dir) = &a.out {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    match header.experiment.as_str() {
        "grasp" | "distance" => {
            let merged = merge_logs::<TrialRecord>(&a.files)?;
            let (cfg, grasp) = CaseConfig::from_log_header(&merged.header, first)?;
            let wall_s = merged.lines.iter().map(|l| l.wall_s).sum();
            let records = merged.lines.into_iter().map(|l| l.record).collect();
            let report = CaseText(case_report(&cfg, grasp, records, wall_s));
            write_report(report_path.as_deref(), &report)?;
            emit(&report, a.json)
        }
        "amphora" => crate::amphora_cmd::merge(&a.files, report_path.as_deref(), a.json),
        other => bail!(
            "{}: experiment {other:?} has no trial logs to merge (grasp, distance, amphora do)",
            first.display()
        ),
    }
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
            if r.faults.is_empty() {
                String::new()
            } else {
                format!(", faults: {}", r.faults.join(", "))
            }
        )?;
        if let Some(s) = r.successes {
            writeln!(
                out,
                "  grasped and retrieved without a collision: {s}/{}",
                r.trials
            )?;
        }
        if let Some(g) = r.grasped {
            writeln!(
                out,
                "  grasped and retrieved, collisions or not: {g}/{}",
                r.trials
            )?;
        }
        writeln!(
            out,
            "  referee: {} invalid commands, {} collisions",
            r.invalid_commands, r.collisions
        )?;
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
        if let Some(f) = &r.faults_realised {
            if let Some(h) = &f.hardware {
                writeln!(
                    out,
                    "  faults realised: {} of {} frames dropped, {} frozen, {} over-exposed; {} \
                     encoder bursts, {} freezes; {} servo lags, {} stalls; weak gripper in {}, \
                     drift in {}, nudge in {} trials; {} turbidity spikes",
                    h.dropped_frames,
                    h.captures,
                    h.frozen_frames,
                    h.overexposed_frames,
                    h.encoder_bursts.count,
                    h.encoder_freezes.count,
                    h.servo_lags.count,
                    h.servo_stalls.count,
                    h.runs_with.weak_gripper,
                    h.runs_with.drift,
                    h.runs_with.nudge,
                    h.turbidity_spikes.count
                )?;
            }
            if let Some(d) = &f.detector {
                writeln!(
                    out,
                    "  detector faults realised: {} of {} detections dropped, {} inflated, {} \
                     false positives in {} frames",
                    d.dropped, d.real_detections, d.inflated, d.false_positives, d.frames
                )?;
            }
        }
        for t in r.per_trial.iter().filter(|t| !t.ok || t.failure.is_some()) {
            writeln!(
                out,
                "  trial {} ({}): {}",
                t.trial,
                t.class,
                t.failure.as_deref().or(t.error.as_deref()).unwrap_or("")
            )?;
        }
        for t in &r.per_trial {
            let k = &t.checks;
            if let Some(c) = k.collision_examples.first() {
                writeln!(
                    out,
                    "  trial {} ({}): {} collisions, first {} with {} at {:.2} s, {:.1} mm deep",
                    t.trial,
                    t.class,
                    k.collisions,
                    c.link,
                    c.what,
                    c.t_s,
                    1e3 * c.depth_m
                )?;
            }
            if let Some(c) = k.invalid_command_examples.first() {
                writeln!(
                    out,
                    "  trial {} ({}): {} invalid commands, first at {:.2} s: {} = {} ({:?}, limit {})",
                    t.trial, t.class, k.invalid_commands, c.t_s, c.joint, c.value, c.reason, c.limit
                )?;
            }
        }
        Ok(())
    }
}

impl CaseArgs {
    /// The experiment's configuration.
    fn config(&self) -> anyhow::Result<CaseConfig> {
        let faults = match &self.faults {
            Some(list) => seagrasp_experiments::faults::FaultProfile::select(
                list,
                self.fault_profile.as_deref(),
            )?,
            None => seagrasp_experiments::faults::FaultProfile::none(),
        };
        Ok(CaseConfig {
            trials: self.trials,
            seed: self.seed,
            turbidity_max: self.turbidity_max,
            faults,
            detector: self.detector.clone(),
        })
    }
}
