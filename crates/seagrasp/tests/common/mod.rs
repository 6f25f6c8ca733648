//! Helpers shared by the CLI test files: run the `seagrasp` binary as a user would.
#![allow(dead_code)]

use serde_json::Value;
use std::process::{Command, Output};

/// Runs `seagrasp` with `args`.
pub fn seagrasp(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_seagrasp"))
        .args(args)
        .output()
        .expect("run seagrasp")
}

/// Runs `seagrasp`, asserts success and parses its stdout as JSON.
pub fn json(args: &[&str]) -> Value {
    let out = seagrasp(args);
    assert!(
        out.status.success(),
        "seagrasp {args:?} failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("valid JSON on stdout")
}

/// Runs `seagrasp`, asserts it fails without a panic and names every `must_contain` on stderr.
pub fn fails_cleanly(args: &[&str], must_contain: &[&str]) {
    let out = seagrasp(args);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "seagrasp {args:?} should fail");
    assert!(
        !stderr.contains("panicked"),
        "seagrasp {args:?} panicked: {stderr}"
    );
    for s in must_contain {
        assert!(
            stderr.contains(s),
            "seagrasp {args:?}: expected '{s}' in: {stderr}"
        );
    }
}

/// The Python with the independent readers (`.ci/run` sets `$SEAGRASP_PYTHON` to its venv,
/// `target/pyoracle`); `None` when it cannot import `modules` — a loud skip on a developer
/// machine, a failure under CI.
pub fn python_with(test: &str, modules: &str) -> Option<std::path::PathBuf> {
    let venv =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../target/pyoracle/bin/python");
    let py: std::path::PathBuf = match std::env::var_os("SEAGRASP_PYTHON") {
        Some(p) => p.into(),
        None if venv.exists() => venv,
        None => "python3".into(),
    };
    let ok = Command::new(&py)
        .args(["-c", &format!("import {modules}")])
        .output()
        .is_ok_and(|o| o.status.success());
    if ok {
        return Some(py);
    }
    let msg = format!(
        "{test}: {} cannot import {modules}: run .ci/run (it installs them into target/pyoracle)",
        py.display()
    );
    if std::env::var_os("CI").is_some() {
        panic!("{msg} (CI is set, so this is a failure)");
    }
    eprintln!("SKIPPED {msg}");
    None
}
