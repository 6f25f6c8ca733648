//! In-air camera calibration (§4.1.1 of paper 2): chessboard views → Zhang's closed form →
//! Levenberg–Marquardt refinement of the pinhole `fx, fy, cx, cy`, the Brown–Conrady
//! `k1, k2, p1, p2, k3` (the model of paper 2's ref. [20], OpenCV's) and every board pose.
//!
//! Reported errors follow OpenCV's `calibrateCamera` exactly so they can be compared:
//! * RMS reprojection error `sqrt(Σ_views Σ_points ‖e‖² / N_points)` where `e` is the 2-D
//!   pixel residual of one corner (its Euclidean length, not per coordinate);
//! * per-view error `sqrt(Σ_points ‖e‖² / n_view)`;
//! * standard deviations `sqrt(diag((JᵀJ)⁻¹) · σ²)` with `σ² = Σ‖e‖² / (2N − n_params)`
//!   (Hartley & Zisserman §5.1.3), `J` the Jacobian at the optimum.

use crate::chessboard::{detect_chessboard, BoardSpec, DetectorConfig};
use crate::pose::{
    intrinsic_vector, pose_from_vectors, project_with_jacobians, set_intrinsics, vectors_from_pose,
    N_INTRINSICS,
};
use crate::zhang::{closed_form, normal_spread_rad, view_homographies};
use crate::CalibError;
use image::GrayImage;
use nalgebra::{DMatrix, DVector};
use rayon::prelude::*;
use seagrasp_geometry::{BrownConrady, CameraModel, PinholeIntrinsics, Point2, Point3, Pose};
use serde::{Deserialize, Serialize};

/// One usable view: its name (file name) and the detected corners in board order.
#[derive(Debug, Clone, PartialEq)]
pub struct View {
    /// Name for reports (file name).
    pub name: String,
    /// Detected corners, in the order of [`BoardSpec::object_points`].
    pub corners: Vec<Point2>,
}

/// Calibration options.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct CalibrationOptions {
    /// Fewest usable views accepted.
    pub min_views: usize,
    /// Smallest spread of board orientations accepted, degrees (all views parallel below it).
    pub min_tilt_spread_deg: f64,
}

impl Default for CalibrationOptions {
    fn default() -> Self {
        Self {
            min_views: 3,
            min_tilt_spread_deg: 3.0,
        }
    }
}

/// The result for one view.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ViewResult {
    /// View name.
    pub name: String,
    /// `camera_from_board`.
    pub camera_from_board: Pose,
    /// `sqrt(Σ‖e‖²/n)` over this view's corners, pixels.
    pub rms_px: f64,
    /// Per corner: detected pixel and residual (projected − detected), pixels.
    pub residuals: Vec<([f64; 2], [f64; 2])>,
}

/// A camera calibration.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CameraCalibration {
    /// The calibrated camera.
    pub camera: CameraModel,
    /// RMS reprojection error `sqrt(Σ‖e‖²/N)` over all corners, pixels (OpenCV's definition).
    pub rms_px: f64,
    /// Standard deviations of `fx, fy, cx, cy, k1, k2, p1, p2, k3`.
    pub std_dev: [f64; N_INTRINSICS],
    /// Zhang's closed-form `fx, fy, cx, cy` (the starting point).
    pub closed_form: [f64; 4],
    /// Per-view results, in input order.
    pub views: Vec<ViewResult>,
    /// Total corners used.
    pub n_points: usize,
    /// Residual evaluations taken by Levenberg–Marquardt.
    pub evaluations: usize,
}

/// Detects the board in every image (in parallel) and calibrates.
///
/// # Errors
/// [`CalibError::TooFewViews`] listing every rejected image and its reason when fewer than
/// `options.min_views` boards are found; otherwise as [`calibrate_camera`].
pub fn calibrate_from_images(
    images: &[(String, GrayImage)],
    board: &BoardSpec,
    detector: &DetectorConfig,
    options: &CalibrationOptions,
) -> Result<(CameraCalibration, Vec<(String, String)>), CalibError> {
    board.validate()?;
    let Some((_, first)) = images.first() else {
        return Err(CalibError::TooFewViews {
            what: "camera calibration",
            usable: 0,
            required: options.min_views,
            rejected: Vec::new(),
        });
    };
    let (w, h) = first.dimensions();
    let (views, rejected) = detect_views(images, board, detector, Some((w, h)));
    if views.len() < options.min_views {
        return Err(CalibError::TooFewViews {
            what: "camera calibration",
            usable: views.len(),
            required: options.min_views,
            rejected,
        });
    }
    let cal = calibrate_camera(w, h, board, &views, options)?;
    Ok((cal, rejected))
}

/// Detects the chessboard in each image (in parallel): the usable views and, in image order,
/// the rejected ones with the reason. With `size`, images of another size are rejected too.
pub(crate) fn detect_views(
    images: &[(String, GrayImage)],
    board: &BoardSpec,
    detector: &DetectorConfig,
    size: Option<(u32, u32)>,
) -> (Vec<View>, Vec<(String, String)>) {
    let results: Vec<Result<View, (String, String)>> = images
        .par_iter()
        .map(|(name, img)| {
            if let Some((w, h)) = size.filter(|&s| img.dimensions() != s) {
                return Err((
                    name.clone(),
                    format!(
                        "image is {}×{}, the first is {w}×{h}",
                        img.width(),
                        img.height()
                    ),
                ));
            }
            detect_chessboard(img, board, detector)
                .map(|corners| View {
                    name: name.clone(),
                    corners,
                })
                .map_err(|e| (name.clone(), e.to_string()))
        })
        .collect();
    let mut views = Vec::new();
    let mut rejected = Vec::new();
    for r in results {
        match r {
            Ok(v) => views.push(v),
            Err(e) => rejected.push(e),
        }
    }
    (views, rejected)
}

/// The bundle adjustment of §4.1.1: the intrinsics and every view's pose in one parameter
/// vector `[k (N_INTRINSICS), ω₀, t₀, ω₁, t₁, …]`.
struct Bundle<'a> {
    object: &'a [Point3],
    views: &'a [View],
}

impl Bundle<'_> {
    fn n_residuals(&self) -> usize {
        2 * self.object.len() * self.views.len()
    }
    fn view_pose(p: &DVector<f64>, v: usize) -> (nalgebra::Vector3<f64>, nalgebra::Vector3<f64>) {
        let o = N_INTRINSICS + 6 * v;
        (
            p.fixed_rows::<3>(o).into_owned(),
            p.fixed_rows::<3>(o + 3).into_owned(),
        )
    }
    fn residuals(&self, p: &DVector<f64>) -> Option<DVector<f64>> {
        let k: Vec<f64> = p.rows(0, N_INTRINSICS).iter().copied().collect();
        let mut r = DVector::zeros(self.n_residuals());
        let n = self.object.len();
        for (v, view) in self.views.iter().enumerate() {
            let (w, t) = Self::view_pose(p, v);
            for (m, (x, obs)) in self.object.iter().zip(&view.corners).enumerate() {
                let (uv, _, _) = project_with_jacobians(&k, &w, &t, x)?;
                let row = 2 * (v * n + m);
                r[row] = uv[0] - obs.x;
                r[row + 1] = uv[1] - obs.y;
            }
        }
        Some(r)
    }
    fn jacobian(&self, p: &DVector<f64>) -> Option<DMatrix<f64>> {
        let k: Vec<f64> = p.rows(0, N_INTRINSICS).iter().copied().collect();
        let mut j = DMatrix::zeros(self.n_residuals(), p.len());
        let n = self.object.len();
        for (v, _) in self.views.iter().enumerate() {
            let (w, t) = Self::view_pose(p, v);
            let col = N_INTRINSICS + 6 * v;
            for (m, x) in self.object.iter().enumerate() {
                let (_, ji, jp) = project_with_jacobians(&k, &w, &t, x)?;
                let row = 2 * (v * n + m);
                for r in 0..2 {
                    for c in 0..N_INTRINSICS {
                        j[(row + r, c)] = ji[r][c];
                    }
                    for c in 0..6 {
                        j[(row + r, col + c)] = jp[r][c];
                    }
                }
            }
        }
        Some(j)
    }
}

/// Calibrates a `width × height` camera from views of `board`.
///
/// # Errors
/// [`CalibError::TooFewViews`] below `options.min_views`; [`CalibError::InvalidInput`] for a view
/// whose corner count does not match the board; [`CalibError::DegenerateViews`] when all boards
/// are (nearly) parallel or the closed form has no real solution; [`CalibError::NotConverged`]
/// if the refinement fails or leaves non-finite parameters.
pub fn calibrate_camera(
    width: u32,
    height: u32,
    board: &BoardSpec,
    views: &[View],
    options: &CalibrationOptions,
) -> Result<CameraCalibration, CalibError> {
    board.validate()?;
    let required = options.min_views.max(3);
    if views.len() < required {
        return Err(CalibError::TooFewViews {
            what: "camera calibration",
            usable: views.len(),
            required,
            rejected: Vec::new(),
        });
    }
    let object = board.object_points();
    for v in views {
        if v.corners.len() != object.len() {
            return Err(CalibError::InvalidInput {
                field: format!("view '{}' corners", v.name),
                value: v.corners.len().to_string(),
                reason: format!("the board has {} inner corners", object.len()),
            });
        }
        if let Some(p) = v
            .corners
            .iter()
            .find(|p| !(p.x.is_finite() && p.y.is_finite()))
        {
            return Err(CalibError::InvalidInput {
                field: format!("view '{}' corner", v.name),
                value: format!("{p:?}"),
                reason: "corner coordinates must be finite".to_owned(),
            });
        }
    }
    let obj2: Vec<[f64; 2]> = object.iter().map(|p| [p.x, p.y]).collect();
    let pairs: Vec<crate::PointPairs> = views
        .iter()
        .map(|v| (obj2.clone(), v.corners.iter().map(|p| [p.x, p.y]).collect()))
        .collect();
    let hs = view_homographies(&pairs)?;
    let (wf, hf) = (f64::from(width), f64::from(height));
    let spread = normal_spread_rad(&hs, wf, hf).to_degrees();
    if spread < options.min_tilt_spread_deg {
        return Err(CalibError::DegenerateViews {
            reason: format!(
                "all {} board views are parallel (orientations differ by at most {spread:.2}°, need ≥ {:.1}°): tilt the board about different axes between views",
                views.len(),
                options.min_tilt_spread_deg
            ),
        });
    }
    let cf = closed_form(&hs, wf, hf)?;
    let [fx, fy, cx, cy] = cf.fx_fy_cx_cy;
    let mut camera = CameraModel {
        intrinsics: PinholeIntrinsics {
            width_px: width,
            height_px: height,
            fx_px: fx,
            fy_px: fy,
            cx_px: cx,
            cy_px: cy,
        },
        distortion: BrownConrady::default(),
    };
    camera.validate().map_err(|_| CalibError::DegenerateViews {
        reason: format!("the closed form gave an invalid camera (fx = {fx}, fy = {fy})"),
    })?;
    let n_params = N_INTRINSICS + 6 * views.len();
    let mut p = DVector::zeros(n_params);
    p.rows_mut(0, N_INTRINSICS)
        .copy_from_slice(&intrinsic_vector(&camera));
    for (v, pose) in cf.poses.iter().enumerate() {
        let (w, t) = vectors_from_pose(pose);
        p.fixed_rows_mut::<3>(N_INTRINSICS + 6 * v).copy_from(&w);
        p.fixed_rows_mut::<3>(N_INTRINSICS + 6 * v + 3)
            .copy_from(&t);
    }
    let bundle = Bundle {
        object: &object,
        views,
    };
    let sol = crate::lm::minimize(
        "camera calibration",
        p,
        Some(200),
        &|p| bundle.residuals(p),
        &|p| bundle.jacobian(p),
    )?;
    if sol.x.iter().any(|x| !x.is_finite()) {
        return Err(CalibError::NotConverged {
            what: "camera calibration",
            reason: sol.termination,
        });
    }
    let k: Vec<f64> = sol.x.rows(0, N_INTRINSICS).iter().copied().collect();
    set_intrinsics(&mut camera, &k);
    camera.validate().map_err(|e| CalibError::NotConverged {
        what: "camera calibration",
        reason: e.to_string(),
    })?;
    let residuals = bundle.residuals(&sol.x).ok_or(CalibError::NotConverged {
        what: "camera calibration",
        reason: "a corner projects behind the camera at the optimum".to_owned(),
    })?;
    let jac = bundle.jacobian(&sol.x).ok_or(CalibError::NotConverged {
        what: "camera calibration",
        reason: "a corner projects behind the camera at the optimum".to_owned(),
    })?;
    let n_points = object.len() * views.len();
    let sum_sq = residuals.norm_squared();
    let rms_px = (sum_sq / n_points as f64).sqrt();
    let dof = (2 * n_points).saturating_sub(n_params).max(1);
    let sigma2 = sum_sq / dof as f64;
    let jtj = jac.transpose() * &jac;
    let cov = jtj
        .clone()
        .cholesky()
        .map(|c| c.inverse())
        .or_else(|| jtj.pseudo_inverse(1e-12).ok());
    let mut std_dev = [f64::NAN; N_INTRINSICS];
    if let Some(cov) = cov {
        for (i, s) in std_dev.iter_mut().enumerate() {
            *s = (cov[(i, i)] * sigma2).max(0.0).sqrt();
        }
    }
    let n = object.len();
    let view_results = views
        .iter()
        .enumerate()
        .map(|(v, view)| {
            let (w, t) = Bundle::view_pose(&sol.x, v);
            let res: Vec<([f64; 2], [f64; 2])> = (0..n)
                .map(|m| {
                    let row = 2 * (v * n + m);
                    (
                        [view.corners[m].x, view.corners[m].y],
                        [residuals[row], residuals[row + 1]],
                    )
                })
                .collect();
            let ss: f64 = res.iter().map(|(_, e)| e[0] * e[0] + e[1] * e[1]).sum();
            ViewResult {
                name: view.name.clone(),
                camera_from_board: pose_from_vectors(&w, &t),
                rms_px: (ss / n as f64).sqrt(),
                residuals: res,
            }
        })
        .collect();
    Ok(CameraCalibration {
        camera,
        rms_px,
        std_dev,
        closed_form: cf.fx_fy_cx_cy,
        views: view_results,
        n_points,
        evaluations: sol.evaluations,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pose::pose_from_vectors;
    use nalgebra::Vector3;
    use rand::{Rng, SeedableRng};

    fn truth() -> CameraModel {
        CameraModel {
            intrinsics: PinholeIntrinsics {
                width_px: 640,
                height_px: 480,
                fx_px: 510.0,
                fy_px: 505.0,
                cx_px: 322.0,
                cy_px: 241.0,
            },
            distortion: BrownConrady {
                k1: -0.12,
                k2: 0.02,
                k3: -0.004,
                p1: 0.0008,
                p2: -0.0005,
            },
        }
    }

    fn synthetic_views(noise_px: f64, seed: u64) -> (BoardSpec, Vec<View>) {
        let board = BoardSpec {
            cols: 9,
            rows: 6,
            square_m: 0.025,
        };
        let cam = truth();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let obj = board.object_points();
        let mut views = Vec::new();
        while views.len() < 15 {
            let w = Vector3::new(
                rng.random_range(-0.6..0.6),
                rng.random_range(-0.6..0.6),
                rng.random_range(-0.4..0.4),
            );
            let t = Vector3::new(
                rng.random_range(-0.15..0.0),
                rng.random_range(-0.12..0.0),
                rng.random_range(0.35..0.6),
            );
            let pose = pose_from_vectors(&w, &t);
            let px: Option<Vec<Point2>> = obj
                .iter()
                .map(|p| cam.project(&(pose * p)).ok().filter(|q| cam.contains(q)))
                .collect();
            if let Some(px) = px {
                let corners = px
                    .iter()
                    .map(|q| {
                        let n: (f64, f64) = (
                            rng.sample(rand_distr::StandardNormal),
                            rng.sample(rand_distr::StandardNormal),
                        );
                        Point2::new(q.x + noise_px * n.0, q.y + noise_px * n.1)
                    })
                    .collect();
                views.push(View {
                    name: format!("v{}", views.len()),
                    corners,
                });
            }
        }
        (board, views)
    }

    #[test]
    fn exact_corners_recover_the_camera_exactly() {
        let (board, views) = synthetic_views(0.0, 3);
        let cal =
            calibrate_camera(640, 480, &board, &views, &CalibrationOptions::default()).unwrap();
        let t = intrinsic_vector(&truth());
        let e = intrinsic_vector(&cal.camera);
        for i in 0..N_INTRINSICS {
            assert!(
                (t[i] - e[i]).abs() < 1e-6 * (1.0 + t[i].abs()),
                "param {i}: {} vs {}",
                e[i],
                t[i]
            );
        }
        assert!(cal.rms_px < 1e-6);
    }

    #[test]
    fn noisy_corners_rms_and_std_dev_match_the_noise() {
        // With σ = 0.2 px per coordinate, ‖e‖ has E[‖e‖²] = 2σ² less the fitted dof share, so
        // the RMS is ≈ 0.2·√2·sqrt(1 − n_params/2N) ≈ 0.27 px; the truth lies within ~4 std devs.
        let (board, views) = synthetic_views(0.2, 5);
        let cal =
            calibrate_camera(640, 480, &board, &views, &CalibrationOptions::default()).unwrap();
        let n = cal.n_points as f64;
        let np = (9 + 6 * views.len()) as f64;
        let expected = 0.2 * 2f64.sqrt() * (1.0 - np / (2.0 * n)).sqrt();
        assert!(
            (cal.rms_px - expected).abs() < 0.1 * expected,
            "rms {} vs {expected}",
            cal.rms_px
        );
        let t = intrinsic_vector(&truth());
        let e = intrinsic_vector(&cal.camera);
        for i in 0..N_INTRINSICS {
            assert!(cal.std_dev[i] > 0.0);
            assert!(
                (t[i] - e[i]).abs() < 5.0 * cal.std_dev[i],
                "param {i}: error {} vs σ {}",
                e[i] - t[i],
                cal.std_dev[i]
            );
        }
    }

    #[test]
    fn too_few_and_parallel_views_are_errors() {
        let (board, views) = synthetic_views(0.0, 7);
        let err = calibrate_camera(
            640,
            480,
            &board,
            &views[..2],
            &CalibrationOptions::default(),
        )
        .unwrap_err();
        assert!(
            matches!(
                err,
                CalibError::TooFewViews {
                    usable: 2,
                    required: 3,
                    ..
                }
            ),
            "{err}"
        );
        // Fronto-parallel boards translated around: parallel planes.
        let cam = truth();
        let obj = board.object_points();
        let parallel: Vec<View> = (0..6)
            .map(|i| {
                let pose = Pose::translation(-0.1 + 0.01 * i as f64, -0.06, 0.4 + 0.03 * i as f64);
                View {
                    name: format!("p{i}"),
                    corners: obj
                        .iter()
                        .map(|p| cam.project(&(pose * p)).unwrap())
                        .collect(),
                }
            })
            .collect();
        let err = calibrate_camera(640, 480, &board, &parallel, &CalibrationOptions::default())
            .unwrap_err();
        assert!(matches!(err, CalibError::DegenerateViews { .. }), "{err}");
        assert!(err.to_string().contains("parallel"), "{err}");
    }
}
