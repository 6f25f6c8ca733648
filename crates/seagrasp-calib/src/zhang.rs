//! Zhang's closed-form camera calibration (Z. Zhang, *A flexible new technique for camera
//! calibration*, IEEE TPAMI 2000, §3.1), with zero skew.
//!
//! Each view's homography `H = λ K [r1 r2 t]` gives two linear constraints on the image of the
//! absolute conic `B = K⁻ᵀK⁻¹`: `h1ᵀBh2 = 0` and `h1ᵀBh1 = h2ᵀBh2`. With zero skew `B12 = 0`,
//! leaving 5 unknowns up to scale, so three views in general position determine `K`. Pixel
//! coordinates are first normalised (scaled by the image size, centred) for conditioning.

use crate::pose::{homography, pose_from_homography, smallest_right_singular_vector};
use crate::CalibError;
use nalgebra::{DMatrix, Matrix3};
use seagrasp_geometry::Pose;

/// The closed-form estimate: `K` and one camera-from-board pose per view.
#[derive(Debug, Clone, PartialEq)]
pub struct ClosedForm {
    /// Focal lengths and principal point `[fx, fy, cx, cy]`, pixels.
    pub fx_fy_cx_cy: [f64; 4],
    /// Per-view `camera_from_board`.
    pub poses: Vec<Pose>,
}

/// Homographies of board `(X, Y)` to pixels for every view.
///
/// # Errors
/// [`CalibError::DegenerateViews`] if a view's points are collinear.
pub fn view_homographies(views: &[crate::PointPairs]) -> Result<Vec<Matrix3<f64>>, CalibError> {
    views
        .iter()
        .enumerate()
        .map(|(i, (obj, img))| {
            homography(obj, img).ok_or_else(|| CalibError::DegenerateViews {
                reason: format!("view {i}: board points are collinear"),
            })
        })
        .collect()
}

/// The largest angle between the board planes of any two views, radians, from the homographies
/// decomposed with a nominal camera (`f` = image width, principal point at the centre): the
/// spread of plane normals hardly depends on the exact `K`, and a spread near zero (all boards
/// parallel) leaves Zhang's system without a solution.
pub fn normal_spread_rad(homographies: &[Matrix3<f64>], width: f64, height: f64) -> f64 {
    let k_inv = nominal_k(width, height)
        .try_inverse()
        .unwrap_or_else(Matrix3::identity);
    let normals: Vec<_> = homographies
        .iter()
        .filter_map(|h| pose_from_homography(&(k_inv * h)))
        .map(|p| p.rotation * nalgebra::Vector3::z())
        .collect();
    let mut max = 0.0f64;
    for (i, a) in normals.iter().enumerate() {
        for b in &normals[i + 1..] {
            max = max.max(a.dot(b).clamp(-1.0, 1.0).acos());
        }
    }
    max
}

fn nominal_k(width: f64, height: f64) -> Matrix3<f64> {
    Matrix3::new(
        width,
        0.0,
        width / 2.0,
        0.0,
        width,
        height / 2.0,
        0.0,
        0.0,
        1.0,
    )
}

/// Zhang's closed form from per-view homographies (board `(X, Y)` → pixels).
///
/// # Errors
/// [`CalibError::TooFewViews`] for fewer than 3 views; [`CalibError::DegenerateViews`] when the
/// board planes are (nearly) parallel or the conic is not positive definite.
pub fn closed_form(
    homographies: &[Matrix3<f64>],
    width: f64,
    height: f64,
) -> Result<ClosedForm, CalibError> {
    if homographies.len() < 3 {
        return Err(CalibError::TooFewViews {
            what: "Zhang's closed form",
            usable: homographies.len(),
            required: 3,
            rejected: Vec::new(),
        });
    }
    // Normalise pixels: p' = T p with T mapping the image to about [-1, 1]².
    let s = 2.0 / width.max(height);
    let t = Matrix3::new(
        s,
        0.0,
        -s * width / 2.0,
        0.0,
        s,
        -s * height / 2.0,
        0.0,
        0.0,
        1.0,
    );
    let hs: Vec<Matrix3<f64>> = homographies.iter().map(|h| t * h).collect();
    // Unknowns b = [B11, B22, B13, B23, B33] (B12 = 0).
    let v = |h: &Matrix3<f64>, i: usize, j: usize| -> [f64; 5] {
        let (hi, hj) = (h.column(i), h.column(j));
        [
            hi[0] * hj[0],
            hi[1] * hj[1],
            hi[2] * hj[0] + hi[0] * hj[2],
            hi[2] * hj[1] + hi[1] * hj[2],
            hi[2] * hj[2],
        ]
    };
    let mut a = DMatrix::<f64>::zeros(2 * hs.len(), 5);
    for (n, h) in hs.iter().enumerate() {
        let hn = h / h.norm();
        let v12 = v(&hn, 0, 1);
        let v11 = v(&hn, 0, 0);
        let v22 = v(&hn, 1, 1);
        for c in 0..5 {
            a[(2 * n, c)] = v12[c];
            a[(2 * n + 1, c)] = v11[c] - v22[c];
        }
    }
    let sv = a.clone().svd(false, false).singular_values;
    let (smax, smin2) = {
        let mut s: Vec<f64> = sv.iter().copied().collect();
        s.sort_by(|x, y| y.total_cmp(x));
        (s[0], s[s.len() - 2])
    };
    if !(smin2 > 1e-6 * smax) {
        return Err(CalibError::DegenerateViews {
            reason: format!(
                "the {} views' constraints on the intrinsics have rank {} of the 4 needed (all boards parallel, or all tilted about one axis): tilt the board about different axes",
                hs.len(),
                sv.iter().filter(|&&x| x > 1e-6 * smax).count()
            ),
        });
    }
    let b = smallest_right_singular_vector(&a).ok_or_else(|| CalibError::DegenerateViews {
        reason: "Zhang's system has no null vector".to_owned(),
    })?;
    let (mut b11, mut b22, mut b13, mut b23, mut b33) = (b[0], b[1], b[2], b[3], b[4]);
    if b11 < 0.0 {
        (b11, b22, b13, b23, b33) = (-b11, -b22, -b13, -b23, -b33);
    }
    let not_pd = || {
        CalibError::DegenerateViews {
        reason: "the closed form gives no real camera (conic not positive definite): views too similar or too few corners".to_owned(),
    }
    };
    if !(b11 > 0.0 && b22 > 0.0) {
        return Err(not_pd());
    }
    let v0 = -b23 / b22;
    let lambda = b33 - (b13 * b13 + v0 * (-b11 * b23)) / b11;
    let alpha2 = lambda / b11;
    let beta2 = lambda / b22;
    if !(alpha2 > 0.0 && beta2 > 0.0) {
        return Err(not_pd());
    }
    let (alpha, beta) = (alpha2.sqrt(), beta2.sqrt());
    let u0 = -b13 * alpha2 / lambda;
    // Undo the normalisation: K = T⁻¹ K'.
    let kp = Matrix3::new(alpha, 0.0, u0, 0.0, beta, v0, 0.0, 0.0, 1.0);
    let t_inv = t.try_inverse().ok_or_else(not_pd)?;
    let k = t_inv * kp;
    let k = k / k[(2, 2)];
    let k_inv = k.try_inverse().ok_or_else(not_pd)?;
    let poses = homographies
        .iter()
        .map(|h| pose_from_homography(&(k_inv * h)).ok_or_else(not_pd))
        .collect::<Result<Vec<_>, _>>()?;
    Ok(ClosedForm {
        fx_fy_cx_cy: [k[(0, 0)], k[(1, 1)], k[(0, 2)], k[(1, 2)]],
        poses,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pose::pose_from_vectors;
    use nalgebra::Vector3;

    #[test]
    fn exact_homographies_give_exact_intrinsics() {
        let k = Matrix3::new(800.0, 0.0, 330.0, 0.0, 790.0, 250.0, 0.0, 0.0, 1.0);
        let poses = [
            pose_from_vectors(
                &Vector3::new(0.3, 0.1, 0.0),
                &Vector3::new(-0.1, -0.05, 0.8),
            ),
            pose_from_vectors(
                &Vector3::new(-0.2, 0.35, 0.2),
                &Vector3::new(-0.05, -0.1, 0.9),
            ),
            pose_from_vectors(
                &Vector3::new(0.1, -0.3, -0.1),
                &Vector3::new(-0.08, 0.0, 0.7),
            ),
            pose_from_vectors(
                &Vector3::new(-0.4, -0.1, 0.3),
                &Vector3::new(0.0, -0.06, 1.0),
            ),
        ];
        let hs: Vec<Matrix3<f64>> = poses
            .iter()
            .map(|p| {
                let r = p.rotation.to_rotation_matrix();
                let m = r.matrix();
                let t = p.translation.vector;
                k * Matrix3::from_columns(&[m.column(0).into_owned(), m.column(1).into_owned(), t])
            })
            .collect();
        let cf = closed_form(&hs, 640.0, 480.0).unwrap();
        let [fx, fy, cx, cy] = cf.fx_fy_cx_cy;
        assert!((fx - 800.0).abs() < 1e-6 && (fy - 790.0).abs() < 1e-6);
        assert!((cx - 330.0).abs() < 1e-6 && (cy - 250.0).abs() < 1e-6);
        for (est, truth) in cf.poses.iter().zip(&poses) {
            assert!((est.translation.vector - truth.translation.vector).norm() < 1e-9);
        }
    }

    #[test]
    fn parallel_boards_are_degenerate() {
        let k = Matrix3::new(800.0, 0.0, 330.0, 0.0, 790.0, 250.0, 0.0, 0.0, 1.0);
        let hs: Vec<Matrix3<f64>> = (0..6)
            .map(|i| {
                let t = Vector3::new(-0.1 + 0.03 * i as f64, -0.05, 0.8 + 0.05 * i as f64);
                k * Matrix3::from_columns(&[Vector3::x(), Vector3::y(), t])
            })
            .collect();
        assert!(normal_spread_rad(&hs, 640.0, 480.0) < 1e-6);
        assert!(matches!(
            closed_form(&hs, 640.0, 480.0),
            Err(CalibError::DegenerateViews { .. })
        ));
    }
}
