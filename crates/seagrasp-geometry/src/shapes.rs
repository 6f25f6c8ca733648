//! Capsules against half-spaces, boxes and spheres: what the simulator's referee judges
//! contacts with and the grasp planner keeps its clearances by.
//!
//! Hand-written rather than taken from parry3d: the three distances needed are a few lines
//! each, and parry3d would be the only crate of the workspace's lower layers to pull in its
//! own geometry stack.

use crate::Pose;
use nalgebra::{Point3, Vector3};

/// A capsule: the points within `radius_m` of the segment `a`–`b` (world frame).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Capsule {
    /// One end of the axis.
    pub a: Point3<f64>,
    /// The other end.
    pub b: Point3<f64>,
    /// Radius, metres.
    pub radius_m: f64,
}

/// What a body may touch.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Obstacle {
    /// The half-space behind a plane: points `p` with `normal · p < offset` are inside
    /// (`normal` unit, pointing into the free space).
    HalfSpace {
        /// Unit normal, pointing out of the obstacle.
        normal: Vector3<f64>,
        /// The plane is `normal · p = offset_m`.
        offset_m: f64,
    },
    /// A box: `world_from_box` places its centre and axes.
    Box {
        /// Pose of the box centre.
        world_from_box: Pose,
        /// Half the edge lengths, metres.
        half_extents_m: Vector3<f64>,
        /// Radius its edges and corners are rounded to, metres (0: a sharp box; at most the
        /// smallest half extent): the points within this of the box shrunk by it.
        rounding_m: f64,
    },
    /// A sphere.
    Sphere {
        /// Centre.
        centre: Point3<f64>,
        /// Radius, metres.
        radius_m: f64,
    },
}

/// Signed distance of `p` from the box of half extents `h` centred at the origin (negative
/// inside).
fn box_sdf(p: &Vector3<f64>, h: &Vector3<f64>) -> f64 {
    let q = p.abs() - h;
    q.sup(&Vector3::zeros()).norm() + q.max().min(0.0)
}

/// Distance from `p` to the segment `a`–`b` (to `a` when the segment is a point).
pub fn segment_point_distance(a: &Point3<f64>, b: &Point3<f64>, p: &Point3<f64>) -> f64 {
    let ab = b - a;
    let len2 = ab.norm_squared();
    let s = if len2 > 0.0 {
        ((p - a).dot(&ab) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (p - (a + ab * s)).norm()
}

impl Obstacle {
    /// Smallest signed distance (negative inside) of the segment `a`–`b` from the obstacle.
    pub fn segment_distance(&self, a: &Point3<f64>, b: &Point3<f64>) -> f64 {
        match self {
            Obstacle::HalfSpace { normal, offset_m } => {
                (normal.dot(&a.coords) - offset_m).min(normal.dot(&b.coords) - offset_m)
            }
            Obstacle::Sphere { centre, radius_m } => {
                segment_point_distance(a, b, centre) - radius_m
            }
            Obstacle::Box {
                world_from_box,
                half_extents_m,
                rounding_m,
            } => {
                let r = rounding_m.clamp(0.0, half_extents_m.min());
                let core = half_extents_m.add_scalar(-r);
                let inv = world_from_box.inverse();
                let (a, b) = ((inv * a).coords, (inv * b).coords);
                let f = |t: f64| box_sdf(&(a + (b - a) * t), &core) - r;
                // The signed distance of a convex set is convex, and so along a segment:
                // golden-section search for its minimum over t ∈ [0, 1] (to 1e-9 of the
                // segment's length: 45 iterations), then the better of that and the ends.
                let g = 0.5 * (5f64.sqrt() - 1.0);
                let (mut lo, mut hi) = (0.0f64, 1.0f64);
                let mut x1 = hi - g * (hi - lo);
                let mut x2 = lo + g * (hi - lo);
                let (mut f1, mut f2) = (f(x1), f(x2));
                for _ in 0..45 {
                    if f1 <= f2 {
                        hi = x2;
                        x2 = x1;
                        f2 = f1;
                        x1 = hi - g * (hi - lo);
                        f1 = f(x1);
                    } else {
                        lo = x1;
                        x1 = x2;
                        f1 = f2;
                        x2 = lo + g * (hi - lo);
                        f2 = f(x2);
                    }
                }
                f1.min(f2).min(f(0.0)).min(f(1.0))
            }
        }
    }

    /// Penetration depth of the capsule into the obstacle, metres (≤ 0: no contact).
    pub fn depth(&self, c: &Capsule) -> f64 {
        c.radius_m - self.segment_distance(&c.a, &c.b)
    }
}

/// The point of triangle `a b c` closest to `p` (Ericson, *Real-Time Collision Detection*,
/// 2005, §5.1.5: by the Voronoi regions of its vertices, edges and face).
pub fn closest_point_on_triangle(
    p: &Point3<f64>,
    a: &Point3<f64>,
    b: &Point3<f64>,
    c: &Point3<f64>,
) -> Point3<f64> {
    let (ab, ac, ap) = (b - a, c - a, p - a);
    let (d1, d2) = (ab.dot(&ap), ac.dot(&ap));
    if d1 <= 0.0 && d2 <= 0.0 {
        return *a;
    }
    let bp = p - b;
    let (d3, d4) = (ab.dot(&bp), ac.dot(&bp));
    if d3 >= 0.0 && d4 <= d3 {
        return *b;
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        return a + ab * (d1 / (d1 - d3));
    }
    let cp = p - c;
    let (d5, d6) = (ab.dot(&cp), ac.dot(&cp));
    if d6 >= 0.0 && d5 <= d6 {
        return *c;
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        return a + ac * (d2 / (d2 - d6));
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        return b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6)));
    }
    let denom = va + vb + vc;
    if denom.abs() < f64::MIN_POSITIVE {
        return *a; // a degenerate (zero-area) triangle: its vertex regions cover it
    }
    a + ab * (vb / denom) + ac * (vc / denom)
}

/// Squared distance between the segments `p1`–`q1` and `p2`–`q2` (Ericson, *Real-Time
/// Collision Detection*, §5.1.9): the closest points `p1 + s d1`, `p2 + t d2` minimise
/// `|r + s d1 − t d2|²` over `s, t ∈ [0, 1]`; the unconstrained `s` is clamped, `t` follows from
/// it and, when clamped, `s` is recomputed. Parallel segments (`a e − b² = 0`) start from
/// `s = 0`; zero-length segments are points. Hand-written: one small closed form, no GJK.
pub fn segment_segment_distance_sq(
    p1: &Point3<f64>,
    q1: &Point3<f64>,
    p2: &Point3<f64>,
    q2: &Point3<f64>,
) -> f64 {
    let (d1, d2, r) = (q1 - p1, q2 - p2, p1 - p2);
    let (a, e, f) = (d1.norm_squared(), d2.norm_squared(), d2.dot(&r));
    const EPS: f64 = 1e-18;
    let (s, t) = if a <= EPS && e <= EPS {
        (0.0, 0.0)
    } else if a <= EPS {
        (0.0, (f / e).clamp(0.0, 1.0))
    } else {
        let c = d1.dot(&r);
        if e <= EPS {
            ((-c / a).clamp(0.0, 1.0), 0.0)
        } else {
            let b = d1.dot(&d2);
            let denom = a * e - b * b;
            let s = if denom > EPS * a * e {
                ((b * f - c * e) / denom).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let t = (b * s + f) / e;
            if t < 0.0 {
                ((-c / a).clamp(0.0, 1.0), 0.0)
            } else if t > 1.0 {
                (((b - c) / a).clamp(0.0, 1.0), 1.0)
            } else {
                (s, t)
            }
        }
    };
    ((p1 + d1 * s) - (p2 + d2 * t)).norm_squared()
}

/// Distance between the segment `p q` and the triangle `a b c`: 0 where the segment crosses
/// it, else the least of its end points' distances from the triangle and its distances from
/// the triangle's edges.
pub fn segment_triangle_distance(
    p: &Point3<f64>,
    q: &Point3<f64>,
    a: &Point3<f64>,
    b: &Point3<f64>,
    c: &Point3<f64>,
) -> f64 {
    let d = q - p;
    if let Some(hit) = crate::raycast::ray_triangle(p, &d, a, b, c) {
        if (0.0..=1.0).contains(&hit.t) {
            return 0.0;
        }
    }
    let mut best = (closest_point_on_triangle(p, a, b, c) - p)
        .norm()
        .min((closest_point_on_triangle(q, a, b, c) - q).norm());
    for (u, v) in [(a, b), (b, c), (c, a)] {
        best = best.min(segment_segment_distance_sq(p, q, u, v).sqrt());
    }
    best
}

/// Penetration depth of `capsule` into the surface of a triangle mesh (`positions` and index
/// triples `triangles`, placed by `world_from_mesh`): its radius less the axis' distance from
/// the nearest triangle (≤ 0: no contact). Triangles whose bounding sphere is farther than the
/// radius from the axis are skipped. Only the surface counts: a capsule wholly inside a
/// closed mesh measures its distance to the surface (a contact is caught as it crosses it).
pub fn capsule_mesh_depth(
    capsule: &Capsule,
    world_from_mesh: &Pose,
    positions: &[Point3<f64>],
    triangles: &[[u32; 3]],
) -> f64 {
    let inv = world_from_mesh.inverse();
    let (p, q) = (inv * capsule.a, inv * capsule.b);
    let r = capsule.radius_m;
    let mut nearest = f64::INFINITY;
    for t in triangles {
        let (Some(a), Some(b), Some(c)) = (
            positions.get(t[0] as usize),
            positions.get(t[1] as usize),
            positions.get(t[2] as usize),
        ) else {
            continue;
        };
        let centre = Point3::from((a.coords + b.coords + c.coords) / 3.0);
        let bound = (a - centre)
            .norm()
            .max((b - centre).norm())
            .max((c - centre).norm());
        let cutoff = r.max(0.0) + bound;
        if segment_point_distance(&p, &q, &centre) > cutoff.min(nearest + bound) {
            continue;
        }
        nearest = nearest.min(segment_triangle_distance(&p, &q, a, b, c));
    }
    r - nearest
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn segment_and_triangle_distances_match_hand_geometry() {
        let (a, b, c) = (
            Point3::new(0.0, 0.0, 0.0),
            Point3::new(1.0, 0.0, 0.0),
            Point3::new(0.0, 1.0, 0.0),
        );
        // Above the face: straight down onto it.
        let p = Point3::new(0.2, 0.2, 0.5);
        assert!(
            (closest_point_on_triangle(&p, &a, &b, &c) - Point3::new(0.2, 0.2, 0.0)).norm() < 1e-12
        );
        // Beyond the hypotenuse: onto its midpoint.
        let p = Point3::new(1.0, 1.0, 0.0);
        assert!(
            (closest_point_on_triangle(&p, &a, &b, &c) - Point3::new(0.5, 0.5, 0.0)).norm() < 1e-12
        );
        // Beyond vertex a.
        let p = Point3::new(-1.0, -2.0, 3.0);
        assert_eq!(closest_point_on_triangle(&p, &a, &b, &c), a);
        // A vertical segment through the face crosses it; one ending 0.1 above it is 0.1 away.
        let (p, q) = (Point3::new(0.2, 0.2, -1.0), Point3::new(0.2, 0.2, 1.0));
        assert_eq!(segment_triangle_distance(&p, &q, &a, &b, &c), 0.0);
        let p = Point3::new(0.2, 0.2, 0.1);
        assert!((segment_triangle_distance(&p, &q, &a, &b, &c) - 0.1).abs() < 1e-12);
        // A segment parallel to edge ab, 0.3 below it in z and 0.4 out in −y: 0.5 from the edge.
        let (p, q) = (Point3::new(0.2, -0.4, -0.3), Point3::new(0.8, -0.4, -0.3));
        assert!((segment_triangle_distance(&p, &q, &a, &b, &c) - 0.5).abs() < 1e-12);
        // Skew segments: x axis and a line along y at z = 2 over x = 0.5: 2 apart.
        let d = segment_segment_distance_sq(
            &Point3::new(0.0, 0.0, 0.0),
            &Point3::new(1.0, 0.0, 0.0),
            &Point3::new(0.5, -1.0, 2.0),
            &Point3::new(0.5, 1.0, 2.0),
        )
        .sqrt();
        assert!((d - 2.0).abs() < 1e-12);
    }

    #[test]
    fn a_capsule_against_a_mesh_and_its_box_agree_on_a_box_mesh() {
        // The unit cube's 12 triangles: a capsule's depth into the mesh equals its depth into
        // the box wherever its axis stays outside.
        let v: Vec<Point3<f64>> = (0..8)
            .map(|k| {
                Point3::new(
                    f64::from(k & 1),
                    f64::from((k >> 1) & 1),
                    f64::from((k >> 2) & 1),
                )
            })
            .collect();
        let tris: Vec<[u32; 3]> = vec![
            [0, 1, 3],
            [0, 3, 2],
            [4, 6, 7],
            [4, 7, 5],
            [0, 4, 5],
            [0, 5, 1],
            [2, 3, 7],
            [2, 7, 6],
            [0, 2, 6],
            [0, 6, 4],
            [1, 5, 7],
            [1, 7, 3],
        ];
        let pose = Pose::translation(2.0, 0.0, 0.0);
        let bx = Obstacle::Box {
            world_from_box: Pose::translation(2.5, 0.5, 0.5),
            half_extents_m: Vector3::repeat(0.5),
            rounding_m: 0.0,
        };
        for (a, b, r) in [
            ([2.5, 0.5, 1.05], [2.5, 0.5, 2.0], 0.1),
            ([1.5, -0.5, 0.5], [1.5, 2.0, 0.5], 0.6),
            ([3.6, 0.2, 1.3], [4.0, 0.9, 1.6], 0.5),
        ] {
            let c = Capsule {
                a: Point3::from(a),
                b: Point3::from(b),
                radius_m: r,
            };
            let (m, k) = (capsule_mesh_depth(&c, &pose, &v, &tris), bx.depth(&c));
            assert!((m - k).abs() < 1e-6, "{m} {k}");
        }
    }

    fn floor() -> Obstacle {
        Obstacle::HalfSpace {
            normal: Vector3::z(),
            offset_m: 0.0,
        }
    }

    fn capsule(a: [f64; 3], b: [f64; 3], r: f64) -> Capsule {
        Capsule {
            a: Point3::from(a),
            b: Point3::from(b),
            radius_m: r,
        }
    }

    #[test]
    fn a_capsule_1_mm_above_the_floor_is_clear_and_1_mm_into_it_is_1_mm_deep() {
        // Radius 2 cm, axis horizontal at 21 mm: lowest point 1 mm above the floor.
        let above = capsule([0.0, 0.0, 0.021], [0.1, 0.0, 0.021], 0.02);
        assert!((floor().depth(&above) + 0.001).abs() < 1e-12);
        // Axis at 19 mm: 1 mm into the floor.
        let into = capsule([0.0, 0.0, 0.019], [0.1, 0.0, 0.019], 0.02);
        assert!((floor().depth(&into) - 0.001).abs() < 1e-12);
        // Tilted: only the lower end counts (z = 0.015 → 5 mm deep).
        let tilted = capsule([0.0, 0.0, 0.015], [0.1, 0.0, 0.3], 0.02);
        assert!((floor().depth(&tilted) - 0.005).abs() < 1e-12);
    }

    #[test]
    fn capsule_against_a_turned_box_matches_hand_geometry() {
        // A 0.2 × 0.1 × 0.04 box centred at (1, 0, 0.02), turned 90° about z: it spans
        // x ∈ [0.95, 1.05], y ∈ [−0.1, 0.1], z ∈ [0, 0.04].
        let b = Obstacle::Box {
            world_from_box: nalgebra::Isometry3::new(
                Vector3::new(1.0, 0.0, 0.02),
                Vector3::z() * std::f64::consts::FRAC_PI_2,
            ),
            half_extents_m: Vector3::new(0.1, 0.05, 0.02),
            rounding_m: 0.0,
        };
        // A vertical capsule of radius 1 cm over the box's top, its lower end 11 mm above it:
        // 1 mm clear.
        let clear = capsule([1.0, 0.05, 0.051], [1.0, 0.05, 0.3], 0.01);
        assert!((b.depth(&clear) + 0.001).abs() < 1e-9);
        // Lowered to 9 mm above: 1 mm deep.
        let touch = capsule([1.0, 0.05, 0.049], [1.0, 0.05, 0.3], 0.01);
        assert!((b.depth(&touch) - 0.001).abs() < 1e-9);
        // A horizontal capsule passing the box's +x face (axis 3 mm off it, at x = 1.053,
        // radius 1 cm): 7 mm deep, found in the middle of the segment.
        let side = capsule([1.053, -0.5, 0.02], [1.053, 0.5, 0.02], 0.01);
        assert!((b.depth(&side) - 0.007).abs() < 1e-9);
        // Through the box: deeper than the radius (axis 2 cm inside the top at its centre).
        let through = capsule([0.5, 0.0, 0.02], [1.5, 0.0, 0.02], 0.01);
        assert!((b.depth(&through) - 0.03).abs() < 1e-9);
    }

    #[test]
    fn capsule_against_a_sphere() {
        let s = Obstacle::Sphere {
            centre: Point3::new(0.0, 0.0, 0.0),
            radius_m: 0.01,
        };
        let c = capsule([-1.0, 0.0, 0.025], [1.0, 0.0, 0.025], 0.016);
        assert!((s.depth(&c) - 0.001).abs() < 1e-12);
    }
}
