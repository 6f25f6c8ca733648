//! Monte Carlo on a realistic approach (paper 1's Distance mode): seagrasp's estimator reaches
//! the Cramér–Rao bound, reports calibrated standard deviations and beats the paper's estimator.
#![allow(clippy::unwrap_used, clippy::print_stdout)] // tests, benches and examples may

mod common;

use common::{add_noise, approach_poses, camera, depth, samples_for};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use seagrasp_geometry::{Point3, Pose};
use seagrasp_ranging::{
    cramer_rao_bound, paper_estimate, seagrasp_estimate, NoiseModel, ObjectParams, PaperConfig,
    SeagraspConfig,
};

const TRIALS: usize = 500;
const SIGMA_PX: f64 = 1.0;

#[test]
fn approach_monte_carlo_against_cramer_rao() {
    // A 0.25 m × 0.10 m object 0.9 m ahead, starting off-centre; the camera steps 0.08 m closer
    // 6 times, re-centring it (7 samples, last depth ≈ 0.42 m); fx = fy = 508 px.
    let cam = camera(508.0, 508.0);
    let object = Point3::new(0.85, 0.15, -0.3);
    let (width, height) = (0.25, 0.10);
    let poses = approach_poses(&object, 0.9, [0.07, -0.05], 0.08, 6);
    let last: Pose = *poses.last().unwrap();
    let truth = depth(&last, &object);
    assert!((truth - 0.42).abs() < 0.02, "{truth}");
    let clean = samples_for(&cam, &poses, &object, width, height);
    let bounds = cramer_rao_bound(
        &cam,
        &poses,
        &ObjectParams {
            center_base_m: object,
            width_m: width,
            height_m: height,
        },
        &NoiseModel::isotropic(SIGMA_PX),
    )
    .unwrap();

    let mut rng = ChaCha8Rng::seed_from_u64(20240611);
    let (mut s_sq, mut z_sq, mut w_sq, mut zw_sq) = (0.0, 0.0, 0.0, 0.0);
    let (mut p_sq, mut p_ok, mut p_fail) = (0.0, 0usize, 0usize);
    for _ in 0..TRIALS {
        let mut samples = clean.clone();
        add_noise(&mut samples, SIGMA_PX, &mut rng);
        let e = seagrasp_estimate(&cam, &SeagraspConfig::default(), &samples).unwrap();
        let err = e.distance_m.value - truth;
        s_sq += err * err;
        z_sq += (err / e.distance_m.std).powi(2);
        let werr = e.width_m.value - width;
        w_sq += werr * werr;
        zw_sq += (werr / e.width_m.std).powi(2);
        match paper_estimate(&cam, &PaperConfig::default(), &samples) {
            Ok(p) => {
                p_sq += (p.distance_m - truth).powi(2);
                p_ok += 1;
            }
            Err(_) => p_fail += 1,
        }
    }
    let n = TRIALS as f64;
    let s_rmse = (s_sq / n).sqrt();
    let calib = (z_sq / n).sqrt();
    let w_rmse = (w_sq / n).sqrt();
    let w_calib = (zw_sq / n).sqrt();
    let p_rmse = (p_sq / p_ok.max(1) as f64).sqrt();
    eprintln!(
        "distance at {:.3} m over {TRIALS} trials, σ = {SIGMA_PX} px: paper RMSE {:.2} mm ({p_fail} failures), \
         seagrasp RMSE {:.3} mm, CRB {:.3} mm (ratio {:.3}), calibration RMS(e/σ) {:.3}; \
         width RMSE {:.3} mm vs CRB {:.3} mm, calibration {:.3}",
        truth,
        1e3 * p_rmse,
        1e3 * s_rmse,
        1e3 * bounds.distance_std_m,
        s_rmse / bounds.distance_std_m,
        calib,
        1e3 * w_rmse,
        1e3 * bounds.width_std_m,
        w_calib,
    );
    assert!(
        s_rmse >= 0.85 * bounds.distance_std_m,
        "below the bound: sampling noise too large?"
    );
    assert!(
        s_rmse <= 1.25 * bounds.distance_std_m,
        "{s_rmse} vs CRB {}",
        bounds.distance_std_m
    );
    assert!((0.7..=1.4).contains(&calib), "{calib}");
    assert!(w_rmse <= 1.25 * bounds.width_std_m);
    assert!((0.7..=1.4).contains(&w_calib), "{w_calib}");
    assert!(p_rmse > 2.0 * s_rmse, "paper {p_rmse} vs seagrasp {s_rmse}");
}
