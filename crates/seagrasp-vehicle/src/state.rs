//! The vehicle's state, its kinematics η̇ = J(η)ν and the RK4 integration of the model.

use nalgebra::{Quaternion, Translation3, UnitQuaternion, Vector3, Vector6};
use seagrasp_geometry::Pose;

use crate::{VehicleError, VehicleModel};

/// Position, attitude and body velocity of a vehicle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VehicleState {
    /// Position of the body origin in NED (x north, y east, z down), m.
    pub position_ned_m: Vector3<f64>,
    /// Attitude: the rotation world (NED) from body.
    pub attitude: UnitQuaternion<f64>,
    /// Body velocity ν = `[u v w p q r]` (m/s, rad/s), body frame.
    pub velocity_body: Vector6<f64>,
}

impl Default for VehicleState {
    fn default() -> Self {
        Self::at_rest(Vector3::zeros(), UnitQuaternion::identity())
    }
}

impl VehicleState {
    /// At rest at `position_ned_m` with attitude `attitude` (world from body).
    pub fn at_rest(position_ned_m: Vector3<f64>, attitude: UnitQuaternion<f64>) -> Self {
        Self {
            position_ned_m,
            attitude,
            velocity_body: Vector6::zeros(),
        }
    }

    /// The pose world (NED) from body.
    pub fn pose(&self) -> Pose {
        Pose::from_parts(Translation3::from(self.position_ned_m), self.attitude)
    }

    /// Roll φ, pitch θ, yaw ψ (zyx convention, R = Rz(ψ)Ry(θ)Rx(φ); Fossen 2011 Eq. 2.18), rad.
    pub fn rpy(&self) -> [f64; 3] {
        let (r, p, y) = self.attitude.euler_angles();
        [r, p, y]
    }

    /// Whether every number of the state is finite.
    pub fn is_finite(&self) -> bool {
        self.position_ned_m.iter().all(|v| v.is_finite())
            && self.attitude.coords.iter().all(|v| v.is_finite())
            && self.velocity_body.iter().all(|v| v.is_finite())
    }

    /// Checks that every number of the state is finite.
    ///
    /// # Errors
    /// [`VehicleError::NonFinite`] naming the first bad entry.
    pub fn check_finite(&self) -> Result<(), VehicleError> {
        crate::error::check_finite("position_ned_m", self.position_ned_m.as_slice())?;
        crate::error::check_finite("attitude", self.attitude.coords.as_slice())?;
        crate::error::check_finite("velocity_body", self.velocity_body.as_slice())
    }
}

/// The time derivative of a [`VehicleState`]: η̇ (position rate and quaternion rate) and ν̇.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StateDerivative {
    /// ṗ = R(q)·[u v w]ᵀ, NED, m/s.
    pub position_rate: Vector3<f64>,
    /// q̇ = ½ q ⊗ (0, ω), the quaternion's rate (not unit).
    pub attitude_rate: Quaternion<f64>,
    /// ν̇ from [`VehicleModel::acceleration`].
    pub acceleration: Vector6<f64>,
}

/// The kinematics η̇ = J(η)ν with a unit quaternion for the attitude (Fossen 2011 §2.2.2,
/// Eqs. 2.83–2.86): `ṗ = R(q)·v`, `q̇ = ½ q ⊗ (0, ω)`. Returns `(ṗ, q̇)`.
pub fn kinematics(state: &VehicleState) -> (Vector3<f64>, Quaternion<f64>) {
    let nu = &state.velocity_body;
    let v = Vector3::new(nu[0], nu[1], nu[2]);
    let omega = Quaternion::new(0.0, nu[3], nu[4], nu[5]);
    let p_dot = state.attitude.transform_vector(&v);
    let q_dot = state.attitude.quaternion() * omega * 0.5;
    (p_dot, q_dot)
}

impl VehicleModel {
    /// The state derivative (kinematics and [`VehicleModel::acceleration`]).
    pub fn derivative(
        &self,
        state: &VehicleState,
        tau_body: &Vector6<f64>,
        current_ned: &Vector3<f64>,
    ) -> StateDerivative {
        let (position_rate, attitude_rate) = kinematics(state);
        StateDerivative {
            position_rate,
            attitude_rate,
            acceleration: self.acceleration(state, tau_body, current_ned),
        }
    }

    /// One classical fourth-order Runge–Kutta step of `dt_s` seconds with the body wrench
    /// `tau_body` and the current `current_ned` constant over the step. The quaternion is
    /// integrated as four numbers and renormalised at each stage and at the end.
    pub fn rk4_step(
        &self,
        state: &VehicleState,
        tau_body: &Vector6<f64>,
        current_ned: &Vector3<f64>,
        dt_s: f64,
    ) -> VehicleState {
        let advance = |k: &StateDerivative, h: f64| VehicleState {
            position_ned_m: state.position_ned_m + k.position_rate * h,
            attitude: UnitQuaternion::new_normalize(
                state.attitude.quaternion() + k.attitude_rate * h,
            ),
            velocity_body: state.velocity_body + k.acceleration * h,
        };
        let k1 = self.derivative(state, tau_body, current_ned);
        let k2 = self.derivative(&advance(&k1, dt_s / 2.0), tau_body, current_ned);
        let k3 = self.derivative(&advance(&k2, dt_s / 2.0), tau_body, current_ned);
        let k4 = self.derivative(&advance(&k3, dt_s), tau_body, current_ned);
        let h6 = dt_s / 6.0;
        VehicleState {
            position_ned_m: state.position_ned_m
                + (k1.position_rate
                    + k2.position_rate * 2.0
                    + k3.position_rate * 2.0
                    + k4.position_rate)
                    * h6,
            attitude: UnitQuaternion::new_normalize(
                state.attitude.quaternion()
                    + (k1.attitude_rate
                        + k2.attitude_rate * 2.0
                        + k3.attitude_rate * 2.0
                        + k4.attitude_rate)
                        * h6,
            ),
            velocity_body: state.velocity_body
                + (k1.acceleration
                    + k2.acceleration * 2.0
                    + k3.acceleration * 2.0
                    + k4.acceleration)
                    * h6,
        }
    }
}
