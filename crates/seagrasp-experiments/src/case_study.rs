//! Paper 1's case studies on the simulator (§VI, Tables III and V): case study 1 (distance
//! estimation, half fish with a marker, half skeletons) and case study 2 (the whole grasp
//! mission), reproducible by seed. The mission runs on what the simulated camera renders; the
//! referee ([`Referee`]) and the scores read the simulator's ground truth, which the mission
//! never sees.

use crate::faults::FaultProfile;
use crate::trial_log::{run_trials, LogHeader, LogLine, Shard};
use crate::ExperimentError;
use rand::{Rng, SeedableRng};
use seagrasp_arm::ArmModel;
use seagrasp_mission::grasp::{run_grasp_mission, GraspConfig, NoObserver};
use seagrasp_mission::perception::VisionPerception;
use seagrasp_ranging::{
    paper_estimate, seagrasp_estimate, NoiseModel, ObjectModel, PaperConfig, SeagraspConfig,
    SeagraspEstimator,
};
use seagrasp_sim::{FaultRecord, FaultySim, RefereeReport};
use seagrasp_sim::{Scene, SimConfig, SimWorld, WaterOptics};
use seagrasp_vision::{DetectorSpec, FaultInjector, FaultStats, TrackerConfig};
use serde::{Deserialize, Serialize};
use std::path::Path;
use std::sync::Arc;

/// What a case-study run draws its trials from.
#[derive(Debug, Clone, PartialEq)]
pub struct CaseConfig {
    /// Number of trials.
    pub trials: usize,
    /// Seed of the whole experiment (trial k uses seed·1000 + k).
    pub seed: u64,
    /// Largest water turbidity drawn per trial (0 = the clean lab pool).
    pub turbidity_max: f64,
    /// The faults injected ([`crate::faults`]: the detector's, the hardware's, the world's).
    pub faults: FaultProfile,
    /// The detector the mission runs.
    pub detector: DetectorSpec,
}

impl CaseConfig {
    /// Checks the numbers.
    ///
    /// # Errors
    /// [`ExperimentError::InvalidArgument`] for no trials or a turbidity outside [0, 3].
    pub fn validate(&self) -> Result<(), ExperimentError> {
        if self.trials == 0 {
            return Err(ExperimentError::InvalidArgument {
                field: "trials",
                value: self.trials.to_string(),
                reason: "must be at least 1".into(),
            });
        }
        check_turbidity_max(self.turbidity_max)
    }
}

/// What a case study's trial log records of its [`CaseConfig`] besides the number of trials:
/// everything a trial depends on.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct CaseLogConfig {
    seed: u64,
    turbidity_max: f64,
    faults: FaultProfile,
    detector: String,
}

/// The experiment's name: `grasp` (case study 2) or `distance` (case study 1).
pub fn experiment_name(grasp: bool) -> &'static str {
    if grasp {
        "grasp"
    } else {
        "distance"
    }
}

impl CaseConfig {
    /// The header of this configuration's trial log (shard `shard`, or all trials).
    pub fn log_header(&self, grasp: bool, shard: Option<Shard>) -> LogHeader {
        let config = CaseLogConfig {
            seed: self.seed,
            turbidity_max: self.turbidity_max,
            faults: self.faults,
            detector: self.detector.to_string(),
        };
        LogHeader::new(experiment_name(grasp), self.trials, &config, shard)
    }

    /// The configuration (and whether it is case study 2) a trial log's header (of `path`)
    /// records.
    ///
    /// # Errors
    /// [`ExperimentError::InvalidArgument`] for another experiment; the header's when its
    /// configuration does not read.
    pub fn from_log_header(
        header: &LogHeader,
        path: &Path,
    ) -> Result<(Self, bool), ExperimentError> {
        let grasp = match header.experiment.as_str() {
            "grasp" => true,
            "distance" => false,
            other => {
                return Err(ExperimentError::InvalidArgument {
                    field: "experiment",
                    value: other.to_string(),
                    reason: format!("{} is not a case-study log", path.display()),
                })
            }
        };
        let c: CaseLogConfig = header.config_as(path)?;
        Ok((
            Self {
                trials: header.trials,
                seed: c.seed,
                turbidity_max: c.turbidity_max,
                faults: c.faults,
                detector: c.detector.parse()?,
            },
            grasp,
        ))
    }
}

/// Checks a largest turbidity: in [0, 3].
///
/// # Errors
/// [`ExperimentError::InvalidArgument`] naming `turbidity_max` otherwise.
pub(crate) fn check_turbidity_max(value: f64) -> Result<(), ExperimentError> {
    if !(value.is_finite() && (0.0..=3.0).contains(&value)) {
        return Err(ExperimentError::InvalidArgument {
            field: "turbidity_max",
            value: value.to_string(),
            reason: "must be in [0, 3]".into(),
        });
    }
    Ok(())
}

/// After one sample: (true distance, paper estimate, seagrasp estimate), metres.
pub type DistanceRow = (f64, Option<f64>, Option<f64>);

/// One trial's record: everything the report aggregates (a trial log's `record`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrialRecord {
    /// Trial index `k`.
    pub trial: usize,
    /// The object's class name (`fish`, `fish_skeleton`).
    pub class: String,
    /// The object's true length, metres.
    pub length_m: f64,
    /// The trial's water turbidity.
    pub turbidity: f64,
    /// The mission ran to its end without an error.
    pub ok: bool,
    /// Case study 2: grasped and retrieved (closed on something, the object moved > 0.15 m)
    /// without a collision.
    pub success: bool,
    /// The mission's error, when it failed.
    pub error: Option<String>,
    /// Case study 2: grasped and retrieved, collisions or not (what `success` was before the
    /// referee).
    pub grasped: bool,
    /// Case study 2, when not a success: why (the mission's error; not grasped and retrieved;
    /// the first collision — each that applies, `; `-separated).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub failure: Option<String>,
    /// The simulator's referee on every command and physics step (ground truth,
    /// [`seagrasp_sim::referee`]): `invalid_commands` and `collisions` with their first
    /// examples.
    #[serde(flatten)]
    pub checks: RefereeReport,
    /// Stationary samples taken.
    pub samples: usize,
    /// The samples, as `seagrasp estimate` reads them: `t_s, x, y, z, qw, qx, qy, qz, u, v, w, h`
    /// (camera pose in the base frame, frame-8 axes; box in the undistorted image, pixels).
    pub sample_rows: Vec<[f64; 12]>,
    /// (true distance, paper estimate, seagrasp estimate) after each sample from the second on.
    pub distances_m: Vec<DistanceRow>,
    /// Per sample (ground truth, for scoring only): the sampled box contains the image of the
    /// object's marker centre — the box took the marker in, paper 1 §VI-A's failure (Fig. 7).
    pub marker_in_box: Vec<bool>,
    /// Where the object lay: `[x, y, heading]` on the pool floor (world frame), metres and
    /// radians.
    pub placement: [f64; 3],
    /// Simulated time of the trial, seconds.
    pub sim_time_s: f64,
    /// Camera frames rendered and perceived.
    pub frames: u64,
    /// Grasp diagnostics from the referee (ground truth): the target the mission aimed at minus
    /// the object's true centre (base frame, metres), its heading error (radians, mod π), and
    /// what lay in the jaws when they started closing.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub referee: Option<Referee>,
    /// seagrasp's final footprint of the object (the on-the-floor model) against the truth.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub footprint: Option<FootprintRecord>,
    /// What the mission's guards and checks did: dropped and frozen frames and rejected encoder
    /// readings caught, why earlier looks were not trusted, the gripper's measured strength and
    /// the duty it closed with, and the heading's agreement.
    #[serde(default)]
    pub mission: MissionDiagnostics,
    /// What the injected faults did in this trial (none without faults).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub faults: Option<RealisedFaults>,
}

/// What the mission's guards and checks did in one trial ([`TrialRecord::mission`]).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct MissionDiagnostics {
    /// Captures that returned no frame.
    pub dropped_frames: u64,
    /// Frozen frames not perceived.
    pub frozen_frames: u64,
    /// Encoder readings replaced by their prediction.
    pub rejected_readings: u64,
    /// Why each earlier look at the object was not trusted.
    pub reobservations: Vec<String>,
    /// The gripper's measured strength (1: healthy).
    pub gripper_strength: Option<f64>,
    /// The duty the gripper closed with.
    pub grip_duty: Option<f64>,
    /// The heading's agreement, views kept, views.
    pub heading_agreement: Option<(f64, usize, usize)>,
}

/// What the injected faults did: the detector's counts and the hardware's and world's record.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct RealisedFaults {
    /// The detector's faults (frames, detections, dropped, inflated, false positives).
    pub detector: Option<FaultStats>,
    /// The hardware's and world's faults.
    pub hardware: Option<FaultRecord>,
    /// Trials summed (1 for one trial).
    pub trials: usize,
}

impl RealisedFaults {
    /// Adds another trial's (or total's) counts.
    pub fn add(&mut self, o: &RealisedFaults) {
        self.trials += o.trials;
        if let Some(d) = &o.detector {
            let t = self.detector.get_or_insert_with(FaultStats::default);
            t.frames += d.frames;
            t.real_detections += d.real_detections;
            t.dropped += d.dropped;
            t.inflated += d.inflated;
            t.false_positives += d.false_positives;
        }
        if let Some(h) = &o.hardware {
            self.hardware
                .get_or_insert_with(FaultRecord::default)
                .add(h);
        }
    }
}

/// The fitted footprint against the object's true length and heading.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FootprintRecord {
    /// Fitted length, metres.
    pub length_m: f64,
    /// Fitted width, metres.
    pub width_m: f64,
    /// Estimated minus true length (the mesh's extent along its axis), metres.
    pub length_error_m: f64,
    /// Angle between the fitted long axis and the object's true axis (mod π), radians.
    pub heading_error_rad: f64,
}

/// The referee's view of one grasp (ground truth; the mission never sees it).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Referee {
    /// The target the mission aimed at minus the object's true centre (base frame), metres.
    pub target_error_m: Option<[f64; 3]>,
    /// Grasp heading error (mod π), radians.
    pub yaw_error_rad: Option<f64>,
    /// The object was within the jaws' reach when they started closing.
    pub in_reach: Option<bool>,
    /// The object lay between the fingers then.
    pub between_fingers: Option<bool>,
    /// Angle between the hinge and the object's axis then, radians.
    pub misalignment_rad: Option<f64>,
    /// The object's position in the gripper frame, metres.
    pub object_in_gripper_m: Option<[f64; 3]>,
    /// The object was held after closing.
    pub held: bool,
    /// Simulated time the gripper started closing, seconds (to place the referee's collisions
    /// before or after it).
    pub closing_t_s: Option<f64>,
}

/// The angle between two axes (headings mod π), radians in [0, π/2].
pub fn axial_error_rad(a: f64, b: f64) -> f64 {
    let e = (a - b).rem_euclid(std::f64::consts::PI);
    e.min(std::f64::consts::PI - e)
}

/// The footprint's scores over the trials that fitted one.
#[derive(Debug, Clone, Serialize)]
pub struct FootprintSummary {
    /// Trials with a fitted footprint.
    pub trials: usize,
    /// RMSE of the fitted length against the true length, metres.
    pub length_rmse_m: f64,
    /// Median heading error (mod π), radians.
    pub heading_median_error_rad: f64,
}

/// Over the trials with a fitted footprint: the RMSE of its length and the median heading
/// error (`None` when no trial fitted one).
pub fn footprint_summary(records: &[TrialRecord]) -> Option<FootprintSummary> {
    let fp: Vec<&FootprintRecord> = records
        .iter()
        .filter_map(|r| r.footprint.as_ref())
        .collect();
    if fp.is_empty() {
        return None;
    }
    let rmse = (fp.iter().map(|f| f.length_error_m.powi(2)).sum::<f64>() / fp.len() as f64).sqrt();
    let mut heading: Vec<f64> = fp.iter().map(|f| f.heading_error_rad).collect();
    heading.sort_by(f64::total_cmp);
    Some(FootprintSummary {
        trials: fp.len(),
        length_rmse_m: rmse,
        heading_median_error_rad: heading[heading.len() / 2],
    })
}

/// Distance RMSE of one estimator by object class, metres (`None` where it gave no estimate).
#[derive(Debug, Clone, Serialize)]
pub struct RmseTable {
    /// Over the fish trials.
    pub fish: Option<f64>,
    /// Over the skeleton trials.
    pub skeleton: Option<f64>,
    /// Over all trials.
    pub total: Option<f64>,
}

impl RmseTable {
    /// The table of the estimate `pick` selects from each [`DistanceRow`].
    pub fn of(records: &[TrialRecord], pick: fn(&DistanceRow) -> Option<f64>) -> Self {
        Self {
            fish: distance_rmse(records, pick, Some("fish")),
            skeleton: distance_rmse(records, pick, Some("fish_skeleton")),
            total: distance_rmse(records, pick, None),
        }
    }
}

/// Both estimators' distance RMSE, on the same samples.
#[derive(Debug, Clone, Serialize)]
pub struct RmseByEstimator {
    /// The paper's estimator (Eqs. 1–9).
    pub paper: RmseTable,
    /// seagrasp's estimator.
    pub seagrasp: RmseTable,
}

/// A whole case-study run: the scores and every trial.
#[derive(Debug, Clone, Serialize)]
pub struct CaseReport {
    /// `grasp` (case study 2) or `distance` (case study 1).
    pub experiment: &'static str,
    /// Trials run.
    pub trials: usize,
    /// The experiment's seed.
    pub seed: u64,
    /// The fault categories injected (empty: none).
    pub faults: Vec<String>,
    /// What the faults did, summed over the trials (the realised rates).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub faults_realised: Option<RealisedFaults>,
    /// The detector (`classical` or `onnx:PATH`).
    pub detector: String,
    /// Case study 2: trials grasped and retrieved without a collision.
    pub successes: Option<usize>,
    /// Case study 2: trials grasped and retrieved, collisions or not (the successes before the
    /// referee).
    pub grasped: Option<usize>,
    /// Trials whose mission ran to its end.
    pub completed: usize,
    /// Invalid commands over all trials (the referee, [`seagrasp_sim::referee`]).
    pub invalid_commands: usize,
    /// Collisions (contact episodes of the arm with the pool or an object) over all trials.
    pub collisions: usize,
    /// Distance RMSE of both estimators.
    pub rmse_m: RmseByEstimator,
    /// The footprint's scores.
    pub footprint: Option<FootprintSummary>,
    /// Wall-clock time of the run, seconds.
    pub wall_time_s: f64,
    /// Simulated time over all trials, seconds.
    pub sim_time_s: f64,
    /// Simulated over wall-clock time (all cores).
    pub realtime_factor: f64,
    /// Every trial.
    pub per_trial: Vec<TrialRecord>,
}

/// Runs the trials `indices` of a case study in parallel (rayon) and scores them; `on_trial`
/// is called after each trial (for progress).
///
/// # Errors
/// As [`run_case_trials`].
pub fn run_case(
    cfg: &CaseConfig,
    grasp: bool,
    indices: &[usize],
    on_trial: &(dyn Fn() + Sync),
) -> Result<CaseReport, ExperimentError> {
    let wall = std::time::Instant::now();
    let lines = run_case_trials(cfg, grasp, indices, &|| false, &|_, _, _| {
        on_trial();
        Ok(())
    })?;
    let records = lines.into_iter().map(|l| l.record).collect();
    Ok(case_report(
        cfg,
        grasp,
        records,
        wall.elapsed().as_secs_f64(),
    ))
}

/// Runs the trials `indices` of a case study in parallel (rayon), handing each finished one to
/// `done` (trial, its wall-clock seconds, record: to log it); no trial starts once `stop` is
/// true. Returns the finished trials in the order of `indices`. Trial `k` is a function of
/// `cfg` and `k` only, so any subset, in any process, gives the same records.
///
/// # Errors
/// The configuration's ([`CaseConfig::validate`]), an index not below `trials`, the first
/// trial that could not be set up, or the first error of `done`.
pub fn run_case_trials(
    cfg: &CaseConfig,
    grasp: bool,
    indices: &[usize],
    stop: &(dyn Fn() -> bool + Sync),
    done: &(dyn Fn(usize, f64, &TrialRecord) -> Result<(), ExperimentError> + Sync),
) -> Result<Vec<LogLine<TrialRecord>>, ExperimentError> {
    cfg.validate()?;
    run_trials(
        cfg.trials,
        indices,
        stop,
        &|k| run_trial(cfg, grasp, k),
        done,
    )
}

/// The report of a case study from its trials' records (in any order: they are sorted by
/// trial), whichever run, shard or resumed run produced them; `wall_s` is the wall-clock time
/// to report. An unsharded run, the merge of its shards and a resumed run all come through
/// here, so their reports agree field for field but for the timings.
pub fn case_report(
    cfg: &CaseConfig,
    grasp: bool,
    mut records: Vec<TrialRecord>,
    wall_s: f64,
) -> CaseReport {
    records.sort_by_key(|r| r.trial);
    let sim_s: f64 = records.iter().map(|r| r.sim_time_s).sum();
    CaseReport {
        experiment: experiment_name(grasp),
        trials: records.len(),
        seed: cfg.seed,
        faults: cfg
            .faults
            .categories()
            .iter()
            .map(|c| c.to_string())
            .collect(),
        faults_realised: (!cfg.faults.is_none()).then(|| {
            let mut total = RealisedFaults::default();
            for r in &records {
                if let Some(f) = &r.faults {
                    total.add(f);
                }
            }
            total
        }),
        detector: cfg.detector.to_string(),
        successes: grasp.then(|| records.iter().filter(|r| r.success).count()),
        grasped: grasp.then(|| records.iter().filter(|r| r.grasped).count()),
        completed: records.iter().filter(|r| r.ok).count(),
        invalid_commands: records.iter().map(|r| r.checks.invalid_commands).sum(),
        collisions: records.iter().map(|r| r.checks.collisions).sum(),
        rmse_m: RmseByEstimator {
            paper: RmseTable::of(&records, |d| d.1),
            seagrasp: RmseTable::of(&records, |d| d.2),
        },
        footprint: footprint_summary(&records),
        wall_time_s: wall_s,
        sim_time_s: sim_s,
        realtime_factor: sim_s / wall_s.max(1e-9),
        per_trial: records,
    }
}

/// Distance RMSE over the trials of `class` (all when `None`) for one estimator, picked from
/// each [`DistanceRow`] by `pick`; `None` when no estimate exists.
pub fn distance_rmse(
    records: &[TrialRecord],
    pick: fn(&DistanceRow) -> Option<f64>,
    class: Option<&str>,
) -> Option<f64> {
    let errs: Vec<f64> = records
        .iter()
        .filter(|r| class.is_none_or(|c| c == r.class))
        .flat_map(|r| {
            r.distances_m
                .iter()
                .filter_map(|d| pick(d).map(|e| e - d.0))
        })
        .collect();
    (!errs.is_empty()).then(|| (errs.iter().map(|e| e * e).sum::<f64>() / errs.len() as f64).sqrt())
}

/// One case-study-2 trial (grasp, no faults, turbidity up to 0.2) of experiment seed `seed`, for
/// `seagrasp bench grasp`: its simulated time, the frames it rendered and whether it grasped
/// and retrieved the object (collisions or not: [`TrialRecord::grasped`]).
///
/// # Errors
/// As [`run_trial`].
pub fn bench_grasp_trial(seed: u64, k: usize) -> Result<(f64, u64, bool), ExperimentError> {
    let cfg = CaseConfig {
        trials: k + 1,
        seed,
        turbidity_max: 0.2,
        faults: FaultProfile::none(),
        detector: DetectorSpec::Classical,
    };
    let r = run_trial(&cfg, true, k)?;
    Ok((r.sim_time_s, r.frames, r.grasped))
}

/// Case study 1's distances from the arm's base to the object, metres (drawn uniformly). Paper
/// 1 §VI-B sets case study 2 apart as the one whose objects "were placed at a closer relative
/// distance within grasping reach", which "ensured clearer imagery and better detection, thus
/// avoiding the inaccuracies of the size and distance estimation in case study 1": case study
/// 1's objects lay farther out ("at different positions in the laboratory pool", §VI-A), where
/// the detector "occasionally included the marker in the bounding box" and, "when the
/// manipulator closed in on the object and the image was clearer", did not. From 0.45–0.75 m
/// the camera starts 0.4–0.65 m from the object (the marker merges) and ends 0.25–0.45 m from
/// it (it separates on the nearer ones).
pub const CASE1_RADIUS_M: (f64, f64) = (0.45, 0.75);

/// Case study 1's base position q1..q4, radians: folded back (q2 near its 1.9 rad limit), the
/// camera 0.36 m above the plate looking 54° down, its view reaching 0.3–0.9 m out — the
/// position "folded backwards to maximize both the camera viewing angle and the potential reach
/// outwards" (paper 1 §VI-A), raised so that Search sees objects out in the pool (case study
/// 2's base position, [`seagrasp_mission::SearchConfig`]'s default, sees 0.2–0.5 m).
pub const CASE1_BASE_Q_RAD: [f64; 4] = [0.0, 1.8, -1.8, 0.0];

/// Case study 1's step along the optical axis between samples, metres: three steps of 4 cm take
/// the camera over the ~12 cm the arm can travel along its axis from [`CASE1_BASE_Q_RAD`] (the
/// camera stops advancing 0.33 m from the shoulder, at x ≈ 0.39 m; a third step of 5 cm ran
/// into that and slid the camera sideways and down, changing the view) — "the distance
/// estimator utilizes the full reach of the manipulator to ensure the highest possible
/// variation in measurements", paper 1 §IV-D.
pub const CASE1_STEP_M: f64 = 0.04;

/// Case study 1's number of samples: four, three approaches between them, as in paper 1 Fig. 6b
/// (the joints move over t = 69–76 s, 86–92 s and 99–101 s and stand still to sample between).
pub const CASE1_MAX_SAMPLES: usize = 4;

/// Where a case-study trial puts its object on the pool floor (world frame: origin under the
/// arm's base, x forward).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Placement {
    /// Object length, metres (0.15–0.22, the paper's 3D prints of several sizes).
    pub length_m: f64,
    /// Position on the floor, metres.
    pub x_m: f64,
    /// Position on the floor, metres.
    pub y_m: f64,
    /// Heading, radians in [0, π).
    pub yaw_rad: f64,
}

impl Placement {
    /// Draws a placement as the case studies do: length, then distance from the base (within
    /// grasping reach, 0.29–0.37 m, for case study 2 (`grasp`); [`CASE1_RADIUS_M`],
    /// 0.45–0.75 m, for case study 1, out in the pool, where the detector merges the fish's
    /// marker into the box from afar and not close up), bearing (±0.35 rad) and heading.
    pub fn draw(rng: &mut impl Rng, grasp: bool) -> Self {
        let length_m = rng.random_range(0.15..0.22);
        let radius = if grasp {
            rng.random_range(0.29..0.37)
        } else {
            rng.random_range(CASE1_RADIUS_M.0..CASE1_RADIUS_M.1)
        };
        let bearing: f64 = rng.random_range(-0.35..0.35);
        let yaw_rad = rng.random_range(0.0..std::f64::consts::PI);
        Self {
            length_m,
            x_m: radius * bearing.cos(),
            y_m: radius * bearing.sin(),
            yaw_rad,
        }
    }

    /// Adds a fish (or a skeleton) at this placement to `scene`, optionally with its marker.
    ///
    /// # Errors
    /// [`ExperimentError::Sim`] for a length the mesh generators refuse.
    pub fn add_to(
        &self,
        scene: &mut Scene,
        skeleton: bool,
        marker: bool,
    ) -> Result<(), ExperimentError> {
        let (l, x, y, yaw) = (self.length_m, self.x_m, self.y_m, self.yaw_rad);
        if skeleton {
            scene.add_skeleton("skeleton", l, x, y, yaw, marker)?;
        } else {
            scene.add_fish("fish", l, x, y, yaw, marker)?;
        }
        Ok(())
    }
}

/// Runs trial `k` of a case study: case study 2 (`grasp`: the whole mission) or case study 1
/// (estimation only, the mission stops after Distance). Trial `k` depends only on the seed and
/// `k`: object class (fish for even `k`, skeleton for odd), length, position, yaw and turbidity
/// are drawn from seed·1000 + k.
///
/// # Errors
/// A scene, world, estimator or detector that cannot be built.
pub fn run_trial(args: &CaseConfig, grasp: bool, k: usize) -> Result<TrialRecord, ExperimentError> {
    let seed = args.seed.wrapping_mul(1000).wrapping_add(k as u64);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let skeleton = k % 2 == 1;
    let placement = Placement::draw(&mut rng, grasp);
    let Placement {
        length_m: length,
        x_m: x,
        y_m: y,
        yaw_rad: yaw,
    } = placement;
    let turbidity = rng.random_range(0.0..=args.turbidity_max);
    let mut scene = Scene::empty(&format!("trial {k}"));
    scene.water = WaterOptics::with_turbidity(turbidity);
    // Objects carry a marker, as in the paper (on the fish's tail, behind the skeleton).
    placement.add_to(&mut scene, skeleton, true)?;
    let model = Arc::new(ArmModel::seaarm2());
    let mut cfg = GraspConfig {
        stop_after_distance: !grasp,
        ..GraspConfig::default()
    };
    if !grasp {
        // Case study 1: the object out in the pool, beyond grasping reach; the base position
        // that looks out there, and long steps over the arm's reach (see the constants).
        cfg.search.base_q_rad = CASE1_BASE_Q_RAD.to_vec();
        cfg.step_m = CASE1_STEP_M;
        cfg.max_steps = CASE1_MAX_SAMPLES;
    }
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
    let detector = args.detector.build(None)?;
    let mut hw = FaultySim::new(&mut world, args.faults.hardware, seed ^ 0x5EED_FA17)?;
    let (result, detector_stats) = match &args.faults.detector {
        Some(d) => {
            let faulty = FaultInjector::new(detector, *d, seed)?;
            let mut p = VisionPerception::new(faulty, TrackerConfig::default(), true)?;
            let r = run_grasp_mission(&mut hw, &model, &cfg, &mut p, &mut est, NoObserver);
            (r, Some(*p.detector().stats()))
        }
        None => {
            let mut p = VisionPerception::new(detector, TrackerConfig::default(), true)?;
            (
                run_grasp_mission(&mut hw, &model, &cfg, &mut p, &mut est, NoObserver),
                None,
            )
        }
    };
    let hw_record = hw.finish();
    drop(hw);
    let faults = (!args.faults.is_none()).then(|| RealisedFaults {
        detector: detector_stats,
        hardware: (!args.faults.hardware.is_none()).then_some(hw_record),
        trials: 1,
    });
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
            closing_t_s: attempt.map(|a| a.t_s),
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
    let marker_in_box = marker_in_boxes(
        &camera,
        &log.samples,
        &gt.world_from_base,
        &obj.markers,
        &start_pose,
    );
    let moved = {
        let p = obj.pose.translation.vector;
        ((p.x - x).powi(2) + (p.y - y).powi(2)).sqrt()
    };
    let class = obj.class.name().to_string();
    let checks = world.referee().clone();
    let closed = log.closed_at_rad;
    let grasped = grasp && ok && closed.is_some_and(|g| g > 0.05) && moved > 0.15;
    let success = grasped && checks.collisions == 0;
    let failure = (grasp && !success).then(|| {
        let mut why = Vec::new();
        match (&error, closed) {
            (Some(e), _) => why.push(e.clone()),
            (None, Some(g)) if g <= 0.05 => {
                why.push(format!("the jaws closed on nothing (at {g:.3} rad)"))
            }
            (None, _) if !grasped => why.push(format!(
                "the object was not carried off (it moved {moved:.3} m)"
            )),
            _ => {}
        }
        if let Some(c) = checks.collision_examples.first() {
            why.push(format!(
                "collision: {} with {} at {:.2} s, {:.1} mm deep ({} in all)",
                c.link,
                c.what,
                c.t_s,
                1e3 * c.depth_m,
                checks.collisions
            ));
        }
        why.join("; ")
    });
    Ok(TrialRecord {
        trial: k,
        class,
        length_m: length,
        turbidity,
        ok,
        success,
        grasped,
        error,
        failure,
        checks,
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
        marker_in_box,
        placement: [x, y, yaw],
        sim_time_s: log.telemetry.last().map_or(0.0, |t| t.t_s),
        frames: log.frames_captured,
        referee,
        footprint,
        mission: MissionDiagnostics {
            dropped_frames: log.health.dropped_frames,
            frozen_frames: log.health.frozen_frames,
            rejected_readings: log.health.rejected_readings,
            reobservations: log.reobservations.clone(),
            gripper_strength: log.gripper_strength,
            grip_duty: log.grip_duty,
            heading_agreement: log.heading_agreement,
        },
        faults,
    })
}

/// Per sample: whether its box contains the image (undistorted pinhole) of the first marker's
/// centre, the marker attached at `world_from_object` (false without a marker or behind the
/// camera).
fn marker_in_boxes(
    camera: &seagrasp_geometry::CameraModel,
    samples: &[seagrasp_ranging::Sample],
    world_from_base: &seagrasp_geometry::Pose,
    markers: &[seagrasp_sim::scene::Marker],
    world_from_object: &seagrasp_geometry::Pose,
) -> Vec<bool> {
    let k = &camera.intrinsics;
    samples
        .iter()
        .map(|s| {
            markers.first().is_some_and(|m| {
                let world = world_from_object * nalgebra::Point3::from(m.offset_m);
                let c = (world_from_base * s.base_from_camera).inverse() * world;
                let b = &s.box_px;
                c.x > 0.0
                    && ((k.cx_px + k.fx_px * c.y / c.x) - b.u_px).abs() <= b.w_px / 2.0
                    && ((k.cy_px + k.fy_px * c.z / c.x) - b.v_px).abs() <= b.h_px / 2.0
            })
        })
        .collect()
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
