//! `seagrasp demo`: the command line.

use clap::Args;
use std::path::PathBuf;

#[derive(Debug, Args)]
pub struct DemoArgs {
    /// Output folder (created; existing files in it are overwritten).
    #[arg(long, default_value = "seagrasp-out/demo")]
    pub out: PathBuf,
    /// A built-in scene name or a TOML scene file.
    #[arg(long, default_value = "pool-fish")]
    pub scene: String,
    /// Seed of every random quantity (sensor noise, encoders).
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Write a camera frame to disk every this many simulated seconds (0 = every frame; the
    /// camera runs at 10 Hz).
    #[arg(long, default_value_t = 1.0)]
    pub frame_interval_s: f64,
    /// Which paper's mission: `grasp` (paper 1: SeaArm-2 grasps a fish in the pool) or
    /// `amphora` (paper 2 §5.3: Girona 500 + ECA ARM 5E and the laser scanner; `--scene` and
    /// `--frame-interval-s` do not apply).
    #[arg(long, default_value = "grasp", value_parser = ["grasp", "amphora"])]
    pub mission: String,
    /// The detector of the grasp mission: `classical`, or `onnx:PATH` for a YOLO model
    /// exported to ONNX (such as the shipped `models/seagrasp-det.onnx`; needs a build with
    /// `--features onnx`).
    #[arg(long, default_value = "classical")]
    pub detector: seagrasp_vision::DetectorSpec,
    /// Message schemas of `run.mcap`: `foxglove` (Foxglove's protobuf schemas) or `ros2` (ROS 2
    /// messages in CDR, with `metadata.yaml` beside it: the output folder is a rosbag2 bag that
    /// `ros2 bag play` replays).
    #[arg(long, default_value = "foxglove")]
    pub log_profile: seagrasp_record::LogProfile,
    /// Stream the run live on a Foxglove WebSocket server at HOST:PORT (default
    /// 127.0.0.1:8765; loopback unless you give another address): the log's topics as they are
    /// written. Needs a build with `--features live`.
    #[arg(long, num_args = 0..=1, default_missing_value = "127.0.0.1:8765", value_name = "ADDR")]
    pub live: Option<String>,
    /// With `--live`: wait up to this many seconds for a client to connect before the run starts.
    #[arg(long, default_value_t = 0.0)]
    pub live_wait_s: f64,
    /// Run at real time (each camera frame waits for its simulated time) instead of as fast as
    /// the machine goes.
    #[arg(long)]
    pub realtime: bool,
    /// Machine-readable report on stdout.
    #[arg(long)]
    pub json: bool,
}
