//! The ray model of the scanner (paper 2, §3.1, Fig. 3).
//!
//! The model consists of
//! 1. the laser pose `{C}t{L} = [tx ty tz tφ tθ tψ]` ([`ScannerModel::camera_from_laser`]); the
//!    laser emits a fan of rays `r_{α,0}` at angle `α` about the `z` axis of `{L}`, in its
//!    `x`–`y` plane, `α ∈ [−aperture/2, aperture/2]`, `α = 0` along `x_L`;
//! 2. the mirror–galvanometer `Π = {ρ, δ, {C}t{M}}` ([`MirrorGalvo`]): at step `s` the mirror
//!    plane is rotated by `θ = s ρ` about the `x` axis of `{M}`, and lies at distance `δ` from
//!    that axis: `n(s) · p = δ` in `{M}` with `n(s) = R_x(s ρ) e_z`;
//! 3. the laser viewport `Ω_L = {π_L, t_L}` and 5. the camera viewport `Ω_C = {π_C, t_C}`
//!    ([`Viewport`]): a central plane and a thickness, whose two interfaces `π_{·,0}` (air side)
//!    and `π_{·,1}` (water side) lie at `∓t/2` from the central plane;
//! 4. the camera: pinhole `{fx, fy, cx, cy}` and Brown–Conrady `{k1, k2, k3, p1, p2}`.
//!
//! A laser ray is reflected on the mirror (`r_{α,1}`) and refracted on `π_{L,0}` (`r_{α,2}`) and
//! `π_{L,1}` (`r_{α,3}`, in water). A pixel's ray `r_{u,0}` is refracted on `π_{C,0}` (`r_{u,1}`)
//! and `π_{C,1}` (`r_{u,2}`, in water).

use crate::ScannerError;
use nalgebra::{Matrix3, Rotation3, Translation3, Unit, UnitQuaternion};
use seagrasp_geometry::{
    reflect, BrownConrady, CameraModel, FlatInterface, GeometryError, PinholeIntrinsics, Plane,
    Point2, Point3, Pose, Ray, UnitVector3, Vector3,
};
use serde::{Deserialize, Serialize};
use std::path::Path;
use std::sync::Arc;

/// A rigid transform written as translation and roll–pitch–yaw (`R = R_z(ψ) R_y(θ) R_x(φ)`),
/// the paper's `[tx ty tz tφ tθ tψ]`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PoseRpy {
    /// Translation, metres.
    pub xyz_m: [f64; 3],
    /// Roll φ, pitch θ, yaw ψ, radians.
    pub rpy_rad: [f64; 3],
}

impl PoseRpy {
    /// The isometry.
    pub fn to_pose(&self) -> Pose {
        let [r, p, y] = self.rpy_rad;
        Pose::from_parts(
            Translation3::from(Vector3::from(self.xyz_m)),
            UnitQuaternion::from_euler_angles(r, p, y),
        )
    }

    /// From an isometry.
    pub fn from_pose(pose: &Pose) -> Self {
        let (r, p, y) = pose.rotation.euler_angles();
        let t = pose.translation.vector;
        Self {
            xyz_m: [t.x, t.y, t.z],
            rpy_rad: [r, p, y],
        }
    }

    /// A pose whose rotation has the given columns (the child frame's axes in the parent).
    fn from_axes(origin: [f64; 3], x: Vector3, y: Vector3, z: Vector3) -> Self {
        let m = Matrix3::from_columns(&[x.normalize(), y.normalize(), z.normalize()]);
        let q = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(m));
        Self::from_pose(&Pose::from_parts(
            Translation3::from(Vector3::from(origin)),
            q,
        ))
    }
}

/// The laser line projector.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LaserLine {
    /// Full fan angle `α1 − α0` in air, radians.
    pub aperture_rad: f64,
    /// Wavelength, metres (sets which colour channel of the water model attenuates it).
    pub wavelength_m: f64,
    /// Gaussian 1/e² half-thickness of the light sheet, metres (at the working range).
    pub sheet_half_width_m: f64,
}

/// The mirror–galvanometer model `Π = {ρ, δ, {C}t{M}}`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MirrorGalvo {
    /// Galvanometer mechanical step ρ, radians per step.
    pub step_rad: f64,
    /// Distance δ of the mirror surface from the rotation axis, metres.
    pub surface_offset_m: f64,
    /// `{C}t{M}`: the mirror frame in the camera frame; `x_M` is the rotation axis, `z_M` the
    /// mirror normal at step 0.
    pub camera_from_mirror: PoseRpy,
    /// Half extent of the mirror along the rotation axis and across it, metres.
    pub half_size_m: [f64; 2],
}

/// A flat viewport `Ω = {π, t}` of thickness `t` made of a material of index `n_material`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Viewport {
    /// Normal of the central plane in `{C}`, pointing out of the housing into the water
    /// (normalised on use).
    pub normal: [f64; 3],
    /// Offset of the central plane: `n · p = offset_m` in `{C}`, metres.
    pub offset_m: f64,
    /// Thickness `t`, metres (0 allowed: a single air–water interface).
    pub thickness_m: f64,
    /// Refractive index of the port material.
    pub n_material: f64,
}

/// Refractive indices of the media either side of the ports.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Media {
    /// Inside the housing (air, 1.000).
    pub n_air: f64,
    /// Outside (fresh water 1.333, sea water ≈ 1.34).
    pub n_water: f64,
}

/// Optical angle inwards of straight ahead at which the default scanner's step 0 sends the
/// laser (18°).
pub const DEFAULT_TOE_IN_RAD: f64 = 18.0 * std::f64::consts::PI / 180.0;

/// The full parameter set of the scanner (paper 2, §3.1), serialisable to TOML.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScannerModel {
    /// The camera: pinhole intrinsics and Brown–Conrady distortion (in air, behind the port).
    pub camera: CameraModel,
    /// `{C}t{L}`: the laser frame in the camera frame.
    pub camera_from_laser: PoseRpy,
    /// The laser line.
    pub laser: LaserLine,
    /// The mirror–galvanometer model `Π`.
    pub mirror: MirrorGalvo,
    /// `Ω_L`, the laser viewport.
    pub laser_port: Viewport,
    /// `Ω_C`, the camera viewport.
    pub camera_port: Viewport,
    /// Refractive indices of air and water.
    pub media: Media,
}

impl Default for ScannerModel {
    /// seagrasp's reference scanner, laid out like paper 2's Fig. 3: a 1280 × 1024 camera, a
    /// galvanometer mirror 0.15 m to its right (the baseline) sweeping a vertical laser line
    /// across the image, a laser projector 5 cm further right shooting at the mirror, and
    /// acrylic ports (n = 1.49) 10 and 12 mm thick, the camera port tilted by ≈ 0.6°.
    fn default() -> Self {
        Self {
            camera: CameraModel {
                intrinsics: PinholeIntrinsics {
                    width_px: 1280,
                    height_px: 1024,
                    fx_px: 1400.0,
                    fy_px: 1400.0,
                    cx_px: 639.5,
                    cy_px: 511.5,
                },
                distortion: BrownConrady {
                    k1: -0.05,
                    k2: 0.01,
                    k3: 0.0,
                    p1: 2e-4,
                    p2: -1e-4,
                },
            },
            // x_L towards the mirror (−x_C), fan spread along y_C, z_L = x_L × y_L = −z_C.
            camera_from_laser: PoseRpy::from_axes(
                [0.20, 0.0, 0.0],
                -Vector3::x(),
                Vector3::y(),
                -Vector3::z(),
            ),
            laser: LaserLine {
                aperture_rad: 45f64.to_radians(),
                wavelength_m: 532e-9,
                sheet_half_width_m: 0.6e-3,
            },
            mirror: MirrorGalvo {
                step_rad: 0.008f64.to_radians(),
                surface_offset_m: 0.002,
                // Rotation axis along y_C; at step 0 the mirror normal bisects the incoming
                // beam (−x_C) and the direction 18° inwards of straight ahead, so the line
                // crosses the optical axis at ≈ 0.6 m in water and ±1125 steps (±9°
                // mechanical) sweep the camera's field from 0.5 m on.
                camera_from_mirror: {
                    let toe_in = DEFAULT_TOE_IN_RAD;
                    let n = Vector3::new(1.0 - toe_in.sin(), 0.0, toe_in.cos()).normalize();
                    PoseRpy::from_axes([0.15, 0.0, 0.0], Vector3::y(), n.cross(&Vector3::y()), n)
                },
                half_size_m: [0.03, 0.02],
            },
            laser_port: Viewport {
                normal: [0.0, 0.0, 1.0],
                offset_m: 0.05,
                thickness_m: 0.012,
                n_material: 1.49,
            },
            camera_port: Viewport {
                normal: [0.008, -0.006, 1.0],
                offset_m: 0.02,
                thickness_m: 0.010,
                n_material: 1.49,
            },
            media: Media {
                n_air: 1.0,
                n_water: 1.333,
            },
        }
    }
}

fn invalid(field: &str, value: f64, reason: &str) -> ScannerError {
    ScannerError::InvalidModel {
        field: field.to_string(),
        value: value.to_string(),
        reason: reason.to_string(),
    }
}

impl ScannerModel {
    /// Checks every parameter; the error names the field and the value.
    ///
    /// # Errors
    /// [`ScannerError::InvalidModel`].
    pub fn validate(&self) -> Result<(), ScannerError> {
        if let Err(e) = self.camera.validate() {
            return Err(match e {
                GeometryError::InvalidParameter {
                    name,
                    value,
                    reason,
                } => invalid(&format!("camera.{name}"), value, reason),
                other => invalid("camera", f64::NAN, &other.to_string()),
            });
        }
        let finite_all = |field: &str, vals: &[f64]| -> Result<(), ScannerError> {
            match vals.iter().find(|v| !v.is_finite()) {
                Some(v) => Err(invalid(field, *v, "must be finite")),
                None => Ok(()),
            }
        };
        finite_all("camera_from_laser.xyz_m", &self.camera_from_laser.xyz_m)?;
        finite_all("camera_from_laser.rpy_rad", &self.camera_from_laser.rpy_rad)?;
        let l = &self.laser;
        if !(l.aperture_rad > 0.0 && l.aperture_rad < std::f64::consts::PI) {
            return Err(invalid(
                "laser.aperture_rad",
                l.aperture_rad,
                "must be in (0, π)",
            ));
        }
        if !(l.wavelength_m > 0.0 && l.wavelength_m < 1e-5) {
            return Err(invalid(
                "laser.wavelength_m",
                l.wavelength_m,
                "must be a positive optical wavelength in metres",
            ));
        }
        if !(l.sheet_half_width_m > 0.0 && l.sheet_half_width_m.is_finite()) {
            return Err(invalid(
                "laser.sheet_half_width_m",
                l.sheet_half_width_m,
                "must be positive",
            ));
        }
        let m = &self.mirror;
        if !(m.step_rad.is_finite() && m.step_rad != 0.0) {
            return Err(invalid(
                "mirror.step_rad",
                m.step_rad,
                "must be finite and non-zero",
            ));
        }
        finite_all("mirror.surface_offset_m", &[m.surface_offset_m])?;
        finite_all(
            "mirror.camera_from_mirror.xyz_m",
            &m.camera_from_mirror.xyz_m,
        )?;
        finite_all(
            "mirror.camera_from_mirror.rpy_rad",
            &m.camera_from_mirror.rpy_rad,
        )?;
        for v in m.half_size_m {
            if !(v > 0.0 && v.is_finite()) {
                return Err(invalid("mirror.half_size_m", v, "must be positive"));
            }
        }
        for (name, p) in [
            ("laser_port", &self.laser_port),
            ("camera_port", &self.camera_port),
        ] {
            finite_all(&format!("{name}.normal"), &p.normal)?;
            let n = Vector3::from(p.normal).norm();
            if n < 1e-9 {
                return Err(invalid(&format!("{name}.normal"), n, "must be non-zero"));
            }
            finite_all(&format!("{name}.offset_m"), &[p.offset_m])?;
            if !(p.thickness_m >= 0.0 && p.thickness_m.is_finite()) {
                return Err(invalid(
                    &format!("{name}.thickness_m"),
                    p.thickness_m,
                    "must be ≥ 0",
                ));
            }
            if !(p.n_material >= 1.0 && p.n_material < 5.0) {
                return Err(invalid(
                    &format!("{name}.n_material"),
                    p.n_material,
                    "refractive index must be in [1, 5)",
                ));
            }
        }
        for (name, v) in [
            ("media.n_air", self.media.n_air),
            ("media.n_water", self.media.n_water),
        ] {
            if !(1.0..5.0).contains(&v) {
                return Err(invalid(name, v, "refractive index must be in [1, 5)"));
            }
        }
        Ok(())
    }

    /// Parses a model from TOML text; `source` names it in errors.
    ///
    /// # Errors
    /// [`ScannerError::ModelFile`] naming the field path, [`ScannerError::InvalidModel`].
    pub fn from_toml_str(text: &str, source: &str) -> Result<Self, ScannerError> {
        let de = toml::Deserializer::parse(text).map_err(|e| ScannerError::ModelFile {
            path: source.to_string(),
            field: "(syntax)".into(),
            message: e.message().to_string(),
            source: Some(Arc::new(e)),
        })?;
        let model: Self = serde_path_to_error::deserialize(de).map_err(|e| {
            let field = e.path().to_string();
            let message = e.inner().message().to_string();
            ScannerError::ModelFile {
                path: source.to_string(),
                field,
                message,
                source: Some(Arc::new(e)),
            }
        })?;
        model.validate()?;
        Ok(model)
    }

    /// Loads a model from a TOML file.
    ///
    /// # Errors
    /// [`ScannerError::Io`] if unreadable; as [`Self::from_toml_str`].
    pub fn from_toml_file(path: &Path) -> Result<Self, ScannerError> {
        let text = std::fs::read_to_string(path).map_err(|e| ScannerError::Io {
            path: path.display().to_string(),
            message: e.to_string(),
            source: Some(Arc::new(e)),
        })?;
        Self::from_toml_str(&text, &path.display().to_string())
    }

    /// The model as TOML text.
    ///
    /// # Errors
    /// [`ScannerError::ModelFile`] if serialisation fails (non-finite values).
    pub fn to_toml_string(&self) -> Result<String, ScannerError> {
        toml::to_string_pretty(self).map_err(|e| ScannerError::ModelFile {
            path: "(memory)".into(),
            field: String::new(),
            message: e.to_string(),
            source: Some(Arc::new(e)),
        })
    }

    /// Writes the model as a TOML file.
    ///
    /// # Errors
    /// [`ScannerError::Io`] or [`ScannerError::ModelFile`].
    pub fn save_toml(&self, path: &Path) -> Result<(), ScannerError> {
        let text = self.to_toml_string()?;
        std::fs::write(path, text).map_err(|e| ScannerError::Io {
            path: path.display().to_string(),
            message: e.to_string(),
            source: Some(Arc::new(e)),
        })
    }
}

/// The two interfaces of a viewport, inner (air side) first.
#[derive(Debug, Clone, Copy, PartialEq)]
struct PortInterfaces {
    inner: FlatInterface,
    outer: FlatInterface,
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
    laser_port: PortInterfaces,
    camera_port: PortInterfaces,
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

/// A set of mirror steps `first, first + stride, …` (`count` of them): one scan.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StepRange {
    /// First step.
    pub first: i32,
    /// Increment between consecutive lines (≠ 0), in galvanometer steps ρ.
    pub stride: i32,
    /// Number of lines.
    pub count: u32,
}

impl StepRange {
    /// `count` lines centred on step 0 covering `[-half, half]` steps.
    ///
    /// # Errors
    /// [`ScannerError::InvalidArgument`] for `count == 0` or `half < 0`.
    pub fn centred(half: i32, count: u32) -> Result<Self, ScannerError> {
        if count == 0 || half < 0 {
            return Err(ScannerError::InvalidArgument {
                name: "steps",
                value: format!("count {count}, half-range {half}"),
                reason: "need at least one line and a non-negative range",
            });
        }
        if count == 1 {
            return Ok(Self {
                first: 0,
                stride: 1,
                count,
            });
        }
        let stride = ((2 * half) / (count as i32 - 1)).max(1);
        let first = -(stride * (count as i32 - 1)) / 2;
        Ok(Self {
            first,
            stride,
            count,
        })
    }

    /// The steps in order.
    pub fn steps(&self) -> impl Iterator<Item = i32> + '_ {
        (0..self.count as i32).map(move |k| self.first + k * self.stride)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn scanner() -> Scanner {
        Scanner::new(ScannerModel::default()).unwrap()
    }

    #[test]
    fn default_central_ray_at_step_zero_hand_computed() {
        let s = scanner();
        let path = s.trace_laser(0, 0.0).unwrap();
        // Emitted towards −x, reflected 18° inwards of +z.
        let d = path.rays[1].direction;
        let toe = DEFAULT_TOE_IN_RAD;
        assert!((d.into_inner() - Vector3::new(-toe.sin(), 0.0, toe.cos())).norm() < 1e-12);
        // Snell at a port perpendicular to z: sin θ_w = sin 18° / 1.333, still in the x–z plane.
        let w = path.in_water().direction;
        assert!((w.x + toe.sin() / 1.333).abs() < 1e-12 && w.y.abs() < 1e-15);
        // Hit: n = (1 − sin 18°, 0, cos 18°)/|·| = (0.5878, 0, 0.8090); the mirror plane
        // n·(p − (0.15, 0, 0)) = δ meets the ray y = z = 0 at x = 0.15 + δ / n_x.
        let nx = (1.0 - toe.sin()) / ((1.0 - toe.sin()).powi(2) + toe.cos().powi(2)).sqrt();
        assert!((nx - 0.5878).abs() < 1e-4);
        assert!((path.rays[1].origin.x - (0.15 + 0.002 / nx)).abs() < 1e-12);
        // Port exit at z = 0.05 + 0.006.
        assert!((path.in_water().origin.z - 0.056).abs() < 1e-12);
    }

    #[test]
    fn mirror_step_rotates_the_beam_by_twice_the_angle() {
        let s = scanner();
        let d0 = s.trace_laser(0, 0.0).unwrap().rays[1].direction;
        let k = 500; // 4° mechanical
        let d = s.trace_laser(k, 0.0).unwrap().rays[1].direction;
        let angle = d.dot(&d0).clamp(-1.0, 1.0).acos();
        assert!((angle - 2.0 * s.mirror_angle_rad(k).abs()).abs() < 1e-9);
    }

    #[test]
    fn toml_round_trip_and_bad_field_named() {
        let m = ScannerModel::default();
        let text = m.to_toml_string().unwrap();
        let back = ScannerModel::from_toml_str(&text, "mem").unwrap();
        // rpy ↔ quaternion round trips to rounding.
        let a = Scanner::new(m).unwrap();
        let b = Scanner::new(back).unwrap();
        let pa = a.trace_laser(100, 0.1).unwrap();
        let pb = b.trace_laser(100, 0.1).unwrap();
        assert!((pa.in_water().origin - pb.in_water().origin).norm() < 1e-12);
        let bad = text.replace("thickness_m = 0.012", "thickness_m = -0.012");
        let err = ScannerModel::from_toml_str(&bad, "mem").unwrap_err();
        assert!(err.to_string().contains("laser_port.thickness_m"), "{err}");
        let bad = text.replace("n_water = 1.333", "n_water = \"x\"");
        let err = ScannerModel::from_toml_str(&bad, "mem").unwrap_err();
        assert!(err.to_string().contains("media.n_water"), "{err}");
    }

    #[test]
    fn ray_missing_the_mirror_is_an_error() {
        let mut m = ScannerModel::default();
        m.mirror.half_size_m = [0.005, 0.02];
        let s = Scanner::new(m).unwrap();
        // The edge of the fan spreads 5 cm · tan(22.5°) ≈ 2 cm along the axis: off a 5 mm mirror.
        let e = s.trace_laser(0, 0.39).unwrap_err();
        assert!(matches!(e, ScannerError::MissesMirror { .. }), "{e}");
        // A mirror turned to face away (θ = 180°) is met from behind.
        let half_turn = (std::f64::consts::PI / s.model().mirror.step_rad).round() as i32;
        let e = s.trace_laser(half_turn, 0.0).unwrap_err();
        assert!(matches!(e, ScannerError::MissesMirror { .. }), "{e}");
    }

    #[test]
    fn total_internal_reflection_in_the_port_is_an_error() {
        // An oil-filled housing (n = 1.47) used in air: a steep camera ray (59° off the port
        // normal) cannot leave the port, 1.47 · sin 59° > 1.
        let mut m = ScannerModel::default();
        m.media.n_water = 1.0;
        m.media.n_air = 1.47;
        let s = Scanner::new(m).unwrap();
        let d = Unit::new_normalize(Vector3::new(1.0, 0.0, 0.6));
        let e = s.trace_camera_direction(d).unwrap_err();
        assert!(
            matches!(
                e,
                ScannerError::Trace {
                    source: GeometryError::TotalInternalReflection { .. },
                    ..
                }
            ),
            "{e}"
        );
    }

    #[test]
    fn zero_thickness_equal_index_port_reduces_to_pinhole() {
        let mut m = ScannerModel::default();
        m.camera_port.thickness_m = 0.0;
        m.camera_port.n_material = 1.0;
        m.media.n_water = 1.0;
        let s = Scanner::new(m).unwrap();
        for (u, v) in [
            (10.0, 20.0),
            (639.5, 511.5),
            (1200.3, 900.7),
            (300.0, 1000.0),
        ] {
            let px = Point2::new(u, v);
            let path = s.trace_pixel(&px).unwrap();
            let r = path.in_water();
            // The ray in water is the pinhole ray through the camera centre.
            let pinhole = s.camera().unproject(&px).unwrap();
            assert!((r.direction.into_inner() - pinhole.into_inner()).norm() < 1e-14);
            assert!(r.distance_to_point(&Point3::origin()) < 1e-14);
            // And forward projection is the camera's own projection.
            let p = r.at(0.8);
            let f = s.project_water_point(&p).unwrap();
            let q = s.camera().project(&p).unwrap();
            assert!((f - q).norm() < 1e-6, "{f} vs {q}");
        }
    }

    #[test]
    fn forward_projection_inverts_backward_trace() {
        let s = scanner();
        for (u, v, t) in [(5.0, 7.0, 0.3), (640.0, 512.0, 1.0), (1270.0, 1010.0, 4.0)] {
            let px = Point2::new(u, v);
            let p = s.trace_pixel(&px).unwrap().in_water().at(t);
            let back = s.project_water_point(&p).unwrap();
            assert!((back - px).norm() < 1e-6, "{back} vs {px}");
        }
    }

    proptest! {
        #[test]
        fn laser_rays_unit_and_snell_at_every_interface(step in -1100i32..1100, a in -0.39f64..0.39) {
            let s = scanner();
            let path = s.trace_laser(step, a).unwrap();
            let n_air = s.model().media.n_air;
            let n_p = s.model().laser_port.n_material;
            let n_w = s.model().media.n_water;
            let n = Unit::new_normalize(Vector3::from(s.model().laser_port.normal));
            for r in &path.rays {
                prop_assert!((r.direction.norm() - 1.0).abs() < 1e-12);
            }
            // Reflection: equal angles about the mirror normal, coplanar.
            let mn = s.mirror_plane(step).normal;
            let (d0, d1) = (path.rays[0].direction, path.rays[1].direction);
            prop_assert!((d0.dot(&mn) + d1.dot(&mn)).abs() < 1e-12);
            prop_assert!(d1.dot(&d0.cross(&mn)).abs() < 1e-12);
            // Snell at both port interfaces: n1 sin θ1 = n2 sin θ2.
            let sin = |d: &UnitVector3| d.cross(&n).norm();
            let (d2, d3) = (path.rays[2].direction, path.rays[3].direction);
            prop_assert!((n_air * sin(&d1) - n_p * sin(&d2)).abs() < 1e-12);
            prop_assert!((n_p * sin(&d2) - n_w * sin(&d3)).abs() < 1e-12);
            // Interface points lie on their planes.
            let off = s.model().laser_port.offset_m;
            let t = s.model().laser_port.thickness_m;
            prop_assert!((n.dot(&path.rays[2].origin.coords) - (off - t / 2.0)).abs() < 1e-12);
            prop_assert!((n.dot(&path.rays[3].origin.coords) - (off + t / 2.0)).abs() < 1e-12);
            // Reversibility: light sent back along −r_{α,3} retraces the path to the laser.
            let back = Ray { origin: path.rays[3].at(0.5), direction: Unit::new_unchecked(-d3.into_inner()) };
            let b2 = s.laser_port.outer.refract_ray(&back).unwrap();
            let b1 = s.laser_port.inner.refract_ray(&b2).unwrap();
            let plane = s.mirror_plane(step);
            let tm = plane.intersect_ray(&b1).unwrap();
            let b0 = Ray { origin: b1.at(tm), direction: reflect(&b1.direction, &plane.normal) };
            prop_assert!((b0.direction.into_inner() + d0.into_inner()).norm() < 1e-12);
            prop_assert!(b0.distance_to_point(&path.rays[0].origin) < 1e-12);
        }

        #[test]
        fn camera_path_reversible_and_snell(u in 0.0f64..1279.0, v in 0.0f64..1023.0, t in 0.2f64..5.0) {
            let s = scanner();
            let path = s.trace_pixel(&Point2::new(u, v)).unwrap();
            let n = Unit::new_normalize(Vector3::from(s.model().camera_port.normal));
            let sin = |d: &UnitVector3| d.cross(&n).norm();
            let m = s.model();
            let [r0, r1, r2] = path.rays;
            for r in &path.rays {
                prop_assert!((r.direction.norm() - 1.0).abs() < 1e-12);
            }
            prop_assert!((m.media.n_air * sin(&r0.direction) - m.camera_port.n_material * sin(&r1.direction)).abs() < 1e-12);
            prop_assert!((m.camera_port.n_material * sin(&r1.direction) - m.media.n_water * sin(&r2.direction)).abs() < 1e-12);
            // Reversibility: light leaving a water point towards the port along −r2 comes back
            // through the port interfaces to the camera centre.
            let p = r2.at(t);
            let back = Ray { origin: p, direction: Unit::new_unchecked(-r2.direction.into_inner()) };
            let ports = &s.camera_port;
            let b1 = ports.outer.refract_ray(&back).unwrap();
            let b0 = ports.inner.refract_ray(&b1).unwrap();
            prop_assert!(b0.distance_to_point(&Point3::origin()) < 1e-12);
            prop_assert!((b0.direction.into_inner() + r0.direction.into_inner()).norm() < 1e-12);
        }
    }
}
