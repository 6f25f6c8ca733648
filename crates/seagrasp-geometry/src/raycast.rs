//! Ray casting primitives: the ray–box slab test and the Möller–Trumbore ray–triangle
//! intersection, shared by the simulator's scene ray caster (`seagrasp-sim`, the laser and its
//! camera's lines of sight) and the planner's simulated depth sensor (`seagrasp-plan`).
//!
//! Hand-written: two small closed-form functions, where parry's `RayCast` would need its shapes
//! (and a BVH) built around every mesh for the same arithmetic. Directions need not be unit
//! length; distances are then in units of the direction's length.

use crate::{Point3, Vector3};

/// Where a ray meets a triangle: `origin + t · direction = (1 − u − v) a + u b + v c`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TriangleHit {
    /// Ray parameter (signed: negative is behind the origin).
    pub t: f64,
    /// Barycentric weight of vertex `b`.
    pub u: f64,
    /// Barycentric weight of vertex `c`.
    pub v: f64,
}

/// Slab test: does the ray `origin + t · direction`, `t ∈ [0, t_max]`, meet the axis-aligned
/// box `[min, max]` (boundary included)?
///
/// Components of `direction` below 1e-300 in magnitude count as parallel to that slab, so a
/// zero component never produces `0 · ∞ = NaN`. An empty box (`min > max` on an axis) is never
/// met.
pub fn ray_hits_aabb(
    origin: &Point3,
    direction: &Vector3,
    min: &Point3,
    max: &Point3,
    t_max: f64,
) -> bool {
    let (mut t0, mut t1) = (0.0f64, t_max);
    for i in 0..3 {
        if min[i] > max[i] {
            return false;
        }
        if direction[i].abs() < 1e-300 {
            if origin[i] < min[i] || origin[i] > max[i] {
                return false;
            }
            continue;
        }
        let inv = 1.0 / direction[i];
        let (mut a, mut b) = ((min[i] - origin[i]) * inv, (max[i] - origin[i]) * inv);
        if a > b {
            std::mem::swap(&mut a, &mut b);
        }
        t0 = t0.max(a);
        t1 = t1.min(b);
        if t0 > t1 {
            return false;
        }
    }
    true
}

/// Möller–Trumbore ray–triangle intersection (Möller & Trumbore, *Fast, minimum storage
/// ray/triangle intersection*, 1997): the hit with the plane of `a, b, c` if it lies inside
/// the triangle (edges included), or `None` for a miss or a ray parallel to the triangle's plane
/// (|det| < 1e-15, which also covers degenerate, zero-area triangles). Both faces count; `t` may
/// be negative — callers keep the range they want.
pub fn ray_triangle(
    origin: &Point3,
    direction: &Vector3,
    a: &Point3,
    b: &Point3,
    c: &Point3,
) -> Option<TriangleHit> {
    let e1 = b - a;
    let e2 = c - a;
    let p = direction.cross(&e2);
    let det = e1.dot(&p);
    if det.abs() < 1e-15 {
        return None;
    }
    let inv = 1.0 / det;
    let s = origin - a;
    let u = s.dot(&p) * inv;
    if !(0.0..=1.0).contains(&u) {
        return None;
    }
    let q = s.cross(&e1);
    let v = direction.dot(&q) * inv;
    if v < 0.0 || u + v > 1.0 {
        return None;
    }
    Some(TriangleHit {
        t: e2.dot(&q) * inv,
        u,
        v,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn triangle_hit_by_hand() {
        // Triangle in the plane z = 2; a ray down from (0.25, 0.25, 5) meets it at t = 3 with
        // barycentric (u, v) = (0.25, 0.25).
        let (a, b, c) = (
            Point3::new(0.0, 0.0, 2.0),
            Point3::new(1.0, 0.0, 2.0),
            Point3::new(0.0, 1.0, 2.0),
        );
        let down = -Vector3::z();
        let h = ray_triangle(&Point3::new(0.25, 0.25, 5.0), &down, &a, &b, &c).unwrap();
        assert!((h.t - 3.0).abs() < 1e-15 && (h.u - 0.25).abs() < 1e-15);
        assert!((h.v - 0.25).abs() < 1e-15);
        // A non-unit direction scales t: (0, 0, −2) reaches the plane at t = 1.5.
        let h = ray_triangle(&Point3::new(0.25, 0.25, 5.0), &(2.0 * down), &a, &b, &c).unwrap();
        assert!((h.t - 1.5).abs() < 1e-15);
        // Behind the origin: t = −1.
        let h = ray_triangle(&Point3::new(0.25, 0.25, 1.0), &down, &a, &b, &c).unwrap();
        assert!((h.t + 1.0).abs() < 1e-15);
        // Outside (u + v > 1), parallel, degenerate.
        assert!(ray_triangle(&Point3::new(0.6, 0.6, 5.0), &down, &a, &b, &c).is_none());
        assert!(ray_triangle(&Point3::new(0.2, 0.2, 5.0), &Vector3::x(), &a, &b, &c).is_none());
        assert!(ray_triangle(&Point3::new(0.0, 0.0, 5.0), &down, &a, &b, &b).is_none());
    }

    #[test]
    fn slab_by_hand() {
        let (lo, hi) = (Point3::new(1.0, -1.0, -1.0), Point3::new(2.0, 1.0, 1.0));
        let o = Point3::origin();
        assert!(ray_hits_aabb(&o, &Vector3::x(), &lo, &hi, 10.0));
        // The box starts at t = 1: not reached within 0.9.
        assert!(!ray_hits_aabb(&o, &Vector3::x(), &lo, &hi, 0.9));
        assert!(!ray_hits_aabb(&o, &-Vector3::x(), &lo, &hi, 10.0));
        // Parallel to the y and z slabs, inside them / outside them.
        assert!(ray_hits_aabb(
            &Point3::new(0.0, 0.5, 0.5),
            &Vector3::x(),
            &lo,
            &hi,
            10.0
        ));
        assert!(!ray_hits_aabb(
            &Point3::new(0.0, 1.5, 0.0),
            &Vector3::x(),
            &lo,
            &hi,
            10.0
        ));
        // Origin inside the box: met at t = 0.
        assert!(ray_hits_aabb(
            &Point3::new(1.5, 0.0, 0.0),
            &Vector3::y(),
            &lo,
            &hi,
            0.0
        ));
        // An empty box is never met.
        assert!(!ray_hits_aabb(&o, &Vector3::x(), &hi, &lo, 10.0));
    }

    fn coord() -> impl Strategy<Value = f64> {
        -2.0..2.0f64
    }

    fn point() -> impl Strategy<Value = Point3> {
        (coord(), coord(), coord()).prop_map(|(x, y, z)| Point3::new(x, y, z))
    }

    proptest! {
        /// A ray from any origin aimed at a point inside a well-shaped triangle hits it at that
        /// point's distance and barycentric coordinates.
        #[test]
        fn ray_at_an_interior_point_hits_it(
            a in point(), b in point(), c in point(), o in point(),
            u in 0.05..0.9f64, f in 0.05..0.95f64,
        ) {
            let n = (b - a).cross(&(c - a));
            // Well-shaped triangle, origin well off its plane.
            prop_assume!(n.norm() > 0.2);
            let nn = n.normalize();
            prop_assume!((o - a).dot(&nn).abs() > 0.1);
            let v = (1.0 - u) * f;
            let target = Point3::from(a.coords * (1.0 - u - v) + b.coords * u + c.coords * v);
            let d = (target - o).normalize();
            prop_assume!(d.dot(&nn).abs() > 0.05);
            let h = ray_triangle(&o, &d, &a, &b, &c).expect("hit");
            prop_assert!((h.t - (target - o).norm()).abs() < 1e-9);
            prop_assert!((h.u - u).abs() < 1e-7 && (h.v - v).abs() < 1e-7);
        }

        /// A ray aimed at a point inside a box meets it within that distance, and not before
        /// the distance to the box's nearest point.
        #[test]
        fn slab_agrees_with_the_box_geometry(lo in point(), ext in (0.1..1.0f64, 0.1..1.0f64, 0.1..1.0f64),
                                             o in point(), s in (0.0..1.0f64, 0.0..1.0f64, 0.0..1.0f64)) {
            let hi = lo + Vector3::new(ext.0, ext.1, ext.2);
            let target = Point3::new(lo.x + s.0 * ext.0, lo.y + s.1 * ext.1, lo.z + s.2 * ext.2);
            let to = target - o;
            prop_assume!(to.norm() > 1e-3);
            let d = to.normalize();
            prop_assert!(ray_hits_aabb(&o, &d, &lo, &hi, to.norm() + 1e-9));
            // Nearest point of the box to the origin.
            let near = o.coords.sup(&lo.coords).inf(&hi.coords);
            let gap = (near - o.coords).norm();
            prop_assume!(gap > 1e-3);
            // Every point of the box is at least `gap` away.
            prop_assert!(!ray_hits_aabb(&o, &d, &lo, &hi, gap - 1e-6));
        }
    }
}
