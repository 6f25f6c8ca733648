//! TOML arm configurations: the shipped SeaArm-2 file, round trips, and error messages that name
//! the source, the field path and the value.
#![allow(clippy::unwrap_used, clippy::print_stdout)] // tests, benches and examples may

use std::path::{Path, PathBuf};

use proptest::prelude::*;
use seagrasp_arm::{ArmError, ArmModel, DhVariable};

fn shipped_path() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("arms/seaarm2.toml")
}

fn shipped_text() -> String {
    std::fs::read_to_string(shipped_path()).unwrap()
}

/// Replaces the `n`-th (0-based) occurrence of `from` in `text`.
fn replace_nth(text: &str, from: &str, to: &str, n: usize) -> String {
    let (pos, _) = text
        .match_indices(from)
        .nth(n)
        .unwrap_or_else(|| panic!("no occurrence {n} of {from:?}"));
    format!("{}{}{}", &text[..pos], to, &text[pos + from.len()..])
}

fn config_error(text: &str) -> (String, String, String) {
    match ArmModel::from_toml_str(text, "bad_arm.toml") {
        Err(e @ ArmError::Config { .. }) => {
            let display = e.to_string();
            let ArmError::Config {
                source_name, field, ..
            } = e
            else {
                unreachable!()
            };
            assert_eq!(source_name, "bad_arm.toml");
            (field, display.clone(), display)
        }
        other => panic!("expected a Config error, got {other:?}"),
    }
}

#[test]
fn shipped_file_equals_preset() {
    let loaded = ArmModel::from_toml_file(&shipped_path()).unwrap();
    assert_eq!(loaded, ArmModel::seaarm2());
}

#[test]
fn toml_round_trip_preserves_models() {
    let preset = ArmModel::seaarm2();
    let text = preset.to_toml_string().unwrap();
    assert_eq!(
        ArmModel::from_toml_str(&text, "round-trip").unwrap(),
        preset
    );

    // A variant without gripper, with a geared joint and an extra frame name.
    let mut m = ArmModel::seaarm2();
    m.name = "geared".into();
    m.gripper = None;
    m.rows.pop();
    m.named_frames.remove("gripper");
    m.named_frames.insert("wrist".into(), 7);
    m.rows[3].as_dh_mut().unwrap().variable = DhVariable::Joint {
        index: 1,
        scale: -2.5,
    };
    m.rows[0].as_dh_mut().unwrap().d_m = 0.1 + 0.2; // not exactly representable: must still round-trip bit-exactly
    assert_eq!(m.validate(), Ok(()));
    let text = m.to_toml_string().unwrap();
    assert!(!text.contains("[gripper]"), "{text}");
    assert_eq!(ArmModel::from_toml_str(&text, "geared").unwrap(), m);
}

#[test]
fn wrong_type_names_source_field_and_value() {
    let text = replace_nth(&shipped_text(), "a_m = 0.112", "a_m = \"abc\"", 0);
    let (field, display, _) = config_error(&text);
    assert_eq!(field, "rows[3].a_m");
    assert_eq!(
        display,
        "arm config 'bad_arm.toml': field 'rows[3].a_m': invalid type: string \"abc\", expected f64"
    );
}

#[test]
fn missing_field_names_the_field() {
    let text = replace_nth(&shipped_text(), "a_m = 0.112\n", "", 0);
    let (field, display, _) = config_error(&text);
    assert_eq!(field, "rows[3].a_m");
    assert!(display.contains("missing field `a_m`"), "{display}");
    assert!(
        display.starts_with("arm config 'bad_arm.toml': field 'rows[3].a_m'"),
        "{display}"
    );

    let text = shipped_text().replace("name = \"seaarm2\"\n", "");
    let (field, _, _) = config_error(&text);
    assert_eq!(field, "name");
}

#[test]
fn lower_above_upper_names_field_and_value() {
    let text = replace_nth(&shipped_text(), "lower_rad = -1.9", "lower_rad = 2.5", 0);
    let (field, display, _) = config_error(&text);
    assert_eq!(field, "joints[1].lower_rad");
    assert!(
        display.contains("'bad_arm.toml'")
            && display.contains("2.5")
            && display.contains("upper_rad = 1.9"),
        "{display}"
    );
}

#[test]
fn negative_velocity_names_field_and_value() {
    let text = replace_nth(
        &shipped_text(),
        "max_velocity_rad_s = 1.0",
        "max_velocity_rad_s = -0.3",
        0,
    );
    let (field, display, _) = config_error(&text);
    assert_eq!(field, "joints[3].max_velocity_rad_s");
    assert!(
        display.contains("-0.3") && display.contains("positive"),
        "{display}"
    );

    let text = shipped_text().replace("max_velocity_rad_s = 0.8", "max_velocity_rad_s = 0.0");
    let (field, _, _) = config_error(&text);
    assert_eq!(field, "gripper.max_velocity_rad_s");
}

#[test]
fn unknown_frame_index_names_frame_and_value() {
    let text = shipped_text().replace("camera = 8", "camera = 12");
    let (field, display, _) = config_error(&text);
    assert_eq!(field, "frames.camera");
    assert!(
        display.contains("12") && display.contains("0..=10"),
        "{display}"
    );

    let text = shipped_text().replace("camera = 8", "camera = -1");
    let (field, display, _) = config_error(&text);
    assert_eq!(field, "frames.camera");
    assert!(display.contains("-1"), "{display}");
}

#[test]
fn joint_index_out_of_range_names_row_and_value() {
    let text = replace_nth(&shipped_text(), "joint = 2", "joint = 7", 0);
    let (field, display, _) = config_error(&text);
    assert_eq!(field, "rows[4].joint");
    assert!(
        display.contains("7") && display.contains("4 joints"),
        "{display}"
    );

    // Two rows driving q2 (and none driving q3).
    let text = replace_nth(&shipped_text(), "joint = 2", "joint = 1", 0);
    let (field, display, _) = config_error(&text);
    assert_eq!(field, "rows[4].joint");
    assert!(display.contains("rows[3]"), "{display}");
}

#[test]
fn inconsistent_row_drivers_are_rejected() {
    let text = replace_nth(
        &shipped_text(),
        "joint = 0\n",
        "joint = 0\ngripper = true\n",
        0,
    );
    assert_eq!(config_error(&text).0, "rows[0].gripper");
    let text = replace_nth(
        &shipped_text(),
        "alpha_rad = 0.0\n\n",
        "alpha_rad = 0.0\nscale = 2.0\n\n",
        0,
    );
    let (field, display, _) = config_error(&text);
    assert_eq!(field, "rows[1].scale");
    assert!(display.contains("2"), "{display}");
    // Gripper row without a [gripper] table.
    let start = shipped_text().find("# Gripper opening angle").unwrap();
    let end = shipped_text().find("# Named frames").unwrap();
    let mut text = shipped_text();
    text.replace_range(start..end, "");
    assert_eq!(config_error(&text).0, "rows[9].gripper");
}

#[test]
fn unknown_fields_and_syntax_errors_are_located() {
    let text = replace_nth(
        &shipped_text(),
        "a_m = 0.112",
        "a_m = 0.112\nlength_mm = 3",
        0,
    );
    let (field, display, _) = config_error(&text);
    assert_eq!(field, "rows[3].length_mm");
    assert!(display.contains("unknown field `length_mm`"), "{display}");

    let text = replace_nth(&shipped_text(), "a_m = 0.112", "a_m = = 0.112", 0);
    let (field, display, _) = config_error(&text);
    assert_eq!(field, "<document>");
    let line = shipped_text()
        .lines()
        .position(|l| l == "a_m = 0.112")
        .unwrap()
        + 1;
    assert!(display.contains(&format!("line {line}")), "{display}");
}

#[test]
fn non_finite_numbers_are_rejected() {
    let text = replace_nth(&shipped_text(), "d_m = 0.143", "d_m = nan", 0);
    let (field, display, _) = config_error(&text);
    assert_eq!(field, "rows[6].d_m");
    assert!(display.contains("NaN"), "{display}");
    let text = replace_nth(&shipped_text(), "upper_rad = 2.4", "upper_rad = inf", 0);
    assert_eq!(config_error(&text).0, "joints[2].upper_rad");
}

#[test]
fn missing_file_is_an_io_error_naming_the_path() {
    let path = Path::new("/nonexistent/dir/arm.toml");
    match ArmModel::from_toml_file(path) {
        Err(e @ ArmError::Io { .. }) => {
            assert!(e.to_string().contains("/nonexistent/dir/arm.toml"), "{e}");
            let cause = std::error::Error::source(&e).expect("the io::Error is kept as the source");
            // The chain holds the `Cause` the error is shared through.
            let io = cause
                .downcast_ref::<seagrasp_geometry::Cause>()
                .and_then(|c| c.downcast_ref::<std::io::Error>())
                .expect("an io::Error");
            assert_eq!(io.kind(), std::io::ErrorKind::NotFound);
            assert!(e.to_string().ends_with(&io.to_string()), "{e}");
        }
        other => panic!("expected Io error, got {other:?}"),
    }
}

#[test]
fn parse_errors_keep_the_toml_error_as_source() {
    let syntax = ArmModel::from_toml_str("name = ", "bad_arm.toml").unwrap_err();
    assert!(std::error::Error::source(&syntax).is_some(), "{syntax:?}");
    let typed = ArmModel::from_toml_str("name = 3", "bad_arm.toml").unwrap_err();
    assert!(std::error::Error::source(&typed).is_some(), "{typed:?}");
    assert_eq!(syntax.clone(), syntax);
    assert_ne!(syntax, typed);
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn arbitrary_text_never_panics(text in "\\PC{0,200}") {
        let _ = ArmModel::from_toml_str(&text, "random");
    }

    #[test]
    fn mutated_shipped_file_never_panics_and_errors_name_the_source(
        pos in 0usize..4000, len in 0usize..20, insert in "[ -~\n]{0,6}",
    ) {
        let original = shipped_text();
        let mut text = original.clone();
        let start = pos.min(text.len());
        let end = (start + len).min(text.len());
        if text.is_char_boundary(start) && text.is_char_boundary(end) {
            text.replace_range(start..end, &insert);
        }
        match ArmModel::from_toml_str(&text, "mutated.toml") {
            Ok(model) => prop_assert_eq!(model.validate(), Ok(())),
            Err(e) => prop_assert!(e.to_string().starts_with("arm config 'mutated.toml': field '"), "{}", e),
        }
    }
}
