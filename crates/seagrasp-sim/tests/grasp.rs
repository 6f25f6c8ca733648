//! Picking up, carrying and dropping an object in the simulated world, judged by geometry.
#![allow(clippy::unwrap_used, clippy::print_stdout)] // tests, benches and examples may

use nalgebra::{Isometry3, Matrix3, Rotation3, Translation3, UnitQuaternion, Vector3};
use seagrasp_arm::ArmModel;
use seagrasp_hal::{ArmDriver, Clock, GripperDriver};
use seagrasp_sim::scene::{Material, ObjectClass, SceneObject};
use seagrasp_sim::{Scene, SimConfig, SimWorld, TriMesh};
use std::sync::Arc;

/// A world with the arm at `q`, the gripper open, and a 0.2 × 0.024 × 0.03 m bar placed between
/// the fingers with its long axis rotated `yaw_rad` from the hinge axis.
fn world_with_bar(yaw_rad: f64) -> SimWorld {
    let mut scene = Scene::empty("grasp");
    scene.objects.push(SceneObject {
        name: "bar".into(),
        class: ObjectClass::Other,
        mesh: Arc::new(TriMesh::cuboid(Vector3::new(0.2, 0.024, 0.03))),
        material: Material::matte([0.6; 3]),
        pose: Isometry3::identity(),
        markers: vec![],
        length_m: None,
    });
    let config = SimConfig {
        initial_q_rad: vec![0.0, 1.0, -2.2, 0.0],
        initial_gripper_rad: 1.0,
        ..SimConfig::default()
    };
    let mut w = SimWorld::new(scene, Arc::new(ArmModel::seaarm2()), config).unwrap();
    let wg = w.world_from_gripper().unwrap();
    // Object axes in frame 10: long axis (x_obj) along the hinge y10 turned by yaw about the
    // approach axis x10; its 2.4 cm side across the jaws (z10), 3 cm along the approach (x10).
    // Centred 1 cm beyond frame 10 so it sits 5 cm from the hinge, inside the fingers' reach.
    let r = Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[
        Vector3::y(),
        Vector3::z(),
        Vector3::x(),
    ]));
    let g_from_o = Isometry3::from_parts(
        Translation3::new(0.01, 0.0, 0.0),
        UnitQuaternion::from_axis_angle(&Vector3::x_axis(), yaw_rad)
            * UnitQuaternion::from_rotation_matrix(&r),
    );
    w.scene_mut().objects[0].pose = wg * g_from_o;
    w
}

#[test]
fn closing_on_an_aligned_object_holds_it_carries_it_and_drops_it() {
    let mut w = world_with_bar(0.0);
    w.set_pwm(0.5).unwrap();
    w.sleep(3.0).unwrap();
    // The fingers stopped on the bar at its angular width seen from the hinge: its near
    // corners (3.5 cm out, 1.2 cm off the bisector) span 2 · atan(0.012 / 0.035) ≈ 0.66 rad.
    let g = w.read_gripper().unwrap().angle_rad;
    let expected = 2.0 * (0.012f64 / 0.035).atan();
    assert!(
        (g - expected).abs() < 0.02,
        "gripper at {g}, expected {expected}"
    );
    assert_eq!(w.held_object(), Some(0));
    assert_eq!(w.ground_truth().held_object.as_deref(), Some("bar"));
    // Carry: rotate joint 1, the bar follows frame 10 rigidly.
    let g_from_o = w.world_from_gripper().unwrap().inverse() * w.scene().objects[0].pose;
    let before = w.scene().objects[0].pose.translation.vector;
    w.command_velocities(&[0.3, 0.0, 0.0, 0.0]).unwrap();
    w.sleep(1.0).unwrap();
    w.command_velocities(&[0.0; 4]).unwrap();
    w.sleep(0.5).unwrap();
    let now = w.world_from_gripper().unwrap().inverse() * w.scene().objects[0].pose;
    assert!((now.translation.vector - g_from_o.translation.vector).norm() < 1e-9);
    let moved = (w.scene().objects[0].pose.translation.vector - before).norm();
    assert!(moved > 0.05, "the bar moved {moved} m with the arm");
    // Open: it drops to the floor.
    w.set_pwm(-1.0).unwrap();
    w.sleep(1.0).unwrap();
    assert_eq!(w.held_object(), None);
    assert!(w.scene().objects[0].pose.translation.vector.z.abs() < 1e-12);
}

#[test]
fn a_misaligned_object_is_not_held() {
    // 40° between the bar and the hinge axis: beyond the 25° limit. Its footprint across the
    // jaws is wider too, but still fits the open gap.
    let mut w = world_with_bar(40f64.to_radians());
    let c = w.grasp_contact().cloned();
    w.set_pwm(0.5).unwrap();
    w.sleep(3.0).unwrap();
    let c = c.or_else(|| w.grasp_contact().cloned());
    assert_eq!(w.held_object(), None, "{c:?}");
}

#[test]
fn closing_on_nothing_closes_fully() {
    let mut w = world_with_bar(0.0);
    w.scene_mut().objects[0].pose = Isometry3::translation(2.0, 2.0, 0.0);
    w.set_pwm(1.0).unwrap();
    w.sleep(3.0).unwrap();
    assert!(w.read_gripper().unwrap().angle_rad.abs() < 1e-9);
    assert_eq!(w.held_object(), None);
}
