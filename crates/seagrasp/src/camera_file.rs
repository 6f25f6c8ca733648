//! Camera calibration files: seagrasp TOML (a `CameraModel`) or ROS `camera_info` YAML.

use anyhow::{anyhow, bail, Context, Result};
use seagrasp_geometry::{BrownConrady, CameraModel, PinholeIntrinsics};
use serde::Deserialize;
use std::path::Path;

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

/// Loads a camera: `.yaml`/`.yml` as ROS `camera_info` (plumb_bob: k1, k2, p1, p2, k3),
/// anything else as seagrasp TOML (`[intrinsics]` and optional `[distortion]`).
pub fn load(path: &Path) -> Result<CameraModel> {
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("reading camera file {}", path.display()))?;
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase();
    let cam = if ext == "yaml" || ext == "yml" {
        let de = serde_yaml_ng::Deserializer::from_str(&text);
        let info: RosCameraInfo = serde_path_to_error::deserialize(de).map_err(|e| {
            anyhow!(
                "camera file {}: field '{}': {}",
                path.display(),
                e.path(),
                e.inner()
            )
        })?;
        let k = &info.camera_matrix;
        if k.data.len() != 9 || k.rows.is_some_and(|r| r != 3) || k.cols.is_some_and(|c| c != 3) {
            bail!(
                "camera file {}: field 'camera_matrix': expected a 3×3 matrix, got {} values",
                path.display(),
                k.data.len()
            );
        }
        let d = info
            .distortion_coefficients
            .as_ref()
            .map(|d| d.data.clone())
            .unwrap_or_default();
        if let Some(m) = info.distortion_model.as_deref() {
            if m != "plumb_bob" && m != "rational_polynomial" {
                bail!(
                    "camera file {}: field 'distortion_model' = {m}: only plumb_bob is supported",
                    path.display()
                );
            }
        }
        if !(d.is_empty() || d.len() == 5 || d.len() == 4) {
            bail!("camera file {}: field 'distortion_coefficients': expected 4 or 5 values (k1 k2 p1 p2 [k3]), got {}", path.display(), d.len());
        }
        let g = |i: usize| d.get(i).copied().unwrap_or(0.0);
        CameraModel {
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
        }
    } else {
        let de = toml::Deserializer::parse(&text)
            .map_err(|e| anyhow!("camera file {}: {}", path.display(), e.message()))?;
        serde_path_to_error::deserialize(de).map_err(|e| {
            anyhow!(
                "camera file {}: field '{}': {}",
                path.display(),
                e.path(),
                e.inner().message()
            )
        })?
    };
    cam.validate()
        .map_err(|e| anyhow!("camera file {}: {e}", path.display()))?;
    Ok(cam)
}
