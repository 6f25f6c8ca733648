//! The whole procedure of paper 1, Table IV: Base → Search → Distance → Grasp → Retrieve,
//! against the `seagrasp-hal` traits, with perception and ranging plugged in behind traits.
//!
//! * **Search** sweeps joint 1 and locks on the first object the perception reports in
//!   `lock_frames` consecutive frames (by track id).
//! * **Distance** (§IV-D): centre the object (camera pan/tilt by DLS, [`crate::servo`]), stand
//!   still, sample (the encoders' forward kinematics of frame 8 + the median box of a few
//!   frames) into the range estimator, then step forward along the optical axis while keeping
//!   the object centred; stop when the box fills the frame, the estimated distance falls below
//!   a threshold, or after `max_steps` samples.
//! * **Grasp**: the object's position from the estimator, its heading from the image (the
//!   perception's orientation, back-projected onto the horizontal plane through the object),
//!   inverse kinematics (Eq. (19) iterated, [`seagrasp_arm::ik`]) for the jaws around it with
//!   the hinge along the object, open, approach from above, descend, close with a PWM duty that
//!   limits the force.
//! * **Retrieve**: lift, move to the deposit configuration, open, return to base.

use crate::servo::{camera_twist_to_joint_velocities, centring_rates, CameraTwist, TwistWeights};
use crate::{FrameAction, MissionError, Mode, ModeSpan, Telemetry};
use nalgebra::{Point3, Vector3};
use seagrasp_arm::ik::{solve_ik, IkGoal, RollGoal};
use seagrasp_arm::{forward_kinematics, ArmData, ArmModel};
use seagrasp_geometry::{CameraModel, Pose};
use seagrasp_hal::{ArmDriver, CameraSource, Clock, Frame, GripperDriver};
use seagrasp_ranging::{BoxPx, ObjectEstimate, RangeEstimator, Sample};
use serde::Serialize;

/// One object as the perception reports it in one frame.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Sighting {
    /// Track id (stable across frames).
    pub track_id: u64,
    /// Class label (`fish`, `fish_skeleton`).
    pub label: String,
    /// Box in the undistorted image, pixels.
    pub box_px: BoxPx,
    /// Confidence in [0, 1].
    pub confidence: f64,
    /// Image-plane angle of the object's long axis (radians, from +u towards +v), if known.
    pub orientation_rad: Option<f64>,
}

/// Detection + tracking on camera frames.
pub trait Perception {
    /// Processes one frame; `moved` tells whether the camera moved since the previous frame.
    ///
    /// # Errors
    /// A description of the failure.
    fn perceive(&mut self, frame: &Frame, camera: &CameraModel) -> Result<Vec<Sighting>, String>;
}

/// Parameters of the whole mission.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct GraspConfig {
    /// Base and Search parameters (base pose, sweep, rates).
    pub search: crate::SearchConfig,
    /// Consecutive frames a track must be seen before Search locks on it.
    pub lock_frames: usize,
    /// Only lock on this label (`None`: any).
    pub target_label: Option<String>,
    /// Search the whole preset interval and log every object (Table IV's second option), then
    /// turn back to the first one logged; `false` locks on the first object seen.
    pub sweep_all: bool,
    /// Centring tolerance, pixels.
    pub centre_tolerance_px: f64,
    /// Centring gain, 1/s.
    pub centre_gain_per_s: f64,
    /// Standing still before sampling, seconds. The mission does not use the camera while
    /// the arm settles: no frames are captured or perceived then (unless
    /// `capture_when_blind`), and sampling starts with the first frame after it.
    pub settle_s: f64,
    /// Frames whose median box makes one sample.
    pub frames_per_sample: usize,
    /// Step along the optical axis between samples, metres.
    pub step_m: f64,
    /// Approach speed, m/s.
    pub approach_speed_m_s: f64,
    /// Most samples in Distance.
    pub max_steps: usize,
    /// Stop approaching when the box fills this fraction of the image width or height.
    pub fill_fraction: f64,
    /// Stop approaching when the estimated distance is below this, metres.
    pub stop_distance_m: f64,
    /// DLS damping λ of Eq. (19).
    pub damping: f64,
    /// Weight of the zero-lateral-speed rows of the approach task.
    pub lateral_weight: f64,
    /// A step towards the object ends when its box comes this close to the image border,
    /// pixels (samples need the whole object in view, 2 px clear of the border).
    pub step_border_margin_px: f64,
    /// Back away (when the object fills the view before there are enough samples) by rising
    /// straight up rather than retreating along the optical axis. Off by default: SeaArm-2
    /// folded at its base position can rarely rise either, and the damped least-squares
    /// solution then slides the camera sideways, which changes the view rather than the depth
    /// (on the seven hardest of 200 randomised trials it rescued two grasps but lost one of
    /// the mission tests' five poses).
    pub rise_to_back_away: bool,
    /// Weight of the centring (pan/tilt) rows while stepping along the axis (1 while centring
    /// at a stop); see [`TwistWeights::turn`].
    pub step_turn_weight: f64,
    /// The point between the jaws that goes to the object, in frame 10, metres (4 cm beyond
    /// frame 10 along the bisector: 8 cm from the hinge, where the open jaws are 8 cm apart,
    /// as deep as an object a few centimetres wide can sit and stay within the 10 cm fingers;
    /// the wider gap there absorbs more of the position estimate's error than 7 cm from the
    /// hinge did: 40/43 grasps against 37/43 on the first 43 trials of `experiment grasp
    /// --seed 11 --turbidity-max 0.6`).
    pub grip_point_m: [f64; 3],
    /// Height of the pre-grasp point above the object, metres.
    pub pregrasp_height_m: f64,
    /// PWM duty closing the gripper (caps the force at this fraction of stall).
    pub grip_duty: f64,
    /// Deposit configuration, radians.
    pub deposit_q_rad: Vec<f64>,
    /// Joint-space move gain, 1/s, and its tolerance, radians.
    pub move_gain_per_s: f64,
    /// End the mission after Distance (case study 1: estimation only).
    pub stop_after_distance: bool,
    /// Tolerance of joint-space moves, radians.
    pub move_tolerance_rad: f64,
    /// Capture and perceive frames in the modes and phases that do not use the camera (Base,
    /// Grasp, Retrieve, and the settling before each Distance sample), for a log or a live
    /// view; `false` saves the rendering and detection time.
    pub capture_when_blind: bool,
}

impl Default for GraspConfig {
    fn default() -> Self {
        Self {
            search: crate::SearchConfig::default(),
            lock_frames: 3,
            target_label: None,
            sweep_all: false,
            centre_tolerance_px: 10.0,
            centre_gain_per_s: 1.2,
            settle_s: 0.4,
            frames_per_sample: 3,
            step_m: 0.03,
            approach_speed_m_s: 0.04,
            max_steps: 8,
            fill_fraction: 0.8,
            stop_distance_m: 0.15,
            damping: 1e-4,
            lateral_weight: 0.3,
            rise_to_back_away: false,
            step_border_margin_px: 12.0,
            step_turn_weight: 0.3,
            grip_point_m: [0.04, 0.0, 0.0],
            pregrasp_height_m: 0.07,
            grip_duty: 0.4,
            deposit_q_rad: vec![1.4, 1.35, -1.85, 0.0],
            move_gain_per_s: 2.0,
            stop_after_distance: false,
            move_tolerance_rad: 0.01,
            capture_when_blind: false,
        }
    }
}

/// Everything a grasp run logged.
#[derive(Debug, Clone, Default, Serialize)]
pub struct GraspLog {
    /// Control ticks.
    pub telemetry: Vec<Telemetry>,
    /// Gripper opening per tick, radians.
    pub gripper_rad: Vec<f64>,
    /// Mode spans.
    pub modes: Vec<ModeSpan>,
    /// Frames captured.
    pub frames_captured: u64,
    /// The locked track.
    pub target: Option<Sighting>,
    /// Objects logged by a full sweep: the sighting and joint 1's angle when it was most
    /// centred.
    pub logged: Vec<(Sighting, f64)>,
    /// Samples fed to the estimator (time, camera pose, box).
    pub samples: Vec<Sample>,
    /// The object's image orientation at each sample (axial median of the sample's frames,
    /// radians from +u towards +v; `None` where the mask gave none).
    pub sample_orientations_rad: Vec<Option<f64>>,
    /// Estimated distance after each sample (seagrasp's estimator; `None` before two samples).
    pub estimated_distance_m: Vec<Option<f64>>,
    /// The object position used for the grasp, base frame.
    pub grasp_target_base_m: Option<[f64; 3]>,
    /// The object heading used for the grasp, radians (base frame yaw).
    pub grasp_yaw_rad: Option<f64>,
    /// Gripper angle when it stopped closing, radians.
    pub closed_at_rad: Option<f64>,
}

/// What a grasp mission reports while it runs — to a recorder (an MCAP log), a live view or a
/// supervisor that may stop it. Every method has a default that does nothing, and any closure
/// `FnMut(&Frame, Mode, &[Sighting]) -> FrameAction` is an observer of frames only.
pub trait GraspObserver {
    /// After each captured and perceived frame; [`FrameAction::Stop`] ends the mission.
    fn on_frame(&mut self, frame: &Frame, mode: Mode, sightings: &[Sighting]) -> FrameAction {
        let _ = (frame, mode, sightings);
        FrameAction::Continue
    }

    /// After each control tick: what was commanded and measured, the gripper opening, and the
    /// FK of the measured joints (`data` holds every frame's pose in the base frame).
    fn on_tick(&mut self, telemetry: &Telemetry, gripper_rad: f64, data: &ArmData) {
        let _ = (telemetry, gripper_rad, data);
    }

    /// After a sample entered the estimator, with the estimate from all samples so far (`None`
    /// while it has too few).
    fn on_sample(&mut self, sample: &Sample, estimate: Option<&ObjectEstimate>) {
        let _ = (sample, estimate);
    }
}

impl<O: GraspObserver + ?Sized> GraspObserver for &mut O {
    fn on_frame(&mut self, frame: &Frame, mode: Mode, sightings: &[Sighting]) -> FrameAction {
        (**self).on_frame(frame, mode, sightings)
    }

    fn on_tick(&mut self, telemetry: &Telemetry, gripper_rad: f64, data: &ArmData) {
        (**self).on_tick(telemetry, gripper_rad, data);
    }

    fn on_sample(&mut self, sample: &Sample, estimate: Option<&ObjectEstimate>) {
        (**self).on_sample(sample, estimate);
    }
}

/// An observer of frames only, from a closure (make one with [`on_frame`]).
pub struct OnFrame<F>(F);

/// An observer that calls `f` after each frame (and ignores ticks and samples).
pub fn on_frame<F>(f: F) -> OnFrame<F>
where
    F: FnMut(&Frame, Mode, &[Sighting]) -> FrameAction,
{
    OnFrame(f)
}

impl<F: FnMut(&Frame, Mode, &[Sighting]) -> FrameAction> GraspObserver for OnFrame<F> {
    fn on_frame(&mut self, frame: &Frame, mode: Mode, sightings: &[Sighting]) -> FrameAction {
        (self.0)(frame, mode, sightings)
    }
}

/// An observer that ignores everything.
#[derive(Debug, Clone, Copy, Default)]
pub struct NoObserver;

impl GraspObserver for NoObserver {}

/// A control law: joints, FK at them, the latest sightings → joint velocity command.
type ControlLaw<'a> =
    dyn FnMut(&[f64], &mut ArmData, &[Sighting]) -> Result<Vec<f64>, MissionError> + 'a;

/// A mission that stopped early: why, and everything it logged until then.
#[derive(Debug)]
pub struct GraspFailure {
    /// Why it stopped.
    pub error: MissionError,
    /// The log so far.
    pub log: GraspLog,
}

struct Runner<'a, P, V, F> {
    platform: &'a mut P,
    model: &'a ArmModel,
    config: &'a GraspConfig,
    perception: &'a mut V,
    on_frame: F,
    data: ArmData,
    log: GraspLog,
    next_frame_s: f64,
    last_sightings: Vec<Sighting>,
    camera_frame: usize,
    gripper_frame: usize,
    /// The arm is settling before a sample (the camera is not used).
    settling: bool,
}

impl<P, V, F> Runner<'_, P, V, F>
where
    P: ArmDriver + GripperDriver + CameraSource + Clock,
    V: Perception,
    F: GraspObserver,
{
    /// One control tick: read the encoders, compute the command from the current joints (and
    /// FK in `self.data`), command, log, capture and perceive at the camera rate, sleep.
    fn tick(
        &mut self,
        mode: Mode,
        law: &mut ControlLaw<'_>,
    ) -> Result<(Vec<f64>, bool), MissionError> {
        let js = self.platform.read_joints()?;
        forward_kinematics(self.model, &mut self.data, &js.position_rad, 0.0).map_err(|e| {
            MissionError::Control {
                message: e.to_string(),
            }
        })?;
        let mut cmd = law(&js.position_rad, &mut self.data, &self.last_sightings)?;
        let mut scale: f64 = 1.0;
        for (c, j) in cmd.iter().zip(&self.model.joints) {
            if c.abs() > j.max_velocity_rad_s {
                scale = scale.min(j.max_velocity_rad_s / c.abs());
            }
        }
        for c in &mut cmd {
            *c *= scale;
        }
        self.platform.command_velocities(&cmd)?;
        let g = self.platform.read_gripper()?;
        let telemetry = Telemetry {
            t_s: js.t_s,
            mode,
            qdot_desired_rad_s: cmd,
            qdot_measured_rad_s: js.velocity_rad_s,
            q_measured_rad: js.position_rad.clone(),
        };
        self.on_frame.on_tick(&telemetry, g.angle_rad, &self.data);
        self.log.telemetry.push(telemetry);
        self.log.gripper_rad.push(g.angle_rad);
        let mut fresh = false;
        let blind = self.settling || matches!(mode, Mode::Base | Mode::Grasp | Mode::Retrieve);
        if blind && !self.config.capture_when_blind {
            // Base, Grasp and Retrieve move on joint targets and encoders alone, and settling
            // waits: no frames.
            while self.platform.now_s() + 1e-9 >= self.next_frame_s {
                self.next_frame_s += 1.0 / self.config.search.camera_rate_hz;
            }
        } else if self.platform.now_s() + 1e-9 >= self.next_frame_s {
            let frame = self.platform.capture()?;
            self.log.frames_captured += 1;
            self.next_frame_s += 1.0 / self.config.search.camera_rate_hz;
            let camera = *self.platform.camera_model();
            self.last_sightings = self
                .perception
                .perceive(&frame, &camera)
                .map_err(|message| MissionError::Perception { message })?;
            fresh = true;
            if let FrameAction::Stop(reason) =
                self.on_frame.on_frame(&frame, mode, &self.last_sightings)
            {
                return Err(MissionError::Stopped { reason });
            }
        }
        self.platform
            .sleep(1.0 / self.config.search.control_rate_hz)?;
        Ok((js.position_rad, fresh))
    }

    fn span(&mut self, mode: Mode, start_s: f64) {
        let end_s = self.platform.now_s();
        match self.log.modes.last_mut() {
            Some(last) if last.mode == mode => last.end_s = end_s,
            _ => self.log.modes.push(ModeSpan {
                mode,
                start_s,
                end_s,
            }),
        }
    }

    /// Joint-space move to `target` (P control, speed-limited), with the gripper duty held.
    fn move_to(&mut self, mode: Mode, target: &[f64]) -> Result<(), MissionError> {
        let start = self.platform.now_s();
        let k = self.config.move_gain_per_s;
        let tol = self.config.move_tolerance_rad;
        let t = target.to_vec();
        loop {
            let (q, _) = self.tick(mode, &mut |q, _, _| {
                Ok(q.iter().zip(&t).map(|(a, b)| k * (b - a)).collect())
            })?;
            if q.iter().zip(&t).all(|(a, b)| (a - b).abs() < tol) {
                break;
            }
            if self.platform.now_s() - start > self.config.search.mode_timeout_s {
                return Err(MissionError::Timeout {
                    mode,
                    elapsed_s: self.platform.now_s() - start,
                });
            }
        }
        self.span(mode, start);
        Ok(())
    }

    /// The locked object in the latest sightings. If its track is gone (the tracker gave it a
    /// new id after a miss), re-lock on the sighting of the same class whose box is closest to
    /// the last known one (centre distance below half its size).
    fn target_sighting(&mut self) -> Option<Sighting> {
        let target = self.log.target.clone()?;
        if let Some(s) = self
            .last_sightings
            .iter()
            .find(|s| s.track_id == target.track_id)
        {
            let s = s.clone();
            self.log.target = Some(s.clone());
            return Some(s);
        }
        let b = target.box_px;
        let best = self
            .last_sightings
            .iter()
            .filter(|s| s.label == target.label)
            .map(|s| ((s.box_px.u_px - b.u_px).hypot(s.box_px.v_px - b.v_px), s))
            .filter(|(d, _)| *d < 0.5 * b.w_px.max(b.h_px))
            .min_by(|a, b| a.0.total_cmp(&b.0))
            .map(|(_, s)| s.clone())?;
        self.log.target = Some(best.clone());
        Some(best)
    }

    fn hold_still(&mut self, mode: Mode, seconds: f64) -> Result<(), MissionError> {
        let start = self.platform.now_s();
        while self.platform.now_s() - start < seconds {
            self.tick(mode, &mut |q, _, _| Ok(vec![0.0; q.len()]))?;
        }
        Ok(())
    }
}

/// Runs the whole mission. Returns the log; on failure the error and the log so far.
///
/// # Errors
/// [`MissionError`]: platform failures, perception failures, timeouts, no object found, an
/// unreachable grasp.
pub fn run_grasp_mission<P, V, R, F>(
    platform: &mut P,
    model: &ArmModel,
    config: &GraspConfig,
    perception: &mut V,
    estimator: &mut R,
    on_frame: F,
) -> Result<GraspLog, Box<GraspFailure>>
where
    P: ArmDriver + GripperDriver + CameraSource + Clock,
    V: Perception,
    R: RangeEstimator,
    F: GraspObserver,
{
    let (camera_frame, gripper_frame) =
        match (model.frame_index("camera"), model.frame_index("gripper")) {
            (Ok(c), Ok(g)) => (c, g),
            _ => {
                return Err(Box::new(GraspFailure {
                    error: MissionError::Config {
                        field: "arm",
                        value: model.name.clone(),
                        reason: "needs named frames 'camera' and 'gripper'",
                    },
                    log: GraspLog::default(),
                }))
            }
        };
    let now = platform.now_s();
    let mut r = Runner {
        platform,
        model,
        config,
        perception,
        on_frame,
        data: ArmData::new(model),
        log: GraspLog::default(),
        next_frame_s: now,
        last_sightings: Vec::new(),
        camera_frame,
        gripper_frame,
        settling: false,
    };
    let result = mission(&mut r, estimator);
    let stop = vec![0.0; model.dof()];
    let stopped = r.platform.command_velocities(&stop);
    let log = std::mem::take(&mut r.log);
    match (result, stopped) {
        (Ok(()), Ok(())) => Ok(log),
        (Err(error), _) => Err(Box::new(GraspFailure { error, log })),
        (Ok(()), Err(e)) => Err(Box::new(GraspFailure {
            error: e.into(),
            log,
        })),
    }
}

fn mission<P, V, R, F>(r: &mut Runner<'_, P, V, F>, estimator: &mut R) -> Result<(), MissionError>
where
    P: ArmDriver + GripperDriver + CameraSource + Clock,
    V: Perception,
    R: RangeEstimator,
    F: GraspObserver,
{
    let cfg = r.config.clone();
    let cam = *r.platform.camera_model();
    let mount = r.platform.mount();
    let k = &cam.intrinsics;
    // 1) Base.
    r.platform.set_pwm(0.0)?;
    r.move_to(Mode::Base, &cfg.search.base_q_rad)?;
    // 2) Search: sweep joint 1 until a track is seen in `lock_frames` consecutive frames.
    let start = r.platform.now_s();
    let centre = cfg.search.base_q_rad[0];
    let mut streak: Option<(u64, usize)> = None;
    'legs: for leg_target in [
        centre + cfg.search.search_half_angle_rad,
        centre - cfg.search.search_half_angle_rad,
        centre,
    ] {
        loop {
            let b = &cfg.search.base_q_rad;
            let (speed, kj) = (cfg.search.search_speed_rad_s, cfg.search.joint_gain_per_s);
            let (q, fresh) = r.tick(Mode::Search, &mut |q, _, _| {
                let mut cmd: Vec<f64> = q.iter().zip(b).map(|(a, bb)| kj * (bb - a)).collect();
                let err = leg_target - q[0];
                cmd[0] = err.signum() * speed.min(err.abs() / 0.05 * speed);
                Ok(cmd)
            })?;
            if fresh {
                let wanted = r
                    .last_sightings
                    .iter()
                    .find(|s| cfg.target_label.as_ref().is_none_or(|l| l == &s.label));
                streak = match (wanted, streak) {
                    (Some(s), Some((id, n))) if s.track_id == id => Some((id, n + 1)),
                    (Some(s), _) => Some((s.track_id, 1)),
                    (None, _) => None,
                };
                if let Some((id, n)) = streak {
                    if n >= cfg.lock_frames {
                        let s = r.last_sightings.iter().find(|s| s.track_id == id).cloned();
                        if !cfg.sweep_all {
                            r.log.target = s;
                            break 'legs;
                        }
                        // Log it, keeping the joint-1 angle where it was most centred.
                        if let Some(s) = s {
                            let off = (s.box_px.u_px - k.cx_px).abs();
                            match r.log.logged.iter_mut().find(|(l, _)| l.track_id == id) {
                                Some((l, q1)) if off < (l.box_px.u_px - k.cx_px).abs() => {
                                    *l = s;
                                    *q1 = q[0];
                                }
                                Some(_) => {}
                                None => r.log.logged.push((s, q[0])),
                            }
                        }
                    }
                }
            }
            if (q[0] - leg_target).abs() < 0.005 {
                break;
            }
        }
    }
    r.span(Mode::Search, start);
    if cfg.sweep_all {
        if let Some((first, q1)) = r.log.logged.first().cloned() {
            // Turn back to it and lock on whatever track now shows that object.
            let mut back = cfg.search.base_q_rad.clone();
            back[0] = q1;
            r.move_to(Mode::Search, &back)?;
            let t0 = r.platform.now_s();
            let mut seen = 0;
            while r.log.target.is_none() && r.platform.now_s() - t0 < 5.0 {
                let (_, fresh) = r.tick(Mode::Search, &mut |q, _, _| Ok(vec![0.0; q.len()]))?;
                if fresh {
                    let best = r
                        .last_sightings
                        .iter()
                        .filter(|s| s.label == first.label)
                        .min_by(|a, b| {
                            (a.box_px.u_px - k.cx_px)
                                .abs()
                                .total_cmp(&(b.box_px.u_px - k.cx_px).abs())
                        })
                        .cloned();
                    seen = if best.is_some() { seen + 1 } else { 0 };
                    if seen >= cfg.lock_frames {
                        r.log.target = best;
                    }
                }
            }
        }
    }
    r.span(Mode::Search, start);
    if r.log.target.is_none() {
        return Err(MissionError::NothingFound {
            swept_rad: 2.0 * cfg.search.search_half_angle_rad,
        });
    }
    // 3) Distance.
    let start = r.platform.now_s();
    let cam_frame = r.camera_frame;
    let mut last_estimate: Option<f64> = None;
    // +1 approaches; −1 backs away, for an object so close that the box fills the frame before
    // there are enough samples (the estimator needs displacement, not a direction).
    let mut direction = 1.0;
    let mut stuck = 0;
    let mut blocked_back = false;
    let mut blocked_fwd = false;
    let mut last_pose: Option<Pose> = None;
    // Length of the next step along the axis (shorter after a step that cut the object).
    let mut step_len = cfg.step_m;
    for step in 0..cfg.max_steps {
        // Centre (pan/tilt only), then stand still and sample.
        let t0 = r.platform.now_s();
        loop {
            let s = r.target_sighting();
            let done = s.as_ref().is_some_and(|s| {
                (s.box_px.u_px - k.cx_px).abs() < cfg.centre_tolerance_px
                    && (s.box_px.v_px - k.cy_px).abs() < cfg.centre_tolerance_px
            });
            if done || r.platform.now_s() - t0 > 8.0 {
                break;
            }
            let (model, id) = (r.model, s.as_ref().map(|s| s.track_id));
            r.tick(Mode::Distance, &mut |_, data, sightings| {
                centred_twist(
                    model, data, cam_frame, &mount, k, &cfg, sightings, id, 0.0, 0.0,
                )
            })?;
        }
        r.settling = true;
        let settled = r.hold_still(Mode::Distance, cfg.settle_s);
        r.settling = false;
        settled?;
        // Sample: median box of a few fresh frames, camera pose from the encoders' FK.
        let mut boxes = Vec::new();
        let mut angles = Vec::new();
        let mut pose: Option<(f64, Pose)> = None;
        let t1 = r.platform.now_s();
        while boxes.len() < cfg.frames_per_sample && r.platform.now_s() - t1 < 3.0 {
            let (q, fresh) = r.tick(Mode::Distance, &mut |q, _, _| Ok(vec![0.0; q.len()]))?;
            if fresh {
                // A box cut by the image border is not the object's: sample only whole views
                // (paper 1 §IV-D: the entire object stays visible).
                if let Some(s) = r
                    .target_sighting()
                    .filter(|s| !touches_border(&s.box_px, k, 2.0))
                {
                    boxes.push(s.box_px);
                    angles.extend(s.orientation_rad);
                    let p = r
                        .model
                        .fk(&q, 0.0, cam_frame)
                        .map_err(|e| MissionError::Control {
                            message: e.to_string(),
                        })?;
                    pose = Some((r.platform.now_s(), p * mount));
                }
            }
        }
        let (t, base_from_camera, whole_view) = match (pose, last_pose) {
            (Some((t, p)), _) => (t, p, true),
            // Seen but cut by the border: the box fills the frame.
            (None, Some(p)) if r.target_sighting().is_some() => {
                if r.log.samples.len() >= 3 || direction < 0.0 || blocked_fwd {
                    break;
                }
                // Approaching cuts the object: forward is blocked too.
                if blocked_back {
                    blocked_fwd = true;
                }
                direction = -1.0;
                // Back up half way along the step that cut it, from where the camera is now
                // (not from the last stop, behind which the arm may be blocked): a view between
                // the two, whole, and with a baseline to the last sample.
                let js = r.platform.read_joints()?;
                let here = r.model.fk(&js.position_rad, 0.0, cam_frame).map_err(|e| {
                    MissionError::Control {
                        message: e.to_string(),
                    }
                })? * mount;
                let forward = (here.translation.vector - p.translation.vector)
                    .dot(&(p.rotation * Vector3::x()));
                if forward > 0.3 * cfg.step_m {
                    step_len = 0.5 * forward;
                    (r.platform.now_s(), here, false)
                } else {
                    (r.platform.now_s(), p, false)
                }
            }
            // Not detected at all from here (too close for the detector, say): with enough
            // samples stop approaching; otherwise back away one step and look again.
            (None, Some(p)) if r.log.samples.len() >= 2 => {
                let _ = p;
                break;
            }
            (None, Some(p)) if direction > 0.0 => {
                direction = -1.0;
                (r.platform.now_s(), p, false)
            }
            _ => {
                return Err(MissionError::LostTarget {
                    mode: Mode::Distance,
                })
            }
        };
        last_pose = Some(base_from_camera);
        if whole_view {
            step_len = cfg.step_m;
            let median = |f: fn(&BoxPx) -> f64| {
                let mut v: Vec<f64> = boxes.iter().map(f).collect();
                v.sort_by(f64::total_cmp);
                v[v.len() / 2]
            };
            let b = BoxPx {
                u_px: median(|b| b.u_px),
                v_px: median(|b| b.v_px),
                w_px: median(|b| b.w_px),
                h_px: median(|b| b.h_px),
            };
            let sample = Sample::new(t, base_from_camera, b);
            // A stop that did not move the camera along its axis adds no baseline, only a repeated
            // measurement that would weigh the fit towards one view: skip it, and give up
            // approaching after two such stops (the arm is at the end of its reach). Only travel
            // along the optical axis counts: at the edge of its reach the arm may slide sideways
            // instead, which changes the view but not the depth.
            // With both ways along the axis blocked, any displacement adds parallax, which the
            // seagrasp estimator (full 3-D poses) uses.
            let moved = r.log.samples.last().is_none_or(|prev| {
                let axis = base_from_camera.rotation * Vector3::x();
                let d =
                    base_from_camera.translation.vector - prev.base_from_camera.translation.vector;
                d.dot(&axis).abs() >= 0.3 * cfg.step_m
                    || (blocked_back && blocked_fwd && d.norm() >= 0.3 * cfg.step_m)
            });
            if !moved {
                stuck += 1;
                if stuck >= 2 && r.log.samples.len() >= 2 {
                    break;
                }
                // Backing away is blocked (the arm is folded against its limits): approach
                // instead, as long as the whole object stays in view.
                if direction < 0.0 {
                    blocked_back = true;
                } else {
                    blocked_fwd = true;
                }
                direction = -direction;
            } else if estimator.push(sample).is_ok() {
                r.log.samples.push(sample);
                r.log.sample_orientations_rad.push(axial_mean(&angles));
                let estimate = estimator.object_estimate().ok();
                r.on_frame.on_sample(&sample, estimate.as_ref());
            }
            last_estimate = estimator.object_estimate().ok().map(|e| e.distance_m);
            r.log.estimated_distance_m.push(last_estimate);
            // Stops: the box fills the frame (back away instead while samples are few or do not
            // yet give an estimate), the estimate says close enough, or enough steps.
            let fills = b.w_px >= cfg.fill_fraction * f64::from(k.width_px)
                || b.h_px >= cfg.fill_fraction * f64::from(k.height_px);
            let close = last_estimate.is_some_and(|d| d < cfg.stop_distance_m);
            let n = r.log.samples.len();
            if fills && n < 3 && direction > 0.0 && !blocked_back && !blocked_fwd {
                direction = -1.0;
            } else if (fills && last_estimate.is_some() && (n >= 3 || (blocked_back && n >= 2)))
                || close
                || step + 1 == cfg.max_steps
            {
                break;
            }
        }
        // Step forward along the optical axis, keeping the target centred. Backing away is
        // rising straight up instead: the camera looks down, so it gains depth, and a 4-DoF
        // arm folded at its base position can rise where it cannot retreat along its axis
        // (which it would turn into a slide sideways, changing the view instead of the depth).
        let start_pos = base_from_camera.translation.vector;
        let axis = base_from_camera.rotation * Vector3::x();
        let rising = direction < 0.0 && cfg.rise_to_back_away;
        let t2 = r.platform.now_s();
        loop {
            let (model, id) = (r.model, r.log.target.as_ref().map(|s| s.track_id));
            let (forward, rise) = if rising {
                (0.0, cfg.approach_speed_m_s)
            } else {
                (direction * cfg.approach_speed_m_s, 0.0)
            };
            let (q, _) = r.tick(Mode::Distance, &mut |_, data, sightings| {
                centred_twist(
                    model, data, cam_frame, &mount, k, &cfg, sightings, id, forward, rise,
                )
            })?;
            let p = r
                .model
                .fk(&q, 0.0, cam_frame)
                .map_err(|e| MissionError::Control {
                    message: e.to_string(),
                })?
                * mount;
            // Stop short of the border (the centring and settling that follow move the box a
            // little): an object nearly filling the view stays whole for its sample.
            let filling = r
                .target_sighting()
                .is_some_and(|s| touches_border(&s.box_px, k, cfg.step_border_margin_px));
            let travelled = if rising {
                (p.translation.vector - start_pos).norm()
            } else {
                direction * (p.translation.vector - start_pos).dot(&axis)
            };
            if (filling && direction > 0.0)
                || travelled >= step_len
                || r.platform.now_s() - t2 > 3.0 * cfg.step_m / cfg.approach_speed_m_s
            {
                break;
            }
        }
    }
    r.span(Mode::Distance, start);
    if cfg.stop_after_distance {
        return Ok(());
    }
    let estimate = estimator
        .object_estimate()
        .map_err(|e| MissionError::Estimate {
            message: e.to_string(),
        })?;
    // 4) Grasp: heading from the image, back-projected onto the horizontal plane through the
    // object.
    let start = r.platform.now_s();
    let p_obj = estimate.position_base_m;
    let last = r.log.samples.last().copied();
    // Every whole view votes: its image orientation, back-projected through its own camera pose
    // onto the plane through the estimated object, gives a heading; the axial mean of those
    // headings is robust to one close-up view that sees only part of the object (a skeleton's
    // tail fan, say). With no sample orientation, fall back to the latest sighting.
    let headings: Vec<f64> = r
        .log
        .samples
        .iter()
        .zip(&r.log.sample_orientations_rad)
        .filter_map(|(s, theta)| {
            image_direction_to_yaw(&cam, &s.base_from_camera, &s.box_px, (*theta)?, p_obj.z)
        })
        .collect();
    let yaw = axial_mean(&headings)
        .or_else(|| {
            let theta = r.target_sighting().and_then(|s| s.orientation_rad)?;
            let s = last?;
            image_direction_to_yaw(&cam, &s.base_from_camera, &s.box_px, theta, p_obj.z)
        })
        .unwrap_or(0.0);
    r.log.grasp_target_base_m = Some([p_obj.x, p_obj.y, p_obj.z]);
    r.log.grasp_yaw_rad = Some(yaw);
    let grip = Point3::from(cfg.grip_point_m);
    let solve = |target: Point3<f64>| -> Result<Vec<f64>, MissionError> {
        let goal = IkGoal {
            frame: r.gripper_frame,
            point_in_frame: grip,
            target,
            axes: vec![],
            rolls: vec![RollGoal {
                about: Vector3::x(),
                hinge: Vector3::y(),
                target: Vector3::new(yaw.cos(), yaw.sin(), 0.0),
                weight: 0.1,
            }],
        };
        let aim = target.y.atan2(target.x);
        let mut best: Option<seagrasp_arm::ik::IkSolution> = None;
        for seed in [
            [aim, 1.0, -2.0, 0.0],
            [aim, 0.5, -1.5, 0.0],
            [aim, 0.2, -1.0, 0.0],
            [aim, 1.2, -2.3, 1.0],
            [aim, 0.8, -1.8, -1.0],
        ] {
            if let Ok(sol) = solve_ik(r.model, &goal, &seed, 1.0, 1e-6, 400) {
                let cost = sol.position_error_m
                    + 0.05 * sol.roll_errors_rad.first().copied().unwrap_or(0.0);
                if best.as_ref().is_none_or(|b| {
                    cost < b.position_error_m
                        + 0.05 * b.roll_errors_rad.first().copied().unwrap_or(0.0)
                }) {
                    best = Some(sol);
                }
            }
        }
        match best {
            Some(s) if s.position_error_m < 0.01 => Ok(s.q),
            Some(s) => Err(MissionError::Unreachable {
                position_error_m: s.position_error_m,
            }),
            None => Err(MissionError::Unreachable {
                position_error_m: f64::INFINITY,
            }),
        }
    };
    let q_grasp = solve(p_obj)?;
    let q_pre = solve(p_obj + Vector3::new(0.0, 0.0, cfg.pregrasp_height_m))?;
    // Open, approach, descend, close.
    r.platform.set_pwm(-1.0)?;
    r.move_to(Mode::Grasp, &q_pre)?;
    r.move_to(Mode::Grasp, &q_grasp)?;
    r.platform.set_pwm(cfg.grip_duty)?;
    let t3 = r.platform.now_s();
    let mut still = 0.0;
    loop {
        r.tick(Mode::Grasp, &mut |q, _, _| Ok(vec![0.0; q.len()]))?;
        let g = r.platform.read_gripper()?;
        still = if g.velocity_rad_s.abs() < 1e-3 {
            still + 1.0 / cfg.search.control_rate_hz
        } else {
            0.0
        };
        if still > 0.3 || r.platform.now_s() - t3 > 5.0 {
            r.log.closed_at_rad = Some(g.angle_rad);
            break;
        }
    }
    r.span(Mode::Grasp, start);
    // 5) Retrieve.
    let start = r.platform.now_s();
    r.move_to(Mode::Retrieve, &q_pre)?;
    r.move_to(Mode::Retrieve, &cfg.deposit_q_rad)?;
    r.platform.set_pwm(-1.0)?;
    r.hold_still(Mode::Retrieve, 1.5)?;
    r.platform.set_pwm(0.0)?;
    r.move_to(Mode::Retrieve, &cfg.search.base_q_rad)?;
    r.span(Mode::Retrieve, start);
    let _ = last_estimate;
    Ok(())
}

/// Joint velocities for moving the camera `forward_m_s` along its optical axis while panning and
/// tilting to centre the sighting of track `id` (no turn when it is not in view).
#[allow(clippy::too_many_arguments)]
fn centred_twist(
    model: &ArmModel,
    data: &mut ArmData,
    camera_frame: usize,
    mount: &Pose,
    k: &seagrasp_geometry::PinholeIntrinsics,
    cfg: &GraspConfig,
    sightings: &[Sighting],
    id: Option<u64>,
    forward_m_s: f64,
    rise_m_s: f64,
) -> Result<Vec<f64>, MissionError> {
    let turn = if forward_m_s == 0.0 && rise_m_s == 0.0 {
        1.0
    } else {
        cfg.step_turn_weight
    };
    let (tilt, pan) = match sightings.iter().find(|x| Some(x.track_id) == id) {
        Some(x) => centring_rates(
            x.box_px.u_px,
            x.box_px.v_px,
            k.fx_px,
            k.fy_px,
            k.cx_px,
            k.cy_px,
            cfg.centre_gain_per_s,
        ),
        None => (0.0, 0.0),
    };
    // Rising: straight up in the base frame (the camera frame's velocity from frame 8's
    // pose, the task frame's rotation being frame 8's composed with the mount), with the
    // lateral rows at full weight so the arm carries it out rather than sliding sideways.
    let (twist, lateral) = if rise_m_s != 0.0 {
        let cam = data
            .frame(camera_frame)
            .map_err(|e| MissionError::Control {
                message: e.to_string(),
            })?
            * mount;
        (
            CameraTwist::moving(&cam, Vector3::z() * rise_m_s, tilt, pan),
            1.0,
        )
    } else {
        (
            CameraTwist {
                forward_m_s,
                tilt_rad_s: tilt,
                pan_rad_s: pan,
                lateral_m_s: [0.0, 0.0],
            },
            cfg.lateral_weight,
        )
    };
    camera_twist_to_joint_velocities(
        model,
        data,
        camera_frame,
        mount,
        &twist,
        TwistWeights { lateral, turn },
        cfg.damping,
    )
    .map_err(|e| MissionError::Control {
        message: e.to_string(),
    })
}

/// True if the box comes within `margin_px` of the image border.
pub fn touches_border(b: &BoxPx, k: &seagrasp_geometry::PinholeIntrinsics, margin_px: f64) -> bool {
    b.u_px - b.w_px / 2.0 < margin_px
        || b.v_px - b.h_px / 2.0 < margin_px
        || b.u_px + b.w_px / 2.0 > f64::from(k.width_px) - 1.0 - margin_px
        || b.v_px + b.h_px / 2.0 > f64::from(k.height_px) - 1.0 - margin_px
}

/// The mean of axial angles (directions modulo π, radians): half the angle of the mean of
/// `(cos 2θ, sin 2θ)`; `None` for no angles or when they cancel (no preferred axis).
pub fn axial_mean(angles_rad: &[f64]) -> Option<f64> {
    let (c, s) = angles_rad.iter().fold((0.0, 0.0), |(c, s), a| {
        (c + (2.0 * a).cos(), s + (2.0 * a).sin())
    });
    let n = angles_rad.len() as f64;
    (n > 0.0 && c.hypot(s) > 1e-6 * n).then(|| 0.5 * s.atan2(c))
}

/// The base-frame yaw of an image direction: two points along `theta_rad` through the box
/// centre, back-projected onto the horizontal plane `z = plane_z_m`.
pub fn image_direction_to_yaw(
    camera: &CameraModel,
    base_from_camera: &Pose,
    b: &BoxPx,
    theta_rad: f64,
    plane_z_m: f64,
) -> Option<f64> {
    let k = &camera.intrinsics;
    let d = 0.25 * b.w_px.max(b.h_px);
    let ray = |u: f64, v: f64| -> Option<Point3<f64>> {
        // Frame 8: x forward, y along u, z along v.
        let dir = base_from_camera.rotation
            * Vector3::new(1.0, (u - k.cx_px) / k.fx_px, (v - k.cy_px) / k.fy_px);
        let o = base_from_camera.translation.vector;
        if dir.z.abs() < 1e-9 {
            return None;
        }
        let t = (plane_z_m - o.z) / dir.z;
        (t > 0.0).then(|| Point3::from(o + dir * t))
    };
    let a = ray(b.u_px - d * theta_rad.cos(), b.v_px - d * theta_rad.sin())?;
    let c = ray(b.u_px + d * theta_rad.cos(), b.v_px + d * theta_rad.sin())?;
    let v = c - a;
    (v.xy().norm() > 1e-9).then(|| v.y.atan2(v.x))
}

#[cfg(test)]
mod axial_tests {
    use super::axial_mean;
    use std::f64::consts::PI;

    #[test]
    fn axial_mean_treats_opposite_directions_as_one_axis() {
        // 0.1 and 0.1 + π are the same axis; -0.1 and 0.3 average to 0.1.
        let m = axial_mean(&[0.1, 0.1 + PI, -0.1, 0.3]).unwrap();
        assert!((m - 0.1).abs() < 1e-12, "{m}");
        // Across the ±π/2 wrap: 1.5 and -1.5 (= 1.6416 mod π) average to π/2 (mod π).
        let m = axial_mean(&[1.5, -1.5]).unwrap();
        assert!(((m.rem_euclid(PI)) - PI / 2.0).abs() < 1e-12, "{m}");
        // Perpendicular axes cancel; no angles give nothing.
        assert!(axial_mean(&[0.0, PI / 2.0]).is_none());
        assert!(axial_mean(&[]).is_none());
    }
}
