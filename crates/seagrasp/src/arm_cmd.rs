//! `seagrasp arm …`: forward kinematics, Jacobians and the rows of an arm (DH or URDF).

use crate::args::arm::{ArmCommand, FrameArgs, ShowArgs};
use crate::load_arm_with;
use crate::output::{emit, Plain, Report};
use anyhow::{Context, Result};
use serde::Serialize;
use std::collections::BTreeMap;
use std::fmt::Write;

/// Runs `seagrasp arm …`.
pub fn run(cmd: ArmCommand) -> Result<()> {
    match cmd {
        ArmCommand::Fk(a) => emit(&fk(&a)?, a.json),
        ArmCommand::Jacobian(a) => emit(&jacobian(&a)?, a.json),
        ArmCommand::Show(a) if a.toml => emit(
            &Plain {
                value: (),
                text: load_arm_with(&a.arm, &a.urdf_args.options())?.to_toml_string()?,
            },
            false,
        ),
        ArmCommand::Show(a) if a.urdf => emit(
            &Plain {
                value: (),
                text: load_arm_with(&a.arm, &a.urdf_args.options())?.to_urdf_string()?,
            },
            false,
        ),
        ArmCommand::Show(a) => emit(&show(&a)?, a.json),
    }
}

fn frame_name(model: &seagrasp_arm::ArmModel, k: usize) -> Option<String> {
    model
        .named_frames
        .iter()
        .find(|(_, &v)| v == k)
        .map(|(n, _)| n.clone())
}

/// `arm fk`: the pose of one frame in the base frame.
#[derive(Debug, Serialize)]
pub struct FkReport {
    arm: String,
    frame: usize,
    frame_name: Option<String>,
    q_rad: Vec<f64>,
    gripper_rad: f64,
    position: [f64; 3],
    rotation: Vec<[f64; 3]>,
}

impl Report for FkReport {
    fn write_text(&self, out: &mut String) -> std::fmt::Result {
        writeln!(
            out,
            "{} frame {}{} at q = {:?} rad, gripper {} rad",
            self.arm,
            self.frame,
            self.frame_name
                .as_ref()
                .map(|n| format!(" ({n})"))
                .unwrap_or_default(),
            self.q_rad,
            self.gripper_rad
        )?;
        let p = self.position;
        writeln!(
            out,
            "position (m, base frame): [{:.6}, {:.6}, {:.6}]",
            p[0], p[1], p[2]
        )?;
        writeln!(out, "rotation (rows):")?;
        for row in &self.rotation {
            writeln!(out, "  [{:+.6}, {:+.6}, {:+.6}]", row[0], row[1], row[2])?;
        }
        Ok(())
    }
}

fn fk(a: &FrameArgs) -> Result<FkReport> {
    let model = load_arm_with(&a.arm, &a.urdf.options())?;
    let frame = model.frame_index(&a.frame)?;
    let pose = model
        .fk(&a.q.0, a.gripper, frame)
        .with_context(|| format!("forward kinematics of frame {frame}"))?;
    let p = pose.translation.vector;
    let r = pose.rotation.to_rotation_matrix();
    let m = r.matrix();
    Ok(FkReport {
        frame_name: frame_name(&model, frame),
        arm: model.name,
        frame,
        q_rad: a.q.0.clone(),
        gripper_rad: a.gripper,
        position: [p.x, p.y, p.z],
        rotation: (0..3).map(|i| [m[(i, 0)], m[(i, 1)], m[(i, 2)]]).collect(),
    })
}

/// The velocity components of a Jacobian's rows.
const JACOBIAN_ROWS: [&str; 6] = ["vx", "vy", "vz", "wx", "wy", "wz"];

/// `arm jacobian`: the 6×n geometric Jacobian of one frame.
#[derive(Debug, Serialize)]
pub struct JacobianReport {
    arm: String,
    frame: usize,
    frame_name: Option<String>,
    q_rad: Vec<f64>,
    gripper_rad: f64,
    rows: [&'static str; 6],
    jacobian: Vec<Vec<f64>>,
}

impl Report for JacobianReport {
    fn write_text(&self, out: &mut String) -> std::fmt::Result {
        writeln!(
            out,
            "geometric Jacobian of frame {} (base frame; rows vx vy vz wx wy wz, columns q1..q{}):",
            self.frame,
            self.jacobian.first().map_or(0, Vec::len)
        )?;
        for (name, row) in self.rows.iter().zip(&self.jacobian) {
            let cells: Vec<String> = row.iter().map(|v| format!("{v:+.6}")).collect();
            writeln!(out, "  {name}  {}", cells.join("  "))?;
        }
        Ok(())
    }
}

fn jacobian(a: &FrameArgs) -> Result<JacobianReport> {
    let model = load_arm_with(&a.arm, &a.urdf.options())?;
    let frame = model.frame_index(&a.frame)?;
    let j = model
        .jacobian(&a.q.0, a.gripper, frame)
        .with_context(|| format!("Jacobian of frame {frame}"))?;
    Ok(JacobianReport {
        frame_name: frame_name(&model, frame),
        arm: model.name,
        frame,
        q_rad: a.q.0.clone(),
        gripper_rad: a.gripper,
        rows: JACOBIAN_ROWS,
        jacobian: (0..6)
            .map(|i| (0..j.ncols()).map(|c| j[(i, c)]).collect())
            .collect(),
    })
}

/// One row of `arm show`: DH parameters, or a URDF joint's origin, axis and motion.
#[derive(Debug, Serialize)]
struct DhRowReport {
    #[serde(skip_serializing_if = "Option::is_none")]
    d_m: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    theta_offset_rad: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    a_m: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    alpha_rad: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    urdf: Option<UrdfRowReport>,
    variable: Option<VariableReport>,
    /// The row's variable as the text table prints it.
    #[serde(skip)]
    variable_text: String,
}

/// A URDF joint row: origin (xyz in metres, URDF roll-pitch-yaw in radians), axis, motion and
/// the mimic offset.
#[derive(Debug, Serialize)]
struct UrdfRowReport {
    xyz_m: [f64; 3],
    rpy_rad: [f64; 3],
    axis: [f64; 3],
    motion: &'static str,
    offset: f64,
}

/// What moves a DH row: a joint (`joint`, `scale`) or the gripper (`gripper`, `scale`).
#[derive(Debug, Serialize)]
struct VariableReport {
    #[serde(skip_serializing_if = "Option::is_none")]
    joint: Option<usize>,
    #[serde(skip_serializing_if = "Option::is_none")]
    gripper: Option<bool>,
    scale: f64,
}

/// One joint of `arm show`.
#[derive(Debug, Serialize)]
struct JointReport {
    name: String,
    lower_rad: f64,
    upper_rad: f64,
    max_velocity_rad_s: f64,
}

/// `arm show`: the DH table, the joints and the named frames.
#[derive(Debug, Serialize)]
pub struct ShowReport {
    name: String,
    dof: usize,
    rows: Vec<DhRowReport>,
    joints: Vec<JointReport>,
    frames: BTreeMap<String, usize>,
}

impl Report for ShowReport {
    fn write_text(&self, out: &mut String) -> std::fmt::Result {
        writeln!(out, "{} ({} joints)", self.name, self.dof)?;
        writeln!(
            out,
            "  i   d [m]     θ offset [rad]  a [m]     α [rad]   variable"
        )?;
        for (i, r) in self.rows.iter().enumerate() {
            match (&r.urdf, r.d_m, r.theta_offset_rad, r.a_m, r.alpha_rad) {
                (Some(u), ..) => writeln!(
                    out,
                    "  {:<3} URDF {} joint: origin xyz {:?} m, rpy {:?} rad; axis {:?}; {}",
                    i + 1,
                    u.motion,
                    u.xyz_m,
                    u.rpy_rad,
                    u.axis,
                    r.variable_text
                )?,
                (None, Some(d), Some(t), Some(a), Some(al)) => writeln!(
                    out,
                    "  {:<3} {:<9.4} {:<15.4} {:<9.4} {:<9.4} {}",
                    i + 1,
                    d,
                    t,
                    a,
                    al,
                    r.variable_text
                )?,
                _ => {}
            }
        }
        for j in &self.joints {
            writeln!(
                out,
                "  joint {}: [{:.3}, {:.3}] rad, ≤ {:.3} rad/s",
                j.name, j.lower_rad, j.upper_rad, j.max_velocity_rad_s
            )?;
        }
        for (n, k) in &self.frames {
            writeln!(out, "  frame '{n}' = {k}")?;
        }
        Ok(())
    }
}

fn show(a: &ShowArgs) -> Result<ShowReport> {
    let model = load_arm_with(&a.arm, &a.urdf_args.options())?;
    let rows = model
        .rows
        .iter()
        .map(|r| DhRowReport {
            d_m: r.as_dh().map(|r| r.d_m),
            theta_offset_rad: r.as_dh().map(|r| r.theta_offset_rad),
            a_m: r.as_dh().map(|r| r.a_m),
            alpha_rad: r.as_dh().map(|r| r.alpha_rad),
            urdf: r.as_urdf().map(|u| {
                let t = u.origin.translation.vector;
                let (roll, pitch, yaw) = u.origin.rotation.euler_angles();
                UrdfRowReport {
                    xyz_m: [t.x, t.y, t.z],
                    rpy_rad: [roll, pitch, yaw],
                    axis: [u.axis.x, u.axis.y, u.axis.z],
                    motion: match u.motion {
                        seagrasp_arm::UrdfMotion::Revolute => "revolute",
                        seagrasp_arm::UrdfMotion::Prismatic => "prismatic",
                        seagrasp_arm::UrdfMotion::Fixed => "fixed",
                    },
                    offset: u.offset,
                }
            }),
            variable: match r.variable() {
                seagrasp_arm::DhVariable::Fixed => None,
                seagrasp_arm::DhVariable::Joint { index, scale } => Some(VariableReport {
                    joint: Some(index),
                    gripper: None,
                    scale,
                }),
                seagrasp_arm::DhVariable::Gripper { scale } => Some(VariableReport {
                    joint: None,
                    gripper: Some(true),
                    scale,
                }),
            },
            variable_text: format!("{:?}", r.variable()),
        })
        .collect();
    Ok(ShowReport {
        dof: model.dof(),
        rows,
        joints: model
            .joints
            .iter()
            .map(|j| JointReport {
                name: j.name.clone(),
                lower_rad: j.lower_rad,
                upper_rad: j.upper_rad,
                max_velocity_rad_s: j.max_velocity_rad_s,
            })
            .collect(),
        frames: model.named_frames.clone(),
        name: model.name,
    })
}
