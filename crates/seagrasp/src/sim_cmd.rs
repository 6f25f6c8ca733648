//! `seagrasp sim …`

use crate::{load_arm, parse_list, NumList};
use anyhow::{Context, Result};
use clap::{Args, Subcommand};
use seagrasp_sim::scene::BUILTIN_SCENES;
use seagrasp_sim::{Scene, SimConfig, SimWorld};
use serde_json::json;
use std::path::PathBuf;
use std::sync::Arc;

#[derive(Debug, Subcommand)]
pub enum SimCommand {
    /// List the built-in scenes.
    Scenes {
        /// Machine-readable output.
        #[arg(long)]
        json: bool,
    },
    /// Render what the end-effector camera sees at a joint configuration.
    Render(RenderArgs),
    /// Generate the simulated calibration data sets (chessboard views, hand-eye marker sets for
    /// a fixed and a pan-tilt camera) with their truth, for `seagrasp calibrate`.
    CalibrationData(crate::calib_cmd::CalibrationDataArgs),
}

#[derive(Debug, Args)]
pub struct RenderArgs {
    /// A built-in scene name (see `seagrasp sim scenes`) or a TOML scene file.
    #[arg(long, default_value = "pool-fish")]
    scene: String,
    /// Arm: the preset `seaarm2` or a TOML file.
    #[arg(long, default_value = "seaarm2")]
    arm: String,
    /// Joint angles q1,q2,…, radians (default: the base position 0,1.35,-1.85,0).
    #[arg(long, value_parser = parse_list, allow_hyphen_values = true)]
    q: Option<NumList>,
    /// Gripper opening, radians.
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    gripper: f64,
    /// Output PNG.
    #[arg(long, default_value = "frame.png")]
    out: PathBuf,
    /// Noise seed.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Machine-readable output.
    #[arg(long)]
    json: bool,
}

pub fn run(cmd: SimCommand) -> Result<()> {
    match cmd {
        SimCommand::Scenes { json } => {
            if json {
                let list: Vec<_> = BUILTIN_SCENES
                    .iter()
                    .map(|(n, d)| json!({"name": n, "description": d}))
                    .collect();
                println!("{}", json!({ "scenes": list }));
            } else {
                for (n, d) in BUILTIN_SCENES {
                    println!("{n:<14} {d}");
                }
            }
            Ok(())
        }
        SimCommand::Render(a) => render(&a),
        SimCommand::CalibrationData(a) => crate::calib_cmd::run_calibration_data(a),
    }
}

fn render(a: &RenderArgs) -> Result<()> {
    let scene = Scene::load(&a.scene)?;
    let model = Arc::new(load_arm(&a.arm)?);
    let q: Vec<f64> = match &a.q {
        Some(l) => l.0.clone(),
        None => seagrasp_mission::SearchConfig::default().base_q_rad,
    };
    if q.len() != model.dof() {
        anyhow::bail!(
            "--q has {} values but arm '{}' has {} joints",
            q.len(),
            model.name,
            model.dof()
        );
    }
    if !model.within_limits(&q) {
        anyhow::bail!(
            "--q {q:?} is outside the joint limits of '{}' (see `seagrasp arm show`)",
            model.name
        );
    }
    let config = SimConfig {
        seed: a.seed,
        initial_q_rad: q.clone(),
        initial_gripper_rad: a.gripper,
        ..SimConfig::default()
    };
    let mut world = SimWorld::new(scene, model, config)?;
    let start = std::time::Instant::now();
    let img = world.render_now();
    let render_ms = start.elapsed().as_secs_f64() * 1e3;
    img.save(&a.out)
        .with_context(|| format!("writing {}", a.out.display()))?;
    let pose = world.world_from_optical();
    let t = pose.translation.vector;
    if a.json {
        println!(
            "{}",
            json!({
                "scene": world.scene().name,
                "out": a.out.display().to_string(),
                "width_px": img.width(),
                "height_px": img.height(),
                "q_rad": q,
                "camera_position_m": [t.x, t.y, t.z],
                "render_ms": render_ms,
            })
        );
    } else {
        println!(
            "wrote {} ({}×{}, scene '{}', camera at [{:.3}, {:.3}, {:.3}] m, {:.1} ms)",
            a.out.display(),
            img.width(),
            img.height(),
            world.scene().name,
            t.x,
            t.y,
            t.z,
            render_ms
        );
    }
    Ok(())
}
