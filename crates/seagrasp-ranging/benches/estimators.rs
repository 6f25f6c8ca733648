//! Timings of both estimators on a noisy approach of 8 and 30 samples, and of seagrasp's with
//! the object-on-the-floor model on 4 and 8.
//!
//! Run with `cargo bench -p seagrasp-ranging`.
#![allow(clippy::unwrap_used, clippy::print_stdout)] // tests, benches and examples may

use divan::{black_box, Bencher};
use nalgebra::{Translation3, UnitQuaternion};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use seagrasp_geometry::{CameraModel, Point3, Pose, Vector3};
use seagrasp_ranging::{
    paper_estimate, predict_box, predict_box_on_plane, seagrasp_estimate, BoxPx, ObjectModel,
    ObjectParams, PaperConfig, PaperEstimator, PlaneObject, Sample, SeagraspConfig,
};

fn main() {
    divan::main();
}

fn camera() -> CameraModel {
    let mut cam = CameraModel::from_hfov(640, 480, 1.0).unwrap_or_else(|e| panic!("{e}"));
    cam.intrinsics.fx_px = 508.0;
    cam.intrinsics.fy_px = 508.0;
    cam
}

/// `b` with σ = 1 px noise on each component.
fn noisy(mut b: BoxPx, rng: &mut ChaCha8Rng) -> BoxPx {
    let mut noise = || -> f64 { StandardNormal.sample(rng) };
    b.u_px += noise();
    b.v_px += noise();
    b.w_px += noise();
    b.h_px += noise();
    b
}

/// An approach from 0.9 m to 0.42 m in `n` stops with small centring turns, σ = 1 px noise.
fn samples(n: usize) -> Vec<Sample> {
    let cam = camera();
    let object = ObjectParams {
        center_base_m: Point3::new(0.9, 0.1, -0.2),
        width_m: 0.25,
        height_m: 0.1,
    };
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    (0..n)
        .map(|k| {
            let f = k as f64 / (n - 1) as f64;
            let rot = UnitQuaternion::from_euler_angles(0.0, 0.2 - 0.01 * f, 0.1 + 0.02 * f);
            let q = Vector3::new(0.9 - 0.48 * f, 0.05 * (1.0 - f), -0.04 * (1.0 - f));
            let p = object.center_base_m.coords - rot * q;
            let pose = Pose::from_parts(Translation3::from(p), rot);
            let b = predict_box(&cam, &pose, &object).unwrap_or_else(|e| panic!("{e}"));
            Sample::new(k as f64, pose, noisy(b, &mut rng))
        })
        .collect()
}

/// Paper 1's estimator, batch, on all pairs.
#[divan::bench(args = [8, 30])]
fn paper_batch(bencher: Bencher, n: usize) {
    let cam = camera();
    let s = samples(n);
    let cfg = PaperConfig::default();
    bencher.bench_local(|| black_box(paper_estimate(&cam, &cfg, black_box(&s)).is_ok()));
}

/// Paper 1's estimator, incremental: push every sample and estimate after each.
#[divan::bench(args = [8, 30])]
fn paper_incremental(bencher: Bencher, n: usize) {
    let cam = camera();
    let s = samples(n);
    bencher.bench_local(|| {
        let mut est =
            PaperEstimator::new(&cam, PaperConfig::default()).unwrap_or_else(|e| panic!("{e}"));
        let mut ok = 0;
        for x in &s {
            if est.push(*x).is_ok() && est.estimate().is_ok() {
                ok += 1;
            }
        }
        black_box(ok)
    });
}

/// seagrasp's estimator (robust start, LM, covariance) on all samples.
#[divan::bench(args = [8, 30])]
fn seagrasp_batch(bencher: Bencher, n: usize) {
    let cam = camera();
    let s = samples(n);
    let cfg = SeagraspConfig::default();
    bencher.bench_local(|| black_box(seagrasp_estimate(&cam, &cfg, black_box(&s)).is_ok()));
}

/// An approach in `n` stops along the optical axis of a camera looking 45° down at a flat
/// 0.18 m × 0.05 m ellipse on the floor, σ = 1 px noise.
fn floor_samples(n: usize) -> Vec<Sample> {
    let cam = camera();
    let object = PlaneObject {
        center_base_m: Point3::new(0.35, 0.1, 0.01),
        length_m: 0.18,
        width_m: 0.05,
        long_axis_base: Vector3::new(0.6, 0.8, 0.0),
        up_base: Vector3::z(),
    };
    let tilt = std::f64::consts::FRAC_PI_4;
    let x = Vector3::new(tilt.cos(), 0.0, -tilt.sin());
    let y = Vector3::new(0.0, -1.0, 0.0);
    let rot = UnitQuaternion::from_rotation_matrix(&nalgebra::Rotation3::from_matrix_unchecked(
        nalgebra::Matrix3::from_columns(&[x, y, x.cross(&y)]),
    ));
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    (0..n)
        .map(|k| {
            let range = 0.42 - 0.2 * k as f64 / (n - 1) as f64;
            let p = object.center_base_m.coords - x * range;
            let pose = Pose::from_parts(Translation3::from(p), rot);
            let b = predict_box_on_plane(&cam, &pose, &object).unwrap_or_else(|e| panic!("{e}"));
            Sample::new(k as f64, pose, noisy(b, &mut rng))
        })
        .collect()
}

/// seagrasp's estimator with the object-on-the-floor model (facing-camera fit, then the
/// plane fit from eight headings, from its inliers and from all samples).
#[divan::bench(args = [4, 8])]
fn seagrasp_on_plane(bencher: Bencher, n: usize) {
    let cam = camera();
    let s = floor_samples(n);
    let cfg = SeagraspConfig {
        object_model: ObjectModel::on_base_floor(),
        ..SeagraspConfig::default()
    };
    bencher.bench_local(|| black_box(seagrasp_estimate(&cam, &cfg, black_box(&s)).is_ok()));
}
