//! `seagrasp arm …`: the command line.

use crate::{parse_list, NumList};
use clap::{Args, Subcommand};

#[derive(Debug, Subcommand)]
pub enum ArmCommand {
    /// Forward kinematics of one frame (Eqs. 14–16 of paper 1).
    Fk(FrameArgs),
    /// The 6×n geometric Jacobian of one frame's origin in the base frame (rows: linear then
    /// angular velocity).
    Jacobian(FrameArgs),
    /// The arm's rows (DH table or URDF joints), joints and named frames; or the arm as TOML
    /// or URDF.
    Show(ShowArgs),
}

/// How to read a URDF arm.
#[derive(Debug, Args)]
pub struct UrdfArgs {
    /// URDF arms: the chain's last link (default: the deepest leaf of the tree).
    #[arg(long)]
    pub tip: Option<String>,
    /// URDF arms: the joint that is the gripper (default: an off-chain joint a chain joint
    /// mimics).
    #[arg(long)]
    pub gripper_joint: Option<String>,
}

impl UrdfArgs {
    /// As the library's options.
    pub fn options(&self) -> seagrasp_arm::urdf::UrdfOptions {
        seagrasp_arm::urdf::UrdfOptions {
            tip: self.tip.clone(),
            gripper_joint: self.gripper_joint.clone(),
        }
    }
}

#[derive(Debug, Args)]
pub struct FrameArgs {
    /// Arm: a preset (`seaarm2`, `eca_arm5e`, `girona500_arm5e`), a URDF file (`.urdf`) or a
    /// DH TOML file.
    #[arg(long, default_value = "seaarm2")]
    pub arm: String,
    #[command(flatten)]
    pub urdf: UrdfArgs,
    /// Joint angles q1,q2,…, radians (metres for a prismatic joint).
    #[arg(long, value_parser = parse_list, allow_hyphen_values = true)]
    pub q: NumList,
    /// Gripper opening angle, radians (moves frame 10).
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    pub gripper: f64,
    /// Frame: a name (`camera`, `gripper`, a URDF link) or a number (0 = base … 10).
    #[arg(long, default_value = "gripper")]
    pub frame: String,
    /// Machine-readable output.
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, Args)]
pub struct ShowArgs {
    /// Arm: a preset (`seaarm2`, `eca_arm5e`, `girona500_arm5e`), a URDF file (`.urdf`) or a
    /// DH TOML file.
    #[arg(long, default_value = "seaarm2")]
    pub arm: String,
    #[command(flatten)]
    pub urdf_args: UrdfArgs,
    /// Print the arm as TOML (the format `--arm FILE` reads; DH arms only).
    #[arg(long, conflicts_with = "urdf")]
    pub toml: bool,
    /// Print the arm as URDF (read back by `--arm FILE.urdf`).
    #[arg(long)]
    pub urdf: bool,
    /// Machine-readable output.
    #[arg(long)]
    pub json: bool,
}
