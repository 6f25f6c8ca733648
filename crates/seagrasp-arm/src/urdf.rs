//! URDF robots ([the URDF specification](http://wiki.ros.org/urdf/XML)): a serial chain of a
//! URDF tree read into the same [`ArmModel`] as the DH arms, so forward kinematics, Jacobians,
//! damped-least-squares control, IK, the capsule bodies and planning work on it unchanged; and
//! any arm written back as URDF.
//!
//! Parsing is `urdf-rs`'s (the openrr project's URDF parser); what is done here is what it
//! leaves to its users: the tree, the chain from the root link to the tip, the joint vector and
//! the gripper.
//!
//! ## Reading ([`ArmModel::from_urdf_str`], [`ArmModel::from_urdf_file`])
//! - The **root** is the one link that is no joint's child. The **tip** is
//!   [`UrdfOptions::tip`], or else the deepest leaf of the tree (an error listing the leaves
//!   when several are equally deep).
//! - Every joint on the path from the root to the tip is one row ([`UrdfRow`]), in order:
//!   frame 0 is the root link, frame `k` the child link of the `k`-th joint. Every link on the
//!   path is a named frame (`--frame LINK_NAME`).
//! - `revolute`, `continuous` and `prismatic` joints that mimic nothing are the arm's joints,
//!   in chain order (`q[0]` is the first); `fixed` joints are fixed rows; `floating`, `planar`
//!   and `spherical` joints are refused, naming the joint.
//! - Limits: `revolute` and `prismatic` joints need `<limit lower upper>` with `lower < upper`;
//!   `continuous` joints get `[−2π, 2π]` (seagrasp's choice: room to turn a full circle either
//!   way). A zero `velocity` (`urdf-rs` requires the attribute) is taken as 1 rad/s (or m/s) with a warning.
//! - A `mimic` joint on the chain follows the joint it mimics, `x = offset + multiplier · q`.
//!   When that joint is off the chain (a gripper's actuated finger, as in Franka's or
//!   SeaArm-2's URDF), or is [`UrdfOptions::gripper_joint`], it is the arm's **gripper**: its
//!   limits are the gripper's closed (`lower`) and open (`upper`) angles, and the rows that
//!   follow it are gripper rows.
//! - Mesh files are never loaded (kinematics does not need them); one that cannot be found is a
//!   warning ([`UrdfArm::warnings`]), never an error.
//!
//! ## Writing ([`ArmModel::to_urdf_string`])
//! A DH row `Rz(θ₀ + s·q)·Tz(d)·Tx(a)·Rx(α)` (Eq. (14) of paper 1) becomes a revolute joint
//! (origin `Rz(θ₀)`, axis `±z`) to a link `<frame>_joint`, then a fixed joint (origin
//! `Tz(d)·Tx(a)·Rx(α)`) to the link of the DH frame (its name in the model's named frames, or
//! `frame<k>`); a fixed DH row is one fixed joint. A gripper row is a joint that mimics a
//! `gripper` joint, which is added off the chain. Read back, the named frames have the DH
//! model's poses (frame *numbers* differ: each moving DH row is two URDF rows).

use std::collections::{BTreeMap, HashMap};
use std::f64::consts::TAU;
use std::path::{Path, PathBuf};

use nalgebra::{Translation3, UnitQuaternion, Vector3};
use seagrasp_geometry::Pose;

use crate::model::UrdfMotion;
use crate::{ArmError, ArmModel, DhVariable, GripperSpec, JointSpec, Row, UrdfRow};

/// Choices for reading a URDF.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct UrdfOptions {
    /// The chain's last link (`--tip`); `None`: the deepest leaf.
    pub tip: Option<String>,
    /// The joint that is the gripper (`--gripper-joint`); `None`: a joint off the chain that a
    /// chain joint mimics, if any.
    pub gripper_joint: Option<String>,
}

/// A URDF arm as read: the model and what the reader had to assume or could not find.
#[derive(Debug, Clone, PartialEq)]
pub struct UrdfArm {
    /// The arm.
    pub model: ArmModel,
    /// Mesh files not found, velocity limits assumed, link names that cannot be frame names.
    pub warnings: Vec<String>,
    /// The chain's links, root first: `links[k]` is frame `k`.
    pub links: Vec<String>,
}

fn bad(source: &str, field: String, message: impl Into<String>) -> ArmError {
    ArmError::Config {
        source_name: source.to_owned(),
        field,
        message: message.into(),
        source: None,
    }
}

/// A URDF `origin` (`xyz`, fixed-axis `rpy`: `R = Rz(yaw)·Ry(pitch)·Rx(roll)`) as a pose.
pub fn urdf_origin(xyz: [f64; 3], rpy: [f64; 3]) -> Pose {
    Pose::from_parts(
        Translation3::new(xyz[0], xyz[1], xyz[2]),
        UnitQuaternion::from_euler_angles(rpy[0], rpy[1], rpy[2]),
    )
}

impl ArmModel {
    /// Reads the chain of a URDF document (module docs); `source` names it in errors.
    ///
    /// # Errors
    /// [`ArmError::Config`] naming `source` and the element: XML or URDF the parser refuses, a
    /// joint naming a link that does not exist, a link with two parents, no root or several,
    /// an unknown or ambiguous tip, an unsupported joint type, missing limits, a zero axis, a
    /// mimic of a joint that does not exist; and whatever [`ArmModel::validate`] refuses.
    pub fn from_urdf_str(
        text: &str,
        source: &str,
        options: &UrdfOptions,
    ) -> Result<UrdfArm, ArmError> {
        from_robot(&parse(text, source)?, source, options, None)
    }

    /// Reads a URDF file (see [`ArmModel::from_urdf_str`]); mesh files are looked for
    /// relative to it (`package://NAME/…` in the folders above it that hold `NAME`).
    ///
    /// # Errors
    /// [`ArmError::Io`] when the file cannot be read; otherwise as
    /// [`ArmModel::from_urdf_str`], naming the path.
    pub fn from_urdf_file(path: &Path, options: &UrdfOptions) -> Result<UrdfArm, ArmError> {
        let text = std::fs::read_to_string(path).map_err(|e| ArmError::Io {
            path: path.to_owned(),
            source: seagrasp_geometry::Cause::new(e),
        })?;
        let source = path.display().to_string();
        from_robot(&parse(&text, &source)?, &source, options, path.parent())
    }

    /// The arm as a URDF document (module docs), read back by [`ArmModel::from_urdf_str`] to
    /// the same poses at every named frame.
    ///
    /// # Errors
    /// [`ArmError::InvalidModel`] for a model [`ArmModel::validate`] refuses, or a DH joint row
    /// with a gear scale other than ±1 (URDF has no gear factor on a joint of its own).
    pub fn to_urdf_string(&self) -> Result<String, ArmError> {
        self.validate()?;
        let robot = to_robot(self)?;
        urdf_rs::write_to_string(&robot).map_err(|e| ArmError::Config {
            source_name: self.name.clone(),
            field: "<document>".to_owned(),
            message: format!("cannot write URDF: {e}"),
            source: Some(seagrasp_geometry::Cause::new(e)),
        })
    }

    /// This arm mounted on a body: a new frame 0 named `root` and a fixed row `root_from_base`
    /// before the arm's rows (every frame index moves up by one). A vehicle–manipulator system
    /// as one chain, e.g. the Girona 500 with its ARM 5E ([`crate::floating::UvmsModel::mount`]).
    pub fn mounted(&self, root: &str, root_from_base: Pose) -> ArmModel {
        let mut rows = Vec::with_capacity(self.rows.len() + 1);
        rows.push(Row::Urdf(UrdfRow::fixed(root_from_base)));
        rows.extend(self.rows.iter().copied());
        let mut named_frames: BTreeMap<String, usize> = self
            .named_frames
            .iter()
            .map(|(n, k)| (n.clone(), k + 1))
            .collect();
        named_frames.insert(root.to_owned(), 0);
        ArmModel {
            name: format!("{}_on_{root}", self.name),
            rows,
            joints: self.joints.clone(),
            gripper: self.gripper.clone(),
            named_frames,
        }
    }
}

/// `urdf-rs`'s parse of `text`, its error naming `source`.
fn parse(text: &str, source: &str) -> Result<urdf_rs::Robot, ArmError> {
    urdf_rs::read_from_string(text).map_err(|e| ArmError::Config {
        source_name: source.to_owned(),
        field: "<document>".to_owned(),
        message: format!("not a URDF the parser reads: {e}"),
        source: Some(seagrasp_geometry::Cause::new(e)),
    })
}

fn from_robot(
    robot: &urdf_rs::Robot,
    source: &str,
    options: &UrdfOptions,
    dir: Option<&Path>,
) -> Result<UrdfArm, ArmError> {
    let mut warnings = Vec::new();
    let link_index: HashMap<&str, usize> = robot
        .links
        .iter()
        .enumerate()
        .map(|(i, l)| (l.name.as_str(), i))
        .collect();
    if robot.links.is_empty() {
        return Err(bad(source, "robot".into(), "the robot has no <link>"));
    }
    // parent joint of each link (by link index)
    let mut parent_joint: Vec<Option<usize>> = vec![None; robot.links.len()];
    let mut children: Vec<Vec<usize>> = vec![Vec::new(); robot.links.len()];
    for (j, joint) in robot.joints.iter().enumerate() {
        let field = |what: &str| format!("joint[name={}].{what}", joint.name);
        let parent = *link_index.get(joint.parent.link.as_str()).ok_or_else(|| {
            bad(
                source,
                field("parent"),
                format!("no link named {:?}", joint.parent.link),
            )
        })?;
        let child = *link_index.get(joint.child.link.as_str()).ok_or_else(|| {
            bad(
                source,
                field("child"),
                format!("no link named {:?}", joint.child.link),
            )
        })?;
        if let Some(other) = parent_joint[child] {
            return Err(bad(
                source,
                field("child"),
                format!(
                    "link {:?} is already the child of joint {:?}: a URDF is a tree",
                    joint.child.link, robot.joints[other].name
                ),
            ));
        }
        parent_joint[child] = Some(j);
        children[parent].push(child);
    }
    let roots: Vec<usize> = (0..robot.links.len())
        .filter(|&l| parent_joint[l].is_none())
        .collect();
    let root = match roots.as_slice() {
        [r] => *r,
        [] => {
            return Err(bad(
                source,
                "robot".into(),
                "no root link: the joints form a cycle",
            ))
        }
        many => {
            return Err(bad(
                source,
                "robot".into(),
                format!(
                    "{} root links (links that are no joint's child): {}; a URDF has one",
                    many.len(),
                    names(robot, many)
                ),
            ))
        }
    };
    // Depth of every link reachable from the root (iterative: no recursion on file input).
    let mut depth: Vec<Option<usize>> = vec![None; robot.links.len()];
    depth[root] = Some(0);
    let mut stack = vec![root];
    while let Some(l) = stack.pop() {
        for &c in &children[l] {
            depth[c] = depth[l].map(|d| d + 1);
            stack.push(c);
        }
    }
    let tip = match &options.tip {
        Some(t) => *link_index.get(t.as_str()).ok_or_else(|| {
            bad(
                source,
                "tip".into(),
                format!(
                    "no link named {t:?}; links: {}",
                    names(robot, &(0..robot.links.len()).collect::<Vec<_>>())
                ),
            )
        })?,
        None => {
            let leaves: Vec<usize> = (0..robot.links.len())
                .filter(|&l| children[l].is_empty())
                .collect();
            let deepest = leaves.iter().filter_map(|&l| depth[l]).max().unwrap_or(0);
            let at: Vec<usize> = leaves
                .iter()
                .copied()
                .filter(|&l| depth[l] == Some(deepest))
                .collect();
            match at.as_slice() {
                [t] => *t,
                _ => {
                    return Err(bad(
                        source,
                        "tip".into(),
                        format!(
                            "the tree branches into {} equally deep leaves ({}): choose the chain's tip (--tip LINK)",
                            at.len(),
                            names(robot, &at)
                        ),
                    ))
                }
            }
        }
    };
    // The path root → tip, as joint indices.
    let mut path = Vec::new();
    let mut l = tip;
    while let Some(j) = parent_joint[l] {
        path.push(j);
        if path.len() > robot.joints.len() {
            return Err(bad(source, "robot".into(), "the joints form a cycle"));
        }
        l = link_index[robot.joints[j].parent.link.as_str()];
    }
    if l != root {
        return Err(bad(source, "tip".into(), "the tip is not below the root"));
    }
    path.reverse();
    let on_path: HashMap<&str, usize> = path
        .iter()
        .enumerate()
        .map(|(k, &j)| (robot.joints[j].name.as_str(), k))
        .collect();
    let joint_by_name: HashMap<&str, usize> = robot
        .joints
        .iter()
        .enumerate()
        .map(|(i, j)| (j.name.as_str(), i))
        .collect();

    // The gripper joint: given, or the off-chain joint a chain joint mimics.
    let mut gripper: Option<usize> = match &options.gripper_joint {
        Some(g) => Some(*joint_by_name.get(g.as_str()).ok_or_else(|| {
            bad(
                source,
                "gripper_joint".into(),
                format!("no joint named {g:?}"),
            )
        })?),
        None => None,
    };
    if gripper.is_none() {
        for &j in &path {
            if let Some(m) = &robot.joints[j].mimic {
                if let Some(&t) = joint_by_name.get(m.joint.as_str()) {
                    if !on_path.contains_key(m.joint.as_str()) {
                        gripper = Some(t);
                        break;
                    }
                }
            }
        }
    }

    let mut joints: Vec<JointSpec> = Vec::new();
    let mut index_of: HashMap<usize, usize> = HashMap::new(); // URDF joint → q index
    let mut gripper_spec = None;
    if let Some(g) = gripper {
        let (lower, upper, velocity) = limits(&robot.joints[g], source, &mut warnings)?;
        gripper_spec = Some(GripperSpec {
            closed_rad: lower,
            open_rad: upper,
            max_velocity_rad_s: velocity,
        });
    }
    let mut rows = Vec::with_capacity(path.len());
    for &j in &path {
        let joint = &robot.joints[j];
        let field = |what: &str| format!("joint[name={}].{what}", joint.name);
        let origin = urdf_origin(joint.origin.xyz.0, joint.origin.rpy.0);
        let motion = match joint.joint_type {
            urdf_rs::JointType::Revolute | urdf_rs::JointType::Continuous => UrdfMotion::Revolute,
            urdf_rs::JointType::Prismatic => UrdfMotion::Prismatic,
            urdf_rs::JointType::Fixed => UrdfMotion::Fixed,
            ref other => {
                return Err(bad(
                    source,
                    field("type"),
                    format!("{other:?} joints are not supported on an arm's chain (revolute, continuous, prismatic, fixed)"),
                ))
            }
        };
        if motion == UrdfMotion::Fixed {
            rows.push(Row::Urdf(UrdfRow::fixed(origin)));
            continue;
        }
        let a = Vector3::from(joint.axis.xyz.0);
        let n = a.norm();
        if !(n.is_finite() && n > 1e-12) {
            return Err(bad(
                source,
                field("axis"),
                format!("{:?} is not a direction", joint.axis.xyz.0),
            ));
        }
        let (variable, offset, mimic) = if Some(j) == gripper {
            (DhVariable::Gripper { scale: 1.0 }, 0.0, false)
        } else if let Some(m) = &joint.mimic {
            let t = *joint_by_name.get(m.joint.as_str()).ok_or_else(|| {
                bad(
                    source,
                    field("mimic"),
                    format!("no joint named {:?}", m.joint),
                )
            })?;
            let scale = m.multiplier.unwrap_or(1.0);
            let offset = m.offset.unwrap_or(0.0);
            if Some(t) == gripper {
                (DhVariable::Gripper { scale }, offset, false)
            } else if let Some(&index) = index_of.get(&t) {
                (DhVariable::Joint { index, scale }, offset, true)
            } else {
                return Err(bad(
                    source,
                    field("mimic"),
                    format!(
                        "mimics {:?}, which is neither an earlier joint of the chain nor the gripper",
                        m.joint
                    ),
                ));
            }
        } else {
            let (lower, upper, velocity) = limits(joint, source, &mut warnings)?;
            let index = joints.len();
            joints.push(JointSpec {
                name: joint.name.clone(),
                lower_rad: lower,
                upper_rad: upper,
                max_velocity_rad_s: velocity,
            });
            index_of.insert(j, index);
            (DhVariable::Joint { index, scale: 1.0 }, 0.0, false)
        };
        rows.push(Row::Urdf(UrdfRow {
            origin,
            axis: a / n,
            motion,
            offset,
            variable,
            mimic,
        }));
    }

    let mut links = vec![robot.links[root].name.clone()];
    links.extend(path.iter().map(|&j| robot.joints[j].child.link.clone()));
    let mut named_frames = BTreeMap::new();
    for (k, name) in links.iter().enumerate() {
        if name.trim().is_empty() || name.trim().parse::<usize>().is_ok() {
            warnings.push(format!(
                "link {name:?} (frame {k}) is not usable as a frame name (empty or a number); use its number"
            ));
        } else {
            named_frames.entry(name.clone()).or_insert(k);
        }
    }
    if let Some(dir) = dir {
        for link in &robot.links {
            let geoms = link
                .visual
                .iter()
                .map(|v| &v.geometry)
                .chain(link.collision.iter().map(|c| &c.geometry));
            for g in geoms {
                if let urdf_rs::Geometry::Mesh { filename, .. } = g {
                    if find_mesh(filename, dir).is_none() {
                        warnings.push(format!(
                            "link {:?}: mesh {filename:?} not found (kinematics does not need it)",
                            link.name
                        ));
                    }
                }
            }
        }
    }
    let model = ArmModel {
        name: if robot.name.is_empty() {
            source.to_owned()
        } else {
            robot.name.clone()
        },
        rows,
        joints,
        gripper: gripper_spec,
        named_frames,
    };
    model.validate().map_err(|e| match e {
        ArmError::InvalidModel {
            field,
            value,
            reason,
        } => bad(source, field, format!("{value}: {reason}")),
        other => other,
    })?;
    Ok(UrdfArm {
        model,
        warnings,
        links,
    })
}

fn names(robot: &urdf_rs::Robot, links: &[usize]) -> String {
    links
        .iter()
        .filter_map(|&l| robot.links.get(l))
        .map(|l| format!("{:?}", l.name))
        .collect::<Vec<_>>()
        .join(", ")
}

/// `(lower, upper, velocity)` of a movable joint (module docs).
fn limits(
    joint: &urdf_rs::Joint,
    source: &str,
    warnings: &mut Vec<String>,
) -> Result<(f64, f64, f64), ArmError> {
    let l = &joint.limit;
    let (lower, upper) = match joint.joint_type {
        urdf_rs::JointType::Continuous => (-TAU, TAU),
        _ if l.lower.is_finite() && l.upper.is_finite() && l.lower < l.upper => (l.lower, l.upper),
        _ if !l.lower.is_finite() || !l.upper.is_finite() => (-TAU, TAU),
        _ => {
            return Err(bad(
                source,
                format!("joint[name={}].limit", joint.name),
                format!(
                "a {:?} joint needs <limit lower upper> with lower < upper (got lower {} upper {})",
                joint.joint_type, l.lower, l.upper
            ),
            ))
        }
    };
    let velocity = if l.velocity.is_finite() && l.velocity > 0.0 {
        l.velocity
    } else {
        warnings.push(format!(
            "joint {:?}: no positive velocity limit ({}), 1 assumed",
            joint.name, l.velocity
        ));
        1.0
    };
    Ok((lower, upper, velocity))
}

/// Where a mesh `filename` of a URDF in `dir` is: a relative or absolute path or a `file://`
/// URI, or `package://NAME/rest` as `NAME/rest` in `dir` or a folder above it.
fn find_mesh(filename: &str, dir: &Path) -> Option<PathBuf> {
    if let Some(rest) = filename.strip_prefix("package://") {
        let (pkg, rest) = rest.split_once('/')?;
        return dir.ancestors().find_map(|a| {
            let p = a.join(pkg).join(rest);
            p.exists().then_some(p)
        });
    }
    let path = Path::new(filename.strip_prefix("file://").unwrap_or(filename));
    let p = if path.is_absolute() {
        path.to_path_buf()
    } else {
        dir.join(path)
    };
    p.exists().then_some(p)
}

fn to_robot(model: &ArmModel) -> Result<urdf_rs::Robot, ArmError> {
    let frame_name = |k: usize| -> String {
        model
            .named_frames
            .iter()
            .filter(|(_, &v)| v == k)
            .map(|(n, _)| n.clone())
            .next()
            .unwrap_or_else(|| format!("frame{k}"))
    };
    let mut links = vec![link(&frame_name(0))];
    let mut joints = Vec::new();
    let origin_of = |p: &Pose| {
        let t = p.translation.vector;
        let (r, pi, y) = p.rotation.euler_angles();
        urdf_rs::Pose {
            xyz: urdf_rs::Vec3([t.x, t.y, t.z]),
            rpy: urdf_rs::Vec3([r, pi, y]),
        }
    };
    let limit_of = |lower: f64, upper: f64, velocity: f64| urdf_rs::JointLimit {
        lower,
        upper,
        effort: 0.0,
        velocity,
        ..urdf_rs::JointLimit::default()
    };
    let gripper_limit = model
        .gripper
        .as_ref()
        .map(|g| limit_of(g.closed_rad, g.open_rad, g.max_velocity_rad_s));
    let mut gripper_parent = None;
    let joint_of = |name: String,
                    kind: urdf_rs::JointType,
                    parent: String,
                    child: String,
                    origin: &Pose,
                    axis: [f64; 3]| urdf_rs::Joint {
        name,
        joint_type: kind,
        origin: origin_of(origin),
        parent: urdf_rs::LinkName { link: parent },
        child: urdf_rs::LinkName { link: child },
        axis: urdf_rs::Axis {
            xyz: urdf_rs::Vec3(axis),
        },
        limit: urdf_rs::JointLimit::default(),
        calibration: None,
        dynamics: None,
        mimic: None,
        safety_controller: None,
    };
    for (k, row) in model.rows.iter().enumerate() {
        let parent = frame_name(k);
        let child = frame_name(k + 1);
        let variable = row.variable();
        // (motion joint origin, axis, offset, kind) and the fixed part after it.
        let (origin, axis, offset, kind, after) = match row {
            Row::Dh(r) => {
                let (sa, ca) = (0.5 * r.alpha_rad).sin_cos();
                let after = crate::model::dh_isometry(r.d_m, r.a_m, (0.0, 1.0), (sa, ca));
                let turn = Pose::from_parts(
                    Translation3::identity(),
                    UnitQuaternion::from_euler_angles(0.0, 0.0, r.theta_offset_rad),
                );
                (
                    turn,
                    [0.0, 0.0, 1.0],
                    0.0,
                    urdf_rs::JointType::Revolute,
                    Some(after),
                )
            }
            Row::Urdf(u) => {
                let kind = match u.motion {
                    UrdfMotion::Revolute => urdf_rs::JointType::Revolute,
                    UrdfMotion::Prismatic => urdf_rs::JointType::Prismatic,
                    UrdfMotion::Fixed => urdf_rs::JointType::Fixed,
                };
                (
                    u.origin,
                    [u.axis.x, u.axis.y, u.axis.z],
                    u.offset,
                    kind,
                    None,
                )
            }
        };
        let moving_to = if after.is_some() {
            format!("{child}_joint")
        } else {
            child.clone()
        };
        let j = match variable {
            DhVariable::Fixed => {
                let full = match row {
                    Row::Dh(r) => r.transform(r.theta_offset_rad),
                    Row::Urdf(u) => u.origin,
                };
                joints.push(joint_of(
                    format!("{child}_fixed"),
                    urdf_rs::JointType::Fixed,
                    parent,
                    child.clone(),
                    &full,
                    [1.0, 0.0, 0.0],
                ));
                links.push(link(&child));
                continue;
            }
            DhVariable::Joint { index, scale } => {
                let spec = &model.joints[index];
                let urdf_row_mimic = row.as_urdf().is_some_and(|u| u.mimic);
                if !(urdf_row_mimic || scale == 1.0 || scale == -1.0) {
                    return Err(ArmError::InvalidModel {
                        field: format!("rows[{k}].scale"),
                        value: scale.to_string(),
                        reason:
                            "URDF has no gear factor on a joint of its own: only ±1 can be written"
                                .to_owned(),
                    });
                }
                let (axis, mimic) = if urdf_row_mimic {
                    (
                        axis,
                        Some(urdf_rs::Mimic {
                            joint: spec.name.clone(),
                            multiplier: Some(scale),
                            offset: Some(offset),
                        }),
                    )
                } else {
                    (axis.map(|a| a * scale), None)
                };
                let mut j = joint_of(
                    if mimic.is_some() {
                        format!("{child}_mimic")
                    } else {
                        spec.name.clone()
                    },
                    kind.clone(),
                    parent.clone(),
                    moving_to.clone(),
                    &origin,
                    axis,
                );
                j.limit = limit_of(spec.lower_rad, spec.upper_rad, spec.max_velocity_rad_s);
                j.mimic = mimic;
                j
            }
            DhVariable::Gripper { scale } => {
                gripper_parent.get_or_insert_with(|| parent.clone());
                let mut j = joint_of(
                    format!("{child}_gripper"),
                    kind.clone(),
                    parent.clone(),
                    moving_to.clone(),
                    &origin,
                    axis,
                );
                j.limit = gripper_limit.clone().unwrap_or_default();
                j.mimic = Some(urdf_rs::Mimic {
                    joint: "gripper".to_owned(),
                    multiplier: Some(scale),
                    offset: Some(offset),
                });
                j
            }
        };
        joints.push(j);
        links.push(link(&moving_to));
        if let Some(after) = after {
            joints.push(joint_of(
                format!("{child}_fixed"),
                urdf_rs::JointType::Fixed,
                moving_to,
                child.clone(),
                &after,
                [1.0, 0.0, 0.0],
            ));
            links.push(link(&child));
        }
    }
    if let (Some(parent), Some(limit)) = (gripper_parent, gripper_limit) {
        // The actuated gripper joint, off the chain: the chain's gripper rows mimic it.
        let mut j = joint_of(
            "gripper".to_owned(),
            urdf_rs::JointType::Revolute,
            parent,
            "gripper_actuator".to_owned(),
            &Pose::identity(),
            [0.0, 0.0, 1.0],
        );
        j.limit = limit;
        joints.push(j);
        links.push(link("gripper_actuator"));
    }
    Ok(urdf_rs::Robot {
        name: model.name.clone(),
        version: None,
        links,
        joints,
        materials: Vec::new(),
    })
}

fn link(name: &str) -> urdf_rs::Link {
    urdf_rs::Link {
        name: name.to_owned(),
        inertial: urdf_rs::Inertial::default(),
        visual: Vec::new(),
        collision: Vec::new(),
    }
}
