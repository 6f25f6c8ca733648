//! The summary of a way-point run (paper 2, §5.2; `seagrasp experiment waypoints`): cycles and
//! legs completed, replans, collisions with the true shapes, planning times and path lengths,
//! the sensor's totals.

use crate::waypoints::{SensorKind, WaypointsRun};
use serde::Serialize;

/// Median, extremes and mean of a sample.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Stats {
    /// Median.
    pub median: f64,
    /// Largest value.
    pub max: f64,
    /// Smallest value.
    pub min: f64,
    /// Mean.
    pub mean: f64,
}

impl Stats {
    /// Of `v`, `None` when empty.
    pub fn of(mut v: Vec<f64>) -> Option<Self> {
        if v.is_empty() {
            return None;
        }
        v.sort_by(f64::total_cmp);
        let n = v.len();
        let median = if n % 2 == 1 {
            v[n / 2]
        } else {
            0.5 * (v[n / 2 - 1] + v[n / 2])
        };
        Some(Self {
            median,
            max: v[n - 1],
            min: v[0],
            mean: v.iter().sum::<f64>() / n as f64,
        })
    }
}

/// Time per scan, milliseconds.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ScanMs {
    /// Mean over the scans.
    pub mean: f64,
    /// The slowest scan.
    pub max: f64,
}

/// The summary of a [`WaypointsRun`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct WaypointsSummary {
    /// Whole cycles completed (legs back to WP1 reached).
    pub cycles: usize,
    /// Cycles asked for.
    pub cycles_requested: usize,
    /// Legs run.
    pub legs: usize,
    /// Legs that reached their way-point.
    pub legs_reached: usize,
    /// Replans over all legs.
    pub replans: usize,
    /// Colliding states (against the true geometry) over all legs.
    pub collisions: usize,
    /// What each colliding state hit.
    pub collided_with: Vec<&'static str>,
    /// Plans made.
    pub plans: usize,
    /// Planning time per plan, milliseconds.
    pub plan_ms: Option<Stats>,
    /// Arm path length per leg, radians.
    pub path_length_rad: Option<Stats>,
    /// Gantry path length per leg, metres.
    pub gantry_path_m: Option<Stats>,
    /// Leaves of the final map.
    pub map_leaves: usize,
    /// The sensor: `laser` or `depth`.
    pub sensor: &'static str,
    /// Scans taken.
    pub scans: usize,
    /// Points per scan, on average.
    pub points_per_scan: f64,
    /// Time per scan.
    pub scan_ms: ScanMs,
    /// Time in the sensor over all scans, seconds.
    pub scan_s_total: f64,
    /// Wall time of the whole run, seconds.
    pub wall_s: f64,
    /// Why the run stopped early, if it did.
    pub failure: Option<String>,
    /// The run's seed.
    pub seed: u64,
}

impl WaypointsSummary {
    /// Summarises `run` of `cycles_requested` cycles with `seed` and `sensor`, which took
    /// `wall_s` seconds.
    pub fn of(
        run: &WaypointsRun,
        cycles_requested: usize,
        seed: u64,
        sensor: SensorKind,
        wall_s: f64,
    ) -> Self {
        let legs = &run.legs;
        let scans = run.sensor;
        let plan_ms: Vec<f64> = legs
            .iter()
            .flat_map(|l| l.plans.iter().map(|p| p.plan_ms))
            .collect();
        Self {
            cycles: legs.iter().filter(|l| l.to == 0 && l.reached).count(),
            cycles_requested,
            legs: legs.len(),
            legs_reached: legs.iter().filter(|l| l.reached).count(),
            replans: legs.iter().map(|l| l.replans).sum(),
            collisions: legs.iter().map(|l| l.collisions.len()).sum(),
            collided_with: legs
                .iter()
                .flat_map(|l| l.collisions.iter().map(|c| c.1))
                .collect(),
            plans: plan_ms.len(),
            plan_ms: Stats::of(plan_ms),
            path_length_rad: Stats::of(legs.iter().map(|l| l.arm_path_rad).collect()),
            gantry_path_m: Stats::of(legs.iter().map(|l| l.gantry_path_m).collect()),
            map_leaves: run.map.num_leaf_nodes(),
            sensor: match sensor {
                SensorKind::Laser => "laser",
                SensorKind::Depth => "depth",
            },
            scans: scans.scans,
            points_per_scan: scans.points as f64 / scans.scans.max(1) as f64,
            scan_ms: ScanMs {
                mean: 1e3 * scans.wall_s / scans.scans.max(1) as f64,
                max: 1e3 * scans.max_scan_s,
            },
            scan_s_total: scans.wall_s,
            wall_s,
            failure: legs.iter().find_map(|l| l.failure.clone()),
            seed,
        }
    }
}
