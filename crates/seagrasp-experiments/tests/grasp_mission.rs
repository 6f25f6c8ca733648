//! The whole grasp mission on the simulator, with a minimal pixel-based perception (saturated
//! blue blob → box and principal axis) standing in for seagrasp-vision, and seagrasp's range
//! estimator. Judged by the simulator's geometric grasp rule.
#![allow(clippy::unwrap_used, clippy::print_stdout)] // tests, benches and examples may

use seagrasp_arm::ArmModel;
use seagrasp_geometry::CameraModel;
use seagrasp_hal::Frame;
use seagrasp_mission::grasp::{
    run_grasp_mission, GraspConfig, NoObserver, Perception, PerceptionError, Sighting,
};
use seagrasp_ranging::{undistort_box, BoxPx, ObjectModel, SeagraspConfig, SeagraspEstimator};
use seagrasp_sim::{Scene, SimConfig, SimWorld};
use std::sync::Arc;

/// Finds the blue fish by colour: pixels whose blue exceeds red and green by a margin; box from
/// the blob's extent, orientation from its second moments. One object, track id 1.
struct BlueBlob;

impl Perception for BlueBlob {
    fn perceive(
        &mut self,
        frame: &Frame,
        camera: &CameraModel,
    ) -> Result<Vec<Sighting>, PerceptionError> {
        let (mut n, mut su, mut sv, mut suu, mut svv, mut suv) = (0.0f64, 0.0, 0.0, 0.0, 0.0, 0.0);
        let (mut umin, mut umax, mut vmin, mut vmax) = (u32::MAX, 0, u32::MAX, 0);
        for (u, v, p) in frame.image.enumerate_pixels() {
            let (r, g, b) = (i32::from(p[0]), i32::from(p[1]), i32::from(p[2]));
            if b - r.max(g) > 40 && b > 90 {
                n += 1.0;
                let (fu, fv) = (f64::from(u), f64::from(v));
                su += fu;
                sv += fv;
                suu += fu * fu;
                svv += fv * fv;
                suv += fu * fv;
                umin = umin.min(u);
                umax = umax.max(u);
                vmin = vmin.min(v);
                vmax = vmax.max(v);
            }
        }
        if n < 80.0 {
            return Ok(vec![]);
        }
        let (mu, mv) = (su / n, sv / n);
        let (cuu, cvv, cuv) = (suu / n - mu * mu, svv / n - mv * mv, suv / n - mu * mv);
        let orientation = 0.5 * (2.0 * cuv).atan2(cuu - cvv);
        let raw = BoxPx::from_corners(
            f64::from(umin) - 0.5,
            f64::from(vmin) - 0.5,
            f64::from(umax) + 0.5,
            f64::from(vmax) + 0.5,
        );
        let box_px = undistort_box(camera, &raw)?;
        Ok(vec![Sighting {
            track_id: 1,
            label: "fish".into(),
            box_px,
            confidence: 0.9,
            orientation_rad: Some(orientation),
        }])
    }
}

fn run(x: f64, y: f64, yaw: f64, seed: u64) -> (bool, String) {
    run_with(x, y, yaw, seed, &mut BlueBlob, false)
}

fn run_with<V: Perception>(
    x: f64,
    y: f64,
    yaw: f64,
    seed: u64,
    perception: &mut V,
    skeleton: bool,
) -> (bool, String) {
    let mut scene = Scene::empty("one fish");
    if skeleton {
        scene.add_skeleton("fish", 0.2, x, y, yaw, false).unwrap();
    } else {
        scene.add_fish("fish", 0.2, x, y, yaw, false).unwrap();
    }
    let model = Arc::new(ArmModel::seaarm2());
    let config = SimConfig {
        seed,
        initial_q_rad: vec![0.0, 1.2, -1.5, 0.0],
        ..SimConfig::default()
    };
    let mut world = SimWorld::new(scene, model.clone(), config).unwrap();
    let camera = world.scene().camera.model;
    // Detector boxes of a 3-D fish seen obliquely are not exact pinhole boxes: model their
    // error as 4 px.
    let est_cfg = SeagraspConfig {
        noise: seagrasp_ranging::NoiseModel::isotropic(4.0),
        object_model: ObjectModel::on_base_floor(),
        ..SeagraspConfig::default()
    };
    let mut est = SeagraspEstimator::new(&camera, est_cfg).unwrap();
    let mut held_during = false;
    let cfg = GraspConfig::default();
    let result = run_grasp_mission(&mut world, &model, &cfg, perception, &mut est, NoObserver);
    let _ = &mut held_during;
    if let Err(f) = &result {
        let s = &f.log.samples;
        let p = seagrasp_ranging::paper_estimate(&camera, &Default::default(), s);
        let e = seagrasp_ranging::seagrasp_estimate(&camera, &est_cfg, s);
        eprintln!("paper {p:?}\nseagrasp {e:?}");
        for x in s {
            eprintln!(
                "axis {:?} at {:?} box {:?}",
                (x.base_from_camera.rotation * nalgebra::Vector3::x()).as_slice(),
                x.base_from_camera.translation.vector.as_slice(),
                x.box_px
            );
        }
        let gt = world.ground_truth();
        eprintln!(
            "true optical axis (world) {:?} at {:?}",
            (gt.world_from_optical.rotation * nalgebra::Vector3::z()).as_slice(),
            gt.world_from_optical.translation.vector.as_slice()
        );
        let fishp = world.scene().objects[0].pose.translation.vector;
        eprintln!("fish at {fishp:?}");
    }
    // Whatever the outcome, nothing of the arm touched the floor or an object it should not
    // have (the simulator's referee, on ground truth).
    let referee = world.referee().clone();
    assert_eq!(referee.collisions, 0, "{:?}", referee.collision_examples);
    assert_eq!(
        referee.invalid_commands, 0,
        "{:?}",
        referee.invalid_command_examples
    );
    let truth = world.ground_truth();
    let summary = match &result {
        Ok(log) => format!(
            "ok: target {:?} yaw {:?} closed {:?} samples {}",
            log.grasp_target_base_m,
            log.grasp_yaw_rad,
            log.closed_at_rad,
            log.samples.len()
        ),
        Err(f) => format!(
            "error {} (samples {:?}, est {:?}, target {:?})",
            f.error,
            f.log
                .samples
                .iter()
                .map(|s| (
                    s.base_from_camera.translation.vector.as_slice().to_vec(),
                    s.box_px
                ))
                .collect::<Vec<_>>(),
            f.log.estimated_distance_m,
            f.log.grasp_target_base_m
        ),
    };
    // Success: the fish ended up near the deposit side (moved far from where it lay).
    let p = truth.objects[0].pose.translation.vector;
    let moved = ((p.x - x).powi(2) + (p.y - y).powi(2)).sqrt();
    (
        result.is_ok() && moved > 0.15,
        format!("{summary}; fish now at {p:?}, moved {moved:.3} m"),
    )
}

#[test]
fn grasps_and_retrieves_a_fish_in_front() {
    let (ok, msg) = run(0.34, 0.02, 1.4, 1);
    eprintln!("{msg}");
    assert!(ok, "{msg}");
}

/// How many of `grasps_fish_at_several_poses`' five poses grasp: (0.30, 0.05, 0.3) and
/// (0.38, 0, 1.0); the planner refuses the other three, whose clear grasps would press a finger
/// 4–45 mm into the floor.
const MIN_GRASPED_OF_5: usize = 2;

#[test]
fn grasps_fish_at_several_poses() {
    let mut failures = Vec::new();
    let mut grasped = 0;
    for (i, (x, y, yaw)) in [
        (0.30, 0.05, 0.3),
        (0.36, -0.04, 2.0),
        (0.32, 0.10, -0.8),
        (0.38, 0.0, 1.0),
        (0.28, -0.08, 2.8),
    ]
    .iter()
    .enumerate()
    {
        let (ok, msg) = run(*x, *y, *yaw, i as u64);
        eprintln!("({x}, {y}, {yaw}): {ok} {msg}");
        if ok {
            grasped += 1;
        } else if !refused(&msg) {
            failures.push(msg);
        }
    }
    // Every pose grasps, or the planner refuses it (SeaArm-2's jaws would press a finger into
    // the floor across its reach); the poses along the reach grasp.
    assert!(failures.is_empty(), "{failures:#?}");
    assert!(grasped >= MIN_GRASPED_OF_5, "{grasped} of 5 grasped");
}

/// The grasp planner's refusals: no configuration clear of floor and object.
fn refused(msg: &str) -> bool {
    msg.contains("into the floor") || msg.contains("no grasp clears")
}

#[test]
fn grasps_with_the_real_detector_and_tracker() {
    let mut failures = Vec::new();
    let mut grasped = 0;
    for (i, (x, y, yaw, skel)) in [
        (0.34, 0.02, 1.4, false),
        (0.32, -0.05, 0.6, true),
        (0.36, 0.06, 2.2, false),
    ]
    .iter()
    .enumerate()
    {
        let mut p = seagrasp_mission::perception::VisionPerception::classical().unwrap();
        let (ok, msg) = run_with(*x, *y, *yaw, 10 + i as u64, &mut p, *skel);
        eprintln!("vision ({x}, {y}, {yaw}, skeleton {skel}): {ok} {msg}");
        if ok {
            grasped += 1;
        } else if !refused(&msg) {
            failures.push(msg);
        }
    }
    assert!(failures.is_empty(), "{failures:#?}");
    assert!(grasped >= 2, "{grasped} of 3 grasped");
}
