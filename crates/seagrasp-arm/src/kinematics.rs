//! Forward kinematics (Eqs. (14)–(16) of paper 1) and geometric frame Jacobians (Eq. (17)).

use nalgebra::{Matrix6xX, Point3, Vector3};
use seagrasp_geometry::Pose;

use crate::model::UrdfMotion;
use crate::model::{check_finite, dh_isometry};
use crate::{ArmError, ArmModel, DhVariable, Row};

/// Per-row constants derived from the model, cached so the hot path needs one `sin_cos` per
/// moving row and none for fixed rows.
#[derive(Debug, Clone, Copy)]
struct RowCache {
    /// The row these constants were computed from (re-checked on every FK call).
    row: Row,
    /// `(sin α/2, cos α/2)` of a DH row.
    half_alpha: (f64, f64),
    /// The full transform of a [`DhVariable::Fixed`] row (identity for moving rows).
    fixed: Pose,
}

impl RowCache {
    fn new(row: &Row) -> Self {
        let (half_alpha, fixed) = match row {
            Row::Dh(r) => {
                let half_alpha = (0.5 * r.alpha_rad).sin_cos();
                let fixed = match r.variable {
                    DhVariable::Fixed => dh_isometry(
                        r.d_m,
                        r.a_m,
                        (0.5 * r.theta_offset_rad).sin_cos(),
                        half_alpha,
                    ),
                    _ => Pose::identity(),
                };
                (half_alpha, fixed)
            }
            Row::Urdf(u) => ((0.0, 1.0), u.origin),
        };
        Self {
            row: *row,
            half_alpha,
            fixed,
        }
    }
}

/// The mutable workspace of an arm (Pinocchio's `Data`): frame poses, a Jacobian buffer and
/// per-row caches. Create it once with [`ArmData::new`] and reuse it; no computation allocates.
#[derive(Debug, Clone)]
pub struct ArmData {
    frames: Vec<Pose>,
    jacobian: Matrix6xX<f64>,
    q: Vec<f64>,
    gripper_rad: f64,
    cache: Vec<RowCache>,
    computed: bool,
}

impl ArmData {
    /// Allocates the workspace for `model`: `rows + 1` frames (all identity until
    /// [`forward_kinematics`] runs) and a 6×dof Jacobian buffer.
    pub fn new(model: &ArmModel) -> Self {
        Self {
            frames: vec![Pose::identity(); model.rows.len() + 1],
            jacobian: Matrix6xX::zeros(model.dof()),
            q: vec![0.0; model.dof()],
            gripper_rad: 0.0,
            cache: model.rows.iter().map(RowCache::new).collect(),
            computed: false,
        }
    }

    /// All frame poses `base_from_frame_k`, `k = 0..=rows` (`T_0^k` of Eq. (15) of paper 1), as
    /// of the last [`forward_kinematics`] call.
    pub fn frames(&self) -> &[Pose] {
        &self.frames
    }

    /// Pose `base_from_frame_k` (`T_0^k` of Eq. (15) of paper 1) after [`forward_kinematics`].
    pub fn frame(&self, k: usize) -> Result<&Pose, ArmError> {
        if !self.computed {
            return Err(ArmError::NotComputed);
        }
        self.frames.get(k).ok_or(ArmError::FrameOutOfRange {
            frame: k,
            max_frame: self.frames.len().saturating_sub(1),
        })
    }

    /// Maps a point given in frame `k` into the base frame: Eq. (16) of paper 1,
    /// `[σ_b; 1] = T_b^k [σ_k; 1]`.
    pub fn point_to_base(
        &self,
        k: usize,
        point_in_frame: &Point3<f64>,
    ) -> Result<Point3<f64>, ArmError> {
        Ok(self.frame(k)? * point_in_frame)
    }

    /// The Jacobian buffer as last written by [`ArmData::update_jacobian`] or
    /// [`crate::VelocityController::joint_velocities`] (6×dof, rows 0..3 linear, 3..6 angular).
    pub fn jacobian(&self) -> &Matrix6xX<f64> {
        &self.jacobian
    }

    /// Joint vector of the last [`forward_kinematics`] call.
    pub fn q(&self) -> &[f64] {
        &self.q
    }

    /// Gripper angle of the last [`forward_kinematics`] call, radians.
    pub fn gripper_rad(&self) -> f64 {
        self.gripper_rad
    }

    /// Computes the Jacobian of `frame` (see [`frame_jacobian`]) into this data's own buffer,
    /// readable through [`ArmData::jacobian`].
    pub fn update_jacobian(&mut self, model: &ArmModel, frame: usize) -> Result<(), ArmError> {
        if !self.computed {
            return Err(ArmError::NotComputed);
        }
        check_data(model, self)?;
        jacobian_into(model, &self.frames, frame, &mut self.jacobian)
    }
}

fn check_data(model: &ArmModel, data: &ArmData) -> Result<(), ArmError> {
    if data.frames.len() != model.rows.len() + 1 || data.q.len() != model.dof() {
        return Err(ArmError::DataMismatch {
            data_rows: data.frames.len().saturating_sub(1),
            data_dof: data.q.len(),
            model_rows: model.rows.len(),
            model_dof: model.dof(),
        });
    }
    Ok(())
}

/// Forward kinematics: for every row the transform `T_{i-1}^i` — Eq. (14) of paper 1 for a DH
/// row (`Rz(θ)·Tz(d)·Tx(a)·Rx(α)`), `origin · M(axis, x)` for a URDF joint ([`crate::UrdfRow`])
/// — chained as in Eq. (15) into `data.frames()[k] = T_0^k` for all `k = 0..=rows`.
///
/// θ of each row is `theta_offset_rad + scale·q[index]` for joint rows and
/// `theta_offset_rad + scale·gripper_rad` for gripper rows. `gripper_rad` is used as given (not
/// clamped to the gripper's range). Errors: [`ArmError::JointCount`] when `q.len() != dof`,
/// [`ArmError::NonFinite`] for NaN/infinite `q` or `gripper_rad`, [`ArmError::DataMismatch`] when
/// `data` was built for another model. Does not allocate.
pub fn forward_kinematics(
    model: &ArmModel,
    data: &mut ArmData,
    q: &[f64],
    gripper_rad: f64,
) -> Result<(), ArmError> {
    model.check_q(q, "q")?;
    check_finite("gripper_rad", &[gripper_rad])?;
    check_data(model, data)?;
    data.computed = false;
    let mut current = Pose::identity();
    data.frames[0] = current;
    for (r, (row, cache)) in model.rows.iter().zip(data.cache.iter_mut()).enumerate() {
        if cache.row != *row {
            *cache = RowCache::new(row);
        }
        let local = match (row, row.variable()) {
            (_, DhVariable::Fixed) => cache.fixed,
            (Row::Dh(dh), DhVariable::Joint { index, scale }) => {
                let Some(&qi) = q.get(index) else {
                    return Err(joint_out_of_range(r, index, q.len()));
                };
                let theta = dh.theta_offset_rad + scale * qi;
                dh_isometry(dh.d_m, dh.a_m, (0.5 * theta).sin_cos(), cache.half_alpha)
            }
            (Row::Dh(dh), DhVariable::Gripper { scale }) => {
                let theta = dh.theta_offset_rad + scale * gripper_rad;
                dh_isometry(dh.d_m, dh.a_m, (0.5 * theta).sin_cos(), cache.half_alpha)
            }
            (Row::Urdf(u), DhVariable::Joint { index, scale }) => {
                let Some(&qi) = q.get(index) else {
                    return Err(joint_out_of_range(r, index, q.len()));
                };
                cache.fixed * u.motion_at(u.offset + scale * qi)
            }
            (Row::Urdf(u), DhVariable::Gripper { scale }) => {
                cache.fixed * u.motion_at(u.offset + scale * gripper_rad)
            }
        };
        current *= local;
        data.frames[r + 1] = current;
    }
    data.q.copy_from_slice(q);
    data.gripper_rad = gripper_rad;
    data.computed = true;
    Ok(())
}

fn joint_out_of_range(row: usize, index: usize, dof: usize) -> ArmError {
    ArmError::InvalidModel {
        field: format!("rows[{row}].joint"),
        value: index.to_string(),
        reason: format!("joint index out of range: the arm has {dof} joints"),
    }
}

/// The z axis of a pose's rotation, read straight from the quaternion.
#[inline]
fn z_axis(pose: &Pose) -> Vector3<f64> {
    let q = pose.rotation.quaternion();
    let (w, x, y, z) = (q.w, q.i, q.j, q.k);
    Vector3::new(
        2.0 * (x * z + w * y),
        2.0 * (y * z - w * x),
        1.0 - 2.0 * (x * x + y * y),
    )
}

fn jacobian_into(
    model: &ArmModel,
    frames: &[Pose],
    frame: usize,
    out: &mut Matrix6xX<f64>,
) -> Result<(), ArmError> {
    model.check_frame(frame)?;
    if out.ncols() != model.dof() {
        return Err(ArmError::BufferSize {
            what: "jacobian columns",
            expected: model.dof(),
            got: out.ncols(),
        });
    }
    let (Some(target), true) = (frames.get(frame), frames.len() == model.rows.len() + 1) else {
        return Err(ArmError::BufferSize {
            what: "frames",
            expected: model.rows.len() + 1,
            got: frames.len(),
        });
    };
    let p_target = target.translation.vector;
    out.fill(0.0);
    // Row r (1-based) moves frame r and everything after it, so a joint driving row r moves
    // frame `frame` only when r ≤ frame. A DH row turns about the z axis of frame r − 1 through
    // its origin; a URDF joint turns about (or slides along) its axis, fixed in frame r, through
    // frame r's origin.
    for (k, row) in model.rows.iter().enumerate().take(frame) {
        let DhVariable::Joint { index, scale } = row.variable() else {
            continue;
        };
        if index >= out.ncols() {
            return Err(ArmError::BufferSize {
                what: "jacobian columns (joint index of a row)",
                expected: index + 1,
                got: out.ncols(),
            });
        }
        let (lin, ang) = match row {
            Row::Dh(_) => {
                let prev = &frames[k];
                let z = z_axis(prev);
                (z.cross(&(p_target - prev.translation.vector)), z)
            }
            Row::Urdf(u) => {
                let child = &frames[k + 1];
                let axis = child.rotation * u.axis;
                match u.motion {
                    UrdfMotion::Revolute => {
                        (axis.cross(&(p_target - child.translation.vector)), axis)
                    }
                    UrdfMotion::Prismatic => (axis, Vector3::zeros()),
                    UrdfMotion::Fixed => continue,
                }
            }
        };
        let mut col = out.column_mut(index);
        col[0] += scale * lin.x;
        col[1] += scale * lin.y;
        col[2] += scale * lin.z;
        col[3] += scale * ang.x;
        col[4] += scale * ang.y;
        col[5] += scale * ang.z;
    }
    Ok(())
}

/// The 6×dof geometric Jacobian of frame `frame`'s origin in the base frame (`J_χ` of Eq. (17)
/// of paper 1, `σ̇ = J q̇`): rows 0..3 linear velocity (m/s per rad/s), rows 3..6 angular
/// velocity.
///
/// A DH row `r` driven by joint `j` with scale `s` rotates about the z axis `z` of frame `r − 1`
/// through its origin `p_{r−1}`, so column `j` gains `s·[z × (p_frame − p_{r−1}); z]` when
/// `r ≤ frame` and nothing otherwise. A URDF row turns about its axis `a` (in world
/// coordinates) through frame `r`'s origin, `s·[a × (p_frame − p_r); a]`, or slides along it,
/// `s·[a; 0]`; a `mimic` row adds to the column of the joint it mimics. Gripper rows contribute nothing (the gripper is not a
/// joint of the Jacobian). Requires [`forward_kinematics`] on `data` first; `out` must have
/// `dof` columns. Does not allocate.
pub fn frame_jacobian(
    model: &ArmModel,
    data: &ArmData,
    frame: usize,
    out: &mut Matrix6xX<f64>,
) -> Result<(), ArmError> {
    if !data.computed {
        return Err(ArmError::NotComputed);
    }
    check_data(model, data)?;
    jacobian_into(model, &data.frames, frame, out)
}

impl ArmModel {
    /// Convenience (allocating) forward kinematics: the pose `T_0^frame` (Eq. (15) of paper 1)
    /// at joint vector `q` and gripper angle `gripper_rad`.
    pub fn fk(&self, q: &[f64], gripper_rad: f64, frame: usize) -> Result<Pose, ArmError> {
        self.check_frame(frame)?;
        let mut data = ArmData::new(self);
        forward_kinematics(self, &mut data, q, gripper_rad)?;
        Ok(*data.frame(frame)?)
    }

    /// Convenience (allocating) Jacobian of `frame` at `q` (see [`frame_jacobian`]).
    pub fn jacobian(
        &self,
        q: &[f64],
        gripper_rad: f64,
        frame: usize,
    ) -> Result<Matrix6xX<f64>, ArmError> {
        self.check_frame(frame)?;
        let mut data = ArmData::new(self);
        forward_kinematics(self, &mut data, q, gripper_rad)?;
        data.update_jacobian(self, frame)?;
        Ok(data.jacobian)
    }
}
