//! The simulated vehicle: [`seagrasp_vehicle::VehicleModel`] integrated over time, with
//! first-order thruster lag and saturation, a water current and an external wrench (the arm's
//! reaction on the vehicle).
//!
//! Per physics sub-step of length h (`physics_dt_s` or less, so that the steps divide the
//! requested time evenly):
//!
//! 1. each thruster's force follows its command c through the first-order lag
//!    `ḟ = (c − f)/τ`, solved exactly: `f(t + h) = c + (f(t) − c)·e^{−h/τ}`; the force applied
//!    over the sub-step is the lag's exact mean, `c + (f(t) − c)·(τ/h)(1 − e^{−h/τ})`;
//! 2. the body wrench `B·f̄ + τ_ext` drives one classical RK4 step of Fossen's model
//!    ([`seagrasp_vehicle::VehicleModel::rk4_step`], which renormalises the quaternion).

use std::sync::Arc;

use nalgebra::{DVector, Vector3, Vector6};
use seagrasp_hal::HalError;
use seagrasp_vehicle::{VehicleModel, VehicleState};

use crate::SimError;

/// Settings of a [`SimVehicle`].
#[derive(Debug, Clone, PartialEq)]
pub struct SimVehicleConfig {
    /// Longest physics sub-step, s. Default 0.005 (200 Hz); at most 0.01 (≥ 100 Hz).
    pub physics_dt_s: f64,
    /// Water current in NED (x north, y east, z down), m/s; constant until
    /// [`SimVehicle::set_current`] changes it.
    pub current_ned_m_s: Vector3<f64>,
}

impl Default for SimVehicleConfig {
    fn default() -> Self {
        Self {
            physics_dt_s: 0.005,
            current_ned_m_s: Vector3::zeros(),
        }
    }
}

/// Largest allowed physics step (100 Hz).
pub const MAX_PHYSICS_DT_S: f64 = 0.01;

fn invalid(name: &str, value: impl std::fmt::Debug, reason: &str) -> SimError {
    SimError::InvalidParameter {
        name: name.to_owned(),
        value: format!("{value:?}"),
        reason: reason.to_owned(),
    }
}

fn check_current(current: &Vector3<f64>) -> Result<(), SimError> {
    if current.iter().all(|v| v.is_finite()) {
        Ok(())
    } else {
        Err(invalid(
            "current_ned_m_s",
            current.as_slice(),
            "every component must be finite",
        ))
    }
}

/// A vehicle moving under its thrusters, a current and external loads.
#[derive(Debug, Clone)]
pub struct SimVehicle {
    model: Arc<VehicleModel>,
    config: SimVehicleConfig,
    state: VehicleState,
    commands_n: Vec<f64>,
    thrusts_n: Vec<f64>,
    time_s: f64,
}

impl SimVehicle {
    /// A vehicle in `initial` state with its thrusters at rest (zero force, zero command).
    ///
    /// # Errors
    /// [`SimError::InvalidParameter`] when `physics_dt_s` is not in (0, 0.01] s, the current
    /// or the initial state has a non-finite entry.
    pub fn new(
        model: Arc<VehicleModel>,
        initial: VehicleState,
        config: SimVehicleConfig,
    ) -> Result<Self, SimError> {
        let dt = config.physics_dt_s;
        if !(dt.is_finite() && dt > 0.0 && dt <= MAX_PHYSICS_DT_S) {
            return Err(invalid(
                "physics_dt_s",
                dt,
                "must be in (0, 0.01] s (at least 100 Hz)",
            ));
        }
        check_current(&config.current_ned_m_s)?;
        initial
            .check_finite()
            .map_err(|e| invalid("initial state", initial, &e.to_string()))?;
        let n = model.thruster_count();
        Ok(Self {
            model,
            config,
            state: initial,
            commands_n: vec![0.0; n],
            thrusts_n: vec![0.0; n],
            time_s: 0.0,
        })
    }

    /// The model.
    pub fn model(&self) -> &Arc<VehicleModel> {
        &self.model
    }

    /// The settings.
    pub fn config(&self) -> &SimVehicleConfig {
        &self.config
    }

    /// The true state (ground truth).
    pub fn state(&self) -> &VehicleState {
        &self.state
    }

    /// Simulated time since creation, s.
    pub fn time_s(&self) -> f64 {
        self.time_s
    }

    /// The thrusters' actual forces (after the lag), N.
    pub fn thrusts_n(&self) -> &[f64] {
        &self.thrusts_n
    }

    /// The commanded forces (after saturation), N.
    pub fn thrust_commands_n(&self) -> &[f64] {
        &self.commands_n
    }

    /// Sets the current (NED, m/s).
    ///
    /// # Errors
    /// [`SimError::InvalidParameter`] for a non-finite component.
    pub fn set_current(&mut self, current_ned_m_s: Vector3<f64>) -> Result<(), SimError> {
        check_current(&current_ned_m_s)?;
        self.config.current_ned_m_s = current_ned_m_s;
        Ok(())
    }

    /// Commands every thruster's force, N, in the model's thruster order; each command is
    /// clamped to its thruster's limits.
    ///
    /// # Errors
    /// [`HalError::JointCount`] for the wrong number of values, [`HalError::NonFinite`] for a
    /// NaN or infinite one.
    pub fn set_thrust_commands(&mut self, thrust_n: &[f64]) -> Result<(), HalError> {
        seagrasp_hal::check_command("thrust", thrust_n, self.commands_n.len())?;
        for ((c, t), spec) in self
            .commands_n
            .iter_mut()
            .zip(thrust_n)
            .zip(self.model.thrusters())
        {
            *c = spec.saturate(*t);
        }
        Ok(())
    }

    /// Advances the vehicle by `dt_s` seconds with the body-frame wrench
    /// `external_wrench_body` (`[X Y Z K M N]`, N and N·m, constant over the call) added to the
    /// thrusters'. See the module documentation for the integration.
    ///
    /// # Errors
    /// [`SimError::InvalidParameter`] when `dt_s` is negative or not finite, the wrench is not
    /// finite, or the integration diverges (a wrench far beyond what the physics step
    /// resolves); the vehicle is then left as it was.
    pub fn step(&mut self, dt_s: f64, external_wrench_body: &Vector6<f64>) -> Result<(), SimError> {
        if !(dt_s.is_finite() && dt_s >= 0.0) {
            return Err(invalid("dt_s", dt_s, "must be finite and ≥ 0"));
        }
        if !external_wrench_body.iter().all(|v| v.is_finite()) {
            return Err(invalid(
                "external_wrench_body",
                external_wrench_body.as_slice(),
                "every component must be finite",
            ));
        }
        if dt_s == 0.0 {
            return Ok(());
        }
        let steps = (dt_s / self.config.physics_dt_s).ceil().max(1.0) as usize;
        let h = dt_s / steps as f64;
        let b = self.model.allocation_matrix();
        let taus: Vec<f64> = self
            .model
            .thrusters()
            .iter()
            .map(|t| t.time_constant_s)
            .collect();
        let mut state = self.state;
        let mut thrusts = self.thrusts_n.clone();
        let mut mean = DVector::zeros(thrusts.len());
        for _ in 0..steps {
            for (i, ((f, c), tau)) in thrusts
                .iter_mut()
                .zip(&self.commands_n)
                .zip(&taus)
                .enumerate()
            {
                let decay = (-h / tau).exp();
                mean[i] = c + (*f - c) * tau / h * (1.0 - decay);
                *f = c + (*f - c) * decay;
            }
            let wrench = b * &mean;
            let tau_body = Vector6::from_column_slice(wrench.as_slice()) + external_wrench_body;
            state = self
                .model
                .rk4_step(&state, &tau_body, &self.config.current_ned_m_s, h);
        }
        if !state.is_finite() {
            return Err(invalid(
                "external_wrench_body",
                external_wrench_body.as_slice(),
                &format!(
                    "the vehicle's integration diverged with physics_dt_s = {} s (state left unchanged); use a smaller physics_dt_s or a smaller wrench",
                    self.config.physics_dt_s
                ),
            ));
        }
        self.state = state;
        self.thrusts_n = thrusts;
        self.time_s += dt_s;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use nalgebra::UnitQuaternion;

    fn vehicle(config: SimVehicleConfig) -> SimVehicle {
        SimVehicle::new(
            Arc::new(VehicleModel::girona500()),
            VehicleState::default(),
            config,
        )
        .unwrap()
    }

    #[test]
    fn thrust_follows_the_exact_first_order_lag_and_saturates() {
        let mut v = vehicle(SimVehicleConfig::default());
        v.set_thrust_commands(&[100.0, -100.0, 500.0, -500.0, 0.0])
            .unwrap();
        assert_eq!(
            v.thrust_commands_n(),
            &[100.0, -100.0, 153.7875, -153.7875, 0.0]
        );
        v.step(0.3, &Vector6::zeros()).unwrap();
        let k = 1.0 - (-0.3f64 / 0.2).exp();
        for (f, c) in v.thrusts_n().iter().zip(v.thrust_commands_n()) {
            assert_relative_eq!(*f, c * k, epsilon = 1e-12);
        }
        v.step(10.0, &Vector6::zeros()).unwrap();
        for (f, c) in v.thrusts_n().iter().zip(v.thrust_commands_n()) {
            assert_relative_eq!(*f, *c, epsilon = 1e-9);
        }
    }

    #[test]
    fn bad_commands_and_steps_are_errors() {
        let mut v = vehicle(SimVehicleConfig::default());
        assert_eq!(
            v.set_thrust_commands(&[1.0, 2.0]),
            Err(HalError::JointCount {
                expected: 5,
                got: 2
            })
        );
        assert!(matches!(
            v.set_thrust_commands(&[0.0, 0.0, f64::NAN, 0.0, 0.0]),
            Err(HalError::NonFinite { index: 2, .. })
        ));
        assert!(v.step(-1.0, &Vector6::zeros()).is_err());
        assert!(v.step(f64::NAN, &Vector6::zeros()).is_err());
        assert!(v
            .step(1.0, &Vector6::new(0.0, f64::INFINITY, 0.0, 0.0, 0.0, 0.0))
            .is_err());
        assert!(v.set_current(Vector3::new(f64::NAN, 0.0, 0.0)).is_err());
        for dt in [0.0, 0.02, f64::NAN] {
            let c = SimVehicleConfig {
                physics_dt_s: dt,
                ..SimVehicleConfig::default()
            };
            assert!(SimVehicle::new(
                Arc::new(VehicleModel::girona500()),
                VehicleState::default(),
                c
            )
            .is_err());
        }
    }

    #[test]
    fn a_divergent_step_leaves_the_vehicle_unchanged() {
        let mut v = vehicle(SimVehicleConfig {
            physics_dt_s: 0.01,
            ..SimVehicleConfig::default()
        });
        let before = *v.state();
        let huge = Vector6::new(0.0, 0.0, 0.0, 0.0, 0.0, 1e12);
        assert!(v.step(5.0, &huge).is_err());
        assert_eq!(*v.state(), before);
        assert_eq!(v.time_s(), 0.0);
    }

    #[test]
    fn thrusters_drive_it_to_the_terminal_surge_speed() {
        // 100 N forward: the surge thrusters push aft for a positive force (UWSim's matrix),
        // so f0 = f1 = −50 N gives X = 100 N and N = 0.4·(−f0 + f1) = 0. After the lag,
        // u → √(100 / X_u|u|) = √(100/148).
        let mut v = vehicle(SimVehicleConfig::default());
        v.set_thrust_commands(&[-50.0, -50.0, 0.0, 0.0, 0.0])
            .unwrap();
        v.step(60.0, &Vector6::zeros()).unwrap();
        assert_relative_eq!(
            v.state().velocity_body[0],
            (100.0f64 / 148.0).sqrt(),
            max_relative = 1e-6
        );
        assert_relative_eq!(v.time_s(), 60.0);
    }

    #[test]
    fn step_equals_the_models_rk4_with_the_external_wrench() {
        // No thrust: one call of n sub-steps is n RK4 steps of the model.
        let start = VehicleState::at_rest(
            Vector3::new(1.0, 2.0, 3.0),
            UnitQuaternion::from_euler_angles(0.1, 0.0, 0.5),
        );
        let model = Arc::new(VehicleModel::girona500());
        let config = SimVehicleConfig {
            physics_dt_s: 0.005,
            current_ned_m_s: Vector3::new(0.1, 0.0, 0.0),
        };
        let mut v = SimVehicle::new(model.clone(), start, config.clone()).unwrap();
        let w = Vector6::new(10.0, -5.0, 3.0, 1.0, -2.0, 4.0);
        v.step(0.5, &w).unwrap();
        let mut s = start;
        for _ in 0..100 {
            s = model.rk4_step(&s, &w, &config.current_ned_m_s, 0.005);
        }
        assert_relative_eq!(v.state().velocity_body, s.velocity_body, epsilon = 1e-12);
        assert_relative_eq!(v.state().position_ned_m, s.position_ned_m, epsilon = 1e-12);
    }
}
