//! `seagrasp demo`: the whole mission of paper 1 (Base → Search → Distance → Grasp → Retrieve)
//! on the simulated SeaArm-2, with frames (detections overlaid), telemetry, plots and a report
//! written to an output folder.

use crate::args::demo::DemoArgs;
use crate::output::{emit, Report};
use crate::plot;
use anyhow::{Context, Result};
use indicatif::{ProgressBar, ProgressStyle};
use seagrasp_arm::ArmData;
use seagrasp_arm::ArmModel;
use seagrasp_hal::{CameraSource, Frame};
use seagrasp_mission::grasp::{run_grasp_mission, GraspConfig, GraspLog, GraspObserver, Sighting};
use seagrasp_mission::perception::VisionPerception;
use seagrasp_mission::{FrameAction, Mode, Telemetry};
use seagrasp_ranging::{NoiseModel, ObjectModel, SeagraspConfig, SeagraspEstimator};
use seagrasp_ranging::{ObjectEstimate, Sample};
use seagrasp_record::{BoxAnnotation, EstimateRecord, McapRecorder};
use seagrasp_sim::{Scene, SimConfig, SimWorld};
use serde::Serialize;
use std::fmt::Write as _;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

/// A tracked object in the demo's report (the target, or one logged by the sweep with joint 1's
/// angle when it was most centred).
#[derive(Debug, Serialize)]
struct TrackRef {
    track_id: u64,
    label: String,
    #[serde(skip_serializing_if = "Option::is_none")]
    q1_rad: Option<f64>,
}

/// One distance estimate against the truth (Fig. 6a / 11).
#[derive(Debug, Serialize)]
struct DistanceReport {
    t_s: f64,
    #[serde(rename = "true")]
    truth: f64,
    paper: Option<f64>,
    seagrasp: Option<f64>,
}

/// The files the demo wrote.
#[derive(Debug, Serialize)]
struct DemoFiles {
    frames: String,
    telemetry: String,
    joint_velocities: String,
    end_effector: String,
    distance: String,
    report: String,
    mcap: String,
}

/// `demo`: what the mission did, how well it ranged, and where its records are.
#[derive(Debug, Serialize)]
pub struct DemoReport {
    scene: String,
    seed: u64,
    out: String,
    ok: bool,
    error: Option<String>,
    target: Option<TrackRef>,
    grasp_target_base_m: Option<[f64; 3]>,
    grasp_yaw_rad: Option<f64>,
    gripper_closed_at_rad: Option<f64>,
    held_at_end: Option<String>,
    grasped: bool,
    /// The simulator's referee: invalid commands and collisions (`seagrasp_sim::referee`).
    invalid_commands: usize,
    collisions: usize,
    referee: seagrasp_sim::RefereeReport,
    logged_objects: Vec<TrackRef>,
    samples: usize,
    distance_m: Vec<DistanceReport>,
    sim_time_s: f64,
    wall_time_s: f64,
    realtime_factor: f64,
    frames_captured: u64,
    frames_written: u64,
    modes: Vec<seagrasp_mission::ModeSpan>,
    final_q_rad: Option<Vec<f64>>,
    files: DemoFiles,
}

impl Report for DemoReport {
    fn write_text(&self, out: &mut String) -> std::fmt::Result {
        writeln!(
            out,
            "seagrasp demo: Base → Search → Distance → Grasp → Retrieve on '{}'",
            self.scene
        )?;
        for m in &self.modes {
            writeln!(
                out,
                "  {:<10} {:6.2} s → {:6.2} s",
                m.mode.label(),
                m.start_s,
                m.end_s
            )?;
        }
        if let Some(d) = self.distance_m.last() {
            let mm = |v: &Option<f64>| {
                v.map_or("—".into(), |x| format!("{:.1} mm", 1e3 * (x - d.truth)))
            };
            writeln!(
                out,
                "  last distance: true {:.3} m; error paper {}, seagrasp {}",
                d.truth,
                mm(&d.paper),
                mm(&d.seagrasp)
            )?;
        }
        writeln!(
            out,
            "  referee: {} invalid commands, {} collisions{}",
            self.invalid_commands,
            self.collisions,
            self.referee
                .collision_examples
                .first()
                .map_or(String::new(), |c| format!(
                    " (first: {} with {} at {:.2} s, {:.1} mm deep)",
                    c.link,
                    c.what,
                    c.t_s,
                    1e3 * c.depth_m
                ))
        )?;
        if let Some(e) = &self.error {
            writeln!(out, "  mission: {e}")?;
        }
        writeln!(
            out,
            "  simulated {:.1} s in {:.2} s wall ({:.1}× real time), {} frames rendered, {} written",
            self.sim_time_s,
            self.wall_time_s,
            self.realtime_factor,
            self.frames_captured,
            self.frames_written
        )?;
        writeln!(out, "output: {}", self.out)
    }
}

/// The configuration the arm starts in (away from the base, so mode 1 has work to do).
const START_Q: [f64; 4] = [0.3, 1.2, -1.4, 0.2];

/// Runs `seagrasp demo`.
pub fn run(a: DemoArgs) -> Result<()> {
    if a.mission == "amphora" {
        return crate::amphora_demo::run_demo(&a.out, a.seed, a.json, a.log_profile);
    }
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
    let camera = world.scene().camera.model;
    // Ground truth for scoring only: each object's centre at the start, world frame.
    let initial: Vec<(String, nalgebra::Point3<f64>)> = world
        .scene()
        .objects
        .iter()
        .map(|o| {
            let b = o.mesh.aabb();
            (
                o.name.clone(),
                o.pose * nalgebra::Point3::from((b.min.coords + b.max.coords) / 2.0),
            )
        })
        .collect();
    // The demo sweeps the whole preset interval and logs every object (Table IV, mode 2).
    let mission = GraspConfig {
        sweep_all: true,
        // The log and the frames show the grasp too.
        capture_when_blind: true,
        ..GraspConfig::default()
    };
    let est_cfg = SeagraspConfig {
        noise: NoiseModel::isotropic(4.0),
        object_model: ObjectModel::on_base_floor(),
        ..SeagraspConfig::default()
    };
    let mut estimator = SeagraspEstimator::new(&camera, est_cfg)?;
    let mut perception = VisionPerception::from_spec(&a.detector)?;
    let bar = if a.json {
        ProgressBar::hidden()
    } else {
        ProgressBar::new_spinner()
    };
    bar.set_style(
        ProgressStyle::with_template("{spinner} {msg}")
            .unwrap_or_else(|_| ProgressStyle::default_spinner()),
    );
    let mcap_path = a.out.join("run.mcap");
    #[allow(unused_mut)] // mutated only by the live view (feature `live`)
    let mut recorder = McapRecorder::create_with_profile(&mcap_path, a.log_profile)?;
    if let Some(addr) = &a.live {
        start_live(&mut recorder, addr, a.live_wait_s)?;
    }
    recorder.metadata(
        "run",
        &[
            ("scene", world.scene().name.clone()),
            ("seed", a.seed.to_string()),
            ("arm", model.name.clone()),
            ("seagrasp", env!("CARGO_PKG_VERSION").to_string()),
        ],
    )?;
    let mut observer = DemoObserver {
        bar: &bar,
        camera,
        frames_dir: frames_dir.clone(),
        frame_interval_s: a.frame_interval_s,
        next_write_s: 0.0,
        written: 0,
        recorder,
        record_error: None,
        camera_frame: model.frame_index("camera")?,
        frame8_from_optical: world.mount()
            * seagrasp_geometry::frames::xforward_from_optical_pose(),
        last_mode: None,
        font: label_font()?,
        samples: 0,
        last_flush: Instant::now(),
        realtime_start: a.realtime.then(Instant::now),
    };
    let wall = Instant::now();
    let result = run_grasp_mission(
        &mut world,
        &model,
        &mission,
        &mut perception,
        &mut estimator,
        &mut observer,
    );
    let wall_s = wall.elapsed().as_secs_f64();
    bar.finish_and_clear();
    let (log, error) = match result {
        Ok(log) => (log, None),
        Err(f) => (f.log, Some(f.error)),
    };
    let written = observer.written;
    if let Some(e) = &error {
        let t = log.telemetry.last().map_or(0.0, |t| t.t_s);
        observer
            .recorder
            .message(t, "mission", &format!("stopped early: {e}"), true)?;
    }
    // Finish the log first: whatever fails below, it is readable.
    let DemoObserver {
        recorder,
        record_error,
        ..
    } = observer;
    recorder.finish()?;
    if let Some(e) = record_error {
        anyhow::bail!("writing the MCAP log {}: {e}", mcap_path.display());
    }
    // Whatever happened, write what was gathered.
    let sim_s = log.telemetry.last().map_or(0.0, |t| t.t_s);
    write_telemetry(
        &a.out.join("telemetry.csv"),
        &log.telemetry,
        &log.gripper_rad,
    )?;
    let joint_names: Vec<String> = model.joints.iter().map(|j| j.name.clone()).collect();
    plot::joint_velocities(
        &a.out.join("joint_velocities.png"),
        &log.telemetry,
        &log.modes,
        &joint_names,
    )?;
    let ee = end_effector_velocities(&model, &log.telemetry)?;
    plot::end_effector(
        &a.out.join("end_effector.png"),
        &ee,
        &log.telemetry,
        &log.gripper_rad,
        &log.modes,
    )?;
    // Distance estimates vs truth (Fig. 6a / 11): truth from the locked object's initial centre.
    let base = world.ground_truth().world_from_base;
    let target_truth = log
        .target
        .as_ref()
        .and_then(|_| nearest_object(&initial, &log, &base));
    let mut distance_rows = Vec::new();
    if let Some(p_true) = target_truth {
        distance_rows = seagrasp_experiments::case_study::distance_series(
            &camera,
            &est_cfg,
            &log.samples,
            &p_true,
        );
        plot::distances(&a.out.join("distance.png"), &distance_rows)?;
    }
    let held = world.held_object();
    let report = DemoReport {
        scene: world.scene().name.clone(),
        seed: a.seed,
        out: a.out.display().to_string(),
        ok: error.is_none(),
        error: error.as_ref().map(|e| e.to_string()),
        target: log.target.as_ref().map(|t| TrackRef {
            track_id: t.track_id,
            label: t.label.clone(),
            q1_rad: None,
        }),
        grasp_target_base_m: log.grasp_target_base_m,
        grasp_yaw_rad: log.grasp_yaw_rad,
        gripper_closed_at_rad: log.closed_at_rad,
        held_at_end: held.map(|i| world.scene().objects[i].name.clone()),
        grasped: log.closed_at_rad.is_some_and(|g| g > 0.05),
        invalid_commands: world.referee().invalid_commands,
        collisions: world.referee().collisions,
        referee: world.referee().clone(),
        logged_objects: log
            .logged
            .iter()
            .map(|(s, q1)| TrackRef {
                track_id: s.track_id,
                label: s.label.clone(),
                q1_rad: Some(*q1),
            })
            .collect(),
        samples: log.samples.len(),
        distance_m: distance_rows
            .iter()
            .map(|&(t_s, truth, paper, seagrasp)| DistanceReport {
                t_s,
                truth,
                paper,
                seagrasp,
            })
            .collect(),
        sim_time_s: sim_s,
        wall_time_s: wall_s,
        realtime_factor: if wall_s > 0.0 { sim_s / wall_s } else { 0.0 },
        frames_captured: log.frames_captured,
        frames_written: written,
        modes: log.modes.clone(),
        final_q_rad: log.telemetry.last().map(|t| t.q_measured_rad.clone()),
        files: DemoFiles {
            frames: frames_dir.display().to_string(),
            telemetry: a.out.join("telemetry.csv").display().to_string(),
            joint_velocities: a.out.join("joint_velocities.png").display().to_string(),
            end_effector: a.out.join("end_effector.png").display().to_string(),
            distance: a.out.join("distance.png").display().to_string(),
            report: a.out.join("report.json").display().to_string(),
            mcap: mcap_path.display().to_string(),
        },
    };
    std::fs::write(
        a.out.join("report.json"),
        serde_json::to_string_pretty(&serde_json::to_value(&report)?)?,
    )
    .with_context(|| format!("writing {}", a.out.join("report.json").display()))?;
    emit(&report, a.json)?;
    if let Some(e) = error {
        anyhow::bail!(
            "the mission stopped early: {e} (what it gathered is in {})",
            a.out.display()
        );
    }
    Ok(())
}

/// What the demo does as the mission runs: progress, overlaid frames on disk every
/// `frame_interval_s`, and the MCAP log (every frame, tick and estimate).
struct DemoObserver<'a> {
    bar: &'a ProgressBar,
    camera: seagrasp_geometry::CameraModel,
    frames_dir: PathBuf,
    frame_interval_s: f64,
    next_write_s: f64,
    written: u64,
    recorder: McapRecorder,
    /// The first recording failure (the mission is stopped at the next frame).
    record_error: Option<String>,
    camera_frame: usize,
    frame8_from_optical: seagrasp_geometry::Pose,
    last_mode: Option<Mode>,
    font: ab_glyph::FontRef<'static>,
    samples: usize,
    /// When the MCAP log's buffered chunk was last pushed to disk: at least once a second of
    /// wall time, so a killed run loses at most the last second of its log.
    last_flush: Instant,
    /// `--realtime`: the wall time the run started at (each frame waits for its time).
    realtime_start: Option<Instant>,
}

impl DemoObserver<'_> {
    fn keep(&mut self, r: Result<(), seagrasp_record::RecordError>) {
        if let (Err(e), None) = (r, &self.record_error) {
            self.record_error = Some(e.to_string());
        }
    }
}

impl GraspObserver for DemoObserver<'_> {
    fn on_frame(&mut self, frame: &Frame, mode: Mode, sightings: &[Sighting]) -> FrameAction {
        self.bar.set_message(format!(
            "{} — t = {:.1} s, frame {}",
            mode.label(),
            frame.t_s,
            frame.sequence
        ));
        self.bar.tick();
        let boxes: Vec<BoxAnnotation> = sightings
            .iter()
            .map(|s| BoxAnnotation {
                corners_px: distorted_corners(&s.box_px, &self.camera),
                label: sighting_label(s),
                rgb: if s.label == "fish" {
                    [0.16, 0.9, 0.31]
                } else {
                    [1.0, 0.63, 0.08]
                },
                class_id: s.label.clone(),
                score: s.confidence,
                track_id: Some(s.track_id),
            })
            .collect();
        if let Some(start) = self.realtime_start {
            let due = std::time::Duration::from_secs_f64(frame.t_s.max(0.0));
            if let Some(wait) = due.checked_sub(start.elapsed()) {
                std::thread::sleep(wait);
            }
        }
        let r = self.recorder.camera_frame(frame.t_s, &frame.image, &boxes);
        self.keep(r);
        if frame.t_s + 1e-9 >= self.next_write_s {
            let mut img = frame.image.clone();
            overlay(&mut img, sightings, &self.camera, &self.font);
            let path = self
                .frames_dir
                .join(format!("frame_{:05}.png", frame.sequence));
            if let Err(e) = save_png_fast(&path, &img) {
                return FrameAction::Stop(format!("writing {}: {e}", path.display()));
            }
            self.written += 1;
            self.next_write_s = frame.t_s + self.frame_interval_s;
        }
        if self.last_flush.elapsed().as_secs_f64() >= 1.0 {
            let r = self.recorder.flush();
            self.keep(r);
            self.last_flush = Instant::now();
        }
        if crate::interrupt::requested() {
            return FrameAction::Stop(crate::interrupt::REASON.into());
        }
        match &self.record_error {
            Some(e) => FrameAction::Stop(format!("recording the MCAP log: {e}")),
            None => FrameAction::Continue,
        }
    }

    fn on_tick(&mut self, t: &Telemetry, gripper_rad: f64, data: &ArmData) {
        if self.last_mode != Some(t.mode) {
            self.last_mode = Some(t.mode);
            let r = self.recorder.message(
                t.t_s,
                "mission",
                &format!("mode: {}", t.mode.label()),
                false,
            );
            self.keep(r);
        }
        let frames = data.frames();
        let optical = frames
            .get(self.camera_frame)
            .map(|p| p * self.frame8_from_optical);
        let r = self.recorder.arm_state(
            t.t_s,
            &t.q_measured_rad,
            &t.qdot_measured_rad_s,
            gripper_rad,
            frames,
            optical.as_ref(),
        );
        self.keep(r);
    }

    fn on_sample(&mut self, sample: &Sample, estimate: Option<&ObjectEstimate>) {
        let c = sample.base_from_camera.translation.vector;
        let b = sample.box_px;
        self.samples += 1;
        let record = EstimateRecord {
            t_s: sample.t_s,
            samples: self.samples,
            camera_position_m: [c.x, c.y, c.z],
            box_px: [b.u_px, b.v_px, b.w_px, b.h_px],
            width_m: estimate.map(|e| e.width_m),
            height_m: estimate.map(|e| e.height_m),
            distance_m: estimate.map(|e| e.distance_m),
            position_base_m: estimate.map(|e| {
                let p = e.position_base_m;
                [p.x, p.y, p.z]
            }),
        };
        let r = self.recorder.estimate(&record);
        self.keep(r);
    }
}

/// The label of a sighting as drawn on frames (paper 1, Fig. 7): class, track id, confidence.
/// `--live ADDR`: serve the recorder's topics on a Foxglove WebSocket server at `ADDR`
/// (`host:port`), and wait up to `wait_s` for a client before the run starts.
fn start_live(recorder: &mut McapRecorder, addr: &str, wait_s: f64) -> Result<()> {
    let (host, port) = crate::live_addr(addr)?;
    #[cfg(feature = "live")]
    {
        let port = recorder.serve_live(&host, port)?;
        eprintln!("live: ws://{host}:{port} (Foxglove: Open connection → Foxglove WebSocket)");
        crate::wait_for_client(|| recorder.live_ready(), wait_s);
        Ok(())
    }
    #[cfg(not(feature = "live"))]
    {
        let _ = (recorder, host, port, wait_s);
        anyhow::bail!(
            "--live needs a build with the live view: cargo build --release --features live"
        )
    }
}

fn sighting_label(s: &Sighting) -> String {
    format!("{} #{} {:.2}", s.label, s.track_id, s.confidence)
}

/// The embedded font for labels on frames.
fn label_font() -> Result<ab_glyph::FontRef<'static>> {
    ab_glyph::FontRef::try_from_slice(dejavu::sans::regular())
        .map_err(|e| anyhow::anyhow!("the embedded DejaVu Sans font: {e}"))
}

/// A box in undistorted pixels, as the bounding box (left, top, right, bottom) of its outline
/// mapped back through the lens model into the captured image.
fn distorted_corners(
    b: &seagrasp_ranging::BoxPx,
    camera: &seagrasp_geometry::CameraModel,
) -> [f64; 4] {
    let outline = distorted_outline(b, camera, 16);
    let (mut l, mut t, mut r, mut bo) = (f64::MAX, f64::MAX, f64::MIN, f64::MIN);
    for (u, v) in outline {
        l = l.min(u);
        t = t.min(v);
        r = r.max(u);
        bo = bo.max(v);
    }
    [l, t, r, bo]
}

/// Points along the four sides of an undistorted box, mapped into the captured image.
fn distorted_outline(
    b: &seagrasp_ranging::BoxPx,
    camera: &seagrasp_geometry::CameraModel,
    steps: u32,
) -> Vec<(f64, f64)> {
    let k = &camera.intrinsics;
    let corner = |u: f64, v: f64| {
        let x = (u - k.cx_px) / k.fx_px;
        let y = (v - k.cy_px) / k.fy_px;
        let (xd, yd) = camera.distortion.distort(x, y);
        let p = camera.normalized_to_pixel(xd, yd);
        (p.x, p.y)
    };
    let (l, t, r, bo) = (
        b.u_px - b.w_px / 2.0,
        b.v_px - b.h_px / 2.0,
        b.u_px + b.w_px / 2.0,
        b.v_px + b.h_px / 2.0,
    );
    let mut out = Vec::with_capacity(4 * (steps as usize + 1));
    for i in 0..=steps {
        let f = f64::from(i) / f64::from(steps);
        out.extend([
            corner(l + f * (r - l), t),
            corner(l + f * (r - l), bo),
            corner(l, t + f * (bo - t)),
            corner(r, t + f * (bo - t)),
        ]);
    }
    out
}

/// The initial centre (base frame) of the object nearest the grasp target (or, before a grasp,
/// the first object).
fn nearest_object(
    initial: &[(String, nalgebra::Point3<f64>)],
    log: &GraspLog,
    world_from_base: &seagrasp_geometry::Pose,
) -> Option<nalgebra::Point3<f64>> {
    let base_from_world = world_from_base.inverse();
    let pts: Vec<nalgebra::Point3<f64>> =
        initial.iter().map(|(_, p)| base_from_world * p).collect();
    match log.grasp_target_base_m {
        Some(t) => {
            let t = nalgebra::Point3::from(t);
            pts.into_iter()
                .min_by(|a, b| (a - t).norm().total_cmp(&(b - t).norm()))
        }
        None => pts.into_iter().next(),
    }
}

/// End-effector (frame 10) linear velocities, desired (J·q̇_desired) and measured (J·q̇_measured).
pub fn end_effector_velocities(
    model: &ArmModel,
    telemetry: &[Telemetry],
) -> Result<Vec<([f64; 3], [f64; 3])>> {
    let frame = model.frame_index("gripper")?;
    telemetry
        .iter()
        .map(|t| {
            let j = model.jacobian(&t.q_measured_rad, 0.0, frame)?;
            let v = |qd: &[f64]| -> [f64; 3] {
                let mut out = [0.0; 3];
                for (r, o) in out.iter_mut().enumerate() {
                    *o = (0..qd.len()).map(|c| j[(r, c)] * qd[c]).sum();
                }
                out
            };
            Ok((v(&t.qdot_desired_rad_s), v(&t.qdot_measured_rad_s)))
        })
        .collect()
}

/// Draws each sighting's box (distorted back into the image) and its label — green for fish,
/// orange for skeletons — like paper 1, Fig. 7.
fn overlay(
    img: &mut image::RgbImage,
    sightings: &[Sighting],
    camera: &seagrasp_geometry::CameraModel,
    font: &ab_glyph::FontRef<'static>,
) {
    for s in sightings {
        let colour = if s.label == "fish" {
            image::Rgb([40, 230, 80])
        } else {
            image::Rgb([255, 160, 20])
        };
        for (u, v) in distorted_outline(&s.box_px, camera, 60) {
            for du in -1..=1 {
                for dv in -1..=1 {
                    let (x, y) = (u.round() as i64 + du, v.round() as i64 + dv);
                    if x >= 0 && y >= 0 && (x as u32) < img.width() && (y as u32) < img.height() {
                        img.put_pixel(x as u32, y as u32, colour);
                    }
                }
            }
        }
        let [l, t, _, _] = distorted_corners(&s.box_px, camera);
        let (x, y) = (
            (l.round() as i32).clamp(0, img.width() as i32 - 1),
            (t.round() as i32 - 18).clamp(0, img.height() as i32 - 1),
        );
        imageproc::drawing::draw_text_mut(img, colour, x, y, 16.0, font, &sighting_label(s));
    }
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

fn write_telemetry(path: &Path, telemetry: &[Telemetry], gripper: &[f64]) -> Result<()> {
    let mut f = std::io::BufWriter::new(
        std::fs::File::create(path).with_context(|| format!("writing {}", path.display()))?,
    );
    let n = telemetry.first().map_or(0, |t| t.q_measured_rad.len());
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
    header.push("gripper_rad".into());
    writeln!(f, "{}", header.join(","))?;
    for (k, t) in telemetry.iter().enumerate() {
        let mut row = vec![
            format!("{:.4}", t.t_s),
            format!("{:?}", t.mode).to_lowercase(),
        ];
        row.extend(t.q_measured_rad.iter().map(|v| format!("{v:.6}")));
        row.extend(t.qdot_desired_rad_s.iter().map(|v| format!("{v:.6}")));
        row.extend(t.qdot_measured_rad_s.iter().map(|v| format!("{v:.6}")));
        row.push(gripper.get(k).map_or(String::new(), |g| format!("{g:.6}")));
        writeln!(f, "{}", row.join(","))?;
    }
    f.flush()?;
    Ok(())
}
