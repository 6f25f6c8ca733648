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
//!
//! The mission is one function per mode: `base` here, `search`, `distance`, `grasp` and
//! `retrieve` in the files of the same names (`grasp_mode.rs` for Grasp), sharing the run's
//! `MissionState` and a `Runner` (`runner.rs`) on the crate's one control loop (`control.rs`).
//! Configuration and log types are in `config.rs` and `log.rs`.

mod config;
mod distance;
mod grasp_mode;
mod log;
mod plan;
mod retrieve;
mod runner;
mod search;
mod trust;

pub use config::GraspConfig;
pub use distance::touches_border;
pub use grasp_mode::{axial_mean, image_direction_to_yaw};
pub use log::{
    on_frame, GraspFailure, GraspLog, GraspObserver, NoObserver, OnFrame, Perception,
    PerceptionError, Sighting,
};
pub use plan::{GraspPlan, GraspPlanner, PlanObject, PlannerConfig};
pub use trust::{robust_axial_mean, RobustHeading};

use crate::{MissionError, Mode};
use runner::Runner;
use seagrasp_arm::ArmModel;
use seagrasp_geometry::{CameraModel, Pose};
use seagrasp_hal::{ArmDriver, CameraSource, Clock, GripperDriver};
use seagrasp_ranging::RangeEstimator;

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
    let mut r = Runner::new(
        platform,
        model,
        config,
        perception,
        on_frame,
        (camera_frame, gripper_frame),
    );
    let mut result = mission(&mut r, estimator);
    // Whatever went wrong short of the platform itself or a stop from outside, the arm goes
    // back to its base configuration, open-handed, before the mission reports it.
    if let Err(e) = &result {
        if !matches!(e, MissionError::Hal(_) | MissionError::Stopped { .. }) {
            if let Err(back) = r
                .ctl
                .platform
                .set_pwm(-1.0)
                .map_err(MissionError::from)
                .and_then(|()| r.move_to(Mode::Base, &config.search.base_q_rad))
            {
                result = Err(back);
            }
        }
    }
    r.io.log.health = r.ctl.health;
    let stopped = r.ctl.stop();
    let log = std::mem::take(&mut r.io.log);
    match (result, stopped) {
        (Ok(()), Ok(())) => Ok(log),
        (Err(error), _) | (Ok(()), Err(error)) => Err(Box::new(GraspFailure { error, log })),
    }
}

/// What the modes of one run share: its parameters, and the camera (model and mount on frame
/// 8), fixed for the run.
struct MissionState {
    /// The mission's parameters.
    cfg: GraspConfig,
    /// The camera model (pinhole intrinsics of the undistorted image).
    cam: CameraModel,
    /// Frame 8 → camera mount.
    mount: Pose,
}

/// The five modes of paper 1, Table IV, in order.
fn mission<P, V, R, F>(r: &mut Runner<'_, P, V, F>, estimator: &mut R) -> Result<(), MissionError>
where
    P: ArmDriver + GripperDriver + CameraSource + Clock,
    V: Perception,
    R: RangeEstimator,
    F: GraspObserver,
{
    let st = MissionState {
        cfg: r.config.clone(),
        cam: *r.ctl.platform.camera_model(),
        mount: r.ctl.platform.mount(),
    };
    base(r, &st)?;
    let mut looks = 0;
    loop {
        search::search(r, &st)?;
        let verdict = match distance::distance(r, &st, estimator) {
            Ok(()) if st.cfg.stop_after_distance => return Ok(()),
            Ok(()) => match estimator.object_estimate() {
                Ok(estimate) => trust::check(r, &st, &estimate).map(|h| (estimate, h)),
                Err(e) => Err(format!("no estimate ({e})")),
            },
            Err(MissionError::LostTarget { .. }) => Err("lost the object in Distance".into()),
            Err(e) => return Err(e),
        };
        match verdict {
            Ok((estimate, heading)) => {
                let q_pre = grasp_mode::grasp(r, &st, &estimate, heading)?;
                return retrieve::retrieve(r, &st, &q_pre);
            }
            Err(reason) if looks < st.cfg.max_reobservations => {
                // A fresh look: forget this one's samples and start again from Base.
                looks += 1;
                r.io.log.reobservations.push(reason);
                estimator.clear();
                r.io.log.samples.clear();
                r.io.log.sample_orientations_rad.clear();
                r.io.log.estimated_distance_m.clear();
                r.io.log.target = None;
                base(r, &st)?;
            }
            Err(reason) => return Err(MissionError::Untrusted { reason }),
        }
    }
}

/// Base: gripper idle, joint-space move to the base configuration.
fn base<P, V, F>(r: &mut Runner<'_, P, V, F>, st: &MissionState) -> Result<(), MissionError>
where
    P: ArmDriver + GripperDriver + CameraSource + Clock,
    V: Perception,
    F: GraspObserver,
{
    r.ctl.platform.set_pwm(0.0)?;
    r.move_to(Mode::Base, &st.cfg.search.base_q_rad)
}
