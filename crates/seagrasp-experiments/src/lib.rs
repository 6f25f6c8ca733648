//! # seagrasp-experiments
//!
//! Everything that wires the simulator (`seagrasp-sim`) to seagrasp's algorithms and scores the
//! result against the simulator's ground truth (the papers' motion capture). The algorithms never
//! see that truth; only the scoring here does. The CLI's `experiment`, `scan`, `bench` and
//! `sim calibration-data` commands call this crate; the end-to-end tests and the whole-pipeline
//! benchmarks live here.
//!
//! * [`case_study`]: paper 1's case studies 1 (distance) and 2 (grasp) with the referee.
//! * [`dataset`]: the YOLO data-set exporter (`seagrasp sim dataset`): seeded views the grasp
//!   mission would see, boxes from each object's visible pixels, Ultralytics' layout.
//! * [`scan`]: whole simulated laser scans — the simulator renders each mirror step's stripe
//!   frame, `seagrasp-scanner` measures it (peaks, camera rays, triangulation).
//! * [`prism`]: paper 2's §5.1 accuracy test (the prism's 200 mm edge and 64° angle from
//!   automatic plane fits).
//! * [`calibration`] and [`scanner_calibration`]: the simulated calibration data sets of paper 2
//!   §4 (chessboard views, the wrist marker over arm poses, the scanner's in-air and underwater
//!   boards and stripes), with their truth; [`calibration_data`] writes them to disk in the
//!   layout `seagrasp-calib`'s `io` reads (as real data would be).
//! * [`detection`]: seeded camera views of a fish or a skeleton in the simulated pool with their
//!   ground-truth boxes, to score the detector and the tracker (`tests/detector.rs`,
//!   `tests/tracking.rs`, `examples/evaluate_detector.rs`).
//! * [`prism_experiment`]: the driver of the prism test (poses, design or calibrated model);
//!   [`scanner_studies`]: the peak-estimator study and the frame-rate table;
//!   [`scan_pipeline`]: the whole `seagrasp scan` pipeline (scene, cones, scan, comparison).
//! * [`bench`]: the bench harnesses (grasp trials in CPU time, map insertion vs OctoMap,
//!   RRT-Connect vs OMPL + FCL).
//! * [`waypoints_summary`]: the summary of a way-point run.
//! * [`trial_log`]: one JSON line per finished trial, `--resume`, `--shard K/N` and the merge
//!   of shards, for the experiments with independent trials (case studies, amphora).
//! * [`waypoints`]: paper 2's §5.2 way-point experiment (8-DoF gantry + arm among unknown
//!   obstacles, the laser scanner on a pan-tilt head or a ray-casting depth sensor as scan
//!   sources); [`problems`]: the planning problems shared with the OMPL + FCL peer.

#![warn(missing_docs)]

/// `ArmDriver` and `GripperDriver` for a wrapper `$t<'_>` of a simulated world (its field
/// `world`) that passes both straight through: the refereeing and recording platforms.
macro_rules! delegate_arm_and_gripper {
    ($t:ident) => {
        impl seagrasp_hal::ArmDriver for $t<'_> {
            fn dof(&self) -> usize {
                self.world.dof()
            }
            fn read_joints(&mut self) -> Result<seagrasp_hal::JointState, seagrasp_hal::HalError> {
                self.world.read_joints()
            }
            fn command_velocities(
                &mut self,
                qdot_rad_s: &[f64],
            ) -> Result<(), seagrasp_hal::HalError> {
                self.world.command_velocities(qdot_rad_s)
            }
        }

        impl seagrasp_hal::GripperDriver for $t<'_> {
            fn set_pwm(&mut self, duty: f64) -> Result<(), seagrasp_hal::HalError> {
                self.world.set_pwm(duty)
            }
            fn read_gripper(
                &mut self,
            ) -> Result<seagrasp_hal::GripperState, seagrasp_hal::HalError> {
                self.world.read_gripper()
            }
        }
    };
}

pub mod amphora;
pub mod bench;
pub mod calibration;
pub mod calibration_data;
pub mod case_study;
pub mod dataset;
pub mod detection;
pub mod faults;
pub mod fuzz;
pub mod prism;
pub mod prism_experiment;
pub mod problems;
pub mod scan;
pub mod scan_pipeline;
pub mod scanner_calibration;
pub mod scanner_studies;
pub mod tracking;
pub mod trial_log;
pub mod waypoints;
pub mod waypoints_summary;

/// Errors of the experiments: what could not be set up, with its cause.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ExperimentError {
    /// An experiment parameter out of its range.
    #[error("{field} = {value}: {reason}")]
    InvalidArgument {
        /// The parameter.
        field: &'static str,
        /// The value given.
        value: String,
        /// Why it is invalid.
        reason: String,
    },
    /// The simulated world could not be built.
    #[error("simulator")]
    Sim(#[from] seagrasp_sim::SimError),
    /// An estimator could not be built.
    #[error("ranging")]
    Ranging(#[from] seagrasp_ranging::RangingError),
    /// The detector could not be built.
    #[error("detector")]
    Vision(#[from] seagrasp_vision::VisionError),
    /// The mission (or its perception) could not be built.
    #[error("mission")]
    Mission(#[from] seagrasp_mission::MissionError),
    /// A scanner model or cone fit failed.
    #[error("scanner")]
    Scanner(#[from] seagrasp_scanner::ScannerError),
    /// The scanner calibration failed.
    #[error("scanner calibration")]
    Calib(#[from] seagrasp_calib::CalibError),
    /// An occupancy map could not be built, read or written.
    #[error("occupancy map")]
    Map(#[from] seagrasp_map::MapError),
    /// A planning problem could not be built or solved.
    #[error("planning")]
    Plan(#[from] seagrasp_plan::PlanError),
    /// An arm model failed (a frame name, the inertia, the kinematics).
    #[error("arm")]
    Arm(#[from] seagrasp_arm::ArmError),
    /// A point-cloud step failed (model sampling).
    #[error("point cloud")]
    Cloud(#[from] seagrasp_cloud::CloudError),
    /// A file or program could not be used.
    #[error("{what} {}", path.display())]
    Io {
        /// What was being done (`writing`, `creating`, `running`).
        what: &'static str,
        /// The file, folder or program.
        path: std::path::PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// A trial log could not be read, written, merged or resumed, or a shard is invalid.
    #[error(transparent)]
    TrialLog(#[from] trial_log::TrialLogError),
    /// A peer program (OctoMap, OMPL) failed or printed something unexpected.
    #[error("the peer {}: {message}", program.display())]
    Peer {
        /// The program.
        program: std::path::PathBuf,
        /// What went wrong.
        message: String,
    },
}
