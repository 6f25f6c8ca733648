//! The immutable description of an arm: its rows (DH rows, or URDF joints), joint limits,
//! gripper and named frames.

use std::collections::BTreeMap;
use std::f64::consts::{FRAC_PI_2, PI};

use nalgebra::{Matrix4, Quaternion, Translation3, Unit, UnitQuaternion, Vector3};
use seagrasp_geometry::Pose;

use crate::ArmError;

/// What drives the θ of one DH row (or the coordinate of one URDF joint row, [`UrdfRow`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum DhVariable {
    /// θ is the constant `theta_offset_rad`.
    Fixed,
    /// θ = `theta_offset_rad + scale · q[index]` (a revolute joint of the arm).
    Joint {
        /// Index of the joint in the joint vector `q` (0-based: q1 is index 0).
        index: usize,
        /// Gear factor from the joint angle to θ (1 for a direct drive).
        scale: f64,
    },
    /// θ = `theta_offset_rad + scale · gripper_rad` (the gripper opening; not a Jacobian joint).
    Gripper {
        /// Factor from the gripper angle to θ (0.5 for SeaArm-2's mid-finger frame 10).
        scale: f64,
    },
}

/// One row of a standard Denavit–Hartenberg table (Table II of paper 1), SI units.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DhRow {
    /// Offset along the previous z axis, metres.
    pub d_m: f64,
    /// Constant part of the rotation about the previous z axis, radians.
    pub theta_offset_rad: f64,
    /// Length along the new x axis, metres.
    pub a_m: f64,
    /// Twist about the new x axis, radians.
    pub alpha_rad: f64,
    /// What adds to `theta_offset_rad`.
    pub variable: DhVariable,
}

impl DhRow {
    /// A row whose θ is constant.
    pub fn fixed(d_m: f64, theta_rad: f64, a_m: f64, alpha_rad: f64) -> Self {
        Self {
            d_m,
            theta_offset_rad: theta_rad,
            a_m,
            alpha_rad,
            variable: DhVariable::Fixed,
        }
    }

    /// A row driven by joint `index` with scale 1.
    pub fn joint(d_m: f64, theta_offset_rad: f64, a_m: f64, alpha_rad: f64, index: usize) -> Self {
        Self {
            d_m,
            theta_offset_rad,
            a_m,
            alpha_rad,
            variable: DhVariable::Joint { index, scale: 1.0 },
        }
    }

    /// θ of this row for joint vector `q` and gripper angle `gripper_rad`, or `None` when the
    /// row's joint index is outside `q`.
    pub fn theta_rad(&self, q: &[f64], gripper_rad: f64) -> Option<f64> {
        match self.variable {
            DhVariable::Fixed => Some(self.theta_offset_rad),
            DhVariable::Joint { index, scale } => {
                q.get(index).map(|qi| self.theta_offset_rad + scale * qi)
            }
            DhVariable::Gripper { scale } => Some(self.theta_offset_rad + scale * gripper_rad),
        }
    }

    /// The transform `T_{i-1}^i` of Eq. (14) of paper 1 for this row at angle `theta_rad`,
    /// i.e. `Rz(θ)·Tz(d)·Tx(a)·Rx(α)`, built directly as an isometry from sines and cosines.
    pub fn transform(&self, theta_rad: f64) -> Pose {
        let (sa, ca) = (0.5 * self.alpha_rad).sin_cos();
        dh_isometry(self.d_m, self.a_m, (0.5 * theta_rad).sin_cos(), (sa, ca))
    }
}

/// The literal 4×4 matrix of Eq. (14) of paper 1 (standard DH), used as a reference for the
/// faster isometry construction.
pub fn dh_matrix(d_m: f64, theta_rad: f64, a_m: f64, alpha_rad: f64) -> Matrix4<f64> {
    let (st, ct) = theta_rad.sin_cos();
    let (sa, ca) = alpha_rad.sin_cos();
    Matrix4::new(
        ct,
        -st * ca,
        st * sa,
        a_m * ct,
        st,
        ct * ca,
        -ct * sa,
        a_m * st,
        0.0,
        sa,
        ca,
        d_m,
        0.0,
        0.0,
        0.0,
        1.0,
    )
}

/// Eq. (14) as an isometry from the half-angle sines and cosines of θ and α.
///
/// Rotation `Rz(θ)·Rx(α)` as a quaternion is `(cθ/2 + k sθ/2)(cα/2 + i sα/2)
/// = cθ/2·cα/2 + i cθ/2·sα/2 + j sθ/2·sα/2 + k sθ/2·cα/2`; the translation is
/// `Rz(θ)·(a, 0, d) = (a cθ, a sθ, d)` with `cθ = 1 − 2 s²θ/2`, `sθ = 2 sθ/2 cθ/2`.
#[inline]
pub(crate) fn dh_isometry(d_m: f64, a_m: f64, (sh, ch): (f64, f64), (sa, ca): (f64, f64)) -> Pose {
    let cos_t = 1.0 - 2.0 * sh * sh;
    let sin_t = 2.0 * sh * ch;
    let rotation =
        UnitQuaternion::new_unchecked(Quaternion::new(ch * ca, ch * sa, sh * sa, sh * ca));
    Pose::from_parts(Translation3::new(a_m * cos_t, a_m * sin_t, d_m), rotation)
}

/// How a URDF joint row moves its child frame ([`UrdfRow`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum UrdfMotion {
    /// A rotation about the axis (URDF `revolute` and `continuous`), radians.
    Revolute,
    /// A translation along the axis (URDF `prismatic`), metres.
    Prismatic,
    /// No motion (URDF `fixed`).
    Fixed,
}

/// One joint of a URDF chain as a row: `T_{parent}^{child} = origin · M(axis, x)` with
/// `x = offset + scale · q[index]` (or `· gripper`) and `M` a rotation about `axis` by `x`
/// ([`UrdfMotion::Revolute`]) or a translation along it by `x` ([`UrdfMotion::Prismatic`]),
/// the convention of the URDF specification (`<joint>`: `origin`, `axis`, `mimic`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UrdfRow {
    /// The joint's `origin`: the child frame at `x = 0` in the parent link's frame.
    pub origin: Pose,
    /// The joint's `axis` in the joint (child) frame, a unit vector.
    pub axis: Vector3<f64>,
    /// What the joint does.
    pub motion: UrdfMotion,
    /// Added to `scale · q[index]`: a `mimic` joint's offset (0 otherwise), radians or metres.
    pub offset: f64,
    /// What drives `x` (`DhVariable::Fixed` for a fixed joint). A `mimic` joint is driven by the
    /// joint it mimics, with its multiplier as the scale.
    pub variable: DhVariable,
    /// `true` for a `mimic` joint: it shares its joint index with the joint it mimics.
    pub mimic: bool,
}

impl UrdfRow {
    /// A fixed joint at `origin` (no motion).
    pub fn fixed(origin: Pose) -> Self {
        Self {
            origin,
            axis: Vector3::z(),
            motion: UrdfMotion::Fixed,
            offset: 0.0,
            variable: DhVariable::Fixed,
            mimic: false,
        }
    }

    /// `M(axis, x)` at joint coordinate `x`: rotation about the axis (radians) or translation
    /// along it (metres); the identity for a fixed joint.
    pub fn motion_at(&self, x: f64) -> Pose {
        match self.motion {
            UrdfMotion::Revolute => Pose::from_parts(
                Translation3::identity(),
                UnitQuaternion::from_axis_angle(&Unit::new_unchecked(self.axis), x),
            ),
            UrdfMotion::Prismatic => Pose::from_parts(
                Translation3::from(self.axis * x),
                UnitQuaternion::identity(),
            ),
            UrdfMotion::Fixed => Pose::identity(),
        }
    }
}

/// One row of an arm's chain: frame `k + 1` is frame `k` moved by row `k`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Row {
    /// A standard Denavit–Hartenberg row (Eq. (14) of paper 1).
    Dh(DhRow),
    /// A URDF joint (origin, axis, motion).
    Urdf(UrdfRow),
}

impl From<DhRow> for Row {
    fn from(r: DhRow) -> Self {
        Row::Dh(r)
    }
}

impl From<UrdfRow> for Row {
    fn from(r: UrdfRow) -> Self {
        Row::Urdf(r)
    }
}

impl Row {
    /// What drives the row.
    pub fn variable(&self) -> DhVariable {
        match self {
            Row::Dh(r) => r.variable,
            Row::Urdf(r) => r.variable,
        }
    }

    /// The DH row, if this is one.
    pub fn as_dh(&self) -> Option<&DhRow> {
        match self {
            Row::Dh(r) => Some(r),
            Row::Urdf(_) => None,
        }
    }

    /// The DH row, mutably, if this is one.
    pub fn as_dh_mut(&mut self) -> Option<&mut DhRow> {
        match self {
            Row::Dh(r) => Some(r),
            Row::Urdf(_) => None,
        }
    }

    /// The URDF joint, if this is one.
    pub fn as_urdf(&self) -> Option<&UrdfRow> {
        match self {
            Row::Urdf(r) => Some(r),
            Row::Dh(_) => None,
        }
    }

    /// The row's transform `T_k^{k+1}` for joint vector `q` and gripper angle `gripper_rad`
    /// (Eq. (14) of paper 1 for a DH row), or `None` when its joint index is outside `q`.
    pub fn transform_at(&self, q: &[f64], gripper_rad: f64) -> Option<Pose> {
        match self {
            Row::Dh(r) => r.theta_rad(q, gripper_rad).map(|t| r.transform(t)),
            Row::Urdf(r) => {
                let x = match r.variable {
                    DhVariable::Fixed => 0.0,
                    DhVariable::Joint { index, scale } => r.offset + scale * q.get(index)?,
                    DhVariable::Gripper { scale } => r.offset + scale * gripper_rad,
                };
                Some(r.origin * r.motion_at(x))
            }
        }
    }

    /// An upper bound of the distance between the origins of the row's two frames, whatever
    /// the joints do: `√(a² + d²)` for a DH row (exact), `|origin|` for a revolute or fixed URDF
    /// joint (exact), `|origin| + max(|lower|, |upper|)` for a prismatic one driven by a joint of
    /// `joints` (`f64::INFINITY` when the joint is unknown).
    pub fn length_bound_m(&self, joints: &[JointSpec]) -> f64 {
        match self {
            Row::Dh(r) => r.a_m.hypot(r.d_m),
            Row::Urdf(r) => {
                let o = r.origin.translation.vector.norm();
                match (r.motion, r.variable) {
                    (UrdfMotion::Prismatic, DhVariable::Joint { index, scale }) => {
                        joints.get(index).map_or(f64::INFINITY, |j| {
                            o + (scale * j.lower_rad).abs().max((scale * j.upper_rad).abs())
                                + r.offset.abs()
                        })
                    }
                    (UrdfMotion::Prismatic, _) => f64::INFINITY,
                    _ => o,
                }
            }
        }
    }
}

/// Limits of one joint of the arm: revolute (radians), or prismatic (a URDF arm's; then the
/// `_rad` fields hold metres and m/s).
#[derive(Debug, Clone, PartialEq)]
pub struct JointSpec {
    /// Joint name (e.g. `"q1"`).
    pub name: String,
    /// Lower position limit, radians (metres for a prismatic joint).
    pub lower_rad: f64,
    /// Upper position limit, radians (metres for a prismatic joint).
    pub upper_rad: f64,
    /// Largest allowed speed magnitude, rad/s (m/s for a prismatic joint).
    pub max_velocity_rad_s: f64,
}

/// The gripper (the fingers' opening angle), which moves frame 10 of SeaArm-2 but is not a joint
/// of the Jacobian.
#[derive(Debug, Clone, PartialEq)]
pub struct GripperSpec {
    /// Gripper angle when closed, radians.
    pub closed_rad: f64,
    /// Gripper angle when fully open, radians.
    pub open_rad: f64,
    /// Largest allowed opening/closing speed, rad/s.
    pub max_velocity_rad_s: f64,
}

/// The immutable description of a serial arm (Pinocchio's `Model`): its rows (a DH table, or
/// the joints of a URDF chain: [`ArmModel::from_urdf_str`]), joints, optional gripper and
/// named frames.
///
/// Frame 0 is the base; frame `k` is reached after applying rows `1..=k`, so the pose of frame
/// `k` in the base is `T_0^k` of Eq. (15) of paper 1. Mutable results live in
/// [`crate::ArmData`].
#[derive(Debug, Clone, PartialEq)]
pub struct ArmModel {
    /// Human-readable name of the arm.
    pub name: String,
    /// The rows, row `i` (1-based in the paper's DH table) at index `i − 1`.
    pub rows: Vec<Row>,
    /// The joints, in the order of the joint vector `q`.
    pub joints: Vec<JointSpec>,
    /// The gripper, if the arm has one. Rows driven by [`DhVariable::Gripper`] require it.
    pub gripper: Option<GripperSpec>,
    /// Named frames (e.g. `"camera" → 8`), indices in `0..=rows.len()`.
    pub named_frames: BTreeMap<String, usize>,
}

impl ArmModel {
    /// The SeaArm-2 manipulator: Table II of paper 1 converted to metres.
    ///
    /// Rows `(d, θ, a, α)`: 1 `(0.1454, q1, 0, 0)`; 2 `(0, π/2, 0.0501, 0)`;
    /// 3 `(0.080, −π/2, 0, π/2)`; 4 `(0, q2, 0.112, 0)`; 5 `(0, q3, 0.080, −π/2)`;
    /// 6 `(0, −π/2, 0.0501, −π/2)`; 7 `(0.143, −π/2 + q4, 0, −π/2)`; 8 `(0.025, −π/2, 0.060, π/2)`;
    /// 9 `(0, 0, 0, −π/2)`; 10 `(0.060, g/2, 0.040, −π/2)`.
    ///
    /// Row 10 of Table II prints `q2/2`; that is a known typo: frame 10 is the point midway
    /// between the gripper fingers and follows half the **gripper** angle `g`, so row 10 is
    /// `DhVariable::Gripper { scale: 0.5 }`. Frame 8 is the camera (`"camera"`), frame 10 the
    /// gripper centre (`"gripper"`).
    ///
    /// The paper gives no joint or gripper limits. The limits here are **seagrasp's assumptions**:
    /// q1 ∈ [−π, π], q2 ∈ [−1.9, 1.9], q3 ∈ [−2.4, 2.4], q4 ∈ [−π, π] rad; maximum speed 0.6 rad/s
    /// for q1–q3 and 1.0 rad/s for q4; gripper closed at 0 rad, open at 1.05 rad, 0.8 rad/s.
    pub fn seaarm2() -> Self {
        let joint = |name: &str, lim: f64, vel: f64| JointSpec {
            name: name.to_owned(),
            lower_rad: -lim,
            upper_rad: lim,
            max_velocity_rad_s: vel,
        };
        let rows = vec![
            DhRow::joint(0.1454, 0.0, 0.0, 0.0, 0),
            DhRow::fixed(0.0, FRAC_PI_2, 0.0501, 0.0),
            DhRow::fixed(0.080, -FRAC_PI_2, 0.0, FRAC_PI_2),
            DhRow::joint(0.0, 0.0, 0.112, 0.0, 1),
            DhRow::joint(0.0, 0.0, 0.080, -FRAC_PI_2, 2),
            DhRow::fixed(0.0, -FRAC_PI_2, 0.0501, -FRAC_PI_2),
            DhRow::joint(0.143, -FRAC_PI_2, 0.0, -FRAC_PI_2, 3),
            DhRow::fixed(0.025, -FRAC_PI_2, 0.060, FRAC_PI_2),
            DhRow::fixed(0.0, 0.0, 0.0, -FRAC_PI_2),
            DhRow {
                d_m: 0.060,
                theta_offset_rad: 0.0,
                a_m: 0.040,
                alpha_rad: -FRAC_PI_2,
                variable: DhVariable::Gripper { scale: 0.5 },
            },
        ]
        .into_iter()
        .map(Row::from)
        .collect();
        let named_frames = [("camera".to_owned(), 8), ("gripper".to_owned(), 10)]
            .into_iter()
            .collect();
        Self {
            name: "seaarm2".to_owned(),
            rows,
            joints: vec![
                joint("q1", PI, 0.6),
                joint("q2", 1.9, 0.6),
                joint("q3", 2.4, 0.6),
                joint("q4", PI, 1.0),
            ],
            gripper: Some(GripperSpec {
                closed_rad: 0.0,
                open_rad: 1.05,
                max_velocity_rad_s: 0.8,
            }),
            named_frames,
        }
    }

    /// The ECA/CSIP Light-Weight ARM 5E of the Girona 500 (paper 2, §3.3.2), as standard DH
    /// rows derived from UWSim's URDF, `uwsim/data/scenes/g500ARM5.urdf` in
    /// `uji-ros-pkg/underwater_simulation` (commit `c557cb9a`); the derivation is in
    /// `arms/eca_arm5e.toml`, and `tests/eca_arm5e.rs` checks that this table's FK equals the
    /// URDF chain's to 1e-12.
    ///
    /// Frame 0 is the URDF's `part0` (the arm base). Rows `(d, θ, a, α)`, q in the URDF's
    /// joint signs: 1 `(−0.130, −q1, 0.077, −π/2)` (slew, axis −z of `part0`, so scale −1);
    /// 2 `(0, 0.209 + q2, 0.44278, 0)` (shoulder); 3 `(0, 0.262 − π/2 + q3, 0.077, −π/2)`
    /// (elbow); 4 `(0.320, q4, 0, 0)` (wrist roll, `JawRotate`); 5 `(0.07, 0, 0, 0)` fixed: the
    /// point midway between the two jaw hinges, where the claw closes (`"gripper"`, `"claw"`),
    /// its z axis the approach direction. Named frames: `base` 0, `shoulder` 1, `elbow` 2,
    /// `wrist` 4, `gripper` and `claw` 5.
    ///
    /// The URDF declares every joint `continuous` (no limits); the limits here are **seagrasp's
    /// assumptions**: slew [−π/2, π/2], shoulder [−0.2, 1.6], elbow [0, 2.6], wrist roll
    /// [−π, π] rad, 0.5 rad/s each; claw (`JawOpening`) closed 0, open 1.0 rad, 0.5 rad/s.
    pub fn eca_arm5e() -> Self {
        let joint = |name: &str, lower_rad: f64, upper_rad: f64| JointSpec {
            name: name.to_owned(),
            lower_rad,
            upper_rad,
            max_velocity_rad_s: 0.5,
        };
        let rows = vec![
            DhRow {
                d_m: -0.130,
                theta_offset_rad: 0.0,
                a_m: 0.077,
                alpha_rad: -FRAC_PI_2,
                variable: DhVariable::Joint {
                    index: 0,
                    scale: -1.0,
                },
            },
            DhRow::joint(0.0, 0.209, 0.44278, 0.0, 1),
            DhRow::joint(0.0, 0.262 - FRAC_PI_2, 0.077, -FRAC_PI_2, 2),
            DhRow::joint(0.320, 0.0, 0.0, 0.0, 3),
            DhRow::fixed(0.07, 0.0, 0.0, 0.0),
        ]
        .into_iter()
        .map(Row::from)
        .collect();
        let named_frames = [
            ("base", 0),
            ("shoulder", 1),
            ("elbow", 2),
            ("wrist", 4),
            ("gripper", 5),
            ("claw", 5),
        ]
        .into_iter()
        .map(|(n, k)| (n.to_owned(), k))
        .collect();
        Self {
            name: "eca_arm5e".to_owned(),
            rows,
            joints: vec![
                joint("slew", -FRAC_PI_2, FRAC_PI_2),
                joint("shoulder", -0.2, 1.6),
                joint("elbow", 0.0, 2.6),
                joint("wrist_roll", -PI, PI),
            ],
            gripper: Some(GripperSpec {
                closed_rad: 0.0,
                open_rad: 1.0,
                max_velocity_rad_s: 0.5,
            }),
            named_frames,
        }
    }

    /// Number of joints (degrees of freedom of the Jacobian), `joints.len()`.
    pub fn dof(&self) -> usize {
        self.joints.len()
    }

    /// Largest frame index, `rows.len()`. Valid frame indices are `0..=max_frame()`.
    pub fn max_frame(&self) -> usize {
        self.rows.len()
    }

    /// Checks that the model is consistent: every number finite, `lower_rad < upper_rad`,
    /// speeds `> 0`, non-zero scales, unit URDF axes, joint indices `< dof`, each joint driven
    /// by exactly one row (and any number of URDF `mimic` rows),
    /// gripper rows only when a gripper is present, named frames within `0..=rows.len()` and
    /// not spelled as numbers, unique joint names.
    ///
    /// Errors are [`ArmError::InvalidModel`] whose `field` uses the TOML notation
    /// (`joints[1].lower_rad`, `rows[4].joint`, `frames.camera`, …).
    pub fn validate(&self) -> Result<(), ArmError> {
        fn invalid(field: String, value: impl std::fmt::Display, reason: String) -> ArmError {
            ArmError::InvalidModel {
                field,
                value: value.to_string(),
                reason,
            }
        }
        fn finite(field: impl Fn() -> String, v: f64) -> Result<(), ArmError> {
            if v.is_finite() {
                Ok(())
            } else {
                Err(invalid(field(), v, "must be a finite number".to_owned()))
            }
        }

        for (i, j) in self.joints.iter().enumerate() {
            finite(|| format!("joints[{i}].lower_rad"), j.lower_rad)?;
            finite(|| format!("joints[{i}].upper_rad"), j.upper_rad)?;
            finite(
                || format!("joints[{i}].max_velocity_rad_s"),
                j.max_velocity_rad_s,
            )?;
            if j.lower_rad >= j.upper_rad {
                return Err(invalid(
                    format!("joints[{i}].lower_rad"),
                    j.lower_rad,
                    format!("must be below upper_rad = {}", j.upper_rad),
                ));
            }
            if j.max_velocity_rad_s <= 0.0 {
                return Err(invalid(
                    format!("joints[{i}].max_velocity_rad_s"),
                    j.max_velocity_rad_s,
                    "must be positive".to_owned(),
                ));
            }
            if let Some(k) = self.joints[..i].iter().position(|o| o.name == j.name) {
                return Err(invalid(
                    format!("joints[{i}].name"),
                    format!("{:?}", j.name),
                    format!("duplicates the name of joints[{k}]"),
                ));
            }
        }

        let dof = self.dof();
        let mut driven_by: Vec<Option<usize>> = vec![None; dof];
        for (r, row) in self.rows.iter().enumerate() {
            let mimic = match row {
                Row::Dh(row) => {
                    finite(|| format!("rows[{r}].d_m"), row.d_m)?;
                    finite(
                        || format!("rows[{r}].theta_offset_rad"),
                        row.theta_offset_rad,
                    )?;
                    finite(|| format!("rows[{r}].a_m"), row.a_m)?;
                    finite(|| format!("rows[{r}].alpha_rad"), row.alpha_rad)?;
                    false
                }
                Row::Urdf(u) => {
                    let t = u.origin.translation.vector;
                    let q = u.origin.rotation.quaternion().coords;
                    for (i, v) in t.iter().chain(q.iter()).enumerate() {
                        finite(|| format!("rows[{r}].origin[{i}]"), *v)?;
                    }
                    finite(|| format!("rows[{r}].offset"), u.offset)?;
                    let n = u.axis.norm();
                    if !(n.is_finite() && (n - 1.0).abs() < 1e-9) {
                        return Err(invalid(
                            format!("rows[{r}].axis"),
                            format!("{:?}", u.axis.as_slice()),
                            "must be a unit vector".to_owned(),
                        ));
                    }
                    u.mimic
                }
            };
            match row.variable() {
                DhVariable::Fixed => {}
                DhVariable::Joint { index, scale } => {
                    finite(|| format!("rows[{r}].scale"), scale)?;
                    if scale == 0.0 {
                        return Err(invalid(
                            format!("rows[{r}].scale"),
                            scale,
                            "must be non-zero".to_owned(),
                        ));
                    }
                    match driven_by.get_mut(index) {
                        None => {
                            return Err(invalid(
                                format!("rows[{r}].joint"),
                                index,
                                format!(
                                    "joint index out of range: the arm has {dof} joints (0..{dof})"
                                ),
                            ))
                        }
                        Some(_) if mimic => {}
                        Some(Some(prev)) => {
                            return Err(invalid(
                                format!("rows[{r}].joint"),
                                index,
                                format!("joint {index} already drives rows[{prev}]; each joint drives exactly one row"),
                            ))
                        }
                        Some(slot) => *slot = Some(r),
                    }
                }
                DhVariable::Gripper { scale } => {
                    finite(|| format!("rows[{r}].scale"), scale)?;
                    if self.gripper.is_none() {
                        return Err(invalid(
                            format!("rows[{r}].gripper"),
                            true,
                            "row is driven by the gripper but the arm has no [gripper]".to_owned(),
                        ));
                    }
                }
            }
        }
        if let Some(j) = driven_by.iter().position(Option::is_none) {
            return Err(invalid(
                format!("joints[{j}]"),
                format!("{:?}", self.joints[j].name),
                "joint is not driven by any row".to_owned(),
            ));
        }

        if let Some(g) = &self.gripper {
            finite(|| "gripper.closed_rad".to_owned(), g.closed_rad)?;
            finite(|| "gripper.open_rad".to_owned(), g.open_rad)?;
            finite(
                || "gripper.max_velocity_rad_s".to_owned(),
                g.max_velocity_rad_s,
            )?;
            if g.max_velocity_rad_s <= 0.0 {
                return Err(invalid(
                    "gripper.max_velocity_rad_s".to_owned(),
                    g.max_velocity_rad_s,
                    "must be positive".to_owned(),
                ));
            }
        }

        let max_frame = self.max_frame();
        for (name, &k) in &self.named_frames {
            if k > max_frame {
                return Err(invalid(
                    format!("frames.{name}"),
                    k,
                    format!("frame index out of range: the arm has frames 0..={max_frame}"),
                ));
            }
            if name.trim().is_empty() || name.trim().parse::<usize>().is_ok() {
                return Err(invalid(
                    format!("frames.{name}"),
                    k,
                    "frame names must be non-empty and not numbers".to_owned(),
                ));
            }
        }
        Ok(())
    }

    /// Resolves a frame specification: a name from `named_frames` (`"camera"`) or a frame
    /// number (`"8"`), range-checked against `0..=rows.len()`.
    pub fn frame_index(&self, spec: &str) -> Result<usize, ArmError> {
        let s = spec.trim();
        let found = match s.parse::<usize>() {
            Ok(k) => Some(k),
            Err(_) => self.named_frames.get(s).copied(),
        };
        match found {
            Some(k) if k <= self.max_frame() => Ok(k),
            _ => Err(ArmError::UnknownFrame {
                spec: spec.to_owned(),
                max_frame: self.max_frame(),
                valid_names: self
                    .named_frames
                    .iter()
                    .map(|(n, k)| format!("{n} ({k})"))
                    .collect::<Vec<_>>()
                    .join(", "),
            }),
        }
    }

    /// Checks that `frame` is a valid frame index (`0..=rows.len()`).
    pub fn check_frame(&self, frame: usize) -> Result<(), ArmError> {
        if frame <= self.max_frame() {
            Ok(())
        } else {
            Err(ArmError::FrameOutOfRange {
                frame,
                max_frame: self.max_frame(),
            })
        }
    }

    /// Clamps each of the first `min(q.len(), dof)` entries of `q` into its joint's
    /// `[lower_rad, upper_rad]`. NaN entries stay NaN; never panics.
    pub fn clamp_to_limits(&self, q: &mut [f64]) {
        for (x, j) in q.iter_mut().zip(&self.joints) {
            if *x < j.lower_rad {
                *x = j.lower_rad;
            } else if *x > j.upper_rad {
                *x = j.upper_rad;
            }
        }
    }

    /// `true` when `q` has `dof` entries and each lies in its joint's `[lower_rad, upper_rad]`
    /// (NaN is never within limits).
    pub fn within_limits(&self, q: &[f64]) -> bool {
        q.len() == self.dof()
            && q.iter()
                .zip(&self.joints)
                .all(|(&x, j)| x >= j.lower_rad && x <= j.upper_rad)
    }

    /// Checks that `q` has `dof` finite entries.
    pub(crate) fn check_q(&self, q: &[f64], what: &'static str) -> Result<(), ArmError> {
        if q.len() != self.dof() {
            return Err(ArmError::JointCount {
                expected: self.dof(),
                got: q.len(),
            });
        }
        check_finite(what, q)
    }
}

/// Returns [`ArmError::NonFinite`] for the first NaN or infinite entry of `values`.
pub(crate) fn check_finite(what: &'static str, values: &[f64]) -> Result<(), ArmError> {
    match values.iter().position(|v| !v.is_finite()) {
        Some(index) => Err(ArmError::NonFinite {
            what,
            index,
            value: values[index],
        }),
        None => Ok(()),
    }
}
