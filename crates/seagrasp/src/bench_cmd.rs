//! `seagrasp bench …`: measured comparisons with peer libraries.
//!
//! `bench map`: the issue-6 scan (100,489 points, seabed and pipe, sensor 1.5 m above) inserted
//! into seagrasp's occupancy octree at several resolutions, best of N runs; with `--peer` the
//! OctoMap program of `bench/octomap/` inserts the same scan (read from the same `.graph` file)
//! and the table shows the ratios and the voxel agreement of the two trees.

use anyhow::{bail, Context, Result};
use clap::{Args, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};
use seagrasp_map::io::{write_scan_graph, GraphScan};
use seagrasp_map::synthetic::SeabedPipeScan;
use seagrasp_map::{compare_maps, OccupancyOcTree, OccupancyParams};
use serde_json::json;
use std::path::{Path, PathBuf};
use std::time::Instant;

#[derive(Debug, Subcommand)]
pub enum BenchCommand {
    /// Occupancy-map insertion of the synthetic seabed scan; with `--peer`, side by side with
    /// OctoMap (bench/octomap/run.sh builds the peer and runs this).
    Map(MapBenchArgs),
    /// Whole case-study-2 grasp trials (Base → … → Retrieve with the real detector and tracker on
    /// every rendered frame), one after another on one thread: simulated time over CPU time.
    Grasp(GraspBenchArgs),
    /// RRT-Connect on the §5.2 tank; with `--peer`, side by side with OMPL RRTConnect + FCL
    /// (bench/ompl/run.sh builds the peer and runs this).
    Plan(crate::bench_plan_cmd::PlanBenchArgs),
}

#[derive(Debug, Args)]
pub struct GraspBenchArgs {
    /// Trials (those of `seagrasp experiment grasp --seed S`, in order).
    #[arg(long, default_value_t = 3)]
    trials: usize,
    /// Experiment seed.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Machine-readable output.
    #[arg(long)]
    json: bool,
}

#[derive(Debug, Args)]
pub struct MapBenchArgs {
    /// Voxel sizes to test, metres, comma-separated.
    #[arg(long, value_delimiter = ',', default_value = "0.01,0.02,0.05")]
    resolutions: Vec<f64>,
    /// Runs per resolution and library; the best time counts.
    #[arg(long, default_value_t = 3)]
    repeats: usize,
    /// The OctoMap side: the `octomap_insert` program of bench/octomap/ (built by run.sh).
    #[arg(long)]
    peer: Option<PathBuf>,
    /// Folder for the scan graph and the trees.
    #[arg(long, default_value = "target/bench-map")]
    workdir: PathBuf,
    /// Machine-readable output.
    #[arg(long)]
    json: bool,
}

pub fn run(c: BenchCommand) -> Result<()> {
    match c {
        BenchCommand::Map(a) => bench_map(a),
        BenchCommand::Grasp(a) => bench_grasp(a),
        BenchCommand::Plan(a) => crate::bench_plan_cmd::bench_plan(a),
    }
}

/// Runs grasp trials sequentially on this thread (the renderer's own parallelism off, as the
/// experiment runs it) and reports simulated time over CPU time, i.e. over one core.
fn bench_grasp(a: GraspBenchArgs) -> Result<()> {
    if a.trials == 0 {
        bail!("--trials must be at least 1");
    }
    let bar = if a.json {
        ProgressBar::hidden()
    } else {
        ProgressBar::new(a.trials as u64)
    };
    let mut rows = Vec::new();
    for k in 0..a.trials {
        let (cpu0, wall0) = (process_cpu_s(), Instant::now());
        let (sim_s, frames, success) =
            seagrasp_experiments::case_study::bench_grasp_trial(a.seed, k)?;
        let cpu_s = process_cpu_s() - cpu0;
        let wall_s = wall0.elapsed().as_secs_f64();
        rows.push(json!({
            "trial": k, "sim_time_s": sim_s, "cpu_time_s": cpu_s, "wall_time_s": wall_s,
            "frames": frames, "success": success,
            "realtime_factor_one_core": sim_s / cpu_s.max(1e-9),
            "cpu_ms_per_frame": 1e3 * cpu_s / (frames.max(1) as f64),
        }));
        bar.inc(1);
    }
    bar.finish_and_clear();
    let sum = |k: &str| rows.iter().filter_map(|r| r[k].as_f64()).sum::<f64>();
    let (sim, cpu) = (sum("sim_time_s"), sum("cpu_time_s"));
    let frames = sum("frames");
    let report = json!({
        "trials": a.trials, "seed": a.seed,
        "sim_time_s": sim, "cpu_time_s": cpu,
        "realtime_factor_one_core": sim / cpu.max(1e-9),
        "cpu_ms_per_frame": 1e3 * cpu / frames.max(1.0),
        "per_trial": rows,
    });
    if a.json {
        println!("{report}");
    } else {
        println!(
            "{} grasp trials: {sim:.1} s simulated in {cpu:.1} s CPU ({:.1}× real time on one core), {:.1} ms CPU per camera frame ({frames} frames)",
            a.trials,
            sim / cpu.max(1e-9),
            1e3 * cpu / frames.max(1.0)
        );
    }
    Ok(())
}

/// CPU time of the whole process (all threads), seconds: `clock_gettime(CLOCK_PROCESS_CPUTIME_ID)`.
/// The machine is shared, so wall-clock times depend on the load; CPU time shows the work.
fn process_cpu_s() -> f64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `ts` is a valid, writable timespec; the call only writes it.
    let rc = unsafe { libc::clock_gettime(libc::CLOCK_PROCESS_CPUTIME_ID, &mut ts) };
    if rc != 0 {
        return f64::NAN;
    }
    ts.tv_sec as f64 + ts.tv_nsec as f64 * 1e-9
}

struct PeerRun {
    best_s: f64,
    best_cpu_s: f64,
    nodes: u64,
    memory_bytes: u64,
    agreement: f64,
    identical_bt: bool,
}

fn run_peer(
    peer: &Path,
    graph: &Path,
    res: f64,
    repeats: usize,
    ours: &OccupancyOcTree,
    dir: &Path,
) -> Result<PeerRun> {
    let bt = dir.join(format!("octomap_{res}.bt"));
    let out = std::process::Command::new(peer)
        .arg(graph)
        .arg(res.to_string())
        .arg(repeats.to_string())
        .arg(&bt)
        .output()
        .with_context(|| format!("running the peer {}", peer.display()))?;
    if !out.status.success() {
        bail!(
            "{} failed: {}",
            peer.display(),
            String::from_utf8_lossy(&out.stderr)
        );
    }
    let stdout = String::from_utf8_lossy(&out.stdout);
    let line = stdout
        .lines()
        .find(|l| l.starts_with('{'))
        .context("the peer printed no JSON line")?;
    let v: serde_json::Value =
        serde_json::from_str(line).with_context(|| format!("peer output {line:?}"))?;
    let seconds: Vec<f64> = v["seconds"]
        .as_array()
        .context("peer output: no `seconds`")?
        .iter()
        .filter_map(|s| s.as_f64())
        .collect();
    let best_s = seconds.iter().copied().fold(f64::INFINITY, f64::min);
    let best_cpu_s = v["cpu_seconds"]
        .as_array()
        .context("peer output: no `cpu_seconds`")?
        .iter()
        .filter_map(|s| s.as_f64())
        .fold(f64::INFINITY, f64::min);
    let nodes = v["nodes"].as_u64().context("peer output: no `nodes`")?;
    let memory_bytes = v["memory_bytes"]
        .as_u64()
        .context("peer output: no `memory_bytes`")?;
    let theirs = OccupancyOcTree::read_bt_file(&bt, OccupancyParams::default())?;
    let agreement = compare_maps(ours, &theirs)?.fraction();
    let identical_bt = std::fs::read(&bt).ok() == Some(ours.to_bt_bytes());
    Ok(PeerRun {
        best_s,
        best_cpu_s,
        nodes,
        memory_bytes,
        agreement,
        identical_bt,
    })
}

struct Row {
    res: f64,
    best: f64,
    best_cpu: f64,
    nodes: usize,
    bytes_per_node: f64,
    peer: Option<PeerRun>,
}

fn bench_map(a: MapBenchArgs) -> Result<()> {
    if a.repeats == 0 {
        bail!("--repeats must be at least 1");
    }
    if let Some(r) = a.resolutions.iter().find(|r| !(r.is_finite() && **r > 0.0)) {
        bail!("--resolutions: {r} is not a positive voxel size in metres");
    }
    std::fs::create_dir_all(&a.workdir)
        .with_context(|| format!("creating {}", a.workdir.display()))?;
    let scan = SeabedPipeScan::default();
    let points = scan.points();
    let origin = scan.origin();
    let graph = a.workdir.join("seabed_pipe_scan.graph");
    write_scan_graph(
        &graph,
        &[GraphScan {
            points: &points,
            origin,
        }],
    )?;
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
    let mut rows = Vec::new();
    for &res in &a.resolutions {
        let mut best = f64::INFINITY;
        let mut best_cpu = f64::INFINITY;
        let mut tree = OccupancyOcTree::with_resolution(res)?;
        for _ in 0..a.repeats {
            tree = OccupancyOcTree::with_resolution(res)?;
            let c0 = process_cpu_s();
            let t0 = Instant::now();
            tree.insert_point_cloud_f32(&points, origin, None)?;
            best = best.min(t0.elapsed().as_secs_f64());
            best_cpu = best_cpu.min(process_cpu_s() - c0);
            bar.inc(1);
        }
        let peer = match &a.peer {
            Some(p) => {
                let r = run_peer(p, &graph, res, a.repeats, &tree, &a.workdir)?;
                bar.inc(a.repeats as u64);
                Some(r)
            }
            None => None,
        };
        tree.write_bt_file(&a.workdir.join(format!("seagrasp_{res}.bt")))?;
        rows.push(Row {
            res,
            best,
            best_cpu,
            nodes: tree.num_nodes(),
            bytes_per_node: tree.bytes_per_node(),
            peer,
        });
    }
    bar.finish_and_clear();
    let n = points.len() as f64;
    if a.json {
        let out: Vec<_> = rows
            .iter()
            .map(|r| {
                let mut j = json!({
                    "resolution_m": r.res,
                    "points": points.len(),
                    "seagrasp": {
                        "seconds": r.best, "cpu_seconds": r.best_cpu, "points_per_s": n / r.best,
                        "nodes": r.nodes, "bytes_per_node": r.bytes_per_node,
                    },
                });
                if let Some(p) = &r.peer {
                    j["octomap"] = json!({
                        "seconds": p.best_s, "cpu_seconds": p.best_cpu_s, "points_per_s": n / p.best_s,
                        "nodes": p.nodes, "bytes_per_node": p.memory_bytes as f64 / p.nodes.max(1) as f64,
                    });
                    j["speedup_wall"] = json!(p.best_s / r.best);
                    j["speedup_cpu"] = json!(p.best_cpu_s / r.best_cpu);
                    j["voxel_agreement"] = json!(p.agreement);
                    j["identical_bt"] = json!(p.identical_bt);
                }
                j
            })
            .collect();
        println!(
            "{}",
            serde_json::to_string_pretty(&json!({ "map_insertion": out }))?
        );
        return Ok(());
    }
    println!(
        "map insertion: {} points (seabed + pipe, sensor 1.5 m above), best of {} runs; \
         wall-clock and process CPU seconds (the machine may be shared)",
        points.len(),
        a.repeats
    );
    println!(
        "{:>5} | {:>8} {:>8} {:>10} {:>7} {:>6} | {:>8} {:>8} {:>10} {:>7} {:>6} | {:>6} {:>6} {:>9} {:>4}",
        "res", "sg wall", "sg cpu", "points/s", "nodes", "B/node", "om wall", "om cpu", "points/s", "nodes", "B/node",
        "×wall", "×cpu", "agree", ".bt="
    );
    for r in &rows {
        let ours = format!(
            "{:>7.4}s {:>7.4}s {:>10.0} {:>7} {:>6.1}",
            r.best,
            r.best_cpu,
            n / r.best,
            r.nodes,
            r.bytes_per_node
        );
        match &r.peer {
            Some(p) => println!(
                "{:>3.0}cm | {ours} | {:>7.4}s {:>7.4}s {:>10.0} {:>7} {:>6.1} | {:>5.1}× {:>5.1}× {:>8.4}% {:>4}",
                r.res * 100.0,
                p.best_s,
                p.best_cpu_s,
                n / p.best_s,
                p.nodes,
                p.memory_bytes as f64 / p.nodes.max(1) as f64,
                p.best_s / r.best,
                p.best_cpu_s / r.best_cpu,
                100.0 * p.agreement,
                if p.identical_bt { "yes" } else { "no" }
            ),
            None => println!("{:>3.0}cm | {ours} |", r.res * 100.0),
        }
    }
    Ok(())
}
