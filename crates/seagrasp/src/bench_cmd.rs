//! `seagrasp bench …`: measured comparisons with peer libraries. The harnesses are in
//! [`seagrasp_experiments::bench`]; this module parses, calls and reports.
//!
//! `bench map`: the issue-6 scan (100,489 points, seabed and pipe, sensor 1.5 m above) inserted
//! into seagrasp's occupancy octree at several resolutions, best of N runs; with `--peer` the
//! OctoMap program of `bench/octomap/` inserts the same scan (read from the same `.graph` file)
//! and the table shows the ratios and the voxel agreement of the two trees.

use crate::args::bench::{BenchCommand, GraspBenchArgs, MapBenchArgs};
use crate::output::{emit, JsonLayout, Report};
use anyhow::{bail, Result};
use indicatif::{ProgressBar, ProgressStyle};
use seagrasp_experiments::bench::{
    grasp_bench, map_insertion_bench, GraspBench, MapBench, MapBenchConfig,
};
use serde::Serialize;
use std::fmt::Write;

/// Runs `seagrasp bench …`.
pub fn run(c: BenchCommand) -> Result<()> {
    match c {
        BenchCommand::Map(a) => emit(&bench_map(&a)?, a.json),
        BenchCommand::Grasp(a) => emit(&bench_grasp(&a)?, a.json),
        BenchCommand::Plan(a) => crate::bench_plan_cmd::bench_plan(a),
        BenchCommand::Amphora(a) => crate::amphora_cmd::run_bench(a),
    }
}

/// `bench grasp`: simulated time over CPU time.
#[derive(Debug, Serialize)]
#[serde(transparent)]
pub struct GraspBenchReport(GraspBench);

impl Report for GraspBenchReport {
    fn write_text(&self, out: &mut String) -> std::fmt::Result {
        let b = &self.0;
        let (sim, cpu, frames) = (b.sim_time_s, b.cpu_time_s, b.frames);
        writeln!(
            out,
            "{} grasp trials: {sim:.1} s simulated in {cpu:.1} s CPU ({:.1}× real time on one core), {:.1} ms CPU per camera frame ({frames} frames)",
            b.trials, b.realtime_factor_one_core, b.cpu_ms_per_frame
        )
    }
}

/// Runs grasp trials sequentially on this thread (the renderer's own parallelism off, as the
/// experiment runs it) and reports simulated time over CPU time, i.e. over one core.
fn bench_grasp(a: &GraspBenchArgs) -> Result<GraspBenchReport> {
    if a.trials == 0 {
        bail!("--trials must be at least 1");
    }
    let bar = if a.json {
        ProgressBar::hidden()
    } else {
        ProgressBar::new(a.trials as u64)
    };
    let b = grasp_bench(a.trials, a.seed, |_| bar.inc(1))?;
    bar.finish_and_clear();
    Ok(GraspBenchReport(b))
}

/// seagrasp's side of one resolution.
#[derive(Debug, Serialize)]
struct Side {
    seconds: f64,
    cpu_seconds: f64,
    points_per_s: f64,
    nodes: u64,
    bytes_per_node: f64,
}

/// One resolution as the JSON prints it.
#[derive(Debug, Serialize)]
struct MapRow {
    resolution_m: f64,
    points: usize,
    seagrasp: Side,
    #[serde(skip_serializing_if = "Option::is_none")]
    octomap: Option<Side>,
    #[serde(skip_serializing_if = "Option::is_none")]
    speedup_wall: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    speedup_cpu: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    voxel_agreement: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    identical_bt: Option<bool>,
}

/// `bench map`: insertion times per resolution.
#[derive(Debug, Serialize)]
pub struct MapBenchReport {
    map_insertion: Vec<MapRow>,
    #[serde(skip)]
    bench: MapBench,
    #[serde(skip)]
    repeats: usize,
}

impl MapBenchReport {
    fn new(bench: MapBench, repeats: usize) -> Self {
        let n = bench.points as f64;
        let map_insertion = bench
            .rows
            .iter()
            .map(|r| MapRow {
                resolution_m: r.resolution_m,
                points: bench.points,
                seagrasp: Side {
                    seconds: r.best_s,
                    cpu_seconds: r.best_cpu_s,
                    points_per_s: n / r.best_s,
                    nodes: r.nodes as u64,
                    bytes_per_node: r.bytes_per_node,
                },
                octomap: r.peer.map(|p| Side {
                    seconds: p.best_s,
                    cpu_seconds: p.best_cpu_s,
                    points_per_s: n / p.best_s,
                    nodes: p.nodes,
                    bytes_per_node: p.memory_bytes as f64 / p.nodes.max(1) as f64,
                }),
                speedup_wall: r.peer.map(|p| p.best_s / r.best_s),
                speedup_cpu: r.peer.map(|p| p.best_cpu_s / r.best_cpu_s),
                voxel_agreement: r.peer.map(|p| p.agreement),
                identical_bt: r.peer.map(|p| p.identical_bt),
            })
            .collect();
        Self {
            map_insertion,
            bench,
            repeats,
        }
    }
}

impl Report for MapBenchReport {
    fn json_layout(&self) -> JsonLayout {
        JsonLayout::Pretty
    }

    fn write_text(&self, out: &mut String) -> std::fmt::Result {
        let n = self.bench.points as f64;
        writeln!(
            out,
            "map insertion: {} points (seabed + pipe, sensor 1.5 m above), best of {} runs; \
             wall-clock and process CPU seconds (the machine may be shared)",
            self.bench.points, self.repeats
        )?;
        writeln!(
            out,
            "{:>5} | {:>8} {:>8} {:>10} {:>7} {:>6} | {:>8} {:>8} {:>10} {:>7} {:>6} | {:>6} {:>6} {:>9} {:>4}",
            "res", "sg wall", "sg cpu", "points/s", "nodes", "B/node", "om wall", "om cpu", "points/s", "nodes", "B/node",
            "×wall", "×cpu", "agree", ".bt="
        )?;
        for r in &self.bench.rows {
            let ours = format!(
                "{:>7.4}s {:>7.4}s {:>10.0} {:>7} {:>6.1}",
                r.best_s,
                r.best_cpu_s,
                n / r.best_s,
                r.nodes,
                r.bytes_per_node
            );
            match &r.peer {
                Some(p) => writeln!(
                    out,
                    "{:>3.0}cm | {ours} | {:>7.4}s {:>7.4}s {:>10.0} {:>7} {:>6.1} | {:>5.1}× {:>5.1}× {:>8.4}% {:>4}",
                    r.resolution_m * 100.0,
                    p.best_s,
                    p.best_cpu_s,
                    n / p.best_s,
                    p.nodes,
                    p.memory_bytes as f64 / p.nodes.max(1) as f64,
                    p.best_s / r.best_s,
                    p.best_cpu_s / r.best_cpu_s,
                    100.0 * p.agreement,
                    if p.identical_bt { "yes" } else { "no" }
                )?,
                None => writeln!(out, "{:>3.0}cm | {ours} |", r.resolution_m * 100.0)?,
            }
        }
        Ok(())
    }
}

fn bench_map(a: &MapBenchArgs) -> Result<MapBenchReport> {
    if a.repeats == 0 {
        bail!("--repeats must be at least 1");
    }
    if let Some(r) = a.resolutions.iter().find(|r| !(r.is_finite() && **r > 0.0)) {
        bail!("--resolutions: {r} is not a positive voxel size in metres");
    }
    let bar = if a.json {
        ProgressBar::hidden()
    } else {
        ProgressBar::new(
            (a.resolutions.len() * a.repeats * if a.peer.is_some() { 2 } else { 1 }) as u64,
        )
    };
    bar.set_style(
        ProgressStyle::with_template("{spinner} inserting [{bar:40}] {pos}/{len} {elapsed}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let config = MapBenchConfig {
        resolutions: a.resolutions.clone(),
        repeats: a.repeats,
        peer: a.peer.clone(),
        workdir: a.workdir.clone(),
    };
    let bench = map_insertion_bench(&config, |n| bar.inc(n))?;
    bar.finish_and_clear();
    Ok(MapBenchReport::new(bench, a.repeats))
}
