//! Mirror reflection and Snell refraction through flat interfaces.
//!
//! These are the primitives of the ray-based scanner model of paper 2 (§3.1): a laser ray is
//! reflected by the galvanometer mirror and refracted twice by each flat viewport
//! (air → port material → water); a camera pixel's ray is refracted twice by the camera port.

use crate::{GeometryError, Plane, Ray, UnitVector3};
use nalgebra::Unit;

/// Mirror reflection of direction `d` about a plane with (either-facing) unit normal `n`:
/// `r = d − 2 (d·n) n`.
pub fn reflect(d: &UnitVector3, n: &UnitVector3) -> UnitVector3 {
    let r = d.into_inner() - n.into_inner() * (2.0 * d.dot(n));
    Unit::new_normalize(r)
}

/// Snell refraction of unit direction `d` crossing an interface with unit normal `n` (either
/// orientation) from a medium of index `n_from` into one of index `n_to`.
///
/// Vector form of Snell's law: with `η = n_from / n_to` and `cos θᵢ = −d·n` (normal facing the
/// incoming ray), `t = η d + (η cos θᵢ − √(1 − η² (1 − cos² θᵢ))) n`.
///
/// # Errors
/// [`GeometryError::TotalInternalReflection`] when the square root's argument is negative;
/// [`GeometryError::InvalidParameter`] for a non-positive or non-finite index.
pub fn refract(
    d: &UnitVector3,
    n: &UnitVector3,
    n_from: f64,
    n_to: f64,
) -> Result<UnitVector3, GeometryError> {
    for (name, value) in [("n_from", n_from), ("n_to", n_to)] {
        if !(value.is_finite() && value > 0.0) {
            return Err(GeometryError::InvalidParameter {
                name,
                value,
                reason: "refractive index must be positive and finite",
            });
        }
    }
    let mut normal = n.into_inner();
    let mut cos_i = -normal.dot(d);
    if cos_i < 0.0 {
        normal = -normal;
        cos_i = -cos_i;
    }
    let eta = n_from / n_to;
    let k = 1.0 - eta * eta * (1.0 - cos_i * cos_i);
    if k < 0.0 {
        return Err(GeometryError::TotalInternalReflection {
            n_from,
            n_to,
            incidence_rad: cos_i.clamp(-1.0, 1.0).acos(),
        });
    }
    let t = d.into_inner() * eta + normal * (eta * cos_i - k.sqrt());
    Ok(Unit::new_normalize(t))
}

/// A flat interface between two media: a plane and the refractive indices on either side.
/// `n_front` is the index on the side the plane normal points to, `n_back` the other side.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FlatInterface {
    /// The interface plane.
    pub plane: Plane,
    /// Refractive index on the side the normal points to.
    pub n_front: f64,
    /// Refractive index on the opposite side.
    pub n_back: f64,
}

impl FlatInterface {
    /// Intersects `ray` with the interface and refracts it into the medium on the far side.
    /// Returns the refracted ray starting at the intersection point.
    ///
    /// # Errors
    /// Ray–plane failures ([`GeometryError::ParallelRay`], [`GeometryError::BehindRay`]) and
    /// [`GeometryError::TotalInternalReflection`].
    pub fn refract_ray(&self, ray: &Ray) -> Result<Ray, GeometryError> {
        let t = self.plane.intersect_ray(ray)?;
        // The ray travels against the normal when it starts on the front side.
        let (n_from, n_to) = if self.plane.normal.dot(&ray.direction) < 0.0 {
            (self.n_front, self.n_back)
        } else {
            (self.n_back, self.n_front)
        };
        let direction = refract(&ray.direction, &self.plane.normal, n_from, n_to)?;
        Ok(Ray {
            origin: ray.at(t),
            direction,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Point3, Vector3};
    use proptest::prelude::*;

    fn unit(x: f64, y: f64, z: f64) -> UnitVector3 {
        Unit::new_normalize(Vector3::new(x, y, z))
    }

    #[test]
    fn snell_hand_computed_air_to_water() {
        // 30° incidence from air (1.0) into water (1.333): sin θt = 0.5 / 1.333.
        let d = unit(30f64.to_radians().sin(), 0.0, -(30f64.to_radians().cos()));
        let t = refract(&d, &Vector3::z_axis(), 1.0, 1.333).unwrap();
        let sin_t = t.x.hypot(t.y);
        assert!((sin_t - 0.5 / 1.333).abs() < 1e-12);
        assert!(t.z < 0.0);
    }

    #[test]
    fn total_internal_reflection_is_an_error() {
        // 60° from glass (1.5) into air: sin θt = 1.5 · 0.866 > 1.
        let d = unit(60f64.to_radians().sin(), 0.0, -(60f64.to_radians().cos()));
        let err = refract(&d, &Vector3::z_axis(), 1.5, 1.0).unwrap_err();
        assert!(matches!(err, GeometryError::TotalInternalReflection { .. }));
    }

    #[test]
    fn reflect_hand_computed() {
        let r = reflect(&unit(1.0, 0.0, -1.0), &Vector3::z_axis());
        assert!((r.into_inner() - unit(1.0, 0.0, 1.0).into_inner()).norm() < 1e-15);
    }

    #[test]
    fn slab_with_equal_indices_is_transparent() {
        let plane = Plane::from_point_normal(&Point3::new(0.0, 0.0, 1.0), &Vector3::z()).unwrap();
        let iface = FlatInterface {
            plane,
            n_front: 1.0,
            n_back: 1.0,
        };
        let ray = Ray::new(Point3::origin(), Vector3::new(0.2, 0.3, 1.0)).unwrap();
        let out = iface.refract_ray(&ray).unwrap();
        assert!((out.direction.into_inner() - ray.direction.into_inner()).norm() < 1e-15);
        assert!(out.origin.z - 1.0 < 1e-15);
    }

    proptest! {
        #[test]
        fn refraction_is_reversible_and_obeys_snell(
            dx in -1.0f64..1.0, dy in -1.0f64..1.0,
            nx in -0.3f64..0.3, ny in -0.3f64..0.3,
            n1 in 1.0f64..1.6, n2 in 1.0f64..1.6,
        ) {
            let d = unit(dx, dy, -1.0);
            let n = unit(nx, ny, 1.0);
            match refract(&d, &n, n1, n2) {
                Ok(t) => {
                    prop_assert!((t.norm() - 1.0).abs() < 1e-12);
                    // Snell: n1 sin θi = n2 sin θt.
                    let sin_i = d.cross(&n).norm();
                    let sin_t = t.cross(&n).norm();
                    prop_assert!((n1 * sin_i - n2 * sin_t).abs() < 1e-10);
                    // Coplanar with d and n.
                    prop_assert!(t.dot(&d.cross(&n)).abs() < 1e-10);
                    // Reversibility: the reversed refracted ray comes back along -d.
                    let back = refract(&Unit::new_unchecked(-t.into_inner()), &n, n2, n1).unwrap();
                    prop_assert!((back.into_inner() + d.into_inner()).norm() < 1e-9);
                }
                Err(GeometryError::TotalInternalReflection { .. }) => {
                    let sin_i = d.cross(&n).norm();
                    prop_assert!(n1 * sin_i > n2 - 1e-12);
                }
                Err(e) => prop_assert!(false, "unexpected {e}"),
            }
        }

        #[test]
        fn reflection_is_an_involution(dx in -1.0f64..1.0, dy in -1.0f64..1.0, nx in -1.0f64..1.0) {
            let d = unit(dx, dy, -1.0);
            let n = unit(nx, 0.5, 1.0);
            let r = reflect(&d, &n);
            prop_assert!((r.norm() - 1.0).abs() < 1e-12);
            prop_assert!((reflect(&r, &n).into_inner() - d.into_inner()).norm() < 1e-12);
            prop_assert!((r.dot(&n) + d.dot(&n)).abs() < 1e-12);
        }
    }
}
