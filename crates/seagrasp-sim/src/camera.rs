//! The simulated end-effector camera: calibration, mount, lamp and sensor.
//!
//! ## Defaults and where they come from
//! SeaArm-2 carries a "low-light HD USB camera" (paper 1, Table I). seagrasp's defaults model a
//! typical such camera, the Sony IMX322-based low-light USB modules sold for ROVs:
//! * an 80° horizontal field of view in air behind a flat port becomes
//!   `2·atan(tan(40°)/1.333) ≈ 64.4°` in water (refraction at the port);
//! * streamed at 640 × 480 (the sensor's 4:3 VGA mode, what a Raspberry Pi 3B forwards topside
//!   at 30 fps), so `fx = fy = 320 / tan(32.2°) ≈ 508 px`;
//! * mild barrel distortion typical of such wide M12 lenses: `k1 = −0.12, k2 = 0.02`;
//! * read noise ≈ 0.6 % of full scale and shot noise of a small-pixel CMOS sensor;
//! * a 10 W class LED lamp 4 cm above the lens, pointing along the optical axis.
//!
//! The mount is the camera body's pose in DH frame 8 (x forward, y along u, z along v). Paper 1
//! says the real camera "is tilted 60° toward the gripper to obtain a better view of the
//! gripper" but neglects it in the DH table. seagrasp keeps it: the default mount pitches the
//! optical axis 60° down from x8 (`rpy_rad = [0, −π/3, 0]`), which is what lets the camera see
//! the floor within the arm's grasping reach (≈ 0.25–0.40 m from the base) from 0.3 m away.
//! Everything that needs the camera's pose composes FK of frame 8 with this mount
//! ([`seagrasp_hal::CameraSource::mount`]).

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use seagrasp_geometry::{frames, BrownConrady, CameraModel, PinholeIntrinsics, Pose};
use serde::{Deserialize, Serialize};

/// A lamp rigidly attached to the camera.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Lamp {
    /// Lamp position in the camera body frame (x forward, y right, z down), metres.
    pub offset_m: [f64; 3],
    /// On-axis irradiance at 1 m in clear medium (linear units; 1 makes a white diffuser at 1 m
    /// read ≈ 1/π of full scale before exposure).
    pub intensity: f64,
    /// Exponent m of the `cos^m` beam profile about the optical axis (0 = isotropic).
    pub beam_exponent: f64,
}

impl Default for Lamp {
    fn default() -> Self {
        Self {
            offset_m: [0.0, 0.0, -0.04],
            intensity: 1.0,
            beam_exponent: 2.0,
        }
    }
}

/// The camera body's pose in DH frame 8.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Mount {
    /// Translation in frame 8, metres.
    pub xyz_m: [f64; 3],
    /// Roll, pitch, yaw about frame 8's x, y, z (applied z-y-x), radians. A pitch of −60° (the
    /// default) tilts the optical axis towards +z8 (image down), towards the gripper like the
    /// real SeaArm-2 camera.
    pub rpy_rad: [f64; 3],
}

impl Default for Mount {
    fn default() -> Self {
        Self {
            xyz_m: [0.0; 3],
            rpy_rad: [0.0, -std::f64::consts::FRAC_PI_3, 0.0],
        }
    }
}

impl Mount {
    /// `frame8_from_camera`: the camera body (x along the optical axis, y along u, z along v)
    /// in DH frame 8.
    pub fn frame8_from_camera(&self) -> Pose {
        let [r, p, y] = self.rpy_rad;
        Isometry3::from_parts(
            Translation3::from(Vector3::from(self.xyz_m)),
            UnitQuaternion::from_euler_angles(r, p, y),
        )
    }

    /// `frame8_from_optical`: maps optical-frame coordinates into DH frame 8.
    pub fn frame8_from_optical(&self) -> Pose {
        self.frame8_from_camera() * frames::xforward_from_optical_pose()
    }
}

/// Everything about the simulated camera.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CameraConfig {
    /// Intrinsics and distortion (what a calibration recovers).
    pub model: CameraModel,
    /// Pose of the camera in DH frame 8.
    #[serde(default)]
    pub mount: Mount,
    /// The lamp.
    #[serde(default)]
    pub lamp: Lamp,
    /// Linear gain from scene radiance to full scale (exposure × ISO).
    #[serde(default = "default_exposure")]
    pub exposure: f64,
    /// Read-noise standard deviation, fraction of full scale.
    #[serde(default = "default_read_noise")]
    pub read_noise: f64,
    /// Shot-noise scale: σ² = shot_noise · signal (signal in fractions of full scale).
    #[serde(default = "default_shot_noise")]
    pub shot_noise: f64,
    /// Gaussian blur σ in pixels (0 = off): defocus, forward scattering.
    #[serde(default)]
    pub blur_sigma_px: f64,
    /// Automatic exposure (`None`: fixed at `exposure`). With it, `exposure` is the most the
    /// camera gives (its gain limit), and it turns exposure down when the lamp close to an
    /// object saturates the frame.
    #[serde(default = "default_auto_exposure")]
    pub auto_exposure: Option<AutoExposure>,
}

/// A highlight-metering automatic exposure, as machine-vision cameras have: after every frame
/// the upper `highlight_fraction` quantile of the pixels' brightest channel is metered and the
/// next frame's exposure is moved towards bringing it to `target`, never above the camera's
/// `exposure` (its gain limit) nor below `min_ratio` of it. Like a real camera's loop it lags:
/// frame *n*'s metering sets frame *n* + 1's exposure.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AutoExposure {
    /// Fraction of pixels allowed above `target` (the metered quantile is `1 − this`).
    pub highlight_fraction: f64,
    /// Level the quantile is driven to, fraction of full scale.
    pub target: f64,
    /// Smallest exposure, as a fraction of the camera's `exposure`.
    pub min_ratio: f64,
    /// Fraction of the (logarithmic) exposure error corrected per frame: 1 corrects it in one
    /// frame, smaller values converge over several.
    pub gain: f64,
}

impl Default for AutoExposure {
    fn default() -> Self {
        Self {
            highlight_fraction: 0.02,
            target: 0.9,
            min_ratio: 0.05,
            gain: 0.7,
        }
    }
}

impl AutoExposure {
    /// The exposure of the next frame, given this frame's `exposure`, its metered quantile
    /// `level` (fraction of full scale, taken at that exposure) and the camera's maximum
    /// `max_exposure`. A frame with no light (`level` ≤ 0) opens up to the maximum.
    pub fn next_exposure(&self, exposure: f64, level: f64, max_exposure: f64) -> f64 {
        let lo = self.min_ratio * max_exposure;
        if !(level.is_finite() && level > 0.0) {
            return max_exposure;
        }
        (exposure * (self.target / level).powf(self.gain)).clamp(lo, max_exposure)
    }
}

fn default_auto_exposure() -> Option<AutoExposure> {
    Some(AutoExposure::default())
}

fn default_exposure() -> f64 {
    0.4
}
fn default_read_noise() -> f64 {
    0.006
}
fn default_shot_noise() -> f64 {
    0.0004
}

impl Default for CameraConfig {
    fn default() -> Self {
        let hfov = 2.0 * (40f64.to_radians().tan() / 1.333).atan();
        let f = 320.0 / (hfov / 2.0).tan();
        Self {
            model: CameraModel {
                intrinsics: PinholeIntrinsics {
                    width_px: 640,
                    height_px: 480,
                    fx_px: f,
                    fy_px: f,
                    cx_px: 319.5,
                    cy_px: 239.5,
                },
                distortion: BrownConrady {
                    k1: -0.12,
                    k2: 0.02,
                    ..Default::default()
                },
            },
            mount: Mount::default(),
            lamp: Lamp::default(),
            exposure: default_exposure(),
            read_noise: default_read_noise(),
            shot_noise: default_shot_noise(),
            blur_sigma_px: 0.0,
            auto_exposure: default_auto_exposure(),
        }
    }
}

impl CameraConfig {
    /// The first invalid field as `(field path, value, reason)`, if any.
    pub fn invalid_field(&self) -> Option<(String, String, String)> {
        if let Err(e) = self.model.validate() {
            let (name, value) = match &e {
                seagrasp_geometry::GeometryError::InvalidParameter { name, value, .. } => {
                    (format!("model.intrinsics.{name}"), value.to_string())
                }
                _ => ("model".to_string(), String::new()),
            };
            return Some((name, value, e.to_string()));
        }
        let checks: [(&str, f64, bool); 5] = [
            ("exposure", self.exposure, self.exposure > 0.0),
            ("read_noise", self.read_noise, self.read_noise >= 0.0),
            ("shot_noise", self.shot_noise, self.shot_noise >= 0.0),
            (
                "blur_sigma_px",
                self.blur_sigma_px,
                self.blur_sigma_px >= 0.0 && self.blur_sigma_px <= 20.0,
            ),
            (
                "lamp.intensity",
                self.lamp.intensity,
                self.lamp.intensity >= 0.0,
            ),
        ];
        for (name, v, ok) in checks {
            if !(v.is_finite() && ok) {
                return Some((name.to_string(), v.to_string(), "out of range".into()));
            }
        }
        if let Some(ae) = &self.auto_exposure {
            let checks: [(&str, f64, bool); 4] = [
                (
                    "auto_exposure.highlight_fraction",
                    ae.highlight_fraction,
                    ae.highlight_fraction > 0.0 && ae.highlight_fraction < 0.5,
                ),
                (
                    "auto_exposure.target",
                    ae.target,
                    ae.target > 0.0 && ae.target <= 1.0,
                ),
                (
                    "auto_exposure.min_ratio",
                    ae.min_ratio,
                    ae.min_ratio > 0.0 && ae.min_ratio <= 1.0,
                ),
                (
                    "auto_exposure.gain",
                    ae.gain,
                    ae.gain > 0.0 && ae.gain <= 1.0,
                ),
            ];
            for (name, v, ok) in checks {
                if !(v.is_finite() && ok) {
                    return Some((name.to_string(), v.to_string(), "out of range".into()));
                }
            }
        }
        let all = self
            .mount
            .xyz_m
            .iter()
            .chain(&self.mount.rpy_rad)
            .chain(&self.lamp.offset_m)
            .chain(std::iter::once(&self.lamp.beam_exponent));
        if let Some(v) = all.into_iter().find(|v| !v.is_finite()) {
            return Some(("mount/lamp".into(), v.to_string(), "must be finite".into()));
        }
        None
    }
}
