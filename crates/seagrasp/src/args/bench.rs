//! `seagrasp bench …`: the command line.

use clap::{Args, Subcommand};
use std::path::PathBuf;

#[derive(Debug, Subcommand)]
pub enum BenchCommand {
    /// Occupancy-map insertion of the synthetic seabed scan; with `--peer`, side by side with
    /// OctoMap (bench/octomap/run.sh builds the peer and runs this).
    Map(MapBenchArgs),
    /// Whole case-study-2 grasp trials (Base → … → Retrieve with the real detector and tracker on
    /// every rendered frame), one after another on one thread: simulated time over CPU time.
    Grasp(GraspBenchArgs),
    /// RRT-Connect on the §5.2 tank; with `--peer`, side by side with OMPL RRTConnect + FCL
    /// (bench/ompl/run.sh builds the peer and runs this).
    Plan(PlanBenchArgs),
    /// Whole amphora trials (paper 2 §5.3: Girona 500 + ECA ARM 5E, laser scanner on every
    /// frame) one after another on one thread: simulated time over CPU time.
    Amphora(AmphoraBenchArgs),
}

#[derive(Debug, Args)]
pub struct AmphoraBenchArgs {
    /// Trials (those of `seagrasp experiment amphora --seed S`, in order).
    #[arg(long, default_value_t = 2)]
    pub trials: usize,
    /// Seed of the first trial.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Machine-readable output.
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, Args)]
pub struct GraspBenchArgs {
    /// Trials (those of `seagrasp experiment grasp --seed S`, in order).
    #[arg(long, default_value_t = 3)]
    pub trials: usize,
    /// Experiment seed.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Machine-readable output.
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, Args)]
pub struct MapBenchArgs {
    /// Voxel sizes to test, metres, comma-separated.
    #[arg(long, value_delimiter = ',', default_value = "0.01,0.02,0.05")]
    pub resolutions: Vec<f64>,
    /// Runs per resolution and library; the best time counts.
    #[arg(long, default_value_t = 3)]
    pub repeats: usize,
    /// The OctoMap side: the `octomap_insert` program of bench/octomap/ (built by run.sh).
    #[arg(long)]
    pub peer: Option<PathBuf>,
    /// Folder for the scan graph and the trees.
    #[arg(long, default_value = "target/bench-map")]
    pub workdir: PathBuf,
    /// Machine-readable output.
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, Args)]
pub struct PlanBenchArgs {
    /// Seeds per query (1..=N).
    #[arg(long, default_value_t = 10)]
    pub seeds: u64,
    /// Planning time budget per query, seconds.
    #[arg(long, default_value_t = 10.0)]
    pub time_s: f64,
    /// The OMPL peer executable (bench/ompl/ompl_peer.cpp).
    #[arg(long)]
    pub peer: Option<PathBuf>,
    /// Where problem.txt and map.bt are written.
    #[arg(long, default_value = "target/bench-ompl")]
    pub workdir: PathBuf,
    /// Machine-readable output.
    #[arg(long)]
    pub json: bool,
}
