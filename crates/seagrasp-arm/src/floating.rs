//! An arm on a vehicle (an underwater vehicle–manipulator system, UVMS): Pinocchio's *root
//! joint*, either fixed (the arm base bolted to the world through the vehicle) or floating (the
//! vehicle's six degrees of freedom ahead of the arm's joints).
//!
//! Conventions (Antonelli, *Underwater Robots*, 3rd ed., Springer 2014, §2 and §6; Fossen
//! 2011):
//! * the world is NED; the vehicle pose is `η = world_from_vehicle` ([`Pose`]), body x forward,
//!   z down; the arm base is at `mount = vehicle_from_arm_base`;
//! * the generalised velocity is `ζ = [ν; q̇]` with `ν = [u, v, w, p, q, r]` the vehicle's
//!   linear (m/s) and angular (rad/s) velocity **in body coordinates**, then the joint rates
//!   (rad/s, the arm's joint order) — `6 + n` columns for a floating root, `n` for a fixed one;
//! * a frame Jacobian maps `ζ` to `[ṗ; ω]`, the world-coordinate linear velocity of the frame's
//!   origin (rows 0..3) and its world-coordinate angular velocity (rows 3..6):
//!   `J = [[R, −[p − p_v]× R, R_b J_p]; [0, R, R_b J_o]]` (Antonelli 2014, Eq. (6.7) with both
//!   rows resolved in the world), `R` the vehicle's rotation, `R_b` the arm base's, `J_p`,
//!   `J_o` the arm's own Jacobian ([`crate::frame_jacobian`]).
//!
//! Not every vehicle DoF is actuated: the Girona 500 controls surge, sway, heave and yaw
//! (`u, v, w, r`; roll and pitch are passively stable), so its *controlled* velocity is the
//! 8-vector `[u, v, w, r, q̇1, q̇2, q̇3, q̇4]`. The yaw column is the **body** z angular velocity
//! `r` (equal to the world yaw rate `ψ̇` only at zero roll and pitch), consistently everywhere.

use nalgebra::{DMatrix, DVector, Matrix6xX, Translation3, UnitQuaternion, Vector3};
use seagrasp_geometry::Pose;

use crate::model::check_finite;
use crate::{forward_kinematics, ArmData, ArmError, ArmModel};

/// How the arm base is attached to the world (Pinocchio's root joint).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RootJoint {
    /// The vehicle does not move: the vehicle pose given to [`UvmsData::update`] is a constant
    /// placement and Jacobians have the `n` joint columns only.
    Fixed,
    /// The vehicle is a free-floating body: Jacobians have `6 + n` columns, `[ν; q̇]`.
    Floating,
}

/// The immutable model of a vehicle carrying an arm.
#[derive(Debug, Clone, PartialEq)]
pub struct UvmsModel {
    /// The arm.
    pub arm: ArmModel,
    /// `vehicle_from_arm_base`: the arm base (DH frame 0) in vehicle body coordinates.
    pub mount: Pose,
    /// Fixed or floating vehicle.
    pub root: RootJoint,
    /// Which body velocities `[u, v, w, p, q, r]` the vehicle controls (floating root only).
    pub controlled_vehicle_dofs: [bool; 6],
    /// Speed limits of `[u, v, w, p, q, r]`, m/s and rad/s, `> 0` (may be infinite).
    pub vehicle_max_velocity: [f64; 6],
}

impl UvmsModel {
    /// Body velocity indices of surge, sway, heave and yaw rate: the Girona 500's actuated DoFs.
    pub const SURGE_SWAY_HEAVE_YAW: [bool; 6] = [true, true, true, false, false, true];

    /// `arm` on a floating vehicle at `mount`, every vehicle DoF controlled, no speed limits.
    pub fn floating(arm: ArmModel, mount: Pose) -> Self {
        Self {
            arm,
            mount,
            root: RootJoint::Floating,
            controlled_vehicle_dofs: [true; 6],
            vehicle_max_velocity: [f64::INFINITY; 6],
        }
    }

    /// The Girona 500 with the ECA ARM 5E ([`ArmModel::eca_arm5e`]), mounted as in UWSim's
    /// `uwsim/data/scenes/g500ARM5.urdf` (repo `uji-ros-pkg/underwater_simulation`): joint
    /// `baselink_to_part0`, `xyz (0, 0, 0.95)`, `rpy (3.14, 0, 3.14)` — 0.95 m below the
    /// vehicle origin (body z is down), turned by π about x and z (the URDF's 3.14 taken as π),
    /// i.e. `part0` = `Ry(π)`: its z points up into the vehicle and its x aft, so the slew's
    /// axis (−z of `part0`) points down.
    ///
    /// Controlled: surge, sway, heave, yaw + the 4 joints (8 DoFs). Vehicle speed limits are a
    /// **seagrasp assumption** (no source): 0.3 m/s linear and 0.3 rad/s angular.
    pub fn girona500_arm5e() -> Self {
        let mount = Pose::from_parts(
            Translation3::new(0.0, 0.0, 0.95),
            UnitQuaternion::from_euler_angles(std::f64::consts::PI, 0.0, std::f64::consts::PI),
        );
        Self {
            controlled_vehicle_dofs: Self::SURGE_SWAY_HEAVE_YAW,
            vehicle_max_velocity: [0.3; 6],
            ..Self::floating(ArmModel::eca_arm5e(), mount)
        }
    }

    /// Number of columns of a full Jacobian: `6 + n` (floating) or `n` (fixed).
    pub fn nv_full(&self) -> usize {
        match self.root {
            RootJoint::Floating => 6 + self.arm.dof(),
            RootJoint::Fixed => self.arm.dof(),
        }
    }

    /// The full-Jacobian column of each controlled velocity, in order: the controlled vehicle
    /// DoFs (floating root only), then every joint. For the Girona 500: `[0, 1, 2, 5, 6, 7, 8, 9]`.
    pub fn controlled_columns(&self) -> Vec<usize> {
        let (vehicle, offset) = match self.root {
            RootJoint::Floating => (
                (0..6)
                    .filter(|&i| self.controlled_vehicle_dofs[i])
                    .collect(),
                6,
            ),
            RootJoint::Fixed => (Vec::new(), 0),
        };
        let mut cols: Vec<usize> = vehicle;
        cols.extend((0..self.arm.dof()).map(|j| offset + j));
        cols
    }

    /// Number of controlled velocities (8 for the Girona 500 + ARM 5E).
    pub fn nv(&self) -> usize {
        self.controlled_columns().len()
    }

    /// Speed limit of each controlled velocity (order of [`UvmsModel::controlled_columns`]).
    pub fn velocity_limits(&self) -> DVector<f64> {
        let n_vehicle = self.nv_full() - self.arm.dof();
        DVector::from_iterator(
            self.nv(),
            self.controlled_columns().into_iter().map(|c| {
                if c < n_vehicle {
                    self.vehicle_max_velocity[c]
                } else {
                    self.arm.joints[c - n_vehicle].max_velocity_rad_s
                }
            }),
        )
    }

    /// Checks the arm ([`ArmModel::validate`]), the mount (finite) and the vehicle speed limits
    /// (`> 0`, not NaN).
    pub fn validate(&self) -> Result<(), ArmError> {
        self.arm.validate()?;
        check_finite(
            "mount.translation",
            self.mount.translation.vector.as_slice(),
        )?;
        check_finite("mount.rotation", self.mount.rotation.coords.as_slice())?;
        for (i, &v) in self.vehicle_max_velocity.iter().enumerate() {
            if v.is_nan() || v <= 0.0 {
                return Err(ArmError::InvalidModel {
                    field: format!("vehicle_max_velocity[{i}]"),
                    value: v.to_string(),
                    reason: "must be > 0 (infinite = no limit)".to_owned(),
                });
            }
        }
        Ok(())
    }
}

/// The mutable workspace of a [`UvmsModel`]: the arm's [`ArmData`], the vehicle pose and every
/// DH frame's world pose.
#[derive(Debug, Clone)]
pub struct UvmsData {
    arm: ArmData,
    vehicle: Pose,
    frames: Vec<Pose>,
    arm_jacobian: Matrix6xX<f64>,
    computed: bool,
}

impl UvmsData {
    /// Allocates the workspace for `model`.
    pub fn new(model: &UvmsModel) -> Self {
        Self {
            arm: ArmData::new(&model.arm),
            vehicle: Pose::identity(),
            frames: vec![Pose::identity(); model.arm.rows.len() + 1],
            arm_jacobian: Matrix6xX::zeros(model.arm.dof()),
            computed: false,
        }
    }

    /// Forward kinematics of the whole system: `world_from_frame_k = η · mount · T_0^k`
    /// (Eq. (15) of paper 1 behind the vehicle pose `η = world_from_vehicle`), for every DH
    /// frame `k`. Errors: joint count, non-finite `q` or pose, data of another model.
    pub fn update(
        &mut self,
        model: &UvmsModel,
        world_from_vehicle: &Pose,
        q: &[f64],
    ) -> Result<(), ArmError> {
        check_finite(
            "world_from_vehicle.translation",
            world_from_vehicle.translation.vector.as_slice(),
        )?;
        check_finite(
            "world_from_vehicle.rotation",
            world_from_vehicle.rotation.coords.as_slice(),
        )?;
        if self.frames.len() != model.arm.rows.len() + 1 {
            return Err(ArmError::DataMismatch {
                data_rows: self.frames.len().saturating_sub(1),
                data_dof: self.arm.q().len(),
                model_rows: model.arm.rows.len(),
                model_dof: model.arm.dof(),
            });
        }
        self.computed = false;
        forward_kinematics(&model.arm, &mut self.arm, q, 0.0)?;
        self.vehicle = *world_from_vehicle;
        let world_from_base = world_from_vehicle * model.mount;
        for (w, f) in self.frames.iter_mut().zip(self.arm.frames()) {
            *w = world_from_base * f;
        }
        self.computed = true;
        Ok(())
    }

    /// `world_from_frame_k` after [`UvmsData::update`].
    pub fn frame(&self, k: usize) -> Result<&Pose, ArmError> {
        if !self.computed {
            return Err(ArmError::NotComputed);
        }
        self.frames.get(k).ok_or(ArmError::FrameOutOfRange {
            frame: k,
            max_frame: self.frames.len().saturating_sub(1),
        })
    }

    /// Every DH frame's world pose, `k = 0..=rows` (identity before [`UvmsData::update`]).
    pub fn frames(&self) -> &[Pose] {
        &self.frames
    }

    /// The vehicle pose of the last [`UvmsData::update`].
    pub fn vehicle_pose(&self) -> &Pose {
        &self.vehicle
    }

    /// The arm's own data (frames in the arm base).
    pub fn arm_data(&self) -> &ArmData {
        &self.arm
    }

    /// Joint vector of the last [`UvmsData::update`].
    pub fn q(&self) -> &[f64] {
        self.arm.q()
    }

    /// The full Jacobian of DH frame `frame` (see the module docs): `6 × nv_full`, columns
    /// `[u, v, w, p, q, r, q̇…]` for a floating root (`[q̇…]` for a fixed one), rows the world
    /// linear velocity of the frame origin, then the world angular velocity. `out` is resized.
    pub fn frame_jacobian(
        &mut self,
        model: &UvmsModel,
        frame: usize,
        out: &mut DMatrix<f64>,
    ) -> Result<(), ArmError> {
        if !self.computed {
            return Err(ArmError::NotComputed);
        }
        model.arm.check_frame(frame)?;
        let n = model.arm.dof();
        if self.arm_jacobian.ncols() != n {
            self.arm_jacobian = Matrix6xX::zeros(n);
        }
        crate::frame_jacobian(&model.arm, &self.arm, frame, &mut self.arm_jacobian)?;
        let nv = model.nv_full();
        *out = DMatrix::zeros(6, nv);
        let r = self.vehicle.rotation;
        let offset = nv - n;
        if model.root == RootJoint::Floating {
            let p = self.frames[frame].translation.vector - self.vehicle.translation.vector;
            for i in 0..3 {
                let e = r * Vector3::ith(i, 1.0);
                out.fixed_view_mut::<3, 1>(0, i).copy_from(&e);
                out.fixed_view_mut::<3, 1>(0, 3 + i).copy_from(&e.cross(&p));
                out.fixed_view_mut::<3, 1>(3, 3 + i).copy_from(&e);
            }
        }
        let r_base = r * model.mount.rotation;
        for j in 0..n {
            let col = self.arm_jacobian.column(j);
            let lin = r_base * Vector3::new(col[0], col[1], col[2]);
            let ang = r_base * Vector3::new(col[3], col[4], col[5]);
            out.fixed_view_mut::<3, 1>(0, offset + j).copy_from(&lin);
            out.fixed_view_mut::<3, 1>(3, offset + j).copy_from(&ang);
        }
        Ok(())
    }

    /// The Jacobian of `frame` restricted to the controlled velocities
    /// ([`UvmsModel::controlled_columns`]): `6 × nv`, for the Girona 500 + ARM 5E the 6 × 8
    /// matrix over `[u, v, w, r, q̇1..q̇4]`. `out` is resized.
    pub fn controlled_jacobian(
        &mut self,
        model: &UvmsModel,
        frame: usize,
        out: &mut DMatrix<f64>,
    ) -> Result<(), ArmError> {
        let mut full = DMatrix::zeros(6, model.nv_full());
        self.frame_jacobian(model, frame, &mut full)?;
        *out = full.select_columns(model.controlled_columns().iter());
        Ok(())
    }
}
