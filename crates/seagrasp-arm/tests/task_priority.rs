//! Task-priority control: strict priority, reduction to the damped least squares of Eq. (19)
//! for one task, set-based joint limits never crossed and velocity limits never exceeded over
//! 10,000 random runs.
#![allow(clippy::unwrap_used, clippy::print_stdout)] // tests, benches and examples may

use nalgebra::{DMatrix, DVector, Translation3, UnitQuaternion, Vector6};
use proptest::prelude::*;
use seagrasp_arm::floating::{UvmsData, UvmsModel};
use seagrasp_arm::task_priority::{
    damped_pseudo_inverse, Damping, Task, TaskKind, TaskPriorityController,
};
use seagrasp_arm::{dls_pseudo_inverse, TaskRows};
use seagrasp_geometry::Pose;

/// xorshift64*: a small deterministic generator for the random runs.
struct Rng(u64);
impl Rng {
    fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        let u = (self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 / (1u64 << 53) as f64;
        lo + (hi - lo) * u
    }
}

fn vehicle(rpy: [f64; 3]) -> Pose {
    Pose::from_parts(
        Translation3::new(1.0, 2.0, 8.0),
        UnitQuaternion::from_euler_angles(rpy[0], rpy[1], rpy[2]),
    )
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    /// For one task the scheme is ζ = J^# ẋ with J^# = Jᵀ(JJᵀ + λI)⁻¹, Eq. (19) of paper 1.
    #[test]
    fn one_task_reduces_to_dls(entries in prop::collection::vec(-1.0f64..1.0, 24), xd in prop::array::uniform3(-1.0f64..1.0), lambda in 1e-4f64..1e-1) {
        let j = DMatrix::from_row_slice(3, 8, &entries);
        let dls = dls_pseudo_inverse(&j, lambda).unwrap();
        let ours = damped_pseudo_inverse(&j, Damping::Constant(lambda)).unwrap();
        prop_assert!((&dls - &ours).abs().max() < 1e-10);
        let xd = DVector::from_column_slice(&xd);
        let mut task = Task::equality("t", j, xd.clone(), DVector::zeros(3));
        task.damping = Damping::Constant(lambda);
        let mut c = TaskPriorityController::new(DVector::from_element(8, f64::INFINITY), 0.1);
        let s = c.solve(&[task]).unwrap();
        prop_assert!((&s.zeta - &dls * &xd).norm() < 1e-10);
        prop_assert_eq!(s.scale, 1.0);
    }

    /// A lower task does not change a feasible higher task's velocity: J₁ζ with tasks 1..3
    /// equals J₁ζ with task 1 alone (and equals ẋ₁, as task 1 is feasible), λ → 0.
    #[test]
    fn lower_tasks_leave_higher_task_velocity_untouched(
        rpy in prop::array::uniform3(-0.3f64..0.3),
        q in prop::array::uniform4(0.2f64..1.4),
        ff in prop::array::uniform6(-0.5f64..0.5),
        q_goal in prop::array::uniform4(-1.0f64..1.0),
    ) {
        let m = UvmsModel::girona500_arm5e();
        let mut d = UvmsData::new(&m);
        d.update(&m, &vehicle(rpy), &q).unwrap();
        let g = m.arm.frame_index("gripper").unwrap();
        let here = *d.frame(g).unwrap();
        let mut ee = Task::frame_pose(&m, &mut d, g, &here, TaskRows::POSITION, 1.0, &Vector6::from(ff)).unwrap();
        ee.damping = Damping::Constant(0.0);
        let mut att = Task::vehicle_attitude(&m, &d, &UnitQuaternion::from_euler_angles(0.0, 0.0, 0.5), 1.0).unwrap();
        att.damping = Damping::Constant(0.0);
        let mut posture = Task::joint_posture(&m, &q, &q_goal, 1.0).unwrap();
        posture.damping = Damping::Constant(1e-12);
        let mut c = TaskPriorityController::new(DVector::from_element(8, f64::INFINITY), 0.1);
        let alone = c.solve(std::slice::from_ref(&ee)).unwrap();
        let all = c.solve(&[ee.clone(), att.clone(), posture]).unwrap();
        let (a, b) = (&ee.jacobian * &alone.zeta, &ee.jacobian * &all.zeta);
        prop_assert!((&a - &b).norm() < 1e-9, "{a} vs {b}");
        prop_assert!((&b - &ee.reference).norm() < 1e-9);
        // The solution really changed (the lower tasks did something).
        prop_assert!((&alone.zeta - &all.zeta).norm() > 1e-6);
        // Task 2 is unchanged by task 3 as well.
        let two = c.solve(&[ee.clone(), att.clone()]).unwrap();
        prop_assert!((&att.jacobian * &two.zeta - &att.jacobian * &all.zeta).norm() < 1e-9);
        // Each task's error and achieved velocity are reported.
        prop_assert_eq!(all.tasks.len(), 3);
        prop_assert!((&all.tasks[0].achieved - &b).norm() < 1e-15);
    }
}

#[test]
fn a_joint_pushed_into_its_limit_stops_on_the_boundary() {
    let m = UvmsModel::girona500_arm5e();
    let mut d = UvmsData::new(&m);
    let q = [0.0, 0.5, 2.59, 0.0]; // elbow 0.01 rad below its 2.6 limit
    d.update(&m, &Pose::identity(), &q).unwrap();
    let dt = 0.1;
    let limits = Task::joint_limits(&m, &q, 0.0).unwrap();
    // Ask only the elbow to move up fast: an equality task on the elbow.
    let mut j = DMatrix::zeros(1, 8);
    j[(0, 6)] = 1.0;
    let push = Task::equality(
        "elbow up",
        j,
        DVector::from_element(1, 0.5),
        DVector::zeros(1),
    );
    let mut tasks = limits;
    tasks.push(push);
    let mut c = TaskPriorityController::for_model(&m, dt);
    let s = c.solve(&tasks).unwrap();
    assert_eq!(s.active_set_tasks, vec![2]);
    assert!((q[2] + s.zeta[6] * dt - 2.6).abs() < 1e-12, "{}", s.zeta[6]);
    assert!(s.tasks[2].active && !s.tasks[0].active);
    // Inactive when moving away from the limit.
    tasks[4].reference[0] = -0.5;
    let s = c.solve(&tasks).unwrap();
    assert!(s.active_set_tasks.is_empty());
    assert!((s.zeta[6] + 0.5).abs() < 1e-12);
}

#[test]
fn malformed_tasks_are_errors() {
    let mut c = TaskPriorityController::new(DVector::from_element(8, 1.0), 0.1);
    let t = Task::equality(
        "short",
        DMatrix::zeros(2, 7),
        DVector::zeros(2),
        DVector::zeros(2),
    );
    assert!(c.solve(&[t]).unwrap_err().to_string().contains("7 columns"));
    let t = Task::equality(
        "nan",
        DMatrix::zeros(1, 8),
        DVector::from_element(1, f64::NAN),
        DVector::zeros(1),
    );
    assert!(c.solve(&[t]).is_err());
    let mut t = Task::equality(
        "set",
        DMatrix::zeros(2, 8),
        DVector::zeros(2),
        DVector::zeros(2),
    );
    t.kind = TaskKind::SetBased {
        value: 0.0,
        lower: -1.0,
        upper: 1.0,
    };
    assert!(c.solve(&[t]).is_err());
    c.dt_s = 0.0;
    assert!(c.solve(&[]).is_err());
}

/// 10,000 runs: random joints inside the limits, random vehicle attitude, a random desired
/// end-effector twist (up to 1 m/s, 1 rad/s: far beyond what the limits allow) below the
/// joint limits; 2 steps of q += ζ dt with dt = 0.5 s (up to 0.25 rad per step). No joint ever leaves its
/// limits and no velocity ever exceeds its limit.
#[test]
fn set_based_joint_limits_and_velocity_limits_hold_in_10000_random_runs() {
    let m = UvmsModel::girona500_arm5e();
    let mut d = UvmsData::new(&m);
    let g = m.arm.frame_index("gripper").unwrap();
    let limits = m.velocity_limits();
    let mut c = TaskPriorityController::for_model(&m, 0.5);
    let mut rng = Rng(0x9E37_79B9_7F4A_7C15);
    let (mut activations, mut saturated) = (0usize, 0usize);
    for _run in 0..10_000 {
        let mut q: Vec<f64> = m
            .arm
            .joints
            .iter()
            .map(|j| rng.uniform(j.lower_rad, j.upper_rad))
            .collect();
        let eta = vehicle([
            rng.uniform(-0.2, 0.2),
            rng.uniform(-0.2, 0.2),
            rng.uniform(-3.0, 3.0),
        ]);
        let twist = Vector6::from_fn(|_, _| rng.uniform(-1.0, 1.0));
        for _step in 0..2 {
            d.update(&m, &eta, &q).unwrap();
            let here = *d.frame(g).unwrap();
            let mut tasks = Task::joint_limits(&m, &q, 1e-3).unwrap();
            tasks
                .push(Task::frame_pose(&m, &mut d, g, &here, TaskRows::FULL, 0.0, &twist).unwrap());
            let s = c.solve(&tasks).unwrap();
            activations += s.active_set_tasks.len();
            saturated += usize::from(s.scale < 1.0);
            for (z, l) in s.zeta.iter().zip(limits.iter()) {
                assert!(
                    z.abs() <= l * (1.0 + 1e-12),
                    "velocity {z} over its limit {l}"
                );
            }
            for (k, (x, spec)) in q.iter_mut().zip(&m.arm.joints).enumerate() {
                *x += s.zeta[4 + k] * c.dt_s;
                assert!(
                    *x >= spec.lower_rad && *x <= spec.upper_rad,
                    "joint {k} at {x} outside [{}, {}]",
                    spec.lower_rad,
                    spec.upper_rad
                );
            }
        }
    }
    // The runs did exercise the limits.
    assert!(activations > 500, "only {activations} activations");
    assert!(saturated > 1000, "only {saturated} saturated steps");
    println!("{activations} set-based activations, {saturated} velocity-saturated steps");
}
