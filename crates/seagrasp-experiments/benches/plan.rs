//! Collision checks and planning on the §5.2 tank, the map surveyed by the simulated sensor.
//! `cargo bench -p seagrasp-experiments --bench plan`.
#![allow(clippy::unwrap_used, clippy::print_stdout)] // tests, benches and examples may

use std::sync::OnceLock;
use std::time::Duration;

use rand::{Rng, SeedableRng};
use seagrasp_experiments::waypoints::{known_map_setup, waypoints};
use seagrasp_plan::path::shortcut;
use seagrasp_plan::{
    ArmCollisionChecker, DiscreteMotionValidator, GoalState, JointSpace, Planner, RrtConnect,
    StateSpace, StateValidityChecker, Termination,
};

fn main() {
    divan::main();
}

struct Setup {
    checker: ArmCollisionChecker,
    space: JointSpace,
    states: Vec<Vec<f64>>,
}

fn setup() -> &'static Setup {
    static S: OnceLock<Setup> = OnceLock::new();
    S.get_or_init(|| {
        let (robot, _, _, checker) = known_map_setup().unwrap();
        let space = robot.joint_space().unwrap();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        let states = (0..1000)
            .map(|_| {
                let mut q = vec![0.0; 8];
                space.sample_uniform(&mut rng, &mut q);
                q
            })
            .collect();
        Setup {
            checker,
            space,
            states,
        }
    })
}

/// One state: forward kinematics, 7 capsules against the static boxes and the bit grid.
#[divan::bench]
fn state_check(b: divan::Bencher) {
    let s = setup();
    let mut c = s.checker.clone();
    let mut i = 0;
    b.bench_local(|| {
        i = (i + 1) % s.states.len();
        c.is_valid(&s.states[i])
    });
}

/// One edge of the range RRT-Connect uses here (0.2 × the space's extent, about 1.2 rad/m)
/// from a random state toward another, at the experiment's 0.02 resolution.
#[divan::bench]
fn edge_check(b: divan::Bencher) {
    let s = setup();
    let mut c = s.checker.clone();
    let mut m = DiscreteMotionValidator::new(0.02).unwrap();
    let range = 0.2 * s.space.maximum_extent();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(2);
    let edges: Vec<(Vec<f64>, Vec<f64>)> = (0..500)
        .map(|_| {
            let a = s.states[rng.random_range(0..s.states.len())].clone();
            let t = s.states[rng.random_range(0..s.states.len())].clone();
            let d = s.space.distance(&a, &t);
            let mut e = vec![0.0; 8];
            s.space.interpolate(&a, &t, (range / d).min(1.0), &mut e);
            (a, e)
        })
        .collect();
    let mut i = 0;
    b.bench_local(|| {
        i = (i + 1) % edges.len();
        m.check_motion(&s.space, &mut c, &edges[i].0, &edges[i].1)
    });
}

/// RRT-Connect + 200 shortcut attempts from way-point 1 to 2 (behind the box), a new seed
/// each run.
#[divan::bench(sample_count = 20, sample_size = 1)]
fn plan_wp1_to_wp2(b: divan::Bencher) {
    let s = setup();
    let mut c = s.checker.clone();
    let mut m = DiscreteMotionValidator::new(0.02).unwrap();
    let wps = waypoints();
    let mut seed = 0;
    b.bench_local(|| {
        seed += 1;
        let mut sol = RrtConnect::new(seed)
            .solve(
                &s.space,
                &mut c,
                &mut m,
                &wps[0],
                &mut GoalState(wps[1].clone()),
                &Termination::time(Duration::from_secs(10)),
            )
            .unwrap();
        shortcut(&s.space, &mut c, &mut m, &mut sol.path, 200, seed);
        sol.path.len()
    });
}
