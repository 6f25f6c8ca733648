//! Camera calibration files, read and written: seagrasp TOML (a [`CameraModel`]), ROS
//! `camera_info` YAML (the `camera_calibration_parsers` layout, plumb_bob model) and OpenCV
//! FileStorage YAML (`%YAML:1.0`, `!!opencv-matrix`, the fields OpenCV's calibration sample
//! writes).
//!
//! ```no_run
//! use seagrasp_calib::camera_file;
//! let cam = camera_file::load(std::path::Path::new("camera_info.yaml"))?;
//! let yaml = camera_file::to_opencv_yaml(&cam, 0.05);
//! # let _ = yaml;
//! # Ok::<(), seagrasp_calib::camera_file::CameraFileError>(())
//! ```

use seagrasp_geometry::{BrownConrady, CameraModel, PinholeIntrinsics};
use serde::Deserialize;
use std::path::{Path, PathBuf};

/// Why a camera file could not be read or written. Every variant names the file; parse errors
/// name the field and keep the parser's error as the source.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum CameraFileError {
    /// The file could not be read.
    #[error("reading camera file {}", path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
    /// The file could not be written.
    #[error("writing {}", path.display())]
    Write {
        /// The file.
        path: PathBuf,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
    /// A YAML file (ROS or OpenCV) does not parse, or a field has the wrong type.
    #[error("camera file {}: field '{field}'", path.display())]
    Yaml {
        /// The file.
        path: PathBuf,
        /// The field (a dotted path; `.` for the document).
        field: String,
        /// The parser's error.
        #[source]
        source: serde_yaml_ng::Error,
    },
    /// A TOML file is not TOML.
    #[error("camera file {}", path.display())]
    TomlSyntax {
        /// The file.
        path: PathBuf,
        /// The parser's error.
        #[source]
        source: Box<toml::de::Error>,
    },
    /// A TOML file's field is missing or has the wrong type.
    #[error("camera file {}: field '{field}'", path.display())]
    Toml {
        /// The file.
        path: PathBuf,
        /// The field (a dotted path).
        field: String,
        /// The parser's error.
        #[source]
        source: Box<toml::de::Error>,
    },
    /// A field parses but its value is not supported.
    #[error("camera file {}: field '{field}' = {value}: {reason}", path.display())]
    Field {
        /// The file.
        path: PathBuf,
        /// The field.
        field: &'static str,
        /// Its value (or a summary of it, such as a value count).
        value: String,
        /// What was expected.
        reason: &'static str,
    },
    /// The camera it describes is invalid (non-positive focal length, …).
    #[error("camera file {}", path.display())]
    Invalid {
        /// The file.
        path: PathBuf,
        /// Why the camera is invalid.
        #[source]
        source: seagrasp_geometry::GeometryError,
    },
    /// The camera could not be written as TOML.
    #[error("serialising the camera as TOML")]
    TomlWrite(#[source] Box<toml::ser::Error>),
    /// The camera has a parameter the target format cannot hold.
    #[error("{format} cannot hold {field} = {value}: {reason}")]
    NotRepresentable {
        /// The format (`"Kalibr camchain"`).
        format: &'static str,
        /// The parameter.
        field: &'static str,
        /// Its value.
        value: String,
        /// Why.
        reason: &'static str,
    },
}

#[derive(Debug, Deserialize)]
struct RosMatrix {
    rows: Option<usize>,
    cols: Option<usize>,
    data: Vec<f64>,
}

#[derive(Debug, Deserialize)]
struct RosCameraInfo {
    image_width: u32,
    image_height: u32,
    camera_matrix: RosMatrix,
    #[serde(default)]
    distortion_model: Option<String>,
    #[serde(default)]
    distortion_coefficients: Option<RosMatrix>,
}

/// Loads a camera: `.yaml`/`.yml` as ROS `camera_info` (plumb_bob: k1, k2, p1, p2, k3) or, when
/// it starts with `%YAML:1.0`, as OpenCV FileStorage (`image_width`, `image_height`,
/// `camera_matrix`, `distortion_coefficients`: the fields OpenCV's calibration sample writes);
/// anything else as seagrasp TOML (`[intrinsics]` and optional `[distortion]`).
///
/// # Errors
/// [`CameraFileError`] naming the file and, for a bad value, the field.
pub fn load(path: &Path) -> Result<CameraModel, CameraFileError> {
    let text = std::fs::read_to_string(path).map_err(|source| CameraFileError::Read {
        path: path.to_owned(),
        source,
    })?;
    // OpenCV's FileStorage YAML is YAML 1.0 with a non-standard directive and a matrix tag;
    // without them it has the same fields as ROS camera_info.
    let text = if text.trim_start().starts_with("%YAML:1.0") {
        text.lines()
            .filter(|l| !l.trim_start().starts_with("%YAML"))
            .map(|l| l.replace("!!opencv-matrix", ""))
            .collect::<Vec<_>>()
            .join("\n")
    } else {
        text
    };
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase();
    let cam = if ext == "yaml" || ext == "yml" {
        from_yaml(path, &text)?
    } else {
        let de =
            toml::Deserializer::parse(&text).map_err(|source| CameraFileError::TomlSyntax {
                path: path.to_owned(),
                source: Box::new(source),
            })?;
        serde_path_to_error::deserialize(de).map_err(|e| CameraFileError::Toml {
            path: path.to_owned(),
            field: e.path().to_string(),
            source: Box::new(e.into_inner()),
        })?
    };
    cam.validate().map_err(|source| CameraFileError::Invalid {
        path: path.to_owned(),
        source,
    })?;
    Ok(cam)
}

fn from_yaml(path: &Path, text: &str) -> Result<CameraModel, CameraFileError> {
    let de = serde_yaml_ng::Deserializer::from_str(text);
    let info: RosCameraInfo =
        serde_path_to_error::deserialize(de).map_err(|e| CameraFileError::Yaml {
            path: path.to_owned(),
            field: e.path().to_string(),
            source: e.into_inner(),
        })?;
    let field = |field, value, reason| CameraFileError::Field {
        path: path.to_owned(),
        field,
        value,
        reason,
    };
    let k = &info.camera_matrix;
    if k.data.len() != 9 || k.rows.is_some_and(|r| r != 3) || k.cols.is_some_and(|c| c != 3) {
        return Err(field(
            "camera_matrix",
            format!("{} values", k.data.len()),
            "expected a 3×3 matrix",
        ));
    }
    let d = info
        .distortion_coefficients
        .as_ref()
        .map(|d| d.data.clone())
        .unwrap_or_default();
    if let Some(m) = info.distortion_model.as_deref() {
        if m != "plumb_bob" && m != "rational_polynomial" {
            return Err(field(
                "distortion_model",
                m.to_owned(),
                "only plumb_bob is supported",
            ));
        }
    }
    if !(d.is_empty() || d.len() == 5 || d.len() == 4) {
        return Err(field(
            "distortion_coefficients",
            format!("{} values", d.len()),
            "expected 4 or 5 values (k1 k2 p1 p2 [k3])",
        ));
    }
    let g = |i: usize| d.get(i).copied().unwrap_or(0.0);
    Ok(CameraModel {
        intrinsics: PinholeIntrinsics {
            width_px: info.image_width,
            height_px: info.image_height,
            fx_px: k.data[0],
            fy_px: k.data[4],
            cx_px: k.data[2],
            cy_px: k.data[5],
        },
        distortion: BrownConrady {
            k1: g(0),
            k2: g(1),
            p1: g(2),
            p2: g(3),
            k3: g(4),
        },
    })
}

/// `[k1, k2, p1, p2, k3]`, the order of ROS plumb_bob and OpenCV.
fn dist_vector(cam: &CameraModel) -> [f64; 5] {
    let d = &cam.distortion;
    [d.k1, d.k2, d.p1, d.p2, d.k3]
}

fn list(v: &[f64]) -> String {
    v.iter()
        .map(|x| format!("{x:?}"))
        .collect::<Vec<_>>()
        .join(", ")
}

/// ROS `camera_info` YAML (the `camera_calibration_parsers` layout), plumb_bob model. Numbers
/// are written so that [`load`] reads back exactly the same camera.
pub fn to_ros_yaml(cam: &CameraModel, camera_name: &str) -> String {
    let k = &cam.intrinsics;
    format!(
        "image_width: {}\nimage_height: {}\ncamera_name: {camera_name}\ncamera_matrix:\n  rows: 3\n  cols: 3\n  data: [{}]\ndistortion_model: plumb_bob\ndistortion_coefficients:\n  rows: 1\n  cols: 5\n  data: [{}]\nrectification_matrix:\n  rows: 3\n  cols: 3\n  data: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]\nprojection_matrix:\n  rows: 3\n  cols: 4\n  data: [{}]\n",
        k.width_px,
        k.height_px,
        list(&[k.fx_px, 0.0, k.cx_px, 0.0, k.fy_px, k.cy_px, 0.0, 0.0, 1.0]),
        list(&dist_vector(cam)),
        list(&[k.fx_px, 0.0, k.cx_px, 0.0, 0.0, k.fy_px, k.cy_px, 0.0, 0.0, 0.0, 1.0, 0.0]),
    )
}

/// OpenCV FileStorage YAML, as OpenCV's calibration sample writes it (readable with
/// `cv::FileStorage` / `cv2.FileStorage`), with `rms_px` as `avg_reprojection_error`.
pub fn to_opencv_yaml(cam: &CameraModel, rms_px: f64) -> String {
    let k = &cam.intrinsics;
    format!(
        "%YAML:1.0\n---\nimage_width: {}\nimage_height: {}\ncamera_matrix: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n   data: [ {} ]\ndistortion_coefficients: !!opencv-matrix\n   rows: 5\n   cols: 1\n   dt: d\n   data: [ {} ]\navg_reprojection_error: {rms_px:?}\n",
        k.width_px,
        k.height_px,
        list(&[k.fx_px, 0.0, k.cx_px, 0.0, k.fy_px, k.cy_px, 0.0, 0.0, 1.0]),
        list(&dist_vector(cam)),
    )
}

/// A Kalibr camchain (`camchain.yaml`, the layout `kalibr_calibrate_cameras` writes and its
/// tools read) with one camera `cam0`: `camera_model: pinhole`, `intrinsics: [fu, fv, pu, pv]`,
/// `distortion_model: radtan`, `distortion_coeffs: [k1, k2, r1, r2]` (r1, r2 are OpenCV's p1,
/// p2), `resolution: [width, height]`, `rostopic`.
///
/// # Errors
/// [`CameraFileError::NotRepresentable`] for a camera with `k3 ≠ 0`: Kalibr's radtan model has
/// no r⁶ term, and dropping it would write a different camera.
pub fn to_kalibr_camchain(cam: &CameraModel, rostopic: &str) -> Result<String, CameraFileError> {
    let k = &cam.intrinsics;
    let d = &cam.distortion;
    if d.k3 != 0.0 {
        return Err(CameraFileError::NotRepresentable {
            format: "Kalibr camchain",
            field: "distortion.k3",
            value: format!("{:?}", d.k3),
            reason: "Kalibr's radtan model is k1, k2, r1, r2 (no r⁶ term)",
        });
    }
    Ok(format!(
        "cam0:\n  camera_model: pinhole\n  intrinsics: [{}]\n  distortion_model: radtan\n  distortion_coeffs: [{}]\n  resolution: [{}, {}]\n  rostopic: {rostopic}\n",
        list(&[k.fx_px, k.fy_px, k.cx_px, k.cy_px]),
        list(&[d.k1, d.k2, d.p1, d.p2]),
        k.width_px,
        k.height_px,
    ))
}

/// seagrasp TOML (`[intrinsics]`, `[distortion]`), the format [`load`] reads for any other
/// extension.
///
/// # Errors
/// [`CameraFileError::TomlWrite`] if the camera cannot be written as TOML.
pub fn to_toml(cam: &CameraModel) -> Result<String, CameraFileError> {
    toml::to_string(cam).map_err(|e| CameraFileError::TomlWrite(Box::new(e)))
}

/// Writes `text` (one of the formats above) to `path`.
///
/// # Errors
/// [`CameraFileError::Write`] naming the file.
pub fn write(path: &Path, text: &str) -> Result<(), CameraFileError> {
    std::fs::write(path, text).map_err(|source| CameraFileError::Write {
        path: path.to_owned(),
        source,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_kalibr_camchain_holds_the_camera_and_refuses_k3() {
        let mut c = cam();
        c.distortion.k3 = 0.0;
        let text = to_kalibr_camchain(&c, "/scanner/image_raw").unwrap();
        #[derive(Deserialize)]
        struct Cam {
            camera_model: String,
            intrinsics: Vec<f64>,
            distortion_model: String,
            distortion_coeffs: Vec<f64>,
            resolution: Vec<u32>,
            rostopic: String,
        }
        let parsed: std::collections::BTreeMap<String, Cam> =
            serde_yaml_ng::from_str(&text).unwrap();
        let c0 = &parsed["cam0"];
        let (k, d) = (&c.intrinsics, &c.distortion);
        assert_eq!(c0.camera_model, "pinhole");
        assert_eq!(c0.distortion_model, "radtan");
        assert_eq!(c0.intrinsics, vec![k.fx_px, k.fy_px, k.cx_px, k.cy_px]);
        assert_eq!(c0.distortion_coeffs, vec![d.k1, d.k2, d.p1, d.p2]);
        assert_eq!(c0.resolution, vec![k.width_px, k.height_px]);
        assert_eq!(c0.rostopic, "/scanner/image_raw");
        c.distortion.k3 = 0.01;
        match to_kalibr_camchain(&c, "/x") {
            Err(CameraFileError::NotRepresentable { field, .. }) => {
                assert_eq!(field, "distortion.k3")
            }
            other => panic!("{other:?}"),
        }
    }

    fn cam() -> CameraModel {
        CameraModel {
            intrinsics: PinholeIntrinsics {
                width_px: 1280,
                height_px: 960,
                fx_px: 762.812345678901,
                fy_px: 759.2,
                cx_px: 644.8,
                cy_px: 474.2,
            },
            distortion: BrownConrady {
                k1: -0.2,
                k2: 0.05,
                k3: -0.008,
                p1: 0.0008,
                p2: -0.0005,
            },
        }
    }

    #[test]
    fn ros_and_opencv_yaml_round_trip_exactly() {
        let dir = std::env::temp_dir().join(format!("seagrasp-camfile-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let ros = dir.join("camera_info.yaml");
        write(&ros, &to_ros_yaml(&cam(), "cam")).unwrap();
        assert_eq!(load(&ros).unwrap(), cam());
        let cv = dir.join("opencv.yaml");
        write(&cv, &to_opencv_yaml(&cam(), 0.05)).unwrap();
        assert_eq!(load(&cv).unwrap(), cam());
        let t = dir.join("camera.toml");
        write(&t, &to_toml(&cam()).unwrap()).unwrap();
        assert_eq!(load(&t).unwrap(), cam());
    }

    #[test]
    fn opencv_yaml_reads_as_written_by_opencv() {
        // The layout cv::FileStorage writes (OpenCV's calibration sample), by hand.
        let text = "%YAML:1.0\n---\ncalibration_time: \"x\"\nimage_width: 640\nimage_height: 480\ncamera_matrix: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n   data: [ 5.0e+02, 0., 3.2e+02, 0., 5.1e+02, 2.4e+02, 0., 0., 1. ]\ndistortion_coefficients: !!opencv-matrix\n   rows: 5\n   cols: 1\n   dt: d\n   data: [ -0.1, 0.01, 0.001, -0.002, 0.003 ]\n";
        let dir = std::env::temp_dir().join(format!("seagrasp-camfile-cv-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("cv.yaml");
        std::fs::write(&p, text).unwrap();
        let c = load(&p).unwrap();
        assert_eq!(c.intrinsics.fx_px, 500.0);
        assert_eq!(c.intrinsics.cy_px, 240.0);
        assert_eq!(c.distortion.p1, 0.001);
        assert_eq!(c.distortion.k3, 0.003);
    }

    #[test]
    fn errors_name_the_file_and_field() {
        let dir = std::env::temp_dir().join(format!("seagrasp-camfile-bad-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("bad.yaml");
        std::fs::write(
            &p,
            "image_width: 640\nimage_height: 480\ncamera_matrix:\n  data: [1, 2, 3]\n",
        )
        .unwrap();
        let e = load(&p).unwrap_err();
        assert!(
            matches!(
                e,
                CameraFileError::Field {
                    field: "camera_matrix",
                    ..
                }
            ),
            "{e}"
        );
        assert!(e.to_string().contains("bad.yaml"), "{e}");
        let e = load(&dir.join("missing.toml")).unwrap_err();
        assert!(matches!(e, CameraFileError::Read { .. }), "{e}");
    }
}
