#![allow(clippy::unwrap_used, clippy::print_stdout)] // tests, benches and examples may
//! Thrust allocation and the body-velocity controller.

use approx::assert_relative_eq;
use nalgebra::{Vector3, Vector6};
use proptest::prelude::*;
use seagrasp_vehicle::{
    Allocator, BodyVelocityController, BodyVelocityGains, VehicleError, VehicleModel, VehicleState,
};

const LIMIT: f64 = 153.7875;

#[test]
fn girona500_actuates_everything_but_roll() {
    // Heave thrusters at x = ±0.35 on the centre line give pitch, none gives roll.
    let a = Allocator::new(&VehicleModel::girona500()).unwrap();
    assert_eq!(a.actuated_dofs(), [true, true, true, false, true, true]);
}

#[test]
fn a_pure_surge_demand_splits_equally_between_the_surge_thrusters() {
    // X = −f0 − f1, N = −0.4 f0 + 0.4 f1 = 0 ⇒ f0 = f1 = −X/2 (UWSim's thrusters push aft).
    let a = Allocator::new(&VehicleModel::girona500()).unwrap();
    let out = a
        .allocate(&Vector6::new(100.0, 0.0, 0.0, 0.0, 0.0, 0.0))
        .unwrap();
    for (f, e) in out.thrust_n.iter().zip([-50.0, -50.0, 0.0, 0.0, 0.0]) {
        assert_relative_eq!(*f, e, epsilon = 1e-9);
    }
    assert_eq!(out.scale, 1.0);
}

#[test]
fn a_roll_demand_is_dropped() {
    let a = Allocator::new(&VehicleModel::girona500()).unwrap();
    let out = a
        .allocate(&Vector6::new(0.0, 0.0, 0.0, 20.0, 0.0, 0.0))
        .unwrap();
    assert!(
        out.thrust_n.iter().all(|f| f.abs() < 1e-9),
        "{:?}",
        out.thrust_n
    );
    assert!(out.achieved_wrench.norm() < 1e-9);
}

#[test]
fn weights_do_not_change_a_unique_solution() {
    // Five thrusters for five actuated DoFs: B f = τ has one solution, whatever the weights.
    let m = VehicleModel::girona500();
    let tau = Vector6::new(30.0, -20.0, 10.0, 0.0, 5.0, -8.0);
    let a = Allocator::new(&m).unwrap().allocate(&tau).unwrap();
    let b = Allocator::with_weights(&m, &[1.0, 3.0, 0.5, 2.0, 7.0])
        .unwrap()
        .allocate(&tau)
        .unwrap();
    for (x, y) in a.thrust_n.iter().zip(&b.thrust_n) {
        assert_relative_eq!(x, y, epsilon = 1e-9);
    }
}

#[test]
fn bad_inputs_are_errors() {
    let m = VehicleModel::girona500();
    assert!(matches!(
        Allocator::with_weights(&m, &[1.0; 3]),
        Err(VehicleError::ThrusterCount {
            expected: 5,
            got: 3
        })
    ));
    assert!(matches!(
        Allocator::with_weights(&m, &[1.0, 1.0, 0.0, 1.0, 1.0]),
        Err(VehicleError::InvalidParameter { .. })
    ));
    let a = Allocator::new(&m).unwrap();
    assert!(matches!(
        a.allocate(&Vector6::new(0.0, f64::NAN, 0.0, 0.0, 0.0, 0.0)),
        Err(VehicleError::NonFinite {
            what: "wrench",
            index: 1,
            ..
        })
    ));
    assert!(BodyVelocityController::new(BodyVelocityGains {
        kp_per_s: [1.0, -1.0, 1.0, 1.0],
        ..BodyVelocityGains::default()
    })
    .is_err());
}

proptest! {
    #[test]
    fn achievable_wrenches_round_trip(x in -100.0f64..100.0, y in -100.0f64..100.0, z in -100.0f64..100.0,
                                      m in -20.0f64..20.0, n in -20.0f64..20.0) {
        // |f| ≤ 50 + 29 per surge thruster, etc.: inside the 153.8 N limits, so B·allocate(τ) = τ.
        let a = Allocator::new(&VehicleModel::girona500()).unwrap();
        let tau = Vector6::new(x, y, z, 0.0, m, n);
        let out = a.allocate(&tau).unwrap();
        prop_assert_eq!(out.scale, 1.0);
        prop_assert!((out.achieved_wrench - tau).norm() < 1e-9);
        prop_assert!((a.wrench_of(&out.thrust_n).unwrap() - tau).norm() < 1e-9);
    }

    #[test]
    fn saturation_keeps_limits_and_direction(v in proptest::array::uniform6(-2000.0f64..2000.0)) {
        let a = Allocator::new(&VehicleModel::girona500()).unwrap();
        let mut tau = Vector6::from(v);
        tau[3] = 0.0; // roll is not actuated
        let out = a.allocate(&tau).unwrap();
        prop_assert!(out.thrust_n.iter().all(|f| f.abs() <= LIMIT));
        prop_assert!(out.scale > 0.0 && out.scale <= 1.0);
        prop_assert!((out.achieved_wrench - tau * out.scale).norm() < 1e-6 * tau.norm().max(1.0));
        if out.saturated() {
            // The scale is the largest possible: one thruster sits at its limit.
            prop_assert!(out.thrust_n.iter().any(|f| (f.abs() - LIMIT).abs() < 1e-9));
        }
    }
}

/// Closes the loop on the model (the allocated, achieved wrench applied directly).
fn track(
    model: &VehicleModel,
    controller: &mut BodyVelocityController,
    reference: [f64; 4],
    current: Vector3<f64>,
    mut s: VehicleState,
    seconds: f64,
) -> (VehicleState, bool) {
    let a = Allocator::new(model).unwrap();
    let dt = 0.02;
    let mut saturated = false;
    for _ in 0..(seconds / dt) as usize {
        let out = controller.update(model, &a, &reference, &s, dt).unwrap();
        saturated |= out.allocation.saturated();
        for f in &out.allocation.thrust_n {
            assert!(f.abs() <= LIMIT);
        }
        for _ in 0..4 {
            s = model.rk4_step(&s, &out.allocation.achieved_wrench, &current, dt / 4.0);
        }
    }
    (s, saturated)
}

fn assert_tracks(current: Vector3<f64>, reference: [f64; 4]) {
    let m = VehicleModel::girona500();
    let mut c = BodyVelocityController::new(BodyVelocityGains::default()).unwrap();
    let (s, _) = track(
        &m,
        &mut c,
        reference,
        current,
        VehicleState::default(),
        100.0,
    );
    let nu = s.velocity_body;
    println!("ν after 100 s: {nu:?}; integral {:?}", c.integral());
    for (k, j) in [0, 1, 2, 5].into_iter().enumerate() {
        assert!(
            (nu[j] - reference[k]).abs() < 1e-3,
            "dof {j}: {} vs {}",
            nu[j],
            reference[k]
        );
    }
}

#[test]
fn the_controller_tracks_a_body_velocity_against_a_constant_current() {
    // Without yaw rate the current is a constant disturbance in the body frame: the integral
    // removes it.
    assert_tracks(Vector3::new(0.1, 0.15, 0.0), [0.5, 0.1, -0.05, 0.0]);
}

#[test]
fn the_controller_tracks_a_turn_in_still_water() {
    assert_tracks(Vector3::zeros(), [0.5, 0.1, -0.05, 0.1]);
}

#[test]
fn the_integral_does_not_wind_up_at_saturation() {
    // u = 3 m/s needs X = 148·9 = 1332 N; two surge thrusters give at most 307.6 N.
    let m = VehicleModel::girona500();
    let mut c = BodyVelocityController::new(BodyVelocityGains::default()).unwrap();
    let (s, saturated) = track(
        &m,
        &mut c,
        [3.0, 0.0, 0.0, 0.0],
        Vector3::zeros(),
        VehicleState::default(),
        40.0,
    );
    assert!(saturated);
    let u_max = (2.0 * LIMIT / 148.0).sqrt();
    assert!(
        (s.velocity_body[0] - u_max).abs() < 0.02,
        "{} vs {u_max}",
        s.velocity_body[0]
    );
    // Conditional integration: the integral only grew while unsaturated, in the first
    // fraction of a second, far less than 40 s × the 1.6 m/s error it would otherwise hold.
    assert!(c.integral()[0] < 1.0, "{:?}", c.integral());
    let (s, _) = track(&m, &mut c, [0.5, 0.0, 0.0, 0.0], Vector3::zeros(), s, 40.0);
    assert!(
        (s.velocity_body[0] - 0.5).abs() < 5e-3,
        "{}",
        s.velocity_body[0]
    );
}
