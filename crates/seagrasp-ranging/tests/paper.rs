//! Paper 1's estimator (§IV): hand-computed numbers, Eqs. (10)–(13) against a projection,
//! incremental = batch, and exactness on exact boxes (proptest).
#![allow(clippy::unwrap_used, clippy::print_stdout)] // tests, benches and examples may

mod common;

use common::{billboard_box, camera, pose, rel, samples_for};
use proptest::prelude::*;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use seagrasp_geometry::{Point3, Pose, Vector3};
use seagrasp_ranging::{
    paper_estimate, paper_estimate_for_sample, BoxPx, PaperConfig, PaperEstimator, RangeEstimator,
    Sample,
};
use std::f64::consts::FRAC_PI_2;

/// W = 0.2 m, H = 0.1 m, fx = 500, fy = 400; the camera looks along base +y (yaw 90°) and moves
/// from depth 1.0 m to 0.8 m. The object is off-centre by 16 mm along camera y and −20 mm along
/// camera z. By hand: u − cx = 500·0.016/1.0 = 8 then 500·0.016/0.8 = 10; v − cy = 400·(−0.02)/1.0
/// = −8 then −10; w = 500·0.2/1.0 = 100 then 125; h = 400·0.1/1.0 = 40 then 50.
fn hand_pair() -> (seagrasp_geometry::CameraModel, Vec<Sample>) {
    let cam = camera(500.0, 400.0);
    let (cx, cy) = (cam.intrinsics.cx_px, cam.intrinsics.cy_px);
    let yaw = pose([0.0, 0.0, 0.3], [0.0, 0.0, FRAC_PI_2]);
    let p2 = pose([0.0, 0.2, 0.3], [0.0, 0.0, FRAC_PI_2]);
    let samples = vec![
        Sample::new(0.0, yaw, BoxPx::new(cx + 8.0, cy - 8.0, 100.0, 40.0)),
        Sample::new(1.0, p2, BoxPx::new(cx + 10.0, cy - 10.0, 125.0, 50.0)),
    ];
    (cam, samples)
}

#[test]
fn hand_computed_pair_eq4_eq5_eq9() {
    let (cam, samples) = hand_pair();
    let e = paper_estimate(&cam, &PaperConfig::default(), &samples).unwrap();
    // Eq. (4): 125·100·(−0.2) / (500·(100 − 125)) = 0.2; Eq. (5): 50·40·(−0.2)/(400·(40 − 50)) = 0.1.
    assert!((e.width_m - 0.2).abs() < 1e-14, "{}", e.width_m);
    assert!((e.height_m - 0.1).abs() < 1e-14, "{}", e.height_m);
    // Eq. (9): (0.2·500/125 + 0.1·400/50)/2 = 0.8.
    assert!((e.distance_m - 0.8).abs() < 1e-14);
    // Eqs. (10)–(11), pinhole form: y = 0.8·10/500 = 0.016, z = 0.8·(−10)/400 = −0.02.
    assert!((e.position_camera_m - Vector3::new(0.8, 0.016, -0.02)).norm() < 1e-14);
    // Camera y = base −x, camera x = base +y: (0, 0.2, 0.3) + (−0.016, 0.8, −0.02).
    assert!((e.position_base_m - Point3::new(-0.016, 1.0, 0.28)).norm() < 1e-14);
    assert_eq!(
        (e.pairs_used, e.pairs_total, e.n_samples, e.sample_index),
        (1, 1, 2, 1)
    );

    // From the first sample: distance 1.0 m, the same base point.
    let e0 = paper_estimate_for_sample(&cam, &PaperConfig::default(), &samples, 0).unwrap();
    assert!((e0.distance_m - 1.0).abs() < 1e-14);
    assert!((e0.position_camera_m - Vector3::new(1.0, 0.016, -0.02)).norm() < 1e-14);
    assert!((e0.position_base_m - Point3::new(-0.016, 1.0, 0.28)).norm() < 1e-14);
}

#[test]
fn hand_numbers_match_the_independent_projection() {
    // The helper that projects rectangle corners through the geometry crate reproduces the
    // hand-computed boxes (guards the convention used by every other test).
    let (cam, samples) = hand_pair();
    let object = Point3::new(-0.016, 1.0, 0.28);
    for s in &samples {
        let b = billboard_box(&cam, &s.base_from_camera, &object, 0.2, 0.1);
        for (got, want) in [
            (b.u_px, s.box_px.u_px),
            (b.v_px, s.box_px.v_px),
            (b.w_px, s.box_px.w_px),
            (b.h_px, s.box_px.h_px),
        ] {
            assert!((got - want).abs() < 1e-9, "{got} vs {want}");
        }
    }
}

#[test]
fn hand_computed_three_sample_mean_eq6_to_eq9() {
    // Camera along base +x at s = 0, 0.2, 0.5 m, boxes centred; widths 100, 125, 160 px are
    // deliberately inconsistent so that the pairs disagree:
    //   Ŵ01 = 100·125·(−0.2)/(500·(−25)) = 1/5, Ŵ02 = 100·160·(−0.5)/(500·(−60)) = 4/15,
    //   Ŵ12 = 125·160·(−0.3)/(500·(−35)) = 12/35, mean = (21 + 28 + 36)/105/3 = 17/63.
    // Heights 40, 50, 80 px with fy = 400 are consistent with H = 0.1 m: every Ĥ_ij = 0.1.
    // Eq. (9) at the last sample: (17/63·500/160 + 0.1·400/80)/2 = 677/1008.
    let cam = camera(500.0, 400.0);
    let (cx, cy) = (cam.intrinsics.cx_px, cam.intrinsics.cy_px);
    let samples: Vec<Sample> = [(0.0, 100.0, 40.0), (0.2, 125.0, 50.0), (0.5, 160.0, 80.0)]
        .iter()
        .enumerate()
        .map(|(k, &(s, w, h))| {
            Sample::new(
                k as f64,
                pose([s, 0.0, 0.0], [0.0, 0.0, 0.0]),
                BoxPx::new(cx, cy, w, h),
            )
        })
        .collect();
    let e = paper_estimate(&cam, &PaperConfig::default(), &samples).unwrap();
    assert!((e.width_m - 17.0 / 63.0).abs() < 1e-14, "{}", e.width_m);
    assert!((e.height_m - 0.1).abs() < 1e-14);
    assert!(
        (e.distance_m - 677.0 / 1008.0).abs() < 1e-14,
        "{}",
        e.distance_m
    );
    assert_eq!((e.pairs_used, e.pairs_total), (3, 3));
    assert!((e.position_base_m - Point3::new(0.5 + 677.0 / 1008.0, 0.0, 0.0)).norm() < 1e-14);
}

#[test]
fn delta_x_is_taken_along_the_earlier_samples_axis() {
    // Sample 0 looks along base +x; sample 1 is 0.2 m ahead and 0.1 m to the side, turned by
    // 0.3 rad. Δx_01 = −(p_1 − p_0)·a_0 = −0.2 m, so Eq. (4) gives 100·125·(−0.2)/(500·(−25))
    // = 0.2 m. (Along a_1 it would be −(0.2·cos 0.3 + 0.1·sin 0.3) = −0.2206 m.)
    let cam = camera(500.0, 500.0);
    let (cx, cy) = (cam.intrinsics.cx_px, cam.intrinsics.cy_px);
    let samples = [
        Sample::new(
            0.0,
            pose([0.0, 0.0, 0.0], [0.0, 0.0, 0.0]),
            BoxPx::new(cx, cy, 100.0, 50.0),
        ),
        Sample::new(
            1.0,
            pose([0.2, 0.1, 0.0], [0.0, 0.0, 0.3]),
            BoxPx::new(cx, cy, 125.0, 62.5),
        ),
    ];
    let e = paper_estimate(&cam, &PaperConfig::default(), &samples).unwrap();
    assert!((e.width_m - 0.2).abs() < 1e-14, "{}", e.width_m);
    assert!((e.height_m - 0.1).abs() < 1e-14, "{}", e.height_m);
}

#[test]
fn lateral_offsets_match_a_projection() {
    // Eqs. (10)–(13) in their pinhole form invert the projection: an off-centre object seen
    // from two axial positions is put back where it was, in base coordinates.
    let cam = camera(508.0, 503.0);
    let start = pose([-0.3, 0.1, 0.4], [0.3, -0.2, 0.9]);
    let object = start * Point3::new(0.7, 0.12, -0.08);
    let axis = start.rotation * Vector3::x();
    let poses: Vec<Pose> = [0.0, 0.07, 0.15]
        .iter()
        .map(|s| {
            Pose::from_parts(
                (start.translation.vector + axis * *s).into(),
                start.rotation,
            )
        })
        .collect();
    let samples = samples_for(&cam, &poses, &object, 0.18, 0.07);
    // The object really is off-centre in the last image (by > 40 px).
    let last = samples[2].box_px;
    assert!(
        (last.u_px - cam.intrinsics.cx_px).abs() + (last.v_px - cam.intrinsics.cy_px).abs() > 40.0
    );
    for (k, pose_k) in poses.iter().enumerate() {
        let e = paper_estimate_for_sample(&cam, &PaperConfig::default(), &samples, k).unwrap();
        assert!(
            (e.position_base_m - object).norm() < 1e-12,
            "{k}: {:?}",
            e.position_base_m
        );
        let q = pose_k.inverse_transform_point(&object);
        assert!((e.position_camera_m - q.coords).norm() < 1e-12);
    }
}

fn noisy_approach() -> (seagrasp_geometry::CameraModel, Vec<Sample>) {
    let cam = camera(508.0, 508.0);
    let object = Point3::new(0.9, 0.2, -0.3);
    let poses = common::approach_poses(&object, 0.9, [0.05, -0.04], 0.08, 7);
    let mut samples = samples_for(&cam, &poses, &object, 0.25, 0.1);
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    common::add_noise(&mut samples, 1.0, &mut rng);
    (cam, samples)
}

#[test]
fn incremental_equals_batch_on_every_prefix() {
    let (cam, samples) = noisy_approach();
    let cfg = PaperConfig::default();
    let mut est = PaperEstimator::new(&cam, cfg).unwrap();
    for (k, s) in samples.iter().enumerate() {
        est.push(*s).unwrap();
        assert_eq!(est.len(), k + 1);
        let prefix = &samples[..=k];
        match (est.estimate(), paper_estimate(&cam, &cfg, prefix)) {
            (Ok(a), Ok(b)) => {
                assert!(k >= 1);
                for (x, y) in [
                    (a.width_m, b.width_m),
                    (a.height_m, b.height_m),
                    (a.distance_m, b.distance_m),
                ] {
                    assert!(rel(x, y) < 1e-12, "prefix {k}: {x} vs {y}");
                }
                assert!((a.position_base_m - b.position_base_m).norm() < 1e-12);
                assert_eq!(a.pairs_used, b.pairs_used);
                assert_eq!(a.pairs_total, (k + 1) * k / 2);
                for i in 0..=k {
                    let ai = est.estimate_for_sample(i).unwrap();
                    let bi = paper_estimate_for_sample(&cam, &cfg, prefix, i).unwrap();
                    assert!(rel(ai.distance_m, bi.distance_m) < 1e-12);
                }
                let o = est.object_estimate().unwrap();
                assert_eq!(o.distance_m, a.distance_m);
            }
            (Err(a), Err(b)) => {
                assert_eq!(k, 0);
                assert_eq!(a, b);
            }
            (a, b) => panic!("prefix {k}: incremental {a:?} vs batch {b:?}"),
        }
    }
    est.clear();
    assert!(est.is_empty());
    assert!(est.estimate().is_err());
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(96))]

    /// Exact boxes of a face-on object from a camera that keeps its orientation and moves along
    /// its optical axis: Eqs. (4)–(13) recover size, distance and position exactly.
    #[test]
    fn exact_boxes_pure_axial_motion(
        rotvec in prop::array::uniform3(-3.0f64..3.0),
        origin in prop::array::uniform3(-1.0f64..1.0),
        start_depth in 0.8f64..2.0,
        offset in prop::array::uniform2(-0.15f64..0.15),
        width in 0.03f64..0.5,
        height in 0.03f64..0.5,
        steps in prop::collection::vec((0.01f64..0.08, any::<bool>()), 1..8),
        fx in 300.0f64..900.0,
        aspect in 0.9f64..1.1,
    ) {
        let cam = camera(fx, fx * aspect);
        let rot = common::rotation_from(rotvec);
        let p0 = Vector3::new(origin[0], origin[1], origin[2]);
        let axis = rot * Vector3::x();
        let object = Point3::from(p0 + rot * Vector3::new(start_depth, offset[0] * start_depth, offset[1] * start_depth));
        let mut s = 0.0;
        let mut poses = vec![Pose::from_parts(p0.into(), rot)];
        for (len, forward) in &steps {
            s += if *forward { *len } else { -*len };
            poses.push(Pose::from_parts((p0 + axis * s).into(), rot));
        }
        let samples = samples_for(&cam, &poses, &object, width, height);
        let e = paper_estimate(&cam, &PaperConfig::default(), &samples);
        // A walk that returns to its start has pairs without motion; if every pair is like
        // that the estimator must say so.
        let Ok(e) = e else {
            prop_assert!(poses.iter().all(|p| (p.translation.vector - p0).norm() < 1e-3));
            return Ok(());
        };
        let last = poses.last().unwrap();
        prop_assert!(rel(e.width_m, width) < 1e-9, "W {} vs {}", e.width_m, width);
        prop_assert!(rel(e.height_m, height) < 1e-9, "H {} vs {}", e.height_m, height);
        prop_assert!(rel(e.distance_m, common::depth(last, &object)) < 1e-9);
        prop_assert!((e.position_base_m - object).norm() < 1e-9);
    }
}
