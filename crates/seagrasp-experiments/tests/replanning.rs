//! Execution among an obstacle the map does not know at the start (paper 2, Fig. 14): the first
//! path goes straight through it; the simulated depth sensor discovers it while the robot moves;
//! the executor stops and replans; the executed motion never touches the true wall.
#![allow(clippy::unwrap_used, clippy::print_stdout)] // tests, benches and examples may

#[path = "../../seagrasp-plan/tests/common/mod.rs"]
mod common;

use std::sync::Arc;
use std::time::Duration;

use nalgebra::{Point3, UnitQuaternion, Vector3};
use seagrasp_experiments::waypoints::sensor::MeshDepthSensor;
use seagrasp_geometry::Pose;
use seagrasp_map::OccupancyOcTree;
use seagrasp_plan::{
    ArmCollisionChecker, DiscreteMotionValidator, ExecutionConfig, Executor, Obb,
    StateValidityChecker, VoxelGridOptions,
};
use seagrasp_sim::TriMesh;

fn wall() -> (TriMesh, Obb) {
    let size = Vector3::new(0.1, 1.0, 0.6);
    let pose = Pose::translation(1.0, 0.0, 0.0);
    let mut mesh = TriMesh::cuboid(size);
    mesh.transform(&pose);
    (mesh, Obb::new(pose, size).unwrap())
}

fn config(seed: u64) -> ExecutionConfig {
    ExecutionConfig {
        control_period_s: 0.02,
        scan_period_s: 0.1,
        plan_time: Duration::from_secs(2),
        edge_resolution: 0.01,
        shortcut_attempts: 100,
        max_replans: 30,
        max_time_s: 120.0,
        grid_min: Point3::new(-0.5, -1.5, -0.5),
        grid_max: Point3::new(2.5, 1.5, 0.5),
        grid_options: VoxelGridOptions::default(),
        seed,
    }
}

fn sensor(mesh: TriMesh) -> MeshDepthSensor {
    // Looking along +x from the gantry head, image "down" = −z, panning ±0.8 rad once a second.
    let look = Pose::from_parts(
        nalgebra::Translation3::identity(),
        UnitQuaternion::face_towards(&Vector3::x(), &-Vector3::z()),
    );
    let mut s = MeshDepthSensor::new(vec![mesh], look, (1.0, 0.7), (24, 16), 0.6).unwrap();
    s.pan_amplitude_rad = 0.8;
    s.pan_period_s = 1.0;
    s
}

#[test]
fn replans_when_the_wall_appears_and_never_touches_it() {
    let robot = Arc::new(common::stick_robot(0.02));
    let (mesh, truth) = wall();
    let start = [0.2, 0.0, 0.0];
    let goal = [1.6, 0.0, 0.0];
    // The direct motion goes through the wall: the obstacle is on the initial path.
    let mut judge = ArmCollisionChecker::new(robot.clone(), None, vec![truth]).unwrap();
    let space = robot.joint_space().unwrap();
    let mut motion = DiscreteMotionValidator::new(0.01).unwrap();
    assert!(!motion.check_motion(&space, &mut judge, &start, &goal));
    // And the sensor cannot see it from the start (range 0.6 m, wall at 0.95 m).
    let mut s = sensor(mesh);
    let mut map = OccupancyOcTree::with_resolution(0.02).unwrap();
    for seed in [1, 2, 3] {
        map.clear();
        let mut exec = Executor::new(robot.clone(), vec![], config(seed)).unwrap();
        let report = exec.run(&mut map, &mut s, &start, &goal).unwrap();
        assert!(report.reached, "seed {seed}: {:?}", report.failure);
        println!(
            "seed {seed}: replans {} plans_ms {:?} scans {} time {:.1} s",
            report.replans,
            report.plans.iter().map(|p| p.plan_ms).collect::<Vec<_>>(),
            report.scans,
            report.time_s
        );
        assert!(report.replans >= 1, "seed {seed}: no replan");
        assert_eq!(report.plans.len(), report.replans + 1);
        // The first plan, on the empty map, was the straight line (length 1.4 m).
        assert!(
            (report.plans[0].path_length - 1.4).abs() < 1e-9,
            "{:?}",
            report.plans[0]
        );
        assert_eq!(report.executed.last().unwrap().1, goal.to_vec());
        // Judged against the true box: no executed state touches it. Between states 20 ms apart
        // the gantry moves ≤ 6 mm and the joint ≤ 0.02 rad (its speed limits), so the stick's
        // tip moves ≤ 1.3 cm; the wall is 10 cm thick.
        for (t, q) in &report.executed {
            assert!(
                judge.is_valid(q),
                "seed {seed}: collision at t = {t} s, q = {q:?}"
            );
        }
        for w in report.executed.windows(2) {
            let limits = [0.3, 0.3, 1.0];
            for (j, lim) in limits.iter().enumerate() {
                assert!((w[1].1[j] - w[0].1[j]).abs() <= lim * 0.02 * (1.0 + 1e-9));
            }
        }
        assert!(map.num_leaf_nodes() > 0 && report.scans > 10);
    }
}

#[test]
fn execution_is_deterministic_in_the_seed() {
    let robot = Arc::new(common::stick_robot(0.02));
    let (mesh, _) = wall();
    let run = |seed| {
        let mut map = OccupancyOcTree::with_resolution(0.02).unwrap();
        let mut exec = Executor::new(robot.clone(), vec![], config(seed)).unwrap();
        exec.run(
            &mut map,
            &mut sensor(mesh.clone()),
            &[0.2, 0.0, 0.0],
            &[1.6, 0.0, 0.0],
        )
        .unwrap()
    };
    let (a, b, c) = (run(5), run(5), run(6));
    assert_eq!(a.executed, b.executed);
    assert_eq!(a.replans, b.replans);
    assert_ne!(a.executed, c.executed);
}
