//! The bench harnesses of `seagrasp bench`: whole grasp trials measured in CPU time
//! ([`grasp_bench`]), occupancy-map insertion against OctoMap ([`map_insertion_bench`]) and
//! RRT-Connect against OMPL + FCL ([`plan_bench`]). They measure; they assert nothing.
//!
//! The OMPL peer reads `problem.txt` (whitespace-separated; poses are `tx ty tz qw qx qy qz`):
//! `prismatic N` + N × `ax ay az lower upper`; `world_from_base` pose; `base_from_arm` pose;
//! `rows N` + N × `d theta_offset a alpha joint_index` (−1 = fixed); `joints N` + N ×
//! `lower upper`; `radii N r…`; `extra N` + N × `ax ay az bx by bz r`; `boxes N` + N ×
//! `pose hx hy hz`; `resolution`, `range`, `time_s`, `shortcut`; `queries N` + N × start, goal.

use crate::problems::{seaarm2_4dof, tank_8dof, PlanningProblem};
use crate::ExperimentError;
use seagrasp_arm::DhVariable;
use seagrasp_geometry::Pose;
use seagrasp_map::io::{write_scan_graph, GraphScan};
use seagrasp_map::synthetic::SeabedPipeScan;
use seagrasp_map::{compare_maps, OccupancyOcTree, OccupancyParams};
use seagrasp_plan::path::{path_length, shortcut};
use seagrasp_plan::{
    DiscreteMotionValidator, GoalState, Planner, PlanningRobot, RrtConnect, StateSpace, Termination,
};
use serde::Serialize;
use std::ffi::OsStr;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// CPU time of the whole process (all threads), seconds: `clock_gettime(CLOCK_PROCESS_CPUTIME_ID)`
/// (NaN if the clock cannot be read). The machine may be shared, so wall-clock times depend on
/// the load; CPU time shows the work.
pub fn process_cpu_s() -> f64 {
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

fn io_error(what: &'static str, path: &Path, source: std::io::Error) -> ExperimentError {
    ExperimentError::Io {
        what,
        path: path.to_path_buf(),
        source,
    }
}

fn peer_error(program: &Path, message: impl Into<String>) -> ExperimentError {
    ExperimentError::Peer {
        program: program.to_path_buf(),
        message: message.into(),
    }
}

/// One trial of [`grasp_bench`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct GraspTrialBench {
    /// Trial index.
    pub trial: usize,
    /// Simulated time, seconds.
    pub sim_time_s: f64,
    /// Process CPU time, seconds.
    pub cpu_time_s: f64,
    /// Wall time, seconds.
    pub wall_time_s: f64,
    /// Camera frames rendered.
    pub frames: u64,
    /// Whether the object was grasped and retrieved.
    pub success: bool,
    /// Simulated time over CPU time.
    pub realtime_factor_one_core: f64,
    /// CPU milliseconds per camera frame.
    pub cpu_ms_per_frame: f64,
}

/// The result of [`grasp_bench`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct GraspBench {
    /// Trials run.
    pub trials: usize,
    /// Experiment seed.
    pub seed: u64,
    /// Simulated time over all trials, seconds.
    pub sim_time_s: f64,
    /// CPU time over all trials, seconds.
    pub cpu_time_s: f64,
    /// Simulated time over CPU time.
    pub realtime_factor_one_core: f64,
    /// CPU milliseconds per camera frame over all trials.
    pub cpu_ms_per_frame: f64,
    /// Camera frames over all trials.
    #[serde(skip)]
    pub frames: f64,
    /// Every trial.
    pub per_trial: Vec<GraspTrialBench>,
}

/// Runs the first `trials` grasp trials of experiment seed `seed`
/// ([`crate::case_study::bench_grasp_trial`]) one after another on this thread, measuring the
/// CPU time of each; `on_trial` sees every trial.
///
/// # Errors
/// [`ExperimentError::InvalidArgument`] for no trials; as
/// [`crate::case_study::bench_grasp_trial`].
pub fn grasp_bench(
    trials: usize,
    seed: u64,
    mut on_trial: impl FnMut(&GraspTrialBench),
) -> Result<GraspBench, ExperimentError> {
    if trials == 0 {
        return Err(ExperimentError::InvalidArgument {
            field: "trials",
            value: "0".into(),
            reason: "must be at least 1".into(),
        });
    }
    let mut per_trial = Vec::with_capacity(trials);
    for k in 0..trials {
        let (cpu0, wall0) = (process_cpu_s(), Instant::now());
        let (sim_s, frames, success) = crate::case_study::bench_grasp_trial(seed, k)?;
        let cpu_s = process_cpu_s() - cpu0;
        let wall_s = wall0.elapsed().as_secs_f64();
        let t = GraspTrialBench {
            trial: k,
            sim_time_s: sim_s,
            cpu_time_s: cpu_s,
            wall_time_s: wall_s,
            frames,
            success,
            realtime_factor_one_core: sim_s / cpu_s.max(1e-9),
            cpu_ms_per_frame: 1e3 * cpu_s / (frames.max(1) as f64),
        };
        on_trial(&t);
        per_trial.push(t);
    }
    // Non-finite CPU times (an unreadable clock) are left out of the sums, as JSON nulls are.
    let sum = |f: fn(&GraspTrialBench) -> f64| {
        per_trial
            .iter()
            .map(f)
            .filter(|v| v.is_finite())
            .sum::<f64>()
    };
    let (sim, cpu) = (sum(|t| t.sim_time_s), sum(|t| t.cpu_time_s));
    let frames = sum(|t| t.frames as f64);
    Ok(GraspBench {
        trials,
        seed,
        sim_time_s: sim,
        cpu_time_s: cpu,
        realtime_factor_one_core: sim / cpu.max(1e-9),
        cpu_ms_per_frame: 1e3 * cpu / frames.max(1.0),
        frames,
        per_trial,
    })
}

/// What [`map_insertion_bench`] does.
#[derive(Debug, Clone, PartialEq)]
pub struct MapBenchConfig {
    /// Voxel sizes, metres.
    pub resolutions: Vec<f64>,
    /// Runs per resolution and library; the best time counts.
    pub repeats: usize,
    /// The OctoMap side: the `octomap_insert` program of bench/octomap/.
    pub peer: Option<PathBuf>,
    /// Folder for the scan graph and the trees.
    pub workdir: PathBuf,
}

/// OctoMap's side of one resolution.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PeerInsertion {
    /// Best wall time, seconds.
    pub best_s: f64,
    /// Best CPU time, seconds.
    pub best_cpu_s: f64,
    /// Nodes of its tree.
    pub nodes: u64,
    /// Memory of its tree, bytes.
    pub memory_bytes: u64,
    /// Fraction of voxels on which the two trees agree.
    pub agreement: f64,
    /// Whether the two `.bt` files are byte-identical.
    pub identical_bt: bool,
}

/// One resolution of [`map_insertion_bench`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct MapBenchRow {
    /// Voxel size, metres.
    pub resolution_m: f64,
    /// seagrasp's best wall time, seconds.
    pub best_s: f64,
    /// seagrasp's best CPU time, seconds.
    pub best_cpu_s: f64,
    /// Nodes of seagrasp's tree.
    pub nodes: usize,
    /// Bytes per node of seagrasp's tree.
    pub bytes_per_node: f64,
    /// OctoMap's side, with a peer.
    pub peer: Option<PeerInsertion>,
}

/// The result of [`map_insertion_bench`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MapBench {
    /// Points of the scan.
    pub points: usize,
    /// One row per resolution.
    pub rows: Vec<MapBenchRow>,
}

/// The issue-6 scan (100,489 points, seabed and pipe, sensor 1.5 m above) inserted into
/// seagrasp's occupancy octree at every resolution, best of `repeats` runs; with a peer, the
/// OctoMap program inserts the same scan (from the same `.graph` file in `workdir`) and the
/// trees are compared. `progress` gets the number of runs just done.
///
/// # Errors
/// [`ExperimentError::InvalidArgument`] for no repeats or a non-positive resolution,
/// [`ExperimentError::Io`] / [`ExperimentError::Map`] for files, [`ExperimentError::Peer`] if
/// the peer fails.
pub fn map_insertion_bench(
    config: &MapBenchConfig,
    mut progress: impl FnMut(u64),
) -> Result<MapBench, ExperimentError> {
    if config.repeats == 0 {
        return Err(ExperimentError::InvalidArgument {
            field: "repeats",
            value: "0".into(),
            reason: "must be at least 1".into(),
        });
    }
    if let Some(r) = config
        .resolutions
        .iter()
        .find(|r| !(r.is_finite() && **r > 0.0))
    {
        return Err(ExperimentError::InvalidArgument {
            field: "resolutions",
            value: r.to_string(),
            reason: "not a positive voxel size in metres".into(),
        });
    }
    let dir = &config.workdir;
    std::fs::create_dir_all(dir).map_err(|e| io_error("creating", dir, e))?;
    let scan = SeabedPipeScan::default();
    let points = scan.points();
    let origin = scan.origin();
    let graph = dir.join("seabed_pipe_scan.graph");
    write_scan_graph(
        &graph,
        &[GraphScan {
            points: &points,
            origin,
        }],
    )?;
    let mut rows = Vec::new();
    for &res in &config.resolutions {
        let mut best = f64::INFINITY;
        let mut best_cpu = f64::INFINITY;
        let mut tree = OccupancyOcTree::with_resolution(res)?;
        for _ in 0..config.repeats {
            tree = OccupancyOcTree::with_resolution(res)?;
            let c0 = process_cpu_s();
            let t0 = Instant::now();
            tree.insert_point_cloud_f32(&points, origin, None)?;
            best = best.min(t0.elapsed().as_secs_f64());
            best_cpu = best_cpu.min(process_cpu_s() - c0);
            progress(1);
        }
        let peer = match &config.peer {
            Some(p) => {
                let r = run_map_peer(p, &graph, res, config.repeats, &tree, dir)?;
                progress(config.repeats as u64);
                Some(r)
            }
            None => None,
        };
        tree.write_bt_file(&dir.join(format!("seagrasp_{res}.bt")))?;
        rows.push(MapBenchRow {
            resolution_m: res,
            best_s: best,
            best_cpu_s: best_cpu,
            nodes: tree.num_nodes(),
            bytes_per_node: tree.bytes_per_node(),
            peer,
        });
    }
    Ok(MapBench {
        points: points.len(),
        rows,
    })
}

fn run_map_peer(
    peer: &Path,
    graph: &Path,
    res: f64,
    repeats: usize,
    ours: &OccupancyOcTree,
    dir: &Path,
) -> Result<PeerInsertion, ExperimentError> {
    let bt = dir.join(format!("octomap_{res}.bt"));
    let stdout = peer_output(
        peer,
        &[
            graph.as_os_str(),
            OsStr::new(&res.to_string()),
            OsStr::new(&repeats.to_string()),
            bt.as_os_str(),
        ],
    )?;
    let line = stdout
        .lines()
        .find(|l| l.starts_with('{'))
        .ok_or_else(|| peer_error(peer, "printed no JSON line"))?;
    let v: serde_json::Value = serde_json::from_str(line)
        .map_err(|e| peer_error(peer, format!("output {line:?}: {e}")))?;
    let seconds = |key: &str| -> Result<f64, ExperimentError> {
        Ok(v[key]
            .as_array()
            .ok_or_else(|| peer_error(peer, format!("output: no `{key}`")))?
            .iter()
            .filter_map(serde_json::Value::as_f64)
            .fold(f64::INFINITY, f64::min))
    };
    let count = |key: &str| {
        v[key]
            .as_u64()
            .ok_or_else(|| peer_error(peer, format!("output: no `{key}`")))
    };
    let best_s = seconds("seconds")?;
    let best_cpu_s = seconds("cpu_seconds")?;
    let nodes = count("nodes")?;
    let memory_bytes = count("memory_bytes")?;
    let theirs = OccupancyOcTree::read_bt_file(&bt, OccupancyParams::default())?;
    let agreement = compare_maps(ours, &theirs)?.fraction();
    let identical_bt = std::fs::read(&bt).ok() == Some(ours.to_bt_bytes());
    Ok(PeerInsertion {
        best_s,
        best_cpu_s,
        nodes,
        memory_bytes,
        agreement,
        identical_bt,
    })
}

/// Runs `peer` with `args`; its standard output on success.
fn peer_output(peer: &Path, args: &[&OsStr]) -> Result<String, ExperimentError> {
    let out = std::process::Command::new(peer)
        .args(args)
        .output()
        .map_err(|e| io_error("running", peer, e))?;
    if !out.status.success() {
        return Err(peer_error(
            peer,
            format!("failed: {}", String::from_utf8_lossy(&out.stderr)),
        ));
    }
    Ok(String::from_utf8_lossy(&out.stdout).into_owned())
}

/// What [`plan_bench`] does.
#[derive(Debug, Clone, PartialEq)]
pub struct PlanBenchConfig {
    /// Seeds per query (1..=N).
    pub seeds: u64,
    /// Planning time budget per query, seconds.
    pub time_s: f64,
    /// The OMPL peer executable (bench/ompl/ompl_peer.cpp).
    pub peer: Option<PathBuf>,
    /// Where the problem and map files are written.
    pub workdir: PathBuf,
}

/// One side's runs of a problem.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PlanSide {
    /// Runs solved.
    pub success: usize,
    /// Runs.
    pub runs: usize,
    /// Median planning time over the solved runs, milliseconds (NaN if none).
    pub plan_ms_median: f64,
    /// Median path length over the solved runs (NaN if none).
    pub path_length_median: f64,
}

/// seagrasp's collision checker against FCL on the same states.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ValidityAgreement {
    /// States checked (4000 uniform, the rest 1e-3 either side of seagrasp's boundary).
    pub states: usize,
    /// States on which the verdicts agree.
    pub agree: usize,
    /// States valid per FCL.
    pub valid_fcl: usize,
}

/// One problem of [`plan_bench`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PlanBenchProblem {
    /// The problem's name.
    pub name: &'static str,
    /// What it is.
    pub description: &'static str,
    /// seagrasp's RRT-Connect.
    pub seagrasp: PlanSide,
    /// OMPL RRTConnect + FCL, with a peer.
    pub ompl_fcl: Option<PlanSide>,
    /// The validity checks against FCL, with a peer.
    pub agreement: Option<ValidityAgreement>,
}

/// RRT-Connect on the SeaArm-2 (4 DoF) and §5.2 tank (8 DoF) problems, every query with seeds
/// 1..=`seeds`, shortcut; with a peer, OMPL RRTConnect + FCL on the same problems (written to
/// `workdir`) and the collision checkers compared. `on_problem` sees every problem when done.
///
/// # Errors
/// [`ExperimentError::InvalidArgument`] for no seeds or a non-positive time;
/// [`ExperimentError::Plan`] if a problem cannot be built; [`ExperimentError::Io`] /
/// [`ExperimentError::Map`] for files; [`ExperimentError::Peer`] if the peer fails.
pub fn plan_bench(
    config: &PlanBenchConfig,
    mut on_problem: impl FnMut(&PlanBenchProblem),
) -> Result<Vec<PlanBenchProblem>, ExperimentError> {
    if config.seeds == 0 {
        return Err(ExperimentError::InvalidArgument {
            field: "seeds",
            value: "0".into(),
            reason: "must be at least 1".into(),
        });
    }
    if !(config.time_s.is_finite() && config.time_s > 0.0) {
        return Err(ExperimentError::InvalidArgument {
            field: "time_s",
            value: config.time_s.to_string(),
            reason: "must be positive".into(),
        });
    }
    std::fs::create_dir_all(&config.workdir)
        .map_err(|e| io_error("creating", &config.workdir, e))?;
    let mut results = Vec::new();
    for problem in [seaarm2_4dof()?, tank_8dof()?] {
        let r = plan_bench_problem(config, problem)?;
        on_problem(&r);
        results.push(r);
    }
    Ok(results)
}

fn pose_line(p: &Pose) -> String {
    let t = p.translation.vector;
    let q = p.rotation.quaternion();
    format!("{} {} {} {} {} {} {}", t.x, t.y, t.z, q.w, q.i, q.j, q.k)
}

/// The peer's `problem.txt` (module docs).
///
/// # Errors
/// [`ExperimentError::InvalidArgument`] for a DH row the peer does not support (scaled joints,
/// the gripper).
pub fn problem_text(
    robot: &PlanningRobot,
    boxes: &[seagrasp_plan::Obb],
    resolution: f64,
    range: f64,
    time_s: f64,
    shortcut_n: usize,
    queries: &[(Vec<f64>, Vec<f64>)],
) -> Result<String, ExperimentError> {
    let mut s = String::new();
    // Writing to a String cannot fail.
    let mut w = |line: String| {
        let _ = writeln!(s, "{line}");
    };
    w(format!("prismatic {}", robot.prismatic.len()));
    for p in &robot.prismatic {
        w(format!(
            "{} {} {} {} {}",
            p.axis.x, p.axis.y, p.axis.z, p.lower_m, p.upper_m
        ));
    }
    w(format!(
        "world_from_base {}",
        pose_line(&robot.world_from_base)
    ));
    w(format!("base_from_arm {}", pose_line(&robot.base_from_arm)));
    w(format!("rows {}", robot.arm.rows.len()));
    for (k, row) in robot.arm.rows.iter().enumerate() {
        let Some(r) = row.as_dh() else {
            return Err(ExperimentError::InvalidArgument {
                field: "robot",
                value: format!("rows[{k}]: a URDF joint"),
                reason: "the peer reads DH rows only".into(),
            });
        };
        let j = match r.variable {
            DhVariable::Fixed => -1,
            DhVariable::Joint { index, scale: 1.0 } => index as i64,
            _ => {
                return Err(ExperimentError::InvalidArgument {
                    field: "robot",
                    value: format!("{:?}", r.variable),
                    reason: "the peer supports fixed rows and unit-scale joint rows only".into(),
                })
            }
        };
        w(format!(
            "{} {} {} {} {}",
            r.d_m, r.theta_offset_rad, r.a_m, r.alpha_rad, j
        ));
    }
    w(format!("joints {}", robot.arm.joints.len()));
    for j in &robot.arm.joints {
        w(format!("{} {}", j.lower_rad, j.upper_rad));
    }
    let radii: Vec<String> = robot.link_radii_m.iter().map(|r| r.to_string()).collect();
    w(format!("radii {} {}", radii.len(), radii.join(" ")));
    w(format!("extra {}", robot.extra_capsules.len()));
    for c in &robot.extra_capsules {
        w(format!(
            "{} {} {} {} {} {} {}",
            c.a.x, c.a.y, c.a.z, c.b.x, c.b.y, c.b.z, c.radius_m
        ));
    }
    w(format!("boxes {}", boxes.len()));
    for b in boxes {
        let h = b.half_extents_m;
        w(format!(
            "{} {} {} {}",
            pose_line(&b.world_from_box),
            h.x,
            h.y,
            h.z
        ));
    }
    w(format!(
        "resolution {resolution}\nrange {range}\ntime_s {time_s}\nshortcut {shortcut_n}"
    ));
    w(format!("queries {}", queries.len()));
    for (a, b) in queries {
        let v: Vec<String> = a.iter().chain(b).map(|x| x.to_string()).collect();
        w(v.join(" "));
    }
    Ok(s)
}

fn median(mut v: Vec<f64>) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

/// One run: (query, seed, solved, plan ms, path length).
type Run = (usize, u64, bool, f64, f64);

fn summarise(rows: &[Run]) -> PlanSide {
    let ok: Vec<_> = rows.iter().filter(|r| r.2).collect();
    PlanSide {
        success: ok.len(),
        runs: rows.len(),
        plan_ms_median: median(ok.iter().map(|r| r.3).collect()),
        path_length_median: median(ok.iter().map(|r| r.4).collect()),
    }
}

/// One problem on both sides.
fn plan_bench_problem(
    config: &PlanBenchConfig,
    p: PlanningProblem,
) -> Result<PlanBenchProblem, ExperimentError> {
    let PlanningProblem {
        name,
        description,
        robot,
        static_boxes,
        map,
        mut checker,
        queries,
    } = p;
    // The OMPL + FCL peer checks the capsules against the map and the boxes only: compare the
    // same validity (seagrasp's self-collision check off here).
    checker.set_self_collision(false);
    let space = robot.joint_space()?;
    let resolution = 0.02;
    let range = 0.2 * space.maximum_extent();
    let shortcut_n = 200;
    let problem = config.workdir.join(format!("problem_{name}.txt"));
    let map_path = config.workdir.join(format!("map_{name}.bt"));
    std::fs::write(
        &problem,
        problem_text(
            &robot,
            &static_boxes,
            resolution,
            range,
            config.time_s,
            shortcut_n,
            &queries,
        )?,
    )
    .map_err(|e| io_error("writing", &problem, e))?;
    map.write_bt_file(&map_path)?;
    let mut ours = Vec::new();
    for (qi, (s, g)) in queries.iter().enumerate() {
        for seed in 1..=config.seeds {
            let mut motion = DiscreteMotionValidator::new(resolution)?;
            let t0 = Instant::now();
            let r = RrtConnect::new(seed).with_range(range).solve(
                &space,
                &mut checker,
                &mut motion,
                s,
                &mut GoalState(g.clone()),
                &Termination::time(Duration::from_secs_f64(config.time_s)),
            );
            let (ok, len) = match r {
                Ok(mut sol) => {
                    shortcut(
                        &space,
                        &mut checker,
                        &mut motion,
                        &mut sol.path,
                        shortcut_n,
                        seed,
                    );
                    (true, path_length(&space, &sol.path))
                }
                Err(_) => (false, f64::NAN),
            };
            ours.push((qi, seed, ok, t0.elapsed().as_secs_f64() * 1e3, len));
        }
    }
    let peer_rows = match &config.peer {
        Some(p) => Some(run_plan_peer(p, &problem, &map_path, config.seeds)?),
        None => None,
    };
    // Collision checker against FCL on the same states (uniform, and near seagrasp's boundary).
    let agreement = match &config.peer {
        Some(p) => Some(check_agreement(
            p,
            &problem,
            &map_path,
            &config.workdir,
            &space,
            &mut checker,
        )?),
        None => None,
    };
    Ok(PlanBenchProblem {
        name,
        description,
        seagrasp: summarise(&ours),
        ompl_fcl: peer_rows.as_deref().map(summarise),
        agreement,
    })
}

fn run_plan_peer(
    peer: &Path,
    problem: &Path,
    map: &Path,
    seeds: u64,
) -> Result<Vec<Run>, ExperimentError> {
    let text = peer_output(
        peer,
        &[
            problem.as_os_str(),
            map.as_os_str(),
            OsStr::new(&seeds.to_string()),
        ],
    )?;
    text.lines()
        .map(|l| {
            let f: Vec<&str> = l.split_whitespace().collect();
            let num = |i: usize| -> Result<f64, ExperimentError> {
                f.get(i)
                    .ok_or_else(|| peer_error(peer, format!("line '{l}': field {i} missing")))?
                    .parse::<f64>()
                    .map_err(|e| peer_error(peer, format!("line '{l}': field {i}: {e}")))
            };
            Ok((
                num(0)? as usize,
                num(1)? as u64,
                num(2)? != 0.0,
                num(3)?,
                num(5)?,
            ))
        })
        .collect()
}

fn check_agreement(
    peer: &Path,
    problem: &Path,
    map: &Path,
    workdir: &Path,
    space: &seagrasp_plan::JointSpace,
    checker: &mut seagrasp_plan::ArmCollisionChecker,
) -> Result<ValidityAgreement, ExperimentError> {
    use rand::SeedableRng;
    use seagrasp_plan::StateValidityChecker;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(99);
    let mut qs: Vec<Vec<f64>> = Vec::new();
    let mut q = vec![0.0; space.dimension()];
    for _ in 0..4000 {
        space.sample_uniform(&mut rng, &mut q);
        qs.push(q.clone());
    }
    // Near-boundary states: bisect between a valid and an invalid random state (seagrasp's
    // verdicts) until they are 1e-3 apart in joint space, keep both sides.
    let mut ours: Vec<bool> = qs.iter().map(|q| checker.is_valid(q)).collect();
    let mut boundary = Vec::new();
    for pair in qs.chunks(2).take(1000) {
        let [a0, b0] = pair else { continue };
        let (mut a, mut b) = (a0.clone(), b0.clone());
        match (checker.is_valid(&a), checker.is_valid(&b)) {
            (true, false) => {}
            (false, true) => std::mem::swap(&mut a, &mut b),
            _ => continue,
        }
        let mut m = vec![0.0; a.len()];
        while space.distance(&a, &b) > 1e-3 {
            space.interpolate(&a, &b, 0.5, &mut m);
            if checker.is_valid(&m) {
                a.clone_from(&m);
            } else {
                b.clone_from(&m);
            }
        }
        boundary.push((a, true));
        boundary.push((b, false));
    }
    for (q, v) in boundary {
        qs.push(q);
        ours.push(v);
    }
    let n = qs.len();
    let mut text = String::new();
    for q in &qs {
        let v: Vec<String> = q.iter().map(|x| format!("{x:.17e}")).collect();
        text.push_str(&v.join(" "));
        text.push('\n');
    }
    let states = workdir.join("states.txt");
    std::fs::write(&states, text).map_err(|e| io_error("writing", &states, e))?;
    let text = peer_output(
        peer,
        &[
            problem.as_os_str(),
            map.as_os_str(),
            OsStr::new("check"),
            states.as_os_str(),
        ],
    )?;
    let theirs: Vec<bool> = text.lines().map(|l| l.trim() == "1").collect();
    if theirs.len() != n {
        return Err(peer_error(
            peer,
            format!("returned {} verdicts for {n} states", theirs.len()),
        ));
    }
    let agree = ours.iter().zip(&theirs).filter(|(a, b)| a == b).count();
    Ok(ValidityAgreement {
        states: n,
        agree,
        valid_fcl: theirs.iter().filter(|v| **v).count(),
    })
}
