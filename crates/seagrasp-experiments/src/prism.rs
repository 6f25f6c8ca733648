//! The accuracy test of paper 2, §5.1: a triangular prism with two 58° angles 200 mm apart and
//! a 64° apex, scanned at several poses; the 200 mm edge and the 64° angle are measured from
//! each cloud and compared with the truth (paper: 0.53 ± 0.27 mm and 0.072 ± 0.015°).
//!
//! The paper picks points by hand. Here the measurement is automatic: planes are extracted
//! from the cloud by MSAC with least-squares refinement ([`seagrasp_scanner::planes`]); four
//! of them are labelled as the two apex faces `A`, `B`, the visible end face `E` and the floor
//! `F` (on which the prism's 200 mm face rests) by matching the angles between their normals
//! with the prism's nominal ones (116° between `A` and `B`, 58° between each of them and `F`,
//! 90° between `E` and the others, each within 3°; among such labellings the one with the
//! most inliers) — labelling only, every measured number comes from the fits.
//! The angle is `180° − ∠(n_A, n_B)`; the edge is the distance between the corners
//! `A ∩ E ∩ F` and `B ∩ E ∩ F`.

use nalgebra::{Isometry3, Point3, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use seagrasp_geometry::Pose;
use seagrasp_scanner::peaks::ExtractConfig;
use seagrasp_scanner::planes::{
    extract_planes, intersect_three, refine_exclusive, FittedPlane, MsacConfig,
};
use seagrasp_scanner::Triangulation;
use seagrasp_scanner::{Scanner, StepRange};
use seagrasp_sim::laser_scan::{look_at, ScanSimulator, StripeConfig};
use seagrasp_sim::scene::{Material, ObjectClass, Scene, SceneObject};
use seagrasp_sim::SimError;
use seagrasp_sim::TriMesh;
use serde::Serialize;
use std::sync::Arc;

/// The prism's 200 mm edge, metres.
pub const EDGE_M: f64 = 0.200;
/// The prism's two base angles, radians (58°).
pub const BASE_ANGLE_RAD: f64 = 58.0 * std::f64::consts::PI / 180.0;
/// The apex angle, radians (64°).
pub const APEX_ANGLE_RAD: f64 = std::f64::consts::PI - 2.0 * BASE_ANGLE_RAD;
/// Length of the prism (its extrusion), metres.
pub const LENGTH_M: f64 = 0.15;

/// The prism mesh: resting on its 200 mm face on `z = 0`, extruded along `x` from
/// `−LENGTH_M/2` to `LENGTH_M/2`, apex ridge along `x` at `y = 0`.
pub fn prism_mesh() -> TriMesh {
    let hy = EDGE_M / 2.0;
    let h = hy * BASE_ANGLE_RAD.tan();
    let hx = LENGTH_M / 2.0;
    let mut positions = Vec::new();
    for x in [-hx, hx] {
        positions.push(Point3::new(x, -hy, 0.0));
        positions.push(Point3::new(x, hy, 0.0));
        positions.push(Point3::new(x, 0.0, h));
    }
    TriMesh {
        positions,
        triangles: vec![
            [3, 4, 5],
            [0, 2, 1],
            [0, 1, 4],
            [0, 4, 3],
            [1, 2, 5],
            [1, 5, 4],
            [0, 3, 5],
            [0, 5, 2],
        ],
        normals: None,
    }
}

/// One pose of the experiment: the scene with the prism and the scanner's `world_from_camera`.
#[derive(Debug, Clone)]
pub struct PrismSetup {
    /// The scene (pool + prism).
    pub scene: Scene,
    /// The scanner's optical frame in the world.
    pub world_from_camera: Pose,
    /// Distance from the camera to the prism's centre, metres.
    pub distance_m: f64,
}

/// Pose `index` of the experiment (deterministic in `seed`): the prism on the floor at a
/// random place and heading, seen from 0.55–0.87 m, 50–56° above the floor, from its end.
pub fn prism_setup(index: usize, seed: u64) -> PrismSetup {
    let mut rng =
        ChaCha8Rng::seed_from_u64(seed.wrapping_mul(1_000_003).wrapping_add(index as u64));
    let k = index as f64;
    let yaw = rng.random_range(-0.4..0.4);
    let centre = Point3::new(
        1.0 + rng.random_range(-0.2..0.2),
        rng.random_range(-0.2..0.2),
        0.0,
    );
    let mut scene = Scene::empty("prism");
    scene.objects.push(SceneObject {
        name: "prism".into(),
        class: ObjectClass::Other,
        mesh: Arc::new(prism_mesh()),
        material: Material::matte([0.75, 0.75, 0.72]),
        pose: Isometry3::new(centre.coords, Vector3::z() * yaw),
        markers: Vec::new(),
        length_m: None,
    });
    let distance = 0.55 + 0.035 * k;
    // High enough that both apex faces (58° from horizontal) face the camera as much as the
    // vertical end face does: about 60° incidence on each.
    let elevation = (50.0 + 2.0 * (index % 4) as f64).to_radians();
    let azimuth = (-6.0 + 3.0 * (index % 5) as f64).to_radians() + yaw;
    let target = centre + Vector3::new(0.0, 0.0, 0.05);
    let eye = target
        + Vector3::new(
            elevation.cos() * azimuth.cos(),
            elevation.cos() * azimuth.sin(),
            elevation.sin(),
        ) * distance;
    PrismSetup {
        scene,
        // Rolled so that the image's x axis — the scanner's baseline, laser on the +x side —
        // points up: the laser lights the prism from above, both apex faces alike (with the
        // laser beside the camera one of them lies in its shadow), stripes across the ridge.
        world_from_camera: look_at(eye, target, Vector3::z()),
        distance_m: distance,
    }
}

/// What the cloud says about the prism.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PrismMeasurement {
    /// The 200 mm edge, metres.
    pub edge_m: f64,
    /// The apex angle, radians.
    pub apex_angle_rad: f64,
    /// RMS residual of the A, B, E, F plane fits, metres.
    pub plane_rms_m: [f64; 4],
    /// Inliers of the A, B, E, F planes.
    pub plane_inliers: [usize; 4],
}

fn angle_deg(a: &Vector3<f64>, b: &Vector3<f64>) -> f64 {
    a.dot(b).clamp(-1.0, 1.0).acos().to_degrees()
}

/// Measures the prism in a cloud (points in the camera frame, camera at the origin).
///
/// # Errors
/// [`SimError::InvalidParameter`] when the four planes cannot be found and labelled.
pub fn measure_prism(
    points: &[Point3<f64>],
    msac: &MsacConfig,
) -> Result<PrismMeasurement, SimError> {
    let fail = |reason: String| SimError::InvalidParameter {
        name: "prism cloud".into(),
        value: format!("{} points", points.len()),
        reason,
    };
    let mut planes: Vec<FittedPlane> = extract_planes(points, 6, msac);
    // Normals towards the camera (at the origin): n · p = d with d < 0.
    for p in &mut planes {
        if p.offset_m > 0.0 {
            p.normal = -p.normal;
            p.offset_m = -p.offset_m;
        }
    }
    if planes.len() < 4 {
        return Err(fail(format!("found {} planes, need 4", planes.len())));
    }
    let n = planes.len();
    let mut best: Option<(f64, [usize; 4])> = None;
    for a in 0..n {
        for b in 0..n {
            for e in 0..n {
                for f in 0..n {
                    if a == b || a == e || a == f || b == e || b == f || e == f || a > b {
                        continue;
                    }
                    let ang = |i: usize, j: usize| angle_deg(&planes[i].normal, &planes[j].normal);
                    let devs = [
                        ang(a, b) - 116.0,
                        ang(a, f) - 58.0,
                        ang(b, f) - 58.0,
                        ang(e, a) - 90.0,
                        ang(e, b) - 90.0,
                        ang(e, f) - 90.0,
                    ];
                    if devs.iter().any(|d| d.abs() > 3.0) {
                        continue;
                    }
                    // Among consistent labellings, the best supported: small spurious planes
                    // (a shadow's fringe, a strip of mixed pixels) can match the angles too.
                    let support = [a, b, e, f]
                        .iter()
                        .map(|&i| planes[i].inliers.len())
                        .sum::<usize>() as f64;
                    if best.is_none_or(|(s, _)| support > s) {
                        best = Some((support, [a, b, e, f]));
                    }
                }
            }
        }
    }
    let (_, [a, b, e, f]) =
        best.ok_or_else(|| fail("no four planes match the prism's angles within 3°".into()))?;
    let ge = |e: seagrasp_scanner::ScannerError| fail(e.to_string());
    let mut planes: Vec<FittedPlane> = [a, b, e, f].iter().map(|&i| planes[i].clone()).collect();
    refine_exclusive(points, &mut planes, msac.threshold_m).map_err(ge)?;
    let (a, b, e, f) = (0, 1, 2, 3);
    let pl = |i: usize| (&planes[i].normal, planes[i].offset_m);
    let c1 = intersect_three([pl(a), pl(e), pl(f)]).map_err(ge)?;
    let c2 = intersect_three([pl(b), pl(e), pl(f)]).map_err(ge)?;
    Ok(PrismMeasurement {
        edge_m: (c1 - c2).norm(),
        apex_angle_rad: (180.0 - angle_deg(&planes[a].normal, &planes[b].normal)).to_radians(),
        plane_rms_m: [a, b, e, f].map(|i| planes[i].rms_m),
        plane_inliers: [a, b, e, f].map(|i| planes[i].inliers.len()),
    })
}

/// One pose's result.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PrismPoseResult {
    /// Pose index.
    pub pose: usize,
    /// Camera-to-prism distance, metres.
    pub distance_m: f64,
    /// Points in the cloud.
    pub points: usize,
    /// |measured edge − 200 mm|, metres.
    pub edge_error_m: f64,
    /// |measured angle − 64°|, radians.
    pub angle_error_rad: f64,
    /// The measurement.
    pub measurement: PrismMeasurement,
}

/// Scans pose `index` and measures the prism.
///
/// # Errors
/// As [`measure_prism`] and [`ScanSimulator::new`].
pub fn run_prism_pose(
    scanner: &Scanner,
    index: usize,
    seed: u64,
    steps: &StepRange,
    stripe: &StripeConfig,
    extract: &ExtractConfig,
    method: &Triangulation,
) -> Result<PrismPoseResult, SimError> {
    run_prism_pose_measured(
        scanner, scanner, index, seed, steps, stripe, extract, method,
    )
}

/// As [`run_prism_pose`], the scene rendered with the `truth` scanner and the cloud measured
/// with `measure` (a calibrated model; `method`'s cones should be fitted on it).
///
/// # Errors
/// As [`run_prism_pose`].
#[allow(clippy::too_many_arguments)]
pub fn run_prism_pose_measured(
    truth: &Scanner,
    measure: &Scanner,
    index: usize,
    seed: u64,
    steps: &StepRange,
    stripe: &StripeConfig,
    extract: &ExtractConfig,
    method: &Triangulation,
) -> Result<PrismPoseResult, SimError> {
    let scanner = truth;
    let setup = prism_setup(index, seed);
    let sim = ScanSimulator::new(
        scanner.clone(),
        &setup.scene,
        setup.world_from_camera,
        *stripe,
        seed ^ index as u64,
    )?;
    let scan = crate::scan::scan_measured(&sim, steps, extract, method, measure, &|_, _| {});
    let pts: Vec<Point3<f64>> = scan
        .cloud
        .points
        .iter()
        .map(|p| Point3::from(p.xyz))
        .collect();
    let m = measure_prism(&pts, &MsacConfig::default())?;
    Ok(PrismPoseResult {
        pose: index,
        distance_m: setup.distance_m,
        points: pts.len(),
        edge_error_m: (m.edge_m - EDGE_M).abs(),
        angle_error_rad: (m.apex_angle_rad - APEX_ANGLE_RAD).abs(),
        measurement: m,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn prism_mesh_has_the_paper_geometry() {
        let m = prism_mesh();
        m.validate("prism").unwrap();
        // Apex faces: normals 116° apart, 58° to the floor's up.
        let a = m.face_normal(4);
        let b = m.face_normal(6);
        assert!((angle_deg(&a, &b) - 116.0).abs() < 1e-9);
        assert!((angle_deg(&a, &Vector3::z()) - 58.0).abs() < 1e-9);
        assert!((m.positions[1] - m.positions[0]).norm() - EDGE_M < 1e-12);
        assert!((APEX_ANGLE_RAD.to_degrees() - 64.0).abs() < 1e-12);
    }

    #[test]
    fn exact_points_measure_exactly() {
        // Points sampled on the true faces, in a camera frame of pose 3.
        let setup = prism_setup(3, 1);
        let cam_from_world = setup.world_from_camera.inverse();
        let obj = setup.scene.objects[0].pose;
        let mesh = prism_mesh();
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        let mut pts = Vec::new();
        for tri in [0usize, 4, 5, 6, 7] {
            let [p0, p1, p2] = mesh.triangles[tri].map(|k| mesh.positions[k as usize]);
            for _ in 0..800 {
                let (mut u, mut v): (f64, f64) = (rng.random(), rng.random());
                if u + v > 1.0 {
                    (u, v) = (1.0 - u, 1.0 - v);
                }
                pts.push(cam_from_world * (obj * (p0 + (p1 - p0) * u + (p2 - p0) * v)));
            }
        }
        for _ in 0..2000 {
            let w = obj * Point3::new(rng.random_range(0.1..0.4), rng.random_range(-0.3..0.3), 0.0);
            pts.push(cam_from_world * w);
        }
        let m = measure_prism(&pts, &MsacConfig::default()).unwrap();
        assert!((m.edge_m - EDGE_M).abs() < 1e-9, "{}", m.edge_m);
        assert!((m.apex_angle_rad - APEX_ANGLE_RAD).abs() < 1e-9);
    }
}
