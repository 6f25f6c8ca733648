//! The one control-loop runner both missions use ([`crate::run_base_and_search`] and
//! [`crate::grasp::run_grasp_mission`]).
//!
//! A control tick against the HAL is always, in this order:
//!
//! 1. read the encoders ([`ArmDriver::read_joints`]);
//! 2. let the mission see the measured joints ([`TickHooks::measured`], e.g. forward
//!    kinematics);
//! 3. compute the joint velocities with the mode's control law and scale them uniformly into
//!    the model's velocity limits (the direction is kept);
//! 4. command them ([`ArmDriver::command_velocities`]) and hand the tick's [`Telemetry`] to the
//!    mission ([`TickHooks::commanded`]);
//! 5. at the camera rate, capture a frame and hand it to the mission ([`TickHooks::frame`]),
//!    or, in a phase that does not use the camera ([`TickHooks::uses_camera`]), let the
//!    frames due pass without capturing them;
//! 6. sleep one control period on the platform's clock.
//!
//! [`ControlLoop::run_until`] repeats ticks until a termination test holds or the mode's time
//! budget is spent.

use crate::{MissionError, Mode, SearchConfig, Telemetry};
use seagrasp_arm::ArmModel;
use seagrasp_hal::{ArmDriver, CameraSource, Clock, Frame};

/// What a mission adds to the shared control tick. `P` is the platform.
pub(crate) trait TickHooks<P> {
    /// Step 2: the measured joints, before the control law runs.
    ///
    /// # Errors
    /// Whatever the mission finds wrong (stops the tick before anything is commanded).
    fn measured(&mut self, model: &ArmModel, q: &[f64]) -> Result<(), MissionError> {
        let _ = (model, q);
        Ok(())
    }

    /// Step 4: after the command went out, with what was commanded and measured.
    ///
    /// # Errors
    /// A platform failure while logging (e.g. reading the gripper).
    fn commanded(&mut self, platform: &mut P, telemetry: Telemetry) -> Result<(), MissionError>;

    /// Step 5: whether this tick may capture frames in `mode`.
    fn uses_camera(&self, mode: Mode) -> bool {
        let _ = mode;
        true
    }

    /// Step 5: a frame was captured in `mode`.
    ///
    /// # Errors
    /// Perception failures, or [`MissionError::Stopped`] when an observer stops the mission.
    fn frame(&mut self, platform: &mut P, frame: &Frame, mode: Mode) -> Result<(), MissionError>;
}

/// A control law: the measured joints and the mission's hooks → joint velocity command.
pub(crate) type Law<'a, H> = dyn FnMut(&[f64], &mut H) -> Result<Vec<f64>, MissionError> + 'a;

/// What one tick measured.
pub(crate) struct TickOutcome {
    /// Measured joint positions at the start of the tick, radians.
    pub q: Vec<f64>,
    /// True if a frame was captured (and handed to the mission) in this tick.
    pub fresh: bool,
}

/// The platform, the arm model and the loop's timing: control period, camera period, the time
/// the next frame is due and each mode's time budget.
pub(crate) struct ControlLoop<'a, P> {
    /// The platform.
    pub platform: &'a mut P,
    /// The arm model (velocity limits, kinematics).
    pub model: &'a ArmModel,
    control_rate_hz: f64,
    camera_rate_hz: f64,
    mode_timeout_s: f64,
    next_frame_s: f64,
}

impl<'a, P> ControlLoop<'a, P>
where
    P: ArmDriver + Clock + CameraSource,
{
    /// A loop at the rates and time budget of `config`; the first frame is due now.
    pub fn new(platform: &'a mut P, model: &'a ArmModel, config: &SearchConfig) -> Self {
        let now = platform.now_s();
        Self {
            platform,
            model,
            control_rate_hz: config.control_rate_hz,
            camera_rate_hz: config.camera_rate_hz,
            mode_timeout_s: config.mode_timeout_s,
            next_frame_s: now,
        }
    }

    /// One control tick in `mode` (steps 1–6 of the module docs) with the control law `law`.
    ///
    /// # Errors
    /// Platform failures ([`MissionError::Hal`]) and whatever `law` or the hooks return.
    pub fn tick<H: TickHooks<P>>(
        &mut self,
        hooks: &mut H,
        mode: Mode,
        law: &mut Law<'_, H>,
    ) -> Result<TickOutcome, MissionError> {
        let js = self.platform.read_joints()?;
        hooks.measured(self.model, &js.position_rad)?;
        let mut cmd = law(&js.position_rad, hooks)?;
        // Respect the model's velocity limits (uniform scaling keeps the direction).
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
        hooks.commanded(
            self.platform,
            Telemetry {
                t_s: js.t_s,
                mode,
                qdot_desired_rad_s: cmd,
                qdot_measured_rad_s: js.velocity_rad_s,
                q_measured_rad: js.position_rad.clone(),
            },
        )?;
        let mut fresh = false;
        if !hooks.uses_camera(mode) {
            // The frames due while the camera is not used pass uncaptured.
            while self.platform.now_s() + 1e-9 >= self.next_frame_s {
                self.next_frame_s += 1.0 / self.camera_rate_hz;
            }
        } else if self.platform.now_s() + 1e-9 >= self.next_frame_s {
            let frame = self.platform.capture()?;
            self.next_frame_s += 1.0 / self.camera_rate_hz;
            fresh = true;
            hooks.frame(self.platform, &frame, mode)?;
        }
        self.platform.sleep(1.0 / self.control_rate_hz)?;
        Ok(TickOutcome {
            q: js.position_rad,
            fresh,
        })
    }

    /// Ticks in `mode` with `law` until `done` holds for the measured joints of a tick; returns
    /// the time the mode started (the caller logs its span).
    ///
    /// # Errors
    /// As [`Self::tick`], and [`MissionError::Timeout`] once the mode's time budget is spent.
    pub fn run_until<H: TickHooks<P>>(
        &mut self,
        hooks: &mut H,
        mode: Mode,
        law: &mut Law<'_, H>,
        done: &mut dyn FnMut(&[f64]) -> bool,
    ) -> Result<f64, MissionError> {
        let start = self.platform.now_s();
        loop {
            let q = self.tick(hooks, mode, law)?.q;
            if done(&q) {
                return Ok(start);
            }
            let elapsed = self.platform.now_s() - start;
            if elapsed > self.mode_timeout_s {
                return Err(MissionError::Timeout {
                    mode,
                    elapsed_s: elapsed,
                });
            }
        }
    }

    /// Commands zero velocity to every joint (the end of a mission, also after an error).
    ///
    /// # Errors
    /// The platform's failure.
    pub fn stop(&mut self) -> Result<(), MissionError> {
        let stop = vec![0.0; self.model.dof()];
        self.platform.command_velocities(&stop)?;
        Ok(())
    }
}
