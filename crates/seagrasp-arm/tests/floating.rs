//! The floating base: world poses of the Girona 500 + ARM 5E and every column of the
//! 6 × (6 + n) Jacobian against central finite differences of the forward kinematics.
#![allow(clippy::unwrap_used, clippy::print_stdout)] // tests, benches and examples may

use nalgebra::{DMatrix, Translation3, UnitQuaternion, Vector3};
use proptest::prelude::*;
use seagrasp_arm::floating::{RootJoint, UvmsData, UvmsModel};
use seagrasp_geometry::Pose;

/// The vehicle pose after moving for `dt` with body velocity `e_i` (column `i` of ν).
fn integrate(pose: &Pose, i: usize, dt: f64) -> Pose {
    let mut twist = [0.0; 6];
    twist[i] = dt;
    let step = Pose::from_parts(
        Translation3::new(twist[0], twist[1], twist[2]),
        UnitQuaternion::from_scaled_axis(Vector3::new(twist[3], twist[4], twist[5])),
    );
    pose * step
}

fn vehicle_pose(p: [f64; 3], rpy: [f64; 3]) -> Pose {
    Pose::from_parts(
        Translation3::new(p[0], p[1], p[2]),
        UnitQuaternion::from_euler_angles(rpy[0], rpy[1], rpy[2]),
    )
}

#[test]
fn girona500_controls_surge_sway_heave_yaw_and_four_joints() {
    let m = UvmsModel::girona500_arm5e();
    m.validate().unwrap();
    assert_eq!(m.nv_full(), 10);
    assert_eq!(m.controlled_columns(), vec![0, 1, 2, 5, 6, 7, 8, 9]);
    assert_eq!(m.nv(), 8);
    assert_eq!(
        m.velocity_limits().as_slice(),
        &[0.3, 0.3, 0.3, 0.3, 0.5, 0.5, 0.5, 0.5]
    );
    let fixed = UvmsModel {
        root: RootJoint::Fixed,
        ..m
    };
    assert_eq!(fixed.controlled_columns(), vec![0, 1, 2, 3]);
}

#[test]
fn world_poses_compose_vehicle_mount_and_dh() {
    let m = UvmsModel::girona500_arm5e();
    let mut d = UvmsData::new(&m);
    let eta = vehicle_pose([1.0, -2.0, 5.0], [0.1, -0.2, 0.7]);
    let q = [0.3, 0.5, 1.2, -0.4];
    d.update(&m, &eta, &q).unwrap();
    let g = m.arm.frame_index("gripper").unwrap();
    let expect = eta * m.mount * m.arm.fk(&q, 0.0, g).unwrap();
    assert!((d.frame(g).unwrap().translation.vector - expect.translation.vector).norm() < 1e-12);
    // The mount: 0.95 m below the vehicle origin, part0 = Ry(π) (z up into the hull, x aft).
    let level = Pose::identity();
    d.update(&m, &level, &q).unwrap();
    let base = d.frame(0).unwrap();
    assert!((base.translation.vector - Vector3::new(0.0, 0.0, 0.95)).norm() < 1e-12);
    assert!((base.rotation * Vector3::z() - Vector3::new(0.0, 0.0, -1.0)).norm() < 1e-12);
    assert!((base.rotation * Vector3::x() - Vector3::new(-1.0, 0.0, 0.0)).norm() < 1e-12);
    // Errors, not panics, on bad input.
    assert!(d.update(&m, &level, &[0.0; 3]).is_err());
    assert!(d.update(&m, &level, &[f64::NAN, 0.0, 0.0, 0.0]).is_err());
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn every_jacobian_column_matches_finite_differences(
        p in prop::array::uniform3(-5.0f64..5.0),
        rpy in prop::array::uniform3(-1.2f64..1.2),
        q in prop::array::uniform4(-2.0f64..2.0),
        frame in 0usize..=5,
    ) {
        let m = UvmsModel::girona500_arm5e();
        let mut d = UvmsData::new(&m);
        let eta = vehicle_pose(p, rpy);
        d.update(&m, &eta, &q).unwrap();
        let mut j = DMatrix::zeros(6, 10);
        d.frame_jacobian(&m, frame, &mut j).unwrap();
        let h = 1e-6;
        for c in 0..10 {
            let (mut plus, mut minus) = (d.clone(), d.clone());
            if c < 6 {
                plus.update(&m, &integrate(&eta, c, h), &q).unwrap();
                minus.update(&m, &integrate(&eta, c, -h), &q).unwrap();
            } else {
                let (mut qp, mut qm) = (q, q);
                qp[c - 6] += h;
                qm[c - 6] -= h;
                plus.update(&m, &eta, &qp).unwrap();
                minus.update(&m, &eta, &qm).unwrap();
            }
            let (fp, fm) = (plus.frame(frame).unwrap(), minus.frame(frame).unwrap());
            let lin = (fp.translation.vector - fm.translation.vector) / (2.0 * h);
            // World angular velocity: log(R₊ R₋ᵀ) / 2h.
            let ang = (fp.rotation * fm.rotation.inverse()).scaled_axis() / (2.0 * h);
            for r in 0..3 {
                prop_assert!((j[(r, c)] - lin[r]).abs() < 1e-7, "lin col {c} row {r}: {} vs {}", j[(r, c)], lin[r]);
                prop_assert!((j[(3 + r, c)] - ang[r]).abs() < 1e-7, "ang col {c} row {r}: {} vs {}", j[(3 + r, c)], ang[r]);
            }
        }
        // The controlled 6 × 8 Jacobian is columns [u, v, w, r, q̇1..q̇4] of the full one.
        let mut j8 = DMatrix::zeros(6, 8);
        d.controlled_jacobian(&m, frame, &mut j8).unwrap();
        for (k, c) in [0, 1, 2, 5, 6, 7, 8, 9].into_iter().enumerate() {
            prop_assert_eq!(j8.column(k), j.column(c));
        }
    }
}
