//! Every degenerate input gives its typed error (never a NaN), for both estimators, the bound
//! and the helpers.
#![allow(clippy::unwrap_used, clippy::print_stdout)] // tests, benches and examples may

mod common;

use common::{camera, pose, samples_for};
use nalgebra::{Quaternion, Translation3, Unit};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use seagrasp_geometry::{BrownConrady, CameraModel, Point3, Pose};
use seagrasp_ranging::{
    cramer_rao_bound, paper_estimate, paper_estimate_for_sample, predict_box, seagrasp_estimate,
    undistort_box, BoxCheck, BoxPx, NoiseModel, ObjectParams, PaperConfig, PaperEstimator,
    RangingError, Sample, SeagraspConfig, SeagraspEstimator,
};

fn cam() -> CameraModel {
    camera(500.0, 500.0)
}

fn at(t: f64, x: f64, y: f64, w: f64, h: f64) -> Sample {
    let c = cam();
    Sample::new(
        t,
        pose([x, y, 0.0], [0.0, 0.0, 0.0]),
        BoxPx::new(c.intrinsics.cx_px, c.intrinsics.cy_px, w, h),
    )
}

fn paper(samples: &[Sample]) -> Result<seagrasp_ranging::PaperEstimate, RangingError> {
    paper_estimate(&cam(), &PaperConfig::default(), samples)
}

fn ours(samples: &[Sample]) -> Result<seagrasp_ranging::SeagraspEstimate, RangingError> {
    seagrasp_estimate(&cam(), &SeagraspConfig::default(), samples)
}

#[test]
fn too_few_samples() {
    let one = [at(0.0, 0.0, 0.0, 100.0, 50.0)];
    for s in [&one[..0], &one[..]] {
        let want = RangingError::TooFewSamples {
            got: s.len(),
            required: 2,
        };
        assert_eq!(paper(s).unwrap_err(), want);
        assert_eq!(ours(s).unwrap_err(), want);
    }
    let mut p = PaperEstimator::new(&cam(), PaperConfig::default()).unwrap();
    let mut g = SeagraspEstimator::new(&cam(), SeagraspConfig::default()).unwrap();
    assert!(matches!(
        p.estimate(),
        Err(RangingError::TooFewSamples { got: 0, .. })
    ));
    assert!(matches!(
        g.estimate(),
        Err(RangingError::TooFewSamples { got: 0, .. })
    ));
    p.push(one[0]).unwrap();
    g.push(one[0]).unwrap();
    assert!(matches!(
        p.estimate(),
        Err(RangingError::TooFewSamples { got: 1, .. })
    ));
    assert!(matches!(
        g.estimate(),
        Err(RangingError::TooFewSamples { got: 1, .. })
    ));
}

#[test]
fn no_distinct_positions() {
    // Same position, the camera only turns (the boxes change): no metric scale.
    let c = cam();
    let b = |w| BoxPx::new(c.intrinsics.cx_px + 20.0, c.intrinsics.cy_px, w, 40.0);
    let samples = [
        Sample::new(0.0, pose([0.1, 0.2, 0.3], [0.0, 0.0, 0.0]), b(100.0)),
        Sample::new(1.0, pose([0.1, 0.2, 0.3], [0.0, 0.1, 0.2]), b(110.0)),
        Sample::new(2.0, pose([0.1, 0.2, 0.3], [0.1, 0.0, -0.2]), b(120.0)),
    ];
    assert!(matches!(
        paper(&samples),
        Err(RangingError::NoDistinctPositions { max_baseline_m, threshold_m })
            if max_baseline_m < 1e-15 && threshold_m == 1e-3
    ));
    assert!(matches!(
        ours(&samples),
        Err(RangingError::NoDistinctPositions { .. })
    ));
}

#[test]
fn no_axial_motion_for_the_paper() {
    // Sideways motion with a fixed orientation: Δx_ij = 0 for every pair.
    let samples = [
        at(0.0, 0.0, 0.0, 100.0, 50.0),
        at(1.0, 0.0, 0.1, 110.0, 55.0),
    ];
    assert_eq!(
        paper(&samples).unwrap_err(),
        RangingError::NoAxialMotion {
            max_axial_displacement_m: 0.0,
            threshold_m: 1e-3
        }
    );
    // Below the threshold counts as no motion too.
    let tiny = [
        at(0.0, 0.0, 0.0, 100.0, 50.0),
        at(1.0, 0.0005, 0.1, 110.0, 55.0),
    ];
    assert!(matches!(
        paper(&tiny),
        Err(RangingError::NoAxialMotion { max_axial_displacement_m, .. })
            if (max_axial_displacement_m - 0.0005).abs() < 1e-12
    ));
}

#[test]
fn no_size_change_for_the_paper() {
    // Axial motion but w_i = w_j (or h_i = h_j): Eqs. (4)–(5) would divide by zero.
    let same_w = [
        at(0.0, 0.0, 0.0, 100.0, 50.0),
        at(1.0, 0.1, 0.0, 100.0, 55.0),
    ];
    let same_h = [
        at(0.0, 0.0, 0.0, 100.0, 50.0),
        at(1.0, 0.1, 0.0, 110.0, 50.0),
    ];
    for s in [&same_w, &same_h] {
        assert_eq!(
            paper(s).unwrap_err(),
            RangingError::NoSizeChange {
                pairs_with_axial_motion: 1,
                threshold_px: 1e-6
            }
        );
    }
}

#[test]
fn depth_unobservable_for_seagrasp() {
    // Parallel rays and no size change: sideways motion of a fixed-orientation camera that sees
    // identical centred boxes (an object at infinity), and motion along a centred ray with
    // constant boxes.
    let sideways = [
        at(0.0, 0.0, 0.0, 100.0, 50.0),
        at(1.0, 0.0, 0.1, 100.0, 50.0),
        at(2.0, 0.0, 0.2, 100.0, 50.0),
    ];
    let along = [
        at(0.0, 0.0, 0.0, 100.0, 50.0),
        at(1.0, 0.2, 0.0, 100.0, 50.0),
    ];
    for s in [&sideways[..], &along[..]] {
        assert!(
            matches!(
                ours(s),
                Err(RangingError::DepthUnobservable { max_ray_angle_rad, max_relative_size_change })
                    if max_ray_angle_rad < 1e-12 && max_relative_size_change == 0.0
            ),
            "{:?}",
            ours(s)
        );
    }
    // The paper's estimator fails on the same data for its own reasons.
    assert!(matches!(
        paper(&sideways),
        Err(RangingError::NoAxialMotion { .. })
    ));
    assert!(matches!(
        paper(&along),
        Err(RangingError::NoSizeChange { .. })
    ));
}

#[test]
fn shrinking_box_while_approaching_is_non_physical() {
    // The camera moves 0.2 m towards the object but the box shrinks from 100 to 80 px.
    let samples = [
        at(0.0, 0.0, 0.0, 100.0, 50.0),
        at(1.0, 0.2, 0.0, 80.0, 40.0),
    ];
    // Paper: Ŵ = 100·80·(−0.2)/(500·20) = −0.16 m, Ĥ = 50·40·(−0.2)/(500·10) = −0.08 m.
    match paper(&samples) {
        Err(RangingError::NonPhysicalEstimate { width_m, height_m }) => {
            assert!((width_m + 0.16).abs() < 1e-12 && (height_m + 0.08).abs() < 1e-12);
        }
        other => panic!("{other:?}"),
    }
    assert!(
        matches!(
            ours(&samples),
            Err(RangingError::NonPhysicalEstimate { .. })
        ),
        "{:?}",
        ours(&samples)
    );
}

#[test]
fn invalid_boxes_times_and_poses() {
    let good = at(0.0, 0.0, 0.0, 100.0, 50.0);
    let next = at(1.0, 0.1, 0.0, 110.0, 55.0);
    let mut cases: Vec<(Sample, &str)> = Vec::new();
    for (field, f) in [
        (
            "box_px.u_px",
            (|b: &mut BoxPx| b.u_px = f64::NAN) as fn(&mut BoxPx),
        ),
        ("box_px.v_px", |b| b.v_px = f64::INFINITY),
        ("box_px.w_px", |b| b.w_px = 0.0),
        ("box_px.h_px", |b| b.h_px = -3.0),
        ("box_px.w_px", |b| b.w_px = f64::NAN),
    ] {
        let mut s = next;
        f(&mut s.box_px);
        cases.push((s, field));
    }
    let mut s = next;
    s.t_s = f64::NAN;
    cases.push((s, "t_s"));
    let mut s = next;
    s.base_from_camera.translation = Translation3::new(f64::NAN, 0.0, 0.0);
    cases.push((s, "base_from_camera.translation"));
    let mut s = next;
    s.base_from_camera.rotation = Unit::new_unchecked(Quaternion::new(2.0, 0.0, 0.0, 0.0));
    cases.push((s, "base_from_camera.rotation"));

    for (bad, field) in cases {
        let check = |r: RangingError| {
            assert!(
                matches!(r, RangingError::InvalidSample { index: 1, field: f, .. } if f == field),
                "{field}: {r:?}"
            );
        };
        check(paper(&[good, bad]).unwrap_err());
        check(ours(&[good, bad]).unwrap_err());
        let mut p = PaperEstimator::new(&cam(), PaperConfig::default()).unwrap();
        p.push(good).unwrap();
        check(p.push(bad).unwrap_err());
        assert_eq!(p.len(), 1, "a rejected push leaves the estimator unchanged");
        let mut g = SeagraspEstimator::new(&cam(), SeagraspConfig::default()).unwrap();
        g.push(good).unwrap();
        check(g.push(bad).unwrap_err());
        assert_eq!(g.len(), 1);
    }

    // Time going backwards.
    let early = at(-1.0, 0.1, 0.0, 110.0, 55.0);
    let want = RangingError::TimeNotIncreasing {
        index: 1,
        t_s: -1.0,
        previous_t_s: 0.0,
    };
    assert_eq!(paper(&[good, early]).unwrap_err(), want);
    assert_eq!(ours(&[good, early]).unwrap_err(), want);
    let mut p = PaperEstimator::new(&cam(), PaperConfig::default()).unwrap();
    p.push(good).unwrap();
    assert_eq!(p.push(early).unwrap_err(), want);
    p.push(next).unwrap();
    assert!(p.estimate().is_ok());
}

#[test]
fn invalid_camera_and_config() {
    let mut bad_cam = cam();
    bad_cam.intrinsics.fx_px = 0.0;
    let s = [
        at(0.0, 0.0, 0.0, 100.0, 50.0),
        at(1.0, 0.1, 0.0, 110.0, 55.0),
    ];
    assert!(matches!(
        paper_estimate(&bad_cam, &PaperConfig::default(), &s),
        Err(RangingError::InvalidCamera { .. })
    ));
    assert!(matches!(
        seagrasp_estimate(&bad_cam, &SeagraspConfig::default(), &s),
        Err(RangingError::InvalidCamera { .. })
    ));
    assert!(matches!(
        PaperEstimator::new(&bad_cam, PaperConfig::default()),
        Err(RangingError::InvalidCamera { .. })
    ));
    assert!(matches!(
        SeagraspEstimator::new(&bad_cam, SeagraspConfig::default()),
        Err(RangingError::InvalidCamera { .. })
    ));
    let neg = PaperConfig {
        min_axial_displacement_m: -1.0,
        ..PaperConfig::default()
    };
    assert!(matches!(
        PaperEstimator::new(&cam(), neg),
        Err(RangingError::InvalidConfig {
            name: "min_axial_displacement_m",
            ..
        })
    ));
    for (cfg, name) in [
        (
            SeagraspConfig {
                noise: NoiseModel {
                    w_px: 0.0,
                    ..NoiseModel::default()
                },
                ..SeagraspConfig::default()
            },
            "noise.w_px",
        ),
        (
            SeagraspConfig {
                outlier_chi2: f64::NAN,
                ..SeagraspConfig::default()
            },
            "outlier_chi2",
        ),
        (
            SeagraspConfig {
                max_iterations: 0,
                ..SeagraspConfig::default()
            },
            "max_iterations",
        ),
        (
            SeagraspConfig {
                min_baseline_m: -1.0,
                ..SeagraspConfig::default()
            },
            "min_baseline_m",
        ),
        (
            SeagraspConfig {
                max_condition_number: 0.5,
                ..SeagraspConfig::default()
            },
            "max_condition_number",
        ),
    ] {
        assert!(
            matches!(seagrasp_estimate(&cam(), &cfg, &s), Err(RangingError::InvalidConfig { name: n, .. }) if n == name),
            "{name}"
        );
    }
}

#[test]
fn sample_index_out_of_range() {
    let s = [
        at(0.0, 0.0, 0.0, 100.0, 50.0),
        at(1.0, 0.1, 0.0, 110.0, 55.0),
    ];
    assert_eq!(
        paper_estimate_for_sample(&cam(), &PaperConfig::default(), &s, 2).unwrap_err(),
        RangingError::SampleIndexOutOfRange { index: 2, len: 2 }
    );
}

fn noisy_approach() -> Vec<Sample> {
    let c = cam();
    let object = Point3::new(0.9, 0.0, 0.0);
    let poses: Vec<Pose> = (0..6)
        .map(|k| pose([0.08 * k as f64, 0.0, 0.0], [0.0, 0.0, 0.0]))
        .collect();
    let mut samples = samples_for(&c, &poses, &object, 0.25, 0.1);
    common::add_noise(&mut samples, 1.0, &mut ChaCha8Rng::seed_from_u64(5));
    samples
}

#[test]
fn too_few_inliers_and_ill_conditioned() {
    let samples = noisy_approach();
    assert!(ours(&samples).is_ok());
    // A threshold no noisy sample can meet leaves no inliers.
    let strict = SeagraspConfig {
        outlier_chi2: 1e-12,
        ..SeagraspConfig::default()
    };
    assert!(matches!(
        seagrasp_estimate(&cam(), &strict, &samples),
        Err(RangingError::TooFewInliers { required: 2, .. })
    ));
    // A condition-number limit this approach cannot meet (pure axial motion: depth and size are
    // strongly correlated).
    let picky = SeagraspConfig {
        max_condition_number: 2.0,
        ..SeagraspConfig::default()
    };
    assert!(matches!(
        seagrasp_estimate(&cam(), &picky, &samples),
        Err(RangingError::IllConditioned { reciprocal_condition }) if reciprocal_condition < 0.5 && reciprocal_condition > 0.0
    ));
}

#[test]
fn cramer_rao_bound_errors() {
    let c = cam();
    let truth = ObjectParams {
        center_base_m: Point3::new(1.0, 0.0, 0.0),
        width_m: 0.2,
        height_m: 0.1,
    };
    let noise = NoiseModel::default();
    let p0 = pose([0.0, 0.0, 0.0], [0.0, 0.0, 0.0]);
    let p1 = pose([0.2, 0.0, 0.0], [0.0, 0.0, 0.0]);
    assert!(cramer_rao_bound(&c, &[p0, p1], &truth, &noise).is_ok());
    assert_eq!(
        cramer_rao_bound(&c, &[p0], &truth, &noise).unwrap_err(),
        RangingError::TooFewSamples {
            got: 1,
            required: 2
        }
    );
    // The same pose twice: the Fisher information is singular (depth and size trade off).
    assert!(matches!(
        cramer_rao_bound(&c, &[p0, p0], &truth, &noise),
        Err(RangingError::IllConditioned { .. })
    ));
    let behind = pose([1.5, 0.0, 0.0], [0.0, 0.0, 0.0]);
    assert!(matches!(
        cramer_rao_bound(&c, &[p0, behind], &truth, &noise),
        Err(RangingError::ObjectBehindCamera { index: 1, depth_m }) if (depth_m + 0.5).abs() < 1e-12
    ));
    let flat = ObjectParams {
        width_m: 0.0,
        ..truth
    };
    assert!(matches!(
        cramer_rao_bound(&c, &[p0, p1], &flat, &noise),
        Err(RangingError::InvalidObject {
            field: "width_m",
            ..
        })
    ));
    assert!(matches!(
        cramer_rao_bound(&c, &[p0, p1], &truth, &NoiseModel::isotropic(-1.0)),
        Err(RangingError::InvalidConfig { .. })
    ));
    assert!(matches!(
        predict_box(&c, &behind, &truth),
        Err(RangingError::BehindCamera { depth_m }) if (depth_m + 0.5).abs() < 1e-12
    ));
}

#[test]
fn box_helpers_errors() {
    let c = cam();
    assert!(matches!(
        BoxPx::new(1.0, 2.0, 0.0, 3.0).validate(),
        Err(RangingError::InvalidBox { field: "w_px", .. })
    ));
    assert!(matches!(
        undistort_box(&c, &BoxPx::new(f64::NAN, 2.0, 4.0, 3.0)),
        Err(RangingError::InvalidBox { field: "u_px", .. })
    ));
    // Strong barrel distortion r_d = r·(1 − r²) folds back at r = 1/√3, where r_d = 0.385: a
    // box edge at r_d = 0.7 has no undistorted pre-image.
    let mut fisheye = c;
    fisheye.distortion = BrownConrady {
        k1: -1.0,
        ..BrownConrady::default()
    };
    let far = BoxPx::new(c.intrinsics.cx_px + 300.0, c.intrinsics.cy_px, 100.0, 50.0);
    assert!(
        matches!(
            undistort_box(&fisheye, &far),
            Err(RangingError::Undistort { .. })
        ),
        "{:?}",
        undistort_box(&fisheye, &far)
    );
}

#[test]
fn object_behind_the_latest_camera() {
    // Three consistent samples, then the arm overshoots: the last camera is past the object and
    // its (garbage) box is rejected, but the distance along its axis would be negative.
    let c = cam();
    let object = Point3::new(0.9, 0.0, 0.0);
    let poses: Vec<Pose> = (0..3)
        .map(|k| pose([0.1 * k as f64, 0.0, 0.0], [0.0, 0.0, 0.0]))
        .collect();
    let mut samples = samples_for(&c, &poses, &object, 0.25, 0.1);
    samples.push(Sample::new(
        3.0,
        pose([1.0, 0.0, 0.0], [0.0, 0.0, 0.0]),
        BoxPx::new(c.intrinsics.cx_px, c.intrinsics.cy_px, 400.0, 160.0),
    ));
    match ours(&samples) {
        Err(RangingError::ObjectBehindCamera { index: 3, depth_m }) => {
            assert!((depth_m + 0.1).abs() < 1e-9, "{depth_m}");
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn too_few_samples_to_single_out_an_outlier_are_all_fitted() {
    // Two views of a 0.25 × 0.1 m object 0.9 m ahead, 0.1 m apart along the axis; the second
    // box 30 % too wide (a view the box model cannot explain): no box fits both.
    let c = cam();
    let object = Point3::new(0.9, 0.0, 0.0);
    let poses = [
        pose([0.0, 0.0, 0.0], [0.0; 3]),
        pose([0.1, 0.0, 0.0], [0.0; 3]),
    ];
    let mut samples = samples_for(&c, &poses, &object, 0.25, 0.1);
    samples[1].box_px.w_px *= 1.3;
    let strict = SeagraspConfig {
        min_samples_to_reject: 0,
        ..SeagraspConfig::default()
    };
    assert!(matches!(
        seagrasp_estimate(&c, &strict, &samples),
        Err(RangingError::TooFewInliers { required: 2, .. })
    ));
    // By default two samples cannot tell which one is wrong: both are fitted, and the
    // misfit shows in the variance factor and the (scaled) uncertainties.
    let e = ours(&samples).unwrap();
    assert_eq!(e.n_inliers, 2);
    assert!(e.variance_factor > 10.0, "{}", e.variance_factor);
    let exact = ours(&samples_for(&c, &poses, &object, 0.25, 0.1)).unwrap();
    assert!(e.distance_m.std > 10.0 * exact.distance_m.std.max(1e-6));
}
