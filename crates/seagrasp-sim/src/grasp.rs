//! Judging a grasp from geometry.
//!
//! The simulator decides whether the gripper holds an object the way a referee with the papers'
//! motion capture would: from the poses of the gripper and the object and the object's mesh.
//!
//! ## The gripper's jaws
//! SeaArm-2's gripper has one fixed and one moving finger on a common hinge: the hinge axis is
//! DH frame 9's z axis, offset by row 10's `d` along it (the **hinge frame** H). In H the fixed
//! finger lies along +x (polar angle φ = 0 about z) and the moving finger at φ = g, the
//! opening angle; both reach from `finger_inner_m` to `finger_length_m` from the hinge and are
//! `finger_width_m` wide along the hinge. Frame 10 (Table II: θ = g/2, a = 40 mm) is the point
//! midway between them, so its x axis bisects the jaws (the approach direction) and its y axis
//! is the hinge. The gap between the fingertips is `2 L sin(g/2)` ([`JawGeometry::gap_m`]).
//!
//! ## The rule
//! Sample the object's surface (every 5 mm) in H and keep the points within the fingers' reach
//! (`finger_inner_m ≤ r ≤ finger_length_m`, `|z| ≤ finger_width_m / 2`). The object is **between
//! the fingers** if there are such points and all of them lie in the open sector
//! `0 ≤ φ ≤ g` (a little tolerance at the fixed finger). Closing pushes it against the fixed
//! finger (the simulator turns it about the hinge with the moving finger), so the fingers meet it
//! at the angle `φ_max − max(φ_min, 0)`
//! ([`GraspCheck::contact_angle_rad`]). The grasp is **aligned** when the angle between the
//! hinge axis and the object's long axis (its x axis, in the plane normal to the approach) is
//! at most `max_misalignment_rad` — jaws closing across a fish's length would not hold it. An
//! aligned object between the fingers, squeezed with at least `min_hold_force_n`, is **held**:
//! it moves with the gripper until the fingers open past the contact angle, then it drops to
//! the floor.

use crate::scene::SceneObject;
use nalgebra::{Point3, Vector3};
use seagrasp_geometry::Pose;
use serde::{Deserialize, Serialize};

/// Dimensions of the jaws.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct JawGeometry {
    /// Hinge to fingertip, metres.
    pub finger_length_m: f64,
    /// Hinge to the start of the fingers' gripping faces, metres.
    pub finger_inner_m: f64,
    /// Width of the fingers along the hinge axis, metres.
    pub finger_width_m: f64,
    /// Largest angle between hinge axis and the object's long axis that still holds, radians.
    pub max_misalignment_rad: f64,
    /// Smallest squeezing force that holds an object, newtons.
    pub min_hold_force_n: f64,
}

impl Default for JawGeometry {
    fn default() -> Self {
        Self {
            finger_length_m: 0.10,
            finger_inner_m: 0.015,
            finger_width_m: 0.03,
            max_misalignment_rad: 25f64.to_radians(),
            min_hold_force_n: 2.0,
        }
    }
}

impl JawGeometry {
    /// Gap between the fingertips at opening angle `angle_rad`, metres.
    pub fn gap_m(&self, angle_rad: f64) -> f64 {
        2.0 * self.finger_length_m * (angle_rad.max(0.0) / 2.0).sin()
    }

    /// The opening angle at which the gap is `gap_m` (`None` if wider than the jaws can open
    /// at 180°).
    pub fn angle_for_gap(&self, gap_m: f64) -> Option<f64> {
        let s = gap_m / (2.0 * self.finger_length_m);
        (0.0..=1.0).contains(&s).then(|| 2.0 * s.asin())
    }
}

/// The geometric verdict on one object.
#[derive(Debug, Clone, PartialEq)]
pub struct GraspCheck {
    /// Part of the object lies within the fingers' reach.
    pub in_reach: bool,
    /// All of that part lies inside the open jaws.
    pub between_fingers: bool,
    /// Angular extent of the object in the jaws, `φ_max − max(φ_min, 0)`, radians.
    pub span_rad: f64,
    /// Largest polar angle of the object's points in reach (where the moving finger meets it).
    pub phi_max_rad: f64,
    /// Opening angle at which the fingers close on the object (`Some` when between fingers).
    pub contact_angle_rad: Option<f64>,
    /// Angle between the hinge axis and the object's long axis, radians in [0, π/2].
    pub misalignment_rad: f64,
    /// Within the alignment limit.
    pub aligned: bool,
}

/// Surface sampling step, metres.
const SAMPLE_STEP_M: f64 = 0.005;
/// Tolerance at the fixed finger, radians.
const FIXED_FINGER_TOLERANCE_RAD: f64 = 0.02;
/// How far past the moving finger an object may reach and still count as pushed by it, radians.
pub const PUSH_TOLERANCE_RAD: f64 = 0.05;

/// Whether any point of an object whose mesh has bounding box `aabb` (object frame) and
/// whose pose is `world_from_object` can lie in the fingers' region: the slab
/// `|z| ≤ finger_width_m / 2` of the hinge frame within `finger_length_m` of the hinge axis.
/// Conservative, from the box's corners: `false` only when [`check_grasp`] would find no
/// surface point in reach, so a simulator can skip the sampled check for objects nowhere
/// near the jaws.
pub fn may_reach_fingers(
    jaws: &JawGeometry,
    world_from_hinge: &Pose,
    world_from_object: &Pose,
    aabb: &crate::mesh::Aabb,
) -> bool {
    let hinge_from_object = world_from_hinge.inverse() * world_from_object;
    let mut lo = Vector3::repeat(f64::INFINITY);
    let mut hi = Vector3::repeat(f64::NEG_INFINITY);
    for k in 0..8 {
        let pick = |bit: usize, a: f64, b: f64| if k & bit == 0 { a } else { b };
        let corner = Point3::new(
            pick(1, aabb.min.x, aabb.max.x),
            pick(2, aabb.min.y, aabb.max.y),
            pick(4, aabb.min.z, aabb.max.z),
        );
        let p = hinge_from_object * corner;
        lo = lo.inf(&p.coords);
        hi = hi.sup(&p.coords);
    }
    let half = jaws.finger_width_m / 2.0;
    if lo.z > half || hi.z < -half {
        return false;
    }
    // Distance from the hinge axis (z) to the box's footprint in the hinge's x–y plane.
    let dx = lo.x.max(-hi.x).max(0.0);
    let dy = lo.y.max(-hi.y).max(0.0);
    dx.hypot(dy) <= jaws.finger_length_m
}

/// A strictly increasing function of `atan2(y, x)` over `(−π, π]` (the "diamond angle", in
/// `(−2, 2]`), signed zeros included, for `(x, y) ≠ 0`: comparing it orders directions as
/// their angles do, without a transcendental function.
fn pseudo_angle(y: f64, x: f64) -> f64 {
    let p = x / (x.abs() + y.abs());
    if y.is_sign_negative() {
        p - 1.0
    } else {
        1.0 - p
    }
}

/// Checks `object` against the jaws: `world_from_hinge` is the hinge frame H, `gripper_from_world`
/// orients the alignment test (frame 10), `gripper_angle_rad` the current opening (module docs
/// for the rule).
pub fn check_grasp(
    jaws: &JawGeometry,
    world_from_hinge: &Pose,
    world_from_gripper: &Pose,
    gripper_angle_rad: f64,
    object: &SceneObject,
) -> GraspCheck {
    let hinge_from_object = world_from_hinge.inverse() * object.pose;
    let pts: Vec<Point3<f64>> = object
        .mesh
        .positions
        .iter()
        .map(|v| hinge_from_object * v)
        .collect();
    // The samples with the smallest and largest angle about the hinge, found by a pseudo-angle
    // that increases with `atan2(y, x)` (no libm call per sample); their angles are taken
    // once at the end. Squared radii likewise spare a square root per sample.
    type Extreme = Option<(f64, Point3<f64>)>;
    let (mut lowest, mut highest): (Extreme, Extreme) = (None, None);
    let (inner2, length2) = (jaws.finger_inner_m.powi(2), jaws.finger_length_m.powi(2));
    let mut visit = |p: Point3<f64>| {
        let r2 = p.x * p.x + p.y * p.y;
        if p.z.abs() <= jaws.finger_width_m / 2.0 && r2 >= inner2 && r2 <= length2 {
            let key = pseudo_angle(p.y, p.x);
            if lowest.is_none_or(|(k, _)| key < k) {
                lowest = Some((key, p));
            }
            if highest.is_none_or(|(k, _)| key > k) {
                highest = Some((key, p));
            }
        }
    };
    for t in &object.mesh.triangles {
        let [a, b, c] = t.map(|k| pts[k as usize]);
        // Quick reject: the triangle's bounding sphere misses the fingers' cylinder slab.
        let centre = Point3::from((a.coords + b.coords + c.coords) / 3.0);
        let radius = (a - centre)
            .norm()
            .max((b - centre).norm())
            .max((c - centre).norm());
        if centre.z.abs() > jaws.finger_width_m / 2.0 + radius
            || centre.coords.xy().norm() > jaws.finger_length_m + radius
        {
            continue;
        }
        let longest = (a - b).norm().max((b - c).norm()).max((c - a).norm());
        let n = ((longest / SAMPLE_STEP_M).ceil() as usize).clamp(1, 200);
        for i in 0..=n {
            for j in 0..=(n - i) {
                let (u, v) = (i as f64 / n as f64, j as f64 / n as f64);
                visit(a + (b - a) * u + (c - a) * v);
            }
        }
    }
    let angle = |e: Extreme, none: f64| e.map_or(none, |(_, p)| p.y.atan2(p.x));
    let (phi_min, phi_max) = (
        angle(lowest, f64::INFINITY),
        angle(highest, f64::NEG_INFINITY),
    );
    let in_reach = phi_min.is_finite();
    // The moving finger may already press on it (it pushes the object towards the fixed one).
    let between_fingers = in_reach
        && phi_min >= -FIXED_FINGER_TOLERANCE_RAD
        && phi_max <= gripper_angle_rad + PUSH_TOLERANCE_RAD;
    let span_rad = if in_reach {
        phi_max - phi_min.max(0.0)
    } else {
        0.0
    };
    // Long axis of the object (its x) in frame 10, projected on the plane normal to the
    // approach axis x10; the hinge is y10.
    let gripper_from_object = world_from_gripper.inverse() * object.pose;
    let long = gripper_from_object.rotation * Vector3::x();
    let proj = Vector3::new(0.0, long.y, long.z);
    let misalignment_rad = match proj.try_normalize(1e-9) {
        Some(d) => d.y.abs().clamp(0.0, 1.0).acos(),
        None => std::f64::consts::FRAC_PI_2,
    };
    GraspCheck {
        in_reach,
        between_fingers,
        span_rad,
        phi_max_rad: if in_reach { phi_max } else { 0.0 },
        contact_angle_rad: between_fingers.then_some(span_rad.max(0.0)),
        misalignment_rad,
        aligned: misalignment_rad <= jaws.max_misalignment_rad,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::TriMesh;
    use crate::scene::{Material, ObjectClass};
    use nalgebra::{Isometry3, Translation3, UnitQuaternion};
    use std::sync::Arc;

    fn bar(size: Vector3<f64>, pose: Pose) -> SceneObject {
        SceneObject {
            name: "bar".into(),
            class: ObjectClass::Other,
            mesh: Arc::new(TriMesh::cuboid(size)),
            material: Material::matte([0.5; 3]),
            pose,
            markers: vec![],
            length_m: None,
        }
    }

    /// Hinge frame = world; frame 10 for opening g: rotated g/2 about the hinge (z), x along the
    /// bisector, y = −hinge.
    fn frame10(g: f64) -> Pose {
        Isometry3::from_parts(
            Translation3::identity(),
            UnitQuaternion::from_axis_angle(&Vector3::z_axis(), g / 2.0)
                * UnitQuaternion::from_axis_angle(&Vector3::x_axis(), -std::f64::consts::FRAC_PI_2),
        )
    }

    #[test]
    fn pseudo_angle_orders_directions_as_atan2() {
        let mut dirs: Vec<(f64, f64)> = (0..2000)
            .map(|i| {
                let a =
                    -std::f64::consts::PI + (f64::from(i) + 0.5) * std::f64::consts::TAU / 2000.0;
                let r = 0.01 + 0.1 * f64::from(i % 7);
                (r * a.sin(), r * a.cos())
            })
            .collect();
        dirs.extend([
            (0.0, 1.0),
            (-0.0, 1.0),
            (0.0, -1.0),
            (-0.0, -1.0),
            (1.0, 0.0),
            (-1.0, 0.0),
        ]);
        for &(y1, x1) in &dirs {
            for &(y2, x2) in dirs.iter().step_by(7) {
                let (a1, a2) = (y1.atan2(x1), y2.atan2(x2));
                let (p1, p2) = (pseudo_angle(y1, x1), pseudo_angle(y2, x2));
                if (a1 - a2).abs() > 1e-12 {
                    assert_eq!(a1 < a2, p1 < p2, "({y1}, {x1}) vs ({y2}, {x2})");
                }
            }
        }
        assert_eq!(pseudo_angle(-0.0, -1.0), -2.0);
        assert_eq!(pseudo_angle(0.0, -1.0), 2.0);
    }

    /// The quick test never rejects an object the sampled check finds in reach, and does
    /// reject objects off the fingers' slab or beyond their length.
    #[test]
    fn quick_reach_test_is_conservative() {
        let jaws = JawGeometry::default();
        let hinge = Pose::identity();
        let (mut in_reach, mut rejected) = (0, 0);
        for i in 0..12 {
            for j in 0..12 {
                for k in 0..6 {
                    let t = Vector3::new(
                        -0.15 + 0.3 * f64::from(i) / 11.0,
                        -0.15 + 0.3 * f64::from(j) / 11.0,
                        -0.06 + 0.12 * f64::from(k) / 5.0,
                    );
                    let r = UnitQuaternion::from_euler_angles(
                        0.3 * f64::from(k),
                        0.2 * f64::from(i),
                        0.25 * f64::from(j),
                    );
                    let o = bar(
                        Vector3::new(0.08, 0.02, 0.015),
                        Isometry3::from_parts(Translation3::from(t), r),
                    );
                    let quick = may_reach_fingers(&jaws, &hinge, &o.pose, &o.mesh.aabb());
                    let c = check_grasp(&jaws, &hinge, &frame10(0.8), 0.8, &o);
                    assert!(quick || !c.in_reach, "rejected an object in reach at {t:?}");
                    in_reach += usize::from(c.in_reach);
                    rejected += usize::from(!quick);
                }
            }
        }
        assert!(in_reach > 50, "only {in_reach} poses in reach");
        assert!(rejected > 100, "only {rejected} poses rejected");
    }

    #[test]
    fn gap_formula_and_inverse() {
        let j = JawGeometry::default();
        // 2 · 0.10 · sin(15°) = 0.051764 m at 30°.
        assert!((j.gap_m(30f64.to_radians()) - 0.051_764).abs() < 1e-6);
        let a = j.angle_for_gap(0.05).unwrap();
        assert!((j.gap_m(a) - 0.05).abs() < 1e-12);
        assert!(j.angle_for_gap(0.5).is_none());
    }

    #[test]
    fn a_bar_along_the_hinge_inside_the_jaws_is_graspable_at_its_angular_width() {
        let j = JawGeometry::default();
        let g: f64 = 1.0;
        // A thin bar along the hinge (z), 20 cm long, at radius 5 cm on the bisector, 1 cm
        // square: it spans φ = ±atan(0.005 / 0.045..0.055) about g/2.
        let centre = Vector3::new(0.05 * (g / 2.0).cos(), 0.05 * (g / 2.0).sin(), 0.0);
        let pose = Isometry3::from_parts(
            Translation3::from(centre),
            UnitQuaternion::from_axis_angle(&Vector3::z_axis(), g / 2.0)
                * UnitQuaternion::from_axis_angle(&Vector3::y_axis(), std::f64::consts::FRAC_PI_2),
        );
        let obj = bar(Vector3::new(0.2, 0.01, 0.01), pose);
        let c = check_grasp(&j, &Isometry3::identity(), &frame10(g), g, &obj);
        assert!(c.in_reach && c.between_fingers && c.aligned, "{c:?}");
        // Widest angular extent: the near corners at r = 0.045, half-width 0.005.
        let expected = 2.0 * (0.005f64 / 0.045).atan();
        assert!(
            (c.span_rad - expected).abs() < 0.01,
            "{} vs {expected}",
            c.span_rad
        );
        assert!(c.misalignment_rad < 1e-9);
    }

    #[test]
    fn crossing_outside_or_blocked_objects_are_not() {
        let j = JawGeometry::default();
        let g: f64 = 1.0;
        let on_bisector = Vector3::new(0.05 * (g / 2.0).cos(), 0.05 * (g / 2.0).sin(), 0.0);
        // Long axis across the jaws (along the bisector's normal): misaligned, and it sticks out
        // of the open sector.
        let crossing = bar(
            Vector3::new(0.2, 0.01, 0.01),
            Isometry3::from_parts(
                Translation3::from(on_bisector),
                UnitQuaternion::from_axis_angle(
                    &Vector3::z_axis(),
                    g / 2.0 + std::f64::consts::FRAC_PI_2,
                ),
            ),
        );
        let c = check_grasp(&j, &Isometry3::identity(), &frame10(g), g, &crossing);
        assert!(!c.aligned && !c.between_fingers, "{c:?}");
        // Beyond the fingertips: out of reach.
        let far = bar(
            Vector3::new(0.01, 0.01, 0.2),
            Isometry3::translation(0.2, 0.05, 0.0),
        );
        let c = check_grasp(&j, &Isometry3::identity(), &frame10(g), g, &far);
        assert!(!c.in_reach && c.contact_angle_rad.is_none(), "{c:?}");
        // Behind the fixed finger (φ < 0).
        let behind = bar(
            Vector3::new(0.01, 0.01, 0.2),
            Isometry3::translation(0.05, -0.02, 0.0),
        );
        let c = check_grasp(&j, &Isometry3::identity(), &frame10(g), g, &behind);
        assert!(c.in_reach && !c.between_fingers, "{c:?}");
    }
}
