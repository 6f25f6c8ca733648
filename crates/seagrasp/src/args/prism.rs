//! `seagrasp experiment prism|peaks|framerate`: the command line.

use super::scan::{Estimator, Method};
use clap::Args;
use std::path::PathBuf;

#[derive(Debug, Args)]
pub struct PrismArgs {
    /// Prism poses (the paper uses 10; default 10, or 4 with --calibrated).
    #[arg(long)]
    pub poses: Option<usize>,
    /// Lines per scan.
    #[arg(long, default_value_t = 226)]
    pub steps: u32,
    /// Triangulation method.
    #[arg(long, value_enum, default_value = "cone")]
    pub method: Method,
    /// Sub-pixel peak estimator.
    #[arg(long, value_enum, default_value = "gaussian")]
    pub estimator: Estimator,
    /// Scanner model (TOML); the built-in reference scanner otherwise.
    #[arg(long)]
    pub model: Option<PathBuf>,
    /// Noise-free frames (no speckle, shot or read noise).
    #[arg(long)]
    pub noiseless: bool,
    /// Seed of the poses and the noise.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// A picture of pose 0's cloud coloured by distance to the floor (paper 2, Fig. 12).
    #[arg(long)]
    pub png: Option<PathBuf>,
    /// Calibrate first (paper 2 §4.1): simulated calibration data (12 + 12 chessboard views,
    /// 6 + 6 target poses × 9 galvanometer steps, noise on, seeded) of the scanner "as built"
    /// (the design model with seeded manufacturing errors), the four steps and the cones; the
    /// prism is then rendered with the as-built scanner and measured with the calibrated model.
    #[arg(long)]
    pub calibrated: bool,
    /// With --calibrated: also measure every pose with the uncalibrated design model, to show
    /// what the calibration is worth (doubles the run time).
    #[arg(long, requires = "calibrated")]
    pub compare_design: bool,
    /// Machine-readable output.
    #[arg(long)]
    pub json: bool,
    /// Not taken by this experiment: `--shard` is refused with the reason (hidden from
    /// --help; distance, grasp and amphora take it).
    #[arg(long, hide = true, value_name = "K/N")]
    pub shard: Option<String>,
}

#[derive(Debug, Args)]
pub struct PeaksArgs {
    /// Synthetic profiles per setting.
    #[arg(long, default_value_t = 4000)]
    pub trials: usize,
    /// Seed.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Machine-readable output.
    #[arg(long)]
    pub json: bool,
    /// Not taken by this experiment: `--shard` is refused with the reason (hidden from
    /// --help; distance, grasp and amphora take it).
    #[arg(long, hide = true, value_name = "K/N")]
    pub shard: Option<String>,
}

#[derive(Debug, Args)]
pub struct FramerateArgs {
    /// Machine-readable output.
    #[arg(long)]
    pub json: bool,
    /// Not taken by this experiment: `--shard` is refused with the reason (hidden from
    /// --help; distance, grasp and amphora take it).
    #[arg(long, hide = true, value_name = "K/N")]
    pub shard: Option<String>,
}
