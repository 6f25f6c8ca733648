//! Mode 4, Grasp (paper 1, Table IV): the object's position from the estimator, its heading
//! from the image, a planned configuration for the jaws around it ([`super::GraspPlanner`]),
//! open, approach, descend, close.

use super::plan::{GraspPlanner, PlanObject};
use super::runner::Runner;
use super::{GraspObserver, MissionState, Perception};
use crate::{MissionError, Mode};
use nalgebra::{Point3, Vector3};
use seagrasp_geometry::{CameraModel, Pose};
use seagrasp_hal::{ArmDriver, CameraSource, Clock, GripperDriver};
use seagrasp_ranging::{BoxPx, ObjectEstimate};

/// Grasp: the heading is the axial mean of the samples' image orientations back-projected onto
/// the horizontal plane through `estimate`'s position; the planner
/// ([`super::GraspPlanner`], around inverse kinematics, Eq. (19) iterated,
/// [`seagrasp_arm::ik`]) puts the jaws around the object with the hinge along it, every body of
/// the arm clear of the floor and the object, and plans a clear descent from above; open at
/// the pre-grasp point, descend, close with a PWM duty that limits the force. Returns the pre-grasp configuration (Retrieve
/// lifts back to it).
///
/// # Errors
/// [`MissionError::Unreachable`] if no IK solution puts the jaws on the object,
/// [`MissionError::NoClearGrasp`] if none does so clear of floor and object, and the tick's
/// errors.
pub(super) fn grasp<P, V, F>(
    r: &mut Runner<'_, P, V, F>,
    st: &MissionState,
    estimate: &ObjectEstimate,
    yaw: f64,
) -> Result<Vec<f64>, MissionError>
where
    P: ArmDriver + GripperDriver + CameraSource + Clock,
    V: Perception,
    F: GraspObserver,
{
    let cfg = &st.cfg;
    // 4) Grasp: the heading checked by `trust::check` (the views' outlier-free axial mean).
    let start = r.ctl.platform.now_s();
    let object = PlanObject::new(
        &cfg.planner,
        estimate.position_base_m,
        yaw,
        estimate.footprint_m,
        cfg.floor_z_m,
    );
    let p_obj = object.centre_base_m;
    r.io.log.grasp_target_base_m = Some([p_obj.x, p_obj.y, p_obj.z]);
    r.io.log.grasp_yaw_rad = Some(yaw);
    let planner = GraspPlanner::new(r.ctl.model, r.gripper_frame, cfg.floor_z_m, &cfg.planner);
    let plan = planner.plan(&object, Point3::from(cfg.grip_point_m))?;
    r.io.log.grasp_clearance_m = Some(plan.clearance_m);
    let q_pre = plan
        .descent
        .first()
        .cloned()
        .unwrap_or_else(|| plan.q_grasp.clone());
    // Open, approach, wait until open (measuring the motor's strength), descend, close.
    let g0 = r.ctl.platform.read_gripper()?;
    let tick0 = r.io.log.gripper_rad.len();
    r.ctl.platform.set_pwm(-1.0)?;
    r.move_to(Mode::Grasp, &q_pre)?;
    let duty = open_fully(r, cfg, g0.angle_rad, g0.t_s, tick0)?;
    for q in plan.descent.iter().skip(1) {
        r.move_to(Mode::Grasp, q)?;
    }
    r.move_to(Mode::Grasp, &plan.q_grasp)?;
    r.ctl.platform.set_pwm(duty)?;
    let t3 = r.ctl.platform.now_s();
    let mut still = 0.0;
    loop {
        r.tick(Mode::Grasp, &mut |q, _, _| Ok(vec![0.0; q.len()]))?;
        let g = r.ctl.platform.read_gripper()?;
        still = if g.velocity_rad_s.abs() < 1e-3 {
            still + 1.0 / cfg.search.control_rate_hz
        } else {
            0.0
        };
        // A weak motor closes slower: give it the time a healthy one would need, over its
        // measured strength.
        let budget = 5.0 / r.io.log.gripper_strength.unwrap_or(1.0).max(0.05);
        if still > 0.3 || r.ctl.platform.now_s() - t3 > budget {
            r.io.log.closed_at_rad = Some(g.angle_rad);
            break;
        }
    }
    r.span(Mode::Grasp, start);
    Ok(q_pre)
}

/// Waits (holding still) until the gripper is open, at most `gripper_open_timeout_s`, and
/// returns the duty to close with: a motor that opened at a fraction `k` of the speed full
/// duty should give ([`seagrasp_arm::GripperSpec::max_velocity_rad_s`]) is weak, and its
/// squeeze at stall (duty × stall force) falls by the same `k`, so it closes with
/// `grip_duty / k` (at most 1) to squeeze as hard as a healthy one would.
///
/// # Errors
/// [`MissionError::Timeout`] if the gripper does not open in time, and the tick's errors.
fn open_fully<P, V, F>(
    r: &mut Runner<'_, P, V, F>,
    cfg: &super::GraspConfig,
    from_rad: f64,
    since_s: f64,
    tick0: usize,
) -> Result<f64, MissionError>
where
    P: ArmDriver + GripperDriver + CameraSource + Clock,
    V: Perception,
    F: GraspObserver,
{
    let Some(spec) = r.ctl.model.gripper.clone() else {
        return Ok(cfg.grip_duty);
    };
    let open = spec.open_rad.max(spec.closed_rad);
    let start = r.ctl.platform.now_s();
    let mut g = r.ctl.platform.read_gripper()?;
    while g.angle_rad < open - 1e-3 {
        if r.ctl.platform.now_s() - start > cfg.gripper_open_timeout_s {
            return Err(MissionError::Timeout {
                mode: Mode::Grasp,
                elapsed_s: r.ctl.platform.now_s() - since_s,
            });
        }
        r.tick(Mode::Grasp, &mut |q, _, _| Ok(vec![0.0; q.len()]))?;
        g = r.ctl.platform.read_gripper()?;
    }
    // The opening's mean speed against full duty's, from when it was told to open to the
    // first tick it was seen open (a healthy gripper that was already open measures nothing).
    let log = &r.io.log;
    let open_at = (tick0..log.gripper_rad.len())
        .find(|&i| log.gripper_rad[i] >= open - 1e-3)
        .and_then(|i| log.telemetry.get(i))
        .map_or(r.ctl.platform.now_s(), |t| t.t_s);
    let opened = g.angle_rad - from_rad;
    let took = open_at - since_s;
    let strength = if opened > 0.2 && took > 0.0 && spec.max_velocity_rad_s > 0.0 {
        // Seen open one tick late at most: a healthy motor measures just under 1.
        (opened / took / spec.max_velocity_rad_s).min(1.0)
    } else {
        1.0
    };
    r.io.log.gripper_strength = Some(strength);
    let duty = if strength < 0.9 {
        (cfg.grip_duty / strength.max(1e-3)).min(1.0)
    } else {
        cfg.grip_duty
    };
    r.io.log.grip_duty = Some(duty);
    Ok(duty)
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
