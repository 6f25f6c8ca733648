//! `seagrasp experiment …`: the command line.

use clap::{Args, Subcommand};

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
    /// Write `report.json` and one line per trial (`trials.jsonl`) into this folder.
    #[arg(long)]
    pub out: Option<std::path::PathBuf>,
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
    /// Turn on fault injection in the detector (dropouts, false positives, inflated boxes).
    #[arg(long)]
    pub faults: bool,
    /// The detector: `classical`, or `onnx:PATH` for a YOLO model exported to ONNX (such as
    /// the shipped `models/seagrasp-det.onnx`; needs a build with `--features onnx`).
    #[arg(long, default_value = "classical")]
    pub detector: seagrasp_vision::DetectorSpec,
    /// Run only these trial indices (comma-separated, each below --trials): reproduces chosen
    /// trials of a larger run exactly, since trial k depends only on the seed and k.
    #[arg(long, value_delimiter = ',')]
    pub only: Vec<usize>,
    /// Machine-readable output.
    #[arg(long)]
    pub json: bool,
}
