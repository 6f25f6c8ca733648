//! Registration of an object model to a scene cluster: world_from_object with its covariance.
//!
//! - **Global start** (no initial guess): the cluster's centroid and principal axis (PCA)
//!   against the model's, trying both directions of the axis and `roll_steps` rotations about
//!   it (an elongated, nearly rotation-symmetric object such as an amphora: only the handles
//!   break the symmetry), each refined by a few ICP iterations on a subsample and scored by
//!   the truncated quadratic (MSAC) loss of the point-to-point distances; with a floor hint
//!   the axis is laid parallel to the floor and the model rests on it. This is the
//!   PCA-alignment-with-symmetric-alternatives start of e.g. Rusu's clustered viewpoint
//!   feature pipelines, not a feature-based global registration.
//! - **Refinement**: point-to-plane ICP (Chen & Medioni 1992), linearised as Low 2004
//!   (*Linear least-squares optimization for point-to-plane ICP*, UNC TR04-004), from scene to
//!   model (each scene point's nearest model point and normal, so a partial view is fine),
//!   Huber-weighted (k = 1.345 robust σ, σ by the MAD) with a correspondence gate that shrinks
//!   to `gate_factor` × the RMS distance.
//! - **Covariance**: `σ² (JᵀWJ)⁻¹` of the point-to-plane Gauss–Newton problem at the solution,
//!   σ² the weighted residual variance (Bengtsson & Baerveldt 2003; Censi, *An accurate
//!   closed-form estimate of ICP's covariance*, ICRA 2007, neglecting the data-association
//!   term). It is the covariance of `ε = (δt, δθ)` with `world_from_object_true ≈ pose ·
//!   Isometry3::new(δt, δθ)`: a right perturbation, in the **object** frame, translation
//!   first; [`Registration::covariance_world`] gives it as a left perturbation in the world
//!   frame.

use crate::model::ModelCloud;
use crate::{check_finite, check_positive, CloudError, Matrix6, Plane, Point3, Pose, Vector3};
use nalgebra::{Matrix3, SymmetricEigen, Translation3, Unit, UnitQuaternion, Vector6};
use std::f64::consts::PI;

/// ICP and global-start settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IcpConfig {
    /// Most refinement iterations.
    pub max_iterations: usize,
    /// Correspondence gate at the start of the refinement, metres.
    pub max_correspondence_m: f64,
    /// Smallest gate, metres (above the model's sample spacing plus the noise).
    pub min_correspondence_m: f64,
    /// After each iteration the gate becomes `max(min, min(gate, gate_factor × RMS distance))`.
    pub gate_factor: f64,
    /// Converged when an update moves less than this, metres …
    pub translation_tolerance_m: f64,
    /// … and turns less than this, radians.
    pub rotation_tolerance_rad: f64,
    /// A scene point within this of the model is an inlier (inlier fraction, start score), m.
    pub inlier_threshold_m: f64,
    /// Rotations about the principal axis tried by the global start (per axis direction).
    pub roll_steps: usize,
    /// ICP iterations per global-start hypothesis.
    pub start_iterations: usize,
    /// Scene points (a stride subsample) used per global-start hypothesis.
    pub start_sample: usize,
    /// Correspondence gate of the global start's hypotheses, metres.
    pub start_correspondence_m: f64,
    /// The floor (world frame, normal pointing up into the water), if known: the global start
    /// lays the model's axis parallel to it and rests the model on it.
    pub floor: Option<Plane>,
}

impl Default for IcpConfig {
    fn default() -> Self {
        Self {
            max_iterations: 50,
            max_correspondence_m: 0.05,
            min_correspondence_m: 0.01,
            gate_factor: 3.0,
            translation_tolerance_m: 1e-5,
            rotation_tolerance_rad: 1e-5,
            inlier_threshold_m: 0.005,
            roll_steps: 12,
            start_iterations: 12,
            start_sample: 400,
            start_correspondence_m: 0.1,
            floor: None,
        }
    }
}

/// A registration result.
#[derive(Debug, Clone, PartialEq)]
pub struct Registration {
    /// `world_from_object`.
    pub pose: Pose,
    /// RMS point-to-plane residual of the correspondences, metres.
    pub rmse_m: f64,
    /// Fraction of the scene points within [`IcpConfig::inlier_threshold_m`] of the model.
    pub inlier_fraction: f64,
    /// Covariance of the pose error `(δt, δθ)` (object frame, right perturbation; see the
    /// module docs), m² / rad².
    pub covariance: Matrix6,
    /// Refinement iterations run.
    pub iterations: usize,
    /// Whether the refinement met the tolerances before `max_iterations`.
    pub converged: bool,
    /// Correspondences in the last iteration.
    pub correspondences: usize,
}

impl Registration {
    /// The covariance as that of a left perturbation in the world frame,
    /// `world_from_object_true ≈ Isometry3::new(δt_w, δθ_w) · pose`: `Ad Σ Adᵀ` with
    /// `Ad = [[R, [p]× R], [0, R]]` (R, p of `pose`).
    pub fn covariance_world(&self) -> Matrix6 {
        let r = self.pose.rotation.to_rotation_matrix().into_inner();
        let p = self.pose.translation.vector;
        let mut ad = Matrix6::zeros();
        ad.fixed_view_mut::<3, 3>(0, 0).copy_from(&r);
        ad.fixed_view_mut::<3, 3>(0, 3)
            .copy_from(&(p.cross_matrix() * r));
        ad.fixed_view_mut::<3, 3>(3, 3).copy_from(&r);
        ad * self.covariance * ad.transpose()
    }
}

/// Registers `model` (object frame) to the `scene` cluster (world frame): `initial` is a
/// `world_from_object` guess; `None` runs the global start (module docs).
///
/// # Errors
/// [`CloudError::Degenerate`] for fewer than 10 scene points, too few correspondences, or a
/// scene that does not constrain all six degrees of freedom (the Gauss–Newton Hessian is
/// singular, e.g. a plane or a bare cylinder); [`CloudError::InvalidParameter`] for bad
/// settings; [`CloudError::NonFinite`] for a non-finite point or initial pose.
pub fn register(
    model: &ModelCloud,
    scene: &[Point3],
    initial: Option<Pose>,
    config: &IcpConfig,
) -> Result<Registration, CloudError> {
    check_config(config)?;
    if scene.len() < 10 {
        return Err(CloudError::Degenerate {
            what: "register",
            reason: format!("{} scene points; need at least 10", scene.len()),
        });
    }
    check_finite("register scene", scene)?;
    let start = match initial {
        Some(p) => {
            let v = p.to_homogeneous();
            if !v.iter().all(|c| c.is_finite()) {
                return Err(CloudError::NonFinite {
                    what: "register initial pose",
                    index: 0,
                });
            }
            p
        }
        None => global_start(model, scene, config)?,
    };
    let run = icp(
        model,
        scene,
        start.inverse(),
        config.max_iterations,
        config.max_correspondence_m,
        config,
    );
    let h = run.hessian;
    let eig = SymmetricEigen::new(h);
    let (lo, hi) = eig
        .eigenvalues
        .iter()
        .fold((f64::INFINITY, 0.0f64), |(lo, hi), &e| {
            (lo.min(e), hi.max(e))
        });
    if run.correspondences < 7 || lo.is_nan() || lo <= 1e-12 * hi {
        return Err(CloudError::Degenerate {
            what: "register",
            reason: format!(
                "{} correspondences; Hessian eigenvalues {lo:.3e}..{hi:.3e}: the scene does not \
                 constrain all six degrees of freedom",
                run.correspondences
            ),
        });
    }
    let inv = eig.eigenvectors
        * Matrix6::from_diagonal(&eig.eigenvalues.map(|e| 1.0 / e))
        * eig.eigenvectors.transpose();
    let pose = run.object_from_world.inverse();
    let inliers = inlier_count(
        model,
        scene,
        &run.object_from_world,
        config.inlier_threshold_m,
    );
    Ok(Registration {
        pose,
        rmse_m: run.rmse_m,
        inlier_fraction: inliers as f64 / scene.len() as f64,
        covariance: inv * run.sigma2,
        iterations: run.iterations,
        converged: run.converged,
        correspondences: run.correspondences,
    })
}

fn check_config(c: &IcpConfig) -> Result<(), CloudError> {
    check_positive("max_correspondence_m", c.max_correspondence_m)?;
    check_positive("min_correspondence_m", c.min_correspondence_m)?;
    check_positive("gate_factor", c.gate_factor)?;
    check_positive("translation_tolerance_m", c.translation_tolerance_m)?;
    check_positive("rotation_tolerance_rad", c.rotation_tolerance_rad)?;
    check_positive("inlier_threshold_m", c.inlier_threshold_m)?;
    check_positive("start_correspondence_m", c.start_correspondence_m)?;
    for (name, v) in [
        ("max_iterations", c.max_iterations),
        ("roll_steps", c.roll_steps),
        ("start_sample", c.start_sample),
    ] {
        if v == 0 {
            return Err(CloudError::InvalidParameter {
                name,
                value: "0".into(),
                reason: "must be at least 1",
            });
        }
    }
    Ok(())
}

/// The state after an ICP run.
struct IcpRun {
    object_from_world: Pose,
    hessian: Matrix6,
    sigma2: f64,
    rmse_m: f64,
    iterations: usize,
    converged: bool,
    correspondences: usize,
}

/// One linearisation at `x` (object_from_world): `(H, g, Σw r², Σw, n, Σd²)` over the
/// correspondences within `gate`, Huber-weighted.
fn linearise(
    model: &ModelCloud,
    scene: &[Point3],
    x: &Pose,
    gate: f64,
) -> (Matrix6, Vector6<f64>, f64, f64, usize, f64) {
    let mut rows: Vec<(Vector6<f64>, f64, f64)> = Vec::with_capacity(scene.len());
    for p in scene {
        let q = x * p;
        let (j, d) = model.index().nearest(&q);
        if d > gate {
            continue;
        }
        let n = model.normals()[j];
        let r = n.dot(&(q - model.points()[j]));
        let qn = q.coords.cross(&n);
        rows.push((Vector6::new(n.x, n.y, n.z, qn.x, qn.y, qn.z), r, d));
    }
    let mut abs: Vec<f64> = rows.iter().map(|r| r.1.abs()).collect();
    let sigma = if abs.is_empty() {
        1.0
    } else {
        let mid = abs.len() / 2;
        let (_, m, _) = abs.select_nth_unstable_by(mid, f64::total_cmp);
        (1.4826 * *m).max(1e-6)
    };
    let k = 1.345 * sigma;
    let (mut h, mut g) = (Matrix6::zeros(), Vector6::zeros());
    let (mut wr2, mut wsum, mut d2) = (0.0, 0.0, 0.0);
    for (jac, r, d) in &rows {
        let w = if r.abs() <= k { 1.0 } else { k / r.abs() };
        h += jac * jac.transpose() * w;
        g += jac * (w * r);
        wr2 += w * r * r;
        wsum += w;
        d2 += d * d;
    }
    (h, g, wr2, wsum, rows.len(), d2)
}

fn icp(
    model: &ModelCloud,
    scene: &[Point3],
    mut x: Pose,
    iterations: usize,
    gate0: f64,
    cfg: &IcpConfig,
) -> IcpRun {
    let mut gate = gate0.max(cfg.min_correspondence_m);
    let mut converged = false;
    let mut done = 0;
    for _ in 0..iterations {
        let (h, g, _, _, n, d2) = linearise(model, scene, &x, gate);
        done += 1;
        if n < 6 {
            break;
        }
        // A whisper of damping keeps a near-singular step (a hypothesis far off) finite.
        let damped = h + Matrix6::identity() * (1e-12 * h.trace()).max(1e-300);
        let Some(step) = damped.cholesky().map(|c| c.solve(&(-g))) else {
            break;
        };
        let (t, w) = (
            step.fixed_rows::<3>(0).into_owned(),
            step.fixed_rows::<3>(3).into_owned(),
        );
        if !(t.norm().is_finite() && w.norm().is_finite()) {
            break;
        }
        x = Pose::new(t, w) * x;
        let rms = (d2 / n as f64).sqrt();
        gate = (cfg.gate_factor * rms)
            .min(gate)
            .max(cfg.min_correspondence_m);
        if t.norm() < cfg.translation_tolerance_m && w.norm() < cfg.rotation_tolerance_rad {
            converged = true;
            break;
        }
    }
    let (h, _, wr2, wsum, n, _) = linearise(model, scene, &x, gate);
    let dof = (wsum - 6.0).max(1.0);
    IcpRun {
        object_from_world: x,
        hessian: h,
        sigma2: wr2 / dof,
        rmse_m: if wsum > 0.0 {
            (wr2 / wsum).sqrt()
        } else {
            f64::INFINITY
        },
        iterations: done,
        converged,
        correspondences: n,
    }
}

fn inlier_count(model: &ModelCloud, scene: &[Point3], x: &Pose, threshold: f64) -> usize {
    scene
        .iter()
        .filter(|p| model.index().nearest(&(x * *p)).1 <= threshold)
        .count()
}

/// Centroid and unit principal axis (largest eigenvector of the scatter).
fn principal_axis(points: &[Point3]) -> (Vector3, Vector3) {
    let c = points.iter().fold(Vector3::zeros(), |a, p| a + p.coords) / points.len() as f64;
    let m = points.iter().fold(Matrix3::zeros(), |m, p| {
        let d = p.coords - c;
        m + d * d.transpose()
    });
    let eig = SymmetricEigen::new(m);
    let i = eig.eigenvalues.imax();
    (c, eig.eigenvectors.column(i).into_owned())
}

/// The rotation taking unit `a` onto unit `b` (a half turn about a perpendicular when they are
/// opposite).
fn align(a: &Vector3, b: &Vector3) -> UnitQuaternion<f64> {
    UnitQuaternion::rotation_between(a, b).unwrap_or_else(|| {
        let perp = if a.x.abs() < 0.9 {
            Vector3::x()
        } else {
            Vector3::y()
        };
        UnitQuaternion::from_axis_angle(&Unit::new_normalize(a.cross(&perp)), PI)
    })
}

fn global_start(model: &ModelCloud, scene: &[Point3], cfg: &IcpConfig) -> Result<Pose, CloudError> {
    let (cm, em) = principal_axis(model.points());
    let (cs, mut es) = principal_axis(scene);
    if let Some(floor) = &cfg.floor {
        let n = floor.normal.into_inner();
        if let Some(e) = (es - n * n.dot(&es)).try_normalize(1e-9) {
            es = e;
        }
    }
    let stride = scene.len().div_ceil(cfg.start_sample).max(1);
    let sample: Vec<Point3> = scene.iter().step_by(stride).copied().collect();
    let tau2 = cfg.inlier_threshold_m.powi(2);
    let mut best: Option<(f64, Pose)> = None;
    for dir in [es, -es] {
        for k in 0..cfg.roll_steps {
            let roll = UnitQuaternion::from_axis_angle(
                &Unit::new_normalize(em),
                2.0 * PI * k as f64 / cfg.roll_steps as f64,
            );
            let r = align(&em, &dir) * roll;
            let mut t = cs - r * cm;
            if let Some(floor) = &cfg.floor {
                let n = floor.normal.into_inner();
                let lowest = model
                    .points()
                    .iter()
                    .map(|m| n.dot(&(r * m.coords + t)))
                    .fold(f64::INFINITY, f64::min);
                t += n * (floor.offset_m - lowest);
            }
            let start = Pose::from_parts(Translation3::from(t), r);
            let run = icp(
                model,
                &sample,
                start.inverse(),
                cfg.start_iterations,
                cfg.start_correspondence_m,
                cfg,
            );
            let x = run.object_from_world;
            let score: f64 = sample
                .iter()
                .map(|p| model.index().nearest(&(x * p)).1.powi(2).min(tau2))
                .sum();
            if best.as_ref().is_none_or(|b| score < b.0) {
                best = Some((score, x.inverse()));
            }
        }
    }
    best.map(|b| b.1).ok_or(CloudError::Degenerate {
        what: "register global start",
        reason: "no hypothesis".into(),
    })
}
