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
    /// The arm's DH table, joints and named frames.
    Show(ShowArgs),
}

#[derive(Debug, Args)]
pub struct FrameArgs {
    /// Arm: the preset `seaarm2` or a TOML file.
    #[arg(long, default_value = "seaarm2")]
    pub arm: String,
    /// Joint angles q1,q2,…, radians.
    #[arg(long, value_parser = parse_list, allow_hyphen_values = true)]
    pub q: NumList,
    /// Gripper opening angle, radians (moves frame 10).
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    pub gripper: f64,
    /// Frame: a name (`camera`, `gripper`) or a number (0 = base … 10).
    #[arg(long, default_value = "gripper")]
    pub frame: String,
    /// Machine-readable output.
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, Args)]
pub struct ShowArgs {
    /// Arm: the preset `seaarm2` or a TOML file.
    #[arg(long, default_value = "seaarm2")]
    pub arm: String,
    /// Print the arm as TOML (the format `--arm FILE` reads).
    #[arg(long)]
    pub toml: bool,
    /// Machine-readable output.
    #[arg(long)]
    pub json: bool,
}
