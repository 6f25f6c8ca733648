//! `seagrasp experiment …`: paper 1's case studies on the simulator, reproducible by seed,
//! trials in parallel.

use anyhow::{bail, Result};
use clap::{Args, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};
use rand::{Rng, SeedableRng};
use rayon::prelude::*;
use seagrasp_arm::ArmModel;
use seagrasp_mission::grasp::{run_grasp_mission, GraspConfig, GraspLog, NoObserver};
use seagrasp_mission::perception::VisionPerception;
use seagrasp_ranging::{
    paper_estimate, seagrasp_estimate, NoiseModel, ObjectModel, PaperConfig, SeagraspConfig,
    SeagraspEstimator,
};
use seagrasp_sim::{ObjectClass, Scene, SimConfig, SimWorld, WaterOptics};
use seagrasp_vision::{
    ClassicalConfig, ClassicalDetector, FaultConfig, FaultInjector, TrackerConfig,
};
use serde::Serialize;
use serde_json::json;
use std::sync::Arc;
use std::time::Instant;

#[derive(Debug, Subcommand)]
pub enum ExperimentCommand {
    /// Case study 1: distance estimation (half fish with a marker, half skeletons).
    Distance(CaseArgs),
    /// Case study 2: autonomous grasping (Base → Search → Distance → Grasp → Retrieve).
    Grasp(CaseArgs),
    /// Paper 2, §5.1: the prism's 200 mm edge and 64° angle measured from simulated scans.
    Prism(crate::prism_cmd::PrismArgs),
    /// Bias and spread of the laser-line peak estimators on synthetic stripes.
    Peaks(crate::prism_cmd::PeaksArgs),
    /// Paper 2, Fig. 2: scans per second against angular resolution (the frame-rate model).
    Framerate(crate::prism_cmd::FramerateArgs),
    /// Paper 2, §5.2: the 8-DoF gantry + arm cycling three way-points among unknown obstacles.
    Waypoints(crate::waypoints_cmd::WaypointsArgs),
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

/// After one sample: (true distance, paper estimate, seagrasp estimate), metres.
type DistanceRow = (f64, Option<f64>, Option<f64>);

/// One trial's record.
#[derive(Debug, Clone, Serialize)]
pub struct TrialRecord {
    trial: usize,
    class: &'static str,
    length_m: f64,
    turbidity: f64,
    ok: bool,
    success: bool,
    error: Option<String>,
    samples: usize,
    /// The samples, as `seagrasp estimate` reads them: `t_s, x, y, z, qw, qx, qy, qz, u, v, w, h`
    /// (camera pose in the base frame, frame-8 axes; box in the undistorted image, pixels).
    sample_rows: Vec<[f64; 12]>,
    /// (true distance, paper estimate, seagrasp estimate) after each sample from the second on.
    distances_m: Vec<DistanceRow>,
    sim_time_s: f64,
    /// Camera frames rendered and perceived.
    pub(crate) frames: u64,
    /// Grasp diagnostics from the referee (ground truth): the target the mission aimed at minus
    /// the object's true centre (base frame, metres), its heading error (radians, mod π), and
    /// what lay in the jaws when they started closing.
    #[serde(skip_serializing_if = "Option::is_none")]
    referee: Option<Referee>,
    /// seagrasp's final footprint of the object (the on-the-floor model) against the truth.
    #[serde(skip_serializing_if = "Option::is_none")]
    footprint: Option<FootprintRecord>,
}

/// The fitted footprint against the object's true length and heading.
#[derive(Debug, Clone, Serialize)]
pub struct FootprintRecord {
    length_m: f64,
    width_m: f64,
    /// Estimated minus true length (the mesh's extent along its axis), metres.
    length_error_m: f64,
    /// Angle between the fitted long axis and the object's true axis (mod π), radians.
    heading_error_rad: f64,
}

/// The referee's view of one grasp (ground truth; the mission never sees it).
#[derive(Debug, Clone, Serialize)]
pub struct Referee {
    target_error_m: Option<[f64; 3]>,
    yaw_error_rad: Option<f64>,
    in_reach: Option<bool>,
    between_fingers: Option<bool>,
    misalignment_rad: Option<f64>,
    object_in_gripper_m: Option<[f64; 3]>,
    held: bool,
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
            let r = trial(&args, grasp, k);
            bar.inc(1);
            r
        })
        .collect::<Result<Vec<_>>>()?;
    bar.finish_and_clear();
    let wall_s = wall.elapsed().as_secs_f64();
    let rmse = |pick: fn(&DistanceRow) -> Option<f64>, class: Option<&str>| -> Option<f64> {
        let errs: Vec<f64> = records
            .iter()
            .filter(|r| class.is_none_or(|c| c == r.class))
            .flat_map(|r| {
                r.distances_m
                    .iter()
                    .filter_map(|d| pick(d).map(|e| e - d.0))
            })
            .collect();
        (!errs.is_empty())
            .then(|| (errs.iter().map(|e| e * e).sum::<f64>() / errs.len() as f64).sqrt())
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

/// The angle between two axes (headings mod π), radians in [0, π/2].
fn axial_error_rad(a: f64, b: f64) -> f64 {
    let e = (a - b).rem_euclid(std::f64::consts::PI);
    e.min(std::f64::consts::PI - e)
}

/// Over the trials with a fitted footprint: the RMSE of its length and the median heading
/// error.
fn footprint_summary(records: &[TrialRecord]) -> serde_json::Value {
    let fp: Vec<&FootprintRecord> = records
        .iter()
        .filter_map(|r| r.footprint.as_ref())
        .collect();
    if fp.is_empty() {
        return serde_json::Value::Null;
    }
    let rmse = (fp.iter().map(|f| f.length_error_m.powi(2)).sum::<f64>() / fp.len() as f64).sqrt();
    let mut heading: Vec<f64> = fp.iter().map(|f| f.heading_error_rad).collect();
    heading.sort_by(f64::total_cmp);
    json!({
        "trials": fp.len(),
        "length_rmse_m": rmse,
        "heading_median_error_rad": heading[heading.len() / 2],
    })
}

/// One case-study-2 trial (grasp, no faults, default turbidity range) of experiment seed `seed`,
/// for `seagrasp bench grasp`: its simulated time and frames.
pub(crate) fn bench_grasp_trial(seed: u64, k: usize) -> Result<(f64, u64, bool)> {
    let args = CaseArgs {
        trials: k + 1,
        seed,
        turbidity_max: 0.2,
        faults: false,
        only: Vec::new(),
        json: true,
    };
    let r = trial(&args, true, k)?;
    Ok((r.sim_time_s, r.frames, r.success))
}

fn trial(args: &CaseArgs, grasp: bool, k: usize) -> Result<TrialRecord> {
    let seed = args.seed.wrapping_mul(1000).wrapping_add(k as u64);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let skeleton = k % 2 == 1;
    let length = rng.random_range(0.15..0.22);
    // Case study 2 places objects within grasping reach; case study 1 (estimation only) also
    // farther out in the pool, where the paper's detector merged the fish's marker into the box
    // from afar and not close up.
    let radius = if grasp {
        rng.random_range(0.29..0.37)
    } else {
        rng.random_range(0.29..0.5)
    };
    let bearing: f64 = rng.random_range(-0.35..0.35);
    let yaw = rng.random_range(0.0..std::f64::consts::PI);
    let turbidity = rng.random_range(0.0..=args.turbidity_max);
    let mut scene = Scene::empty(&format!("trial {k}"));
    scene.water = WaterOptics::with_turbidity(turbidity);
    // Objects carry a marker, as in the paper (on the fish's tail, behind the skeleton).
    let (x, y) = (radius * bearing.cos(), radius * bearing.sin());
    if skeleton {
        scene.add_skeleton("skeleton", length, x, y, yaw, true)?;
    } else {
        scene.add_fish("fish", length, x, y, yaw, true)?;
    }
    let model = Arc::new(ArmModel::seaarm2());
    let mut cfg = GraspConfig {
        stop_after_distance: !grasp,
        ..GraspConfig::default()
    };
    // Each trial starts from its own configuration near the base position.
    let start: Vec<f64> = cfg
        .search
        .base_q_rad
        .iter()
        .map(|q| q + rng.random_range(-0.2..0.2))
        .collect();
    cfg.search.camera_rate_hz = 10.0;
    let sim = SimConfig {
        seed,
        initial_q_rad: start,
        parallel_render: false,
        ..SimConfig::default()
    };
    let mut world = SimWorld::new(scene, model.clone(), sim)?;
    let camera = world.scene().camera.model;
    let est_cfg = SeagraspConfig {
        noise: NoiseModel::isotropic(4.0),
        object_model: ObjectModel::on_base_floor(),
        ..SeagraspConfig::default()
    };
    let mut est = SeagraspEstimator::new(&camera, est_cfg)?;
    let detector =
        ClassicalDetector::new(ClassicalConfig::default()).map_err(|e| anyhow::anyhow!("{e}"))?;
    let result: Result<GraspLog, Box<seagrasp_mission::grasp::GraspFailure>> = if args.faults {
        let faulty = FaultInjector::new(detector, FaultConfig::default(), seed)
            .map_err(|e| anyhow::anyhow!("{e}"))?;
        let mut p = VisionPerception::new(faulty, TrackerConfig::default(), false)?;
        run_grasp_mission(&mut world, &model, &cfg, &mut p, &mut est, NoObserver)
    } else {
        let mut p = VisionPerception::new(detector, TrackerConfig::default(), true)?;
        run_grasp_mission(&mut world, &model, &cfg, &mut p, &mut est, NoObserver)
    };
    let (ok, error, log) = match result {
        Ok(log) => (true, None, log),
        Err(f) => (false, Some(f.error.to_string()), f.log),
    };
    // Ground truth (the papers' motion capture): the object's centre at the start, in the base
    // frame; the camera poses of the samples come from the encoders (errors ≈ 0.5 mrad).
    let gt = world.ground_truth();
    let obj = &world.scene().objects[0];
    let centre_obj = {
        let b = obj.mesh.aabb();
        nalgebra::Point3::from((b.min.coords + b.max.coords) / 2.0)
    };
    let start_pose = nalgebra::Isometry3::new(
        nalgebra::Vector3::new(x, y, 0.0),
        nalgebra::Vector3::z() * yaw,
    );
    let p_true = gt.world_from_base.inverse() * (start_pose * centre_obj);
    let distances = distance_series(&camera, &est_cfg, &log.samples, &p_true)
        .into_iter()
        .map(|(_, truth, paper, ours)| (truth, paper, ours))
        .collect();
    let referee = grasp.then(|| {
        let attempt = world.grasp_attempts().first();
        let check = attempt.and_then(|a| a.check.as_ref());
        Referee {
            target_error_m: log
                .grasp_target_base_m
                .map(|t| [t[0] - p_true.x, t[1] - p_true.y, t[2] - p_true.z]),
            yaw_error_rad: log.grasp_yaw_rad.map(|g| {
                let base_yaw = {
                    let r = gt.world_from_base.rotation * nalgebra::Vector3::x();
                    r.y.atan2(r.x)
                };
                axial_error_rad(g + base_yaw, yaw)
            }),
            in_reach: check.map(|c| c.in_reach),
            between_fingers: check.map(|c| c.between_fingers),
            misalignment_rad: check.map(|c| c.misalignment_rad),
            object_in_gripper_m: attempt.and_then(|a| a.object_in_gripper_m),
            held: attempt.is_some_and(|a| a.held),
        }
    });
    let footprint = est.estimate().ok().and_then(|e| e.footprint).map(|f| {
        let axis = gt.world_from_base.rotation * f.long_axis_base;
        FootprintRecord {
            length_m: f.length_m.value,
            width_m: f.width_m.value,
            length_error_m: f.length_m.value - length,
            heading_error_rad: axial_error_rad(axis.y.atan2(axis.x), yaw),
        }
    });
    let moved = {
        let p = obj.pose.translation.vector;
        ((p.x - x).powi(2) + (p.y - y).powi(2)).sqrt()
    };
    let class = match obj.class {
        ObjectClass::Fish => "fish",
        ObjectClass::FishSkeleton => "fish_skeleton",
        ObjectClass::Other => "other",
    };
    Ok(TrialRecord {
        trial: k,
        class,
        length_m: length,
        turbidity,
        ok,
        success: grasp && ok && log.closed_at_rad.is_some_and(|g| g > 0.05) && moved > 0.15,
        error,
        samples: log.samples.len(),
        sample_rows: log
            .samples
            .iter()
            .map(|s| {
                let t = s.base_from_camera.translation.vector;
                let q = s.base_from_camera.rotation;
                let b = s.box_px;
                [
                    s.t_s, t.x, t.y, t.z, q.w, q.i, q.j, q.k, b.u_px, b.v_px, b.w_px, b.h_px,
                ]
            })
            .collect(),
        distances_m: distances,
        sim_time_s: log.telemetry.last().map_or(0.0, |t| t.t_s),
        frames: log.frames_captured,
        referee,
        footprint,
    })
}

/// After each sample from the second on: (time, true distance along the latest sample's
/// optical axis to `p_true` (base frame), the paper's estimate, seagrasp's estimate) — both
/// estimators on the same sample prefixes.
pub fn distance_series(
    camera: &seagrasp_geometry::CameraModel,
    est_cfg: &SeagraspConfig,
    samples: &[seagrasp_ranging::Sample],
    p_true: &nalgebra::Point3<f64>,
) -> Vec<(f64, f64, Option<f64>, Option<f64>)> {
    (2..=samples.len())
        .map(|n| {
            let s = &samples[..n];
            let last = &s[n - 1];
            let axis = last.base_from_camera.rotation * nalgebra::Vector3::x();
            let truth = (p_true.coords - last.base_from_camera.translation.vector).dot(&axis);
            let paper = paper_estimate(camera, &PaperConfig::default(), s)
                .ok()
                .map(|e| e.distance_m);
            let ours = seagrasp_estimate(camera, est_cfg, s)
                .ok()
                .map(|e| e.distance_m.value);
            (last.t_s, truth, paper, ours)
        })
        .collect()
}
