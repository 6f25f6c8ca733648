//! The arm's reaction on the vehicle (recursive Newton–Euler) against hand-derived statics,
//! paper 2's 12 kg in water, a hand-derived single link and the momentum balance by finite
//! differences.
#![allow(clippy::unwrap_used, clippy::print_stdout)] // tests, benches and examples may

use nalgebra::{DMatrix, DVector, Translation3, UnitQuaternion, Vector3, Vector6};
use proptest::prelude::*;
use seagrasp_arm::dynamics::{arm_reaction, Environment, VehicleState};
use seagrasp_arm::floating::{UvmsData, UvmsModel};
use seagrasp_arm::{ArmInertia, ArmModel, DhRow, JointSpec, LinkInertia};
use seagrasp_geometry::Pose;

const G: f64 = 9.806_65;

fn pose(p: [f64; 3], rpy: [f64; 3]) -> Pose {
    Pose::from_parts(
        Translation3::new(p[0], p[1], p[2]),
        UnitQuaternion::from_euler_angles(rpy[0], rpy[1], rpy[2]),
    )
}

#[test]
fn static_reaction_is_net_weight_with_hand_computed_moment() {
    let m = UvmsModel::girona500_arm5e();
    let inertia = ArmInertia::eca_arm5e();
    let env = Environment::default();
    for (q, rpy) in [
        ([0.0; 4], [0.0; 3]),
        ([0.4, 1.0, 1.5, 0.3], [0.2, -0.1, 1.0]),
    ] {
        let eta = pose([3.0, 1.0, 10.0], rpy);
        let r = arm_reaction(
            &m,
            &inertia,
            &env,
            &VehicleState::at_rest(eta),
            &q,
            &[0.0; 4],
            &[0.0; 4],
        )
        .unwrap();
        // By hand: each body pushes down (world +z) with m g at its CoM and is lifted by ρ V g
        // at its CoB; positions from the FK, moments about the vehicle origin.
        let mut d = UvmsData::new(&m);
        d.update(&m, &eta, &q).unwrap();
        let (mut f, mut t) = (Vector3::zeros(), Vector3::zeros());
        for l in &inertia.links {
            let fr = d.frame(l.frame).unwrap();
            let c = fr * nalgebra::Point3::from(l.com_m) - eta.translation.vector;
            let b = fr * nalgebra::Point3::from(l.cob_m) - eta.translation.vector;
            let w = Vector3::new(0.0, 0.0, l.mass_kg * G);
            let bu = Vector3::new(0.0, 0.0, -1000.0 * l.displaced_volume_m3 * G);
            f += w + bu;
            t += c.coords.cross(&w) + b.coords.cross(&bu);
        }
        assert!(
            (r.on_vehicle_world.force_n - f).norm() < 1e-9,
            "{} vs {f}",
            r.on_vehicle_world.force_n
        );
        assert!((r.on_vehicle_world.torque_nm - t).norm() < 1e-9);
        // Paper 2 §3.3.2: 12 kg in water, pushing down along world z.
        assert!((r.on_vehicle_world.force_n - Vector3::new(0.0, 0.0, 12.0 * G)).norm() < 1e-9);
        // Body coordinates are the world wrench rotated into the vehicle.
        assert!((eta.rotation * r.on_vehicle.force_n - f).norm() < 1e-9);
    }
}

#[test]
fn static_moment_at_zero_configuration_by_hand() {
    // Level vehicle, q = 0: part0 = Ry(π) 0.95 m below. Upper-arm CoM by hand: shoulder axis
    // at part0 (0.077, 0, −0.130) → vehicle (−0.077, 0, 0.95 + 0.130); the upper arm leaves
    // along part0 (cos 0.209, 0, −sin 0.209) → vehicle (−cos 0.209, 0, sin 0.209), CoM half
    // of 0.44278 along it. Only that body has mass here.
    let m = UvmsModel::girona500_arm5e();
    let mut inertia = ArmInertia::eca_arm5e();
    inertia.links.retain(|l| l.frame == 2);
    inertia.links[0].displaced_volume_m3 = 0.0;
    let r = arm_reaction(
        &m,
        &inertia,
        &Environment::default(),
        &VehicleState::at_rest(Pose::identity()),
        &[0.0; 4],
        &[0.0; 4],
        &[0.0; 4],
    )
    .unwrap();
    let half = 0.2214; // the preset's CoM, −0.2214 from the elbow along x2 (≈ 0.44278/2)
    let dist = 0.44278 - half;
    let c = Vector3::new(
        -0.077 - dist * 0.209f64.cos(),
        0.0,
        1.08 + dist * 0.209f64.sin(),
    );
    let w = Vector3::new(0.0, 0.0, 10.0 * G);
    assert!(
        (r.on_vehicle.torque_nm - c.cross(&w)).norm() < 1e-9,
        "{} vs {}",
        r.on_vehicle.torque_nm,
        c.cross(&w)
    );
    assert!((r.on_vehicle.force_n - w).norm() < 1e-12);
}

/// A single horizontal rod of mass `m`, length `l` turning about a vertical axis (z0 = vehicle z).
fn one_link(m: f64, l: f64, izz: f64) -> (UvmsModel, ArmInertia) {
    let arm = ArmModel {
        name: "rod".to_owned(),
        rows: vec![DhRow::joint(0.0, 0.0, l, 0.0, 0).into()],
        joints: vec![JointSpec {
            name: "q".to_owned(),
            lower_rad: -3.0,
            upper_rad: 3.0,
            max_velocity_rad_s: 1.0,
        }],
        gripper: None,
        named_frames: Default::default(),
    };
    let inertia = ArmInertia {
        links: vec![LinkInertia {
            frame: 1,
            mass_kg: m,
            com_m: Vector3::new(-l / 2.0, 0.0, 0.0),
            inertia_kg_m2: Vector3::new(0.0, izz, izz),
            displaced_volume_m3: 0.0,
            cob_m: Vector3::zeros(),
        }],
    };
    (UvmsModel::floating(arm, Pose::identity()), inertia)
}

#[test]
fn single_link_reaction_is_i_qddot_and_m_a() {
    let (m_kg, l, izz) = (2.0, 0.6, 0.06);
    let (model, inertia) = one_link(m_kg, l, izz);
    let env = Environment {
        gravity_m_s2: 0.0,
        water_density_kg_m3: 0.0,
    };
    let (q, qd, qdd) = (0.7, 0.0, 1.5);
    let r = arm_reaction(
        &model,
        &inertia,
        &env,
        &VehicleState::at_rest(Pose::identity()),
        &[q],
        &[qd],
        &[qdd],
    )
    .unwrap();
    // CoM at radius l/2 along (cos q, sin q, 0): tangential acceleration (l/2) q̈ (−sin q, cos q).
    let a_c = Vector3::new(-q.sin(), q.cos(), 0.0) * (l / 2.0 * qdd);
    assert!(
        (r.on_vehicle.force_n + a_c * m_kg).norm() < 1e-12,
        "{}",
        r.on_vehicle.force_n
    );
    // Moment about the axis: (I_zz + m (l/2)²) q̈, reacted on the vehicle with the opposite sign.
    let iz = izz + m_kg * (l / 2.0).powi(2);
    assert!((r.on_vehicle.torque_nm - Vector3::new(0.0, 0.0, -iz * qdd)).norm() < 1e-12);
    assert!((r.joint_torques_nm[0] - iz * qdd).abs() < 1e-12);
    // Spinning at constant rate: centripetal pull m (l/2) q̇² towards the axis, no moment.
    let r = arm_reaction(
        &model,
        &inertia,
        &env,
        &VehicleState::at_rest(Pose::identity()),
        &[q],
        &[2.0],
        &[0.0],
    )
    .unwrap();
    let pull = Vector3::new(q.cos(), q.sin(), 0.0) * (m_kg * l / 2.0 * 4.0);
    assert!((r.on_vehicle.force_n - pull).norm() < 1e-12);
    assert!(r.on_vehicle.torque_nm.norm() < 1e-12);
}

#[test]
fn bad_input_is_an_error() {
    let m = UvmsModel::girona500_arm5e();
    let i = ArmInertia::eca_arm5e();
    let s = VehicleState::at_rest(Pose::identity());
    let e = Environment::default();
    assert!(arm_reaction(&m, &i, &e, &s, &[0.0; 4], &[0.0; 3], &[0.0; 4]).is_err());
    assert!(arm_reaction(
        &m,
        &i,
        &e,
        &s,
        &[0.0; 4],
        &[f64::NAN, 0.0, 0.0, 0.0],
        &[0.0; 4]
    )
    .is_err());
    let bad_env = Environment {
        gravity_m_s2: -1.0,
        ..e
    };
    assert!(arm_reaction(&m, &i, &bad_env, &s, &[0.0; 4], &[0.0; 4], &[0.0; 4]).is_err());
}

/// The arm's linear momentum and angular momentum about the world origin, from the UVMS
/// Jacobians (velocities of each body's CoM and its angular velocity).
fn momentum(
    m: &UvmsModel,
    inertia: &ArmInertia,
    eta: &Pose,
    q: &[f64; 4],
    zeta: &DVector<f64>,
) -> (Vector3<f64>, Vector3<f64>) {
    let mut d = UvmsData::new(m);
    d.update(m, eta, q).unwrap();
    let (mut p, mut l) = (Vector3::zeros(), Vector3::zeros());
    let mut j = DMatrix::zeros(6, 10);
    for link in &inertia.links {
        d.frame_jacobian(m, link.frame, &mut j).unwrap();
        let tw = &j * zeta;
        let (v_o, w) = (
            Vector3::new(tw[0], tw[1], tw[2]),
            Vector3::new(tw[3], tw[4], tw[5]),
        );
        let fr = d.frame(link.frame).unwrap();
        let rc = fr.rotation * link.com_m;
        let c = fr.translation.vector + rc;
        let v_c = v_o + w.cross(&rc);
        let rot = fr.rotation.to_rotation_matrix();
        let i_w = rot.matrix()
            * nalgebra::Matrix3::from_diagonal(&link.inertia_kg_m2)
            * rot.matrix().transpose();
        p += v_c * link.mass_kg;
        l += c.cross(&(v_c * link.mass_kg)) + i_w * w;
    }
    (p, l)
}

/// The state after `dt` under constant ν̇ and q̈ (second-order accurate in dt).
fn advance(
    eta: &Pose,
    nu: &Vector6<f64>,
    nud: &Vector6<f64>,
    q: &[f64; 4],
    qd: &[f64; 4],
    qdd: &[f64; 4],
    dt: f64,
) -> (Pose, Vector6<f64>, [f64; 4], [f64; 4]) {
    let mid = nu + nud * (dt / 2.0);
    let step = Pose::from_parts(
        Translation3::new(mid[0] * dt, mid[1] * dt, mid[2] * dt),
        UnitQuaternion::from_scaled_axis(Vector3::new(mid[3], mid[4], mid[5]) * dt),
    );
    let mut q2 = *q;
    let mut qd2 = *qd;
    for k in 0..4 {
        q2[k] += qd[k] * dt + 0.5 * qdd[k] * dt * dt;
        qd2[k] += qdd[k] * dt;
    }
    (eta * step, nu + nud * dt, q2, qd2)
}

fn zeta(nu: &Vector6<f64>, qd: &[f64; 4]) -> DVector<f64> {
    DVector::from_iterator(10, nu.iter().copied().chain(qd.iter().copied()))
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]

    /// Newton and Euler for the whole arm: vehicle-on-arm wrench + weight + buoyancy = rate of
    /// change of the arm's momentum (linear, and angular about the fixed world origin).
    #[test]
    fn reaction_balances_the_rate_of_change_of_momentum(
        rpy in prop::array::uniform3(-0.8f64..0.8),
        q in prop::array::uniform4(-1.5f64..1.5),
        qd in prop::array::uniform4(-1.0f64..1.0),
        qdd in prop::array::uniform4(-2.0f64..2.0),
        nu in prop::array::uniform6(-0.5f64..0.5),
        nud in prop::array::uniform6(-0.5f64..0.5),
    ) {
        let m = UvmsModel::girona500_arm5e();
        let inertia = ArmInertia::eca_arm5e();
        let env = Environment::default();
        let eta = pose([0.5, -0.3, 4.0], rpy);
        let (nu, nud) = (Vector6::from(nu), Vector6::from(nud));
        let state = VehicleState { pose: eta, velocity: nu, acceleration: nud };
        let r = arm_reaction(&m, &inertia, &env, &state, &q, &qd, &qdd).unwrap();
        let h = 1e-5;
        let (ep, np, qp, qdp) = advance(&eta, &nu, &nud, &q, &qd, &qdd, h);
        let (em, nm, qm, qdm) = advance(&eta, &nu, &nud, &q, &qd, &qdd, -h);
        let (pp, lp) = momentum(&m, &inertia, &ep, &qp, &zeta(&np, &qdp));
        let (pm, lm) = momentum(&m, &inertia, &em, &qm, &zeta(&nm, &qdm));
        let (dp, dl) = ((pp - pm) / (2.0 * h), (lp - lm) / (2.0 * h));
        // External wrench on the arm about the world origin: −(reaction) + gravity + buoyancy.
        let mut d = UvmsData::new(&m);
        d.update(&m, &eta, &q).unwrap();
        let pv = eta.translation.vector;
        let mut f = -r.on_vehicle_world.force_n;
        let mut t = -r.on_vehicle_world.torque_nm + pv.cross(&f);
        for l in &inertia.links {
            let fr = d.frame(l.frame).unwrap();
            let c = (fr * nalgebra::Point3::from(l.com_m)).coords;
            let b = (fr * nalgebra::Point3::from(l.cob_m)).coords;
            let w = Vector3::new(0.0, 0.0, l.mass_kg * G);
            let bu = Vector3::new(0.0, 0.0, -1000.0 * l.displaced_volume_m3 * G);
            f += w + bu;
            t += c.cross(&w) + b.cross(&bu);
        }
        prop_assert!((dp - f).norm() < 1e-4 * (1.0 + f.norm()), "dP/dt {dp} vs F {f}");
        prop_assert!((dl - t).norm() < 1e-4 * (1.0 + t.norm()), "dL/dt {dl} vs M {t}");
    }
}
