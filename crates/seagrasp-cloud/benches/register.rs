//! Registration speed: a ~2,000-point partial view of the amphora registered by point-to-plane
//! ICP from a near start (1 cm, 2° off), and from no start (the global start).
#![allow(clippy::unwrap_used, clippy::print_stdout)]

#[path = "../tests/common/mod.rs"]
mod common;

use nalgebra::{Isometry3, Point3, Vector3};
use seagrasp_cloud::{register, IcpConfig};

fn main() {
    divan::main();
}

fn fixture() -> (seagrasp_cloud::ModelCloud, Vec<Point3<f64>>, Isometry3<f64>) {
    let model = common::model(0.004);
    let truth = common::lying(1.0, 0.5, 0.7, 0.3);
    let scene = common::scan(&truth, &Point3::new(1.0, 0.5, 2.0), 0.0105, 0.001, 3);
    (model, scene, truth)
}

#[divan::bench]
fn icp_near_start(bencher: divan::Bencher) {
    let (model, scene, truth) = fixture();
    let start = truth
        * Isometry3::new(
            Vector3::new(0.01, -0.005, 0.005),
            Vector3::new(0.02, 0.02, -0.02),
        );
    let config = IcpConfig::default();
    bencher
        .bench_local(|| register(&model, divan::black_box(&scene), Some(start), &config).unwrap());
}

#[divan::bench(sample_count = 10)]
fn global_start(bencher: divan::Bencher) {
    let (model, scene, _) = fixture();
    let config = IcpConfig::default();
    bencher.bench_local(|| register(&model, divan::black_box(&scene), None, &config).unwrap());
}
