//! Small geometric helpers of the scanner calibration (angles, the planes of the stripes, the
//! in-air model) and its least-squares solver ([`crate::lm`], numeric Jacobian).

use super::*;
use crate::CalibError;
use nalgebra::{DVector, Matrix3, Rotation3, UnitQuaternion};
use seagrasp_geometry::{Point3, Pose, Vector3};
use seagrasp_scanner::planes::{fit_plane_spread, intersect_three_within};
use seagrasp_scanner::ScannerModel;

// ---------------------------------------------------------------------------------------------
// Small geometric helpers.

pub(super) fn angle_between(a: &Vector3, b: &Vector3) -> f64 {
    a.cross(b).norm().atan2(a.dot(b))
}

/// Angle between two lines (sign of the directions ignored).
pub(super) fn line_angle(a: &Vector3, b: &Vector3) -> f64 {
    let t = angle_between(a, b);
    t.min(std::f64::consts::PI - t)
}

/// Least-squares plane `n·p = d` of points: normal, offset, RMS distance and the ratio of the
/// two larger spreads (≈ 0 for collinear points) ([`fit_plane_spread`]).
pub(super) fn fit_plane(points: &[Point3]) -> Option<(Vector3, f64, f64, f64)> {
    let idx: Vec<usize> = (0..points.len()).collect();
    fit_plane_spread(points, &idx).map(|f| (f.normal, f.offset_m, f.rms_m, f.spread_ratio))
}

/// [`fit_plane`] with outliers removed: refits on the points within `max(4 σ, 0.3 mm)` of the
/// plane, `σ` from the median absolute residual, five times. Returns the plane, the spread ratio
/// and which points were kept.
pub(super) fn robust_plane(points: &[Point3]) -> Option<(Vector3, f64, f64, Vec<bool>)> {
    let mut keep = vec![true; points.len()];
    let mut fit = fit_plane(points)?;
    for _ in 0..5 {
        let res: Vec<f64> = points
            .iter()
            .map(|p| (fit.0.dot(&p.coords) - fit.1).abs())
            .collect();
        let mut sorted: Vec<f64> = res
            .iter()
            .zip(&keep)
            .filter(|(_, k)| **k)
            .map(|(r, _)| *r)
            .collect();
        sorted.sort_by(f64::total_cmp);
        let mad = sorted.get(sorted.len() / 2).copied().unwrap_or(0.0);
        let threshold = (4.0 * 1.4826 * mad).max(3e-4);
        keep = res.iter().map(|r| *r <= threshold).collect();
        let kept: Vec<Point3> = points
            .iter()
            .zip(&keep)
            .filter(|(_, k)| **k)
            .map(|(p, _)| *p)
            .collect();
        fit = fit_plane(&kept)?;
    }
    Some((fit.0, fit.1, fit.3, keep))
}

/// Reflection of the plane `n·p = d` on the mirror `m·p = c` (`m` unit).
pub(super) fn reflect_plane(n: &Vector3, d: f64, m: &Vector3, c: f64) -> (Vector3, f64) {
    let k = n.dot(m);
    (n - m * (2.0 * k), d - 2.0 * k * c)
}

/// The point where three planes meet, if they do ([`intersect_three_within`], any
/// non-singular system, finite solutions only).
pub(super) fn three_planes(p: [(Vector3, f64); 3]) -> Option<Point3> {
    intersect_three_within(
        [(&p[0].0, p[0].1), (&p[1].0, p[1].1), (&p[2].0, p[2].1)],
        0.0,
    )
    .ok()
    .filter(|x| x.iter().all(|v| v.is_finite()))
}

pub(super) fn pose_from_axes(origin: Vector3, x: Vector3, y: Vector3, z: Vector3) -> Pose {
    let m = Matrix3::from_columns(&[x.normalize(), y.normalize(), z.normalize()]);
    Pose::from_parts(
        nalgebra::Translation3::from(origin),
        UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(m)),
    )
}

// ---------------------------------------------------------------------------------------------
// A least-squares problem with a forward-difference Jacobian, in scaled parameters.

/// Minimises `Σ f(x)²` from `x0`; returns the solution and the RMS residual.
///
/// `levenberg-marquardt` needs a Jacobian and the residuals here go through ray tracing,
/// refraction and a 1-D root finder: forward differences ([`crate::lm::forward_difference`])
/// in parameters scaled to unit size (step 1e-6 of the scale), columns evaluated in parallel.
pub(super) fn least_squares(
    what: &'static str,
    f: &(dyn Fn(&[f64]) -> DVector<f64> + Sync),
    x0: &[f64],
    scale: &[f64],
) -> Result<(Vec<f64>, f64), CalibError> {
    let unscaled =
        |x: &DVector<f64>| -> Vec<f64> { x.iter().zip(scale).map(|(v, s)| v * s).collect() };
    let scaled = |x: &DVector<f64>| f(&unscaled(x));
    let sol = crate::lm::minimize(
        what,
        DVector::from_iterator(x0.len(), x0.iter().zip(scale).map(|(v, s)| v / s)),
        Some(200),
        &|x| {
            let r = scaled(x);
            r.iter().all(|v| v.is_finite()).then_some(r)
        },
        &|x| {
            let j = crate::lm::forward_difference(&scaled, x, 1e-6);
            j.iter().all(|v| v.is_finite()).then_some(j)
        },
    )?;
    let x = unscaled(&sol.x);
    let r = f(&x);
    Ok((x, rms(&r)))
}

pub(super) fn rms(r: &DVector<f64>) -> f64 {
    if r.is_empty() {
        return 0.0;
    }
    (r.norm_squared() / r.len() as f64).sqrt()
}

/// In-air version of a model: viewports removed, air outside (the bench of §4.1.2).
pub(super) trait TransparentPorts {
    fn with_transparent_ports(&self) -> ScannerModel;
}

impl TransparentPorts for ScannerModel {
    fn with_transparent_ports(&self) -> ScannerModel {
        let mut m = *self;
        m.media.n_water = m.media.n_air;
        for p in [&mut m.laser_port, &mut m.camera_port] {
            p.thickness_m = 0.0;
            p.n_material = m.media.n_air;
        }
        m
    }
}

// ---------------------------------------------------------------------------------------------
// Choosing views and frames (§4.1.2–4.1.4).

/// `count` evenly spaced elements of `v`.
pub(super) fn spread<T: Copy>(v: &[T], count: usize) -> Vec<T> {
    if v.len() <= count || count == 0 {
        return v.to_vec();
    }
    (0..count)
        .map(|k| v[k * (v.len() - 1) / (count - 1).max(1)])
        .collect()
}

/// Checks that the target planes are not all parallel.
pub(super) fn check_target_spread(
    normals: &[Vector3],
    min_deg: f64,
    what: &str,
) -> Result<(), CalibError> {
    let mut spread_rad: f64 = 0.0;
    for a in normals {
        for b in normals {
            spread_rad = spread_rad.max(line_angle(a, b));
        }
    }
    if spread_rad.to_degrees() < min_deg {
        return Err(CalibError::DegenerateViews {
            reason: format!(
                "{what}: the {} target planes are all parallel (largest angle between them {:.2}°, need ≥ {min_deg}°): tilt the target differently between poses",
                normals.len(),
                spread_rad.to_degrees()
            ),
        });
    }
    Ok(())
}

/// Stripe frames seen, and those with enough stripe pixels to use.
#[derive(Debug, Default)]
pub(super) struct StripeCount {
    frames: usize,
    with_stripe: usize,
}

/// The frames of `v` with at least `min_stripe_pixels` stripe pixels; the others are recorded
/// in `rejected` with the reason, and all are counted in `count`.
pub(super) fn stripe_frames<'a>(
    v: &'a LaserView,
    options: &ScannerCalibOptions,
    count: &mut StripeCount,
    rejected: &mut Vec<(String, String)>,
) -> Vec<&'a StripeFrame> {
    let mut usable = Vec::with_capacity(v.frames.len());
    for f in &v.frames {
        count.frames += 1;
        if f.pixels.len() < options.min_stripe_pixels {
            rejected.push((
                format!("{}/{}", v.name, f.name),
                format!(
                    "{} stripe pixels, need {}",
                    f.pixels.len(),
                    options.min_stripe_pixels
                ),
            ));
        } else {
            count.with_stripe += 1;
            usable.push(f);
        }
    }
    usable
}

/// The laser steps' shared checks: enough target views with a pose, and some stripe at all.
pub(super) fn check_laser_views(
    what: &'static str,
    views: usize,
    stripes: &StripeCount,
    options: &ScannerCalibOptions,
    rejected: &[(String, String)],
) -> Result<(), CalibError> {
    if views < options.min_laser_views {
        return Err(CalibError::TooFewViews {
            what,
            usable: views,
            required: options.min_laser_views,
            rejected: rejected.to_vec(),
        });
    }
    if stripes.with_stripe == 0 {
        return Err(CalibError::NoStripe {
            what,
            frames: stripes.frames,
        });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn plane_fit_and_reflection_hand_computed() {
        let pts = [
            Point3::new(0.0, 0.0, 1.0),
            Point3::new(1.0, 0.0, 1.0),
            Point3::new(0.0, 1.0, 1.0),
            Point3::new(1.0, 1.0, 1.0),
        ];
        let (n, d, r, ratio) = fit_plane(&pts).unwrap();
        assert!((n.z.abs() - 1.0).abs() < 1e-12 && (d * n.z - 1.0).abs() < 1e-12);
        assert!(r < 1e-12 && (ratio - 1.0).abs() < 1e-12);
        // z = 1 reflected on the mirror x = 0.5 … stays z = 1; x = 0 reflected on x = 0.5 is
        // x = 1.
        let (n2, d2) = reflect_plane(&Vector3::x(), 0.0, &Vector3::x(), 0.5);
        assert!((n2 + Vector3::x()).norm() < 1e-12 && (d2 + 1.0).abs() < 1e-12);
        let collinear = [
            Point3::new(0.0, 0.0, 1.0),
            Point3::new(1.0, 0.0, 1.0),
            Point3::new(2.0, 0.0, 1.0),
        ];
        assert!(fit_plane(&collinear).unwrap().3 < 1e-9);
    }
}
