//! The point-cloud steps on synthetic data with known answers.
#![allow(clippy::unwrap_used, clippy::print_stdout)]

mod common;

use nalgebra::{Isometry3, Point3, Vector3};
use proptest::prelude::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use seagrasp_cloud::*;

#[test]
fn voxel_downsample_keeps_one_centroid_per_voxel() {
    // A 10 × 10 × 10 grid at 1 cm; 2 cm leaves hold 2 × 2 × 2 points each.
    let pts: Vec<Point3<f64>> = (0..1000)
        .map(|i| {
            Point3::new(
                f64::from(i % 10),
                f64::from(i / 10 % 10),
                f64::from(i / 100),
            ) * 0.01
                + Vector3::repeat(0.005)
        })
        .collect();
    let out = voxel_downsample(&pts, 0.02).unwrap();
    assert_eq!(out.len(), 125);
    assert!((out[0] - Point3::new(0.01, 0.01, 0.01)).norm() < 1e-12);
    assert_eq!(voxel_downsample(&pts, 1.0).unwrap().len(), 1);
    assert!(voxel_downsample(&pts, 0.0).is_err());
    assert!(voxel_downsample(&[Point3::new(f64::NAN, 0.0, 0.0)], 0.1).is_err());
    assert!(voxel_downsample(&[], 0.1).unwrap().is_empty());
}

#[test]
fn normals_of_a_sphere_point_radially_towards_the_viewpoint() {
    // A Fibonacci sphere: evenly spread points, so every neighbourhood is balanced.
    let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
    let pts: Vec<Point3<f64>> = (0..2000)
        .map(|i| {
            let z = 1.0 - 2.0 * (f64::from(i) + 0.5) / 2000.0;
            let (r, phi) = ((1.0 - z * z).sqrt(), golden * f64::from(i));
            Point3::new(r * phi.cos(), r * phi.sin(), z) * 0.3
        })
        .collect();
    // Viewpoint at the centre: normals point inwards; far outside above: the top half outwards.
    for (neigh, tol) in [
        (Neighbourhood::K(12), 0.05),
        (Neighbourhood::Radius(0.05), 0.05),
    ] {
        let n = estimate_normals(&pts, neigh, &Point3::origin()).unwrap();
        for (p, n) in pts.iter().zip(&n) {
            let n = n.unwrap();
            assert!((n + p.coords.normalize()).norm() < tol, "{n:?} at {p:?}");
        }
    }
    assert!(estimate_normals(&pts[..2], Neighbourhood::K(5), &Point3::origin()).is_err());
    assert!(estimate_normals(&pts, Neighbourhood::K(2), &Point3::origin()).is_err());
    // A line has no normal.
    let line: Vec<Point3<f64>> = (0..10)
        .map(|i| Point3::new(f64::from(i), 0.0, 0.0))
        .collect();
    assert!(
        estimate_normals(&line, Neighbourhood::K(4), &Point3::origin())
            .unwrap()
            .iter()
            .all(Option::is_none)
    );
}

/// A 4 m × 4 m floor at z = 0 (1 mm noise) and the amphora lying on it.
fn floor_and_amphora(seed: u64) -> (Vec<Point3<f64>>, usize, Isometry3<f64>) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut pts: Vec<Point3<f64>> = (0..6000)
        .map(|_| {
            Point3::new(
                rng.random_range(-2.0..2.0),
                rng.random_range(-2.0..2.0),
                rng.random_range(-0.001..0.001),
            )
        })
        .collect();
    let floor = pts.len();
    let truth = common::lying(0.3, -0.2, 1.0, 0.0);
    let obj = common::scan(&truth, &Point3::new(0.0, 0.0, 2.0), 0.01, 0.001, seed);
    pts.extend(obj.iter().filter(|p| p.z > 0.012));
    (pts, floor, truth)
}

#[test]
fn the_floor_plane_is_removed_and_the_amphora_kept() {
    let (pts, floor, _) = floor_and_amphora(4);
    for config in [
        PlaneConfig::default(),
        PlaneConfig::horizontal(10f64.to_radians()),
    ] {
        let (rest, seg) = remove_plane(&pts, &config).unwrap();
        assert!(seg.plane.normal.z.abs() > 0.9999, "{:?}", seg.plane);
        assert!(seg.plane.offset_m.abs() < 1e-3);
        assert!(seg.inliers[..floor].iter().all(|&k| k));
        assert_eq!(rest.len(), pts.len() - floor);
        assert!(seg.rms_m < 1e-3);
    }
    // A tilted hint finds no floor: the only planes are out of its cone.
    let tilted = PlaneConfig {
        normal_hint: Some((Vector3::x(), 0.1)),
        ..PlaneConfig::default()
    };
    let r = segment_plane(&pts, &tilted);
    assert!(r.map_or(true, |s| s.inlier_count < floor / 2));
    assert!(segment_plane(&pts[..2], &PlaneConfig::default()).is_err());
}

/// Blobs of `n` points of radius 5 cm at 1 m spacing.
fn blobs(sizes: &[usize], seed: u64) -> Vec<Point3<f64>> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    sizes
        .iter()
        .enumerate()
        .flat_map(|(k, &n)| {
            let c = Vector3::new(k as f64, (k % 2) as f64, 0.0);
            (0..n)
                .map(|_| Point3::from(c + Vector3::from_fn(|_, _| rng.random_range(-0.05..0.05))))
                .collect::<Vec<_>>()
        })
        .collect()
}

#[test]
fn clusters_are_the_separated_blobs_largest_first() {
    let pts = blobs(&[300, 500, 40, 200], 2);
    let c = euclidean_clusters(&pts, 0.05, 50, 10_000).unwrap();
    assert_eq!(
        c.iter().map(Vec::len).collect::<Vec<_>>(),
        vec![500, 300, 200]
    );
    assert_eq!(c[0][0], 300);
    assert_eq!(euclidean_clusters(&pts, 0.05, 1, 400).unwrap().len(), 3);
    assert!(euclidean_clusters(&[], 0.05, 1, 10).unwrap().is_empty());
    assert!(euclidean_clusters(&pts, 0.0, 1, 10).is_err());
    assert!(euclidean_clusters(&pts, 0.1, 10, 1).is_err());
}

#[test]
fn self_filter_removes_the_points_on_the_arm() {
    let link = Capsule {
        a: Point3::new(0.0, 0.0, 0.0),
        b: Point3::new(1.0, 0.0, 0.0),
        radius_m: 0.05,
    };
    let pts = [
        Point3::new(0.5, 0.0, 0.04), // inside
        Point3::new(1.05, 0.0, 0.0), // in the end cap
        Point3::new(0.5, 0.0, 0.07), // in the padding
        Point3::new(0.5, 0.0, 0.09), // outside
        Point3::new(1.2, 0.0, 0.0),  // past the end
    ];
    assert_eq!(
        self_filter(&pts, &[link], 0.03).unwrap(),
        vec![false, false, false, true, true]
    );
    assert_eq!(self_filter(&pts, &[], 0.03).unwrap(), vec![true; 5]);
    assert!(self_filter(&pts, &[link], -0.1).is_err());
}

#[test]
fn model_sampling_is_uniform_over_area_with_outward_normals() {
    let (v, t) = common::amphora_mesh();
    let m = ModelCloud::from_mesh(&v, &t, 0.005, 1).unwrap();
    // Area of a 0.7 m amphora ≈ 0.5 m²: ~20,000 points; normals point away from the axis on
    // the body.
    assert!(
        (15_000..30_000).contains(&m.points().len()),
        "{}",
        m.points().len()
    );
    let body = m
        .points()
        .iter()
        .zip(m.normals())
        .filter(|(p, _)| p.x > 0.2 && p.x < 0.42 && p.y.hypot(p.z) > 0.1);
    for (p, n) in body {
        assert!(n.dot(&Vector3::new(0.0, p.y, p.z).normalize()) > 0.8);
    }
    assert!(ModelCloud::from_mesh(&v, &[[0, 1, 99_999_999]], 0.01, 1).is_err());
    assert!(ModelCloud::from_mesh(&v, &t, 0.0, 1).is_err());
}

#[test]
fn the_pipeline_from_a_floor_scan_to_a_grasp() {
    let (pts, _, truth) = floor_and_amphora(9);
    let (rest, seg) = remove_plane(&pts, &PlaneConfig::horizontal(10f64.to_radians())).unwrap();
    let clusters = euclidean_clusters(&rest, 0.03, 100, 100_000).unwrap();
    assert_eq!(clusters.len(), 1);
    let cluster: Vec<Point3<f64>> = clusters[0].iter().map(|&i| rest[i]).collect();
    let model = common::model(0.004);
    let config = IcpConfig {
        floor: Some(seg.plane),
        ..IcpConfig::default()
    };
    let r = register(&model, &cluster, None, &config).unwrap();
    let (dt, dr) = common::pose_error(&r.pose, &truth);
    assert!(dt < 0.003 && dr < 1f64.to_radians(), "{dt} m {dr} rad");
    // Grasp the neck from above; the pre-grasp is 20 cm back up along the approach.
    let frames = grasp::neck_grasp_frames(0.61, 12);
    let g = choose_grasp(&r.pose, &frames, &GraspConstraints::default(), |_| true).unwrap();
    assert!(g.tilt_rad < 16f64.to_radians(), "{}", g.tilt_rad);
    let neck = truth * Point3::new(0.61, 0.0, 0.0);
    assert!((g.pose.translation.vector - neck.coords).norm() < 0.005);
    let pre = pre_grasp(&g.pose, grasp::PRE_GRASP_BACK_OFF_M);
    let back = pre.translation.vector - g.pose.translation.vector;
    assert!((back.norm() - 0.2).abs() < 1e-12);
    assert!(back.z > 0.19, "{back:?}");
    // Nothing reachable is an error.
    assert!(choose_grasp(&r.pose, &frames, &GraspConstraints::default(), |_| false).is_err());
}

#[test]
fn the_tracker_fuses_scans_and_gates_a_wrong_one() {
    let model = common::model(0.004);
    let truth = common::lying(0.0, 0.5, -0.7, 0.2);
    // No process noise: each scan's information adds up, so the covariance only shrinks.
    let mut tracker = PoseTracker::new(TrackerConfig {
        process_noise: Matrix6::zeros(),
        ..TrackerConfig::default()
    });
    let mut traces = Vec::new();
    for seed in 0..4 {
        let view = Point3::new(0.3 * f64::from(seed) - 0.5, 0.2, 2.0);
        let scene = common::scan(&truth, &view, 0.0105, 0.001, 300 + seed as u64);
        let u = tracker.update(&model, &scene).unwrap();
        assert!(u.accepted, "scan {seed}: {u:?}");
        traces.push(tracker.estimate().unwrap().1.trace());
    }
    println!("covariance trace over scans: {traces:?}");
    assert!(traces.windows(2).all(|w| w[1] < w[0]));
    let (pose, _) = tracker.estimate().unwrap();
    let (dt, dr) = common::pose_error(&pose, &truth);
    assert!(dt < 0.002 && dr < 0.5f64.to_radians());
    // A registration 10 cm off with a small covariance is gated out.
    let mut bad = register(
        &model,
        &common::scan(&truth, &Point3::new(0.0, 0.0, 2.0), 0.0105, 0.001, 9),
        Some(truth),
        &IcpConfig::default(),
    )
    .unwrap();
    bad.pose *= Isometry3::translation(0.1, 0.0, 0.0);
    let u = tracker.fuse(bad);
    assert!(!u.accepted && u.mahalanobis2 > 22.46);
    assert_eq!(tracker.estimate().unwrap().0, pose);
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 16, ..ProptestConfig::default() })]
    /// Clusters do not depend on where the scene is or how it is turned.
    #[test]
    fn clusters_are_transform_invariant(
        t in prop::array::uniform3(-100.0f64..100.0),
        w in prop::array::uniform3(-3.0f64..3.0),
        seed in 0u64..1000,
    ) {
        let pts = blobs(&[120, 80, 60], seed);
        let g = Isometry3::new(Vector3::from(t), Vector3::from(w));
        let moved: Vec<Point3<f64>> = pts.iter().map(|p| g * p).collect();
        let a = euclidean_clusters(&pts, 0.04, 10, 1000).unwrap();
        let b = euclidean_clusters(&moved, 0.04, 10, 1000).unwrap();
        prop_assert_eq!(a, b);
    }
}
