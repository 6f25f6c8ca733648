//! Scanner benchmarks: triangulation by elliptic cone (closed form) against ray–ray
//! minimisation over α, per point; line extraction on 1280 × 1024 8-bit frames, per frame.
//! Run on one core (`DIVAN_THREADS=1` is divan's default for these, no rayon inside).
#![allow(clippy::unwrap_used, clippy::print_stdout)] // tests, benches and examples may

use seagrasp_geometry::{Point2, Ray};
use seagrasp_scanner::cone::{ConeFitConfig, EllipticCone};
use seagrasp_scanner::peaks::{extract_rows, ExtractConfig, PeakEstimator};
use seagrasp_scanner::triangulate::triangulate_ray_ray;
use seagrasp_scanner::{ConeTable, Scanner, ScannerModel};

fn main() {
    divan::main();
}

const STEP: i32 = -400;

/// 1000 camera rays in water that see points of step `STEP`'s laser line at 0.5–1.2 m.
fn rays(s: &Scanner) -> Vec<Ray> {
    (0..1000)
        .filter_map(|k| {
            let alpha = -0.3 + 0.6 * f64::from(k) / 1000.0;
            let t = 0.5 + 0.7 * f64::from(k % 37) / 37.0;
            let p = s.trace_laser(STEP, alpha).ok()?.in_water().at(t);
            let px = s.project_water_point(&p).ok()?;
            s.camera()
                .contains(&px)
                .then(|| s.trace_pixel(&px).ok().map(|c| *c.in_water()))
                .flatten()
        })
        .collect()
}

fn setup() -> (Scanner, ConeTable, Vec<Ray>) {
    let s = Scanner::new(ScannerModel::default()).expect("model");
    let (c, st) = EllipticCone::fit_step(&s, STEP, &ConeFitConfig::default()).expect("fit");
    let table = ConeTable::from_fitted(vec![(STEP, c, st)]);
    let r = rays(&s);
    (s, table, r)
}

#[divan::bench]
fn triangulate_cone_1000_points(bencher: divan::Bencher) {
    let (_, table, rays) = setup();
    bencher.bench_local(|| {
        for r in &rays {
            divan::black_box(table.triangulate(STEP, r).ok());
        }
    });
}

#[divan::bench]
fn triangulate_ray_ray_1000_points(bencher: divan::Bencher) {
    let (s, _, rays) = setup();
    bencher.bench_local(|| {
        for r in &rays {
            divan::black_box(triangulate_ray_ray(&s, STEP, r).ok());
        }
    });
}

#[divan::bench]
fn trace_pixel_1000_points(bencher: divan::Bencher) {
    let s = Scanner::new(ScannerModel::default()).expect("model");
    let px: Vec<Point2> = (0..1000)
        .map(|k| Point2::new(f64::from(k) * 1.27, f64::from(k)))
        .collect();
    bencher.bench_local(|| {
        for p in &px {
            divan::black_box(s.trace_pixel(p).ok());
        }
    });
}

/// A 1280 × 1024 frame: a slanted Gaussian stripe (σ 1.2 px, 150 DN) over a 12 DN background
/// with ±3 DN of pseudo-random noise.
fn frame() -> Vec<u8> {
    let (w, h) = (1280usize, 1024usize);
    let mut state = 0x2545_F491_4F6C_DD1Du64;
    let mut out = vec![0u8; w * h];
    for v in 0..h {
        let c = 400.0 + 0.3 * v as f64;
        for u in 0..w {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            let d = (u as f64 - c) / 1.2;
            let val = 12.0 + 150.0 * (-0.5 * d * d).exp() + (state % 7) as f64 - 3.0;
            out[v * w + u] = val.round().clamp(0.0, 255.0) as u8;
        }
    }
    out
}

#[divan::bench(args = [PeakEstimator::Gaussian, PeakEstimator::CentreOfMass, PeakEstimator::BlaisRioux])]
fn extract_line_1280x1024(bencher: divan::Bencher, estimator: PeakEstimator) {
    let f = frame();
    let cfg = ExtractConfig {
        estimator,
        ..ExtractConfig::default()
    };
    bencher.bench_local(|| divan::black_box(extract_rows(&f, 1280, &cfg)));
}
