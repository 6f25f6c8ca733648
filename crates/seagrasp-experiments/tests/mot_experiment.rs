//! `experiment tracking` end to end on one small scene: the MOT files parse, the metrics are
//! sane, the replay reproduces the mission's own tracker, and (when the `trackers` Python
//! package is installed) its evaluator agrees with seagrasp's numbers.
#![allow(clippy::unwrap_used, clippy::print_stdout)] // tests, benches and examples may

use seagrasp_experiments::tracking::{replay, run_sequence, run_tracking, TrackingConfig};
use seagrasp_vision::mot::parse_mot;
use seagrasp_vision::TrackerConfig;

#[test]
fn one_scene_writes_mot_files_and_sane_metrics() {
    let cfg = TrackingConfig {
        seed: 7,
        scenes: 1,
        ..TrackingConfig::default()
    };
    let out = std::env::temp_dir().join(format!("seagrasp-mot-e2e-{}", std::process::id()));
    let report = run_tracking(&cfg, &out, &|| {}).unwrap();
    let seq = &report.sequences[0];
    assert!(seq.frames > 50, "{} frames", seq.frames);
    assert!(seq.objects >= 3 && seq.gt_boxes > seq.frames);
    let read = |p: std::path::PathBuf| std::fs::read_to_string(&p).unwrap();
    let gt = parse_mot(&read(out.join(&seq.name).join("gt").join("gt.txt"))).unwrap();
    assert_eq!(gt.len(), seq.gt_boxes);
    // MOT17 gt: consider flag 1, class 1.
    let first = read(out.join(&seq.name).join("gt").join("gt.txt"));
    let fields: Vec<&str> = first.lines().next().unwrap().split(',').collect();
    assert_eq!((fields.len(), fields[6], fields[7]), (9, "1", "1"));
    let det = read(out.join(&seq.name).join("det").join("det.txt"));
    assert_eq!(det.lines().count(), seq.detections);
    assert!(det.lines().all(|l| l.split(',').nth(1) == Some("-1")));
    assert!(read(out.join(&seq.name).join("seqinfo.ini"))
        .contains(&format!("seqLength={}", seq.frames)));
    assert!(read(out.join("seqmaps").join("seagrasp.txt")).contains(&seq.name));
    for (name, m) in &seq.metrics {
        let rows = parse_mot(&read(
            out.join("trackers")
                .join(name)
                .join(format!("{}.txt", seq.name)),
        ))
        .unwrap();
        assert!(!rows.is_empty(), "{name}");
        println!(
            "{name}: HOTA {:.3} DetA {:.3} AssA {:.3} IDF1 {:.3} MOTA {:.3} IDsw {}",
            m.hota.hota,
            m.hota.det_a,
            m.hota.ass_a,
            m.identity.idf1,
            m.clear.mota,
            m.clear.id_switches
        );
        for v in [m.hota.hota, m.hota.det_a, m.hota.ass_a, m.identity.idf1] {
            assert!((0.2..=1.0).contains(&v), "{name}: {v}");
        }
        assert!(m.clear.mota <= 1.0 && m.clear.tp > 0);
    }
    // The combined row of one sequence is that sequence's.
    let (a, b) = (&report.combined[0].1, &seq.metrics[0].1);
    assert!((a.hota.hota - b.hota.hota).abs() < 1e-12);
    assert_eq!(a.identity, b.identity);

    // trackers' evaluator, when it is installed (not in CI): agreement to 1e-3.
    let python = std::env::var("SEAGRASP_TRACKERS_PYTHON").unwrap_or_else(|_| "python3".into());
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/../../bench/trackers/run.py");
    let has = std::process::Command::new(&python)
        .args(["-c", "import trackers.eval"])
        .output()
        .is_ok_and(|o| o.status.success());
    if has {
        let o = std::process::Command::new(&python)
            .arg(script)
            .arg("--check-only")
            .arg(&out)
            .output()
            .unwrap();
        println!("{}", String::from_utf8_lossy(&o.stdout));
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    } else {
        println!("skipped the trackers evaluator check: {python} has no `trackers` package");
    }
    std::fs::remove_dir_all(&out).ok();
}

#[test]
fn replay_reproduces_the_missions_tracker() {
    let cfg = TrackingConfig {
        seed: 3,
        scenes: 1,
        ..TrackingConfig::default()
    };
    let run = run_sequence(&cfg, 0).unwrap();
    let again = replay(&run, TrackerConfig::multi_object(), Some(run.motion)).unwrap();
    assert_eq!(again.len(), run.frames.len());
    for (f, tracks) in run.frames.iter().zip(&again) {
        assert_eq!(&f.tracks, tracks);
    }
}
