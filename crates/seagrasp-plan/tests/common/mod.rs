//! Shared test robots and maps.
#![allow(dead_code)]

use std::collections::BTreeMap;
use std::f64::consts::PI;

use nalgebra::Vector3;
use seagrasp_arm::{ArmModel, DhRow, JointSpec};
use seagrasp_geometry::{Point3, Pose};
use seagrasp_map::OccupancyOcTree;
use seagrasp_plan::{PlanningRobot, PrismaticAxis};

/// A planar "stick" robot: gantry x ∈ [0, 2] m, y ∈ [−1, 1] m, and one revolute joint about z
/// carrying a 0.3 m link (DH row `(0, q, 0.3, 0)`), capsule radius `radius_m`.
pub fn stick_robot(radius_m: f64) -> PlanningRobot {
    let arm = ArmModel {
        name: "stick".into(),
        rows: vec![DhRow::joint(0.0, 0.0, 0.3, 0.0, 0).into()],
        joints: vec![JointSpec {
            name: "q1".into(),
            lower_rad: -PI,
            upper_rad: PI,
            max_velocity_rad_s: 1.0,
        }],
        gripper: None,
        named_frames: BTreeMap::new(),
    };
    let axis = |name: &str, axis: Vector3<f64>, lower_m: f64, upper_m: f64| PrismaticAxis {
        name: name.into(),
        axis,
        lower_m,
        upper_m,
        max_velocity_m_s: 0.3,
        max_acceleration_m_s2: 0.5,
    };
    PlanningRobot {
        world_from_base: Pose::identity(),
        prismatic: vec![
            axis("x", Vector3::x(), 0.0, 2.0),
            axis("y", Vector3::y(), -1.0, 1.0),
        ],
        base_from_arm: Pose::identity(),
        arm,
        arm_max_acceleration_rad_s2: vec![2.0],
        link_radii_m: vec![radius_m],
        extra_capsules: vec![],
        gripper_rad: 0.0,
    }
}

/// Marks every voxel whose centre lies in `[min, max]` occupied (one hit each, log-odds 0.85 ≥
/// the 0.5 threshold).
pub fn fill_box(tree: &mut OccupancyOcTree, min: [f64; 3], max: [f64; 3]) {
    let r = tree.resolution();
    let n = |i: usize| ((max[i] - min[i]) / r).round() as usize;
    for i in 0..=n(0) {
        for j in 0..=n(1) {
            for k in 0..=n(2) {
                let p = Point3::new(
                    min[0] + i as f64 * r,
                    min[1] + j as f64 * r,
                    min[2] + k as f64 * r,
                );
                tree.update_point(&p, true).unwrap();
            }
        }
    }
}

/// A wall at x ∈ [0.95, 1.05] m across y ∈ [−1.4, 1.4] m, z ∈ [−0.2, 0.2] m, with a slot
/// |y| < `half_gap_m` through it, at 2 cm voxels.
pub fn slotted_wall(half_gap_m: f64) -> OccupancyOcTree {
    let mut t = OccupancyOcTree::with_resolution(0.02).unwrap();
    fill_box(&mut t, [0.95, -1.4, -0.2], [1.05, -half_gap_m - 0.01, 0.2]);
    fill_box(&mut t, [0.95, half_gap_m + 0.01, -0.2], [1.05, 1.4, 0.2]);
    t
}
