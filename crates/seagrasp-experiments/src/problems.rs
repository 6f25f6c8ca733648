//! Planning problems shared by the benchmarks (`seagrasp bench plan`, the OMPL peer) and tests:
//! the 8-DoF §5.2 tank on a surveyed map, and a 4-DoF SeaArm-2 problem on a hand-built map.

use std::sync::Arc;

use nalgebra::Point3;
use seagrasp_arm::{ArmModel, DhVariable};
use seagrasp_geometry::Pose;
use seagrasp_map::OccupancyOcTree;

use crate::waypoints::{known_map_setup, waypoints};
use seagrasp_plan::collision::{ArmCollisionChecker, Obb, VoxelGrid, VoxelGridOptions};
use seagrasp_plan::robot::PlanningRobot;
use seagrasp_plan::PlanError;

/// A planning problem: robot, known static boxes, the map, a checker on both, and queries.
#[derive(Debug, Clone)]
pub struct PlanningProblem {
    /// Short name (`"8dof"`, `"4dof"`).
    pub name: &'static str,
    /// One line of description.
    pub description: &'static str,
    /// The robot.
    pub robot: Arc<PlanningRobot>,
    /// Static boxes the checker also tests.
    pub static_boxes: Vec<Obb>,
    /// The occupancy map.
    pub map: OccupancyOcTree,
    /// Checker against the map's snapshot and the boxes.
    pub checker: ArmCollisionChecker,
    /// (start, goal) pairs.
    pub queries: Vec<(Vec<f64>, Vec<f64>)>,
}

/// The §5.2 tank: the 8-DoF gantry + arm between the three way-points on the surveyed map.
pub fn tank_8dof() -> Result<PlanningProblem, PlanError> {
    let (robot, scene, map, checker) = known_map_setup()?;
    let wps = waypoints();
    Ok(PlanningProblem {
        name: "8dof",
        description: "8-DoF gantry + arm, §5.2 tank, surveyed 2 cm map, WP1→2, 2→3, 3→1",
        robot,
        static_boxes: scene.static_boxes,
        map,
        checker,
        queries: [(0, 1), (1, 2), (2, 0)]
            .iter()
            .map(|&(i, j)| (wps[i].clone(), wps[j].clone()))
            .collect(),
    })
}

/// SeaArm-2 (paper 1, 4 joints) hanging from a fixed base 1.2 m above a floor (as under an AUV),
/// swinging its outstretched arm from one side of a 0.12 × 0.18 × 0.26 m block of voxels (2 cm
/// map, built by hand) to the other. The
/// gripper row (frame 10) is dropped: the gripper is closed and its fingers are covered by the
/// last link's capsule.
pub fn seaarm2_4dof() -> Result<PlanningProblem, PlanError> {
    let mut arm = ArmModel::seaarm2();
    arm.rows
        .retain(|r| !matches!(r.variable(), DhVariable::Gripper { .. }));
    arm.gripper = None;
    arm.named_frames.retain(|_, f| *f <= 9);
    let radii = arm
        .rows
        .iter()
        .map(|r| {
            if r.length_bound_m(&[]) == 0.0 {
                0.0
            } else {
                0.03
            }
        })
        .collect();
    let robot = Arc::new(PlanningRobot {
        world_from_base: Pose::from_parts(
            nalgebra::Translation3::new(0.0, 0.0, 1.2),
            nalgebra::UnitQuaternion::from_axis_angle(
                &nalgebra::Vector3::x_axis(),
                std::f64::consts::PI,
            ),
        ),
        prismatic: vec![],
        base_from_arm: Pose::identity(),
        arm_max_acceleration_rad_s2: vec![1.0; arm.dof()],
        arm,
        link_radii_m: radii,
        extra_capsules: vec![],
        gripper_rad: 0.0,
    });
    let mut map = OccupancyOcTree::with_resolution(0.02)?;
    let r = map.resolution();
    // A block of voxel centres x ∈ [0.22, 0.32], y ∈ [−0.08, 0.08], z ∈ [0.85, 1.09] m, across
    // the arc the outstretched arm sweeps at q1 = 0.
    for i in 0..6 {
        for j in 0..9 {
            for k in 0..13 {
                let p = Point3::new(
                    0.22 + r * f64::from(i),
                    -0.08 + r * f64::from(j),
                    0.85 + r * f64::from(k),
                );
                map.update_point(&p, true)?;
            }
        }
    }
    let floor = Obb::new(
        Pose::translation(0.0, 0.0, -0.05),
        nalgebra::Vector3::new(2.0, 2.0, 0.1),
    )?;
    let grid = VoxelGrid::from_octree(
        &map,
        &Point3::new(-1.0, -1.0, 0.0),
        &Point3::new(1.0, 1.0, 1.5),
        VoxelGridOptions::default(),
    )?;
    let checker = ArmCollisionChecker::new(robot.clone(), Some(Arc::new(grid)), vec![floor])?;
    Ok(PlanningProblem {
        name: "4dof",
        description: "4-DoF SeaArm-2, a block of voxels across its swing, 2 cm map",
        robot,
        static_boxes: vec![floor],
        map,
        checker,
        queries: vec![
            (vec![-1.2, 0.8, -1.0, 0.0], vec![1.2, 0.8, -1.0, 0.0]),
            (vec![1.2, 0.8, -1.0, 0.0], vec![-1.0, 0.0, 0.0, 1.0]),
        ],
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use seagrasp_plan::{DiscreteMotionValidator, StateValidityChecker};

    #[test]
    fn seaarm2_queries_are_valid_and_blocked_by_the_wall() {
        let mut p = seaarm2_4dof().unwrap();
        let space = p.robot.joint_space().unwrap();
        let mut m = DiscreteMotionValidator::new(0.01).unwrap();
        for (s, g) in p.queries.clone() {
            assert!(p.checker.is_valid(&s), "start {s:?}");
            assert!(p.checker.is_valid(&g), "goal {g:?}");
            assert!(
                !m.check_motion(&space, &mut p.checker, &s, &g),
                "direct motion free: {s:?} → {g:?}"
            );
        }
    }
}
