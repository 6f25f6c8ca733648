//! The "lying on a plane" object model of [`crate::SeagraspEstimator`]: a flat elliptical
//! footprint on a plane of known normal (the seabed, the tank floor), seen obliquely.
//!
//! The facing-camera model (crate docs) treats the object as a W × H rectangle at one depth. An
//! object lying on the floor and seen from above at an angle is not that: its near end is
//! closer than its far end, so the box's height grows faster than 1/X as the camera approaches
//! and the box centre sits on the near side of the object's centre. Fitted with the
//! facing-camera model, such boxes give distances that are biased short by 1–3 cm in the
//! grasp experiments (see ARCHITECTURE.md).
//!
//! Here the object is an ellipse with centre P (base frame), full axis lengths A and B and
//! heading ψ in a plane of normal `up`: the points `P + (A/2)·cos t·d₁ + (B/2)·sin t·d₂` with
//! `d₁ = cos ψ·e₁ + sin ψ·e₂`, `d₂ = −sin ψ·e₁ + cos ψ·e₂` for an in-plane basis (e₁, e₂). Its
//! image is a conic whose *dual* is
//!
//! ```text
//! C* = m₁m₁ᵀ + m₂m₂ᵀ − m₃m₃ᵀ,   m₁ = T·(A/2)d₁,  m₂ = T·(B/2)d₂,  m₃ = T·(P − p),
//! ```
//!
//! with `T = K′·Rᵀ` the map from a base-frame vector to homogeneous pixels (the circle
//! `s₁² + s₂² = s₃²` has dual conic diag(1, 1, −1), mapped by the homography `[m₁ m₂ m₃]`;
//! Hartley & Zisserman, *Multiple View Geometry*, 2nd ed., §8.3). The image lines `u = c` are
//! `l = (1, 0, −c)`; a line is tangent to the conic iff `lᵀC*l = 0`, i.e.
//! `C*₂₂c² − 2C*₀₂c + C*₀₀ = 0`, so the box is, exactly,
//!
//! ```text
//! u = C*₀₂/C*₂₂,  w = 2·√(C*₀₂² − C*₀₀C*₂₂)/|C*₂₂|,   and the same with index 1 for v, h.
//! ```
//!
//! A and B are free, so the model also covers a fronto-parallel ellipse when the camera looks
//! straight down. The six unknowns θ = (P, A, B, ψ) are fitted by Levenberg–Marquardt from the
//! facing-camera solution with several starting headings; the Jacobian is analytic.

use crate::model::{Pinhole, Pre, MIN_DEPTH_M};
use nalgebra::{Matrix3, SMatrix, SVector};
use seagrasp_geometry::Vector3;

/// θ of the plane model: (Px, Py, Pz, A, B, ψ).
pub(crate) type Theta6 = SVector<f64, 6>;

/// An orthonormal basis of the object plane: `e1`, `e2` in the plane, `up` its normal.
#[derive(Debug, Clone, Copy)]
pub(crate) struct PlaneBasis {
    pub e1: Vector3,
    pub e2: Vector3,
    pub up: Vector3,
}

impl PlaneBasis {
    /// The basis with `e1` along the mean of the cameras' image-column axes (frame-8 y)
    /// projected onto the plane, so that ψ = 0 puts the axis A across the image, as the
    /// facing-camera width W. Falls back to the image-row axis (frame-8 z), then to any
    /// in-plane direction, when the column axes are (nearly) along `up`. `None` if `up` is not
    /// a finite non-zero vector.
    pub fn from_cameras(up: Vector3, pre: &[Pre]) -> Option<Self> {
        let up = up.try_normalize(1e-12)?;
        let project = |v: Vector3| v - up * up.dot(&v);
        let mean_row = |r: usize| {
            pre.iter()
                .fold(Vector3::zeros(), |acc, s| acc + s.rt.row(r).transpose())
        };
        let e1 = [mean_row(1), mean_row(2), Vector3::x(), Vector3::y()]
            .into_iter()
            .map(project)
            .find_map(|v| v.try_normalize(1e-3))?;
        let e2 = up.cross(&e1);
        Some(Self { e1, e2, up })
    }

    /// The unit axes `(d₁, d₂)` of an ellipse of heading `psi_rad`.
    pub fn axes(&self, psi_rad: f64) -> (Vector3, Vector3) {
        let (s, c) = psi_rad.sin_cos();
        (self.e1 * c + self.e2 * s, self.e2 * c - self.e1 * s)
    }
}

/// The box `[u, v, w, h]` of the plane model and its Jacobian `∂box/∂θ`.
#[derive(Debug, Clone, Copy)]
pub(crate) struct PlaneEval {
    pub pred: [f64; 4],
    pub jac: [[f64; 6]; 4],
}

/// `T = K′·Rᵀ`: base-frame vector → homogeneous pixel `(fx·Y + cx·X, fy·Z + cy·X, X)`.
fn pixel_map(pin: &Pinhole, pre: &Pre) -> Matrix3<f64> {
    let k = Matrix3::new(pin.cx, pin.fx, 0.0, pin.cy, 0.0, pin.fy, 1.0, 0.0, 0.0);
    k * pre.rt
}

/// Evaluates the plane model for one sample; `None` if part of the ellipse is not in front of
/// the camera (its image is then not a bounded conic).
pub(crate) fn eval_plane(
    pin: &Pinhole,
    pre: &Pre,
    basis: &PlaneBasis,
    theta: &Theta6,
) -> Option<PlaneEval> {
    let t = pixel_map(pin, pre);
    let centre = Vector3::new(theta[0], theta[1], theta[2]);
    let (a, b, psi) = (theta[3] / 2.0, theta[4] / 2.0, theta[5]);
    let (d1, d2) = basis.axes(psi);
    let td1 = t * d1;
    let td2 = t * d2;
    let m1 = td1 * a;
    let m2 = td2 * b;
    let m3 = t * (centre - pre.p);
    // The nearest point of the ellipse along the optical axis must be in front.
    let reach = (m1.z * m1.z + m2.z * m2.z).sqrt();
    if !(m3.z - reach > MIN_DEPTH_M && m3.z.is_finite() && reach.is_finite()) {
        return None;
    }
    let dual = m1 * m1.transpose() + m2 * m2.transpose() - m3 * m3.transpose();
    let c22 = dual[(2, 2)];
    if c22.is_nan() || c22 >= 0.0 {
        return None;
    }
    // Derivatives of (m1, m2, m3) per parameter.
    let zero = Vector3::zeros();
    let dms: [(Vector3, Vector3, Vector3); 6] = [
        (zero, zero, t.column(0).into_owned()),
        (zero, zero, t.column(1).into_owned()),
        (zero, zero, t.column(2).into_owned()),
        (td1 * 0.5, zero, zero),
        (zero, td2 * 0.5, zero),
        (td2 * a, -td1 * b, zero),
    ];
    let mut pred = [0.0; 4];
    let mut jac = [[0.0; 6]; 4];
    for (axis, (ci, si)) in [(0usize, (0usize, 2usize)), (1, (1, 3))] {
        let c0 = dual[(axis, 2)];
        let cc = dual[(axis, axis)];
        let disc = c0 * c0 - cc * c22;
        if disc.is_nan() || disc <= 0.0 {
            return None;
        }
        let root = disc.sqrt();
        pred[ci] = c0 / c22;
        pred[si] = 2.0 * root / -c22;
        for (j, (dm1, dm2, dm3)) in dms.iter().enumerate() {
            // dC*(r, s) = Σ_k s_k (dm_k[r] m_k[s] + m_k[r] dm_k[s]).
            let dc = |r: usize, s: usize| {
                dm1[r] * m1[s] + m1[r] * dm1[s] + dm2[r] * m2[s] + m2[r] * dm2[s]
                    - dm3[r] * m3[s]
                    - m3[r] * dm3[s]
            };
            let (dc0, dcc, dc22) = (dc(axis, 2), dc(axis, axis), dc(2, 2));
            jac[ci][j] = (dc0 * c22 - c0 * dc22) / (c22 * c22);
            let ddisc = 2.0 * c0 * dc0 - dcc * c22 - cc * dc22;
            // size = 2·√disc / (−c22).
            jac[si][j] = ddisc / (root * -c22) + 2.0 * root * dc22 / (c22 * c22);
        }
    }
    Some(PlaneEval { pred, jac })
}

/// The full extent (metres) of the ellipse θ along the in-plane unit direction `n`, and its
/// gradient with respect to θ (support width `2·√((A/2)²(n·d₁)² + (B/2)²(n·d₂)²)`).
pub(crate) fn extent_along(basis: &PlaneBasis, theta: &Theta6, n: &Vector3) -> (f64, Theta6) {
    let (d1, d2) = basis.axes(theta[5]);
    let (c, s) = (n.dot(&d1), n.dot(&d2));
    let (a, b) = (theta[3], theta[4]);
    let q = (a * a * c * c + b * b * s * s) / 4.0;
    let ext = 2.0 * q.max(0.0).sqrt();
    let mut g = Theta6::zeros();
    if q > 0.0 {
        let r = q.sqrt();
        // ∂ext = ∂q/√q; ∂q/∂A = A·c²/2, ∂q/∂B = B·s²/2, and with ∂c/∂ψ = n·d₂ = s,
        // ∂s/∂ψ = −n·d₁ = −c: ∂q/∂ψ = (A² − B²)·c·s/2.
        g[3] = a * c * c / (2.0 * r);
        g[4] = b * s * s / (2.0 * r);
        g[5] = (a * a - b * b) * c * s / (2.0 * r);
    }
    (ext, g)
}

/// The latest image's column and row directions projected onto the plane (unit, in-plane):
/// the directions along which the estimate's `width_m` and `height_m` are measured. The column
/// direction falls back to `e1` when the camera's y axis is along the normal.
pub(crate) fn image_axes_on_plane(basis: &PlaneBasis, pre: &Pre) -> (Vector3, Vector3) {
    let y = pre.rt.row(1).transpose();
    let e_u = (y - basis.up * basis.up.dot(&y))
        .try_normalize(1e-3)
        .unwrap_or(basis.e1);
    (e_u, basis.up.cross(&e_u))
}

/// The derived parameters (P, W, H) of a plane fit θ, with W and H the footprint's extents
/// along the latest image's column and row directions on the plane, and their Jacobian
/// `∂(P, W, H)/∂θ` (to carry the covariance of θ over).
pub(crate) fn plane_derived(
    basis: &PlaneBasis,
    theta: &Theta6,
    last: &Pre,
) -> (nalgebra::Vector5<f64>, SMatrix<f64, 5, 6>) {
    let (e_u, e_v) = image_axes_on_plane(basis, last);
    let (width, g_w) = extent_along(basis, theta, &e_u);
    let (height, g_h) = extent_along(basis, theta, &e_v);
    let mut g = SMatrix::<f64, 5, 6>::zeros();
    for i in 0..3 {
        g[(i, i)] = 1.0;
    }
    g.set_row(3, &g_w.transpose());
    g.set_row(4, &g_h.transpose());
    (
        nalgebra::Vector5::new(theta[0], theta[1], theta[2], width, height),
        g,
    )
}

/// Normal equations of the whitened residuals of the plane model over the inliers.
pub(crate) fn plane_normal_equations(
    pin: &Pinhole,
    sig: &[f64; 4],
    pre: &[Pre],
    inliers: &[bool],
    basis: &PlaneBasis,
    theta: &Theta6,
) -> Option<(SMatrix<f64, 6, 6>, Theta6, f64)> {
    let mut n = SMatrix::<f64, 6, 6>::zeros();
    let mut g = Theta6::zeros();
    let mut cost = 0.0;
    for (s, _) in pre.iter().zip(inliers).filter(|(_, &inl)| inl) {
        let e = eval_plane(pin, s, basis, theta)?;
        for (c, sc) in sig.iter().enumerate() {
            let r = (s.meas[c] - e.pred[c]) / sc;
            let j = Theta6::from_iterator(e.jac[c].iter().map(|v| -v / sc));
            n += j * j.transpose();
            g += j * r;
            cost += r * r;
        }
    }
    Some((n, g, cost))
}

/// Normalised squared residual of one sample under the plane model, +∞ if it cannot be
/// evaluated.
pub(crate) fn plane_chi2(
    pin: &Pinhole,
    sig: &[f64; 4],
    pre: &Pre,
    basis: &PlaneBasis,
    theta: &Theta6,
) -> f64 {
    match eval_plane(pin, pre, basis, theta) {
        Some(e) => (0..4)
            .map(|c| ((pre.meas[c] - e.pred[c]) / sig[c]).powi(2))
            .sum(),
        None => f64::INFINITY,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Rotation3, UnitQuaternion};
    use seagrasp_geometry::Pose;

    fn setup() -> (Pinhole, Pre, PlaneBasis, Theta6) {
        let pin = Pinhole {
            fx: 508.0,
            fy: 505.0,
            cx: 319.5,
            cy: 239.5,
        };
        let rot = Rotation3::from_euler_angles(0.1, 0.7, 0.3);
        let pose = Pose::from_parts(
            nalgebra::Translation3::new(0.05, -0.02, 0.3),
            UnitQuaternion::from_rotation_matrix(&rot),
        );
        let pre = Pre::new(&pose, &crate::BoxPx::new(300.0, 250.0, 80.0, 60.0));
        let basis = PlaneBasis::from_cameras(Vector3::new(0.02, -0.01, 1.0), &[pre]).unwrap();
        let axis = pre.axis();
        let centre = pose.translation.vector + axis * 0.35;
        let theta = Theta6::new(centre.x, centre.y, centre.z, 0.18, 0.05, 0.6);
        (pin, pre, basis, theta)
    }

    #[test]
    fn jacobian_matches_central_differences() {
        let (pin, pre, basis, theta) = setup();
        let e = eval_plane(&pin, &pre, &basis, &theta).unwrap();
        for j in 0..6 {
            let h = 1e-6;
            let mut tp = theta;
            let mut tm = theta;
            tp[j] += h;
            tm[j] -= h;
            let p = eval_plane(&pin, &pre, &basis, &tp).unwrap().pred;
            let m = eval_plane(&pin, &pre, &basis, &tm).unwrap().pred;
            for c in 0..4 {
                let fd = (p[c] - m[c]) / (2.0 * h);
                let an = e.jac[c][j];
                assert!(
                    (fd - an).abs() <= 1e-5 * (1.0 + an.abs()),
                    "d box[{c}]/d θ[{j}]: analytic {an}, numeric {fd}"
                );
            }
        }
    }

    #[test]
    fn extent_gradient_matches_central_differences_and_hand_values() {
        let (_, _, basis, theta) = setup();
        // Along the long axis the extent is the length, across it the width.
        let (d1, d2) = basis.axes(theta[5]);
        assert!((extent_along(&basis, &theta, &d1).0 - 0.18).abs() < 1e-12);
        assert!((extent_along(&basis, &theta, &d2).0 - 0.05).abs() < 1e-12);
        let n = basis.e1;
        let (_, g) = extent_along(&basis, &theta, &n);
        for j in 3..6 {
            let h = 1e-7;
            let mut tp = theta;
            let mut tm = theta;
            tp[j] += h;
            tm[j] -= h;
            let fd =
                (extent_along(&basis, &tp, &n).0 - extent_along(&basis, &tm, &n).0) / (2.0 * h);
            assert!((fd - g[j]).abs() < 1e-6, "θ[{j}]: {fd} vs {}", g[j]);
        }
    }

    #[test]
    fn an_ellipse_reaching_behind_the_camera_is_refused() {
        let (pin, pre, basis, mut theta) = setup();
        // The long axis along the optical axis' projection onto the plane, 1 m semi-axis at
        // 0.35 m depth: its near end is behind the camera.
        let axis = pre.axis();
        theta[5] = axis.dot(&basis.e2).atan2(axis.dot(&basis.e1));
        let (d1, _) = basis.axes(theta[5]);
        let reach = axis.dot(&d1);
        // Set-up: the near end (1 m along d₁) is behind the camera, 0.35 m in front.
        assert!(
            0.35 - reach < 0.0,
            "the axis reaches only {reach} along the view"
        );
        assert!(eval_plane(&pin, &pre, &basis, &theta).is_some());
        theta[3] = 2.0;
        assert!(eval_plane(&pin, &pre, &basis, &theta).is_none());
    }
}
