//! `seagrasp experiment waypoints`: the command line.

use clap::{Args, ValueEnum};
use std::path::PathBuf;

#[derive(Debug, Args)]
pub struct WaypointsArgs {
    /// Number of cycles WP1 → WP2 → WP3 → WP1.
    #[arg(long, default_value_t = 20)]
    pub cycles: usize,
    /// Seed of the planner and the shortcutter.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// What fills the map: `laser` (paper 2's scanner on the pan-tilt head: rendered stripe
    /// frames, extracted peaks, cone triangulation) or `depth` (rays against the true meshes).
    #[arg(long, value_enum, default_value_t = Sensor::Laser)]
    pub sensor: Sensor,
    /// Directory for the plot (ee.png), the map (map.bt) and its top view (map.png).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Machine-readable output.
    #[arg(long)]
    pub json: bool,
    /// Not taken by this experiment: `--shard` is refused with the reason (hidden from
    /// --help; distance, grasp and amphora take it).
    #[arg(long, hide = true, value_name = "K/N")]
    pub shard: Option<String>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Sensor {
    Laser,
    Depth,
}
