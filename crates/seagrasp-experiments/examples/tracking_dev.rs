//! Development of the tracker's `multi_object` preset: renders the development sequences of
//! `experiment tracking` once (seeds 100–103 by default, never the seeds it is reported on) and
//! replays tracker variants on their detections and camera poses, printing combined HOTA, IDF1
//! and ID switches for each.
//!
//! `cargo run --release -p seagrasp-experiments --example tracking_dev -- 100 103`
#![allow(clippy::unwrap_used, clippy::print_stdout)]

use rayon::prelude::*;
use seagrasp_experiments::tracking::{replay, run_sequence, score_tracks, TrackingConfig};
use seagrasp_vision::mot_metrics::MotMetrics;
use seagrasp_vision::TrackerConfig;

fn main() {
    let args: Vec<u64> = std::env::args()
        .skip(1)
        .map(|a| a.parse().unwrap())
        .collect();
    let (a, b) = (
        args.first().copied().unwrap_or(100),
        args.get(1).copied().unwrap_or(103),
    );
    let jobs: Vec<(u64, usize)> = (a..=b).flat_map(|s| (0..3).map(move |k| (s, k))).collect();
    let runs: Vec<_> = jobs
        .par_iter()
        .map(|&(seed, k)| {
            let cfg = TrackingConfig {
                seed,
                ..TrackingConfig::default()
            };
            run_sequence(&cfg, k).unwrap()
        })
        .collect();
    let base = TrackerConfig::multi_object();
    let mut variants: Vec<(String, TrackerConfig)> = vec![("preset".into(), base)];
    for iou in [0.1, 0.2, 0.3, 0.5] {
        variants.push((
            format!("recovery {iou}"),
            TrackerConfig {
                recovery_min_iou: Some(iou),
                ..base
            },
        ));
    }
    variants.push((
        "restart".into(),
        TrackerConfig {
            restart_after_gap: true,
            ..base
        },
    ));
    for d in [0.0, 0.5, 0.8] {
        variants.push((
            format!("decay {d}"),
            TrackerConfig {
                coast_velocity_decay: d,
                ..base
            },
        ));
    }
    for (iou, d) in [(0.2, 0.5), (0.3, 0.5), (0.2, 0.0), (0.3, 0.0)] {
        variants.push((
            format!("recovery {iou} + restart + decay {d}"),
            TrackerConfig {
                recovery_min_iou: Some(iou),
                restart_after_gap: true,
                coast_velocity_decay: d,
                ..base
            },
        ));
    }
    for age in [10, 20, 50] {
        variants.push((
            format!("max_age {age}"),
            TrackerConfig {
                max_age: age,
                ..base
            },
        ));
    }
    for n in [1, 2] {
        variants.push((format!("n_init {n}"), TrackerConfig { n_init: n, ..base }));
    }
    let online: Vec<MotMetrics> = runs
        .iter()
        .map(|r| {
            let t: Vec<_> = r.frames.iter().map(|f| f.tracks.clone()).collect();
            score_tracks(r, &t)
        })
        .collect();
    let show = |name: &str, m: &MotMetrics| {
        println!(
            "{name:40} HOTA {:5.2} IDF1 {:5.2} MOTA {:5.2} IDsw {:4} DetA {:5.2} AssA {:5.2}",
            100.0 * m.hota.hota,
            100.0 * m.identity.idf1,
            100.0 * m.clear.mota,
            m.clear.id_switches,
            100.0 * m.hota.det_a,
            100.0 * m.hota.ass_a
        );
    };
    show("online", &MotMetrics::combine(&online));
    for (name, cfg) in &variants {
        let parts: Vec<MotMetrics> = runs
            .par_iter()
            .map(|r| score_tracks(r, &replay(r, *cfg, Some(r.motion)).unwrap()))
            .collect();
        show(name, &MotMetrics::combine(&parts));
    }
}
