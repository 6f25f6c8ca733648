//! The validated scanner model and its ray tracing (paper 2, §3.1, Fig. 3): laser rays
//! `r_{α,0} → r_{α,3}`, pixel rays `r_{u,0} → r_{u,2}`, forward projection through the port.

use super::params::*;
use crate::ScannerError;
use nalgebra::Unit;
use seagrasp_geometry::{
    reflect, CameraModel, FlatInterface, GeometryError, Plane, Point2, Point3, Pose, Ray,
    UnitVector3, Vector3,
};

/// The two interfaces of a viewport, inner (air side) first.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct PortInterfaces {
    pub(super) inner: FlatInterface,
    pub(super) outer: FlatInterface,
    /// Zero thickness: both interfaces coincide.
    thin: bool,
}

impl PortInterfaces {
    fn new(p: &Viewport, media: &Media) -> Result<Self, ScannerError> {
        let n = Vector3::from(p.normal);
        let unit = Unit::new_normalize(n);
        let mk = |offset: f64| Plane {
            normal: unit,
            offset_m: offset,
        };
        Ok(Self {
            inner: FlatInterface {
                plane: mk(p.offset_m - p.thickness_m / 2.0),
                n_front: p.n_material,
                n_back: media.n_air,
            },
            outer: FlatInterface {
                plane: mk(p.offset_m + p.thickness_m / 2.0),
                n_front: media.n_water,
                n_back: p.n_material,
            },
            thin: p.thickness_m == 0.0,
        })
    }

    /// Refracts `r1` (inside the port, starting on the inner interface) through the outer
    /// interface. A zero-thickness port refracts in place: the ray already stands on it.
    fn refract_outer(&self, r1: &Ray) -> Result<Ray, GeometryError> {
        if self.thin {
            let n = self.outer.plane.normal;
            let (n_from, n_to) = if n.dot(&r1.direction) < 0.0 {
                (self.outer.n_front, self.outer.n_back)
            } else {
                (self.outer.n_back, self.outer.n_front)
            };
            return Ok(Ray {
                origin: r1.origin,
                direction: seagrasp_geometry::refract(&r1.direction, &n, n_from, n_to)?,
            });
        }
        self.outer.refract_ray(r1)
    }
}

/// The four rays of a laser path: `r_{α,0}` (emitted), `r_{α,1}` (after the mirror), `r_{α,2}`
/// (in the port), `r_{α,3}` (in water), in `{C}`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LaserPath {
    /// `r_{α,0}`, `r_{α,1}`, `r_{α,2}`, `r_{α,3}`.
    pub rays: [Ray; 4],
}

impl LaserPath {
    /// `r_{α,3}`, the ray in water.
    pub fn in_water(&self) -> &Ray {
        &self.rays[3]
    }
}

/// The three rays of a camera path: `r_{u,0}` (in air), `r_{u,1}` (in the port), `r_{u,2}` (in
/// water), in `{C}`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CameraPath {
    /// `r_{u,0}`, `r_{u,1}`, `r_{u,2}`.
    pub rays: [Ray; 3],
}

impl CameraPath {
    /// `r_{u,2}`, the ray in water.
    pub fn in_water(&self) -> &Ray {
        &self.rays[2]
    }
}

/// A validated scanner model with every derived quantity precomputed. Immutable and `Sync`:
/// share it between threads freely.
#[derive(Debug, Clone)]
pub struct Scanner {
    model: ScannerModel,
    camera_from_laser: Pose,
    camera_from_mirror: Pose,
    pub(super) laser_port: PortInterfaces,
    pub(super) camera_port: PortInterfaces,
}

fn trace_err(stage: &'static str) -> impl Fn(GeometryError) -> ScannerError {
    move |source| ScannerError::Trace { stage, source }
}

impl Scanner {
    /// Validates `model` and precomputes its poses and interfaces.
    ///
    /// # Errors
    /// [`ScannerError::InvalidModel`] naming the bad field.
    pub fn new(model: ScannerModel) -> Result<Self, ScannerError> {
        model.validate()?;
        Ok(Self {
            camera_from_laser: model.camera_from_laser.to_pose(),
            camera_from_mirror: model.mirror.camera_from_mirror.to_pose(),
            laser_port: PortInterfaces::new(&model.laser_port, &model.media)?,
            camera_port: PortInterfaces::new(&model.camera_port, &model.media)?,
            model,
        })
    }

    /// The parameters.
    pub fn model(&self) -> &ScannerModel {
        &self.model
    }

    /// The camera.
    pub fn camera(&self) -> &CameraModel {
        &self.model.camera
    }

    /// `{C}t{L}` as an isometry.
    pub fn camera_from_laser(&self) -> &Pose {
        &self.camera_from_laser
    }

    /// `{C}t{M}` as an isometry.
    pub fn camera_from_mirror(&self) -> &Pose {
        &self.camera_from_mirror
    }

    /// The aperture's end angles `(α0, α1)`, radians.
    pub fn alpha_range(&self) -> (f64, f64) {
        let h = self.model.laser.aperture_rad / 2.0;
        (-h, h)
    }

    /// Mirror rotation at `step`: `θ = s ρ`, radians.
    pub fn mirror_angle_rad(&self, step: i32) -> f64 {
        f64::from(step) * self.model.mirror.step_rad
    }

    /// The mirror plane `π_s` at `step` in `{C}`: `n(s)·p = δ` in `{M}`, `n(s) = R_x(sρ) e_z`.
    pub fn mirror_plane(&self, step: i32) -> Plane {
        let th = self.mirror_angle_rad(step);
        let n_m = Vector3::new(0.0, -th.sin(), th.cos());
        let n_c = self.camera_from_mirror.rotation * n_m;
        let origin = self.camera_from_mirror.translation.vector;
        Plane {
            normal: Unit::new_unchecked(n_c),
            offset_m: n_c.dot(&origin) + self.model.mirror.surface_offset_m,
        }
    }

    /// `r_{α,0}`: the emitted ray at angle `α` about `z_L`, in `{C}`.
    pub fn emitted_ray(&self, alpha_rad: f64) -> Ray {
        let d_l = Vector3::new(alpha_rad.cos(), alpha_rad.sin(), 0.0);
        Ray {
            origin: Point3::from(self.camera_from_laser.translation.vector),
            direction: Unit::new_unchecked(self.camera_from_laser.rotation * d_l),
        }
    }

    /// Traces the laser ray of angle `α` at mirror step `step` into the water.
    ///
    /// # Errors
    /// [`ScannerError::MissesMirror`] if the ray misses the finite mirror or meets its back,
    /// [`ScannerError::Trace`] for a failed refraction (total internal reflection, a port
    /// behind or parallel to the ray).
    pub fn trace_laser(&self, step: i32, alpha_rad: f64) -> Result<LaserPath, ScannerError> {
        let r0 = self.emitted_ray(alpha_rad);
        let plane = self.mirror_plane(step);
        let miss = |u_m: f64, w_m: f64| ScannerError::MissesMirror {
            step,
            alpha_rad,
            u_m,
            w_m,
        };
        let cos = plane.normal.dot(&r0.direction);
        if cos >= 0.0 {
            // Parallel to the mirror or arriving at its back.
            return Err(miss(f64::INFINITY, f64::INFINITY));
        }
        let t = plane
            .intersect_ray(&r0)
            .map_err(|_| miss(f64::INFINITY, f64::INFINITY))?;
        let hit = r0.at(t);
        // Coordinates of the hit in the mirror plane: along the axis and across it.
        let th = self.mirror_angle_rad(step);
        let p_m = self.camera_from_mirror.inverse_transform_point(&hit);
        let across = Vector3::new(0.0, th.cos(), th.sin());
        let (u, w) = (p_m.x, across.dot(&p_m.coords));
        let [hu, hw] = self.model.mirror.half_size_m;
        if u.abs() > hu || w.abs() > hw {
            return Err(miss(u, w));
        }
        let r1 = Ray {
            origin: hit,
            direction: reflect(&r0.direction, &plane.normal),
        };
        let r2 = self
            .laser_port
            .inner
            .refract_ray(&r1)
            .map_err(trace_err("laser port inner interface"))?;
        let r3 = self
            .laser_port
            .refract_outer(&r2)
            .map_err(trace_err("laser port outer interface"))?;
        Ok(LaserPath {
            rays: [r0, r1, r2, r3],
        })
    }

    /// Traces the ray leaving the camera centre along `direction` (in `{C}`, air) through both
    /// camera-port interfaces.
    ///
    /// # Errors
    /// [`ScannerError::Trace`].
    pub fn trace_camera_direction(
        &self,
        direction: UnitVector3,
    ) -> Result<CameraPath, ScannerError> {
        let r0 = Ray {
            origin: Point3::origin(),
            direction,
        };
        let r1 = self
            .camera_port
            .inner
            .refract_ray(&r0)
            .map_err(trace_err("camera port inner interface"))?;
        let r2 = self
            .camera_port
            .refract_outer(&r1)
            .map_err(trace_err("camera port outer interface"))?;
        Ok(CameraPath { rays: [r0, r1, r2] })
    }

    /// Traces pixel `u`'s ray (undistorted through the camera model) into the water.
    ///
    /// # Errors
    /// [`ScannerError::Camera`] where the distortion cannot be inverted, [`ScannerError::Trace`].
    pub fn trace_pixel(&self, pixel: &Point2) -> Result<CameraPath, ScannerError> {
        let d = self
            .model
            .camera
            .unproject(pixel)
            .map_err(|source| ScannerError::Camera { source })?;
        self.trace_camera_direction(d)
    }

    /// Forward projection through the flat camera port: the pixel whose refracted ray `r_{u,2}`
    /// passes through the water point `p` (in `{C}`).
    ///
    /// There is no closed form (a flat port is not a central camera), so this solves for the
    /// undistorted normalised coordinates `(x, y)` of `r_{u,0}` by Gauss–Newton on the
    /// perpendicular offset between `p` and the traced ray, starting from the in-water pinhole
    /// guess, to `1e-12` m. The result may lie outside the image; check with
    /// [`CameraModel::contains`].
    ///
    /// # Errors
    /// [`ScannerError::ProjectionNotConverged`], [`ScannerError::Trace`] when no ray reaches
    /// the point (for example it is behind the port).
    pub fn project_water_point(&self, p: &Point3) -> Result<Point2, ScannerError> {
        let xy = self.solve_water_direction(p, None)?;
        let (xd, yd) = self.model.camera.distortion.distort(xy.0, xy.1);
        Ok(self.model.camera.normalized_to_pixel(xd, yd))
    }

    /// As [`Self::project_water_point`] but returning the undistorted normalised coordinates and
    /// taking an optional starting guess (a neighbouring point's solution).
    ///
    /// # Errors
    /// As [`Self::project_water_point`].
    pub fn solve_water_direction(
        &self,
        p: &Point3,
        guess: Option<(f64, f64)>,
    ) -> Result<(f64, f64), ScannerError> {
        let not_converged = |residual_m: f64| ScannerError::ProjectionNotConverged {
            x_m: p.x,
            y_m: p.y,
            z_m: p.z,
            residual_m,
        };
        if !(p.z > 0.0 && p.coords.iter().all(|c| c.is_finite())) {
            return Err(not_converged(f64::INFINITY));
        }
        let ratio = self.model.media.n_water / self.model.media.n_air;
        let (mut x, mut y) = guess.unwrap_or((p.x / p.z * ratio, p.y / p.z * ratio));
        let offset = |x: f64, y: f64| -> Result<Vector3, ScannerError> {
            let d = Unit::new_normalize(Vector3::new(x, y, 1.0));
            let path = self.trace_camera_direction(d)?;
            let r = path.in_water();
            let v = p - r.origin;
            if v.dot(&r.direction) <= 0.0 {
                return Err(not_converged(v.norm()));
            }
            Ok(v - r.direction.into_inner() * v.dot(&r.direction))
        };
        let mut e = offset(x, y)?;
        // Gauss–Newton converges quadratically from the pinhole guess in 3–5 iterations; a
        // point it cannot reach in 15 is not going to be reached.
        for _ in 0..15 {
            if e.norm() < 1e-12 {
                return Ok((x, y));
            }
            let h = 1e-7;
            let jx = (offset(x + h, y)? - e) / h;
            let jy = (offset(x, y + h)? - e) / h;
            // Normal equations of the 3 × 2 least-squares step.
            let (a, b, d) = (jx.dot(&jx), jx.dot(&jy), jy.dot(&jy));
            let (gx, gy) = (jx.dot(&e), jy.dot(&e));
            let det = a * d - b * b;
            if !(det.is_finite() && det.abs() > 1e-300) {
                return Err(not_converged(e.norm()));
            }
            let dx = -(d * gx - b * gy) / det;
            let dy = -(-b * gx + a * gy) / det;
            x += dx;
            y += dy;
            e = offset(x, y)?;
        }
        if e.norm() < 1e-10 {
            return Ok((x, y));
        }
        Err(not_converged(e.norm()))
    }
}
