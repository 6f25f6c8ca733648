//! The elliptic cone of paper 2, §4.1.5, Eqs. (1)–(2): the surface that represents the laser
//! light of one mirror step after the flat laser viewport.
//!
//! In its own frame `{Q}` the cone has its vertex at the origin, its axis along `z` and
//! apertures `a`, `b` along `x`, `y`:
//!
//! ```text
//! c(h, β) = [a h cos β, b h sin β, h]ᵀ                      (Eq. 1)
//! g(h, β) = {C}t{Q} ⊕ c(h, β)                               (Eq. 2)
//! ```
//!
//! A laser sheet is close to a plane, so only half of a very flat cone carries light: the half
//! `β ∈ [0, π]` (`y` has the sign of `b`; `b` is signed here so that both bows are one
//! parametrisation, and `b = 0` is the plane `y = 0` — the exactly planar sheet). Points are
//! scored by their offset along `y_Q` from that half, `y − b √(z² − x²/a²)`, which for a sheet
//! whose normal is close to `y_Q` equals the point–surface distance to first order (and bounds
//! it from above).
//!
//! The fit minimises the sum of squared offsets of points sampled along the traced rays
//! `r_{α,3}` over the eight parameters (vertex, rotation, `a`, `b`) with Levenberg–Marquardt.
//! The refracted sheet is *not* exactly a cone (a flat port has no single centre of
//! projection), so the fit has a small residual, reported by [`ConeFitStats`].

use crate::model::Scanner;
use crate::ScannerError;
use levenberg_marquardt::{LeastSquaresProblem, LevenbergMarquardt};
use nalgebra::{
    storage::Owned, Dyn, Matrix3, OMatrix, OVector, Rotation3, Translation3, UnitQuaternion, U8,
};
use seagrasp_geometry::{Point3, Pose, Ray, Vector3};
use serde::{Deserialize, Serialize};

/// One elliptic cone (Eqs. 1–2).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EllipticCone {
    /// `{C}t{Q}`: the cone frame in the camera frame.
    pub camera_from_cone: Pose,
    /// Aperture along `x_Q` (dimensionless slope).
    pub a: f64,
    /// Aperture along `y_Q`, signed: the lit half has `y · b ≥ 0`.
    pub b: f64,
}

/// How a cone is fitted: how many rays across the aperture and samples along each ray, over
/// which range of distances from the port.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ConeFitConfig {
    /// Rays traced across the aperture (≥ 3).
    pub rays: usize,
    /// Points sampled along each ray (≥ 2).
    pub samples_per_ray: usize,
    /// Nearest and farthest sample, metres along `r_{α,3}` from the port.
    pub range_m: [f64; 2],
}

impl Default for ConeFitConfig {
    /// 25 rays × 12 samples from 0.4 to 1.2 m along the ray: the manipulation workspace
    /// (paper 2's scanner works from 0.5 to 5 m; an arm reaches about 1 m). The reference
    /// scanner's residual there is 7–18 µm RMS (38–100 µm worst, at the fan's ends and the
    /// range's ends); over 0.3–1.5 m it is 13–34 µm RMS (77–194 µm worst).
    fn default() -> Self {
        Self {
            rays: 25,
            samples_per_ray: 12,
            range_m: [0.4, 1.2],
        }
    }
}

/// Why an elliptic cone could not be fitted (§4.1.5): the fan of rays is degenerate, a ray
/// could not be traced, or the minimiser failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ConeFitError {
    /// A laser ray of the step could not be traced through the mirror and the laser port.
    #[error("{source}")]
    Trace {
        /// The ray's angle in the laser frame, radians.
        alpha_rad: f64,
        /// The tracing failure.
        #[source]
        source: Box<ScannerError>,
    },
    /// Fewer than three rays.
    #[error("{rays} rays; need at least 3")]
    TooFewRays {
        /// Rays given.
        rays: usize,
    },
    /// The rays are parallel: they have no common (least-squares) vertex.
    #[error("the rays are parallel: no vertex")]
    ParallelRays,
    /// The ray directions sum to (nearly) zero: no axis.
    #[error("rays cancel out: no axis")]
    NoAxis,
    /// The first and last rays have the same direction: the fan has no spread.
    #[error("the fan has no spread")]
    NoSpread,
    /// The minimiser's objective became non-finite.
    #[error("minimiser diverged: {termination}")]
    Diverged {
        /// The minimiser's termination reason (its `Debug` form).
        termination: String,
    },
    /// The fitted apertures are not finite, or `a` is zero.
    #[error("fitted apertures a = {a}, b = {b}")]
    BadApertures {
        /// Aperture along `x_Q`.
        a: f64,
        /// Aperture along `y_Q`.
        b: f64,
    },
}

/// Quality of a cone fit: residual offsets of the sampled points.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ConeFitStats {
    /// Root-mean-square offset, metres.
    pub rms_m: f64,
    /// Largest absolute offset, metres.
    pub max_m: f64,
    /// Points used.
    pub points: usize,
}

impl EllipticCone {
    /// Eq. (1): the point `c(h, β)` in the cone frame.
    pub fn local_point(&self, h: f64, beta: f64) -> Point3 {
        Point3::new(self.a * h * beta.cos(), self.b * h * beta.sin(), h)
    }

    /// Eq. (2): the point `g(h, β) = {C}t{Q} ⊕ c(h, β)` in `{C}`.
    pub fn point(&self, h: f64, beta: f64) -> Point3 {
        self.camera_from_cone * self.local_point(h, beta)
    }

    /// The point of the lit half nearest to `p` along `y_Q` (the foot of [`Self::offset`]).
    pub fn snap(&self, p: &Point3) -> Point3 {
        let mut q = self.camera_from_cone.inverse_transform_point(p);
        q.y -= local_offset(&q, self.a, self.b);
        self.camera_from_cone * q
    }

    /// The vertex in `{C}`.
    pub fn vertex(&self) -> Point3 {
        Point3::from(self.camera_from_cone.translation.vector)
    }

    /// Offset of `p` (in `{C}`) along `y_Q` from the lit half of the cone (module docs).
    pub fn offset(&self, p: &Point3) -> f64 {
        let q = self.camera_from_cone.inverse_transform_point(p);
        local_offset(&q, self.a, self.b)
    }

    /// Closed-form intersection of a ray with the lit half of the cone: the nearest `t > 0`
    /// with `g(h, β) = origin + t·direction`, `h > 0`, `β ∈ [0, π]`.
    ///
    /// Squaring `y = b √(z² − x²/a²)` gives the quadric `a² y² − b² (a² z² − x²) = 0`; along
    /// the ray it is the quadratic `A t² + B t + C`, whose discriminant is written as
    /// `b² D'` so that the cancellation of its leading terms is done analytically (a nearly
    /// flat cone has a nearly double root), and the roots are taken in the stable form.
    pub fn intersect_ray(&self, ray: &Ray) -> Option<(f64, Point3)> {
        let o = self.camera_from_cone.inverse_transform_point(&ray.origin);
        let d = self
            .camera_from_cone
            .inverse_transform_vector(&ray.direction);
        let (a, b) = (self.a, self.b);
        let ia2 = 1.0 / (a * a);
        // q(t) = z² − x²/a² = qa t² + qb t + qc.
        let qa = d.z * d.z - d.x * d.x * ia2;
        let qb = 2.0 * (o.z * d.z - o.x * d.x * ia2);
        let qc = o.z * o.z - o.x * o.x * ia2;
        let b2 = b * b;
        let ca = d.y * d.y - b2 * qa;
        let hb = o.y * d.y - b2 * qb / 2.0; // B/2
        let cc = o.y * o.y - b2 * qc;
        // (B/2)² − A C = b² [oy² qa − oy dy qb + dy² qc + b² (qb²/4 − qa qc)].
        let dprime =
            o.y * o.y * qa - o.y * d.y * qb + d.y * d.y * qc + b2 * (qb * qb / 4.0 - qa * qc);
        if dprime < 0.0 {
            return None;
        }
        let root = b.abs() * dprime.sqrt();
        let mut candidates = [f64::NAN; 2];
        let qq = -(hb + hb.signum() * root);
        if qq != 0.0 {
            candidates[0] = qq / ca;
            candidates[1] = cc / qq;
        } else if ca != 0.0 {
            candidates[0] = 0.0;
        }
        let mut best: Option<f64> = None;
        for t in candidates {
            if !(t.is_finite() && t > 0.0) {
                continue;
            }
            let p = o + d * t;
            let q = p.z * p.z - p.x * p.x * ia2;
            let tol = 1e-9 * (1.0 + p.coords.norm());
            if p.z <= 0.0 || q < -tol || p.y * b < -tol * b.abs().max(1e-12) {
                continue;
            }
            if best.is_none_or(|bt| t < bt) {
                best = Some(t);
            }
        }
        best.map(|t| (t, ray.at(t)))
    }

    /// Fits the cone of `step` to points sampled along the scanner's laser rays in water.
    ///
    /// # Errors
    /// [`ScannerError::ConeFit`] when the rays cannot be traced or the fit fails;
    /// [`ScannerError::InvalidArgument`] for a bad configuration.
    pub fn fit_step(
        scanner: &Scanner,
        step: i32,
        config: &ConeFitConfig,
    ) -> Result<(Self, ConeFitStats), ScannerError> {
        if config.rays < 3 || config.samples_per_ray < 2 {
            return Err(ScannerError::InvalidArgument {
                name: "cone fit rays/samples_per_ray",
                value: format!("{}/{}", config.rays, config.samples_per_ray),
                reason: "need at least 3 rays and 2 samples per ray",
            });
        }
        let [r0, r1] = config.range_m;
        if !(r0 >= 0.0 && r1 > r0 && r1.is_finite()) {
            return Err(ScannerError::InvalidArgument {
                name: "cone fit range_m",
                value: format!("[{r0}, {r1}]"),
                reason: "need 0 ≤ near < far",
            });
        }
        let (a0, a1) = scanner.alpha_range();
        let mut rays = Vec::with_capacity(config.rays);
        for i in 0..config.rays {
            let alpha = a0 + (a1 - a0) * i as f64 / (config.rays - 1) as f64;
            let path = scanner
                .trace_laser(step, alpha)
                .map_err(|e| ScannerError::ConeFit {
                    step,
                    source: ConeFitError::Trace {
                        alpha_rad: alpha,
                        source: Box::new(e),
                    },
                })?;
            rays.push(*path.in_water());
        }
        let mut points = Vec::with_capacity(config.rays * config.samples_per_ray);
        for r in &rays {
            for j in 0..config.samples_per_ray {
                let t = r0 + (r1 - r0) * j as f64 / (config.samples_per_ray - 1) as f64;
                points.push(r.at(t));
            }
        }
        Self::fit(&rays, &points).map_err(|source| ScannerError::ConeFit { step, source })
    }

    /// Fits a cone to `points`, initialised from the `rays` they were sampled on (ordered
    /// across the fan).
    ///
    /// # Errors
    /// [`ConeFitError`] when the rays are degenerate ([`ConeFitError::TooFewRays`],
    /// [`ConeFitError::ParallelRays`], [`ConeFitError::NoAxis`], [`ConeFitError::NoSpread`]) or
    /// the minimiser fails ([`ConeFitError::Diverged`], [`ConeFitError::BadApertures`]).
    pub fn fit(rays: &[Ray], points: &[Point3]) -> Result<(Self, ConeFitStats), ConeFitError> {
        let init = initial_cone(rays)?;
        let problem = ConeProblem {
            r0: init
                .camera_from_cone
                .rotation
                .to_rotation_matrix()
                .into_inner(),
            points,
            params: {
                let v = init.camera_from_cone.translation.vector;
                OVector::<f64, U8>::from_column_slice(&[
                    v.x, v.y, v.z, 0.0, 0.0, 0.0, init.a, init.b,
                ])
            },
        };
        let (solved, report) = LevenbergMarquardt::new()
            .with_patience(200)
            .with_tol(1e-15)
            .minimize(problem);
        if !report.objective_function.is_finite() {
            return Err(ConeFitError::Diverged {
                termination: format!("{:?}", report.termination),
            });
        }
        let mut cone = solved.cone();
        // a enters squared: its sign is immaterial.
        cone.a = cone.a.abs();
        if !(cone.a.is_finite() && cone.a > 0.0 && cone.b.is_finite()) {
            return Err(ConeFitError::BadApertures {
                a: cone.a,
                b: cone.b,
            });
        }
        let (mut sum, mut max) = (0.0f64, 0.0f64);
        for p in points {
            let r = cone.offset(p);
            sum += r * r;
            max = max.max(r.abs());
        }
        Ok((
            cone,
            ConeFitStats {
                rms_m: (sum / points.len() as f64).sqrt(),
                max_m: max,
                points: points.len(),
            },
        ))
    }
}

/// Offset along `y` of a cone-frame point from the lit half (module docs).
fn local_offset(q: &Point3, a: f64, b: f64) -> f64 {
    let s = (q.z * q.z - q.x * q.x / (a * a)).max(0.0);
    q.y - b * s.sqrt()
}

/// Initial cone: vertex at the point closest to all rays, axis along their mean direction,
/// `x` across the fan, `a` twice the fan's half-spread and `b` from the sheet's bow.
fn initial_cone(rays: &[Ray]) -> Result<EllipticCone, ConeFitError> {
    if rays.len() < 3 {
        return Err(ConeFitError::TooFewRays { rays: rays.len() });
    }
    let mut m = Matrix3::zeros();
    let mut rhs = Vector3::zeros();
    let mut mean = Vector3::zeros();
    for r in rays {
        let d = r.direction.into_inner();
        let proj = Matrix3::identity() - d * d.transpose();
        m += proj;
        rhs += proj * r.origin.coords;
        mean += d;
    }
    let vertex = m.try_inverse().ok_or(ConeFitError::ParallelRays)? * rhs;
    let z = mean.try_normalize(1e-12).ok_or(ConeFitError::NoAxis)?;
    let first = rays[0].direction.into_inner();
    let last = rays[rays.len() - 1].direction.into_inner();
    let spread = last - first;
    let x = (spread - z * spread.dot(&z))
        .try_normalize(1e-12)
        .ok_or(ConeFitError::NoSpread)?;
    let y = z.cross(&x);
    // Slopes of the rays in this frame: X = x/z across, Y = y/z (the bow).
    let slopes: Vec<(f64, f64)> = rays
        .iter()
        .map(|r| {
            let d = r.direction.into_inner();
            (d.dot(&x) / d.dot(&z), d.dot(&y) / d.dot(&z))
        })
        .collect();
    let x_max = slopes.iter().fold(0.0f64, |m, s| m.max(s.0.abs()));
    if x_max <= 0.0 {
        return Err(ConeFitError::NoSpread);
    }
    // Least-squares parabola Y ≈ c0 + c2 X² gives the bow curvature c2.
    let n = slopes.len() as f64;
    let (mut s2, mut s4, mut sy, mut sx2y) = (0.0, 0.0, 0.0, 0.0);
    for &(sx, sy_) in &slopes {
        let x2 = sx * sx;
        s2 += x2;
        s4 += x2 * x2;
        sy += sy_;
        sx2y += x2 * sy_;
    }
    let det = n * s4 - s2 * s2;
    let (c0, c2) = if det.abs() > 1e-300 {
        ((s4 * sy - s2 * sx2y) / det, (n * sx2y - s2 * sy) / det)
    } else {
        (sy / n, 0.0)
    };
    // y/z = b √(1 − X²/a²) ≈ b − b X²/(2a²): b = −2 a² c2, and the axis tilts so that the
    // sheet sits at y/z = b on it.
    let a = 2.0 * x_max;
    let b = -2.0 * a * a * c2;
    let tilt = (c0 - b).atan();
    let rot_about_x = Rotation3::from_axis_angle(&nalgebra::Unit::new_unchecked(x), -tilt);
    let (y, z) = (rot_about_x * y, rot_about_x * z);
    let r = Matrix3::from_columns(&[x, y, z]);
    let q = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(r));
    Ok(EllipticCone {
        camera_from_cone: Pose::from_parts(Translation3::from(vertex), q),
        a,
        b,
    })
}

/// The least-squares problem of the fit: parameters `[vertex (3), rotation vector (3) applied
/// after the initial rotation, a, b]`.
struct ConeProblem<'a> {
    r0: Matrix3<f64>,
    points: &'a [Point3],
    params: OVector<f64, U8>,
}

impl ConeProblem<'_> {
    fn cone_of(&self, p: &OVector<f64, U8>) -> EllipticCone {
        let rot = self.r0 * Rotation3::new(Vector3::new(p[3], p[4], p[5])).into_inner();
        let q = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(rot));
        EllipticCone {
            camera_from_cone: Pose::from_parts(Translation3::new(p[0], p[1], p[2]), q),
            a: p[6],
            b: p[7],
        }
    }

    fn cone(&self) -> EllipticCone {
        self.cone_of(&self.params)
    }

    fn residuals_of(&self, p: &OVector<f64, U8>) -> OVector<f64, Dyn> {
        let cone = self.cone_of(p);
        let inv = cone.camera_from_cone.inverse();
        OVector::<f64, Dyn>::from_iterator(
            self.points.len(),
            self.points
                .iter()
                .map(|x| local_offset(&(inv * x), cone.a, cone.b)),
        )
    }
}

impl LeastSquaresProblem<f64, Dyn, U8> for ConeProblem<'_> {
    type ResidualStorage = Owned<f64, Dyn>;
    type JacobianStorage = Owned<f64, Dyn, U8>;
    type ParameterStorage = Owned<f64, U8>;

    fn set_params(&mut self, x: &OVector<f64, U8>) {
        self.params.copy_from(x);
    }

    fn params(&self) -> OVector<f64, U8> {
        self.params
    }

    fn residuals(&self) -> Option<OVector<f64, Dyn>> {
        let r = self.residuals_of(&self.params);
        r.iter().all(|v| v.is_finite()).then_some(r)
    }

    fn jacobian(&self) -> Option<OMatrix<f64, Dyn, U8>> {
        // Central differences: the offsets are smooth inside the aperture, and eight
        // parameters over a few hundred points cost little next to the tracing.
        let mut j = OMatrix::<f64, Dyn, U8>::zeros(self.points.len());
        for k in 0..8 {
            let h = 1e-7 * (1.0 + self.params[k].abs());
            let mut pp = self.params;
            let mut pm = self.params;
            pp[k] += h;
            pm[k] -= h;
            let col = (self.residuals_of(&pp) - self.residuals_of(&pm)) / (2.0 * h);
            j.set_column(k, &col);
        }
        j.iter().all(|v| v.is_finite()).then_some(j)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::ScannerModel;
    use proptest::prelude::*;

    fn cone() -> EllipticCone {
        EllipticCone {
            camera_from_cone: Pose::new(
                Vector3::new(0.1, -0.05, 0.02),
                Vector3::new(0.1, -0.2, 0.05),
            ),
            a: 0.45,
            b: 0.03,
        }
    }

    #[test]
    fn eq1_points_satisfy_the_implicit_cone() {
        let c = cone();
        for (h, beta) in [(0.5, 0.3), (2.0, 1.5), (1.0, 3.0)] {
            let p = c.point(h, beta);
            assert!(c.offset(&p).abs() < 1e-14);
            let q = c.camera_from_cone.inverse_transform_point(&p);
            // (x/a)² + (y/b)² = z²
            let f = (q.x / c.a).powi(2) + (q.y / c.b).powi(2) - q.z * q.z;
            assert!(f.abs() < 1e-12, "{f}");
        }
    }

    #[test]
    fn planar_fan_fits_exactly_with_b_zero() {
        // A fan of rays from one point in the plane z = 0.3 x: an exactly planar sheet.
        let apex = Point3::new(0.2, 0.1, 0.0);
        let normal = Vector3::new(0.3, 0.0, -1.0).normalize();
        let u = Vector3::new(1.0, 0.0, 0.3).normalize();
        let v = normal.cross(&u);
        let rays: Vec<Ray> = (0..9)
            .map(|i| {
                let a = -0.3 + 0.6 * f64::from(i) / 8.0;
                Ray::new(apex, u * a.sin() + v * a.cos()).unwrap()
            })
            .collect();
        let pts: Vec<Point3> = rays
            .iter()
            .flat_map(|r| [0.3, 1.0, 2.0].map(|t| r.at(t)))
            .collect();
        let (c, stats) = EllipticCone::fit(&rays, &pts).unwrap();
        assert!(stats.max_m < 1e-9, "{stats:?}");
        // Every point of the fan plane near it lies on the cone's lit half.
        let p = apex + v * 1.5 + u * 0.1;
        assert!(c.offset(&p).abs() < 1e-8);
    }

    #[test]
    fn degenerate_fans_are_typed_errors() {
        let apex = Point3::new(0.0, 0.0, 0.0);
        let ray = Ray::new(apex, Vector3::z()).unwrap();
        let pts = [apex, Point3::new(0.0, 0.0, 1.0)];
        assert_eq!(
            EllipticCone::fit(&[ray, ray], &pts).unwrap_err(),
            ConeFitError::TooFewRays { rays: 2 }
        );
        assert_eq!(
            EllipticCone::fit(&[ray, ray, ray], &pts).unwrap_err(),
            ConeFitError::ParallelRays
        );
        let err = ScannerError::ConeFit {
            step: 3,
            source: ConeFitError::NoSpread,
        };
        assert_eq!(
            err.to_string(),
            "elliptic cone fit for step 3 failed: the fan has no spread"
        );
        assert!(std::error::Error::source(&err).is_some());
    }

    #[test]
    fn refracted_sheet_fits_to_micrometres() {
        let s = Scanner::new(ScannerModel::default()).unwrap();
        // The sheet is exactly planar where the beam meets the port at normal incidence and
        // bends more the steeper it meets it: the residual grows towards the sweep's edges.
        let mut last = 0.0;
        for step in [1125, 500, 0, -500, -1125] {
            let (_, st) = EllipticCone::fit_step(&s, step, &ConeFitConfig::default()).unwrap();
            assert!(st.rms_m < 40e-6 && st.max_m < 250e-6, "step {step}: {st:?}");
            assert!(st.rms_m >= last * 0.9, "step {step}: {st:?}");
            last = st.rms_m;
        }
    }

    proptest! {
        #[test]
        fn ray_through_a_cone_point_meets_it_there(
            h in 0.3f64..3.0, beta in 0.05f64..3.09,
            ox in -0.2f64..0.2, oy in -0.2f64..0.2,
        ) {
            let c = cone();
            let p = c.point(h, beta);
            let o = Point3::new(ox, oy, -0.1);
            let ray = Ray::new(o, p - o).unwrap();
            let (t, q) = c.intersect_ray(&ray).unwrap();
            // The nearest lit-half crossing is at or before p.
            prop_assert!(t <= (p - o).norm() + 1e-9);
            prop_assert!(c.offset(&q).abs() < 1e-10);
        }
    }
}
