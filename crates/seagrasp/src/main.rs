//! `seagrasp`: the command-line tool of the seagrasp underwater manipulation stack.
//!
//! Every command takes `--json` for machine-readable output on stdout; human-readable output
//! and progress bars go to stdout/stderr otherwise.

#![allow(clippy::print_stdout)] // the CLI is the one crate that prints

mod amphora_cmd;
mod amphora_demo;
mod args;
mod arm_cmd;
mod bench_cmd;
mod bench_plan_cmd;
mod calib_cmd;
mod calib_plot;
mod demo;
mod detect_cmd;
mod estimate;
mod experiment;
mod interrupt;
mod map_cmd;
mod output;
mod plot;
mod prism_cmd;
mod scan_cmd;
mod scanner_calib_cmd;
mod sim_cmd;
mod tracking_cmd;
mod uvms_plot;
mod waypoints_cmd;

use anyhow::Result;
use clap::{Parser, Subcommand};

/// seagrasp — autonomous underwater manipulation: kinematics, simulation, missions.
#[derive(Debug, Parser)]
#[command(name = "seagrasp", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Arm kinematics: forward kinematics, Jacobians, the DH table.
    #[command(subcommand)]
    Arm(args::arm::ArmCommand),
    /// The simulator: list scenes, render camera frames.
    #[command(subcommand)]
    Sim(args::sim::SimCommand),
    /// The main job on built-in defaults: paper 1's whole mission (Base → Search → Distance →
    /// Grasp → Retrieve) on the simulated SeaArm-2, writing an MCAP log, labelled frames,
    /// telemetry, plots and a JSON report to an output folder.
    Demo(args::demo::DemoArgs),
    /// A detector (`classical` or an ONNX YOLO model) over image files: per-frame cost and
    /// COCO-style results for an independent mAP evaluation.
    Detect(args::detect::DetectArgs),
    /// Object size, distance and position from logged samples (camera poses + boxes), with the
    /// paper's estimator (Eqs. 1–13) and seagrasp's robust one side by side.
    Estimate(args::estimate::EstimateArgs),
    /// Paper 1's case studies on the simulator: `distance` (case study 1) and `grasp` (case
    /// study 2), reproducible by seed, trials in parallel.
    #[command(subcommand)]
    Experiment(args::experiment::ExperimentCommand),
    /// Calibration (paper 2 §4): `camera` from chessboard images, `arm` (scanner-to-arm
    /// hand-eye) from marker images and joint readings.
    #[command(subcommand)]
    Calibrate(args::calib::CalibrateCommand),
    /// Occupancy maps (OctoMap .bt / .ot files): information, top-view picture.
    #[command(subcommand)]
    Map(args::map::MapCommand),
    /// Benchmarks: `map` (occupancy-map insertion vs OctoMap), `plan` (RRT-Connect vs OMPL +
    /// FCL), `grasp` (whole grasp trials: simulated time over CPU time).
    #[command(subcommand)]
    Bench(args::bench::BenchCommand),
    /// A simulated scan with paper 2's underwater laser scanner, written as a PLY/PCD cloud.
    Scan(args::scan::ScanArgs),
}

fn main() {
    let cli = Cli::parse();
    if let Err(e) = interrupt::install() {
        eprintln!("warning: no SIGINT / SIGTERM handler ({e}): an interrupted run will not finish its files");
    }
    let result: Result<()> = match cli.command {
        Command::Arm(c) => arm_cmd::run(c),
        Command::Sim(c) => sim_cmd::run(c),
        Command::Demo(a) => demo::run(a),
        Command::Detect(a) => detect_cmd::run(a),
        Command::Estimate(a) => estimate::run(a),
        Command::Experiment(c) => experiment::run(c),
        Command::Calibrate(c) => calib_cmd::run(c),
        Command::Map(c) => map_cmd::run(c),
        Command::Bench(c) => bench_cmd::run(c),
        Command::Scan(a) => scan_cmd::run(a),
    };
    if let Err(e) = result {
        eprintln!("error: {}", error_chain(&e));
        std::process::exit(if interrupt::requested() {
            interrupt::EXIT_STATUS
        } else {
            1
        });
    }
}

/// A comma-separated list of numbers on the command line (`0.1,-0.2,0.3`).
#[derive(Debug, Clone, PartialEq)]
pub struct NumList(pub Vec<f64>);

/// Parses a comma-separated list of finite numbers.
pub fn parse_list(s: &str) -> Result<NumList, String> {
    s.split(',')
        .map(|t| {
            let t = t.trim();
            t.parse::<f64>()
                .map_err(|_| format!("'{t}' is not a number"))
                .and_then(|v| {
                    if v.is_finite() {
                        Ok(v)
                    } else {
                        Err(format!("'{t}' is not finite"))
                    }
                })
        })
        .collect::<Result<Vec<f64>, String>>()
        .map(NumList)
}

/// `--live HOST:PORT` split, the port a number.
pub fn live_addr(addr: &str) -> Result<(String, u16)> {
    addr.rsplit_once(':')
        .and_then(|(h, p)| Some((h.to_owned(), p.parse::<u16>().ok()?)))
        .ok_or_else(|| anyhow::anyhow!("--live {addr}: expected HOST:PORT, e.g. 127.0.0.1:8765"))
}

/// Waits up to `wait_s` seconds for `ready()` (a live client subscribed to every channel;
/// `--live-wait-s`).
pub fn wait_for_client(ready: impl Fn() -> bool, wait_s: f64) {
    let start = std::time::Instant::now();
    while !ready() && start.elapsed().as_secs_f64() < wait_s {
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
}

/// Loads an arm: a preset name (`seaarm2`) or a TOML file (see [`load_arm_with`]).
pub fn load_arm(spec: &str) -> Result<seagrasp_arm::ArmModel> {
    load_arm_with(spec, &seagrasp_arm::urdf::UrdfOptions::default())
}

/// Loads an arm: a preset (`seaarm2`, `eca_arm5e`, `girona500_arm5e`: the ARM 5E on its
/// Girona 500 mount), a URDF file (`.urdf`, read with `urdf` for its chain; what the reader
/// assumed or could not find is printed as warnings) or a DH TOML file.
pub fn load_arm_with(
    spec: &str,
    urdf: &seagrasp_arm::urdf::UrdfOptions,
) -> Result<seagrasp_arm::ArmModel> {
    use seagrasp_arm::ArmModel;
    let urdf_only = urdf.tip.is_some() || urdf.gripper_joint.is_some();
    let preset = matches!(
        spec,
        "seaarm2" | "seaarm-2" | "SeaArm-2" | "eca_arm5e" | "arm5e" | "girona500_arm5e"
    );
    if urdf_only && preset {
        anyhow::bail!("--tip and --gripper-joint apply to URDF arms only, not the preset '{spec}'");
    }
    match spec {
        "seaarm2" | "seaarm-2" | "SeaArm-2" => Ok(ArmModel::seaarm2()),
        "eca_arm5e" | "arm5e" => Ok(ArmModel::eca_arm5e()),
        "girona500_arm5e" => {
            let uvms = seagrasp_arm::floating::UvmsModel::girona500_arm5e();
            Ok(uvms.arm.mounted("girona500", uvms.mount))
        }
        path => {
            let p = std::path::Path::new(path);
            if !p.exists() {
                anyhow::bail!(
                    "unknown arm '{path}': use a preset (seaarm2, eca_arm5e, girona500_arm5e), a URDF or a TOML file path"
                );
            }
            let is_urdf = p
                .extension()
                .is_some_and(|e| e.eq_ignore_ascii_case("urdf") || e.eq_ignore_ascii_case("xml"));
            if is_urdf {
                let arm = ArmModel::from_urdf_file(p, urdf)?;
                for w in &arm.warnings {
                    eprintln!("warning: {path}: {w}");
                }
                Ok(arm.model)
            } else {
                if urdf.tip.is_some() || urdf.gripper_joint.is_some() {
                    anyhow::bail!(
                        "--tip and --gripper-joint apply to URDF arms only, not '{path}'"
                    );
                }
                Ok(ArmModel::from_toml_file(p)?)
            }
        }
    }
}

/// Whether `e` is one of seagrasp's library errors: their messages already name their cause
/// (which they also chain as `source()` for callers to inspect), so the CLI prints no further.
fn names_its_cause(e: &(dyn std::error::Error + 'static)) -> bool {
    e.is::<seagrasp_arm::ArmError>()
        || e.is::<seagrasp_geometry::GeometryError>()
        || e.is::<seagrasp_hal::HalError>()
        || e.is::<seagrasp_sim::SimError>()
        || e.is::<seagrasp_vision::VisionError>()
        || e.is::<seagrasp_ranging::RangingError>()
        || e.is::<seagrasp_scanner::ScannerError>()
        || e.is::<seagrasp_calib::CalibError>()
        || e.is::<seagrasp_map::MapError>()
        || e.is::<seagrasp_plan::PlanError>()
        || e.is::<seagrasp_mission::MissionError>()
        || e.is::<seagrasp_record::RecordError>()
}

/// The error and its causes, `: `-separated as anyhow's `{:#}` writes them, down to the first
/// seagrasp library error (whose message names its own cause); a cause whose text the message
/// before it already contains is left out.
fn error_chain(e: &anyhow::Error) -> String {
    let mut text = String::new();
    for cause in e.chain() {
        let c = cause.to_string();
        if text.is_empty() {
            text = c;
        } else if !text.contains(&c) {
            text.push_str(": ");
            text.push_str(&c);
        }
        if names_its_cause(cause) {
            break;
        }
    }
    text
}
