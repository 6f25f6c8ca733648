//! The arm's action on the vehicle: recursive Newton–Euler (Luh, Walker & Paul 1980;
//! Siciliano, Sciavicco, Villani & Oriolo, *Robotics*, 2009, §7.5; Featherstone, *Rigid Body
//! Dynamics Algorithms*, 2008, §5.3) over the DH chain of an arm mounted on a moving vehicle,
//! with each body's weight at its centre of mass and its buoyancy at its centre of buoyancy.
//!
//! Conventions: the world is NED (gravity along world +z), the vehicle pose is
//! `world_from_vehicle` (η of Fossen), its velocity `ν = [v; ω]` in body coordinates and its
//! acceleration `ν̇` the time derivative of those body components (Fossen's ν̇). Joint rates and
//! accelerations in the joint order of the [`crate::ArmModel`]. Hydrodynamic added mass and drag of
//! the links are not modelled.

use nalgebra::{Matrix3, Vector3, Vector6};
use seagrasp_geometry::Pose;

use crate::floating::UvmsModel;
use crate::model::check_finite;
use crate::{forward_kinematics, ArmData, ArmError, ArmInertia, DhVariable};

/// Standard gravity, m/s².
pub const STANDARD_GRAVITY_M_S2: f64 = 9.806_65;

/// Density of fresh water, kg/m³ (sea water is about 1025).
pub const FRESH_WATER_DENSITY_KG_M3: f64 = 1000.0;

/// Gravity and water density.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Environment {
    /// Gravitational acceleration along world +z (NED down), m/s², `≥ 0`.
    pub gravity_m_s2: f64,
    /// Water density, kg/m³, `≥ 0` (0 = in air).
    pub water_density_kg_m3: f64,
}

impl Default for Environment {
    /// Standard gravity in fresh water.
    fn default() -> Self {
        Self {
            gravity_m_s2: STANDARD_GRAVITY_M_S2,
            water_density_kg_m3: FRESH_WATER_DENSITY_KG_M3,
        }
    }
}

/// The motion of the vehicle carrying the arm: pose, body velocity and body acceleration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VehicleState {
    /// `world_from_vehicle` (NED world, body x forward, z down).
    pub pose: Pose,
    /// `ν = [u, v, w, p, q, r]`: linear (m/s) and angular (rad/s) velocity, body coordinates.
    pub velocity: Vector6<f64>,
    /// `ν̇`: time derivative of the body-frame components of `ν` (m/s², rad/s²).
    pub acceleration: Vector6<f64>,
}

impl VehicleState {
    /// A vehicle at rest at `pose`.
    pub fn at_rest(pose: Pose) -> Self {
        Self {
            pose,
            velocity: Vector6::zeros(),
            acceleration: Vector6::zeros(),
        }
    }
}

/// A force and a moment.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Wrench {
    /// Force, N.
    pub force_n: Vector3<f64>,
    /// Moment, N·m.
    pub torque_nm: Vector3<f64>,
}

/// What [`arm_reaction`] computes.
#[derive(Debug, Clone, PartialEq)]
pub struct ArmReaction {
    /// The wrench the arm exerts on the vehicle at the mount, in vehicle body coordinates and
    /// about the vehicle origin: minus the wrench the vehicle must apply to move the arm
    /// (Newton–Euler), gravity and buoyancy included.
    pub on_vehicle: Wrench,
    /// The same wrench in world (NED) coordinates, still about the vehicle origin.
    pub on_vehicle_world: Wrench,
    /// Joint torques (N·m, per unit joint angle: a geared row's torque is multiplied by its
    /// scale) the joints must exert, the backward pass of the RNEA.
    pub joint_torques_nm: Vec<f64>,
}

fn cross(a: &Vector3<f64>, b: &Vector3<f64>) -> Vector3<f64> {
    a.cross(b)
}

/// Recursive Newton–Euler for an arm on a moving vehicle (Siciliano et al. 2009, Eqs.
/// (7.107)–(7.111), in world coordinates): returns the wrench the arm exerts on the vehicle and
/// the joint torques.
///
/// Forward pass, frame by frame (`z_{k−1}`, `o_{k−1}`: axis and origin of DH frame `k − 1`, `s`
/// the row's scale): `ω_k = ω_{k−1} + s q̇ z_{k−1}`,
/// `α_k = α_{k−1} + s q̈ z_{k−1} + ω_{k−1} × s q̇ z_{k−1}`,
/// `a_k = a_{k−1} + α_k × r + ω_k × (ω_k × r)` with `r = o_k − o_{k−1}`; frame 0 (the arm base)
/// moves with the vehicle: `ω_0 = Rω`, `α_0 = Rω̇`, `a_0 = R(v̇ + ω × v) + α_0 × r + ω_0 × (ω_0 × r)`
/// with `r` from the vehicle origin. Each body: `F = m a_c − m g ẑ + ρ V g ẑ` and
/// `N = I α + ω × I ω` (world-resolved inertia `R I Rᵀ`), the buoyancy's moment taken at the CoB.
/// Backward pass: the wrench on all bodies beyond each joint, about its origin; the joint
/// torque is `s z_{k−1} · n`. The mount wrench is the one on all bodies, moved to the vehicle
/// origin and negated.
///
/// Errors: wrong lengths or non-finite inputs, [`ArmError::InvalidModel`] for invalid
/// inertia, [`ArmError::InvalidParameter`] for a negative or non-finite environment.
pub fn arm_reaction(
    model: &UvmsModel,
    inertia: &ArmInertia,
    env: &Environment,
    vehicle: &VehicleState,
    q: &[f64],
    qdot: &[f64],
    qddot: &[f64],
) -> Result<ArmReaction, ArmError> {
    let arm = &model.arm;
    inertia.validate(arm)?;
    for (name, v) in [
        ("gravity_m_s2", env.gravity_m_s2),
        ("water_density_kg_m3", env.water_density_kg_m3),
    ] {
        if !v.is_finite() || v < 0.0 {
            return Err(ArmError::InvalidParameter {
                name: if name == "gravity_m_s2" {
                    "environment gravity_m_s2"
                } else {
                    "environment water_density_kg_m3"
                },
                value: v,
                reason: "must be finite and >= 0",
            });
        }
    }
    arm.check_q(qdot, "qdot")?;
    arm.check_q(qddot, "qddot")?;
    if let Some(k) = arm.rows.iter().position(|r| r.as_dh().is_none()) {
        return Err(ArmError::InvalidModel {
            field: format!("rows[{k}]"),
            value: "a URDF joint".to_owned(),
            reason: "the recursive Newton–Euler pass here is written for DH rows only".to_owned(),
        });
    }
    check_finite("vehicle.velocity", vehicle.velocity.as_slice())?;
    check_finite("vehicle.acceleration", vehicle.acceleration.as_slice())?;
    check_finite(
        "vehicle.pose.translation",
        vehicle.pose.translation.vector.as_slice(),
    )?;
    check_finite(
        "vehicle.pose.rotation",
        vehicle.pose.rotation.coords.as_slice(),
    )?;
    let mut data = ArmData::new(arm);
    forward_kinematics(arm, &mut data, q, 0.0)?;

    let r_wv = vehicle.pose.rotation;
    let p_v = vehicle.pose.translation.vector;
    let world_from_base = vehicle.pose * model.mount;
    let frames: Vec<Pose> = data.frames().iter().map(|f| world_from_base * f).collect();
    let n_frames = frames.len();

    let v_b: Vector3<f64> = vehicle.velocity.fixed_rows::<3>(0).into_owned();
    let w_b: Vector3<f64> = vehicle.velocity.fixed_rows::<3>(3).into_owned();
    let vd_b: Vector3<f64> = vehicle.acceleration.fixed_rows::<3>(0).into_owned();
    let wd_b: Vector3<f64> = vehicle.acceleration.fixed_rows::<3>(3).into_owned();

    // Forward pass.
    let mut omega = vec![Vector3::zeros(); n_frames];
    let mut alpha = vec![Vector3::zeros(); n_frames];
    let mut acc = vec![Vector3::zeros(); n_frames];
    {
        let w0 = r_wv * w_b;
        let a0 = r_wv * wd_b;
        let r = frames[0].translation.vector - p_v;
        omega[0] = w0;
        alpha[0] = a0;
        acc[0] = r_wv * (vd_b + cross(&w_b, &v_b)) + cross(&a0, &r) + cross(&w0, &cross(&w0, &r));
    }
    for (k, row) in arm.rows.iter().enumerate() {
        let prev = &frames[k];
        let z = prev.rotation * Vector3::z();
        let (rate, accel) = match row.variable() {
            DhVariable::Joint { index, scale } => (
                scale * qdot.get(index).copied().unwrap_or(0.0),
                scale * qddot.get(index).copied().unwrap_or(0.0),
            ),
            _ => (0.0, 0.0),
        };
        let w = omega[k] + z * rate;
        let a = alpha[k] + z * accel + cross(&omega[k], &(z * rate));
        let r = frames[k + 1].translation.vector - prev.translation.vector;
        acc[k + 1] = acc[k] + cross(&a, &r) + cross(&w, &cross(&w, &r));
        omega[k + 1] = w;
        alpha[k + 1] = a;
    }

    // Per-frame wrench (force, moment about the frame origin) the bodies on it require.
    let down = Vector3::z();
    let mut f_frame = vec![Vector3::zeros(); n_frames];
    let mut n_frame = vec![Vector3::zeros(); n_frames];
    for l in &inertia.links {
        let k = l.frame;
        let fr = &frames[k];
        let rc = fr.rotation * l.com_m;
        let rb = fr.rotation * l.cob_m;
        let (w, a) = (omega[k], alpha[k]);
        let a_c = acc[k] + cross(&a, &rc) + cross(&w, &cross(&w, &rc));
        let rot = fr.rotation.to_rotation_matrix();
        let i_w: Matrix3<f64> =
            rot.matrix() * Matrix3::from_diagonal(&l.inertia_kg_m2) * rot.matrix().transpose();
        let weight = down * (l.mass_kg * env.gravity_m_s2);
        let buoyancy = -down * (env.water_density_kg_m3 * l.displaced_volume_m3 * env.gravity_m_s2);
        let inertial = a_c * l.mass_kg;
        f_frame[k] += inertial - weight - buoyancy;
        n_frame[k] += i_w * a + cross(&w, &(i_w * w)) + cross(&rc, &(inertial - weight))
            - cross(&rb, &buoyancy);
    }

    // Backward pass: f, n = wrench on all bodies of frames >= k, about o_k.
    let mut f = Vector3::zeros();
    let mut n = Vector3::zeros();
    let mut joint_torques_nm = vec![0.0; arm.dof()];
    for k in (0..n_frames).rev() {
        if k + 1 < n_frames {
            // Now f, n: the wrench on the bodies of frames > k; move n to o_k.
            let r = frames[k + 1].translation.vector - frames[k].translation.vector;
            n += cross(&r, &f);
            // Row k (0-based) turns frames > k about z_k through o_k.
            if let Some(DhVariable::Joint { index, scale }) = arm.rows.get(k).map(|r| r.variable())
            {
                let z = frames[k].rotation * Vector3::z();
                if let Some(t) = joint_torques_nm.get_mut(index) {
                    *t = scale * z.dot(&n);
                }
            }
        }
        f += f_frame[k];
        n += n_frame[k];
    }
    // Vehicle on arm, about the vehicle origin; the arm on the vehicle is its negative.
    let r0 = frames[0].translation.vector - p_v;
    let force_world = -f;
    let torque_world = -(n + cross(&r0, &f));
    let inv = r_wv.inverse();
    Ok(ArmReaction {
        on_vehicle: Wrench {
            force_n: inv * force_world,
            torque_nm: inv * torque_world,
        },
        on_vehicle_world: Wrench {
            force_n: force_world,
            torque_nm: torque_world,
        },
        joint_torques_nm,
    })
}
