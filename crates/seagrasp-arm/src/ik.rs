//! Inverse kinematics by iterating the damped least-squares step of Eq. (19) on a weighted
//! task: the position of a point attached to a frame, plus optional axis alignments (for
//! SeaArm-2's grasp: the jaws' hinge along the object, the fingers pointing down). With more
//! task rows than joints the result is the weighted least-squares compromise; joint limits are
//! enforced by clamping every iterate.

use crate::{forward_kinematics, ArmData, ArmError, ArmModel};
use nalgebra::{DMatrix, DVector, Point3, Vector3};

/// Keep axis `local` of the frame (a unit vector in the frame's coordinates) along `target`
/// (base frame), with weight `weight` (metres per radian: how a radian of misalignment trades
/// against position error).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AxisGoal {
    /// The axis in the frame's coordinates.
    pub local: Vector3<f64>,
    /// The direction it should point in, base frame.
    pub target: Vector3<f64>,
    /// Weight, metres per radian.
    pub weight: f64,
    /// Accept the axis pointing either way (hinge axes are symmetric).
    pub either_sign: bool,
}

/// Turn the frame about its axis `about` (frame coordinates) until its axis `hinge` lines up
/// with `target` projected on the plane normal to `about` — one constraint, what a wrist roll
/// can satisfy whatever the approach direction (SeaArm-2's joint 4 aligning the jaws' hinge with
/// a fish's long axis).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RollGoal {
    /// The rotation axis in frame coordinates (the approach axis).
    pub about: Vector3<f64>,
    /// The axis to line up, frame coordinates (the hinge).
    pub hinge: Vector3<f64>,
    /// Target direction, base frame (either sign).
    pub target: Vector3<f64>,
    /// Weight, metres per radian.
    pub weight: f64,
}

impl RollGoal {
    /// The signed roll error (radians) at `rotation` (base_from_frame), in (−π/2, π/2].
    pub fn error_rad(&self, rotation: &nalgebra::UnitQuaternion<f64>) -> f64 {
        let a = (rotation * self.about).normalize();
        let h = rotation * self.hinge;
        let t = self.target - a * a.dot(&self.target);
        if t.norm() < 1e-9 {
            return 0.0;
        }
        let mut ang = a.dot(&h.cross(&t)).atan2(h.dot(&t));
        // Hinges are symmetric: fold into (−π/2, π/2].
        if ang > std::f64::consts::FRAC_PI_2 {
            ang -= std::f64::consts::PI;
        } else if ang <= -std::f64::consts::FRAC_PI_2 {
            ang += std::f64::consts::PI;
        }
        ang
    }
}

/// An IK problem for one frame.
#[derive(Debug, Clone, PartialEq)]
pub struct IkGoal {
    /// The frame.
    pub frame: usize,
    /// A point fixed in the frame (its coordinates in the frame), metres.
    pub point_in_frame: Point3<f64>,
    /// Where that point should be, base frame, metres.
    pub target: Point3<f64>,
    /// Orientation goals.
    pub axes: Vec<AxisGoal>,
    /// Roll goals.
    pub rolls: Vec<RollGoal>,
}

/// The result of [`solve_ik`].
#[derive(Debug, Clone, PartialEq)]
pub struct IkSolution {
    /// Joint angles, radians.
    pub q: Vec<f64>,
    /// Remaining position error, metres.
    pub position_error_m: f64,
    /// Remaining misalignment of each axis goal, radians.
    pub axis_errors_rad: Vec<f64>,
    /// Remaining error of each roll goal, radians.
    pub roll_errors_rad: Vec<f64>,
    /// Iterations used.
    pub iterations: usize,
}

/// Solves `goal` from `q0` by damped least-squares iterations (Eq. (19) with damping `lambda`),
/// at most `max_iterations`, stopping when the step is below 1e-9 rad.
///
/// # Errors
/// [`ArmError`] for a bad frame, joint count or non-finite input.
pub fn solve_ik(
    model: &ArmModel,
    goal: &IkGoal,
    q0: &[f64],
    gripper_rad: f64,
    lambda: f64,
    max_iterations: usize,
) -> Result<IkSolution, ArmError> {
    model.check_frame(goal.frame)?;
    let mut data = ArmData::new(model);
    let mut q = q0.to_vec();
    model.clamp_to_limits(&mut q);
    let n = model.dof();
    let rows = 3 + 3 * goal.axes.len() + goal.rolls.len();
    let mut iterations = 0;
    for it in 0..max_iterations {
        iterations = it + 1;
        forward_kinematics(model, &mut data, &q, gripper_rad)?;
        data.update_jacobian(model, goal.frame)?;
        let pose = *data.frame(goal.frame)?;
        let p = pose * goal.point_in_frame;
        let lever = p - pose.translation.vector;
        let j = data.jacobian();
        let mut a = DMatrix::zeros(rows, n);
        let mut e = DVector::zeros(rows);
        // Position of the attached point: v_p = v_o + ω × r = J_v q̇ − [r]× J_ω q̇.
        for c in 0..n {
            let jv = Vector3::new(j[(0, c)], j[(1, c)], j[(2, c)]);
            let jw = Vector3::new(j[(3, c)], j[(4, c)], j[(5, c)]);
            let col = jv + jw.cross(&lever.coords);
            for r in 0..3 {
                a[(r, c)] = col[r];
            }
        }
        let dp = goal.target - p;
        for r in 0..3 {
            e[r] = dp[r];
        }
        // Axes: d(axis)/dt = ω × axis; the error axis × target (rotation that aligns them).
        for (k, g) in goal.axes.iter().enumerate() {
            let axis = pose.rotation * g.local;
            let mut target = g.target;
            if g.either_sign && axis.dot(&target) < 0.0 {
                target = -target;
            }
            let err = axis.cross(&target);
            for c in 0..n {
                let jw = Vector3::new(j[(3, c)], j[(4, c)], j[(5, c)]);
                let col = jw.cross(&axis);
                for r in 0..3 {
                    a[(3 + 3 * k + r, c)] = g.weight * col[r];
                }
            }
            for r in 0..3 {
                e[3 + 3 * k + r] = g.weight * err[r];
            }
        }
        let base = 3 + 3 * goal.axes.len();
        for (k, g) in goal.rolls.iter().enumerate() {
            let about = (pose.rotation * g.about).normalize();
            for c in 0..n {
                let jw = Vector3::new(j[(3, c)], j[(4, c)], j[(5, c)]);
                a[(base + k, c)] = g.weight * about.dot(&jw);
            }
            e[base + k] = g.weight * g.error_rad(&pose.rotation);
        }
        let pinv = crate::dls_pseudo_inverse(&a, lambda)?;
        let dq = pinv * e;
        let mut step: f64 = 0.0;
        for (qi, d) in q.iter_mut().zip(dq.iter()) {
            *qi += d;
            step = step.max(d.abs());
        }
        model.clamp_to_limits(&mut q);
        if step < 1e-9 {
            break;
        }
    }
    forward_kinematics(model, &mut data, &q, gripper_rad)?;
    let pose = *data.frame(goal.frame)?;
    let p = pose * goal.point_in_frame;
    let axis_errors_rad = goal
        .axes
        .iter()
        .map(|g| {
            let c = (pose.rotation * g.local)
                .normalize()
                .dot(&g.target.normalize());
            let c = if g.either_sign { c.abs() } else { c };
            c.clamp(-1.0, 1.0).acos()
        })
        .collect();
    let roll_errors_rad = goal
        .rolls
        .iter()
        .map(|g| g.error_rad(&pose.rotation).abs())
        .collect();
    Ok(IkSolution {
        q,
        position_error_m: (goal.target - p).norm(),
        axis_errors_rad,
        roll_errors_rad,
        iterations,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reaches_the_fk_of_a_known_configuration() {
        let model = ArmModel::seaarm2();
        let q_true = [0.4, 0.9, -1.7, 0.3];
        let pose = model.fk(&q_true, 0.0, 10).unwrap();
        let goal = IkGoal {
            frame: 10,
            point_in_frame: Point3::origin(),
            target: Point3::from(pose.translation.vector),
            axes: vec![],
            rolls: vec![],
        };
        let sol = solve_ik(&model, &goal, &[0.0, 1.2, -2.0, 0.0], 0.0, 1e-6, 200).unwrap();
        assert!(sol.position_error_m < 1e-9, "{sol:?}");
    }

    #[test]
    fn aligns_an_axis_when_the_arm_has_the_freedom() {
        let model = ArmModel::seaarm2();
        let q_true = [0.2, 1.0, -2.2, 0.5];
        let pose = model.fk(&q_true, 0.0, 10).unwrap();
        // Position + the hinge axis (y10) of the true configuration: 5 constraints, 4 joints,
        // but consistent, so the solver finds an exact solution.
        let goal = IkGoal {
            frame: 10,
            point_in_frame: Point3::origin(),
            target: Point3::from(pose.translation.vector),
            axes: vec![AxisGoal {
                local: Vector3::y(),
                target: pose.rotation * Vector3::y(),
                weight: 0.1,
                either_sign: false,
            }],
            rolls: vec![],
        };
        let sol = solve_ik(&model, &goal, &[0.0, 1.0, -2.0, 0.0], 0.0, 1e-8, 500).unwrap();
        assert!(sol.position_error_m < 1e-6, "{sol:?}");
        assert!(sol.axis_errors_rad[0] < 1e-5, "{sol:?}");
    }

    #[test]
    fn roll_goal_error_by_hand_and_solved() {
        // Frame = base; about x, hinge y; target at 30° from y in the y–z plane, plus an x
        // component that the projection removes.
        let g = RollGoal {
            about: Vector3::x(),
            hinge: Vector3::y(),
            target: Vector3::new(5.0, 30f64.to_radians().cos(), 30f64.to_radians().sin()),
            weight: 1.0,
        };
        let e = g.error_rad(&nalgebra::UnitQuaternion::identity());
        assert!((e - 30f64.to_radians()).abs() < 1e-12);
        // Hinge symmetry: 170° is −10°.
        let g2 = RollGoal {
            target: Vector3::new(
                0.0,
                (170f64).to_radians().cos(),
                (170f64).to_radians().sin(),
            ),
            ..g
        };
        assert!(
            (g2.error_rad(&nalgebra::UnitQuaternion::identity()) + 10f64.to_radians()).abs()
                < 1e-12
        );
        // On SeaArm-2: reach a floor point with the jaws' hinge along a given yaw.
        let model = ArmModel::seaarm2();
        for yaw in [0.0f64, 0.8, 1.57, 2.4] {
            let goal = IkGoal {
                frame: 10,
                point_in_frame: Point3::new(0.01, 0.0, 0.0),
                target: Point3::new(0.32, 0.03, 0.0),
                axes: vec![],
                rolls: vec![RollGoal {
                    about: Vector3::x(),
                    hinge: Vector3::y(),
                    target: Vector3::new(yaw.cos(), yaw.sin(), 0.0),
                    weight: 0.1,
                }],
            };
            let sol = solve_ik(&model, &goal, &[0.0, 1.0, -2.0, 0.0], 1.0, 1e-6, 500).unwrap();
            assert!(
                sol.position_error_m < 1e-4 && sol.roll_errors_rad[0] < 1e-3,
                "yaw {yaw}: {sol:?}"
            );
        }
    }
}
