//! Benchmarks: the classical detector on one 640 × 480 rendered frame of `pool-fish` seen by
//! the arm's camera (at a joint configuration that has the fish in view), the shipped ONNX
//! model (`models/seagrasp-det.onnx`, with `--features onnx`) on the same frame, and one
//! tracker update with five tracks.
#![allow(clippy::unwrap_used, clippy::print_stdout)] // tests, benches and examples may

use seagrasp_experiments::detection as common;

use seagrasp_arm::ArmModel;
use seagrasp_sim::{Scene, SimConfig, SimWorld};
use seagrasp_vision::{
    BoxPx, Class, ClassicalDetector, Detection, Detector, Tracker, TrackerConfig, APPEARANCE_LEN,
};
use std::sync::Arc;

fn main() {
    divan::main();
}

fn frame() -> image::RgbImage {
    let scene = Scene::builtin("pool-fish").expect("built-in scene");
    let (q, _) = common::arm_view_of(&scene, 0).expect("an arm pose sees the fish");
    let config = SimConfig {
        initial_q_rad: q,
        ..SimConfig::default()
    };
    let mut w = SimWorld::new(scene, Arc::new(ArmModel::seaarm2()), config).expect("world");
    w.render_now()
}

#[divan::bench]
fn detector_640x480_pool_fish(bencher: divan::Bencher) {
    let img = frame();
    let mut det = ClassicalDetector::default();
    bencher.bench_local(|| divan::black_box(det.detect(divan::black_box(&img))));
}

/// The shipped YOLO model through tract on the same frame: letterbox, inference, NMS and the
/// object pixels in each box.
#[cfg(feature = "onnx")]
#[divan::bench]
fn onnx_detector_640x480_pool_fish(bencher: divan::Bencher) {
    let img = frame();
    let path =
        std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../models/seagrasp-det.onnx");
    let mut det =
        seagrasp_vision::OnnxDetector::load(&path, seagrasp_vision::OnnxConfig::default()).unwrap();
    bencher.bench_local(|| divan::black_box(det.detect(divan::black_box(&img))));
}

/// Five objects moving on circles, one frame per call.
fn detections(k: u32) -> Vec<Detection> {
    (0..5)
        .map(|i| {
            let a = 0.05 * f64::from(k) + f64::from(i) * 1.2566;
            let mut appearance = [0.0f32; APPEARANCE_LEN];
            appearance[i as usize % APPEARANCE_LEN] = 1.0;
            Detection {
                bbox: BoxPx::new(
                    320.0 + 200.0 * a.cos(),
                    240.0 + 150.0 * a.sin(),
                    60.0 + 5.0 * f64::from(i),
                    30.0,
                ),
                class: if i % 2 == 0 {
                    Class::Fish
                } else {
                    Class::FishSkeleton
                },
                confidence: if k % 7 == i { 0.3 } else { 0.9 },
                appearance,
                outline: Vec::new(),
            }
        })
        .collect()
}

#[divan::bench]
fn tracker_update_5_tracks(bencher: divan::Bencher) {
    let frames: Vec<Vec<Detection>> = (0..400).map(detections).collect();
    let mut t = Tracker::new(TrackerConfig::default()).expect("config");
    for f in &frames[..10] {
        t.update(f);
    }
    let mut k = 0usize;
    bencher.bench_local(|| {
        k = (k + 1) % frames.len();
        divan::black_box(t.update(&frames[k]))
    });
}
