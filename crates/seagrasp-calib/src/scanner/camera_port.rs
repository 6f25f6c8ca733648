//! §4.1.3 of paper 2: the camera viewport, and the refracted board pose used by §4.1.4.

use super::helpers::*;
use super::scoring::*;
use super::*;
use crate::pose::{estimate_planar_pose, pose_from_vectors, vectors_from_pose};
use crate::CalibError;
use nalgebra::DVector;
use seagrasp_geometry::{BrownConrady, CameraModel, Point2, Point3, Pose, Vector3};
use seagrasp_scanner::{Scanner, ScannerModel, Viewport};
use std::time::Instant;

// ---------------------------------------------------------------------------------------------
// §4.1.3 and the refracted board pose of §4.1.4.

/// A viewport from 3 parameters relative to `base`: the normal tilted by `(x0, x1)` in its
/// tangent plane and the offset `x2`; thickness and material are `base`'s.
pub(super) fn port_from(base: &Viewport, x: &[f64]) -> Viewport {
    let n0 = Vector3::from(base.normal).normalize();
    let e1 = n0
        .cross(&Vector3::x())
        .try_normalize(1e-9)
        .unwrap_or_else(|| n0.cross(&Vector3::y()).normalize());
    let e2 = n0.cross(&e1);
    let n = (n0 + e1 * x[0] + e2 * x[1]).normalize();
    Viewport {
        normal: [n.x, n.y, n.z],
        offset_m: x[2],
        thickness_m: base.thickness_m,
        n_material: base.n_material,
    }
}

/// The scanner with `camera_port` replaced, if valid.
pub(super) fn with_camera_port(model: &ScannerModel, port: Viewport) -> Option<Scanner> {
    let mut m = *model;
    m.camera_port = port;
    Scanner::new(m).ok()
}

/// Ray-to-corner offsets (Fig. 7): for each corner, the 3-vector from its refracted pixel ray
/// to the corner; 1 m where a ray cannot be traced.
pub(super) fn corner_offsets(
    scanner: &Scanner,
    dirs: &[Vector3],
    object: &[Point3],
    pose: &Pose,
    out: &mut Vec<f64>,
) {
    for (d, x) in dirs.iter().zip(object) {
        let p = pose * x;
        match scanner.trace_camera_direction(nalgebra::Unit::new_unchecked(*d)) {
            Ok(path) => {
                let r = path.in_water();
                let v = p - r.origin;
                let e = v - r.direction.into_inner() * v.dot(&r.direction);
                out.extend_from_slice(&[e.x, e.y, e.z]);
            }
            Err(_) => out.extend_from_slice(&[1.0, 1.0, 1.0]),
        }
    }
}

/// Undistorted unit ray directions of pixels.
pub(super) fn pixel_dirs(
    camera: &CameraModel,
    pixels: &[Point2],
) -> Result<Vec<Vector3>, CalibError> {
    pixels
        .iter()
        .map(|p| Ok(camera.unproject(p)?.into_inner()))
        .collect()
}

/// First guess of an underwater board pose: the pinhole with focal lengths × `n_water/n_air`
/// on the undistorted corners.
pub(super) fn water_pose_guess(
    model: &ScannerModel,
    object: &[Point3],
    dirs: &[Vector3],
) -> Result<Pose, CalibError> {
    let r = model.media.n_water / model.media.n_air;
    let k = model.camera.intrinsics;
    let mut cam = model.camera;
    cam.distortion = BrownConrady::default();
    cam.intrinsics.fx_px *= r;
    cam.intrinsics.fy_px *= r;
    let px: Vec<Point2> = dirs
        .iter()
        .map(|d| {
            Point2::new(
                cam.intrinsics.fx_px * d.x / d.z + k.cx_px,
                cam.intrinsics.fy_px * d.y / d.z + k.cy_px,
            )
        })
        .collect();
    Ok(estimate_planar_pose(&cam, object, &px)?.camera_from_target)
}

/// The pose of a board under water with the camera port known (the minimisation of §4.1.3 with
/// `Ω_C` fixed, as §4.1.4 prescribes).
pub(super) fn refracted_pose(
    scanner: &Scanner,
    object: &[Point3],
    dirs: &[Vector3],
) -> Result<(Pose, f64), CalibError> {
    let init = water_pose_guess(scanner.model(), object, dirs)?;
    let (w0, t0) = vectors_from_pose(&init);
    let f = |x: &[f64]| {
        let pose = pose_from_vectors(
            &Vector3::new(x[0], x[1], x[2]),
            &Vector3::new(x[3], x[4], x[5]),
        );
        let mut r = Vec::with_capacity(3 * dirs.len());
        corner_offsets(scanner, dirs, object, &pose, &mut r);
        DVector::from_vec(r)
    };
    let x0 = [w0.x, w0.y, w0.z, t0.x, t0.y, t0.z];
    let (x, r) = least_squares(
        "underwater target pose (§4.1.4)",
        &f,
        &x0,
        &[1e-2, 1e-2, 1e-2, 1e-3, 1e-3, 1e-3],
    )?;
    Ok((
        pose_from_vectors(
            &Vector3::new(x[0], x[1], x[2]),
            &Vector3::new(x[3], x[4], x[5]),
        ),
        r,
    ))
}

/// §4.1.3: the camera viewport `Ω_C` and every board pose from underwater chessboard views,
/// minimising the distance between each corner and its pixel's ray refracted on both
/// interfaces (Fig. 7). The camera is `model`'s (from §4.1.1); the viewport starts from
/// `model.camera_port` (the design).
///
/// # Errors
/// [`CalibError::TooFewViews`] below `options.camera.min_views`; [`CalibError::DegenerateViews`]
/// when the boards are all parallel; [`CalibError::NotConverged`].
pub fn camera_port(
    model: &ScannerModel,
    data: &ScannerData,
    options: &ScannerCalibOptions,
    truth: Option<&ScannerModel>,
) -> Result<(Viewport, StepReport), CalibError> {
    let t0 = Instant::now();
    let required = options.camera.min_views.max(2);
    if data.water_camera.len() < required {
        return Err(CalibError::TooFewViews {
            what: "camera viewport calibration (§4.1.3)",
            usable: data.water_camera.len(),
            required,
            rejected: Vec::new(),
        });
    }
    let object = data.board.object_points();
    let design = Scanner::new(*model)?;
    let mut dirs = Vec::new();
    let mut poses = Vec::new();
    let mut rejected = Vec::new();
    for v in &data.water_camera {
        if v.corners.len() != object.len() {
            rejected.push((
                v.name.clone(),
                format!("{} corners, board has {}", v.corners.len(), object.len()),
            ));
            continue;
        }
        let d = pixel_dirs(&model.camera, &v.corners)?;
        match refracted_pose(&design, &object, &d) {
            Ok((p, _)) => {
                poses.push(p);
                dirs.push(d);
            }
            Err(e) => rejected.push((v.name.clone(), e.to_string())),
        }
    }
    if poses.len() < required {
        return Err(CalibError::TooFewViews {
            what: "camera viewport calibration (§4.1.3)",
            usable: poses.len(),
            required,
            rejected,
        });
    }
    let normals: Vec<Vector3> = poses.iter().map(|p| p.rotation * Vector3::z()).collect();
    check_target_spread(
        &normals,
        options.camera.min_tilt_spread_deg,
        "camera viewport (§4.1.3)",
    )?;
    let base = model.camera_port;
    let nv = poses.len();
    let residual = |x: &[f64]| -> DVector<f64> {
        let port = port_from(&base, &x[..3]);
        let n = 3 * object.len() * nv;
        let Some(sc) = with_camera_port(model, port) else {
            return DVector::from_element(n, 1.0);
        };
        let mut r = Vec::with_capacity(n);
        for (v, d) in dirs.iter().enumerate() {
            let p = &x[3 + 6 * v..3 + 6 * v + 6];
            let pose = pose_from_vectors(
                &Vector3::new(p[0], p[1], p[2]),
                &Vector3::new(p[3], p[4], p[5]),
            );
            corner_offsets(&sc, d, &object, &pose, &mut r);
        }
        DVector::from_vec(r)
    };
    let mut x0 = vec![0.0, 0.0, base.offset_m];
    let mut scale = vec![1e-2, 1e-2, 1e-3];
    for p in &poses {
        let (w, t) = vectors_from_pose(p);
        x0.extend_from_slice(&[w.x, w.y, w.z, t.x, t.y, t.z]);
        scale.extend_from_slice(&[1e-2, 1e-2, 1e-2, 1e-3, 1e-3, 1e-3]);
    }
    let initial = rms(&residual(&x0));
    let (x, r) = least_squares("camera viewport (§4.1.3)", &residual, &x0, &scale)?;
    let port = port_from(&base, &x[..3]);
    // RMS of the 3-D distance (the residual has 3 components per corner).
    let to_distance = 3f64.sqrt() * 1e3;
    let report = StepReport {
        section: "4.1.3",
        name: "camera viewport: normal and offset (and the board poses); thickness from the design",
        residual_name: "rms_ray_to_corner_mm",
        residual: r * to_distance,
        initial_residual: Some(initial * to_distance),
        observations: object.len() * nv,
        views_used: nv,
        rejected,
        errors: truth
            .map(|t| port_errors("camera_port", &port, &t.camera_port))
            .unwrap_or_default(),
        time_s: t0.elapsed().as_secs_f64(),
    };
    Ok((port, report))
}
