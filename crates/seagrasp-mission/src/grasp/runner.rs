//! The grasp mission's side of the shared control loop ([`crate::control`]): forward kinematics
//! of every tick, the gripper and the observer, perception of every frame, and the joint-space
//! moves and target tracking the modes build on.

use super::{GraspConfig, GraspLog, GraspObserver, Perception, Sighting};
use crate::control::{ControlLoop, TickHooks};
use crate::{FrameAction, MissionError, Mode, ModeSpan, Telemetry};
use seagrasp_arm::{forward_kinematics, ArmData, ArmModel};
use seagrasp_geometry::frames::xforward_from_optical_pose;
use seagrasp_hal::{ArmDriver, CameraSource, Clock, Frame, GripperDriver};

/// A control law: joints, FK at them, the latest sightings → joint velocity command.
pub(super) type ControlLaw<'a> =
    dyn FnMut(&[f64], &mut ArmData, &[Sighting]) -> Result<Vec<f64>, MissionError> + 'a;

/// What the grasp mission adds to every control tick ([`TickHooks`]), and its log.
pub(super) struct GraspIo<'a, V, F> {
    /// The perception every captured frame goes through.
    pub perception: &'a mut V,
    /// The caller's observer.
    pub observer: F,
    /// FK of the latest measured joints (every frame's pose in the base frame).
    pub data: ArmData,
    /// Everything logged so far.
    pub log: GraspLog,
    /// What the perception reported in the latest frame.
    pub last_sightings: Vec<Sighting>,
    /// The arm is settling before a sample (the camera is not used).
    pub settling: bool,
    /// [`GraspConfig::capture_when_blind`].
    capture_when_blind: bool,
    /// Index of the camera frame (frame 8) in the model.
    camera_frame: usize,
}

impl<P, V, F> TickHooks<P> for GraspIo<'_, V, F>
where
    P: GripperDriver + CameraSource,
    V: Perception,
    F: GraspObserver,
{
    fn measured(&mut self, model: &ArmModel, q: &[f64]) -> Result<(), MissionError> {
        forward_kinematics(model, &mut self.data, q, 0.0).map_err(|e| MissionError::Control {
            source: Box::new(e),
        })?;
        Ok(())
    }

    fn commanded(&mut self, platform: &mut P, telemetry: Telemetry) -> Result<(), MissionError> {
        let g = platform.read_gripper()?;
        self.observer.on_tick(&telemetry, g.angle_rad, &self.data);
        self.log.telemetry.push(telemetry);
        self.log.gripper_rad.push(g.angle_rad);
        Ok(())
    }

    fn uses_camera(&self, mode: Mode) -> bool {
        // Base, Grasp and Retrieve move on joint targets and encoders alone, and settling
        // waits: no frames.
        let blind = self.settling || matches!(mode, Mode::Base | Mode::Grasp | Mode::Retrieve);
        !blind || self.capture_when_blind
    }

    fn frame(&mut self, platform: &mut P, frame: &Frame, mode: Mode) -> Result<(), MissionError> {
        self.log.frames_captured += 1;
        let camera = *platform.camera_model();
        if let Some(f8) = self.data.frames().get(self.camera_frame) {
            let base_from_optical = f8 * platform.mount() * xforward_from_optical_pose();
            self.perception.camera_pose(&base_from_optical);
        }
        self.last_sightings = self
            .perception
            .perceive(frame, &camera)
            .map_err(|source| MissionError::Perception { source })?;
        if let FrameAction::Stop(reason) = self.observer.on_frame(frame, mode, &self.last_sightings)
        {
            return Err(MissionError::Stopped { reason });
        }
        Ok(())
    }
}

/// A running grasp mission: the control loop, the mission's side of each tick, and the frames
/// it works in.
pub(super) struct Runner<'a, P, V, F> {
    /// Platform, model and timing.
    pub ctl: ControlLoop<'a, P>,
    /// Perception, observer, FK and log.
    pub io: GraspIo<'a, V, F>,
    /// The mission's parameters.
    pub config: &'a GraspConfig,
    /// Index of the camera frame (frame 8) in the model.
    pub camera_frame: usize,
    /// Index of the gripper frame (frame 10) in the model.
    pub gripper_frame: usize,
}

impl<'a, P, V, F> Runner<'a, P, V, F>
where
    P: ArmDriver + GripperDriver + CameraSource + Clock,
    V: Perception,
    F: GraspObserver,
{
    /// A runner whose first frame is due now.
    pub fn new(
        platform: &'a mut P,
        model: &'a ArmModel,
        config: &'a GraspConfig,
        perception: &'a mut V,
        observer: F,
        (camera_frame, gripper_frame): (usize, usize),
    ) -> Self {
        Self {
            ctl: ControlLoop::new(platform, model, &config.search),
            io: GraspIo {
                perception,
                observer,
                data: ArmData::new(model),
                log: GraspLog::default(),
                last_sightings: Vec::new(),
                settling: false,
                capture_when_blind: config.capture_when_blind,
                camera_frame,
            },
            config,
            camera_frame,
            gripper_frame,
        }
    }

    /// One control tick ([`ControlLoop::tick`]): the command from the current joints, their FK
    /// and the latest sightings; capture and perceive at the camera rate. Returns the measured
    /// joints and whether a frame was perceived.
    pub fn tick(
        &mut self,
        mode: Mode,
        law: &mut ControlLaw<'_>,
    ) -> Result<(Vec<f64>, bool), MissionError> {
        let out = self.ctl.tick(&mut self.io, mode, &mut |q, io| {
            law(q, &mut io.data, &io.last_sightings)
        })?;
        Ok((out.q, out.fresh))
    }

    /// Logs `mode` as running from `start_s` to now (extending its span if it is the latest).
    pub fn span(&mut self, mode: Mode, start_s: f64) {
        let end_s = self.ctl.platform.now_s();
        match self.io.log.modes.last_mut() {
            Some(last) if last.mode == mode => last.end_s = end_s,
            _ => self.io.log.modes.push(ModeSpan {
                mode,
                start_s,
                end_s,
            }),
        }
    }

    /// Joint-space move to `target` (P control, speed-limited), with the gripper duty held.
    pub fn move_to(&mut self, mode: Mode, target: &[f64]) -> Result<(), MissionError> {
        let k = self.config.move_gain_per_s;
        let tol = self.config.move_tolerance_rad;
        let t = target.to_vec();
        let start = self.ctl.run_until(
            &mut self.io,
            mode,
            &mut |q, _| Ok(q.iter().zip(&t).map(|(a, b)| k * (b - a)).collect()),
            &mut |q| q.iter().zip(&t).all(|(a, b)| (a - b).abs() < tol),
        )?;
        self.span(mode, start);
        Ok(())
    }

    /// The locked object in the latest sightings. If its track is gone (the tracker gave it a
    /// new id after a miss), re-lock on the sighting of the same class whose box is closest to
    /// the last known one (centre distance below half its size).
    pub fn target_sighting(&mut self) -> Option<Sighting> {
        let target = self.io.log.target.clone()?;
        if let Some(s) = self
            .io
            .last_sightings
            .iter()
            .find(|s| s.track_id == target.track_id)
        {
            let s = s.clone();
            self.io.log.target = Some(s.clone());
            return Some(s);
        }
        let b = target.box_px;
        let best = self
            .io
            .last_sightings
            .iter()
            .filter(|s| s.label == target.label)
            .map(|s| ((s.box_px.u_px - b.u_px).hypot(s.box_px.v_px - b.v_px), s))
            .filter(|(d, _)| *d < 0.5 * b.w_px.max(b.h_px))
            .min_by(|a, b| a.0.total_cmp(&b.0))
            .map(|(_, s)| s.clone())?;
        self.io.log.target = Some(best.clone());
        Some(best)
    }

    /// Commands zero velocity for `seconds`.
    pub fn hold_still(&mut self, mode: Mode, seconds: f64) -> Result<(), MissionError> {
        let start = self.ctl.platform.now_s();
        while self.ctl.platform.now_s() - start < seconds {
            self.tick(mode, &mut |q, _, _| Ok(vec![0.0; q.len()]))?;
        }
        Ok(())
    }
}
