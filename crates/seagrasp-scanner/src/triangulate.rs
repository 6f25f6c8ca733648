//! Triangulation of a laser detection (paper 2, §3.1 and §4.1.4–4.1.5), two ways:
//!
//! * (a) [`triangulate_ray_ray`]: the refracted camera ray `r_{u,2}` and the laser ray
//!   `r_{α,3}` of the detection's mirror step; only one `α` makes them meet, found by
//!   minimising the distance between the two rays over `α`. The distance between two lines
//!   is the absolute value of their *signed* distance `(o_l − o_c)·(d_c × d_l)/|d_c × d_l|`,
//!   which changes sign as the laser ray sweeps across the camera ray, so its minimum (zero)
//!   is bracketed on a grid over the aperture and polished with Brent's method.
//! * (b) [`ConeTable`]: the elliptic cone of each step (§4.1.5, Eqs. 1–2) and the closed-form
//!   ray–cone intersection.

use crate::cone::{ConeFitConfig, ConeFitStats, EllipticCone};
use crate::model::{Scanner, StepRange};
use crate::ScannerError;
use rayon::prelude::*;
use seagrasp_geometry::{Point3, Ray};

/// A triangulated point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Triangulated {
    /// The point in `{C}`, metres.
    pub point: Point3,
    /// The laser ray angle `α` that lit it (method (a) only).
    pub alpha_rad: Option<f64>,
    /// Distance between the camera ray and the laser ray or surface at the solution, metres.
    pub gap_m: f64,
}

/// Signed distance between the camera line and the laser line of `α`, and the midpoint of
/// their closest points.
fn signed_gap(
    scanner: &Scanner,
    step: i32,
    camera: &Ray,
    alpha: f64,
) -> Result<(f64, Point3), ScannerError> {
    let laser = *scanner.trace_laser(step, alpha)?.in_water();
    let n = camera.direction.cross(&laser.direction);
    let nn = n.norm();
    if nn < 1e-12 {
        return Err(ScannerError::Degenerate {
            what: "ray–ray triangulation",
            reason: format!("camera and laser rays are parallel at α = {alpha} rad"),
        });
    }
    let w = laser.origin - camera.origin;
    let g = w.dot(&n) / nn;
    // Closest points: solve for s (camera) and t (laser).
    let (dc, dl) = (camera.direction.into_inner(), laser.direction.into_inner());
    let b = dc.dot(&dl);
    let (e, f) = (dc.dot(&w), dl.dot(&w));
    let den = 1.0 - b * b;
    let s = (e - b * f) / den;
    let t = (b * e - f) / den;
    let mid = Point3::from((camera.at(s).coords + laser.at(t).coords) / 2.0);
    Ok((g, mid))
}

/// Method (a): triangulates the camera ray `r_{u,2}` (in water, `{C}`) against the laser rays
/// of `step`, minimising the ray–ray distance over `α` (module docs).
///
/// # Errors
/// [`ScannerError::NoLaserRay`] when no `α` in the aperture brings the rays together;
/// tracing errors of the laser path.
pub fn triangulate_ray_ray(
    scanner: &Scanner,
    step: i32,
    camera: &Ray,
) -> Result<Triangulated, ScannerError> {
    const GRID: usize = 12;
    let (a0, a1) = scanner.alpha_range();
    let mut prev: Option<(f64, f64)> = None;
    let mut best_abs = f64::INFINITY;
    for i in 0..=GRID {
        let a = a0 + (a1 - a0) * i as f64 / GRID as f64;
        let (g, _) = signed_gap(scanner, step, camera, a)?;
        best_abs = best_abs.min(g.abs());
        if let Some((pa, pg)) = prev {
            if pg == 0.0 || pg.signum() != g.signum() {
                let alpha = brent(
                    |x| signed_gap(scanner, step, camera, x).map(|r| r.0),
                    pa,
                    a,
                    pg,
                    g,
                )?;
                let (g, point) = signed_gap(scanner, step, camera, alpha)?;
                // Behind the camera port is no solution.
                if (point - camera.origin).dot(&camera.direction) <= 0.0 {
                    break;
                }
                return Ok(Triangulated {
                    point,
                    alpha_rad: Some(alpha),
                    gap_m: g.abs(),
                });
            }
        }
        prev = Some((a, g));
    }
    Err(ScannerError::NoLaserRay {
        step,
        distance_m: best_abs,
    })
}

/// Brent's root finder on a bracket `[a, b]` with `f(a) = fa`, `f(b) = fb` of opposite signs,
/// to `|Δα| ≤ 1e-15` rad. Hand-written: a dozen lines, and the function is fallible.
fn brent(
    f: impl Fn(f64) -> Result<f64, ScannerError>,
    mut a: f64,
    mut b: f64,
    mut fa: f64,
    mut fb: f64,
) -> Result<f64, ScannerError> {
    if fa == 0.0 {
        return Ok(a);
    }
    if fb == 0.0 {
        return Ok(b);
    }
    let (mut c, mut fc) = (a, fa);
    let mut d = b - a;
    let mut e = d;
    for _ in 0..100 {
        if fb.signum() == fc.signum() {
            c = a;
            fc = fa;
            d = b - a;
            e = d;
        }
        if fc.abs() < fb.abs() {
            a = b;
            b = c;
            c = a;
            fa = fb;
            fb = fc;
            fc = fa;
        }
        let tol = 2.0 * f64::EPSILON * b.abs() + 1e-15;
        let m = 0.5 * (c - b);
        if m.abs() <= tol || fb == 0.0 {
            return Ok(b);
        }
        if e.abs() >= tol && fa.abs() > fb.abs() {
            let s = fb / fa;
            let (mut p, mut q);
            if a == c {
                p = 2.0 * m * s;
                q = 1.0 - s;
            } else {
                let qq = fa / fc;
                let r = fb / fc;
                p = s * (2.0 * m * qq * (qq - r) - (b - a) * (r - 1.0));
                q = (qq - 1.0) * (r - 1.0) * (s - 1.0);
            }
            if p > 0.0 {
                q = -q;
            } else {
                p = -p;
            }
            if 2.0 * p < (3.0 * m * q - (tol * q).abs()).min((e * q).abs()) {
                e = d;
                d = p / q;
            } else {
                d = m;
                e = m;
            }
        } else {
            d = m;
            e = m;
        }
        a = b;
        fa = fb;
        b += if d.abs() > tol { d } else { tol.copysign(m) };
        fb = f(b)?;
    }
    Ok(b)
}

/// Method (b): one fitted elliptic cone per mirror step, and triangulation by ray–cone
/// intersection in closed form.
#[derive(Debug, Clone)]
pub struct ConeTable {
    steps: Vec<i32>,
    cones: Vec<EllipticCone>,
    stats: Vec<ConeFitStats>,
}

impl ConeTable {
    /// Fits the cone of every step of `range` (§4.1.5, Eqs. 1–2, [`EllipticCone::fit_step`]):
    /// the table of [`ConeTable::fit_steps`]. Its per-step fit statistics are
    /// [`ConeTable::stats`].
    ///
    /// # Errors
    /// [`ScannerError::ConeFit`] (or [`ScannerError::InvalidArgument`] for a bad `config`) for
    /// the first step of `range` that cannot be fitted.
    pub fn fit(
        scanner: &Scanner,
        range: &StepRange,
        config: &ConeFitConfig,
    ) -> Result<Self, ScannerError> {
        Self::fit_steps(scanner, range, config).map(Self::from_fitted)
    }

    /// Fits the cone of every step of `range` (§4.1.5, [`EllipticCone::fit_step`]) in parallel
    /// (rayon), each step independently: the result is the same as fitting them one after the
    /// other. Returns `(step, cone, fit statistics)` in the order of [`StepRange::steps`]; give
    /// it to [`ConeTable::from_fitted`] for the table.
    ///
    /// # Errors
    /// [`ScannerError::ConeFit`] (or [`ScannerError::InvalidArgument`] for a bad `config`) for
    /// the first step of `range` that cannot be fitted.
    pub fn fit_steps(
        scanner: &Scanner,
        range: &StepRange,
        config: &ConeFitConfig,
    ) -> Result<Vec<(i32, EllipticCone, ConeFitStats)>, ScannerError> {
        let steps: Vec<i32> = range.steps().collect();
        let fits: Vec<Result<(i32, EllipticCone, ConeFitStats), ScannerError>> = steps
            .par_iter()
            .map(|&s| EllipticCone::fit_step(scanner, s, config).map(|(c, st)| (s, c, st)))
            .collect();
        fits.into_iter().collect()
    }

    /// A table from already fitted cones (any order; duplicate steps keep the last).
    pub fn from_fitted(mut fitted: Vec<(i32, EllipticCone, ConeFitStats)>) -> Self {
        fitted.sort_by_key(|f| f.0);
        fitted.dedup_by_key(|f| f.0);
        Self {
            steps: fitted.iter().map(|f| f.0).collect(),
            cones: fitted.iter().map(|f| f.1).collect(),
            stats: fitted.iter().map(|f| f.2).collect(),
        }
    }

    /// The cone of `step`.
    ///
    /// # Errors
    /// [`ScannerError::NoConeForStep`].
    pub fn cone(&self, step: i32) -> Result<&EllipticCone, ScannerError> {
        match self.steps.binary_search(&step) {
            Ok(i) => Ok(&self.cones[i]),
            Err(_) => Err(ScannerError::NoConeForStep {
                step,
                first: self.steps.first().copied().unwrap_or(0),
                last: self.steps.last().copied().unwrap_or(0),
            }),
        }
    }

    /// Fit statistics per step, in step order.
    pub fn stats(&self) -> impl Iterator<Item = (i32, &ConeFitStats)> {
        self.steps.iter().copied().zip(&self.stats)
    }

    /// Largest RMS and largest maximum residual over all steps, metres.
    pub fn worst_residual(&self) -> (f64, f64) {
        self.stats.iter().fold((0.0f64, 0.0f64), |(r, m), s| {
            (r.max(s.rms_m), m.max(s.max_m))
        })
    }

    /// Method (b): intersects the camera ray `r_{u,2}` with the cone of `step`.
    ///
    /// # Errors
    /// [`ScannerError::NoConeForStep`], [`ScannerError::MissesCone`].
    pub fn triangulate(&self, step: i32, camera: &Ray) -> Result<Triangulated, ScannerError> {
        let cone = self.cone(step)?;
        let (_, point) = cone
            .intersect_ray(camera)
            .ok_or(ScannerError::MissesCone { step })?;
        Ok(Triangulated {
            point,
            alpha_rad: None,
            gap_m: cone.offset(&point).abs(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::ScannerModel;
    use seagrasp_geometry::Point2;

    fn scanner() -> Scanner {
        Scanner::new(ScannerModel::default()).unwrap()
    }

    /// A point on a laser ray, seen by the camera: pixel by forward projection, camera ray by
    /// backward trace.
    fn seen(s: &Scanner, step: i32, alpha: f64, t: f64) -> (Point3, Ray) {
        let p = s.trace_laser(step, alpha).unwrap().in_water().at(t);
        let px = s.project_water_point(&p).unwrap();
        assert!(s.camera().contains(&px), "{px} outside the image");
        let ray = *s.trace_pixel(&px).unwrap().in_water();
        (p, ray)
    }

    #[test]
    fn laser_point_triangulates_back_by_ray_ray() {
        let s = scanner();
        for (step, alpha, t) in [
            (0, 0.0, 0.7),
            (-1100, 0.2, 0.5),
            (1100, -0.25, 1.4),
            (300, 0.33, 2.5),
        ] {
            let (p, ray) = seen(&s, step, alpha, t);
            let tr = triangulate_ray_ray(&s, step, &ray).unwrap();
            assert!(
                (tr.point - p).norm() < 1e-9,
                "step {step}: {:e}",
                (tr.point - p).norm()
            );
            assert!((tr.alpha_rad.unwrap() - alpha).abs() < 1e-9);
        }
    }

    #[test]
    fn parallel_fit_equals_step_by_step_fits_in_range_order() {
        let s = scanner();
        let range = StepRange {
            first: 600,
            stride: -300,
            count: 5,
        };
        let config = ConeFitConfig::default();
        let fitted = ConeTable::fit_steps(&s, &range, &config).unwrap();
        let steps: Vec<i32> = fitted.iter().map(|f| f.0).collect();
        assert_eq!(steps, range.steps().collect::<Vec<_>>());
        for (step, cone, stats) in &fitted {
            let (c, st) = EllipticCone::fit_step(&s, *step, &config).unwrap();
            assert_eq!((*cone, *stats), (c, st));
        }
        let table = ConeTable::fit(&s, &range, &config).unwrap();
        assert_eq!(table.stats().count(), 5);
        let bad = ConeFitConfig { rays: 2, ..config };
        assert!(matches!(
            ConeTable::fit(&s, &range, &bad),
            Err(ScannerError::InvalidArgument { .. })
        ));
    }

    #[test]
    fn cone_point_triangulates_back_and_laser_points_within_fit_residual() {
        let s = scanner();
        let range = StepRange {
            first: -1100,
            stride: 550,
            count: 5,
        };
        let table = ConeTable::fit(&s, &range, &ConeFitConfig::default()).unwrap();
        let (rms, max) = table.worst_residual();
        let mut checked = 0;
        for step in range.steps() {
            let cone = table.cone(step).unwrap();
            for (alpha, t) in [(-0.2, 0.5), (0.0, 0.8), (0.25, 1.0), (0.1, 1.4)] {
                let on_ray = s.trace_laser(step, alpha).unwrap().in_water().at(t);
                // A point of the step's cone (the foot of the laser point on it), seen by the
                // camera, comes back exactly.
                let p = cone.snap(&on_ray);
                assert!(cone.offset(&p).abs() < 1e-12);
                let px = s.project_water_point(&p).unwrap();
                if !s.camera().contains(&px) {
                    continue;
                }
                checked += 1;
                let ray = *s.trace_pixel(&px).unwrap().in_water();
                let tr = table.triangulate(step, &ray).unwrap();
                assert!((tr.point - p).norm() < 1e-9, "{:e}", (tr.point - p).norm());
                // The laser point itself comes back by (a) exactly and by (b) to within
                // what the cone misses of the true sheet.
                let (q, ray) = seen(&s, step, alpha, t);
                let a = triangulate_ray_ray(&s, step, &ray).unwrap().point;
                let b = table.triangulate(step, &ray).unwrap().point;
                assert!((a - q).norm() < 1e-9);
                assert!(
                    (b - q).norm() < 10.0 * max,
                    "{:e} vs max residual {max:e} (rms {rms:e})",
                    (b - q).norm()
                );
            }
        }
        assert!(checked >= 12, "only {checked} points in view");
    }

    #[test]
    fn unlit_pixel_and_missing_cone_are_errors() {
        let s = scanner();
        // Pixel at the far left cannot see step 900's line, which is on the right.
        let ray = *s.trace_pixel(&Point2::new(5.0, 500.0)).unwrap().in_water();
        let e = triangulate_ray_ray(&s, 1100, &ray);
        assert!(e.is_err());
        let table = ConeTable::from_fitted(vec![]);
        assert!(matches!(
            table.triangulate(3, &ray),
            Err(ScannerError::NoConeForStep { .. })
        ));
    }
}
