//! The whole `seagrasp scan` pipeline: the scene and the camera pose set up, the simulator
//! built, the cones of every mirror step fitted ([`ConeTable::fit`]), every frame rendered,
//! extracted and triangulated ([`crate::scan::scan`]), and cone triangulation compared with
//! ray–ray triangulation on the cloud's detections.

use crate::prism::prism_setup;
use crate::ExperimentError;
use nalgebra::{Point3, Vector3};
use seagrasp_geometry::Pose;
use seagrasp_scanner::cone::ConeFitConfig;
use seagrasp_scanner::peaks::ExtractConfig;
use seagrasp_scanner::timing::{FrameRateModel, ScanTiming};
use seagrasp_scanner::triangulate::triangulate_ray_ray;
use seagrasp_scanner::{ConeTable, PointCloud, Scanner, StepRange, Triangulation};
use seagrasp_sim::laser_scan::{look_at, ScanSimulator, StripeConfig};
use seagrasp_sim::Scene;
use serde::Serialize;
use std::time::Instant;

/// The scene name that selects paper 2's §5.1 prism (pose 0) in [`scan_view`].
pub const PRISM_SCENE: &str = "prism";

/// Default camera position of [`scan_view`] for non-prism scenes, world metres.
pub const DEFAULT_EYE: [f64; 3] = [0.35, 0.0, 0.65];

/// Default point looked at by [`scan_view`] for non-prism scenes, world metres.
pub const DEFAULT_TARGET: [f64; 3] = [0.35, 0.0, 0.0];

/// How a scan triangulates its detections.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum TriangulationKind {
    /// Elliptic cone per mirror step, closed-form intersection (paper 2, §4.1.5).
    Cone,
    /// Ray–ray distance minimised over the laser angle α (paper 2, §3.1).
    RayRay,
}

impl TriangulationKind {
    /// The triangulation of this kind, with `cones` for [`TriangulationKind::Cone`].
    pub fn with_cones(self, cones: ConeTable) -> Triangulation {
        match self {
            Self::Cone => Triangulation::Cones(cones),
            Self::RayRay => Triangulation::RayRay,
        }
    }
}

/// Fits the cones of every step of `steps` with the default configuration, in parallel.
///
/// # Errors
/// [`ExperimentError::Scanner`] for a step that cannot be fitted.
pub fn fit_cones(scanner: &Scanner, steps: &StepRange) -> Result<ConeTable, ExperimentError> {
    Ok(ConeTable::fit(scanner, steps, &ConeFitConfig::default())?)
}

/// The scene and the camera pose of a scan: for [`PRISM_SCENE`], the prism's pose 0 (seeded;
/// `eye` and `target` are ignored); otherwise the built-in scene or TOML file `scene`, the
/// camera at `eye` (default [`DEFAULT_EYE`]) looking at `target` (default [`DEFAULT_TARGET`]).
///
/// # Errors
/// [`ExperimentError::Sim`] if the scene cannot be loaded; [`ExperimentError::InvalidArgument`]
/// if `eye` and `target` coincide.
pub fn scan_view(
    scene: &str,
    eye: Option<Point3<f64>>,
    target: Option<Point3<f64>>,
    seed: u64,
) -> Result<(Scene, Pose), ExperimentError> {
    if scene == PRISM_SCENE {
        let s = prism_setup(0, seed);
        return Ok((s.scene, s.world_from_camera));
    }
    let loaded = Scene::load(scene)?;
    let eye = eye.unwrap_or_else(|| Point3::from(DEFAULT_EYE));
    let target = target.unwrap_or_else(|| Point3::from(DEFAULT_TARGET));
    if (target - eye).norm() < 1e-6 {
        return Err(ExperimentError::InvalidArgument {
            field: "eye",
            value: format!("{eye:?}"),
            reason: "coincides with the target".into(),
        });
    }
    Ok((loaded, look_at(eye, target, Vector3::x())))
}

/// What [`run_scan`] does.
#[derive(Debug, Clone)]
pub struct ScanJob {
    /// The scene in the world.
    pub scene: Scene,
    /// The camera's pose in the world.
    pub world_from_camera: Pose,
    /// The scanner (renders and measures).
    pub scanner: Scanner,
    /// Lines per scan, centred on the sweep (1..=2251).
    pub lines: u32,
    /// How the detections are triangulated (the cones are fitted either way, for the
    /// comparison).
    pub method: TriangulationKind,
    /// Line extraction.
    pub extract: ExtractConfig,
    /// Stripe rendering (noise).
    pub stripe: StripeConfig,
    /// Seed of all noise.
    pub seed: u64,
}

/// Cone triangulation against ray–ray triangulation of the same detections, metres.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct MethodComparison {
    /// Detections triangulated both ways.
    pub points: usize,
    /// Mean distance between the two points.
    pub mean: f64,
    /// Largest distance between the two points.
    pub max: f64,
}

/// The result of [`run_scan`].
#[derive(Debug, Clone)]
pub struct ScanRun {
    /// The scan (cloud in the camera frame, frames, untriangulated detections).
    pub scan: crate::scan::Scan,
    /// The cones fitted on the scanner.
    pub cones: ConeTable,
    /// Wall time of the cone fits, seconds.
    pub cone_fit_s: f64,
    /// Wall time of the scan (rendering + extraction + triangulation), seconds.
    pub scan_s: f64,
    /// Cone vs ray–ray triangulation of up to 4000 of the cloud's detections, if any could be
    /// triangulated both ways.
    pub comparison: Option<MethodComparison>,
    /// The frame-rate model at the scan's mechanical step.
    pub timing: Option<ScanTiming>,
}

/// Runs `job`: the simulator built, the cones fitted, every frame rendered, extracted and
/// triangulated (in parallel; `on_frame` sees every `(step, frame)`), then cone vs ray–ray
/// triangulation compared and the frame-rate model evaluated.
///
/// # Errors
/// [`ExperimentError::InvalidArgument`] for `lines` outside 1..=2251, [`ExperimentError::Sim`]
/// if the simulator cannot be built, [`ExperimentError::Scanner`] if a cone cannot be fitted.
pub fn run_scan(
    job: &ScanJob,
    on_frame: &(dyn Fn(i32, &image::GrayImage) + Sync),
) -> Result<ScanRun, ExperimentError> {
    if job.lines == 0 || job.lines > 2251 {
        return Err(ExperimentError::InvalidArgument {
            field: "lines",
            value: job.lines.to_string(),
            reason: "must be in 1..=2251 (the 0.008° galvanometer steps of a ±9° sweep)".into(),
        });
    }
    let sim = ScanSimulator::new(
        job.scanner.clone(),
        &job.scene,
        job.world_from_camera,
        job.stripe,
        job.seed,
    )?;
    let steps = StepRange::centred(1125, job.lines)?;
    let t0 = Instant::now();
    let cones = fit_cones(&job.scanner, &steps)?;
    let cone_fit_s = t0.elapsed().as_secs_f64();
    let method = job.method.with_cones(cones.clone());
    let t1 = Instant::now();
    let scan = crate::scan::scan(&sim, &steps, &job.extract, &method, on_frame);
    let scan_s = t1.elapsed().as_secs_f64();
    let comparison = compare_methods(&scan.cloud, &job.scanner, &cones);
    let timing = FrameRateModel::default()
        .timing(f64::from(steps.stride) * job.scanner.model().mirror.step_rad);
    Ok(ScanRun {
        scan,
        cones,
        cone_fit_s,
        scan_s,
        comparison,
        timing,
    })
}

/// Triangulates up to 4000 of the cloud's detections both ways — (a) ray–ray over α and (b)
/// the step's elliptic cone — and reports how far apart the two points are (`None` if no
/// detection could be triangulated both ways).
pub fn compare_methods(
    cloud: &PointCloud,
    scanner: &Scanner,
    table: &ConeTable,
) -> Option<MethodComparison> {
    let every = (cloud.len() / 4000).max(1);
    let (mut sum, mut max, mut n) = (0.0f64, 0.0f64, 0usize);
    for p in cloud.points.iter().step_by(every) {
        let px = nalgebra::Point2::new(f64::from(p.u_px), f64::from(p.v_px));
        let Ok(path) = scanner.trace_pixel(&px) else {
            continue;
        };
        let ray = path.in_water();
        if let (Ok(a), Ok(b)) = (
            triangulate_ray_ray(scanner, p.step, ray),
            table.triangulate(p.step, ray),
        ) {
            let d = (a.point - b.point).norm();
            sum += d;
            max = max.max(d);
            n += 1;
        }
    }
    (n > 0).then(|| MethodComparison {
        points: n,
        mean: sum / n as f64,
        max,
    })
}
