//! End-to-end tests of the laser scanner on simulated frames: the prism test of paper 2, §5.1,
//! and the two triangulation methods on the same detections.
#![allow(clippy::unwrap_used, clippy::print_stdout)] // tests, benches and examples may

use nalgebra::Point3;
use seagrasp_experiments::prism::{prism_setup, run_prism_pose, EDGE_M};
use seagrasp_scanner::cone::ConeFitConfig;
use seagrasp_scanner::peaks::ExtractConfig;
use seagrasp_scanner::triangulate::triangulate_ray_ray;
use seagrasp_scanner::Triangulation;
use seagrasp_scanner::{ConeTable, Scanner, ScannerModel, StepRange};
use seagrasp_sim::laser_scan::{ScanSimulator, StripeConfig};

fn cones(s: &Scanner, steps: &StepRange) -> ConeTable {
    ConeTable::fit(s, steps, &ConeFitConfig::default()).unwrap()
}

/// The prism measured from noisy simulated scans at a reduced resolution (90 lines instead of
/// the CLI's 226, to keep the suite fast), two poses, cone triangulation: the targets
/// are mean edge error ≤ 0.3 mm and mean angle error ≤ 0.05°.
#[test]
fn prism_edge_and_angle_from_noisy_scans() {
    let s = Scanner::new(ScannerModel::default()).unwrap();
    let steps = StepRange::centred(1125, 90).unwrap();
    let method = Triangulation::Cones(cones(&s, &steps));
    let mut edge = 0.0;
    let mut angle = 0.0;
    let poses = [0usize, 7];
    for &k in &poses {
        let r = run_prism_pose(
            &s,
            k,
            11,
            &steps,
            &StripeConfig::default(),
            &ExtractConfig::default(),
            &method,
        )
        .unwrap();
        assert!(r.points > 20_000, "pose {k}: {} points", r.points);
        edge += r.edge_error_m / poses.len() as f64;
        angle += r.angle_error_rad.to_degrees() / poses.len() as f64;
        // Not the truth by construction: the measured edge differs from 200 mm at all.
        assert!(r.measurement.edge_m != EDGE_M);
    }
    assert!(edge <= 0.3e-3, "mean edge error {:.3} mm", edge * 1e3);
    assert!(angle <= 0.05, "mean angle error {angle:.4}°");
}

/// Both triangulations of the same noisy detections agree closely — the cone is an
/// approximation of the refracted sheet, fitted over 0.4–1.2 m: tens of micrometres RMS, at
/// most 0.1 mm over the scene — and the cloud holds the ray–ray points.
#[test]
fn cone_and_ray_ray_agree_on_simulated_detections() {
    let s = Scanner::new(ScannerModel::default()).unwrap();
    let setup = prism_setup(2, 3);
    let sim = ScanSimulator::new(
        s.clone(),
        &setup.scene,
        setup.world_from_camera,
        StripeConfig::default(),
        3,
    )
    .unwrap();
    let steps = StepRange::centred(900, 7).unwrap();
    let table = cones(&s, &steps);
    let scan = seagrasp_experiments::scan::scan(
        &sim,
        &steps,
        &ExtractConfig::default(),
        &Triangulation::RayRay,
        &|_, _| {},
    );
    assert!(scan.cloud.len() > 3000);
    let (mut worst, mut sum2, mut n) = (0.0f64, 0.0f64, 0usize);
    for p in scan.cloud.points.iter().step_by(7) {
        let px = nalgebra::Point2::new(f64::from(p.u_px), f64::from(p.v_px));
        let ray = *s.trace_pixel(&px).unwrap().in_water();
        let a = triangulate_ray_ray(&s, p.step, &ray).unwrap().point;
        let b = table.triangulate(p.step, &ray).unwrap().point;
        // The cloud stores float32 coordinates.
        assert!((a - Point3::from(p.xyz)).norm() < 1e-6);
        let d = (a - b).norm();
        sum2 += d * d;
        n += 1;
        worst = worst.max(d);
    }
    let rms = (sum2 / n as f64).sqrt();
    assert!(
        rms < 40e-6,
        "cone and ray-ray {:.1} µm RMS apart",
        rms * 1e6
    );
    assert!(
        worst < 0.1e-3,
        "cone and ray-ray {:.1} µm apart",
        worst * 1e6
    );
}
