//! URDF arms: hand-derived poses of a small URDF, SeaArm-2's shipped URDF against its DH
//! model (Table II of paper 1), the Girona 500 mount, the shipped files against the writer, and
//! bad URDFs refused with the element named.
#![allow(clippy::unwrap_used, clippy::print_stdout)] // tests, benches and examples may

use approx::assert_relative_eq;
use nalgebra::{Point3, Vector3};
use proptest::prelude::*;
use seagrasp_arm::floating::UvmsModel;
use seagrasp_arm::urdf::{UrdfArm, UrdfOptions};
use seagrasp_arm::{ArmError, ArmModel, DhVariable};
use std::path::Path;

/// A lift (prismatic along z), a turn about z, a shoulder about y 0.1 m up, an elbow about y
/// 0.3 m along x, a fixed tool 0.2 m along x; a mimic finger off the tool; a mesh that is not
/// there.
const SMALL: &str = r#"<?xml version="1.0"?>
<robot name="small">
  <link name="base"/>
  <link name="lifted"/>
  <link name="turned"/>
  <link name="upper"><visual><geometry><mesh filename="meshes/upper.stl"/></geometry></visual></link>
  <link name="fore"/>
  <link name="tool"/>
  <link name="finger_a"/>
  <joint name="lift" type="prismatic">
    <parent link="base"/><child link="lifted"/>
    <axis xyz="0 0 1"/><limit lower="0" upper="0.3" effort="1" velocity="0.1"/>
  </joint>
  <joint name="turn" type="continuous">
    <parent link="lifted"/><child link="turned"/><axis xyz="0 0 1"/>
    <limit effort="1" velocity="1"/>
  </joint>
  <joint name="shoulder" type="revolute">
    <parent link="turned"/><child link="upper"/>
    <origin xyz="0 0 0.1" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-1.5" upper="1.5" effort="1" velocity="0"/>
  </joint>
  <joint name="elbow" type="revolute">
    <parent link="upper"/><child link="fore"/>
    <origin xyz="0.3 0 0" rpy="0 0 0"/><axis xyz="0 2 0"/>
    <limit lower="-2" upper="2" effort="1" velocity="1"/>
  </joint>
  <joint name="tool_fixed" type="fixed">
    <parent link="fore"/><child link="tool"/><origin xyz="0.2 0 0" rpy="0 0 1.5707963267948966"/>
  </joint>
  <joint name="finger_a_joint" type="revolute">
    <parent link="tool"/><child link="finger_a"/><axis xyz="1 0 0"/>
    <limit lower="0" upper="0.8" effort="1" velocity="0.5"/>
  </joint>
</robot>
"#;

fn small(dir: Option<&Path>) -> UrdfArm {
    match dir {
        None => ArmModel::from_urdf_str(SMALL, "small.urdf", &UrdfOptions::default()).unwrap(),
        Some(d) => {
            let p = d.join("small.urdf");
            std::fs::write(&p, SMALL).unwrap();
            ArmModel::from_urdf_file(&p, &UrdfOptions::default()).unwrap()
        }
    }
}

#[test]
fn a_small_urdf_has_hand_derived_poses_and_jacobian() {
    let arm = small(None);
    let m = &arm.model;
    // The deepest leaf is finger_a; its joint is on the chain and mimics nothing: 5 joints.
    assert_eq!(arm.links.last().unwrap(), "finger_a");
    assert_eq!(
        m.joints.iter().map(|j| j.name.as_str()).collect::<Vec<_>>(),
        ["lift", "turn", "shoulder", "elbow", "finger_a_joint"]
    );
    // continuous: ±2π; the shoulder's zero velocity: 1, with a warning.
    assert_relative_eq!(m.joints[1].upper_rad, std::f64::consts::TAU);
    assert_eq!(m.joints[2].max_velocity_rad_s, 1.0);
    assert!(
        arm.warnings.iter().any(|w| w.contains("shoulder")),
        "{:?}",
        arm.warnings
    );
    let tool = m.frame_index("tool").unwrap();
    assert_eq!(tool, 5);
    // lift 0.2, turn π/2, shoulder 0, elbow −π/2 (about +y: the forearm points up).
    let q = [
        0.2,
        std::f64::consts::FRAC_PI_2,
        0.0,
        -std::f64::consts::FRAC_PI_2,
        0.0,
    ];
    let p = m.fk(&q, 0.0, tool).unwrap().translation.vector;
    // Elbow at (0, 0.3, 0.3) after the turn; the forearm (0.2 along the elbow's x) turned
    // −π/2 about y points along +z: tool at (0, 0.3, 0.5).
    assert_relative_eq!(p, Vector3::new(0.0, 0.3, 0.5), epsilon = 1e-12);
    let j = m.jacobian(&q, 0.0, tool).unwrap();
    // Lift: pure z translation. Turn about z through (0,0,0.2): tool at radius 0.3 along y
    // moves along −x at 0.3 m/rad.
    assert_relative_eq!(
        j.column(0).into_owned(),
        nalgebra::Vector6::new(0.0, 0.0, 1.0, 0.0, 0.0, 0.0),
        epsilon = 1e-12
    );
    assert_relative_eq!(j[(0, 1)], -0.3, epsilon = 1e-12);
    assert_relative_eq!(j[(5, 1)], 1.0, epsilon = 1e-12);
    // The elbow's axis "0 2 0" is normalised: its column has a unit angular part.
    assert_relative_eq!(j.fixed_view::<3, 1>(3, 3).norm(), 1.0, epsilon = 1e-12);
    // The tool does not depend on the finger joint.
    assert_eq!(j.column(4).norm(), 0.0);
}

#[test]
fn a_missing_mesh_is_a_warning_not_an_error() {
    let dir = std::env::temp_dir().join(format!("seagrasp-urdf-mesh-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let arm = small(Some(&dir));
    assert!(
        arm.warnings.iter().any(|w| w.contains("meshes/upper.stl")),
        "{:?}",
        arm.warnings
    );
    // With the mesh there, the warning goes.
    std::fs::create_dir_all(dir.join("meshes")).unwrap();
    std::fs::write(dir.join("meshes/upper.stl"), b"solid x\nendsolid x\n").unwrap();
    let arm = small(Some(&dir));
    assert!(
        !arm.warnings.iter().any(|w| w.contains("mesh")),
        "{:?}",
        arm.warnings
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The DH frame `k` of SeaArm-2 and its link in the shipped URDF.
fn seaarm2_urdf() -> UrdfArm {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("arms/seaarm2.urdf");
    ArmModel::from_urdf_file(&p, &UrdfOptions::default()).unwrap()
}

fn dh_link_name(k: usize) -> String {
    match k {
        8 => "camera".into(),
        10 => "gripper".into(),
        _ => format!("frame{k}"),
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(300))]
    /// SeaArm-2's URDF equals its DH model (Table II of paper 1) at every DH frame, Jacobians
    /// included, gripper angle included.
    #[test]
    fn seaarm2_urdf_equals_its_dh_model(
        q in proptest::collection::vec(-1.9..1.9f64, 4),
        g in 0.0..1.05f64,
    ) {
        let dh = ArmModel::seaarm2();
        let urdf = seaarm2_urdf().model;
        prop_assert_eq!(urdf.dof(), 4);
        prop_assert_eq!(urdf.joints.clone(), dh.joints.clone());
        prop_assert_eq!(urdf.gripper.clone(), dh.gripper.clone());
        for k in 0..=dh.max_frame() {
            let u = urdf.frame_index(&dh_link_name(k)).unwrap();
            let a = dh.fk(&q, g, k).unwrap();
            let b = urdf.fk(&q, g, u).unwrap();
            prop_assert!((a.to_homogeneous() - b.to_homogeneous()).amax() < 1e-12, "frame {}", k);
            let ja = dh.jacobian(&q, g, k).unwrap();
            let jb = urdf.jacobian(&q, g, u).unwrap();
            prop_assert!((ja - jb).amax() < 1e-12, "jacobian of frame {}", k);
        }
    }
}

#[test]
fn the_shipped_urdfs_are_what_the_writer_writes() {
    let girona = UvmsModel::girona500_arm5e();
    for (name, model) in [
        ("seaarm2", ArmModel::seaarm2()),
        ("eca_arm5e", ArmModel::eca_arm5e()),
        (
            "girona500_arm5e",
            girona.arm.mounted("girona500", girona.mount),
        ),
    ] {
        let p = Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("arms/{name}.urdf"));
        let shipped = std::fs::read_to_string(&p).unwrap();
        assert_eq!(
            shipped.trim(),
            model.to_urdf_string().unwrap().trim(),
            "{name}.urdf is stale: regenerate with `seagrasp arm show --urdf --arm {name}`"
        );
    }
}

#[test]
fn the_girona_urdf_is_the_arm_on_its_mount() {
    let g = UvmsModel::girona500_arm5e();
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("arms/girona500_arm5e.urdf");
    let urdf = ArmModel::from_urdf_file(&p, &UrdfOptions::default())
        .unwrap()
        .model;
    assert_eq!(urdf.frame_index("girona500").unwrap(), 0);
    let q = [0.3, 0.7, 1.2, -0.4];
    for name in ["base", "shoulder", "elbow", "wrist", "claw"] {
        let k = ArmModel::eca_arm5e().frame_index(name).unwrap();
        let want = g.mount * ArmModel::eca_arm5e().fk(&q, 0.0, k).unwrap();
        let got = urdf.fk(&q, 0.0, urdf.frame_index(name).unwrap()).unwrap();
        assert!(
            (want.to_homogeneous() - got.to_homogeneous()).amax() < 1e-12,
            "{name}"
        );
    }
    // The ECA's slew joint has DH scale −1 (axis −z of part0): written as axis 0 0 −1.
    let j = urdf
        .jacobian(&q, 0.0, urdf.frame_index("claw").unwrap())
        .unwrap();
    let want = g.mount.rotation
        * ArmModel::eca_arm5e()
            .jacobian(&q, 0.0, 5)
            .unwrap()
            .fixed_view::<3, 1>(3, 0)
            .into_owned();
    assert_relative_eq!(
        j.fixed_view::<3, 1>(3, 0).into_owned(),
        want,
        epsilon = 1e-12
    );
}

#[test]
fn a_mounted_arm_moves_every_frame_up_by_one() {
    let arm = ArmModel::seaarm2();
    let mount = nalgebra::Isometry3::new(Vector3::new(0.1, -0.2, 0.3), Vector3::new(0.0, 0.4, 0.0));
    let m = arm.mounted("vehicle", mount);
    assert_eq!(m.frame_index("camera").unwrap(), 9);
    let q = [0.2, 0.4, -0.6, 0.8];
    let p = m.fk(&q, 0.3, 9).unwrap() * Point3::origin();
    assert_relative_eq!(
        p,
        mount * (arm.fk(&q, 0.3, 8).unwrap() * Point3::origin()),
        epsilon = 1e-12
    );
}

/// `(field, message)` of a refused URDF.
fn refused(text: &str, options: &UrdfOptions) -> (String, String) {
    match ArmModel::from_urdf_str(text, "bad.urdf", options) {
        Err(ArmError::Config {
            source_name,
            field,
            message,
            ..
        }) => {
            assert_eq!(source_name, "bad.urdf");
            (field, message)
        }
        other => panic!("{other:?}"),
    }
}

fn two_links(joint: &str) -> String {
    format!(r#"<robot name="r"><link name="a"/><link name="b"/>{joint}</robot>"#)
}

#[test]
fn bad_urdfs_are_refused_naming_the_element() {
    let none = UrdfOptions::default();
    let (f, m) = refused("<robot name='r'><link name='a'>", &none);
    assert_eq!(f, "<document>");
    assert!(m.contains("parser"), "{m}");
    let (f, m) = refused(
        &two_links(
            r#"<joint name="j" type="floating"><parent link="a"/><child link="b"/></joint>"#,
        ),
        &none,
    );
    assert_eq!(f, "joint[name=j].type");
    assert!(m.contains("Floating"), "{m}");
    let (f, m) = refused(
        &two_links(
            r#"<joint name="j" type="revolute"><parent link="a"/><child link="b"/><axis xyz="0 0 1"/><limit effort="1" velocity="1"/></joint>"#,
        ),
        &none,
    );
    assert_eq!(f, "joint[name=j].limit");
    assert!(m.contains("lower < upper"), "{m}");
    let (f, _) = refused(
        &two_links(
            r#"<joint name="j" type="revolute"><parent link="a"/><child link="c"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>"#,
        ),
        &none,
    );
    assert_eq!(f, "joint[name=j].child");
    let (f, _) = refused(
        &two_links(
            r#"<joint name="j" type="revolute"><parent link="a"/><child link="b"/><axis xyz="0 0 0"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>"#,
        ),
        &none,
    );
    assert_eq!(f, "joint[name=j].axis");
    let (f, m) = refused(
        r#"<robot name="r"><link name="a"/><link name="b"/></robot>"#,
        &none,
    );
    assert_eq!(f, "robot");
    assert!(m.contains("2 root links"), "{m}");
    let (f, m) = refused(
        r#"<robot name="r"><link name="a"/><link name="b"/><link name="c"/>
           <joint name="j1" type="fixed"><parent link="a"/><child link="b"/></joint>
           <joint name="j2" type="fixed"><parent link="a"/><child link="c"/></joint></robot>"#,
        &none,
    );
    assert_eq!(f, "tip");
    assert!(m.contains("--tip"), "{m}");
    let tip = UrdfOptions {
        tip: Some("nowhere".into()),
        gripper_joint: None,
    };
    let one =
        two_links(r#"<joint name="j" type="fixed"><parent link="a"/><child link="b"/></joint>"#);
    assert_eq!(refused(&one, &tip).0, "tip");
    let (f, m) = refused(
        &two_links(
            r#"<joint name="j" type="revolute"><parent link="a"/><child link="b"/><mimic joint="ghost"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>"#,
        ),
        &none,
    );
    assert_eq!(f, "joint[name=j].mimic");
    assert!(m.contains("ghost"), "{m}");
}

#[test]
fn a_urdf_arm_cannot_be_written_as_dh_toml_but_round_trips_as_urdf() {
    let arm = small(None).model;
    match arm.to_toml_string() {
        Err(ArmError::Config { field, message, .. }) => {
            assert_eq!(field, "rows[0]");
            assert!(message.contains("URDF"), "{message}");
        }
        other => panic!("{other:?}"),
    }
    let back = ArmModel::from_urdf_str(
        &arm.to_urdf_string().unwrap(),
        "back.urdf",
        &UrdfOptions::default(),
    )
    .unwrap()
    .model;
    let q = [0.1, -0.4, 0.7, -1.1, 0.3];
    for name in ["lifted", "upper", "fore", "tool", "finger_a"] {
        let a = arm.fk(&q, 0.0, arm.frame_index(name).unwrap()).unwrap();
        let b = back.fk(&q, 0.0, back.frame_index(name).unwrap()).unwrap();
        assert!(
            (a.to_homogeneous() - b.to_homogeneous()).amax() < 1e-12,
            "{name}"
        );
    }
    assert_eq!(back.joints, arm.joints);
    // A gripper row of the written URDF mimics the off-chain `gripper` joint.
    let seaarm2 = seaarm2_urdf().model;
    assert_eq!(
        seaarm2
            .rows
            .iter()
            .filter(|r| matches!(r.variable(), DhVariable::Gripper { .. }))
            .count(),
        1
    );
}

#[test]
fn ik_solves_on_a_urdf_arm_as_on_its_dh_model() {
    use seagrasp_arm::ik::{solve_ik, AxisGoal, IkGoal};
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("arms/eca_arm5e.urdf");
    let urdf = ArmModel::from_urdf_file(&p, &UrdfOptions::default())
        .unwrap()
        .model;
    let claw = urdf.frame_index("claw").unwrap();
    let q_true = [0.3, 0.6, 0.9, -0.2];
    let pose = urdf.fk(&q_true, 0.0, claw).unwrap();
    let goal = IkGoal {
        frame: claw,
        point_in_frame: Point3::origin(),
        target: Point3::from(pose.translation.vector),
        axes: vec![AxisGoal {
            local: Vector3::z(),
            target: pose.rotation * Vector3::z(),
            weight: 0.1,
            either_sign: false,
        }],
        rolls: vec![],
    };
    let sol = solve_ik(&urdf, &goal, &[0.0, 0.4, 1.2, 0.0], 0.0, 1e-4, 500).unwrap();
    assert!(sol.position_error_m < 1e-6, "{sol:?}");
    assert!(sol.axis_errors_rad[0] < 1e-6, "{sol:?}");
    // The DH model's IK takes the same iterations to the same joints.
    let dh_goal = IkGoal { frame: 5, ..goal };
    let dh = solve_ik(
        &ArmModel::eca_arm5e(),
        &dh_goal,
        &[0.0, 0.4, 1.2, 0.0],
        0.0,
        1e-4,
        500,
    )
    .unwrap();
    assert_eq!(dh.iterations, sol.iterations);
    for (a, b) in dh.q.iter().zip(&sol.q) {
        assert!((a - b).abs() < 1e-9);
    }
}
