//! Branch-free, libm-free `exp`, `ln` and `floor` for the per-pixel loops, so they vectorise.

/// `eˣ` for `x` ≤ 88, flushed to 0 below −80 (absolute error < e⁻⁸⁰ ≈ 1.8e-35 there; it keeps
/// subnormal numbers, which are slow, out of the products that use it), branch-free and
/// without a libm call so that it vectorises: `eˣ = 2ⁿ 2ᶠ` with `t = x log₂e`, `n = round(t)`,
/// `f = t − n` ∈ [−½, ½], and a degree-5 minimax polynomial for `2ᶠ` (relative error 2.3e-7 in
/// `f32` arithmetic; coefficients fitted for this function). Rounding `t` adds up to
/// |t| · 2⁻²⁴ ln 2 relative: the total stays below 1e-6 for |x| ≤ 10 (every range the pool
/// produces) and below 6e-6 down to −80 (unit test `exp_approx_matches_exp`). The 1 mm range
/// look-up table it replaces was off by up to β · 0.5 mm (≈ 1e-4 relative).
#[inline]
pub(super) fn exp_approx(x: f32) -> f32 {
    // 1.5 · 2²³: adding it rounds to the nearest integer and leaves it in the low mantissa bits.
    const MAGIC: f32 = 12_582_912.0;
    let keep = if x >= -80.0 { 1.0 } else { 0.0 };
    let t = x.clamp(-80.0, 88.0) * std::f32::consts::LOG2_E;
    let tm = t + MAGIC;
    let n = tm - MAGIC;
    let ni = tm.to_bits() as i32 - MAGIC.to_bits() as i32;
    let f = t - n;
    let p = ((((1.327_647_1e-3 * f + 9.675_542e-3) * f + 5.550_713e-2) * f + 2.402_212e-1) * f
        + 6.931_469_4e-1)
        * f
        + 1.000_000_1;
    p * f32::from_bits(((ni + 127) << 23) as u32) * keep
}

/// `ln x` for finite `x` > 0 (values below 1e-30, zero included, are taken as 1e-30), branch-free
/// and without a libm call: `x = m 2ᵉ` with `m` ∈ [√½, √2), `ln m = 2 atanh u`,
/// `u = (m − 1)/(m + 1)`, |u| ≤ 0.172, by its series to `u⁹` (truncation < 1e-9). Error
/// ≤ 1.2e-7 (absolute where |ln x| ≤ 1, relative beyond), and the specular powers
/// `x^s = exp(s ln x)` built from it have relative error ≤ 3e-6 wherever `x^s` ≥ 1e-6, for
/// the scene shininesses 1, 30 and 60 (unit test `ln_approx_matches_ln_and_gives_accurate_powers`).
#[inline]
pub(super) fn ln_approx(x: f32) -> f32 {
    let bits = x.max(1e-30).to_bits();
    let e = (bits >> 23) as i32 - 127;
    let m = f32::from_bits((bits & 0x007f_ffff) | 0x3f80_0000);
    let big = m > std::f32::consts::SQRT_2;
    let m = if big { 0.5 * m } else { m };
    let e = if big { e + 1 } else { e };
    let u = (m - 1.0) / (m + 1.0);
    let u2 = u * u;
    let s = (((u2 * (1.0 / 9.0) + 1.0 / 7.0) * u2 + 1.0 / 5.0) * u2 + 1.0 / 3.0) * u2 + 1.0;
    2.0 * u * s + e as f32 * std::f32::consts::LN_2
}

/// `floor(x)` as an integer for |x| < 2²², branch-free and vectorisable (x86-64's baseline
/// has no SSE4.1 `roundps`, `f32::floor` is a libm call there, and `as i32` saturates, which
/// does not vectorise): adding 1.5 · 2²³ rounds to the nearest integer and leaves it in the
/// low mantissa bits; one is subtracted where that rounded up.
#[inline]
pub(super) fn floor_i32(x: f32) -> i32 {
    const MAGIC: f32 = 12_582_912.0;
    let t = x + MAGIC;
    let rounded = t - MAGIC;
    (t.to_bits() as i32 - MAGIC.to_bits() as i32) - i32::from(rounded > x)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn floor_i32_matches_floor() {
        for x in [
            -2.5f32,
            -2.0,
            -0.1,
            -0.0,
            0.0,
            0.3,
            0.5,
            1.5,
            1.0,
            7.9,
            -1e6 - 0.5,
            4e6,
        ] {
            assert_eq!(floor_i32(x), x.floor() as i32, "{x}");
        }
    }

    #[test]
    fn exp_approx_matches_exp() {
        // Over every argument the shading uses (−β r ≤ 0; down to the flush at −80) and a bit
        // above zero, against f64 `exp`.
        let (mut worst_pool, mut worst) = (0.0f64, 0.0f64);
        let n = 400_000;
        for i in 0..=n {
            let x = -80.0 + 83.0 * f64::from(i) / f64::from(n);
            let x32 = x as f32;
            let exact = f64::from(x32).exp();
            let rel = (f64::from(exp_approx(x32)) / exact - 1.0).abs();
            worst = worst.max(rel);
            if x32.abs() <= 10.0 {
                worst_pool = worst_pool.max(rel);
            }
        }
        eprintln!("exp_approx: max relative error {worst_pool:e} (|x| ≤ 10), {worst:e} (all)");
        assert!(worst_pool < 1e-6, "max relative error {worst_pool:e}");
        assert!(worst < 6e-6, "max relative error {worst:e}");
        assert!((exp_approx(0.0) - 1.0).abs() < 2e-7);
        // Below −80: flushed to zero.
        assert_eq!(exp_approx(-80.5), 0.0);
        assert_eq!(exp_approx(f32::NEG_INFINITY), 0.0);
    }

    #[test]
    fn ln_approx_matches_ln_and_gives_accurate_powers() {
        let mut worst = 0.0f64;
        let n = 200_000;
        for i in 1..=n {
            // 1e-6 … 1 (the range of n·h), log-spaced.
            let x = (10f64.powf(-6.0 * f64::from(i) / f64::from(n))) as f32;
            // Absolute error near 1, relative error further out.
            let exact = f64::from(x).ln();
            let err = (f64::from(ln_approx(x)) - exact).abs() / exact.abs().max(1.0);
            worst = worst.max(err);
        }
        eprintln!("ln_approx: max error {worst:e}");
        assert!(
            worst < 2e-7,
            "max error (absolute, relative beyond |ln x| = 1) {worst:e}"
        );
        assert_eq!(ln_approx(1.0), 0.0);
        assert!(ln_approx(0.0) < -69.0);
        assert_eq!(exp_approx(30.0 * ln_approx(0.0)), 0.0);
        // Specular powers as the shading evaluates them, for the shininesses of the scene
        // materials, where the lobe is not negligible (x^s ≥ 1e-6).
        for s in [1.0f32, 30.0, 60.0] {
            let mut worst = 0.0f64;
            for i in 0..=n {
                let x = (f64::from(i) / f64::from(n)) as f32;
                let exact = f64::from(x).powf(f64::from(s));
                if exact >= 1e-6 {
                    let approx = f64::from(exp_approx(s * ln_approx(x)));
                    worst = worst.max((approx / exact - 1.0).abs());
                }
            }
            eprintln!("x^{s}: max relative error {worst:e}");
            assert!(worst < 1e-5, "shininess {s}: max relative error {worst:e}");
        }
    }
}
