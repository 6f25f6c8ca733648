//! `seagrasp calibrate …` and `seagrasp sim calibration-data`: the command line.

use clap::{Args, Subcommand};
use std::path::PathBuf;

#[derive(Debug, Subcommand)]
pub enum CalibrateCommand {
    /// In-air camera calibration from chessboard images (paper 2 §4.1.1): detection with
    /// sub-pixel corners, Zhang's closed form, Levenberg–Marquardt on intrinsics, k1–k3,
    /// p1–p2 and board poses.
    Camera(CameraArgs),
    /// Scanner(camera)-to-arm calibration from marker images and joint readings (paper 2 §4.2,
    /// Eqs. 3–4), fixed or pan-tilt mount, as written by `sim calibration-data`.
    Arm(ArmArgs),
    /// The laser scanner's four-step calibration (paper 2 §4.1.1–4.1.4) and its cones (§4.1.5)
    /// from a data set of `sim calibration-data` (or real images in its layout).
    Scanner(ScannerArgs),
}

#[derive(Debug, Args)]
pub struct CameraArgs {
    /// Folder of chessboard images (PNG or JPEG).
    #[arg(long)]
    pub images: PathBuf,
    /// Inner corners, COLSxROWS (e.g. 9x6, as OpenCV's patternSize).
    #[arg(long)]
    pub board: String,
    /// Square size, metres.
    #[arg(long)]
    pub square: f64,
    /// Output folder for camera_info.yaml, opencv.yaml, camera.toml, residuals.png,
    /// coverage.png and report.json.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Machine-readable output.
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, Args)]
pub struct ArmArgs {
    /// A hand-eye data set folder (`arm-fixed` or `arm-pantilt` of `sim calibration-data`).
    #[arg(long)]
    pub data: PathBuf,
    /// Calibrated camera (ROS/OpenCV YAML or seagrasp TOML). Default: calibrate it from the
    /// chessboard folder named in the data set's setup.json.
    #[arg(long)]
    pub camera: Option<PathBuf>,
    /// Machine-readable output.
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, Args)]
pub struct ScannerArgs {
    /// A scanner data set folder (`DIR/scanner` of `sim calibration-data`, or `DIR` itself).
    #[arg(long)]
    pub data: PathBuf,
    /// Write the calibrated model (ScannerModel TOML) here.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Also write the scanner camera's calibration as a Kalibr camchain (`camchain.yaml`:
    /// pinhole, radtan) here.
    #[arg(long, value_name = "FILE")]
    pub camchain: Option<PathBuf>,
    /// Machine-readable output.
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, Args)]
pub struct CalibrationDataArgs {
    /// Output folder.
    #[arg(long)]
    pub out: PathBuf,
    /// Chessboard views to render.
    #[arg(long, default_value_t = 20)]
    pub views: usize,
    /// Marker images for the fixed mount (the pan-tilt set takes a sixth of this per head
    /// configuration, six configurations).
    #[arg(long, default_value_t = 40)]
    pub marker_poses: usize,
    /// Chessboard views of each scanner camera set (in air, under water).
    #[arg(long, default_value_t = 12)]
    pub scanner_views: usize,
    /// Target poses of each scanner laser set (in air, under water).
    #[arg(long, default_value_t = 6)]
    pub scanner_poses: usize,
    /// Galvanometer steps per target pose (evenly from −1000 to 1000).
    #[arg(long, default_value_t = 9)]
    pub scanner_steps: usize,
    /// The scanner's design model (ScannerModel TOML); the built-in reference scanner otherwise.
    #[arg(long)]
    pub scanner_model: Option<PathBuf>,
    /// Only the scanner data set (no camera and arm sets).
    #[arg(long, conflicts_with = "skip_scanner")]
    pub scanner_only: bool,
    /// No scanner data set (only the camera and arm sets).
    #[arg(long)]
    pub skip_scanner: bool,
    /// Seed of every random draw.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Machine-readable output.
    #[arg(long)]
    pub json: bool,
}
