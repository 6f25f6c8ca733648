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
//! The loop also guards against a faulty platform (issue 16): a capture that returns
//! [`HalError::NoFrame`] is a frame not seen, not a failure; a frame whose pixels equal the
//! previous frame's exactly is a frozen camera (a live sensor's noise never repeats a frame)
//! and is not handed on; and each joint's reading is checked against the previous accepted one
//! moved on by the servo-reported velocity (trapezoidal over the tick): a reading more than
//! [`ENCODER_GATE_RAD`] off is a noise burst or a frozen encoder, and the prediction stands in
//! for it, for at most [`ENCODER_COAST_S`], after which the reading is taken again whatever it
//! says. [`LoopHealth`] counts each.
//!
//! [`ControlLoop::run_until`] repeats ticks until a termination test holds or the mode's time
//! budget is spent.

use crate::{MissionError, Mode, SearchConfig, Telemetry};
use seagrasp_arm::ArmModel;
use seagrasp_hal::{ArmDriver, CameraSource, Clock, Frame, HalError};

/// Largest difference between a joint's reading and its prediction from the last accepted
/// reading and the reported velocity that is accepted, radians. SeaArm-2's encoders read to
/// 0.51 mrad with 0.2 mrad of noise and the velocity to 5 mrad/s
/// ([`seagrasp-sim`'s servo model](https://docs.rs/seagrasp-sim)); over a 20 ms tick of a joint
/// accelerating through its 60 ms servo lag, the trapezoidal prediction is off by well under
/// 1 mrad, so 5 mrad passes every healthy reading and rejects a 20 mrad noise burst most of
/// the time.
pub const ENCODER_GATE_RAD: f64 = 0.005;

/// Longest a joint coasts on its prediction before its reading is taken again, seconds.
pub const ENCODER_COAST_S: f64 = 1.5;

/// What the loop's guards caught ([module docs](self)).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize)]
pub struct LoopHealth {
    /// Captures that returned no frame.
    pub dropped_frames: u64,
    /// Frames equal to the one before (a frozen camera), not perceived.
    pub frozen_frames: u64,
    /// Joint readings replaced by their prediction.
    pub rejected_readings: u64,
    /// Times a joint's coasting ran out and its reading was taken again.
    pub encoder_resyncs: u64,
}

/// The encoder guard's state: the last accepted positions and velocities, and since when
/// each joint coasts.
#[derive(Debug, Clone)]
struct EncoderGuard {
    t_s: f64,
    q: Vec<f64>,
    v: Vec<f64>,
    coasting_since_s: Vec<Option<f64>>,
}

/// A cheap fingerprint of a frame's pixels (FNV-1a over every 7th byte and the size): frames
/// with equal fingerprints are compared in full.
fn fingerprint(image: &image::RgbImage) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in image.as_raw().iter().step_by(7) {
        h = (h ^ u64::from(*b)).wrapping_mul(0x0100_0000_01b3);
    }
    h ^ (u64::from(image.width()) << 32 | u64::from(image.height()))
}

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
    /// What the guards caught.
    pub health: LoopHealth,
    guard: Option<EncoderGuard>,
    last_frame: Option<(u64, image::RgbImage)>,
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
            health: LoopHealth::default(),
            guard: None,
            last_frame: None,
        }
    }

    /// The encoder guard ([module docs](self)): the reading, with each implausible joint
    /// replaced by its prediction.
    fn guard_reading(&mut self, t_s: f64, q: &[f64], v: &[f64]) -> Vec<f64> {
        let Some(g) = self
            .guard
            .as_mut()
            .filter(|g| g.q.len() == q.len() && t_s > g.t_s)
        else {
            self.guard = Some(EncoderGuard {
                t_s,
                q: q.to_vec(),
                v: v.to_vec(),
                coasting_since_s: vec![None; q.len()],
            });
            return q.to_vec();
        };
        let dt = t_s - g.t_s;
        let mut out = Vec::with_capacity(q.len());
        for i in 0..q.len() {
            let pred = g.q[i] + 0.5 * (g.v[i] + v[i]) * dt;
            let coast_over = g.coasting_since_s[i].is_some_and(|t0| t_s - t0 > ENCODER_COAST_S);
            if (q[i] - pred).abs() <= ENCODER_GATE_RAD || coast_over || !pred.is_finite() {
                if coast_over {
                    self.health.encoder_resyncs += 1;
                }
                g.coasting_since_s[i] = None;
                out.push(q[i]);
            } else {
                self.health.rejected_readings += 1;
                g.coasting_since_s[i].get_or_insert(t_s);
                out.push(pred);
            }
        }
        g.t_s = t_s;
        g.q.clone_from(&out);
        g.v = v.to_vec();
        out
    }

    /// Captures a frame: `None` for a dropped one ([`HalError::NoFrame`]) or one equal to the
    /// frame before (frozen).
    fn capture_checked(&mut self) -> Result<Option<Frame>, MissionError> {
        let frame = match self.platform.capture() {
            Ok(f) => f,
            Err(HalError::NoFrame { .. }) => {
                self.health.dropped_frames += 1;
                return Ok(None);
            }
            Err(e) => return Err(e.into()),
        };
        let h = fingerprint(&frame.image);
        let frozen = self
            .last_frame
            .as_ref()
            .is_some_and(|(lh, li)| *lh == h && *li == frame.image);
        if frozen {
            self.health.frozen_frames += 1;
            return Ok(None);
        }
        self.last_frame = Some((h, frame.image.clone()));
        Ok(Some(frame))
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
        let mut js = self.platform.read_joints()?;
        js.position_rad = self.guard_reading(js.t_s, &js.position_rad, &js.velocity_rad_s);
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
            let frame = self.capture_checked()?;
            self.next_frame_s += 1.0 / self.camera_rate_hz;
            if let Some(frame) = frame {
                fresh = true;
                hooks.frame(self.platform, &frame, mode)?;
            }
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
