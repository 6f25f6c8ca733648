//! # seagrasp-mission
//!
//! The autonomous procedure of paper 1, Table IV, written only against the `seagrasp-hal`
//! traits so it runs unchanged on the simulator and on hardware:
//!
//! 1. **Base**: go to the base configuration (arm folded back, camera looking ahead and down).
//! 2. **Search**: rotate about the base (joint 1) over a preset interval.
//! 3. Distance, 4. Grasp, 5. Retrieve: added with the perception stack.
//!
//! Every control tick is logged ([`Telemetry`]): desired (commanded) and measured joint
//! velocities, positions, the mode — what paper 1 plots in Figs. 6b and 9.

pub mod amphora;
mod control;
pub use control::{LoopHealth, ENCODER_COAST_S, ENCODER_GATE_RAD};
pub mod grasp;
pub mod perception;
pub mod servo;

use control::{ControlLoop, TickHooks};
use seagrasp_arm::ArmModel;
use seagrasp_hal::{ArmDriver, CameraSource, Clock, Frame, HalError};
use serde::Serialize;

/// The modes of paper 1, Table IV.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Mode {
    /// 1) Base position.
    Base,
    /// 2) Search.
    Search,
    /// 3) Distance estimation.
    Distance,
    /// 4) Grasp.
    Grasp,
    /// 5) Retrieve.
    Retrieve,
}

impl Mode {
    /// Display name as in Table IV.
    pub fn label(self) -> &'static str {
        match self {
            Mode::Base => "1 Base",
            Mode::Search => "2 Search",
            Mode::Distance => "3 Distance",
            Mode::Grasp => "4 Grasp",
            Mode::Retrieve => "5 Retrieve",
        }
    }
}

/// Errors of a mission.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum MissionError {
    /// The platform failed.
    #[error("hardware: {0}")]
    Hal(#[from] HalError),
    /// A configuration value is out of range.
    #[error("mission config: {field} = {value}: {reason}")]
    Config {
        /// Field name.
        field: &'static str,
        /// Value given.
        value: String,
        /// Why it is wrong.
        reason: &'static str,
    },
    /// A mode did not finish in its time budget.
    #[error("{mode:?} mode timed out after {elapsed_s:.1} s")]
    Timeout {
        /// The mode.
        mode: Mode,
        /// Time spent, seconds.
        elapsed_s: f64,
    },
    /// The callback asked to stop (e.g. writing a frame failed).
    #[error("stopped by the caller: {reason}")]
    Stopped {
        /// Why.
        reason: String,
    },
    /// The perception failed on a frame.
    #[error("perception: {source}")]
    Perception {
        /// The perception's error.
        #[source]
        source: grasp::PerceptionError,
    },
    /// The vision pipeline could not be built (an invalid detector or tracker configuration).
    #[error("vision: {source}")]
    Vision {
        /// The vision crate's error.
        #[from]
        source: seagrasp_vision::VisionError,
    },
    /// The controller failed (kinematics, pseudo-inverse).
    #[error("control: {source}")]
    Control {
        /// The kinematics' error.
        #[source]
        source: Box<seagrasp_arm::ArmError>,
    },
    /// Search swept its whole interval without locking on an object.
    #[error("Search found no object in a sweep of {swept_rad:.2} rad")]
    NothingFound {
        /// Sweep width, radians.
        swept_rad: f64,
    },
    /// The locked object was not seen when it was needed.
    #[error("lost the target in {mode:?} mode")]
    LostTarget {
        /// Mode.
        mode: Mode,
    },
    /// The range estimator gave no estimate.
    #[error("no size/distance estimate: {source}")]
    Estimate {
        /// The estimator's error.
        #[source]
        source: Box<seagrasp_ranging::RangingError>,
    },
    /// The vehicle's controller or allocator failed.
    #[error("vehicle control")]
    Vehicle {
        /// The vehicle crate's error.
        #[source]
        source: seagrasp_geometry::Cause,
    },
    /// The navigation filter could not be built or failed.
    #[error("navigation")]
    Navigation {
        /// The navigation crate's error.
        #[source]
        source: seagrasp_geometry::Cause,
    },
    /// The mission did not trust its evidence (after its re-observations) and gave up rather
    /// than grasp; the arm went back to its base configuration.
    #[error("aborted before grasping: {reason}; the arm is back at base")]
    Untrusted {
        /// Why the evidence was not trusted (the last re-observation's verdict).
        reason: String,
    },
    /// No joint configuration puts the jaws on the object.
    #[error("the grasp is out of reach (best IK position error {position_error_m:.3} m)")]
    Unreachable {
        /// Position error of the best IK solution, metres.
        position_error_m: f64,
    },
    /// Every configuration that holds the object between the jaws, clear of it and with the
    /// links off the floor, would press a finger into the floor: SeaArm-2's four joints
    /// cannot point its 10 cm jaws down steeply enough there ([`grasp::GraspPlanner`]).
    #[error(
        "every grasp found would press a finger {:.1} mm into the floor", 1e3 * depth_m
    )]
    FingersIntoFloor {
        /// How deep the best configuration's fingers would press, metres.
        depth_m: f64,
    },
    /// No configuration near the object keeps every body of the arm off the floor and the
    /// object with the object between the open jaws, or no clear descent reaches it
    /// ([`grasp::GraspPlanner`]).
    #[error(
        "no grasp clears the floor and the object (best clearance {clearance_m:.4} m over \
         {evaluated} configurations; rejected: {why})"
    )]
    NoClearGrasp {
        /// The best configuration's clearance, metres (negative: in contact; −∞: none
        /// qualified).
        clearance_m: f64,
        /// Configurations scored.
        evaluated: usize,
        /// How many were rejected for what.
        why: String,
    },
}

/// Parameters of the Base and Search modes.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SearchConfig {
    /// Base configuration q1..q4, radians (folded back: camera 0.29 m above the plate, looking
    /// 71° down with the default 60° camera tilt, its axis on the floor 0.35 m from the base).
    pub base_q_rad: Vec<f64>,
    /// Joint-space gain of the Base move and of holding joints 2–4 during Search, 1/s.
    pub joint_gain_per_s: f64,
    /// The base move is done when every joint is within this of the target, radians.
    pub base_tolerance_rad: f64,
    /// Search sweeps joint 1 over `[-half, +half]` around the base value, radians.
    pub search_half_angle_rad: f64,
    /// Joint 1 sweep speed, rad/s.
    pub search_speed_rad_s: f64,
    /// Control loop rate, Hz.
    pub control_rate_hz: f64,
    /// Camera capture rate, Hz (frames go to the callback).
    pub camera_rate_hz: f64,
    /// Time budget of each mode, seconds.
    pub mode_timeout_s: f64,
}

impl Default for SearchConfig {
    fn default() -> Self {
        Self {
            base_q_rad: vec![0.0, 1.75, -1.95, 0.0],
            joint_gain_per_s: 2.0,
            base_tolerance_rad: 0.01,
            search_half_angle_rad: 0.7,
            search_speed_rad_s: 0.25,
            control_rate_hz: 50.0,
            camera_rate_hz: 10.0,
            mode_timeout_s: 60.0,
        }
    }
}

impl SearchConfig {
    fn validate(&self, dof: usize) -> Result<(), MissionError> {
        let positive = [
            ("joint_gain_per_s", self.joint_gain_per_s),
            ("base_tolerance_rad", self.base_tolerance_rad),
            ("search_speed_rad_s", self.search_speed_rad_s),
            ("control_rate_hz", self.control_rate_hz),
            ("camera_rate_hz", self.camera_rate_hz),
            ("mode_timeout_s", self.mode_timeout_s),
        ];
        for (field, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err(MissionError::Config {
                    field,
                    value: v.to_string(),
                    reason: "must be positive and finite",
                });
            }
        }
        if !(self.search_half_angle_rad.is_finite() && self.search_half_angle_rad >= 0.0) {
            return Err(MissionError::Config {
                field: "search_half_angle_rad",
                value: self.search_half_angle_rad.to_string(),
                reason: "must be finite and ≥ 0",
            });
        }
        if self.base_q_rad.len() != dof || self.base_q_rad.iter().any(|v| !v.is_finite()) {
            return Err(MissionError::Config {
                field: "base_q_rad",
                value: format!("{:?}", self.base_q_rad),
                reason: "needs one finite value per joint",
            });
        }
        Ok(())
    }
}

/// One control tick.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Telemetry {
    /// Time, seconds.
    pub t_s: f64,
    /// Mode.
    pub mode: Mode,
    /// Commanded (desired) joint velocities, rad/s.
    pub qdot_desired_rad_s: Vec<f64>,
    /// Measured joint velocities (servo reports), rad/s.
    pub qdot_measured_rad_s: Vec<f64>,
    /// Measured joint positions (encoders), radians.
    pub q_measured_rad: Vec<f64>,
}

/// A mode's time span.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ModeSpan {
    /// The mode.
    pub mode: Mode,
    /// Start, seconds.
    pub start_s: f64,
    /// End, seconds.
    pub end_s: f64,
}

/// Everything a run logged.
#[derive(Debug, Clone, PartialEq, Default, Serialize)]
pub struct MissionLog {
    /// Control ticks.
    pub telemetry: Vec<Telemetry>,
    /// Mode spans in order.
    pub modes: Vec<ModeSpan>,
    /// Frames captured (delivered to the callback).
    pub frames_captured: u64,
}

/// What the frame callback tells the mission.
#[derive(Debug, Clone, PartialEq)]
pub enum FrameAction {
    /// Go on.
    Continue,
    /// Stop the mission with this reason.
    Stop(String),
}

/// The Base and Search mission's part of the control tick ([`control::TickHooks`]): it logs
/// every tick and hands every frame to the caller's callback.
struct SearchHooks<F> {
    on_frame: F,
    log: MissionLog,
}

impl<P, F> TickHooks<P> for SearchHooks<F>
where
    F: FnMut(&Frame, Mode) -> FrameAction,
{
    fn commanded(&mut self, _: &mut P, telemetry: Telemetry) -> Result<(), MissionError> {
        self.log.telemetry.push(telemetry);
        Ok(())
    }

    fn frame(&mut self, _: &mut P, frame: &Frame, mode: Mode) -> Result<(), MissionError> {
        self.log.frames_captured += 1;
        if let FrameAction::Stop(reason) = (self.on_frame)(frame, mode) {
            return Err(MissionError::Stopped { reason });
        }
        Ok(())
    }
}

/// Runs Base then Search (paper 1, Table IV modes 1–2) on any platform, calling `on_frame`
/// for every captured camera frame. Stops the arm at the end, and also on error.
///
/// # Errors
/// [`MissionError::Config`] for bad parameters, [`MissionError::Hal`] for platform failures,
/// [`MissionError::Timeout`] if a mode overruns, [`MissionError::Stopped`] if the callback
/// stops it. The log gathered so far is returned with the error.
pub fn run_base_and_search<P, F>(
    platform: &mut P,
    model: &ArmModel,
    config: &SearchConfig,
    on_frame: F,
) -> Result<MissionLog, (MissionError, MissionLog)>
where
    P: ArmDriver + Clock + CameraSource,
    F: FnMut(&Frame, Mode) -> FrameAction,
{
    if let Err(e) = config.validate(model.dof()) {
        return Err((e, MissionLog::default()));
    }
    let mut ctl = ControlLoop::new(platform, model, config);
    let mut hooks = SearchHooks {
        on_frame,
        log: MissionLog::default(),
    };
    let result = run_modes(&mut ctl, &mut hooks, config);
    // Whatever happened, stop the joints.
    let stopped = ctl.stop();
    let log = hooks.log;
    match (result, stopped) {
        (Ok(()), Ok(())) => Ok(log),
        (Err(e), _) | (Ok(()), Err(e)) => Err((e, log)),
    }
}

/// One mode of [`run_base_and_search`]: ticks with `law` until `done`, then logs the span.
fn run_mode<P, F>(
    ctl: &mut ControlLoop<'_, P>,
    hooks: &mut SearchHooks<F>,
    mode: Mode,
    law: &mut dyn FnMut(&[f64]) -> Vec<f64>,
    done: &mut dyn FnMut(&[f64]) -> bool,
) -> Result<(), MissionError>
where
    P: ArmDriver + Clock + CameraSource,
    F: FnMut(&Frame, Mode) -> FrameAction,
{
    let start_s = ctl.run_until(hooks, mode, &mut |q, _| Ok(law(q)), done)?;
    hooks.log.modes.push(ModeSpan {
        mode,
        start_s,
        end_s: ctl.platform.now_s(),
    });
    Ok(())
}

fn run_modes<P, F>(
    ctl: &mut ControlLoop<'_, P>,
    hooks: &mut SearchHooks<F>,
    cfg: &SearchConfig,
) -> Result<(), MissionError>
where
    P: ArmDriver + Clock + CameraSource,
    F: FnMut(&Frame, Mode) -> FrameAction,
{
    let k = cfg.joint_gain_per_s;
    let base = cfg.base_q_rad.clone();
    // Mode 1: joint-space proportional move to the base configuration.
    let b = base.clone();
    let tol = cfg.base_tolerance_rad;
    run_mode(
        ctl,
        hooks,
        Mode::Base,
        &mut |q| q.iter().zip(&b).map(|(qi, bi)| k * (bi - qi)).collect(),
        &mut |q| q.iter().zip(&base).all(|(qi, bi)| (qi - bi).abs() < tol),
    )?;
    // Mode 2: sweep joint 1 to +half, then to −half, then back to the base value, holding the
    // other joints at base.
    let centre = cfg.base_q_rad[0];
    for target in [
        centre + cfg.search_half_angle_rad,
        centre - cfg.search_half_angle_rad,
        centre,
    ] {
        let b = cfg.base_q_rad.clone();
        let speed = cfg.search_speed_rad_s;
        // Leg ends when q1 reaches the target; the velocity ramps down over the last 0.05 rad so
        // the servo does not overshoot.
        run_mode(
            ctl,
            hooks,
            Mode::Search,
            &mut |q| {
                let mut cmd: Vec<f64> = q.iter().zip(&b).map(|(qi, bi)| k * (bi - qi)).collect();
                let err = target - q[0];
                cmd[0] = err.signum() * speed.min(err.abs() / 0.05 * speed);
                cmd
            },
            &mut |q| (q[0] - target).abs() < 0.005,
        )?;
    }
    // Merge the three Search legs into one span.
    let n = hooks.log.modes.len();
    if n >= 3 {
        let end = hooks.log.modes[n - 1].end_s;
        hooks.log.modes.truncate(n - 2);
        if let Some(last) = hooks.log.modes.last_mut() {
            last.end_s = end;
        }
    }
    Ok(())
}
