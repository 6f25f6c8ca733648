//! The tracker on synthetic detection sequences, its camera-motion compensation against boxes
//! projected from 3-D geometry, and the MOT writer.
#![allow(clippy::unwrap_used, clippy::print_stdout)] // tests, benches and examples may

use seagrasp_experiments::detection as common;

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use seagrasp_geometry::{CameraModel, Pose};
use seagrasp_vision::mot::{parse_mot, write_mot, MotRow};
use seagrasp_vision::{
    BoxPx, Class, DepthPrior, Detection, TrackState, Tracker, TrackerConfig, VisionError,
    APPEARANCE_LEN,
};

fn det(
    u: f64,
    v: f64,
    w: f64,
    h: f64,
    confidence: f64,
    appearance_bin: Option<usize>,
) -> Detection {
    let mut appearance = [0.0f32; APPEARANCE_LEN];
    if let Some(k) = appearance_bin {
        appearance[k] = 1.0;
    }
    Detection {
        bbox: BoxPx::new(u, v, w, h),
        class: Class::Fish,
        confidence,
        appearance,
        outline: Vec::new(),
    }
}

fn tracker(n_init: u32, max_age: u32) -> Tracker {
    Tracker::new(TrackerConfig {
        n_init,
        max_age,
        ..TrackerConfig::default()
    })
    .expect("valid config")
}

#[test]
fn keeps_its_id_through_a_three_frame_occlusion() {
    let run = |max_age: u32| -> Vec<Vec<u64>> {
        let mut t = tracker(3, max_age);
        (1..=25)
            .map(|k| {
                let u = 100.0 + 3.0 * f64::from(k);
                let dets = if (11..=13).contains(&k) {
                    vec![]
                } else {
                    vec![det(u, 200.0, 60.0, 30.0, 0.9, Some(0))]
                };
                t.update(&dets).iter().map(|o| o.id).collect()
            })
            .collect()
    };
    let ids = run(5);
    // Frames are 1-based here: outputs from frame 3 (n_init = 3) on.
    assert!(ids[0].is_empty() && ids[1].is_empty());
    assert_eq!(ids[2], vec![1]);
    for (k, frame) in ids.iter().enumerate().skip(2) {
        let f = k + 1;
        if (11..=13).contains(&f) {
            assert!(
                frame.is_empty(),
                "frame {f}: nothing is reported while occluded"
            );
        } else {
            assert_eq!(frame, &vec![1], "frame {f}");
        }
    }
    // With max_age 2 the track dies during the occlusion; the object comes back as track 2,
    // reported after n_init hits again (frames 14, 15, 16).
    let ids = run(2);
    assert_eq!(ids[9], vec![1]);
    assert!(ids[13].is_empty() && ids[14].is_empty());
    assert_eq!(ids[15], vec![2]);
}

#[test]
fn two_crossing_objects_keep_their_ids() {
    for with_appearance in [true, false] {
        let mut t = tracker(2, 5);
        let mut id_of = [None, None];
        for k in 0..60 {
            let kf = f64::from(k);
            let truth = [(100.0 + 5.0 * kf, 200.0), (400.0 - 5.0 * kf, 212.0)];
            let bins = if with_appearance {
                [Some(0), Some(4)]
            } else {
                [None, None]
            };
            let dets: Vec<Detection> = truth
                .iter()
                .zip(bins)
                .map(|(&(u, v), b)| det(u, v, 60.0, 40.0, 0.9, b))
                .collect();
            let out = t.update(&dets);
            for (obj, &(u, v)) in truth.iter().enumerate() {
                let Some(o) = out.iter().min_by(|a, b| {
                    let da = (a.bbox.u_px - u).hypot(a.bbox.v_px - v);
                    let db = (b.bbox.u_px - u).hypot(b.bbox.v_px - v);
                    da.total_cmp(&db)
                }) else {
                    continue;
                };
                // Only score outputs that are clearly on this object (not at the crossing).
                if (o.bbox.u_px - u).hypot(o.bbox.v_px - v) > 3.0 {
                    continue;
                }
                match id_of[obj] {
                    None => id_of[obj] = Some(o.id),
                    Some(id) => assert_eq!(
                        id, o.id,
                        "frame {k}: object {obj} switched id (appearance cue {with_appearance})"
                    ),
                }
            }
        }
        assert!(id_of[0].is_some() && id_of[1].is_some() && id_of[0] != id_of[1]);
        // The paths crossed (frame 30) and both were tracked to the end.
        assert_eq!(t.tracks().len(), 2);
    }
}

#[test]
fn birth_and_death_timing() {
    let mut t = tracker(3, 4);
    let d = det(300.0, 200.0, 50.0, 50.0, 0.9, Some(1));
    let mut outputs = Vec::new();
    for frame in 1..=20u32 {
        let dets = if frame <= 10 { vec![d.clone()] } else { vec![] };
        let out = t.update(&dets);
        outputs.push(out.len());
        let live = t.tracks().len();
        match frame {
            1 | 2 => {
                assert_eq!(live, 1);
                assert_eq!(t.tracks()[0].state, TrackState::Tentative);
            }
            3..=10 => assert_eq!(out.len(), 1, "frame {frame}"),
            // Coasting: 1..=4 misses are allowed …
            11..=14 => {
                assert_eq!(live, 1, "frame {frame}");
                assert_eq!(t.tracks()[0].misses, frame - 10);
            }
            // … the fifth kills it.
            _ => assert_eq!(live, 0, "frame {frame}"),
        }
    }
    assert_eq!(outputs[..10], [0, 0, 1, 1, 1, 1, 1, 1, 1, 1]);
    // A tentative track that misses once is dropped; the next detection starts track 2.
    let mut t = tracker(3, 4);
    t.update(std::slice::from_ref(&d));
    t.update(std::slice::from_ref(&d));
    t.update(&[]);
    assert!(t.tracks().is_empty());
    t.update(std::slice::from_ref(&d));
    assert_eq!(t.tracks()[0].id, 2);
    assert!(t.update(std::slice::from_ref(&d)).is_empty());
    assert_eq!(t.update(std::slice::from_ref(&d))[0].id, 2);
}

#[test]
fn bytetrack_second_stage_recovers_low_confidence_detections() {
    let run = |two_stage: bool| {
        let mut t = Tracker::new(TrackerConfig {
            two_stage,
            n_init: 2,
            ..TrackerConfig::default()
        })
        .expect("config");
        let mut reported = Vec::new();
        for k in 1..=12 {
            let u = 200.0 + 4.0 * f64::from(k);
            // Frames 6–9: the detector is unsure (partly hidden object).
            let conf = if (6..=9).contains(&k) { 0.3 } else { 0.9 };
            let mut dets = vec![det(u, 150.0, 80.0, 40.0, conf, Some(2))];
            // A low-confidence detection far from any track never starts one.
            dets.push(det(550.0, 400.0, 30.0, 30.0, 0.3, Some(2)));
            let out = t.update(&dets);
            reported.push(out.iter().map(|o| (o.id, o.bbox.u_px)).collect::<Vec<_>>());
        }
        (reported, t)
    };
    let (with, t) = run(true);
    for (k, frame) in with.iter().enumerate().skip(1) {
        assert_eq!(frame.len(), 1, "frame {}: {frame:?}", k + 1);
        assert_eq!(frame[0].0, 1);
        let u = 200.0 + 4.0 * (k as f64 + 1.0);
        assert!(
            (frame[0].1 - u).abs() < 2.0,
            "frame {}: u {} vs {u}",
            k + 1,
            frame[0].1
        );
    }
    assert_eq!(t.tracks().len(), 1, "no track from the stray low detection");
    let (without, _) = run(false);
    for (k, frame) in without.iter().enumerate().take(9).skip(5) {
        assert!(frame.is_empty(), "SORT-style: frame {} unmatched", k + 1);
    }
    // The object is picked up again by the same track once confident.
    assert_eq!(without[9].first().map(|o| o.0), Some(1));
}

/// The simulator's default camera (with its barrel distortion).
fn camera() -> CameraModel {
    seagrasp_sim::CameraConfig::default().model
}

/// Box of the projections of `points` (world) seen from `world_from_optical`.
fn true_box(cam: &CameraModel, world_from_optical: &Pose, points: &[Point3<f64>]) -> BoxPx {
    let inv = world_from_optical.inverse();
    BoxPx::enclosing(points.iter().map(|p| {
        let q = cam.project(&(inv * p)).expect("in front");
        (q.x, q.y)
    }))
    .expect("points")
}

fn max_edge_error(a: &BoxPx, b: &BoxPx) -> f64 {
    a.corners()
        .iter()
        .zip(b.corners())
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

/// Tracks `points` from a static camera for 5 frames, then moves the camera by
/// `prev_from_curr` and compares the compensated and uncompensated predictions with the true
/// new box. Returns (compensated error, uncompensated error), max over the four edges, px.
fn compensation_errors(
    points: &[Point3<f64>],
    world_from_prev: &Pose,
    prev_from_curr: &Pose,
    depth: Option<f64>,
) -> (f64, f64) {
    compensation_errors_with(
        points,
        world_from_prev,
        prev_from_curr,
        depth,
        DepthPrior::Infinite,
        Outline::None,
    )
}

/// What outline the synthetic detections carry.
#[derive(Clone)]
enum Outline {
    None,
    /// The convex hull of the projected points.
    GroundTruth,
    Given(Vec<[f32; 2]>),
}

/// Convex hull of the projections of `points`, normalised to their box.
fn true_outline(
    cam: &CameraModel,
    world_from_optical: &Pose,
    points: &[Point3<f64>],
) -> Vec<[f32; 2]> {
    let inv = world_from_optical.inverse();
    let px: Vec<imageproc::point::Point<f64>> = points
        .iter()
        .map(|p| {
            let q = cam.project(&(inv * p)).expect("in front");
            imageproc::point::Point::new(q.x, q.y)
        })
        .collect();
    let b = true_box(cam, world_from_optical, points);
    imageproc::geometry::convex_hull(px)
        .iter()
        .map(|p| {
            [
                ((p.x - b.u_px) / (0.5 * b.w_px)) as f32,
                ((p.y - b.v_px) / (0.5 * b.h_px)) as f32,
            ]
        })
        .collect()
}

/// As [`compensation_errors`], with a depth prior and an outline on the detections.
fn compensation_errors_with(
    points: &[Point3<f64>],
    world_from_prev: &Pose,
    prev_from_curr: &Pose,
    depth: Option<f64>,
    prior: DepthPrior,
    outline: Outline,
) -> (f64, f64) {
    let cam = camera();
    let mut t = tracker(1, 5);
    let b0 = true_box(&cam, world_from_prev, points);
    let outline = match outline {
        Outline::None => Vec::new(),
        Outline::GroundTruth => true_outline(&cam, world_from_prev, points),
        Outline::Given(o) => o,
    };
    for _ in 0..5 {
        t.update(&[Detection {
            bbox: b0,
            class: Class::Fish,
            confidence: 0.9,
            appearance: [0.0; APPEARANCE_LEN],
            outline: outline.clone(),
        }]);
    }
    let id = t.tracks()[0].id;
    if let Some(d) = depth {
        t.set_track_depth(id, d).expect("track exists");
    }
    let uncompensated = t.predictions()[0].1;
    assert_eq!(t.apply_camera_motion_with(prev_from_curr, &cam, prior), 0);
    let compensated = t.predictions()[0].1;
    let b1 = true_box(&cam, &(world_from_prev * prev_from_curr), points);
    (
        max_edge_error(&compensated, &b1),
        max_edge_error(&uncompensated, &b1),
    )
}

fn fish_points(x: f64, y: f64, yaw: f64) -> Vec<Point3<f64>> {
    let mesh = seagrasp_sim::TriMesh::fish(0.25).expect("fish");
    let pose = Isometry3::new(Vector3::new(x, y, 0.0), Vector3::z() * yaw);
    mesh.positions.iter().map(|p| pose * p).collect()
}

fn rotation(roll: f64, pitch: f64, yaw: f64) -> Pose {
    Pose::from_parts(
        Translation3::identity(),
        UnitQuaternion::from_euler_angles(roll, pitch, yaw),
    )
}

#[test]
fn camera_rotation_compensation_lands_within_a_pixel() {
    let world_from_prev =
        common::look_at(Vector3::new(0.0, 0.1, 0.55), Vector3::new(0.6, 0.0, 0.0));
    let fish = fish_points(0.6, 0.05, 0.4);
    // Pan and tilt by a few degrees (rotations about the optical y and x axes).
    for (pitch_x, pan_y) in [(0.0, 3.0), (2.5, 0.0), (-2.0, 3.5)] {
        let r = rotation(f64::to_radians(pitch_x), f64::to_radians(pan_y), 0.0);
        let (comp, raw) = compensation_errors(&fish, &world_from_prev, &r, None);
        eprintln!("fish, tilt {pitch_x}° pan {pan_y}°: compensated {comp:.3} px, uncompensated {raw:.1} px");
        assert!(comp < 1.0, "compensated error {comp} px");
        assert!(raw > 15.0, "uncompensated error {raw} px");
    }
    // Rolls about the optical axis: a box alone cannot say which diagonal the fish lies along;
    // its outline (here the convex hull of the projected mesh) can.
    for roll in [3.0f64, -4.0] {
        let r = rotation(
            f64::to_radians(1.0),
            f64::to_radians(-1.5),
            f64::to_radians(roll),
        );
        let (comp, raw) = compensation_errors_with(
            &fish,
            &world_from_prev,
            &r,
            None,
            DepthPrior::Infinite,
            Outline::GroundTruth,
        );
        let (box_only, _) = compensation_errors(&fish, &world_from_prev, &r, None);
        eprintln!("fish, roll {roll}° + tilt + pan: with outline {comp:.3} px, box only {box_only:.2} px, uncompensated {raw:.1} px");
        assert!(comp < 1.0 && raw > 15.0, "{comp} {raw}");
    }
    // Without an outline, a round object (a 3 cm ball near the image centre): the box of the
    // warped inscribed ellipse is the true box.
    let ball: Vec<Point3<f64>> = seagrasp_sim::TriMesh::uv_sphere(0.03, 48, 24)
        .positions
        .iter()
        .map(|p| p + Vector3::new(0.62, 0.02, 0.03))
        .collect();
    let r = rotation(
        f64::to_radians(2.0),
        f64::to_radians(-2.0),
        f64::to_radians(4.0),
    );
    let (comp, raw) = compensation_errors(&ball, &world_from_prev, &r, None);
    eprintln!("ball, roll 4° + tilt + pan: compensated {comp:.3} px, uncompensated {raw:.1} px");
    assert!(comp < 1.0 && raw > 15.0, "{comp} {raw}");
}

#[test]
fn camera_motion_from_the_arms_kinematics() {
    // SeaArm-2 looking at a 0.25 m fish on the floor, then joint 1 turned by 2°: the camera
    // rotates about the base axis and translates (it is not on that axis), so depth matters.
    let mut scene = seagrasp_sim::Scene::empty("cmc");
    scene
        .add_fish("fish", 0.25, 0.45, 0.05, 0.6, true)
        .expect("fish");
    let (q0, t0) = common::arm_view_within(&scene, 0, 0.3, 0.8).expect("an arm pose sees the fish");
    let mut q1 = q0.clone();
    q1[0] += f64::to_radians(2.0);
    let t1 = common::arm_camera_pose(&scene, &q1).expect("kinematics");
    let prev_from_curr = t0.inverse() * t1;
    let fish = &scene.objects[0];
    let points: Vec<Point3<f64>> = fish.mesh.positions.iter().map(|p| fish.pose * p).collect();
    // The fish's centre depth in the first camera frame (a range estimate would give it).
    let centre = fish.pose * Point3::new(0.0, 0.0, 0.01);
    let depth = (t0.inverse() * centre).z;
    let (with_depth, raw) = compensation_errors(&points, &t0, &prev_from_curr, Some(depth));
    let (rot_only, _) = compensation_errors(&points, &t0, &prev_from_curr, None);
    // The floor under the fish, raised to its mid-height, in the first camera frame.
    let aabb = fish.mesh.aabb();
    let height = 0.5 * (aabb.min.z + aabb.max.z) + fish.pose.translation.z;
    let floor = DepthPrior::horizontal_plane(&t0, height);
    let (floor_box_only, _) =
        compensation_errors_with(&points, &t0, &prev_from_curr, None, floor, Outline::None);
    let (floor_true_outline, _) = compensation_errors_with(
        &points,
        &t0,
        &prev_from_curr,
        None,
        floor,
        Outline::GroundTruth,
    );
    // The outline as the detector measures it on the rendered frame.
    let mut renderer = seagrasp_sim::Renderer::new(scene.camera).expect("camera");
    let img = renderer.render(&scene, &t0, 1);
    let mut det = seagrasp_vision::ClassicalDetector::default();
    use seagrasp_vision::Detector;
    let detected = det
        .detect(&img)
        .expect("detect")
        .into_iter()
        .next()
        .expect("the fish is detected");
    let (floor_detected_outline, _) = compensation_errors_with(
        &points,
        &t0,
        &prev_from_curr,
        None,
        floor,
        Outline::Given(detected.outline.clone()),
    );
    // The joint-1 turn is mostly a roll about the tilted camera's optical axis.
    let x_axis = prev_from_curr.rotation * Vector3::x();
    let roll_deg = x_axis.y.atan2(x_axis.x).to_degrees();
    eprintln!(
        "q {q0:?}, joint 1 + 2° (image roll {roll_deg:.2}°): uncompensated {raw:.1} px; rotation only {rot_only:.2} px; one depth ({depth:.3} m) {with_depth:.3} px; floor plane: box only {floor_box_only:.3} px, true outline {floor_true_outline:.3} px, detector's outline ({} vertices) {floor_detected_outline:.3} px",
        detected.outline.len()
    );
    assert!(raw > 15.0, "uncompensated {raw}");
    // The translation matters: a depth or the floor plane removes most of what rotation-only
    // compensation leaves.
    assert!(
        with_depth < 0.35 * rot_only,
        "a depth helps: {with_depth} vs {rot_only}"
    );
    assert!(floor_box_only < 0.35 * rot_only, "the floor plane helps");
    // Under roll a box alone is transported only approximately; with the outline it lands
    // within a pixel.
    assert!(floor_box_only < 4.0, "box only {floor_box_only} px");
    assert!(
        floor_true_outline < 1.0,
        "true outline {floor_true_outline} px"
    );
    assert!(
        floor_detected_outline < 1.5,
        "detector's outline {floor_detected_outline} px"
    );
}

#[test]
fn mot_round_trip() {
    let mut t = tracker(2, 3);
    let mut rows = Vec::new();
    for frame in 1..=10u32 {
        let k = f64::from(frame);
        let dets = [
            det(100.0 + 2.5 * k, 80.0, 40.0, 20.0, 0.875, Some(0)),
            det(300.0, 200.0 + 1.25 * k, 33.3, 61.7, 0.6, Some(4)),
        ];
        for o in t.update(&dets) {
            rows.push(MotRow::from_track(frame, &o));
        }
    }
    assert_eq!(rows.len(), 18, "two tracks reported from frame 2 on");
    let mut buf = Vec::new();
    write_mot(&mut buf, &rows).expect("write");
    let text = String::from_utf8(buf).expect("utf-8");
    let first = text.lines().next().expect("a line");
    let fields: Vec<&str> = first.split(',').collect();
    assert_eq!(fields.len(), 10);
    assert_eq!(fields[0], "2");
    assert_eq!(&fields[7..], ["-1", "-1", "-1"]);
    let back = parse_mot(&text).expect("parse");
    assert_eq!(back.len(), rows.len());
    for (a, b) in rows.iter().zip(&back) {
        assert_eq!((a.frame, a.id), (b.frame, b.id));
        assert_eq!(a.bbox.left(), b.bbox.left());
        assert_eq!(a.bbox.top(), b.bbox.top());
        assert_eq!(a.bbox.w_px, b.bbox.w_px);
        assert_eq!(a.bbox.h_px, b.bbox.h_px);
        assert_eq!(a.confidence, b.confidence);
    }
    // Hand-written MOT16 lines parse too; bad lines are reported by number.
    let ok = parse_mot("1,7,10.5,20,30,40,0.9,-1,-1,-1\n\n3,8,0,0,1,1,1\n").expect("parse");
    assert_eq!(ok.len(), 2);
    assert_eq!(ok[0].bbox.corners(), [10.5, 20.0, 40.5, 60.0]);
    for (text, line) in [
        ("1,1,0,0,1,1,1\n0,1,0,0,1,1,1\n", 2),
        ("1,1,0,0,1\n", 1),
        ("1,1,0,zero,1,1,1\n", 1),
        ("1,1,0,0,-1,1,1\n", 1),
    ] {
        match parse_mot(text) {
            Err(VisionError::MotParse { line: l, .. }) => assert_eq!(l, line, "{text:?}"),
            other => panic!("{text:?}: {other:?}"),
        }
    }
    let bad = [MotRow {
        frame: 0,
        ..rows[0]
    }];
    assert!(write_mot(&mut Vec::new(), &bad).is_err());
}

#[test]
fn depth_prior_is_validated() {
    assert!(Tracker::new(TrackerConfig {
        depth_prior: DepthPrior::Depth(-1.0),
        ..TrackerConfig::default()
    })
    .is_err());
    assert!(Tracker::new(TrackerConfig {
        low_confidence: 0.8,
        high_confidence: 0.5,
        ..TrackerConfig::default()
    })
    .is_err());
    let mut t = tracker(1, 1);
    assert!(matches!(
        t.set_track_depth(99, 1.0),
        Err(VisionError::UnknownTrack { id: 99 })
    ));
}

#[test]
fn size_latency_when_an_object_is_revealed() {
    // Paper 1 §VII: in Search mode the box grows as more of the object enters the view, and the
    // tracker lags. A box that jumps from 60 to 120 px wide (and stays): frames until the
    // tracked width is within 10 % of the new width.
    let mut t = tracker(1, 5);
    for _ in 0..10 {
        t.update(&[det(300.0, 200.0, 60.0, 30.0, 0.9, Some(0))]);
    }
    let mut frames = None;
    for k in 1..=30 {
        // The box grows to the right: its centre moves by half the growth.
        let out = t.update(&[det(330.0, 200.0, 120.0, 30.0, 0.9, Some(0))]);
        assert_eq!(out.len(), 1, "the grown box is still associated (IoU 0.5)");
        if frames.is_none() && (out[0].bbox.w_px - 120.0).abs() <= 12.0 {
            frames = Some(k);
        }
    }
    let frames = frames.expect("converges");
    eprintln!("width within 10 % of a doubled box after {frames} frame(s)");
    assert!(frames <= 3, "latency {frames} frames");
}

/// Stage 3 (OC-SORT's observation-centric recovery): an object that moved 10 px a frame stops
/// behind an occluder and comes back where it was last seen. Its coasting prediction has
/// run on by 10 px a frame: after 5 hidden frames the prediction is 60 px ahead of the 60 px
/// wide box, IoU 0 with the detection, so the plain tracker starts track 2; matched by its
/// last observed box (IoU 1), the track keeps its id.
#[test]
fn recovery_refinds_a_track_by_its_last_observed_box() {
    let run = |recovery: Option<f64>| -> Vec<Vec<u64>> {
        let mut t = Tracker::new(TrackerConfig {
            recovery_min_iou: recovery,
            appearance: false,
            ..TrackerConfig::default()
        })
        .unwrap();
        (1..=20)
            .map(|k| {
                let u = 100.0 + 10.0 * f64::from(k.min(10));
                let dets = if (11..=15).contains(&k) {
                    vec![]
                } else {
                    vec![det(u, 200.0, 60.0, 30.0, 0.9, None)]
                };
                t.update(&dets).iter().map(|o| o.id).collect()
            })
            .collect()
    };
    let plain = run(None);
    assert_eq!(plain[9], vec![1]);
    // Frame 16: the detection is back; the plain tracker's new track is tentative for
    // n_init = 3 frames, then reported as 2.
    assert_eq!(plain[18], vec![2], "{plain:?}");
    let recovered = run(Some(0.3));
    for (k, ids) in recovered.iter().enumerate().skip(15) {
        assert_eq!(ids, &vec![1], "frame {}: {recovered:?}", k + 1);
    }
}

/// Damping the coasting rates to zero keeps a hidden track where it was last seen.
#[test]
fn coast_velocity_decay_zero_stops_a_hidden_track() {
    let mut t = Tracker::new(TrackerConfig {
        coast_velocity_decay: 0.0,
        appearance: false,
        ..TrackerConfig::default()
    })
    .unwrap();
    for k in 1..=10 {
        t.update(&[det(
            100.0 + 10.0 * f64::from(k),
            200.0,
            60.0,
            30.0,
            0.9,
            None,
        )]);
    }
    let after_hit = t.tracks()[0].filter.bbox().u_px;
    t.update(&[]);
    // The miss predicted one frame on (with the learnt rate), then zeroed the rate: the next
    // misses stay put.
    let after_miss = t.tracks()[0].filter.bbox().u_px;
    assert!(after_miss > after_hit + 5.0, "{after_hit} -> {after_miss}");
    for _ in 0..4 {
        t.update(&[]);
    }
    let later = t.tracks()[0].filter.bbox().u_px;
    assert!((later - after_miss).abs() < 1e-9, "{after_miss} -> {later}");
    assert!(Tracker::new(TrackerConfig {
        coast_velocity_decay: 1.5,
        ..TrackerConfig::default()
    })
    .is_err());
}
