//! Rendering benchmarks: one 640 × 480 frame of the default scene (`pool-fish`) seen from the
//! mission's base pose, on one core and on all cores, with and without noise encoding.

use seagrasp_arm::ArmModel;
use seagrasp_sim::{Scene, SimConfig, SimWorld};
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
