//! The robot as the planner sees it: optional prismatic (gantry) axes carrying a DH arm, and one
//! capsule per link between consecutive DH frame origins.

use nalgebra::{Translation3, Vector3};
use seagrasp_arm::{forward_kinematics, ArmData, ArmModel};
use seagrasp_geometry::Pose;

use crate::collision::Capsule;
use crate::space::JointSpace;
use crate::PlanError;

/// One prismatic axis of a Cartesian base (a gantry axis): the base of the arm moves by
/// `q · axis` in the world.
#[derive(Debug, Clone, PartialEq)]
pub struct PrismaticAxis {
    /// Axis name (e.g. `"x"`).
    pub name: String,
    /// Unit direction in the world frame.
    pub axis: Vector3<f64>,
    /// Lower travel limit, metres.
    pub lower_m: f64,
    /// Upper travel limit, metres.
    pub upper_m: f64,
    /// Largest speed, m/s.
    pub max_velocity_m_s: f64,
    /// Largest acceleration, m/s².
    pub max_acceleration_m_s2: f64,
}

/// The immutable robot model for planning (Pinocchio's `Model`): `world_from_base` is the pose of
/// the gantry's zero; the state is `[prismatic axes…, arm joints…]`; the arm's base frame (DH
/// frame 0) sits at `world_from_base · Translation(Σ q_i axis_i) · base_from_arm`.
///
/// Link `k` (`k = 0 … rows − 1`) is the capsule from frame `k`'s origin to frame `k + 1`'s origin
/// with radius `link_radii_m[k]`; a radius of 0 means "no link here" (e.g. a pure twist row), and
/// a zero-length segment is a sphere. `extra_capsules` are capsules fixed to the arm's base (the
/// gantry head, a scanner on its pan-tilt), given in the arm's base frame.
#[derive(Debug, Clone)]
pub struct PlanningRobot {
    /// Pose of the gantry zero in the world.
    pub world_from_base: Pose,
    /// The prismatic axes, first in the state.
    pub prismatic: Vec<PrismaticAxis>,
    /// Pose of the arm's DH frame 0 relative to the moving gantry head.
    pub base_from_arm: Pose,
    /// The arm (revolute joints, DH table).
    pub arm: ArmModel,
    /// Largest acceleration per arm joint, rad/s² (the arm model stores only speeds).
    pub arm_max_acceleration_rad_s2: Vec<f64>,
    /// Capsule radius of each DH link, metres (`arm.rows.len()` entries, ≥ 0).
    pub link_radii_m: Vec<f64>,
    /// Capsules fixed to the gantry head, in the arm's base frame.
    pub extra_capsules: Vec<Capsule>,
    /// Gripper angle used for the forward kinematics, radians.
    pub gripper_rad: f64,
}

/// The mutable workspace of a [`PlanningRobot`] (Pinocchio's `Data`).
#[derive(Debug, Clone)]
pub struct RobotData {
    arm: ArmData,
    /// The capsules of the last [`PlanningRobot::capsules`] call, in the world frame.
    pub capsules: Vec<Capsule>,
    /// Pose of the arm's DH frame 0 in the world at the last call.
    pub world_from_arm: Pose,
}

impl PlanningRobot {
    /// Checks the model: valid arm, one non-negative finite radius per DH row, positive limits,
    /// unit prismatic axes with `lower < upper`.
    pub fn validate(&self) -> Result<(), PlanError> {
        self.arm.validate()?;
        if self.link_radii_m.len() != self.arm.rows.len() {
            return Err(PlanError::Dimension {
                what: "link_radii_m (one per DH row)",
                expected: self.arm.rows.len(),
                got: self.link_radii_m.len(),
            });
        }
        for (i, r) in self.link_radii_m.iter().enumerate() {
            if !(r.is_finite() && *r >= 0.0) {
                return Err(PlanError::Param {
                    field: format!("link_radii_m[{i}]"),
                    value: *r,
                    reason: "must be a finite radius ≥ 0 m",
                });
            }
        }
        if self.arm_max_acceleration_rad_s2.len() != self.arm.dof() {
            return Err(PlanError::Dimension {
                what: "arm_max_acceleration_rad_s2 (one per arm joint)",
                expected: self.arm.dof(),
                got: self.arm_max_acceleration_rad_s2.len(),
            });
        }
        for (i, a) in self.arm_max_acceleration_rad_s2.iter().enumerate() {
            if !(a.is_finite() && *a > 0.0) {
                return Err(PlanError::Param {
                    field: format!("arm_max_acceleration_rad_s2[{i}]"),
                    value: *a,
                    reason: "must be a positive finite acceleration",
                });
            }
        }
        for (i, p) in self.prismatic.iter().enumerate() {
            let n = p.axis.norm();
            if (n - 1.0).abs() >= 1e-9 || !n.is_finite() {
                return Err(PlanError::Param {
                    field: format!("prismatic[{i}].axis"),
                    value: n,
                    reason: "must be a unit vector",
                });
            }
            if !(p.lower_m.is_finite() && p.upper_m.is_finite() && p.lower_m < p.upper_m) {
                return Err(PlanError::Param {
                    field: format!("prismatic[{i}].upper_m"),
                    value: p.upper_m,
                    reason: "must be finite and greater than lower_m",
                });
            }
            for (field, v) in [
                ("max_velocity_m_s", p.max_velocity_m_s),
                ("max_acceleration_m_s2", p.max_acceleration_m_s2),
            ] {
                if !(v.is_finite() && v > 0.0) {
                    return Err(PlanError::Param {
                        field: format!("prismatic[{i}].{field}"),
                        value: v,
                        reason: "must be positive and finite",
                    });
                }
            }
        }
        for (i, c) in self.extra_capsules.iter().enumerate() {
            c.validate().map_err(|_| PlanError::Param {
                field: format!("extra_capsules[{i}].radius_m"),
                value: c.radius_m,
                reason: "capsule must have finite end points and a radius ≥ 0",
            })?;
        }
        Ok(())
    }

    /// Number of state coordinates: prismatic axes plus arm joints.
    pub fn dof(&self) -> usize {
        self.prismatic.len() + self.arm.dof()
    }

    /// The joint space of the robot (prismatic travel, then arm joint limits).
    pub fn joint_space(&self) -> Result<JointSpace, PlanError> {
        let mut lower: Vec<f64> = self.prismatic.iter().map(|p| p.lower_m).collect();
        let mut upper: Vec<f64> = self.prismatic.iter().map(|p| p.upper_m).collect();
        lower.extend(self.arm.joints.iter().map(|j| j.lower_rad));
        upper.extend(self.arm.joints.iter().map(|j| j.upper_rad));
        JointSpace::new(lower, upper)
    }

    /// Speed limits, in state order (m/s for prismatic axes, rad/s for arm joints).
    pub fn velocity_limits(&self) -> Vec<f64> {
        self.prismatic
            .iter()
            .map(|p| p.max_velocity_m_s)
            .chain(self.arm.joints.iter().map(|j| j.max_velocity_rad_s))
            .collect()
    }

    /// Acceleration limits, in state order.
    pub fn acceleration_limits(&self) -> Vec<f64> {
        self.prismatic
            .iter()
            .map(|p| p.max_acceleration_m_s2)
            .chain(self.arm_max_acceleration_rad_s2.iter().copied())
            .collect()
    }

    /// A workspace for this robot.
    pub fn data(&self) -> RobotData {
        RobotData {
            arm: ArmData::new(&self.arm),
            capsules: Vec::with_capacity(self.arm.rows.len() + self.extra_capsules.len()),
            world_from_arm: Pose::identity(),
        }
    }

    /// Pose of the arm's DH frame 0 in the world for state `q` (only the prismatic part is used).
    pub fn world_from_arm(&self, q: &[f64]) -> Pose {
        let mut shift = Vector3::zeros();
        for (p, v) in self.prismatic.iter().zip(q) {
            shift += p.axis * *v;
        }
        self.world_from_base * Translation3::from(shift) * self.base_from_arm
    }

    /// Computes the world-frame capsules of state `q` into `data.capsules` (forward kinematics
    /// of the arm, Eq. (15) of paper 1, then the gantry shift). Errors: wrong length, non-finite
    /// values.
    pub fn capsules(&self, data: &mut RobotData, q: &[f64]) -> Result<(), PlanError> {
        crate::check_state("q", q, self.dof())?;
        let np = self.prismatic.len();
        forward_kinematics(&self.arm, &mut data.arm, &q[np..], self.gripper_rad)?;
        let world_from_arm = self.world_from_arm(q);
        data.world_from_arm = world_from_arm;
        data.capsules.clear();
        let frames = data.arm.frames();
        for (k, r) in self.link_radii_m.iter().enumerate() {
            if *r > 0.0 {
                let a = world_from_arm * nalgebra::Point3::from(frames[k].translation.vector);
                let b = world_from_arm * nalgebra::Point3::from(frames[k + 1].translation.vector);
                data.capsules.push(Capsule { a, b, radius_m: *r });
            }
        }
        for c in &self.extra_capsules {
            data.capsules.push(Capsule {
                a: world_from_arm * c.a,
                b: world_from_arm * c.b,
                radius_m: c.radius_m,
            });
        }
        Ok(())
    }

    /// The pairs of capsules (indices into [`RobotData::capsules`], lower first) checked for
    /// self-collision: every pair except those that touch whatever the joints do — MoveIt's
    /// "adjacent" and "always in collision" entries of its allowed-collision matrix, found here
    /// from the DH table instead of by sampling.
    ///
    /// A link capsule sits at chain position `k` (DH row `k`), a head capsule at position −1
    /// (fixed to frame 0), at distance `g` from frame 0's origin (0 for links). Link `k`'s
    /// length `√(a_k² + d_k²)` (a URDF joint's: `|origin|`, or its upper bound for a prismatic
    /// joint: [`seagrasp_arm::Row::length_bound_m`]) does not depend on the joints, so between capsules at positions
    /// `i < j` the chain is `L = Σ_{i<k<j} √(a_k² + d_k²)` long whatever the joints, and the
    /// pair is skipped when `L + g_i + g_j ≤ r_i + r_j` (they always overlap where they join).
    /// Two head capsules never move against each other and are skipped too.
    pub fn self_collision_pairs(&self) -> Vec<(usize, usize)> {
        // (chain position, radius, gap) per capsule, in `RobotData::capsules` order.
        let mut caps: Vec<(i64, f64, f64)> = Vec::new();
        for (k, r) in self.link_radii_m.iter().enumerate() {
            if *r > 0.0 {
                caps.push((k as i64, *r, 0.0));
            }
        }
        for c in &self.extra_capsules {
            let g = crate::collision::segment_segment_distance_sq(
                &c.a,
                &c.b,
                &nalgebra::Point3::origin(),
                &nalgebra::Point3::origin(),
            )
            .sqrt();
            caps.push((-1, c.radius_m, g));
        }
        let len: Vec<f64> = self
            .arm
            .rows
            .iter()
            .map(|r| r.length_bound_m(&self.arm.joints))
            .collect();
        let mut pairs = Vec::new();
        for i in 0..caps.len() {
            for j in i + 1..caps.len() {
                let (a, b) = if caps[i].0 <= caps[j].0 {
                    (caps[i], caps[j])
                } else {
                    (caps[j], caps[i])
                };
                if a.0 == -1 && b.0 == -1 {
                    continue;
                }
                let between: f64 = len[(a.0 + 1) as usize..b.0 as usize].iter().sum();
                if between + a.2 + b.2 > a.1 + b.1 {
                    pairs.push((i, j));
                }
            }
        }
        pairs
    }

    /// World pose of DH frame `frame` of the arm for state `q` (e.g. the end effector).
    pub fn frame_pose(
        &self,
        data: &mut RobotData,
        q: &[f64],
        frame: usize,
    ) -> Result<Pose, PlanError> {
        crate::check_state("q", q, self.dof())?;
        let np = self.prismatic.len();
        forward_kinematics(&self.arm, &mut data.arm, &q[np..], self.gripper_rad)?;
        Ok(self.world_from_arm(q) * *data.arm.frame(frame)?)
    }
}
