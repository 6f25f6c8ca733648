//! Time parameterisation of a joint-space path within joint velocity and acceleration limits.
//!
//! The scheme, stated: every edge of the path is run **rest to rest** along its straight line in
//! joint space, with one trapezoidal (or, when the edge is short, triangular) profile of the path
//! parameter `s ∈ [0, 1]` shared by all joints. With `Δⱼ` the edge's displacement of joint `j`,
//! the profile's speed and acceleration limits are `V = minⱼ vⱼ / |Δⱼ|` and `A = minⱼ aⱼ / |Δⱼ|`,
//! so joint `j` moves at `|Δⱼ| ṡ ≤ vⱼ` and accelerates at `|Δⱼ| |s̈| ≤ aⱼ`. When one joint
//! limits both `V` and `A` it runs its time-optimal trapezoid; the others are slowed to stay
//! synchronised (straight edges, so the validated geometry is the executed one). Stopping at every vertex is what makes this
//! safe on a shortcut path; it is not time-optimal (no blending, unlike TOPP-RA or MoveIt's
//! iterative parabolic parameterisation).

use crate::PlanError;

/// Per-joint velocity and acceleration limits (m/s, m/s² for prismatic; rad/s, rad/s² for
/// revolute joints).
#[derive(Debug, Clone, PartialEq)]
pub struct JointLimits {
    /// Largest speed per joint.
    pub velocity: Vec<f64>,
    /// Largest acceleration magnitude per joint.
    pub acceleration: Vec<f64>,
}

impl JointLimits {
    /// Error unless both vectors have `dim` positive finite entries.
    pub fn validate(&self, dim: usize) -> Result<(), PlanError> {
        for (what, v) in [
            ("velocity", &self.velocity),
            ("acceleration", &self.acceleration),
        ] {
            if v.len() != dim {
                return Err(PlanError::Dimension {
                    what: if what == "velocity" {
                        "velocity limits"
                    } else {
                        "acceleration limits"
                    },
                    expected: dim,
                    got: v.len(),
                });
            }
            for (i, x) in v.iter().enumerate() {
                if !(x.is_finite() && *x > 0.0) {
                    return Err(PlanError::Param {
                        field: format!("{what}_limits[{i}]"),
                        value: *x,
                        reason: "must be positive and finite",
                    });
                }
            }
        }
        Ok(())
    }
}

/// The trapezoidal profile of one edge.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Profile {
    /// Start time, s.
    t0: f64,
    /// Duration, s.
    duration: f64,
    /// Acceleration (and deceleration) phase length, s.
    t_acc: f64,
    /// Path-parameter acceleration `A`, 1/s².
    acc: f64,
    /// Path-parameter peak speed, 1/s.
    peak: f64,
}

impl Profile {
    /// `(s, ṡ, s̈)` at local time `t ∈ [0, duration]`.
    fn eval(&self, t: f64) -> (f64, f64, f64) {
        let t = t.clamp(0.0, self.duration);
        let (ta, a, v, tt) = (self.t_acc, self.acc, self.peak, self.duration);
        if t < ta {
            (0.5 * a * t * t, a * t, a)
        } else if t <= tt - ta {
            (0.5 * a * ta * ta + v * (t - ta), v, 0.0)
        } else {
            let r = tt - t;
            (1.0 - 0.5 * a * r * r, a * r, -a)
        }
    }
}

/// A timed joint trajectory: straight edges between `waypoints`, each run rest to rest (see the
/// module docs).
#[derive(Debug, Clone, PartialEq)]
pub struct Trajectory {
    waypoints: Vec<Vec<f64>>,
    profiles: Vec<Profile>,
}

impl Trajectory {
    /// Times `path` within `limits`. Consecutive equal states are merged. Errors: empty path,
    /// states of unequal length or non-finite values, invalid limits.
    pub fn from_path(path: &[Vec<f64>], limits: &JointLimits) -> Result<Self, PlanError> {
        let Some(first) = path.first() else {
            return Err(PlanError::Dimension {
                what: "path (needs at least one state)",
                expected: 1,
                got: 0,
            });
        };
        let dim = first.len();
        limits.validate(dim)?;
        let mut waypoints = vec![first.clone()];
        let mut profiles = Vec::new();
        let mut t0 = 0.0;
        for q in path {
            crate::check_state("path state", q, dim)?;
            let Some(prev) = waypoints.last() else {
                continue;
            };
            let (mut v_lim, mut a_lim) = (f64::INFINITY, f64::INFINITY);
            for j in 0..dim {
                let d = (q[j] - prev[j]).abs();
                if d > 0.0 {
                    v_lim = v_lim.min(limits.velocity[j] / d);
                    a_lim = a_lim.min(limits.acceleration[j] / d);
                }
            }
            if !v_lim.is_finite() {
                continue; // no motion
            }
            let (t_acc, peak, duration) = if v_lim * v_lim / a_lim >= 1.0 {
                let ta = (1.0 / a_lim).sqrt();
                (ta, a_lim * ta, 2.0 * ta)
            } else {
                let ta = v_lim / a_lim;
                (ta, v_lim, 1.0 / v_lim + ta)
            };
            profiles.push(Profile {
                t0,
                duration,
                t_acc,
                acc: a_lim,
                peak,
            });
            t0 += duration;
            waypoints.push(q.clone());
        }
        Ok(Self {
            waypoints,
            profiles,
        })
    }

    /// Total duration, seconds.
    pub fn duration(&self) -> f64 {
        self.profiles.last().map_or(0.0, |p| p.t0 + p.duration)
    }

    /// The vertices the trajectory stops at (start, every kept path state, end).
    pub fn waypoints(&self) -> &[Vec<f64>] {
        &self.waypoints
    }

    /// Index of the edge being run at time `t` (clamped to the trajectory).
    pub fn segment_at(&self, t: f64) -> usize {
        match self.profiles.partition_point(|p| p.t0 + p.duration < t) {
            i if i >= self.profiles.len() => self.profiles.len().saturating_sub(1),
            i => i,
        }
    }

    /// Position, velocity and acceleration at time `t` (clamped to `[0, duration]`) into the
    /// three buffers (each of the path's dimension).
    pub fn sample(&self, t: f64, q: &mut [f64], qd: &mut [f64], qdd: &mut [f64]) {
        if self.profiles.is_empty() {
            q.copy_from_slice(&self.waypoints[0]);
            qd.fill(0.0);
            qdd.fill(0.0);
            return;
        }
        let i = self.segment_at(t);
        let p = &self.profiles[i];
        let (s, sd, sdd) = p.eval(t - p.t0);
        let (a, b) = (&self.waypoints[i], &self.waypoints[i + 1]);
        for j in 0..a.len() {
            let d = b[j] - a[j];
            q[j] = a[j] + s * d;
            qd[j] = sd * d;
            qdd[j] = sdd * d;
        }
    }

    /// Position at time `t`.
    pub fn position(&self, t: f64) -> Vec<f64> {
        let n = self.waypoints[0].len();
        let (mut q, mut qd, mut qdd) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        self.sample(t, &mut q, &mut qd, &mut qdd);
        q
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_joint_trapezoid_and_triangle_by_hand() {
        let lim = JointLimits {
            velocity: vec![1.0],
            acceleration: vec![2.0],
        };
        // 3 rad at 1 rad/s, 2 rad/s²: 0.5 s up, 2.5 s cruise, 0.5 s down → 3.5 s.
        let t = Trajectory::from_path(&[vec![0.0], vec![3.0]], &lim).unwrap();
        assert!((t.duration() - 3.5).abs() < 1e-12);
        // 0.5 rad: triangle, 2·sqrt(0.5 / 2) = 1 s, peak 1 rad/s at 0.5 s.
        let t = Trajectory::from_path(&[vec![0.0], vec![0.5]], &lim).unwrap();
        assert!((t.duration() - 1.0).abs() < 1e-12);
        let (mut q, mut qd, mut qdd) = ([0.0], [0.0], [0.0]);
        t.sample(0.5, &mut q, &mut qd, &mut qdd);
        assert!((q[0] - 0.25).abs() < 1e-12 && (qd[0] - 1.0).abs() < 1e-12);
        assert!(Trajectory::from_path(
            &[vec![0.0]],
            &JointLimits {
                velocity: vec![0.0],
                acceleration: vec![1.0]
            }
        )
        .is_err());
    }
}
