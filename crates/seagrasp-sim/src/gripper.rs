//! The simulated gripper: PWM duty sets the finger speed when free and caps the squeezing
//! force when the fingers meet an object (paper 1 §V.A.2: "a force-sensitive controller").
//!
//! Model: with duty `u ∈ [−1, 1]` (positive closes) the opening angle changes at
//! `−u · ω_max` until it reaches a limit or, closing, the contact angle of an object between the
//! fingers; in contact the grip force is `|u| · F_stall` (a DC servo's torque is proportional to
//! its PWM duty at stall). Default stall force 40 N at the fingertips (25.2 N·m stall torque of
//! Table I over a ≈ 0.6 m lever would be far more; the gripper servo is a smaller one).

use seagrasp_arm::GripperSpec;

/// The simulated gripper.
#[derive(Debug, Clone, PartialEq)]
pub struct SimGripper {
    spec: GripperSpec,
    /// Fingertip force at full duty and stall, newtons.
    pub stall_force_n: f64,
    angle_rad: f64,
    velocity_rad_s: f64,
    duty: f64,
    contact_angle_rad: Option<f64>,
}

impl SimGripper {
    /// A gripper at `angle_rad` (clamped to the spec's range).
    pub fn new(spec: GripperSpec, angle_rad: f64) -> Self {
        let (lo, hi) = (
            spec.closed_rad.min(spec.open_rad),
            spec.closed_rad.max(spec.open_rad),
        );
        Self {
            spec,
            stall_force_n: 40.0,
            angle_rad: angle_rad.clamp(lo, hi),
            velocity_rad_s: 0.0,
            duty: 0.0,
            contact_angle_rad: None,
        }
    }

    /// Opening angle, radians.
    pub fn angle_rad(&self) -> f64 {
        self.angle_rad
    }
    /// Opening rate, rad/s.
    pub fn velocity_rad_s(&self) -> f64 {
        self.velocity_rad_s
    }
    /// Applied duty.
    pub fn duty(&self) -> f64 {
        self.duty
    }
    /// Sets the duty (the caller range-checks).
    pub fn set_duty(&mut self, duty: f64) {
        self.duty = duty.clamp(-1.0, 1.0);
    }
    /// Tells the gripper at which opening its fingers meet an object (`None`: nothing between
    /// them). The world sets this from geometry.
    pub fn set_contact_angle(&mut self, angle_rad: Option<f64>) {
        self.contact_angle_rad = angle_rad;
    }
    /// True if the fingers are pressing on an object.
    pub fn in_contact(&self) -> bool {
        self.contact_angle_rad
            .is_some_and(|c| self.duty > 0.0 && self.angle_rad <= c + 1e-9)
    }
    /// Grip force on the object, newtons (0 when not in contact).
    pub fn force_n(&self) -> f64 {
        if self.in_contact() {
            self.duty.abs() * self.stall_force_n
        } else {
            0.0
        }
    }

    /// Advances by `dt_s`.
    pub fn step(&mut self, dt_s: f64) {
        let lo = self.spec.closed_rad.min(self.spec.open_rad);
        let hi = self.spec.closed_rad.max(self.spec.open_rad);
        let floor = match self.contact_angle_rad {
            Some(c) if self.angle_rad >= c - 1e-9 => c.max(lo),
            _ => lo,
        };
        let old = self.angle_rad;
        let new = (old - self.duty * self.spec.max_velocity_rad_s * dt_s).clamp(floor, hi);
        self.velocity_rad_s = if dt_s > 0.0 { (new - old) / dt_s } else { 0.0 };
        self.angle_rad = new;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec() -> GripperSpec {
        seagrasp_arm::ArmModel::seaarm2().gripper.unwrap()
    }

    #[test]
    fn closes_at_duty_speed_and_stops_on_contact_with_limited_force() {
        let mut g = SimGripper::new(spec(), 1.0);
        g.set_duty(0.5);
        g.step(0.1);
        assert!((g.angle_rad() - (1.0 - 0.5 * spec().max_velocity_rad_s * 0.1)).abs() < 1e-12);
        g.set_contact_angle(Some(0.5));
        for _ in 0..1000 {
            g.step(0.01);
        }
        assert!((g.angle_rad() - 0.5).abs() < 1e-12);
        assert!(g.in_contact());
        assert!((g.force_n() - 20.0).abs() < 1e-12);
        g.set_duty(-1.0);
        g.step(0.1);
        assert!(g.angle_rad() > 0.5 && g.force_n() == 0.0);
    }
}
