#![allow(clippy::unwrap_used, clippy::print_stdout)] // tests, benches and examples may
//! Fossen's model against hand-derived values and physical laws.

use approx::assert_relative_eq;
use nalgebra::{UnitQuaternion, Vector3, Vector6};
use proptest::prelude::*;
use seagrasp_vehicle::{VehicleModel, VehicleParams, VehicleState};
use std::f64::consts::PI;

fn params() -> VehicleParams {
    VehicleModel::girona500().params().clone()
}

/// Girona 500 with the given changes.
fn variant(change: impl FnOnce(&mut VehicleParams)) -> VehicleModel {
    let mut p = params();
    change(&mut p);
    VehicleModel::new(p).unwrap()
}

fn no_damping(p: &mut VehicleParams) {
    p.hydrodynamics.linear_damping = [0.0; 6];
    p.hydrodynamics.quadratic_damping = [0.0; 6];
}

fn run(
    model: &VehicleModel,
    mut s: VehicleState,
    tau: Vector6<f64>,
    current: Vector3<f64>,
    seconds: f64,
    dt: f64,
    mut each: impl FnMut(f64, &VehicleState),
) -> VehicleState {
    let n = (seconds / dt).round() as usize;
    for i in 0..n {
        s = model.rk4_step(&s, &tau, &current, dt);
        each((i + 1) as f64 * dt, &s);
    }
    s
}

fn rest() -> VehicleState {
    VehicleState::default()
}

#[test]
fn mass_matrix_is_symmetric_positive_definite_and_inverted() {
    let m = VehicleModel::girona500();
    let mm = m.mass_matrix();
    assert_relative_eq!(mm, mm.transpose(), epsilon = 1e-12);
    let eig = mm.symmetric_eigen();
    assert!(
        eig.eigenvalues.iter().all(|&l| l > 0.0),
        "{}",
        eig.eigenvalues
    );
    assert_relative_eq!(
        mm * m.mass_matrix_inverse(),
        nalgebra::Matrix6::identity(),
        epsilon = 1e-12
    );
}

#[test]
fn terminal_surge_speed_is_sqrt_of_thrust_over_quadratic_damping() {
    // Linear surge damping is 0 in the yaml, so X = X_u|u| u² at steady state.
    let m = VehicleModel::girona500();
    for x in [20.0, 100.0, 300.0] {
        let s = run(
            &m,
            rest(),
            Vector6::new(x, 0.0, 0.0, 0.0, 0.0, 0.0),
            Vector3::zeros(),
            60.0,
            0.01,
            |_, _| {},
        );
        let expected = (x / 148.0f64).sqrt();
        println!(
            "X = {x} N: u = {:.6} m/s, √(X/148) = {expected:.6}",
            s.velocity_body[0]
        );
        assert_relative_eq!(s.velocity_body[0], expected, max_relative = 1e-6);
        // The 0.087 N excess weight sinks it slowly (see the next test; the start's surge–pitch
        // transient adds to it): heave stays small.
        assert!(s.velocity_body[2].abs() < 0.05, "{}", s.velocity_body);
        for j in [1, 3, 4, 5] {
            assert!(s.velocity_body[j].abs() < 1e-6, "{}", s.velocity_body);
        }
    }
}

#[test]
fn the_excess_weight_sinks_it_by_the_quadratic_drag_law() {
    // (m + Z_ẇ) ẇ = F − Z_w|w| w², F = W − B, from rest: w(t) = w_t tanh(t √(F Z_w|w|) / (m + Z_ẇ)),
    // w_t = √(F / Z_w|w|).
    let m = VehicleModel::girona500();
    let f = -m.buoyancy_margin_n();
    let t = 60.0;
    let s = run(
        &m,
        rest(),
        Vector6::zeros(),
        Vector3::zeros(),
        t,
        0.01,
        |_, _| {},
    );
    let expected = (f / 148.0).sqrt() * (t * (f * 148.0).sqrt() / 147.0).tanh();
    println!(
        "sinking after {t} s: w = {:.7} m/s, closed form {expected:.7}",
        s.velocity_body[2]
    );
    assert_relative_eq!(s.velocity_body[2], expected, max_relative = 1e-8);
    assert!(s.velocity_body.fixed_rows::<3>(3).norm() < 1e-12);
}

/// Times of the downward zero crossings of roll, linearly interpolated.
fn roll_crossings(model: &VehicleModel, phi0: f64, seconds: f64) -> Vec<f64> {
    let s0 = VehicleState::at_rest(
        Vector3::zeros(),
        UnitQuaternion::from_euler_angles(phi0, 0.0, 0.0),
    );
    let dt = 0.001;
    let mut prev = (0.0, phi0);
    let mut crossings = Vec::new();
    run(
        model,
        s0,
        Vector6::zeros(),
        Vector3::zeros(),
        seconds,
        dt,
        |t, s| {
            let phi = s.rpy()[0];
            if prev.1 > 0.0 && phi <= 0.0 {
                crossings.push(prev.0 + (t - prev.0) * prev.1 / (prev.1 - phi));
            }
            prev = (t, phi);
        },
    );
    crossings
}

/// The roll stiffness and the effective roll inertia of a free Girona 500.
///
/// Restoring moment (Eq. 4.6 with r_B = 0): K = z_G·W·sin φ ≈ W (z_G − z_B) φ, the metacentric
/// stiffness. The roll and sway rows of M couple through m·z_G (M[1][3] = M[3][1] = −m z_G):
/// with nothing holding sway, (m + Y_v̇) v̇ = m z_G ṗ, so the roll equation is
/// (I_x + K_ṗ − (m z_G)²/(m + Y_v̇)) ṗ + K_p p + W z_G φ = 0.
fn roll_constants(m: &VehicleModel) -> (f64, f64) {
    let p = m.params();
    let (mass, zg) = (p.rigid_body.mass_kg, p.rigid_body.centre_of_gravity_m[2]);
    let stiffness = m.weight_n() * zg;
    let inertia = p.rigid_body.inertia_kg_m2[0][0] + p.hydrodynamics.added_mass[3]
        - (mass * zg).powi(2) / (mass + p.hydrodynamics.added_mass[1]);
    (stiffness, inertia)
}

#[test]
fn undamped_roll_period_is_the_metacentric_one() {
    let m = variant(no_damping);
    let (k, i) = roll_constants(&m);
    let expected = 2.0 * PI * (i / k).sqrt();
    let c = roll_crossings(&m, 0.05, 12.0);
    assert!(c.len() >= 4, "{c:?}");
    let period = (c[c.len() - 1] - c[0]) / (c.len() - 1) as f64;
    println!("roll period {period:.5} s, 2π√(I_eff/(W z_G)) = {expected:.5} s (I_eff {i:.4}, without the sway coupling {:.5} s)",
        2.0 * PI * (8.0 / k).sqrt());
    assert_relative_eq!(period, expected, max_relative = 5e-4);
}

#[test]
fn lightly_damped_roll_period_is_the_damped_one() {
    let kp = 10.0;
    let m = variant(|p| {
        no_damping(p);
        p.hydrodynamics.linear_damping[3] = kp;
    });
    let (k, i) = roll_constants(&m);
    let tn = 2.0 * PI * (i / k).sqrt();
    let zeta = kp / (2.0 * (k * i).sqrt());
    let expected = tn / (1.0 - zeta * zeta).sqrt();
    let c = roll_crossings(&m, 0.05, 10.0);
    assert!(c.len() >= 3, "{c:?}");
    let period = (c[c.len() - 1] - c[0]) / (c.len() - 1) as f64;
    println!("damped roll period {period:.5} s, T_n/√(1−ζ²) = {expected:.5} s (ζ = {zeta:.3}, T_n = {tn:.5})");
    assert_relative_eq!(period, expected, max_relative = 1e-3);
}

#[test]
fn girona500_roll_is_overdamped_and_returns_without_overshoot() {
    // ζ = K_p / (2√(k I)) = 130 / (2√(48.07 · 7.84)) ≈ 3.3 > 1: no oscillation.
    let m = VehicleModel::girona500();
    let (k, i) = roll_constants(&m);
    assert!(130.0 / (2.0 * (k * i).sqrt()) > 3.0);
    let s0 = VehicleState::at_rest(
        Vector3::zeros(),
        UnitQuaternion::from_euler_angles(0.2, 0.0, 0.0),
    );
    let mut prev = 0.2;
    run(
        &m,
        s0,
        Vector6::zeros(),
        Vector3::zeros(),
        30.0,
        0.005,
        |_, s| {
            let phi = s.rpy()[0];
            assert!(phi > 0.0 && phi <= prev + 1e-12, "roll {phi} after {prev}");
            prev = phi;
        },
    );
    assert!(prev < 0.01, "{prev}");
}

#[test]
fn kinetic_energy_is_conserved_without_damping_and_restoring() {
    // Neutral buoyancy with r_B = r_G makes g(η) = 0; with D = 0 and τ = 0,
    // d/dt ½νᵀMν = −νᵀC(ν)ν = 0.
    let m = variant(|p| {
        no_damping(p);
        p.hydrostatics.centre_of_buoyancy_m = p.rigid_body.centre_of_gravity_m;
        let sphere = 1000.0 * 9.81 * 4.0 / 3.0 * PI * 0.286f64.powi(3);
        p.hydrostatics.extra_buoyancy_n = 98.0 * 9.81 - sphere;
    });
    assert!(m.buoyancy_margin_n().abs() < 1e-9);
    let mut s = rest();
    s.velocity_body = Vector6::new(0.5, -0.2, 0.1, 0.3, -0.2, 0.4);
    let mm = m.mass_matrix();
    let energy = |s: &VehicleState| 0.5 * (s.velocity_body.transpose() * mm * s.velocity_body)[0];
    let e0 = energy(&s);
    let mut worst: f64 = 0.0;
    run(
        &m,
        s,
        Vector6::zeros(),
        Vector3::zeros(),
        20.0,
        0.005,
        |_, s| {
            worst = worst.max((energy(s) - e0).abs() / e0);
        },
    );
    println!("kinetic energy {e0:.6} J, worst relative drift over 20 s {worst:.2e}");
    assert!(worst < 1e-7, "{worst}");
}

#[test]
fn a_spinning_body_with_its_centre_of_gravity_at_the_origin_moves_in_a_straight_line() {
    // With r_G = 0, isotropic translational mass and no forces, the linear momentum in NED is
    // constant: the origin moves at its initial NED velocity while the body spins at r.
    let m = variant(|p| {
        no_damping(p);
        p.rigid_body.centre_of_gravity_m = [0.0; 3];
        p.hydrostatics.extra_buoyancy_n =
            98.0 * 9.81 - 1000.0 * 9.81 * 4.0 / 3.0 * PI * 0.286f64.powi(3);
    });
    let mut s = rest();
    s.velocity_body = Vector6::new(0.5, 0.0, 0.0, 0.0, 0.0, 0.3);
    let t = 10.0;
    let s = run(
        &m,
        s,
        Vector6::zeros(),
        Vector3::zeros(),
        t,
        0.005,
        |_, _| {},
    );
    assert_relative_eq!(
        s.position_ned_m,
        Vector3::new(0.5 * t, 0.0, 0.0),
        epsilon = 1e-8
    );
    let yaw = s.rpy()[2];
    let expected = (0.3 * t + PI).rem_euclid(2.0 * PI) - PI;
    assert_relative_eq!(yaw, expected, epsilon = 1e-9);
    assert_relative_eq!(s.attitude.norm(), 1.0, epsilon = 1e-12);
}

#[test]
fn restoring_equals_uwsims_euler_form() {
    // dynamics.py gravity() (r_B = 0): [(W−F)sθ, −(W−F)cθsφ, −(W−F)cθcφ, z_G W cθ sφ, z_G W sθ, 0].
    let m = VehicleModel::girona500();
    let (w, f, zg) = (m.weight_n(), m.buoyancy_n(), 0.05);
    for (phi, theta, psi) in [(0.3, -0.2, 1.0), (-1.0, 0.7, -2.5), (0.0, 0.0, 0.0)] {
        let q = UnitQuaternion::from_euler_angles(phi, theta, psi);
        let g = m.restoring(&q);
        let (s_phi, c_phi, s_th, c_th) = (
            f64::sin(phi),
            f64::cos(phi),
            f64::sin(theta),
            f64::cos(theta),
        );
        let expected = Vector6::new(
            (w - f) * s_th,
            -(w - f) * c_th * s_phi,
            -(w - f) * c_th * c_phi,
            zg * w * c_th * s_phi,
            zg * w * s_th,
            0.0,
        );
        assert_relative_eq!(g, expected, epsilon = 1e-9);
    }
}

#[test]
fn moving_with_the_current_feels_no_hydrodynamic_force() {
    // In a current, a vehicle drifting with the water (ν_r = 0, no rotation) accelerates only
    // by g(η), exactly as one at rest in still water.
    let m = VehicleModel::girona500();
    let attitude = UnitQuaternion::from_euler_angles(0.1, -0.05, 0.8);
    let current = Vector3::new(0.3, -0.2, 0.05);
    let v_body = attitude.inverse_transform_vector(&current);
    let mut drifting = VehicleState::at_rest(Vector3::zeros(), attitude);
    drifting.velocity_body = Vector6::new(v_body.x, v_body.y, v_body.z, 0.0, 0.0, 0.0);
    let still = VehicleState::at_rest(Vector3::zeros(), attitude);
    let a = m.acceleration(&drifting, &Vector6::zeros(), &current);
    let b = m.acceleration(&still, &Vector6::zeros(), &Vector3::zeros());
    assert_relative_eq!(a, b, epsilon = 1e-12);
}

#[test]
fn a_body_at_rest_in_a_current_is_dragged_to_it_by_the_quadratic_law() {
    // 1-D: (m + X_u̇) u̇_r = −X_u|u| |u_r| u_r  ⇒  u_r(t) = u_r0 / (1 + X_u|u| |u_r0| t / (m + X_u̇)).
    // r_G = 0 removes the surge–pitch coupling so the motion stays 1-D.
    let m = variant(|p| p.rigid_body.centre_of_gravity_m = [0.0; 3]);
    let c = 0.2;
    let t = 20.0;
    let s = run(
        &m,
        rest(),
        Vector6::zeros(),
        Vector3::new(c, 0.0, 0.0),
        t,
        0.005,
        |_, _| {},
    );
    let ur = -c / (1.0 + 148.0 * c * t / 147.0);
    println!(
        "after {t} s in a {c} m/s current: u = {:.6}, expected {:.6}",
        s.velocity_body[0],
        c + ur
    );
    assert_relative_eq!(s.velocity_body[0], c + ur, epsilon = 1e-7);
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn coriolis_is_skew_symmetric(v in proptest::array::uniform6(-3.0f64..3.0)) {
        let m = VehicleModel::girona500();
        let nu = Vector6::from(v);
        let c = m.coriolis(&nu);
        prop_assert!((c + c.transpose()).abs().max() < 1e-10);
        prop_assert!((nu.transpose() * c * nu)[0].abs() < 1e-9);
    }

    #[test]
    fn damping_dissipates(v in proptest::array::uniform6(-3.0f64..3.0)) {
        let m = VehicleModel::girona500();
        let nu = Vector6::from(v);
        prop_assert!((nu.transpose() * m.damping(&nu) * nu)[0] >= 0.0);
    }

    #[test]
    fn rk4_keeps_the_quaternion_unit_and_the_state_finite(
        v in proptest::array::uniform6(-1.0f64..1.0),
        tau in proptest::array::uniform6(-200.0f64..200.0),
    ) {
        let m = VehicleModel::girona500();
        let mut s = rest();
        s.velocity_body = Vector6::from(v);
        let s = run(&m, s, Vector6::from(tau), Vector3::new(0.1, 0.0, 0.0), 2.0, 0.005, |_, _| {});
        prop_assert!(s.is_finite());
        prop_assert!((s.attitude.norm() - 1.0).abs() < 1e-12);
    }
}
