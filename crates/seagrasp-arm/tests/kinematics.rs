//! Forward kinematics and Jacobians of SeaArm-2 against hand-derived values (Table II of
//! paper 1), the literal Eq. (14) matrix, finite differences and invariants.
#![allow(clippy::unwrap_used, clippy::print_stdout)] // tests, benches and examples may

use std::f64::consts::{FRAC_PI_2, PI};

use approx::assert_relative_eq;
use nalgebra::{Matrix4, Matrix6xX, Rotation3, Vector3};
use proptest::prelude::*;
use seagrasp_arm::{
    dh_matrix, forward_kinematics, frame_jacobian, ArmData, ArmError, ArmModel, DhRow, DhVariable,
};
use seagrasp_geometry::Pose;

const TOL: f64 = 1e-12;

fn x() -> Vector3<f64> {
    Vector3::x()
}
fn y() -> Vector3<f64> {
    Vector3::y()
}
fn z() -> Vector3<f64> {
    Vector3::z()
}

/// Asserts origin and the three axes (columns of the rotation) of a pose.
fn assert_frame(
    pose: &Pose,
    origin: [f64; 3],
    ax: Vector3<f64>,
    ay: Vector3<f64>,
    az: Vector3<f64>,
) {
    let r = pose.rotation.to_rotation_matrix();
    let t = pose.translation.vector;
    assert_relative_eq!(t, Vector3::from(origin), epsilon = TOL);
    assert_relative_eq!(r.matrix().column(0).into_owned(), ax, epsilon = TOL);
    assert_relative_eq!(r.matrix().column(1).into_owned(), ay, epsilon = TOL);
    assert_relative_eq!(r.matrix().column(2).into_owned(), az, epsilon = TOL);
}

fn fk_all(q: [f64; 4], g: f64) -> ArmData {
    let model = ArmModel::seaarm2();
    let mut data = ArmData::new(&model);
    forward_kinematics(&model, &mut data, &q, g).unwrap();
    data
}

// Hand derivation at q = 0, g = 0 (X, Y, Z = base axes). Each DH row rotates by θ about the
// current z, moves d along z, moves a along the new x, then twists by α about the new x; for a
// twist α = ±π/2 the new y is ±z_old and the new z is ∓y_old; for θ = ±π/2 the new x is ±y_old
// and the new y is ∓x_old.
//
//  row 1 (d 0.1454):            origin (0, 0, 0.1454), axes X, Y, Z
//  row 2 (θ π/2, a 0.0501):     x = Y, y = −X, z = Z; origin (0, 0.0501, 0.1454)
//  row 3 (d 0.08, θ −π/2, α π/2): after θ x = X, y = Y; after α y = Z, z = −Y;
//                               origin (0, 0.0501, 0.2254)                 → frame 3: X, Z, −Y
//  row 4 (q2 = 0, a 0.112):     origin (0.112, 0.0501, 0.2254), axes of frame 3
//  row 5 (q3 = 0, a 0.08, α −π/2): origin (0.192, 0.0501, 0.2254); y = −z_old = Y, z = y_old = Z
//  row 6 (θ −π/2, a 0.0501, α −π/2): x = −Y, y = X; origin (0.192, 0, 0.2254);
//                               after α y = −Z, z = X                      → frame 6: −Y, −Z, X
//  row 7 (d 0.143, θ −π/2 + q4, α −π/2): 0.143 along z6 = X → origin (0.335, 0, 0.2254);
//                               after θ x = Z, y = −Y; after α y = −z_old = −X, z = −Y
//                                                                          → frame 7: Z, −X, −Y
//  row 8 (d 0.025, θ −π/2, a 0.06, α π/2): origin moves 0.025 along −Y → (0.335, −0.025, 0.2254);
//                               x = −y_old = X, y = x_old = Z; a along X → (0.395, −0.025, 0.2254);
//                               after α y = z_old = −Y, z = −y_old = −Z   → frame 8: X, −Y, −Z
//  row 9 (α −π/2):              y = −z_old = Z, z = y_old = −Y             → frame 9: X, Z, −Y
//  row 10 (d 0.06, θ g/2 = 0, a 0.04, α −π/2): 0.06 along −Y → (0.395, −0.085, 0.2254);
//                               0.04 along X → (0.435, −0.085, 0.2254); after α y = Y, z = Z.
#[test]
fn fk_at_zero_matches_hand_derivation() {
    let d = fk_all([0.0; 4], 0.0);
    let f = d.frames();
    assert_frame(&f[0], [0.0, 0.0, 0.0], x(), y(), z());
    assert_frame(&f[1], [0.0, 0.0, 0.1454], x(), y(), z());
    assert_frame(&f[2], [0.0, 0.0501, 0.1454], y(), -x(), z());
    assert_frame(&f[3], [0.0, 0.0501, 0.2254], x(), z(), -y());
    assert_frame(&f[4], [0.112, 0.0501, 0.2254], x(), z(), -y());
    assert_frame(&f[5], [0.192, 0.0501, 0.2254], x(), y(), z());
    assert_frame(&f[6], [0.192, 0.0, 0.2254], -y(), -z(), x());
    assert_frame(&f[7], [0.335, 0.0, 0.2254], z(), -x(), -y());
    assert_frame(&f[8], [0.395, -0.025, 0.2254], x(), -y(), -z());
    assert_frame(&f[9], [0.395, -0.025, 0.2254], x(), z(), -y());
    assert_frame(&f[10], [0.435, -0.085, 0.2254], x(), y(), z());
}

// q2 = π/2 rotates everything after frame 3 about the q2 axis z3 = −Y through p3 =
// (0, 0.0501, 0.2254). A rotation of +π/2 about −Y maps X → (−Y)×X = Z and Z → (−Y)×Z = −X.
// Camera at q = 0 relative to p3: (0.395, −0.0751, 0) → (0, −0.0751, 0.395); plus p3 gives
// (0, −0.025, 0.6204). Camera axes X, −Y, −Z → Z, −Y, X. Gripper relative to p3: (0.435, −0.1351, 0)
// → (0, −0.1351, 0.435) → (0, −0.085, 0.6604).
#[test]
fn fk_with_q2_up_matches_hand_derivation() {
    let d = fk_all([0.0, FRAC_PI_2, 0.0, 0.0], 0.0);
    assert_frame(&d.frames()[8], [0.0, -0.025, 0.6204], z(), -y(), x());
    // Frame 10 has the base orientation at q = 0; rotated: X, Y, Z → Z, Y, −X.
    assert_frame(&d.frames()[10], [0.0, -0.085, 0.6604], z(), y(), -x());
    // The elbow frame 4 sits 0.112 along the rotated x (Z) from p3.
    assert_frame(&d.frames()[4], [0.0, 0.0501, 0.3374], z(), -x(), -y());
}

// q2 = −π/2 about −Y through p3 puts the elbow p4 at p3 − 0.112 Z = (0, 0.0501, 0.1134); q3 = π/2
// about z4 (still −Y, it is unchanged by a rotation about −Y) cancels the rotation, so everything
// after frame 4 has its q = 0 orientation and its q = 0 offset from p4: camera − p4 at q = 0 is
// (0.395 − 0.112, −0.0751, 0), so camera = (0.283, −0.025, 0.1134), axes X, −Y, −Z. Frame 4
// itself is frame 3 (X, Z, −Y) turned by −π/2 about −Y (X → −Z, Z → X): axes −Z, X, −Y.
#[test]
fn fk_with_folded_elbow_matches_hand_derivation() {
    let d = fk_all([0.0, -FRAC_PI_2, FRAC_PI_2, 0.0], 0.0);
    assert_frame(&d.frames()[4], [0.0, 0.0501, 0.1134], -z(), x(), -y());
    assert_frame(&d.frames()[8], [0.283, -0.025, 0.1134], x(), -y(), -z());
    assert_frame(&d.frames()[10], [0.323, -0.085, 0.1134], x(), y(), z());
}

// q1 = π/2 rotates the whole arm about Z (the q1 axis z0 through the base origin):
// (x, y, z) → (−y, x, z), X → Y, Y → −X. Camera (0.395, −0.025, 0.2254) → (0.025, 0.395, 0.2254),
// axes X, −Y, −Z → Y, X, −Z.
#[test]
fn fk_with_q1_quarter_turn_rotates_about_base_z() {
    let d = fk_all([FRAC_PI_2, 0.0, 0.0, 0.0], 0.0);
    assert_frame(&d.frames()[8], [0.025, 0.395, 0.2254], y(), x(), -z());
    assert_frame(&d.frames()[10], [0.085, 0.435, 0.2254], y(), -x(), z());
}

// q4 = π/2 rotates everything after frame 6 about z6 = X through p6 = (0.192, 0, 0.2254);
// +π/2 about X maps Y → Z, Z → −Y. Camera − p6 = (0.203, −0.025, 0) → (0.203, 0, −0.025), so the
// camera is at (0.395, 0, 0.2004) with axes X, −Z, Y.
#[test]
fn fk_with_wrist_quarter_turn_matches_hand_derivation() {
    let d = fk_all([0.0, 0.0, 0.0, FRAC_PI_2], 0.0);
    assert_frame(&d.frames()[8], [0.395, 0.0, 0.2004], x(), -z(), y());
}

#[test]
fn q1_rotates_every_frame_about_base_z() {
    let model = ArmModel::seaarm2();
    for &(q1, q) in &[
        (0.7, [0.2, -0.4, 1.1]),
        (-2.5, [-1.2, 0.3, -2.0]),
        (PI, [1.0, 1.0, 1.0]),
    ] {
        let p0 = fk_all([0.0, q[0], q[1], q[2]], 0.4);
        let p1 = fk_all([q1, q[0], q[1], q[2]], 0.4);
        let rz = Pose::rotation(Vector3::z() * q1);
        // Frame 0 is the base itself; every later frame comes after row 1 (the q1 rotation).
        assert_eq!(p1.frames()[0], Pose::identity());
        for k in 1..=model.max_frame() {
            let expected = rz * p0.frames()[k];
            assert_relative_eq!(
                p1.frames()[k].to_homogeneous(),
                expected.to_homogeneous(),
                epsilon = 1e-12
            );
        }
    }
}

// Row 10 is Rz(g/2)·Tz(0.06)·Tx(0.04)·Rx(−π/2) after frame 9, so the frame-10 origin is
// p9 + 0.06 z9 + 0.04 (cos(g/2) x9 + sin(g/2) y9): a circle of radius 0.04 m about the z9 axis.
// At q = 0 (x9 = X, y9 = Z, z9 = −Y, p9 = (0.395, −0.025, 0.2254)):
// p10 = (0.395 + 0.04 cos(g/2), −0.085, 0.2254 + 0.04 sin(g/2)).
#[test]
fn gripper_angle_moves_frame_10_on_a_circle_about_z9() {
    for &g in &[0.0, 0.3, 1.05, -0.5, 2.0] {
        let d = fk_all([0.0; 4], g);
        let p10 = d.frames()[10].translation.vector;
        let h = 0.5 * g;
        assert_relative_eq!(
            p10,
            Vector3::new(0.395 + 0.04 * h.cos(), -0.085, 0.2254 + 0.04 * h.sin()),
            epsilon = TOL
        );
        // Frames up to 9 do not depend on g.
        assert_frame(&d.frames()[9], [0.395, -0.025, 0.2254], x(), z(), -y());
    }
    // Same circle at a generic configuration, expressed with frame 9's own axes.
    let q = [0.4, 0.9, -1.3, 0.8];
    for &g in &[0.0, 0.5, 1.0] {
        let d = fk_all(q, g);
        let f9 = d.frames()[9];
        let r9 = f9.rotation.to_rotation_matrix();
        let (x9, y9, z9) = (
            r9.matrix().column(0).into_owned(),
            r9.matrix().column(1).into_owned(),
            r9.matrix().column(2).into_owned(),
        );
        let centre = f9.translation.vector + 0.06 * z9;
        let rel = d.frames()[10].translation.vector - centre;
        assert_relative_eq!(rel.norm(), 0.04, epsilon = TOL);
        assert_relative_eq!(rel.dot(&z9), 0.0, epsilon = TOL);
        assert_relative_eq!(rel.dot(&y9).atan2(rel.dot(&x9)), 0.5 * g, epsilon = 1e-10);
    }
}

/// Eq. (15) computed the slow, literal way: product of the 4×4 matrices of Eq. (14).
fn fk_literal(model: &ArmModel, q: &[f64], g: f64) -> Vec<Matrix4<f64>> {
    let mut m = Matrix4::identity();
    let mut out = vec![m];
    for row in &model.rows {
        let row = row.as_dh().unwrap();
        let theta = match row.variable {
            DhVariable::Fixed => row.theta_offset_rad,
            DhVariable::Joint { index, scale } => row.theta_offset_rad + scale * q[index],
            DhVariable::Gripper { scale } => row.theta_offset_rad + scale * g,
        };
        m *= dh_matrix(row.d_m, theta, row.a_m, row.alpha_rad);
        out.push(m);
    }
    out
}

fn q_strategy() -> impl Strategy<Value = [f64; 4]> {
    (-PI..PI, -1.9..1.9f64, -2.4..2.4f64, -PI..PI).prop_map(|(a, b, c, d)| [a, b, c, d])
}

/// log map of SO(3), accurate for small angles: ω = θ/sin θ · vee((R − Rᵀ)/2) with
/// θ = atan2(|vee|, (tr R − 1)/2). (acos-based formulas lose half the digits near θ = 0.)
fn log_so3(r: &Rotation3<f64>) -> Vector3<f64> {
    let m = r.matrix();
    let v = 0.5
        * Vector3::new(
            m[(2, 1)] - m[(1, 2)],
            m[(0, 2)] - m[(2, 0)],
            m[(1, 0)] - m[(0, 1)],
        );
    let s = v.norm();
    let c = 0.5 * (m.trace() - 1.0);
    let theta = s.atan2(c);
    if s < 1e-300 {
        v
    } else {
        v * (theta / s)
    }
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 128,
        failure_persistence: None,
        ..ProptestConfig::default()
    })]

    #[test]
    fn dh_row_transform_equals_literal_eq14(
        d in -1.0..1.0f64, theta in -7.0..7.0f64, a in -1.0..1.0f64, alpha in -7.0..7.0f64,
    ) {
        let row = DhRow::fixed(d, 0.0, a, alpha);
        let fast = row.transform(theta).to_homogeneous();
        let lit = dh_matrix(d, theta, a, alpha);
        prop_assert!((fast - lit).amax() < 1e-14, "fast {fast} literal {lit}");
        // Eq. (14) is Rz(θ)·Tz(d)·Tx(a)·Rx(α).
        let composed = Pose::rotation(Vector3::z() * theta)
            * Pose::translation(0.0, 0.0, d)
            * Pose::translation(a, 0.0, 0.0)
            * Pose::rotation(Vector3::x() * alpha);
        prop_assert!((composed.to_homogeneous() - lit).amax() < 1e-14);
    }

    #[test]
    fn fk_equals_product_of_literal_matrices(q in q_strategy(), g in 0.0..1.05f64) {
        let model = ArmModel::seaarm2();
        let mut data = ArmData::new(&model);
        forward_kinematics(&model, &mut data, &q, g).unwrap();
        let lit = fk_literal(&model, &q, g);
        for (k, m) in lit.iter().enumerate() {
            prop_assert!((data.frames()[k].to_homogeneous() - m).amax() < 1e-13, "frame {}", k);
        }
    }

    #[test]
    fn jacobian_matches_central_finite_differences(q in q_strategy(), g in 0.0..1.05f64) {
        let model = ArmModel::seaarm2();
        let mut data = ArmData::new(&model);
        forward_kinematics(&model, &mut data, &q, g).unwrap();
        let mut jac = Matrix6xX::zeros(model.dof());
        let h = 1e-6;
        for frame in [3usize, 4, 5, 7, 8, 9, 10] {
            frame_jacobian(&model, &data, frame, &mut jac).unwrap();
            for j in 0..model.dof() {
                let mut qp = q;
                let mut qm = q;
                qp[j] += h;
                qm[j] -= h;
                let tp = model.fk(&qp, g, frame).unwrap();
                let tm = model.fk(&qm, g, frame).unwrap();
                let v = (tp.translation.vector - tm.translation.vector) / (2.0 * h);
                let dr = tp.rotation.to_rotation_matrix() * tm.rotation.to_rotation_matrix().inverse();
                let w = log_so3(&dr) / (2.0 * h);
                for i in 0..3 {
                    prop_assert!((jac[(i, j)] - v[i]).abs() < 1e-7,
                        "frame {} joint {} lin row {}: J {} fd {}", frame, j, i, jac[(i, j)], v[i]);
                    prop_assert!((jac[(i + 3, j)] - w[i]).abs() < 1e-7,
                        "frame {} joint {} ang row {}: J {} fd {}", frame, j, i, jac[(i + 3, j)], w[i]);
                }
            }
        }
    }

    #[test]
    fn jacobian_ignores_the_gripper_and_later_rows(q in q_strategy(), g in 0.0..1.05f64) {
        let model = ArmModel::seaarm2();
        // Frame 9 and 10 differ only by the gripper row, which adds no column: their angular parts
        // are identical, and at frames ≤ 3 joints q2..q4 (rows 4, 5, 7) have zero columns.
        let j9 = model.jacobian(&q, g, 9).unwrap();
        let j10 = model.jacobian(&q, g, 10).unwrap();
        prop_assert!((j9.rows(3, 3) - j10.rows(3, 3)).amax() < 1e-15);
        let j3 = model.jacobian(&q, g, 3).unwrap();
        prop_assert!(j3.columns(1, 3).amax() == 0.0);
        // Frame 0 never moves.
        prop_assert!(model.jacobian(&q, g, 0).unwrap().amax() == 0.0);
        // Changing g does not change frame 8's Jacobian.
        let j8a = model.jacobian(&q, g, 8).unwrap();
        let j8b = model.jacobian(&q, 0.0, 8).unwrap();
        prop_assert!((j8a - j8b).amax() == 0.0);
    }
}

#[test]
fn jacobian_at_zero_matches_hand_derivation() {
    // At q = 0 (see the FK derivation above) the joint axes are: q1 z0 = Z at the origin,
    // q2 z3 = −Y at p3 = (0, 0.0501, 0.2254), q3 z4 = −Y at p4 = (0.112, 0.0501, 0.2254),
    // q4 z6 = X at p6 = (0.192, 0, 0.2254). Camera p8 = (0.395, −0.025, 0.2254):
    // v1 = Z × (0.395, −0.025, 0.2254) = (0.025, 0.395, 0)
    // v2 = −Y × (0.395, −0.0751, 0) = (0, 0, 0.395)
    // v3 = −Y × (0.283, −0.0751, 0) = (0, 0, 0.283)
    // v4 = X × (0.203, −0.025, 0) = (0, 0, −0.025)
    let model = ArmModel::seaarm2();
    let j = model.jacobian(&[0.0; 4], 0.0, 8).unwrap();
    #[rustfmt::skip]
    let expected = Matrix6xX::from_column_slice(&[
        0.025, 0.395, 0.0,    0.0, 0.0, 1.0,
        0.0,   0.0,   0.395,  0.0, -1.0, 0.0,
        0.0,   0.0,   0.283,  0.0, -1.0, 0.0,
        0.0,   0.0,  -0.025,  1.0, 0.0, 0.0,
    ]);
    assert_relative_eq!(j, expected, epsilon = 1e-12);
}

#[test]
fn jacobian_scale_multiplies_the_column() {
    // A row with scale s: θ = s·q, so the column is s times the unit-scale column.
    let mut model = ArmModel::seaarm2();
    let q = [0.3, 0.5, -0.7, 0.2];
    let j1 = model.jacobian(&q, 0.0, 8).unwrap();
    model.rows[4].as_dh_mut().unwrap().variable = DhVariable::Joint {
        index: 2,
        scale: 3.0,
    };
    let q_scaled = [0.3, 0.5, -0.7 / 3.0, 0.2]; // same θ5
    let j3 = model.jacobian(&q_scaled, 0.0, 8).unwrap();
    assert_relative_eq!(
        j3.column(2).into_owned(),
        3.0 * j1.column(2),
        epsilon = 1e-12
    );
    assert_relative_eq!(
        j3.column(0).into_owned(),
        j1.column(0).into_owned(),
        epsilon = 1e-12
    );
}

#[test]
fn data_jacobian_buffer_and_free_function_agree() {
    let model = ArmModel::seaarm2();
    let mut data = ArmData::new(&model);
    let q = [0.1, -0.2, 0.9, 1.5];
    forward_kinematics(&model, &mut data, &q, 0.3).unwrap();
    let mut out = Matrix6xX::zeros(4);
    frame_jacobian(&model, &data, 10, &mut out).unwrap();
    data.update_jacobian(&model, 10).unwrap();
    assert_eq!(data.jacobian(), &out);
    assert_eq!(data.q(), &q);
    assert_eq!(data.gripper_rad(), 0.3);
    // Eq. (16): a point 1 cm along the camera x axis, mapped to the base.
    let p = data
        .point_to_base(8, &nalgebra::Point3::new(0.01, 0.0, 0.0))
        .unwrap();
    let f8 = data.frame(8).unwrap();
    let x8 = f8.rotation * Vector3::x();
    assert_relative_eq!(p.coords, f8.translation.vector + 0.01 * x8, epsilon = 1e-15);
}

#[test]
fn fk_picks_up_model_changes_after_data_creation() {
    let mut model = ArmModel::seaarm2();
    let mut data = ArmData::new(&model);
    forward_kinematics(&model, &mut data, &[0.0; 4], 0.0).unwrap();
    model.rows[7].as_dh_mut().unwrap().a_m = 0.1; // camera 4 cm further along X
    forward_kinematics(&model, &mut data, &[0.0; 4], 0.0).unwrap();
    assert_relative_eq!(
        data.frame(8).unwrap().translation.vector,
        Vector3::new(0.435, -0.025, 0.2254),
        epsilon = TOL
    );
}

#[test]
fn wrong_joint_count_and_non_finite_inputs_are_errors() {
    let model = ArmModel::seaarm2();
    let mut data = ArmData::new(&model);
    assert_eq!(
        forward_kinematics(&model, &mut data, &[0.0; 3], 0.0),
        Err(ArmError::JointCount {
            expected: 4,
            got: 3
        })
    );
    assert_eq!(
        forward_kinematics(&model, &mut data, &[0.0; 5], 0.0),
        Err(ArmError::JointCount {
            expected: 4,
            got: 5
        })
    );
    let e = forward_kinematics(&model, &mut data, &[0.0, f64::NAN, 0.0, 0.0], 0.0).unwrap_err();
    assert!(
        matches!(e, ArmError::NonFinite { what: "q", index: 1, value } if value.is_nan()),
        "{e:?}"
    );
    assert_eq!(e.to_string(), "q[1] is not finite (NaN)");
    let e =
        forward_kinematics(&model, &mut data, &[0.0, 0.0, 0.0, f64::INFINITY], 0.0).unwrap_err();
    assert_eq!(
        e,
        ArmError::NonFinite {
            what: "q",
            index: 3,
            value: f64::INFINITY
        }
    );
    let e = forward_kinematics(&model, &mut data, &[0.0; 4], f64::NEG_INFINITY).unwrap_err();
    assert_eq!(
        e,
        ArmError::NonFinite {
            what: "gripper_rad",
            index: 0,
            value: f64::NEG_INFINITY
        }
    );
    // Failed FK leaves no valid result behind.
    assert_eq!(data.frame(8), Err(ArmError::NotComputed));
    assert!(model.fk(&[0.0; 2], 0.0, 8).is_err());
    assert!(model.jacobian(&[f64::NAN; 4], 0.0, 8).is_err());
}

#[test]
fn frame_and_buffer_errors() {
    let model = ArmModel::seaarm2();
    let mut data = ArmData::new(&model);
    let mut jac = Matrix6xX::zeros(4);
    assert_eq!(
        frame_jacobian(&model, &data, 8, &mut jac),
        Err(ArmError::NotComputed)
    );
    forward_kinematics(&model, &mut data, &[0.0; 4], 0.0).unwrap();
    assert_eq!(
        frame_jacobian(&model, &data, 11, &mut jac),
        Err(ArmError::FrameOutOfRange {
            frame: 11,
            max_frame: 10
        })
    );
    let mut small = Matrix6xX::zeros(3);
    assert!(matches!(
        frame_jacobian(&model, &data, 8, &mut small),
        Err(ArmError::BufferSize {
            expected: 4,
            got: 3,
            ..
        })
    ));
    assert_eq!(
        data.frame(11),
        Err(ArmError::FrameOutOfRange {
            frame: 11,
            max_frame: 10
        })
    );
    assert!(model.fk(&[0.0; 4], 0.0, 42).is_err());
    // Data built for another model.
    let mut other = ArmModel::seaarm2();
    other.rows.pop();
    other.named_frames.remove("gripper");
    assert!(matches!(
        forward_kinematics(&other, &mut data, &[0.0; 4], 0.0),
        Err(ArmError::DataMismatch {
            data_rows: 10,
            model_rows: 9,
            ..
        })
    ));
}

#[test]
fn frame_index_resolves_names_and_numbers() {
    let model = ArmModel::seaarm2();
    assert_eq!(model.frame_index("camera"), Ok(8));
    assert_eq!(model.frame_index("gripper"), Ok(10));
    assert_eq!(model.frame_index("8"), Ok(8));
    assert_eq!(model.frame_index(" 0 "), Ok(0));
    assert_eq!(model.frame_index("10"), Ok(10));
    for bad in ["11", "cam", "", "-1", "8.0"] {
        let e = model.frame_index(bad).unwrap_err();
        let msg = e.to_string();
        assert!(msg.contains(&format!("'{bad}'")), "{msg}");
        assert!(
            msg.contains("camera (8)") && msg.contains("gripper (10)") && msg.contains("0..=10"),
            "{msg}"
        );
    }
}

#[test]
fn limits_clamp_and_check() {
    let model = ArmModel::seaarm2();
    let mut q = [4.0, -2.0, 0.5, -3.5];
    assert!(!model.within_limits(&q));
    model.clamp_to_limits(&mut q);
    assert_eq!(q, [PI, -1.9, 0.5, -PI]);
    assert!(model.within_limits(&q));
    assert!(!model.within_limits(&q[..3]));
    assert!(!model.within_limits(&[0.0, f64::NAN, 0.0, 0.0]));
    let mut short = [10.0];
    model.clamp_to_limits(&mut short);
    assert_eq!(short, [PI]);
    let mut nan = [f64::NAN; 4];
    model.clamp_to_limits(&mut nan); // no panic
    assert!(nan.iter().all(|v| v.is_nan()));
}

#[test]
fn seaarm2_preset_is_valid_and_validate_catches_inconsistencies() {
    let model = ArmModel::seaarm2();
    assert_eq!(model.validate(), Ok(()));
    assert_eq!(model.dof(), 4);
    assert_eq!(model.rows.len(), 10);

    let field_of = |m: &ArmModel| match m.validate() {
        Err(ArmError::InvalidModel { field, .. }) => field,
        other => panic!("expected InvalidModel, got {other:?}"),
    };
    let mut m = ArmModel::seaarm2();
    m.joints[1].lower_rad = 2.0;
    assert_eq!(field_of(&m), "joints[1].lower_rad");
    let mut m = ArmModel::seaarm2();
    m.joints[3].max_velocity_rad_s = -1.0;
    assert_eq!(field_of(&m), "joints[3].max_velocity_rad_s");
    let mut m = ArmModel::seaarm2();
    m.rows[2].as_dh_mut().unwrap().a_m = f64::NAN;
    assert_eq!(field_of(&m), "rows[2].a_m");
    let mut m = ArmModel::seaarm2();
    m.rows[4].as_dh_mut().unwrap().variable = DhVariable::Joint {
        index: 4,
        scale: 1.0,
    };
    assert_eq!(field_of(&m), "rows[4].joint");
    let mut m = ArmModel::seaarm2();
    m.rows[4].as_dh_mut().unwrap().variable = DhVariable::Joint {
        index: 1,
        scale: 1.0,
    }; // q2 twice, q3 never
    assert_eq!(field_of(&m), "rows[4].joint");
    let mut m = ArmModel::seaarm2();
    m.rows[4].as_dh_mut().unwrap().variable = DhVariable::Fixed; // q3 never driven
    assert_eq!(field_of(&m), "joints[2]");
    let mut m = ArmModel::seaarm2();
    m.gripper = None;
    assert_eq!(field_of(&m), "rows[9].gripper");
    let mut m = ArmModel::seaarm2();
    m.named_frames.insert("tool".into(), 11);
    assert_eq!(field_of(&m), "frames.tool");
    let mut m = ArmModel::seaarm2();
    m.rows[0].as_dh_mut().unwrap().variable = DhVariable::Joint {
        index: 0,
        scale: 0.0,
    };
    assert_eq!(field_of(&m), "rows[0].scale");
}

#[test]
fn model_with_bad_joint_index_does_not_panic_in_fk() {
    // An unvalidated model whose row points past q: an error, not a panic.
    let mut model = ArmModel::seaarm2();
    let mut data = ArmData::new(&model);
    model.rows[6].as_dh_mut().unwrap().variable = DhVariable::Joint {
        index: 9,
        scale: 1.0,
    };
    assert!(matches!(
        forward_kinematics(&model, &mut data, &[0.0; 4], 0.0),
        Err(ArmError::InvalidModel { .. })
    ));
    let mut model = ArmModel::seaarm2();
    forward_kinematics(&model, &mut data, &[0.0; 4], 0.0).unwrap();
    model.rows[6].as_dh_mut().unwrap().variable = DhVariable::Joint {
        index: 9,
        scale: 1.0,
    };
    let mut jac = Matrix6xX::zeros(4);
    assert!(frame_jacobian(&model, &data, 10, &mut jac).is_err());
}
