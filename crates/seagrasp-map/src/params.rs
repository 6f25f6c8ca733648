//! The sensor model: hit / miss probabilities, clamping and the occupancy threshold.

use crate::MapError;

/// Occupancy sensor model in probabilities, OctoMap's `AbstractOccupancyOcTree` parameters.
///
/// The defaults are OctoMap 1.9's exactly: hit 0.7, miss 0.4, clamping 0.1192 / 0.971 (the issue's
/// "0.12 / 0.97" rounded), threshold 0.5. They are turned into log-odds in `f32` with
/// `(float) log(p / (1 - p))`, as OctoMap does, so the same updates give bit-identical values.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OccupancyParams {
    /// Probability that a voxel holding a ray's end point is occupied (`setProbHit`), in (0.5, 1).
    pub prob_hit: f64,
    /// Probability that a voxel a ray passed through is occupied (`setProbMiss`), in (0, 0.5).
    pub prob_miss: f64,
    /// Lower clamping bound (`setClampingThresMin`), in (0, 1).
    pub clamp_min: f64,
    /// Upper clamping bound (`setClampingThresMax`), in (clamp_min, 1).
    pub clamp_max: f64,
    /// A voxel is occupied when its probability is ≥ this (`setOccupancyThres`), in (0, 1).
    pub occupancy_threshold: f64,
}

impl Default for OccupancyParams {
    fn default() -> Self {
        Self {
            prob_hit: 0.7,
            prob_miss: 0.4,
            clamp_min: 0.1192,
            clamp_max: 0.971,
            occupancy_threshold: 0.5,
        }
    }
}

/// The sensor model in log-odds, `f32` as OctoMap stores it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LogOddsParams {
    /// Log-odds added for a hit.
    pub hit: f32,
    /// Log-odds added for a miss (negative).
    pub miss: f32,
    /// Lower clamp.
    pub clamp_min: f32,
    /// Upper clamp.
    pub clamp_max: f32,
    /// Occupied when log-odds ≥ this.
    pub threshold: f32,
}

/// `log(p / (1 - p))` rounded to `f32`, OctoMap's `logodds`.
pub fn logodds(p: f64) -> f32 {
    (p / (1.0 - p)).ln() as f32
}

/// `1 - 1 / (1 + exp(l))`, OctoMap's `probability`.
pub fn probability(log_odds: f32) -> f64 {
    1.0 - 1.0 / (1.0 + f64::from(log_odds).exp())
}

impl OccupancyParams {
    /// Checks the ranges (each probability strictly inside (0, 1), hit ≥ 0.5 ≥ miss,
    /// clamp_min < clamp_max) and returns the log-odds form.
    pub fn validate(&self) -> Result<LogOddsParams, MapError> {
        let open = |field: &'static str, v: f64| {
            if v.is_finite() && v > 0.0 && v < 1.0 {
                Ok(())
            } else {
                Err(MapError::Param {
                    field,
                    value: v,
                    reason: "must be a probability strictly between 0 and 1",
                })
            }
        };
        open("prob_hit", self.prob_hit)?;
        open("prob_miss", self.prob_miss)?;
        open("clamp_min", self.clamp_min)?;
        open("clamp_max", self.clamp_max)?;
        open("occupancy_threshold", self.occupancy_threshold)?;
        if self.prob_hit < 0.5 {
            return Err(MapError::Param {
                field: "prob_hit",
                value: self.prob_hit,
                reason: "a hit must not lower the occupancy (needs ≥ 0.5)",
            });
        }
        if self.prob_miss > 0.5 {
            return Err(MapError::Param {
                field: "prob_miss",
                value: self.prob_miss,
                reason: "a miss must not raise the occupancy (needs ≤ 0.5)",
            });
        }
        if self.clamp_min >= self.clamp_max {
            return Err(MapError::Param {
                field: "clamp_min",
                value: self.clamp_min,
                reason: "must be below clamp_max",
            });
        }
        Ok(LogOddsParams {
            hit: logodds(self.prob_hit),
            miss: logodds(self.prob_miss),
            clamp_min: logodds(self.clamp_min),
            clamp_max: logodds(self.clamp_max),
            threshold: logodds(self.occupancy_threshold),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_log_odds_match_octomap_comments() {
        // OctoMap's constructor comments: hit = 0.85, miss = -0.4, clamping -2 / 3.5, threshold 0.
        let l = OccupancyParams::default().validate().unwrap();
        assert!((l.hit - 0.847_298).abs() < 1e-5);
        assert!((l.miss + 0.405_465).abs() < 1e-5);
        assert!((l.clamp_min + 2.000_028).abs() < 1e-5);
        assert!((l.clamp_max - 3.511_031).abs() < 1e-5);
        assert_eq!(l.threshold, 0.0);
        assert!((probability(l.hit) - 0.7).abs() < 1e-7);
    }

    #[test]
    fn bad_params_are_named() {
        let p = OccupancyParams {
            prob_hit: 1.0,
            ..Default::default()
        };
        let e = p.validate().unwrap_err().to_string();
        assert!(e.contains("prob_hit") && e.contains('1'), "{e}");
        let p = OccupancyParams {
            clamp_min: 0.9,
            clamp_max: 0.8,
            ..Default::default()
        };
        assert!(p.validate().unwrap_err().to_string().contains("clamp_min"));
    }
}
