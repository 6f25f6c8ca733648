#![allow(clippy::unwrap_used, clippy::print_stdout)] // tests, benches and examples may
//! The vehicle file: the Girona 500 numbers against UWSim's yaml, round trips and errors.

use approx::assert_relative_eq;
use nalgebra::{Matrix6, Matrix6xX};
use seagrasp_vehicle::{VehicleError, VehicleModel, GIRONA500_TOML};

/// `g500/dynamics/Mrb` of uji-ros-pkg/underwater_simulation's dynamics_g500.yaml, row by row.
const UWSIM_MRB: [f64; 36] = [
    98.0, 0.0, 0.0, 0.0, 4.9, -0.0, //
    0.0, 98.0, 0.0, -4.9, 0.0, 0.0, //
    0.0, 0.0, 98.0, 0.0, -0.0, 0.0, //
    0.0, -4.9, 0.0, 8.0, 0.0, 0.0, //
    4.9, 0.0, -0.0, 0.0, 8.0, 0.0, //
    -0.0, 0.0, 0.0, 0.0, 0.0, 8.0,
];

#[test]
fn girona500_rigid_body_mass_matrix_is_uwsims_mrb() {
    let m = VehicleModel::girona500();
    let expected = Matrix6::from_row_slice(&UWSIM_MRB);
    assert_relative_eq!(*m.rigid_body_mass_matrix(), expected, epsilon = 1e-12);
    let ma = Matrix6::from_diagonal(&nalgebra::Vector6::new(49.0, 49.0, 49.0, 0.0, 0.0, 0.0));
    assert_relative_eq!(*m.added_mass_matrix(), ma, epsilon = 1e-12);
}

#[test]
fn girona500_allocation_matrix_is_uwsims_with_the_force_factored_out() {
    // The yaml's allocation_matrix is B·diag(ct|du|) with dh = 0.4, dv = 0.35; its force per
    // thruster is ct|du|du, so B alone is the matrix with ct|du| replaced by 1.
    let (dh, dv) = (0.4, 0.35);
    #[rustfmt::skip]
    let uwsim = Matrix6xX::from_row_slice(&[
        -1.0, -1.0, 0.0, 0.0, 0.0,
        0.0, 0.0, 0.0, 0.0, 1.0,
        0.0, 0.0, -1.0, -1.0, 0.0,
        0.0, 0.0, 0.0, 0.0, 0.0,
        0.0, 0.0, -dv, dv, 0.0,
        -dh, dh, 0.0, 0.0, 0.0,
    ]);
    let m = VehicleModel::girona500();
    assert_relative_eq!(*m.allocation_matrix(), uwsim, epsilon = 1e-12);
}

#[test]
fn girona500_weight_buoyancy_and_limits_are_uwsims() {
    let m = VehicleModel::girona500();
    assert_relative_eq!(m.weight_n(), 98.0 * 9.81, epsilon = 1e-9);
    // dynamics.py gravity(): F = 4/3 π r³ ρ g, r = 0.286 m, ρ = 1000 kg/m³.
    let b = 4.0 / 3.0 * std::f64::consts::PI * 0.286f64.powi(3) * 1000.0 * 9.81;
    assert_relative_eq!(m.buoyancy_n(), b, epsilon = 1e-9);
    assert!(
        (m.buoyancy_margin_n() - (-0.0871)).abs() < 1e-4,
        "{}",
        m.buoyancy_margin_n()
    );
    for t in m.thrusters() {
        // ct · (actuators_gain · actuators_maxsat)² = 6.835e-5 · 1500².
        assert_relative_eq!(t.max_thrust_n, 6.835e-5 * 1500.0 * 1500.0, epsilon = 1e-9);
        assert_relative_eq!(t.min_thrust_n, -6.835e-5 * 1500.0 * 1500.0, epsilon = 1e-9);
        assert_eq!(t.time_constant_s, 0.2);
    }
    assert_eq!(m.thruster_count(), 5);
}

#[test]
fn toml_round_trip_gives_an_equal_model() {
    let m = VehicleModel::girona500();
    let text = m.to_toml_string().unwrap();
    let back = VehicleModel::from_toml_str(&text, "round-trip").unwrap();
    assert_eq!(m, back);
}

fn config_err(text: &str) -> (String, String, String) {
    match VehicleModel::from_toml_str(text, "boat.toml") {
        Err(VehicleError::Config {
            source_name,
            field,
            message,
            ..
        }) => (source_name, field, message),
        other => panic!("expected a config error, got {other:?}"),
    }
}

#[test]
fn a_bad_value_is_named_with_file_field_and_value() {
    let text = GIRONA500_TOML.replace("mass_kg = 98.0", "mass_kg = -3.5");
    let (source, field, message) = config_err(&text);
    assert_eq!(source, "boat.toml");
    assert_eq!(field, "rigid_body.mass_kg");
    assert!(message.contains("-3.5"), "{message}");
    let e = VehicleModel::from_toml_str(&text, "boat.toml")
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("boat.toml") && e.contains("rigid_body.mass_kg") && e.contains("-3.5"),
        "{e}"
    );
}

#[test]
fn a_thruster_error_names_its_index() {
    let text = GIRONA500_TOML.replacen("time_constant_s = 0.2", "time_constant_s = 0.0", 3);
    let (_, field, message) = config_err(&text);
    assert_eq!(field, "thrusters[0].time_constant_s");
    assert!(
        message.contains("> 0") && message.contains('0'),
        "{message}"
    );
    let text = GIRONA500_TOML.replace("direction = [0.0, 1.0, 0.0]", "direction = [0.0, 2.0, 0.0]");
    let (_, field, message) = config_err(&text);
    assert_eq!(field, "thrusters[4].direction");
    assert!(
        message.contains("unit") && message.contains("2.0"),
        "{message}"
    );
}

#[test]
fn negative_damping_and_asymmetric_inertia_are_rejected() {
    let text = GIRONA500_TOML.replace(
        "linear_damping = [0.0, 0.0, 0.0, 130.0",
        "linear_damping = [0.0, -1.0, 0.0, 130.0",
    );
    let (_, field, message) = config_err(&text);
    assert_eq!(field, "hydrodynamics.linear_damping[1]");
    assert!(message.contains("-1"), "{message}");
    let text = GIRONA500_TOML.replace("[[8.0, 0.0, 0.0]", "[[8.0, 0.5, 0.0]");
    let (_, field, _) = config_err(&text);
    assert_eq!(field, "rigid_body.inertia_kg_m2[0][1]");
}

#[test]
fn missing_unknown_and_mistyped_fields_are_named() {
    let text = GIRONA500_TOML.replace("extra_buoyancy_n = 0.0", "");
    let (_, field, message) = config_err(&text);
    assert_eq!(field, "hydrostatics.extra_buoyancy_n");
    assert!(message.contains("missing"), "{message}");
    let text = GIRONA500_TOML.replace(
        "extra_buoyancy_n = 0.0",
        "extra_buoyancy_n = 0.0\nballast = 3",
    );
    let (_, field, _) = config_err(&text);
    assert_eq!(field, "hydrostatics.ballast");
    let text = GIRONA500_TOML.replace("mass_kg = 98.0", "mass_kg = \"heavy\"");
    let (_, field, message) = config_err(&text);
    assert_eq!(field, "rigid_body.mass_kg");
    assert!(
        message.contains("heavy") || message.contains("string"),
        "{message}"
    );
}

#[test]
fn a_syntax_error_gives_line_and_column() {
    let (_, field, message) = config_err("name = \"x\"\nmass_kg = = 3\n");
    assert_eq!(field, "<document>");
    assert!(message.contains("line 2"), "{message}");
}

#[test]
fn a_missing_file_is_an_io_error_naming_it() {
    let p = std::path::Path::new("/nonexistent/dir/boat.toml");
    let e = VehicleModel::from_toml_file(p).unwrap_err();
    assert!(matches!(e, VehicleError::Io { .. }));
    assert!(e.to_string().contains("/nonexistent/dir/boat.toml"));
}

#[test]
fn the_shipped_file_is_the_embedded_one() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("vehicles/girona500.toml");
    assert_eq!(
        VehicleModel::from_toml_file(&path).unwrap(),
        VehicleModel::girona500()
    );
}
