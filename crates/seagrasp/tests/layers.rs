//! The layering of ARCHITECTURE.md, enforced: every dependency edge between workspace crates
//! (normal, dev or build) must be allowed by the table under "## Layers", and every workspace
//! crate must have a row. The simulator may use the arm's, scanner's and vehicle's models, never
//! their estimators and controllers.
#![allow(clippy::unwrap_used, clippy::print_stdout)] // tests, benches and examples may

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use std::process::Command;

fn workspace_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// Crate → the crates it may depend on, from ARCHITECTURE.md's layer table. `every crate
/// above` stands for every other crate of the table.
fn allowed_edges() -> BTreeMap<String, BTreeSet<String>> {
    let text = std::fs::read_to_string(workspace_root().join("ARCHITECTURE.md")).unwrap();
    let section = text
        .split("## Layers")
        .nth(1)
        .expect("ARCHITECTURE.md has a ## Layers section");
    let mut rows: BTreeMap<String, Option<BTreeSet<String>>> = BTreeMap::new();
    for line in section.lines().skip_while(|l| !l.starts_with('|')) {
        if !line.starts_with('|') {
            break;
        }
        let cells: Vec<&str> = line.trim_matches('|').split('|').map(str::trim).collect();
        if cells.len() != 3 || !cells[1].starts_with('`') {
            continue;
        }
        let name = cells[1].trim_matches('`').to_string();
        let deps = if cells[2].contains("every crate above") {
            None
        } else {
            Some(
                cells[2]
                    .split(',')
                    .filter_map(|c| c.split('`').nth(1).map(str::to_string))
                    .collect(),
            )
        };
        assert!(
            rows.insert(name.clone(), deps).is_none(),
            "{name} has two rows"
        );
    }
    let all: BTreeSet<String> = rows.keys().cloned().collect();
    rows.into_iter()
        .map(|(k, v)| {
            let v = v.unwrap_or_else(|| all.iter().filter(|c| **c != k).cloned().collect());
            (k, v)
        })
        .collect()
}

#[test]
fn every_dependency_edge_is_allowed_by_the_layer_table() {
    let allowed = allowed_edges();
    assert!(
        allowed.len() >= 14,
        "the table parsed to {} rows",
        allowed.len()
    );
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let out = Command::new(cargo)
        .args([
            "metadata",
            "--format-version",
            "1",
            "--no-deps",
            "--offline",
        ])
        .current_dir(workspace_root())
        .output()
        .expect("cargo metadata runs");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let meta: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let packages = meta["packages"].as_array().unwrap();
    let members: BTreeSet<String> = packages
        .iter()
        .map(|p| p["name"].as_str().unwrap().to_string())
        .collect();
    let mut violations = Vec::new();
    for p in packages {
        let name = p["name"].as_str().unwrap();
        let Some(ok) = allowed.get(name) else {
            violations.push(format!(
                "{name} has no row in ARCHITECTURE.md's layer table"
            ));
            continue;
        };
        for d in p["dependencies"].as_array().unwrap() {
            let dep = d["name"].as_str().unwrap();
            if members.contains(dep) && !ok.contains(dep) {
                let kind = d["kind"].as_str().unwrap_or("normal");
                violations.push(format!("{name} → {dep} ({kind}) is not allowed"));
            }
        }
    }
    assert!(
        violations.is_empty(),
        "layering violations:\n{}",
        violations.join("\n")
    );
}

#[test]
fn the_table_forbids_what_the_layers_forbid() {
    // The table itself, checked against the rules it writes down: algorithms never depend on
    // the simulator, the missions or the experiments; the simulator never on the missions.
    let allowed = allowed_edges();
    for alg in [
        "seagrasp-arm",
        "seagrasp-scanner",
        "seagrasp-vision",
        "seagrasp-ranging",
        "seagrasp-map",
        "seagrasp-plan",
        "seagrasp-calib",
        "seagrasp-record",
        "seagrasp-nav",
        "seagrasp-hal",
        "seagrasp-geometry",
    ] {
        for upper in [
            "seagrasp-sim",
            "seagrasp-mission",
            "seagrasp-experiments",
            "seagrasp",
        ] {
            assert!(!allowed[alg].contains(upper), "{alg} may not use {upper}");
        }
    }
    assert!(!allowed["seagrasp-sim"].contains("seagrasp-mission"));
    assert!(!allowed["seagrasp-mission"].contains("seagrasp-sim"));
}

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

#[test]
fn the_simulator_uses_models_not_estimators() {
    let forbidden = [
        "seagrasp_scanner::peaks",
        "seagrasp_scanner::triangulate",
        "seagrasp_scanner::measure",
        "seagrasp_scanner::planes",
        "seagrasp_scanner::cone",
        "ConeTable",
        "EllipticCone",
        "measure_frame",
        "extract_rows",
        "seagrasp_arm::control",
        "seagrasp_arm::ik",
        "VelocityController",
        "seagrasp_vehicle::allocation",
        "seagrasp_vehicle::control",
        "Allocator",
        "seagrasp_arm::task_priority",
        "seagrasp_nav",
        "seagrasp_cloud",
    ];
    let mut files = Vec::new();
    rust_files(&workspace_root().join("crates/seagrasp-sim"), &mut files);
    assert!(files.len() > 10);
    let mut found = Vec::new();
    for f in files {
        let text = std::fs::read_to_string(&f).unwrap();
        for word in forbidden {
            if text.contains(word) {
                found.push(format!("{} uses {word}", f.display()));
            }
        }
    }
    assert!(found.is_empty(), "{}", found.join("\n"));
}
