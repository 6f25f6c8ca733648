//! seagrasp's URDF forward kinematics and Jacobians against independent implementations, on
//! 1,000 random configurations of each of four real arms from a public project and of
//! seagrasp's own three URDFs: forward kinematics by `yourdfpy` (PyPI) and geometric
//! Jacobians by KDL (`python3-pykdl`, Debian), through `tests/urdf_oracle.py`.
//!
//! The real arms are example-robot-data's (Gepetto, BSD-3, installed from PyPI as
//! `example-robot-data` by `.ci/run`, nothing vendored here): Universal Robots UR5, Franka
//! Emika Panda (to its left finger, a prismatic joint, and to its right finger, a `mimic` of
//! the left: the gripper), Kinova Jaco 2 (continuous joints) and UFactory xArm 7.
//!
//! The Python interpreter is `$SEAGRASP_PYTHON` (set by `.ci/run` to its venv), else
//! `target/pyoracle/bin/python`, else `python3`. Without yourdfpy, KDL or the data the test is
//! a loud skip on a developer machine and a failure under CI.
#![allow(clippy::unwrap_used, clippy::print_stdout)] // tests, benches and examples may

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use seagrasp_arm::urdf::UrdfOptions;
use seagrasp_arm::{ArmModel, DhVariable};
use std::path::{Path, PathBuf};
use std::process::Command;

const CONFIGS: usize = 1000;
const TOL: f64 = 1e-9;

fn workspace() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn python() -> PathBuf {
    if let Some(p) = std::env::var_os("SEAGRASP_PYTHON") {
        return p.into();
    }
    let venv = workspace().join("target/pyoracle/bin/python");
    if venv.exists() {
        return venv;
    }
    "python3".into()
}

fn script() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/urdf_oracle.py")
}

/// The oracle's URDF index, or `None` (a loud skip; a failure under CI).
fn oracle_or_skip(test: &str) -> Option<std::collections::BTreeMap<String, String>> {
    let out = Command::new(python()).arg(script()).arg("locate").output();
    let check = Command::new(python())
        .args(["-c", "import yourdfpy, PyKDL"])
        .output();
    let ok = matches!((&out, &check), (Ok(o), Ok(c)) if o.status.success() && c.status.success());
    let map: Option<std::collections::BTreeMap<String, String>> = out
        .ok()
        .filter(|_| ok)
        .and_then(|o| serde_json::from_slice(&o.stdout).ok())
        .filter(|m: &std::collections::BTreeMap<String, String>| !m.is_empty());
    if map.is_none() {
        let msg = format!(
            "{test}: the URDF oracle is missing ({} with yourdfpy, PyKDL and example-robot-data): run .ci/run, or \
             python3 -m venv --system-site-packages target/pyoracle && target/pyoracle/bin/pip install yourdfpy example-robot-data \
             (and apt-get install python3-pykdl)",
            python().display()
        );
        if std::env::var_os("CI").is_some() {
            panic!("{msg} (CI is set, so this is a failure)");
        }
        eprintln!("SKIPPED {msg}");
    }
    map
}

/// One arm through the oracle: seagrasp's FK and Jacobian of `tip` against the oracle's on
/// `CONFIGS` random configurations within the joint limits. Returns the worst differences.
fn compare(urdf: &Path, options: &UrdfOptions, seed: u64) -> (f64, f64, usize) {
    let arm = ArmModel::from_urdf_file(urdf, options).unwrap();
    let model = &arm.model;
    let tip = model.max_frame();
    let gripper_joint = options.gripper_joint.clone().or_else(|| {
        // The off-chain joint the chain's mimic rows follow (what the reader made the gripper).
        model.gripper.as_ref().map(|_| {
            let text = std::fs::read_to_string(urdf).unwrap();
            let robot = urdf_rs::read_from_string(&text).unwrap();
            let on_chain: Vec<&str> = arm
                .links
                .iter()
                .skip(1)
                .map(String::as_str)
                .collect::<Vec<_>>();
            robot
                .joints
                .iter()
                .filter(|j| on_chain.contains(&j.child.link.as_str()))
                .find_map(|j| j.mimic.as_ref().map(|m| m.joint.clone()))
                .unwrap()
        })
    });
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut qs = Vec::new();
    let mut gs = Vec::new();
    for _ in 0..CONFIGS {
        qs.push(
            model
                .joints
                .iter()
                .map(|j| rng.random_range(j.lower_rad..=j.upper_rad))
                .collect::<Vec<f64>>(),
        );
        gs.push(
            model
                .gripper
                .as_ref()
                .map_or(0.0, |g| rng.random_range(g.closed_rad..=g.open_rad)),
        );
    }
    let dir = std::env::temp_dir().join(format!(
        "seagrasp-urdf-oracle-{}-{seed}",
        std::process::id()
    ));
    std::fs::create_dir_all(&dir).unwrap();
    let (inp, outp) = (dir.join("in.json"), dir.join("out.json"));
    let job = serde_json::json!({
        "urdf": urdf,
        "root": arm.links[0],
        "tip": arm.links[tip],
        "gripper_joint": gripper_joint,
        "joints": model.joints.iter().map(|j| j.name.clone()).collect::<Vec<_>>(),
        "q": qs,
        "gripper": gs,
    });
    std::fs::write(&inp, job.to_string()).unwrap();
    let run = Command::new(python())
        .arg(script())
        .arg("eval")
        .arg(&inp)
        .arg(&outp)
        .output()
        .unwrap();
    assert!(
        run.status.success(),
        "oracle failed on {}: {}",
        urdf.display(),
        String::from_utf8_lossy(&run.stderr)
    );
    let out: serde_json::Value = serde_json::from_slice(&std::fs::read(&outp).unwrap()).unwrap();
    std::fs::remove_dir_all(&dir).unwrap();
    let (mut worst_fk, mut worst_j) = (0.0f64, 0.0f64);
    for (i, (q, g)) in qs.iter().zip(&gs).enumerate() {
        let pose = model.fk(q, *g, tip).unwrap().to_homogeneous();
        let fk: Vec<f64> = serde_json::from_value(out["fk"][i].clone()).unwrap();
        for r in 0..4 {
            for c in 0..4 {
                worst_fk = worst_fk.max((pose[(r, c)] - fk[4 * r + c]).abs());
            }
        }
        let jac = model.jacobian(q, *g, tip).unwrap();
        let oj: Vec<f64> = serde_json::from_value(out["jacobian"][i].clone()).unwrap();
        let n = model.dof();
        for r in 0..6 {
            for c in 0..n {
                worst_j = worst_j.max((jac[(r, c)] - oj[n * r + c]).abs());
            }
        }
    }
    (worst_fk, worst_j, model.dof())
}

#[test]
fn urdf_fk_and_jacobians_equal_yourdfpy_and_kdl_on_real_arms() {
    let Some(index) = oracle_or_skip("urdf_fk_and_jacobians_equal_yourdfpy_and_kdl_on_real_arms")
    else {
        return;
    };
    let cases: [(&str, Option<&str>); 5] = [
        ("ur_description/urdf/ur5_robot.urdf", Some("tool0")),
        (
            "panda_description/urdf/panda.urdf",
            Some("panda_leftfinger"),
        ),
        (
            "panda_description/urdf/panda.urdf",
            Some("panda_rightfinger"),
        ),
        (
            "kinova_description/robots/kinova.urdf",
            Some("j2s6s200_end_effector"),
        ),
        ("xarm_description/urdf/xarm7.urdf", Some("link_eef")),
    ];
    for (k, (rel, tip)) in cases.iter().enumerate() {
        let path = PathBuf::from(
            index
                .get(*rel)
                .unwrap_or_else(|| panic!("{rel} not installed")),
        );
        let options = UrdfOptions {
            tip: tip.map(str::to_owned),
            gripper_joint: None,
        };
        let (fk, j, dof) = compare(&path, &options, 100 + k as u64);
        println!("{rel} → {tip:?}: {dof} joints, worst |ΔT| {fk:.2e}, worst |ΔJ| {j:.2e} over {CONFIGS} configurations");
        assert!(fk < TOL && j < TOL, "{rel}: fk {fk:e}, jacobian {j:e}");
    }
}

#[test]
fn the_panda_right_finger_follows_the_left_as_the_gripper() {
    let Some(index) = oracle_or_skip("the_panda_right_finger_follows_the_left_as_the_gripper")
    else {
        return;
    };
    let path = PathBuf::from(&index["panda_description/urdf/panda.urdf"]);
    let arm = ArmModel::from_urdf_file(
        &path,
        &UrdfOptions {
            tip: Some("panda_rightfinger".into()),
            gripper_joint: None,
        },
    )
    .unwrap();
    // panda_finger_joint2 mimics panda_finger_joint1, which is off this chain: the gripper,
    // with the URDF's 0–0.04 m limits; the seven arm joints are the joint vector.
    assert_eq!(arm.model.dof(), 7);
    let g = arm.model.gripper.as_ref().unwrap();
    assert_eq!((g.closed_rad, g.open_rad), (0.0, 0.04));
    let last = arm.model.rows.last().unwrap();
    assert_eq!(last.variable(), DhVariable::Gripper { scale: 1.0 });
}

#[test]
fn seagrasps_own_urdfs_equal_the_oracle() {
    let Some(_) = oracle_or_skip("seagrasps_own_urdfs_equal_the_oracle") else {
        return;
    };
    for (k, name) in ["seaarm2", "eca_arm5e", "girona500_arm5e"]
        .iter()
        .enumerate()
    {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("arms/{name}.urdf"));
        let (fk, j, dof) = compare(&path, &UrdfOptions::default(), 200 + k as u64);
        println!("{name}.urdf: {dof} joints, worst |ΔT| {fk:.2e}, worst |ΔJ| {j:.2e}");
        assert!(fk < TOL && j < TOL, "{name}: fk {fk:e}, jacobian {j:e}");
    }
}
