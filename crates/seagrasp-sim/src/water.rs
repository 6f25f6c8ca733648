//! Underwater image formation: the revised model of Akkaynak & Treibitz (CVPR 2018).
//!
//! For colour channel `c` and a surface at range `z` along the line of sight,
//!
//! ```text
//! I_c = J_c · exp(−β_c^D · z)  +  B_c^∞ · (1 − exp(−β_c^B · z))
//! ```
//!
//! where `J_c` is the radiance leaving the surface, `β_c^D` the attenuation coefficient of the
//! direct signal, `β_c^B` the backscatter coefficient (different from `β_c^D`, the point of
//! the revised model), and `B_c^∞` the veiling light. Light from the lamp to the surface is
//! attenuated with `β_c^D` too (seagrasp's addition for artificial lighting).
//!
//! Coefficients are per metre in (linear) R, G, B order. The presets follow Jerlov-type water:
//! pure-water absorption rises steeply towards red (≈0.35 m⁻¹ at 650 nm, ≈0.06 at 550 nm,
//! ≈0.02 at 450 nm; Pope & Fry 1997), and suspended particles add a roughly grey scattering
//! term that drives both attenuation and backscatter; `turbidity` scales that term.

use serde::{Deserialize, Serialize};

/// Water optical properties in the Akkaynak–Treibitz model (module docs).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WaterOptics {
    /// Direct-signal attenuation β^D per channel (R, G, B), 1/m.
    pub beta_d_per_m: [f64; 3],
    /// Backscatter coefficient β^B per channel (R, G, B), 1/m.
    pub beta_b_per_m: [f64; 3],
    /// Veiling light B^∞ per channel (linear, relative to a white diffuser lit by the lamp at
    /// 1 m).
    pub veiling_light: [f64; 3],
}

/// Pure-water absorption, R, G, B (1/m), the floor under every preset.
const PURE_WATER_ABSORPTION: [f64; 3] = [0.35, 0.06, 0.02];
/// Particle scattering per unit turbidity (R, G, B), 1/m: slightly stronger at short
/// wavelengths.
const PARTICLE_SCATTER: [f64; 3] = [0.30, 0.33, 0.36];

impl WaterOptics {
    /// Water with the given turbidity: 0 is a clean laboratory pool, 1 a murky harbour.
    /// β^D = absorption + 0.05 + turbidity · scatter, β^B = 0.04 + turbidity · scatter.
    pub fn with_turbidity(turbidity: f64) -> Self {
        let t = if turbidity.is_finite() {
            turbidity.max(0.0)
        } else {
            0.0
        };
        let mut beta_d = [0.0; 3];
        let mut beta_b = [0.0; 3];
        for c in 0..3 {
            beta_d[c] = PURE_WATER_ABSORPTION[c] + 0.05 + t * PARTICLE_SCATTER[c];
            beta_b[c] = 0.04 + t * PARTICLE_SCATTER[c];
        }
        Self {
            beta_d_per_m: beta_d,
            beta_b_per_m: beta_b,
            // Blue-green veiling light of a pool, brighter with more scatterers.
            veiling_light: [0.010 + 0.02 * t, 0.060 + 0.05 * t, 0.080 + 0.05 * t],
        }
    }

    /// This water with `added` more turbidity: every coefficient of
    /// [`Self::with_turbidity`] is affine in the turbidity, so adding its slope times `added`
    /// is exact (`with_turbidity(a).with_added_turbidity(b) == with_turbidity(a + b)` up to
    /// rounding). Negative or non-finite `added` adds nothing.
    pub fn with_added_turbidity(&self, added: f64) -> Self {
        let t = if added.is_finite() {
            added.max(0.0)
        } else {
            0.0
        };
        let mut w = *self;
        for (c, k) in PARTICLE_SCATTER.iter().enumerate() {
            w.beta_d_per_m[c] += t * k;
            w.beta_b_per_m[c] += t * k;
        }
        w.veiling_light[0] += 0.02 * t;
        w.veiling_light[1] += 0.05 * t;
        w.veiling_light[2] += 0.05 * t;
        w
    }

    /// A clean laboratory pool like NTNU's MC-lab (turbidity 0.05).
    pub fn pool() -> Self {
        Self::with_turbidity(0.05)
    }

    /// Coastal water (turbidity 0.5).
    pub fn coastal() -> Self {
        Self::with_turbidity(0.5)
    }

    /// Turbid harbour water (turbidity 1.5).
    pub fn turbid() -> Self {
        Self::with_turbidity(1.5)
    }

    /// Applies the image-formation model to a surface radiance `j` seen at `range_m`.
    pub fn observe(&self, j: [f64; 3], range_m: f64) -> [f64; 3] {
        let mut out = [0.0; 3];
        for c in 0..3 {
            let direct = j[c] * (-self.beta_d_per_m[c] * range_m).exp();
            let back = self.veiling_light[c] * (1.0 - (-self.beta_b_per_m[c] * range_m).exp());
            out[c] = direct + back;
        }
        out
    }

    /// Checks every coefficient is finite and non-negative; returns the bad field's name.
    pub fn invalid_field(&self) -> Option<(&'static str, f64)> {
        for (name, arr) in [
            ("beta_d_per_m", self.beta_d_per_m),
            ("beta_b_per_m", self.beta_b_per_m),
            ("veiling_light", self.veiling_light),
        ] {
            if let Some(v) = arr.iter().find(|v| !(v.is_finite() && **v >= 0.0)) {
                return Some((name, *v));
            }
        }
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn added_turbidity_is_the_same_as_more_turbidity() {
        let a = WaterOptics::with_turbidity(0.3).with_added_turbidity(0.5);
        let b = WaterOptics::with_turbidity(0.8);
        for c in 0..3 {
            assert!((a.beta_d_per_m[c] - b.beta_d_per_m[c]).abs() < 1e-12);
            assert!((a.beta_b_per_m[c] - b.beta_b_per_m[c]).abs() < 1e-12);
            assert!((a.veiling_light[c] - b.veiling_light[c]).abs() < 1e-12);
        }
        assert_eq!(
            WaterOptics::pool().with_added_turbidity(f64::NAN),
            WaterOptics::pool()
        );
    }

    #[test]
    fn observe_matches_hand_computation() {
        let w = WaterOptics {
            beta_d_per_m: [1.0, 0.5, 0.0],
            beta_b_per_m: [0.5, 1.0, 2.0],
            veiling_light: [0.2, 0.4, 0.6],
        };
        let i = w.observe([1.0, 1.0, 1.0], 2.0);
        let e = |x: f64| (-x).exp();
        assert!((i[0] - (e(2.0) + 0.2 * (1.0 - e(1.0)))).abs() < 1e-12);
        assert!((i[1] - (e(1.0) + 0.4 * (1.0 - e(2.0)))).abs() < 1e-12);
        assert!((i[2] - (1.0 + 0.6 * (1.0 - e(4.0)))).abs() < 1e-12);
    }

    #[test]
    fn far_away_everything_is_veiling_light() {
        let w = WaterOptics::coastal();
        let i = w.observe([0.9, 0.1, 0.5], 1e3);
        for (got, veil) in i.iter().zip(w.veiling_light) {
            assert!((got - veil).abs() < 1e-9);
        }
    }

    #[test]
    fn turbidity_raises_coefficients() {
        let a = WaterOptics::pool();
        let b = WaterOptics::turbid();
        for c in 0..3 {
            assert!(b.beta_d_per_m[c] > a.beta_d_per_m[c]);
            assert!(b.beta_b_per_m[c] > a.beta_b_per_m[c]);
        }
        // Red is attenuated most in clean water.
        assert!(a.beta_d_per_m[0] > a.beta_d_per_m[1] && a.beta_d_per_m[1] > a.beta_d_per_m[2]);
    }
}
