//! `seagrasp sim vehicle`, run as a user would.
#![allow(clippy::unwrap_used, clippy::print_stdout)] // tests, benches and examples may

mod common;

use common::{fails_cleanly, json};

#[test]
fn a_constant_yaw_moment_spins_it_at_the_damping_balance() {
    // N = N_r r + N_r|r| r² ⇒ r = (−130 + √(130² + 4·180·20)) / (2·180) for N = 20 N·m.
    let v = json(&[
        "sim",
        "vehicle",
        "--wrench",
        "0,0,0,0,0,20",
        "--seconds",
        "20",
        "--json",
    ]);
    let nu: Vec<f64> = v["velocity"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    let expected = (-130.0 + (130.0f64.powi(2) + 4.0 * 180.0 * 20.0).sqrt()) / 360.0;
    assert!(
        (nu[5] - expected).abs() < 1e-6,
        "r = {} vs {expected}",
        nu[5]
    );
    let rpy = v["pose"]["rpy"].as_array().unwrap();
    assert_eq!(rpy.len(), 3);
    assert_eq!(v["pose"]["position"].as_array().unwrap().len(), 3);
}

#[test]
fn bad_wrench_and_seconds_are_clear_errors() {
    fails_cleanly(
        &["sim", "vehicle", "--wrench", "1,2", "--seconds", "1"],
        &["--wrench", "6 values"],
    );
    fails_cleanly(
        &[
            "sim",
            "vehicle",
            "--wrench",
            "1,2,3,4,5,NaN",
            "--seconds",
            "1",
        ],
        &["not finite"],
    );
    fails_cleanly(
        &[
            "sim",
            "vehicle",
            "--wrench",
            "1,2,3,4,5,6",
            "--seconds",
            "-1",
        ],
        &["--seconds", "-1"],
    );
    fails_cleanly(
        &[
            "sim",
            "vehicle",
            "--wrench",
            "1,2,3,4,5,6",
            "--seconds",
            "1",
            "--vehicle",
            "/nonexistent/v.toml",
        ],
        &["/nonexistent/v.toml"],
    );
}
