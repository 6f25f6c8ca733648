//! Rotation vectors, the reprojection model shared by camera calibration and marker pose, and
//! the pose of a planar target seen by a calibrated camera.

use crate::CalibError;
use nalgebra::{DMatrix, DVector, Matrix3, Rotation3, Translation3, UnitQuaternion, Vector3};
use seagrasp_geometry::{CameraModel, Point2, Point3, Pose};

/// The pose `(R(ω), t)` of a rotation vector `ω` (axis × angle) and translation `t`.
pub fn pose_from_vectors(omega: &Vector3<f64>, t: &Vector3<f64>) -> Pose {
    Pose::from_parts(
        Translation3::from(*t),
        UnitQuaternion::from_scaled_axis(*omega),
    )
}

/// The rotation vector and translation of a pose (inverse of [`pose_from_vectors`]).
pub fn vectors_from_pose(pose: &Pose) -> (Vector3<f64>, Vector3<f64>) {
    (pose.rotation.scaled_axis(), pose.translation.vector)
}

/// `[v]×`, the cross-product matrix.
pub fn skew(v: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -v.z, v.y, v.z, 0.0, -v.x, -v.y, v.x, 0.0)
}

/// The right Jacobian of SO(3) at `ω`: `R(ω + δ) ≈ R(ω)·Exp(J_r(ω) δ)`.
pub fn right_jacobian(omega: &Vector3<f64>) -> Matrix3<f64> {
    let theta = omega.norm();
    let k = skew(omega);
    if theta < 1e-6 {
        return Matrix3::identity() - 0.5 * k + k * k / 6.0;
    }
    let t2 = theta * theta;
    Matrix3::identity() - (1.0 - theta.cos()) / t2 * k
        + (theta - theta.sin()) / (t2 * theta) * k * k
}

/// `∂(R(ω) X)/∂ω = −R [X]× J_r(ω)`.
pub fn rotate_jacobian(omega: &Vector3<f64>, x: &Vector3<f64>) -> Matrix3<f64> {
    let r = Rotation3::from_scaled_axis(*omega);
    -(r.matrix() * skew(x) * right_jacobian(omega))
}

/// Intrinsics in the order refined by camera calibration: `fx, fy, cx, cy, k1, k2, p1, p2, k3`
/// (OpenCV's order, so standard deviations line up with `calibrateCamera`'s).
pub const N_INTRINSICS: usize = 9;

/// The intrinsic parameter vector of a camera (order of [`N_INTRINSICS`]).
pub fn intrinsic_vector(cam: &CameraModel) -> [f64; N_INTRINSICS] {
    let k = &cam.intrinsics;
    let d = &cam.distortion;
    [
        k.fx_px, k.fy_px, k.cx_px, k.cy_px, d.k1, d.k2, d.p1, d.p2, d.k3,
    ]
}

/// Writes an intrinsic vector back into a camera (image size unchanged).
pub fn set_intrinsics(cam: &mut CameraModel, p: &[f64]) {
    cam.intrinsics.fx_px = p[0];
    cam.intrinsics.fy_px = p[1];
    cam.intrinsics.cx_px = p[2];
    cam.intrinsics.cy_px = p[3];
    cam.distortion.k1 = p[4];
    cam.distortion.k2 = p[5];
    cam.distortion.p1 = p[6];
    cam.distortion.p2 = p[7];
    cam.distortion.k3 = p[8];
}

/// Projection of object point `x` through pose `(ω, t)` and intrinsics `k` (order of
/// [`N_INTRINSICS`]), with `∂uv/∂k` (2×9) and `∂uv/∂(ω, t)` (2×6). `None` behind the camera.
#[allow(clippy::type_complexity)]
pub fn project_with_jacobians(
    k: &[f64],
    omega: &Vector3<f64>,
    t: &Vector3<f64>,
    x: &Point3,
) -> Option<([f64; 2], [[f64; N_INTRINSICS]; 2], [[f64; 6]; 2])> {
    let (fx, fy) = (k[0], k[1]);
    let (k1, k2, p1, p2, k3) = (k[4], k[5], k[6], k[7], k[8]);
    let r = Rotation3::from_scaled_axis(*omega);
    let pc = r * x.coords + t;
    if !(pc.z > 1e-9) {
        return None;
    }
    let iz = 1.0 / pc.z;
    let (xn, yn) = (pc.x * iz, pc.y * iz);
    let r2 = xn * xn + yn * yn;
    let r4 = r2 * r2;
    let r6 = r4 * r2;
    let radial = 1.0 + k1 * r2 + k2 * r4 + k3 * r6;
    let xd = xn * radial + 2.0 * p1 * xn * yn + p2 * (r2 + 2.0 * xn * xn);
    let yd = yn * radial + p1 * (r2 + 2.0 * yn * yn) + 2.0 * p2 * xn * yn;
    let uv = [fx * xd + k[2], fy * yd + k[3]];
    let mut ji = [[0.0; N_INTRINSICS]; 2];
    ji[0][0] = xd;
    ji[1][1] = yd;
    ji[0][2] = 1.0;
    ji[1][3] = 1.0;
    // k1, k2, p1, p2, k3
    let dxd = [xn * r2, xn * r4, 2.0 * xn * yn, r2 + 2.0 * xn * xn, xn * r6];
    let dyd = [yn * r2, yn * r4, r2 + 2.0 * yn * yn, 2.0 * xn * yn, yn * r6];
    for m in 0..5 {
        ji[0][4 + m] = fx * dxd[m];
        ji[1][4 + m] = fy * dyd[m];
    }
    // ∂(xd, yd)/∂(xn, yn)
    let dr = k1 + 2.0 * k2 * r2 + 3.0 * k3 * r4;
    let a = radial + 2.0 * xn * xn * dr + 2.0 * p1 * yn + 6.0 * p2 * xn;
    let b = 2.0 * xn * yn * dr + 2.0 * p1 * xn + 2.0 * p2 * yn;
    let d = radial + 2.0 * yn * yn * dr + 6.0 * p1 * yn + 2.0 * p2 * xn;
    // ∂(xn, yn)/∂pc
    let dn = [[iz, 0.0, -xn * iz], [0.0, iz, -yn * iz]];
    // ∂uv/∂pc = diag(fx, fy) · [[a, b], [b, d]] · dn
    let mut duv_dpc = [[0.0; 3]; 2];
    for c in 0..3 {
        duv_dpc[0][c] = fx * (a * dn[0][c] + b * dn[1][c]);
        duv_dpc[1][c] = fy * (b * dn[0][c] + d * dn[1][c]);
    }
    let drot = rotate_jacobian(omega, &x.coords);
    let mut jp = [[0.0; 6]; 2];
    for row in 0..2 {
        for c in 0..3 {
            jp[row][c] = (0..3).map(|m| duv_dpc[row][m] * drot[(m, c)]).sum();
            jp[row][3 + c] = duv_dpc[row][c];
        }
    }
    Some((uv, ji, jp))
}

/// A planar homography `H` (3×3) mapping `(X, Y, 1)` to `(x, y, 1)` up to scale, by the
/// normalised DLT (Hartley) on at least 4 correspondences. `None` if degenerate.
pub fn homography(src: &[[f64; 2]], dst: &[[f64; 2]]) -> Option<Matrix3<f64>> {
    if src.len() < 4 || src.len() != dst.len() {
        return None;
    }
    let norm = |pts: &[[f64; 2]]| -> Option<Matrix3<f64>> {
        let n = pts.len() as f64;
        let (mx, my) = pts
            .iter()
            .fold((0.0, 0.0), |(a, b), p| (a + p[0] / n, b + p[1] / n));
        let d = pts
            .iter()
            .map(|p| ((p[0] - mx).powi(2) + (p[1] - my).powi(2)).sqrt())
            .sum::<f64>()
            / n;
        if !(d > 1e-15) {
            return None;
        }
        let s = std::f64::consts::SQRT_2 / d;
        Some(Matrix3::new(
            s,
            0.0,
            -s * mx,
            0.0,
            s,
            -s * my,
            0.0,
            0.0,
            1.0,
        ))
    };
    let ts = norm(src)?;
    let td = norm(dst)?;
    let mut a = DMatrix::<f64>::zeros(2 * src.len(), 9);
    for (k, (s, d)) in src.iter().zip(dst).enumerate() {
        let p = ts * Vector3::new(s[0], s[1], 1.0);
        let q = td * Vector3::new(d[0], d[1], 1.0);
        let (x, y) = (p.x, p.y);
        let (u, v) = (q.x, q.y);
        let r0 = [-x, -y, -1.0, 0.0, 0.0, 0.0, u * x, u * y, u];
        let r1 = [0.0, 0.0, 0.0, -x, -y, -1.0, v * x, v * y, v];
        for c in 0..9 {
            a[(2 * k, c)] = r0[c];
            a[(2 * k + 1, c)] = r1[c];
        }
    }
    let h = smallest_right_singular_vector(&a)?;
    let hn = Matrix3::new(h[0], h[1], h[2], h[3], h[4], h[5], h[6], h[7], h[8]);
    let td_inv = td.try_inverse()?;
    let hm = td_inv * hn * ts;
    let scale = hm[(2, 2)];
    if scale.abs() < 1e-15 {
        return Some(hm);
    }
    Some(hm / scale)
}

/// The right singular vector of the smallest singular value (via the eigenvectors of `AᵀA`).
pub(crate) fn smallest_right_singular_vector(a: &DMatrix<f64>) -> Option<DVector<f64>> {
    let ata = a.transpose() * a;
    let eig = ata.symmetric_eigen();
    let (imin, _) = eig
        .eigenvalues
        .iter()
        .enumerate()
        .min_by(|x, y| x.1.total_cmp(y.1))?;
    Some(eig.eigenvectors.column(imin).into_owned())
}

/// The nearest rotation to `m` (SVD projection onto SO(3)).
pub fn nearest_rotation(m: &Matrix3<f64>) -> Option<Rotation3<f64>> {
    let svd = m.svd(true, true);
    let u = svd.u?;
    let vt = svd.v_t?;
    let mut d = Matrix3::identity();
    if (u * vt).determinant() < 0.0 {
        d[(2, 2)] = -1.0;
    }
    Some(Rotation3::from_matrix_unchecked(u * d * vt))
}

/// The camera-from-board pose from a homography `H` of board `(X, Y)` to *normalised* image
/// coordinates (Zhang's decomposition), with the board in front of the camera.
pub fn pose_from_homography(h: &Matrix3<f64>) -> Option<Pose> {
    let h1 = h.column(0).into_owned();
    let h2 = h.column(1).into_owned();
    let h3 = h.column(2).into_owned();
    let mut lambda = 2.0 / (h1.norm() + h2.norm());
    if !lambda.is_finite() {
        return None;
    }
    if h3.z * lambda < 0.0 {
        lambda = -lambda;
    }
    let r1 = h1 * lambda;
    let r2 = h2 * lambda;
    let r3 = r1.cross(&r2);
    let m = Matrix3::from_columns(&[r1, r2, r3]);
    let r = nearest_rotation(&m)?;
    let t = h3 * lambda;
    Some(Pose::from_parts(
        Translation3::from(t),
        UnitQuaternion::from_rotation_matrix(&r),
    ))
}

/// The pose of a planar target and its reprojection error.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlanarPose {
    /// `camera_from_target`: maps target coordinates into the optical frame.
    pub camera_from_target: Pose,
    /// RMS reprojection error, pixels (`sqrt(Σ‖e‖²/N)`).
    pub rms_px: f64,
}

/// Reprojection residuals of the pose `p = [ω, t]` (pixels, `u` and `v` per point).
fn pose_residuals(
    k: &[f64; N_INTRINSICS],
    object: &[Point3],
    image: &[Point2],
    p: &DVector<f64>,
) -> Option<DVector<f64>> {
    let (w, t) = (
        p.fixed_rows::<3>(0).into_owned(),
        p.fixed_rows::<3>(3).into_owned(),
    );
    let mut r = DVector::zeros(2 * object.len());
    for (n, (x, obs)) in object.iter().zip(image).enumerate() {
        let (uv, _, _) = project_with_jacobians(k, &w, &t, x)?;
        r[2 * n] = uv[0] - obs.x;
        r[2 * n + 1] = uv[1] - obs.y;
    }
    Some(r)
}

/// The analytic Jacobian of [`pose_residuals`].
fn pose_jacobian(
    k: &[f64; N_INTRINSICS],
    object: &[Point3],
    p: &DVector<f64>,
) -> Option<DMatrix<f64>> {
    let (w, t) = (
        p.fixed_rows::<3>(0).into_owned(),
        p.fixed_rows::<3>(3).into_owned(),
    );
    let mut j = DMatrix::zeros(2 * object.len(), 6);
    for (n, x) in object.iter().enumerate() {
        let (_, _, jp) = project_with_jacobians(k, &w, &t, x)?;
        for c in 0..6 {
            j[(2 * n, c)] = jp[0][c];
            j[(2 * n + 1, c)] = jp[1][c];
        }
    }
    Some(j)
}

/// The pose of a planar target (`object` points with z = 0) from its detected pixels, with a
/// calibrated camera: pixels undistorted, homography decomposition, then Levenberg–Marquardt on
/// the reprojection error in pixels.
///
/// # Errors
/// [`CalibError::InvalidInput`] for fewer than 4 points, non-planar or mismatched input;
/// [`CalibError::Geometry`] for pixels the distortion model cannot undistort;
/// [`CalibError::DegenerateViews`] when the points are collinear.
pub fn estimate_planar_pose(
    camera: &CameraModel,
    object: &[Point3],
    image: &[Point2],
) -> Result<PlanarPose, CalibError> {
    if object.len() < 4 || object.len() != image.len() {
        return Err(CalibError::InvalidInput {
            field: "points".to_owned(),
            value: format!("{} object, {} image", object.len(), image.len()),
            reason: "need ≥ 4 matching object and image points".to_owned(),
        });
    }
    if let Some(p) = object.iter().find(|p| p.z.abs() > 1e-12) {
        return Err(CalibError::InvalidInput {
            field: "object point z".to_owned(),
            value: p.z.to_string(),
            reason: "planar target points must have z = 0".to_owned(),
        });
    }
    let mut norm = Vec::with_capacity(image.len());
    for px in image {
        let d = camera.unproject(px)?;
        norm.push([d.x / d.z, d.y / d.z]);
    }
    let src: Vec<[f64; 2]> = object.iter().map(|p| [p.x, p.y]).collect();
    let h = homography(&src, &norm).ok_or_else(|| CalibError::DegenerateViews {
        reason: "target points are collinear: no homography".to_owned(),
    })?;
    let pose0 = pose_from_homography(&h).ok_or_else(|| CalibError::DegenerateViews {
        reason: "homography does not decompose into a pose".to_owned(),
    })?;
    let (w0, t0) = vectors_from_pose(&pose0);
    let mut p = DVector::zeros(6);
    p.fixed_rows_mut::<3>(0).copy_from(&w0);
    p.fixed_rows_mut::<3>(3).copy_from(&t0);
    let k = intrinsic_vector(camera);
    let sol = crate::lm::minimize(
        "planar pose",
        p,
        None,
        &|p| pose_residuals(&k, object, image, p),
        &|p| pose_jacobian(&k, object, p),
    )?;
    let w = sol.x.fixed_rows::<3>(0).into_owned();
    let t = sol.x.fixed_rows::<3>(3).into_owned();
    let rms_px = (2.0 * sol.objective / object.len() as f64).sqrt();
    Ok(PlanarPose {
        camera_from_target: pose_from_vectors(&w, &t),
        rms_px,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;
    use seagrasp_geometry::{BrownConrady, PinholeIntrinsics};

    fn cam() -> CameraModel {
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

    #[test]
    fn projection_matches_camera_model() {
        let c = cam();
        let w = Vector3::new(0.1, -0.2, 0.3);
        let t = Vector3::new(0.05, -0.02, 0.6);
        let x = Point3::new(0.03, 0.04, 0.0);
        let (uv, _, _) = project_with_jacobians(&intrinsic_vector(&c), &w, &t, &x).unwrap();
        let p = c.project(&(pose_from_vectors(&w, &t) * x)).unwrap();
        assert!((uv[0] - p.x).abs() < 1e-9 && (uv[1] - p.y).abs() < 1e-9);
    }

    proptest! {
        #[test]
        fn jacobians_match_finite_differences(
            wx in -1.0f64..1.0, wy in -1.0f64..1.0, wz in -1.0f64..1.0,
            px in -0.1f64..0.1, py in -0.1f64..0.1,
        ) {
            let k = intrinsic_vector(&cam());
            let w = Vector3::new(wx, wy, wz);
            let t = Vector3::new(0.0, 0.0, 0.8);
            let x = Point3::new(px, py, 0.0);
            let (_, ji, jp) = project_with_jacobians(&k, &w, &t, &x).unwrap();
            let h = 1e-6;
            for c in 0..6 {
                let (mut wp, mut tp, mut wm, mut tm) = (w, t, w, t);
                if c < 3 { wp[c] += h; wm[c] -= h; } else { tp[c - 3] += h; tm[c - 3] -= h; }
                let (a, _, _) = project_with_jacobians(&k, &wp, &tp, &x).unwrap();
                let (b, _, _) = project_with_jacobians(&k, &wm, &tm, &x).unwrap();
                for r in 0..2 {
                    let fd = (a[r] - b[r]) / (2.0 * h);
                    prop_assert!((fd - jp[r][c]).abs() < 1e-4 * (1.0 + fd.abs()), "pose {c} row {r}: {fd} vs {}", jp[r][c]);
                }
            }
            for c in 0..N_INTRINSICS {
                let (mut kp, mut km) = (k, k);
                kp[c] += h; km[c] -= h;
                let (a, _, _) = project_with_jacobians(&kp, &w, &t, &x).unwrap();
                let (b, _, _) = project_with_jacobians(&km, &w, &t, &x).unwrap();
                for r in 0..2 {
                    let fd = (a[r] - b[r]) / (2.0 * h);
                    prop_assert!((fd - ji[r][c]).abs() < 1e-4 * (1.0 + fd.abs()));
                }
            }
        }
    }

    proptest! {
        /// The homography of a board seen from any pose maps every board point onto its
        /// normalised projection, and decomposes back into that pose.
        #[test]
        fn homography_decomposes_into_the_pose(
            wx in -0.8f64..0.8, wy in -0.8f64..0.8, wz in -3.0f64..3.0,
            tx in -0.2f64..0.2, ty in -0.2f64..0.2, tz in 0.3f64..2.0,
        ) {
            let pose = pose_from_vectors(&Vector3::new(wx, wy, wz), &Vector3::new(tx, ty, tz));
            let src: Vec<[f64; 2]> = (0..5).flat_map(|j| (0..6).map(move |i| [i as f64 * 0.03, j as f64 * 0.03])).collect();
            let dst: Vec<[f64; 2]> = src.iter().map(|p| {
                let q = pose * Point3::new(p[0], p[1], 0.0);
                [q.x / q.z, q.y / q.z]
            }).collect();
            let h = homography(&src, &dst).unwrap();
            for (s, d) in src.iter().zip(&dst) {
                let q = h * Vector3::new(s[0], s[1], 1.0);
                prop_assert!((q.x / q.z - d[0]).abs() < 1e-9 && (q.y / q.z - d[1]).abs() < 1e-9);
            }
            let est = pose_from_homography(&h).unwrap();
            prop_assert!((est.translation.vector - pose.translation.vector).norm() < 1e-8);
            prop_assert!((est.rotation.inverse() * pose.rotation).angle() < 1e-8);
        }
    }

    #[test]
    fn planar_pose_recovers_a_known_pose() {
        let c = cam();
        let truth = pose_from_vectors(
            &Vector3::new(0.3, -0.2, 0.1),
            &Vector3::new(-0.05, 0.02, 0.5),
        );
        let object: Vec<Point3> = (0..4)
            .flat_map(|j| (0..5).map(move |i| Point3::new(i as f64 * 0.02, j as f64 * 0.02, 0.0)))
            .collect();
        let image: Vec<Point2> = object
            .iter()
            .map(|p| c.project(&(truth * p)).unwrap())
            .collect();
        let est = estimate_planar_pose(&c, &object, &image).unwrap();
        let d = est.camera_from_target.inverse() * truth;
        assert!(d.translation.vector.norm() < 1e-9);
        assert!(d.rotation.angle() < 1e-9);
        assert!(est.rms_px < 1e-8);
    }

    #[test]
    fn collinear_points_are_degenerate() {
        let c = cam();
        let object: Vec<Point3> = (0..5)
            .map(|i| Point3::new(i as f64 * 0.02, 0.0, 0.0))
            .collect();
        let image: Vec<Point2> = (0..5)
            .map(|i| Point2::new(300.0 + i as f64 * 10.0, 240.0))
            .collect();
        assert!(estimate_planar_pose(&c, &object, &image).is_err());
    }
}
