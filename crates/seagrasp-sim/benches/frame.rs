//! Rendering benchmarks: one 640 × 480 frame of the default scene (`pool-fish`) seen from the
//! mission's base pose, on one core and on all cores, with and without noise encoding.
#![allow(clippy::unwrap_used, clippy::print_stdout)] // tests, benches and examples may

use seagrasp_arm::ArmModel;
use seagrasp_sim::{Renderer, Scene, SimConfig, SimWorld};
use std::sync::Arc;

fn main() {
    divan::main();
}

fn world(parallel: bool) -> SimWorld {
    let scene = Scene::builtin("pool-fish").expect("built-in scene");
    let config = SimConfig {
        initial_q_rad: vec![0.0, 1.75, -1.95, 0.0],
        parallel_render: parallel,
        ..SimConfig::default()
    };
    SimWorld::new(scene, Arc::new(ArmModel::seaarm2()), config).expect("world")
}

#[divan::bench(args = [false, true])]
fn frame_640x480_default_scene(bencher: divan::Bencher, parallel: bool) {
    let mut w = world(parallel);
    bencher.bench_local(|| divan::black_box(w.render_now()));
}

#[divan::bench(args = [false, true])]
fn frame_640x480_linear_no_noise(bencher: divan::Bencher, parallel: bool) {
    let mut w = world(parallel);
    let pose = w.world_from_optical();
    let scene = w.scene().clone();
    let r = w.renderer_mut();
    bencher.bench_local(|| {
        divan::black_box(r.render_linear(&scene, &pose));
    });
}

/// A grasp mission's close-up: the camera 0.3 m above the fish of `pool-fish` on the pool
/// floor, looking straight down (image u along world −y, v along −x), as the mission's camera
/// sees its target during the approach.
fn close_up() -> (Scene, seagrasp_geometry::Pose) {
    use nalgebra::{Isometry3, Matrix3, Rotation3, Translation3, UnitQuaternion, Vector3};
    let scene = Scene::builtin("pool-fish").expect("built-in scene");
    let fish = scene.objects[0].pose.translation.vector;
    let r = Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[
        Vector3::new(0.0, -1.0, 0.0),
        Vector3::new(-1.0, 0.0, 0.0),
        Vector3::new(0.0, 0.0, -1.0),
    ]));
    let eye = Vector3::new(fish.x, fish.y, 0.3);
    let pose = Isometry3::from_parts(
        Translation3::from(eye),
        UnitQuaternion::from_rotation_matrix(&r),
    );
    (scene, pose)
}

#[divan::bench]
fn frame_640x480_close_up_of_fish(bencher: divan::Bencher) {
    let (scene, pose) = close_up();
    let mut r = Renderer::new(scene.camera).expect("renderer");
    let mut seed = 0;
    bencher.bench_local(|| {
        seed += 1;
        divan::black_box(r.render(&scene, &pose, seed))
    });
}

#[divan::bench]
fn frame_640x480_close_up_linear_no_noise(bencher: divan::Bencher) {
    let (scene, pose) = close_up();
    let mut r = Renderer::new(scene.camera).expect("renderer");
    bencher.bench_local(|| {
        divan::black_box(r.render_linear(&scene, &pose));
    });
}
