//! Rendering benchmarks: one 640 × 480 frame of the default scene (`pool-fish`) seen from the
//! SeaArm-2 base pose, with and without noise encoding.

use seagrasp_arm::ArmModel;
use seagrasp_sim::{Scene, SimConfig, SimWorld};
use std::sync::Arc;

fn main() {
    divan::main();
}

fn world() -> SimWorld {
    let scene = Scene::builtin("pool-fish").expect("built-in scene");
    let config = SimConfig {
        initial_q_rad: vec![0.0, 1.35, -1.85, 0.0],
        ..SimConfig::default()
    };
    SimWorld::new(scene, Arc::new(ArmModel::seaarm2()), config).expect("world")
}

#[divan::bench]
fn frame_640x480_default_scene(bencher: divan::Bencher) {
    let mut w = world();
    bencher.bench_local(|| divan::black_box(w.render_now()));
}

#[divan::bench]
fn frame_640x480_linear_no_noise(bencher: divan::Bencher) {
    let mut w = world();
    let pose = w.world_from_optical();
    let scene = w.scene().clone();
    let r = w.renderer_mut();
    bencher.bench_local(|| {
        divan::black_box(r.render_linear(&scene, &pose));
    });
}
