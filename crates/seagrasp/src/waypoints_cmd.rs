//! `seagrasp experiment waypoints`: paper 2, §5.2 — the 8-DoF gantry + arm cycling three
//! way-points among obstacles the laser scanner (or the depth sensor) discovers while it moves
//! (replanning as in Fig. 14), collisions judged against the true shapes. Writes a Fig. 13-like plot and the map.

use anyhow::{anyhow, bail, Result};
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use plotters::prelude::*;
use seagrasp_experiments::waypoints::{
    gantry_arm, run_waypoints, waypoints, LegRecord, SensorKind, WaypointsRun,
};
use seagrasp_map::render::render_top_view;
use serde_json::json;
use std::path::{Path, PathBuf};

#[derive(Debug, Args)]
pub struct WaypointsArgs {
    /// Number of cycles WP1 → WP2 → WP3 → WP1.
    #[arg(long, default_value_t = 20)]
    cycles: usize,
    /// Seed of the planner and the shortcutter.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// What fills the map: `laser` (paper 2's scanner on the pan-tilt head: rendered stripe
    /// frames, extracted peaks, cone triangulation) or `depth` (rays against the true meshes).
    #[arg(long, value_enum, default_value_t = Sensor::Laser)]
    sensor: Sensor,
    /// Directory for the plot (ee.png), the map (map.bt) and its top view (map.png).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Machine-readable output.
    #[arg(long)]
    json: bool,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum Sensor {
    Laser,
    Depth,
}

fn stats(mut v: Vec<f64>) -> serde_json::Value {
    if v.is_empty() {
        return json!(null);
    }
    v.sort_by(f64::total_cmp);
    let n = v.len();
    let median = if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    };
    json!({"median": median, "max": v[n - 1], "min": v[0], "mean": v.iter().sum::<f64>() / n as f64})
}

pub fn run(a: WaypointsArgs) -> Result<()> {
    if a.cycles == 0 {
        bail!("--cycles must be at least 1");
    }
    let bar = if a.json {
        ProgressBar::hidden()
    } else {
        ProgressBar::new(3 * a.cycles as u64).with_style(
            ProgressStyle::with_template("{bar:40} {pos}/{len} legs {msg}")
                .map_err(|e| anyhow!("progress style: {e}"))?,
        )
    };
    let kind = match a.sensor {
        Sensor::Laser => SensorKind::Laser,
        Sensor::Depth => SensorKind::Depth,
    };
    let wall = std::time::Instant::now();
    let WaypointsRun {
        legs,
        map,
        sensor: scans,
    } = run_waypoints(a.cycles, a.seed, kind, |leg| {
        bar.set_message(format!(
            "cycle {} → WP{}: {} replans",
            leg.cycle + 1,
            leg.to + 1,
            leg.replans
        ));
        bar.inc(1);
    })?;
    bar.finish_and_clear();
    let reached = legs.iter().filter(|l| l.reached).count();
    let replans: usize = legs.iter().map(|l| l.replans).sum();
    let collisions: usize = legs.iter().map(|l| l.collisions.len()).sum();
    let plan_ms: Vec<f64> = legs
        .iter()
        .flat_map(|l| l.plans.iter().map(|p| p.plan_ms))
        .collect();
    let arm_rad: Vec<f64> = legs.iter().map(|l| l.arm_path_rad).collect();
    let gantry_m: Vec<f64> = legs.iter().map(|l| l.gantry_path_m).collect();
    let failure = legs.iter().find_map(|l| l.failure.clone());
    let cycles_done = legs.iter().filter(|l| l.to == 0 && l.reached).count();
    let collided_with: Vec<&str> = legs
        .iter()
        .flat_map(|l| l.collisions.iter().map(|c| c.1))
        .collect();
    if let Some(dir) = &a.out {
        std::fs::create_dir_all(dir).map_err(|e| anyhow!("creating {}: {e}", dir.display()))?;
        plot_ee(&dir.join("ee.png"), &legs)?;
        map.write_bt_file(&dir.join("map.bt"))?;
        let v = render_top_view(&map, 0.02)?;
        let png = dir.join("map.png");
        v.image
            .save(&png)
            .map_err(|e| anyhow!("writing {}: {e}", png.display()))?;
    }
    let out = json!({
        "cycles": cycles_done,
        "cycles_requested": a.cycles,
        "legs": legs.len(),
        "legs_reached": reached,
        "replans": replans,
        "collisions": collisions,
        "collided_with": collided_with,
        "plans": plan_ms.len(),
        "plan_ms": stats(plan_ms),
        "path_length_rad": stats(arm_rad),
        "gantry_path_m": stats(gantry_m),
        "map_leaves": map.num_leaf_nodes(),
        "sensor": match a.sensor { Sensor::Laser => "laser", Sensor::Depth => "depth" },
        "scans": scans.scans,
        "points_per_scan": scans.points as f64 / scans.scans.max(1) as f64,
        "scan_ms": {
            "mean": 1e3 * scans.wall_s / scans.scans.max(1) as f64,
            "max": 1e3 * scans.max_scan_s,
        },
        "scan_s_total": scans.wall_s,
        "wall_s": wall.elapsed().as_secs_f64(),
        "failure": failure,
        "seed": a.seed,
    });
    if a.json {
        println!("{out}");
    } else {
        println!(
            "{} of {} cycles, {} legs reached, {} replans, {} colliding states (true geometry)",
            cycles_done, a.cycles, reached, replans, collisions
        );
        println!("plan ms: {}", out["plan_ms"]);
        println!(
            "{} scans ({}), {:.0} points per scan, {:.1} ms per scan, {:.1} s in all",
            scans.scans,
            out["sensor"],
            out["points_per_scan"],
            out["scan_ms"]["mean"],
            out["wall_s"]
        );
        println!("arm path per leg, rad: {}", out["path_length_rad"]);
        println!("gantry path per leg, m: {}", out["gantry_path_m"]);
        if let Some(f) = failure {
            println!("stopped: {f}");
        }
    }
    Ok(())
}

/// End-effector position over time with the way-points marked (paper 2, Fig. 13).
fn plot_ee(path: &Path, legs: &[LegRecord]) -> Result<()> {
    crate::plot::register_font();
    let err = |e: &dyn std::fmt::Display| anyhow!("plot {}: {e}", path.display());
    let robot = gantry_arm();
    let mut data = robot.data();
    let wp_pos: Vec<[f64; 3]> = waypoints()
        .iter()
        .map(|w| {
            robot
                .frame_pose(&mut data, w, robot.arm.max_frame())
                .map(|p| [p.translation.x, p.translation.y, p.translation.z])
        })
        .collect::<Result<_, _>>()?;
    let track: Vec<[f64; 4]> = legs
        .iter()
        .flat_map(|l| l.ee_track.iter().copied())
        .collect();
    let t_end = track.last().map_or(1.0, |p| p[0]).max(1e-3);
    let root = BitMapBackend::new(path, (1200, 760)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(&e))?;
    let areas = root.split_evenly((3, 1));
    for (i, (area, axis)) in areas.iter().zip(["x", "y", "z"]).enumerate() {
        let (lo, hi) = track.iter().fold((f64::MAX, f64::MIN), |(l, h), p| {
            (l.min(p[i + 1]), h.max(p[i + 1]))
        });
        let pad = ((hi - lo) * 0.1).max(0.05);
        let mut chart = ChartBuilder::on(area)
            .margin(8)
            .x_label_area_size(30)
            .y_label_area_size(60)
            .build_cartesian_2d(0.0..t_end, (lo - pad)..(hi + pad))
            .map_err(|e| err(&e))?;
        chart
            .configure_mesh()
            .x_desc("t [s]")
            .y_desc(format!("end effector {axis} [m]"))
            .draw()
            .map_err(|e| err(&e))?;
        chart
            .draw_series(LineSeries::new(
                track.iter().map(|p| (p[0], p[i + 1])),
                BLUE.stroke_width(2),
            ))
            .map_err(|e| err(&e))?;
        // Way-points: a black star where each leg ended at its way-point.
        let marks: Vec<(f64, f64)> = legs
            .iter()
            .filter(|l| l.reached)
            .filter_map(|l| l.ee_track.last().map(|p| (p[0], wp_pos[l.to][i])))
            .collect();
        chart
            .draw_series(
                marks
                    .iter()
                    .map(|&(t, v)| Cross::new((t, v), 6, BLACK.stroke_width(2))),
            )
            .map_err(|e| err(&e))?;
    }
    root.present().map_err(|e| err(&e))?;
    Ok(())
}
