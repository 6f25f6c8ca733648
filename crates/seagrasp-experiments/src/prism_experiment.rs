//! The driver of paper 2's §5.1 prism test (`seagrasp experiment prism`): every pose scanned and
//! measured ([`crate::prism::run_prism_pose_measured`]), with the design model, or — with
//! [`PrismConfig::calibrated`] — with a model calibrated first (§4.1) on simulated data of the
//! scanner "as built", optionally compared with the uncalibrated design model on the same frames.

use crate::calibration::BoardView;
use crate::prism::{prism_setup, run_prism_pose_measured, PrismPoseResult};
use crate::scan::{scan_measured, Scan};
use crate::scan_pipeline::{fit_cones, TriangulationKind};
use crate::scanner_calibration::{
    as_built, scanner_calibration_data, LaserTargetView, ScannerCalibrationData, ScannerDataConfig,
};
use crate::ExperimentError;
use image::GrayImage;
use seagrasp_calib::scanner::{
    calibrate_scanner, detect_board_views, laser_view, LaserView, ScannerCalibOptions, ScannerData,
    StepReport,
};
use seagrasp_calib::{BoardSpec, DetectorConfig};
use seagrasp_scanner::peaks::ExtractConfig;
use seagrasp_scanner::{Scanner, StepRange, Triangulation};
use seagrasp_sim::laser_scan::{ScanSimulator, StripeConfig};
use serde::Serialize;
use std::time::Instant;

/// Chessboard views per camera set of the `--calibrated` data set.
pub const CALIBRATION_VIEWS: usize = 12;
/// Target poses per laser set of the `--calibrated` data set.
pub const CALIBRATION_POSES: usize = 6;
/// Galvanometer steps per target pose of the `--calibrated` data set.
pub const CALIBRATION_STEPS: usize = 9;

/// The paper's result (paper 2, §5.1): edge error 0.53 ± 0.27 mm.
pub const PAPER_EDGE_ERROR_MM: MeanSd = MeanSd {
    mean: 0.53,
    sd: 0.27,
};
/// The paper's result (paper 2, §5.1): angle error 0.072 ± 0.015°.
pub const PAPER_ANGLE_ERROR_DEG: MeanSd = MeanSd {
    mean: 0.072,
    sd: 0.015,
};

/// What [`run_prism_experiment`] does.
#[derive(Debug, Clone)]
pub struct PrismConfig {
    /// The design scanner model (renders and measures, unless `calibrated`).
    pub design: Scanner,
    /// Prism poses (1..=100).
    pub poses: usize,
    /// Lines per scan, centred on the sweep.
    pub steps: StepRange,
    /// Triangulation.
    pub method: TriangulationKind,
    /// Stripe rendering (noise).
    pub stripe: StripeConfig,
    /// Line extraction.
    pub extract: ExtractConfig,
    /// Seed of the poses, the noise and the as-built scanner.
    pub seed: u64,
    /// Calibrate first on simulated data of the as-built scanner ([`calibrate_as_built`]); the
    /// prism is rendered with the as-built scanner and measured with the calibrated model.
    pub calibrated: bool,
    /// Also measure every pose with the uncalibrated design model (with `calibrated`).
    pub compare_design: bool,
}

/// What [`run_prism_experiment`] is doing, for progress displays.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PrismProgress {
    /// Rendering the calibration data (with [`PrismConfig::calibrated`]).
    RenderingCalibrationData,
    /// Detecting the boards and stripes and calibrating.
    Calibrating,
    /// The calibration is done.
    Calibrated,
    /// Measuring `poses` poses, with the design model if `design`.
    PosesStarted {
        /// Poses to measure.
        poses: usize,
        /// True for the comparison with the uncalibrated design model.
        design: bool,
    },
    /// One pose measured.
    PoseDone,
    /// All poses of this pass measured.
    PosesDone,
}

/// Mean and sample standard deviation.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct MeanSd {
    /// Mean.
    pub mean: f64,
    /// Sample standard deviation (n − 1).
    pub sd: f64,
}

impl MeanSd {
    /// Of `v` (0 ± 0 for an empty slice).
    pub fn of(v: &[f64]) -> Self {
        let n = v.len().max(1) as f64;
        let m = v.iter().sum::<f64>() / n;
        let var = v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0).max(1.0);
        Self {
            mean: m,
            sd: var.sqrt(),
        }
    }
}

/// Edge and angle errors over poses.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PrismSummary {
    /// |edge − 200 mm| over the poses, millimetres.
    pub edge_error_mm: MeanSd,
    /// |angle − 64°| over the poses, degrees.
    pub angle_error_deg: MeanSd,
}

impl PrismSummary {
    /// Of the per-pose results.
    pub fn of(results: &[PrismPoseResult]) -> Self {
        let edge: Vec<f64> = results.iter().map(|r| r.edge_error_m * 1e3).collect();
        let angle: Vec<f64> = results
            .iter()
            .map(|r| r.angle_error_rad.to_degrees())
            .collect();
        Self {
            edge_error_mm: MeanSd::of(&edge),
            angle_error_deg: MeanSd::of(&angle),
        }
    }
}

/// The calibration of [`calibrate_as_built`].
#[derive(Debug, Clone)]
pub struct AsBuiltCalibration {
    /// The as-built scanner (the truth: renders the data and the prism).
    pub truth: Scanner,
    /// The calibrated scanner (measures).
    pub calibrated: Scanner,
    /// Its cones.
    pub cones: seagrasp_scanner::ConeTable,
    /// The seed of the as-built errors and the data.
    pub as_built_seed: u64,
    /// In-air chessboard views used.
    pub air_camera_views: usize,
    /// Underwater chessboard views used.
    pub water_camera_views: usize,
    /// In-air laser target poses used.
    pub air_laser_poses: usize,
    /// Underwater laser target poses used.
    pub water_laser_poses: usize,
    /// Galvanometer steps per target pose.
    pub steps_per_pose: usize,
    /// Images rejected by the detection, `(name, reason)`.
    pub images_rejected: Vec<(String, String)>,
    /// The calibration steps' reports (§4.1.1–4.1.5), scored against the truth.
    pub steps: Vec<StepReport>,
    /// Wall time of rendering the data, seconds.
    pub render_s: f64,
    /// Wall time of detection and calibration, seconds.
    pub detect_and_calibrate_s: f64,
}

/// The data-set configuration of the `--calibrated` prism test: [`CALIBRATION_VIEWS`] views and
/// [`CALIBRATION_POSES`] poses per set, [`CALIBRATION_STEPS`] steps evenly from −1000 to 1000.
pub fn calibration_data_config() -> ScannerDataConfig {
    let n = CALIBRATION_STEPS;
    let steps = (0..n)
        .map(|k| -1000 + (2000 * k / (n - 1)) as i32)
        .collect();
    ScannerDataConfig {
        air_camera_views: CALIBRATION_VIEWS,
        air_laser_poses: CALIBRATION_POSES,
        water_camera_views: CALIBRATION_VIEWS,
        water_laser_poses: CALIBRATION_POSES,
        steps,
        ..ScannerDataConfig::default()
    }
}

fn to_laser_views(
    views: &[LaserTargetView],
    board: &BoardSpec,
    rejected: &mut Vec<(String, String)>,
) -> Vec<LaserView> {
    let mut out = Vec::new();
    for v in views {
        let frames: Vec<(String, i32, &GrayImage)> = v
            .frames
            .iter()
            .map(|(s, img)| (format!("step_{s:+05}.png"), *s, img))
            .collect();
        match laser_view(
            &v.name,
            &v.board_image,
            &frames,
            board,
            &DetectorConfig::default(),
            &ExtractConfig::default(),
        ) {
            Ok(l) => out.push(l),
            Err(e) => rejected.push(e),
        }
    }
    out
}

/// The calibration input from simulated data held in memory: boards detected, stripes
/// extracted, exactly as from files; with the images rejected, `(name, reason)`.
pub fn scanner_data_from_sim(d: &ScannerCalibrationData) -> (ScannerData, Vec<(String, String)>) {
    let board = BoardSpec {
        cols: d.board.cols,
        rows: d.board.rows,
        square_m: d.board.square_m,
    };
    let imgs = |v: &[BoardView]| -> Vec<(String, GrayImage)> {
        v.iter()
            .map(|b| (b.name.clone(), b.image.clone()))
            .collect()
    };
    let det = DetectorConfig::default();
    let (air_camera, mut rejected) = detect_board_views(&imgs(&d.air_camera), &board, &det);
    let (water_camera, r2) = detect_board_views(&imgs(&d.water_camera), &board, &det);
    rejected.extend(r2);
    let air_laser = to_laser_views(&d.air_laser, &board, &mut rejected);
    let water_laser = to_laser_views(&d.water_laser, &board, &mut rejected);
    let k = d.truth.camera.intrinsics;
    (
        ScannerData {
            board,
            width_px: k.width_px,
            height_px: k.height_px,
            air_camera,
            air_laser,
            water_camera,
            water_laser,
        },
        rejected,
    )
}

/// Paper 2 §4.1 on simulated data: the scanner "as built" (`design` with manufacturing errors
/// seeded by `seed`), its calibration data rendered ([`calibration_data_config`], noise on),
/// detected and calibrated (the four steps and the cones of `steps`).
///
/// # Errors
/// [`ExperimentError::Sim`] if the data cannot be rendered, [`ExperimentError::Calib`] if the
/// calibration fails, [`ExperimentError::Scanner`] for an invalid model.
pub fn calibrate_as_built(
    design: &Scanner,
    steps: &StepRange,
    seed: u64,
    mut progress: impl FnMut(PrismProgress),
) -> Result<AsBuiltCalibration, ExperimentError> {
    let design = design.model();
    let t0 = Instant::now();
    let truth = as_built(design, seed);
    progress(PrismProgress::RenderingCalibrationData);
    let d = scanner_calibration_data(&truth, &calibration_data_config(), seed)?;
    let render_s = t0.elapsed().as_secs_f64();
    progress(PrismProgress::Calibrating);
    let (data, rejected) = scanner_data_from_sim(&d);
    let options = ScannerCalibOptions {
        cone_steps: *steps,
        ..ScannerCalibOptions::default()
    };
    let cal = calibrate_scanner(&data, design, &options, Some(&truth))?;
    progress(PrismProgress::Calibrated);
    Ok(AsBuiltCalibration {
        detect_and_calibrate_s: t0.elapsed().as_secs_f64() - render_s,
        truth: Scanner::new(truth)?,
        calibrated: Scanner::new(cal.model)?,
        cones: cal.cones,
        as_built_seed: seed,
        air_camera_views: data.air_camera.len(),
        water_camera_views: data.water_camera.len(),
        air_laser_poses: data.air_laser.len(),
        water_laser_poses: data.water_laser.len(),
        steps_per_pose: CALIBRATION_STEPS,
        images_rejected: rejected,
        steps: cal.steps,
        render_s,
    })
}

/// The result of [`run_prism_experiment`].
#[derive(Debug, Clone)]
pub struct PrismExperiment {
    /// Every pose's result.
    pub per_pose: Vec<PrismPoseResult>,
    /// Their summary.
    pub summary: PrismSummary,
    /// The calibration, with [`PrismConfig::calibrated`].
    pub calibration: Option<AsBuiltCalibration>,
    /// The same frames measured with the design model, with [`PrismConfig::compare_design`].
    pub design_model: Option<Vec<PrismPoseResult>>,
    /// The scanner that rendered the frames.
    pub truth: Scanner,
    /// The scanner that measured them.
    pub measure: Scanner,
    /// The triangulation that measured them.
    pub method: Triangulation,
}

impl PrismExperiment {
    /// Scans pose 0 as the experiment did (rendered with [`Self::truth`], measured with
    /// [`Self::measure`] and [`Self::method`]), noise seeded by `config.seed`.
    ///
    /// # Errors
    /// [`ExperimentError::Sim`] if the simulator cannot be built.
    pub fn pose0_scan(&self, config: &PrismConfig) -> Result<Scan, ExperimentError> {
        let setup = prism_setup(0, config.seed);
        let sim = ScanSimulator::new(
            self.truth.clone(),
            &setup.scene,
            setup.world_from_camera,
            config.stripe,
            config.seed,
        )?;
        Ok(scan_measured(
            &sim,
            &config.steps,
            &config.extract,
            &self.method,
            &self.measure,
            &|_, _| {},
        ))
    }
}

fn measure_poses(
    config: &PrismConfig,
    truth: &Scanner,
    measure: &Scanner,
    method: &Triangulation,
    design: bool,
    progress: &mut impl FnMut(PrismProgress),
) -> Result<Vec<PrismPoseResult>, ExperimentError> {
    progress(PrismProgress::PosesStarted {
        poses: config.poses,
        design,
    });
    let mut out = Vec::with_capacity(config.poses);
    for k in 0..config.poses {
        out.push(run_prism_pose_measured(
            truth,
            measure,
            k,
            config.seed,
            &config.steps,
            &config.stripe,
            &config.extract,
            method,
        )?);
        progress(PrismProgress::PoseDone);
    }
    progress(PrismProgress::PosesDone);
    Ok(out)
}

/// Runs the prism test of `config`, reporting what it does to `progress`.
///
/// # Errors
/// [`ExperimentError::InvalidArgument`] for poses outside 1..=100; as [`calibrate_as_built`],
/// [`fit_cones`] and [`run_prism_pose_measured`].
pub fn run_prism_experiment(
    config: &PrismConfig,
    mut progress: impl FnMut(PrismProgress),
) -> Result<PrismExperiment, ExperimentError> {
    if config.poses == 0 || config.poses > 100 {
        return Err(ExperimentError::InvalidArgument {
            field: "poses",
            value: config.poses.to_string(),
            reason: "must be in 1..=100".into(),
        });
    }
    let (truth, measure, method, calibration) = if config.calibrated {
        let cal = calibrate_as_built(&config.design, &config.steps, config.seed, &mut progress)?;
        let method = config.method.with_cones(cal.cones.clone());
        (cal.truth.clone(), cal.calibrated.clone(), method, Some(cal))
    } else {
        let method = match config.method {
            TriangulationKind::Cone => {
                Triangulation::Cones(fit_cones(&config.design, &config.steps)?)
            }
            TriangulationKind::RayRay => Triangulation::RayRay,
        };
        (config.design.clone(), config.design.clone(), method, None)
    };
    let per_pose = measure_poses(config, &truth, &measure, &method, false, &mut progress)?;
    let design_model = if config.compare_design {
        let design = &config.design;
        let method = match config.method {
            TriangulationKind::Cone => Triangulation::Cones(fit_cones(design, &config.steps)?),
            TriangulationKind::RayRay => Triangulation::RayRay,
        };
        Some(measure_poses(
            config,
            &truth,
            design,
            &method,
            true,
            &mut progress,
        )?)
    } else {
        None
    };
    Ok(PrismExperiment {
        summary: PrismSummary::of(&per_pose),
        per_pose,
        calibration,
        design_model,
        truth,
        measure,
        method,
    })
}
