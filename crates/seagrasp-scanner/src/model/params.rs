//! The scanner's parameter set (paper 2, §3.1): what a calibration produces and a TOML file
//! holds.

use crate::ScannerError;
use nalgebra::{Matrix3, Rotation3, Translation3, UnitQuaternion};
use seagrasp_geometry::{
    BrownConrady, CameraModel, GeometryError, PinholeIntrinsics, Pose, Vector3,
};
use serde::{Deserialize, Serialize};
use std::path::Path;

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
            source: Some(seagrasp_geometry::Cause::new(e)),
        })?;
        let model: Self = serde_path_to_error::deserialize(de).map_err(|e| {
            let field = e.path().to_string();
            let message = e.inner().message().to_string();
            ScannerError::ModelFile {
                path: source.to_string(),
                field,
                message,
                source: Some(seagrasp_geometry::Cause::new(e)),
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
            source: Some(seagrasp_geometry::Cause::new(e)),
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
            source: Some(seagrasp_geometry::Cause::new(e)),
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
            source: Some(seagrasp_geometry::Cause::new(e)),
        })
    }
}
