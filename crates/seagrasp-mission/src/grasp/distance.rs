//! Mode 3, Distance (paper 1, Table IV and §IV-D): centre the object, stand still, sample, step
//! along the optical axis; repeat.

use super::runner::Runner;
use super::{GraspConfig, GraspObserver, MissionState, Perception, Sighting};
use crate::servo::{camera_twist_to_joint_velocities, centring_rates, CameraTwist, TwistWeights};
use crate::{MissionError, Mode};
use nalgebra::Vector3;
use seagrasp_arm::{ArmData, ArmModel};
use seagrasp_geometry::Pose;
use seagrasp_hal::{ArmDriver, CameraSource, Clock, GripperDriver};
use seagrasp_ranging::{BoxPx, RangeEstimator, Sample};

use super::grasp_mode::axial_mean;

/// Distance: for up to `max_steps` stops, centre the object (camera pan/tilt by DLS,
/// [`crate::servo`]), stand still, sample (the encoders' forward kinematics of frame 8 and the
/// median box of a few frames, Eq. (16)'s camera pose) into `estimator`, then step along the
/// optical axis while keeping the object centred; stop when the box fills the frame, the
/// estimated distance falls below a threshold, or after `max_steps` samples.
///
/// # Errors
/// [`MissionError::LostTarget`] if the object is not seen when it is needed, and the tick's
/// errors.
pub(super) fn distance<P, V, R, F>(
    r: &mut Runner<'_, P, V, F>,
    st: &MissionState,
    estimator: &mut R,
) -> Result<(), MissionError>
where
    P: ArmDriver + GripperDriver + CameraSource + Clock,
    V: Perception,
    R: RangeEstimator,
    F: GraspObserver,
{
    let cfg = &st.cfg;
    let mount = st.mount;
    let k = &st.cam.intrinsics;
    let start = r.ctl.platform.now_s();
    let cam_frame = r.camera_frame;
    // +1 approaches; −1 backs away, for an object so close that the box fills the frame before
    // there are enough samples (the estimator needs displacement, not a direction).
    let mut direction = 1.0;
    let mut stuck = 0;
    let mut blocked_back = false;
    let mut blocked_fwd = false;
    let mut last_pose: Option<Pose> = None;
    // Length of the next step along the axis (shorter after a step that cut the object).
    let mut step_len = cfg.step_m;
    // Sign of the sideways step (along the image's u axis) once both ways along the axis are
    // blocked.
    let mut sideways = 1.0;
    for step in 0..cfg.max_steps {
        // Centre (pan/tilt only), then stand still and sample.
        let t0 = r.ctl.platform.now_s();
        loop {
            let s = r.target_sighting();
            let done = s.as_ref().is_some_and(|s| {
                (s.box_px.u_px - k.cx_px).abs() < cfg.centre_tolerance_px
                    && (s.box_px.v_px - k.cy_px).abs() < cfg.centre_tolerance_px
            });
            if done || r.ctl.platform.now_s() - t0 > 8.0 {
                break;
            }
            let (model, id) = (r.ctl.model, s.as_ref().map(|s| s.track_id));
            r.tick(Mode::Distance, &mut |_, data, sightings| {
                centred_twist(
                    model,
                    data,
                    cam_frame,
                    &mount,
                    k,
                    cfg,
                    sightings,
                    id,
                    Motion::Forward(0.0),
                )
            })?;
        }
        r.io.settling = true;
        let settled = r.hold_still(Mode::Distance, cfg.settle_s);
        r.io.settling = false;
        settled?;
        // Sample: median box of a few fresh frames, camera pose from the encoders' FK.
        let mut boxes = Vec::new();
        let mut angles = Vec::new();
        let mut pose: Option<(f64, Pose)> = None;
        let t1 = r.ctl.platform.now_s();
        while boxes.len() < cfg.frames_per_sample && r.ctl.platform.now_s() - t1 < 3.0 {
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
                    let p =
                        r.ctl
                            .model
                            .fk(&q, 0.0, cam_frame)
                            .map_err(|e| MissionError::Control {
                                source: Box::new(e),
                            })?;
                    pose = Some((r.ctl.platform.now_s(), p * mount));
                }
            }
        }
        let (t, base_from_camera, whole_view) = match (pose, last_pose) {
            (Some((t, p)), _) => (t, p, true),
            // Seen but cut by the border: the box fills the frame.
            (None, Some(p)) if r.target_sighting().is_some() => {
                if r.io.log.samples.len() >= 3 || direction < 0.0 || blocked_fwd {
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
                let js = r.ctl.platform.read_joints()?;
                let here = r
                    .ctl
                    .model
                    .fk(&js.position_rad, 0.0, cam_frame)
                    .map_err(|e| MissionError::Control {
                        source: Box::new(e),
                    })?
                    * mount;
                let forward = (here.translation.vector - p.translation.vector)
                    .dot(&(p.rotation * Vector3::x()));
                if forward > 0.3 * cfg.step_m {
                    step_len = 0.5 * forward;
                    (r.ctl.platform.now_s(), here, false)
                } else {
                    (r.ctl.platform.now_s(), p, false)
                }
            }
            // Not detected at all from here (too close for the detector, say): with enough
            // samples stop approaching; otherwise back away one step and look again.
            (None, Some(p)) if r.io.log.samples.len() >= 2 => {
                let _ = p;
                break;
            }
            (None, Some(p)) if direction > 0.0 => {
                direction = -1.0;
                (r.ctl.platform.now_s(), p, false)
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
            let moved = r.io.log.samples.last().is_none_or(|prev| {
                let axis = base_from_camera.rotation * Vector3::x();
                let d =
                    base_from_camera.translation.vector - prev.base_from_camera.translation.vector;
                d.dot(&axis).abs() >= 0.3 * cfg.step_m
                    || (blocked_back && blocked_fwd && d.norm() >= MIN_SIDEWAYS_BASELINE_M)
            });
            if !moved {
                stuck += 1;
                if stuck >= 2 && r.io.log.samples.len() >= 2 {
                    break;
                }
                // A sideways step that did not get far: the arm is blocked that way, try
                // the other.
                if blocked_back && blocked_fwd {
                    sideways = -sideways;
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
                r.io.log.samples.push(sample);
                r.io.log.sample_orientations_rad.push(axial_mean(&angles));
                let estimate = estimator.object_estimate().ok();
                r.io.observer.on_sample(&sample, estimate.as_ref());
            }
            let last_estimate = estimator.object_estimate().ok().map(|e| e.distance_m);
            r.io.log.estimated_distance_m.push(last_estimate);
            // Stops: the box fills the frame (back away instead while samples are few or do not
            // yet give an estimate), the estimate says close enough, or enough steps.
            let fills = b.w_px >= cfg.fill_fraction * f64::from(k.width_px)
                || b.h_px >= cfg.fill_fraction * f64::from(k.height_px);
            let close = last_estimate.is_some_and(|d| d < cfg.stop_distance_m);
            let n = r.io.log.samples.len();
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
        // Both ways along the axis blocked: step sideways instead, across the line of sight.
        let across = blocked_back && blocked_fwd;
        let rising = !across && direction < 0.0 && cfg.rise_to_back_away;
        let step_len = if across {
            cfg.sideways_step_m
        } else {
            step_len
        };
        let t2 = r.ctl.platform.now_s();
        loop {
            let (model, id) = (r.ctl.model, r.io.log.target.as_ref().map(|s| s.track_id));
            let motion = if across {
                Motion::Sideways(sideways * cfg.approach_speed_m_s)
            } else if rising {
                Motion::Rise(cfg.approach_speed_m_s)
            } else {
                Motion::Forward(direction * cfg.approach_speed_m_s)
            };
            let (q, _) = r.tick(Mode::Distance, &mut |_, data, sightings| {
                centred_twist(
                    model, data, cam_frame, &mount, k, cfg, sightings, id, motion,
                )
            })?;
            let p = r
                .ctl
                .model
                .fk(&q, 0.0, cam_frame)
                .map_err(|e| MissionError::Control {
                    source: Box::new(e),
                })?
                * mount;
            // Stop short of the border (the centring and settling that follow move the box a
            // little): an object nearly filling the view stays whole for its sample.
            let filling = r
                .target_sighting()
                .is_some_and(|s| touches_border(&s.box_px, k, cfg.step_border_margin_px));
            let travelled = if rising || across {
                (p.translation.vector - start_pos).norm()
            } else {
                direction * (p.translation.vector - start_pos).dot(&axis)
            };
            if (filling && direction > 0.0 && !across)
                || travelled >= step_len
                || r.ctl.platform.now_s() - t2
                    > 3.0 * step_len.max(cfg.step_m) / cfg.approach_speed_m_s
            {
                break;
            }
        }
    }
    r.span(Mode::Distance, start);
    Ok(())
}

/// The shortest sideways step whose sample counts (see [`GraspConfig::sideways_step_m`]),
/// metres.
const MIN_SIDEWAYS_BASELINE_M: f64 = 0.025;

/// How the camera travels between two Distance stops.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Motion {
    /// Along the optical axis at this speed, m/s (negative: backwards); 0 to stand and centre.
    Forward(f64),
    /// Straight up in the base frame at this speed, m/s.
    Rise(f64),
    /// Along the camera frame's y axis (the image's u axis) at this speed, m/s.
    Sideways(f64),
}

/// Joint velocities for moving the camera as `motion` asks while panning and tilting to centre
/// the sighting of track `id` (no turn when it is not in view).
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
    motion: Motion,
) -> Result<Vec<f64>, MissionError> {
    let turn = if motion == Motion::Forward(0.0) {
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
    // Sideways: along the camera's own y axis, lateral rows at full weight likewise.
    let (twist, lateral) = match motion {
        Motion::Rise(rise_m_s) => {
            let cam = data
                .frame(camera_frame)
                .map_err(|e| MissionError::Control {
                    source: Box::new(e),
                })?
                * mount;
            (
                CameraTwist::moving(&cam, Vector3::z() * rise_m_s, tilt, pan),
                1.0,
            )
        }
        Motion::Sideways(v_m_s) => (
            CameraTwist {
                forward_m_s: 0.0,
                tilt_rad_s: tilt,
                pan_rad_s: pan,
                lateral_m_s: [v_m_s, 0.0],
            },
            1.0,
        ),
        Motion::Forward(forward_m_s) => (
            CameraTwist {
                forward_m_s,
                tilt_rad_s: tilt,
                pan_rad_s: pan,
                lateral_m_s: [0.0, 0.0],
            },
            cfg.lateral_weight,
        ),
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
        source: Box::new(e),
    })
}

/// True if the box comes within `margin_px` of the image border.
pub fn touches_border(b: &BoxPx, k: &seagrasp_geometry::PinholeIntrinsics, margin_px: f64) -> bool {
    b.u_px - b.w_px / 2.0 < margin_px
        || b.v_px - b.h_px / 2.0 < margin_px
        || b.u_px + b.w_px / 2.0 > f64::from(k.width_px) - 1.0 - margin_px
        || b.v_px + b.h_px / 2.0 > f64::from(k.height_px) - 1.0 - margin_px
}
