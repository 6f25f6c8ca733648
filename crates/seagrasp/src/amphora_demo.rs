//! `seagrasp demo --mission amphora`: one amphora trial (paper 2 §5.3) with its records: the
//! MCAP log (`seagrasp_record::UvmsRecorder`: `/tf` with the navigated and the true vehicle, the
//! scanner's points, the amphora's estimated and true poses, thrusts, task errors, phases),
//! the plots of the vehicle's pose, the task errors and the thrusts, Fig. 15's six snapshots and
//! `report.json`.

use crate::output::{emit, Report};
use crate::uvms_plot::{
    plot_fig15, plot_task_errors, plot_thrusts, plot_vehicle_pose, Fig15Snapshot, UvmsSeries,
};
use anyhow::{Context, Result};
use nalgebra::{Isometry3, Point3};
use seagrasp_experiments::amphora::{
    build_trial, hull, referee, setups, AmphoraExperiment, Refereed, TrialResult,
};
use seagrasp_geometry::Pose;
use seagrasp_mission::amphora::{
    run_amphora_mission, AmphoraObserver, ObjectEstimate, Phase, UvmsTick,
};
use seagrasp_record::{LogLevel, TaskErrorsRecord, UvmsRecorder};
use serde::Serialize;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Everything the mission reported, kept for the records.
#[derive(Default)]
struct Keep {
    ticks: Vec<UvmsTick>,
    scans: Vec<(f64, Vec<[f64; 3]>)>,
    estimates: Vec<(f64, Pose)>,
    phases: Vec<(String, f64)>,
}

impl AmphoraObserver for Keep {
    fn tick(&mut self, tick: &UvmsTick) {
        self.ticks.push(tick.clone());
    }
    fn scan(&mut self, t_s: f64, points: &[Point3<f64>]) {
        self.scans
            .push((t_s, points.iter().map(|p| [p.x, p.y, p.z]).collect()));
    }
    fn estimate(&mut self, e: &ObjectEstimate) {
        self.estimates.push((e.t_s, e.pose));
    }
    fn phase(&mut self, t_s: f64, phase: Phase) {
        self.phases.push((phase.name().to_string(), t_s));
    }
}

/// The demo's report.
#[derive(Debug, Serialize)]
struct AmphoraDemoReport {
    trial: TrialResult,
    mcap: PathBuf,
    plots: Vec<PathBuf>,
}

impl Report for AmphoraDemoReport {
    fn write_text(&self, out: &mut String) -> std::fmt::Result {
        let t = &self.trial;
        writeln!(
            out,
            "amphora demo (seed {}): {} after {:.1} s simulated",
            t.setup.seed,
            t.failure.as_deref().unwrap_or("grasped and surfaced"),
            t.sim_s
        )?;
        if let (Some(a), Some(b)) = (t.localization_world_mm, t.localization_mm) {
            writeln!(
                out,
                "  amphora localisation: {a:.1} mm in the tank frame, {b:.1} mm relative to the vehicle"
            )?;
        }
        writeln!(out, "  log: {}", self.mcap.display())?;
        for p in &self.plots {
            writeln!(out, "  plot: {}", p.display())?;
        }
        Ok(())
    }
}

fn rpy6(p: &Pose) -> [f64; 6] {
    let (r, pi, y) = p.rotation.euler_angles();
    let t = p.translation.vector;
    [t.x, t.y, t.z, r, pi, y]
}

fn nav_pose(t: &UvmsTick) -> Pose {
    let p = t.nav_pose;
    Isometry3::from_parts(
        nalgebra::Translation3::new(p[0], p[1], p[2]),
        nalgebra::UnitQuaternion::from_euler_angles(p[3], p[4], p[5]),
    )
}

/// Runs the amphora demo into `out` with `seed`.
pub fn run_demo(
    out: &Path,
    seed: u64,
    json: bool,
    profile: seagrasp_record::LogProfile,
) -> Result<()> {
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let exp = AmphoraExperiment {
        trials: 1,
        seed,
        ..AmphoraExperiment::default()
    };
    let setup = setups(&exp).into_iter().next().context("no trial drawn")?;
    let rig = build_trial(&setup)?;
    let (mut world, mission, amphora) = (rig.world, rig.mission, rig.amphora);
    let arm = mission.arm.clone();
    let mount = mission.vehicle_from_arm_base;
    let scanner_mount = seagrasp_hal::LaserScannerSource::mount(&world);
    let amphora_start = world.object_pose_ned(amphora);
    let mut keep = Keep::default();
    let mut refereed = Refereed {
        world: &mut world,
        truth: Vec::new(),
    };
    // The MCAP is written after the run from what was kept, in time order; a failure of the
    // mission is reported, the records of what was done are still written.
    let run = run_amphora_mission(&mut refereed, &mission, &mut keep);
    let truth = std::mem::take(&mut refereed.truth);
    let outcome = run?;
    let trial = referee(&setup, &world, amphora, &truth, &outcome);
    let truth_at = |t: f64| {
        truth
            .iter()
            .min_by(|a, b| (a.0 - t).abs().total_cmp(&(b.0 - t).abs()))
    };
    // The amphora's truth: still until the claw closed, then carried by the claw.
    let carried = outcome
        .close_s
        .zip(amphora_start)
        .and_then(|(tc, a)| truth_at(tc).map(|(_, _, claw)| (tc, claw.inverse() * a)));
    let amphora_truth = |t: f64| -> Option<Pose> {
        match carried {
            Some((tc, claw_from_obj)) if t > tc && world.held_object().is_some() => {
                truth_at(t).map(|(_, _, claw)| claw * claw_from_obj)
            }
            _ => amphora_start,
        }
    };
    let frames = |q: &[f64]| -> Vec<Isometry3<f64>> {
        let mut data = seagrasp_arm::ArmData::new(&arm);
        if seagrasp_arm::forward_kinematics(&arm, &mut data, q, 0.0).is_err() {
            return Vec::new();
        }
        data.frames().to_vec()
    };

    // MCAP.
    let mcap_path = out.join("run.mcap");
    let mut rec = UvmsRecorder::create_with_profile(&mcap_path, profile)?;
    let mesh = seagrasp_sim::TriMesh::amphora();
    let positions: Vec<[f64; 3]> = mesh.positions.iter().map(|p| [p.x, p.y, p.z]).collect();
    rec.set_object_mesh(&positions, &mesh.triangles)?;
    let h = hull();
    rec.set_hull(
        [
            2.0 * h.half_extents_m.x,
            2.0 * h.half_extents_m.y,
            2.0 * h.half_extents_m.z,
        ],
        [h.centre_m.x, h.centre_m.y, h.centre_m.z],
    );
    enum Event<'a> {
        Tick(&'a UvmsTick),
        Scan(&'a [[f64; 3]]),
        Estimate(&'a Pose),
        Phase(&'a str),
    }
    let mut events: Vec<(f64, Event<'_>)> = Vec::new();
    events.extend(keep.ticks.iter().map(|t| (t.t_s, Event::Tick(t))));
    events.extend(keep.scans.iter().map(|(t, p)| (*t, Event::Scan(p))));
    events.extend(keep.estimates.iter().map(|(t, p)| (*t, Event::Estimate(p))));
    events.extend(keep.phases.iter().map(|(n, t)| (*t, Event::Phase(n))));
    events.sort_by(|a, b| a.0.total_cmp(&b.0));
    for (t, e) in &events {
        match e {
            Event::Tick(k) => {
                if k.q_rad.is_empty() {
                    continue;
                }
                let truth_v = truth_at(*t).map(|x| x.1);
                rec.vehicle(
                    *t,
                    &nav_pose(k),
                    truth_v.as_ref(),
                    &mount,
                    &frames(&k.q_rad),
                    &scanner_mount,
                )?;
                rec.thrusts(*t, &k.thrust_n, &k.wrench)?;
                rec.tasks(&TaskErrorsRecord {
                    t_s: *t,
                    phase: k.phase.name().to_string(),
                    claw_error_m: k.claw_error_m,
                    claw_error_rad: k.claw_error_rad,
                    yaw_error_rad: k.yaw_error_rad,
                    posture_error_rad: k.posture_error_rad,
                    active_limits: Vec::new(),
                })?;
            }
            Event::Scan(p) => rec.points(*t, p, None)?,
            Event::Estimate(p) => rec.object(*t, Some(p), amphora_truth(*t).as_ref())?,
            Event::Phase(n) => rec.log(*t, LogLevel::Info, &format!("phase {n}"))?,
        }
    }
    let mcap = rec.finish()?;

    // Plots.
    let ticks: Vec<&UvmsTick> = keep.ticks.iter().filter(|t| !t.q_rad.is_empty()).collect();
    let series = UvmsSeries {
        t_s: ticks.iter().map(|t| t.t_s).collect(),
        nav_pose: ticks.iter().map(|t| t.nav_pose).collect(),
        true_pose: ticks
            .iter()
            .map(|t| truth_at(t.t_s).map_or([f64::NAN; 6], |x| rpy6(&x.1)))
            .collect(),
        thrust_n: ticks.iter().map(|t| t.thrust_n.clone()).collect(),
        claw_error_m: ticks.iter().map(|t| t.claw_error_m).collect(),
        claw_error_rad: ticks.iter().map(|t| t.claw_error_rad).collect(),
        yaw_error_rad: ticks.iter().map(|t| t.yaw_error_rad).collect(),
        posture_error_rad: ticks.iter().map(|t| t.posture_error_rad).collect(),
        phases: keep.phases.clone(),
    };
    let mut plots = Vec::new();
    for (name, f) in [
        (
            "vehicle_pose.png",
            plot_vehicle_pose as fn(&Path, &UvmsSeries) -> Result<()>,
        ),
        ("task_errors.png", plot_task_errors),
        ("thrusts.png", plot_thrusts),
    ] {
        let p = out.join(name);
        f(&p, &series)?;
        plots.push(p);
    }
    // Fig. 15: the first registration and the start of each later phase.
    let mut moments: Vec<(String, f64)> = Vec::new();
    if let Some((t, _)) = keep.estimates.first() {
        moments.push(("first registration".into(), *t));
    }
    for (n, t) in &keep.phases {
        if ["approach", "pre-grasp", "grasp", "close", "surface"].contains(&n.as_str()) {
            moments.push((n.clone(), *t + 0.5));
        }
    }
    let model: Vec<Point3<f64>> = mesh.positions.iter().step_by(3).copied().collect();
    let place = |pose: &Pose| -> Vec<[f64; 3]> {
        model
            .iter()
            .map(|p| {
                let q = pose * p;
                [q.x, q.y, q.z]
            })
            .collect()
    };
    let snaps: Vec<Fig15Snapshot> = moments
        .iter()
        .take(6)
        .filter_map(|(label, t)| {
            let tick = ticks
                .iter()
                .min_by(|a, b| (a.t_s - t).abs().total_cmp(&(b.t_s - t).abs()))?;
            let v = nav_pose(tick);
            let cloud: Vec<[f64; 3]> = keep
                .scans
                .iter()
                .filter(|(ts, _)| *ts <= *t && *ts > t - 3.0)
                .flat_map(|(_, p)| p.iter().copied())
                .collect();
            let est = keep.estimates.iter().rev().find(|(te, _)| te <= t);
            let base = v * mount;
            let arm_points = frames(&tick.q_rad)
                .iter()
                .map(|f| {
                    let p = base * (f * Point3::origin());
                    [p.x, p.y, p.z]
                })
                .collect();
            Some(Fig15Snapshot {
                t_s: *t,
                label: label.clone(),
                cloud,
                model_estimate: est.map(|(_, p)| place(p)).unwrap_or_default(),
                model_truth: amphora_truth(*t).map(|p| place(&p)).unwrap_or_default(),
                vehicle: v,
                hull_half_extents_m: [h.half_extents_m.x, h.half_extents_m.y, h.half_extents_m.z],
                arm_points,
            })
        })
        .collect();
    if !snaps.is_empty() {
        let p = out.join("fig15.png");
        plot_fig15(&p, &snaps)?;
        plots.push(p);
    }
    let report = AmphoraDemoReport { trial, mcap, plots };
    let path = out.join("report.json");
    std::fs::write(&path, serde_json::to_string_pretty(&report)?)
        .with_context(|| format!("writing {}", path.display()))?;
    emit(&report, json)
}
