//! The whole Base + Search run of `seagrasp demo` on the simulator, rendering every camera frame
//! (10 Hz) but writing nothing to disk: its simulated time over wall time is the demo's
//! real-time factor.
#![allow(clippy::unwrap_used, clippy::print_stdout)] // tests, benches and examples may

use seagrasp_arm::ArmModel;
use seagrasp_mission::{run_base_and_search, FrameAction, SearchConfig};
use seagrasp_sim::{Scene, SimConfig, SimWorld};
use std::sync::Arc;

fn main() {
    divan::main();
}

#[divan::bench(sample_count = 5)]
fn base_and_search_default_scene(bencher: divan::Bencher) {
    let model = Arc::new(ArmModel::seaarm2());
    bencher
        .with_inputs(|| {
            let scene = Scene::builtin("pool-fish").expect("scene");
            SimWorld::new(scene, model.clone(), SimConfig::default()).expect("world")
        })
        .bench_local_values(|mut world| {
            let log = run_base_and_search(&mut world, &model, &SearchConfig::default(), |f, _| {
                divan::black_box(f);
                FrameAction::Continue
            });
            divan::black_box(log.is_ok())
        });
}
