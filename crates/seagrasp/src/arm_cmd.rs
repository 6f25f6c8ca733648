//! `seagrasp arm …`

use crate::{load_arm, parse_list, NumList};
use anyhow::{Context, Result};
use clap::{Args, Subcommand};
use serde_json::json;

#[derive(Debug, Subcommand)]
pub enum ArmCommand {
    /// Forward kinematics of one frame (Eqs. 14–16 of paper 1).
    Fk(FrameArgs),
    /// The 6×n geometric Jacobian of one frame's origin in the base frame (rows: linear then
    /// angular velocity).
    Jacobian(FrameArgs),
    /// The arm's DH table, joints and named frames.
    Show(ShowArgs),
}

#[derive(Debug, Args)]
pub struct FrameArgs {
    /// Arm: the preset `seaarm2` or a TOML file.
    #[arg(long, default_value = "seaarm2")]
    arm: String,
    /// Joint angles q1,q2,…, radians.
    #[arg(long, value_parser = parse_list, allow_hyphen_values = true)]
    q: NumList,
    /// Gripper opening angle, radians (moves frame 10).
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    gripper: f64,
    /// Frame: a name (`camera`, `gripper`) or a number (0 = base … 10).
    #[arg(long, default_value = "gripper")]
    frame: String,
    /// Machine-readable output.
    #[arg(long)]
    json: bool,
}

#[derive(Debug, Args)]
pub struct ShowArgs {
    /// Arm: the preset `seaarm2` or a TOML file.
    #[arg(long, default_value = "seaarm2")]
    arm: String,
    /// Print the arm as TOML (the format `--arm FILE` reads).
    #[arg(long)]
    toml: bool,
    /// Machine-readable output.
    #[arg(long)]
    json: bool,
}

pub fn run(cmd: ArmCommand) -> Result<()> {
    match cmd {
        ArmCommand::Fk(a) => fk(&a),
        ArmCommand::Jacobian(a) => jacobian(&a),
        ArmCommand::Show(a) => show(&a),
    }
}

fn frame_name(model: &seagrasp_arm::ArmModel, k: usize) -> Option<String> {
    model
        .named_frames
        .iter()
        .find(|(_, &v)| v == k)
        .map(|(n, _)| n.clone())
}

fn fk(a: &FrameArgs) -> Result<()> {
    let model = load_arm(&a.arm)?;
    let frame = model.frame_index(&a.frame)?;
    let pose = model
        .fk(&a.q.0, a.gripper, frame)
        .with_context(|| format!("forward kinematics of frame {frame}"))?;
    let p = pose.translation.vector;
    let r = pose.rotation.to_rotation_matrix();
    let m = r.matrix();
    let rows: Vec<[f64; 3]> = (0..3).map(|i| [m[(i, 0)], m[(i, 1)], m[(i, 2)]]).collect();
    if a.json {
        println!(
            "{}",
            json!({
                "arm": model.name,
                "frame": frame,
                "frame_name": frame_name(&model, frame),
                "q_rad": a.q.0,
                "gripper_rad": a.gripper,
                "position": [p.x, p.y, p.z],
                "rotation": rows,
            })
        );
    } else {
        println!(
            "{} frame {frame}{} at q = {:?} rad, gripper {} rad",
            model.name,
            frame_name(&model, frame)
                .map(|n| format!(" ({n})"))
                .unwrap_or_default(),
            a.q.0,
            a.gripper
        );
        println!(
            "position (m, base frame): [{:.6}, {:.6}, {:.6}]",
            p.x, p.y, p.z
        );
        println!("rotation (rows):");
        for row in rows {
            println!("  [{:+.6}, {:+.6}, {:+.6}]", row[0], row[1], row[2]);
        }
    }
    Ok(())
}

fn jacobian(a: &FrameArgs) -> Result<()> {
    let model = load_arm(&a.arm)?;
    let frame = model.frame_index(&a.frame)?;
    let j = model
        .jacobian(&a.q.0, a.gripper, frame)
        .with_context(|| format!("Jacobian of frame {frame}"))?;
    let rows: Vec<Vec<f64>> = (0..6)
        .map(|i| (0..j.ncols()).map(|c| j[(i, c)]).collect())
        .collect();
    if a.json {
        println!(
            "{}",
            json!({
                "arm": model.name,
                "frame": frame,
                "frame_name": frame_name(&model, frame),
                "q_rad": a.q.0,
                "gripper_rad": a.gripper,
                "rows": ["vx", "vy", "vz", "wx", "wy", "wz"],
                "jacobian": rows,
            })
        );
    } else {
        println!(
            "geometric Jacobian of frame {frame} (base frame; rows vx vy vz wx wy wz, columns q1..q{}):",
            j.ncols()
        );
        for (name, row) in ["vx", "vy", "vz", "wx", "wy", "wz"].iter().zip(rows) {
            let cells: Vec<String> = row.iter().map(|v| format!("{v:+.6}")).collect();
            println!("  {name}  {}", cells.join("  "));
        }
    }
    Ok(())
}

fn show(a: &ShowArgs) -> Result<()> {
    let model = load_arm(&a.arm)?;
    if a.toml {
        print!("{}", model.to_toml_string()?);
        return Ok(());
    }
    if a.json {
        let rows: Vec<_> = model
            .rows
            .iter()
            .map(|r| {
                let variable = match r.variable {
                    seagrasp_arm::DhVariable::Fixed => json!(null),
                    seagrasp_arm::DhVariable::Joint { index, scale } => {
                        json!({"joint": index, "scale": scale})
                    }
                    seagrasp_arm::DhVariable::Gripper { scale } => {
                        json!({"gripper": true, "scale": scale})
                    }
                };
                json!({"d_m": r.d_m, "theta_offset_rad": r.theta_offset_rad, "a_m": r.a_m,
                       "alpha_rad": r.alpha_rad, "variable": variable})
            })
            .collect();
        let joints: Vec<_> = model
            .joints
            .iter()
            .map(|j| {
                json!({"name": j.name, "lower_rad": j.lower_rad, "upper_rad": j.upper_rad,
                            "max_velocity_rad_s": j.max_velocity_rad_s})
            })
            .collect();
        println!(
            "{}",
            json!({"name": model.name, "dof": model.dof(), "rows": rows, "joints": joints,
                   "frames": model.named_frames})
        );
        return Ok(());
    }
    println!("{} ({} joints)", model.name, model.dof());
    println!("  i   d [m]     θ offset [rad]  a [m]     α [rad]   variable");
    for (i, r) in model.rows.iter().enumerate() {
        println!(
            "  {:<3} {:<9.4} {:<15.4} {:<9.4} {:<9.4} {:?}",
            i + 1,
            r.d_m,
            r.theta_offset_rad,
            r.a_m,
            r.alpha_rad,
            r.variable
        );
    }
    for j in &model.joints {
        println!(
            "  joint {}: [{:.3}, {:.3}] rad, ≤ {:.3} rad/s",
            j.name, j.lower_rad, j.upper_rad, j.max_velocity_rad_s
        );
    }
    for (n, k) in &model.named_frames {
        println!("  frame '{n}' = {k}");
    }
    Ok(())
}
