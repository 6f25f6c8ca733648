//! Damped least squares (Eq. (19) of paper 1), the velocity controller (Eqs. (18), (20)) and a
//! closed-loop simulation of the camera position task.
#![allow(clippy::unwrap_used, clippy::print_stdout)] // tests, benches and examples may

use approx::assert_relative_eq;
use nalgebra::{DMatrix, Matrix6xX, UnitQuaternion, Vector3, Vector6};
use proptest::prelude::*;
use seagrasp_arm::{
    dls_pseudo_inverse, forward_kinematics, pose_error, ArmData, ArmError, ArmModel, ReferenceLaw,
    TaskRows, TaskTarget, VelocityController,
};
use seagrasp_geometry::Pose;

/// Deterministic xorshift64* generator so the simulation tests are reproducible.
struct Rng(u64);
impl Rng {
    fn next_f64(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 / (1u64 << 53) as f64
    }
    fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.next_f64()
    }
}

fn position_rows(j: &Matrix6xX<f64>) -> DMatrix<f64> {
    DMatrix::from_fn(3, j.ncols(), |r, c| j[(r, c)])
}

fn singular_values(j: &DMatrix<f64>) -> Vec<f64> {
    let mut s: Vec<f64> = j
        .clone()
        .svd(false, false)
        .singular_values
        .iter()
        .copied()
        .collect();
    s.sort_by(|a, b| b.total_cmp(a));
    s
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn dls_with_vanishing_damping_is_a_right_inverse(
        entries in proptest::collection::vec(-1.0..1.0f64, 12),
    ) {
        let j = DMatrix::from_row_slice(3, 4, &entries);
        let sv = singular_values(&j);
        prop_assume!(sv[2] > 0.1); // well conditioned
        let jp = dls_pseudo_inverse(&j, 1e-12).unwrap();
        prop_assert_eq!(jp.shape(), (4, 3));
        let err = (&j * &jp - DMatrix::identity(3, 3)).amax();
        prop_assert!(err < 1e-9, "J J† − I = {}", err);
        // λ = 0 exactly: the Moore–Penrose right inverse Jᵀ(JJᵀ)⁻¹, checked via nalgebra's
        // general inverse (an independent code path).
        let jp0 = dls_pseudo_inverse(&j, 0.0).unwrap();
        let reference = j.transpose() * (&j * j.transpose()).try_inverse().unwrap();
        prop_assert!((jp0 - reference).amax() < 1e-10);
    }

    #[test]
    fn dls_matches_formula_and_obeys_norm_bound(
        entries in proptest::collection::vec(-1.0..1.0f64, 12),
        lambda in 1e-6..1.0f64,
    ) {
        let j = DMatrix::from_row_slice(3, 4, &entries);
        let jp = dls_pseudo_inverse(&j, lambda).unwrap();
        let a = &j * j.transpose() + DMatrix::identity(3, 3) * lambda;
        let reference = j.transpose() * a.try_inverse().unwrap();
        prop_assert!((&jp - reference).amax() < 1e-8 * (1.0 + jp.amax()));
        // σ/(σ² + λ) ≤ 1/(2√λ) for every singular value σ.
        let norm = singular_values(&jp)[0];
        prop_assert!(norm <= 1.0 / (2.0 * lambda.sqrt()) * (1.0 + 1e-9), "{} vs {}", norm, 1.0 / (2.0 * lambda.sqrt()));
    }
}

#[test]
fn dls_rejects_bad_inputs() {
    let singular = DMatrix::from_row_slice(2, 3, &[1.0, 2.0, 3.0, 2.0, 4.0, 6.0]);
    assert!(matches!(
        dls_pseudo_inverse(&singular, 0.0),
        Err(ArmError::Singular { .. })
    ));
    assert!(dls_pseudo_inverse(&singular, 1e-3).is_ok());
    assert!(matches!(
        dls_pseudo_inverse(&singular, -1.0),
        Err(ArmError::InvalidParameter { .. })
    ));
    assert!(dls_pseudo_inverse(&singular, f64::NAN).is_err());
    let zero = DMatrix::zeros(3, 4);
    assert!(matches!(
        dls_pseudo_inverse(&zero, 0.0),
        Err(ArmError::Singular { .. })
    ));
    assert_eq!(
        dls_pseudo_inverse(&zero, 0.5).unwrap(),
        DMatrix::zeros(4, 3)
    );
    let mut nan = DMatrix::identity(2, 2);
    nan[(1, 0)] = f64::NAN;
    assert!(matches!(
        dls_pseudo_inverse(&nan, 0.1),
        Err(ArmError::NonFinite {
            what: "J",
            index: 1,
            ..
        })
    ));
    // Empty task: an n×0 inverse, no panic.
    assert_eq!(
        dls_pseudo_inverse(&DMatrix::zeros(0, 4), 0.0)
            .unwrap()
            .shape(),
        (4, 0)
    );
}

#[test]
fn stretched_up_configuration_is_singular_and_damping_keeps_speeds_bounded() {
    let model = ArmModel::seaarm2();
    let camera = model.frame_index("camera").unwrap();
    // q2 = π/2, q3 = 0: the arm points straight up. Every joint moves the camera only along
    // base x (hand check: all joint axes are ±Z, −Y or −Y, ±Z through points with x = 0), so the
    // 3×4 position Jacobian has rank 1.
    let q_sing = [0.0, std::f64::consts::FRAC_PI_2, 0.0, 0.0];
    let jp = position_rows(&model.jacobian(&q_sing, 0.0, camera).unwrap());
    let sv = singular_values(&jp);
    assert!(sv[0] > 0.1, "{sv:?}");
    assert!(sv[1] < 1e-12 && sv[2] < 1e-12, "{sv:?}");
    assert!(matches!(
        dls_pseudo_inverse(&jp, 0.0),
        Err(ArmError::Singular { .. })
    ));

    // Close to the singularity the undamped pseudo-inverse blows up like 1/σ_min while the
    // damped one stays under 1/(2√λ).
    let lambda = VelocityController::DEFAULT_DAMPING;
    for eps in [1e-2, 1e-3, 1e-4] {
        let q = [0.0, std::f64::consts::FRAC_PI_2, eps, 0.0];
        let j = position_rows(&model.jacobian(&q, 0.0, camera).unwrap());
        let undamped = singular_values(&j.clone().pseudo_inverse(0.0).unwrap())[0];
        let damped = singular_values(&dls_pseudo_inverse(&j, lambda).unwrap())[0];
        assert!(
            damped <= 1.0 / (2.0 * lambda.sqrt()) + 1e-9,
            "eps {eps}: {damped}"
        );
        if eps <= 1e-3 {
            assert!(undamped > 1e3, "eps {eps}: undamped ‖J⁺‖ = {undamped}");
        }
    }

    // The controller at (and next to) the singularity: finite speeds within the limits, for a
    // target 1 cm sideways (along y, the direction the arm cannot move in).
    let ctl = VelocityController::new(camera, TaskRows::POSITION);
    let mut data = ArmData::new(&model);
    for q in [q_sing, [0.0, std::f64::consts::FRAC_PI_2, 1e-6, 0.0]] {
        forward_kinematics(&model, &mut data, &q, 0.0).unwrap();
        let here = *data.frame(camera).unwrap();
        let target = TaskTarget::pose(Pose::from_parts(
            (here.translation.vector + Vector3::new(0.0, 0.01, 0.0)).into(),
            here.rotation,
        ));
        let mut qdot = [0.0; 4];
        let sat = ctl
            .joint_velocities(&model, &mut data, &target, &[], &mut qdot)
            .unwrap();
        assert!(sat.scale > 0.0 && sat.scale <= 1.0);
        for (v, spec) in qdot.iter().zip(&model.joints) {
            assert!(
                v.is_finite() && v.abs() <= spec.max_velocity_rad_s + 1e-12,
                "{qdot:?}"
            );
        }
    }
    // With zero damping the controller reports the singularity instead of returning garbage.
    let undamped = VelocityController {
        damping: 0.0,
        ..ctl
    };
    forward_kinematics(&model, &mut data, &q_sing, 0.0).unwrap();
    let target = TaskTarget::twist(Vector6::new(0.0, 0.01, 0.0, 0.0, 0.0, 0.0));
    assert!(matches!(
        undamped.joint_velocities(&model, &mut data, &target, &[], &mut [0.0; 4]),
        Err(ArmError::Singular { .. })
    ));
}

/// Integrates q += q̇ dt (dt = 0.01 s, joints clamped to their limits) with the controller for
/// `duration_s`, checking joint speed limits at every step. Returns the final camera position
/// error and the first time it was below 1 mm.
fn simulate(
    model: &ArmModel,
    ctl: &VelocityController,
    q0: [f64; 4],
    target: &Pose,
    duration_s: f64,
) -> (f64, Option<f64>) {
    let dt = 0.01;
    let steps = (duration_s / dt).round() as usize;
    let mut data = ArmData::new(model);
    let mut q = q0;
    let mut qdot = [0.0; 4];
    let task = TaskTarget::pose(*target);
    let mut first_within = None;
    for step in 0..=steps {
        forward_kinematics(model, &mut data, &q, 0.0).unwrap();
        let err =
            (data.frame(ctl.frame).unwrap().translation.vector - target.translation.vector).norm();
        if err < 1e-3 && first_within.is_none() {
            first_within = Some(step as f64 * dt);
        }
        if step == steps {
            return (err, first_within);
        }
        ctl.joint_velocities(model, &mut data, &task, &[], &mut qdot)
            .unwrap();
        for (j, spec) in model.joints.iter().enumerate() {
            assert!(
                qdot[j].is_finite() && qdot[j].abs() <= spec.max_velocity_rad_s * (1.0 + 1e-12),
                "joint {j} speed {} exceeds {}",
                qdot[j],
                spec.max_velocity_rad_s
            );
            q[j] += qdot[j] * dt;
        }
        model.clamp_to_limits(&mut q);
    }
    unreachable!("the loop returns at step == steps")
}

#[test]
fn closed_loop_drives_camera_to_reachable_targets() {
    let model = ArmModel::seaarm2();
    let camera = model.frame_index("camera").unwrap();
    let ctl = VelocityController {
        gain: 2.0,
        ..VelocityController::new(camera, TaskRows::POSITION)
    };
    let mut rng = Rng(0x5EAA_2000_u64);
    let q0 = [0.0, 0.4, 0.8, 0.0];
    for case in 0..12 {
        let q_target = [
            rng.uniform(-1.2, 1.2),
            rng.uniform(-0.6, 1.2),
            rng.uniform(0.2, 1.8),
            rng.uniform(-1.0, 1.0),
        ];
        let target = model.fk(&q_target, 0.0, camera).unwrap();
        let (err, within) = simulate(&model, &ctl, q0, &target, 8.0);
        // Within 1 mm during the run, and still within 1 mm (converged) at the end.
        assert!(
            within.is_some() && err < 1e-3,
            "case {case}: q_target {q_target:?}: error {err} m after 8 s"
        );
    }
}

#[test]
fn paper_law_is_eq20_literally() {
    // σ̇_r = γ(σ̇_d − J q̇_measured), then q̇ = J_sᵀ(J_s J_sᵀ + λI)⁻¹ σ̇_r over the selected rows.
    let model = ArmModel::seaarm2();
    let q = [0.3, 0.5, 0.9, -0.4];
    let measured = [0.05, -0.02, 0.03, 0.01];
    let twist_d = Vector6::new(0.01, -0.02, 0.015, 0.0, 0.0, 0.0);
    let ctl = VelocityController {
        frame: 10,
        rows: TaskRows::POSITION,
        gain: 1.5,
        damping: 1e-4,
        law: ReferenceLaw::PaperVelocityError,
    };
    let mut data = ArmData::new(&model);
    forward_kinematics(&model, &mut data, &q, 0.2).unwrap();
    let mut out = [0.0; 4];
    // The pose in the target must be ignored by this law.
    let target = TaskTarget {
        pose: Some(Pose::identity()),
        twist: twist_d,
    };
    let sat = ctl
        .joint_velocities(&model, &mut data, &target, &measured, &mut out)
        .unwrap();
    assert_eq!(sat.scale, 1.0);

    let j = position_rows(&model.jacobian(&q, 0.2, 10).unwrap());
    let sigma_meas = &j * DMatrix::from_column_slice(4, 1, &measured);
    let sigma_r = (DMatrix::from_column_slice(3, 1, &twist_d.as_slice()[..3]) - sigma_meas) * 1.5;
    let a = &j * j.transpose() + DMatrix::identity(3, 3) * 1e-4;
    let expected = j.transpose() * a.try_inverse().unwrap() * sigma_r;
    for i in 0..4 {
        assert_relative_eq!(out[i], expected[i], epsilon = 1e-12);
    }
    // This law needs the measured velocities.
    assert!(matches!(
        ctl.joint_velocities(&model, &mut data, &target, &[], &mut out),
        Err(ArmError::JointCount {
            expected: 4,
            got: 0
        })
    ));
}

#[test]
fn feed_forward_twist_is_reproduced_when_feasible() {
    // With no pose feedback, σ̇_r = σ̇_d; pick σ̇_d = J q̇* so it is exactly achievable, and with
    // tiny damping J·q̇ must reproduce it.
    let model = ArmModel::seaarm2();
    let q = [-0.5, 0.2, 1.2, 0.7];
    let j = model.jacobian(&q, 0.0, 8).unwrap();
    let qdot_star = nalgebra::DVector::from_column_slice(&[0.05, -0.1, 0.08, 0.2]);
    let twist = &j * &qdot_star;
    let ctl = VelocityController {
        damping: 1e-10,
        ..VelocityController::new(8, TaskRows::POSITION)
    };
    let mut data = ArmData::new(&model);
    forward_kinematics(&model, &mut data, &q, 0.0).unwrap();
    let mut out = [0.0; 4];
    let tw = Vector6::from_column_slice(twist.as_slice());
    ctl.joint_velocities(&model, &mut data, &TaskTarget::twist(tw), &[], &mut out)
        .unwrap();
    let achieved = &j * nalgebra::DVector::from_column_slice(&out);
    for i in 0..3 {
        assert_relative_eq!(achieved[i], twist[i], epsilon = 1e-9);
    }
    // The controller left frame 8's Jacobian in the data buffer.
    assert_relative_eq!(data.jacobian().clone(), j, epsilon = 0.0);
}

#[test]
fn saturation_scales_uniformly_to_the_limit() {
    let model = ArmModel::seaarm2();
    let q = [0.0, 0.4, 0.8, 0.0];
    let mut data = ArmData::new(&model);
    forward_kinematics(&model, &mut data, &q, 0.0).unwrap();
    let here = *data.frame(8).unwrap();
    let far = Pose::from_parts(
        (here.translation.vector + Vector3::new(-0.2, 0.2, 0.1)).into(),
        here.rotation,
    );
    let ctl = VelocityController {
        gain: 5.0,
        ..VelocityController::new(8, TaskRows::POSITION)
    };
    let unlimited = {
        let mut m = model.clone();
        for j in &mut m.joints {
            j.max_velocity_rad_s = 1e9;
        }
        m
    };
    let mut raw = [0.0; 4];
    let sat_raw = ctl
        .joint_velocities(&unlimited, &mut data, &TaskTarget::pose(far), &[], &mut raw)
        .unwrap();
    assert_eq!(sat_raw.scale, 1.0);
    assert!(!sat_raw.is_saturated());
    let mut out = [0.0; 4];
    let sat = ctl
        .joint_velocities(&model, &mut data, &TaskTarget::pose(far), &[], &mut out)
        .unwrap();
    assert!(sat.is_saturated());
    // Expected scale from the unscaled vector: 1 / max_j |q̇_j| / limit_j.
    let (expected_joint, ratio) = raw
        .iter()
        .zip(&model.joints)
        .map(|(v, s)| v.abs() / s.max_velocity_rad_s)
        .enumerate()
        .fold(
            (0, 0.0),
            |best, (i, r)| if r > best.1 { (i, r) } else { best },
        );
    assert!(ratio > 1.0);
    assert_relative_eq!(sat.scale, 1.0 / ratio, epsilon = 1e-12);
    assert_eq!(sat.limiting_joint, Some(expected_joint));
    for i in 0..4 {
        assert_relative_eq!(out[i], raw[i] / ratio, epsilon = 1e-12);
    }
    assert_relative_eq!(
        out[expected_joint].abs(),
        model.joints[expected_joint].max_velocity_rad_s,
        epsilon = 1e-12
    );
}

#[test]
fn full_task_feedback_reduces_orientation_error() {
    // A small pure rotation error about base z at the camera: one Euler step along q̇ must shrink
    // the full 6-D error (first-order descent: e_new ≈ e − dt·J q̇ with J q̇ ≈ γ e).
    let model = ArmModel::seaarm2();
    let q = [0.2, 0.5, 0.7, 0.3];
    let mut data = ArmData::new(&model);
    forward_kinematics(&model, &mut data, &q, 0.0).unwrap();
    let here = *data.frame(8).unwrap();
    let desired = Pose::from_parts(
        here.translation,
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 0.05) * here.rotation,
    );
    let ctl = VelocityController::new(8, TaskRows::FULL);
    let mut qdot = [0.0; 4];
    ctl.joint_velocities(
        &model,
        &mut data,
        &TaskTarget::pose(desired),
        &[],
        &mut qdot,
    )
    .unwrap();
    let before = pose_error(&here, &desired).norm();
    let q1: Vec<f64> = q.iter().zip(&qdot).map(|(a, b)| a + 0.01 * b).collect();
    let after = pose_error(&model.fk(&q1, 0.0, 8).unwrap(), &desired).norm();
    assert!(after < before, "{after} >= {before}");
}

#[test]
fn pose_error_is_translation_difference_and_axis_angle() {
    let a = Pose::from_parts(
        Vector3::new(0.1, 0.2, 0.3).into(),
        UnitQuaternion::from_axis_angle(&Vector3::x_axis(), 0.4),
    );
    // desired = rotation of 0.3 rad about y applied on the left (base frame) of a's rotation.
    let rot = UnitQuaternion::from_axis_angle(&Vector3::y_axis(), 0.3);
    let d = Pose::from_parts(Vector3::new(0.15, 0.1, 0.3).into(), rot * a.rotation);
    let e = pose_error(&a, &d);
    assert_relative_eq!(
        e,
        Vector6::new(0.05, -0.1, 0.0, 0.0, 0.3, 0.0),
        epsilon = 1e-12
    );
    // A rotation of almost π the "other way round" is reported with angle ≤ π.
    let big = Pose::rotation(Vector3::z() * 3.0);
    let e = pose_error(&Pose::identity(), &big);
    assert_relative_eq!(e.fixed_rows::<3>(3).norm(), 3.0, epsilon = 1e-12);
    let e = pose_error(&Pose::identity(), &Pose::rotation(Vector3::z() * -3.5));
    assert_relative_eq!(e[5], 2.0 * std::f64::consts::PI - 3.5, epsilon = 1e-12);
}

#[test]
fn controller_input_errors() {
    let model = ArmModel::seaarm2();
    let mut data = ArmData::new(&model);
    let ctl = VelocityController::new(8, TaskRows::POSITION);
    let target = TaskTarget::twist(Vector6::zeros());
    let mut out = [0.0; 4];
    assert_eq!(
        ctl.joint_velocities(&model, &mut data, &target, &[], &mut out),
        Err(ArmError::NotComputed)
    );
    forward_kinematics(&model, &mut data, &[0.0; 4], 0.0).unwrap();
    assert!(matches!(
        ctl.joint_velocities(&model, &mut data, &target, &[], &mut [0.0; 3]),
        Err(ArmError::BufferSize {
            expected: 4,
            got: 3,
            ..
        })
    ));
    let nan_target = TaskTarget::twist(Vector6::new(0.0, f64::NAN, 0.0, 0.0, 0.0, 0.0));
    assert!(matches!(
        ctl.joint_velocities(&model, &mut data, &nan_target, &[], &mut out),
        Err(ArmError::NonFinite {
            what: "target.twist",
            index: 1,
            ..
        })
    ));
    let bad_gain = VelocityController { gain: -1.0, ..ctl };
    assert!(matches!(
        bad_gain.joint_velocities(&model, &mut data, &target, &[], &mut out),
        Err(ArmError::InvalidParameter { .. })
    ));
    let bad_frame = VelocityController { frame: 11, ..ctl };
    assert!(matches!(
        bad_frame.joint_velocities(&model, &mut data, &target, &[], &mut out),
        Err(ArmError::FrameOutOfRange { frame: 11, .. })
    ));
    let paper = VelocityController {
        law: ReferenceLaw::PaperVelocityError,
        ..ctl
    };
    assert!(matches!(
        paper.joint_velocities(
            &model,
            &mut data,
            &target,
            &[0.0, f64::INFINITY, 0.0, 0.0],
            &mut out
        ),
        Err(ArmError::NonFinite {
            what: "measured_qdot",
            index: 1,
            ..
        })
    ));
}

#[test]
fn task_rows_selection() {
    assert_eq!(TaskRows::POSITION.count(), 3);
    assert_eq!(TaskRows::FULL.count(), 6);
    assert_eq!(TaskRows::ORIENTATION.count(), 3);
    assert!(TaskRows::POSITION.is_selected(2) && !TaskRows::POSITION.is_selected(3));
    assert!(!TaskRows::FULL.is_selected(6));
    // A task on z only: the controller moves the camera only along z (to first order).
    let model = ArmModel::seaarm2();
    let mut data = ArmData::new(&model);
    let q = [0.1, 0.3, 0.9, 0.2];
    forward_kinematics(&model, &mut data, &q, 0.0).unwrap();
    let rows = TaskRows {
        linear: [false, false, true],
        angular: [false; 3],
    };
    let ctl = VelocityController {
        damping: 1e-9,
        ..VelocityController::new(8, rows)
    };
    let mut out = [0.0; 4];
    let twist = Vector6::new(0.3, 0.3, 0.02, 0.0, 0.0, 0.0); // x, y parts are not selected
    ctl.joint_velocities(&model, &mut data, &TaskTarget::twist(twist), &[], &mut out)
        .unwrap();
    let v = data.jacobian() * nalgebra::DVector::from_column_slice(&out);
    assert_relative_eq!(v[2], 0.02, epsilon = 1e-9);
    // Damped minimum-norm solution of a 1-row task: q̇ = Jzᵀ·0.02/(|Jz|² + λ), parallel to the
    // z row of J.
    let jz = data.jacobian().row(2).transpose();
    let expected = &jz * (0.02 / (jz.norm_squared() + 1e-9));
    for i in 0..4 {
        assert_relative_eq!(out[i], expected[i], epsilon = 1e-14);
    }
}
