//! Scanner(camera)-to-arm calibration, §4.2 of paper 2.
//!
//! A marker on the end-effector is seen by the camera over many arm poses. Two kinematic
//! chains link the arm base `{A_b}` to the marker `{M}`:
//! `{A_b} → {A_ee} → {M}` (`t2` from the arm's forward kinematics, unknown `t3`) and
//! `{A_b} → {P_b} → {P_t} → {S} → {M}` (unknown `t4`, `t5` from the pan-tilt's joint feedback,
//! unknown `t6`, `t7` the marker pose detected in the image). Eq. (3) is the difference of one
//! marker point through both chains, `e_i = t2 ⊕ t3 ⊕ p_i − t4 ⊕ t5 ⊕ t6 ⊕ t7 ⊕ p_i`, and
//! Eq. (4) minimises `Σ_k Σ_i e_iᵀ e_i` over the constant unknowns.
//!
//! * **Fixed mount** (camera fixed relative to the arm base, as on the AUV with the 4-DoF arm or a
//!   vehicle-mounted scanner with SeaArm-2): the second chain collapses to `X ⊕ t7` with
//!   `X = {A_b}t{S}`; unknowns `X` and `Y = t3`.
//! * **Pan-tilt** (camera on a pan-tilt head with known joint angles): unknowns `t3, t4, t6`.
//!
//! Both start from a closed form: `t2_k Y = X t7_k` gives, for two observations,
//! `(t2_k⁻¹ t2_j) Y = Y (t7_k⁻¹ t7_j)`, the classic hand-eye equation `AY = YB`, solved by
//! Park & Martin (IEEE T-RA 1994): rotation from the axis–angle vectors (`α = R β`, solved as an
//! orthogonal Procrustes problem), translation from `(R_A − I) t = R t_B − t_A` by least squares.
//! For the pan-tilt head the same solver is applied twice: per head configuration to get
//! `X_q = t4 t5(q) t6`, then to `(t5_b⁻¹ t5_a) t6 = t6 (X_b⁻¹ X_a)` for `t6`. Levenberg–Marquardt
//! (the `levenberg-marquardt` crate) then minimises Eq. (4) over local corrections
//! `T = T₀ · (R(ω), t)` of each unknown.

use crate::pose::{nearest_rotation, pose_from_vectors};
use crate::CalibError;
use nalgebra::{DVector, Matrix3, UnitQuaternion, Vector3};
use seagrasp_arm::ArmModel;
use seagrasp_geometry::{Point3, Pose};
use serde::Serialize;

/// One observation: joint readings and the detected marker pose.
#[derive(Debug, Clone, PartialEq)]
pub struct HandEyeObservation {
    /// Arm joint readings (encoders), radians.
    pub arm_q: Vec<f64>,
    /// Pan-tilt joint readings, radians (empty for a fixed mount).
    pub pan_tilt_q: Vec<f64>,
    /// `t7 = {S}t{M}`: the marker pose in the camera's optical frame, from the image.
    pub camera_from_marker: Pose,
}

/// Result of the fixed-mount calibration.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FixedMountResult {
    /// `{A_b}t{S}`: the camera's optical frame in the arm base.
    pub base_from_camera: Pose,
    /// `t3 = {A_ee}t{M}`: the marker in the end-effector frame.
    pub ee_from_marker: Pose,
    /// The closed-form (Park–Martin) starting values `(base_from_camera, ee_from_marker)`.
    pub closed_form: (Pose, Pose),
    /// RMS of the Eq. (3) point error `sqrt(Σ‖e‖²/N)`, metres, at the optimum.
    pub rms_m: f64,
    /// RMS of the Eq. (3) point error at the closed form, metres.
    pub closed_form_rms_m: f64,
    /// Observations used.
    pub observations: usize,
}

/// Result of the pan-tilt calibration.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PanTiltResult {
    /// `t3 = {A_ee}t{M}`.
    pub ee_from_marker: Pose,
    /// `t4 = {A_b}t{P_b}`: the pan-tilt base in the arm base.
    pub base_from_pan_tilt: Pose,
    /// `t6 = {P_t}t{S}`: the camera's optical frame in the pan-tilt's last frame.
    pub pan_tilt_from_camera: Pose,
    /// Closed-form starting values `(t3, t4, t6)`.
    pub closed_form: (Pose, Pose, Pose),
    /// RMS of the Eq. (3) point error at the optimum, metres.
    pub rms_m: f64,
    /// RMS of the Eq. (3) point error at the closed form, metres.
    pub closed_form_rms_m: f64,
    /// Observations used.
    pub observations: usize,
    /// Distinct pan-tilt configurations found.
    pub head_configurations: usize,
}

/// Translation (metres) and rotation (radians) of `a⁻¹ b`.
pub fn pose_error(a: &Pose, b: &Pose) -> (f64, f64) {
    let d = a.inverse() * b;
    (
        (a.translation.vector - b.translation.vector).norm(),
        d.rotation.angle(),
    )
}

/// Minimum rotation of a motion pair used by the closed form, radians.
const MIN_PAIR_ROTATION_RAD: f64 = 0.087;

/// Solves `A X = X B` for `X` from motion pairs `(A, B)` (Park & Martin 1994).
///
/// # Errors
/// [`CalibError::DegenerateMotion`] if fewer than two pairs rotate by more than 5° or all their
/// rotation axes are parallel (the rotation about that axis and the translation along it are
/// then unobservable).
pub fn solve_ax_xb(pairs: &[(Pose, Pose)]) -> Result<Pose, CalibError> {
    let used: Vec<&(Pose, Pose)> = pairs
        .iter()
        .filter(|(a, b)| {
            a.rotation.angle() > MIN_PAIR_ROTATION_RAD && b.rotation.angle() > MIN_PAIR_ROTATION_RAD
        })
        .collect();
    if used.len() < 2 {
        return Err(CalibError::DegenerateMotion {
            reason: format!(
                "{} motion pair(s) rotate by more than {:.0}°, need ≥ 2 with non-parallel axes: move the joints more between views",
                used.len(),
                MIN_PAIR_ROTATION_RAD.to_degrees()
            ),
        });
    }
    let mut m = Matrix3::zeros();
    let mut bb = Matrix3::zeros();
    for (a, b) in &used {
        let alpha = a.rotation.scaled_axis();
        let beta = b.rotation.scaled_axis();
        m += alpha * beta.transpose();
        bb += beta * beta.transpose();
    }
    let ev = bb.symmetric_eigen().eigenvalues;
    let mut e: Vec<f64> = ev.iter().copied().collect();
    e.sort_by(|x, y| y.total_cmp(x));
    if !(e[1] > 1e-4 * e[0]) {
        return Err(CalibError::DegenerateMotion {
            reason:
                "all rotations are about parallel axes: rotate about at least two different axes"
                    .to_owned(),
        });
    }
    let r = nearest_rotation(&m).ok_or_else(|| CalibError::DegenerateMotion {
        reason: "rotation fit failed".to_owned(),
    })?;
    let mut ctc = Matrix3::zeros();
    let mut ctd = Vector3::zeros();
    for (a, b) in &used {
        let ra = a.rotation.to_rotation_matrix();
        let c = ra.matrix() - Matrix3::identity();
        let d = r * b.translation.vector - a.translation.vector;
        ctc += c.transpose() * c;
        ctd += c.transpose() * d;
    }
    let t = ctc
        .try_inverse()
        .ok_or_else(|| CalibError::DegenerateMotion {
            reason: "translation not observable: rotate about at least two different axes"
                .to_owned(),
        })?
        * ctd;
    Ok(Pose::from_parts(
        t.into(),
        UnitQuaternion::from_rotation_matrix(&r),
    ))
}

/// The mean of poses (chordal mean of the rotations, arithmetic mean of the translations).
fn mean_pose(poses: &[Pose]) -> Option<Pose> {
    if poses.is_empty() {
        return None;
    }
    let mut m = Matrix3::zeros();
    let mut t = Vector3::zeros();
    for p in poses {
        m += p.rotation.to_rotation_matrix().matrix();
        t += p.translation.vector;
    }
    let r = nearest_rotation(&m)?;
    Some(Pose::from_parts(
        (t / poses.len() as f64).into(),
        UnitQuaternion::from_rotation_matrix(&r),
    ))
}

type ResidualFn<'a> = Box<dyn Fn(&[Pose]) -> DVector<f64> + 'a>;

/// The poses `base[i] · (R(ωᵢ), tᵢ)` of the local corrections `p = [ω₀, t₀, ω₁, …]`.
fn corrected(base: &[Pose], p: &DVector<f64>) -> Vec<Pose> {
    base.iter()
        .enumerate()
        .map(|(i, b)| {
            let w = p.fixed_rows::<3>(6 * i).into_owned();
            let t = p.fixed_rows::<3>(6 * i + 3).into_owned();
            b * pose_from_vectors(&w, &t)
        })
        .collect()
}

/// Eq. (4) over local corrections of `n` unknown poses ([`crate::lm`]); numeric
/// (central-difference) Jacobian.
fn minimise<'a>(base: Vec<Pose>, f: ResidualFn<'a>) -> Result<(Vec<Pose>, f64), CalibError> {
    let n = 6 * base.len();
    let r = |p: &DVector<f64>| f(&corrected(&base, p));
    let sol = crate::lm::minimize(
        "scanner-to-arm calibration",
        DVector::zeros(n),
        None,
        &|p| Some(r(p)),
        &|p| Some(crate::lm::central_difference(&r, p, 1e-7)),
    )?;
    let poses = corrected(&base, &sol.x);
    Ok((poses, sol.objective))
}

fn check_observations(
    obs: &[HandEyeObservation],
    marker_points: &[Point3],
    required: usize,
) -> Result<(), CalibError> {
    if marker_points.is_empty() {
        return Err(CalibError::InvalidInput {
            field: "marker_points".to_owned(),
            value: "[]".to_owned(),
            reason: "need at least one marker point".to_owned(),
        });
    }
    if obs.len() < required {
        return Err(CalibError::TooFewViews {
            what: "scanner-to-arm calibration",
            usable: obs.len(),
            required,
            rejected: Vec::new(),
        });
    }
    Ok(())
}

fn fk_all(
    arm: &ArmModel,
    frame: usize,
    q: impl Iterator<Item = Vec<f64>>,
) -> Result<Vec<Pose>, CalibError> {
    q.map(|q| arm.fk(&q, 0.0, frame).map_err(CalibError::from))
        .collect()
}

/// Eq. (3) residuals for the fixed mount: `t2 Y p − X t7 p`.
fn fixed_residuals(t2: &[Pose], t7: &[Pose], pts: &[Point3], x: &Pose, y: &Pose) -> DVector<f64> {
    let mut r = DVector::zeros(3 * pts.len() * t2.len());
    let mut k = 0;
    for (a, c) in t2.iter().zip(t7) {
        let left = a * y;
        let right = x * c;
        for p in pts {
            let e = left * p - right * p;
            r.fixed_rows_mut::<3>(k).copy_from(&e);
            k += 3;
        }
    }
    r
}

fn rms(r: &DVector<f64>) -> f64 {
    (r.norm_squared() / (r.len() / 3).max(1) as f64).sqrt()
}

/// Fixed-mount closed form from `t2` (base-from-ee) and `t7` (camera-from-marker) lists.
fn fixed_closed_form(t2: &[Pose], t7: &[Pose]) -> Result<(Pose, Pose), CalibError> {
    let mut pairs = Vec::new();
    for k in 0..t2.len() {
        for j in k + 1..t2.len() {
            pairs.push((t2[k].inverse() * t2[j], t7[k].inverse() * t7[j]));
        }
    }
    let y = solve_ax_xb(&pairs)?;
    let xs: Vec<Pose> = t2
        .iter()
        .zip(t7)
        .map(|(a, c)| a * y * c.inverse())
        .collect();
    let x = mean_pose(&xs).ok_or_else(|| CalibError::DegenerateMotion {
        reason: "no observations".to_owned(),
    })?;
    Ok((x, y))
}

/// Fixed-mount scanner-to-arm calibration: Eq. (4) over `{A_b}t{S}` and `{A_ee}t{M}`.
///
/// `ee_frame` is the arm frame carrying the marker; `marker_points` are the `p_i` of Eq. (3) in
/// the marker frame.
///
/// # Errors
/// [`CalibError::TooFewViews`] below 3 observations, [`CalibError::DegenerateMotion`] when the
/// arm rotations do not span two axes, [`CalibError::Arm`] for bad joint vectors.
pub fn calibrate_fixed_mount(
    arm: &ArmModel,
    ee_frame: usize,
    obs: &[HandEyeObservation],
    marker_points: &[Point3],
) -> Result<FixedMountResult, CalibError> {
    check_observations(obs, marker_points, 3)?;
    let t2 = fk_all(arm, ee_frame, obs.iter().map(|o| o.arm_q.clone()))?;
    let t7: Vec<Pose> = obs.iter().map(|o| o.camera_from_marker).collect();
    let (x0, y0) = fixed_closed_form(&t2, &t7)?;
    let cf_rms = rms(&fixed_residuals(&t2, &t7, marker_points, &x0, &y0));
    let f: ResidualFn<'_> =
        Box::new(|p: &[Pose]| fixed_residuals(&t2, &t7, marker_points, &p[0], &p[1]));
    let (poses, _) = minimise(vec![x0, y0], f)?;
    let r = fixed_residuals(&t2, &t7, marker_points, &poses[0], &poses[1]);
    Ok(FixedMountResult {
        base_from_camera: poses[0],
        ee_from_marker: poses[1],
        closed_form: (x0, y0),
        rms_m: rms(&r),
        closed_form_rms_m: cf_rms,
        observations: obs.len(),
    })
}

/// Eq. (3) residuals for the pan-tilt chain: `t2 t3 p − t4 t5 t6 t7 p`.
fn pan_tilt_residuals(
    t2: &[Pose],
    t5: &[Pose],
    t7: &[Pose],
    pts: &[Point3],
    t3: &Pose,
    t4: &Pose,
    t6: &Pose,
) -> DVector<f64> {
    let mut r = DVector::zeros(3 * pts.len() * t2.len());
    let mut k = 0;
    for ((a, h), c) in t2.iter().zip(t5).zip(t7) {
        let left = a * t3;
        let right = t4 * h * t6 * c;
        for p in pts {
            let e = left * p - right * p;
            r.fixed_rows_mut::<3>(k).copy_from(&e);
            k += 3;
        }
    }
    r
}

/// Pan-tilt scanner-to-arm calibration: Eq. (4) over `t3`, `t4` and `t6` (Fig. 9 of paper 2).
///
/// Observations are grouped by head configuration (readings within 2 mrad); the closed form
/// needs at least 3 configurations with ≥ 3 observations each, the head rotated about both of
/// its axes.
///
/// # Errors
/// As [`calibrate_fixed_mount`], and [`CalibError::DegenerateMotion`] when the head
/// configurations do not rotate about two axes.
pub fn calibrate_pan_tilt(
    arm: &ArmModel,
    ee_frame: usize,
    pan_tilt: &ArmModel,
    head_frame: usize,
    obs: &[HandEyeObservation],
    marker_points: &[Point3],
) -> Result<PanTiltResult, CalibError> {
    check_observations(obs, marker_points, 9)?;
    let t2 = fk_all(arm, ee_frame, obs.iter().map(|o| o.arm_q.clone()))?;
    let t5 = fk_all(
        pan_tilt,
        head_frame,
        obs.iter().map(|o| o.pan_tilt_q.clone()),
    )?;
    let t7: Vec<Pose> = obs.iter().map(|o| o.camera_from_marker).collect();
    // Group by head configuration.
    let mut groups: Vec<(Vec<f64>, Vec<usize>)> = Vec::new();
    for (k, o) in obs.iter().enumerate() {
        match groups.iter_mut().find(|(q, _)| {
            q.len() == o.pan_tilt_q.len()
                && q.iter()
                    .zip(&o.pan_tilt_q)
                    .all(|(a, b)| (a - b).abs() < 2e-3)
        }) {
            Some((_, members)) => members.push(k),
            None => groups.push((o.pan_tilt_q.clone(), vec![k])),
        }
    }
    let groups: Vec<Vec<usize>> = groups
        .into_iter()
        .map(|(_, m)| m)
        .filter(|m| m.len() >= 3)
        .collect();
    if groups.len() < 3 {
        return Err(CalibError::DegenerateMotion {
            reason: format!(
                "{} pan-tilt configuration(s) with ≥ 3 arm poses each, need ≥ 3 (pan and tilt both varied)",
                groups.len()
            ),
        });
    }
    // t3 from all within-group pairs (X is constant within a group).
    let mut pairs = Vec::new();
    for g in &groups {
        for (a, &k) in g.iter().enumerate() {
            for &j in &g[a + 1..] {
                pairs.push((t2[k].inverse() * t2[j], t7[k].inverse() * t7[j]));
            }
        }
    }
    let y = solve_ax_xb(&pairs)?;
    let mut xg = Vec::new();
    let mut t5g = Vec::new();
    for g in &groups {
        let xs: Vec<Pose> = g.iter().map(|&k| t2[k] * y * t7[k].inverse()).collect();
        let hs: Vec<Pose> = g.iter().map(|&k| t5[k]).collect();
        let none = || CalibError::DegenerateMotion {
            reason: "empty head group".to_owned(),
        };
        xg.push(mean_pose(&xs).ok_or_else(none)?);
        t5g.push(mean_pose(&hs).ok_or_else(none)?);
    }
    let mut head_pairs = Vec::new();
    for a in 0..xg.len() {
        for b in a + 1..xg.len() {
            head_pairs.push((t5g[b].inverse() * t5g[a], xg[b].inverse() * xg[a]));
        }
    }
    let t6 = solve_ax_xb(&head_pairs).map_err(|e| match e {
        CalibError::DegenerateMotion { reason } => CalibError::DegenerateMotion {
            reason: format!("pan-tilt head: {reason}"),
        },
        other => other,
    })?;
    let t4s: Vec<Pose> = xg
        .iter()
        .zip(&t5g)
        .map(|(x, h)| x * t6.inverse() * h.inverse())
        .collect();
    let t4 = mean_pose(&t4s).ok_or_else(|| CalibError::DegenerateMotion {
        reason: "no head configuration".to_owned(),
    })?;
    let cf_rms = rms(&pan_tilt_residuals(
        &t2,
        &t5,
        &t7,
        marker_points,
        &y,
        &t4,
        &t6,
    ));
    let f: ResidualFn<'_> = Box::new(|p: &[Pose]| {
        pan_tilt_residuals(&t2, &t5, &t7, marker_points, &p[0], &p[1], &p[2])
    });
    let (poses, _) = minimise(vec![y, t4, t6], f)?;
    let r = pan_tilt_residuals(
        &t2,
        &t5,
        &t7,
        marker_points,
        &poses[0],
        &poses[1],
        &poses[2],
    );
    Ok(PanTiltResult {
        ee_from_marker: poses[0],
        base_from_pan_tilt: poses[1],
        pan_tilt_from_camera: poses[2],
        closed_form: (y, t4, t6),
        rms_m: rms(&r),
        closed_form_rms_m: cf_rms,
        observations: obs.len(),
        head_configurations: groups.len(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    fn random_pose(rng: &mut impl Rng, rot: f64, trans: f64) -> Pose {
        pose_from_vectors(
            &Vector3::new(
                rng.random_range(-rot..rot),
                rng.random_range(-rot..rot),
                rng.random_range(-rot..rot),
            ),
            &Vector3::new(
                rng.random_range(-trans..trans),
                rng.random_range(-trans..trans),
                rng.random_range(-trans..trans),
            ),
        )
    }

    #[test]
    fn ax_xb_exact() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        let x = random_pose(&mut rng, 1.0, 0.3);
        let pairs: Vec<(Pose, Pose)> = (0..6)
            .map(|_| {
                let a = random_pose(&mut rng, 1.0, 0.5);
                (a, x.inverse() * a * x)
            })
            .collect();
        let est = solve_ax_xb(&pairs).unwrap();
        let (dt, dr) = pose_error(&est, &x);
        assert!(dt < 1e-9 && dr < 1e-9, "{dt} {dr}");
    }

    proptest::proptest! {
        /// Any X and any set of motions about at least two axes: Park–Martin recovers X exactly.
        #[test]
        fn ax_xb_recovers_any_transform(seed in 0u64..1_000_000) {
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
            let x = random_pose(&mut rng, 3.0, 1.0);
            // Motions rotating 0.3–1.2 rad about the x and y axes (tilted randomly): never
            // parallel, never below the 5° pair threshold.
            let pairs: Vec<(Pose, Pose)> = (0..4)
                .map(|k| {
                    let axis = if k % 2 == 0 { Vector3::x() } else { Vector3::y() };
                    let tilt = random_pose(&mut rng, 0.2, 1e-9).rotation;
                    let angle = rng.random_range(0.3..1.2);
                    let a = Pose::from_parts(
                        Vector3::new(rng.random_range(-0.5..0.5), rng.random_range(-0.5..0.5), rng.random_range(-0.5..0.5)).into(),
                        UnitQuaternion::from_scaled_axis(tilt * axis * angle),
                    );
                    (a, x.inverse() * a * x)
                })
                .collect();
            let est = solve_ax_xb(&pairs).unwrap();
            let (dt, dr) = pose_error(&est, &x);
            proptest::prop_assert!(dt < 1e-8 && dr < 1e-8, "{} {}", dt, dr);
        }
    }

    #[test]
    fn ax_xb_single_axis_is_degenerate() {
        let x = pose_from_vectors(&Vector3::new(0.2, 0.1, 0.3), &Vector3::new(0.1, 0.0, 0.2));
        let pairs: Vec<(Pose, Pose)> = (1..5)
            .map(|i| {
                let a = pose_from_vectors(
                    &Vector3::new(0.0, 0.0, 0.3 * i as f64),
                    &Vector3::new(0.1, 0.0, 0.0),
                );
                (a, x.inverse() * a * x)
            })
            .collect();
        assert!(matches!(
            solve_ax_xb(&pairs),
            Err(CalibError::DegenerateMotion { .. })
        ));
    }

    #[test]
    fn fixed_mount_exact_observations() {
        let arm = ArmModel::seaarm2();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(2);
        let x = pose_from_vectors(&Vector3::new(1.2, -0.4, 0.3), &Vector3::new(0.5, 0.1, 0.2));
        let y = pose_from_vectors(
            &Vector3::new(0.1, 0.2, -0.3),
            &Vector3::new(0.02, 0.0, 0.05),
        );
        let obs: Vec<HandEyeObservation> = (0..12)
            .map(|_| {
                let q: Vec<f64> = (0..4).map(|_| rng.random_range(-0.8..0.8)).collect();
                let t2 = arm.fk(&q, 0.0, 8).unwrap();
                HandEyeObservation {
                    camera_from_marker: x.inverse() * t2 * y,
                    arm_q: q,
                    pan_tilt_q: Vec::new(),
                }
            })
            .collect();
        let pts = [
            Point3::new(0.0, 0.0, 0.0),
            Point3::new(0.03, 0.0, 0.0),
            Point3::new(0.0, 0.02, 0.0),
        ];
        let r = calibrate_fixed_mount(&arm, 8, &obs, &pts).unwrap();
        let (dt, dr) = pose_error(&r.base_from_camera, &x);
        assert!(dt < 1e-8 && dr < 1e-8);
        let (dt, dr) = pose_error(&r.ee_from_marker, &y);
        assert!(dt < 1e-8 && dr < 1e-8);
        assert!(r.rms_m < 1e-9);
    }
}
