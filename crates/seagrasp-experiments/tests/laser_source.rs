//! The laser scanner as the map's scan source: its points — rendered stripe frames, extracted
//! peaks, cone triangulation, the pan-tilt head's pose — lie on the true surfaces. The oracle
//! is the simulator's ray caster against the true meshes (used here only to judge).
#![allow(clippy::unwrap_used, clippy::print_stdout)] // tests, benches and examples may

use nalgebra::Point3;
use seagrasp_experiments::waypoints::{gantry_arm, head_laser, waypoints, TankScene};
use seagrasp_geometry::Ray;
use seagrasp_plan::ScanSource;
use seagrasp_sim::raycast::SceneRaycaster;
use seagrasp_sim::TriMesh;

/// Distance from `p` to the closest point of triangle `abc` (Ericson, *Real-Time Collision
/// Detection*, §5.1.5: Voronoi regions of the vertices, edges and face).
fn point_triangle_distance(
    p: &Point3<f64>,
    a: &Point3<f64>,
    b: &Point3<f64>,
    c: &Point3<f64>,
) -> f64 {
    let (ab, ac, ap) = (b - a, c - a, p - a);
    let (d1, d2) = (ab.dot(&ap), ac.dot(&ap));
    if d1 <= 0.0 && d2 <= 0.0 {
        return (p - a).norm();
    }
    let bp = p - b;
    let (d3, d4) = (ab.dot(&bp), ac.dot(&bp));
    if d3 >= 0.0 && d4 <= d3 {
        return (p - b).norm();
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        let v = d1 / (d1 - d3);
        return (p - (a + ab * v)).norm();
    }
    let cp = p - c;
    let (d5, d6) = (ab.dot(&cp), ac.dot(&cp));
    if d6 >= 0.0 && d5 <= d6 {
        return (p - c).norm();
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        let w = d2 / (d2 - d6);
        return (p - (a + ac * w)).norm();
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        let w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
        return (p - (b + (c - b) * w)).norm();
    }
    let denom = 1.0 / (va + vb + vc);
    let (v, w) = (vb * denom, vc * denom);
    (p - (a + ab * v + ac * w)).norm()
}

/// Distance from `p` to the nearest triangle of `meshes`.
fn distance_to_meshes(p: &Point3<f64>, meshes: &[TriMesh]) -> f64 {
    let mut best = f64::INFINITY;
    for m in meshes {
        for t in &m.triangles {
            let [a, b, c] = t.map(|k| m.positions[k as usize]);
            best = best.min(point_triangle_distance(p, &a, &b, &c));
        }
    }
    best
}

#[test]
fn point_triangle_distance_by_hand() {
    let (a, b, c) = (
        Point3::origin(),
        Point3::new(1.0, 0.0, 0.0),
        Point3::new(0.0, 1.0, 0.0),
    );
    // Above the face, beyond an edge, beyond a vertex.
    assert!((point_triangle_distance(&Point3::new(0.2, 0.2, 0.5), &a, &b, &c) - 0.5).abs() < 1e-15);
    let d = point_triangle_distance(&Point3::new(1.0, 1.0, 0.0), &a, &b, &c);
    assert!((d - 0.5f64.sqrt()).abs() < 1e-15);
    assert!(
        (point_triangle_distance(&Point3::new(-3.0, -4.0, 0.0), &a, &b, &c) - 5.0).abs() < 1e-15
    );
}

#[test]
fn laser_points_lie_on_the_true_surfaces_and_see_the_box() {
    let robot = gantry_arm();
    let tank = TankScene::paper2().unwrap();
    let oracle = SceneRaycaster::new(&tank.sim_scene());
    let mut laser = head_laser(&tank, 7).unwrap();
    // Gantry beside the box (centre (1.95, 1.05), top at 0.4 m), arm in its way-point posture.
    let mut q = waypoints()[0].clone();
    q[0] = 1.2;
    q[1] = 0.8;
    let mut errors = Vec::new();
    let mut on_box = 0;
    for k in 0..8 {
        // Eight head poses over one pan period.
        let scan = laser.scan(&robot, &q, f64::from(k)).unwrap();
        assert!(
            scan.points.len() > 300,
            "scan {k}: {} points",
            scan.points.len()
        );
        for p in &scan.points {
            // Range error along the line of sight, or the distance to the nearest true
            // surface where that line grazes an edge the point lies beside.
            let ray = Ray::new(scan.origin, p - scan.origin).unwrap();
            let along = oracle.cast(&ray, 1e-6).map_or(f64::INFINITY, |hit| {
                (hit.t_m - (p - scan.origin).norm()).abs()
            });
            let e = if along < 5e-3 {
                along
            } else {
                along.min(distance_to_meshes(p, &tank.meshes))
            };
            errors.push(e);
            let top = (p.x - 1.95).abs() < 0.22 && (p.y - 1.05).abs() < 0.15;
            if top && (p.z - 0.4).abs() < 0.01 {
                on_box += 1;
            }
        }
    }
    errors.sort_by(f64::total_cmp);
    let n = errors.len();
    let (median, p99, worst) = (errors[n / 2], errors[n * 99 / 100], errors[n - 1]);
    println!("{n} points: median {median:.2e} m, 99 % {p99:.2e} m, worst {worst:.2e} m; {on_box} on the box top");
    // A 320 × 256 camera 0.15 m from the laser: ~5 mm of range per 0.1 px at 1.2 m, so
    // millimetres typically, about a centimetre at worst; no phantom points.
    assert!(median < 4e-3, "median error {median} m");
    assert!(p99 < 1.5e-2, "99th percentile {p99} m");
    assert!(worst < 3e-2, "worst {worst} m");
    assert!(on_box > 100, "{on_box} points on the box top");
}
