//! Registration: known transforms recovered from partial, noisy views; the global start over
//! arbitrary yaw and roll; the covariance against the spread over noise seeds; invariance.
#![allow(clippy::unwrap_used, clippy::print_stdout)]

mod common;

use nalgebra::{Isometry3, Point3, Vector3, Vector6};
use proptest::prelude::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use seagrasp_cloud::{register, IcpConfig, Plane};

fn view_above(truth: &Isometry3<f64>) -> Point3<f64> {
    let t = truth.translation.vector;
    Point3::new(t.x + 0.6, t.y - 0.4, 2.0)
}

#[test]
fn near_start_recovers_random_transforms_from_partial_views() {
    let model = common::model(0.004);
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    for trial in 0..6 {
        let truth = common::lying(
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(-3.1..3.1),
            rng.random_range(-3.1..3.1),
        );
        let scene = common::scan(&truth, &view_above(&truth), 0.0105, 0.001, trial);
        let off = Isometry3::new(
            Vector3::from_fn(|_, _| rng.random_range(-0.02..0.02)),
            Vector3::from_fn(|_, _| rng.random_range(-0.08..0.08)),
        );
        let r = register(&model, &scene, Some(truth * off), &IcpConfig::default()).unwrap();
        let (dt, dr) = common::pose_error(&r.pose, &truth);
        println!(
            "trial {trial}: {} points, {dt:.2e} m, {:.3}°, rmse {:.2e}, inliers {:.2}, {} it",
            scene.len(),
            dr.to_degrees(),
            r.rmse_m,
            r.inlier_fraction,
            r.iterations
        );
        assert!(r.converged);
        assert!(
            dt < 0.002 && dr < 0.5f64.to_radians(),
            "trial {trial}: {dt} m, {dr} rad"
        );
        assert!(r.inlier_fraction > 0.9, "{}", r.inlier_fraction);
    }
}

#[test]
fn global_start_finds_any_yaw_and_roll_up_to_the_half_turn_symmetry() {
    let model = common::model(0.004);
    let floor = Plane {
        normal: nalgebra::Unit::new_unchecked(Vector3::z()),
        offset_m: 0.0,
    };
    // Rolls other than 0 and π: only the handles tell them apart.
    for (k, (yaw, roll)) in [(0.3, 0.0), (2.2, 1.0), (-1.4, -0.6), (-2.9, 2.0)]
        .iter()
        .enumerate()
    {
        let truth = common::lying(0.5, -0.3, *yaw, *roll);
        let scene = common::scan(&truth, &view_above(&truth), 0.0105, 0.001, 40 + k as u64);
        for floor in [None, Some(floor)] {
            let config = IcpConfig {
                floor,
                ..IcpConfig::default()
            };
            let r = register(&model, &scene, None, &config).unwrap();
            let (dt, dr) = common::pose_error(&r.pose, &truth);
            println!(
                "yaw {yaw} roll {roll} floor {}: {dt:.2e} m, {:.3}°",
                floor.is_some(),
                dr.to_degrees()
            );
            assert!(dt < 0.002 && dr < 0.5f64.to_radians(), "{dt} m, {dr} rad");
        }
    }
}

/// `ε = (t, θ)` of `truth⁻¹ · est`: the error in the registration's covariance convention.
fn error_vector(est: &Isometry3<f64>, truth: &Isometry3<f64>) -> Vector6<f64> {
    let d = truth.inverse() * est;
    let (t, w) = (d.translation.vector, d.rotation.scaled_axis());
    Vector6::new(t.x, t.y, t.z, w.x, w.y, w.z)
}

#[test]
fn covariance_matches_the_spread_over_noise_seeds_and_shrinks_with_points() {
    let model = common::model(0.003);
    let truth = common::lying(0.2, 0.1, 0.8, 0.4);
    let view = view_above(&truth);
    let (mut errors, mut predicted) = (Vec::new(), Vector6::zeros());
    for seed in 0..50 {
        // Fresh samples and fresh 1 mm noise each time.
        let scene = common::scan(&truth, &view, 0.0105, 0.001, 1000 + seed);
        let r = register(&model, &scene, Some(truth), &IcpConfig::default()).unwrap();
        errors.push(error_vector(&r.pose, &truth));
        predicted += r.covariance.diagonal();
    }
    predicted /= 50.0;
    let mean = errors.iter().sum::<Vector6<f64>>() / 50.0;
    let var = errors
        .iter()
        .map(|e| (e - mean).component_mul(&(e - mean)))
        .sum::<Vector6<f64>>()
        / 49.0;
    for i in 0..6 {
        let ratio = var[i] / predicted[i];
        println!(
            "axis {i}: empirical σ {:.3e}, predicted σ {:.3e}, ratio of variances {ratio:.2}, bias {:.2e}",
            var[i].sqrt(),
            predicted[i].sqrt(),
            mean[i]
        );
        assert!((0.5..=2.0).contains(&ratio), "axis {i}: ratio {ratio}");
    }
    // Three times the points: about a third of the variance.
    let sparse = common::scan(&truth, &view, 0.0105, 0.001, 7);
    let dense = common::scan(&truth, &view, 0.006, 0.001, 7);
    let a = register(&model, &sparse, Some(truth), &IcpConfig::default()).unwrap();
    let b = register(&model, &dense, Some(truth), &IcpConfig::default()).unwrap();
    println!(
        "{} → {} points: trace {:.3e} → {:.3e}",
        sparse.len(),
        dense.len(),
        a.covariance.trace(),
        b.covariance.trace()
    );
    assert!(b.covariance.trace() < 0.6 * a.covariance.trace());
}

#[test]
fn degenerate_scenes_are_errors() {
    let model = common::model(0.01);
    let few: Vec<Point3<f64>> = (0..5)
        .map(|i| Point3::new(f64::from(i), 0.0, 0.0))
        .collect();
    assert!(register(&model, &few, None, &IcpConfig::default()).is_err());
    let mut nan = common::scan(
        &common::lying(0.0, 0.0, 0.0, 0.0),
        &Point3::new(0.0, 0.0, 2.0),
        0.02,
        0.0,
        1,
    );
    nan[3].x = f64::NAN;
    assert!(register(&model, &nan, None, &IcpConfig::default()).is_err());
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 6, ..ProptestConfig::default() })]
    /// Moving the scene and the start by G moves the estimate by G.
    #[test]
    fn registration_is_transform_invariant(
        t in prop::array::uniform3(-2.0f64..2.0),
        w in prop::array::uniform3(-3.0f64..3.0),
    ) {
        let model = common::model(0.006);
        let truth = common::lying(0.0, 0.0, 0.4, 0.2);
        let scene = common::scan(&truth, &Point3::new(0.5, 0.0, 2.0), 0.015, 0.001, 5);
        let start = truth * Isometry3::new(Vector3::new(0.01, 0.0, -0.01), Vector3::new(0.0, 0.03, 0.02));
        let g = Isometry3::new(Vector3::from(t), Vector3::from(w));
        let moved: Vec<Point3<f64>> = scene.iter().map(|p| g * p).collect();
        let a = register(&model, &scene, Some(start), &IcpConfig::default()).unwrap();
        let b = register(&model, &moved, Some(g * start), &IcpConfig::default()).unwrap();
        let (dt, dr) = common::pose_error(&b.pose, &(g * a.pose));
        prop_assert!(dt < 1e-5 && dr < 1e-5, "{} m {} rad", dt, dr);
    }
}
