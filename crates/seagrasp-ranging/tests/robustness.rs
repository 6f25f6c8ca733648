//! Outliers like paper 1's §VI–VII failure: the motion-capture marker merging into the fish's
//! box inflates some boxes. The paper's estimator degrades a lot (often to a negative size);
//! seagrasp's rejects the inflated boxes.
#![allow(clippy::unwrap_used, clippy::print_stdout)] // tests, benches and examples may

mod common;

use common::{add_noise, approach_poses, camera, depth, inflate, samples_for};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use seagrasp_geometry::Point3;
use seagrasp_ranging::{
    paper_estimate, seagrasp_estimate, PaperConfig, RangingError, SeagraspConfig,
};

const OUTLIERS: [usize; 2] = [3, 7]; // 20 % of 10 samples

fn scene() -> (
    seagrasp_geometry::CameraModel,
    Vec<seagrasp_geometry::Pose>,
    Point3,
) {
    let cam = camera(508.0, 508.0);
    let object = Point3::new(0.8, -0.1, -0.35);
    // 0.9 m → 0.45 m in ten stops, re-centring an object that starts off-centre.
    let poses = approach_poses(&object, 0.9, [0.06, -0.05], 0.05, 9);
    (cam, poses, object)
}

/// |error| of the paper's distance, +∞ when it fails (a non-physical size).
fn paper_abs_error(
    cam: &seagrasp_geometry::CameraModel,
    samples: &[seagrasp_ranging::Sample],
    truth: f64,
) -> f64 {
    match paper_estimate(cam, &PaperConfig::default(), samples) {
        Ok(e) => (e.distance_m - truth).abs(),
        Err(RangingError::NonPhysicalEstimate { .. }) => f64::INFINITY,
        Err(e) => panic!("unexpected {e}"),
    }
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    0.5 * (v[(n - 1) / 2] + v[n / 2])
}

#[test]
fn inflated_boxes_without_noise() {
    let (cam, poses, object) = scene();
    let truth = depth(poses.last().unwrap(), &object);
    let mut samples = samples_for(&cam, &poses, &object, 0.25, 0.1);
    let clean_err = paper_abs_error(&cam, &samples, truth);
    assert!(clean_err < 0.01, "{clean_err}");
    for &k in &OUTLIERS {
        inflate(&mut samples[k], 1.25);
    }
    // The paper's estimator: an inflated box enters 9 of the 45 pairs, and pairs of an inflated
    // box with a box of nearly its size (a later, closer one) divide by a tiny w_i − w_j.
    let paper = paper_estimate(&cam, &PaperConfig::default(), &samples);
    assert!(
        matches!(paper, Err(RangingError::NonPhysicalEstimate { width_m, .. }) if width_m < 0.0),
        "{paper:?}"
    );
    // seagrasp: the inflated boxes are found and the rest fit exactly.
    let ours = seagrasp_estimate(&cam, &SeagraspConfig::default(), &samples).unwrap();
    assert!(
        (ours.distance_m.value - truth).abs() < 1e-9,
        "{}",
        ours.distance_m.value
    );
    assert!((ours.width_m.value - 0.25).abs() < 1e-9);
    assert_eq!(ours.n_inliers, 8);
    for (k, &inl) in ours.inliers.iter().enumerate() {
        assert_eq!(inl, !OUTLIERS.contains(&k), "sample {k}");
    }
}

#[test]
fn inflated_boxes_with_noise_monte_carlo() {
    let (cam, poses, object) = scene();
    let truth = depth(poses.last().unwrap(), &object);
    let clean = samples_for(&cam, &poses, &object, 0.25, 0.1);
    let mut rng = ChaCha8Rng::seed_from_u64(2024);
    let trials = 200;
    let (mut p_clean, mut p_out) = (Vec::new(), Vec::new());
    let (mut s_clean, mut s_out) = (0.0, 0.0);
    let mut flagged = 0usize;
    for _ in 0..trials {
        let mut noisy = clean.clone();
        add_noise(&mut noisy, 1.0, &mut rng);
        let mut corrupted = noisy.clone();
        for &k in &OUTLIERS {
            inflate(&mut corrupted[k], 1.25);
        }
        p_clean.push(paper_abs_error(&cam, &noisy, truth));
        p_out.push(paper_abs_error(&cam, &corrupted, truth));
        let sq = |d: f64| (d - truth).powi(2);
        s_clean += sq(seagrasp_estimate(&cam, &SeagraspConfig::default(), &noisy)
            .unwrap()
            .distance_m
            .value);
        let e = seagrasp_estimate(&cam, &SeagraspConfig::default(), &corrupted).unwrap();
        s_out += sq(e.distance_m.value);
        if OUTLIERS.iter().all(|&k| !e.inliers[k]) && e.n_inliers == 8 {
            flagged += 1;
        }
    }
    let failures = |v: &[f64]| v.iter().filter(|e| !e.is_finite()).count();
    let (pf_clean, pf_out) = (failures(&p_clean), failures(&p_out));
    let finite_median = |v: &[f64]| median(v.iter().copied().filter(|e| e.is_finite()).collect());
    let pm_out_ok = finite_median(&p_out);
    let (pm_clean, pm_out) = (median(p_clean), median(p_out));
    let rmse = |s: f64| (s / trials as f64).sqrt();
    let (s_clean, s_out) = (rmse(s_clean), rmse(s_out));
    eprintln!(
        "paper |error| median, mm: clean {:.2} ({pf_clean} failures), 20% inflated {:.2} ({pf_out} \
         failures; {:.2} over the others) | seagrasp RMSE, mm: clean {:.3}, 20% inflated {:.3} | \
         outliers flagged in {flagged}/{trials}",
        1e3 * pm_clean,
        1e3 * pm_out,
        1e3 * pm_out_ok,
        1e3 * s_clean,
        1e3 * s_out
    );
    // Even without outliers the paper's estimator occasionally fails: the box height changes by
    // only ~3 px between the first stops, so 1 px noise can make h_i − h_j ≈ 0 in Eq. (5).
    assert!(pf_clean <= trials / 50, "{pf_clean}");
    assert!(pf_out >= trials / 4, "{pf_out}");
    assert!(pm_out > 10.0 * pm_clean, "paper {pm_out} vs {pm_clean}");
    assert_eq!(flagged, trials);
    // Losing 2 of 10 samples costs a little precision, nothing more.
    assert!(s_out < 1.3 * s_clean, "seagrasp {s_out} vs {s_clean}");
}
