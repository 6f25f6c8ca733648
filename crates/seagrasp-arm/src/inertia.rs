//! Inertial and hydrostatic data of an arm's links: mass, centre of mass, rotational inertia,
//! displaced volume and centre of buoyancy, each attached to one DH frame.
//!
//! Kept apart from [`ArmModel`] (the kinematic model, whose struct other crates build by hand)
//! but read from the same TOML file (the optional `[[links]]` section, see
//! [`ArmModel::from_toml_str_with_inertia`]). Used by the recursive Newton–Euler algorithm of
//! [`crate::dynamics`].

use nalgebra::Vector3;

use crate::{ArmError, ArmModel};

/// One rigid body of the arm, attached to DH frame `frame` (it moves with that frame).
///
/// All vectors are in the coordinates of DH frame `frame` (`T_0^frame` of Eq. (15) of paper 1),
/// SI units. Buoyancy is `ρ·g·displaced_volume_m3` acting upwards (world −z in NED) at `cob_m`
/// (Archimedes); the weight `mass_kg·g` acts downwards at `com_m`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LinkInertia {
    /// The DH frame the body is fixed to, `0..=rows` (0 = the arm base, fixed to the vehicle).
    pub frame: usize,
    /// Mass in air, kg.
    pub mass_kg: f64,
    /// Centre of mass, metres, frame coordinates.
    pub com_m: Vector3<f64>,
    /// Principal moments of inertia about the centre of mass along the frame's axes, kg·m²
    /// (the inertia tensor is `diag(inertia_kg_m2)` in frame axes).
    pub inertia_kg_m2: Vector3<f64>,
    /// Volume of water the body displaces, m³.
    pub displaced_volume_m3: f64,
    /// Centre of buoyancy (centroid of the displaced volume), metres, frame coordinates.
    pub cob_m: Vector3<f64>,
}

/// The inertial and hydrostatic description of an arm: one [`LinkInertia`] per rigid body
/// (several bodies may share a frame).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ArmInertia {
    /// The bodies, in any order.
    pub links: Vec<LinkInertia>,
}

impl ArmInertia {
    /// The ECA/CSIP Light-Weight ARM 5E's mass distribution, a **seagrasp assumption** built
    /// on the one measured datum: the whole arm weighs 29 kg in air and 12 kg in water (paper 2,
    /// §3.3.2), so it displaces 17 kg of water, 0.017 m³ of fresh water (ρ = 1000 kg/m³).
    ///
    /// The 29 kg are shared roughly in proportion to link length, with the motor housings at
    /// the base and the slew and the steel claw at the end (frames of
    /// [`ArmModel::eca_arm5e`]):
    ///
    /// | body (URDF link) | frame | mass kg | displaced m³ | in water kg | CoM (frame coords) |
    /// | --- | --- | --- | --- | --- | --- |
    /// | base housing (`part0`) | 0 | 3.0 | 0.0020 | 1.0 | (0, 0, 0.05) |
    /// | slew (`part1`) | 1 | 4.0 | 0.0025 | 1.5 | (−0.047, −0.06, 0) |
    /// | upper arm (`part2`) | 2 | 10.0 | 0.0062 | 3.8 | (−0.2214, 0, 0), mid-link |
    /// | forearm (`part3`) | 3 | 7.0 | 0.0043 | 2.7 | (−0.0385, 0, 0.16), mid-link |
    /// | wrist and claw (`part4_*`) | 4 | 5.0 | 0.0020 | 3.0 | (0, 0, 0.05); CoB (0, 0, 0.03) |
    ///
    /// Centres of buoyancy equal the centres of mass except for the wrist and claw, whose dense
    /// jaws put the CoM beyond the CoB. Inertias are those of uniform rods and cylinders of the
    /// link's length (m·L²/12 across, m·r²/2 along, r = 5 cm).
    pub fn eca_arm5e() -> Self {
        let link =
            |frame, mass_kg, com: [f64; 3], inertia: [f64; 3], vol, cob: [f64; 3]| LinkInertia {
                frame,
                mass_kg,
                com_m: Vector3::from(com),
                inertia_kg_m2: Vector3::from(inertia),
                displaced_volume_m3: vol,
                cob_m: Vector3::from(cob),
            };
        Self {
            links: vec![
                link(
                    0,
                    3.0,
                    [0.0, 0.0, 0.05],
                    [0.008; 3],
                    0.0020,
                    [0.0, 0.0, 0.05],
                ),
                link(
                    1,
                    4.0,
                    [-0.047, -0.06, 0.0],
                    [0.01; 3],
                    0.0025,
                    [-0.047, -0.06, 0.0],
                ),
                link(
                    2,
                    10.0,
                    [-0.2214, 0.0, 0.0],
                    [0.0125, 0.163, 0.163],
                    0.0062,
                    [-0.2214, 0.0, 0.0],
                ),
                link(
                    3,
                    7.0,
                    [-0.0385, 0.0, 0.16],
                    [0.0597, 0.0597, 0.0088],
                    0.0043,
                    [-0.0385, 0.0, 0.16],
                ),
                link(
                    4,
                    5.0,
                    [0.0, 0.0, 0.05],
                    [0.0125, 0.0125, 0.00625],
                    0.0020,
                    [0.0, 0.0, 0.03],
                ),
            ],
        }
    }

    /// Total mass in air, kg.
    pub fn total_mass_kg(&self) -> f64 {
        self.links.iter().map(|l| l.mass_kg).sum()
    }

    /// Total displaced volume, m³.
    pub fn total_displaced_volume_m3(&self) -> f64 {
        self.links.iter().map(|l| l.displaced_volume_m3).sum()
    }

    /// Checks the data against `model`: frames within `0..=rows`, every number finite, masses,
    /// volumes and moments `≥ 0`, and the moments physically realisable (each at most the sum
    /// of the other two). Errors are [`ArmError::InvalidModel`] with fields in TOML notation
    /// (`links[2].mass_kg`).
    pub fn validate(&self, model: &ArmModel) -> Result<(), ArmError> {
        let invalid = |field: String, value: String, reason: String| ArmError::InvalidModel {
            field,
            value,
            reason,
        };
        for (i, l) in self.links.iter().enumerate() {
            if l.frame > model.max_frame() {
                return Err(invalid(
                    format!("links[{i}].frame"),
                    l.frame.to_string(),
                    format!(
                        "frame index out of range: the arm has frames 0..={}",
                        model.max_frame()
                    ),
                ));
            }
            let scalars = [
                ("mass_kg", l.mass_kg),
                ("displaced_volume_m3", l.displaced_volume_m3),
            ];
            for (name, v) in scalars {
                if !v.is_finite() || v < 0.0 {
                    return Err(invalid(
                        format!("links[{i}].{name}"),
                        v.to_string(),
                        "must be finite and >= 0".to_owned(),
                    ));
                }
            }
            let vectors = [
                ("com_m", l.com_m),
                ("cob_m", l.cob_m),
                ("inertia_kg_m2", l.inertia_kg_m2),
            ];
            for (name, v) in vectors {
                if let Some(k) = v.iter().position(|x| !x.is_finite()) {
                    return Err(invalid(
                        format!("links[{i}].{name}[{k}]"),
                        v[k].to_string(),
                        "must be a finite number".to_owned(),
                    ));
                }
            }
            let m = l.inertia_kg_m2;
            let tol = 1e-12 * (m.x.abs() + m.y.abs() + m.z.abs());
            for k in 0..3 {
                let others = m[(k + 1) % 3] + m[(k + 2) % 3];
                if m[k] < 0.0 || m[k] > others + tol {
                    return Err(invalid(
                        format!("links[{i}].inertia_kg_m2[{k}]"),
                        m[k].to_string(),
                        format!(
                            "principal moments must be >= 0 and each at most the sum of the other two (here {others})"
                        ),
                    ));
                }
            }
        }
        Ok(())
    }
}
