//! The frame-rate model behind paper 2's Fig. 2: how many complete scans per second the
//! scanner delivers at a given angular resolution.
//!
//! One line needs the galvanometer to step and settle, then one camera exposure; the camera
//! cannot trigger faster than its maximum frame rate (readout overlaps the next settle and
//! exposure, as in global-shutter cameras with overlapped exposure). A scan is
//! `lines = ⌊range / step⌋ + 1` lines plus the mirror's fly-back:
//!
//! ```text
//! t_line = max(1 / f_cam, t_settle(step) + t_exposure)
//! t_settle(step) = t_settle,0 + k_settle · step
//! f_scan = 1 / (lines · t_line + t_flyback)
//! ```
//!
//! **Assumed figures** (the paper gives none): a 1280 × 1024 global-shutter CMOS camera at
//! 200 frames/s (the class of Basler ace acA1300-200um), a 1 ms exposure, a small-step galvo
//! settling in 0.2 ms plus 0.3 ms per degree of step, a 10 ms fly-back and an 18° mechanical
//! scan range (36° optical, the camera's in-water field of view). With these the model gives
//! 0.089 Hz at the paper's full resolution (0.008° steps, 2251 lines) and 6 Hz at 0.6° steps
//! (31 lines): the camera, not the galvanometer, sets the trade-off.

use serde::{Deserialize, Serialize};

/// Hardware timing figures (module docs for the defaults).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FrameRateModel {
    /// Camera's maximum trigger rate at the scan's image size, frames per second.
    pub camera_max_fps: f64,
    /// Exposure per line, seconds.
    pub exposure_s: f64,
    /// Galvanometer settling time for a vanishing step, seconds.
    pub settle_base_s: f64,
    /// Extra settling per radian of mechanical step, seconds per radian.
    pub settle_per_rad_s: f64,
    /// Mechanical scan range, radians.
    pub mirror_range_rad: f64,
    /// Return of the mirror to the first line, seconds.
    pub flyback_s: f64,
}

impl Default for FrameRateModel {
    fn default() -> Self {
        Self {
            camera_max_fps: 200.0,
            exposure_s: 1e-3,
            settle_base_s: 0.2e-3,
            settle_per_rad_s: 0.3e-3 / 1f64.to_radians(),
            mirror_range_rad: 18f64.to_radians(),
            flyback_s: 10e-3,
        }
    }
}

/// The model's prediction at one resolution.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ScanTiming {
    /// Mechanical step between lines, radians.
    pub step_rad: f64,
    /// Lines per scan.
    pub lines: u64,
    /// Time per line, seconds.
    pub line_time_s: f64,
    /// True when the camera's frame rate (not settling + exposure) limits each line.
    pub camera_bound: bool,
    /// Scans per second.
    pub scan_rate_hz: f64,
}

impl FrameRateModel {
    /// Timing of a scan with `step_rad` between lines, or `None` for a non-positive step.
    pub fn timing(&self, step_rad: f64) -> Option<ScanTiming> {
        if !(step_rad > 0.0 && step_rad.is_finite()) {
            return None;
        }
        let lines = (self.mirror_range_rad / step_rad).floor() as u64 + 1;
        let camera = 1.0 / self.camera_max_fps;
        let own = self.settle_base_s + self.settle_per_rad_s * step_rad + self.exposure_s;
        let line_time_s = camera.max(own);
        Some(ScanTiming {
            step_rad,
            lines,
            line_time_s,
            camera_bound: camera >= own,
            scan_rate_hz: 1.0 / (lines as f64 * line_time_s + self.flyback_s),
        })
    }

    /// The finest step that still gives `rate_hz` scans per second (bisection on the
    /// monotone model), or `None` if even one line per scan is too slow.
    pub fn step_for_rate(&self, rate_hz: f64) -> Option<f64> {
        let mut hi = self.mirror_range_rad;
        if self.timing(hi)?.scan_rate_hz < rate_hz {
            return None;
        }
        let mut lo = self.mirror_range_rad / 1e6;
        for _ in 0..200 {
            let mid = (lo * hi).sqrt();
            if self.timing(mid)?.scan_rate_hz >= rate_hz {
                hi = mid;
            } else {
                lo = mid;
            }
        }
        Some(hi)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reproduces_fig2_end_points() {
        let m = FrameRateModel::default();
        let full = m.timing(0.008f64.to_radians()).unwrap();
        // Hand computation: 18/0.008 + 1 = 2251 lines × 5 ms + 10 ms = 11.265 s.
        assert_eq!(full.lines, 2251);
        assert!((full.scan_rate_hz - 1.0 / 11.265).abs() < 1e-9);
        assert!((full.scan_rate_hz - 0.09).abs() < 0.005);
        let coarse = m.timing(0.6f64.to_radians()).unwrap();
        assert_eq!(coarse.lines, 31);
        assert!((coarse.scan_rate_hz - 6.0).abs() < 0.1, "{coarse:?}");
        // Rate rises monotonically as the step coarsens.
        let mut last = 0.0;
        for k in 1..200 {
            let r = m
                .timing(f64::from(k) * 0.005f64.to_radians())
                .unwrap()
                .scan_rate_hz;
            assert!(r >= last);
            last = r;
        }
        let s6 = m.step_for_rate(6.0).unwrap();
        assert!(m.timing(s6).unwrap().scan_rate_hz >= 6.0);
        assert!(m.timing(0.0).is_none());
    }
}
