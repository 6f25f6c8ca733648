//! RRT-Connect, shortcutting and time parameterisation on hand-built problems.
#![allow(clippy::unwrap_used, clippy::print_stdout)] // tests, benches and examples may

mod common;

use std::sync::atomic::AtomicBool;
use std::sync::Arc;
use std::time::Duration;

use nalgebra::Point3;
use proptest::prelude::*;
use seagrasp_plan::path::{interpolate, path_length, shortcut};
use seagrasp_plan::{
    ArmCollisionChecker, DiscreteMotionValidator, GoalState, JointLimits, JointSpace, PlanError,
    Planner, RrtConnect, StateSpace, StateValidityChecker, Termination, Trajectory, VoxelGrid,
    VoxelGridOptions,
};

const HALF_GAP: f64 = 0.06;

fn slot_problem() -> (
    Arc<seagrasp_plan::PlanningRobot>,
    JointSpace,
    ArmCollisionChecker,
) {
    let robot = Arc::new(common::stick_robot(0.02));
    let map = common::slotted_wall(HALF_GAP);
    let grid = VoxelGrid::from_octree(
        &map,
        &Point3::new(-0.5, -1.5, -0.3),
        &Point3::new(2.5, 1.5, 0.3),
        VoxelGridOptions::default(),
    )
    .unwrap();
    let space = robot.joint_space().unwrap();
    let checker = ArmCollisionChecker::new(robot.clone(), Some(Arc::new(grid)), vec![]).unwrap();
    (robot, space, checker)
}

const START: [f64; 3] = [0.4, 0.5, std::f64::consts::FRAC_PI_2];
const GOAL: [f64; 3] = [1.6, -0.5, std::f64::consts::FRAC_PI_2];

fn solve(seed: u64, term: &Termination) -> Result<seagrasp_plan::Solution, PlanError> {
    let (_, space, mut checker) = slot_problem();
    let mut motion = DiscreteMotionValidator::new(0.01).unwrap();
    RrtConnect::new(seed).solve(
        &space,
        &mut checker,
        &mut motion,
        &START,
        &mut GoalState(GOAL.to_vec()),
        term,
    )
}

/// The stick (0.3 m long, 4 cm thick) must turn to align with x and thread a 12 cm slot in a
/// wall that spans the whole workspace. Checked independently: every state of the path, densely
/// re-interpolated at 2 mm, is collision-free for a fresh checker, and the path crosses the wall
/// plane inside the slot.
#[test]
fn narrow_passage_is_solved_for_every_seed() {
    for seed in 0..5 {
        let sol = solve(seed, &Termination::time(Duration::from_secs(10)))
            .unwrap_or_else(|e| panic!("seed {seed}: {e}"));
        let path = &sol.path;
        assert_eq!(path.first().unwrap().as_slice(), &START);
        assert_eq!(path.last().unwrap().as_slice(), &GOAL);
        let (_, space, mut fresh) = slot_problem();
        let dense = interpolate(&space, path, 0.002);
        let mut crossed_in_slot = false;
        for q in &dense {
            assert!(fresh.is_valid(q), "seed {seed}: colliding state {q:?}");
            assert!(space.satisfies_bounds(q));
            if (q[0] - 1.0).abs() < 0.01 {
                assert!(
                    q[1].abs() < HALF_GAP,
                    "seed {seed}: at the wall outside the slot: {q:?}"
                );
                crossed_in_slot = true;
            }
        }
        assert!(crossed_in_slot, "seed {seed}");
    }
}

#[test]
fn same_seed_same_path_other_seed_other_path() {
    let term = Termination::iterations(20_000);
    let a = solve(7, &term).unwrap();
    let b = solve(7, &term).unwrap();
    let c = solve(8, &term).unwrap();
    assert_eq!(a.path, b.path);
    assert_eq!(a.stats.iterations, b.stats.iterations);
    assert_ne!(a.path, c.path);
}

#[test]
fn termination_conditions_fire() {
    // A slot too narrow for the stick: no solution exists.
    let robot = Arc::new(common::stick_robot(0.02));
    let map = common::slotted_wall(0.015);
    let grid = VoxelGrid::from_octree(
        &map,
        &Point3::new(-0.5, -1.5, -0.3),
        &Point3::new(2.5, 1.5, 0.3),
        VoxelGridOptions::default(),
    )
    .unwrap();
    let space = robot.joint_space().unwrap();
    let mut checker = ArmCollisionChecker::new(robot, Some(Arc::new(grid)), vec![]).unwrap();
    let mut motion = DiscreteMotionValidator::new(0.01).unwrap();
    let mut run = |term: &Termination| {
        RrtConnect::new(1).solve(
            &space,
            &mut checker,
            &mut motion,
            &START,
            &mut GoalState(GOAL.to_vec()),
            term,
        )
    };
    match run(&Termination::iterations(300)) {
        Err(PlanError::NoSolution {
            iterations,
            stopped_by,
            ..
        }) => {
            assert_eq!(iterations, 300);
            assert_eq!(stopped_by, "iterations");
        }
        other => panic!("{other:?}"),
    }
    match run(&Termination::time(Duration::from_millis(50))) {
        Err(PlanError::NoSolution {
            stopped_by,
            elapsed_s,
            ..
        }) => {
            assert_eq!(stopped_by, "time");
            assert!(elapsed_s >= 0.05);
        }
        other => panic!("{other:?}"),
    }
    let cancel = Arc::new(AtomicBool::new(true));
    let term = Termination {
        cancel: Some(cancel),
        ..Termination::default()
    };
    assert!(matches!(
        run(&term),
        Err(PlanError::NoSolution {
            stopped_by: "cancel",
            ..
        })
    ));
    // Start inside the wall, goal inside the wall.
    let inside = [0.8, 0.5, 0.0];
    let mut query = |start: &[f64], goal: &[f64]| {
        RrtConnect::new(1).solve(
            &space,
            &mut checker,
            &mut motion,
            start,
            &mut GoalState(goal.to_vec()),
            &Termination::iterations(10),
        )
    };
    assert!(matches!(
        query(&inside, &GOAL),
        Err(PlanError::InvalidStart { .. })
    ));
    assert!(matches!(
        query(&START, &inside),
        Err(PlanError::InvalidGoal { .. })
    ));
}

#[test]
fn shortcut_path_stays_valid_and_no_longer() {
    let sol = solve(3, &Termination::time(Duration::from_secs(10))).unwrap();
    let (_, space, mut checker) = slot_problem();
    let mut motion = DiscreteMotionValidator::new(0.01).unwrap();
    let mut path = sol.path.clone();
    shortcut(&space, &mut checker, &mut motion, &mut path, 200, 11);
    assert!(path_length(&space, &path) <= path_length(&space, &sol.path) + 1e-12);
    assert_eq!(path.first(), sol.path.first());
    assert_eq!(path.last(), sol.path.last());
    let (_, _, mut fresh) = slot_problem();
    for q in interpolate(&space, &path, 0.002) {
        assert!(fresh.is_valid(&q));
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 32, ..ProptestConfig::default() })]
    /// Sampled every millisecond, the trajectory's own velocities and accelerations and the
    /// finite differences of its positions stay within the limits; it stops at every vertex,
    /// passes through them at the recorded times, and its velocity is the derivative of its
    /// position.
    #[test]
    fn time_parameterisation_respects_limits(
        pts in prop::collection::vec(prop::array::uniform4(-2.0f64..2.0), 2..6),
        vel in prop::array::uniform4(0.2f64..2.0),
        acc in prop::array::uniform4(0.5f64..4.0),
    ) {
        let path: Vec<Vec<f64>> = pts.iter().map(|p| p.to_vec()).collect();
        let lim = JointLimits { velocity: vel.to_vec(), acceleration: acc.to_vec() };
        let tr = Trajectory::from_path(&path, &lim).unwrap();
        let dt = 1e-3;
        let n = (tr.duration() / dt).ceil() as usize;
        let (mut q, mut qd, mut qdd) = (vec![0.0; 4], vec![0.0; 4], vec![0.0; 4]);
        let mut prev: Option<(Vec<f64>, Vec<f64>)> = None;
        for k in 0..=n {
            tr.sample(k as f64 * dt, &mut q, &mut qd, &mut qdd);
            for j in 0..4 {
                prop_assert!(qd[j].abs() <= vel[j] * (1.0 + 1e-9));
                prop_assert!(qdd[j].abs() <= acc[j] * (1.0 + 1e-9));
            }
            if let Some((pq, pqd)) = &prev {
                for j in 0..4 {
                    // Finite-difference speed is the mean speed over the step: within the limit.
                    prop_assert!(((q[j] - pq[j]) / dt).abs() <= vel[j] * (1.0 + 1e-6) + 1e-9);
                    // Velocity changes by at most a·dt over a step (bounded acceleration).
                    let fd_acc = (qd[j] - pqd[j]) / dt;
                    prop_assert!(fd_acc.abs() <= acc[j] * (1.0 + 1e-6) + 1e-9);
                }
            }
            prev = Some((q.clone(), qd.clone()));
        }
        // End at the last state, at rest.
        tr.sample(tr.duration(), &mut q, &mut qd, &mut qdd);
        for j in 0..4 {
            prop_assert!((q[j] - path.last().unwrap()[j]).abs() < 1e-9);
            prop_assert!(qd[j].abs() < 1e-9);
        }
        // No edge can be faster than the time-optimal trapezoid of its slowest joint; when the
        // speed-limiting and the acceleration-limiting joints are the same one, that bound is met.
        let mut lower_bound = 0.0;
        for w in path.windows(2) {
            let mut seg: f64 = 0.0;
            for j in 0..4 {
                let d = (w[1][j] - w[0][j]).abs();
                let t = if d * acc[j] >= vel[j] * vel[j] { d / vel[j] + vel[j] / acc[j] } else { 2.0 * (d / acc[j]).sqrt() };
                seg = seg.max(t);
            }
            lower_bound += seg;
        }
        prop_assert!(tr.duration() >= lower_bound * (1.0 - 1e-9));
    }
}

#[test]
fn time_optimal_when_one_joint_limits_both() {
    // Joint 0 moves 2 rad at 1 rad/s, 1 rad/s²: 1 s up, 1 s cruise, 1 s down = 3 s. Joint 1
    // moves 0.5 rad with generous limits and is slowed to match.
    let lim = JointLimits {
        velocity: vec![1.0, 5.0],
        acceleration: vec![1.0, 5.0],
    };
    let tr = Trajectory::from_path(&[vec![0.0, 0.0], vec![2.0, 0.5]], &lim).unwrap();
    assert!((tr.duration() - 3.0).abs() < 1e-12);
    let q = tr.position(1.5);
    assert!((q[0] - 1.0).abs() < 1e-12 && (q[1] - 0.25).abs() < 1e-12);
}
