//! The laser scanner of paper 2 on a pan-tilt head as a [`ScanSource`]: every scan renders the
//! stripe frames of a few mirror steps with the simulator (`seagrasp_sim::laser_scan`: the
//! scanner model of `seagrasp-scanner`, occlusion, backscatter, speckle, shot and read noise,
//! 8-bit frames), measures each frame as a whole simulated scan does ([`crate::scan`], on
//! `seagrasp_scanner::measure_frame`: line extraction with `seagrasp_scanner::peaks`, the
//! refracted camera rays, triangulation on the elliptic cones fitted once by `ConeTable::fit`,
//! method (b) of paper 2 §3.1/§4.1.5) and moves the cloud from the scanner's optical frame
//! `{C}` into the world with the head's pose. Nothing of the scene reaches the map except
//! through the rendered pixels.
//!
//! Why it lives here: the adapter needs the simulator (`seagrasp-sim`), the scanner's
//! algorithms (`seagrasp-scanner`) and the planner's [`ScanSource`] trait (`seagrasp-plan`), and
//! only `seagrasp-experiments` may depend on all three. `seagrasp-plan` depends on neither the
//! simulator nor the scanner: its core (`space`, `validity`, `collision`, `rrt_connect`,
//! `execute`) sees scans only through [`ScanSource`].

use std::time::Instant;

use nalgebra::{Point3, Translation3, UnitQuaternion, Vector3};
use seagrasp_geometry::{CameraModel, PinholeIntrinsics, Pose};
use seagrasp_scanner::cone::ConeFitConfig;
use seagrasp_scanner::peaks::ExtractConfig;
use seagrasp_scanner::{ConeTable, Scanner, ScannerModel, StepRange, Triangulation};
use seagrasp_sim::laser_scan::{ScanSimulator, StripeConfig};
use seagrasp_sim::Scene;

use seagrasp_plan::execute::{Scan, ScanSource};
use seagrasp_plan::robot::PlanningRobot;
use seagrasp_plan::PlanError;

/// A pan-tilt head: pan about the vertical axis of its base, then tilt away from straight down.
///
/// `world_from_camera = world_from_arm(q) · arm_from_pan · Rz(pan) · Ry(tilt) · Rx(π)`: at zero
/// pan and tilt the scanner's `{C}` looks straight down (`z_C = −z`), its baseline `x_C` along
/// the pan frame's `x`; a positive tilt turns the line of sight towards `+x` of the (panned)
/// frame. Pan and tilt follow sinusoids of time:
/// `pan = A_p sin(2π t / T_p)`, `tilt = tilt_mean + A_t sin(2π t / T_t)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PanTiltHead {
    /// Pose of the pan frame (its `z` axis is the pan axis, pointing up) in the arm's base
    /// frame (DH frame 0).
    pub arm_from_pan: Pose,
    /// Pan amplitude `A_p`, radians.
    pub pan_amplitude_rad: f64,
    /// Pan period `T_p`, seconds.
    pub pan_period_s: f64,
    /// Mean tilt from straight down, radians.
    pub tilt_mean_rad: f64,
    /// Tilt amplitude `A_t`, radians.
    pub tilt_amplitude_rad: f64,
    /// Tilt period `T_t`, seconds.
    pub tilt_period_s: f64,
}

impl PanTiltHead {
    /// Pan and tilt angles at time `t_s`, radians.
    pub fn angles(&self, t_s: f64) -> (f64, f64) {
        let wave = |a: f64, period: f64| {
            if a != 0.0 && period > 0.0 {
                a * (std::f64::consts::TAU * t_s / period).sin()
            } else {
                0.0
            }
        };
        (
            wave(self.pan_amplitude_rad, self.pan_period_s),
            self.tilt_mean_rad + wave(self.tilt_amplitude_rad, self.tilt_period_s),
        )
    }

    /// Pose of the scanner's optical frame `{C}` in the arm's base frame at time `t_s`.
    pub fn arm_from_camera(&self, t_s: f64) -> Pose {
        let (pan, tilt) = self.angles(t_s);
        let rot = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), pan)
            * UnitQuaternion::from_axis_angle(&Vector3::y_axis(), tilt)
            * UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI);
        self.arm_from_pan * Pose::from_parts(Translation3::identity(), rot)
    }

    fn validate(&self) -> Result<(), PlanError> {
        for (field, v) in [
            ("pan_amplitude_rad", self.pan_amplitude_rad),
            ("pan_period_s", self.pan_period_s),
            ("tilt_mean_rad", self.tilt_mean_rad),
            ("tilt_amplitude_rad", self.tilt_amplitude_rad),
            ("tilt_period_s", self.tilt_period_s),
        ] {
            if !v.is_finite() {
                return Err(PlanError::Param {
                    field: format!("head.{field}"),
                    value: v,
                    reason: "must be finite",
                });
            }
        }
        for (field, v) in [
            ("pan_period_s", self.pan_period_s),
            ("tilt_period_s", self.tilt_period_s),
        ] {
            if v <= 0.0 {
                return Err(PlanError::Param {
                    field: format!("head.{field}"),
                    value: v,
                    reason: "must be positive",
                });
            }
        }
        Ok(())
    }
}

/// Settings of the simulated laser scanner.
#[derive(Debug, Clone)]
pub struct LaserScannerConfig {
    /// The scanner (optics, camera, mirror).
    pub model: ScannerModel,
    /// The mirror steps of one scan.
    pub steps: StepRange,
    /// Image formation (stripe, backscatter, noise).
    pub stripe: StripeConfig,
    /// Line extraction.
    pub extract: ExtractConfig,
    /// Points nearer than this to the camera are dropped, metres: the scanner works from
    /// 0.5 m on (paper 2, §3.1); nearer, the backscatter glow where the beam leaves the port
    /// can pass for a stripe.
    pub min_range_m: f64,
    /// Largest range handed to the map (free space is cleared up to it), metres.
    pub max_range_m: f64,
    /// Seed of the image noise (each scan draws its own from it).
    pub seed: u64,
}

impl LaserScannerConfig {
    /// The reference scanner (`ScannerModel::default`) with its camera scaled down by
    /// `downscale` (same field of view and distortion, `1280/downscale × 1024/downscale`
    /// pixels) and `lines` mirror steps evenly over its ±1125-step (±9° mechanical) range;
    /// noise on (`StripeConfig::default`), default peak extraction, points from 0.4 m on.
    pub fn reduced(
        downscale: u32,
        lines: u32,
        max_range_m: f64,
        seed: u64,
    ) -> Result<Self, PlanError> {
        if !(1..=16).contains(&downscale) {
            return Err(PlanError::Param {
                field: "downscale".into(),
                value: f64::from(downscale),
                reason: "must be in 1..=16",
            });
        }
        let mut model = ScannerModel::default();
        let k = model.camera.intrinsics;
        let s = f64::from(downscale);
        let (w, h) = (k.width_px / downscale, k.height_px / downscale);
        model.camera = CameraModel {
            intrinsics: PinholeIntrinsics {
                width_px: w,
                height_px: h,
                fx_px: k.fx_px / s,
                fy_px: k.fy_px / s,
                // Pixel centres at integers: the image centre of a w-pixel row is (w − 1) / 2.
                cx_px: (k.cx_px + 0.5) / s - 0.5,
                cy_px: (k.cy_px + 0.5) / s - 0.5,
            },
            distortion: model.camera.distortion,
        };
        let steps = StepRange::centred(1125, lines).map_err(|e| PlanError::Scan {
            reason: e.to_string(),
        })?;
        Ok(Self {
            model,
            steps,
            stripe: StripeConfig::default(),
            extract: ExtractConfig::default(),
            min_range_m: 0.4,
            max_range_m,
            seed,
        })
    }
}

/// Running totals of a [`LaserScanSource`].
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct LaserScanStats {
    /// Scans taken.
    pub scans: usize,
    /// Frames rendered (one per mirror step).
    pub frames: usize,
    /// Points triangulated over all scans.
    pub points: usize,
    /// Peaks that could not be triangulated.
    pub failed: usize,
    /// Wall time of rendering, extraction and triangulation over all scans, seconds.
    pub wall_s: f64,
}

/// The laser scanner on a pan-tilt head on the gantry, scanning a simulated scene (module docs).
#[derive(Debug, Clone)]
pub struct LaserScanSource {
    sim: ScanSimulator,
    cones: Triangulation,
    steps: StepRange,
    extract: ExtractConfig,
    min_range_m: f64,
    max_range_m: f64,
    seed: u64,
    /// The pan-tilt head carrying the scanner.
    pub head: PanTiltHead,
    stats: LaserScanStats,
}

impl LaserScanSource {
    /// The scanner of `config` on `head`, in `scene`. Fits one elliptic cone per mirror step
    /// (the calibration of §4.1.5, done once here). Errors: an invalid scanner model, stripe
    /// configuration, head or range, or a cone that cannot be fitted.
    pub fn new(
        scene: &Scene,
        head: PanTiltHead,
        config: LaserScannerConfig,
    ) -> Result<Self, PlanError> {
        head.validate()?;
        if !(config.max_range_m.is_finite() && config.max_range_m > 0.0) {
            return Err(PlanError::Param {
                field: "max_range_m".into(),
                value: config.max_range_m,
                reason: "must be positive and finite",
            });
        }
        if !(config.min_range_m >= 0.0 && config.min_range_m < config.max_range_m) {
            return Err(PlanError::Param {
                field: "min_range_m".into(),
                value: config.min_range_m,
                reason: "must be in [0, max_range_m)",
            });
        }
        let scan_err = |e: &dyn std::fmt::Display| PlanError::Scan {
            reason: e.to_string(),
        };
        let scanner = Scanner::new(config.model).map_err(|e| scan_err(&e))?;
        let cones = Triangulation::Cones(
            ConeTable::fit(&scanner, &config.steps, &ConeFitConfig::default())
                .map_err(|e| scan_err(&e))?,
        );
        let sim = ScanSimulator::new(scanner, scene, Pose::identity(), config.stripe, config.seed)
            .map_err(|e| scan_err(&e))?;
        Ok(Self {
            sim,
            cones,
            steps: config.steps,
            extract: config.extract,
            min_range_m: config.min_range_m,
            max_range_m: config.max_range_m,
            seed: config.seed,
            head,
            stats: LaserScanStats::default(),
        })
    }

    /// Pose of the scanner's optical frame `{C}` in the world for robot state `q` at `t_s`.
    pub fn world_from_camera(&self, robot: &PlanningRobot, q: &[f64], t_s: f64) -> Pose {
        robot.world_from_arm(q) * self.head.arm_from_camera(t_s)
    }

    /// The totals so far.
    pub fn stats(&self) -> LaserScanStats {
        self.stats
    }

    /// The mirror steps of one scan.
    pub fn steps(&self) -> &StepRange {
        &self.steps
    }

    /// The scanner.
    pub fn scanner(&self) -> &Scanner {
        self.sim.scanner()
    }
}

impl ScanSource for LaserScanSource {
    fn scan(&mut self, robot: &PlanningRobot, q: &[f64], t_s: f64) -> Result<Scan, PlanError> {
        seagrasp_plan::check_state("q", q, robot.dof())?;
        let t0 = Instant::now();
        let pose = self.world_from_camera(robot, q, t_s);
        self.sim.set_world_from_camera(pose);
        self.sim.set_seed(
            self.seed
                .wrapping_add((self.stats.scans as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15)),
        );
        let scan = crate::scan::scan(
            &self.sim,
            &self.steps,
            &self.extract,
            &self.cones,
            &|_, _| {},
        );
        let origin = Point3::from(pose.translation.vector);
        let points: Vec<Point3<f64>> = scan
            .cloud
            .points
            .iter()
            .map(|p| pose * Point3::from(p.xyz))
            .filter(|p| (p - origin).norm() >= self.min_range_m)
            .collect();
        self.stats.scans += 1;
        self.stats.frames += scan.frames;
        self.stats.points += points.len();
        self.stats.failed += scan.failed;
        self.stats.wall_s += t0.elapsed().as_secs_f64();
        Ok(Scan {
            points,
            origin,
            max_range_m: Some(self.max_range_m),
        })
    }
}
