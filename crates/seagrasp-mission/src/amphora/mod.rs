//! Paper 2 §5.3 on the HAL: a free-floating vehicle with an arm (Girona 500 + ECA ARM 5E)
//! finds an amphora on the floor of a tank with its laser scanner, grasps it and surfaces with
//! it.
//!
//! Phases ([`Phase`]), each with a time budget; any failure aborts with a reason
//! ([`AbortReason`]), opens nothing it holds, stops the arm and the thrusters:
//!
//! 1. **Search**: hold the survey depth and fly to a viewpoint short of the search area the
//!    operator gave, facing it, scanning; done when the amphora's pose is registered with a
//!    small enough uncertainty and its orientation is confirmed against the fit half a turn
//!    round ([`perception`]).
//! 2. **Approach**: fly the vehicle (arm in its ready posture) to where the pre-grasp pose is
//!    in the arm's comfortable reach, still scanning.
//! 3. **Pre-grasp**: the task-priority controller ([`control`]) moves the claw to the pre-grasp
//!    pose: aligned with the grasp pose, 0.2 m back along its z (paper 2 §5.3), the goal
//!    recomputed from every new registration.
//! 4. **Grasp**: the claw descends along the grasp pose's z to the grasp pose.
//! 5. **Close**: the claw closes while the controller holds the pose.
//! 6. **Surface**: the vehicle rises to the surface with the arm holding its joints.
//!
//! The paper defers the task-priority controller to its ref. [15] and the grasp pose to [29];
//! what this module does in their place is said where it is done ([`control`],
//! `seagrasp_cloud`'s grasp pose).

pub mod control;
pub mod navigation;
pub mod perception;

use crate::MissionError;
pub use control::{UvmsController, UvmsControllerConfig, UvmsTick};
use nalgebra::{Point3, UnitQuaternion, Vector3};
use navigation::NavigationAdapter;
pub use perception::{ObjectEstimate, PerceptionConfig, ScanPerception};
use seagrasp_arm::ArmModel;
use seagrasp_cloud::{Capsule, ModelCloud};
use seagrasp_geometry::Pose;
use seagrasp_hal::{ArmDriver, Clock, GripperDriver, LaserScannerSource, VehicleDriver};
use seagrasp_nav::NavConfig;
use seagrasp_scanner::{Scanner, Triangulation};
use seagrasp_vehicle::VehicleModel;
use serde::Serialize;
use std::sync::Arc;

/// The mission's phases.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Phase {
    /// Waiting for the navigation filter's first fix.
    Init,
    /// Flying to the viewpoint and scanning until the object is registered.
    Search,
    /// Flying the vehicle to where the pre-grasp pose is in reach.
    Approach,
    /// The claw to the pre-grasp pose (task priority).
    PreGrasp,
    /// The claw down to the grasp pose.
    Grasp,
    /// Closing the claw.
    Close,
    /// Rising to the surface.
    Surface,
}

impl Phase {
    /// Lower-case name.
    pub fn name(self) -> &'static str {
        match self {
            Phase::Init => "init",
            Phase::Search => "search",
            Phase::Approach => "approach",
            Phase::PreGrasp => "pre-grasp",
            Phase::Grasp => "grasp",
            Phase::Close => "close",
            Phase::Surface => "surface",
        }
    }
}

/// Why a mission stopped short.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "kebab-case")]
#[non_exhaustive]
pub enum AbortReason {
    /// A phase ran out of time.
    Timeout {
        /// The phase.
        phase: Phase,
        /// Seconds spent in it.
        elapsed_s: f64,
    },
    /// The object was never registered well enough.
    NotFound {
        /// What the last processing said.
        last: String,
    },
    /// The estimate's uncertainty stayed above the threshold for a grasp.
    Uncertain {
        /// Position σ, metres.
        position_sigma_m: f64,
        /// Rotation σ, radians.
        rotation_sigma_rad: f64,
    },
    /// No grasp candidate is reachable.
    Unreachable {
        /// Why.
        reason: String,
    },
    /// The claw closed on nothing (its opening went below the closed threshold).
    MissedGrasp {
        /// The claw's final opening, radians.
        opening_rad: f64,
    },
    /// The controller produced a command it refused to send.
    BadCommand {
        /// What was wrong.
        reason: String,
    },
}

impl std::fmt::Display for AbortReason {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            AbortReason::Timeout { phase, elapsed_s } => {
                write!(f, "{} timed out after {elapsed_s:.1} s", phase.name())
            }
            AbortReason::NotFound { last } => write!(f, "amphora not found ({last})"),
            AbortReason::Uncertain {
                position_sigma_m,
                rotation_sigma_rad,
            } => write!(
                f,
                "pose too uncertain for a grasp (σ {:.1} mm, {:.2}°)",
                position_sigma_m * 1e3,
                rotation_sigma_rad.to_degrees()
            ),
            AbortReason::Unreachable { reason } => write!(f, "grasp unreachable: {reason}"),
            AbortReason::MissedGrasp { opening_rad } => {
                write!(f, "claw closed on nothing (opening {opening_rad:.2} rad)")
            }
            AbortReason::BadCommand { reason } => write!(f, "refused command: {reason}"),
        }
    }
}

/// The object and how to grasp it.
#[derive(Debug, Clone)]
pub struct ObjectSpec {
    /// The model cloud (object frame) the scans are registered to.
    pub model: ModelCloud,
    /// Grasp frames on the object (object frame): z the approach direction into the object, y
    /// the claw's closing direction.
    pub grasp_frames: Vec<Pose>,
}

/// The operator's search area (paper 2 §5.3: the tank; the object lies somewhere in it).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SearchArea {
    /// Centre in `{N}` (north, east), metres.
    pub centre_ne_m: [f64; 2],
    /// Half the side of the square area, metres.
    pub half_size_m: f64,
}

/// Everything the mission needs.
#[derive(Debug, Clone)]
pub struct AmphoraMissionConfig {
    /// The arm on the vehicle.
    pub arm: Arc<ArmModel>,
    /// The arm base's pose in the vehicle body frame.
    pub vehicle_from_arm_base: Pose,
    /// Frame index of the claw (the ECA ARM 5E: the point midway between the jaw hinges).
    pub claw_frame: usize,
    /// The grasp point and axes relative to the claw frame (`claw_from_tool`): z the
    /// approach, y the jaws' closing direction, the origin where the grasped neck's axis sits.
    pub claw_tool: Pose,
    /// The vehicle (its thrusters, for allocation; its damping, for the velocity controller).
    pub vehicle: Arc<VehicleModel>,
    /// The scanner's model (calibrated) and how its points are triangulated.
    pub scanner: Scanner,
    /// Triangulation method.
    pub triangulation: Triangulation,
    /// The scan pipeline.
    pub perception: PerceptionConfig,
    /// The navigation filter.
    pub nav: NavConfig,
    /// The controllers.
    pub control: UvmsControllerConfig,
    /// The object.
    pub object: ObjectSpec,
    /// Where to look.
    pub search: SearchArea,
    /// Depth of the search, metres.
    pub survey_depth_m: f64,
    /// How far the search lanes run past the area on both sides, metres (the scanner's
    /// footprint trails the vehicle).
    pub viewpoint_standoff_m: f64,
    /// Where the scanner's footprint centre lies ahead of the vehicle origin at the survey
    /// depth, metres (negative: aft).
    pub footprint_offset_m: f64,
    /// Where the scanner's footprint centre lies to starboard of the vehicle origin at the
    /// survey depth, metres (negative: to port; a triangulating scanner's footprint is off
    /// centre across its baseline).
    pub footprint_lateral_m: f64,
    /// Distance of the pre-grasp pose back along the grasp pose's z (paper 2 §5.3: ≈ 0.2 m).
    pub pre_grasp_back_off_m: f64,
    /// The arm's stowed posture for the search and the transit (folded up, clear of the
    /// floor and the object).
    pub stow_q_rad: Vec<f64>,
    /// Largest angle of a grasp's approach from straight down, radians.
    pub max_grasp_tilt_rad: f64,
    /// The arm's ready posture (the approach, and the reference the vehicle is placed for).
    pub ready_q_rad: Vec<f64>,
    /// Largest position σ of the estimate for a grasp, metres.
    pub max_position_sigma_m: f64,
    /// Largest rotation σ of the estimate for a grasp, radians.
    pub max_rotation_sigma_rad: f64,
    /// Registrations needed before the approach.
    pub min_updates: usize,
    /// Claw position tolerance to finish a reaching phase, metres.
    pub reach_tolerance_m: f64,
    /// Claw orientation tolerance to finish a reaching phase, radians.
    pub reach_tolerance_rad: f64,
    /// Speed of the final descent along the grasp z, m/s.
    pub descent_speed_m_s: f64,
    /// The claw's opening when fully open, radians.
    pub claw_open_rad: f64,
    /// Below this opening after closing the claw holds nothing, radians.
    pub claw_empty_rad: f64,
    /// Time the claw takes to close, seconds.
    pub close_time_s: f64,
    /// Depth at which the vehicle has surfaced, metres.
    pub surface_depth_m: f64,
    /// Radius of the arm's link capsules for the self-filter, metres.
    pub link_radius_m: f64,
    /// Time budget of each phase, seconds (search, approach, pre-grasp, grasp, close,
    /// surface).
    pub budgets_s: [f64; 6],
    /// Control period, seconds.
    pub control_period_s: f64,
    /// Process the scan window after this many frames (one sweep).
    pub frames_per_update: usize,
}

/// What the mission reports at every control tick (for logs and plots).
pub trait AmphoraObserver {
    /// A control tick.
    fn tick(&mut self, tick: &UvmsTick) {
        let _ = tick;
    }
    /// A frame's points in `{N}` (after the self-filter).
    fn scan(&mut self, t_s: f64, points: &[Point3<f64>]) {
        let _ = (t_s, points);
    }
    /// The scan window was processed.
    fn processed(&mut self, t_s: f64, report: &perception::ScanReport) {
        let _ = (t_s, report);
    }
    /// A new estimate of the object.
    fn estimate(&mut self, estimate: &ObjectEstimate) {
        let _ = estimate;
    }
    /// A phase began.
    fn phase(&mut self, t_s: f64, phase: Phase) {
        let _ = (t_s, phase);
    }
}

/// An observer that keeps nothing.
#[derive(Debug, Clone, Copy, Default)]
pub struct NoObserver;

impl AmphoraObserver for NoObserver {}

/// How a mission went.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct AmphoraOutcome {
    /// `None` when the vehicle surfaced holding the object.
    pub abort: Option<AbortReason>,
    /// Start time of every phase entered, seconds.
    pub phases: Vec<(Phase, f64)>,
    /// The estimate the claw closed on (the last of the descent).
    #[serde(skip)]
    pub final_estimate: Option<ObjectEstimate>,
    /// `tank_from_odom` when the claw closed (see [`navigation`]): the estimate and the
    /// vehicle pose above are in the odometry frame.
    #[serde(skip)]
    pub world_from_odom: Option<Pose>,
    /// The odometry's vehicle pose when the claw closed on it (`odom_from_{B}`).
    #[serde(skip)]
    pub final_nav_pose: Option<Pose>,
    /// The grasp pose the descent was flown to (`{N}_from_claw`).
    #[serde(skip)]
    pub grasp_pose: Option<Pose>,
    /// Time of the start of the descent, seconds.
    pub descent_start_s: Option<f64>,
    /// Time the final estimate was taken (the end of the descent), seconds.
    pub final_estimate_s: Option<f64>,
    /// Time the claw was commanded to close, seconds.
    pub close_s: Option<f64>,
    /// Time the vehicle surfaced, seconds.
    pub surfaced_s: Option<f64>,
    /// Registrations accepted.
    pub registrations: usize,
    /// Control ticks.
    pub ticks: usize,
    /// Frames measured.
    pub frames: usize,
}

fn check_config(c: &AmphoraMissionConfig) -> Result<(), MissionError> {
    let bad = |field: &'static str, v: f64, reason: &'static str| MissionError::Config {
        field,
        value: v.to_string(),
        reason,
    };
    let pos = |field: &'static str, v: f64| {
        if v.is_finite() && v > 0.0 {
            Ok(())
        } else {
            Err(bad(field, v, "must be positive"))
        }
    };
    pos("control_period_s", c.control_period_s)?;
    pos("pre_grasp_back_off_m", c.pre_grasp_back_off_m)?;
    pos("descent_speed_m_s", c.descent_speed_m_s)?;
    pos("reach_tolerance_m", c.reach_tolerance_m)?;
    pos("reach_tolerance_rad", c.reach_tolerance_rad)?;
    pos("close_time_s", c.close_time_s)?;
    for b in c.budgets_s {
        pos("budgets_s", b)?;
    }
    if c.stow_q_rad.len() != c.arm.dof() {
        return Err(bad(
            "stow_q_rad",
            c.stow_q_rad.len() as f64,
            "needs one value per joint",
        ));
    }
    if c.ready_q_rad.len() != c.arm.dof() {
        return Err(bad(
            "ready_q_rad",
            c.ready_q_rad.len() as f64,
            "needs one value per joint",
        ));
    }
    if c.object.grasp_frames.is_empty() {
        return Err(bad(
            "object.grasp_frames",
            0.0,
            "needs at least one grasp frame",
        ));
    }
    if c.claw_frame > c.arm.max_frame() {
        return Err(bad(
            "claw_frame",
            c.claw_frame as f64,
            "beyond the arm's frames",
        ));
    }
    if c.frames_per_update == 0 {
        return Err(bad("frames_per_update", 0.0, "must be at least 1"));
    }
    Ok(())
}

/// The mission's running state.
struct Run<'a, P, O: ?Sized> {
    platform: &'a mut P,
    config: &'a AmphoraMissionConfig,
    observer: &'a mut O,
    nav: NavigationAdapter,
    perception: ScanPerception,
    controller: UvmsController,
    outcome: AmphoraOutcome,
    frames_since_update: usize,
    phase: Phase,
    phase_start_s: f64,
}

/// Why a phase loop ended early.
enum Stop {
    Abort(AbortReason),
    Error(MissionError),
}

impl From<MissionError> for Stop {
    fn from(e: MissionError) -> Self {
        Stop::Error(e)
    }
}

impl From<seagrasp_hal::HalError> for Stop {
    fn from(e: seagrasp_hal::HalError) -> Self {
        Stop::Error(MissionError::Hal(e))
    }
}

/// What a control tick should do.
#[derive(Debug, Clone)]
enum Goal {
    /// Hold or fly the vehicle to a pose (north, east, depth, yaw) with the arm at `q`.
    Vehicle {
        ned: Vector3<f64>,
        yaw: f64,
        q: Vec<f64>,
    },
    /// The claw to this pose, whole-body task priority.
    Claw { target: Pose },
    /// Rise at this speed with the arm's joints held.
    Rise { speed_m_s: f64 },
}

impl<P, O> Run<'_, P, O>
where
    P: Clock + ArmDriver + GripperDriver + VehicleDriver + LaserScannerSource,
    O: AmphoraObserver + ?Sized,
{
    fn enter(&mut self, phase: Phase) {
        let t = self.platform.now_s();
        self.phase = phase;
        self.phase_start_s = t;
        self.outcome.phases.push((phase, t));
        self.observer.phase(t, phase);
    }

    fn budget(&self) -> f64 {
        let i = match self.phase {
            Phase::Init | Phase::Search => 0,
            Phase::Approach => 1,
            Phase::PreGrasp => 2,
            Phase::Grasp => 3,
            Phase::Close => 4,
            Phase::Surface => 5,
        };
        self.config.budgets_s[i]
    }

    fn check_time(&self) -> Result<(), Stop> {
        let elapsed = self.platform.now_s() - self.phase_start_s;
        if elapsed > self.budget() {
            return Err(Stop::Abort(AbortReason::Timeout {
                phase: self.phase,
                elapsed_s: elapsed,
            }));
        }
        Ok(())
    }

    /// The arm's links as capsules in `{N}` for the self-filter, from the measured joints and
    /// the navigation pose.
    fn arm_capsules(&self, world_from_body: &Pose, q: &[f64]) -> Vec<Capsule> {
        let base = world_from_body * self.config.vehicle_from_arm_base;
        let mut out = Vec::new();
        let Ok(frames) = self.controller.frames(q) else {
            return out;
        };
        let mut prev = base * Point3::origin();
        for f in frames.iter().skip(1) {
            let p = base * (f * Point3::origin());
            if (p - prev).norm() > 1e-6 {
                out.push(Capsule {
                    a: prev,
                    b: p,
                    radius_m: self.config.link_radius_m,
                });
                prev = p;
            }
        }
        out
    }

    /// Reads the sensors, measures new frames, commands one tick towards `goal`, sleeps.
    fn tick(&mut self, goal: &Goal) -> Result<UvmsTick, Stop> {
        let readings = self.platform.read_navigation()?;
        self.nav.process(&readings)?;
        let joints = self.platform.read_joints()?;
        let q = joints.position_rad.clone();
        let frames = self.platform.take_frames()?;
        let now = self.platform.now_s();
        if let Some(nav) = self.nav.odometry() {
            for f in &frames {
                // The vehicle where it was at the frame's own time: the navigation's pose
                // taken back along its velocity (the frames of a sweep are taken while moving).
                let world_from_body = nav.pose_at(f.t_s);
                let caps = self.arm_capsules(&world_from_body, &q);
                let w_c = world_from_body * self.platform.mount();
                let pts = self.perception.add_frame(f, &w_c, &caps);
                self.observer.scan(f.t_s, &pts);
                self.outcome.frames += 1;
                self.frames_since_update += 1;
            }
            if self.frames_since_update >= self.config.frames_per_update
                && !matches!(self.phase, Phase::Close | Phase::Surface)
            {
                self.frames_since_update = 0;
                let up = -Vector3::z();
                let registered = self.perception.process(now, &up).registered;
                self.observer.processed(now, self.perception.last_report());
                if registered {
                    self.outcome.registrations += 1;
                    if let Some(e) = self.perception.estimate() {
                        self.observer.estimate(e);
                    }
                }
            }
        }
        let Some(nav) = self.nav.odometry() else {
            // Not initialised: hold still.
            self.platform
                .command_thrusts(&vec![0.0; self.platform.thruster_count()])?;
            self.platform.command_velocities(&vec![0.0; q.len()])?;
            self.platform.sleep(self.config.control_period_s)?;
            return Ok(UvmsTick::idle(now, self.phase));
        };
        let dt = self.config.control_period_s;
        let tick = match goal {
            Goal::Vehicle { ned, yaw, q: q_ref } => self
                .controller
                .vehicle_step(&nav, &q, ned, *yaw, q_ref, dt, self.phase),
            Goal::Claw { target } => {
                let q_ref = self.config.ready_q_rad.clone();
                self.controller
                    .claw_step(&nav, &q, target, &q_ref, dt, self.phase)
            }
            Goal::Rise { speed_m_s } => self
                .controller
                .rise_step(&nav, &q, *speed_m_s, dt, self.phase),
        }
        .map_err(Stop::Error)?;
        if let Some(reason) = tick.bad_command() {
            return Err(Stop::Abort(AbortReason::BadCommand { reason }));
        }
        self.platform.command_thrusts(&tick.thrust_n)?;
        self.platform.command_velocities(&tick.qdot_rad_s)?;
        self.observer.tick(&tick);
        self.outcome.ticks += 1;
        self.platform.sleep(dt)?;
        Ok(tick)
    }

    fn stop_all(&mut self) {
        let n = self.platform.thruster_count();
        let dof = self.config.arm.dof();
        let _ = self.platform.command_thrusts(&vec![0.0; n]);
        let _ = self.platform.command_velocities(&vec![0.0; dof]);
    }

    fn estimate_ok(&self) -> Option<&ObjectEstimate> {
        let c = self.config;
        self.perception.estimate().filter(|e| {
            e.updates >= c.min_updates
                && e.orientation_margin >= c.perception.half_turn_threshold
                && e.position_sigma_m() <= c.max_position_sigma_m
                && e.rotation_sigma_rad() <= c.max_rotation_sigma_rad
        })
    }

    /// The grasp pose and the vehicle pose it is flown from, for the current estimate.
    fn plan_grasp(
        &self,
        estimate: &ObjectEstimate,
        vehicle_yaw: f64,
    ) -> Result<(Pose, Pose), Stop> {
        let c = self.config;
        let body_from_claw = self
            .controller
            .body_from_claw(&c.ready_q_rad)
            .map_err(Stop::Error)?;
        // Of the candidates (both ways along the neck), the one whose claw x points the way the
        // ready posture's claw x does with the vehicle at its yaw now: the wrist then turns
        // least.
        let preferred = UnitQuaternion::from_euler_angles(0.0, 0.0, vehicle_yaw)
            * (body_from_claw.rotation * Vector3::x());
        let constraints = seagrasp_cloud::GraspConstraints {
            up: -Vector3::z(),
            max_tilt_rad: c.max_grasp_tilt_rad,
        };
        let choice = seagrasp_cloud::choose_grasp(
            &estimate.pose,
            &c.object.grasp_frames,
            &constraints,
            |g| {
                let x = g.rotation * Vector3::x();
                x.x * preferred.x + x.y * preferred.y >= 0.0
            },
        )
        .map_err(|e| {
            Stop::Abort(AbortReason::Unreachable {
                reason: e.to_string(),
            })
        })?;
        let grasp = choice.pose;
        // The vehicle where the ready posture puts the claw on the pre-grasp pose, level.
        let pre = seagrasp_cloud::pre_grasp(&grasp, c.pre_grasp_back_off_m);
        let w_b = pre * body_from_claw.inverse();
        let fwd = w_b.rotation * Vector3::x();
        let yaw = fwd.y.atan2(fwd.x);
        let level = Pose::from_parts(
            w_b.translation,
            UnitQuaternion::from_euler_angles(0.0, 0.0, yaw),
        );
        Ok((grasp, level))
    }

    fn run(&mut self) -> Result<(), Stop> {
        let c = self.config;
        // Init: wait for the navigation filter.
        self.enter(Phase::Init);
        let ready = c.ready_q_rad.clone();
        let stow = c.stow_q_rad.clone();
        while self.nav.odometry().is_none() {
            self.check_time()?;
            let hold = Goal::Rise { speed_m_s: 0.0 };
            self.tick(&hold)?;
        }
        let start = match self.nav.estimate() {
            Some(n) => n.position_ned(),
            None => Vector3::zeros(),
        };
        // Search: a lawnmower over the area at the survey depth, lanes along the line from
        // the start to the area's centre, extended by the scanner's trailing footprint.
        self.enter(Phase::Search);
        self.platform.set_pwm(-1.0)?;
        let lanes = search_lanes(&c.search, &start, c.viewpoint_standoff_m, c.survey_depth_m);
        let mut leg = 0;
        loop {
            self.check_time().map_err(|s| match s {
                Stop::Abort(AbortReason::Timeout { .. }) => Stop::Abort(AbortReason::NotFound {
                    last: self
                        .perception
                        .last_report()
                        .rejected
                        .clone()
                        .unwrap_or_else(|| "nothing registered".into()),
                }),
                other => other,
            })?;
            let (lane_target, lane_yaw) = lanes[leg % lanes.len()];
            // The lanes are in the tank frame; the mission flies in the odometry frame.
            let (mut target, mut yaw) = match self.nav.world_from_odom() {
                Some(w_o) => {
                    let p = w_o.inverse_transform_point(&Point3::from(lane_target));
                    let (_, _, dyaw) = w_o.rotation.euler_angles();
                    (p.coords, wrap(lane_yaw - dyaw))
                }
                None => (lane_target, lane_yaw),
            };
            // A cluster of the object's size: hover with the scanner's footprint on it until
            // the registration settles (scans taken while moving fast smear).
            let hover = self.perception.candidate().zip(self.nav.odometry());
            if let Some(((cand, axis), n)) = &hover {
                // Along the object's axis: the footprint is longest along the track (the
                // camera's and the laser fan's field), so the whole object fits in it.
                let along = [*axis, axis + std::f64::consts::PI];
                yaw = if wrap(along[0] - n.yaw()).abs() <= wrap(along[1] - n.yaw()).abs() {
                    wrap(along[0])
                } else {
                    wrap(along[1])
                };
                let rot = UnitQuaternion::from_euler_angles(0.0, 0.0, yaw);
                let t = cand.coords
                    - rot * Vector3::new(c.footprint_offset_m, c.footprint_lateral_m, 0.0);
                target = Vector3::new(t.x, t.y, c.survey_depth_m);
            }
            let goal = Goal::Vehicle {
                ned: target,
                yaw,
                q: stow.clone(),
            };
            self.tick(&goal)?;
            if self.estimate_ok().is_some() {
                break;
            }
            if let Some(n) = self.nav.odometry() {
                let e = n.position_ned() - target;
                // Way-points are passed, not stopped at (the footprint covers the corners).
                if hover.is_none() && e.norm() < 0.4 {
                    leg += 1;
                }
            }
        }
        // Approach: the vehicle (arm stowed) to where the ready posture reaches the pre-grasp
        // pose, then the arm unfolds to the ready posture there.
        self.enter(Phase::Approach);
        let mut unfolding = false;
        loop {
            self.check_time()?;
            let Some(est) = self.perception.estimate().cloned() else {
                return Err(Stop::Abort(AbortReason::NotFound {
                    last: "estimate lost".into(),
                }));
            };
            let yaw_now = self.nav.odometry().map_or(0.0, |n| n.yaw());
            let (_, vehicle) = self.plan_grasp(&est, yaw_now)?;
            let t = vehicle.translation.vector;
            let fwd = vehicle.rotation * Vector3::x();
            let vyaw = fwd.y.atan2(fwd.x);
            let goal = Goal::Vehicle {
                ned: t,
                yaw: vyaw,
                q: if unfolding {
                    ready.clone()
                } else {
                    stow.clone()
                },
            };
            let tick = self.tick(&goal)?;
            if let Some(n) = self.nav.odometry() {
                let e = n.position_ned() - t;
                let yaw_err = wrap(n.yaw() - vyaw).abs();
                let there = e.norm() < 0.05 && yaw_err < 3f64.to_radians() && n.speed() < 0.03;
                if there && !unfolding {
                    unfolding = true;
                } else if unfolding && tick.posture_error_rad < 0.03 && e.norm() < 0.05 {
                    break;
                }
            }
        }
        // Pre-grasp: whole-body task priority to the pre-grasp pose, goal from every update.
        self.enter(Phase::PreGrasp);
        let mut settled = 0.0;
        let mut smooth = ErrorFilter::new(c.control_period_s);
        loop {
            self.check_time()?;
            let Some(est) = self.perception.estimate().cloned() else {
                return Err(Stop::Abort(AbortReason::NotFound {
                    last: "estimate lost".into(),
                }));
            };
            let yaw_now = self.nav.odometry().map_or(0.0, |n| n.yaw());
            let (grasp, _) = self.plan_grasp(&est, yaw_now)?;
            let pre = seagrasp_cloud::pre_grasp(&grasp, c.pre_grasp_back_off_m);
            let tick = self.tick(&Goal::Claw { target: pre })?;
            let (e_m, e_rad) = smooth.update(tick.claw_error_m, tick.claw_error_rad);
            if e_m < c.reach_tolerance_m && e_rad < c.reach_tolerance_rad {
                settled += c.control_period_s;
            } else {
                settled = 0.0;
            }
            if settled >= 0.5 {
                break;
            }
        }
        // Grasp: descend along the grasp z, the goal recomputed from every new registration
        // (the scans keep coming; the self-filter takes the claw out of them), so that the
        // claw follows the amphora as the vehicle sees it now, navigation drift included.
        if self.estimate_ok().is_none() {
            let e = self.perception.estimate();
            return Err(Stop::Abort(AbortReason::Uncertain {
                position_sigma_m: e.map_or(f64::INFINITY, ObjectEstimate::position_sigma_m),
                rotation_sigma_rad: e.map_or(f64::INFINITY, ObjectEstimate::rotation_sigma_rad),
            }));
        }
        self.enter(Phase::Grasp);
        self.outcome.descent_start_s = Some(self.platform.now_s());
        let t0 = self.platform.now_s();
        let mut settled = 0.0;
        let mut smooth = ErrorFilter::new(c.control_period_s);
        let mut grasp;
        loop {
            self.check_time()?;
            let Some(est) = self.perception.estimate().cloned() else {
                return Err(Stop::Abort(AbortReason::NotFound {
                    last: "estimate lost".into(),
                }));
            };
            let yaw_now = self.nav.odometry().map_or(0.0, |n| n.yaw());
            grasp = self.plan_grasp(&est, yaw_now)?.0;
            let travelled = (self.platform.now_s() - t0) * c.descent_speed_m_s;
            let back = (c.pre_grasp_back_off_m - travelled).max(0.0);
            let target = seagrasp_cloud::pre_grasp(&grasp, back);
            let tick = self.tick(&Goal::Claw { target })?;
            let (e_m, e_rad) = smooth.update(tick.claw_error_m, tick.claw_error_rad);
            if back == 0.0 && e_m < 0.5 * c.reach_tolerance_m && e_rad < c.reach_tolerance_rad {
                settled += c.control_period_s;
            } else if back == 0.0 {
                settled = 0.0;
            }
            if settled >= 0.5 {
                self.outcome.final_estimate = Some(est);
                self.outcome.grasp_pose = Some(grasp);
                self.outcome.final_nav_pose = self.nav.odometry().map(|n| n.pose());
                self.outcome.world_from_odom = self.nav.world_from_odom();
                self.outcome.final_estimate_s = Some(self.platform.now_s());
                break;
            }
        }
        // Close, holding the pose.
        self.enter(Phase::Close);
        self.outcome.close_s = Some(self.platform.now_s());
        self.platform.set_pwm(1.0)?;
        let t0 = self.platform.now_s();
        while self.platform.now_s() - t0 < c.close_time_s {
            self.check_time()?;
            self.tick(&Goal::Claw { target: grasp })?;
        }
        let claw = self.platform.read_gripper()?;
        if claw.angle_rad < c.claw_empty_rad {
            return Err(Stop::Abort(AbortReason::MissedGrasp {
                opening_rad: claw.angle_rad,
            }));
        }
        // Surface with it.
        self.enter(Phase::Surface);
        loop {
            self.check_time()?;
            self.tick(&Goal::Rise { speed_m_s: 0.3 })?;
            if self
                .nav
                .estimate()
                .is_some_and(|n| n.position_ned().z <= c.surface_depth_m)
            {
                break;
            }
        }
        self.outcome.surfaced_s = Some(self.platform.now_s());
        Ok(())
    }
}

/// The way-points of the search: five lanes across the area (north–south or east–west, the
/// one facing the start), each extended by `overrun_m` at both ends (the scanner looks aft),
/// at `depth_m`, with the heading along the lane.
fn search_lanes(
    area: &SearchArea,
    start: &Vector3<f64>,
    overrun_m: f64,
    depth_m: f64,
) -> Vec<(Vector3<f64>, f64)> {
    let c = Vector3::new(area.centre_ne_m[0], area.centre_ne_m[1], depth_m);
    let d = c - Vector3::new(start.x, start.y, depth_m);
    // Lanes run along the axis nearer the start's direction, starting at the near end.
    let along = if d.x.abs() >= d.y.abs() {
        Vector3::new(d.x.signum(), 0.0, 0.0)
    } else {
        Vector3::new(0.0, d.y.signum(), 0.0)
    };
    let across = Vector3::new(-along.y, along.x, 0.0);
    let h = area.half_size_m;
    let reach = h + overrun_m;
    let heading = |v: &Vector3<f64>| v.y.atan2(v.x);
    // Five lanes h / 2 apart, the outer ones on the area's edges (the scanner's footprint is
    // ≈ 0.8 m wide from the survey depth: an object whose middle is on the edge is seen whole).
    let mut out = Vec::new();
    for (k, off) in [-h, -0.5 * h, 0.0, 0.5 * h, h].iter().enumerate() {
        // One heading throughout (the vehicle backs along the return lanes: no turns).
        let dir = if k % 2 == 0 { along } else { -along };
        out.push((c - dir * reach + across * *off, heading(&along)));
        out.push((c + dir * reach + across * *off, heading(&along)));
    }
    out
}

/// A first-order low-pass of the claw's pose error, for deciding that a reach has settled:
/// the error is computed through the navigation's attitude, whose noise the claw's 1.8 m
/// lever arm below the vehicle turns into centimetres from one tick to the next.
struct ErrorFilter {
    alpha: f64,
    state: Option<(f64, f64)>,
}

impl ErrorFilter {
    /// Time constant of the filter, seconds.
    const TAU_S: f64 = 0.2;

    fn new(dt_s: f64) -> Self {
        Self {
            alpha: dt_s / (Self::TAU_S + dt_s),
            state: None,
        }
    }

    /// The filtered (metres, radians) after one more sample.
    fn update(&mut self, e_m: f64, e_rad: f64) -> (f64, f64) {
        let next = match self.state {
            None => (e_m, e_rad),
            Some((m, r)) => (m + self.alpha * (e_m - m), r + self.alpha * (e_rad - r)),
        };
        self.state = Some(next);
        next
    }
}

fn wrap(a: f64) -> f64 {
    let t = std::f64::consts::TAU;
    (a + std::f64::consts::PI).rem_euclid(t) - std::f64::consts::PI
}

/// Runs the amphora mission (module docs) on `platform`.
///
/// # Errors
/// [`MissionError::Config`] for a bad configuration; [`MissionError::Hal`] when the platform
/// fails. A mission that stops short for a reason of its own (time, a lost object, an
/// unreachable grasp) is not an error: its [`AmphoraOutcome::abort`] says why, and the arm and
/// thrusters are stopped.
pub fn run_amphora_mission<P, O>(
    platform: &mut P,
    config: &AmphoraMissionConfig,
    observer: &mut O,
) -> Result<AmphoraOutcome, MissionError>
where
    P: Clock + ArmDriver + GripperDriver + VehicleDriver + LaserScannerSource,
    O: AmphoraObserver + ?Sized,
{
    check_config(config)?;
    let controller = UvmsController::new(
        config.arm.clone(),
        config.vehicle_from_arm_base,
        config.claw_frame,
        config.claw_tool,
        config.vehicle.clone(),
        config.control.clone(),
        config.control_period_s,
    )?;
    let perception = ScanPerception::new(
        config.perception.clone(),
        config.scanner.clone(),
        config.triangulation.clone(),
        config.object.model.clone(),
    );
    let nav = NavigationAdapter::new(config.nav.clone())?;
    let mut run = Run {
        platform,
        config,
        observer,
        nav,
        perception,
        controller,
        outcome: AmphoraOutcome {
            abort: None,
            phases: Vec::new(),
            final_estimate: None,
            final_nav_pose: None,
            world_from_odom: None,
            grasp_pose: None,
            descent_start_s: None,
            final_estimate_s: None,
            close_s: None,
            surfaced_s: None,
            registrations: 0,
            ticks: 0,
            frames: 0,
        },
        frames_since_update: 0,
        phase: Phase::Init,
        phase_start_s: 0.0,
    };
    match run.run() {
        Ok(()) => {
            run.stop_all();
            Ok(run.outcome)
        }
        Err(Stop::Abort(reason)) => {
            run.stop_all();
            run.outcome.abort = Some(reason);
            Ok(run.outcome)
        }
        Err(Stop::Error(e)) => {
            run.stop_all();
            Err(e)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn error_filter_is_a_first_order_low_pass() {
        // dt = 0.05 s, τ = 0.2 s: α = 0.05 / 0.25 = 0.2. The first sample passes unchanged; a
        // unit step after it reaches 1 − 0.8ⁿ after n samples.
        let mut f = ErrorFilter::new(0.05);
        assert_eq!(f.update(0.0, 0.0), (0.0, 0.0));
        let mut expected = 0.0;
        for n in 1..=20 {
            let (m, r) = f.update(1.0, 2.0);
            expected = 1.0 - 0.8f64.powi(n);
            assert!((m - expected).abs() < 1e-12, "step {n}: {m} vs {expected}");
            assert!((r - 2.0 * expected).abs() < 1e-12);
        }
        assert!(expected > 0.98);
    }

    #[test]
    fn search_lanes_cover_the_area_edge_to_edge() {
        // Area centred (1, 2), half side 1 m, start due south-west but farther north: lanes run
        // north, 0.5 m apart from east 1 to east 3, each overrunning by 0.5 m.
        let area = SearchArea {
            centre_ne_m: [1.0, 2.0],
            half_size_m: 1.0,
        };
        let lanes = search_lanes(&area, &Vector3::new(-3.0, 1.0, 0.0), 0.5, 2.5);
        assert_eq!(lanes.len(), 10);
        let easts: Vec<f64> = lanes.iter().step_by(2).map(|(p, _)| p.y).collect();
        for (e, want) in easts.iter().zip([1.0, 1.5, 2.0, 2.5, 3.0]) {
            assert!((e - want).abs() < 1e-12, "{easts:?}");
        }
        for (p, yaw) in &lanes {
            assert!((p.z - 2.5).abs() < 1e-12);
            assert!(yaw.abs() < 1e-12, "heading north");
            assert!((p.x - 1.0).abs() <= 1.5 + 1e-12);
        }
        // Each lane spans the area plus the overrun at both ends.
        for pair in lanes.chunks(2) {
            assert!(((pair[0].0.x - pair[1].0.x).abs() - 3.0).abs() < 1e-12);
        }
    }
}
