//! `seagrasp bench plan`: RRT-Connect on the §5.2 tank (8-DoF gantry + arm, map surveyed by the
//! simulated depth sensor), optionally side by side with OMPL RRTConnect + FCL on the same
//! problems (bench/ompl/run.sh builds the peer and runs this).
//!
//! The peer reads `problem.txt` (whitespace-separated; poses are `tx ty tz qw qx qy qz`):
//! `prismatic N` + N × `ax ay az lower upper`; `world_from_base` pose; `base_from_arm` pose;
//! `rows N` + N × `d theta_offset a alpha joint_index` (−1 = fixed); `joints N` + N ×
//! `lower upper`; `radii N r…`; `extra N` + N × `ax ay az bx by bz r`; `boxes N` + N ×
//! `pose hx hy hz`; `resolution`, `range`, `time_s`, `shortcut`; `queries N` + N × start, goal.

use anyhow::{anyhow, bail, Context, Result};
use clap::Args;
use seagrasp_arm::DhVariable;
use seagrasp_experiments::problems::{seaarm2_4dof, tank_8dof, PlanningProblem};
use seagrasp_geometry::Pose;
use seagrasp_plan::path::{path_length, shortcut};
use seagrasp_plan::{
    DiscreteMotionValidator, GoalState, Planner, PlanningRobot, RrtConnect, StateSpace, Termination,
};
use serde_json::json;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

#[derive(Debug, Args)]
pub struct PlanBenchArgs {
    /// Seeds per query (1..=N).
    #[arg(long, default_value_t = 10)]
    seeds: u64,
    /// Planning time budget per query, seconds.
    #[arg(long, default_value_t = 10.0)]
    time_s: f64,
    /// The OMPL peer executable (bench/ompl/ompl_peer.cpp).
    #[arg(long)]
    peer: Option<PathBuf>,
    /// Where problem.txt and map.bt are written.
    #[arg(long, default_value = "target/bench-ompl")]
    workdir: PathBuf,
    /// Machine-readable output.
    #[arg(long)]
    json: bool,
}

fn pose_line(p: &Pose) -> String {
    let t = p.translation.vector;
    let q = p.rotation.quaternion();
    format!("{} {} {} {} {} {} {}", t.x, t.y, t.z, q.w, q.i, q.j, q.k)
}

fn problem_text(
    robot: &PlanningRobot,
    boxes: &[seagrasp_plan::Obb],
    resolution: f64,
    range: f64,
    time_s: f64,
    shortcut_n: usize,
    queries: &[(Vec<f64>, Vec<f64>)],
) -> Result<String> {
    let mut s = String::new();
    let w = |s: &mut String, line: String| writeln!(s, "{line}").map_err(|e| anyhow!("{e}"));
    w(&mut s, format!("prismatic {}", robot.prismatic.len()))?;
    for p in &robot.prismatic {
        w(
            &mut s,
            format!(
                "{} {} {} {} {}",
                p.axis.x, p.axis.y, p.axis.z, p.lower_m, p.upper_m
            ),
        )?;
    }
    w(
        &mut s,
        format!("world_from_base {}", pose_line(&robot.world_from_base)),
    )?;
    w(
        &mut s,
        format!("base_from_arm {}", pose_line(&robot.base_from_arm)),
    )?;
    w(&mut s, format!("rows {}", robot.arm.rows.len()))?;
    for r in &robot.arm.rows {
        let j = match r.variable {
            DhVariable::Fixed => -1,
            DhVariable::Joint { index, scale: 1.0 } => index as i64,
            _ => bail!("the peer supports fixed rows and unit-scale joint rows only"),
        };
        w(
            &mut s,
            format!(
                "{} {} {} {} {}",
                r.d_m, r.theta_offset_rad, r.a_m, r.alpha_rad, j
            ),
        )?;
    }
    w(&mut s, format!("joints {}", robot.arm.joints.len()))?;
    for j in &robot.arm.joints {
        w(&mut s, format!("{} {}", j.lower_rad, j.upper_rad))?;
    }
    let radii: Vec<String> = robot.link_radii_m.iter().map(|r| r.to_string()).collect();
    w(&mut s, format!("radii {} {}", radii.len(), radii.join(" ")))?;
    w(&mut s, format!("extra {}", robot.extra_capsules.len()))?;
    for c in &robot.extra_capsules {
        w(
            &mut s,
            format!(
                "{} {} {} {} {} {} {}",
                c.a.x, c.a.y, c.a.z, c.b.x, c.b.y, c.b.z, c.radius_m
            ),
        )?;
    }
    w(&mut s, format!("boxes {}", boxes.len()))?;
    for b in boxes {
        let h = b.half_extents_m;
        w(
            &mut s,
            format!("{} {} {} {}", pose_line(&b.world_from_box), h.x, h.y, h.z),
        )?;
    }
    w(
        &mut s,
        format!("resolution {resolution}\nrange {range}\ntime_s {time_s}\nshortcut {shortcut_n}"),
    )?;
    w(&mut s, format!("queries {}", queries.len()))?;
    for (a, b) in queries {
        let v: Vec<String> = a.iter().chain(b).map(|x| x.to_string()).collect();
        w(&mut s, v.join(" "))?;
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

/// Per side: (successes, runs, median plan ms over successes, median path length).
type Side = (usize, usize, f64, f64);

/// One run: (query, seed, solved, plan ms, path length).
type Run = (usize, u64, bool, f64, f64);

fn summarise(rows: &[Run]) -> Side {
    let ok: Vec<_> = rows.iter().filter(|r| r.2).collect();
    (
        ok.len(),
        rows.len(),
        median(ok.iter().map(|r| r.3).collect()),
        median(ok.iter().map(|r| r.4).collect()),
    )
}

pub fn bench_plan(a: PlanBenchArgs) -> Result<()> {
    if a.seeds == 0 {
        bail!("--seeds must be at least 1");
    }
    if !(a.time_s.is_finite() && a.time_s > 0.0) {
        bail!("--time-s must be positive, got {}", a.time_s);
    }
    std::fs::create_dir_all(&a.workdir)
        .with_context(|| format!("creating {}", a.workdir.display()))?;
    let mut results = Vec::new();
    for problem in [seaarm2_4dof()?, tank_8dof()?] {
        let (text, value) = bench_problem(&a, problem)?;
        if !a.json {
            println!("{text}");
        }
        results.push(value);
    }
    if a.json {
        println!("{}", json!({"seeds": a.seeds, "problems": results}));
    }
    Ok(())
}

/// One problem on both sides: the text report and the JSON value.
fn bench_problem(a: &PlanBenchArgs, p: PlanningProblem) -> Result<(String, serde_json::Value)> {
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
    let problem = a.workdir.join(format!("problem_{name}.txt"));
    let map_path = a.workdir.join(format!("map_{name}.bt"));
    std::fs::write(
        &problem,
        problem_text(
            &robot,
            &static_boxes,
            resolution,
            range,
            a.time_s,
            shortcut_n,
            &queries,
        )?,
    )
    .with_context(|| format!("writing {}", problem.display()))?;
    map.write_bt_file(&map_path)?;
    let mut ours = Vec::new();
    for (qi, (s, g)) in queries.iter().enumerate() {
        for seed in 1..=a.seeds {
            let mut motion = DiscreteMotionValidator::new(resolution)?;
            let t0 = Instant::now();
            let r = RrtConnect::new(seed).with_range(range).solve(
                &space,
                &mut checker,
                &mut motion,
                s,
                &mut GoalState(g.clone()),
                &Termination::time(Duration::from_secs_f64(a.time_s)),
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
    let peer_rows = match &a.peer {
        Some(p) => Some(run_peer(p, &problem, &map_path, a.seeds)?),
        None => None,
    };
    // Collision checker against FCL on the same states (uniform, and near seagrasp's boundary).
    let agreement = match &a.peer {
        Some(p) => Some(check_agreement(
            p,
            &problem,
            &map_path,
            &a.workdir,
            &space,
            &mut checker,
        )?),
        None => None,
    };
    let mine = summarise(&ours);
    let theirs = peer_rows.as_deref().map(summarise);
    let side = |s: &Side| json!({"success": s.0, "runs": s.1, "plan_ms_median": s.2, "path_length_median": s.3});
    let out = json!({
        "problem": name,
        "description": description,
        "seagrasp": side(&mine),
        "ompl_fcl": theirs.as_ref().map(side),
        "plan_time_ratio_ompl_over_seagrasp": theirs.as_ref().map(|t| t.2 / mine.2),
        "validity_agreement_with_fcl": agreement.map(|(n, agree, v)| json!({"states": n, "agree": agree, "valid_fcl": v})),
    });
    let mut text = format!(
        "{description}\n  seagrasp: {}/{} solved, median {:.2} ms, median path length {:.3}",
        mine.0, mine.1, mine.2, mine.3
    );
    if let Some(t) = theirs {
        text += &format!(
            "\n  OMPL+FCL: {}/{} solved, median {:.2} ms, median path length {:.3}\n  OMPL+FCL / seagrasp plan time: {:.2}×",
            t.0, t.1, t.2, t.3, t.2 / mine.2
        );
    }
    if let Some((n, agree, v)) = agreement {
        text += &format!(
            "\n  validity agrees with FCL on {agree} of {n} states (4000 uniform, the rest 1e-3 \
             either side of seagrasp's collision boundary; {v} valid per FCL)"
        );
    }
    Ok((text, out))
}

fn run_peer(peer: &Path, problem: &Path, map: &Path, seeds: u64) -> Result<Vec<Run>> {
    let text = peer_output(
        peer,
        &[
            problem.as_os_str(),
            map.as_os_str(),
            std::ffi::OsStr::new(&seeds.to_string()),
        ],
    )?;
    text.lines()
        .map(|l| {
            let f: Vec<&str> = l.split_whitespace().collect();
            let num = |i: usize| -> Result<f64> {
                f.get(i)
                    .ok_or_else(|| anyhow!("peer line '{l}': field {i} missing"))?
                    .parse::<f64>()
                    .map_err(|e| anyhow!("peer line '{l}': field {i}: {e}"))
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
) -> Result<(usize, usize, usize)> {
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
        let (mut a, mut b) = (pair[0].clone(), pair[1].clone());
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
    std::fs::write(&states, text).with_context(|| format!("writing {}", states.display()))?;
    let text = peer_output(
        peer,
        &[
            problem.as_os_str(),
            map.as_os_str(),
            std::ffi::OsStr::new("check"),
            states.as_os_str(),
        ],
    )?;
    let theirs: Vec<bool> = text.lines().map(|l| l.trim() == "1").collect();
    if theirs.len() != n {
        bail!("peer returned {} verdicts for {n} states", theirs.len());
    }
    let agree = ours.iter().zip(&theirs).filter(|(a, b)| a == b).count();
    Ok((n, agree, theirs.iter().filter(|v| **v).count()))
}

/// Runs the peer with `args`, its standard output on success.
fn peer_output(peer: &Path, args: &[&std::ffi::OsStr]) -> Result<String> {
    let out = std::process::Command::new(peer)
        .args(args)
        .output()
        .with_context(|| format!("running {}", peer.display()))?;
    if !out.status.success() {
        bail!(
            "{} failed: {}",
            peer.display(),
            String::from_utf8_lossy(&out.stderr)
        );
    }
    Ok(String::from_utf8_lossy(&out.stdout).into_owned())
}
