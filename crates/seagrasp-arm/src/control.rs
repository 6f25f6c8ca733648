//! Resolved-rate velocity control: Eq. (18) `q̇_r = J† σ̇_r`, the damped least-squares
//! pseudo-inverse of Eq. (19) and the reference task velocity of Eq. (20) of paper 1.

use nalgebra::{DMatrix, Matrix6, Vector3, Vector6};
use seagrasp_geometry::Pose;

use crate::model::check_finite;
use crate::{ArmData, ArmError, ArmModel};

/// Relative pivot tolerance of the Cholesky factorisation: a pivot at or below
/// `PIVOT_RTOL × max diagonal entry` counts as singular.
pub const PIVOT_RTOL: f64 = 1e-12;

/// In-place Cholesky factorisation `A = L·Lᵀ` of the `n×n` column-major matrix `a` (lower
/// triangle used and overwritten with `L`). Fails with [`ArmError::Singular`] when a pivot is
/// not above `tol` (also for NaN).
fn cholesky_in_place(a: &mut [f64], n: usize, tol: f64) -> Result<(), ArmError> {
    for j in 0..n {
        let mut d = a[j + j * n];
        for k in 0..j {
            let l = a[j + k * n];
            d -= l * l;
        }
        if d.is_nan() || d <= tol {
            return Err(ArmError::Singular {
                row: j,
                pivot: d,
                tolerance: tol,
            });
        }
        let ljj = d.sqrt();
        a[j + j * n] = ljj;
        for i in j + 1..n {
            let mut s = a[i + j * n];
            for k in 0..j {
                s -= a[i + k * n] * a[j + k * n];
            }
            a[i + j * n] = s / ljj;
        }
    }
    Ok(())
}

/// Solves `L·Lᵀ x = b` in place given the factor from [`cholesky_in_place`].
fn cholesky_solve(l: &[f64], n: usize, b: &mut [f64]) {
    for i in 0..n {
        let mut s = b[i];
        for k in 0..i {
            s -= l[i + k * n] * b[k];
        }
        b[i] = s / l[i + i * n];
    }
    for i in (0..n).rev() {
        let mut s = b[i];
        for k in i + 1..n {
            s -= l[k + i * n] * b[k];
        }
        b[i] = s / l[i + i * n];
    }
}

fn check_damping(lambda: f64) -> Result<(), ArmError> {
    if !lambda.is_finite() || lambda < 0.0 {
        return Err(ArmError::InvalidParameter {
            name: "damping lambda",
            value: lambda,
            reason: "must be finite and >= 0",
        });
    }
    Ok(())
}

/// Damped least-squares pseudo-inverse, Eq. (19) of paper 1: `J† = Jᵀ(J·Jᵀ + λI)⁻¹`.
///
/// Solved with a Cholesky factorisation of `J·Jᵀ + λI`. `λ` must be finite and `≥ 0`; with
/// `λ = 0` this is the right pseudo-inverse of a full-row-rank `J`. When `J·Jᵀ + λI` is
/// (numerically) singular — a pivot at or below [`PIVOT_RTOL`] × its largest diagonal entry, e.g.
/// `λ = 0` with a rank-deficient `J` — the result is [`ArmError::Singular`]. For `λ > 0`,
/// `‖J†‖₂ ≤ 1/(2√λ)` whatever `J` is. Allocates (use
/// [`VelocityController::joint_velocities`] in a control loop).
pub fn dls_pseudo_inverse(j: &DMatrix<f64>, lambda: f64) -> Result<DMatrix<f64>, ArmError> {
    check_damping(lambda)?;
    check_finite("J", j.as_slice())?;
    let (m, n) = j.shape();
    let mut a = j * j.transpose();
    for i in 0..m {
        a[(i, i)] += lambda;
    }
    let max_diag = (0..m).map(|i| a[(i, i)]).fold(0.0, f64::max);
    cholesky_in_place(a.as_mut_slice(), m, PIVOT_RTOL * max_diag)?;
    // (J†)ᵀ = (J·Jᵀ + λI)⁻¹ J, solved one column of J at a time.
    let mut x = j.clone();
    for mut col in x.column_iter_mut() {
        cholesky_solve(a.as_slice(), m, col.as_mut_slice());
    }
    debug_assert_eq!(x.shape(), (m, n));
    Ok(x.transpose())
}

/// Which rows of the 6-D twist `[v; ω]` a task controls. SeaArm-2 has 4 joints, so a full 6-D
/// task is over-determined; position-only ([`TaskRows::POSITION`]) is the usual choice.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TaskRows {
    /// Controlled linear velocity components x, y, z (base frame).
    pub linear: [bool; 3],
    /// Controlled angular velocity components x, y, z (base frame).
    pub angular: [bool; 3],
}

impl TaskRows {
    /// Position only: the three linear rows.
    pub const POSITION: TaskRows = TaskRows {
        linear: [true; 3],
        angular: [false; 3],
    };
    /// Orientation only: the three angular rows.
    pub const ORIENTATION: TaskRows = TaskRows {
        linear: [false; 3],
        angular: [true; 3],
    };
    /// All six twist rows.
    pub const FULL: TaskRows = TaskRows {
        linear: [true; 3],
        angular: [true; 3],
    };

    /// Whether twist row `i` (0..3 linear, 3..6 angular) is controlled; `false` for `i ≥ 6`.
    pub fn is_selected(&self, i: usize) -> bool {
        match i {
            0..=2 => self.linear[i],
            3..=5 => self.angular[i - 3],
            _ => false,
        }
    }

    /// Number of controlled rows (the task dimension).
    pub fn count(&self) -> usize {
        (0..6).filter(|&i| self.is_selected(i)).count()
    }
}

/// The desired motion of a task frame, in the base frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TaskTarget {
    /// Desired pose `base_from_frame` (used by [`ReferenceLaw::PositionFeedback`]; `None` means
    /// no feedback, only the feed-forward twist).
    pub pose: Option<Pose>,
    /// Desired twist `σ̇_d = [v; ω]` (m/s, rad/s), used as feed-forward.
    pub twist: Vector6<f64>,
}

impl TaskTarget {
    /// Regulate to `pose` with zero feed-forward twist.
    pub fn pose(pose: Pose) -> Self {
        Self {
            pose: Some(pose),
            twist: Vector6::zeros(),
        }
    }

    /// Follow `twist` (no pose feedback).
    pub fn twist(twist: Vector6<f64>) -> Self {
        Self { pose: None, twist }
    }
}

/// How the reference task velocity `σ̇_r` is formed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ReferenceLaw {
    /// Eq. (20) of paper 1 literally: `σ̇_r = γ(σ̇_d − σ̇)` with `σ̇ = J q̇_measured`. The pose in
    /// the target is ignored.
    PaperVelocityError,
    /// Closed-loop inverse kinematics: `σ̇_r = σ̇_d + γ e` with `e = [p_d − p; log(R_d Rᵀ)]`
    /// (see [`pose_error`]), restricted to the selected rows. `e = 0` when the target has no pose.
    #[default]
    PositionFeedback,
}

/// How much [`VelocityController::joint_velocities`] scaled its output to respect joint speed
/// limits.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Saturation {
    /// Uniform factor applied to the whole joint velocity vector, in `(0, 1]`; 1 = unscaled.
    pub scale: f64,
    /// The joint whose limit was reached, when `scale < 1`.
    pub limiting_joint: Option<usize>,
}

impl Saturation {
    /// `true` when the output was scaled down.
    pub fn is_saturated(&self) -> bool {
        self.scale < 1.0
    }
}

/// The task-space error `e = [p_d − p; log(R_d·Rᵀ)]` from `current` to `desired` (both
/// `base_from_frame`), base frame: position error in metres and the orientation error as
/// axis·angle (radians, angle in `[0, π]`).
pub fn pose_error(current: &Pose, desired: &Pose) -> Vector6<f64> {
    let dp: Vector3<f64> = desired.translation.vector - current.translation.vector;
    let dr = (desired.rotation * current.rotation.inverse()).scaled_axis();
    Vector6::new(dp.x, dp.y, dp.z, dr.x, dr.y, dr.z)
}

/// Resolved-rate velocity controller of one task frame (Section V.A.2 of paper 1).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VelocityController {
    /// The task frame (e.g. 8 for the camera task, 10 for the gripper task).
    pub frame: usize,
    /// The controlled twist rows.
    pub rows: TaskRows,
    /// Task gain `γ` of Eq. (20) of paper 1, 1/s, `≥ 0`.
    pub gain: f64,
    /// Damping `λ` of Eq. (19) of paper 1 (units of `J·Jᵀ`, m² for linear rows), `≥ 0`.
    pub damping: f64,
    /// How `σ̇_r` is formed.
    pub law: ReferenceLaw,
}

impl VelocityController {
    /// Default gain `γ` in 1/s.
    pub const DEFAULT_GAIN: f64 = 1.0;
    /// Default damping `λ`: keeps `‖J†‖ ≤ 1/(2√λ) ≈ 15.8` rad/m near singularities.
    pub const DEFAULT_DAMPING: f64 = 1e-3;

    /// A controller of `frame` over `rows` with [`Self::DEFAULT_GAIN`],
    /// [`Self::DEFAULT_DAMPING`] and [`ReferenceLaw::PositionFeedback`].
    pub fn new(frame: usize, rows: TaskRows) -> Self {
        Self {
            frame,
            rows,
            gain: Self::DEFAULT_GAIN,
            damping: Self::DEFAULT_DAMPING,
            law: ReferenceLaw::default(),
        }
    }

    /// Reference joint velocities for one control step, written into `out` (length dof).
    ///
    /// `data` must hold [`crate::forward_kinematics`] at the current joint vector. Computes the
    /// Jacobian of `self.frame` into `data` (left readable via [`ArmData::jacobian`]), the
    /// reference task velocity `σ̇_r` per `self.law` (Eq. (20) of paper 1 or position feedback),
    /// then Eq. (18) `q̇_r = J† σ̇_r` with the damped pseudo-inverse of Eq. (19) over the selected
    /// rows. Finally the whole vector is scaled uniformly so no joint exceeds its
    /// `max_velocity_rad_s`; the returned [`Saturation`] says by how much.
    ///
    /// `measured_qdot` (rad/s, length dof) is required by [`ReferenceLaw::PaperVelocityError`]
    /// and ignored (may be empty) by [`ReferenceLaw::PositionFeedback`]. Does not allocate.
    pub fn joint_velocities(
        &self,
        model: &ArmModel,
        data: &mut ArmData,
        target: &TaskTarget,
        measured_qdot: &[f64],
        out: &mut [f64],
    ) -> Result<Saturation, ArmError> {
        if !self.gain.is_finite() || self.gain < 0.0 {
            return Err(ArmError::InvalidParameter {
                name: "gain gamma",
                value: self.gain,
                reason: "must be finite and >= 0",
            });
        }
        check_damping(self.damping)?;
        let dof = model.dof();
        if out.len() != dof {
            return Err(ArmError::BufferSize {
                what: "joint velocity output",
                expected: dof,
                got: out.len(),
            });
        }
        check_finite("target.twist", target.twist.as_slice())?;
        if let Some(p) = &target.pose {
            check_finite("target.pose.translation", p.translation.vector.as_slice())?;
            check_finite("target.pose.rotation", p.rotation.coords.as_slice())?;
        }
        data.update_jacobian(model, self.frame)?;
        let j = data.jacobian();

        let mut sigma_r = match self.law {
            ReferenceLaw::PaperVelocityError => {
                model.check_q(measured_qdot, "measured_qdot")?;
                let mut measured = Vector6::zeros();
                for (c, &qd) in j.column_iter().zip(measured_qdot) {
                    measured += c * qd;
                }
                (target.twist - measured) * self.gain
            }
            ReferenceLaw::PositionFeedback => {
                let e = match &target.pose {
                    Some(desired) => pose_error(data.frame(self.frame)?, desired),
                    None => Vector6::zeros(),
                };
                target.twist + e * self.gain
            }
        };

        // A = J_s J_sᵀ + λI over the selected rows; unselected rows become identity rows with a
        // zero right-hand side so their multiplier is exactly 0.
        let mut a = Matrix6::<f64>::zeros();
        let mut max_diag: f64 = 0.0;
        for i in 0..6 {
            if !self.rows.is_selected(i) {
                a[(i, i)] = 1.0;
                sigma_r[i] = 0.0;
                continue;
            }
            for k in 0..=i {
                if self.rows.is_selected(k) {
                    let v = j.row(i).dot(&j.row(k));
                    a[(i, k)] = v;
                    a[(k, i)] = v;
                }
            }
            a[(i, i)] += self.damping;
            max_diag = max_diag.max(a[(i, i)]);
        }
        cholesky_in_place(a.as_mut_slice(), 6, PIVOT_RTOL * max_diag)?;
        let mut y = sigma_r;
        cholesky_solve(a.as_slice(), 6, y.as_mut_slice());

        let mut ratio: f64 = 0.0;
        let mut limiting_joint = None;
        for (idx, ((o, c), spec)) in out
            .iter_mut()
            .zip(j.column_iter())
            .zip(&model.joints)
            .enumerate()
        {
            *o = c.dot(&y);
            let r = o.abs() / spec.max_velocity_rad_s;
            if r > ratio {
                ratio = r;
                limiting_joint = Some(idx);
            }
        }
        check_finite("joint velocity output", out)?;
        if ratio > 1.0 {
            let scale = 1.0 / ratio;
            for o in out.iter_mut() {
                *o *= scale;
            }
            Ok(Saturation {
                scale,
                limiting_joint,
            })
        } else {
            Ok(Saturation {
                scale: 1.0,
                limiting_joint: None,
            })
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cholesky_solves_a_hand_computed_system() {
        // A = [[4, 2], [2, 3]] = L Lᵀ with L = [[2, 0], [1, √2]]; A x = (2, 5) → x = (-0.5, 2).
        let mut a = [4.0, 2.0, 2.0, 3.0];
        cholesky_in_place(&mut a, 2, 0.0).unwrap();
        assert!((a[0] - 2.0).abs() < 1e-15);
        assert!((a[1] - 1.0).abs() < 1e-15);
        assert!((a[3] - 2f64.sqrt()).abs() < 1e-15);
        let mut b = [2.0, 5.0];
        cholesky_solve(&a, 2, &mut b);
        assert!(
            (b[0] + 0.5).abs() < 1e-14 && (b[1] - 2.0).abs() < 1e-14,
            "{b:?}"
        );
    }

    #[test]
    fn cholesky_rejects_singular_and_indefinite_matrices() {
        // [[1, 1], [1, 1]] has pivots 1 and 0.
        let mut a = [1.0, 1.0, 1.0, 1.0];
        assert!(matches!(
            cholesky_in_place(&mut a, 2, 1e-12),
            Err(ArmError::Singular { row: 1, .. })
        ));
        let mut b = [-1.0];
        assert!(matches!(
            cholesky_in_place(&mut b, 1, 0.0),
            Err(ArmError::Singular { row: 0, .. })
        ));
        let mut c = [f64::NAN];
        assert!(cholesky_in_place(&mut c, 1, 0.0).is_err());
    }
}
