//! `seagrasp estimate`: the command line.

use clap::Args;
use std::path::PathBuf;

#[derive(Debug, Args)]
pub struct EstimateArgs {
    /// CSV of samples, one row each, with a header naming the columns: the camera's pose in the
    /// arm's base frame `x,y,z,qw,qx,qy,qz` (metres; axes of Table II's frame 8: x along the
    /// optical axis, y along u, z along v), the box `u,v,w,h` (pixels, centre and size), and
    /// optionally the time `t_s`.
    #[arg(long)]
    pub samples: PathBuf,
    /// The camera calibration: seagrasp TOML (`[intrinsics]`, `[distortion]`) or ROS
    /// `camera_info` YAML.
    #[arg(long)]
    pub camera: PathBuf,
    /// The boxes were measured in the distorted image: undistort them first.
    #[arg(long)]
    pub distorted: bool,
    /// Box noise standard deviation for seagrasp's estimator, pixels.
    #[arg(long, default_value_t = 1.0)]
    pub sigma_px: f64,
    /// The object lies flat on a plane with this normal (base frame, e.g. `0,0,1` for a floor
    /// perpendicular to the base's z axis): seagrasp's estimator fits a flat elliptical
    /// footprint on it instead of a rectangle facing the camera (the right model for objects on
    /// the seabed seen obliquely; it also reports the footprint's length, width and heading).
    #[arg(
        long,
        value_delimiter = ',',
        value_name = "NX,NY,NZ",
        allow_hyphen_values = true
    )]
    pub on_plane: Option<Vec<f64>>,
    /// Machine-readable output.
    #[arg(long)]
    pub json: bool,
}
