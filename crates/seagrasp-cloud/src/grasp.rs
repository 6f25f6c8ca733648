//! The grasp pose. Paper 2 (§5.3) takes the grasp from its ref. [29] and only specifies the
//! approach: "a pose aligned with the grasping pose but at a safe distance along the z of the
//! grasping pose (approximately 20 cm)". seagrasp does what model-based grasping does (e.g.
//! GraspIt!-style precomputed grasp databases; MoveIt's grasp pipelines): grasp frames
//! attached to the object model, mapped through the estimated pose, filtered by approach
//! constraints and reachability, best first.
//!
//! Grasp-frame convention: origin at the centre between the jaws, **z the approach
//! direction** (pointing into the object), **y the jaws' closing direction**, x = y × z (along
//! the neck for [`neck_grasp_frames`]).

use crate::{check_finite, CloudError, Pose, Vector3};
use nalgebra::{Matrix3, Rotation3, Translation3, UnitQuaternion};

/// Paper 2 §5.3's safe distance of the pre-grasp pose, metres.
pub const PRE_GRASP_BACK_OFF_M: f64 = 0.2;

/// Grasp frames (`object_from_grasp`) around a cylindrical neck about the object's x axis at
/// `centre_x_m`: `count` approach directions evenly spaced about the axis, each z pointing
/// radially in onto the axis, x along +x, the jaws closing across the neck (y). For the
/// simulator's amphora the neck is x = 0.57–0.65 m (centre 0.61 m), radius 0.045 m.
pub fn neck_grasp_frames(centre_x_m: f64, count: usize) -> Vec<Pose> {
    (0..count)
        .map(|k| {
            let a = 2.0 * std::f64::consts::PI * k as f64 / count as f64;
            let z = -Vector3::new(0.0, a.cos(), a.sin());
            let x = Vector3::x();
            let y = z.cross(&x);
            let r = Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[x, y, z]));
            Pose::from_parts(
                Translation3::new(centre_x_m, 0.0, 0.0),
                UnitQuaternion::from_rotation_matrix(&r),
            )
        })
        .collect()
}

/// Approach constraints of [`choose_grasp`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GraspConstraints {
    /// The world's up direction (away from the floor: +z in seagrasp's z-up world; −z in NED).
    pub up: Vector3,
    /// Largest angle between the approach (grasp z) and straight down (−up), radians.
    pub max_tilt_rad: f64,
}

impl Default for GraspConstraints {
    fn default() -> Self {
        Self {
            up: Vector3::z(),
            max_tilt_rad: 60f64.to_radians(),
        }
    }
}

/// The chosen grasp.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GraspChoice {
    /// Index into the candidate frames.
    pub index: usize,
    /// `world_from_grasp`.
    pub pose: Pose,
    /// Angle between its approach and straight down, radians.
    pub tilt_rad: f64,
}

/// The candidate grasp (`object_from_grasp`, mapped by `world_from_object`) closest to an
/// approach from above among those within the tilt limit that `reachable` accepts (the
/// caller's IK check on the world pose); ties go to the lower index.
///
/// # Errors
/// [`CloudError::InvalidParameter`] for a zero or non-finite `up` or a bad tilt,
/// [`CloudError::NoGrasp`] when no candidate qualifies.
pub fn choose_grasp(
    world_from_object: &Pose,
    object_from_grasps: &[Pose],
    constraints: &GraspConstraints,
    mut reachable: impl FnMut(&Pose) -> bool,
) -> Result<GraspChoice, CloudError> {
    check_finite("choose_grasp up", &[nalgebra::Point3::from(constraints.up)])?;
    let Some(up) = constraints.up.try_normalize(1e-12) else {
        return Err(CloudError::InvalidParameter {
            name: "up",
            value: format!("{:?}", constraints.up),
            reason: "must be non-zero",
        });
    };
    if !(constraints.max_tilt_rad >= 0.0 && constraints.max_tilt_rad.is_finite()) {
        return Err(CloudError::InvalidParameter {
            name: "max_tilt_rad",
            value: constraints.max_tilt_rad.to_string(),
            reason: "must be non-negative and finite",
        });
    }
    let mut best: Option<GraspChoice> = None;
    let mut within = 0;
    for (index, g) in object_from_grasps.iter().enumerate() {
        let pose = world_from_object * g;
        let z = pose.rotation * Vector3::z();
        let tilt_rad = z.dot(&(-up)).clamp(-1.0, 1.0).acos();
        if tilt_rad > constraints.max_tilt_rad {
            continue;
        }
        within += 1;
        if best.is_some_and(|b| b.tilt_rad <= tilt_rad) || !reachable(&pose) {
            continue;
        }
        best = Some(GraspChoice {
            index,
            pose,
            tilt_rad,
        });
    }
    best.ok_or_else(|| CloudError::NoGrasp {
        reason: format!(
            "{} candidates, {within} within {:.1}° of straight down, none reachable",
            object_from_grasps.len(),
            constraints.max_tilt_rad.to_degrees()
        ),
    })
}

/// The pre-grasp pose: `grasp` moved back along its own z (the approach) by `back_off_m`
/// (paper 2 §5.3: about [`PRE_GRASP_BACK_OFF_M`]): `grasp · Translation(0, 0, −back_off_m)`.
pub fn pre_grasp(grasp: &Pose, back_off_m: f64) -> Pose {
    grasp * Translation3::new(0.0, 0.0, -back_off_m)
}
