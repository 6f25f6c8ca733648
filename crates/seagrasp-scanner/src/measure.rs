//! From a recorded stripe frame to 3-D points: line extraction ([`crate::peaks`]) on every row,
//! the refracted camera ray `r_{u,2}` of each peak ([`Scanner::trace_pixel`], paper 2 §3.1), and
//! its triangulation by method (a) ray–ray minimisation over `α` or (b) the step's elliptic cone
//! (§3.1, §4.1.5). This is what a scanner driver runs on every camera frame, simulated or real.

use crate::cloud::CloudPoint;
use crate::peaks::{extract_rows, ExtractConfig};
use crate::triangulate::triangulate_ray_ray;
use crate::{ConeTable, Scanner};
use seagrasp_geometry::Point2;

/// How the points of a scan are triangulated.
#[derive(Debug, Clone)]
pub enum Triangulation {
    /// Method (a): ray–ray minimisation over `α`.
    RayRay,
    /// Method (b): the fitted elliptic cones.
    Cones(ConeTable),
}

/// The points measured in one frame.
#[derive(Debug, Clone, Default)]
pub struct FramePoints {
    /// Triangulated points in the camera frame `{C}`, in row order.
    pub points: Vec<CloudPoint>,
    /// Detections that could not be triangulated (the pixel's ray or the triangulation failed).
    pub failed: usize,
}

/// Measures one 8-bit frame of mirror step `step` (row-major, `width` pixels a row) with the
/// scanner model `measure`: peaks per row, each peak's refracted camera ray, triangulated by
/// `method`. Points keep the peak's amplitude as intensity, the step and the sub-pixel
/// position.
pub fn measure_frame(
    pixels: &[u8],
    width: usize,
    step: i32,
    extract: &ExtractConfig,
    method: &Triangulation,
    measure: &Scanner,
) -> FramePoints {
    let dets = extract_rows(pixels, width, extract);
    let mut points = Vec::with_capacity(dets.len());
    let mut failed = 0;
    for d in dets {
        let px = Point2::new(d.column_px, f64::from(d.row));
        let Ok(path) = measure.trace_pixel(&px) else {
            failed += 1;
            continue;
        };
        let ray = path.in_water();
        let r = match method {
            Triangulation::RayRay => triangulate_ray_ray(measure, step, ray),
            Triangulation::Cones(t) => t.triangulate(step, ray),
        };
        match r {
            Ok(t) => points.push(CloudPoint {
                xyz: [t.point.x, t.point.y, t.point.z],
                intensity: d.amplitude_dn as f32,
                step,
                u_px: d.column_px as f32,
                v_px: d.row as f32,
            }),
            Err(_) => failed += 1,
        }
    }
    FramePoints { points, failed }
}
