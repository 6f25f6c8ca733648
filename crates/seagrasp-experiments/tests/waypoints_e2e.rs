//! End to end: one cycle of paper 2's §5.2 experiment in the simulator, map empty at the start.
#![allow(clippy::unwrap_used, clippy::print_stdout)] // tests, benches and examples may

use seagrasp_experiments::waypoints::{run_waypoints, SensorKind};

#[test]
fn one_cycle_reaches_every_waypoint_replans_and_never_touches_the_true_scene() {
    let run = run_waypoints(1, 1, SensorKind::Laser, |_| {}).unwrap();
    let (legs, map) = (run.legs, run.map);
    assert_eq!(legs.len(), 3);
    for l in &legs {
        assert!(l.reached, "leg to WP{}: {:?}", l.to + 1, l.failure);
        assert!(
            l.collisions.is_empty(),
            "leg to WP{}: {:?}",
            l.to + 1,
            l.collisions
        );
        assert_eq!(l.plans.len(), l.replans + 1);
    }
    // The obstacles lie across the direct legs and were unknown at the start: at least one
    // path had to be abandoned once a scan showed them.
    assert!(legs.iter().map(|l| l.replans).sum::<usize>() >= 1);
    assert!(map.num_leaf_nodes() > 1000);
}

/// Planning between the way-points on a map surveyed beforehand (the obstacles known): success
/// rate over seeds, every path checked densely against the true shapes.
#[test]
fn known_map_planning_succeeds_for_every_seed_and_is_truly_collision_free() {
    use std::time::Duration;

    use seagrasp_experiments::waypoints::{execution_config, known_map_setup, waypoints};
    use seagrasp_plan::path::{interpolate, shortcut};
    use seagrasp_plan::{DiscreteMotionValidator, GoalState, Planner, RrtConnect, Termination};

    let (robot, scene, _, mut checker) = known_map_setup().unwrap();
    let space = robot.joint_space().unwrap();
    let mut motion = DiscreteMotionValidator::new(execution_config(0).edge_resolution).unwrap();
    let wps = waypoints();
    let mut data = robot.data();
    for seed in 0..4 {
        for (a, b) in [(0, 1), (1, 2), (2, 0)] {
            let mut sol = RrtConnect::new(seed)
                .solve(
                    &space,
                    &mut checker,
                    &mut motion,
                    &wps[a],
                    &mut GoalState(wps[b].clone()),
                    &Termination::time(Duration::from_secs(5)),
                )
                .unwrap_or_else(|e| panic!("seed {seed} WP{} → WP{}: {e}", a + 1, b + 1));
            shortcut(&space, &mut checker, &mut motion, &mut sol.path, 200, seed);
            for q in interpolate(&space, &sol.path, 0.005) {
                assert_eq!(
                    scene.collides(&robot, &mut data, &q).unwrap(),
                    None,
                    "seed {seed}"
                );
            }
        }
    }
}
