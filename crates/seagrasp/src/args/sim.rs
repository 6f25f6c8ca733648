//! `seagrasp sim …`: the command line.

use crate::{parse_list, NumList};
use clap::{Args, Subcommand, ValueEnum};
use std::path::PathBuf;

#[derive(Debug, Subcommand)]
pub enum SimCommand {
    /// List the built-in scenes.
    Scenes {
        /// Machine-readable output.
        #[arg(long)]
        json: bool,
    },
    /// Render what the end-effector camera sees at a joint configuration.
    Render(RenderArgs),
    /// Generate the simulated calibration data sets (chessboard views, hand-eye marker sets for
    /// a fixed and a pan-tilt camera) with their truth, for `seagrasp calibrate`.
    CalibrationData(crate::calib_cmd::CalibrationDataArgs),
    /// The vehicle (Girona 500 by default) from rest under a constant body-frame wrench applied
    /// directly (no thrusters, no arm, no current): its velocity and pose after `--seconds`.
    Vehicle(VehicleArgs),
    /// Write an Ultralytics-ready YOLO data set of what the arm's camera sees over the pool
    /// (fish and fish skeletons, markers, distractors, turbidity, lighting; randomised by
    /// seed): images/{train,val}, labels/{train,val} and data.yaml.
    Dataset(DatasetArgs),
}

/// Image file format of `sim dataset`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum DatasetFormat {
    /// Lossless PNG.
    Png,
    /// JPEG, quality 92.
    Jpeg,
}

#[derive(Debug, Args)]
pub struct DatasetArgs {
    /// The data set's folder (created if missing; existing files of the same names are
    /// replaced).
    #[arg(long)]
    pub out: PathBuf,
    /// Number of images (at least 1).
    #[arg(long, default_value_t = 200)]
    pub images: usize,
    /// Seed of everything random (same seed, same bytes).
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Scenes to draw the pool and objects from, comma-separated built-in names (see `seagrasp
    /// sim scenes`) or TOML files, cycled by image; default: randomised pool scenes.
    #[arg(long, value_delimiter = ',')]
    pub scenes: Vec<String>,
    /// Largest water turbidity drawn per image, 0 to 3.
    #[arg(long, default_value_t = 0.6, allow_hyphen_values = true)]
    pub turbidity_max: f64,
    /// Fraction of images (the last ones by index) in the validation split, 0 to < 1.
    #[arg(long, default_value_t = 0.2, allow_hyphen_values = true)]
    pub val_fraction: f64,
    /// Fewest visible pixels an object needs for a label.
    #[arg(long, default_value_t = 12)]
    pub min_pixels: usize,
    /// Fraction of images, 0 to 1, with the camera moved along its line of sight to 0.12–0.35 m
    /// from the object, as the Distance mode's steps bring it (the object nearly fills the frame).
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    pub close_fraction: f64,
    /// Image file format.
    #[arg(long, value_enum, default_value_t = DatasetFormat::Png)]
    pub format: DatasetFormat,
    /// Machine-readable output.
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, Args)]
pub struct VehicleArgs {
    /// Body-frame wrench X,Y,Z,K,M,N (N, N·m; body x forward, y starboard, z down).
    #[arg(long, value_parser = parse_list, allow_hyphen_values = true)]
    pub wrench: NumList,
    /// Simulated time, seconds (0 to 3600).
    #[arg(long, allow_hyphen_values = true)]
    pub seconds: f64,
    /// A vehicle TOML file (default: the built-in Girona 500,
    /// crates/seagrasp-vehicle/vehicles/girona500.toml).
    #[arg(long)]
    pub vehicle: Option<PathBuf>,
    /// Machine-readable output.
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, Args)]
pub struct RenderArgs {
    /// A built-in scene name (see `seagrasp sim scenes`) or a TOML scene file.
    #[arg(long, default_value = "pool-fish")]
    pub scene: String,
    /// Arm: the preset `seaarm2` or a TOML file.
    #[arg(long, default_value = "seaarm2")]
    pub arm: String,
    /// Joint angles q1,q2,…, radians (default: the base position 0,1.35,-1.85,0).
    #[arg(long, value_parser = parse_list, allow_hyphen_values = true)]
    pub q: Option<NumList>,
    /// Gripper opening, radians.
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    pub gripper: f64,
    /// Output PNG.
    #[arg(long, default_value = "frame.png")]
    pub out: PathBuf,
    /// Noise seed.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Machine-readable output.
    #[arg(long)]
    pub json: bool,
}
