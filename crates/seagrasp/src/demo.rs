//! `seagrasp demo`: Base → Search on the simulated SeaArm-2, with frames, telemetry, a plot and
//! a report written to an output folder.

use crate::plot;
use anyhow::{Context, Result};
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use seagrasp_arm::ArmModel;
use seagrasp_mission::{run_base_and_search, FrameAction, MissionLog, SearchConfig};
use seagrasp_sim::{Scene, SimConfig, SimWorld};
use serde_json::json;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

#[derive(Debug, Args)]
pub struct DemoArgs {
    /// Output folder (created; existing files in it are overwritten).
    #[arg(long, default_value = "seagrasp-out/demo")]
    out: PathBuf,
    /// A built-in scene name or a TOML scene file.
    #[arg(long, default_value = "pool-fish")]
    scene: String,
    /// Seed of every random quantity (sensor noise, encoders).
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Write a camera frame to disk every this many simulated seconds (0 = every frame; the
    /// camera runs at 10 Hz).
    #[arg(long, default_value_t = 1.0)]
    frame_interval_s: f64,
    /// Machine-readable report on stdout.
    #[arg(long)]
    json: bool,
}

/// The configuration the arm starts in (away from the base, so mode 1 has work to do).
const START_Q: [f64; 4] = [0.3, 0.4, -0.6, 0.2];

pub fn run(a: DemoArgs) -> Result<()> {
    if !(a.frame_interval_s.is_finite() && a.frame_interval_s >= 0.0) {
        anyhow::bail!("--frame-interval-s must be ≥ 0, got {}", a.frame_interval_s);
    }
    let scene = Scene::load(&a.scene)?;
    let model = Arc::new(ArmModel::seaarm2());
    let frames_dir = a.out.join("frames");
    std::fs::create_dir_all(&frames_dir)
        .with_context(|| format!("creating output folder {}", frames_dir.display()))?;
    let config = SimConfig {
        seed: a.seed,
        initial_q_rad: START_Q.to_vec(),
        ..SimConfig::default()
    };
    let mut world = SimWorld::new(scene, model.clone(), config)?;
    let mission = SearchConfig::default();
    // Expected simulated duration, for the progress bar: the base move plus four half-sweeps.
    let expected_s = 4.0 + 4.0 * mission.search_half_angle_rad / mission.search_speed_rad_s;
    let bar = if a.json {
        ProgressBar::hidden()
    } else {
        ProgressBar::new((expected_s * 10.0) as u64)
    };
    bar.set_style(
        ProgressStyle::with_template("{spinner} {msg:>10} [{bar:40}] {pos}/{len} frames")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let wall = Instant::now();
    let mut next_write_s = 0.0;
    let mut written = 0u64;
    let frames_dir2 = frames_dir.clone();
    let result = run_base_and_search(&mut world, &model, &mission, |frame, mode| {
        bar.set_position(frame.sequence + 1);
        bar.set_message(mode.label());
        if frame.t_s + 1e-9 >= next_write_s {
            let path = frames_dir2.join(format!("frame_{:05}.png", frame.sequence));
            if let Err(e) = save_png_fast(&path, &frame.image) {
                return FrameAction::Stop(format!("writing {}: {e}", path.display()));
            }
            written += 1;
            next_write_s = frame.t_s + a.frame_interval_s;
        }
        FrameAction::Continue
    });
    let wall_s = wall.elapsed().as_secs_f64();
    bar.finish_and_clear();
    let (log, error) = match result {
        Ok(log) => (log, None),
        Err((e, log)) => (log, Some(e)),
    };
    // Whatever happened, write what was gathered.
    let sim_s = log.telemetry.last().map_or(0.0, |t| t.t_s);
    write_telemetry(&a.out.join("telemetry.csv"), &log)?;
    let joint_names: Vec<String> = model.joints.iter().map(|j| j.name.clone()).collect();
    plot::joint_velocities(&a.out.join("joint_velocities.png"), &log, &joint_names)?;
    let max_err = tracking_error(&log);
    let report = json!({
        "scene": world.scene().name,
        "seed": a.seed,
        "out": a.out.display().to_string(),
        "ok": error.is_none(),
        "error": error.as_ref().map(|e| e.to_string()),
        "sim_time_s": sim_s,
        "wall_time_s": wall_s,
        "realtime_factor": if wall_s > 0.0 { sim_s / wall_s } else { 0.0 },
        "frames_captured": log.frames_captured,
        "frames_written": written,
        "modes": log.modes,
        "final_q_rad": log.telemetry.last().map(|t| t.q_measured_rad.clone()),
        "max_velocity_tracking_error_rad_s": max_err,
        "files": {
            "frames": frames_dir.display().to_string(),
            "telemetry": a.out.join("telemetry.csv").display().to_string(),
            "plot": a.out.join("joint_velocities.png").display().to_string(),
            "report": a.out.join("report.json").display().to_string(),
        }
    });
    std::fs::write(
        a.out.join("report.json"),
        serde_json::to_string_pretty(&report)?,
    )
    .with_context(|| format!("writing {}", a.out.join("report.json").display()))?;
    if a.json {
        println!("{report}");
    } else {
        println!("seagrasp demo: Base → Search on '{}'", world.scene().name);
        for m in &log.modes {
            println!(
                "  {:<10} {:6.2} s → {:6.2} s",
                m.mode.label(),
                m.start_s,
                m.end_s
            );
        }
        println!(
            "  simulated {sim_s:.1} s in {wall_s:.2} s wall ({:.0}× real time), {} frames rendered, {written} written",
            if wall_s > 0.0 { sim_s / wall_s } else { 0.0 },
            log.frames_captured
        );
        println!("output: {}", a.out.display());
    }
    if let Some(e) = error {
        anyhow::bail!(
            "the mission stopped early: {e} (what it gathered is in {})",
            a.out.display()
        );
    }
    Ok(())
}

/// Writes a PNG with fast compression (3–4× quicker than the default level, ~20 % larger).
pub fn save_png_fast(path: &Path, img: &image::RgbImage) -> Result<()> {
    use image::codecs::png::{CompressionType, FilterType, PngEncoder};
    use image::ImageEncoder;
    let file = std::io::BufWriter::new(
        std::fs::File::create(path).with_context(|| format!("creating {}", path.display()))?,
    );
    PngEncoder::new_with_quality(file, CompressionType::Fast, FilterType::Sub)
        .write_image(
            img.as_raw(),
            img.width(),
            img.height(),
            image::ExtendedColorType::Rgb8,
        )
        .with_context(|| format!("writing {}", path.display()))?;
    Ok(())
}

fn write_telemetry(path: &Path, log: &MissionLog) -> Result<()> {
    let mut f = std::io::BufWriter::new(
        std::fs::File::create(path).with_context(|| format!("writing {}", path.display()))?,
    );
    let n = log.telemetry.first().map_or(0, |t| t.q_measured_rad.len());
    let mut header = vec!["t_s".to_string(), "mode".to_string()];
    for i in 1..=n {
        header.push(format!("q{i}_rad"));
    }
    for i in 1..=n {
        header.push(format!("q{i}dot_desired_rad_s"));
    }
    for i in 1..=n {
        header.push(format!("q{i}dot_measured_rad_s"));
    }
    writeln!(f, "{}", header.join(","))?;
    for t in &log.telemetry {
        let mut row = vec![
            format!("{:.4}", t.t_s),
            format!("{:?}", t.mode).to_lowercase(),
        ];
        row.extend(t.q_measured_rad.iter().map(|v| format!("{v:.6}")));
        row.extend(t.qdot_desired_rad_s.iter().map(|v| format!("{v:.6}")));
        row.extend(t.qdot_measured_rad_s.iter().map(|v| format!("{v:.6}")));
        writeln!(f, "{}", row.join(","))?;
    }
    f.flush()?;
    Ok(())
}

/// Largest |desired − measured| joint velocity over the run, per joint.
fn tracking_error(log: &MissionLog) -> Vec<f64> {
    let n = log
        .telemetry
        .first()
        .map_or(0, |t| t.qdot_desired_rad_s.len());
    (0..n)
        .map(|i| {
            log.telemetry
                .iter()
                .map(|t| (t.qdot_desired_rad_s[i] - t.qdot_measured_rad_s[i]).abs())
                .fold(0.0, f64::max)
        })
        .collect()
}
