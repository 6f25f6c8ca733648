#![allow(clippy::unwrap_used, clippy::print_stdout)]
//! The hardware and world faults: realised rates against the configured ones, reproducibility
//! from the seed, and each fault's effect seen through the HAL traits.

use seagrasp_arm::ArmModel;
use seagrasp_hal::{ArmDriver, CameraSource, Clock, GripperDriver, HalError};
use seagrasp_sim::faults::{
    CameraFaults, EncoderFaults, GripperFaults, HardwareFaults, ServoFaults, Windows, WorldFaults,
};
use seagrasp_sim::{FaultySim, Scene, SimConfig, SimWorld};
use std::sync::Arc;

fn world() -> SimWorld {
    let mut scene = Scene::empty("faults");
    // A small image: the test captures many frames.
    scene.camera.model = seagrasp_geometry::CameraModel::from_hfov(64, 48, 1.2).unwrap();
    let model = Arc::new(ArmModel::seaarm2());
    SimWorld::new(
        scene,
        model,
        SimConfig {
            parallel_render: false,
            ..SimConfig::default()
        },
    )
    .unwrap()
}

#[test]
fn dropped_frames_follow_the_configured_probability_and_the_seed() {
    let faults = HardwareFaults {
        camera: Some(CameraFaults {
            drop_probability: 0.3,
            exposure_spike: Windows::NEVER,
            freeze: Windows::NEVER,
            ..CameraFaults::default()
        }),
        ..HardwareFaults::default()
    };
    let run = |seed: u64| {
        let mut w = world();
        let mut f = FaultySim::new(&mut w, faults, seed).unwrap();
        let mut drops = Vec::new();
        for _ in 0..1000 {
            drops.push(matches!(f.capture(), Err(HalError::NoFrame { .. })));
        }
        (drops, f.finish())
    };
    let (a, rec) = run(7);
    let n = a.iter().filter(|d| **d).count() as f64;
    // Binomial(1000, 0.3): mean 300, σ = √(1000 · 0.3 · 0.7) ≈ 14.5; 4σ either side.
    assert!((n - 300.0).abs() < 58.0, "{n}");
    assert_eq!(rec.dropped_frames as f64, n);
    assert_eq!(rec.captures, 1000);
    // The same seed, the same drops; another seed, others.
    assert_eq!(run(7).0, a);
    assert_ne!(run(8).0, a);
}

#[test]
fn windows_start_at_the_configured_rate_and_last_as_drawn() {
    // Stalls at 0.5 / s lasting exactly 0.2 s: over 400 s of simulated time, one window every
    // 2 s of waiting plus 0.2 s of stall, so about 400 / 2.2 ≈ 182 windows (Poisson σ ≈ 13.5)
    // and 0.2 s each.
    let faults = HardwareFaults {
        servos: Some(ServoFaults {
            lag: Windows::NEVER,
            stall: Windows {
                rate_hz: 0.5,
                duration_s: [0.2, 0.2],
            },
            ..ServoFaults::default()
        }),
        ..HardwareFaults::default()
    };
    let mut w = world();
    let mut f = FaultySim::new(&mut w, faults, 3).unwrap();
    for _ in 0..4000 {
        f.sleep(0.1).unwrap();
    }
    let rec = f.finish();
    let n = rec.servo_stalls.count as f64;
    assert!((n - 181.8).abs() < 4.0 * 13.5, "{n}");
    // Time is counted per 2 ms physics step, from the step after the one a window starts in:
    // each window loses at most two steps.
    let lost = 0.2 * n - rec.servo_stalls.seconds;
    assert!((0.0..=0.004 * n).contains(&lost), "{lost} s lost; {rec:?}");
}

#[test]
fn a_stalled_joint_does_not_move_and_a_healthy_one_does() {
    let faults = HardwareFaults {
        servos: Some(ServoFaults {
            lag: Windows::NEVER,
            // Stalled from the start for 10 s.
            stall: Windows {
                rate_hz: 100.0,
                duration_s: [10.0, 10.0],
            },
            ..ServoFaults::default()
        }),
        ..HardwareFaults::default()
    };
    let mut w = world();
    let q0 = w.arm().true_positions().to_vec();
    let mut f = FaultySim::new(&mut w, faults, 1).unwrap();
    f.sleep(0.05).unwrap();
    f.command_velocities(&[0.2, 0.2, 0.2, 0.2]).unwrap();
    f.sleep(1.0).unwrap();
    let q = f.world().arm().true_positions().to_vec();
    let moved: Vec<bool> = q
        .iter()
        .zip(&q0)
        .map(|(a, b)| (a - b).abs() > 0.1)
        .collect();
    // Exactly one joint held (within the first 50 ms it had not started moving), the others
    // moved about 0.2 rad/s · 1 s less the 60 ms lag.
    assert_eq!(
        moved.iter().filter(|m| !**m).count(),
        1,
        "{q:?} from {q0:?}"
    );
}

#[test]
fn frozen_encoders_repeat_and_biases_stay_within_their_bound() {
    let faults = HardwareFaults {
        encoders: Some(EncoderFaults {
            burst: Windows::NEVER,
            bias_rad: 0.002,
            freeze: Windows {
                rate_hz: 100.0,
                duration_s: [5.0, 5.0],
            },
            ..EncoderFaults::default()
        }),
        ..HardwareFaults::default()
    };
    let mut w = world();
    let mut f = FaultySim::new(&mut w, faults, 5).unwrap();
    f.sleep(0.05).unwrap();
    let first = f.read_joints().unwrap().position_rad;
    f.command_velocities(&[0.3, 0.0, 0.0, 0.0]).unwrap();
    f.sleep(1.0).unwrap();
    let later = f.read_joints().unwrap();
    // The true joint moved about 0.28 rad; the frozen reading did not, its velocity did.
    assert_eq!(later.position_rad, first);
    assert!(later.velocity_rad_s[0] > 0.25, "{later:?}");
    let rec = f.finish();
    assert_eq!(rec.frozen_reads, 1);
    assert!(rec.encoder_bias_rad.iter().all(|b| b.abs() <= 0.002));
}

#[test]
fn a_weak_gripper_closes_slower_by_its_factor_and_reports_the_duty_it_was_told() {
    let faults = HardwareFaults {
        gripper: Some(GripperFaults {
            weak_probability: 1.0,
            weak_factor: [0.25, 0.25],
        }),
        ..HardwareFaults::default()
    };
    let spec = ArmModel::seaarm2().gripper.unwrap();
    let mut w = world();
    let mut f = FaultySim::new(&mut w, faults, 2).unwrap();
    f.set_pwm(-1.0).unwrap();
    f.sleep(0.1).unwrap();
    let g = f.read_gripper().unwrap();
    // Opening at a quarter of full speed for 0.1 s.
    let expected = 0.25 * spec.max_velocity_rad_s * 0.1;
    assert!(
        (g.angle_rad - expected).abs() < 1e-9,
        "{} vs {expected}",
        g.angle_rad
    );
    assert_eq!(g.pwm_duty, -1.0);
    assert_eq!(f.finish().gripper_weak_factor, Some(0.25));
}

#[test]
fn a_nudge_moves_the_target_once_by_the_drawn_distance() {
    let faults = HardwareFaults {
        world: Some(WorldFaults {
            drift_probability: 0.0,
            nudge_probability: 1.0,
            nudge_time_s: [0.5, 0.5],
            nudge_distance_m: [0.02, 0.02],
            nudge_yaw_rad: [0.0, 0.0],
            turbidity_spike: Windows::NEVER,
            ..WorldFaults::default()
        }),
        ..HardwareFaults::default()
    };
    let mut w = world();
    w.scene_mut()
        .add_fish("target", 0.2, 0.4, 0.0, 0.0, false)
        .unwrap();
    let p0 = w.scene().objects[0].pose.translation.vector;
    let mut f = FaultySim::new(&mut w, faults, 9).unwrap();
    f.sleep(0.4).unwrap();
    assert_eq!(f.world().scene().objects[0].pose.translation.vector, p0);
    f.sleep(0.2).unwrap();
    let p1 = f.world().scene().objects[0].pose.translation.vector;
    assert!(((p1 - p0).norm() - 0.02).abs() < 1e-12, "{p1:?}");
    assert!((p1.z - p0.z).abs() < 1e-15);
    let rec = f.finish();
    assert!(rec.nudged_at_s.is_some_and(|t| (0.5..0.51).contains(&t)));
}

#[test]
fn bad_rates_name_the_field_and_value() {
    let mut faults = HardwareFaults::all();
    if let Some(c) = faults.camera.as_mut() {
        c.freeze.duration_s = [2.0, 1.0];
    }
    let mut w = world();
    let e = FaultySim::new(&mut w, faults, 0).unwrap_err().to_string();
    assert!(
        e.contains("camera.freeze.duration_s") && e.contains('2'),
        "{e}"
    );
}
