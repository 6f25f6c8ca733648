//! §4.1.2 of paper 2: the galvanometer, the mirror and the laser plane in air.

use super::helpers::*;
use super::scoring::*;
use super::*;
use crate::pose::estimate_planar_pose;
use crate::CalibError;
use nalgebra::{DVector, Matrix3, Rotation3};
use seagrasp_geometry::{CameraModel, Point3, Vector3};
use seagrasp_scanner::{PoseRpy, ScannerModel};
use std::time::Instant;

// ---------------------------------------------------------------------------------------------
// §4.1.2

/// A stripe pixel's ray (unit direction from the camera centre, in air) and the distance along
/// it to its target plane.
#[derive(Debug, Clone, Copy)]
pub(super) struct AirPoint {
    step: i32,
    dir: Vector3,
    depth_m: f64,
}

/// The planar model of the in-air laser (§4.1.2): the mirror frame (`x_M` the axis, `z_M` the
/// mirror normal at step 0), `ρ`, `δ` and the laser plane `n_l · p = d_l`.
#[derive(Debug, Clone, Copy)]
pub(super) struct PlaneModel {
    rot_m: Rotation3<f64>,
    origin: Vector3,
    rho: f64,
    delta: f64,
    n_l: Vector3,
    d_l: f64,
}

impl PlaneModel {
    fn mirror(&self, step: i32) -> (Vector3, f64) {
        let th = f64::from(step) * self.rho;
        let m = self.rot_m * Vector3::new(0.0, -th.sin(), th.cos());
        (m, m.dot(&self.origin) + self.delta)
    }
    /// The plane of the light leaving the mirror at `step`.
    fn out_plane(&self, step: i32) -> (Vector3, f64) {
        let (m, c) = self.mirror(step);
        reflect_plane(&self.n_l, self.d_l, &m, c)
    }
    fn residuals(&self, pts: &[AirPoint]) -> DVector<f64> {
        DVector::from_iterator(
            pts.len(),
            pts.iter().map(|p| {
                let (n, d) = self.out_plane(p.step);
                let den = n.dot(&p.dir);
                if den.abs() < 1e-9 {
                    1.0
                } else {
                    d / den - p.depth_m
                }
            }),
        )
    }
    /// Parameters `[ω (3), t_y, t_z, ρ, t_l, d_l]` relative to `self` (laser normal
    /// `(0, cos t_l, sin t_l)`: the gauge, see the module docs); `δ` is kept.
    fn with_params(&self, x: &[f64]) -> Self {
        let rot = self.rot_m * Rotation3::from_scaled_axis(Vector3::new(x[0], x[1], x[2]));
        Self {
            rot_m: rot,
            origin: self.origin + self.rot_m * Vector3::new(0.0, x[3], x[4]),
            rho: x[5],
            delta: self.delta,
            n_l: Vector3::new(0.0, x[6].cos(), x[6].sin()),
            d_l: x[7],
        }
    }
}

/// The result of §4.1.2: the in-air model (the nominal's ports and specifications kept) and the
/// fitted planes of the steps.
#[derive(Debug, Clone)]
pub struct InAirLaser {
    /// The model with the calibrated camera, mirror–galvanometer and laser pose.
    pub model: ScannerModel,
    /// `(step, normal, offset)` of every fitted plane `π̂_{s_j}`.
    pub step_planes: Vec<(i32, Vector3, f64)>,
}

/// §4.1.2: the mirror–galvanometer `Π = {ρ, δ, {C}t{M}}` and the laser pose `{C}t{L}` from
/// in-air stripes on target planes (module docs). `nominal` gives the specifications (laser
/// aperture, mirror size, media) and the design laser–mirror distance.
///
/// # Errors
/// [`CalibError::TooFewViews`] when fewer than `min_laser_views` targets are found;
/// [`CalibError::DegenerateViews`] for parallel targets or collinear stripe points;
/// [`CalibError::NoStripe`] when no frame has a stripe; [`CalibError::TooFewSteps`] when fewer
/// than `min_steps` steps can be fitted; [`CalibError::NotConverged`].
pub fn in_air_laser(
    camera: &CameraModel,
    data: &ScannerData,
    nominal: &ScannerModel,
    options: &ScannerCalibOptions,
    truth: Option<&ScannerModel>,
) -> Result<(InAirLaser, StepReport), CalibError> {
    let t0 = Instant::now();
    let object = data.board.object_points();
    let mut rejected = Vec::new();
    let mut normals = Vec::new();
    let mut points: Vec<AirPoint> = Vec::new();
    let mut stripes = StripeCount::default();
    for v in &data.air_laser {
        let pose = match estimate_planar_pose(camera, &object, &v.board_corners) {
            Ok(p) => p.camera_from_target,
            Err(e) => {
                rejected.push((v.name.clone(), format!("target pose: {e}")));
                continue;
            }
        };
        let n = pose.rotation * Vector3::z();
        let d = n.dot(&pose.translation.vector);
        normals.push(n);
        for f in stripe_frames(v, options, &mut stripes, &mut rejected) {
            for px in spread(&f.pixels, options.points_per_frame) {
                let Ok(dir) = camera.unproject(&px) else {
                    continue;
                };
                let den = n.dot(&dir);
                if den.abs() < 1e-6 || d / den <= 0.0 {
                    continue;
                }
                points.push(AirPoint {
                    step: f.step,
                    dir: dir.into_inner(),
                    depth_m: d / den,
                });
            }
        }
    }
    check_laser_views(
        "in-air laser calibration (§4.1.2)",
        normals.len(),
        &stripes,
        options,
        &rejected,
    )?;
    check_target_spread(
        &normals,
        options.min_target_spread_deg,
        "in-air laser (§4.1.2)",
    )?;
    // Plane per step.
    let mut steps: Vec<i32> = points.iter().map(|p| p.step).collect();
    steps.sort_unstable();
    steps.dedup();
    let mut planes: Vec<(i32, Vector3, f64)> = Vec::new();
    let mut step_rejected = Vec::new();
    let mut inlier = vec![true; points.len()];
    for &s in &steps {
        let idx: Vec<usize> = (0..points.len()).filter(|&i| points[i].step == s).collect();
        let pts: Vec<Point3> = idx
            .iter()
            .map(|&i| Point3::from(points[i].dir * points[i].depth_m))
            .collect();
        match robust_plane(&pts) {
            Some((n, d, ratio, keep)) if ratio > 0.05 => {
                for (k, &i) in idx.iter().enumerate() {
                    inlier[i] = keep[k];
                }
                planes.push((s, n, d));
            }
            Some((_, _, ratio, _)) => {
                idx.iter().for_each(|&i| inlier[i] = false);
                step_rejected.push((
                    format!("step {s}"),
                    format!("stripe points nearly collinear (spread ratio {ratio:.3}): the targets of this step lie in one plane"),
                ))
            }
            None => {
                idx.iter().for_each(|&i| inlier[i] = false);
                step_rejected.push((format!("step {s}"), "fewer than 3 points".to_owned()))
            }
        }
    }
    let outliers = inlier.iter().filter(|k| !**k).count();
    if outliers > 0 {
        rejected.push((
            "stripe points".to_owned(),
            format!("{outliers} off their step's plane (background, reflections)"),
        ));
    }
    let points: Vec<AirPoint> = points
        .iter()
        .zip(&inlier)
        .filter(|(_, k)| **k)
        .map(|(p, _)| *p)
        .collect();
    if planes.len() < options.min_steps.max(2) {
        return Err(CalibError::TooFewSteps {
            what: "in-air laser calibration (§4.1.2)",
            usable: planes.len(),
            required: options.min_steps.max(2),
            rejected: step_rejected,
        });
    }
    rejected.extend(step_rejected);
    // Consistent normal orientation: towards +z… of the camera at the first, then each like its
    // predecessor.
    if planes[0].1.x < 0.0 {
        planes[0].1 = -planes[0].1;
        planes[0].2 = -planes[0].2;
    }
    for j in 1..planes.len() {
        if planes[j].1.dot(&planes[j - 1].1) < 0.0 {
            planes[j].1 = -planes[j].1;
            planes[j].2 = -planes[j].2;
        }
    }
    // Galvanometer axis: mean direction of the consecutive intersection lines.
    let mut axis = Vector3::zeros();
    for w in planes.windows(2) {
        let l = w[0].1.cross(&w[1].1);
        let l = l * (f64::from(w[1].0 - w[0].0)).signum();
        axis += l.normalize();
    }
    let axis = axis
        .try_normalize(1e-12)
        .ok_or_else(|| CalibError::DegenerateViews {
            reason: "in-air laser (§4.1.2): the step planes do not rotate about a common axis"
                .to_owned(),
        })?;
    // Axis point: where the step planes meet, in the plane a·p = 0 through the camera centre —
    // the least-squares point of all of them rather than the mean of consecutive pairs'
    // intersections (planes 2–4° apart meet in badly conditioned lines; all of them together
    // span the whole sweep).
    let mut ata = axis * axis.transpose() * 1e3;
    let mut atb = Vector3::zeros();
    let mut rho_sum = 0.0;
    for &(_, n, d) in &planes {
        ata += n * n.transpose();
        atb += n * d;
    }
    for w in planes.windows(2) {
        rho_sum += angle_between(&w[0].1, &w[1].1) / (2.0 * f64::from(w[1].0 - w[0].0).abs());
    }
    let origin = ata
        .lu()
        .solve(&atb)
        .filter(|x| x.iter().all(|v| v.is_finite()))
        .ok_or_else(|| CalibError::DegenerateViews {
            reason: "in-air laser (§4.1.2): the step planes do not meet in a line".to_owned(),
        })?;
    let rho = rho_sum / (planes.len() - 1) as f64;
    // The mirror's zero angle φ (the gauge: the laser plane reflected back contains x_C) and
    // the branch whose light comes from the design's side of the mirror.
    let m_ref = (planes[0].1 - axis * planes[0].1.dot(&axis)).normalize();
    let y_ref = axis.cross(&m_ref);
    let rot_for = |phi: f64| -> Rotation3<f64> {
        let z = m_ref * phi.cos() + y_ref * phi.sin();
        Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[axis, z.cross(&axis), z]))
    };
    let back_reflected = |phi: f64| -> (Vector3, f64) {
        let pm = PlaneModel {
            rot_m: rot_for(phi),
            origin,
            rho,
            delta: nominal.mirror.surface_offset_m,
            n_l: Vector3::z(),
            d_l: 0.0,
        };
        let mut n_sum = Vector3::zeros();
        let mut d_sum = 0.0;
        let (n0, _) = {
            let (m, c) = pm.mirror(planes[0].0);
            reflect_plane(&planes[0].1, planes[0].2, &m, c)
        };
        for &(s, n, d) in &planes {
            let (m, c) = pm.mirror(s);
            let (nl, dl) = reflect_plane(&n, d, &m, c);
            let sg = nl.dot(&n0).signum();
            n_sum += nl * sg;
            d_sum += dl * sg;
        }
        let norm = n_sum.norm();
        (n_sum / norm, d_sum / norm)
    };
    let g = |phi: f64| back_reflected(phi).0.x;
    let mut roots = Vec::new();
    let n_scan = 720;
    let pi = std::f64::consts::PI;
    for i in 0..n_scan {
        let (mut a, mut b) = (
            -pi + 2.0 * pi * i as f64 / n_scan as f64,
            -pi + 2.0 * pi * (i + 1) as f64 / n_scan as f64,
        );
        let (mut ga, gb) = (g(a), g(b));
        if ga.signum() == gb.signum() {
            continue;
        }
        for _ in 0..60 {
            let m = 0.5 * (a + b);
            let gm = g(m);
            if gm.signum() == ga.signum() {
                a = m;
                ga = gm;
            } else {
                b = m;
            }
        }
        roots.push(0.5 * (a + b));
    }
    // The outgoing light at the first step goes into the scene (+z); the mirror faces it, and
    // the incoming light comes from the design laser's side.
    let out_dir = {
        let o = axis.cross(&planes[0].1).normalize();
        if o.z < 0.0 {
            -o
        } else {
            o
        }
    };
    let f_nominal = nominal.camera_from_laser.to_pose().translation.vector;
    let mut best: Option<(f64, PlaneModel, Vector3)> = None;
    for phi in roots {
        let rot_m = rot_for(phi);
        let (n_l, d_l) = back_reflected(phi);
        let pm = PlaneModel {
            rot_m,
            origin,
            rho,
            delta: nominal.mirror.surface_offset_m,
            n_l,
            d_l,
        };
        let (m, _) = pm.mirror(planes[0].0);
        if m.dot(&out_dir) <= 0.0 {
            continue;
        }
        let d_in = out_dir - m * (2.0 * out_dir.dot(&m));
        let side = (origin - f_nominal).dot(&d_in);
        if best.as_ref().is_none_or(|b| side > b.0) {
            best = Some((side, pm, d_in));
        }
    }
    let Some((_, closed, _)) = best else {
        return Err(CalibError::DegenerateViews {
            reason: "in-air laser (§4.1.2): no mirror orientation reflects the step planes back onto one laser plane containing the camera x axis".to_owned(),
        });
    };
    // Refinement of Π and π_l on the paper's error.
    let t_l0 = closed.n_l.z.atan2(closed.n_l.y);
    let x0 = [0.0, 0.0, 0.0, 0.0, 0.0, closed.rho, t_l0, closed.d_l];
    let initial_rms = rms(&closed.residuals(&points));
    let f = |x: &[f64]| closed.with_params(x).residuals(&points);
    let scale = [
        1e-2,
        1e-2,
        1e-2,
        1e-3,
        1e-3,
        rho.abs().max(1e-9),
        1e-2,
        1e-3,
    ];
    let (x, refined_rms) = least_squares("in-air laser refinement (§4.1.2)", &f, &x0, &scale)?;
    let pm = closed.with_params(&x);
    // Laser frame on π_l: z_L its normal, y_L ⊥ z_L and the normal of π̂_{s_0}, x_L towards the
    // mirror, at the design distance from the mirror's hit line.
    let (m0, c0) = pm.mirror(0);
    let (ns0, _) = pm.out_plane(0);
    let axis = pm.rot_m * Vector3::x();
    let mut y_l = pm.n_l.cross(&ns0).normalize();
    if y_l.dot(&axis) < 0.0 {
        y_l = -y_l;
    }
    let out0 = {
        let o = axis.cross(&ns0).normalize();
        if o.z < 0.0 {
            -o
        } else {
            o
        }
    };
    let d_in = out0 - m0 * (2.0 * out0.dot(&m0));
    let x_l = (d_in - y_l * d_in.dot(&y_l)).normalize();
    let z_l = x_l.cross(&y_l);
    let hit = three_planes([(pm.n_l, pm.d_l), (m0, c0), (axis, axis.dot(&pm.origin))]).ok_or(
        CalibError::DegenerateViews {
            reason: "in-air laser (§4.1.2): the laser plane is parallel to the mirror".to_owned(),
        },
    )?;
    let nominal_distance = {
        let cm = nominal
            .mirror
            .camera_from_mirror
            .to_pose()
            .translation
            .vector;
        (f_nominal - cm).norm()
    };
    let focal = hit.coords - x_l * nominal_distance;
    let mut model = *nominal;
    model.camera = *camera;
    model.mirror.camera_from_mirror = PoseRpy::from_pose(&pose_from_axes(
        pm.origin,
        axis,
        pm.rot_m * Vector3::y(),
        pm.rot_m * Vector3::z(),
    ));
    model.mirror.step_rad = pm.rho;
    model.mirror.surface_offset_m = pm.delta;
    model.camera_from_laser = PoseRpy::from_pose(&pose_from_axes(focal, x_l, y_l, z_l));
    let mut errors = Vec::new();
    if let Some(t) = truth {
        errors = in_air_laser_errors(&model, t, &planes);
    }
    let report = StepReport {
        section: "4.1.2",
        name: "in-air laser: galvanometer axis, rho, delta, mirror pose, laser plane and pose",
        residual_name: "rms_along_ray_mm",
        residual: refined_rms * 1e3,
        initial_residual: Some(initial_rms * 1e3),
        observations: points.len(),
        views_used: normals.len(),
        rejected,
        errors,
        time_s: t0.elapsed().as_secs_f64(),
    };
    Ok((
        InAirLaser {
            model,
            step_planes: planes,
        },
        report,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use seagrasp_scanner::Scanner;

    #[test]
    fn plane_model_matches_traced_light() {
        let m = gauge_fixed(&ScannerModel::default());
        let cm = m.mirror.camera_from_mirror.to_pose();
        let cl = m.camera_from_laser.to_pose();
        let n_l = cl.rotation * Vector3::z();
        let pm = PlaneModel {
            rot_m: cm.rotation.to_rotation_matrix(),
            origin: cm.translation.vector,
            rho: m.mirror.step_rad,
            delta: m.mirror.surface_offset_m,
            n_l,
            d_l: n_l.dot(&cl.translation.vector),
        };
        let s = Scanner::new(m.with_transparent_ports()).unwrap();
        for step in [-1000, 0, 600] {
            let (n, d) = pm.out_plane(step);
            for alpha in [-0.3, 0.1] {
                let r = *s.trace_laser(step, alpha).unwrap().in_water();
                for t in [0.3, 0.9] {
                    let e = n.dot(&r.at(t).coords) - d;
                    assert!(e.abs() < 1e-9, "step {step}: {e}");
                }
            }
        }
    }
}
