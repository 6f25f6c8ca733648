//! Tracking, measured (`seagrasp experiment tracking`): paper 1's Search and Distance modes run
//! on the simulator over randomised scenes of several objects, every frame's ground truth, the
//! detector's boxes and the tracker's output written as MOT Challenge files, and the tracks
//! scored with HOTA, IDF1 and MOTA ([`seagrasp_vision::mot_metrics`]).
//!
//! **A sequence** is one scene, drawn from the seed (stream = the scene's index): 3–5 fish and
//! fish skeletons (either kind, 80 % with their motion-capture marker) placed as case study 1
//! places its object ([`Placement::draw`]) but spread over ±0.6 rad of bearing and closer
//! together, a quarter of them lying partly across an earlier one (centres 6–11 cm apart,
//! raised 2–3 cm), so that they overlap and occlude each other in view;
//! 0–3 distractors (the data set's boxes and balls, some in the classes' colours); turbidity
//! up to `turbidity_max`. The mission runs Base, Search sweeping the whole interval (Table IV's
//! second option, logging every object) and Distance on the first object logged, from a start
//! configuration near the base pose; the camera moves with the arm throughout (the sweep turns
//! it about the base axis, the approach steps it forwards), at 10 frames/s.
//!
//! **Per frame**: the ground truth is every fish and skeleton showing at least `min_pixels`
//! pixels in the frame's visibility map ([`seagrasp_sim::Renderer::visibility`]): its box is
//! the extent of its visible pixels (occluded parts do not count, markers are not part of
//! their object, cut at the image border; in seagrasp's image coordinates, pixel centres at
//! whole numbers, as the detector's boxes), its id the object's index + 1; the detections are
//! what the detector found in the rendered frame; the tracks are what seagrasp's tracker
//! reported (confirmed tracks matched in that frame, boxes in the image's pixels).
//!
//! **seagrasp's tracker** here is the mission's perception ([`VisionPerception`]) with
//! [`TrackerConfig::multi_object`] and camera-motion compensation from the encoders' kinematics
//! ([`CameraMotion`]: static objects on the pool floor, raised to 1 cm, the floor's height
//! under the arm base known from the arm's mounting). Two variants are replayed on the same
//! detections and camera poses ([`replay`]): without the appearance cue, and without the
//! camera-motion compensation.
//!
//! **Files** (the MOT17 / TrackEval layout; [`write_sequences`]): `DIR/<seq>/gt/gt.txt`
//! (`frame,id,left,top,width,height,1,1,-1`: consider flag 1, class 1, visibility not
//! computed), `DIR/<seq>/det/det.txt` (`frame,-1,left,top,width,height,score,-1,-1,-1`),
//! `DIR/<seq>/seqinfo.ini`, `DIR/trackers/<tracker>/<seq>.txt`
//! (`frame,id,left,top,width,height,conf,-1,-1,-1`), `DIR/seqmaps/seagrasp.txt` (TrackEval's
//! sequence map), `DIR/report.json` (the scores). Frames are numbered from 1 in the order the
//! mission perceived them.

use crate::case_study::Placement;
use crate::dataset::{add_distractors, class_id, io, write_atomic};
use crate::ExperimentError;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use seagrasp_arm::ArmModel;
use seagrasp_geometry::{CameraModel, Pose};
use seagrasp_hal::{CameraSource, Clock, Frame, HalError};
use seagrasp_mission::grasp::{
    run_grasp_mission, GraspConfig, NoObserver, Perception, PerceptionError, Sighting,
};
use seagrasp_mission::perception::{CameraMotion, HasMask, VisionPerception};
use seagrasp_sim::{Scene, SimConfig, SimWorld, WaterOptics};
use seagrasp_vision::mot::{write_mot, MotRow};
use seagrasp_vision::mot_metrics::{MotMetrics, Sequence};
use seagrasp_vision::{
    BoxPx, Detection, Detector, DetectorSpec, TrackOutput, TrackerConfig, VisionError,
};
use serde::Serialize;
use std::path::Path;
use std::sync::Arc;

/// What `experiment tracking` runs.
#[derive(Debug, Clone, PartialEq)]
pub struct TrackingConfig {
    /// Seed of the whole experiment (scene `k` draws from stream `k`).
    pub seed: u64,
    /// Number of scenes (sequences).
    pub scenes: usize,
    /// The detector.
    pub detector: DetectorSpec,
    /// Largest water turbidity drawn per scene.
    pub turbidity_max: f64,
    /// Objects showing fewer pixels than this in a frame are not ground truth there.
    pub min_pixels: usize,
}

impl Default for TrackingConfig {
    fn default() -> Self {
        Self {
            seed: 0,
            scenes: 3,
            detector: DetectorSpec::Classical,
            turbidity_max: 0.3,
            min_pixels: 12,
        }
    }
}

impl TrackingConfig {
    /// Checks the numbers.
    ///
    /// # Errors
    /// [`ExperimentError::InvalidArgument`] for no scenes or a turbidity outside [0, 3].
    pub fn validate(&self) -> Result<(), ExperimentError> {
        if self.scenes == 0 {
            return Err(ExperimentError::InvalidArgument {
                field: "scenes",
                value: "0".into(),
                reason: "must be at least 1".into(),
            });
        }
        crate::case_study::check_turbidity_max(self.turbidity_max)
    }

    /// The name of sequence `k`.
    pub fn sequence_name(&self, k: usize) -> String {
        format!("seagrasp-s{}-{k:02}", self.seed)
    }
}

/// One perceived frame of a sequence.
#[derive(Debug, Clone)]
pub struct FrameRecord {
    /// Ground truth: `(object index + 1, box of its visible pixels)`.
    pub gt: Vec<(u64, BoxPx)>,
    /// The detector's detections.
    pub detections: Vec<Detection>,
    /// seagrasp's tracks reported in this frame.
    pub tracks: Vec<TrackOutput>,
    /// The camera's optical frame in the arm base frame, from the encoders (what the tracker
    /// compensated with).
    pub base_from_optical: Option<Pose>,
}

/// One sequence: its frames and what it was drawn with.
#[derive(Debug, Clone)]
pub struct SequenceRun {
    /// Sequence name.
    pub name: String,
    /// Frames, in the order perceived.
    pub frames: Vec<FrameRecord>,
    /// Fish and skeletons in the scene.
    pub objects: usize,
    /// Objects lying partly across another.
    pub stacked: usize,
    /// Distractors in the scene.
    pub distractors: usize,
    /// The water's turbidity.
    pub turbidity: f64,
    /// Why the mission stopped early, if it did (the frames until then are scored).
    pub mission_error: Option<String>,
    /// The camera (intrinsics and distortion of the frames).
    pub camera: CameraModel,
    /// The floor plane the tracker compensated the camera motion with.
    pub motion: CameraMotion,
}

/// The objects' assumed mid-height above the floor for camera-motion compensation, metres.
const OBJECT_MID_HEIGHT_M: f64 = 0.01;

/// The SimWorld behind the HAL, recording each captured frame's ground truth.
struct RecordingWorld<'a> {
    world: &'a mut SimWorld,
    min_pixels: usize,
    gt: Vec<Vec<(u64, BoxPx)>>,
}

delegate_arm_and_gripper!(RecordingWorld);

impl Clock for RecordingWorld<'_> {
    fn now_s(&self) -> f64 {
        self.world.now_s()
    }
    fn sleep(&mut self, dt_s: f64) -> Result<(), HalError> {
        self.world.sleep(dt_s)
    }
}

impl CameraSource for RecordingWorld<'_> {
    fn camera_model(&self) -> &CameraModel {
        self.world.camera_model()
    }
    fn mount(&self) -> Pose {
        self.world.mount()
    }
    fn capture(&mut self) -> Result<Frame, HalError> {
        let frame = self.world.capture()?;
        let map = self.world.renderer_mut().visibility();
        let scene = self.world.scene();
        let gt = map
            .object_extents()
            .into_iter()
            .enumerate()
            .filter_map(|(i, e)| {
                let e = e.filter(|e| e.pixels >= self.min_pixels)?;
                class_id(scene.objects.get(i)?.class)?;
                // seagrasp's image coordinates (the camera model's, the detector's): pixel
                // centres at whole numbers, so pixel u spans [u − ½, u + ½).
                let (l, t) = (f64::from(e.min_u) - 0.5, f64::from(e.min_v) - 0.5);
                let (r, b) = (f64::from(e.max_u) + 0.5, f64::from(e.max_v) + 0.5);
                Some((i as u64 + 1, BoxPx::from_corners(l, t, r, b)))
            })
            .collect();
        self.gt.push(gt);
        Ok(frame)
    }
}

/// The mission's perception, recording what it detected and tracked in each frame.
struct Recorder<D: Detector + HasMask> {
    inner: VisionPerception<D>,
    pose: Option<Pose>,
    frames: Vec<FrameRecord>,
}

impl<D: Detector + HasMask> Perception for Recorder<D> {
    fn perceive(
        &mut self,
        frame: &Frame,
        camera: &CameraModel,
    ) -> Result<Vec<Sighting>, PerceptionError> {
        let out = self.inner.perceive(frame, camera)?;
        self.frames.push(FrameRecord {
            gt: Vec::new(),
            detections: self.inner.last_detections().to_vec(),
            tracks: self.inner.last_tracks().to_vec(),
            base_from_optical: self.pose.take(),
        });
        Ok(out)
    }

    fn camera_pose(&mut self, base_from_optical: &Pose) {
        self.pose = Some(*base_from_optical);
        self.inner.camera_pose(base_from_optical);
    }
}

/// Draws scene `k` of the experiment: the scene, how many objects lie across another, and the
/// arm's start configuration.
fn draw_scene(
    cfg: &TrackingConfig,
    k: usize,
    rng: &mut ChaCha8Rng,
) -> Result<(Scene, usize), ExperimentError> {
    let mut scene = Scene::empty(&cfg.sequence_name(k));
    let count = rng.random_range(3..=5);
    let mut placed: Vec<Placement> = Vec::new();
    let mut stacked = 0;
    while placed.len() < count {
        let skeleton = rng.random_bool(0.5);
        let marker = rng.random_bool(0.8);
        let across = !placed.is_empty() && rng.random_bool(0.25);
        let mut p = Placement::draw(rng, false);
        // Spread over the Search sweep (±0.6 rad of bearing), so objects enter and leave view.
        let (radius, bearing) = (p.x_m.hypot(p.y_m), rng.random_range(-0.6..0.6f64));
        p.x_m = radius * bearing.cos();
        p.y_m = radius * bearing.sin();
        let lift = if across {
            // Partly across an earlier object, its centre 6–11 cm from that one's.
            let q = placed[rng.random_range(0..placed.len())];
            let (d, a) = (rng.random_range(0.06..0.11), rng.random_range(0.0..6.3f64));
            p.x_m = q.x_m + d * a.cos();
            p.y_m = q.y_m + d * a.sin();
            rng.random_range(0.02..0.03)
        } else {
            // Close to the others (boxes may overlap in view), not on them.
            let clear = placed
                .iter()
                .all(|q| (p.x_m - q.x_m).hypot(p.y_m - q.y_m) > 0.45 * (p.length_m + q.length_m));
            if !clear {
                continue;
            }
            0.0
        };
        p.add_to(&mut scene, skeleton, marker)?;
        if let Some(o) = scene.objects.last_mut() {
            o.pose.translation.vector.z += lift;
        }
        stacked += usize::from(across);
        placed.push(p);
    }
    add_distractors(rng, &mut scene);
    Ok((scene, stacked))
}

/// Runs sequence `k`: draws its scene, runs Base → Search (whole sweep) → Distance with seagrasp's
/// perception and records every frame.
///
/// # Errors
/// A scene, world or detector that cannot be built. A mission that stops early is not an
/// error: its frames until then are the sequence ([`SequenceRun::mission_error`]).
pub fn run_sequence(cfg: &TrackingConfig, k: usize) -> Result<SequenceRun, ExperimentError> {
    let mut rng = ChaCha8Rng::seed_from_u64(cfg.seed);
    rng.set_stream(k as u64);
    let (mut scene, stacked) = draw_scene(cfg, k, &mut rng)?;
    let turbidity = rng.random_range(0.0..=cfg.turbidity_max);
    scene.water = WaterOptics::with_turbidity(turbidity);
    let objects = scene
        .objects
        .iter()
        .filter(|o| class_id(o.class).is_some())
        .count();
    let distractors = scene.objects.len() - objects;
    let model = Arc::new(ArmModel::seaarm2());
    let mut mission = GraspConfig {
        stop_after_distance: true,
        sweep_all: true,
        ..GraspConfig::default()
    };
    mission.search.camera_rate_hz = 10.0;
    let start: Vec<f64> = mission
        .search
        .base_q_rad
        .iter()
        .map(|q| q + rng.random_range(-0.15..0.15))
        .collect();
    let sim = SimConfig {
        seed: rng.random(),
        initial_q_rad: start,
        parallel_render: false,
        ..SimConfig::default()
    };
    let mut world = SimWorld::new(scene, model.clone(), sim)?;
    let camera = world.scene().camera.model;
    // The floor (world z = 0) raised to the objects' mid-height, in the arm's base frame: the
    // arm's mounting, known to the operator as the camera's mount is.
    let base_from_world = world.scene().arm_base.inverse();
    let normal_base = base_from_world.rotation * nalgebra::Vector3::z();
    let point = base_from_world * nalgebra::Point3::new(0.0, 0.0, OBJECT_MID_HEIGHT_M);
    let motion = CameraMotion {
        normal_base,
        offset_m: normal_base.dot(&point.coords),
    };
    let perception = VisionPerception::new(
        cfg.detector.build(None)?,
        TrackerConfig::multi_object(),
        true,
    )?
    .with_camera_motion(Some(motion));
    let mut rec = Recorder {
        inner: perception,
        pose: None,
        frames: Vec::new(),
    };
    let mut platform = RecordingWorld {
        world: &mut world,
        min_pixels: cfg.min_pixels,
        gt: Vec::new(),
    };
    let mut est = seagrasp_ranging::SeagraspEstimator::new(
        &camera,
        seagrasp_ranging::SeagraspConfig {
            object_model: seagrasp_ranging::ObjectModel::on_base_floor(),
            ..seagrasp_ranging::SeagraspConfig::default()
        },
    )?;
    let result = run_grasp_mission(
        &mut platform,
        &model,
        &mission,
        &mut rec,
        &mut est,
        NoObserver,
    );
    let mission_error = result.err().map(|f| f.error.to_string());
    // A frame captured but not perceived (the mission stopped in between) is left out.
    let mut frames = rec.frames;
    frames.truncate(platform.gt.len());
    for (f, gt) in frames.iter_mut().zip(platform.gt) {
        f.gt = gt;
    }
    Ok(SequenceRun {
        name: cfg.sequence_name(k),
        frames,
        objects,
        stacked,
        distractors,
        turbidity,
        mission_error,
        camera,
        motion,
    })
}

/// A detector that hands back recorded detections, one frame's per call (for [`replay`]).
struct Recorded<'a> {
    frames: std::slice::Iter<'a, FrameRecord>,
}

impl Detector for Recorded<'_> {
    fn detect(&mut self, _image: &image::RgbImage) -> Result<Vec<Detection>, VisionError> {
        Ok(self
            .frames
            .next()
            .map(|f| f.detections.clone())
            .unwrap_or_default())
    }
}

impl HasMask for Recorded<'_> {
    fn mask(&self) -> Option<&image::GrayImage> {
        None
    }
}

/// seagrasp's tracker with `config` (and camera-motion compensation `motion`) run again on a
/// sequence's recorded detections and camera poses, through the same perception code the
/// mission ran: the tracks of each frame.
///
/// # Errors
/// [`ExperimentError::Vision`] for an invalid tracker configuration.
pub fn replay(
    run: &SequenceRun,
    config: TrackerConfig,
    motion: Option<CameraMotion>,
) -> Result<Vec<Vec<TrackOutput>>, ExperimentError> {
    let detector = Recorded {
        frames: run.frames.iter(),
    };
    let mut p = VisionPerception::new(detector, config, false)?.with_camera_motion(motion);
    let frame = Frame {
        t_s: 0.0,
        sequence: 0,
        image: image::RgbImage::new(1, 1),
    };
    let mut out = Vec::with_capacity(run.frames.len());
    for f in &run.frames {
        if let Some(pose) = &f.base_from_optical {
            p.camera_pose(pose);
        }
        p.perceive(&frame, &run.camera).map_err(|e| match e {
            PerceptionError::Vision(v) => ExperimentError::Vision(v),
            other => ExperimentError::InvalidArgument {
                field: "replay",
                value: run.name.clone(),
                reason: other.to_string(),
            },
        })?;
        out.push(p.last_tracks().to_vec());
    }
    Ok(out)
}

/// The trackers the experiment scores, by the folder name their files go to.
pub const TRACKERS: [&str; 3] = [
    "seagrasp",
    "seagrasp-no-appearance",
    "seagrasp-no-camera-motion",
];

/// One sequence's scores.
#[derive(Debug, Clone, Serialize)]
pub struct SequenceReport {
    /// Sequence name.
    pub name: String,
    /// Frames.
    pub frames: usize,
    /// Fish and skeletons in the scene.
    pub objects: usize,
    /// Objects lying partly across another.
    pub stacked: usize,
    /// Distractors.
    pub distractors: usize,
    /// Turbidity.
    pub turbidity: f64,
    /// Ground-truth boxes over all frames.
    pub gt_boxes: usize,
    /// Detections over all frames.
    pub detections: usize,
    /// Why the mission stopped early, if it did.
    pub mission_error: Option<String>,
    /// Per tracker (in [`TRACKERS`] order): its name and metrics.
    pub metrics: Vec<(String, MotMetrics)>,
}

/// The whole experiment's scores.
#[derive(Debug, Clone, Serialize)]
pub struct TrackingReport {
    /// Seed.
    pub seed: u64,
    /// The detector.
    pub detector: String,
    /// Per sequence.
    pub sequences: Vec<SequenceReport>,
    /// Per tracker, all sequences combined (TrackEval's `COMBINED`).
    pub combined: Vec<(String, MotMetrics)>,
    /// Wall time, seconds.
    pub wall_time_s: f64,
}

/// MOT rows of per-frame tracks.
fn track_rows(tracks: &[Vec<TrackOutput>]) -> Vec<MotRow> {
    tracks
        .iter()
        .enumerate()
        .flat_map(|(t, f)| f.iter().map(move |o| MotRow::from_track(t as u32 + 1, o)))
        .collect()
}

/// The ground truth of a sequence as MOT rows (confidence = the consider flag, 1).
pub fn gt_rows(run: &SequenceRun) -> Vec<MotRow> {
    run.frames
        .iter()
        .enumerate()
        .flat_map(|(t, f)| {
            f.gt.iter().map(move |&(id, bbox)| MotRow {
                frame: t as u32 + 1,
                id,
                bbox,
                confidence: 1.0,
            })
        })
        .collect()
}

/// The scores of per-frame `tracks` (one entry per frame of `run`) against `run`'s ground
/// truth.
pub fn score_tracks(run: &SequenceRun, tracks: &[Vec<TrackOutput>]) -> MotMetrics {
    let seq = Sequence::from_rows(
        &gt_rows(run),
        &track_rows(tracks),
        Some(run.frames.len() as u32),
    );
    MotMetrics::of(&seq)
}

/// Per tracker of [`TRACKERS`], its tracks in each frame of `run`.
///
/// # Errors
/// As [`replay`].
pub fn tracker_outputs(run: &SequenceRun) -> Result<Vec<Vec<Vec<TrackOutput>>>, ExperimentError> {
    let online: Vec<Vec<TrackOutput>> = run.frames.iter().map(|f| f.tracks.clone()).collect();
    let no_app = replay(
        run,
        TrackerConfig {
            appearance: false,
            ..TrackerConfig::multi_object()
        },
        Some(run.motion),
    )?;
    let no_cmc = replay(run, TrackerConfig::multi_object(), None)?;
    Ok(vec![online, no_app, no_cmc])
}

/// Scores every tracker on `run`.
///
/// # Errors
/// As [`replay`].
pub fn score_sequence(run: &SequenceRun) -> Result<SequenceReport, ExperimentError> {
    let gt = gt_rows(run);
    let frames = Some(run.frames.len() as u32);
    let metrics = TRACKERS
        .iter()
        .zip(tracker_outputs(run)?)
        .map(|(name, tracks)| {
            let seq = Sequence::from_rows(&gt, &track_rows(&tracks), frames);
            ((*name).to_string(), MotMetrics::of(&seq))
        })
        .collect();
    Ok(SequenceReport {
        name: run.name.clone(),
        frames: run.frames.len(),
        objects: run.objects,
        stacked: run.stacked,
        distractors: run.distractors,
        turbidity: run.turbidity,
        gt_boxes: gt.len(),
        detections: run.frames.iter().map(|f| f.detections.len()).sum(),
        mission_error: run.mission_error.clone(),
        metrics,
    })
}

fn write_rows(path: &Path, rows: &[MotRow]) -> Result<(), ExperimentError> {
    let mut buf = Vec::new();
    write_mot(&mut buf, rows)?;
    write_atomic(path, &buf)
}

/// Writes one sequence's files under `out` (module docs).
///
/// # Errors
/// [`ExperimentError::Io`] naming the file that could not be written; as [`replay`].
pub fn write_sequence(run: &SequenceRun, out: &Path) -> Result<(), ExperimentError> {
    let seq = out.join(&run.name);
    for d in [seq.join("gt"), seq.join("det")] {
        std::fs::create_dir_all(&d).map_err(io("creating", &d))?;
    }
    let (w, h) = (
        run.camera.intrinsics.width_px,
        run.camera.intrinsics.height_px,
    );
    let ini = format!(
        "[Sequence]\nname={}\nimDir=img1\nframeRate=10\nseqLength={}\nimWidth={w}\nimHeight={h}\nimExt=.png\n",
        run.name,
        run.frames.len()
    );
    write_atomic(&seq.join("seqinfo.ini"), ini.as_bytes())?;
    let mut gt = String::new();
    for r in gt_rows(run) {
        let b = r.bbox;
        gt.push_str(&format!(
            "{},{},{},{},{},{},1,1,-1\n",
            r.frame,
            r.id,
            b.left(),
            b.top(),
            b.w_px,
            b.h_px
        ));
    }
    write_atomic(&seq.join("gt").join("gt.txt"), gt.as_bytes())?;
    let mut det = String::new();
    for (t, f) in run.frames.iter().enumerate() {
        for d in &f.detections {
            let b = d.bbox;
            det.push_str(&format!(
                "{},-1,{},{},{},{},{},-1,-1,-1\n",
                t + 1,
                b.left(),
                b.top(),
                b.w_px,
                b.h_px,
                d.confidence
            ));
        }
    }
    write_atomic(&seq.join("det").join("det.txt"), det.as_bytes())?;
    for (name, tracks) in TRACKERS.iter().zip(tracker_outputs(run)?) {
        let dir = out.join("trackers").join(name);
        std::fs::create_dir_all(&dir).map_err(io("creating", &dir))?;
        write_rows(&dir.join(format!("{}.txt", run.name)), &track_rows(&tracks))?;
    }
    Ok(())
}

/// Runs the experiment: every sequence (in parallel), its files under `out` (with the sequence
/// map `out/seqmaps/seagrasp.txt`) and the scores, also written as `out/report.json`; `on_sequence` is called after each sequence
/// (for progress).
///
/// # Errors
/// The configuration's ([`TrackingConfig::validate`]), a sequence that cannot be set up, a
/// file that cannot be written.
pub fn run_tracking(
    cfg: &TrackingConfig,
    out: &Path,
    on_sequence: &(dyn Fn() + Sync),
) -> Result<TrackingReport, ExperimentError> {
    use rayon::prelude::*;
    cfg.validate()?;
    let wall = std::time::Instant::now();
    std::fs::create_dir_all(out).map_err(io("creating", out))?;
    let sequences: Vec<SequenceReport> = (0..cfg.scenes)
        .into_par_iter()
        .map(|k| {
            let run = run_sequence(cfg, k)?;
            write_sequence(&run, out)?;
            let r = score_sequence(&run);
            on_sequence();
            r
        })
        .collect::<Result<_, _>>()?;
    let maps = out.join("seqmaps");
    std::fs::create_dir_all(&maps).map_err(io("creating", &maps))?;
    let mut seqmap = String::from("name\n");
    for s in &sequences {
        seqmap.push_str(&s.name);
        seqmap.push('\n');
    }
    write_atomic(&maps.join("seagrasp.txt"), seqmap.as_bytes())?;
    let combined = TRACKERS
        .iter()
        .enumerate()
        .map(|(i, name)| {
            let parts: Vec<MotMetrics> = sequences
                .iter()
                .filter_map(|s| s.metrics.get(i).map(|m| m.1.clone()))
                .collect();
            ((*name).to_string(), MotMetrics::combine(&parts))
        })
        .collect();
    let report = TrackingReport {
        seed: cfg.seed,
        detector: cfg.detector.to_string(),
        sequences,
        combined,
        wall_time_s: wall.elapsed().as_secs_f64(),
    };
    let path = out.join("report.json");
    let json = serde_json::to_vec_pretty(&report).map_err(|e| ExperimentError::Io {
        what: "encoding",
        path: path.clone(),
        source: std::io::Error::other(e),
    })?;
    write_atomic(&path, &json)?;
    Ok(report)
}
