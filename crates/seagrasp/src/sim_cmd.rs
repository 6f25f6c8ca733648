//! `seagrasp sim …`: the built-in scenes and single rendered camera frames.

use crate::args::sim::{RenderArgs, SimCommand};
use crate::load_arm;
use crate::output::{emit, Report};
use anyhow::{Context, Result};
use seagrasp_sim::scene::BUILTIN_SCENES;
use seagrasp_sim::{Scene, SimConfig, SimWorld};
use serde::Serialize;
use std::fmt::Write;
use std::sync::Arc;

/// Runs `seagrasp sim …`.
pub fn run(cmd: SimCommand) -> Result<()> {
    match cmd {
        SimCommand::Scenes { json } => emit(&scenes(), json),
        SimCommand::Render(a) => emit(&render(&a)?, a.json),
        SimCommand::CalibrationData(a) => crate::calib_cmd::run_calibration_data(a),
    }
}

/// One built-in scene.
#[derive(Debug, Serialize)]
struct SceneEntry {
    name: &'static str,
    description: &'static str,
}

/// `sim scenes`: the built-in scenes.
#[derive(Debug, Serialize)]
pub struct ScenesReport {
    scenes: Vec<SceneEntry>,
}

impl Report for ScenesReport {
    fn write_text(&self, out: &mut String) -> std::fmt::Result {
        for s in &self.scenes {
            writeln!(out, "{:<14} {}", s.name, s.description)?;
        }
        Ok(())
    }
}

fn scenes() -> ScenesReport {
    ScenesReport {
        scenes: BUILTIN_SCENES
            .iter()
            .map(|&(name, description)| SceneEntry { name, description })
            .collect(),
    }
}

/// `sim render`: the frame written and where the camera was.
#[derive(Debug, Serialize)]
pub struct RenderReport {
    scene: String,
    out: String,
    width_px: u32,
    height_px: u32,
    q_rad: Vec<f64>,
    camera_position_m: [f64; 3],
    render_ms: f64,
}

impl Report for RenderReport {
    fn write_text(&self, out: &mut String) -> std::fmt::Result {
        let t = self.camera_position_m;
        writeln!(
            out,
            "wrote {} ({}×{}, scene '{}', camera at [{:.3}, {:.3}, {:.3}] m, {:.1} ms)",
            self.out, self.width_px, self.height_px, self.scene, t[0], t[1], t[2], self.render_ms
        )
    }
}

fn render(a: &RenderArgs) -> Result<RenderReport> {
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
    let t = world.world_from_optical().translation.vector;
    Ok(RenderReport {
        scene: world.scene().name.clone(),
        out: a.out.display().to_string(),
        width_px: img.width(),
        height_px: img.height(),
        q_rad: q,
        camera_position_m: [t.x, t.y, t.z],
        render_ms,
    })
}
