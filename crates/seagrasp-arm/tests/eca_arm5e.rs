//! The ECA ARM 5E: the shipped TOML equals the presets, the DH table's FK equals UWSim's URDF
//! chain (composed here by hand from the URDF's joint origins and axes), and the mass data
//! reproduce paper 2's 29 kg in air / 12 kg in water.
#![allow(clippy::unwrap_used, clippy::print_stdout)] // tests, benches and examples may

use std::path::Path;

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use proptest::prelude::*;
use seagrasp_arm::{forward_kinematics, ArmData, ArmError, ArmInertia, ArmModel};

fn shipped_text() -> String {
    std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("arms/eca_arm5e.toml"))
        .unwrap()
}

#[test]
fn shipped_file_equals_presets() {
    let (model, inertia) = ArmModel::from_toml_str_with_inertia(&shipped_text(), "eca").unwrap();
    assert_eq!(model, ArmModel::eca_arm5e());
    assert_eq!(inertia, Some(ArmInertia::eca_arm5e()));
    // The plain loader accepts the file too (the [[links]] section is optional extra data).
    assert_eq!(
        ArmModel::from_toml_str(&shipped_text(), "eca").unwrap(),
        ArmModel::eca_arm5e()
    );
    assert_eq!(model.frame_index("gripper").unwrap(), 5);
    assert_eq!(model.frame_index("claw").unwrap(), 5);
    assert_eq!(model.frame_index("base").unwrap(), 0);
}

#[test]
fn toml_round_trip_with_inertia_and_seaarm2_has_none() {
    let (m, i) = (ArmModel::eca_arm5e(), ArmInertia::eca_arm5e());
    let text = m.to_toml_string_with_inertia(Some(&i)).unwrap();
    let (m2, i2) = ArmModel::from_toml_str_with_inertia(&text, "rt").unwrap();
    assert_eq!((m2, i2), (m, Some(i)));
    let sea = ArmModel::seaarm2().to_toml_string().unwrap();
    assert_eq!(
        ArmModel::from_toml_str_with_inertia(&sea, "s").unwrap().1,
        None
    );
}

#[test]
fn bad_link_data_names_the_field_and_value() {
    let text = shipped_text().replacen("mass_kg = 10.0", "mass_kg = -10.0", 1);
    let err = ArmModel::from_toml_str_with_inertia(&text, "bad.toml").unwrap_err();
    let msg = err.to_string();
    assert!(
        matches!(err, ArmError::Config { ref field, .. } if field == "links[2].mass_kg"),
        "{msg}"
    );
    assert!(msg.contains("bad.toml") && msg.contains("-10"), "{msg}");
    // The plain loader rejects it too.
    assert!(ArmModel::from_toml_str(&text, "bad.toml").is_err());
    let text = shipped_text().replacen("frame = 4", "frame = 9", 1);
    let err = ArmModel::from_toml_str_with_inertia(&text, "bad.toml").unwrap_err();
    assert!(err.to_string().contains("links[4].frame"), "{err}");
    let text = shipped_text().replacen(
        "inertia_kg_m2 = [0.0125, 0.163, 0.163]",
        "inertia_kg_m2 = [0.5, 0.163, 0.163]",
        1,
    );
    let err = ArmModel::from_toml_str_with_inertia(&text, "bad.toml").unwrap_err();
    assert!(
        err.to_string().contains("links[2].inertia_kg_m2[0]"),
        "{err}"
    );
}

#[test]
fn mass_is_29_kg_in_air_and_12_kg_in_fresh_water() {
    let i = ArmInertia::eca_arm5e();
    assert!((i.total_mass_kg() - 29.0).abs() < 1e-12);
    let in_water = i.total_mass_kg() - 1000.0 * i.total_displaced_volume_m3();
    assert!((in_water - 12.0).abs() < 1e-9, "{in_water}");
}

/// URDF `origin xyz rpy` as an isometry: `Tr(xyz)·Rz(yaw)·Ry(pitch)·Rx(roll)`.
fn origin(xyz: [f64; 3], rpy: [f64; 3]) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(xyz[0], xyz[1], xyz[2]),
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), rpy[2])
            * UnitQuaternion::from_axis_angle(&Vector3::y_axis(), rpy[1])
            * UnitQuaternion::from_axis_angle(&Vector3::x_axis(), rpy[0]),
    )
}

fn about(axis: [f64; 3], angle: f64) -> Isometry3<f64> {
    let a = nalgebra::Unit::new_normalize(Vector3::from(axis));
    Isometry3::from_parts(
        Translation3::identity(),
        UnitQuaternion::from_axis_angle(&a, angle),
    )
}

/// The chain of uwsim/data/scenes/g500ARM5.urdf from `part0`: (part1, part2, part3, part4_base).
fn urdf_chain(q: &[f64; 4]) -> [Isometry3<f64>; 4] {
    let p1 = origin([0.0; 3], [0.0; 3]) * about([0.0, 0.0, -1.0], q[0]);
    let p2 = p1 * origin([0.077, 0.0, -0.130], [0.0, 0.209, 0.0]) * about([0.0, 1.0, 0.0], q[1]);
    let p3 = p2 * origin([0.44278, 0.0, 0.0], [0.0, 0.262, 0.0]) * about([0.0, 1.0, 0.0], q[2]);
    let p4 = p3 * origin([0.320, 0.0, 0.077], [0.0; 3]) * about([1.0, 0.0, 0.0], q[3]);
    [p1, p2, p3, p4]
}

fn assert_close(a: &Isometry3<f64>, b: &Isometry3<f64>, what: &str) {
    let dt = (a.translation.vector - b.translation.vector).norm();
    let dr = (a.rotation.to_rotation_matrix().matrix() - b.rotation.to_rotation_matrix().matrix())
        .abs()
        .max();
    assert!(
        dt < 1e-12 && dr < 1e-12,
        "{what}: translation off by {dt:e}, rotation by {dr:e}"
    );
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    /// DH frames 1, 2, 4, 5 against the URDF links: frame 1 sits on the shoulder axis with
    /// axes (x, −z, y) of part1·Ry(0.209 + q2)'s parent, etc. — checked as full poses.
    #[test]
    fn dh_fk_equals_the_urdf_chain(q in prop::array::uniform4(-3.2f64..3.2)) {
        let model = ArmModel::eca_arm5e();
        let mut data = ArmData::new(&model);
        forward_kinematics(&model, &mut data, &q, 0.0).unwrap();
        let [_, p2, p3, p4] = urdf_chain(&q);
        // R1 maps DH axes to URDF axes: x → x, y → −z, z → y (a turn of −π/2 about x).
        let r1 = about([1.0, 0.0, 0.0], -std::f64::consts::FRAC_PI_2);
        // R3: x → z, y → −y, z → x (a half turn about (x + z)/√2).
        let r3 = about([1.0, 0.0, 1.0], std::f64::consts::PI);
        let f = data.frames();
        // Frame 1: on the shoulder axis (part2's origin), orientation before the shoulder turns.
        assert_close(&f[1], &(p2 * about([0.0, 1.0, 0.0], -(0.209 + q[1])) * r1), "frame 1");
        // Frame 2: on the elbow axis (part3's origin), orientation before the elbow turns.
        assert_close(&f[2], &(p3 * about([0.0, 1.0, 0.0], -(0.262 + q[2])) * r1), "frame 2");
        // Frame 3: the foot of the common normal on the wrist axis, part3 (0, 0, 0.077).
        let foot = p3 * nalgebra::Point3::new(0.0, 0.0, 0.077);
        prop_assert!((f[3].translation.vector - foot.coords).norm() < 1e-12);
        // Frame 4: part4_base with the DH axes (z along the wrist-roll axis = part4 x).
        assert_close(&f[4], &(p4 * r3), "frame 4");
        // Frame 5: 0.07 further along the approach axis, midway between the jaw hinges
        // (URDF jaw origins (0.07, 0, ±0.04) in part4_base).
        let hinge_mid = (p4 * nalgebra::Point3::new(0.07, 0.0, 0.04)).coords / 2.0
            + (p4 * nalgebra::Point3::new(0.07, 0.0, -0.04)).coords / 2.0;
        prop_assert!((f[5].translation.vector - hinge_mid).norm() < 1e-12);
        assert_close(&f[5], &(p4 * origin([0.07, 0.0, 0.0], [0.0; 3]) * r3), "frame 5");
    }
}
