//! §4.1.1 of paper 2: the in-air camera.

use super::*;
use crate::camera::{calibrate_camera, View};
use crate::CalibError;
use seagrasp_geometry::CameraModel;
use seagrasp_scanner::ScannerModel;
use std::time::Instant;

// ---------------------------------------------------------------------------------------------
// §4.1.1

/// §4.1.1: the in-air camera from chessboard views ([`calibrate_camera`]): the camera views and
/// the boards of the in-air laser targets.
///
/// # Errors
/// As [`calibrate_camera`] (too few views, all boards parallel, …).
pub fn in_air_camera(
    data: &ScannerData,
    options: &ScannerCalibOptions,
    truth: Option<&ScannerModel>,
) -> Result<(CameraModel, StepReport), CalibError> {
    let t0 = Instant::now();
    // Every in-air chessboard view serves: the camera views and the laser targets' boards.
    let n_targets = data.board.object_points().len();
    let views: Vec<View> = data
        .air_camera
        .iter()
        .cloned()
        .chain(
            data.air_laser
                .iter()
                .filter(|v| v.board_corners.len() == n_targets)
                .map(|v| View {
                    name: format!("{} (laser target)", v.name),
                    corners: v.board_corners.clone(),
                }),
        )
        .collect();
    let cal = calibrate_camera(
        data.width_px,
        data.height_px,
        &data.board,
        &views,
        &options.camera,
    )?;
    let mut errors = Vec::new();
    if let Some(t) = truth {
        let (e, k) = (&cal.camera, &t.camera);
        let pairs = [
            ("fx_px", e.intrinsics.fx_px, k.intrinsics.fx_px),
            ("fy_px", e.intrinsics.fy_px, k.intrinsics.fy_px),
            ("cx_px", e.intrinsics.cx_px, k.intrinsics.cx_px),
            ("cy_px", e.intrinsics.cy_px, k.intrinsics.cy_px),
            ("k1", e.distortion.k1, k.distortion.k1),
            ("k2", e.distortion.k2, k.distortion.k2),
            ("k3", e.distortion.k3, k.distortion.k3),
            ("p1", e.distortion.p1, k.distortion.p1),
            ("p2", e.distortion.p2, k.distortion.p2),
        ];
        errors = pairs
            .iter()
            .map(|&(n, a, b)| ParameterError {
                name: n.to_owned(),
                estimate: a,
                truth: b,
                error: (a - b).abs(),
            })
            .collect();
    }
    let report = StepReport {
        section: "4.1.1",
        name: "in-air camera: fx, fy, cx, cy, k1-k3, p1-p2",
        residual_name: "rms_reprojection_px",
        residual: cal.rms_px,
        initial_residual: None,
        observations: cal.n_points,
        views_used: cal.views.len(),
        rejected: Vec::new(),
        errors,
        time_s: t0.elapsed().as_secs_f64(),
    };
    Ok((cal.camera, report))
}
