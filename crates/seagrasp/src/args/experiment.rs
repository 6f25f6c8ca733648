//! `seagrasp experiment …`: the command line.

use clap::{Args, Subcommand};
use seagrasp_experiments::trial_log::Shard;
use std::path::PathBuf;

/// `seagrasp experiment …`.
#[derive(Debug, Subcommand)]
pub enum ExperimentCommand {
    /// Case study 1: distance estimation (half fish with a marker, half skeletons).
    Distance(CaseArgs),
    /// Case study 2: autonomous grasping (Base → Search → Distance → Grasp → Retrieve).
    Grasp(CaseArgs),
    /// Paper 2, §5.1: the prism's 200 mm edge and 64° angle measured from simulated scans.
    Prism(super::prism::PrismArgs),
    /// Bias and spread of the laser-line peak estimators on synthetic stripes.
    Peaks(super::prism::PeaksArgs),
    /// Paper 2, Fig. 2: scans per second against angular resolution (the frame-rate model).
    Framerate(super::prism::FramerateArgs),
    /// Paper 2, §5.2: the 8-DoF gantry + arm cycling three way-points among unknown obstacles.
    Waypoints(super::waypoints::WaypointsArgs),
    /// Paper 2, §5.3: Girona 500 + ECA ARM 5E find, grasp and surface with an amphora.
    Amphora(AmphoraArgs),
    /// Paper 1's tracking, measured: Search and Distance over scenes of several objects, MOT
    /// files (gt, det, tracks) and HOTA, IDF1, MOTA, ID switches.
    Tracking(TrackingArgs),
    /// Merges the trial logs of a sharded (or resumed) `distance`, `grasp` or `amphora` run
    /// into the report the unsharded run prints: the files must share the experiment and its
    /// configuration and hold every trial exactly once.
    Merge(MergeArgs),
}

/// `seagrasp experiment merge`'s options.
#[derive(Debug, Args)]
pub struct MergeArgs {
    /// The trial logs (`trials-K-of-N.jsonl` of every shard), in any order.
    #[arg(required = true, value_name = "FILES")]
    pub files: Vec<PathBuf>,
    /// Also write the report as DIR/report.json.
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Machine-readable output.
    #[arg(long)]
    pub json: bool,
}

/// Trial logs, resuming and sharding: the options of every experiment made of independent
/// trials.
#[derive(Debug, Args)]
pub struct TrialLogArgs {
    /// Write one JSON line per finished trial into DIR/trials.jsonl (its first line the
    /// configuration) and the report into DIR/report.json; with --shard K/N,
    /// DIR/trials-K-of-N.jsonl and DIR/report-K-of-N.json, so all shards can share DIR.
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Continue the log in --out of an interrupted or killed run of the same configuration
    /// (and shard): its finished trials are kept, the rest run; a torn last line is dropped.
    #[arg(long, requires = "out")]
    pub resume: bool,
    /// Run only shard K of N (K = 0 … N−1): the trials k with k mod N = K; `slurm` takes K and
    /// N from SLURM_ARRAY_TASK_ID (minus SLURM_ARRAY_TASK_MIN) and SLURM_ARRAY_TASK_COUNT.
    /// `seagrasp experiment merge` joins the shards' logs.
    #[arg(long, value_name = "K/N")]
    pub shard: Option<Shard>,
    /// Stream each finished trial live (JSON on `/experiment/trials`) on a Foxglove WebSocket
    /// server at HOST:PORT (default 127.0.0.1:8765). Needs a build with `--features live`.
    #[arg(long, num_args = 0..=1, default_missing_value = "127.0.0.1:8765", value_name = "ADDR")]
    pub live: Option<String>,
    /// With `--live`: wait up to this many seconds for a client to connect before the trials
    /// start.
    #[arg(long, default_value_t = 0.0)]
    pub live_wait_s: f64,
}

/// `seagrasp experiment tracking`'s options.
#[derive(Debug, Args)]
pub struct TrackingArgs {
    /// Seed of the experiment (scene k draws from stream k of it).
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Number of scenes, one MOT sequence each.
    #[arg(long, default_value_t = 3)]
    pub scenes: usize,
    /// Write the MOT files here (TrackEval's layout: DIR/<seq>/gt/gt.txt, det/det.txt,
    /// seqinfo.ini; DIR/trackers/<tracker>/<seq>.txt; DIR/seqmaps/seagrasp.txt;
    /// DIR/report.json).
    #[arg(long)]
    pub out: std::path::PathBuf,
    /// The detector: `classical`, or `onnx:PATH` for a YOLO model exported to ONNX (needs a
    /// build with `--features onnx`).
    #[arg(long, default_value = "classical")]
    pub detector: seagrasp_vision::DetectorSpec,
    /// Largest water turbidity drawn per scene.
    #[arg(long, default_value_t = 0.3)]
    pub turbidity_max: f64,
    /// Machine-readable output.
    #[arg(long)]
    pub json: bool,
    /// Not taken by this experiment: `--shard` is refused with the reason (hidden from
    /// --help; distance, grasp and amphora take it).
    #[arg(long, hide = true, value_name = "K/N")]
    pub shard: Option<String>,
}

/// `seagrasp experiment amphora`'s options.
#[derive(Debug, Args)]
pub struct AmphoraArgs {
    /// Number of trials.
    #[arg(long, default_value_t = 100)]
    pub trials: usize,
    /// Seed of the first trial (trial k uses seed + k).
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Largest water current, m/s, in any horizontal direction.
    #[arg(long, default_value_t = 0.1)]
    pub current_max: f64,
    /// The trial log, --resume and --shard.
    #[command(flatten)]
    pub log: TrialLogArgs,
    /// Machine-readable output.
    #[arg(long)]
    pub json: bool,
}

/// The case studies' options.
#[derive(Debug, Args)]
pub struct CaseArgs {
    /// Number of trials.
    #[arg(long, default_value_t = 12)]
    pub trials: usize,
    /// Seed of the whole experiment (trial k uses seed·1000 + k).
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Largest water turbidity drawn per trial (0 = the clean lab pool).
    #[arg(long, default_value_t = 0.2)]
    pub turbidity_max: f64,
    /// Inject faults of these categories (comma-separated): `detector` (dropouts, false
    /// positives, inflated boxes), `camera` (dropped, over-exposed and frozen frames),
    /// `encoders` (noise bursts, bias, frozen readings), `servos` (lag, stall), `gripper` (a weak
    /// motor), `world` (the object drifting or nudged, turbidity spikes), or `all`; `--faults`
    /// alone is `detector`. Rates: the defaults, or `--fault-profile`.
    #[arg(long, num_args = 0..=1, default_missing_value = "detector", value_name = "LIST")]
    pub faults: Option<String>,
    /// A TOML fault profile: one table per category with its rates (`[camera]
    /// drop_probability = 0.1`, …); categories not in it keep their default rates.
    #[arg(long, value_name = "FILE", requires = "faults")]
    pub fault_profile: Option<std::path::PathBuf>,
    /// The detector: `classical`, or `onnx:PATH` for a YOLO model exported to ONNX (such as
    /// the shipped `models/seagrasp-det.onnx`; needs a build with `--features onnx`).
    #[arg(long, default_value = "classical")]
    pub detector: seagrasp_vision::DetectorSpec,
    /// Run only these trial indices (comma-separated, each below --trials): reproduces chosen
    /// trials of a larger run exactly, since trial k depends only on the seed and k.
    #[arg(long, value_delimiter = ',', conflicts_with_all = ["shard", "resume"])]
    pub only: Vec<usize>,
    /// The trial log, --resume and --shard.
    #[command(flatten)]
    pub log: TrialLogArgs,
    /// Machine-readable output.
    #[arg(long)]
    pub json: bool,
}
