//! Body-velocity control: a PI law on the actuated velocities u, v, w, r with feed-forward.

use nalgebra::Vector6;
use serde::{Deserialize, Serialize};

use crate::allocation::{Allocation, Allocator};
use crate::state::VehicleState;
use crate::{VehicleError, VehicleModel};

/// The body-velocity components the controller tracks, as indices into ν = `[u v w p q r]`.
pub const CONTROLLED_DOFS: [usize; 4] = [0, 1, 2, 5];

/// Gains of [`BodyVelocityController`], per controlled component `[u, v, w, r]`, in
/// acceleration units (the wrench is `M_ii ·(k_p e + k_i ∫e)`, so the gains do not depend on
/// the vehicle's mass).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct BodyVelocityGains {
    /// Proportional gains, 1/s. Default 1: an error decays in about 1 s, five times slower
    /// than the thrusters' 0.2 s lag.
    pub kp_per_s: [f64; 4],
    /// Integral gains, 1/s². Default 0.2 (ω_n ≈ 0.45 rad/s against the proportional term's
    /// 1 rad/s: well damped); the integral absorbs currents and model error.
    pub ki_per_s2: [f64; 4],
}

impl Default for BodyVelocityGains {
    fn default() -> Self {
        Self {
            kp_per_s: [1.0; 4],
            ki_per_s2: [0.2; 4],
        }
    }
}

/// What [`BodyVelocityController::update`] computed.
#[derive(Debug, Clone, PartialEq)]
pub struct ControlOutput {
    /// The body wrench the law asked for (N, N·m); K and M are 0 (roll is not actuated,
    /// pitch is left to the metacentric restoring moment).
    pub wrench_demanded: Vector6<f64>,
    /// Its allocation to the thrusters (forces, saturation scale, achieved wrench).
    pub allocation: Allocation,
}

/// A PI controller on the body velocities u, v, w, r (the degrees of freedom a mission steers;
/// Girona 500 is passively stable in roll and pitch), with feed-forward
///
/// `τ_j = [D(ν_ref)ν_ref + g(η)]_j + M_jj (k_p,j e_j + k_i,j ∫e_j)`, `e = ν_ref − ν`,
///
/// for j ∈ {X, Y, Z, N}: the damping at the reference velocity (Fossen 2011 §7.5) and the
/// restoring force's X, Y, Z, N part (Eq. 4.6: the buoyancy margin and, when pitched or
/// rolled, its projection). Anti-windup by conditional integration: when the allocation
/// saturates, the integral is not advanced that step.
#[derive(Debug, Clone, PartialEq)]
pub struct BodyVelocityController {
    gains: BodyVelocityGains,
    integral: [f64; 4],
}

impl BodyVelocityController {
    /// A controller with zero integral.
    ///
    /// # Errors
    /// [`VehicleError::InvalidParameter`] for a gain that is not finite and ≥ 0.
    pub fn new(gains: BodyVelocityGains) -> Result<Self, VehicleError> {
        for (name, values) in [
            ("kp_per_s", &gains.kp_per_s),
            ("ki_per_s2", &gains.ki_per_s2),
        ] {
            if let Some(&g) = values.iter().find(|g| !(g.is_finite() && **g >= 0.0)) {
                return Err(VehicleError::InvalidParameter {
                    name,
                    value: g,
                    reason: "a gain must be finite and ≥ 0",
                });
            }
        }
        Ok(Self {
            gains,
            integral: [0.0; 4],
        })
    }

    /// The gains.
    pub fn gains(&self) -> &BodyVelocityGains {
        &self.gains
    }

    /// The integral of the error `[u, v, w, r]` (m, m, m, rad).
    pub fn integral(&self) -> [f64; 4] {
        self.integral
    }

    /// Clears the integral.
    pub fn reset(&mut self) {
        self.integral = [0.0; 4];
    }

    /// One control step of `dt_s` seconds towards `reference` = `[u, v, w, r]` (m/s, rad/s)
    /// from the measured `state`.
    ///
    /// # Errors
    /// [`VehicleError::NonFinite`] for a NaN or infinite reference or state,
    /// [`VehicleError::InvalidParameter`] for `dt_s` not finite and ≥ 0.
    pub fn update(
        &mut self,
        model: &VehicleModel,
        allocator: &Allocator,
        reference: &[f64; 4],
        state: &VehicleState,
        dt_s: f64,
    ) -> Result<ControlOutput, VehicleError> {
        crate::error::check_finite("reference", reference)?;
        state.check_finite()?;
        if !(dt_s.is_finite() && dt_s >= 0.0) {
            return Err(VehicleError::InvalidParameter {
                name: "dt_s",
                value: dt_s,
                reason: "must be finite and ≥ 0",
            });
        }
        let mut nu_ref = Vector6::zeros();
        for (k, &j) in CONTROLLED_DOFS.iter().enumerate() {
            nu_ref[j] = reference[k];
        }
        let ff = model.damping(&nu_ref) * nu_ref + model.restoring(&state.attitude);
        let mass = model.mass_matrix();
        let mut error = [0.0; 4];
        for (k, &j) in CONTROLLED_DOFS.iter().enumerate() {
            error[k] = reference[k] - state.velocity_body[j];
        }
        let law = |integral: &[f64; 4]| {
            let mut tau = Vector6::zeros();
            for (k, &j) in CONTROLLED_DOFS.iter().enumerate() {
                tau[j] = ff[j]
                    + mass[(j, j)]
                        * (self.gains.kp_per_s[k] * error[k]
                            + self.gains.ki_per_s2[k] * integral[k]);
            }
            tau
        };
        let mut candidate = self.integral;
        for (z, e) in candidate.iter_mut().zip(error) {
            *z += e * dt_s;
        }
        let wrench = law(&candidate);
        let allocation = allocator.allocate(&wrench)?;
        if !allocation.saturated() {
            self.integral = candidate;
            return Ok(ControlOutput {
                wrench_demanded: wrench,
                allocation,
            });
        }
        let wrench = law(&self.integral);
        let allocation = allocator.allocate(&wrench)?;
        Ok(ControlOutput {
            wrench_demanded: wrench,
            allocation,
        })
    }
}
