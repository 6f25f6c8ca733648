//! The navigation filter: an extended Kalman filter in the form the Girona group runs on
//! Girona 500 (Ribas et al., "Girona 500 AUV: from survey to intervention", IEEE/ASME TMech
//! 2012, §IV; cola2's `cola2_nav` EKF): the AHRS attitude is an input, not a state; position
//! is integrated from the body velocity rotated by that attitude; the DVL measures the body
//! velocity, the pressure sensor the depth, absolute fixes the north/east position.
//!
//! ## State (7)
//!
//! `x = [n, e, d, u, v, w, b]`: the vehicle origin's NED position (m), its body velocity over
//! the ground (m/s) and the AHRS heading bias `b` (rad), with the vehicle's yaw
//! `ψ = ψ_AHRS − b`. Roll and pitch are the AHRS's (their errors of ~0.1° are white and enter
//! as process noise); the heading of a magnetometer-aided AHRS drifts slowly near a tank's
//! steel and concrete, and the yaw of the floor-marker fixes makes that drift observable.
//!
//! ## Prediction (constant velocity)
//!
//! `ṗ = R(φ, θ, ψ_AHRS − b) v`, `v̇ = w_a`, `ḃ = w_b`, with `R = Rz(ψ) Ry(θ) Rx(φ)` (zyx,
//! Fossen) and white noise densities `q_a` ([`NavConfig::velocity_random_walk_m_s_per_sqrt_s`])
//! and `q_b` ([`NavConfig::yaw_bias_random_walk_rad_per_sqrt_s`]). Integrated in steps of at
//! most 0.1 s with the attitude at each step's midpoint (the last AHRS reading carried forward
//! by its body rates through the Euler-angle kinematics, for at most
//! [`MAX_ATTITUDE_EXTRAPOLATION_S`]). Jacobian `∂ṗ/∂v = R`, `∂ṗ/∂b = −e_z × (R v)`. Discrete
//! process noise: the white-acceleration model (`Q_vv = q_a² Δt I`, `Q_pv = q_a² Δt²/2 R`,
//! `Q_pp = q_a² Δt³/3 I`), `Q_bb = q_b² Δt`, plus the AHRS's white attitude noise rotating the
//! velocity, `Q_pp += J Σ_rpy Jᵀ τ Δt` with `J = ∂(R v)/∂(φ, θ, ψ)` and τ
//! [`NavConfig::attitude_noise_correlation_s`].
//!
//! ## Updates
//!
//! * DVL: `z = v` (3), σ² = floor² + (fraction × |z|)² per axis;
//! * depth: `z = d` (1);
//! * fix: `z = [n, e]` (2), or `[n, e, ψ]` (3) when the fix has a yaw, predicted as
//!   `ψ_AHRS − b` (innovation wrapped to (−π, π]), σ² of the yaw = fix σ² + AHRS yaw σ².
//!
//! Every update is gated (Mahalanobis test): the normalised innovation squared `νᵀ S⁻¹ ν` is
//! compared with the χ² quantile of its dimension at [`NavConfig::gate_probability`]
//! ([`crate::chi2`]); a measurement above it is rejected and reported
//! ([`UpdateOutcome::Rejected`]). Accepted updates use the Joseph form, so the covariance stays
//! symmetric positive semi-definite.
//!
//! ## Initialisation
//!
//! The filter waits for an AHRS reading and a depth reading, then initialises at the first fix:
//! position from the fix and the last depth, velocity from the last DVL reading (or zero with
//! [`NavConfig::initial_velocity_sigma_m_s`]), bias from the fix's yaw (or zero with
//! [`NavConfig::initial_yaw_bias_sigma_rad`]). Until then [`Navigator::estimate`] is
//! [`NavError::NotInitialised`].
//!
//! ## Time
//!
//! The filter only moves forward: a measurement older than the filter's time is
//! [`NavError::OutOfOrder`] (in [`Navigator::process`], which sorts a batch by time first, it
//! is counted as stale and skipped).

use crate::chi2;
use crate::measurement::{AhrsMeasurement, DepthMeasurement, DvlMeasurement, FixMeasurement};
use crate::{NavConfig, NavError};
use nalgebra::{
    Isometry3, Matrix3, Rotation3, SMatrix, SVector, Translation3, UnitQuaternion, Vector3,
};
use seagrasp_geometry::Pose;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

type State = SVector<f64, 7>;
type Cov = SMatrix<f64, 7, 7>;

const POS: usize = 0;
const VEL: usize = 3;
const BIAS: usize = 6;

/// The longest the last AHRS reading is carried forward by its rates, seconds; beyond it the
/// attitude is held.
pub const MAX_ATTITUDE_EXTRAPOLATION_S: f64 = 0.5;
/// The longest prediction step, seconds (longer predictions are split).
pub const MAX_PREDICTION_STEP_S: f64 = 0.1;

/// What an update did.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[non_exhaustive]
pub enum UpdateOutcome {
    /// The measurement passed the gate and corrected the state.
    Accepted {
        /// Its normalised innovation squared.
        nis: f64,
    },
    /// The measurement failed the Mahalanobis gate and was not used.
    Rejected {
        /// Its normalised innovation squared.
        nis: f64,
        /// The χ² gate it exceeded.
        threshold: f64,
    },
    /// The filter is not initialised: a DVL or depth reading is kept for the initialisation;
    /// a fix that arrives before an AHRS and a depth reading is dropped.
    Pending,
    /// This fix initialised the filter.
    Initialised,
    /// This fix came after [`NavConfig::max_consecutive_fix_rejections`] gated fixes and reset
    /// the position (and the bias, when it has a yaw).
    Reset,
}

/// Covariance blocks of a [`NavEstimate`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct NavCovariance {
    /// NED position covariance, m², rows and columns `[n, e, d]`.
    pub position_m2: [[f64; 3]; 3],
    /// Body velocity covariance, m²/s², `[u, v, w]`.
    pub velocity_m2_s2: [[f64; 3]; 3],
    /// Yaw variance, rad²: the bias's variance plus the AHRS reading's own yaw noise.
    pub yaw_rad2: f64,
    /// Heading-bias variance, rad².
    pub yaw_bias_rad2: f64,
}

/// What the vehicle knows of its own state at one time.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct NavEstimate {
    /// Time of the estimate (the filter's time), seconds.
    pub t_s: f64,
    /// Vehicle origin in NED, metres.
    pub position_ned_m: [f64; 3],
    /// `[roll, pitch, yaw]`, zyx, radians; roll and pitch from the AHRS, yaw the AHRS's minus
    /// the estimated bias, wrapped to (−π, π].
    pub rpy_rad: [f64; 3],
    /// Body velocity over the ground `[u, v, w]`, m/s.
    pub velocity_body_m_s: [f64; 3],
    /// Body rates `[p, q, r]` of the last AHRS reading, rad/s.
    pub angular_rate_rad_s: [f64; 3],
    /// The AHRS heading bias estimate `b` (`ψ = ψ_AHRS − b`), radians.
    pub yaw_bias_rad: f64,
    /// Covariance blocks.
    pub covariance: NavCovariance,
}

impl NavEstimate {
    /// The pose `world_from_body` (NED from body), metres.
    pub fn pose(&self) -> Pose {
        let [x, y, z] = self.position_ned_m;
        let [r, p, yaw] = self.rpy_rad;
        Isometry3::from_parts(
            Translation3::new(x, y, z),
            UnitQuaternion::from_euler_angles(r, p, yaw),
        )
    }
}

/// Counts of one [`Navigator::process`] batch.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ProcessSummary {
    /// Measurements that corrected the state (AHRS readings count here too).
    pub applied: usize,
    /// Measurements rejected by a gate.
    pub rejected: usize,
    /// Measurements held or dropped before initialisation.
    pub pending: usize,
    /// Measurements older than the filter's time, skipped.
    pub stale: usize,
    /// Measurements with NaN/infinite values or bad σ, skipped.
    pub invalid: usize,
    /// Fixes that initialised or reset the filter.
    pub resets: usize,
    /// The first error met (invalid or stale measurement), for reporting.
    pub first_error: Option<NavError>,
}

/// The navigation EKF (see the module docs for the models).
#[derive(Debug, Clone)]
pub struct Navigator {
    config: NavConfig,
    /// χ² gates for 1, 2 and 3 degrees of freedom.
    gates: [f64; 3],
    t_s: f64,
    x: State,
    p: Cov,
    initialised: bool,
    attitude: Option<AhrsMeasurement>,
    last_depth: Option<DepthMeasurement>,
    last_dvl: Option<DvlMeasurement>,
    consecutive_fix_rejections: u32,
}

/// Wraps an angle to (−π, π].
pub fn wrap_angle(a: f64) -> f64 {
    let w = (a + PI).rem_euclid(2.0 * PI) - PI;
    if w <= -PI {
        w + 2.0 * PI
    } else {
        w
    }
}

/// `R = Rz(ψ) Ry(θ) Rx(φ)` (nalgebra's `from_euler_angles` is this zyx product).
fn rotation(rpy: [f64; 3]) -> Matrix3<f64> {
    Rotation3::from_euler_angles(rpy[0], rpy[1], rpy[2]).into_inner()
}

/// `∂(R v)/∂(φ, θ, ψ)` as a 3 × 3 matrix, columns φ, θ, ψ.
fn rotation_jacobian(rpy: [f64; 3], v: &Vector3<f64>) -> Matrix3<f64> {
    let rx = Rotation3::from_axis_angle(&Vector3::x_axis(), rpy[0]).into_inner();
    let ry = Rotation3::from_axis_angle(&Vector3::y_axis(), rpy[1]).into_inner();
    let rz = Rotation3::from_axis_angle(&Vector3::z_axis(), rpy[2]).into_inner();
    let d_phi = rz * ry * Vector3::x().cross(&(rx * v));
    let d_theta = rz * Vector3::y().cross(&(ry * rx * v));
    let d_psi = Vector3::z().cross(&(rz * ry * rx * v));
    Matrix3::from_columns(&[d_phi, d_theta, d_psi])
}

/// The AHRS attitude carried from its time by `dt` seconds with its body rates (zyx Euler
/// kinematics, Fossen Eq. 2.41).
fn extrapolate_attitude(a: &AhrsMeasurement, dt: f64) -> [f64; 3] {
    let dt = dt.clamp(0.0, MAX_ATTITUDE_EXTRAPOLATION_S);
    let [phi, theta, psi] = a.rpy_rad;
    let [p, q, r] = a.angular_rate_rad_s;
    let (s, c) = phi.sin_cos();
    let phi_dot = p + (q * s + r * c) * theta.tan();
    let theta_dot = q * c - r * s;
    let psi_dot = (q * s + r * c) / theta.cos();
    [
        phi + phi_dot * dt,
        theta + theta_dot * dt,
        psi + psi_dot * dt,
    ]
}

impl Navigator {
    /// A navigator, not yet initialised.
    ///
    /// # Errors
    /// [`NavError::InvalidConfig`] from [`NavConfig::validate`].
    pub fn new(config: NavConfig) -> Result<Self, NavError> {
        config.validate()?;
        let mut gates = [0.0; 3];
        for (k, g) in gates.iter_mut().enumerate() {
            *g = chi2::quantile(k as u32 + 1, config.gate_probability).ok_or(
                NavError::InvalidConfig {
                    name: "gate_probability",
                    value: config.gate_probability,
                    reason: "no χ² quantile",
                },
            )?;
        }
        Ok(Self {
            config,
            gates,
            t_s: f64::NEG_INFINITY,
            x: State::zeros(),
            p: Cov::zeros(),
            initialised: false,
            attitude: None,
            last_depth: None,
            last_dvl: None,
            consecutive_fix_rejections: 0,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &NavConfig {
        &self.config
    }

    /// Whether a fix has initialised the filter.
    pub fn is_initialised(&self) -> bool {
        self.initialised
    }

    /// The filter's time (that of the latest measurement or prediction), seconds; −∞ before any.
    pub fn time_s(&self) -> f64 {
        self.t_s
    }

    /// The χ² gates for 1, 2 and 3 degrees of freedom.
    pub fn gates(&self) -> [f64; 3] {
        self.gates
    }

    fn check_time(&self, sensor: &'static str, t_s: f64) -> Result<(), NavError> {
        if t_s < self.t_s {
            Err(NavError::OutOfOrder {
                sensor,
                t_s,
                filter_t_s: self.t_s,
            })
        } else {
            Ok(())
        }
    }

    fn ahrs(&self) -> Result<&AhrsMeasurement, NavError> {
        self.attitude
            .as_ref()
            .ok_or(NavError::NotInitialised { missing: "AHRS" })
    }

    /// The AHRS attitude (bias not removed) carried to time `t_s`.
    fn ahrs_rpy_at(&self, t_s: f64) -> Result<[f64; 3], NavError> {
        let a = self.ahrs()?;
        Ok(extrapolate_attitude(a, t_s - a.t_s))
    }

    /// Predicts the state to `t_s` (constant-velocity model, see the module docs).
    ///
    /// # Errors
    /// [`NavError::InvalidMeasurement`] for a non-finite time, [`NavError::OutOfOrder`] for a
    /// time before the filter's, [`NavError::NotInitialised`].
    pub fn predict_to(&mut self, t_s: f64) -> Result<(), NavError> {
        if !t_s.is_finite() {
            return Err(NavError::InvalidMeasurement {
                sensor: "predict_to",
                t_s,
                field: "t_s",
                value: t_s,
            });
        }
        self.check_time("predict_to", t_s)?;
        if !self.initialised {
            return Err(NavError::NotInitialised { missing: "a fix" });
        }
        while self.t_s < t_s {
            let dt = (t_s - self.t_s).min(MAX_PREDICTION_STEP_S);
            let mid = self.t_s + 0.5 * dt;
            self.propagate(mid, dt)?;
            self.t_s = if t_s - self.t_s <= MAX_PREDICTION_STEP_S {
                t_s
            } else {
                self.t_s + dt
            };
        }
        Ok(())
    }

    fn propagate(&mut self, t_mid: f64, dt: f64) -> Result<(), NavError> {
        let c = &self.config;
        let mut rpy = self.ahrs_rpy_at(t_mid)?;
        rpy[2] -= self.x[BIAS];
        let r = rotation(rpy);
        let v = Vector3::new(self.x[VEL], self.x[VEL + 1], self.x[VEL + 2]);
        let rv = r * v;
        let mut f = Cov::identity();
        f.fixed_view_mut::<3, 3>(POS, VEL).copy_from(&(r * dt));
        let d_psi = Vector3::z().cross(&rv);
        f.fixed_view_mut::<3, 1>(POS, BIAS)
            .copy_from(&(-d_psi * dt));

        let qa2 = c.velocity_random_walk_m_s_per_sqrt_s.powi(2);
        let mut q = Cov::zeros();
        let j = rotation_jacobian(rpy, &v);
        let s = c.ahrs_sigma_rpy_rad;
        let sigma_att =
            Matrix3::from_diagonal(&Vector3::new(s[0] * s[0], s[1] * s[1], s[2] * s[2]));
        let q_pp = Matrix3::identity() * (qa2 * dt.powi(3) / 3.0)
            + j * sigma_att * j.transpose() * (c.attitude_noise_correlation_s * dt);
        let q_pv = r * (qa2 * dt * dt / 2.0);
        q.fixed_view_mut::<3, 3>(POS, POS).copy_from(&q_pp);
        q.fixed_view_mut::<3, 3>(POS, VEL).copy_from(&q_pv);
        q.fixed_view_mut::<3, 3>(VEL, POS)
            .copy_from(&q_pv.transpose());
        q.fixed_view_mut::<3, 3>(VEL, VEL)
            .copy_from(&(Matrix3::identity() * (qa2 * dt)));
        q[(BIAS, BIAS)] = c.yaw_bias_random_walk_rad_per_sqrt_s.powi(2) * dt;

        for i in 0..3 {
            self.x[POS + i] += rv[i] * dt;
        }
        let p = f * self.p * f.transpose() + q;
        self.p = 0.5 * (p + p.transpose());
        Ok(())
    }

    /// The gated EKF correction with innovation `nu`, Jacobian `h`, noise `r`.
    fn correct<const M: usize>(
        &mut self,
        sensor: &'static str,
        nu: SVector<f64, M>,
        h: SMatrix<f64, M, 7>,
        r: SMatrix<f64, M, M>,
    ) -> Result<UpdateOutcome, NavError> {
        let s = h * self.p * h.transpose() + r;
        let chol = s.cholesky().ok_or(NavError::Numerical { sensor })?;
        let nis = nu.dot(&chol.solve(&nu));
        if !nis.is_finite() {
            return Err(NavError::Numerical { sensor });
        }
        let threshold = self.gates[M.clamp(1, 3) - 1];
        if nis > threshold {
            return Ok(UpdateOutcome::Rejected { nis, threshold });
        }
        // K = P Hᵀ S⁻¹, i.e. Kᵀ = S⁻¹ H P (S and P symmetric).
        let k = chol.solve(&(h * self.p)).transpose();
        let dx = k * nu;
        if dx.iter().any(|d| !d.is_finite()) {
            return Err(NavError::Numerical { sensor });
        }
        self.x += dx;
        self.x[BIAS] = wrap_angle(self.x[BIAS]);
        let i_kh = Cov::identity() - k * h;
        let p = i_kh * self.p * i_kh.transpose() + k * r * k.transpose();
        self.p = 0.5 * (p + p.transpose());
        Ok(UpdateOutcome::Accepted { nis })
    }

    /// Takes an AHRS reading: predicts to its time with the previous attitude, then uses its
    /// attitude and rates from there on.
    ///
    /// # Errors
    /// [`NavError::InvalidMeasurement`], [`NavError::OutOfOrder`].
    pub fn update_ahrs(&mut self, m: &AhrsMeasurement) -> Result<(), NavError> {
        m.validate()?;
        self.check_time("AHRS", m.t_s)?;
        if self.initialised {
            self.predict_to(m.t_s)?;
        } else {
            self.t_s = m.t_s;
        }
        self.attitude = Some(*m);
        Ok(())
    }

    /// Takes a DVL velocity (3-D update of the body velocity, gated).
    ///
    /// # Errors
    /// [`NavError::InvalidMeasurement`], [`NavError::OutOfOrder`], [`NavError::Numerical`].
    pub fn update_dvl(&mut self, m: &DvlMeasurement) -> Result<UpdateOutcome, NavError> {
        m.validate()?;
        self.check_time("DVL", m.t_s)?;
        if !self.initialised {
            self.t_s = m.t_s;
            self.last_dvl = Some(*m);
            return Ok(UpdateOutcome::Pending);
        }
        self.predict_to(m.t_s)?;
        let z = Vector3::from(m.velocity_body_m_s);
        let nu = z - self.x.fixed_rows::<3>(VEL);
        let mut h = SMatrix::<f64, 3, 7>::zeros();
        h.fixed_view_mut::<3, 3>(0, VEL)
            .copy_from(&Matrix3::identity());
        let var = self.dvl_variance(&z);
        self.correct("DVL", nu, h, Matrix3::identity() * var)
    }

    fn dvl_variance(&self, z: &Vector3<f64>) -> f64 {
        self.config.dvl_sigma_m_s.powi(2) + (self.config.dvl_sigma_fraction * z.norm()).powi(2)
    }

    /// Takes a depth reading (1-D update of `d`, gated).
    ///
    /// # Errors
    /// [`NavError::InvalidMeasurement`], [`NavError::OutOfOrder`], [`NavError::Numerical`].
    pub fn update_depth(&mut self, m: &DepthMeasurement) -> Result<UpdateOutcome, NavError> {
        m.validate()?;
        self.check_time("depth", m.t_s)?;
        if !self.initialised {
            self.t_s = m.t_s;
            self.last_depth = Some(*m);
            return Ok(UpdateOutcome::Pending);
        }
        self.predict_to(m.t_s)?;
        let nu = SVector::<f64, 1>::new(m.depth_m - self.x[POS + 2]);
        let mut h = SMatrix::<f64, 1, 7>::zeros();
        h[(0, POS + 2)] = 1.0;
        let r = SMatrix::<f64, 1, 1>::new(self.config.depth_sigma_m.powi(2));
        self.correct("depth", nu, h, r)
    }

    /// Takes an absolute fix: initialises the filter (once an AHRS and a depth reading have
    /// arrived), or updates north/east (and the heading bias through the yaw, when given),
    /// gated; after [`NavConfig::max_consecutive_fix_rejections`] gated fixes in a row, resets.
    ///
    /// # Errors
    /// [`NavError::InvalidMeasurement`], [`NavError::OutOfOrder`], [`NavError::Numerical`].
    pub fn update_fix(&mut self, m: &FixMeasurement) -> Result<UpdateOutcome, NavError> {
        m.validate()?;
        self.check_time("fix", m.t_s)?;
        if !self.initialised {
            self.t_s = m.t_s;
            return Ok(self.initialise(m));
        }
        self.predict_to(m.t_s)?;
        let max = self.config.max_consecutive_fix_rejections;
        if max > 0 && self.consecutive_fix_rejections >= max {
            self.reset_to_fix(m)?;
            self.consecutive_fix_rejections = 0;
            return Ok(UpdateOutcome::Reset);
        }
        let sigma2 = m.sigma_m * m.sigma_m;
        let outcome = match m.yaw_rad {
            None => {
                let nu = SVector::<f64, 2>::new(
                    m.north_east_m[0] - self.x[POS],
                    m.north_east_m[1] - self.x[POS + 1],
                );
                let mut h = SMatrix::<f64, 2, 7>::zeros();
                h[(0, POS)] = 1.0;
                h[(1, POS + 1)] = 1.0;
                let r = SMatrix::<f64, 2, 2>::identity() * sigma2;
                self.correct("fix", nu, h, r)?
            }
            Some(yaw) => {
                let psi_ahrs = self.ahrs_rpy_at(m.t_s)?[2];
                let nu = SVector::<f64, 3>::new(
                    m.north_east_m[0] - self.x[POS],
                    m.north_east_m[1] - self.x[POS + 1],
                    wrap_angle(yaw - (psi_ahrs - self.x[BIAS])),
                );
                let mut h = SMatrix::<f64, 3, 7>::zeros();
                h[(0, POS)] = 1.0;
                h[(1, POS + 1)] = 1.0;
                h[(2, BIAS)] = -1.0;
                let yaw_var = self.config.fix_yaw_sigma_rad.powi(2)
                    + self.config.ahrs_sigma_rpy_rad[2].powi(2);
                let r = Matrix3::from_diagonal(&Vector3::new(sigma2, sigma2, yaw_var));
                self.correct("fix", nu, h, r)?
            }
        };
        if matches!(outcome, UpdateOutcome::Rejected { .. }) {
            self.consecutive_fix_rejections += 1;
        } else {
            self.consecutive_fix_rejections = 0;
        }
        Ok(outcome)
    }

    fn initialise(&mut self, m: &FixMeasurement) -> UpdateOutcome {
        let (Some(ahrs), Some(depth)) = (self.attitude, self.last_depth) else {
            return UpdateOutcome::Pending;
        };
        let c = &self.config;
        self.x = State::zeros();
        self.p = Cov::zeros();
        self.x[POS] = m.north_east_m[0];
        self.x[POS + 1] = m.north_east_m[1];
        self.x[POS + 2] = depth.depth_m;
        let sigma2 = m.sigma_m * m.sigma_m;
        self.p[(POS, POS)] = sigma2;
        self.p[(POS + 1, POS + 1)] = sigma2;
        self.p[(POS + 2, POS + 2)] = c.depth_sigma_m.powi(2);
        let v_var = match self.last_dvl {
            Some(d) => {
                let z = Vector3::from(d.velocity_body_m_s);
                for i in 0..3 {
                    self.x[VEL + i] = z[i];
                }
                self.dvl_variance(&z)
            }
            None => c.initial_velocity_sigma_m_s.powi(2),
        };
        for i in 0..3 {
            self.p[(VEL + i, VEL + i)] = v_var;
        }
        let psi_ahrs = extrapolate_attitude(&ahrs, m.t_s - ahrs.t_s)[2];
        let (b, b_var) = match m.yaw_rad {
            Some(yaw) => (
                wrap_angle(psi_ahrs - yaw),
                c.fix_yaw_sigma_rad.powi(2) + c.ahrs_sigma_rpy_rad[2].powi(2),
            ),
            None => (0.0, c.initial_yaw_bias_sigma_rad.powi(2)),
        };
        self.x[BIAS] = b;
        self.p[(BIAS, BIAS)] = b_var;
        self.initialised = true;
        self.consecutive_fix_rejections = 0;
        UpdateOutcome::Initialised
    }

    fn reset_to_fix(&mut self, m: &FixMeasurement) -> Result<(), NavError> {
        let sigma2 = m.sigma_m * m.sigma_m;
        let reset = |i: usize, value: f64, var: f64, p: &mut Cov, x: &mut State| {
            x[i] = value;
            p.row_mut(i).fill(0.0);
            p.column_mut(i).fill(0.0);
            p[(i, i)] = var;
        };
        reset(POS, m.north_east_m[0], sigma2, &mut self.p, &mut self.x);
        reset(POS + 1, m.north_east_m[1], sigma2, &mut self.p, &mut self.x);
        if let Some(yaw) = m.yaw_rad {
            let psi_ahrs = self.ahrs_rpy_at(m.t_s)?[2];
            let var =
                self.config.fix_yaw_sigma_rad.powi(2) + self.config.ahrs_sigma_rpy_rad[2].powi(2);
            reset(
                BIAS,
                wrap_angle(psi_ahrs - yaw),
                var,
                &mut self.p,
                &mut self.x,
            );
        }
        Ok(())
    }

    /// Processes a batch (e.g. a `seagrasp-hal` `NavigationReadings`, converted): sorted by
    /// time (ties: AHRS, depth, DVL, fix), each applied with its `update_*`. Invalid and stale
    /// (older than the filter) measurements are skipped and counted, not fatal.
    ///
    /// # Errors
    /// [`NavError::Numerical`] only.
    pub fn process(
        &mut self,
        dvl: &[DvlMeasurement],
        ahrs: &[AhrsMeasurement],
        depth: &[DepthMeasurement],
        fixes: &[FixMeasurement],
    ) -> Result<ProcessSummary, NavError> {
        enum Item<'a> {
            Ahrs(&'a AhrsMeasurement),
            Depth(&'a DepthMeasurement),
            Dvl(&'a DvlMeasurement),
            Fix(&'a FixMeasurement),
        }
        let mut summary = ProcessSummary::default();
        let mut items: Vec<(f64, u8, Item<'_>)> = Vec::new();
        let invalid = |e: NavError, s: &mut ProcessSummary| {
            s.invalid += 1;
            s.first_error.get_or_insert(e);
        };
        for m in ahrs {
            match m.validate() {
                Ok(()) => items.push((m.t_s, 0, Item::Ahrs(m))),
                Err(e) => invalid(e, &mut summary),
            }
        }
        for m in depth {
            match m.validate() {
                Ok(()) => items.push((m.t_s, 1, Item::Depth(m))),
                Err(e) => invalid(e, &mut summary),
            }
        }
        for m in dvl {
            match m.validate() {
                Ok(()) => items.push((m.t_s, 2, Item::Dvl(m))),
                Err(e) => invalid(e, &mut summary),
            }
        }
        for m in fixes {
            match m.validate() {
                Ok(()) => items.push((m.t_s, 3, Item::Fix(m))),
                Err(e) => invalid(e, &mut summary),
            }
        }
        items.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        for (t_s, _, item) in items {
            if t_s < self.t_s {
                summary.stale += 1;
                summary.first_error.get_or_insert(NavError::OutOfOrder {
                    sensor: match item {
                        Item::Ahrs(_) => "AHRS",
                        Item::Depth(_) => "depth",
                        Item::Dvl(_) => "DVL",
                        Item::Fix(_) => "fix",
                    },
                    t_s,
                    filter_t_s: self.t_s,
                });
                continue;
            }
            let outcome = match item {
                Item::Ahrs(m) => self
                    .update_ahrs(m)
                    .map(|()| UpdateOutcome::Accepted { nis: 0.0 }),
                Item::Depth(m) => self.update_depth(m),
                Item::Dvl(m) => self.update_dvl(m),
                Item::Fix(m) => self.update_fix(m),
            };
            match outcome {
                Ok(UpdateOutcome::Accepted { .. }) => summary.applied += 1,
                Ok(UpdateOutcome::Rejected { .. }) => summary.rejected += 1,
                Ok(UpdateOutcome::Pending) => summary.pending += 1,
                Ok(UpdateOutcome::Initialised | UpdateOutcome::Reset) => summary.resets += 1,
                Err(e @ NavError::Numerical { .. }) => return Err(e),
                Err(e) => {
                    summary.invalid += 1;
                    summary.first_error.get_or_insert(e);
                }
            }
        }
        Ok(summary)
    }

    /// The estimate at the filter's time (call [`Navigator::predict_to`] first for another).
    ///
    /// # Errors
    /// [`NavError::NotInitialised`].
    pub fn estimate(&self) -> Result<NavEstimate, NavError> {
        if !self.initialised {
            let missing = match (self.attitude.is_some(), self.last_depth.is_some()) {
                (false, _) => "AHRS, depth and a fix",
                (true, false) => "depth and a fix",
                (true, true) => "a fix",
            };
            return Err(NavError::NotInitialised { missing });
        }
        let a = self.ahrs()?;
        let mut rpy = self.ahrs_rpy_at(self.t_s)?;
        rpy[0] = wrap_angle(rpy[0]);
        rpy[2] = wrap_angle(rpy[2] - self.x[BIAS]);
        let block = |r: usize| {
            let mut m = [[0.0; 3]; 3];
            for (i, row) in m.iter_mut().enumerate() {
                for (j, v) in row.iter_mut().enumerate() {
                    *v = self.p[(r + i, r + j)];
                }
            }
            m
        };
        let b_var = self.p[(BIAS, BIAS)];
        Ok(NavEstimate {
            t_s: self.t_s,
            position_ned_m: [self.x[POS], self.x[POS + 1], self.x[POS + 2]],
            rpy_rad: rpy,
            velocity_body_m_s: [self.x[VEL], self.x[VEL + 1], self.x[VEL + 2]],
            angular_rate_rad_s: a.angular_rate_rad_s,
            yaw_bias_rad: self.x[BIAS],
            covariance: NavCovariance {
                position_m2: block(POS),
                velocity_m2_s2: block(VEL),
                yaw_rad2: b_var + self.config.ahrs_sigma_rpy_rad[2].powi(2),
                yaw_bias_rad2: b_var,
            },
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wrap_angle_range() {
        assert!((wrap_angle(3.0 * PI) - PI).abs() < 1e-12);
        assert!((wrap_angle(-PI) - PI).abs() < 1e-12);
        assert!((wrap_angle(0.1) - 0.1).abs() < 1e-15);
        assert!((wrap_angle(-7.0) - (-7.0 + 2.0 * PI)).abs() < 1e-12);
    }

    #[test]
    fn rotation_jacobian_matches_finite_differences() {
        let rpy = [0.2, -0.3, 1.1];
        let v = Vector3::new(0.3, -0.1, 0.05);
        let j = rotation_jacobian(rpy, &v);
        for k in 0..3 {
            let mut a = rpy;
            let mut b = rpy;
            a[k] += 1e-6;
            b[k] -= 1e-6;
            let d = (rotation(a) * v - rotation(b) * v) / 2e-6;
            assert!((d - j.column(k)).norm() < 1e-8, "column {k}");
        }
    }
}
