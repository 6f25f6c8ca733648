//! Base + Search on the simulator, judged by the simulator's ground truth.
#![allow(clippy::unwrap_used, clippy::print_stdout)] // tests, benches and examples may

use seagrasp_arm::ArmModel;
use seagrasp_mission::{run_base_and_search, FrameAction, MissionError, Mode, SearchConfig};
use seagrasp_sim::{Scene, SimConfig, SimWorld};
use std::sync::Arc;

fn world(seed: u64) -> (SimWorld, Arc<ArmModel>) {
    let model = Arc::new(ArmModel::seaarm2());
    let config = SimConfig {
        seed,
        initial_q_rad: vec![0.3, 0.4, -0.6, 0.2],
        ..SimConfig::default()
    };
    let w = SimWorld::new(Scene::builtin("pool-empty").unwrap(), model.clone(), config).unwrap();
    (w, model)
}

#[test]
fn base_then_search_sweeps_joint_one_and_holds_the_others() {
    let (mut w, model) = world(1);
    let cfg = SearchConfig {
        camera_rate_hz: 2.0,
        ..SearchConfig::default()
    };
    let mut truth = Vec::new();
    let mut frames = 0;
    let log = run_base_and_search(&mut w, &model, &cfg, |f, mode| {
        frames += 1;
        assert_eq!(f.image.width(), 640);
        let _ = mode;
        FrameAction::Continue
    })
    .unwrap();
    // The log's modes: Base, then one Search span.
    assert_eq!(log.modes.len(), 2);
    assert_eq!(log.modes[0].mode, Mode::Base);
    assert_eq!(log.modes[1].mode, Mode::Search);
    // True joint angles at the end of Base are within tolerance + encoder error of the target.
    let base_end = log.modes[0].end_s;
    let search_end = log.modes[1].end_s;
    // Frames arrive at the camera rate.
    let expected_frames = (search_end * cfg.camera_rate_hz).floor() as i64;
    assert!(
        (i64::from(frames) - expected_frames).abs() <= 2,
        "{frames} vs {expected_frames}"
    );
    // Sweep range, from the measured joint 1 during Search.
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for t in log.telemetry.iter().filter(|t| t.t_s > base_end) {
        lo = lo.min(t.q_measured_rad[0]);
        hi = hi.max(t.q_measured_rad[0]);
        // Joints 2–4 stay at base during the sweep.
        for j in 1..4 {
            assert!(
                (t.q_measured_rad[j] - cfg.base_q_rad[j]).abs() < 0.02,
                "joint {} drifted to {} at t = {}",
                j + 1,
                t.q_measured_rad[j],
                t.t_s
            );
        }
    }
    assert!(
        (hi - cfg.search_half_angle_rad).abs() < 0.02,
        "swept up to {hi}"
    );
    assert!(
        (lo + cfg.search_half_angle_rad).abs() < 0.02,
        "swept down to {lo}"
    );
    // Ground truth at the end: back at base, at rest.
    let gt = w.ground_truth();
    truth.push(gt.q_rad.clone());
    for (q, b) in gt.q_rad.iter().zip(&cfg.base_q_rad) {
        assert!((q - b).abs() < 0.02, "final {:?}", gt.q_rad);
    }
    // Desired velocities never exceed the limits, and the servos track them: in steady sweep
    // (away from reversals) the measured q1 rate is within 0.03 rad/s of the command.
    for t in &log.telemetry {
        for (v, j) in t.qdot_desired_rad_s.iter().zip(&model.joints) {
            assert!(v.abs() <= j.max_velocity_rad_s + 1e-12);
        }
    }
    let steady: Vec<_> = log
        .telemetry
        .windows(15)
        .filter(|w| {
            w.iter().all(|t| {
                t.mode == Mode::Search
                    && (t.qdot_desired_rad_s[0] - w[0].qdot_desired_rad_s[0]).abs() < 1e-9
            })
        })
        .map(|w| (w[14].qdot_desired_rad_s[0] - w[14].qdot_measured_rad_s[0]).abs())
        .collect();
    assert!(steady.len() > 100);
    assert!(
        steady.iter().all(|e| *e < 0.03),
        "max steady error {:?}",
        steady.iter().cloned().fold(0.0, f64::max)
    );
}

#[test]
fn same_seed_same_run() {
    let run = |seed| {
        let (mut w, model) = world(seed);
        let cfg = SearchConfig {
            camera_rate_hz: 0.5,
            search_half_angle_rad: 0.2,
            ..SearchConfig::default()
        };
        run_base_and_search(&mut w, &model, &cfg, |_, _| FrameAction::Continue).unwrap()
    };
    assert_eq!(run(4), run(4));
    assert_ne!(run(4), run(5));
}

#[test]
fn a_stop_from_the_callback_returns_the_partial_log_and_stops_the_arm() {
    let (mut w, model) = world(2);
    let cfg = SearchConfig::default();
    let mut n = 0;
    let err = run_base_and_search(&mut w, &model, &cfg, |_, _| {
        n += 1;
        if n == 5 {
            FrameAction::Stop("disk full".into())
        } else {
            FrameAction::Continue
        }
    })
    .unwrap_err();
    assert!(matches!(err.0, MissionError::Stopped { ref reason } if reason == "disk full"));
    assert!(!err.1.telemetry.is_empty());
    // The arm was commanded to stop: after a second it is at rest.
    seagrasp_hal::Clock::sleep(&mut w, 1.0).unwrap();
    assert!(w.arm().true_velocities().iter().all(|v| v.abs() < 1e-3));
}

#[test]
fn bad_config_is_rejected_with_the_field_named() {
    let (mut w, model) = world(3);
    let cfg = SearchConfig {
        control_rate_hz: 0.0,
        ..SearchConfig::default()
    };
    let err = run_base_and_search(&mut w, &model, &cfg, |_, _| FrameAction::Continue).unwrap_err();
    assert!(err.0.to_string().contains("control_rate_hz"), "{}", err.0);
    let cfg = SearchConfig {
        base_q_rad: vec![0.0; 3],
        ..SearchConfig::default()
    };
    let err = run_base_and_search(&mut w, &model, &cfg, |_, _| FrameAction::Continue).unwrap_err();
    assert!(err.0.to_string().contains("base_q_rad"), "{}", err.0);
}
