//! Between Distance and Grasp: does the mission trust what it saw enough to grasp on it?
//! (issue 16: "never a grasp on an estimate it does not trust").
//!
//! Three checks, in order; the first that fails gives the reason, and the mission goes back to
//! Base for a fresh look ([`GraspConfig::max_reobservations`](super::GraspConfig)) or aborts:
//!
//! 0. **Height**: where the floor is known (`floor_z_m`), the estimate's centre lies within
//!    `max_height_error_m` of `object_centre_height_m` above it. The camera looks down at the
//!    floor, so an error in depth shows in the height: this catches most estimates that
//!    corrupted samples pulled along the line of sight.
//! 1. **Position**: every base-axis standard deviation of the estimate (the estimator's
//!    covariance, scaled by its residuals) is at most `max_position_std_m`.
//! 2. **Heading**: each sample's image orientation, back-projected onto the horizontal plane
//!    through the estimate ([`image_direction_to_yaw`]), is one view's vote;
//!    [`robust_axial_mean`] drops the views more than `heading_outlier_rad` from the axial mean
//!    (iterated from the mean of all) and the rest must agree (mean resultant length of the
//!    doubled angles ≥ `min_heading_agreement`) and be at least half the views.
//! 3. **The object is still where the estimate says**: standing still at the last Distance
//!    stop, the target's next whole boxes (clear of the image border) are where the last
//!    sample's box was, relative to the estimate: the box centre's offset from the estimate's
//!    projection now, minus the same offset in the last sample, is at most
//!    `max_reprojection_px` (median over the frames). Taking the difference cancels what the
//!    object model leaves between a box centre and the projected centre of a 3-D object seen
//!    obliquely; an object nudged or drifting since the samples fails here. With no whole box
//!    (the object fills the view) the check is skipped.

use super::distance::touches_border;
use super::grasp_mode::image_direction_to_yaw;
use super::runner::Runner;
use super::{GraspObserver, MissionState, Perception};
use crate::Mode;
use seagrasp_hal::{ArmDriver, CameraSource, Clock, GripperDriver};
use seagrasp_ranging::ObjectEstimate;

/// An outlier-aware axial mean ([`robust_axial_mean`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RobustHeading {
    /// The kept angles' axial mean, radians (in (−π/2, π/2]).
    pub mean_rad: f64,
    /// Mean resultant length of the kept angles' doubled angles, in [0, 1] (1: all equal mod
    /// π).
    pub agreement: f64,
    /// Angles kept.
    pub kept: usize,
    /// Angles given.
    pub total: usize,
}

/// The axial mean of `angles_rad` (directions mod π) without its outliers: starting from the
/// mean of all, drop the angles more than `outlier_rad` (mod π) from the current mean and
/// recompute, until the kept set stops changing (at most 10 rounds). `None` for no angles, or
/// when the kept ones cancel. With no angle within `outlier_rad` of the first mean, the angle
/// closest to it seeds the set.
pub fn robust_axial_mean(angles_rad: &[f64], outlier_rad: f64) -> Option<RobustHeading> {
    let mean_of = |keep: &[bool]| -> Option<(f64, f64)> {
        let (mut c, mut s, mut n) = (0.0, 0.0, 0usize);
        for (a, k) in angles_rad.iter().zip(keep) {
            if *k {
                c += (2.0 * a).cos();
                s += (2.0 * a).sin();
                n += 1;
            }
        }
        let r = c.hypot(s);
        (n > 0 && r > 1e-9 * n as f64).then(|| (0.5 * s.atan2(c), r / n as f64))
    };
    let axial_diff = |a: f64, b: f64| {
        let d = (a - b).rem_euclid(std::f64::consts::PI);
        d.min(std::f64::consts::PI - d)
    };
    let mut keep = vec![true; angles_rad.len()];
    let (mut mean, mut agreement) = mean_of(&keep)?;
    for _ in 0..10 {
        let mut next: Vec<bool> = angles_rad
            .iter()
            .map(|a| axial_diff(*a, mean) <= outlier_rad)
            .collect();
        if !next.iter().any(|k| *k) {
            let closest = angles_rad
                .iter()
                .enumerate()
                .min_by(|a, b| axial_diff(*a.1, mean).total_cmp(&axial_diff(*b.1, mean)))
                .map(|(i, _)| i)?;
            next[closest] = true;
        }
        let (m, r) = mean_of(&next)?;
        let same = next == keep;
        keep = next;
        mean = m;
        agreement = r;
        if same {
            break;
        }
    }
    Some(RobustHeading {
        mean_rad: mean,
        agreement,
        kept: keep.iter().filter(|k| **k).count(),
        total: angles_rad.len(),
    })
}

/// The three checks of the [module docs](self); the grasp heading (base-frame yaw) when they
/// pass, the reason when one fails.
pub(super) fn check<P, V, F>(
    r: &mut Runner<'_, P, V, F>,
    st: &MissionState,
    estimate: &ObjectEstimate,
) -> Result<f64, String>
where
    P: ArmDriver + GripperDriver + CameraSource + Clock,
    V: Perception,
    F: GraspObserver,
{
    let cfg = &st.cfg;
    if let Some(floor) = cfg.floor_z_m {
        let expected = floor + cfg.object_centre_height_m;
        let dz = estimate.position_base_m.z - expected;
        if dz.is_nan() || dz.abs() > cfg.max_height_error_m {
            return Err(format!(
                "implausible height: the estimate is {:.0} mm {} where an object on the floor \
                 would be (> {:.0} mm)",
                1e3 * dz.abs(),
                if dz > 0.0 { "above" } else { "below" },
                1e3 * cfg.max_height_error_m
            ));
        }
    }
    if let Some(sd) = estimate.position_std_m {
        let worst = sd.iter().copied().fold(0.0, f64::max);
        if worst.is_nan() || worst > cfg.max_position_std_m {
            return Err(format!(
                "position uncertain: standard deviation {:.1} mm > {:.1} mm",
                1e3 * worst,
                1e3 * cfg.max_position_std_m
            ));
        }
    }
    let p_obj = estimate.position_base_m;
    let headings: Vec<f64> =
        r.io.log
            .samples
            .iter()
            .zip(&r.io.log.sample_orientations_rad)
            .filter_map(|(s, theta)| {
                image_direction_to_yaw(&st.cam, &s.base_from_camera, &s.box_px, (*theta)?, p_obj.z)
            })
            .collect();
    let Some(h) = robust_axial_mean(&headings, cfg.heading_outlier_rad) else {
        return Err(format!(
            "no heading: {} of {} views gave an orientation",
            headings.len(),
            r.io.log.samples.len()
        ));
    };
    r.io.log.heading_agreement = Some((h.agreement, h.kept, h.total));
    if h.agreement < cfg.min_heading_agreement || 2 * h.kept < h.total {
        return Err(format!(
            "views disagree on the heading: {} of {} kept, agreement {:.2} < {:.2}",
            h.kept, h.total, h.agreement, cfg.min_heading_agreement
        ));
    }
    // Still there? Stand still and look at the target a few more times.
    let k = st.cam.intrinsics;
    let project = |base_from_camera: &seagrasp_geometry::Pose| -> Option<(f64, f64)> {
        let pc = base_from_camera.inverse() * p_obj;
        (pc.x > 1e-3).then(|| {
            (
                k.cx_px + k.fx_px * pc.y / pc.x,
                k.cy_px + k.fy_px * pc.z / pc.x,
            )
        })
    };
    let Some(last) = r.io.log.samples.last().copied() else {
        return Err("no samples".into());
    };
    let Some((u0, v0)) = project(&last.base_from_camera) else {
        return Err("the estimate lies behind the last sample's camera".into());
    };
    let bias = (last.box_px.u_px - u0, last.box_px.v_px - v0);
    let cam_frame = r.camera_frame;
    let mount = st.mount;
    let mut offsets = Vec::new();
    let mut looked = 0;
    let t0 = r.ctl.platform.now_s();
    while looked < cfg.frames_per_sample && r.ctl.platform.now_s() - t0 < 3.0 {
        let (q, fresh) = r
            .tick(Mode::Distance, &mut |q, _, _| Ok(vec![0.0; q.len()]))
            .map_err(|e| format!("checking the object's position: {e}"))?;
        if !fresh {
            continue;
        }
        let Some(s) = r.target_sighting() else {
            continue;
        };
        looked += 1;
        if touches_border(&s.box_px, &k, 2.0) {
            continue;
        }
        let Ok(f8) = r.ctl.model.fk(&q, 0.0, cam_frame) else {
            continue;
        };
        let Some((u, v)) = project(&(f8 * mount)) else {
            return Err("the estimate lies behind the camera".into());
        };
        offsets.push((s.box_px.u_px - u - bias.0).hypot(s.box_px.v_px - v - bias.1));
    }
    if looked == 0 {
        return Err("the object is out of sight after Distance".into());
    }
    offsets.sort_by(f64::total_cmp);
    if let Some(off) = offsets.get(offsets.len() / 2).copied() {
        if off > cfg.max_reprojection_px {
            return Err(format!(
                "the object is {off:.0} px from where the last sample puts it (> {:.0} px): it \
                 moved",
                cfg.max_reprojection_px
            ));
        }
    }
    Ok(h.mean_rad)
}

#[cfg(test)]
mod tests {
    use super::robust_axial_mean;
    use std::f64::consts::PI;

    #[test]
    fn robust_axial_mean_drops_a_perpendicular_outlier() {
        // Four views at 0.1 ± 0.05 (one of them turned by π) and one at 0.1 + π/2: the
        // outlier's doubled angle points opposite, so it only shortens the resultant; dropped,
        // the mean is 0.1.
        let a = [0.05, 0.15, 0.1 + PI, 0.1, 0.1 + PI / 2.0];
        let h = robust_axial_mean(&a, 0.5).unwrap();
        assert!((h.mean_rad - 0.1).abs() < 1e-12, "{h:?}");
        assert_eq!((h.kept, h.total), (4, 5));
        // Kept: doubled angles 0.1, 0.3, 0.2, 0.2 about 0.2 → resultant (2 cos 0.1 + 2) / 4.
        let r = ((0.1f64).cos() * 2.0 + 2.0) / 4.0;
        assert!((h.agreement - r).abs() < 1e-12, "{} vs {r}", h.agreement);
    }

    #[test]
    fn robust_axial_mean_of_nothing_or_cancelling_views_is_none() {
        assert!(robust_axial_mean(&[], 0.5).is_none());
        assert!(robust_axial_mean(&[0.0, PI / 2.0], 0.5).is_none());
        // All agree: kept all, agreement 1.
        let h = robust_axial_mean(&[0.3, 0.3 - PI, 0.3 + PI], 0.2).unwrap();
        assert_eq!(h.kept, 3);
        assert!((h.agreement - 1.0).abs() < 1e-12 && (h.mean_rad - 0.3).abs() < 1e-12);
    }
}
