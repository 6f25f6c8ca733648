//! §4.1.5 of paper 2: the elliptic cones of the operating steps.

use super::*;
use crate::CalibError;
use seagrasp_scanner::cone::ConeFitConfig;
use seagrasp_scanner::{ConeTable, Scanner, ScannerModel, StepRange};
use std::time::Instant;

// ---------------------------------------------------------------------------------------------
// §4.1.5

/// §4.1.5: one elliptic cone per step of `steps`, fitted to points sampled on the calibrated
/// model's laser rays in water (Eqs. 1–2, [`ConeTable::fit_steps`]); in parallel. With the
/// truth, the report scores the cones against the **true** light: the offset of points sampled
/// on the true rays (0.4–1.2 m) from the calibrated cones.
///
/// # Errors
/// [`CalibError::Scanner`] when a cone cannot be fitted.
pub fn fit_cones(
    model: &ScannerModel,
    steps: &StepRange,
    config: &ConeFitConfig,
    truth: Option<&ScannerModel>,
) -> Result<(ConeTable, StepReport), CalibError> {
    let t0 = Instant::now();
    let scanner = Scanner::new(*model)?;
    let fitted = ConeTable::fit_steps(&scanner, steps, config)?;
    let n_pts: usize = fitted.iter().map(|f| f.2.points).sum();
    let sq: f64 = fitted
        .iter()
        .map(|f| f.2.rms_m * f.2.rms_m * f.2.points as f64)
        .sum();
    let mut errors = Vec::new();
    if let Some(t) = truth {
        let ts = Scanner::new(*t)?;
        let (a0, a1) = ts.alpha_range();
        let mut esq = 0.0;
        let mut en = 0usize;
        let mut worst: f64 = 0.0;
        for f in fitted.iter().step_by(15) {
            for k in 0..9 {
                let alpha = a0 + (a1 - a0) * (0.1 + 0.8 * f64::from(k) / 8.0);
                let Ok(p) = ts.trace_laser(f.0, alpha) else {
                    continue;
                };
                for j in 0..5 {
                    let q = p.in_water().at(0.4 + 0.2 * f64::from(j));
                    let e = f.1.offset(&q);
                    esq += e * e;
                    en += 1;
                    worst = worst.max(e.abs());
                }
            }
        }
        if en > 0 {
            errors.push(ParameterError {
                name: "true_light_to_cone_rms_mm (0.4-1.2 m)".to_owned(),
                estimate: 0.0,
                truth: 0.0,
                error: (esq / en as f64).sqrt() * 1e3,
            });
            errors.push(ParameterError {
                name: "true_light_to_cone_max_mm".to_owned(),
                estimate: 0.0,
                truth: 0.0,
                error: worst * 1e3,
            });
        }
    }
    let report = StepReport {
        section: "4.1.5",
        name: "elliptic cones, one per operating step (Eqs. 1-2)",
        residual_name: "rms_cone_fit_mm",
        residual: (sq / n_pts.max(1) as f64).sqrt() * 1e3,
        initial_residual: None,
        observations: n_pts,
        views_used: fitted.len(),
        rejected: Vec::new(),
        errors,
        time_s: t0.elapsed().as_secs_f64(),
    };
    Ok((ConeTable::from_fitted(fitted), report))
}
