//! The simulator's referee: invalid commands counted (and NaN never integrated), contacts of
//! the arm with the floor counted as episodes.
#![allow(clippy::unwrap_used, clippy::print_stdout)] // tests, benches and examples may

use seagrasp_arm::ArmModel;
use seagrasp_hal::{ArmDriver, Clock, GripperDriver, HalError};
use seagrasp_sim::referee::InvalidReason;
use seagrasp_sim::{Scene, SimConfig, SimWorld};
use std::sync::Arc;

fn world(q: Vec<f64>) -> SimWorld {
    let config = SimConfig {
        initial_q_rad: q,
        parallel_render: false,
        ..SimConfig::default()
    };
    SimWorld::new(
        Scene::empty("referee"),
        Arc::new(ArmModel::seaarm2()),
        config,
    )
    .unwrap()
}

#[test]
fn an_arm_at_rest_breaks_no_rule() {
    let mut w = world(vec![0.0, 0.5, -0.9, 0.0]);
    w.command_velocities(&[0.1, -0.2, 0.3, 0.5]).unwrap();
    w.sleep(1.0).unwrap();
    let r = w.referee();
    assert_eq!(r.invalid_commands, 0, "{r:?}");
    assert_eq!(r.collisions, 0, "{r:?}");
    // The bodies: 8 links, the palm and two fingers.
    let bodies = w.referee_bodies();
    let names: Vec<&str> = bodies.iter().map(|(n, _)| n.as_str()).collect();
    assert_eq!(names.len(), 11, "{names:?}");
    assert_eq!(&names[8..], ["palm", "fixed finger", "moving finger"]);
}

#[test]
fn nan_and_too_fast_commands_are_counted_and_nan_is_never_integrated() {
    let mut w = world(vec![0.0, 0.5, -0.9, 0.0]);
    w.command_velocities(&[0.0, 0.2, 0.0, 0.0]).unwrap();
    w.sleep(0.5).unwrap();
    // NaN: refused with the HAL's error, the previous command stays in force.
    let err = w
        .command_velocities(&[0.0, f64::NAN, 0.0, 0.0])
        .unwrap_err();
    assert!(matches!(err, HalError::NonFinite { index: 1, .. }), "{err}");
    w.sleep(0.5).unwrap();
    let gt = w.ground_truth();
    assert!(gt.q_rad.iter().all(|q| q.is_finite()));
    assert!((gt.qdot_rad_s[1] - 0.2).abs() < 1e-3, "{:?}", gt.qdot_rad_s);
    // 2 rad/s on q3 (limit 0.6): clamped, and counted.
    w.command_velocities(&[0.0, 0.0, 2.0, 0.0]).unwrap();
    w.sleep(1.0).unwrap();
    let gt = w.ground_truth();
    assert!(gt.qdot_rad_s[2] <= 0.6 + 1e-12, "{:?}", gt.qdot_rad_s);
    // A PWM duty out of range: refused and counted.
    assert!(w.set_pwm(f64::INFINITY).is_err());
    // Exactly at the limit is fine.
    w.command_velocities(&[0.6, -0.6, 0.0, 1.0]).unwrap();
    let r = w.referee();
    assert_eq!(r.invalid_commands, 3, "{r:?}");
    let e = &r.invalid_command_examples;
    assert_eq!(
        (e[0].joint.as_str(), e[0].reason, e[0].t_s),
        ("q2", InvalidReason::NonFinite, 0.5)
    );
    assert!(e[0].value.is_nan());
    assert_eq!(
        (e[1].joint.as_str(), e[1].reason, e[1].value, e[1].limit),
        ("q3", InvalidReason::TooFast, 2.0, 0.6)
    );
    assert!((e[1].t_s - 1.0).abs() < 1e-9);
    assert_eq!(
        (e[2].joint.as_str(), e[2].reason),
        ("gripper", InvalidReason::NonFinite)
    );
}

/// The lowest point of the arm's bodies at `q` other than the base's `link 1`, metres above
/// the floor.
fn lowest(q: &[f64]) -> f64 {
    world(q.to_vec())
        .referee_bodies()
        .iter()
        .skip(1)
        .flat_map(|(_, caps)| caps.iter().map(|c| c.a.z.min(c.b.z) - c.radius_m))
        .fold(f64::INFINITY, f64::min)
}

#[test]
fn driving_the_arm_into_the_floor_is_a_collision_counted_once_per_episode() {
    let q0 = [0.0, 0.6, -1.2, 0.0];
    let start = lowest(&q0);
    assert!(start > 0.0, "starts clear of the floor ({start} m)");
    // Which way of q2 lowers the arm.
    let sign = if lowest(&[0.0, 0.7, -1.2, 0.0]) < start {
        1.0
    } else {
        -1.0
    };
    let mut w = world(q0.to_vec());
    w.command_velocities(&[0.0, sign * 0.4, 0.0, 0.0]).unwrap();
    let mut ticks = 0;
    while w.referee().collisions == 0 {
        w.sleep(0.02).unwrap();
        ticks += 1;
        assert!(ticks < 500, "no contact after 10 s");
    }
    // Stop and stay there: the contact goes on, still the episodes counted when they began.
    w.command_velocities(&[0.0; 4]).unwrap();
    let n = w.referee().collisions;
    for _ in 0..50 {
        w.sleep(0.02).unwrap();
    }
    let r = w.referee().clone();
    assert_eq!(r.collisions, n, "{r:?}");
    assert!(lowest(&w.ground_truth().q_rad) < 0.0);
    let c = &r.collision_examples[0];
    println!("first contact {c:?}");
    assert_eq!(c.what, "floor");
    // Seen entering (every 2 ms physics step) and stopped within the servo's lag.
    assert!(c.depth_m > 0.0 && c.depth_m < 0.02, "{c:?}");
    // Back up out of the floor and down again: new episodes.
    w.command_velocities(&[0.0, -sign * 0.4, 0.0, 0.0]).unwrap();
    for _ in 0..ticks {
        w.sleep(0.02).unwrap();
    }
    assert!(lowest(&w.ground_truth().q_rad) > 0.0);
    w.command_velocities(&[0.0, sign * 0.4, 0.0, 0.0]).unwrap();
    for _ in 0..ticks {
        w.sleep(0.02).unwrap();
    }
    assert!(w.referee().collisions > n, "{:?}", w.referee());
    assert_eq!(w.referee().invalid_commands, 0);
}
