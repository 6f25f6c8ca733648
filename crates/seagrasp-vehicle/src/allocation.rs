//! Thrust allocation: a desired body wrench to thruster forces by the weighted pseudo-inverse
//! of the allocation matrix B, then saturation by uniform scaling.

use nalgebra::{DMatrix, Dyn, Matrix6, Matrix6xX, OMatrix, Vector6, U6};

use crate::{VehicleError, VehicleModel};

/// The result of [`Allocator::allocate`].
#[derive(Debug, Clone, PartialEq)]
pub struct Allocation {
    /// Thruster forces, N, in the vehicle's thruster order, within every thruster's limits.
    pub thrust_n: Vec<f64>,
    /// The factor the unsaturated forces were multiplied by (1 when none exceeded its limit,
    /// in `[0, 1)` otherwise).
    pub scale: f64,
    /// The wrench the forces produce, `B·thrust_n`: the achievable part of the demand (its
    /// projection on the actuated subspace) times `scale`.
    pub achieved_wrench: Vector6<f64>,
}

impl Allocation {
    /// Whether the demand had to be scaled down.
    pub fn saturated(&self) -> bool {
        self.scale < 1.0
    }
}

/// Maps desired body wrenches to thruster forces.
///
/// The forces are `f = P τ` with the weighted pseudo-inverse
/// `P = W^{-1/2} (B W^{-1/2})⁺` (Fossen 2011 §12.3.1, the minimum-`fᵀWf` solution of `B f = τ`;
/// computed by SVD so a B without full row rank, like Girona 500's, which has no roll
/// authority, is handled: the unachievable part of τ is dropped, least squares). Then, if any
/// force exceeds its thruster's limits, the **whole vector is scaled down** by the largest
/// factor that brings every force within its limits, which keeps the direction of the
/// achieved wrench (the wrench's components keep their ratios).
#[derive(Debug, Clone, PartialEq)]
pub struct Allocator {
    b: Matrix6xX<f64>,
    pinv: OMatrix<f64, Dyn, U6>,
    limits: Vec<(f64, f64)>,
    actuated: [bool; 6],
}

impl Allocator {
    /// The unweighted allocator (W = I) of `model`.
    ///
    /// # Errors
    /// As [`Allocator::with_weights`].
    pub fn new(model: &VehicleModel) -> Result<Self, VehicleError> {
        Self::with_weights(model, &vec![1.0; model.thruster_count()])
    }

    /// The allocator minimising `Σ w_i f_i²` among the exact solutions.
    ///
    /// # Errors
    /// [`VehicleError::ThrusterCount`] when `weights` does not have one entry per thruster,
    /// [`VehicleError::InvalidParameter`] for a weight that is not finite and > 0.
    pub fn with_weights(model: &VehicleModel, weights: &[f64]) -> Result<Self, VehicleError> {
        let n = model.thruster_count();
        if weights.len() != n {
            return Err(VehicleError::ThrusterCount {
                expected: n,
                got: weights.len(),
            });
        }
        if let Some(&w) = weights.iter().find(|w| !(w.is_finite() && **w > 0.0)) {
            return Err(VehicleError::InvalidParameter {
                name: "allocation weight",
                value: w,
                reason: "must be finite and > 0",
            });
        }
        let b = model.allocation_matrix().clone();
        let w_inv_sqrt = DMatrix::from_diagonal(&nalgebra::DVector::from_iterator(
            n,
            weights.iter().map(|w| 1.0 / w.sqrt()),
        ));
        let bw = &b * &w_inv_sqrt;
        let tol = 1e-10 * bw.amax().max(1.0);
        let bw_pinv = bw
            .pseudo_inverse(tol)
            .map_err(|_| VehicleError::InvalidParameter {
                name: "allocation pseudo-inverse tolerance",
                value: tol,
                reason: "the SVD of B·W^(-1/2) failed",
            })?;
        let pinv = &w_inv_sqrt * bw_pinv;
        let projector: Matrix6<f64> = &b * &pinv;
        let mut actuated = [false; 6];
        for (j, a) in actuated.iter_mut().enumerate() {
            *a = projector[(j, j)] > 1.0 - 1e-9;
        }
        Ok(Self {
            b,
            pinv,
            limits: model
                .thrusters()
                .iter()
                .map(|t| (t.min_thrust_n, t.max_thrust_n))
                .collect(),
            actuated,
        })
    }

    /// Which of `[X Y Z K M N]` the thrusters can produce independently (e_j is in the range
    /// of B). Girona 500: all but roll K.
    pub fn actuated_dofs(&self) -> [bool; 6] {
        self.actuated
    }

    /// The allocation matrix B.
    pub fn allocation_matrix(&self) -> &Matrix6xX<f64> {
        &self.b
    }

    /// Forces for the desired body wrench `wrench` (N, N·m), saturated by uniform scaling.
    ///
    /// # Errors
    /// [`VehicleError::NonFinite`] when `wrench` has a NaN or infinite entry.
    pub fn allocate(&self, wrench: &Vector6<f64>) -> Result<Allocation, VehicleError> {
        crate::error::check_finite("wrench", wrench.as_slice())?;
        let f = &self.pinv * wrench;
        let mut scale: f64 = 1.0;
        for (fi, &(lo, hi)) in f.iter().zip(&self.limits) {
            if *fi > hi {
                scale = scale.min(hi / fi);
            } else if *fi < lo {
                scale = scale.min(lo / fi);
            }
        }
        let thrust: nalgebra::DVector<f64> = f * scale;
        // Rounding may leave a force a hair beyond its limit; clamp it back.
        let thrust_n: Vec<f64> = thrust
            .iter()
            .zip(&self.limits)
            .map(|(fi, &(lo, hi))| fi.clamp(lo, hi))
            .collect();
        let achieved_wrench = &self.b * nalgebra::DVector::from_column_slice(&thrust_n);
        Ok(Allocation {
            thrust_n,
            scale,
            achieved_wrench: Vector6::from_column_slice(achieved_wrench.as_slice()),
        })
    }

    /// The wrench `B·thrust_n` of given forces.
    ///
    /// # Errors
    /// [`VehicleError::ThrusterCount`] for a wrong length.
    pub fn wrench_of(&self, thrust_n: &[f64]) -> Result<Vector6<f64>, VehicleError> {
        if thrust_n.len() != self.limits.len() {
            return Err(VehicleError::ThrusterCount {
                expected: self.limits.len(),
                got: thrust_n.len(),
            });
        }
        let w = &self.b * nalgebra::DVector::from_column_slice(thrust_n);
        Ok(Vector6::from_column_slice(w.as_slice()))
    }
}
