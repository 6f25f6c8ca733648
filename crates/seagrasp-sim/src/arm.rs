//! The simulated arm: joints that track commanded velocities through a first-order servo lag,
//! with velocity and position limits, and quantised, noisy encoders.
//!
//! SeaArm-2's servos run internal PID velocity loops (paper 1 §V.A.2); seen from the velocity
//! command, such a loop behaves like a first-order lag `τ q̈ + q̇ = q̇_cmd`. Defaults: τ = 60 ms;
//! 12-bit magnetic encoders on the servo output behind the 3:1 gear (Table I), so one count is
//! `2π / (4096 · 3) ≈ 0.51 mrad` at the joint, plus 0.2 mrad of electrical noise; servo-reported
//! velocity noise 5 mrad/s.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use seagrasp_arm::ArmModel;
use std::sync::Arc;

/// Servo and encoder parameters.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ServoConfig {
    /// First-order lag time constant, seconds.
    pub time_constant_s: f64,
    /// Encoder counts per joint revolution.
    pub encoder_counts_per_rev: f64,
    /// Encoder noise standard deviation, radians.
    pub encoder_noise_rad: f64,
    /// Reported-velocity noise standard deviation, rad/s.
    pub velocity_noise_rad_s: f64,
}

impl Default for ServoConfig {
    fn default() -> Self {
        Self {
            time_constant_s: 0.06,
            encoder_counts_per_rev: 4096.0 * 3.0,
            encoder_noise_rad: 0.0002,
            velocity_noise_rad_s: 0.005,
        }
    }
}

/// The simulated joints of an arm.
#[derive(Debug, Clone)]
pub struct SimArm {
    model: Arc<ArmModel>,
    servo: ServoConfig,
    q: Vec<f64>,
    qdot: Vec<f64>,
    command: Vec<f64>,
    rng: ChaCha8Rng,
}

impl SimArm {
    /// An arm at configuration `q0` (clamped into the limits), at rest.
    pub fn new(model: Arc<ArmModel>, servo: ServoConfig, q0: &[f64], seed: u64) -> Self {
        let n = model.dof();
        let mut q: Vec<f64> = (0..n).map(|i| q0.get(i).copied().unwrap_or(0.0)).collect();
        model.clamp_to_limits(&mut q);
        Self {
            model,
            servo,
            q,
            qdot: vec![0.0; n],
            command: vec![0.0; n],
            rng: ChaCha8Rng::seed_from_u64(seed),
        }
    }

    /// The arm model.
    pub fn model(&self) -> &Arc<ArmModel> {
        &self.model
    }

    /// True joint positions (ground truth), radians.
    pub fn true_positions(&self) -> &[f64] {
        &self.q
    }

    /// True joint velocities (ground truth), rad/s.
    pub fn true_velocities(&self) -> &[f64] {
        &self.qdot
    }

    /// The last velocity command (after clamping to the limits), rad/s.
    pub fn command(&self) -> &[f64] {
        &self.command
    }

    /// Sets the velocity command, clamped to each joint's velocity limit. The caller checks
    /// length and finiteness.
    pub fn set_command(&mut self, qdot: &[f64]) {
        for (i, (c, &v)) in self.command.iter_mut().zip(qdot).enumerate() {
            let vmax = self.model.joints[i].max_velocity_rad_s;
            *c = v.clamp(-vmax, vmax);
        }
    }

    /// Puts joint `joint` at `q_rad` (clamped into its limits) at rest; out-of-range joints
    /// are ignored.
    pub fn hold_joint(&mut self, joint: usize, q_rad: f64) {
        if let (Some(q), Some(v), Some(j)) = (
            self.q.get_mut(joint),
            self.qdot.get_mut(joint),
            self.model.joints.get(joint),
        ) {
            *q = q_rad.clamp(j.lower_rad, j.upper_rad);
            *v = 0.0;
        }
    }

    /// Advances the servos by `dt_s` (exact discretisation of the first-order lag).
    pub fn step(&mut self, dt_s: f64) {
        let alpha = 1.0 - (-dt_s / self.servo.time_constant_s.max(1e-6)).exp();
        for i in 0..self.q.len() {
            let j = &self.model.joints[i];
            let v0 = self.qdot[i];
            let v1 = (v0 + alpha * (self.command[i] - v0))
                .clamp(-j.max_velocity_rad_s, j.max_velocity_rad_s);
            let mut q = self.q[i] + 0.5 * (v0 + v1) * dt_s;
            let mut v = v1;
            if q <= j.lower_rad {
                q = j.lower_rad;
                v = v.max(0.0);
            } else if q >= j.upper_rad {
                q = j.upper_rad;
                v = v.min(0.0);
            }
            self.q[i] = q;
            self.qdot[i] = v;
        }
    }

    /// Encoder reading: quantised to counts, with noise.
    pub fn read_positions(&mut self) -> Vec<f64> {
        let step = std::f64::consts::TAU / self.servo.encoder_counts_per_rev.max(1.0);
        let noise = Normal::new(0.0, self.servo.encoder_noise_rad.max(0.0)).ok();
        let mut out = Vec::with_capacity(self.q.len());
        for i in 0..self.q.len() {
            let n = noise.as_ref().map_or(0.0, |d| d.sample(&mut self.rng));
            out.push(((self.q[i] + n) / step).round() * step);
        }
        out
    }

    /// Servo-reported velocities, with noise.
    pub fn read_velocities(&mut self) -> Vec<f64> {
        let noise = Normal::new(0.0, self.servo.velocity_noise_rad_s.max(0.0)).ok();
        let mut out = Vec::with_capacity(self.qdot.len());
        for i in 0..self.qdot.len() {
            let n = noise.as_ref().map_or(0.0, |d| d.sample(&mut self.rng));
            out.push(self.qdot[i] + n);
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn arm() -> SimArm {
        SimArm::new(
            Arc::new(ArmModel::seaarm2()),
            ServoConfig::default(),
            &[0.0; 4],
            7,
        )
    }

    #[test]
    fn first_order_lag_reaches_63_percent_after_one_time_constant() {
        let mut a = arm();
        a.set_command(&[0.3, 0.0, 0.0, 0.0]);
        let tau = ServoConfig::default().time_constant_s;
        let dt = 0.0005;
        for _ in 0..(tau / dt).round() as usize {
            a.step(dt);
        }
        let expected = 0.3 * (1.0 - (-1.0f64).exp());
        assert!((a.true_velocities()[0] - expected).abs() < 1e-6);
        // Position is the integral of v(t) = 0.3 (1 − e^{−t/τ}): 0.3 (τ − τ(1 − e^{−1})).
        let q_expected = 0.3 * (tau - tau * (1.0 - (-1.0f64).exp()));
        assert!((a.true_positions()[0] - q_expected).abs() < 1e-6);
    }

    #[test]
    fn velocity_and_position_limits_hold() {
        let mut a = arm();
        a.set_command(&[10.0, 10.0, -10.0, 0.0]);
        for _ in 0..20000 {
            a.step(0.001);
            for (i, j) in a.model().joints.iter().enumerate() {
                assert!(a.true_velocities()[i].abs() <= j.max_velocity_rad_s + 1e-12);
                assert!(
                    a.true_positions()[i] >= j.lower_rad && a.true_positions()[i] <= j.upper_rad
                );
            }
        }
        let m = a.model().clone();
        assert_eq!(a.true_positions()[1], m.joints[1].upper_rad);
        assert_eq!(a.true_positions()[2], m.joints[2].lower_rad);
    }

    #[test]
    fn encoders_are_quantised_and_close() {
        let mut a = SimArm::new(
            Arc::new(ArmModel::seaarm2()),
            ServoConfig::default(),
            &[0.1234, -0.5, 0.7, 0.0],
            3,
        );
        let step = std::f64::consts::TAU / (4096.0 * 3.0);
        for _ in 0..100 {
            let r = a.read_positions();
            for (i, v) in r.iter().enumerate() {
                let counts = v / step;
                assert!((counts - counts.round()).abs() < 1e-6);
                assert!((v - a.true_positions()[i]).abs() < step + 6.0 * 0.0002);
            }
        }
    }
}
