//! Logs written by `McapRecorder` read back with the `mcap` crate (an independent reader):
//! topics, schemas, timestamps and decoded contents.
#![allow(clippy::unwrap_used, clippy::print_stdout)] // tests, benches and examples may

use nalgebra::{Isometry3, Vector3};
use prost::Message as _;
use seagrasp_record::{BoxAnnotation, EstimateRecord, McapRecorder};
use std::collections::BTreeMap;

fn temp(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("seagrasp-record-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

/// Writes two ticks, one frame and one estimate.
fn write_some(rec: &McapRecorder) {
    let frames = [
        Isometry3::new(Vector3::new(0.0, 0.0, 0.1), Vector3::z() * 0.3),
        Isometry3::new(Vector3::new(0.2, 0.0, 0.1), Vector3::y() * 0.5),
    ];
    rec.arm_state(0.02, &[0.1, 1.2, -1.4, 0.0], &[0.0; 4], 0.5, &frames, None)
        .unwrap();
    rec.arm_state(
        0.04,
        &[0.2, 1.1, -1.3, 0.1],
        &[0.5; 4],
        0.6,
        &frames,
        Some(&frames[1]),
    )
    .unwrap();
    let img = image::RgbImage::from_pixel(64, 48, image::Rgb([20, 90, 160]));
    rec.camera_frame(
        0.05,
        &img,
        &[BoxAnnotation {
            corners_px: [10.0, 12.0, 40.0, 30.0],
            label: "fish #3 0.91".into(),
            rgb: [1.0, 0.6, 0.0],
            class_id: "fish".into(),
            score: 0.91,
            track_id: Some(3),
        }],
    )
    .unwrap();
    rec.estimate(&EstimateRecord {
        t_s: 1.5,
        samples: 2,
        camera_position_m: [0.2, 0.0, 0.3],
        box_px: [320.0, 240.0, 100.0, 60.0],
        width_m: Some(0.18),
        height_m: Some(0.05),
        distance_m: Some(0.31),
        position_base_m: Some([0.33, 0.08, 0.02]),
    })
    .unwrap();
    rec.message(2.0, "grasp", "closing", false).unwrap();
}

/// Topic → (schema name, [(log time ns, payload)]).
type Read = BTreeMap<String, (String, Vec<(u64, Vec<u8>)>)>;

fn read(path: &std::path::Path) -> Read {
    let bytes = std::fs::read(path).unwrap();
    let mut out = Read::new();
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        let e = out.entry(m.channel.topic.clone()).or_insert_with(|| {
            (
                m.channel
                    .schema
                    .as_ref()
                    .map(|s| s.name.clone())
                    .unwrap_or_default(),
                vec![],
            )
        });
        e.1.push((m.log_time, m.data.to_vec()));
    }
    out
}

#[test]
fn a_finished_log_reads_back_with_foxglove_schemas_and_run_times() {
    let path = temp("finished.mcap");
    let rec = McapRecorder::create(&path).unwrap();
    write_some(&rec);
    rec.finish().unwrap();
    let r = read(&path);
    assert_eq!(r["/arm/joint_states"].0, "foxglove.JointStates");
    assert_eq!(r["/tf"].0, "foxglove.FrameTransforms");
    assert_eq!(r["/camera/image"].0, "foxglove.CompressedImage");
    assert_eq!(r["/camera/annotations"].0, "foxglove.ImageAnnotations");
    assert_eq!(r["/estimate"].0, "seagrasp.Estimate");
    assert_eq!(r["/mission/log"].0, "foxglove.Log");
    // Log times are the run's clock.
    let js = &r["/arm/joint_states"].1;
    assert_eq!(js.len(), 2);
    assert_eq!(js[0].0, 20_000_000);
    assert_eq!(js[1].0, 40_000_000);
    // Decoded contents match what went in.
    let m = foxglove::messages::JointStates::decode(js[1].1.as_slice()).unwrap();
    let names: Vec<&str> = m.joints.iter().map(|j| j.name.as_str()).collect();
    assert_eq!(names, ["q1", "q2", "q3", "q4", "gripper"]);
    assert_eq!(m.joints[2].position, Some(-1.3));
    assert_eq!(m.joints[4].position, Some(0.6));
    let tf = foxglove::messages::FrameTransforms::decode(r["/tf"].1[1].1.as_slice()).unwrap();
    assert_eq!(tf.transforms.len(), 3);
    assert_eq!(tf.transforms[2].child_frame_id, "camera_optical");
    let q = tf.transforms[0].rotation.unwrap();
    // Rotation 0.3 rad about z: (w, z) = (cos 0.15, sin 0.15).
    assert!((q.w - 0.15f64.cos()).abs() < 1e-12 && (q.z - 0.15f64.sin()).abs() < 1e-12);
    let img =
        foxglove::messages::CompressedImage::decode(r["/camera/image"].1[0].1.as_slice()).unwrap();
    assert_eq!(img.format, "jpeg");
    let decoded = image::load_from_memory(&img.data).unwrap().to_rgb8();
    assert_eq!((decoded.width(), decoded.height()), (64, 48));
    let px = decoded.get_pixel(30, 20).0;
    assert!(
        px.iter()
            .zip([20u8, 90, 160])
            .all(|(a, b)| a.abs_diff(b) <= 3),
        "{px:?}"
    );
    let ann =
        foxglove::messages::ImageAnnotations::decode(r["/camera/annotations"].1[0].1.as_slice())
            .unwrap();
    assert_eq!(ann.points[0].points.len(), 4);
    assert_eq!(ann.points[0].points[2].x, 40.0);
    assert_eq!(ann.texts[0].text, "fish #3 0.91");
    let est: serde_json::Value = serde_json::from_slice(&r["/estimate"].1[0].1).unwrap();
    assert_eq!(est["distance_m"], 0.31);
    assert_eq!(r["/estimate"].1[0].0, 1_500_000_000);
    // The summary section is there (an indexed, finished file).
    let bytes = std::fs::read(&path).unwrap();
    let summary = mcap::Summary::read(&bytes).unwrap().expect("summary");
    assert_eq!(summary.channels.len(), 6);
}

#[test]
fn a_run_that_fails_halfway_still_leaves_a_readable_log() {
    let path = temp("failed.mcap");
    let result = std::panic::catch_unwind(|| {
        let rec = McapRecorder::create(&path).unwrap();
        write_some(&rec);
        panic!("the mission failed halfway");
    });
    assert!(result.is_err());
    let r = read(&path);
    assert_eq!(r["/arm/joint_states"].1.len(), 2);
    assert_eq!(r["/mission/log"].1.len(), 1);
    let bytes = std::fs::read(&path).unwrap();
    assert!(mcap::Summary::read(&bytes).unwrap().is_some());
}

#[test]
fn bad_times_are_errors() {
    let path = temp("bad.mcap");
    let rec = McapRecorder::create(&path).unwrap();
    assert!(rec.message(f64::NAN, "x", "y", false).is_err());
    assert!(rec.message(-1.0, "x", "y", false).is_err());
    let e = McapRecorder::create(std::path::Path::new("/nonexistent-dir/x.mcap")).unwrap_err();
    assert!(e.to_string().contains("/nonexistent-dir/x.mcap"), "{e}");
}
