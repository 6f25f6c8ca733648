//! `cargo bench -p seagrasp-map`: insertion of the 100,489-point seabed-and-pipe scan at
//! 1, 2 and 5 cm (the peer comparison with OctoMap is `bench/octomap/run.sh`), ray casting.
#![allow(clippy::unwrap_used, clippy::print_stdout)] // tests, benches and examples may

use seagrasp_geometry::{Point3, Vector3};
use seagrasp_map::synthetic::SeabedPipeScan;
use seagrasp_map::OccupancyOcTree;

fn main() {
    divan::main();
}

#[divan::bench(args = [0.01, 0.02, 0.05], sample_count = 5)]
fn insert_seabed_pipe_scan(bencher: divan::Bencher, resolution_m: f64) {
    let scan = SeabedPipeScan::default();
    let points = scan.points();
    let origin = scan.origin();
    bencher.bench_local(|| {
        let mut t = OccupancyOcTree::with_resolution(resolution_m).unwrap();
        t.insert_point_cloud_f32(&points, origin, None).unwrap();
        divan::black_box(t.num_nodes())
    });
}

#[divan::bench(sample_count = 20)]
fn cast_1000_rays_at_2cm(bencher: divan::Bencher) {
    let scan = SeabedPipeScan::default();
    let mut t = OccupancyOcTree::with_resolution(0.02).unwrap();
    t.insert_point_cloud_f32(&scan.points(), scan.origin(), None)
        .unwrap();
    let o = Point3::new(0.0, 0.0, 1.5);
    bencher.bench_local(|| {
        let mut hits = 0;
        for i in 0..1000 {
            let a = i as f64 * 0.00628;
            let d = Vector3::new(0.4 * a.cos(), 0.4 * a.sin(), -1.0);
            if let Ok(seagrasp_map::RayCast::Occupied { .. }) = t.cast_ray(&o, &d, false, None) {
                hits += 1;
            }
        }
        divan::black_box(hits)
    });
}
