//! `seagrasp scan`: the command line (and the triangulation method and peak estimator options
//! the prism experiment shares).

use crate::{parse_list, NumList};
use clap::{Args, ValueEnum};
use seagrasp_scanner::peaks::PeakEstimator;
use std::path::PathBuf;

/// Triangulation method on the command line.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Method {
    /// Elliptic cone per mirror step, closed-form intersection (paper 2, §4.1.5).
    Cone,
    /// Ray–ray distance minimised over the laser angle α (paper 2, §3.1).
    RayRay,
}

/// Peak estimator on the command line.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Estimator {
    /// Gaussian three-point log fit.
    Gaussian,
    /// Centre of mass.
    CentreOfMass,
    /// Blais–Rioux derivative zero crossing.
    BlaisRioux,
}

impl Estimator {
    /// The scanner library's estimator.
    pub fn peak(self) -> PeakEstimator {
        match self {
            Self::Gaussian => PeakEstimator::Gaussian,
            Self::CentreOfMass => PeakEstimator::CentreOfMass,
            Self::BlaisRioux => PeakEstimator::BlaisRioux,
        }
    }
}

#[derive(Debug, Args)]
pub struct ScanArgs {
    /// Scene: `prism` (the §5.1 prism, pose 0), a built-in simulator scene or a TOML file.
    #[arg(long, default_value = "prism")]
    pub scene: String,
    /// Output cloud, `.ply` or `.pcd`.
    #[arg(long)]
    pub out: PathBuf,
    /// Lines per scan (mirror positions across the ±9° sweep).
    #[arg(long, default_value_t = 226)]
    pub steps: u32,
    /// Write every camera frame as PNG into this folder.
    #[arg(long)]
    pub frames: Option<PathBuf>,
    /// Write a PNG of the cloud coloured by distance to the background plane.
    #[arg(long)]
    pub png: Option<PathBuf>,
    /// Scanner model (TOML); the built-in reference scanner otherwise.
    #[arg(long)]
    pub model: Option<PathBuf>,
    /// Write the scanner model used to this TOML file.
    #[arg(long)]
    pub save_model: Option<PathBuf>,
    /// Triangulation method.
    #[arg(long, value_enum, default_value = "cone")]
    pub method: Method,
    /// Sub-pixel peak estimator.
    #[arg(long, value_enum, default_value = "gaussian")]
    pub estimator: Estimator,
    /// Camera position in the world, `x,y,z` metres (for non-prism scenes; default 0.65 m above
    /// (0.35, 0, 0), looking down).
    #[arg(long, value_parser = parse_list)]
    pub eye: Option<NumList>,
    /// Point looked at, `x,y,z` metres.
    #[arg(long, value_parser = parse_list)]
    pub target: Option<NumList>,
    /// Text encoding of the cloud instead of binary.
    #[arg(long)]
    pub ascii: bool,
    /// Noise-free frames (no speckle, shot or read noise).
    #[arg(long)]
    pub noiseless: bool,
    /// Seed of all noise.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Machine-readable output.
    #[arg(long)]
    pub json: bool,
}
