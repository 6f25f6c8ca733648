//! Logs written by `UvmsRecorder` read back with the `mcap` crate (an independent reader) and
//! decoded with prost: topics, schemas, log times and contents.
#![allow(clippy::unwrap_used, clippy::print_stdout)] // tests, benches and examples may

use foxglove::messages::{FrameTransforms, Log, PointCloud, SceneUpdate};
use nalgebra::{Isometry3, Point3, Vector3};
use prost::Message as _;
use seagrasp_record::{LogLevel, RecordError, TaskErrorsRecord, UvmsRecorder};
use std::collections::BTreeMap;

fn temp(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("seagrasp-record-uvms-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

/// Topic → (schema name, message encoding, [(log time ns, payload)]).
type Read = BTreeMap<String, (String, String, Vec<(u64, Vec<u8>)>)>;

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
                m.channel.message_encoding.clone(),
                vec![],
            )
        });
        e.2.push((m.log_time, m.data.to_vec()));
    }
    out
}

/// A unit tetrahedron in the object frame.
const TETRA: [[f64; 3]; 4] = [
    [0.0, 0.0, 0.0],
    [0.3, 0.0, 0.0],
    [0.0, 0.3, 0.0],
    [0.0, 0.0, 0.3],
];
const TETRA_TRIS: [[u32; 3]; 4] = [[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]];

fn nav() -> Isometry3<f64> {
    Isometry3::new(Vector3::new(2.0, -1.0, 1.5), Vector3::z() * 0.4)
}

fn truth_vehicle() -> Isometry3<f64> {
    Isometry3::new(Vector3::new(2.05, -0.98, 1.52), Vector3::z() * 0.41)
}

fn arm() -> Vec<Isometry3<f64>> {
    vec![
        Isometry3::identity(),
        Isometry3::new(Vector3::new(0.08, 0.0, 0.0), Vector3::x() * 0.5),
        Isometry3::new(Vector3::new(0.5, 0.0, 0.1), Vector3::y() * -0.3),
    ]
}

fn amphora_true() -> Isometry3<f64> {
    Isometry3::new(Vector3::new(4.0, 0.5, 3.2), Vector3::y() * 1.57)
}

fn write_some(rec: &mut UvmsRecorder) {
    rec.set_object_mesh(&TETRA, &TETRA_TRIS).unwrap();
    rec.set_hull([1.5, 1.0, 1.0], [0.1, 0.0, -0.05]);
    rec.log(0.0, LogLevel::Info, "phase: approach").unwrap();
    for k in 0..3 {
        let t = 0.1 * k as f64;
        rec.vehicle(
            t,
            &nav(),
            Some(&truth_vehicle()),
            &Isometry3::translation(0.7, 0.0, 0.4),
            &arm(),
            &Isometry3::new(Vector3::new(0.6, 0.0, 0.3), Vector3::y() * 1.2),
        )
        .unwrap();
        rec.thrusts(
            t,
            &[10.0 * k as f64, -5.0, 2.5, 0.0, 1.0],
            &[1.0, 2.0, 3.0, 0.1, 0.2, 0.3],
        )
        .unwrap();
    }
    rec.points(0.15, &[[4.0, 0.5, 3.3], [4.1, 0.55, 3.25]], None)
        .unwrap();
    rec.points(0.25, &[[3.9, 0.4, 3.4]], Some(&[0.75])).unwrap();
    let est = Isometry3::new(Vector3::new(4.02, 0.48, 3.21), Vector3::y() * 1.5);
    rec.object(0.2, None, Some(&amphora_true())).unwrap();
    rec.object(0.3, Some(&est), Some(&amphora_true())).unwrap();
    rec.tasks(&TaskErrorsRecord {
        t_s: 0.3,
        phase: "grasp".into(),
        claw_error_m: 0.012,
        claw_error_rad: 0.05,
        yaw_error_rad: -0.01,
        posture_error_rad: 0.2,
        active_limits: vec!["q2_upper".into()],
    })
    .unwrap();
    rec.log(0.3, LogLevel::Warning, "phase: grasp").unwrap();
}

fn f32_at(data: &[u8], offset: usize) -> f32 {
    f32::from_le_bytes(data[offset..offset + 4].try_into().unwrap())
}

#[test]
fn a_uvms_log_reads_back_with_its_schemas_and_contents() {
    let path = temp("uvms.mcap");
    let mut rec = UvmsRecorder::create(&path).unwrap();
    write_some(&mut rec);
    assert_eq!(rec.finish().unwrap(), path);
    let r = read(&path);
    let schemas: Vec<(&str, &str, &str)> = r
        .iter()
        .map(|(t, (s, enc, _))| (t.as_str(), s.as_str(), enc.as_str()))
        .collect();
    assert_eq!(
        schemas,
        [
            ("/amphora", "foxglove.SceneUpdate", "protobuf"),
            ("/control/tasks", "seagrasp.TaskErrors", "json"),
            ("/mission/log", "foxglove.Log", "protobuf"),
            ("/scan/points", "foxglove.PointCloud", "protobuf"),
            ("/tf", "foxglove.FrameTransforms", "protobuf"),
            ("/vehicle/thrusts", "seagrasp.Thrusts", "json"),
        ]
    );

    // /tf: the tree, in order, with the poses that went in.
    let tfs = &r["/tf"].2;
    assert_eq!(tfs.len(), 3);
    assert_eq!(tfs[2].0, 200_000_000);
    let tf = FrameTransforms::decode(tfs[1].1.as_slice()).unwrap();
    let edges: Vec<(&str, &str)> = tf
        .transforms
        .iter()
        .map(|t| (t.parent_frame_id.as_str(), t.child_frame_id.as_str()))
        .collect();
    assert_eq!(
        edges,
        [
            ("tank", "vehicle"),
            ("tank", "vehicle_true"),
            ("vehicle", "arm_base"),
            ("arm_base", "arm_0"),
            ("arm_base", "arm_1"),
            ("arm_base", "arm_2"),
            ("vehicle", "scanner"),
        ]
    );
    let v = &tf.transforms[0];
    let tr = v.translation.unwrap();
    assert_eq!((tr.x, tr.y, tr.z), (2.0, -1.0, 1.5));
    let q = v.rotation.unwrap();
    // 0.4 rad about z (down): (w, z) = (cos 0.2, sin 0.2).
    assert!((q.w - 0.2f64.cos()).abs() < 1e-12 && (q.z - 0.2f64.sin()).abs() < 1e-12);
    assert!(q.x.abs() < 1e-12 && q.y.abs() < 1e-12);
    assert_eq!(tf.transforms[1].translation.unwrap().x, 2.05);
    assert_eq!(tf.transforms[2].translation.unwrap().z, 0.4);
    let a1 = tf.transforms[4].rotation.unwrap();
    assert!((a1.w - 0.25f64.cos()).abs() < 1e-12 && (a1.x - 0.25f64.sin()).abs() < 1e-12);
    assert_eq!(tf.transforms[0].timestamp.unwrap().nsec(), 100_000_000);

    // /scan/points: float32 x, y, z (+ intensity), little-endian, frame tank.
    let clouds = &r["/scan/points"].2;
    assert_eq!(clouds[0].0, 150_000_000);
    let c = PointCloud::decode(clouds[0].1.as_slice()).unwrap();
    assert_eq!(c.frame_id, "tank");
    assert_eq!(c.point_stride, 12);
    let names: Vec<(&str, u32, i32)> = c
        .fields
        .iter()
        .map(|f| (f.name.as_str(), f.offset, f.r#type))
        .collect();
    // FLOAT32 = 7 in foxglove.PackedElementField.NumericType.
    assert_eq!(names, [("x", 0, 7), ("y", 4, 7), ("z", 8, 7)]);
    assert_eq!(c.data.len(), 24);
    assert_eq!(
        [
            f32_at(&c.data, 12),
            f32_at(&c.data, 16),
            f32_at(&c.data, 20)
        ],
        [4.1f32, 0.55, 3.25]
    );
    let c = PointCloud::decode(clouds[1].1.as_slice()).unwrap();
    assert_eq!(c.point_stride, 16);
    assert_eq!(c.fields[3].name, "intensity");
    assert_eq!(f32_at(&c.data, 12), 0.75);
    assert_eq!(f32_at(&c.data, 0), 3.9);

    // /amphora: first the truth alone (the estimate deleted), then both, plus the hull.
    let scenes = &r["/amphora"].2;
    assert_eq!(scenes.len(), 2);
    let s0 = SceneUpdate::decode(scenes[0].1.as_slice()).unwrap();
    assert_eq!(s0.deletions.len(), 1);
    assert_eq!(s0.deletions[0].id, "estimate");
    let ids0: Vec<&str> = s0.entities.iter().map(|e| e.id.as_str()).collect();
    assert_eq!(ids0, ["truth", "hull"]);
    let s1 = SceneUpdate::decode(scenes[1].1.as_slice()).unwrap();
    assert!(s1.deletions.is_empty());
    let by_id: BTreeMap<&str, _> = s1.entities.iter().map(|e| (e.id.as_str(), e)).collect();
    let est = by_id["estimate"];
    assert_eq!(est.frame_id, "tank");
    let tri = &est.triangles[0];
    assert_eq!(tri.points.len(), 4);
    assert_eq!(tri.points[3].z, 0.3);
    assert_eq!(tri.indices, [0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3]);
    let ec = tri.color.unwrap();
    assert!(
        ec.g > 0.5 && ec.r < 0.5 && ec.b < 0.5 && ec.a == 1.0,
        "{ec:?}"
    );
    let p = tri.pose.unwrap().position.unwrap();
    assert_eq!((p.x, p.y, p.z), (4.02, 0.48, 3.21));
    let truth = &by_id["truth"].triangles[0];
    let tc = truth.color.unwrap();
    assert!(tc.a < 1.0 && (tc.r - tc.g).abs() < 1e-9 && (tc.g - tc.b).abs() < 1e-9);
    // The truth's pose puts the mesh's vertex 1 where nalgebra does.
    let tp = truth.pose.unwrap();
    let (pos, o) = (tp.position.unwrap(), tp.orientation.unwrap());
    let iso = Isometry3::from_parts(
        nalgebra::Translation3::new(pos.x, pos.y, pos.z),
        nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(o.w, o.x, o.y, o.z)),
    );
    let v1 = iso * Point3::new(truth.points[1].x, truth.points[1].y, truth.points[1].z);
    let expect = amphora_true() * Point3::new(0.3, 0.0, 0.0);
    assert!((v1 - expect).norm() < 1e-12);
    let hull = by_id["hull"];
    assert_eq!(hull.frame_id, "vehicle");
    let cube = &hull.cubes[0];
    let size = cube.size.unwrap();
    assert_eq!((size.x, size.y, size.z), (1.5, 1.0, 1.0));
    assert_eq!(cube.pose.unwrap().position.unwrap().z, -0.05);

    // /vehicle/thrusts: JSON.
    let th = &r["/vehicle/thrusts"].2;
    assert_eq!(th.len(), 3);
    assert_eq!(th[2].0, 200_000_000);
    let j: serde_json::Value = serde_json::from_slice(&th[2].1).unwrap();
    assert_eq!(j["t_s"], 0.2);
    assert_eq!(
        j["thrust_n"],
        serde_json::json!([20.0, -5.0, 2.5, 0.0, 1.0])
    );
    assert_eq!(
        j["wrench"],
        serde_json::json!([1.0, 2.0, 3.0, 0.1, 0.2, 0.3])
    );

    // /control/tasks: JSON.
    let j: serde_json::Value = serde_json::from_slice(&r["/control/tasks"].2[0].1).unwrap();
    assert_eq!(j["phase"], "grasp");
    assert_eq!(j["claw_error_m"], 0.012);
    assert_eq!(j["yaw_error_rad"], -0.01);
    assert_eq!(j["active_limits"], serde_json::json!(["q2_upper"]));
    assert_eq!(r["/control/tasks"].2[0].0, 300_000_000);

    // /mission/log.
    let logs = &r["/mission/log"].2;
    let l = Log::decode(logs[1].1.as_slice()).unwrap();
    assert_eq!(l.message, "phase: grasp");
    assert_eq!(l.name, "mission");
    // WARNING = 3.
    assert_eq!(l.level, 3);
    assert_eq!(Log::decode(logs[0].1.as_slice()).unwrap().level, 2);

    let bytes = std::fs::read(&path).unwrap();
    let summary = mcap::Summary::read(&bytes).unwrap().expect("summary");
    assert_eq!(summary.channels.len(), 6);
}

#[test]
fn without_a_mesh_poses_are_spheres_and_without_truth_no_vehicle_true() {
    let path = temp("nomesh.mcap");
    let rec = UvmsRecorder::create(&path).unwrap();
    rec.object(1.0, Some(&amphora_true()), None).unwrap();
    rec.vehicle(
        1.0,
        &nav(),
        None,
        &Isometry3::identity(),
        &[],
        &Isometry3::identity(),
    )
    .unwrap();
    drop(rec);
    let r = read(&path);
    let s = SceneUpdate::decode(r["/amphora"].2[0].1.as_slice()).unwrap();
    assert_eq!(s.entities.len(), 1);
    assert_eq!(s.entities[0].id, "estimate");
    assert!(s.entities[0].triangles.is_empty());
    assert_eq!(s.entities[0].spheres.len(), 1);
    assert_eq!(s.deletions[0].id, "truth");
    let tf = FrameTransforms::decode(r["/tf"].2[0].1.as_slice()).unwrap();
    let children: Vec<&str> = tf
        .transforms
        .iter()
        .map(|t| t.child_frame_id.as_str())
        .collect();
    assert_eq!(children, ["vehicle", "arm_base", "scanner"]);
}

#[test]
fn a_uvms_run_that_fails_halfway_still_leaves_a_readable_log() {
    let path = temp("failed.mcap");
    let result = std::panic::catch_unwind(|| {
        let mut rec = UvmsRecorder::create(&path).unwrap();
        write_some(&mut rec);
        rec.flush().unwrap();
        panic!("the mission failed halfway");
    });
    assert!(result.is_err());
    let r = read(&path);
    assert_eq!(r["/vehicle/thrusts"].2.len(), 3);
    let bytes = std::fs::read(&path).unwrap();
    assert!(mcap::Summary::read(&bytes).unwrap().is_some());
}

#[test]
fn bad_inputs_are_errors() {
    let path = temp("bad.mcap");
    let mut rec = UvmsRecorder::create(&path).unwrap();
    assert!(matches!(
        rec.set_object_mesh(&TETRA, &[[0, 1, 4]]),
        Err(RecordError::BadMesh {
            index: 4,
            vertices: 4
        })
    ));
    assert!(matches!(
        rec.points(0.0, &[[0.0; 3]; 2], Some(&[1.0])),
        Err(RecordError::Length {
            expected: 2,
            got: 1,
            ..
        })
    ));
    assert!(matches!(
        rec.thrusts(f64::NAN, &[], &[0.0; 6]),
        Err(RecordError::BadTime { .. })
    ));
    assert!(rec.log(-1.0, LogLevel::Info, "x").is_err());
    let e = UvmsRecorder::create(std::path::Path::new("/nonexistent-dir/x.mcap")).unwrap_err();
    assert!(e.to_string().contains("/nonexistent-dir/x.mcap"), "{e}");
}
