//! Planning and damped-least-squares control on a URDF arm, unchanged: the ECA ARM 5E as
//! seagrasp ships it in URDF (`crates/seagrasp-arm/arms/eca_arm5e.urdf`) plans around a box
//! with RRT-Connect, and the velocity controller drives its claw to a reachable point.
#![allow(clippy::unwrap_used, clippy::print_stdout)] // tests, benches and examples may

use std::path::Path;
use std::sync::Arc;
use std::time::Duration;

use nalgebra::{Isometry3, Vector3};
use seagrasp_arm::urdf::UrdfOptions;
use seagrasp_arm::{
    forward_kinematics, ArmData, ArmModel, TaskRows, TaskTarget, VelocityController,
};
use seagrasp_geometry::Pose;
use seagrasp_plan::path::interpolate;
use seagrasp_plan::{
    ArmCollisionChecker, DiscreteMotionValidator, GoalState, Obb, Planner, PlanningRobot,
    RrtConnect, StateValidityChecker, Termination,
};

fn eca_urdf() -> ArmModel {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("../seagrasp-arm/arms/eca_arm5e.urdf");
    ArmModel::from_urdf_file(&p, &UrdfOptions::default())
        .unwrap()
        .model
}

fn robot(arm: ArmModel) -> PlanningRobot {
    // A 4 cm capsule on every row that has length (the URDF's motion rows have none).
    let radii = arm
        .rows
        .iter()
        .map(|r| {
            if r.length_bound_m(&arm.joints) > 1e-9 {
                0.04
            } else {
                0.0
            }
        })
        .collect();
    PlanningRobot {
        world_from_base: Pose::identity(),
        prismatic: vec![],
        base_from_arm: Pose::identity(),
        arm_max_acceleration_rad_s2: vec![1.0; arm.dof()],
        link_radii_m: radii,
        extra_capsules: vec![],
        gripper_rad: 0.0,
        arm,
    }
}

#[test]
fn rrt_connect_plans_a_urdf_arm_around_a_box() {
    let robot = Arc::new(robot(eca_urdf()));
    // The ARM 5E hangs below its base (the URDF's part0 z points down towards the work). A
    // box in front of it, between a slew to the left and a slew to the right.
    let claw = robot.arm.frame_index("claw").unwrap();
    let start = [-1.0, 0.5, 0.6, 0.0];
    let goal = [1.0, 0.5, 0.6, 0.0];
    let mid = robot
        .arm
        .fk(&[0.0, 0.5, 0.6, 0.0], 0.0, claw)
        .unwrap()
        .translation
        .vector;
    let obstacle = Obb {
        world_from_box: Isometry3::translation(mid.x, mid.y, mid.z),
        half_extents_m: Vector3::new(0.1, 0.1, 0.1),
    };
    let space = robot.joint_space().unwrap();
    let mut checker = ArmCollisionChecker::new(robot.clone(), None, vec![obstacle]).unwrap();
    checker.set_self_collision(false);
    assert!(checker.is_valid(&start) && checker.is_valid(&goal));
    // The straight joint-space line sweeps the claw through the box: planning is needed.
    let mut motion = DiscreteMotionValidator::new(0.01).unwrap();
    assert!(!motion.check_motion(&space, &mut checker, &start, &goal));
    let sol = RrtConnect::new(3)
        .solve(
            &space,
            &mut checker,
            &mut motion,
            &start,
            &mut GoalState(goal.to_vec()),
            &Termination::time(Duration::from_secs(20)),
        )
        .unwrap();
    // Checked by a fresh checker at 5 mrad along the path.
    let mut fresh = ArmCollisionChecker::new(robot.clone(), None, vec![obstacle]).unwrap();
    fresh.set_self_collision(false);
    let dense = interpolate(&space, &sol.path, 0.005);
    assert!(dense.len() > sol.path.len());
    for q in &dense {
        assert!(fresh.is_valid(q), "{q:?}");
    }
    assert_eq!(sol.path.last().unwrap().as_slice(), &goal);
}

/// One position-control step of the claw towards `target` from `q` (DLS, Eq. (19)): returns
/// the commanded joint velocities and moves `q` by them over `dt`.
fn step(arm: &ArmModel, claw: usize, target: &Pose, q: &mut [f64], dt: f64) -> Vec<f64> {
    let mut data = ArmData::new(arm);
    forward_kinematics(arm, &mut data, q, 0.0).unwrap();
    let mut qdot = vec![0.0; arm.dof()];
    VelocityController::new(claw, TaskRows::POSITION)
        .joint_velocities(arm, &mut data, &TaskTarget::pose(*target), &[], &mut qdot)
        .unwrap();
    for (qi, v) in q.iter_mut().zip(&qdot) {
        *qi += v * dt;
    }
    qdot
}

#[test]
fn dls_control_drives_a_urdf_arms_claw_to_a_reachable_point() {
    let arm = eca_urdf();
    let claw = arm.frame_index("claw").unwrap();
    let target = arm.fk(&[0.4, 0.9, 1.1, 0.3], 0.0, claw).unwrap();
    let start = [-0.2, 0.5, 1.5, 0.0];
    let mut q = start.to_vec();
    for _ in 0..2000 {
        step(&arm, claw, &target, &mut q, 0.02);
    }
    let reached = arm.fk(&q, 0.0, claw).unwrap().translation.vector;
    let err = (reached - target.translation.vector).norm();
    println!("claw {err:.2e} m from the target after 40 s");
    assert!(err < 1e-4, "{err}");
    // The same controller on the DH model commands the same velocities along the way.
    let dh = ArmModel::eca_arm5e();
    let (mut q_dh, mut q_u) = (start.to_vec(), start.to_vec());
    for _ in 0..50 {
        let a = step(&dh, 5, &target, &mut q_dh, 0.02);
        let b = step(&arm, claw, &target, &mut q_u, 0.02);
        for (x, y) in a.iter().zip(&b) {
            assert!((x - y).abs() < 1e-9);
        }
    }
}
