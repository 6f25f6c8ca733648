//! The fault profile of an experiment: which categories are on (`--faults
//! detector,camera,encoders,servos,gripper,world` or `all`) and their rates (the defaults, or a
//! TOML profile, `--fault-profile FILE`).
//!
//! The detector's faults are [`seagrasp_vision::FaultConfig`] (dropouts, false positives,
//! inflated boxes), applied to the detector's output; the rest are
//! [`seagrasp_sim::faults`]' hardware and world faults, applied behind the HAL traits. A profile
//! file has one table per category, each with the fields of that category's type; a category
//! chosen on the command line but absent from the file runs at its default rates:
//!
//! ```toml
//! [detector]
//! dropout_probability = 0.2
//! [camera]
//! drop_probability = 0.1
//! freeze = { rate_hz = 0.05, duration_s = [0.5, 1.0] }
//! [gripper]
//! weak_probability = 0.5
//! ```

use crate::ExperimentError;
use seagrasp_sim::faults::{
    CameraFaults, EncoderFaults, GripperFaults, HardwareFaults, ServoFaults, WorldFaults,
};
use seagrasp_vision::FaultConfig;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The fault categories, in the order `--faults` lists them.
pub const CATEGORIES: [&str; 6] = [
    "detector", "camera", "encoders", "servos", "gripper", "world",
];

/// Every fault an experiment injects: `None` is a category turned off.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FaultProfile {
    /// The detector's faults.
    #[serde(default)]
    pub detector: Option<FaultConfig>,
    /// The hardware and world faults.
    #[serde(flatten)]
    pub hardware: HardwareFaults,
}

/// A profile file: every table optional.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct ProfileFile {
    detector: Option<FaultConfig>,
    camera: Option<CameraFaults>,
    encoders: Option<EncoderFaults>,
    servos: Option<ServoFaults>,
    gripper: Option<GripperFaults>,
    world: Option<WorldFaults>,
}

impl FaultProfile {
    /// No faults.
    pub fn none() -> Self {
        Self::default()
    }

    /// The categories `list` names (comma-separated names of [`CATEGORIES`], or `all`), at the
    /// rates of the profile file `profile` (its tables override the defaults).
    ///
    /// # Errors
    /// [`ExperimentError::InvalidArgument`] for an unknown category (`faults`), and for a
    /// profile file that cannot be read or parsed or has a bad value (`fault-profile`, with the
    /// file, the field and the value).
    pub fn select(list: &str, profile: Option<&Path>) -> Result<Self, ExperimentError> {
        let mut on = [false; 6];
        for name in list.split(',').map(str::trim).filter(|s| !s.is_empty()) {
            if name == "all" {
                on = [true; 6];
            } else if let Some(i) = CATEGORIES.iter().position(|c| *c == name) {
                on[i] = true;
            } else {
                return Err(ExperimentError::InvalidArgument {
                    field: "faults",
                    value: name.to_string(),
                    reason: format!(
                        "unknown category (one of {}, or all)",
                        CATEGORIES.join(", ")
                    ),
                });
            }
        }
        let file = match profile {
            Some(p) => read_profile(p)?,
            None => ProfileFile::default(),
        };
        let out = Self {
            detector: on[0].then(|| file.detector.unwrap_or_default()),
            hardware: HardwareFaults {
                camera: on[1].then(|| file.camera.unwrap_or_default()),
                encoders: on[2].then(|| file.encoders.unwrap_or_default()),
                servos: on[3].then(|| file.servos.unwrap_or_default()),
                gripper: on[4].then(|| file.gripper.unwrap_or_default()),
                world: on[5].then(|| file.world.unwrap_or_default()),
            },
        };
        out.validate()
            .map_err(|(field, value, reason)| ExperimentError::InvalidArgument {
                field: "fault-profile",
                value: format!(
                    "{}: {field} = {value}",
                    profile.map_or("defaults".into(), |p| p.display().to_string())
                ),
                reason,
            })?;
        Ok(out)
    }

    /// The names of the categories that are on (empty: no faults).
    pub fn categories(&self) -> Vec<&'static str> {
        let h = &self.hardware;
        let on = [
            self.detector.is_some(),
            h.camera.is_some(),
            h.encoders.is_some(),
            h.servos.is_some(),
            h.gripper.is_some(),
            h.world.is_some(),
        ];
        CATEGORIES
            .iter()
            .zip(on)
            .filter_map(|(c, on)| on.then_some(*c))
            .collect()
    }

    /// True if no category is on.
    pub fn is_none(&self) -> bool {
        self.categories().is_empty()
    }

    /// Checks every value: `(field, value, reason)` of the first bad one.
    fn validate(&self) -> Result<(), (String, String, String)> {
        if let Some(d) = &self.detector {
            if let Err(e) = d.validate() {
                return Err(("detector".into(), String::new(), e.to_string()));
            }
        }
        self.hardware.validate().map_err(|e| match e {
            seagrasp_sim::SimError::InvalidParameter {
                name,
                value,
                reason,
            } => (name, value, reason),
            other => ("faults".into(), String::new(), other.to_string()),
        })
    }
}

fn read_profile(path: &Path) -> Result<ProfileFile, ExperimentError> {
    let bad = |reason: String| ExperimentError::InvalidArgument {
        field: "fault-profile",
        value: path.display().to_string(),
        reason,
    };
    let text = std::fs::read_to_string(path).map_err(|e| bad(e.to_string()))?;
    seagrasp_sim::config::parse_toml(&text, &path.display().to_string())
        .map_err(|e| bad(e.to_string()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn categories_select_and_profiles_override_the_defaults() {
        let none = FaultProfile::select("", None).unwrap();
        assert!(none.is_none());
        let all = FaultProfile::select("all", None).unwrap();
        assert_eq!(all.categories(), CATEGORIES.to_vec());
        assert_eq!(all.hardware, HardwareFaults::all());
        let two = FaultProfile::select("camera, gripper", None).unwrap();
        assert_eq!(two.categories(), vec!["camera", "gripper"]);
        let e = FaultProfile::select("camera,lasers", None)
            .unwrap_err()
            .to_string();
        assert!(e.contains("lasers") && e.contains("encoders"), "{e}");

        let dir = std::env::temp_dir().join(format!("seagrasp-faults-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("p.toml");
        std::fs::write(
            &p,
            "[camera]\ndrop_probability = 0.5\n[gripper]\nweak_probability = 1.0\n",
        )
        .unwrap();
        let f = FaultProfile::select("camera,encoders", Some(&p)).unwrap();
        let cam = f.hardware.camera.unwrap();
        assert_eq!(cam.drop_probability, 0.5);
        // Unset fields keep their defaults; a category off stays off even if the file has it.
        assert_eq!(cam.freeze, CameraFaults::default().freeze);
        assert_eq!(f.hardware.encoders, Some(EncoderFaults::default()));
        assert!(f.hardware.gripper.is_none());

        std::fs::write(&p, "[camera]\ndrop_probability = 1.5\n").unwrap();
        let e = FaultProfile::select("camera", Some(&p))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("camera.drop_probability") && e.contains("1.5"),
            "{e}"
        );
        std::fs::write(&p, "[camera]\ndrop_rate = 0.1\n").unwrap();
        let e = FaultProfile::select("camera", Some(&p))
            .unwrap_err()
            .to_string();
        assert!(e.contains("drop_rate") && e.contains("p.toml"), "{e}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
