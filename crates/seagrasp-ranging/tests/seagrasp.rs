//! seagrasp's estimator on exact data: hand-computed numbers, exactness from general poses
//! (proptest), lateral-only motion, determinism and the incremental API.
#![allow(clippy::unwrap_used, clippy::print_stdout)] // tests, benches and examples may

mod common;

use common::{billboard_box, camera, pose, rel, samples_for};
use proptest::prelude::*;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use seagrasp_geometry::{Point3, Pose, Vector3};
use seagrasp_ranging::{
    predict_box, seagrasp_estimate, BoxPx, ObjectParams, RangeEstimator, Sample, SeagraspConfig,
    SeagraspEstimator,
};
use std::f64::consts::FRAC_PI_2;

#[test]
fn hand_computed_pair() {
    // The paper test's hand-computed pair (W = 0.2 m, H = 0.1 m, depths 1.0 → 0.8 m, object
    // off-centre by (16, −20) mm): two exact boxes determine all five unknowns.
    let cam = camera(500.0, 400.0);
    let (cx, cy) = (cam.intrinsics.cx_px, cam.intrinsics.cy_px);
    let samples = vec![
        Sample::new(
            0.0,
            pose([0.0, 0.0, 0.3], [0.0, 0.0, FRAC_PI_2]),
            BoxPx::new(cx + 8.0, cy - 8.0, 100.0, 40.0),
        ),
        Sample::new(
            1.0,
            pose([0.0, 0.2, 0.3], [0.0, 0.0, FRAC_PI_2]),
            BoxPx::new(cx + 10.0, cy - 10.0, 125.0, 50.0),
        ),
    ];
    let e = seagrasp_estimate(&cam, &SeagraspConfig::default(), &samples).unwrap();
    assert!((e.width_m.value - 0.2).abs() < 1e-12);
    assert!((e.height_m.value - 0.1).abs() < 1e-12);
    assert!((e.distance_m.value - 0.8).abs() < 1e-12);
    assert!((e.position_base_m - Point3::new(-0.016, 1.0, 0.28)).norm() < 1e-12);
    assert!((e.position_camera_m - Vector3::new(0.8, 0.016, -0.02)).norm() < 1e-12);
    assert_eq!(e.n_inliers, 2);
    assert!(e.rms_residual_px < 1e-9);
    assert!(e.converged);
    // The distance from the first pose is 1.0 m.
    assert!((e.distance_for_pose(&samples[0].base_from_camera).value - 1.0).abs() < 1e-12);
}

#[test]
fn predict_box_matches_the_corner_projection() {
    let cam = camera(508.0, 495.0);
    let p = pose([0.1, -0.2, 0.3], [0.4, -0.3, 1.2]);
    let object = ObjectParams {
        center_base_m: p * Point3::new(0.8, -0.1, 0.07),
        width_m: 0.25,
        height_m: 0.12,
    };
    let a = predict_box(&cam, &p, &object).unwrap();
    let b = billboard_box(&cam, &p, &object.center_base_m, 0.25, 0.12);
    // By hand: u = cx + 508·(−0.1)/0.8, w = 508·0.25/0.8 = 158.75, h = 495·0.12/0.8 = 74.25.
    assert!((a.u_px - (cam.intrinsics.cx_px - 63.5)).abs() < 1e-9);
    assert!((a.w_px - 158.75).abs() < 1e-9 && (a.h_px - 74.25).abs() < 1e-9);
    for (x, y) in [
        (a.u_px, b.u_px),
        (a.v_px, b.v_px),
        (a.w_px, b.w_px),
        (a.h_px, b.h_px),
    ] {
        assert!((x - y).abs() < 1e-9);
    }
}

#[test]
fn lateral_motion_only_triangulates() {
    // The camera slides sideways, perpendicular to the line to the object, while turning
    // towards it: the depth hardly changes (symmetric views give identical boxes), but the rays
    // converge and the fit is exact.
    let cam = camera(508.0, 508.0);
    let object = Point3::new(0.7, 0.0, 0.0);
    let poses: Vec<Pose> = [-0.15f64, -0.05, 0.05, 0.15]
        .iter()
        .map(|&y| {
            let yaw = (-y).atan2(0.7);
            pose([0.0, y, 0.0], [0.0, 0.0, yaw])
        })
        .collect();
    let samples = samples_for(&cam, &poses, &object, 0.2, 0.1);
    let e = seagrasp_estimate(&cam, &SeagraspConfig::default(), &samples).unwrap();
    assert!(rel(e.width_m.value, 0.2) < 1e-9);
    assert!(rel(e.height_m.value, 0.1) < 1e-9);
    assert!(rel(e.distance_m.value, common::depth(&poses[3], &object)) < 1e-9);
    assert!((e.position_base_m - object).norm() < 1e-9);
}

fn noisy_scene(n: usize, seed: u64) -> (seagrasp_geometry::CameraModel, Vec<Sample>, Point3) {
    let cam = camera(508.0, 508.0);
    let object = Point3::new(0.9, 0.2, -0.3);
    let poses = common::approach_poses(&object, 1.2, [0.06, -0.05], 0.03, n - 1);
    let mut samples = samples_for(&cam, &poses, &object, 0.25, 0.1);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    common::add_noise(&mut samples, 1.0, &mut rng);
    (cam, samples, object)
}

#[test]
fn incremental_equals_batch_and_is_deterministic() {
    // 20 samples = 190 pairs > 128 hypotheses: the pairs are drawn with the seed.
    let (cam, samples, object) = noisy_scene(20, 3);
    let cfg = SeagraspConfig::default();
    let mut est = SeagraspEstimator::new(&cam, cfg).unwrap();
    for (k, s) in samples.iter().enumerate() {
        est.push(*s).unwrap();
        let batch = seagrasp_estimate(&cam, &cfg, &samples[..=k]);
        assert_eq!(est.estimate(), batch, "prefix {k}");
        if k >= 1 {
            assert_eq!(
                est.object_estimate().unwrap().distance_m,
                batch.unwrap().distance_m.value
            );
        }
    }
    let a = seagrasp_estimate(&cam, &cfg, &samples).unwrap();
    let b = seagrasp_estimate(&cam, &cfg, &samples).unwrap();
    assert_eq!(a, b);
    let other = SeagraspConfig { seed: 99, ..cfg };
    let c = seagrasp_estimate(&cam, &other, &samples).unwrap();
    // Another seed picks other hypotheses but converges to the same optimum.
    assert!((a.position_base_m - c.position_base_m).norm() < 1e-9);
    assert!((a.position_base_m - object).norm() < 5.0 * a.position_base_std_m.norm());
    assert_eq!(a.n_inliers, 20);
    assert!(a.inliers.iter().all(|&b| b));
    // The residual RMS matches the 1 px noise (56 dof out of 80 residuals: ≈ 0.84·σ).
    assert!(
        a.rms_residual_px > 0.6 && a.rms_residual_px < 1.1,
        "{}",
        a.rms_residual_px
    );
    let json = serde_json::to_string(&a).unwrap();
    assert!(json.contains("\"distance_m\""));
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(96))]

    /// Exact boxes of a face-on object from random camera poses (any orientation, lateral and
    /// axial offsets, rotations between samples) give the exact size, distance and position.
    #[test]
    fn exact_boxes_general_poses(
        centre in prop::array::uniform3(-1.0f64..1.0),
        width in 0.03f64..0.5,
        height in 0.03f64..0.5,
        views in prop::collection::vec(
            (prop::array::uniform3(-3.0f64..3.0), 0.3f64..2.0, prop::array::uniform2(-0.3f64..0.3)),
            2..10,
        ),
        fx in 300.0f64..900.0,
        aspect in 0.9f64..1.1,
    ) {
        let cam = camera(fx, fx * aspect);
        let object = Point3::new(centre[0], centre[1], centre[2]);
        let poses: Vec<Pose> = views
            .iter()
            .map(|(rv, x, yz)| {
                let rot = common::rotation_from(*rv);
                let q = Vector3::new(*x, yz[0] * x, yz[1] * x);
                Pose::from_parts((object.coords - rot * q).into(), rot)
            })
            .collect();
        let baseline = poses.iter().map(|p| (p.translation.vector - poses[0].translation.vector).norm()).fold(0.0, f64::max);
        prop_assume!(baseline > 0.01);
        let samples = samples_for(&cam, &poses, &object, width, height);
        let e = seagrasp_estimate(&cam, &SeagraspConfig::default(), &samples).unwrap();
        let last = poses.last().unwrap();
        prop_assert!(rel(e.width_m.value, width) < 1e-9, "W {} vs {}", e.width_m.value, width);
        prop_assert!(rel(e.height_m.value, height) < 1e-9, "H {} vs {}", e.height_m.value, height);
        prop_assert!(rel(e.distance_m.value, common::depth(last, &object)) < 1e-9);
        prop_assert!((e.position_base_m - object).norm() < 1e-9);
        prop_assert_eq!(e.n_inliers, poses.len());
    }

    /// The paper's own setting (pure axial motion, object centred): exact as well.
    #[test]
    fn exact_boxes_pure_axial_centred(
        rotvec in prop::array::uniform3(-3.0f64..3.0),
        origin in prop::array::uniform3(-1.0f64..1.0),
        start_depth in 0.8f64..2.0,
        width in 0.03f64..0.5,
        height in 0.03f64..0.5,
        steps in prop::collection::vec(0.01f64..0.08, 1..8),
        fx in 300.0f64..900.0,
    ) {
        let cam = camera(fx, fx);
        let rot = common::rotation_from(rotvec);
        let p0 = Vector3::new(origin[0], origin[1], origin[2]);
        let axis = rot * Vector3::x();
        let object = Point3::from(p0 + axis * start_depth);
        let mut s = 0.0;
        let mut poses = vec![Pose::from_parts(p0.into(), rot)];
        for len in &steps {
            s += len;
            poses.push(Pose::from_parts((p0 + axis * s).into(), rot));
        }
        // Well-posed only if the boxes grow measurably: a 1 cm step at 1.7 m changes a 5 px box
        // by 0.03 px, where the fit's stopping tolerance, not the model, limits the accuracy.
        prop_assume!(s / start_depth >= 0.02);
        let samples = samples_for(&cam, &poses, &object, width, height);
        let e = seagrasp_estimate(&cam, &SeagraspConfig::default(), &samples).unwrap();
        let last = poses.last().unwrap();
        prop_assert!(rel(e.width_m.value, width) < 1e-9);
        prop_assert!(rel(e.height_m.value, height) < 1e-9);
        prop_assert!(rel(e.distance_m.value, common::depth(last, &object)) < 1e-9);
        prop_assert!((e.position_base_m - object).norm() < 1e-9);
    }
}
