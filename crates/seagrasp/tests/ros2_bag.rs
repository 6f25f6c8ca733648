//! `demo --log-profile ros2`: the run's folder is a rosbag2 bag (MCAP with ROS 2 message
//! definitions and CDR, `metadata.yaml`), read message by message by two independent readers
//! (`rosbags` with ROS 2 Humble's own type definitions, and `mcap-ros2-support`) through
//! `tests/ros2_bag_check.py`; both missions (the grasp: images, detections, joints, tf; the
//! amphora: point clouds, poses).
#![allow(clippy::unwrap_used, clippy::print_stdout)] // tests, benches and examples may

mod common;

use common::{python_with, seagrasp};
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Command;

fn out_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("seagrasp-ros2-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// Topic → count from `metadata.yaml` (the few lines of it this needs).
fn metadata_counts(dir: &Path) -> Vec<(String, u64)> {
    let text = std::fs::read_to_string(dir.join("metadata.yaml")).unwrap();
    let mut out = Vec::new();
    let mut topic = None;
    for line in text.lines().map(str::trim) {
        if let Some(t) = line.strip_prefix("name: ") {
            topic = Some(t.to_owned());
        } else if let Some(n) = line.strip_prefix("message_count: ") {
            if let Some(t) = topic.take() {
                out.push((t, n.parse().unwrap()));
            }
        }
    }
    out
}

/// The MCAP header's profile and every channel's schema encoding, read with the `mcap` crate.
fn mcap_profile(dir: &Path) -> (String, Vec<(String, String, String)>) {
    let bytes = std::fs::read(dir.join("run.mcap")).unwrap();
    let mut profile = String::new();
    for rec in mcap::read::LinearReader::new(&bytes).unwrap() {
        if let mcap::records::Record::Header(h) = rec.unwrap() {
            profile = h.profile;
            break;
        }
    }
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    let channels = summary
        .channels
        .values()
        .map(|c| {
            let s = c.schema.as_ref().unwrap();
            (
                c.topic.clone(),
                s.encoding.clone(),
                c.message_encoding.clone(),
            )
        })
        .collect();
    (profile, channels)
}

fn check(dir: &Path, py: &Path, expect: &[&str]) -> Value {
    let (profile, channels) = mcap_profile(dir);
    assert_eq!(profile, "ros2");
    for (topic, schema, encoding) in &channels {
        assert_eq!(
            (schema.as_str(), encoding.as_str()),
            ("ros2msg", "cdr"),
            "{topic}"
        );
    }
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/ros2_bag_check.py");
    let out = Command::new(py).arg(script).arg(dir).output().unwrap();
    assert!(
        out.status.success(),
        "the readers refused the bag: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    let meta = metadata_counts(dir);
    let mut total = 0;
    for (topic, n) in &meta {
        let t = &v["topics"][topic];
        println!(
            "{topic} ({}): {n} messages",
            t["type"].as_str().unwrap_or("?")
        );
        // rosbags decoded each with Humble's definitions; mcap-ros2-support with the bag's.
        assert_eq!(t["count"].as_u64(), Some(*n), "{topic}");
        assert_eq!(t["mcap_ros2"].as_u64().unwrap_or(0), *n, "{topic}");
        total += n;
    }
    assert_eq!(v["metadata_message_count"].as_u64(), Some(total));
    for topic in expect {
        assert!(
            meta.iter().any(|(t, n)| t == topic && *n > 0),
            "{topic} has messages"
        );
    }
    v
}

#[test]
fn a_ros2_demo_is_a_bag_the_independent_readers_decode_message_by_message() {
    let Some(py) = python_with(
        "a_ros2_demo_is_a_bag_the_independent_readers_decode_message_by_message",
        "rosbags, mcap_ros2",
    ) else {
        return;
    };
    let bag = |name: &str, mission: &str, expect: &[&str], count: &str| {
        let dir = out_dir(name);
        let d = dir.to_str().unwrap();
        let run = seagrasp(&[
            "demo",
            "--mission",
            mission,
            "--out",
            d,
            "--log-profile",
            "ros2",
        ]);
        assert!(
            run.status.success(),
            "{}",
            String::from_utf8_lossy(&run.stderr)
        );
        let v = check(&dir, &py, expect);
        std::fs::remove_dir_all(&dir).unwrap();
        v["checks"][count].as_u64().unwrap()
    };
    let grasp = [
        "/camera/image/compressed",
        "/camera/detections",
        "/joint_states",
        "/tf",
        "/estimate",
        "/rosout",
    ];
    assert!(bag("grasp", "grasp", &grasp, "boxes") > 0);
    let amphora = [
        "/tf",
        "/scan/points",
        "/amphora/estimate",
        "/amphora/truth",
        "/rosout",
    ];
    assert!(bag("amphora", "amphora", &amphora, "points") > 1000);
}

#[test]
fn an_unknown_log_profile_is_refused() {
    common::fails_cleanly(
        &["demo", "--out", "/tmp/never", "--log-profile", "ros1"],
        &["ros1", "foxglove or ros2"],
    );
}
