//! χ² quantiles for the Mahalanobis gates: the normalised innovation squared `νᵀ S⁻¹ ν` of a
//! consistent filter is χ²-distributed with as many degrees of freedom as the measurement has
//! (Bar-Shalom, Li, Kirubarajan, *Estimation with Applications to Tracking and Navigation*,
//! 2001, §5.4), so a measurement whose NIS exceeds the quantile at probability `p` is rejected.
//!
//! The CDF is the regularised lower incomplete gamma function `P(k/2, x/2)` by its power series
//! (Numerical Recipes §6.2, `gser`), inverted by bisection.

/// The χ² CDF with `dof` degrees of freedom at `x` (0 for `x ≤ 0`).
pub fn cdf(dof: u32, x: f64) -> f64 {
    if x <= 0.0 || dof == 0 {
        return 0.0;
    }
    let a = 0.5 * f64::from(dof);
    let y = 0.5 * x;
    // Σ yⁿ / (a (a+1) … (a+n)), then × yᵃ e^{−y} / Γ(a).
    let mut term = 1.0 / a;
    let mut sum = term;
    let mut n = 1.0;
    while n < 10_000.0 {
        term *= y / (a + n);
        sum += term;
        if term < sum * 1e-16 {
            break;
        }
        n += 1.0;
    }
    let log = a * y.ln() - y - ln_gamma_half_integer(a);
    (sum * log.exp()).clamp(0.0, 1.0)
}

/// ln Γ(a) for `a` a positive multiple of ½ (Γ(½) = √π, Γ(1) = 1, Γ(a+1) = a Γ(a)).
fn ln_gamma_half_integer(a: f64) -> f64 {
    let (mut x, mut acc) = if (a.fract() - 0.5).abs() < 1e-12 {
        (0.5, 0.5 * std::f64::consts::PI.ln())
    } else {
        (1.0, 0.0)
    };
    while x < a - 1e-12 {
        acc += x.ln();
        x += 1.0;
    }
    acc
}

/// The χ² quantile: the `x` with `cdf(dof, x) = p`, for `p` in (0, 1) and `dof ≥ 1`; `None`
/// otherwise.
pub fn quantile(dof: u32, p: f64) -> Option<f64> {
    if dof == 0 || !(p > 0.0 && p < 1.0) {
        return None;
    }
    let (mut lo, mut hi) = (0.0_f64, 1.0_f64);
    while cdf(dof, hi) < p {
        hi *= 2.0;
        if hi > 1e6 {
            return None;
        }
    }
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if cdf(dof, mid) < p {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    Some(0.5 * (lo + hi))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantiles_match_tables() {
        // Standard χ² tables.
        let cases = [
            (1, 0.95, 3.841),
            (2, 0.95, 5.991),
            (3, 0.95, 7.815),
            (1, 0.999, 10.828),
            (2, 0.999, 13.816),
            (3, 0.999, 16.266),
            (3, 0.05, 0.352),
        ];
        for (k, p, x) in cases {
            let q = quantile(k, p).unwrap_or(f64::NAN);
            assert!((q - x).abs() < 2e-3, "k {k} p {p}: {q} vs {x}");
        }
        assert_eq!(quantile(2, 1.0), None);
        assert_eq!(quantile(0, 0.5), None);
    }
}
