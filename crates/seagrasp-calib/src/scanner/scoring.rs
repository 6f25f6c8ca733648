//! Scoring against the true model (simulation): the gauge the truth is brought to, and the
//! parameter errors of each step.

use super::helpers::*;
use super::*;
use nalgebra::UnitQuaternion;
use seagrasp_geometry::{Pose, Vector3};
use seagrasp_scanner::{PoseRpy, Scanner, ScannerModel, Viewport};

/// `model` with its mirror's zero angle and its laser turned about the galvanometer axis (by
/// `β` and `2β`) so that the laser plane contains the camera's `x` axis — the gauge of
/// [`in_air_laser`] (module docs). Every ray after the mirror is unchanged up to `2δβ`.
pub fn gauge_fixed(model: &ScannerModel) -> ScannerModel {
    let cm = model.mirror.camera_from_mirror.to_pose();
    let cl = model.camera_from_laser.to_pose();
    let a = cm.rotation * Vector3::x();
    let a_unit = nalgebra::Unit::new_normalize(a);
    let n = cl.rotation * Vector3::z();
    let f = |psi: f64| (UnitQuaternion::from_axis_angle(&a_unit, psi) * n).x;
    let pi = std::f64::consts::PI;
    let mut best: Option<f64> = None;
    let n_scan = 720;
    for i in 0..n_scan {
        let (mut lo, mut hi) = (
            -pi / 2.0 + pi * i as f64 / n_scan as f64,
            -pi / 2.0 + pi * (i + 1) as f64 / n_scan as f64,
        );
        let (mut flo, fhi) = (f(lo), f(hi));
        if flo.signum() == fhi.signum() {
            continue;
        }
        for _ in 0..60 {
            let m = 0.5 * (lo + hi);
            let fm = f(m);
            if fm.signum() == flo.signum() {
                lo = m;
                flo = fm;
            } else {
                hi = m;
            }
        }
        let r = 0.5 * (lo + hi);
        if best.is_none_or(|b| r.abs() < b.abs()) {
            best = Some(r);
        }
    }
    let Some(psi) = best else {
        return *model;
    };
    let turn = UnitQuaternion::from_axis_angle(&a_unit, psi);
    let half = UnitQuaternion::from_axis_angle(&a_unit, psi / 2.0);
    let centre = cm.translation.vector;
    let mut out = *model;
    out.mirror.camera_from_mirror =
        PoseRpy::from_pose(&Pose::from_parts(cm.translation, half * cm.rotation));
    out.camera_from_laser = PoseRpy::from_pose(&Pose::from_parts(
        nalgebra::Translation3::from(centre + turn * (cl.translation.vector - centre)),
        turn * cl.rotation,
    ));
    out
}

pub(super) fn perr(name: &str, estimate: f64, truth: f64) -> ParameterError {
    ParameterError {
        name: name.to_owned(),
        estimate,
        truth,
        error: (estimate - truth).abs(),
    }
}

pub(super) fn dir_err(name: &str, a: &Vector3, b: &Vector3) -> ParameterError {
    ParameterError {
        name: name.to_owned(),
        estimate: 0.0,
        truth: 0.0,
        error: angle_between(a, b).to_degrees(),
    }
}

/// The point of the line `(p, d)` nearest the origin.
pub(super) fn nearest_to_origin(p: &Vector3, d: &Vector3) -> Vector3 {
    let d = d.normalize();
    p - d * p.dot(&d)
}

pub(super) fn in_air_laser_errors(
    est: &ScannerModel,
    truth: &ScannerModel,
    planes: &[(i32, Vector3, f64)],
) -> Vec<ParameterError> {
    let t = gauge_fixed(truth);
    let (em, tm) = (
        est.mirror.camera_from_mirror.to_pose(),
        t.mirror.camera_from_mirror.to_pose(),
    );
    let (el, tl) = (
        est.camera_from_laser.to_pose(),
        t.camera_from_laser.to_pose(),
    );
    let ea = em.rotation * Vector3::x();
    let ta = tm.rotation * Vector3::x();
    let axis_point_err = (nearest_to_origin(&em.translation.vector, &ea)
        - nearest_to_origin(&tm.translation.vector, &ta))
    .norm();
    let mut out = vec![
        perr(
            "rho_udeg_per_step",
            est.mirror.step_rad.to_degrees() * 1e6,
            t.mirror.step_rad.to_degrees() * 1e6,
        ),
        perr(
            "delta_mm",
            est.mirror.surface_offset_m * 1e3,
            t.mirror.surface_offset_m * 1e3,
        ),
        dir_err("mirror_axis_deg", &ea, &ta),
        ParameterError {
            name: "mirror_axis_position_mm".to_owned(),
            estimate: 0.0,
            truth: 0.0,
            error: axis_point_err * 1e3,
        },
        dir_err(
            "mirror_normal_step0_deg (gauge-fixed)",
            &(em.rotation * Vector3::z()),
            &(tm.rotation * Vector3::z()),
        ),
        dir_err(
            "laser_plane_normal_deg (gauge-fixed)",
            &(el.rotation * Vector3::z()),
            &(tl.rotation * Vector3::z()),
        ),
        ParameterError {
            name: "laser_focal_point_mm (gauge-fixed)".to_owned(),
            estimate: 0.0,
            truth: 0.0,
            error: (el.translation.vector - tl.translation.vector).norm() * 1e3,
        },
    ];
    // Gauge-free: the light leaving the mirror, true rays sampled 0.4–0.9 m out against the
    // estimated light plane, at every calibrated step.
    if let (Ok(es), Ok(ts)) = (
        Scanner::new(est.with_transparent_ports()),
        Scanner::new(truth.with_transparent_ports()),
    ) {
        let mut sq = 0.0;
        let mut n = 0usize;
        let mut worst: f64 = 0.0;
        let mut ang = 0.0;
        for &(s, _, _) in planes {
            let mut pts = Vec::new();
            for k in 0..7 {
                let alpha = -0.3 + 0.1 * f64::from(k);
                let Ok(p) = ts.trace_laser(s, alpha) else {
                    continue;
                };
                for tt in [0.4, 0.65, 0.9] {
                    pts.push(p.in_water().at(tt));
                }
            }
            let Some((n_t, _, _, _)) = fit_plane(&pts) else {
                continue;
            };
            let mut est_pts = Vec::new();
            for k in 0..7 {
                let alpha = -0.3 + 0.1 * f64::from(k);
                if let Ok(p) = es.trace_laser(s, alpha) {
                    for tt in [0.4, 0.65, 0.9] {
                        est_pts.push(p.in_water().at(tt));
                    }
                }
            }
            let Some((n_e, d_e, _, _)) = fit_plane(&est_pts) else {
                continue;
            };
            ang += line_angle(&n_t, &n_e);
            for p in &pts {
                let e = n_e.dot(&p.coords) - d_e;
                sq += e * e;
                n += 1;
                worst = worst.max(e.abs());
            }
        }
        if n > 0 {
            out.push(ParameterError {
                name: "outgoing_light_plane_rms_mm (gauge-free, 0.4-0.9 m)".to_owned(),
                estimate: 0.0,
                truth: 0.0,
                error: (sq / n as f64).sqrt() * 1e3,
            });
            out.push(ParameterError {
                name: "outgoing_light_plane_max_mm".to_owned(),
                estimate: 0.0,
                truth: 0.0,
                error: worst * 1e3,
            });
            out.push(ParameterError {
                name: "outgoing_light_plane_angle_deg (mean over steps)".to_owned(),
                estimate: 0.0,
                truth: 0.0,
                error: (ang / planes.len() as f64).to_degrees(),
            });
        }
    }
    out
}

pub(super) fn port_errors(prefix: &str, est: &Viewport, truth: &Viewport) -> Vec<ParameterError> {
    vec![
        dir_err(
            &format!("{prefix}_normal_deg"),
            &Vector3::from(est.normal),
            &Vector3::from(truth.normal),
        ),
        perr(
            &format!("{prefix}_offset_mm"),
            est.offset_m * 1e3,
            truth.offset_m * 1e3,
        ),
        perr(
            &format!("{prefix}_thickness_mm"),
            est.thickness_m * 1e3,
            truth.thickness_m * 1e3,
        ),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gauge_fixed_model_sends_the_same_light() {
        // A laser tilted out of the gauge: turning mirror by β and laser by 2β changes no ray
        // after the mirror beyond 2δβ.
        let mut m = ScannerModel::default();
        let cl = m.camera_from_laser.to_pose();
        m.camera_from_laser = PoseRpy::from_pose(&Pose::from_parts(
            cl.translation,
            UnitQuaternion::from_euler_angles(0.0, 0.03, 0.0) * cl.rotation,
        ));
        let g = gauge_fixed(&m);
        let n = g.camera_from_laser.to_pose().rotation * Vector3::z();
        assert!(n.x.abs() < 1e-9, "gauge condition {}", n.x);
        assert!(
            (g.camera_from_laser.to_pose().translation.vector - cl.translation.vector).norm()
                > 1e-4
        );
        let (a, b) = (
            Scanner::new(m.with_transparent_ports()).unwrap(),
            Scanner::new(g.with_transparent_ports()).unwrap(),
        );
        for s in [-1000, 0, 700] {
            for alpha in [-0.3, 0.0, 0.2] {
                let ra = *a.trace_laser(s, alpha).unwrap().in_water();
                let rb = *b.trace_laser(s, alpha).unwrap().in_water();
                assert!((ra.direction.into_inner() - rb.direction.into_inner()).norm() < 1e-4);
                assert!(rb.distance_to_point(&ra.at(0.8)) < 1e-4);
            }
        }
    }
}
