//! The shipped detector, `models/seagrasp-det.onnx`, through the ONNX backend: on rendered views
//! it was not trained on (other seed, higher turbidity) its boxes match the renderer's
//! ground-truth labels, and case study 2 grasps with it as with the classical detector.
#![cfg(feature = "onnx")]
#![allow(clippy::unwrap_used, clippy::print_stdout)] // tests, benches and examples may

use seagrasp_experiments::case_study::{run_trial, CaseConfig};
use seagrasp_experiments::dataset::{draw_view, labels_of, DatasetConfig};
use seagrasp_sim::Renderer;
use seagrasp_vision::yolo::YoloHead;
use seagrasp_vision::{BoxPx, Class, Detector, DetectorSpec, OnnxConfig, OnnxDetector};
use std::path::PathBuf;

fn model_path() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../models/seagrasp-det.onnx")
}

#[test]
fn the_shipped_model_reads_as_an_ultralytics_yolov8_export() {
    let det = OnnxDetector::load(&model_path(), OnnxConfig::default()).unwrap();
    assert_eq!(det.names(), ["fish", "fish_skeleton"]);
    let l = det.layout();
    assert_eq!(
        (l.head, l.attributes_first, l.classes),
        (YoloHead::V8, true, 2)
    );
    let (w, h) = det.input_size();
    // Three strides (8, 16, 32): one candidate per cell of each grid.
    assert_eq!(
        l.anchors as u32,
        (w / 8) * (h / 8) + (w / 16) * (h / 16) + (w / 32) * (h / 32)
    );
}

#[test]
fn the_shipped_model_finds_what_the_renderer_labels() {
    // Held out: training used seed 1 and turbidity up to 0.9.
    let cfg = DatasetConfig {
        images: 60,
        seed: 4242,
        turbidity_max: 1.2,
        ..DatasetConfig::default()
    };
    let mut det = OnnxDetector::load(&model_path(), OnnxConfig::default()).unwrap();
    let (mut labels, mut matched, mut found, mut ious) = (0usize, 0usize, 0usize, Vec::new());
    for i in 0..cfg.images {
        let view = draw_view(&cfg, i).unwrap();
        let mut r = Renderer::new(view.scene.camera).unwrap();
        let img = r.render(&view.scene, &view.world_from_optical, view.noise_seed);
        let truth = labels_of(&r.visibility(), &view.scene, cfg.min_pixels);
        let dets = det.detect(&img).unwrap();
        found += dets.len();
        let (w, h) = (f64::from(img.width()), f64::from(img.height()));
        for t in &truth {
            let tb = BoxPx::from_corners(
                (t.cx - t.w / 2.0) * w,
                (t.cy - t.h / 2.0) * h,
                (t.cx + t.w / 2.0) * w,
                (t.cy + t.h / 2.0) * h,
            );
            // Tiny slivers at the border are labelled but hardly detectable: count objects
            // of at least 40 × 40 pixels of box.
            if tb.area() < 1600.0 {
                continue;
            }
            labels += 1;
            let class = if t.class == 0 {
                Class::Fish
            } else {
                Class::FishSkeleton
            };
            if let Some(best) = dets
                .iter()
                .filter(|d| d.class == class)
                .map(|d| d.bbox.iou(&tb))
                .max_by(f64::total_cmp)
            {
                if best >= 0.5 {
                    matched += 1;
                    ious.push(best);
                }
            }
        }
    }
    ious.sort_by(f64::total_cmp);
    let median_iou = ious[ious.len() / 2];
    println!(
        "{matched}/{labels} labelled objects found, {found} detections, median IoU {median_iou:.3}"
    );
    assert!(labels >= 40, "too few objects drawn: {labels}");
    // The shipped model (30 epochs, mAP@0.5 0.961 on the held-out set of models/README.md)
    // finds 62 of these 65; the bound leaves a margin of two objects.
    assert!(matched as f64 >= 0.92 * labels as f64, "{matched}/{labels}");
    assert!(
        found <= labels + labels / 5 + 5,
        "{found} detections for {labels} objects"
    );
    assert!(median_iou > 0.85, "median IoU {median_iou}");
}

#[test]
fn case_study_two_grasps_with_the_shipped_model() {
    // The first trials of case study 2's seed 1, a fish and a skeleton each.
    let cfg = CaseConfig {
        trials: 12,
        seed: 1,
        turbidity_max: 0.2,
        faults: seagrasp_experiments::faults::FaultProfile::none(),
        detector: DetectorSpec::Onnx(model_path()),
    };
    // Trial 1 is grasped and retrieved without a collision. Trial 0's fish lies across the
    // arm's reach: with the classical detector the planner refuses it (every grasp would press
    // a finger into the floor); the shipped model's estimate lets it plan one, which grasps
    // and retrieves the fish, and the referee counts a 3 mm touch of the moving finger on the
    // fish late in the trial (measured when this was written). Either way the trial ends
    // grasped or refused, with its reason.
    let r = run_trial(&cfg, true, 1).unwrap();
    assert!(r.success, "trial 1: {:?}", r.failure);
    let r = run_trial(&cfg, true, 0).unwrap();
    assert!(
        r.grasped
            || r.failure
                .as_deref()
                .is_some_and(|f| f.contains("into the floor")),
        "trial 0: {:?}",
        r.failure
    );
    assert!(r.success || r.failure.is_some());
}
