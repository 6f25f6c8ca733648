#![allow(clippy::unwrap_used, clippy::print_stdout)] // tests may

//! The navigation loop closed in simulation: `seagrasp-sim`'s navigation sensors
//! (`nav_sensors`, with their default noise, heading-bias drift, detection misses and 1 %
//! outlier fixes) sampled along a circle, converted from the HAL readings the way the mission
//! will convert them, into `seagrasp-nav`'s EKF; the estimate is scored against the truth the
//! filter never sees.

use seagrasp_hal::NavigationReadings;
use seagrasp_nav::filter::wrap_angle;
use seagrasp_nav::{NavConfig, Navigator, ProcessSummary};
use seagrasp_sim::nav_sensors::{NavSensorConfig, NavSensorSim, TruthState};

/// A circle of radius 1.5 m about the tank's origin at 0.2 m/s, 3 m deep, 2 m above the floor,
/// heading along the track (integrated analytically).
fn circle(t: f64) -> TruthState {
    let (radius, speed) = (1.5, 0.2);
    let omega = speed / radius;
    let psi = omega * t;
    TruthState {
        position_ned_m: [radius * psi.sin(), -radius * psi.cos(), 3.0],
        rpy_rad: [0.0, 0.0, wrap_angle(psi)],
        velocity_body_m_s: [speed, 0.0, 0.0],
        angular_rate_rad_s: [0.0, 0.0, omega],
        altitude_m: 2.0,
    }
}

/// The HAL readings into the navigator, by the mission's own conversion.
fn process(nav: &mut Navigator, r: &NavigationReadings) -> ProcessSummary {
    let m = seagrasp_mission::amphora::navigation::measurements(r);
    nav.process(&m.dvl, &m.ahrs, &m.depth, &m.fixes).unwrap()
}

struct Scores {
    /// (t, position error m, yaw error rad) every 0.1 s after 20 s.
    errors: Vec<(f64, f64, f64)>,
    fixes_used: usize,
    fixes_rejected: usize,
}

fn run(seed: u64, duration_s: f64, fixes_until_s: f64) -> Scores {
    let mut sensors = NavSensorSim::new(NavSensorConfig::default(), seed).unwrap();
    let mut nav = Navigator::new(NavConfig::default()).unwrap();
    let mut scores = Scores {
        errors: Vec::new(),
        fixes_used: 0,
        fixes_rejected: 0,
    };
    let dt = 0.01;
    for k in 0..=(duration_s / dt).round() as usize {
        let t = k as f64 * dt;
        let truth = circle(t);
        let mut readings = sensors.sample(t, &truth).unwrap();
        if t > fixes_until_s {
            readings.fixes.clear();
        }
        let n_fixes = readings.fixes.len();
        let s = process(&mut nav, &readings);
        assert_eq!((s.invalid, s.stale), (0, 0), "{:?}", s.first_error);
        if n_fixes > 0 && nav.is_initialised() {
            scores.fixes_rejected += s.rejected;
            scores.fixes_used += n_fixes;
        }
        if t >= 20.0 && k % 10 == 0 {
            nav.predict_to(t).unwrap();
            let e = nav.estimate().unwrap();
            let p = truth.position_ned_m;
            let err = (0..3)
                .map(|i| (e.position_ned_m[i] - p[i]).powi(2))
                .sum::<f64>()
                .sqrt();
            let yaw = wrap_angle(e.rpy_rad[2] - truth.rpy_rad[2]).abs();
            scores.errors.push((t, err, yaw));
        }
    }
    scores
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn max(v: &[f64]) -> f64 {
    v.iter().copied().fold(0.0, f64::max)
}

#[test]
fn the_filter_on_simulated_sensors_tracks_a_circle_to_millimetres() {
    for seed in [1, 2, 3] {
        let s = run(seed, 300.0, f64::INFINITY);
        let pos: Vec<f64> = s.errors.iter().map(|e| e.1).collect();
        let yaw: Vec<f64> = s.errors.iter().map(|e| e.2).collect();
        println!(
            "seed {seed}, with fixes: position error median {:.1} mm, max {:.1} mm; yaw median \
             {:.2}°, max {:.2}°; fixes {} ({} gated)",
            1e3 * median(pos.clone()),
            1e3 * max(&pos),
            median(yaw.clone()).to_degrees(),
            max(&yaw).to_degrees(),
            s.fixes_used,
            s.fixes_rejected,
        );
        assert!(median(pos.clone()) <= 0.010);
        assert!(median(yaw.clone()) <= 1f64.to_radians());
        assert!(max(&pos) < 0.05, "an outlier got through: {}", max(&pos));
    }
}

#[test]
fn without_fixes_the_error_grows() {
    for seed in [1, 2] {
        let with = run(seed, 200.0, f64::INFINITY);
        let without = run(seed, 200.0, 20.0);
        let median_with = median(with.errors.iter().map(|e| e.1).collect());
        let early = median(
            without
                .errors
                .iter()
                .filter(|e| e.0 < 40.0)
                .map(|e| e.1)
                .collect(),
        );
        let late = median(
            without
                .errors
                .iter()
                .filter(|e| e.0 > 180.0)
                .map(|e| e.1)
                .collect(),
        );
        println!(
            "seed {seed}: fixes withheld after 20 s: median error 20–40 s {:.1} mm, 180–200 s \
             {:.1} mm (with fixes {:.1} mm)",
            1e3 * early,
            1e3 * late,
            1e3 * median_with
        );
        // On a circle a constant heading error integrates to a bounded offset (the track
        // closes), so the growth is the DVL noise's random walk and the bias's drift: slow.
        assert!(late > 2.0 * early && late > 2.0 * median_with);
    }
}
