//! Rays and planes.

use crate::{GeometryError, Point3, Pose, UnitVector3, Vector3};
use nalgebra::Unit;

/// Below this |cos| between a ray and a plane normal, the two are reported as parallel.
pub const PARALLEL_TOLERANCE: f64 = 1e-12;

/// A half-line `origin + t * direction`, `t ≥ 0`, with a unit direction.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ray {
    /// Start point, metres.
    pub origin: Point3,
    /// Unit direction.
    pub direction: UnitVector3,
}

impl Ray {
    /// A ray from `origin` along `direction` (normalised here).
    ///
    /// # Errors
    /// [`GeometryError::ZeroVector`] if `direction` has (near) zero or non-finite length.
    pub fn new(origin: Point3, direction: Vector3) -> Result<Self, GeometryError> {
        let n = direction.norm();
        if !(n.is_finite() && n > 1e-300) {
            return Err(GeometryError::ZeroVector);
        }
        Ok(Self {
            origin,
            direction: Unit::new_unchecked(direction / n),
        })
    }

    /// The point at parameter `t` (metres along the ray).
    pub fn at(&self, t: f64) -> Point3 {
        self.origin + self.direction.into_inner() * t
    }

    /// This ray expressed in another frame: `a_from_b * self` where `self` is in frame `b`.
    pub fn transformed(&self, a_from_b: &Pose) -> Self {
        Self {
            origin: a_from_b * self.origin,
            direction: a_from_b.rotation * self.direction,
        }
    }

    /// Closest distance from `p` to the ray's supporting line.
    pub fn distance_to_point(&self, p: &Point3) -> f64 {
        let v = p - self.origin;
        (v - self.direction.into_inner() * v.dot(&self.direction)).norm()
    }
}

/// The plane `{x : n·x = offset}` with unit normal `n`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Plane {
    /// Unit normal.
    pub normal: UnitVector3,
    /// Signed distance of the plane from the origin along `normal`, metres.
    pub offset_m: f64,
}

impl Plane {
    /// The plane through `point` with normal `normal` (normalised here).
    ///
    /// # Errors
    /// [`GeometryError::ZeroVector`] if `normal` is (near) zero.
    pub fn from_point_normal(point: &Point3, normal: &Vector3) -> Result<Self, GeometryError> {
        let n = normal.norm();
        if !(n.is_finite() && n > 1e-300) {
            return Err(GeometryError::ZeroVector);
        }
        let normal = Unit::new_unchecked(normal / n);
        Ok(Self {
            normal,
            offset_m: normal.dot(&point.coords),
        })
    }

    /// Signed distance of `p` from the plane, positive on the side the normal points to.
    pub fn signed_distance(&self, p: &Point3) -> f64 {
        self.normal.dot(&p.coords) - self.offset_m
    }

    /// Orthogonal projection of `p` onto the plane.
    pub fn project_point(&self, p: &Point3) -> Point3 {
        p - self.normal.into_inner() * self.signed_distance(p)
    }

    /// Ray parameter `t ≥ 0` at which `ray` meets the plane.
    ///
    /// # Errors
    /// [`GeometryError::ParallelRay`] when the ray is parallel to the plane,
    /// [`GeometryError::BehindRay`] when the plane is behind the origin.
    pub fn intersect_ray(&self, ray: &Ray) -> Result<f64, GeometryError> {
        let cos_angle = self.normal.dot(&ray.direction);
        if cos_angle.abs() < PARALLEL_TOLERANCE {
            return Err(GeometryError::ParallelRay { cos_angle });
        }
        let t = -self.signed_distance(&ray.origin) / cos_angle;
        if t < 0.0 {
            return Err(GeometryError::BehindRay { t });
        }
        Ok(t)
    }

    /// This plane expressed in another frame: `a_from_b * self` where `self` is in frame `b`.
    pub fn transformed(&self, a_from_b: &Pose) -> Self {
        let normal = a_from_b.rotation * self.normal;
        let p = a_from_b * Point3::from(self.normal.into_inner() * self.offset_m);
        Self {
            normal,
            offset_m: normal.dot(&p.coords),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn ray_hits_plane_at_hand_computed_point() {
        // Plane z = 2, ray from (1, 1, 0) towards (1, 1, 1) + (1, 0, 1): direction (1,0,1)/√2.
        let plane = Plane::from_point_normal(&Point3::new(0.0, 0.0, 2.0), &Vector3::z()).unwrap();
        let ray = Ray::new(Point3::new(1.0, 1.0, 0.0), Vector3::new(1.0, 0.0, 1.0)).unwrap();
        let t = plane.intersect_ray(&ray).unwrap();
        assert_relative_eq!(t, 2.0 * 2f64.sqrt(), epsilon = 1e-12);
        assert_relative_eq!(ray.at(t), Point3::new(3.0, 1.0, 2.0), epsilon = 1e-12);
    }

    #[test]
    fn parallel_and_behind_are_errors() {
        let plane = Plane::from_point_normal(&Point3::new(0.0, 0.0, 2.0), &Vector3::z()).unwrap();
        let par = Ray::new(Point3::origin(), Vector3::x()).unwrap();
        assert!(matches!(
            plane.intersect_ray(&par),
            Err(GeometryError::ParallelRay { .. })
        ));
        let away = Ray::new(Point3::origin(), -Vector3::z()).unwrap();
        assert!(matches!(
            plane.intersect_ray(&away),
            Err(GeometryError::BehindRay { .. })
        ));
        assert_eq!(
            Ray::new(Point3::origin(), Vector3::zeros()),
            Err(GeometryError::ZeroVector)
        );
    }

    #[test]
    fn transformed_plane_keeps_transformed_points_on_it() {
        let plane =
            Plane::from_point_normal(&Point3::new(0.3, -0.2, 1.0), &Vector3::new(0.2, 0.1, 1.0))
                .unwrap();
        let pose = Pose::new(Vector3::new(0.5, -1.0, 2.0), Vector3::new(0.1, 0.7, -0.3));
        let p = plane.project_point(&Point3::new(3.0, 2.0, 1.0));
        assert!(plane.signed_distance(&p).abs() < 1e-12);
        assert!(plane.transformed(&pose).signed_distance(&(pose * p)).abs() < 1e-12);
    }
}
