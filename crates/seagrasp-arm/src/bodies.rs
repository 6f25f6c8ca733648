//! The arm as capsules: what the simulator's referee checks for contact and the grasp planner
//! keeps clear of the floor and the object, one shape for both.
//!
//! From the frames of a forward-kinematics pass ([`crate::ArmData::frames`]):
//! - `link k`: one capsule between consecutive distinct frame origins, from frame 0 up to the
//!   frame of the gripper row (the way `seagrasp-plan`'s `PlanningRobot` sees an arm), radius
//!   [`BodyGeometry::link_radius_m`];
//! - `palm`: from there to the hinge (the gripper row's frame moved along its z by the row's
//!   `d`: the hinge frame H of the simulator's jaws);
//! - `fixed finger`, `moving finger`: a plate from the hinge to
//!   [`BodyGeometry::finger_length_m`] along its polar angle about H's z (0, and the opening
//!   angle), [`BodyGeometry::finger_width_m`] wide along the hinge and
//!   [`BodyGeometry::finger_thickness_m`] thick: three capsules (its two long edges and its
//!   centre line) of half that thickness.

use crate::{ArmModel, DhVariable};
use nalgebra::{Isometry3, Point3, Vector3};
use seagrasp_geometry::shapes::Capsule;
use seagrasp_geometry::Pose;

/// The dimensions the bodies are built with.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BodyGeometry {
    /// Radius of every link capsule and of the palm, metres (0.03: the radius
    /// `seagrasp-experiments`' SeaArm-2 planning problem gives every link).
    pub link_radius_m: f64,
    /// Hinge to fingertip, metres (SeaArm-2: 0.10, `seagrasp_sim::grasp::JawGeometry`).
    pub finger_length_m: f64,
    /// Width of a finger along the hinge, metres (SeaArm-2: 0.03, likewise).
    pub finger_width_m: f64,
    /// Thickness of a finger plate, metres (0.006: seagrasp's assumption, the jaws' geometry
    /// gives only length and width).
    pub finger_thickness_m: f64,
}

impl Default for BodyGeometry {
    fn default() -> Self {
        Self {
            link_radius_m: 0.03,
            finger_length_m: 0.10,
            finger_width_m: 0.03,
            finger_thickness_m: 0.006,
        }
    }
}

/// Which part of the arm a body is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum BodyKind {
    /// The `k`-th link capsule (1-based, from frame 0).
    Link(usize),
    /// From the gripper row's frame to the hinge.
    Palm,
    /// The finger at polar angle 0 about the hinge.
    FixedFinger,
    /// The finger at the opening angle.
    MovingFinger,
}

impl BodyKind {
    /// A finger (which may touch the object it closes on).
    pub fn is_finger(self) -> bool {
        matches!(self, Self::FixedFinger | Self::MovingFinger)
    }

    /// `"link k"`, `"palm"`, `"fixed finger"` or `"moving finger"`.
    pub fn label(self) -> String {
        match self {
            Self::Link(k) => format!("link {k}"),
            Self::Palm => "palm".into(),
            Self::FixedFinger => "fixed finger".into(),
            Self::MovingFinger => "moving finger".into(),
        }
    }
}

/// One body: what it is and its capsules.
#[derive(Debug, Clone, PartialEq)]
pub struct Body {
    /// Which part.
    pub kind: BodyKind,
    /// Its capsules, in the frame of `world_from_base` given to [`arm_bodies`].
    pub capsules: Vec<Capsule>,
}

/// The hinge frame H: the gripper row's frame moved along its z by the row's `d` (0 for a URDF
/// row; `None` for an arm without a gripper row or frames too few).
pub fn hinge_frame(model: &ArmModel, frames: &[Pose]) -> Option<Pose> {
    let row = gripper_row(model)?;
    let f = frames.get(row)?;
    Some(f * Isometry3::translation(0.0, 0.0, model.rows[row].as_dh().map_or(0.0, |r| r.d_m)))
}

fn gripper_row(model: &ArmModel) -> Option<usize> {
    model
        .rows
        .iter()
        .position(|row| matches!(row.variable(), DhVariable::Gripper { .. }))
}

/// The arm's bodies (module docs) from `frames` (base frame, as
/// [`crate::ArmData::frames`] holds them), placed by `world_from_base`; the palm and the
/// fingers only when the arm has a gripper row and `gripper_angle_rad` is given (the jaws'
/// opening).
pub fn arm_bodies(
    model: &ArmModel,
    frames: &[Pose],
    world_from_base: &Pose,
    gripper_angle_rad: Option<f64>,
    geometry: &BodyGeometry,
) -> Vec<Body> {
    let r = geometry.link_radius_m;
    let row = gripper_row(model);
    let last = row.unwrap_or(frames.len().saturating_sub(1));
    let origin = |k: usize| world_from_base * Point3::from(frames[k].translation.vector);
    let mut bodies = Vec::with_capacity(frames.len() + 3);
    if frames.is_empty() {
        return bodies;
    }
    let mut prev = origin(0);
    let mut links = 0;
    for k in 1..=last.min(frames.len() - 1) {
        let p = origin(k);
        if (p - prev).norm() > 1e-6 {
            links += 1;
            bodies.push(Body {
                kind: BodyKind::Link(links),
                capsules: vec![Capsule {
                    a: prev,
                    b: p,
                    radius_m: r,
                }],
            });
            prev = p;
        }
    }
    let (Some(angle), Some(hinge)) = (gripper_angle_rad, hinge_frame(model, frames)) else {
        return bodies;
    };
    let hinge = world_from_base * hinge;
    let h = hinge * Point3::origin();
    if (h - prev).norm() > 1e-6 {
        bodies.push(Body {
            kind: BodyKind::Palm,
            capsules: vec![Capsule {
                a: prev,
                b: h,
                radius_m: r,
            }],
        });
    }
    let t = geometry.finger_thickness_m / 2.0;
    let z = hinge.rotation * Vector3::z();
    let edge = z * (geometry.finger_width_m / 2.0 - t).max(0.0);
    for (kind, phi) in [
        (BodyKind::FixedFinger, 0.0),
        (BodyKind::MovingFinger, angle),
    ] {
        let dir = hinge.rotation * Vector3::new(phi.cos(), phi.sin(), 0.0);
        let tip = h + dir * geometry.finger_length_m;
        let capsules = [edge, -edge, Vector3::zeros()]
            .iter()
            .map(|e| Capsule {
                a: h + e,
                b: tip + e,
                radius_m: t,
            })
            .collect();
        bodies.push(Body { kind, capsules });
    }
    bodies
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{forward_kinematics, ArmData};

    #[test]
    fn seaarm2_has_its_links_a_palm_and_two_fingers_of_the_jaws_length() {
        let m = ArmModel::seaarm2();
        let mut data = ArmData::new(&m);
        forward_kinematics(&m, &mut data, &[0.3, 0.5, -1.2, 0.4], 0.8).unwrap();
        let g = BodyGeometry::default();
        let bodies = arm_bodies(&m, data.frames(), &Pose::identity(), Some(0.8), &g);
        let kinds: Vec<_> = bodies.iter().map(|b| b.kind).collect();
        assert!(matches!(kinds[0], BodyKind::Link(1)));
        assert_eq!(kinds[kinds.len() - 3], BodyKind::Palm);
        assert_eq!(kinds[kinds.len() - 2], BodyKind::FixedFinger);
        assert_eq!(kinds[kinds.len() - 1], BodyKind::MovingFinger);
        // Each finger's centre line is the finger length long, starts at the hinge, and the
        // two fingers are 0.8 rad apart.
        let hinge = hinge_frame(&m, data.frames()).unwrap();
        let h = hinge * Point3::origin();
        let fixed = &bodies[kinds.len() - 2].capsules[2];
        let moving = &bodies[kinds.len() - 1].capsules[2];
        assert!((fixed.b - fixed.a).norm() - 0.10 < 1e-12);
        assert!((fixed.a - h).norm() < 1e-12 && (moving.a - h).norm() < 1e-12);
        let cos = (fixed.b - h).normalize().dot(&(moving.b - h).normalize());
        assert!((cos.acos() - 0.8).abs() < 1e-9);
        // The link chain is connected: each link starts where the previous one ends.
        for w in bodies.windows(2).take(kinds.len() - 3) {
            assert!((w[0].capsules[0].b - w[1].capsules[0].a).norm() < 1e-12);
        }
        // Without a gripper angle: links only.
        let links = arm_bodies(&m, data.frames(), &Pose::identity(), None, &g);
        assert_eq!(links.len(), kinds.len() - 3);
    }
}
