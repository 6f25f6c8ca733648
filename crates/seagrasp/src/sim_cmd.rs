//! `seagrasp sim …`: the built-in scenes, single rendered camera frames, the vehicle under
//! a constant wrench and the YOLO data-set exporter.

use crate::args::sim::{DatasetArgs, DatasetFormat, RenderArgs, SimCommand, VehicleArgs};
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
        SimCommand::Vehicle(a) => emit(&vehicle(&a)?, a.json),
        SimCommand::Dataset(a) => emit(&dataset(&a)?, a.json),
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

/// Where the vehicle ended up.
#[derive(Debug, Serialize)]
pub struct VehiclePose {
    /// NED position of the body origin, m.
    position: [f64; 3],
    /// Roll, pitch, yaw (zyx), rad.
    rpy: [f64; 3],
}

/// `sim vehicle`: body velocity and pose after the run.
#[derive(Debug, Serialize)]
pub struct VehicleReport {
    /// `[u, v, w, p, q, r]`, m/s and rad/s, body frame.
    velocity: [f64; 6],
    pose: VehiclePose,
    #[serde(skip)]
    vehicle: String,
    #[serde(skip)]
    seconds: f64,
}

impl Report for VehicleReport {
    fn write_text(&self, out: &mut String) -> std::fmt::Result {
        let [u, v, w, p, q, r] = self.velocity;
        let [x, y, z] = self.pose.position;
        let [roll, pitch, yaw] = self.pose.rpy;
        writeln!(out, "{} after {} s:", self.vehicle, self.seconds)?;
        writeln!(
            out,
            "  velocity  u {u:.6} v {v:.6} w {w:.6} m/s   p {p:.6} q {q:.6} r {r:.6} rad/s"
        )?;
        writeln!(out, "  position  north {x:.6} east {y:.6} down {z:.6} m")?;
        writeln!(
            out,
            "  attitude  roll {roll:.6} pitch {pitch:.6} yaw {yaw:.6} rad"
        )
    }

    fn key_order(&self) -> crate::output::KeyOrder {
        crate::output::KeyOrder::Declared
    }
}

/// Longest `--seconds` accepted.
const MAX_VEHICLE_SECONDS: f64 = 3600.0;

fn vehicle(a: &VehicleArgs) -> Result<VehicleReport> {
    let w = &a.wrench.0;
    if w.len() != 6 {
        anyhow::bail!(
            "--wrench needs 6 values X,Y,Z,K,M,N (N, N·m), got {} ({})",
            w.len(),
            w.iter().map(f64::to_string).collect::<Vec<_>>().join(",")
        );
    }
    if !(a.seconds.is_finite() && (0.0..=MAX_VEHICLE_SECONDS).contains(&a.seconds)) {
        anyhow::bail!(
            "--seconds {} must be a number from 0 to {MAX_VEHICLE_SECONDS}",
            a.seconds
        );
    }
    let model = match &a.vehicle {
        Some(path) => seagrasp_vehicle::VehicleModel::from_toml_file(path)?,
        None => seagrasp_vehicle::VehicleModel::girona500(),
    };
    let name = model.name().to_owned();
    let mut sim = seagrasp_sim::SimVehicle::new(
        Arc::new(model),
        seagrasp_vehicle::VehicleState::default(),
        seagrasp_sim::SimVehicleConfig::default(),
    )?;
    let wrench = nalgebra::Vector6::from_column_slice(w);
    sim.step(a.seconds, &wrench)?;
    let s = sim.state();
    let nu = s.velocity_body;
    let p = s.position_ned_m;
    Ok(VehicleReport {
        velocity: [nu[0], nu[1], nu[2], nu[3], nu[4], nu[5]],
        pose: VehiclePose {
            position: [p.x, p.y, p.z],
            rpy: s.rpy(),
        },
        vehicle: name,
        seconds: a.seconds,
    })
}

/// `sim dataset`: what was written, and how fast.
#[derive(Debug, Serialize)]
pub struct DatasetReport {
    #[serde(flatten)]
    summary: seagrasp_experiments::dataset::DatasetSummary,
    seconds: f64,
    images_per_s: f64,
}

impl Report for DatasetReport {
    fn write_text(&self, out: &mut String) -> std::fmt::Result {
        let s = &self.summary;
        writeln!(
            out,
            "wrote {} images ({} train, {} val) to {} in {:.1} s ({:.1} images/s, {:.1} MB)",
            s.images,
            s.train,
            s.val,
            s.out.display(),
            self.seconds,
            self.images_per_s,
            s.bytes as f64 / 1e6
        )?;
        let names = seagrasp_experiments::dataset::CLASSES;
        let counts: Vec<String> = names
            .iter()
            .zip(&s.labels_per_class)
            .map(|(c, n)| format!("{n} {}", c.name()))
            .collect();
        writeln!(
            out,
            "labels: {}; {} images without an object",
            counts.join(", "),
            s.empty_images
        )?;
        writeln!(
            out,
            "train with: yolo detect train data={}/data.yaml",
            s.out.display()
        )
    }
}

fn dataset(a: &DatasetArgs) -> Result<DatasetReport> {
    use seagrasp_experiments::dataset::{write_dataset, DatasetConfig, ImageFormat};
    use seagrasp_experiments::ExperimentError;
    let scenes = a
        .scenes
        .iter()
        .map(|s| Scene::load(s).with_context(|| format!("--scenes {s}")))
        .collect::<Result<Vec<_>>>()?;
    let cfg = DatasetConfig {
        images: a.images,
        seed: a.seed,
        scenes,
        turbidity_max: a.turbidity_max,
        val_fraction: a.val_fraction,
        min_pixels: a.min_pixels,
        close_fraction: a.close_fraction,
        format: match a.format {
            DatasetFormat::Png => ImageFormat::Png,
            DatasetFormat::Jpeg => ImageFormat::Jpeg,
        },
    };
    let start = std::time::Instant::now();
    let summary = write_dataset(&cfg, &a.out).map_err(|e| match e {
        // Name the flag the user typed.
        ExperimentError::InvalidArgument {
            field,
            value,
            reason,
        } => anyhow::anyhow!("--{} {value}: {reason}", field.replace('_', "-")),
        e => anyhow::Error::new(e).context(format!("--out {}", a.out.display())),
    })?;
    let seconds = start.elapsed().as_secs_f64();
    Ok(DatasetReport {
        images_per_s: summary.images as f64 / seconds.max(1e-9),
        summary,
        seconds,
    })
}
