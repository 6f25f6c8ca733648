//! A whole simulated scan of the prism (paper 2, §5.1, pose 0) at the CLI's default
//! resolution (226 lines): rendering, line extraction and cone triangulation of every frame,
//! on all cores; and one frame on one core.
#![allow(clippy::unwrap_used, clippy::print_stdout)] // tests, benches and examples may

use seagrasp_experiments::prism::prism_setup;
use seagrasp_scanner::cone::ConeFitConfig;
use seagrasp_scanner::peaks::ExtractConfig;
use seagrasp_scanner::Triangulation;
use seagrasp_scanner::{ConeTable, Scanner, ScannerModel, StepRange};
use seagrasp_sim::laser_scan::{ScanSimulator, StripeConfig};

fn main() {
    divan::main();
}

fn sim() -> ScanSimulator {
    let setup = prism_setup(0, 1);
    let s = Scanner::new(ScannerModel::default()).expect("model");
    ScanSimulator::new(
        s,
        &setup.scene,
        setup.world_from_camera,
        StripeConfig::default(),
        1,
    )
    .expect("sim")
}

#[divan::bench(sample_count = 3)]
fn prism_scan_226_lines(bencher: divan::Bencher) {
    let sim = sim();
    let steps = StepRange::centred(1125, 226).expect("steps");
    let cones = ConeTable::fit(sim.scanner(), &steps, &ConeFitConfig::default()).expect("fit");
    let method = Triangulation::Cones(cones);
    bencher.bench_local(|| {
        divan::black_box(
            seagrasp_experiments::scan::scan(
                &sim,
                &steps,
                &ExtractConfig::default(),
                &method,
                &|_, _| {},
            )
            .cloud
            .len(),
        )
    });
}

#[divan::bench(sample_count = 10)]
fn prism_frame_render(bencher: divan::Bencher) {
    let sim = sim();
    bencher.bench_local(|| divan::black_box(sim.render_frame(-300)));
}
