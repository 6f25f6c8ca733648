//! # seagrasp-geometry
//!
//! Small, documented geometric building blocks shared by every other seagrasp crate:
//!
//! * [`Pose`] (an `nalgebra::Isometry3<f64>`) and frame conventions ([`frames`]),
//! * [`Ray`] and [`Plane`] with ray–plane intersection that reports parallel rays,
//! * mirror reflection and Snell refraction through flat interfaces ([`optics`]), where total
//!   internal reflection is an error value, never a NaN,
//! * camera models ([`camera`]): pinhole intrinsics with Brown–Conrady distortion (k1, k2, k3,
//!   p1, p2, OpenCV's convention), `project` and an iterative `unproject` that reports
//!   non-convergence,
//! * ray casting primitives ([`raycast`]): the ray–box slab test and Möller–Trumbore
//!   ray–triangle intersection,
//! * capsules against half-spaces, boxes and spheres ([`shapes`]): signed distances and
//!   penetration depths,
//! * run-time selection of AVX2 for vectorised loops ([`simd`]), shared by the renderer and
//!   the detector.
//!
//! All lengths are metres, all angles radians.

pub mod camera;
pub mod cause;
pub mod frames;
pub mod image_box;
pub mod optics;
pub mod ray;
pub mod raycast;
pub mod shapes;
pub mod simd;

pub use camera::{BrownConrady, CameraModel, PinholeIntrinsics};
pub use cause::Cause;
pub use image_box::BoxPx;
pub use optics::{reflect, refract, FlatInterface};
pub use ray::{Plane, Ray};
pub use raycast::{ray_hits_aabb, ray_triangle, TriangleHit};

pub use nalgebra;

/// A rigid transform (rotation + translation), metres. `a_from_b` maps coordinates in frame `b`
/// into frame `a`, as in Pinocchio's `oMi` notation.
pub type Pose = nalgebra::Isometry3<f64>;
/// A 3-D point in metres.
pub type Point3 = nalgebra::Point3<f64>;
/// A 3-D vector.
pub type Vector3 = nalgebra::Vector3<f64>;
/// A unit-length 3-D vector.
pub type UnitVector3 = nalgebra::Unit<nalgebra::Vector3<f64>>;
/// A 2-D point (pixels or normalised image coordinates, as documented where used).
pub type Point2 = nalgebra::Point2<f64>;

/// Everything that can go wrong in this crate's functions.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum GeometryError {
    /// A ray is parallel to a plane (|cos| below the tolerance), so they do not meet at one point.
    #[error("ray is parallel to the plane (cos of angle to normal = {cos_angle:e})")]
    ParallelRay {
        /// Cosine between the ray direction and the plane normal.
        cos_angle: f64,
    },
    /// The plane lies behind the ray's origin.
    #[error("plane is behind the ray origin (t = {t} m)")]
    BehindRay {
        /// Signed ray parameter of the intersection, metres.
        t: f64,
    },
    /// Snell's law has no real solution: the ray is reflected back at the interface.
    #[error(
        "total internal reflection going from n = {n_from} to n = {n_to} at incidence {incidence_rad} rad"
    )]
    TotalInternalReflection {
        /// Refractive index on the incident side.
        n_from: f64,
        /// Refractive index on the far side.
        n_to: f64,
        /// Angle of incidence, radians.
        incidence_rad: f64,
    },
    /// A point is on or behind the camera's image plane and has no projection.
    #[error("point is behind the camera (z = {z_m} m in the optical frame)")]
    BehindCamera {
        /// Depth of the point along the optical axis, metres.
        z_m: f64,
    },
    /// Iterative undistortion did not converge.
    #[error("undistortion did not converge after {iterations} iterations (residual {residual:e})")]
    UndistortNotConverged {
        /// Iterations performed.
        iterations: usize,
        /// Remaining residual in normalised image units.
        residual: f64,
    },
    /// The distorted point lies beyond the fold of the distortion model, where no ray maps to it.
    #[error("distorted point ({xd}, {yd}) lies beyond the fold of the distortion model")]
    UndistortBeyondFold {
        /// Distorted normalised x.
        xd: f64,
        /// Distorted normalised y.
        yd: f64,
    },
    /// A vector that must be non-zero had (near) zero length.
    #[error("zero-length vector where a direction is required")]
    ZeroVector,
    /// A parameter is out of its valid range.
    #[error("invalid {name} = {value}: {reason}")]
    InvalidParameter {
        /// Parameter name.
        name: &'static str,
        /// The value given.
        value: f64,
        /// Why it is invalid.
        reason: &'static str,
    },
}
