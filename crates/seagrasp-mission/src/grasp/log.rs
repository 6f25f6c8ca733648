//! What a grasp mission sees, logs and reports: sightings from the perception, the run's log,
//! the observer of a running mission, and the failure of one that stopped early.

use crate::{FrameAction, MissionError, Mode, ModeSpan, Telemetry};
use seagrasp_arm::ArmData;
use seagrasp_geometry::{CameraModel, Pose};
use seagrasp_hal::Frame;
use seagrasp_ranging::{BoxPx, ObjectEstimate, RangingError, Sample};
use seagrasp_vision::VisionError;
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
    /// [`PerceptionError`] (the mission stops with [`MissionError::Perception`]).
    fn perceive(
        &mut self,
        frame: &Frame,
        camera: &CameraModel,
    ) -> Result<Vec<Sighting>, PerceptionError>;

    /// Before each [`Perception::perceive`]: the camera's optical frame (z forward) in the arm's
    /// base frame, from the forward kinematics of the encoder readings of the tick that
    /// captured the frame and the camera mount — what a perception needs to tell the arm's own
    /// motion from the objects'. The default ignores it.
    fn camera_pose(&mut self, base_from_optical: &Pose) {
        let _ = base_from_optical;
    }
}

/// Why a [`Perception`] failed on a frame.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum PerceptionError {
    /// Detection or tracking failed.
    #[error(transparent)]
    Vision(#[from] VisionError),
    /// A box could not be brought into the estimators' undistorted pinhole image
    /// ([`seagrasp_ranging::undistort_box`]).
    #[error(transparent)]
    Ranging(#[from] RangingError),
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
    /// What the control loop's guards caught (dropped and frozen frames, rejected encoder
    /// readings).
    pub health: crate::control::LoopHealth,
    /// Why each earlier look at the object was not trusted (each one sent the mission back to
    /// Base and Search for a fresh look).
    pub reobservations: Vec<String>,
    /// The gripper's strength measured while it opened: its opening speed over the speed the
    /// duty should give (1 for a healthy motor).
    pub gripper_strength: Option<f64>,
    /// The PWM duty the gripper closed with (raised above `grip_duty` for a weak motor).
    pub grip_duty: Option<f64>,
    /// The planned grasp's clearance from floor and object, metres
    /// ([`super::GraspPlan::clearance_m`]).
    pub grasp_clearance_m: Option<f64>,
    /// The agreement of the views' headings the grasp used: the mean resultant length of the
    /// kept views' doubled angles (1: all agree), and how many of the views were kept.
    pub heading_agreement: Option<(f64, usize, usize)>,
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

/// A mission that stopped early: why, and everything it logged until then.
#[derive(Debug)]
pub struct GraspFailure {
    /// Why it stopped.
    pub error: MissionError,
    /// The log so far.
    pub log: GraspLog,
}
