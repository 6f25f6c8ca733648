//! The fault injector: its fault rates match the configured probabilities (fixed seed), and the
//! same seed gives the same faults.
#![allow(clippy::unwrap_used, clippy::print_stdout)] // tests, benches and examples may

use image::RgbImage;
use seagrasp_vision::{
    BoxPx, Class, Detection, Detector, FaultConfig, FaultInjector, VisionError, APPEARANCE_LEN,
};

/// Always reports the same four detections.
struct Fixed(Vec<Detection>);

impl Detector for Fixed {
    fn detect(&mut self, _: &RgbImage) -> Result<Vec<Detection>, VisionError> {
        Ok(self.0.clone())
    }
}

fn fixed() -> Fixed {
    Fixed(
        (0..4)
            .map(|i| Detection {
                bbox: BoxPx::new(100.0 + 120.0 * f64::from(i), 240.0, 60.0, 30.0),
                class: Class::Fish,
                confidence: 0.95,
                appearance: [0.5; APPEARANCE_LEN],
                outline: Vec::new(),
            })
            .collect(),
    )
}

fn config() -> FaultConfig {
    FaultConfig {
        dropout_probability: 0.2,
        false_positive_rate: 0.5,
        inflate_probability: 0.3,
        inflate_scale: (1.2, 1.6),
        ..FaultConfig::default()
    }
}

/// `|observed − expected|` within 4.5 binomial standard deviations.
fn close(observed: usize, trials: usize, p: f64) -> bool {
    let n = trials as f64;
    let sd = (n * p * (1.0 - p)).sqrt();
    (observed as f64 - n * p).abs() <= 4.5 * sd
}

#[test]
fn fault_rates_match_their_probabilities() {
    let originals = fixed().0;
    let mut f = FaultInjector::new(fixed(), config(), 2024).expect("config");
    let img = RgbImage::new(640, 480);
    let frames = 4000;
    let (mut kept, mut inflated, mut fps) = (0usize, 0usize, 0usize);
    for _ in 0..frames {
        for d in f.detect(&img).expect("detect") {
            // Classify every output independently of the injector's own counters.
            match originals
                .iter()
                .find(|o| o.bbox.u_px == d.bbox.u_px && o.bbox.v_px == d.bbox.v_px)
            {
                Some(o) if d.bbox == o.bbox => kept += 1,
                Some(o) => {
                    let s = d.bbox.w_px / o.bbox.w_px;
                    assert!((1.2..=1.6).contains(&s), "scale {s}");
                    assert!((d.bbox.h_px / o.bbox.h_px - s).abs() < 1e-12);
                    kept += 1;
                    inflated += 1;
                }
                None => {
                    fps += 1;
                    let [l, t, r, b] = d.bbox.corners();
                    assert!(
                        l >= -0.5 && t >= -0.5 && r <= 639.5 && b <= 479.5,
                        "{:?}",
                        d.bbox
                    );
                    assert!((0.3..=0.9).contains(&d.confidence));
                }
            }
        }
    }
    let real = 4 * frames;
    let dropped = real - kept;
    eprintln!(
        "{frames} frames: dropped {dropped}/{real} ({:.4}), inflated {inflated}/{kept} ({:.4}), false positives {fps} ({:.4}/frame)",
        dropped as f64 / real as f64,
        inflated as f64 / kept as f64,
        fps as f64 / frames as f64
    );
    assert!(close(dropped, real, 0.2), "dropout {dropped}/{real}");
    assert!(close(inflated, kept, 0.3), "inflation {inflated}/{kept}");
    // Poisson(0.5) per frame: mean 0.5, sd √(0.5 n) over n frames.
    let sd = (0.5 * frames as f64).sqrt();
    assert!(
        (fps as f64 - 0.5 * frames as f64).abs() < 4.5 * sd,
        "false positives {fps}"
    );
    let s = f.stats();
    assert_eq!((s.frames, s.real_detections), (frames as u64, real as u64));
    assert_eq!(
        (s.dropped, s.inflated, s.false_positives),
        (dropped as u64, inflated as u64, fps as u64)
    );
}

#[test]
fn same_seed_same_faults() {
    let img = RgbImage::new(640, 480);
    let run = |seed: u64| -> Vec<Vec<Detection>> {
        let mut f = FaultInjector::new(fixed(), config(), seed).expect("config");
        (0..200).map(|_| f.detect(&img).expect("detect")).collect()
    };
    assert_eq!(run(7), run(7));
    assert_ne!(run(7), run(8));
    // No faults configured: the detections pass through untouched.
    let mut clean = FaultInjector::new(fixed(), FaultConfig::none(), 1).expect("config");
    assert_eq!(clean.detect(&img).expect("detect"), fixed().0);
}

#[test]
fn bad_fault_configs_are_rejected() {
    for c in [
        FaultConfig {
            dropout_probability: 1.5,
            ..FaultConfig::none()
        },
        FaultConfig {
            false_positive_rate: -1.0,
            ..FaultConfig::default()
        },
        FaultConfig {
            inflate_scale: (2.0, 1.0),
            ..FaultConfig::default()
        },
        FaultConfig {
            inflate_probability: f64::NAN,
            ..FaultConfig::default()
        },
    ] {
        assert!(matches!(
            FaultInjector::new(fixed(), c, 0),
            Err(VisionError::InvalidParameter { .. })
        ));
    }
}
