//! Kinematic task-priority control of a vehicle–manipulator system with set-based tasks.
//!
//! The recursive null-space scheme of Siciliano & Slotine ("A general framework for managing
//! multiple tasks in highly redundant robotic systems", ICAR 1991), as used by the Girona group
//! for the Girona 500 + ARM 5E (Cieślak, Ridao, Palomeras; Antonelli, *Underwater Robots*,
//! 3rd ed., Springer 2014, §7 "kinematic control", task priority), with damped least-squares
//! inverses and the set-based tasks of Moe, Antonelli, Teel, Pettersen & Schrimpf,
//! "Set-based tasks within the singularity-robust multiple task-priority inverse kinematics
//! framework", *Frontiers in Robotics and AI* 3:16 (2016):
//!
//! ```text
//! ζ_0 = 0,  N_0 = I
//! ζ_k = ζ_{k−1} + (J_k N_{k−1})^# (ẋ_k − J_k ζ_{k−1})
//! N_k = N_{k−1} (I − (J_k N_{k−1})^# J_k N_{k−1})
//! ```
//!
//! `#` is the damped least-squares inverse `A^# = Aᵀ(AAᵀ + λI)⁻¹ = V diag(σ/(σ² + λ)) Uᵀ`
//! (Eq. (19) of paper 1, through the eigen-decomposition of `AAᵀ`), with constant `λ` or the variable damping of
//! Nakamura & Hanafusa (1986) / Chiaverini (1997): `λ = λ_max (1 − (σ_min/ε)²)` when
//! `σ_min < ε`, else 0. Singular values below `1e-6` of the larger of `σ_max` and the
//! unprojected task Jacobian's largest entry are dropped as rounding noise; with `λ = 0` that
//! is the Moore–Penrose inverse, the projectors are exact and a lower task cannot disturb a
//! higher one.
//!
//! **Set-based tasks** (one scalar `σ` kept in `[lower, upper]`, e.g. a joint limit) follow
//! Moe et al.'s mode switching: each [`TaskPriorityController::solve`] first solves with every
//! set-based task inactive; a set-based task whose `σ + J_σ ζ dt` would leave its set in the
//! next step is activated — as an equality task at its place in the priority order, asking
//! `σ̇ = clamp(J_σ ζ, (lower − σ)/dt, (upper − σ)/dt)` (as fast as the inactive solution wanted,
//! but stopping on the boundary; back towards the set when already outside) — and the
//! hierarchy is solved again, until no further task needs activating.
//!
//! **Velocity limits**: the whole solution is scaled by one factor `s = min(1, minᵢ ζ̄ᵢ/|ζᵢ|)`,
//! so no limit `ζ̄ᵢ` is exceeded and the direction (hence every task's relative velocity) is
//! kept; scaling towards 0 keeps a set-based task inside its set.
//!
//! Put the set-based joint limits first (undamped): then they are met exactly whatever the
//! lower tasks ask.

use nalgebra::{DMatrix, DVector, UnitQuaternion, Vector6};
use seagrasp_geometry::Pose;

use crate::floating::{UvmsData, UvmsModel};
use crate::model::check_finite;
use crate::{pose_error, ArmError, TaskRows};

/// How a task's inverse is damped.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Damping {
    /// Constant `λ ≥ 0` (units of `JJᵀ`); 0 = Moore–Penrose pseudo-inverse.
    Constant(f64),
    /// Variable damping `λ = λ_max (1 − (σ_min/ε)²)` for `σ_min < ε`, else 0
    /// (Nakamura & Hanafusa 1986; Chiaverini 1997).
    Variable {
        /// Largest damping, at a singularity.
        lambda_max: f64,
        /// Singular value below which damping starts.
        epsilon: f64,
    },
}

/// What kind of task.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum TaskKind {
    /// Track `reference` with `J ζ`.
    Equality,
    /// Keep the scalar `value` inside `[lower, upper]` (a 1-row task; `reference` is unused).
    SetBased {
        /// The task variable's current value `σ`.
        value: f64,
        /// Lower bound of the valid set.
        lower: f64,
        /// Upper bound of the valid set.
        upper: f64,
    },
}

/// One task: Jacobian rows over the controlled velocities and the desired task velocity.
#[derive(Debug, Clone, PartialEq)]
pub struct Task {
    /// Name for logs.
    pub name: String,
    /// `m × nv` Jacobian (`nv` = the controller's velocity count).
    pub jacobian: DMatrix<f64>,
    /// Desired task velocity `ẋ_d + K e` (`m` entries).
    pub reference: DVector<f64>,
    /// The task error, for logs (equality tasks: `e`; set-based: the distance outside the set,
    /// 0 inside).
    pub error: DVector<f64>,
    /// Damping of this level's inverse.
    pub damping: Damping,
    /// Equality or set-based.
    pub kind: TaskKind,
}

/// Default damping of equality tasks built by the constructors.
pub const DEFAULT_DAMPING: Damping = Damping::Variable {
    lambda_max: 1e-2,
    epsilon: 0.05,
};

impl Task {
    /// An equality task from its parts, with [`DEFAULT_DAMPING`].
    pub fn equality(
        name: impl Into<String>,
        jacobian: DMatrix<f64>,
        reference: DVector<f64>,
        error: DVector<f64>,
    ) -> Self {
        Self {
            name: name.into(),
            jacobian,
            reference,
            error,
            damping: DEFAULT_DAMPING,
            kind: TaskKind::Equality,
        }
    }

    /// Pose (or selected rows) of DH frame `frame` in the world: `J` = the selected rows of the
    /// controlled Jacobian ([`UvmsData::controlled_jacobian`]), `e = pose_error(current,
    /// desired)` (world, [`pose_error`]), reference `feedforward + gain·e` (closed-loop inverse
    /// kinematics). `data` must hold [`UvmsData::update`] at the current state.
    pub fn frame_pose(
        model: &UvmsModel,
        data: &mut UvmsData,
        frame: usize,
        desired: &Pose,
        rows: TaskRows,
        gain: f64,
        feedforward: &Vector6<f64>,
    ) -> Result<Self, ArmError> {
        check_gain(gain)?;
        check_finite("feedforward", feedforward.as_slice())?;
        check_finite("desired.translation", desired.translation.vector.as_slice())?;
        check_finite("desired.rotation", desired.rotation.coords.as_slice())?;
        let mut j = DMatrix::zeros(6, model.nv());
        data.controlled_jacobian(model, frame, &mut j)?;
        let e = pose_error(data.frame(frame)?, desired);
        let sel: Vec<usize> = (0..6).filter(|&i| rows.is_selected(i)).collect();
        let jacobian = j.select_rows(sel.iter());
        let reference =
            DVector::from_iterator(sel.len(), sel.iter().map(|&i| feedforward[i] + gain * e[i]));
        let error = DVector::from_iterator(sel.len(), sel.iter().map(|&i| e[i]));
        Ok(Self::equality(
            format!("frame {frame} pose"),
            jacobian,
            reference,
            error,
        ))
    }

    /// Vehicle attitude in the world: the vehicle's world angular velocity over the controlled
    /// velocities (`[0, R, 0]` restricted: for the Girona 500 only the `r` column, so this task
    /// has rank 1 — roll and pitch are not actuated), error `log(R_d Rᵀ)` (axis·angle, world),
    /// reference `gain·e`.
    pub fn vehicle_attitude(
        model: &UvmsModel,
        data: &UvmsData,
        desired: &UnitQuaternion<f64>,
        gain: f64,
    ) -> Result<Self, ArmError> {
        check_gain(gain)?;
        check_finite("desired attitude", desired.coords.as_slice())?;
        let cols = model.controlled_columns();
        let r = data.vehicle_pose().rotation.to_rotation_matrix();
        let n_vehicle = model.nv_full() - model.arm.dof();
        let mut jacobian = DMatrix::zeros(3, cols.len());
        for (k, &c) in cols.iter().enumerate() {
            if (3..6).contains(&c) && c < n_vehicle {
                jacobian.column_mut(k).copy_from(&r.matrix().column(c - 3));
            }
        }
        let e = (desired * data.vehicle_pose().rotation.inverse()).scaled_axis();
        let error = DVector::from_column_slice(e.as_slice());
        Ok(Self::equality(
            "vehicle attitude",
            jacobian,
            &error * gain,
            error,
        ))
    }

    /// Arm posture: every joint towards `q_desired`, reference `gain (q_desired − q)`.
    pub fn joint_posture(
        model: &UvmsModel,
        q: &[f64],
        q_desired: &[f64],
        gain: f64,
    ) -> Result<Self, ArmError> {
        check_gain(gain)?;
        model.arm.check_q(q, "q")?;
        model.arm.check_q(q_desired, "q_desired")?;
        let n = model.arm.dof();
        let offset = model.nv() - n;
        let mut jacobian = DMatrix::zeros(n, model.nv());
        for j in 0..n {
            jacobian[(j, offset + j)] = 1.0;
        }
        let error = DVector::from_iterator(n, q_desired.iter().zip(q).map(|(d, x)| d - x));
        Ok(Self::equality(
            "joint posture",
            jacobian,
            &error * gain,
            error,
        ))
    }

    /// One set-based task per joint keeping `q_j` in `[lower + margin, upper − margin]`
    /// (Moe et al. 2016), undamped (exact). `margin_rad ≥ 0` must leave a non-empty set.
    pub fn joint_limits(
        model: &UvmsModel,
        q: &[f64],
        margin_rad: f64,
    ) -> Result<Vec<Self>, ArmError> {
        model.arm.check_q(q, "q")?;
        if !margin_rad.is_finite() || margin_rad < 0.0 {
            return Err(ArmError::InvalidParameter {
                name: "joint limit margin_rad",
                value: margin_rad,
                reason: "must be finite and >= 0",
            });
        }
        let n = model.arm.dof();
        let offset = model.nv() - n;
        let mut tasks = Vec::with_capacity(n);
        for (j, spec) in model.arm.joints.iter().enumerate() {
            let (lower, upper) = (spec.lower_rad + margin_rad, spec.upper_rad - margin_rad);
            if lower >= upper {
                return Err(ArmError::InvalidParameter {
                    name: "joint limit margin_rad",
                    value: margin_rad,
                    reason: "leaves no valid range for a joint",
                });
            }
            let mut jacobian = DMatrix::zeros(1, model.nv());
            jacobian[(0, offset + j)] = 1.0;
            let outside = if q[j] > upper {
                q[j] - upper
            } else if q[j] < lower {
                q[j] - lower
            } else {
                0.0
            };
            tasks.push(Self {
                name: format!("joint limit {}", spec.name),
                jacobian,
                reference: DVector::zeros(1),
                error: DVector::from_element(1, outside),
                damping: Damping::Constant(0.0),
                kind: TaskKind::SetBased {
                    value: q[j],
                    lower,
                    upper,
                },
            });
        }
        Ok(tasks)
    }
}

fn check_gain(gain: f64) -> Result<(), ArmError> {
    if !gain.is_finite() || gain < 0.0 {
        return Err(ArmError::InvalidParameter {
            name: "task gain",
            value: gain,
            reason: "must be finite and >= 0",
        });
    }
    Ok(())
}

/// The damped least-squares inverse `A^# = V diag(σ/(σ² + λ)) Uᵀ` with `λ` from `damping` (see
/// the module docs); singular values at or below `1e-6 σ_max` are dropped (with `λ = 0` this is
/// the Moore–Penrose inverse). For constant `λ > 0` this equals [`crate::dls_pseudo_inverse`]
/// up to those dropped directions. Errors: negative or
/// non-finite damping parameters, non-finite `a`, an eigen-decomposition that does not converge.
pub fn damped_pseudo_inverse(a: &DMatrix<f64>, damping: Damping) -> Result<DMatrix<f64>, ArmError> {
    pinv_with_scale(a, damping, 0.0)
}

/// Relative size below which a singular value counts as rounding noise and is dropped.
const SINGULAR_RTOL: f64 = 1e-6;

/// [`damped_pseudo_inverse`] dropping singular values at or below
/// `SINGULAR_RTOL · max(σ_max, scale)`: `scale` is the size of the task's unprojected Jacobian,
/// so that a task lying wholly in the higher tasks' range (projected Jacobian = rounding
/// noise) is dropped rather than amplified.
fn pinv_with_scale(
    a: &DMatrix<f64>,
    damping: Damping,
    scale: f64,
) -> Result<DMatrix<f64>, ArmError> {
    check_finite("task jacobian", a.as_slice())?;
    let (m, n) = a.shape();
    if m == 0 || n == 0 {
        return Ok(DMatrix::zeros(n, m));
    }
    let bad = |name, value| ArmError::InvalidParameter {
        name,
        value,
        reason: "must be finite and >= 0 (epsilon > 0)",
    };
    match damping {
        Damping::Constant(l) if !l.is_finite() || l < 0.0 => return Err(bad("damping lambda", l)),
        Damping::Variable { lambda_max, .. } if !lambda_max.is_finite() || lambda_max < 0.0 => {
            return Err(bad("damping lambda_max", lambda_max))
        }
        Damping::Variable { epsilon, .. } if !epsilon.is_finite() || epsilon <= 0.0 => {
            return Err(bad("damping epsilon", epsilon))
        }
        _ => {}
    }
    let lambda_for = |s_min: f64| match damping {
        Damping::Constant(l) => l,
        Damping::Variable {
            lambda_max,
            epsilon,
        } => {
            if s_min < epsilon {
                lambda_max * (1.0 - (s_min / epsilon).powi(2))
            } else {
                0.0
            }
        }
    };
    let factor = |sv: f64, s_max: f64, lambda: f64| {
        if sv <= SINGULAR_RTOL * s_max.max(scale) {
            0.0
        } else {
            sv / (sv * sv + lambda)
        }
    };
    if m == 1 {
        // One row: σ = ‖a‖, right singular vector a/σ, so A^# = aᵀ (σ/(σ² + λ))/σ.
        let sv = a.norm();
        let f = factor(sv, sv, lambda_for(if n >= 1 { sv } else { 0.0 }));
        return Ok(if f == 0.0 {
            DMatrix::zeros(n, 1)
        } else {
            a.transpose() * (f / sv)
        });
    }
    // A Aᵀ = U diag(σ²) Uᵀ (symmetric eigen-decomposition, robust for rank-deficient A, which
    // projected Jacobians are); then A^# = Σ_kept (Aᵀ uᵢ) uᵢᵀ / (σᵢ² + λ) = V diag(σ/(σ² + λ)) Uᵀ.
    let gram = a * a.transpose();
    let eig = nalgebra::SymmetricEigen::try_new(gram, f64::EPSILON, 1000).ok_or_else(|| {
        ArmError::Degenerate {
            what: "task jacobian eigen-decomposition",
            reason: format!("did not converge for a {m}x{n} matrix"),
        }
    })?;
    let sigma: Vec<f64> = eig
        .eigenvalues
        .iter()
        .map(|&mu| mu.max(0.0).sqrt())
        .collect();
    let s_max = sigma.iter().copied().fold(0.0, f64::max);
    let s_min = if m <= n {
        sigma.iter().copied().fold(f64::INFINITY, f64::min)
    } else {
        0.0
    };
    let lambda = lambda_for(s_min);
    let mut out = DMatrix::zeros(n, m);
    for (i, &sv) in sigma.iter().enumerate() {
        let f = factor(sv, s_max, lambda);
        if f != 0.0 {
            let u = eig.eigenvectors.column(i);
            out += (a.transpose() * u) * u.transpose() * (f / sv);
        }
    }
    Ok(out)
}

/// What one task got, for the caller's log.
#[derive(Debug, Clone, PartialEq)]
pub struct TaskReport {
    /// The task's name.
    pub name: String,
    /// The task's error as given (see [`Task::error`]).
    pub error: DVector<f64>,
    /// `‖error‖`.
    pub error_norm: f64,
    /// The task velocity achieved, `J ζ` (after scaling).
    pub achieved: DVector<f64>,
    /// Whether the task was in the hierarchy (always for equality tasks; set-based tasks only
    /// when activated).
    pub active: bool,
}

/// The result of [`TaskPriorityController::solve`].
#[derive(Debug, Clone, PartialEq)]
pub struct Solution {
    /// The controlled velocities (for the Girona 500 + ARM 5E `[u, v, w, r, q̇1..q̇4]`, see
    /// [`UvmsModel::controlled_columns`]), after velocity-limit scaling.
    pub zeta: DVector<f64>,
    /// One report per task, in the given order.
    pub tasks: Vec<TaskReport>,
    /// Indices (into the task list) of the set-based tasks that were activated.
    pub active_set_tasks: Vec<usize>,
    /// The uniform velocity-limit scale in `(0, 1]` (1 = unscaled).
    pub scale: f64,
    /// The velocity whose limit set the scale, when `scale < 1`.
    pub limiting: Option<usize>,
}

/// The task-priority controller: its configuration (step, velocity limits) and work buffers.
#[derive(Debug, Clone, PartialEq)]
pub struct TaskPriorityController {
    /// Control period `dt`, seconds (`> 0`): the look-ahead of the set-based tasks.
    pub dt_s: f64,
    /// Speed limit per velocity (`> 0`, may be infinite), e.g. [`UvmsModel::velocity_limits`].
    pub velocity_limits: DVector<f64>,
    active: Vec<Option<f64>>,
}

impl TaskPriorityController {
    /// A controller over `velocity_limits.len()` velocities with period `dt_s`.
    pub fn new(velocity_limits: DVector<f64>, dt_s: f64) -> Self {
        Self {
            dt_s,
            velocity_limits,
            active: Vec::new(),
        }
    }

    /// A controller for `model`'s controlled velocities and limits.
    pub fn for_model(model: &UvmsModel, dt_s: f64) -> Self {
        Self::new(model.velocity_limits(), dt_s)
    }

    /// Number of velocities.
    pub fn nv(&self) -> usize {
        self.velocity_limits.len()
    }

    /// Solves the hierarchy `tasks` (highest priority first) with Moe et al.'s set-based mode
    /// switching and uniform velocity-limit scaling (see the module docs).
    ///
    /// Errors: [`ArmError::InvalidTask`] for a Jacobian with the wrong column count, a
    /// reference of the wrong length, non-finite entries, a set-based task with more than one
    /// row or an empty/non-finite set; [`ArmError::InvalidParameter`] for `dt_s ≤ 0` or a
    /// non-positive limit; damping errors of [`damped_pseudo_inverse`].
    pub fn solve(&mut self, tasks: &[Task]) -> Result<Solution, ArmError> {
        if !self.dt_s.is_finite() || self.dt_s <= 0.0 {
            return Err(ArmError::InvalidParameter {
                name: "dt_s",
                value: self.dt_s,
                reason: "must be finite and > 0",
            });
        }
        if let Some(&l) = self
            .velocity_limits
            .iter()
            .find(|l| l.is_nan() || **l <= 0.0)
        {
            return Err(ArmError::InvalidParameter {
                name: "velocity limit",
                value: l,
                reason: "must be > 0 (infinite = no limit)",
            });
        }
        let nv = self.nv();
        for (index, t) in tasks.iter().enumerate() {
            let invalid = |reason: String| ArmError::InvalidTask {
                index,
                name: t.name.clone(),
                reason,
            };
            let m = t.jacobian.nrows();
            if t.jacobian.ncols() != nv {
                return Err(invalid(format!(
                    "jacobian has {} columns, the controller {nv} velocities",
                    t.jacobian.ncols()
                )));
            }
            if t.jacobian.iter().any(|x| !x.is_finite())
                || t.reference.iter().any(|x| !x.is_finite())
            {
                return Err(invalid("jacobian or reference is not finite".to_owned()));
            }
            match t.kind {
                TaskKind::Equality if t.reference.len() != m => {
                    return Err(invalid(format!(
                        "reference has {} entries for {m} jacobian rows",
                        t.reference.len()
                    )))
                }
                TaskKind::SetBased {
                    value,
                    lower,
                    upper,
                } => {
                    if m != 1 {
                        return Err(invalid(format!("a set-based task has one row, got {m}")));
                    }
                    if !(value.is_finite()
                        && lower.is_finite()
                        && upper.is_finite()
                        && lower <= upper)
                    {
                        return Err(invalid(format!("set [{lower}, {upper}] with value {value} must be finite and non-empty")));
                    }
                }
                TaskKind::Equality => {}
            }
        }

        self.active.clear();
        self.active.resize(tasks.len(), None);
        let n_set = tasks
            .iter()
            .filter(|t| matches!(t.kind, TaskKind::SetBased { .. }))
            .count();
        let dt = self.dt_s;
        let mut zeta = DVector::zeros(nv);
        let mut scale = 1.0;
        let mut limiting = None;
        for _pass in 0..=n_set {
            zeta = self.hierarchy(tasks)?;
            (scale, limiting) = scale_to_limits(&mut zeta, &self.velocity_limits);
            let mut activated = false;
            for (i, t) in tasks.iter().enumerate() {
                if let (
                    TaskKind::SetBased {
                        value,
                        lower,
                        upper,
                    },
                    None,
                ) = (t.kind, self.active[i])
                {
                    let rate = t.jacobian.row(0).dot(&zeta.transpose());
                    let next = value + rate * dt;
                    if next > upper || next < lower {
                        self.active[i] =
                            Some(rate.clamp((lower - value) / dt, (upper - value) / dt));
                        activated = true;
                    }
                }
            }
            if !activated {
                break;
            }
        }
        let reports = tasks
            .iter()
            .enumerate()
            .map(|(i, t)| TaskReport {
                name: t.name.clone(),
                error: t.error.clone(),
                error_norm: t.error.norm(),
                achieved: &t.jacobian * &zeta,
                active: matches!(t.kind, TaskKind::Equality) || self.active[i].is_some(),
            })
            .collect();
        Ok(Solution {
            zeta,
            tasks: reports,
            active_set_tasks: (0..tasks.len())
                .filter(|&i| self.active[i].is_some())
                .collect(),
            scale,
            limiting,
        })
    }

    /// The recursive scheme over the equality tasks and the active set-based tasks.
    fn hierarchy(&self, tasks: &[Task]) -> Result<DVector<f64>, ArmError> {
        let nv = self.nv();
        let mut zeta = DVector::zeros(nv);
        let mut null = DMatrix::identity(nv, nv);
        for (i, t) in tasks.iter().enumerate() {
            let reference = match (t.kind, self.active.get(i).copied().flatten()) {
                (TaskKind::Equality, _) => t.reference.clone(),
                (TaskKind::SetBased { .. }, Some(rate)) => DVector::from_element(1, rate),
                (TaskKind::SetBased { .. }, None) => continue,
            };
            let projected = &t.jacobian * &null;
            let scale = t.jacobian.iter().fold(0.0f64, |m, x| m.max(x.abs()));
            let pinv = pinv_with_scale(&projected, t.damping, scale)?;
            zeta += &pinv * (reference - &t.jacobian * &zeta);
            null = &null * (DMatrix::identity(nv, nv) - &pinv * &projected);
        }
        Ok(zeta)
    }
}

/// Scales `zeta` by `min(1, minᵢ limitᵢ/|ζᵢ|)`; returns the scale and the limiting index.
fn scale_to_limits(zeta: &mut DVector<f64>, limits: &DVector<f64>) -> (f64, Option<usize>) {
    let mut ratio: f64 = 1.0;
    let mut limiting = None;
    for (i, (z, l)) in zeta.iter().zip(limits.iter()).enumerate() {
        let r = z.abs() / l;
        if r > ratio {
            ratio = r;
            limiting = Some(i);
        }
    }
    if limiting.is_some() {
        *zeta /= ratio;
        (1.0 / ratio, limiting)
    } else {
        (1.0, None)
    }
}
