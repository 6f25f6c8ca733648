//! Mode 2, Search (paper 1, Table IV): sweep joint 1 over the preset interval and lock on an
//! object.

use super::runner::Runner;
use super::{GraspObserver, MissionState, Perception};
use crate::{MissionError, Mode};
use seagrasp_hal::{ArmDriver, CameraSource, Clock, GripperDriver};

/// Search: sweeps joint 1 to +half, −half and back to the base value, locking on the first
/// object the perception reports in `lock_frames` consecutive frames (by track id) — or, with
/// `sweep_all`, logging every object over the whole sweep (Table IV's second option) and then
/// turning back to the first one logged.
///
/// # Errors
/// [`MissionError::NothingFound`] if no object was locked on, and the tick's errors.
pub(super) fn search<P, V, F>(
    r: &mut Runner<'_, P, V, F>,
    st: &MissionState,
) -> Result<(), MissionError>
where
    P: ArmDriver + GripperDriver + CameraSource + Clock,
    V: Perception,
    F: GraspObserver,
{
    let cfg = &st.cfg;
    let k = &st.cam.intrinsics;
    // 2) Search: sweep joint 1 until a track is seen in `lock_frames` consecutive frames.
    let start = r.ctl.platform.now_s();
    let centre = cfg.search.base_q_rad[0];
    let mut streak: Option<(u64, usize)> = None;
    'legs: for leg_target in [
        centre + cfg.search.search_half_angle_rad,
        centre - cfg.search.search_half_angle_rad,
        centre,
    ] {
        loop {
            let b = &cfg.search.base_q_rad;
            let (speed, kj) = (cfg.search.search_speed_rad_s, cfg.search.joint_gain_per_s);
            let (q, fresh) = r.tick(Mode::Search, &mut |q, _, _| {
                let mut cmd: Vec<f64> = q.iter().zip(b).map(|(a, bb)| kj * (bb - a)).collect();
                let err = leg_target - q[0];
                cmd[0] = err.signum() * speed.min(err.abs() / 0.05 * speed);
                Ok(cmd)
            })?;
            if fresh {
                let wanted =
                    r.io.last_sightings
                        .iter()
                        .find(|s| cfg.target_label.as_ref().is_none_or(|l| l == &s.label));
                streak = match (wanted, streak) {
                    (Some(s), Some((id, n))) if s.track_id == id => Some((id, n + 1)),
                    (Some(s), _) => Some((s.track_id, 1)),
                    (None, _) => None,
                };
                if let Some((id, n)) = streak {
                    if n >= cfg.lock_frames {
                        let s =
                            r.io.last_sightings
                                .iter()
                                .find(|s| s.track_id == id)
                                .cloned();
                        if !cfg.sweep_all {
                            r.io.log.target = s;
                            break 'legs;
                        }
                        // Log it, keeping the joint-1 angle where it was most centred.
                        if let Some(s) = s {
                            let off = (s.box_px.u_px - k.cx_px).abs();
                            match r.io.log.logged.iter_mut().find(|(l, _)| l.track_id == id) {
                                Some((l, q1)) if off < (l.box_px.u_px - k.cx_px).abs() => {
                                    *l = s;
                                    *q1 = q[0];
                                }
                                Some(_) => {}
                                None => r.io.log.logged.push((s, q[0])),
                            }
                        }
                    }
                }
            }
            if (q[0] - leg_target).abs() < 0.005 {
                break;
            }
        }
    }
    r.span(Mode::Search, start);
    if cfg.sweep_all {
        if let Some((first, q1)) = r.io.log.logged.first().cloned() {
            // Turn back to it and lock on whatever track now shows that object.
            let mut back = cfg.search.base_q_rad.clone();
            back[0] = q1;
            r.move_to(Mode::Search, &back)?;
            let t0 = r.ctl.platform.now_s();
            let mut seen = 0;
            while r.io.log.target.is_none() && r.ctl.platform.now_s() - t0 < 5.0 {
                let (_, fresh) = r.tick(Mode::Search, &mut |q, _, _| Ok(vec![0.0; q.len()]))?;
                if fresh {
                    let best =
                        r.io.last_sightings
                            .iter()
                            .filter(|s| s.label == first.label)
                            .min_by(|a, b| {
                                (a.box_px.u_px - k.cx_px)
                                    .abs()
                                    .total_cmp(&(b.box_px.u_px - k.cx_px).abs())
                            })
                            .cloned();
                    seen = if best.is_some() { seen + 1 } else { 0 };
                    if seen >= cfg.lock_frames {
                        r.io.log.target = best;
                    }
                }
            }
        }
    }
    r.span(Mode::Search, start);
    if r.io.log.target.is_none() {
        return Err(MissionError::NothingFound {
            swept_rad: 2.0 * cfg.search.search_half_angle_rad,
        });
    }
    Ok(())
}
