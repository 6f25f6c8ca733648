//! The immutable vehicle description ([`VehicleParams`], validated into a [`VehicleModel`]) and
//! Fossen's 6-DOF equations of motion on it.

use nalgebra::{Matrix3, Matrix6, Matrix6xX, UnitQuaternion, Vector3, Vector6};
use serde::{Deserialize, Serialize};

use crate::state::VehicleState;
use crate::VehicleError;

/// The parameters of a vehicle, exactly as its TOML file holds them (see [`crate::config`]).
/// Build a [`VehicleModel`] from them with [`VehicleModel::new`], which validates.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VehicleParams {
    /// The vehicle's name.
    pub name: String,
    /// Gravitational acceleration g, m/s².
    pub gravity_m_s2: f64,
    /// Water density ρ, kg/m³.
    pub water_density_kg_m3: f64,
    /// Mass, centre of gravity and inertia.
    pub rigid_body: RigidBodyParams,
    /// Buoyancy and where it acts.
    pub hydrostatics: HydrostaticsParams,
    /// Added mass and damping.
    pub hydrodynamics: HydrodynamicsParams,
    /// The thrusters, in command order.
    pub thrusters: Vec<ThrusterConfig>,
}

/// Rigid-body parameters (Fossen 2011 §3.3).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RigidBodyParams {
    /// Mass m, kg.
    pub mass_kg: f64,
    /// Centre of gravity r_G in the body frame, m.
    pub centre_of_gravity_m: [f64; 3],
    /// Inertia tensor I_b about the body origin (not about r_G), rows, kg·m². Symmetric.
    pub inertia_kg_m2: [[f64; 3]; 3],
}

/// Hydrostatic parameters: buoyancy B = ρ·g·(4/3)π r³ + `extra_buoyancy_n` at r_B.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HydrostaticsParams {
    /// Radius of the sphere whose displaced water gives the buoyancy (UWSim's model), m.
    pub displaced_sphere_radius_m: f64,
    /// Centre of buoyancy r_B in the body frame, m.
    pub centre_of_buoyancy_m: [f64; 3],
    /// Buoyancy added to the sphere's (foam, trim; negative for ballast), N.
    pub extra_buoyancy_n: f64,
}

/// Hydrodynamic parameters: diagonal added mass and damping, `[X Y Z K M N]` order, all ≥ 0
/// in Fossen's sign convention (M_A = diag(added_mass), D = D_L + D_Q·|ν|).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HydrodynamicsParams {
    /// Added mass diagonal `[−X_u̇, −Y_v̇, −Z_ẇ, −K_ṗ, −M_q̇, −N_ṙ]`, kg and kg·m².
    pub added_mass: [f64; 6],
    /// Linear damping `[−X_u, −Y_v, −Z_w, −K_p, −M_q, −N_r]`, N·s/m and N·m·s/rad.
    pub linear_damping: [f64; 6],
    /// Quadratic damping `[−X_u|u|, …, −N_r|r|]`, N·s²/m² and N·m·s²/rad².
    pub quadratic_damping: [f64; 6],
}

/// One thruster: where it is, which way a positive force pushes, its limits and its lag.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ThrusterConfig {
    /// Name, unique within the vehicle.
    pub name: String,
    /// Position r_i of the thruster in the body frame, m.
    pub position_m: [f64; 3],
    /// Unit direction d_i of the force on the vehicle for a positive thrust, body frame.
    pub direction: [f64; 3],
    /// Most negative force, N (≤ 0).
    pub min_thrust_n: f64,
    /// Most positive force, N (≥ 0).
    pub max_thrust_n: f64,
    /// First-order lag time constant τ from command to force, s (> 0).
    pub time_constant_s: f64,
}

impl ThrusterConfig {
    /// The force limited to `[min_thrust_n, max_thrust_n]`.
    pub fn saturate(&self, thrust_n: f64) -> f64 {
        thrust_n.clamp(self.min_thrust_n, self.max_thrust_n)
    }

    /// This thruster's column of the allocation matrix for a unit force:
    /// `[d; r × d]` (Fossen 2011 §12.3, the generalised force of a force d at r).
    pub fn wrench_per_newton(&self) -> Vector6<f64> {
        let d = Vector3::from(self.direction);
        let m = Vector3::from(self.position_m).cross(&d);
        Vector6::new(d.x, d.y, d.z, m.x, m.y, m.z)
    }
}

/// A validated, immutable vehicle: its parameters and the matrices derived from them
/// (M_RB, M_A, M⁻¹, the thruster allocation matrix B).
#[derive(Debug, Clone, PartialEq)]
pub struct VehicleModel {
    params: VehicleParams,
    mass_rb: Matrix6<f64>,
    mass_added: Matrix6<f64>,
    mass_inv: Matrix6<f64>,
    weight_n: f64,
    buoyancy_n: f64,
    allocation: Matrix6xX<f64>,
}

/// The skew-symmetric matrix S(a) with S(a)·b = a × b (Fossen 2011 Eq. 2.10).
pub fn skew(a: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -a.z, a.y, a.z, 0.0, -a.x, -a.y, a.x, 0.0)
}

/// The Coriolis–centripetal matrix of a symmetric inertia matrix `m` at velocity `nu`:
/// `C(ν) = [0, −S(M11ν1 + M12ν2); −S(M11ν1 + M12ν2), −S(M21ν1 + M22ν2)]`
/// (Fossen 2011 Thm 3.2, Eq. 3.46; the same form gives C_A from M_A, Eq. 6.43).
pub fn coriolis_from_inertia(m: &Matrix6<f64>, nu: &Vector6<f64>) -> Matrix6<f64> {
    let nu1 = nu.fixed_rows::<3>(0);
    let nu2 = nu.fixed_rows::<3>(3);
    let a = m.fixed_view::<3, 3>(0, 0) * nu1 + m.fixed_view::<3, 3>(0, 3) * nu2;
    let b = m.fixed_view::<3, 3>(3, 0) * nu1 + m.fixed_view::<3, 3>(3, 3) * nu2;
    let sa = skew(&a);
    let mut c = Matrix6::zeros();
    c.fixed_view_mut::<3, 3>(0, 3).copy_from(&(-sa));
    c.fixed_view_mut::<3, 3>(3, 0).copy_from(&(-sa));
    c.fixed_view_mut::<3, 3>(3, 3).copy_from(&(-skew(&b)));
    c
}

fn invalid(field: impl Into<String>, value: impl std::fmt::Display, reason: &str) -> VehicleError {
    VehicleError::InvalidModel {
        field: field.into(),
        value: value.to_string(),
        reason: reason.to_owned(),
    }
}

fn finite(field: &str, v: f64) -> Result<f64, VehicleError> {
    if v.is_finite() {
        Ok(v)
    } else {
        Err(invalid(field, v, "must be finite"))
    }
}

fn finite3(field: &str, v: [f64; 3]) -> Result<[f64; 3], VehicleError> {
    for (i, x) in v.iter().enumerate() {
        finite(&format!("{field}[{i}]"), *x)?;
    }
    Ok(v)
}

impl VehicleModel {
    /// The Girona 500 of UWSim (`vehicles/girona500.toml`, embedded: every number's source is
    /// cited there).
    pub fn girona500() -> Self {
        #[allow(clippy::expect_used)] // the embedded file is tested to parse
        Self::from_toml_str(GIRONA500_TOML, "girona500.toml (built in)")
            .expect("the built-in vehicles/girona500.toml is valid (tested)")
    }

    /// Validates `params` and derives the model's matrices.
    ///
    /// # Errors
    /// [`VehicleError::InvalidModel`] naming the field and value when a number is not finite,
    /// the mass, g, ρ, radius, a damping or added-mass coefficient or a time constant is out of
    /// range, the inertia is not symmetric or M_RB / M = M_RB + M_A is not positive definite,
    /// a thruster direction is not a unit vector, its limits do not bracket 0, or names repeat.
    pub fn new(params: VehicleParams) -> Result<Self, VehicleError> {
        let p = &params;
        if p.name.trim().is_empty() {
            return Err(invalid("name", "\"\"", "must not be empty"));
        }
        let g = finite("gravity_m_s2", p.gravity_m_s2)?;
        if g <= 0.0 {
            return Err(invalid("gravity_m_s2", g, "must be > 0"));
        }
        let rho = finite("water_density_kg_m3", p.water_density_kg_m3)?;
        if rho < 0.0 {
            return Err(invalid("water_density_kg_m3", rho, "must be ≥ 0"));
        }
        let rb = &p.rigid_body;
        let m = finite("rigid_body.mass_kg", rb.mass_kg)?;
        if m <= 0.0 {
            return Err(invalid("rigid_body.mass_kg", m, "must be > 0"));
        }
        let r_g = Vector3::from(finite3(
            "rigid_body.centre_of_gravity_m",
            rb.centre_of_gravity_m,
        )?);
        let mut inertia = Matrix3::zeros();
        for i in 0..3 {
            for j in 0..3 {
                inertia[(i, j)] = finite(
                    &format!("rigid_body.inertia_kg_m2[{i}][{j}]"),
                    rb.inertia_kg_m2[i][j],
                )?;
            }
        }
        let scale = inertia.abs().max().max(1e-12);
        for i in 0..3 {
            for j in (i + 1)..3 {
                if (inertia[(i, j)] - inertia[(j, i)]).abs() > 1e-9 * scale {
                    return Err(invalid(
                        format!("rigid_body.inertia_kg_m2[{i}][{j}]"),
                        inertia[(i, j)],
                        &format!(
                            "the inertia tensor must be symmetric ([{j}][{i}] is {})",
                            inertia[(j, i)]
                        ),
                    ));
                }
            }
        }
        let hs = &p.hydrostatics;
        let radius = finite(
            "hydrostatics.displaced_sphere_radius_m",
            hs.displaced_sphere_radius_m,
        )?;
        if radius < 0.0 {
            return Err(invalid(
                "hydrostatics.displaced_sphere_radius_m",
                radius,
                "must be ≥ 0",
            ));
        }
        finite3("hydrostatics.centre_of_buoyancy_m", hs.centre_of_buoyancy_m)?;
        let extra = finite("hydrostatics.extra_buoyancy_n", hs.extra_buoyancy_n)?;
        let hd = &p.hydrodynamics;
        for (name, values) in [
            ("added_mass", &hd.added_mass),
            ("linear_damping", &hd.linear_damping),
            ("quadratic_damping", &hd.quadratic_damping),
        ] {
            for (i, v) in values.iter().enumerate() {
                let field = format!("hydrodynamics.{name}[{i}]");
                if finite(&field, *v)? < 0.0 {
                    return Err(invalid(field, v, "must be ≥ 0 (Fossen's sign convention)"));
                }
            }
        }
        if p.thrusters.is_empty() {
            return Err(invalid(
                "thrusters",
                "[]",
                "a vehicle needs at least one thruster",
            ));
        }
        let mut thrusters = p.thrusters.clone();
        for (i, t) in thrusters.iter_mut().enumerate() {
            let f = |name: &str| format!("thrusters[{i}].{name}");
            if t.name.trim().is_empty() {
                return Err(invalid(f("name"), "\"\"", "must not be empty"));
            }
            if p.thrusters[..i].iter().any(|o| o.name == t.name) {
                return Err(invalid(f("name"), &t.name, "two thrusters have this name"));
            }
            finite3(&f("position_m"), t.position_m)?;
            let d = Vector3::from(finite3(&f("direction"), t.direction)?);
            if (d.norm() - 1.0).abs() > 1e-6 {
                return Err(invalid(
                    f("direction"),
                    format!("{:?} (norm {})", t.direction, d.norm()),
                    "must be a unit vector",
                ));
            }
            let d = d.normalize();
            t.direction = [d.x, d.y, d.z];
            let lo = finite(&f("min_thrust_n"), t.min_thrust_n)?;
            let hi = finite(&f("max_thrust_n"), t.max_thrust_n)?;
            if lo > 0.0 {
                return Err(invalid(f("min_thrust_n"), lo, "must be ≤ 0"));
            }
            if hi < 0.0 || hi <= lo {
                return Err(invalid(
                    f("max_thrust_n"),
                    hi,
                    "must be ≥ 0 and above min_thrust_n",
                ));
            }
            let tau = finite(&f("time_constant_s"), t.time_constant_s)?;
            if tau <= 0.0 {
                return Err(invalid(f("time_constant_s"), tau, "must be > 0"));
            }
        }

        // Fossen (2011) Eq. 3.44: M_RB = [m I, −m S(r_G); m S(r_G), I_b] (I_b about the origin).
        let mut mass_rb = Matrix6::zeros();
        mass_rb
            .fixed_view_mut::<3, 3>(0, 0)
            .copy_from(&(Matrix3::identity() * m));
        mass_rb
            .fixed_view_mut::<3, 3>(0, 3)
            .copy_from(&(-skew(&r_g) * m));
        mass_rb
            .fixed_view_mut::<3, 3>(3, 0)
            .copy_from(&(skew(&r_g) * m));
        mass_rb.fixed_view_mut::<3, 3>(3, 3).copy_from(&inertia);
        if mass_rb.cholesky().is_none() {
            return Err(invalid(
                "rigid_body.inertia_kg_m2",
                format!("{:?}", rb.inertia_kg_m2),
                "M_RB is not positive definite (the inertia about the centre of gravity, \
                 I_b + m·S(r_G)², must be positive definite)",
            ));
        }
        let mass_added = Matrix6::from_diagonal(&Vector6::from(hd.added_mass));
        let mass = mass_rb + mass_added;
        let Some(chol) = mass.cholesky() else {
            return Err(invalid(
                "hydrodynamics.added_mass",
                format!("{:?}", hd.added_mass),
                "M = M_RB + M_A is not positive definite",
            ));
        };
        let mass_inv = chol.inverse();
        let weight_n = m * g;
        let buoyancy_n = rho * g * 4.0 / 3.0 * std::f64::consts::PI * radius.powi(3) + extra;
        let columns: Vec<Vector6<f64>> = thrusters
            .iter()
            .map(ThrusterConfig::wrench_per_newton)
            .collect();
        let allocation = Matrix6xX::from_columns(&columns);
        let mut params = params;
        params.thrusters = thrusters;
        Ok(Self {
            params,
            mass_rb,
            mass_added,
            mass_inv,
            weight_n,
            buoyancy_n,
            allocation,
        })
    }

    /// The parameters the model was built from (thruster directions normalised).
    pub fn params(&self) -> &VehicleParams {
        &self.params
    }

    /// The vehicle's name.
    pub fn name(&self) -> &str {
        &self.params.name
    }

    /// The thrusters, in command order.
    pub fn thrusters(&self) -> &[ThrusterConfig] {
        &self.params.thrusters
    }

    /// Number of thrusters.
    pub fn thruster_count(&self) -> usize {
        self.params.thrusters.len()
    }

    /// Weight W = m·g, N.
    pub fn weight_n(&self) -> f64 {
        self.weight_n
    }

    /// Buoyancy B = ρ·g·(4/3)π r³ + extra, N.
    pub fn buoyancy_n(&self) -> f64 {
        self.buoyancy_n
    }

    /// Buoyancy margin B − W, N (> 0: the vehicle floats up).
    pub fn buoyancy_margin_n(&self) -> f64 {
        self.buoyancy_n - self.weight_n
    }

    /// Centre of gravity r_G, body frame, m.
    pub fn centre_of_gravity(&self) -> Vector3<f64> {
        Vector3::from(self.params.rigid_body.centre_of_gravity_m)
    }

    /// Centre of buoyancy r_B, body frame, m.
    pub fn centre_of_buoyancy(&self) -> Vector3<f64> {
        Vector3::from(self.params.hydrostatics.centre_of_buoyancy_m)
    }

    /// Rigid-body inertia matrix M_RB (Fossen 2011 Eq. 3.44).
    pub fn rigid_body_mass_matrix(&self) -> &Matrix6<f64> {
        &self.mass_rb
    }

    /// Added-mass matrix M_A (diagonal; Fossen 2011 §6.3.1).
    pub fn added_mass_matrix(&self) -> &Matrix6<f64> {
        &self.mass_added
    }

    /// The system inertia matrix M = M_RB + M_A (Fossen 2011 Eq. 7.190); symmetric positive
    /// definite by validation.
    pub fn mass_matrix(&self) -> Matrix6<f64> {
        self.mass_rb + self.mass_added
    }

    /// M⁻¹.
    pub fn mass_matrix_inverse(&self) -> &Matrix6<f64> {
        &self.mass_inv
    }

    /// Rigid-body Coriolis–centripetal matrix C_RB(ν) (Fossen 2011 Thm 3.2, Eq. 3.46).
    pub fn coriolis_rigid_body(&self, nu: &Vector6<f64>) -> Matrix6<f64> {
        coriolis_from_inertia(&self.mass_rb, nu)
    }

    /// Added-mass Coriolis–centripetal matrix C_A(ν_r) (Fossen 2011 Eq. 6.43), at the velocity
    /// relative to the water.
    pub fn coriolis_added_mass(&self, nu_r: &Vector6<f64>) -> Matrix6<f64> {
        coriolis_from_inertia(&self.mass_added, nu_r)
    }

    /// C(ν) = C_RB(ν) + C_A(ν), the whole Coriolis–centripetal matrix in still water. It is
    /// skew-symmetric, so νᵀC(ν)ν = 0.
    pub fn coriolis(&self, nu: &Vector6<f64>) -> Matrix6<f64> {
        self.coriolis_rigid_body(nu) + self.coriolis_added_mass(nu)
    }

    /// Damping D(ν_r) = D_L + diag(D_Q)·diag(|ν_r|) (Fossen 2011 §7.5, diagonal linear and
    /// quadratic damping), at the velocity relative to the water.
    pub fn damping(&self, nu_r: &Vector6<f64>) -> Matrix6<f64> {
        let hd = &self.params.hydrodynamics;
        Matrix6::from_fn(|i, j| {
            if i == j {
                hd.linear_damping[i] + hd.quadratic_damping[i] * nu_r[i].abs()
            } else {
                0.0
            }
        })
    }

    /// Restoring forces and moments g(η) for the attitude `world_from_body`: weight W at r_G
    /// and buoyancy B at r_B, `g = −[f_g + f_b; r_G × f_g + r_B × f_b]` with
    /// `f_g = Rᵀ[0, 0, W]ᵀ`, `f_b = −Rᵀ[0, 0, B]ᵀ` (Fossen 2011 Eqs. 4.3–4.6; equal to Eq. 4.6's
    /// Euler-angle form, without its singularity).
    pub fn restoring(&self, attitude: &UnitQuaternion<f64>) -> Vector6<f64> {
        let down = attitude.inverse_transform_vector(&Vector3::z());
        let f_g = down * self.weight_n;
        let f_b = -down * self.buoyancy_n;
        let force = f_g + f_b;
        let moment = self.centre_of_gravity().cross(&f_g) + self.centre_of_buoyancy().cross(&f_b);
        -Vector6::new(force.x, force.y, force.z, moment.x, moment.y, moment.z)
    }

    /// The body acceleration ν̇ of Fossen's model with a water current (Fossen 2011 Eq. 7.190
    /// with the relative-velocity terms of §10.3):
    ///
    /// `M_RB ν̇ + C_RB(ν)ν + M_A ν̇_r + C_A(ν_r)ν_r + D(ν_r)ν_r + g(η) = τ`,
    ///
    /// where `ν_r = ν − ν_c`, `ν_c = [Rᵀ v_c; 0]` for the current `current_ned` (m/s, NED),
    /// taken constant in NED, so `ν̇_c = [−ω × Rᵀ v_c; 0]`. `tau_body` is the body-frame wrench
    /// `[X Y Z K M N]` of thrusters and any external load (N, N·m).
    pub fn acceleration(
        &self,
        state: &VehicleState,
        tau_body: &Vector6<f64>,
        current_ned: &Vector3<f64>,
    ) -> Vector6<f64> {
        let nu = &state.velocity_body;
        let v_c = state.attitude.inverse_transform_vector(current_ned);
        let nu_c = Vector6::new(v_c.x, v_c.y, v_c.z, 0.0, 0.0, 0.0);
        let nu_r = nu - nu_c;
        let omega = Vector3::new(nu[3], nu[4], nu[5]);
        let vc_dot = -omega.cross(&v_c);
        let nu_c_dot = Vector6::new(vc_dot.x, vc_dot.y, vc_dot.z, 0.0, 0.0, 0.0);
        let rhs = tau_body
            - self.coriolis_rigid_body(nu) * nu
            - self.coriolis_added_mass(&nu_r) * nu_r
            - self.damping(&nu_r) * nu_r
            - self.restoring(&state.attitude)
            + self.mass_added * nu_c_dot;
        self.mass_inv * rhs
    }

    /// The thruster allocation matrix B (6 × thrusters): column i is `[d_i; r_i × d_i]`, so the
    /// body wrench of thrusts f is `τ = B f` (Fossen 2011 §12.3).
    pub fn allocation_matrix(&self) -> &Matrix6xX<f64> {
        &self.allocation
    }
}

/// The text of `vehicles/girona500.toml`.
pub const GIRONA500_TOML: &str = include_str!("../vehicles/girona500.toml");
