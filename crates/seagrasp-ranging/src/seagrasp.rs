//! seagrasp's estimator: a robust maximum-likelihood fit of the object's centre and size to all
//! boxes, over the full 3-D camera poses, with uncertainties.

use crate::model::{eval, NoiseModel, ObjectParams, Pinhole, Pre};
use crate::plane::{
    eval_plane, plane_chi2, plane_derived, plane_normal_equations, PlaneBasis, Theta6,
};
use crate::samples::SampleBuffer;
use crate::types::validate_samples;
use crate::{ObjectEstimate, RangeEstimator, RangingError, Sample};
use nalgebra::{Cholesky, Matrix3, Matrix5, SMatrix, SVector, Vector5};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use seagrasp_geometry::{CameraModel, Point3, Pose, Vector3};
use serde::{Deserialize, Serialize};

/// The 99.9 % quantile of the χ² distribution with 4 degrees of freedom.
pub const CHI2_4DOF_999: f64 = 18.467_4;

/// Settings of [`SeagraspEstimator`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SeagraspConfig {
    /// Standard deviations of the box measurements (pixels) that weight the residuals.
    pub noise: NoiseModel,
    /// A sample whose normalised squared residual `Σ ((meas − pred)/σ)²` over its four box
    /// components exceeds this is an outlier and is left out of the fit. Default
    /// [`CHI2_4DOF_999`] (a 0.1 % false-rejection rate under the noise model).
    pub outlier_chi2: f64,
    /// Camera positions closer than this (metres) count as the same position. Default 1 mm.
    pub min_baseline_m: f64,
    /// Rays through the box centres within this angle (radians) of the first count as parallel.
    /// Default 1e-6 rad.
    pub min_ray_angle_rad: f64,
    /// Boxes whose |ln(w_k/w_0)| and |ln(h_k/h_0)| stay below this count as the same size.
    /// Default 1e-6.
    pub min_relative_size_change: f64,
    /// Levenberg–Marquardt iterations per fit. Default 1000 (the plane model's heading and axis
    /// lengths trade off along a shallow valley when the camera looks nearly straight down).
    pub max_iterations: usize,
    /// With fewer samples than this, no sample can be singled out as the outlier (every
    /// two-sample hypothesis explains its own pair exactly): if outlier rejection would leave
    /// fewer than two inliers, all samples are fitted instead and the scaled covariance
    /// (see `scale_covariance`) carries the misfit. 0 always rejects. Default 4.
    pub min_samples_to_reject: usize,
    /// Two-sample hypotheses tried by the robust initialisation: all pairs if there are at most
    /// this many, otherwise this many pairs drawn with `seed`. 0 disables the robust start (the
    /// linear least-squares start is always tried). Default 128.
    pub max_hypotheses: usize,
    /// Seed of the pair sampling (used only with more than `max_hypotheses` pairs).
    pub seed: u64,
    /// Scale the covariance by the residual variance factor `χ²/(m − 5)` (true, default) or
    /// trust the noise model as given (false).
    pub scale_covariance: bool,
    /// Fits whose scaled information matrix has a condition number above this are refused as
    /// ill-conditioned. Default 1e12.
    pub max_condition_number: f64,
    /// The shape the object is assumed to have. Default [`ObjectModel::FacingCamera`], which
    /// holds for any object seen roughly head-on; [`ObjectModel::OnPlane`] for flat objects
    /// lying on the floor and seen obliquely (the grasp mission's case).
    pub object_model: ObjectModel,
}

/// The object model [`SeagraspEstimator`] fits.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum ObjectModel {
    /// A W × H rectangle facing the camera at the depth of its centre (crate docs): five
    /// unknowns (P, W, H).
    #[default]
    FacingCamera,
    /// A flat elliptical footprint lying on a plane whose normal is `up_base` (base frame; need
    /// not be unit): six unknowns (P, the two axis lengths and the heading), boxes predicted
    /// exactly from the dual conic of the ellipse's image (module `plane`). The facing-camera
    /// fit, with its outlier rejection, is the starting point; if the plane fit cannot be
    /// made (ill-conditioned, the ellipse crossing the image plane) the facing-camera result is
    /// reported and [`SeagraspEstimate::object_model`] says so.
    OnPlane {
        /// Normal of the plane the object lies on, base frame.
        up_base: [f64; 3],
    },
}

impl ObjectModel {
    /// An object lying on a floor perpendicular to the base frame's z axis.
    pub fn on_base_floor() -> Self {
        Self::OnPlane {
            up_base: [0.0, 0.0, 1.0],
        }
    }
}

impl Default for SeagraspConfig {
    fn default() -> Self {
        Self {
            noise: NoiseModel::default(),
            outlier_chi2: CHI2_4DOF_999,
            min_baseline_m: 1e-3,
            min_ray_angle_rad: 1e-6,
            min_relative_size_change: 1e-6,
            max_iterations: 1000,
            min_samples_to_reject: 4,
            max_hypotheses: 128,
            seed: 0,
            scale_covariance: true,
            max_condition_number: 1e12,
            object_model: ObjectModel::FacingCamera,
        }
    }
}

impl SeagraspConfig {
    /// Checks every field.
    ///
    /// # Errors
    /// [`RangingError::InvalidConfig`] naming the first bad field.
    pub fn validate(&self) -> Result<(), RangingError> {
        self.noise.validate()?;
        let bad = |name, value, reason| RangingError::InvalidConfig {
            name,
            value,
            reason,
        };
        if !(self.outlier_chi2.is_finite() && self.outlier_chi2 > 0.0) {
            return Err(bad(
                "outlier_chi2",
                self.outlier_chi2,
                "must be finite and positive",
            ));
        }
        for (name, value) in [
            ("min_baseline_m", self.min_baseline_m),
            ("min_ray_angle_rad", self.min_ray_angle_rad),
            ("min_relative_size_change", self.min_relative_size_change),
        ] {
            if !(value.is_finite() && value >= 0.0) {
                return Err(bad(
                    name,
                    value,
                    "threshold must be finite and non-negative",
                ));
            }
        }
        if self.max_iterations == 0 {
            return Err(bad("max_iterations", 0.0, "must be at least 1"));
        }
        if !(self.max_condition_number.is_finite() && self.max_condition_number > 1.0) {
            return Err(bad(
                "max_condition_number",
                self.max_condition_number,
                "must be finite and above 1",
            ));
        }
        if let ObjectModel::OnPlane { up_base } = self.object_model {
            let norm = Vector3::from(up_base).norm();
            if !(norm.is_finite() && norm > 1e-12) {
                return Err(bad(
                    "object_model.up_base",
                    norm,
                    "the plane normal must be a finite non-zero vector (its norm is given)",
                ));
            }
        }
        Ok(())
    }
}

/// A value with its standard deviation (same unit).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Measured {
    /// The estimate.
    pub value: f64,
    /// Its standard deviation (1σ).
    pub std: f64,
}

/// The result of [`SeagraspEstimator`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SeagraspEstimate {
    /// Object width W (along image columns), metres.
    pub width_m: Measured,
    /// Object height H (along image rows), metres.
    pub height_m: Measured,
    /// Distance to the object's centre along the optical axis of the latest sample, metres
    /// (the quantity of paper 1's Eq. (9)).
    pub distance_m: Measured,
    /// Object centre P in the arm's base frame, metres.
    pub position_base_m: Point3,
    /// Standard deviations of `position_base_m` per base axis, metres.
    pub position_base_std_m: Vector3,
    /// Object centre in the latest sample's camera frame 8 (x = `distance_m`), metres.
    pub position_camera_m: Vector3,
    /// Standard deviations of `position_camera_m` per camera axis, metres.
    pub position_camera_std_m: Vector3,
    /// Covariance of (Px, Py, Pz, W, H), base frame, m².
    pub covariance: Matrix5<f64>,
    /// Per sample: true if it was used in the fit, false if it was rejected as an outlier.
    pub inliers: Vec<bool>,
    /// Number of inlier samples.
    pub n_inliers: usize,
    /// Root-mean-square of the inliers' box residuals (u, v, w, h pooled), pixels.
    pub rms_residual_px: f64,
    /// `χ²/(m − 5)` of the fit (≈ 1 when the noise model is right); the covariance is scaled by
    /// it if [`SeagraspConfig::scale_covariance`].
    pub variance_factor: f64,
    /// Levenberg–Marquardt iterations of the final fit.
    pub iterations: usize,
    /// False if the final fit stopped at `max_iterations` before its step became negligible.
    pub converged: bool,
    /// Index of the latest sample (the one `distance_m` and `position_camera_m` refer to).
    pub sample_index: usize,
    /// The model whose fit is reported: the configured one, or
    /// [`ObjectModel::FacingCamera`] where the plane fit could not be made.
    pub object_model: ObjectModel,
    /// With [`ObjectModel::OnPlane`]: the fitted footprint. `width_m` and `height_m` are then
    /// its extents along the latest image's columns and rows projected onto the plane.
    pub footprint: Option<Footprint>,
}

/// The ellipse fitted by [`ObjectModel::OnPlane`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Footprint {
    /// Length of the long axis, metres.
    pub length_m: Measured,
    /// Length of the short axis, metres.
    pub width_m: Measured,
    /// Direction of the long axis, base frame (unit, in the plane; the sign is arbitrary).
    pub long_axis_base: Vector3,
    /// Standard deviation of the long axis' heading in the plane, radians.
    pub heading_std_rad: f64,
}

impl SeagraspEstimate {
    /// The fitted object (centre in the base frame, width, height).
    pub fn object(&self) -> ObjectParams {
        ObjectParams {
            center_base_m: self.position_base_m,
            width_m: self.width_m.value,
            height_m: self.height_m.value,
        }
    }

    /// Distance along the optical axis of a camera at `base_from_camera` (e.g. any sample, or
    /// a planned pose), with its standard deviation propagated from the covariance.
    pub fn distance_for_pose(&self, base_from_camera: &Pose) -> Measured {
        let axis = base_from_camera.rotation * Vector3::x();
        let value = axis.dot(&(self.position_base_m.coords - base_from_camera.translation.vector));
        let cov = self.covariance.fixed_view::<3, 3>(0, 0).into_owned();
        Measured {
            value,
            std: (axis.dot(&(cov * axis))).max(0.0).sqrt(),
        }
    }
}

/// seagrasp's estimator, incremental: push samples and estimate after each. Every estimate
/// re-solves the full problem, so it equals [`seagrasp_estimate`] on the same samples.
///
/// The model (crate docs): each box `(u, v, w, h)` is the pinhole projection of an object of
/// centre P (base frame), width W and height H facing the camera, plus Gaussian noise of the
/// [`NoiseModel`]. The estimator
///
/// 1. checks observability (two distinct positions; rays not all parallel or boxes changing
///    size),
/// 2. solves a linear least-squares problem (every measurement is linear in (P, W, H) once
///    multiplied by the depth: `w·X = fx·W`, `Y − X·(u − cx)/fx = 0`, …), reweighted once by
///    the depths, on all samples and on two-sample subsets, and keeps the one that explains
///    most samples (MSAC score, truncated at [`SeagraspConfig::outlier_chi2`]),
/// 3. refines it by Levenberg–Marquardt on the inliers, re-classifies every sample by its χ²
///    and repeats until the inlier set is stable,
/// 4. reports the covariance `s²·(JᵀΣ⁻¹J)⁻¹` and derived standard deviations.
#[derive(Debug, Clone)]
pub struct SeagraspEstimator {
    pin: Pinhole,
    config: SeagraspConfig,
    samples: SampleBuffer,
}

impl SeagraspEstimator {
    /// An empty estimator for `camera` (its pinhole intrinsics; boxes must be undistorted).
    ///
    /// # Errors
    /// [`RangingError::InvalidCamera`] or [`RangingError::InvalidConfig`].
    pub fn new(camera: &CameraModel, config: SeagraspConfig) -> Result<Self, RangingError> {
        config.validate()?;
        Ok(Self {
            pin: Pinhole::from_camera(camera)?,
            config,
            samples: SampleBuffer::new(),
        })
    }

    /// Adds a sample. On error the estimator is unchanged.
    ///
    /// # Errors
    /// [`RangingError::InvalidSample`] or [`RangingError::TimeNotIncreasing`].
    pub fn push(&mut self, sample: Sample) -> Result<(), RangingError> {
        self.samples.push(sample)
    }

    /// The samples pushed so far.
    pub fn samples(&self) -> &[Sample] {
        self.samples.as_slice()
    }

    /// Number of samples pushed.
    pub fn len(&self) -> usize {
        self.samples.len()
    }

    /// True if no sample was pushed.
    pub fn is_empty(&self) -> bool {
        self.samples.is_empty()
    }

    /// Forgets all samples.
    pub fn clear(&mut self) {
        self.samples.clear();
    }

    /// The configuration.
    pub fn config(&self) -> &SeagraspConfig {
        &self.config
    }

    /// Fits all samples pushed so far.
    ///
    /// # Errors
    /// [`RangingError::TooFewSamples`], [`RangingError::NoDistinctPositions`],
    /// [`RangingError::DepthUnobservable`], [`RangingError::NonPhysicalEstimate`],
    /// [`RangingError::ObjectBehindCamera`], [`RangingError::TooFewInliers`],
    /// [`RangingError::IllConditioned`].
    pub fn estimate(&self) -> Result<SeagraspEstimate, RangingError> {
        fit(&self.pin, &self.config, self.samples.as_slice())
    }
}

impl RangeEstimator for SeagraspEstimator {
    fn push(&mut self, sample: Sample) -> Result<(), RangingError> {
        SeagraspEstimator::push(self, sample)
    }

    fn samples(&self) -> &[Sample] {
        SeagraspEstimator::samples(self)
    }

    fn object_estimate(&self) -> Result<ObjectEstimate, RangingError> {
        let e = self.estimate()?;
        Ok(ObjectEstimate {
            width_m: e.width_m.value,
            height_m: e.height_m.value,
            distance_m: e.distance_m.value,
            position_base_m: e.position_base_m,
        })
    }
}

/// seagrasp's estimator on a whole sequence (see [`SeagraspEstimator`]).
///
/// # Errors
/// As [`SeagraspEstimator::new`], [`SeagraspEstimator::push`] and
/// [`SeagraspEstimator::estimate`].
pub fn seagrasp_estimate(
    camera: &CameraModel,
    config: &SeagraspConfig,
    samples: &[Sample],
) -> Result<SeagraspEstimate, RangingError> {
    config.validate()?;
    let pin = Pinhole::from_camera(camera)?;
    validate_samples(samples)?;
    fit(&pin, config, samples)
}

/// Checks that at least two camera positions are `min_baseline_m` apart.
pub(crate) fn check_baseline(pre: &[Pre], min_baseline_m: f64) -> Result<(), RangingError> {
    let p0 = pre.first().map(|s| s.p).unwrap_or_else(Vector3::zeros);
    let max_baseline_m = pre.iter().map(|s| (s.p - p0).norm()).fold(0.0, f64::max);
    if max_baseline_m < min_baseline_m {
        return Err(RangingError::NoDistinctPositions {
            max_baseline_m,
            threshold_m: min_baseline_m,
        });
    }
    Ok(())
}

/// Base-frame direction of the ray through the box centre of `s`.
fn ray(pin: &Pinhole, s: &Pre) -> Vector3 {
    let local = Vector3::new(
        1.0,
        (s.meas[0] - pin.cx) / pin.fx,
        (s.meas[1] - pin.cy) / pin.fy,
    );
    (s.rt.transpose() * local).normalize()
}

/// Depth needs triangulation (non-parallel rays) or a scale cue (a size change).
fn check_depth_cue(pin: &Pinhole, cfg: &SeagraspConfig, pre: &[Pre]) -> Result<(), RangingError> {
    let Some(first) = pre.first() else {
        return Ok(());
    };
    let d0 = ray(pin, first);
    let mut max_angle = 0.0_f64;
    let mut max_size = 0.0_f64;
    for s in pre {
        let d = ray(pin, s);
        max_angle = max_angle.max(d0.cross(&d).norm().atan2(d0.dot(&d)));
        let dw = (s.meas[2] / first.meas[2]).ln().abs();
        let dh = (s.meas[3] / first.meas[3]).ln().abs();
        max_size = max_size.max(dw).max(dh);
    }
    if max_angle < cfg.min_ray_angle_rad && max_size < cfg.min_relative_size_change {
        return Err(RangingError::DepthUnobservable {
            max_ray_angle_rad: max_angle,
            max_relative_size_change: max_size,
        });
    }
    Ok(())
}

/// Linear least squares for θ = (P, W, H) on the samples `idx`, reweighted once by the depths.
///
/// Multiplying the model by the depth X = aᵀ(P − p) makes every measurement linear in θ:
/// `(b − ū·a)ᵀP = (b − ū·a)ᵀp` (ū = (u − cx)/fx), `(c − v̄·a)ᵀP = (c − v̄·a)ᵀp`,
/// `w·aᵀP − fx·W = w·aᵀp`, `h·aᵀP − fy·H = h·aᵀp`. Their residuals are the pixel residuals
/// times X/fx, X/fy, X, X, so rows are weighted by fx/(σX), fy/(σX), 1/(σX), 1/(σX), with X = 1
/// in the first pass and the first pass's depths in the second.
fn linear_solve(pin: &Pinhole, sig: &[f64; 4], pre: &[Pre], idx: &[usize]) -> Option<Vector5<f64>> {
    let mut theta: Option<Vector5<f64>> = None;
    for _pass in 0..2 {
        let mut n = Matrix5::<f64>::zeros();
        let mut g = Vector5::<f64>::zeros();
        for &k in idx {
            let s = &pre[k];
            let depth = theta.map_or(1.0, |t| s.depth(&t));
            let depth = if depth.is_finite() && depth > 1e-6 {
                depth
            } else {
                1.0
            };
            let a = s.rt.row(0).transpose();
            let b = s.rt.row(1).transpose();
            let c = s.rt.row(2).transpose();
            let ub = (s.meas[0] - pin.cx) / pin.fx;
            let vb = (s.meas[1] - pin.cy) / pin.fy;
            let gu = b - a * ub;
            let gv = c - a * vb;
            let rows: [(Vector5<f64>, f64, f64); 4] = [
                (
                    Vector5::new(gu.x, gu.y, gu.z, 0.0, 0.0),
                    gu.dot(&s.p),
                    pin.fx / (sig[0] * depth),
                ),
                (
                    Vector5::new(gv.x, gv.y, gv.z, 0.0, 0.0),
                    gv.dot(&s.p),
                    pin.fy / (sig[1] * depth),
                ),
                (
                    Vector5::new(
                        s.meas[2] * a.x,
                        s.meas[2] * a.y,
                        s.meas[2] * a.z,
                        -pin.fx,
                        0.0,
                    ),
                    s.meas[2] * a.dot(&s.p),
                    1.0 / (sig[2] * depth),
                ),
                (
                    Vector5::new(
                        s.meas[3] * a.x,
                        s.meas[3] * a.y,
                        s.meas[3] * a.z,
                        0.0,
                        -pin.fy,
                    ),
                    s.meas[3] * a.dot(&s.p),
                    1.0 / (sig[3] * depth),
                ),
            ];
            for (row, rhs, wt) in rows {
                let w2 = wt * wt;
                n += row * row.transpose() * w2;
                g += row * (rhs * w2);
            }
        }
        let solved = Cholesky::new(n)?.solve(&g);
        if !solved.iter().all(|v| v.is_finite()) {
            return None;
        }
        theta = Some(solved);
    }
    theta
}

/// Normalised squared residual of one sample, +∞ if the object is behind its camera.
fn chi2(pin: &Pinhole, sig: &[f64; 4], s: &Pre, theta: &Vector5<f64>) -> f64 {
    match eval(pin, s, theta) {
        Some(e) => (0..4)
            .map(|c| ((s.meas[c] - e.pred[c]) / sig[c]).powi(2))
            .sum(),
        None => f64::INFINITY,
    }
}

/// Normal equations `JᵀJ`, gradient `Jᵀr` and cost `rᵀr` of the whitened residuals over the
/// inliers; `None` if an inlier is behind its camera.
fn normal_equations(
    pin: &Pinhole,
    sig: &[f64; 4],
    pre: &[Pre],
    inliers: &[bool],
    theta: &Vector5<f64>,
) -> Option<(Matrix5<f64>, Vector5<f64>, f64)> {
    let mut n = Matrix5::<f64>::zeros();
    let mut g = Vector5::<f64>::zeros();
    let mut cost = 0.0;
    for (s, _) in pre.iter().zip(inliers).filter(|(_, &inl)| inl) {
        let e = eval(pin, s, theta)?;
        for (c, sc) in sig.iter().enumerate() {
            let r = (s.meas[c] - e.pred[c]) / sc;
            // Jacobian of the whitened residual: −∂pred/∂θ / σ.
            let j = Vector5::from_iterator(e.jac[c].iter().map(|v| -v / sc));
            n += j * j.transpose();
            g += j * r;
            cost += r * r;
        }
    }
    Some((n, g, cost))
}

pub(crate) struct LmResult<const N: usize> {
    pub theta: SVector<f64, N>,
    pub normal: SMatrix<f64, N, N>,
    pub cost: f64,
    pub iterations: usize,
    pub converged: bool,
}

/// Levenberg–Marquardt (Marquardt's diagonal scaling) from `theta0` on the whitened least-squares
/// problem whose normal equations `(JᵀJ, Jᵀr, rᵀr)` `normal_equations` returns (`None` where
/// the model cannot be evaluated, e.g. an inlier behind its camera: such steps are rejected like
/// steps that increase the cost). Written by hand rather than with the `levenberg-marquardt`
/// crate because these problems are tiny (5–6 unknowns) and the cost of a step is dominated by
/// the model, which we evaluate once per step for the normal equations directly.
pub(crate) fn levenberg_marquardt_with<const N: usize>(
    normal_equations: impl Fn(&SVector<f64, N>) -> Option<(SMatrix<f64, N, N>, SVector<f64, N>, f64)>,
    theta0: SVector<f64, N>,
    max_iterations: usize,
) -> Option<LmResult<N>> {
    let mut theta = theta0;
    let (mut normal, mut grad, mut cost) = normal_equations(&theta)?;
    let mut lambda = 1e-3;
    let mut converged = false;
    let mut iterations = 0;
    while iterations < max_iterations {
        iterations += 1;
        let mut damped = normal;
        for d in 0..N {
            damped[(d, d)] += lambda * normal[(d, d)].max(1e-300);
        }
        let Some(ch) = Cholesky::new(damped) else {
            lambda *= 10.0;
            if lambda > 1e16 {
                converged = true;
                break;
            }
            continue;
        };
        let delta = ch.solve(&(-grad));
        let candidate = theta + delta;
        match normal_equations(&candidate) {
            Some((n2, g2, c2)) if c2 <= cost && c2.is_finite() => {
                let small = delta.norm() <= 1e-12 * (theta.norm() + 1e-12);
                theta = candidate;
                normal = n2;
                grad = g2;
                cost = c2;
                lambda = (lambda * 0.1).max(1e-12);
                if small || cost == 0.0 {
                    converged = true;
                    break;
                }
            }
            _ => {
                lambda *= 10.0;
                if lambda > 1e16 {
                    // No step decreases the cost any more: a minimum to machine precision.
                    converged = true;
                    break;
                }
            }
        }
    }
    Some(LmResult {
        theta,
        normal,
        cost,
        iterations,
        converged,
    })
}

/// Levenberg–Marquardt of the facing-camera model on the inliers from `theta0`.
fn levenberg_marquardt(
    pin: &Pinhole,
    sig: &[f64; 4],
    pre: &[Pre],
    inliers: &[bool],
    theta0: Vector5<f64>,
    max_iterations: usize,
) -> Option<LmResult<5>> {
    levenberg_marquardt_with(
        |t| normal_equations(pin, sig, pre, inliers, t),
        theta0,
        max_iterations,
    )
}

/// Pairs (i, j) for the two-sample hypotheses.
fn hypothesis_pairs(n: usize, max: usize, seed: u64) -> Vec<(usize, usize)> {
    let total = n * (n - 1) / 2;
    if total <= max {
        let mut v = Vec::with_capacity(total);
        for i in 0..n {
            for j in i + 1..n {
                v.push((i, j));
            }
        }
        return v;
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..max)
        .map(|_| {
            let i = rng.random_range(0..n);
            let j = (i + 1 + rng.random_range(0..n - 1)) % n;
            (i.min(j), i.max(j))
        })
        .collect()
}

/// Error explaining why no starting point was found.
fn diagnose(pin: &Pinhole, sig: &[f64; 4], pre: &[Pre]) -> RangingError {
    let all: Vec<usize> = (0..pre.len()).collect();
    match linear_solve(pin, sig, pre, &all) {
        None => RangingError::IllConditioned {
            reciprocal_condition: 0.0,
        },
        Some(t) if !(t[3] > 0.0 && t[4] > 0.0) => RangingError::NonPhysicalEstimate {
            width_m: t[3],
            height_m: t[4],
        },
        Some(t) => match pre
            .iter()
            .enumerate()
            .find(|(_, s)| !is_positive(s.depth(&t)))
        {
            Some((index, s)) => RangingError::ObjectBehindCamera {
                index,
                depth_m: s.depth(&t),
            },
            None => RangingError::IllConditioned {
                reciprocal_condition: 0.0,
            },
        },
    }
}

/// True for a number strictly above zero (false for NaN).
fn is_positive(x: f64) -> bool {
    x > 0.0
}

fn count(v: &[bool]) -> usize {
    v.iter().filter(|&&b| b).count()
}

/// Reciprocal condition number of the information matrix scaled to unit diagonal.
pub(crate) fn reciprocal_condition<const N: usize>(n: &SMatrix<f64, N, N>) -> f64 {
    let d = n.diagonal();
    if !d.iter().all(|v| v.is_finite() && *v > 0.0) {
        return 0.0;
    }
    let s = d.map(|v| 1.0 / v.sqrt());
    // Dynamic storage: nalgebra's symmetric eigen-decomposition is not available for a generic
    // const dimension.
    let scaled = nalgebra::DMatrix::<f64>::from_fn(N, N, |i, j| n[(i, j)] * s[i] * s[j]);
    let eig = scaled.symmetric_eigenvalues();
    let (lo, hi) = eig.iter().fold((f64::INFINITY, 0.0_f64), |(lo, hi), &v| {
        (lo.min(v), hi.max(v))
    });
    if hi > 0.0 && lo.is_finite() {
        (lo / hi).max(0.0)
    } else {
        0.0
    }
}

/// The whole fit (the steps listed on [`SeagraspEstimator`]).
fn fit(
    pin: &Pinhole,
    cfg: &SeagraspConfig,
    samples: &[Sample],
) -> Result<SeagraspEstimate, RangingError> {
    let n = samples.len();
    if n < 2 {
        return Err(RangingError::TooFewSamples {
            got: n,
            required: 2,
        });
    }
    let pre: Vec<Pre> = samples.iter().map(Pre::from_sample).collect();
    check_baseline(&pre, cfg.min_baseline_m)?;
    check_depth_cue(pin, cfg, &pre)?;
    let sig = cfg.noise.as_array();
    let thr = cfg.outlier_chi2;

    // Robust start: MSAC over the all-sample and the two-sample linear solutions.
    let msac = |t: &Vector5<f64>| -> f64 {
        pre.iter()
            .map(|s| chi2(pin, &sig, s, t).min(thr))
            .sum::<f64>()
    };
    let plausible = |t: &Vector5<f64>, idx: &[usize]| -> bool {
        t[3] > 0.0 && t[4] > 0.0 && idx.iter().all(|&k| pre[k].depth(t) > 0.0)
    };
    let mut best: Option<(f64, Vector5<f64>)> = None;
    let mut consider = |t: Vector5<f64>, idx: &[usize]| {
        if plausible(&t, idx) {
            let score = msac(&t);
            if best.as_ref().is_none_or(|(b, _)| score < *b) {
                best = Some((score, t));
            }
        }
    };
    let all: Vec<usize> = (0..n).collect();
    if let Some(t) = linear_solve(pin, &sig, &pre, &all) {
        consider(t, &[]);
    }
    if n > 2 {
        for (i, j) in hypothesis_pairs(n, cfg.max_hypotheses, cfg.seed) {
            if let Some(t) = linear_solve(pin, &sig, &pre, &[i, j]) {
                consider(t, &[i, j]);
            }
        }
    }
    let Some((_, theta0)) = best else {
        return Err(diagnose(pin, &sig, &pre));
    };

    // Refine on the inliers, re-classify, repeat until the inlier set is stable.
    let keep_all = n < cfg.min_samples_to_reject;
    let facing = refine_facing(pin, cfg, &pre, &theta0, keep_all);
    if let ObjectModel::OnPlane { up_base } = cfg.object_model {
        // The facing-camera fit only starts the plane fit. Where it leaves too few inliers (its
        // model cannot explain an oblique footprint), the plane fit starts from all samples
        // and classifies them itself.
        let up = Vector3::from(up_base);
        let start = match &facing {
            Ok((inliers, lm)) => Some((lm.theta, inliers.clone())),
            Err(RangingError::TooFewInliers { .. }) => Some((theta0, vec![true; n])),
            Err(_) => None,
        };
        if let Some((theta, inliers)) = start {
            if let Some(estimate) = plane_fit(pin, cfg, &pre, &inliers, &theta, up, keep_all) {
                return Ok(estimate);
            }
        }
    }
    let (inliers, lm) = facing?;
    let theta = lm.theta;
    let (width, height) = (theta[3], theta[4]);
    if !(width.is_finite() && height.is_finite() && width > 0.0 && height > 0.0) {
        return Err(RangingError::NonPhysicalEstimate {
            width_m: width,
            height_m: height,
        });
    }
    let last = n - 1;
    let depth_last = pre[last].depth(&theta);
    if !is_positive(depth_last) {
        return Err(RangingError::ObjectBehindCamera {
            index: last,
            depth_m: depth_last,
        });
    }

    // Covariance.
    let rcond = reciprocal_condition(&lm.normal);
    if rcond < 1.0 / cfg.max_condition_number {
        return Err(RangingError::IllConditioned {
            reciprocal_condition: rcond,
        });
    }
    let n_inliers = count(&inliers);
    let m = 4 * n_inliers;
    let variance_factor = lm.cost / (m as f64 - 5.0);
    let inverse = Cholesky::new(lm.normal)
        .ok_or(RangingError::IllConditioned {
            reciprocal_condition: rcond,
        })?
        .inverse();
    let covariance = if cfg.scale_covariance {
        inverse * variance_factor
    } else {
        inverse
    };
    let rms_residual_px = rms_px(&pre, &inliers, |s| eval(pin, s, &theta).map(|e| e.pred));
    Ok(assemble(
        &pre[last],
        &theta,
        covariance,
        FitSummary {
            inliers,
            rms_residual_px,
            variance_factor,
            iterations: lm.iterations,
            converged: lm.converged,
            sample_index: last,
        },
        ObjectModel::FacingCamera,
        None,
    ))
}

/// Root-mean-square box residual (u, v, w, h pooled) of the inliers under `predict`, pixels.
fn rms_px(pre: &[Pre], inliers: &[bool], predict: impl Fn(&Pre) -> Option<[f64; 4]>) -> f64 {
    let mut ss = 0.0;
    let mut m = 0usize;
    for (s, _) in pre.iter().zip(inliers).filter(|(_, &b)| b) {
        if let Some(pred) = predict(s) {
            ss += (0..4).map(|c| (s.meas[c] - pred[c]).powi(2)).sum::<f64>();
        }
        m += 4;
    }
    (ss / m.max(1) as f64).sqrt()
}

/// What a fit reports besides its parameters and covariance.
struct FitSummary {
    inliers: Vec<bool>,
    rms_residual_px: f64,
    variance_factor: f64,
    iterations: usize,
    converged: bool,
    sample_index: usize,
}

/// The estimate from θ = (P, W, H) and its covariance (either model), the distance and camera-
/// frame position taken in the latest sample `last`.
fn assemble(
    last: &Pre,
    theta: &Vector5<f64>,
    covariance: Matrix5<f64>,
    fit: FitSummary,
    object_model: ObjectModel,
    footprint: Option<Footprint>,
) -> SeagraspEstimate {
    let std = |i: usize| covariance[(i, i)].max(0.0).sqrt();
    let cov_p: Matrix3<f64> = covariance.fixed_view::<3, 3>(0, 0).into_owned();
    let rt = last.rt;
    let centre = Vector3::new(theta[0], theta[1], theta[2]);
    let position_camera_m = rt * (centre - last.p);
    let cov_cam = rt * cov_p * rt.transpose();
    SeagraspEstimate {
        width_m: Measured {
            value: theta[3],
            std: std(3),
        },
        height_m: Measured {
            value: theta[4],
            std: std(4),
        },
        distance_m: Measured {
            value: position_camera_m.x,
            std: cov_cam[(0, 0)].max(0.0).sqrt(),
        },
        position_base_m: Point3::from(centre),
        position_base_std_m: Vector3::new(std(0), std(1), std(2)),
        position_camera_m,
        position_camera_std_m: cov_cam.diagonal().map(|v| v.max(0.0).sqrt()),
        covariance,
        n_inliers: count(&fit.inliers),
        inliers: fit.inliers,
        rms_residual_px: fit.rms_residual_px,
        variance_factor: fit.variance_factor,
        iterations: fit.iterations,
        converged: fit.converged,
        sample_index: fit.sample_index,
        object_model,
        footprint,
    }
}

/// The plane-model refinement of [`ObjectModel::OnPlane`] from the facing-camera solution
/// `theta5` and its inliers.
///
/// The axis lengths are fitted as logarithms, so they stay positive, and a one-sided penalty
/// keeps the footprint no thinner than [`MIN_FOOTPRINT_ASPECT`] (a noisy fit of a thin object
/// otherwise runs to a line segment, where the box no longer depends on the short axis). The
/// cost has local minima in the heading ψ: after a fit from ψ = 0 (where the facing-camera
/// width and height are the extents across and along the view), seven more headings kπ/8 are
/// tried, each started with the axis lengths that reproduce those two extents, by a short fit
/// (30 iterations); the best is refined to convergence. Then the samples are re-classified by their χ² under the plane
/// model until the inlier set is stable. `None` (the caller falls back to the facing-camera
/// fit) if no fit can be made or it is ill-conditioned.
fn plane_fit(
    pin: &Pinhole,
    cfg: &SeagraspConfig,
    pre: &[Pre],
    inliers: &[bool],
    theta5: &Vector5<f64>,
    up: Vector3,
    keep_all: bool,
) -> Option<SeagraspEstimate> {
    let sig = cfg.noise.as_array();
    let basis = PlaneBasis::from_cameras(up, pre)?;
    let lm = |inl: &[bool], t0: Theta6, iterations: usize| {
        levenberg_marquardt_with(
            |tl| {
                let t = from_log_axes(tl);
                let (n, g, c) = plane_normal_equations(pin, &sig, pre, inl, &basis, &t)?;
                // Chain rule: ∂/∂ln A = A·∂/∂A.
                let d = Theta6::new(1.0, 1.0, 1.0, t[3], t[4], 1.0);
                let mut n = SMatrix::<f64, 6, 6>::from_fn(|i, j| n[(i, j)] * d[i] * d[j]);
                let mut g = g.component_mul(&d);
                let mut c = c;
                // The aspect wall: r = (ln(B/A) − ln ρ_min)/w where B/A < ρ_min (and the same
                // with A and B swapped), zero elsewhere.
                for sign in [1.0, -1.0] {
                    let r = (sign * (tl[4] - tl[3]) - MIN_FOOTPRINT_ASPECT.ln()) / ASPECT_WALL;
                    if r < 0.0 {
                        let mut j = Theta6::zeros();
                        j[3] = -sign / ASPECT_WALL;
                        j[4] = sign / ASPECT_WALL;
                        n += j * j.transpose();
                        g += j * r;
                        c += r * r;
                    }
                }
                Some((n, g, c))
            },
            t0,
            iterations,
        )
    };
    // A start in the fitted parametrisation (axes floored at 0.1 mm before the logarithm).
    let log_start = |p: &[f64], a: f64, b: f64, psi: f64| {
        Theta6::new(p[0], p[1], p[2], a.max(1e-4).ln(), b.max(1e-4).ln(), psi)
    };
    // From the facing-camera inliers, and from all samples: the facing model can reject good
    // samples of an oblique footprint that the plane model explains. The result with the lower
    // MSAC score over all samples (χ² truncated at the outlier threshold) wins.
    let fit_from = |inl: Vec<bool>| -> Option<(LmResult<6>, Vec<bool>)> {
        let mut inl = inl;
        let first = lm(
            &inl,
            log_start(theta5.as_slice(), theta5[3].abs(), theta5[4].abs(), 0.0),
            cfg.max_iterations,
        )?;
        let (across, along) = (first.theta[3].exp(), first.theta[4].exp());
        let centre = [first.theta[0], first.theta[1], first.theta[2]];
        let mut best = first;
        let mut best_start: Option<LmResult<6>> = None;
        for k in 1..8 {
            let psi0 = f64::from(k) * std::f64::consts::FRAC_PI_8;
            // Axis lengths whose extents across and along the view are `across` and `along`:
            // across² = A²c² + B²s², along² = A²s² + B²c², solved for A², B² (clamped).
            let (s, c) = psi0.sin_cos();
            let (c2, s2) = (c * c, s * s);
            let det = c2 - s2;
            let floor = (0.1 * across.max(along)).powi(2);
            let (a2, b2) = if det.abs() > 0.2 {
                (
                    ((across * across * c2 - along * along * s2) / det).max(floor),
                    ((along * along * c2 - across * across * s2) / det).max(floor),
                )
            } else {
                let m = (across * across + along * along) / 2.0;
                (m, floor.max(m * 0.1))
            };
            if let Some(r) = lm(&inl, log_start(&centre, a2.sqrt(), b2.sqrt(), psi0), 30) {
                if best_start.as_ref().is_none_or(|b| r.cost < b.cost) {
                    best_start = Some(r);
                }
            }
        }
        if let Some(start) = best_start {
            if start.cost < best.cost {
                if let Some(r) = lm(&inl, start.theta, cfg.max_iterations) {
                    if r.cost < best.cost {
                        best = r;
                    }
                }
            }
        }
        for _round in 0..5 {
            let theta = from_log_axes(&best.theta);
            let next: Vec<bool> = pre
                .iter()
                .map(|s| plane_chi2(pin, &sig, s, &basis, &theta) <= cfg.outlier_chi2)
                .collect();
            if next == inl {
                break;
            }
            let next = if count(&next) >= 2 {
                next
            } else if keep_all {
                vec![true; pre.len()]
            } else {
                break;
            };
            if next == inl {
                break;
            }
            inl = next;
            best = lm(&inl, best.theta, cfg.max_iterations)?;
        }
        Some((best, inl))
    };
    let mut candidates = vec![fit_from(inliers.to_vec())];
    if inliers.iter().any(|&b| !b) {
        candidates.push(fit_from(vec![true; pre.len()]));
    }
    let msac = |r: &LmResult<6>| -> f64 {
        let theta = from_log_axes(&r.theta);
        pre.iter()
            .map(|s| plane_chi2(pin, &sig, s, &basis, &theta).min(cfg.outlier_chi2))
            .sum()
    };
    let (best, inl) = candidates
        .into_iter()
        .flatten()
        .min_by(|(a, _), (b, _)| msac(a).total_cmp(&msac(b)))?;
    // Back to (P, A, B, ψ), with the normal equations of that parametrisation.
    let theta = from_log_axes(&best.theta);
    let (normal, _, cost) = plane_normal_equations(pin, &sig, pre, &inl, &basis, &theta)?;
    let result = LmResult {
        theta,
        normal,
        cost,
        iterations: best.iterations,
        converged: best.converged,
    };
    plane_estimate(pin, cfg, pre, &basis, inl, result)
}

/// The thinnest footprint the plane model represents, short axis over long axis. Without it a
/// noisy fit of a thin object can run to a line segment (the short axis to zero), which the
/// boxes barely distinguish from a thin ellipse; 1:10 is thinner than any fish or skeleton
/// seen from above.
const MIN_FOOTPRINT_ASPECT: f64 = 0.1;

/// Stiffness of the aspect wall: a footprint 5 % (in ln) thinner than the minimum costs as much
/// as a 1σ box residual.
const ASPECT_WALL: f64 = 0.05;

/// (P, ln A, ln B, ψ) → (P, A, B, ψ).
fn from_log_axes(t: &Theta6) -> Theta6 {
    Theta6::new(t[0], t[1], t[2], t[3].exp(), t[4].exp(), t[5])
}

/// Builds the estimate of a plane fit (covariance, extents along the latest image axes,
/// footprint); `None` if it is not physical or ill-conditioned.
fn plane_estimate(
    pin: &Pinhole,
    cfg: &SeagraspConfig,
    pre: &[Pre],
    basis: &PlaneBasis,
    inliers: Vec<bool>,
    lm: LmResult<6>,
) -> Option<SeagraspEstimate> {
    // The axes are positive by construction (fitted as logarithms); they can still overflow.
    let theta = lm.theta;
    if !(theta.iter().all(|v| v.is_finite()) && theta[3] > 0.0 && theta[4] > 0.0) {
        return None;
    }
    let last = pre.len().checked_sub(1)?;
    let depth_last = pre[last].centre_depth(&theta);
    if !is_positive(depth_last) {
        return None;
    }
    // The heading is unobservable for a round footprint, and a thin footprint's short axis
    // can run to zero (the fit reaches the boundary of the model): give their information a
    // floor, as weak priors (heading σ = π/2; each axis σ = its own length, i.e. ln A ± 1), so
    // that the covariance of the other parameters stays defined.
    let mut normal = lm.normal;
    normal[(3, 3)] += 1.0 / (theta[3] * theta[3]);
    normal[(4, 4)] += 1.0 / (theta[4] * theta[4]);
    normal[(5, 5)] += 1.0 / std::f64::consts::FRAC_PI_2.powi(2);
    let rcond = reciprocal_condition(&normal);
    if rcond < 1.0 / cfg.max_condition_number {
        return None;
    }
    let n_inliers = count(&inliers);
    let m = 4 * n_inliers;
    let variance_factor = if m > 6 {
        lm.cost / (m as f64 - 6.0)
    } else {
        1.0
    };
    let inverse = Cholesky::new(normal)?.inverse();
    let cov6 = if cfg.scale_covariance {
        inverse * variance_factor
    } else {
        inverse
    };
    // (P, extents along the latest image's column and row axes on the plane) and their
    // covariance.
    let (theta5, g) = plane_derived(basis, &theta, &pre[last]);
    let covariance: Matrix5<f64> = g * cov6 * g.transpose();
    let std6 = |i: usize| cov6[(i, i)].max(0.0).sqrt();
    let rms_residual_px = rms_px(pre, &inliers, |s| {
        eval_plane(pin, s, basis, &theta).map(|e| e.pred)
    });
    let (d1, d2) = basis.axes(theta[5]);
    let (length, width_fp, axis) = if theta[3] >= theta[4] {
        ((theta[3], std6(3)), (theta[4], std6(4)), d1)
    } else {
        ((theta[4], std6(4)), (theta[3], std6(3)), d2)
    };
    let footprint = Footprint {
        length_m: Measured {
            value: length.0,
            std: length.1,
        },
        width_m: Measured {
            value: width_fp.0,
            std: width_fp.1,
        },
        long_axis_base: axis,
        heading_std_rad: std6(5),
    };
    Some(assemble(
        &pre[last],
        &theta5,
        covariance,
        FitSummary {
            inliers,
            rms_residual_px,
            variance_factor,
            iterations: lm.iterations,
            converged: lm.converged,
            sample_index: last,
        },
        cfg.object_model,
        Some(footprint),
    ))
}

/// Step 3 of [`SeagraspEstimator`] for the facing-camera model: Levenberg–Marquardt on the
/// inliers of `theta0`, re-classification, repeated until the inlier set is stable. The first
/// classification is generous (4·thr) because a two-sample start predicts the other boxes only
/// roughly.
fn refine_facing(
    pin: &Pinhole,
    cfg: &SeagraspConfig,
    pre: &[Pre],
    theta0: &Vector5<f64>,
    keep_all: bool,
) -> Result<(Vec<bool>, LmResult<5>), RangingError> {
    let n = pre.len();
    let sig = cfg.noise.as_array();
    let thr = cfg.outlier_chi2;
    let classify = |t: &Vector5<f64>, limit: f64| -> Vec<bool> {
        pre.iter().map(|s| chi2(pin, &sig, s, t) <= limit).collect()
    };
    let too_few = |inl: &[bool]| RangingError::TooFewInliers {
        inliers: count(inl),
        required: 2,
    };
    let theta0 = *theta0;
    let mut inliers = classify(&theta0, 4.0 * thr);
    if count(&inliers) < 2 {
        if !keep_all {
            return Err(too_few(&inliers));
        }
        inliers = vec![true; n];
    }
    let mut theta = theta0;
    let mut result = None;
    for _round in 0..10 {
        let lm = levenberg_marquardt(pin, &sig, pre, &inliers, theta, cfg.max_iterations)
            .ok_or_else(|| diagnose(pin, &sig, pre))?;
        theta = lm.theta;
        let next = classify(&theta, thr);
        let stable = next == inliers;
        result = Some(lm);
        if stable {
            break;
        }
        if count(&next) < 2 {
            if !keep_all {
                return Err(too_few(&next));
            }
            // Too few samples to tell which is wrong: fit them all (stable by definition).
            if inliers.iter().all(|&b| b) {
                break;
            }
            inliers = vec![true; n];
            result = None;
            continue;
        }
        inliers = next;
        result = None;
    }
    let lm = match result {
        Some(lm) => lm,
        None => levenberg_marquardt(pin, &sig, pre, &inliers, theta, cfg.max_iterations)
            .ok_or_else(|| diagnose(pin, &sig, pre))?,
    };
    Ok((inliers, lm))
}
