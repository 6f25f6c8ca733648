//! Scores the classical detector on seeded rendered views against the simulator's ground
//! truth and prints recall, the IoU distribution, the marker-merge rate and false positives.
//!
//! ```sh
//! cargo run --release -p seagrasp-experiments --example evaluate_detector -- [views] [seed] [empty views]
//! ```
//!
//! Set `SEAGRASP_VISION_DUMP=dir` to save each missed view and its foreground mask as PNGs.
#![allow(clippy::unwrap_used, clippy::print_stdout)] // tests, benches and examples may

use seagrasp_experiments::detection as common;

use seagrasp_vision::{Class, ClassicalDetector, Detector};
use std::time::Instant;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let arg = |i: usize, d: u64| args.get(i).and_then(|a| a.parse().ok()).unwrap_or(d);
    let (n, seed, n_empty) = (arg(1, 200) as usize, arg(2, 1), arg(3, 50) as usize);
    let dump = std::env::var("SEAGRASP_VISION_DUMP").ok();
    let mut det = ClassicalDetector::default();
    let views = common::object_views(seed, n);
    let mut ious = Vec::new();
    let mut hits = [0usize; 2];
    let mut totals = [0usize; 2];
    let mut with_marker = [0usize; 2];
    let mut fp = 0usize;
    let mut time_s = 0.0;
    for (i, v) in views.iter().enumerate() {
        let Some(class) = v.class else { continue };
        let Some(gt) = v.ground_truth() else { continue };
        let k = usize::from(class == Class::FishSkeleton);
        totals[k] += 1;
        let img = v.render();
        let t0 = Instant::now();
        let Ok(dets) = det.detect(&img) else { continue };
        time_s += t0.elapsed().as_secs_f64();
        let score = |d: &seagrasp_vision::Detection| {
            d.bbox
                .iou(&gt.object)
                .max(d.bbox.iou(&gt.object_and_marker))
        };
        fp += dets.iter().filter(|d| score(d) < 0.5).count();
        let best = dets
            .iter()
            .filter(|d| d.class == class)
            .map(|d| (score(d), d))
            .max_by(|a, b| a.0.total_cmp(&b.0));
        let iou = best.map_or(0.0, |b| b.0);
        ious.push(iou);
        if iou >= 0.7 {
            hits[k] += 1;
            if let (Some((_, d)), Some(m)) = (best, gt.marker) {
                if d.bbox.coverage_of(&m) >= 0.9 {
                    with_marker[k] += 1;
                }
            }
        } else {
            println!(
                "miss: view {i} {} d {:.2} m elevation {:.0}° turbidity {:.2}: best IoU {iou:.3}, {} detections",
                class.name(),
                v.distance_m,
                v.elevation_deg,
                v.turbidity,
                dets.len()
            );
            if let Some(dir) = &dump {
                let _ = img.save(format!("{dir}/miss{i:03}.png"));
                let _ = det
                    .foreground_mask()
                    .save(format!("{dir}/miss{i:03}_mask.png"));
            }
        }
    }
    let mut empty_fp = 0;
    for v in common::empty_views(seed + 7777, n_empty) {
        if let Ok(d) = det.detect(&v.render()) {
            empty_fp += d.len();
        }
    }
    ious.sort_by(f64::total_cmp);
    let q = |p: f64| ious[((ious.len() - 1) as f64 * p).round() as usize];
    println!(
        "fish recall {}/{}, skeleton recall {}/{} (IoU ≥ 0.7, right class)",
        hits[0], totals[0], hits[1], totals[1]
    );
    println!(
        "IoU quantiles: min {:.3}, 5% {:.3}, 25% {:.3}, median {:.3}, 75% {:.3}, max {:.3}",
        q(0.0),
        q(0.05),
        q(0.25),
        q(0.5),
        q(0.75),
        q(1.0)
    );
    println!(
        "box covers the marker: fish {}/{}, skeleton {}/{}",
        with_marker[0], hits[0], with_marker[1], hits[1]
    );
    println!("unmatched detections in object views: {fp}; detections in {n_empty} empty views: {empty_fp}");
    println!(
        "mean detection time {:.2} ms",
        1e3 * time_s / views.len() as f64
    );
}
