//! Whole simulated scans: the simulator renders each mirror step's stripe frame
//! ([`ScanSimulator::render_frame`], what the camera records) and the scanner's algorithms
//! measure it ([`seagrasp_scanner::measure_frame`]: peaks, refracted camera rays,
//! triangulation) — the path a real scanner's frames take.

use rayon::prelude::*;
use seagrasp_scanner::peaks::ExtractConfig;
use seagrasp_scanner::{measure_frame, FramePoints, PointCloud, Scanner, StepRange, Triangulation};
use seagrasp_sim::laser_scan::ScanSimulator;

/// A simulated scan.
#[derive(Debug, Clone)]
pub struct Scan {
    /// The cloud in the camera frame `{C}`.
    pub cloud: PointCloud,
    /// Frames rendered.
    pub frames: usize,
    /// Detections that could not be triangulated.
    pub failed: usize,
}

/// Runs a whole scan: renders every step's frame, extracts the line and triangulates it with
/// the simulator's own (true) scanner model. `on_frame` sees every frame (to save them or count
/// progress); frames are processed in parallel and the cloud is in step order.
pub fn scan(
    sim: &ScanSimulator,
    steps: &StepRange,
    extract: &ExtractConfig,
    method: &Triangulation,
    on_frame: &(dyn Fn(i32, &image::GrayImage) + Sync),
) -> Scan {
    scan_measured(sim, steps, extract, method, sim.scanner(), on_frame)
}

/// As [`scan`], but the frames (rendered with the simulator's true scanner) are measured with
/// `measure` — a calibrated model, whose camera rays and laser light are what the
/// triangulation believes (paper 2, §4.1, then §5.1).
pub fn scan_measured(
    sim: &ScanSimulator,
    steps: &StepRange,
    extract: &ExtractConfig,
    method: &Triangulation,
    measure: &Scanner,
    on_frame: &(dyn Fn(i32, &image::GrayImage) + Sync),
) -> Scan {
    let all: Vec<i32> = steps.steps().collect();
    let w = sim.scanner().camera().intrinsics.width_px as usize;
    let per_step: Vec<FramePoints> = all
        .par_iter()
        .map(|&step| {
            let frame = sim.render_frame(step);
            on_frame(step, &frame);
            measure_frame(frame.as_raw(), w, step, extract, method, measure)
        })
        .collect();
    let mut cloud = PointCloud::default();
    let mut failed = 0;
    for f in per_step {
        cloud.points.extend(f.points);
        failed += f.failed;
    }
    Scan {
        cloud,
        frames: all.len(),
        failed,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Point3;
    use seagrasp_geometry::Pose;
    use seagrasp_scanner::ScannerModel;
    use seagrasp_sim::laser_scan::StripeConfig;
    use seagrasp_sim::Scene;

    /// The scanner 0.6 m above the empty pool's floor, looking straight down.
    fn above_floor() -> ScanSimulator {
        let scene = Scene::builtin("pool-empty").unwrap();
        // Optical z down (−z world), x along world x, y = z × x = −y world.
        let rot = nalgebra::UnitQuaternion::from_rotation_matrix(
            &nalgebra::Rotation3::from_matrix_unchecked(nalgebra::Matrix3::new(
                1.0, 0.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0, -1.0,
            )),
        );
        let pose = Pose::from_parts(nalgebra::Translation3::new(1.0, 0.0, 0.6), rot);
        let s = Scanner::new(ScannerModel::default()).unwrap();
        ScanSimulator::new(s, &scene, pose, StripeConfig::default(), 5).unwrap()
    }

    #[test]
    fn floor_scan_is_flat_and_at_the_right_height() {
        let sim = above_floor();
        let steps = StepRange {
            first: -600,
            stride: 450,
            count: 3,
        };
        let scan = scan(
            &sim,
            &steps,
            &ExtractConfig::default(),
            &Triangulation::RayRay,
            &|_, _| {},
        );
        assert!(scan.cloud.len() > 2500, "{}", scan.cloud.len());
        let mut worst = 0.0f64;
        let mut sum = 0.0;
        for p in &scan.cloud.points {
            let w = sim.world_from_camera() * Point3::from(p.xyz);
            worst = worst.max(w.z.abs());
            sum += w.z;
        }
        let mean = sum / scan.cloud.len() as f64;
        assert!(mean.abs() < 1e-4, "mean height {mean:e}");
        assert!(worst < 3e-3, "worst {worst:e}");
    }
}
