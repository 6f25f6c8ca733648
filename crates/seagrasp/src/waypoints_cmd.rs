//! `seagrasp experiment waypoints`: paper 2, §5.2 — the 8-DoF gantry + arm cycling three
//! way-points among obstacles the laser scanner (or the depth sensor) discovers while it moves
//! (replanning as in Fig. 14), collisions judged against the true shapes. Writes a Fig. 13-like
//! plot and the map. The run is [`seagrasp_experiments::waypoints`], its summary
//! [`seagrasp_experiments::waypoints_summary`].

use crate::args::waypoints::{Sensor, WaypointsArgs};
use crate::output::{emit, Report};
use anyhow::{anyhow, bail, Result};
use indicatif::{ProgressBar, ProgressStyle};
use plotters::prelude::*;
use seagrasp_experiments::waypoints::{
    gantry_arm, run_waypoints, waypoints, LegRecord, SensorKind,
};
use seagrasp_experiments::waypoints_summary::WaypointsSummary;
use seagrasp_map::render::render_top_view;
use serde::Serialize;
use std::fmt::Write;
use std::path::Path;

/// `experiment waypoints`: the run's summary.
#[derive(Debug, Serialize)]
#[serde(transparent)]
pub struct WaypointsReport(WaypointsSummary);

impl Report for WaypointsReport {
    fn write_text(&self, out: &mut String) -> std::fmt::Result {
        let s = &self.0;
        // The text shows some fields as their JSON.
        let j = serde_json::to_value(s).map_err(|_| std::fmt::Error)?;
        writeln!(
            out,
            "{} of {} cycles, {} legs reached, {} replans, {} colliding states (true geometry)",
            s.cycles, s.cycles_requested, s.legs_reached, s.replans, s.collisions
        )?;
        writeln!(out, "plan ms: {}", j["plan_ms"])?;
        writeln!(
            out,
            "{} scans ({}), {:.0} points per scan, {:.1} ms per scan, {:.1} s in all",
            s.scans, j["sensor"], j["points_per_scan"], j["scan_ms"]["mean"], j["wall_s"]
        )?;
        writeln!(out, "arm path per leg, rad: {}", j["path_length_rad"])?;
        writeln!(out, "gantry path per leg, m: {}", j["gantry_path_m"])?;
        if let Some(f) = &s.failure {
            writeln!(out, "stopped: {f}")?;
        }
        Ok(())
    }
}

/// Runs `experiment waypoints`.
pub fn run(a: WaypointsArgs) -> Result<()> {
    emit(&waypoints_run(&a)?, a.json)
}

fn waypoints_run(a: &WaypointsArgs) -> Result<WaypointsReport> {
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
    let run = run_waypoints(a.cycles, a.seed, kind, |leg| {
        bar.set_message(format!(
            "cycle {} → WP{}: {} replans",
            leg.cycle + 1,
            leg.to + 1,
            leg.replans
        ));
        bar.inc(1);
    })?;
    bar.finish_and_clear();
    if let Some(dir) = &a.out {
        std::fs::create_dir_all(dir).map_err(|e| anyhow!("creating {}: {e}", dir.display()))?;
        plot_ee(&dir.join("ee.png"), &run.legs)?;
        run.map.write_bt_file(&dir.join("map.bt"))?;
        let v = render_top_view(&run.map, 0.02)?;
        let png = dir.join("map.png");
        v.image
            .save(&png)
            .map_err(|e| anyhow!("writing {}: {e}", png.display()))?;
    }
    Ok(WaypointsReport(WaypointsSummary::of(
        &run,
        a.cycles,
        a.seed,
        kind,
        wall.elapsed().as_secs_f64(),
    )))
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
