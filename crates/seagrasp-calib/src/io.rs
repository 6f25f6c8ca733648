//! Reading calibration data from disk: folders of photos (real or rendered), the hand-eye data
//! set (marker images, joint readings, set-up) and the laser scanner's data set, in the layout
//! `seagrasp sim calibration-data` writes and real recordings follow.
//!
//! Hand-eye data set (`arm-fixed/`, `arm-pantilt/`):
//!
//! ```text
//! marker_H_NNN.png           marker images (H = head configuration)
//! samples.csv                image,q1,q2,q3,q4[,pan,tilt]: encoder readings, radians
//! setup.json                 mount, arm, marker frame, marker board, camera data set
//! arm.toml, pan_tilt.toml    the kinematic models (seagrasp arm TOML)
//! truth.json                 true transforms (scoring only; absent for real data)
//! ```
//!
//! Scanner data set (`scanner/`): `board.json`, `air-camera/` and `water-camera/` (chessboard
//! views), `air-laser/` and `water-laser/` (`frames.csv`: `view,board_image,stripe_image,step`
//! and the images it names).

use crate::scanner::{detect_board_views, laser_view, LaserView, ScannerData};
use crate::{
    detect_chessboard, estimate_planar_pose, BoardSpec, CalibError, DetectorConfig,
    HandEyeObservation,
};
use image::GrayImage;
use seagrasp_arm::{ArmError, ArmModel};
use seagrasp_geometry::{CameraModel, Pose};
use seagrasp_scanner::peaks::ExtractConfig;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Why calibration data could not be read. Every variant names the file (and, where it
/// applies, the line and field) and keeps the cause as its source.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum DataError {
    /// A file could not be read.
    #[error("reading {}", path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
    /// A folder could not be listed.
    #[error("{}: cannot read the folder", dir.display())]
    ReadFolder {
        /// The folder.
        dir: PathBuf,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
    /// An image could not be read or decoded.
    #[error("reading image {}", path.display())]
    Image {
        /// The image file.
        path: PathBuf,
        /// The cause.
        #[source]
        source: image::ImageError,
    },
    /// A JSON file does not parse, or a field is missing or has the wrong type.
    #[error("{}: field '{field}'", path.display())]
    Json {
        /// The file.
        path: PathBuf,
        /// The field (a dotted path; `.` for the document).
        field: String,
        /// The parser's error.
        #[source]
        source: serde_json::Error,
    },
    /// A CSV file could not be read.
    #[error("reading {}", path.display())]
    Csv {
        /// The file.
        path: PathBuf,
        /// The cause.
        #[source]
        source: csv::Error,
    },
    /// A CSV line has the wrong number of fields.
    #[error("{} line {line}: expected {expected}, got {got} fields", path.display())]
    CsvFields {
        /// The file.
        path: PathBuf,
        /// The line (1 = the header).
        line: usize,
        /// What the line should hold.
        expected: String,
        /// Fields found.
        got: usize,
    },
    /// A CSV field is not a number of the expected kind.
    #[error("{} line {line}: field '{field}' = '{value}' is not {expected}", path.display())]
    CsvValue {
        /// The file.
        path: PathBuf,
        /// The line (1 = the header).
        line: usize,
        /// The column.
        field: String,
        /// The text found.
        value: String,
        /// What was expected.
        expected: &'static str,
    },
    /// A set-up field has a value that is not supported, or a field it needs is missing.
    #[error("{}: field '{field}' {problem}", path.display())]
    Setup {
        /// The file.
        path: PathBuf,
        /// The field.
        field: &'static str,
        /// What is wrong (e.g. `= x: expected 'fixed' or 'pan_tilt'`).
        problem: String,
    },
    /// A board description is invalid.
    #[error("{}", path.display())]
    Board {
        /// The file.
        path: PathBuf,
        /// Why the board is invalid.
        #[source]
        source: CalibError,
    },
    /// A kinematic model file could not be read.
    #[error("kinematic model {}", path.display())]
    Arm {
        /// The file.
        path: PathBuf,
        /// The cause.
        #[source]
        source: ArmError,
    },
}

/// Items left out of a calibration, with the reason: `(name, reason)`.
pub type Rejections = Vec<(String, String)>;

/// Reads one image as grey levels (PNG or JPEG).
///
/// # Errors
/// [`DataError::Image`] naming the file.
pub fn load_gray_image(path: &Path) -> Result<GrayImage, DataError> {
    Ok(image::open(path)
        .map_err(|source| DataError::Image {
            path: path.to_owned(),
            source,
        })?
        .to_luma8())
}

/// The PNG and JPEG files of `dir` (by extension, any case), sorted by name.
///
/// # Errors
/// [`DataError::ReadFolder`] when the folder cannot be listed.
pub fn image_paths(dir: &Path) -> Result<Vec<PathBuf>, DataError> {
    let entries = std::fs::read_dir(dir).map_err(|source| DataError::ReadFolder {
        dir: dir.to_owned(),
        source,
    })?;
    let mut paths: Vec<PathBuf> = entries
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            p.extension()
                .and_then(|e| e.to_str())
                .is_some_and(|e| matches!(e.to_ascii_lowercase().as_str(), "png" | "jpg" | "jpeg"))
        })
        .collect();
    paths.sort();
    Ok(paths)
}

/// Every PNG and JPEG image of `dir`, sorted by name, as `(file name, grey image)`; empty when
/// the folder has none.
///
/// # Errors
/// [`DataError::ReadFolder`] or [`DataError::Image`] naming the folder or the image.
pub fn load_image_folder(dir: &Path) -> Result<Vec<(String, GrayImage)>, DataError> {
    image_paths(dir)?
        .iter()
        .map(|p| {
            let name = p
                .file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_default();
            Ok((name, load_gray_image(p)?))
        })
        .collect()
}

/// Reads a JSON file into `T`; a bad field is named by its path in the document.
///
/// # Errors
/// [`DataError::Read`] or [`DataError::Json`] naming the file (and the field).
pub fn read_json<T: serde::de::DeserializeOwned>(path: &Path) -> Result<T, DataError> {
    let text = std::fs::read_to_string(path).map_err(|source| DataError::Read {
        path: path.to_owned(),
        source,
    })?;
    let mut de = serde_json::Deserializer::from_str(&text);
    serde_path_to_error::deserialize(&mut de).map_err(|e| DataError::Json {
        path: path.to_owned(),
        field: e.path().to_string(),
        source: e.into_inner(),
    })
}

/// Reads a `board.json` (`{"cols", "rows", "square_m"}`) and checks the board.
///
/// # Errors
/// As [`read_json`], and [`DataError::Board`] when the board is invalid.
pub fn read_board(path: &Path) -> Result<BoardSpec, DataError> {
    let b: BoardSpec = read_json(path)?;
    b.validate().map_err(|source| DataError::Board {
        path: path.to_owned(),
        source,
    })?;
    Ok(b)
}

/// `setup.json` of a hand-eye data set.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HandEyeSetup {
    /// `fixed` or `pan_tilt`.
    pub mount: String,
    /// Arm model file (relative to the data set).
    pub arm_model: String,
    /// Arm frame carrying the marker.
    pub ee_frame: usize,
    /// Pan-tilt model file, for `pan_tilt`.
    pub pan_tilt_model: Option<String>,
    /// Pan-tilt frame carrying the camera.
    pub head_frame: Option<usize>,
    /// The marker chessboard.
    pub marker: BoardSpec,
    /// Chessboard folder of the same camera (relative), for calibrating it.
    pub camera_images: String,
}

/// `truth.json` of a simulated hand-eye data set: the true constant transforms (scoring only).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct HandEyeTruth {
    /// `t3 = {A_ee}t{M}`.
    pub ee_from_marker: Pose,
    /// Fixed mount: `{A_b}t{S}`. For the pan-tilt mount, at zero head angles.
    pub base_from_camera: Pose,
    /// Pan-tilt only: `t4 = {A_b}t{P_b}`.
    pub base_from_pan_tilt: Option<Pose>,
    /// Pan-tilt only: `t6 = {P_t}t{S}`.
    pub pan_tilt_from_camera: Option<Pose>,
}

/// One line of `samples.csv`: a marker image and the joint readings when it was taken.
#[derive(Debug, Clone, PartialEq)]
pub struct JointSample {
    /// The image file, relative to the data set.
    pub image: String,
    /// Arm joint readings, radians.
    pub arm_q: Vec<f64>,
    /// Pan-tilt readings (pan, tilt), radians; empty for a fixed mount.
    pub pan_tilt_q: Vec<f64>,
}

/// Reads `samples.csv` (`image,q1,…[,pan,tilt]`, with a header line): `n_arm` arm and `n_pt`
/// pan-tilt values a line.
///
/// # Errors
/// [`DataError::Csv`], [`DataError::CsvFields`] or [`DataError::CsvValue`] naming the file and
/// line.
pub fn read_joint_samples(
    path: &Path,
    n_arm: usize,
    n_pt: usize,
) -> Result<Vec<JointSample>, DataError> {
    let csv_err = |source| DataError::Csv {
        path: path.to_owned(),
        source,
    };
    let mut rdr = csv::Reader::from_path(path).map_err(csv_err)?;
    let header: Vec<String> = rdr
        .headers()
        .map_err(csv_err)?
        .iter()
        .map(str::to_owned)
        .collect();
    let mut out = Vec::new();
    for (i, rec) in rdr.records().enumerate() {
        let rec = rec.map_err(csv_err)?;
        let line = i + 2;
        if rec.len() != 1 + n_arm + n_pt {
            return Err(DataError::CsvFields {
                path: path.to_owned(),
                line,
                expected: format!("image name and {} joint values", n_arm + n_pt),
                got: rec.len(),
            });
        }
        let vals: Vec<f64> = rec
            .iter()
            .enumerate()
            .skip(1)
            .map(|(k, s)| {
                s.trim().parse::<f64>().map_err(|_| DataError::CsvValue {
                    path: path.to_owned(),
                    line,
                    field: header
                        .get(k)
                        .cloned()
                        .unwrap_or_else(|| format!("#{}", k + 1)),
                    value: s.to_owned(),
                    expected: "a number",
                })
            })
            .collect::<Result<_, _>>()?;
        out.push(JointSample {
            image: rec[0].to_owned(),
            arm_q: vals[..n_arm].to_vec(),
            pan_tilt_q: vals[n_arm..].to_vec(),
        });
    }
    Ok(out)
}

/// A hand-eye data set read from its folder (everything but the images, which
/// [`HandEyeData::observations`] reads one at a time).
#[derive(Debug, Clone)]
pub struct HandEyeData {
    /// The folder.
    pub dir: PathBuf,
    /// `setup.json`.
    pub setup: HandEyeSetup,
    /// The arm model.
    pub arm: ArmModel,
    /// The pan-tilt model, for the `pan_tilt` mount.
    pub pan_tilt: Option<ArmModel>,
    /// `samples.csv`.
    pub samples: Vec<JointSample>,
    /// `truth.json`, when there is one (simulated data).
    pub truth: Option<HandEyeTruth>,
}

fn read_arm(path: &Path) -> Result<ArmModel, DataError> {
    ArmModel::from_toml_file(path).map_err(|source| DataError::Arm {
        path: path.to_owned(),
        source,
    })
}

impl HandEyeData {
    /// Reads `setup.json`, the kinematic models, `samples.csv` and `truth.json` (if present) of
    /// the data set in `dir`.
    ///
    /// # Errors
    /// [`DataError`] naming the file, line and field.
    pub fn read(dir: &Path) -> Result<Self, DataError> {
        let setup_path = dir.join("setup.json");
        let setup: HandEyeSetup = read_json(&setup_path)?;
        let arm = read_arm(&dir.join(&setup.arm_model))?;
        let pan_tilt = match (&setup.mount[..], &setup.pan_tilt_model) {
            ("fixed", _) => None,
            ("pan_tilt", Some(f)) => Some(read_arm(&dir.join(f))?),
            ("pan_tilt", None) => {
                return Err(DataError::Setup {
                    path: setup_path,
                    field: "pan_tilt_model",
                    problem: "is missing for mount = pan_tilt".to_owned(),
                })
            }
            (m, _) => {
                return Err(DataError::Setup {
                    path: setup_path,
                    field: "mount",
                    problem: format!("= {m}: expected 'fixed' or 'pan_tilt'"),
                })
            }
        };
        let n_pt = pan_tilt.as_ref().map_or(0, ArmModel::dof);
        let samples = read_joint_samples(&dir.join("samples.csv"), arm.dof(), n_pt)?;
        let truth_path = dir.join("truth.json");
        let truth = if truth_path.exists() {
            Some(read_json(&truth_path)?)
        } else {
            None
        };
        Ok(Self {
            dir: dir.to_owned(),
            setup,
            arm,
            pan_tilt,
            samples,
            truth,
        })
    }

    /// The marker's pose in every sample's image, seen by `camera`: the observations of the
    /// hand-eye calibration, and the images left out `(name, reason)` (no board found, no
    /// pose). Calls `on_image` after each image.
    ///
    /// # Errors
    /// [`DataError::Image`] when an image cannot be read.
    pub fn observations(
        &self,
        camera: &CameraModel,
        detector: &DetectorConfig,
        mut on_image: impl FnMut(),
    ) -> Result<(Vec<HandEyeObservation>, Rejections), DataError> {
        let object = self.setup.marker.object_points();
        let mut obs = Vec::new();
        let mut rejected = Vec::new();
        for s in &self.samples {
            on_image();
            let img = load_gray_image(&self.dir.join(&s.image))?;
            let corners = match detect_chessboard(&img, &self.setup.marker, detector) {
                Ok(c) => c,
                Err(e) => {
                    rejected.push((s.image.clone(), e.to_string()));
                    continue;
                }
            };
            match estimate_planar_pose(camera, &object, &corners) {
                Ok(p) => obs.push(HandEyeObservation {
                    arm_q: s.arm_q.clone(),
                    pan_tilt_q: s.pan_tilt_q.clone(),
                    camera_from_marker: p.camera_from_target,
                }),
                Err(e) => rejected.push((s.image.clone(), e.to_string())),
            }
        }
        Ok((obs, rejected))
    }
}

/// A laser folder: reads `frames.csv` and the images it names, finds each target pose's board
/// and each frame's stripe. Views whose board is not found go to `rejected` as
/// `(name, reason)`.
///
/// # Errors
/// [`DataError`] naming the file (and line) that cannot be read.
pub fn load_laser_views(
    dir: &Path,
    board: &BoardSpec,
    detector: &DetectorConfig,
    extract: &ExtractConfig,
    rejected: &mut Vec<(String, String)>,
) -> Result<Vec<LaserView>, DataError> {
    let csv_path = dir.join("frames.csv");
    let csv_err = |source| DataError::Csv {
        path: csv_path.clone(),
        source,
    };
    let mut rdr = csv::Reader::from_path(&csv_path).map_err(csv_err)?;
    let mut by_view: BTreeMap<String, (String, Vec<(String, i32)>)> = BTreeMap::new();
    for (i, rec) in rdr.records().enumerate() {
        let rec = rec.map_err(csv_err)?;
        let line = i + 2;
        if rec.len() != 4 {
            return Err(DataError::CsvFields {
                path: csv_path.clone(),
                line,
                expected: "view,board_image,stripe_image,step".to_owned(),
                got: rec.len(),
            });
        }
        let step: i32 = rec[3].trim().parse().map_err(|_| DataError::CsvValue {
            path: csv_path.clone(),
            line,
            field: "step".to_owned(),
            value: rec[3].to_owned(),
            expected: "a whole number of galvanometer steps",
        })?;
        let e = by_view
            .entry(rec[0].to_owned())
            .or_insert_with(|| (rec[1].to_owned(), Vec::new()));
        e.1.push((rec[2].to_owned(), step));
    }
    let mut out = Vec::new();
    for (name, (board_image, frames)) in by_view {
        let board_img = load_gray_image(&dir.join(&board_image))?;
        let imgs: Vec<(String, i32, GrayImage)> = frames
            .iter()
            .map(|(f, s)| Ok((f.clone(), *s, load_gray_image(&dir.join(f))?)))
            .collect::<Result<_, DataError>>()?;
        let refs: Vec<(String, i32, &GrayImage)> =
            imgs.iter().map(|(f, s, i)| (f.clone(), *s, i)).collect();
        match laser_view(&name, &board_img, &refs, board, detector, extract) {
            Ok(v) => out.push(v),
            Err(e) => rejected.push(e),
        }
    }
    Ok(out)
}

/// A scanner data set folder (`air-camera/`, `water-camera/`, `air-laser/`, `water-laser/`)
/// with boards detected and stripes extracted: the input of
/// [`crate::scanner::calibrate_scanner`], and the images left out `(name, reason)`. The image
/// size is the first in-air view's, `default_size` (the design's) when there is none.
///
/// # Errors
/// [`DataError`] naming the file that cannot be read.
pub fn load_scanner_data(
    dir: &Path,
    board: BoardSpec,
    default_size: (u32, u32),
) -> Result<(ScannerData, Rejections), DataError> {
    let det = DetectorConfig::default();
    let extract = ExtractConfig::default();
    let mut rejected = Vec::new();
    let air_images = load_image_folder(&dir.join("air-camera"))?;
    let (width_px, height_px) = air_images
        .first()
        .map_or(default_size, |(_, i)| i.dimensions());
    let (air_camera, r) = detect_board_views(&air_images, &board, &det);
    rejected.extend(r);
    let (water_camera, r) =
        detect_board_views(&load_image_folder(&dir.join("water-camera"))?, &board, &det);
    rejected.extend(r);
    let air_laser = load_laser_views(
        &dir.join("air-laser"),
        &board,
        &det,
        &extract,
        &mut rejected,
    )?;
    let water_laser = load_laser_views(
        &dir.join("water-laser"),
        &board,
        &det,
        &extract,
        &mut rejected,
    )?;
    Ok((
        ScannerData {
            board,
            width_px,
            height_px,
            air_camera,
            air_laser,
            water_camera,
            water_laser,
        },
        rejected,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tmp(name: &str) -> PathBuf {
        let d =
            std::env::temp_dir().join(format!("seagrasp-calib-io-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    #[test]
    fn image_folder_is_sorted_and_filtered() {
        let d = tmp("folder");
        for n in ["b.png", "a.PNG", "c.jpg"] {
            GrayImage::new(4, 3).save(d.join(n)).unwrap_or(());
        }
        std::fs::write(d.join("notes.txt"), "x").unwrap();
        let names: Vec<String> = image_paths(&d)
            .unwrap()
            .iter()
            .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
            .collect();
        assert_eq!(names, ["a.PNG", "b.png", "c.jpg"]);
        assert!(matches!(
            load_image_folder(&d.join("missing")),
            Err(DataError::ReadFolder { .. })
        ));
    }

    #[test]
    fn bad_csv_values_name_file_line_and_field() {
        let d = tmp("csv");
        let p = d.join("samples.csv");
        std::fs::write(&p, "image,q1,q2\nm.png,0.1,x\n").unwrap();
        let e = read_joint_samples(&p, 2, 0).unwrap_err();
        let s = e.to_string();
        assert!(
            s.contains("samples.csv line 2") && s.contains("'q2'") && s.contains("'x'"),
            "{s}"
        );
        let ok = read_joint_samples(&p, 1, 0);
        assert!(matches!(
            ok,
            Err(DataError::CsvFields {
                line: 2,
                got: 3,
                ..
            })
        ));
    }

    #[test]
    fn invalid_board_names_the_file() {
        let d = tmp("board");
        let p = d.join("board.json");
        std::fs::write(&p, r#"{"cols": 1, "rows": 6, "square_m": 0.025}"#).unwrap();
        let e = read_board(&p).unwrap_err();
        assert!(matches!(e, DataError::Board { .. }));
        std::fs::write(&p, r#"{"cols": 9, "rows": 6}"#).unwrap();
        assert!(matches!(read_board(&p), Err(DataError::Json { .. })));
    }
}
