//! Writing the simulated calibration data sets of [`crate::calibration`] and
//! [`crate::scanner_calibration`] to disk, in the layout `seagrasp calibrate` (and
//! [`seagrasp_calib::io`]) reads — what `seagrasp sim calibration-data` writes:
//!
//! ```text
//! DIR/manifest.json            what is in DIR
//! DIR/camera/board_NNN.png     chessboard views (§4.1.1)
//! DIR/camera/board.json        {"cols", "rows", "square_m"}
//! DIR/camera/truth.json        true camera and board poses (scoring only)
//! DIR/arm-fixed/               marker on the wrist, camera fixed to the arm base (§4.2)
//! DIR/arm-pantilt/             the same with the camera on a pan-tilt head
//!   marker_H_NNN.png           marker images (H = head configuration)
//!   samples.csv                image,q1,q2,q3,q4[,pan,tilt]: encoder readings, radians
//!   setup.json                 mount, arm, marker frame, marker board, camera data set
//!   arm.toml, pan_tilt.toml    the kinematic models (seagrasp arm TOML)
//!   truth.json                 true transforms (scoring only)
//! DIR/scanner/                 the laser scanner's four data sets (§4.1):
//!   rig.toml                   the design model (ScannerModel TOML)
//!   board.json                 the chessboard
//!   air-camera/board_NNN.png   §4.1.1 in-air chessboard views
//!   air-laser/frames.csv       §4.1.2: view,board_image,stripe_image,step
//!   air-laser/pose_NN/board.png, step_±SSSS.png   the target's board and stripes
//!   water-camera/, water-laser/  §4.1.3 and §4.1.4, the same under water
//!   truth.toml                 the true model (scoring only)
//! ```

use crate::calibration::{
    calibration_board, calibration_camera, camera_views, hand_eye_dataset, BoardView, Mount,
};
use crate::scanner_calibration::{
    as_built, scanner_calibration_data, LaserTargetView, ScannerDataConfig,
};
use image::GrayImage;
use seagrasp_calib::io::{HandEyeSetup, HandEyeTruth};
use seagrasp_calib::BoardSpec;
use seagrasp_geometry::CameraModel;
use seagrasp_scanner::ScannerModel;
use seagrasp_sim::board::{BoardImaging, ChessboardTarget};
use serde::Serialize;
use serde_json::json;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Why a data set could not be written. File errors name the file and keep the cause.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum DataWriteError {
    /// A folder could not be created.
    #[error("creating {}", dir.display())]
    CreateFolder {
        /// The folder.
        dir: PathBuf,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
    /// A file could not be written.
    #[error("writing {}", path.display())]
    Write {
        /// The file.
        path: PathBuf,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
    /// An image could not be written.
    #[error("writing {}", path.display())]
    Image {
        /// The file.
        path: PathBuf,
        /// The cause.
        #[source]
        source: image::ImageError,
    },
    /// A JSON document could not be produced.
    #[error("serialising {}", path.display())]
    Json {
        /// The file it was for.
        path: PathBuf,
        /// The cause.
        #[source]
        source: serde_json::Error,
    },
    /// The simulator could not render the data set.
    #[error("rendering the data set")]
    Sim(#[from] seagrasp_sim::SimError),
    /// A kinematic model could not be written as TOML.
    #[error("writing a kinematic model")]
    Arm(#[from] seagrasp_arm::ArmError),
    /// A scanner model could not be written as TOML.
    #[error("writing a scanner model")]
    Scanner(#[from] seagrasp_scanner::ScannerError),
}

fn create_dir(dir: &Path) -> Result<(), DataWriteError> {
    std::fs::create_dir_all(dir).map_err(|source| DataWriteError::CreateFolder {
        dir: dir.to_owned(),
        source,
    })
}

fn write_text(path: &Path, text: &str) -> Result<(), DataWriteError> {
    std::fs::write(path, text).map_err(|source| DataWriteError::Write {
        path: path.to_owned(),
        source,
    })
}

fn write_json_pretty(path: &Path, value: &impl Serialize) -> Result<(), DataWriteError> {
    let text = serde_json::to_string_pretty(value).map_err(|source| DataWriteError::Json {
        path: path.to_owned(),
        source,
    })?;
    write_text(path, &text)
}

fn save_png(img: &GrayImage, path: &Path) -> Result<(), DataWriteError> {
    img.save(path).map_err(|source| DataWriteError::Image {
        path: path.to_owned(),
        source,
    })
}

fn board_spec(b: &ChessboardTarget) -> BoardSpec {
    BoardSpec {
        cols: b.cols,
        rows: b.rows,
        square_m: b.square_m,
    }
}

/// Renders `n_views` chessboard views of [`calibration_board`] seen by `camera` (seeded) and
/// writes them to `dir` with `board.json` and `truth.json`; returns the number of images.
///
/// # Errors
/// [`DataWriteError`] naming the file.
pub fn write_camera_set(
    dir: &Path,
    camera: &CameraModel,
    board: &ChessboardTarget,
    n_views: usize,
    seed: u64,
) -> Result<usize, DataWriteError> {
    let views = camera_views(camera, board, &BoardImaging::default(), n_views, seed)?;
    for v in &views {
        save_png(&v.image, &dir.join(&v.name))?;
    }
    write_json_pretty(&dir.join("board.json"), &board_spec(board))?;
    let poses: Vec<_> = views
        .iter()
        .map(|v| json!({"image": v.name, "camera_from_board": v.camera_from_board}))
        .collect();
    write_json_pretty(
        &dir.join("truth.json"),
        &json!({"camera": camera, "board": board, "views": poses}),
    )?;
    Ok(views.len())
}

/// Renders a hand-eye data set (`n_per_head` marker images per head configuration, seeded) for
/// `mount` and writes it to `dir`: images, `samples.csv`, `arm.toml` (and `pan_tilt.toml`),
/// `setup.json` and `truth.json`; returns the number of images.
///
/// # Errors
/// [`DataWriteError`] naming the file.
pub fn write_hand_eye_set(
    dir: &Path,
    mount: Mount,
    n_per_head: usize,
    camera: &CameraModel,
    seed: u64,
) -> Result<usize, DataWriteError> {
    create_dir(dir)?;
    let ds = hand_eye_dataset(mount, camera, &BoardImaging::default(), n_per_head, seed)?;
    let mut csv = String::from("image,q1,q2,q3,q4");
    if ds.pan_tilt.is_some() {
        csv.push_str(",pan,tilt");
    }
    csv.push('\n');
    for s in &ds.samples {
        save_png(&s.image, &dir.join(&s.name))?;
        let vals: Vec<String> = s
            .arm_q
            .iter()
            .chain(&s.pan_tilt_q)
            .map(|v| format!("{v:?}"))
            .collect();
        csv.push_str(&format!("{},{}\n", s.name, vals.join(",")));
    }
    write_text(&dir.join("samples.csv"), &csv)?;
    write_text(&dir.join("arm.toml"), &ds.arm.to_toml_string()?)?;
    if let Some(pt) = &ds.pan_tilt {
        write_text(&dir.join("pan_tilt.toml"), &pt.to_toml_string()?)?;
    }
    let setup = HandEyeSetup {
        mount: match mount {
            Mount::Fixed => "fixed",
            Mount::PanTilt => "pan_tilt",
        }
        .to_owned(),
        arm_model: "arm.toml".to_owned(),
        ee_frame: ds.ee_frame,
        pan_tilt_model: ds.pan_tilt.as_ref().map(|_| "pan_tilt.toml".to_owned()),
        head_frame: ds.pan_tilt.as_ref().map(|_| ds.head_frame),
        marker: board_spec(&ds.marker),
        camera_images: "../camera".to_owned(),
    };
    write_json_pretty(&dir.join("setup.json"), &setup)?;
    let truth = HandEyeTruth {
        ee_from_marker: ds.truth.ee_from_marker,
        base_from_camera: ds.truth.base_from_camera,
        base_from_pan_tilt: ds.truth.base_from_pan_tilt,
        pan_tilt_from_camera: ds.truth.pan_tilt_from_camera,
    };
    write_json_pretty(&dir.join("truth.json"), &truth)?;
    Ok(ds.samples.len())
}

/// Options of the simulated scanner data set.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScannerDataSpec {
    /// Chessboard views per camera set.
    pub views: usize,
    /// Target poses per laser set.
    pub poses: usize,
    /// Galvanometer steps per target pose.
    pub steps: usize,
    /// The design model (the truth is it "as built").
    pub design: ScannerModel,
}

/// The data-set configuration of `spec`: `steps` evenly from −1000 to 1000.
pub fn scanner_data_config(spec: &ScannerDataSpec) -> ScannerDataConfig {
    let n = spec.steps.max(1);
    let steps = if n == 1 {
        vec![0]
    } else {
        (0..n)
            .map(|k| -1000 + (2000 * k / (n - 1)) as i32)
            .collect()
    };
    ScannerDataConfig {
        air_camera_views: spec.views,
        air_laser_poses: spec.poses,
        water_camera_views: spec.views,
        water_laser_poses: spec.poses,
        steps,
        ..ScannerDataConfig::default()
    }
}

fn write_boards(dir: &Path, views: &[BoardView]) -> Result<(), DataWriteError> {
    create_dir(dir)?;
    for v in views {
        save_png(&v.image, &dir.join(&v.name))?;
    }
    Ok(())
}

fn write_laser(dir: &Path, views: &[LaserTargetView]) -> Result<(), DataWriteError> {
    create_dir(dir)?;
    let mut csv = String::from("view,board_image,stripe_image,step\n");
    for v in views {
        let vd = dir.join(&v.name);
        create_dir(&vd)?;
        save_png(&v.board_image, &vd.join("board.png"))?;
        for (s, img) in &v.frames {
            let name = format!("step_{s:+05}.png");
            save_png(img, &vd.join(&name))?;
            csv.push_str(&format!(
                "{},{}/board.png,{}/{name},{s}\n",
                v.name, v.name, v.name
            ));
        }
    }
    write_text(&dir.join("frames.csv"), &csv)
}

/// Renders the scanner data set of `spec` for the design "as built" with `seed` and writes it
/// to `dir` (`DIR/scanner/`); returns the number of images.
///
/// # Errors
/// [`DataWriteError`] naming the file.
pub fn write_scanner_set(
    dir: &Path,
    spec: &ScannerDataSpec,
    seed: u64,
) -> Result<usize, DataWriteError> {
    let truth = as_built(&spec.design, seed);
    let d = scanner_calibration_data(&truth, &scanner_data_config(spec), seed)?;
    create_dir(dir)?;
    write_boards(&dir.join("air-camera"), &d.air_camera)?;
    write_boards(&dir.join("water-camera"), &d.water_camera)?;
    write_laser(&dir.join("air-laser"), &d.air_laser)?;
    write_laser(&dir.join("water-laser"), &d.water_laser)?;
    write_json_pretty(&dir.join("board.json"), &board_spec(&d.board))?;
    spec.design.save_toml(&dir.join("rig.toml"))?;
    truth.save_toml(&dir.join("truth.toml"))?;
    let frames: usize = d
        .air_laser
        .iter()
        .chain(&d.water_laser)
        .map(|v| 1 + v.frames.len())
        .sum();
    Ok(d.air_camera.len() + d.water_camera.len() + frames)
}

/// What [`write_calibration_data`] writes.
#[derive(Debug, Clone, PartialEq)]
pub struct CalibrationDataSpec {
    /// Chessboard views of the camera set.
    pub views: usize,
    /// Marker images of the fixed-mount set (the pan-tilt set takes a sixth of this per head
    /// configuration, at least 3, six configurations).
    pub marker_poses: usize,
    /// The scanner set.
    pub scanner: ScannerDataSpec,
    /// Only the scanner set.
    pub scanner_only: bool,
    /// No scanner set.
    pub skip_scanner: bool,
    /// Seed of every random draw (each set takes its own offset of it).
    pub seed: u64,
}

/// One entry of `manifest.json`.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct ManifestEntry {
    /// Images in the data set.
    pub images: usize,
    /// What the data set is for.
    pub kind: String,
}

/// `manifest.json`: the seed and the data sets (by folder name) in `DIR`.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct Manifest {
    /// The data sets, by folder name.
    pub datasets: BTreeMap<String, ManifestEntry>,
    /// The seed.
    pub seed: u64,
}

impl Manifest {
    /// The number of images of the data set `name` (0 when absent).
    pub fn images(&self, name: &str) -> usize {
        self.datasets.get(name).map_or(0, |e| e.images)
    }
}

const SCANNER_KIND: &str = "laser scanner, four steps (§4.1.1–4.1.4)";

/// Renders and writes the data sets of `spec` to `out` (see the module docs) with
/// `manifest.json`; `progress` is told what is being rendered. Returns the manifest.
///
/// # Errors
/// [`DataWriteError`] naming the file.
pub fn write_calibration_data(
    out: &Path,
    spec: &CalibrationDataSpec,
    mut progress: impl FnMut(&str),
) -> Result<Manifest, DataWriteError> {
    let entry = |kind: &str, images| ManifestEntry {
        images,
        kind: kind.to_owned(),
    };
    let mut datasets = BTreeMap::new();
    if spec.scanner_only {
        progress("rendering the scanner data set");
        let n = write_scanner_set(&out.join("scanner"), &spec.scanner, spec.seed + 3)?;
        datasets.insert("scanner".to_owned(), entry(SCANNER_KIND, n));
    } else {
        let camera = calibration_camera();
        let board = calibration_board();
        let cam_dir = out.join("camera");
        create_dir(&cam_dir)?;
        progress("rendering chessboard views");
        let n_views = write_camera_set(&cam_dir, &camera, &board, spec.views, spec.seed)?;
        progress("rendering the fixed-mount marker set");
        let n_fixed = write_hand_eye_set(
            &out.join("arm-fixed"),
            Mount::Fixed,
            spec.marker_poses,
            &camera,
            spec.seed + 1,
        )?;
        progress("rendering the pan-tilt marker set");
        let per_head = spec.marker_poses.div_ceil(6).max(3);
        let n_pt = write_hand_eye_set(
            &out.join("arm-pantilt"),
            Mount::PanTilt,
            per_head,
            &camera,
            spec.seed + 2,
        )?;
        progress("rendering the scanner data set");
        let n_scanner = if spec.skip_scanner {
            0
        } else {
            write_scanner_set(&out.join("scanner"), &spec.scanner, spec.seed + 3)?
        };
        datasets.insert(
            "camera".to_owned(),
            entry("chessboard views (paper 2 §4.1.1)", n_views),
        );
        datasets.insert(
            "arm-fixed".to_owned(),
            entry("hand-eye, camera fixed to the arm base (§4.2)", n_fixed),
        );
        datasets.insert(
            "arm-pantilt".to_owned(),
            entry("hand-eye, camera on a pan-tilt head (§4.2)", n_pt),
        );
        datasets.insert("scanner".to_owned(), entry(SCANNER_KIND, n_scanner));
    }
    let manifest = Manifest {
        datasets,
        seed: spec.seed,
    };
    write_json_pretty(&out.join("manifest.json"), &manifest)?;
    Ok(manifest)
}
