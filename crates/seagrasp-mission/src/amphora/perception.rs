//! The amphora from the scanner's frames (paper 2 §5.3: "the amphora position was computed for
//! every newly available data"): every stripe frame is measured with the scanner model
//! (`seagrasp_scanner::measure_frame`), moved into the tank frame with the navigation pose at the
//! frame's time and the scanner's mount, cleaned of the vehicle's own arm (a robot self-filter
//! on the link capsules, as MoveIt's), and kept in a rolling window of the last
//! [`PerceptionConfig::window_s`]. After every sweep the window is down-sampled, the floor plane
//! removed, the points clustered, the cluster of the amphora's size registered to the model
//! (`seagrasp_cloud`: global start, then point-to-plane ICP) and the result fused into the
//! pose estimate with its covariance. Two checks guard the fusion: a poor fit (a large
//! residual, or the object not resting on the floor) competes with a fresh global start and is
//! never fused; and a sequential test against the fit half a turn round decides which way
//! round the object lies ([`ScanPerception::process`]).

use nalgebra::{Matrix6, Point3, Vector3};
use seagrasp_cloud::{Capsule, ModelCloud, PlaneConfig, PoseTracker, TrackerConfig};
use seagrasp_geometry::Pose;
use seagrasp_hal::StripeFrame;
use seagrasp_scanner::peaks::ExtractConfig;
use seagrasp_scanner::{measure_frame, Scanner, Triangulation};
use std::collections::VecDeque;

/// Settings of the scan pipeline.
#[derive(Debug, Clone)]
pub struct PerceptionConfig {
    /// Line extraction.
    pub extract: ExtractConfig,
    /// Points nearer the scanner than this are dropped (the backscatter glow at the port),
    /// metres.
    pub min_range_m: f64,
    /// Points farther than this are dropped, metres.
    pub max_range_m: f64,
    /// How long points stay in the window, seconds.
    pub window_s: f64,
    /// Voxel size of the down-sampling, metres.
    pub voxel_m: f64,
    /// Padding of the arm's capsules in the self-filter, metres.
    pub self_filter_padding_m: f64,
    /// Largest angle of the floor's normal from the vertical, radians.
    pub floor_max_tilt_rad: f64,
    /// Points within this of the floor plane are the floor, metres.
    pub floor_inlier_m: f64,
    /// Cluster tolerance, metres.
    pub cluster_tolerance_m: f64,
    /// Fewest points a cluster of the object may have to be registered.
    pub min_cluster_points: usize,
    /// Fewest points of a candidate (a cluster worth hovering over).
    pub candidate_min_points: usize,
    /// Smallest largest extent of a candidate, metres.
    pub candidate_min_extent_m: f64,
    /// The object's size: its cluster's largest extent must lie within this range, metres.
    pub object_extent_m: (f64, f64),
    /// Largest height of the object above the floor, metres.
    pub object_max_height_m: f64,
    /// Registration and fusion settings (the floor hint is set from each scan's floor).
    pub tracker: TrackerConfig,
    /// Largest RMS residual of an accepted registration, metres.
    pub max_rmse_m: f64,
    /// A fit from the estimate with a larger RMS residual than this, or not resting on the
    /// floor, is a poor fit: a fresh global start competes with it, and no poor fit is fused
    /// (good fits of the simulated amphora leave 3.5–6 mm), metres.
    pub refit_rmse_m: f64,
    /// How far the fitted object's lowest point may lie from the floor plane: an object on the
    /// floor rests on it, metres.
    pub floor_contact_m: f64,
    /// The half-turn test's allowance: the part of the turned fit's inlier-fraction advantage
    /// per sweep that is taken as noise (Page's CUSUM drift `k`).
    pub half_turn_drift: f64,
    /// The half-turn test's threshold on the accumulated inlier-fraction advantage: the turned
    /// fit replaces the estimate when its CUSUM passes it, and the estimate's orientation is
    /// confirmed when its own accumulated advantage does (CUSUM threshold `h`).
    pub half_turn_threshold: f64,
    /// Seed of the randomised steps (plane fit).
    pub seed: u64,
}

impl Default for PerceptionConfig {
    fn default() -> Self {
        Self {
            extract: ExtractConfig::default(),
            min_range_m: 0.4,
            max_range_m: 3.5,
            window_s: 3.0,
            voxel_m: 0.01,
            self_filter_padding_m: 0.04,
            floor_max_tilt_rad: 15f64.to_radians(),
            floor_inlier_m: 0.02,
            cluster_tolerance_m: 0.04,
            min_cluster_points: 60,
            candidate_min_points: 25,
            candidate_min_extent_m: 0.12,
            object_extent_m: (0.3, 1.1),
            object_max_height_m: 0.4,
            tracker: TrackerConfig::default(),
            max_rmse_m: 0.006,
            refit_rmse_m: 0.007,
            floor_contact_m: 0.03,
            half_turn_drift: 0.005,
            half_turn_threshold: 0.05,
            seed: 0,
        }
    }
}

/// The object's pose as the mission knows it.
#[derive(Debug, Clone, PartialEq)]
pub struct ObjectEstimate {
    /// Time of the last scan that went into it, seconds.
    pub t_s: f64,
    /// `{N}_from_object`.
    pub pose: Pose,
    /// Covariance of the pose error (translation, then rotation vector), m² and rad².
    pub covariance: Matrix6<f64>,
    /// Registrations fused.
    pub updates: usize,
    /// RMS residual of the last registration, metres.
    pub rmse_m: f64,
    /// Points of the object's cluster in the last registration.
    pub cluster_points: usize,
    /// The evidence for the estimate's orientation against the one half a turn about the
    /// vertical: the sum, over the sweeps since the estimate (re)started, of the estimate's
    /// inlier-fraction advantage over the turned fit. The orientation is confirmed once this
    /// passes [`PerceptionConfig::half_turn_threshold`].
    pub orientation_margin: f64,
}

impl ObjectEstimate {
    /// One-σ position uncertainty (square root of the covariance's largest translational
    /// eigenvalue), metres.
    pub fn position_sigma_m(&self) -> f64 {
        let t = self.covariance.fixed_view::<3, 3>(0, 0).into_owned();
        t.symmetric_eigenvalues().max().max(0.0).sqrt()
    }

    /// One-σ rotation uncertainty, radians.
    pub fn rotation_sigma_rad(&self) -> f64 {
        let r = self.covariance.fixed_view::<3, 3>(3, 3).into_owned();
        r.symmetric_eigenvalues().max().max(0.0).sqrt()
    }
}

/// What the last processing of the window found.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ScanReport {
    /// Points in the window.
    pub window_points: usize,
    /// Points the self-filter removed from the new frames.
    pub self_filtered: usize,
    /// Points left after the floor was removed.
    pub above_floor: usize,
    /// Clusters found.
    pub clusters: usize,
    /// Whether a registration was accepted.
    pub registered: bool,
    /// Why not, when it was tried and refused.
    pub rejected: Option<String>,
    /// Whether the half-turn check replaced the estimate.
    pub flipped: bool,
    /// The half-turn check's two registrations, when it ran.
    pub half_turn: Option<HalfTurnCheck>,
    /// Length of the object's cluster along its horizontal principal axis, metres (0 when
    /// there is none).
    pub cluster_span_m: f64,
}

/// The half-turn check's evidence: the registration started from the estimate against the one
/// started from the estimate turned half a turn about the vertical.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct HalfTurnCheck {
    /// Inlier fraction from the estimate.
    pub ours_inliers: f64,
    /// RMS residual from the estimate, metres.
    pub ours_rmse_m: f64,
    /// Inlier fraction from the turned estimate.
    pub turned_inliers: f64,
    /// RMS residual from the turned estimate, metres.
    pub turned_rmse_m: f64,
}

/// The scan pipeline's state: the window of points and the object's estimate.
#[derive(Debug, Clone)]
pub struct ScanPerception {
    config: PerceptionConfig,
    scanner: Scanner,
    method: Triangulation,
    model: ModelCloud,
    window: VecDeque<(f64, Vec<Point3<f64>>)>,
    tracker: PoseTracker,
    estimate: Option<ObjectEstimate>,
    candidate: Option<(Point3<f64>, f64)>,
    last_report: ScanReport,
    runs: u64,
    half_turn_test: HalfTurnTest,
}

impl ScanPerception {
    /// A pipeline measuring frames with `scanner` and `method`, registering `model`.
    pub fn new(
        config: PerceptionConfig,
        scanner: Scanner,
        method: Triangulation,
        model: ModelCloud,
    ) -> Self {
        Self {
            tracker: PoseTracker::new(config.tracker),
            half_turn_test: HalfTurnTest::new(config.half_turn_drift, config.half_turn_threshold),
            config,
            scanner,
            method,
            model,
            window: VecDeque::new(),
            estimate: None,
            candidate: None,
            last_report: ScanReport::default(),
            runs: 0,
        }
    }

    /// The estimate, once the object was registered.
    pub fn estimate(&self) -> Option<&ObjectEstimate> {
        self.estimate.as_ref()
    }

    /// The centroid (`{N}`) and the horizontal direction of the principal axis (radians, in
    /// `[0, π)`) of the last cluster of the object's size, registered or not.
    pub fn candidate(&self) -> Option<(Point3<f64>, f64)> {
        self.candidate
    }

    /// The last processing's report.
    pub fn last_report(&self) -> &ScanReport {
        &self.last_report
    }

    /// Every point in the window, `{N}`.
    pub fn window_points(&self) -> impl Iterator<Item = &Point3<f64>> {
        self.window.iter().flat_map(|(_, p)| p.iter())
    }

    /// Measures `frame` taken from `world_from_camera` (navigation pose × mount), drops the
    /// points on the arm (`capsules`, `{N}`) and adds the rest to the window. Returns the
    /// frame's points in `{N}`.
    pub fn add_frame(
        &mut self,
        frame: &StripeFrame,
        world_from_camera: &Pose,
        capsules: &[Capsule],
    ) -> Vec<Point3<f64>> {
        let width = frame.image.width() as usize;
        let fp = measure_frame(
            frame.image.as_raw(),
            width,
            frame.step,
            &self.config.extract,
            &self.method,
            &self.scanner,
        );
        let (lo, hi) = (self.config.min_range_m, self.config.max_range_m);
        let pts: Vec<Point3<f64>> = fp
            .points
            .iter()
            .map(|p| Point3::new(p.xyz[0], p.xyz[1], p.xyz[2]))
            .filter(|p| {
                let r = p.coords.norm();
                r >= lo && r <= hi
            })
            .map(|p| world_from_camera * p)
            .collect();
        let keep = seagrasp_cloud::self_filter(&pts, capsules, self.config.self_filter_padding_m)
            .unwrap_or_else(|_| vec![true; pts.len()]);
        let before = pts.len();
        let pts: Vec<Point3<f64>> = pts
            .into_iter()
            .zip(keep)
            .filter_map(|(p, k)| k.then_some(p))
            .collect();
        self.last_report.self_filtered += before - pts.len();
        self.window.push_back((frame.t_s, pts.clone()));
        while self
            .window
            .front()
            .is_some_and(|(t, _)| *t < frame.t_s - self.config.window_s)
        {
            self.window.pop_front();
        }
        pts
    }

    /// Processes the window: floor removal, clustering, registration, fusion. `now_s` stamps
    /// the estimate; `up` is the world's up direction (`−z` in `{N}`).
    pub fn process(&mut self, now_s: f64, up: &Vector3<f64>) -> &ScanReport {
        self.runs += 1;
        let mut report = ScanReport {
            self_filtered: std::mem::take(&mut self.last_report.self_filtered),
            ..ScanReport::default()
        };
        let all: Vec<Point3<f64>> = self.window_points().copied().collect();
        report.window_points = all.len();
        let Ok(pts) = seagrasp_cloud::voxel_downsample(&all, self.config.voxel_m) else {
            report.rejected = Some("no finite points in the window".into());
            self.last_report = report;
            return &self.last_report;
        };
        let c = &self.config;
        let plane_config = PlaneConfig {
            threshold_m: c.floor_inlier_m,
            iterations: 200,
            normal_hint: Some((*up, c.floor_max_tilt_rad)),
            seed: c.seed ^ self.runs,
        };
        let mut floor = None;
        let above: Vec<Point3<f64>> = match seagrasp_cloud::segment_plane(&pts, &plane_config) {
            Ok(seg) => {
                // The normal is on the hint's side (up): keep what stands above the floor.
                let keep: Vec<Point3<f64>> = pts
                    .iter()
                    .filter(|p| seg.plane.signed_distance(p) > c.floor_inlier_m)
                    .copied()
                    .collect();
                floor = Some(seg.plane);
                keep
            }
            Err(_) => pts.clone(),
        };
        report.above_floor = above.len();
        let clusters = match seagrasp_cloud::euclidean_clusters(
            &above,
            c.cluster_tolerance_m,
            c.candidate_min_points,
            usize::MAX,
        ) {
            Ok(cl) => cl,
            Err(e) => {
                report.rejected = Some(format!("clustering: {e}"));
                self.last_report = report;
                return &self.last_report;
            }
        };
        report.clusters = clusters.len();
        // The object's cluster: of its size; nearest the last estimate when there is one.
        let prior = self.estimate.as_ref().map(|e| e.pose.translation.vector);
        let mut best: Option<(f64, Vec<Point3<f64>>)> = None;
        for idx in &clusters {
            let members: Vec<Point3<f64>> = idx.iter().map(|&i| above[i]).collect();
            let extent = largest_extent(&members);
            // A cluster smaller than the object may be the part of it the footprint's edge
            // shows: a candidate to look at (`candidate`), not yet one to register.
            if extent < c.candidate_min_extent_m || extent > c.object_extent_m.1 {
                continue;
            }
            // Lying on the floor: no taller than the object's largest extent allows, and
            // reaching down near the floor (a wall or a piece of the robot does neither).
            if let Some(f) = &floor {
                let heights: Vec<f64> = members.iter().map(|p| f.signed_distance(p)).collect();
                let top = heights.iter().copied().fold(f64::NEG_INFINITY, f64::max);
                let bottom = heights.iter().copied().fold(f64::INFINITY, f64::min);
                if top > c.object_max_height_m || bottom > 0.5 * c.object_max_height_m {
                    continue;
                }
            }
            let centroid =
                members.iter().fold(Vector3::zeros(), |s, p| s + p.coords) / members.len() as f64;
            let score = match prior {
                Some(p) => (centroid - p).norm(),
                None => -(members.len() as f64),
            };
            if best.as_ref().is_none_or(|(s, _)| score < *s) {
                best = Some((score, members));
            }
        }
        self.candidate = best.as_ref().map(|(_, m)| horizontal_axis(m));
        if let (Some((_, m)), Some((_, axis))) = (&best, self.candidate) {
            report.cluster_span_m = horizontal_span(m, axis);
        }
        let best = best.filter(|(_, m)| {
            m.len() >= c.min_cluster_points && largest_extent(m) >= c.object_extent_m.0
        });
        let Some((_, cluster)) = best else {
            report.rejected = Some("no cluster of the object's size".into());
            self.last_report = report;
            return &self.last_report;
        };
        let mut tracker_config = c.tracker;
        tracker_config.icp.floor = floor;
        self.tracker.set_config(tracker_config);
        // The half-turn test: an object seen in part from above can fit the wrong way round
        // (its ends look alike from above; only the handles tell them apart, and only when
        // they are in view). Every sweep, the registration started from the estimate competes
        // with the one started from the estimate turned half a turn about the vertical through
        // the model's centroid. One sweep's difference is small (a few per cent of inliers)
        // and noisy, so the evidence is accumulated: the turned fit's advantage drives Page's
        // CUSUM (Page 1954, *Continuous inspection schemes*, Biometrika 41), which restarts
        // the tracker on the turned fit when it passes the threshold; the estimate's own
        // advantage adds up to its orientation margin, which the mission waits on.
        let mut turned_wins = false;
        // The fit from the estimate, when the test computed it and kept the estimate.
        let mut from_estimate = None;
        if let Some((pose, _)) = self.tracker.estimate() {
            let flipped = self.half_turn(&pose, up);
            let ours =
                seagrasp_cloud::register(&self.model, &cluster, Some(pose), &tracker_config.icp);
            let theirs =
                seagrasp_cloud::register(&self.model, &cluster, Some(flipped), &tracker_config.icp);
            if let (Ok(a), Ok(b)) = (&ours, theirs) {
                report.half_turn = Some(HalfTurnCheck {
                    ours_inliers: a.inlier_fraction,
                    ours_rmse_m: a.rmse_m,
                    turned_inliers: b.inlier_fraction,
                    turned_rmse_m: b.rmse_m,
                });
                let turn = self
                    .half_turn_test
                    .observe(b.inlier_fraction - a.inlier_fraction);
                if turn && b.rmse_m <= c.max_rmse_m {
                    self.tracker.reset();
                    let _ = self.tracker.fuse(b);
                    report.flipped = true;
                    turned_wins = true;
                } else if turn {
                    // The turned fit won on inliers but is no registration to accept: neither
                    // orientation has the evidence now.
                    self.half_turn_test.restart();
                }
            }
            if !turned_wins {
                from_estimate = Some(ours);
            }
        }
        // The fit from the estimate (the global start without one); a poor fit (a large
        // residual, or floating above or sunk into the floor, as a partial view can leave it)
        // competes with a fresh global start, and is never fused.
        let initial = self.tracker.estimate().map(|e| e.0);
        let model = &self.model;
        let poor = |r: &seagrasp_cloud::Registration| {
            r.rmse_m > c.refit_rmse_m
                || floor
                    .as_ref()
                    .and_then(|f| floor_gap(model, &r.pose, f))
                    .is_some_and(|g| g.abs() > c.floor_contact_m)
        };
        let mut registration = match from_estimate {
            Some(r) => r,
            None => seagrasp_cloud::register(&self.model, &cluster, initial, &tracker_config.icp),
        };
        let mut restarted = false;
        if let (Ok(r), Some(_)) = (&registration, initial) {
            if poor(r) {
                if let Ok(g) =
                    seagrasp_cloud::register(&self.model, &cluster, None, &tracker_config.icp)
                {
                    if !poor(&g) {
                        self.tracker.reset();
                        self.half_turn_test.restart();
                        restarted = true;
                        registration = Ok(g);
                    }
                }
            }
        }
        if let Ok(r) = &registration {
            if poor(r) {
                let gap = floor.as_ref().and_then(|f| floor_gap(model, &r.pose, f));
                report.rejected = Some(format!(
                    "poor fit (residual {:.1} mm, {} from the floor)",
                    r.rmse_m * 1e3,
                    gap.map_or("unknown".into(), |g| format!("{:.0} mm", g * 1e3))
                ));
                self.last_report = report;
                return &self.last_report;
            }
        }
        match registration.map(|r| {
            let mut u = self.tracker.fuse(r);
            u.restarted |= restarted;
            u
        }) {
            Ok(u) if u.accepted && u.registration.rmse_m <= c.max_rmse_m => {
                if let Some((pose, covariance)) = self.tracker.estimate() {
                    if u.restarted && !turned_wins {
                        // A fresh global start: the evidence so far was about another fit.
                        self.half_turn_test.restart();
                    }
                    let updates = if u.restarted || turned_wins {
                        1
                    } else {
                        self.estimate.as_ref().map_or(1, |e| e.updates + 1)
                    };
                    self.estimate = Some(ObjectEstimate {
                        t_s: now_s,
                        pose,
                        covariance,
                        updates,
                        rmse_m: u.registration.rmse_m,
                        cluster_points: cluster.len(),
                        orientation_margin: self.half_turn_test.margin(),
                    });
                    report.registered = true;
                }
            }
            Ok(u) => {
                report.rejected = Some(format!(
                    "registration refused (residual {:.1} mm, inliers {:.0} %, Mahalanobis² {:.1})",
                    u.registration.rmse_m * 1e3,
                    u.registration.inlier_fraction * 100.0,
                    u.mahalanobis2
                ));
            }
            Err(e) => report.rejected = Some(format!("registration: {e}")),
        }
        self.last_report = report;
        &self.last_report
    }
}

/// The half-turn test's sequential evidence (see [`ScanPerception::process`]): Page's CUSUM
/// `S ← max(0, S + a − k)` of the turned fit's inlier-fraction advantage `a` per sweep, which
/// turns the estimate when `S > h`, and the estimate's margin `M ← M − a`, which confirms its
/// orientation once `M ≥ h` (Page 1954, *Continuous inspection schemes*, Biometrika 41).
#[derive(Debug, Clone, Copy, PartialEq)]
struct HalfTurnTest {
    drift: f64,
    threshold: f64,
    cusum: f64,
    margin: f64,
}

impl HalfTurnTest {
    fn new(drift: f64, threshold: f64) -> Self {
        Self {
            drift,
            threshold,
            cusum: 0.0,
            margin: 0.0,
        }
    }

    /// One sweep's advantage of the turned fit; `true` when the estimate should turn. After a
    /// turn, the evidence that turned it becomes the new orientation's margin.
    fn observe(&mut self, advantage: f64) -> bool {
        if !advantage.is_finite() {
            return false;
        }
        self.cusum = (self.cusum + advantage - self.drift).max(0.0);
        self.margin -= advantage;
        if self.cusum > self.threshold {
            self.margin = self.cusum;
            self.cusum = 0.0;
            true
        } else {
            false
        }
    }

    /// Forgets the evidence (the estimate restarted from scratch).
    fn restart(&mut self) {
        self.cusum = 0.0;
        self.margin = 0.0;
    }

    /// The estimate's accumulated advantage.
    fn margin(&self) -> f64 {
        self.margin
    }
}

impl ScanPerception {
    /// `pose` turned half a turn about the world vertical `up` through the model's centroid.
    fn half_turn(&self, pose: &Pose, up: &Vector3<f64>) -> Pose {
        let pts = self.model.points();
        let n = pts.len().max(1) as f64;
        let c_obj = Point3::from(pts.iter().fold(Vector3::zeros(), |s, p| s + p.coords) / n);
        let c = pose * c_obj;
        let turn = nalgebra::UnitQuaternion::from_axis_angle(
            &nalgebra::Unit::new_normalize(*up),
            std::f64::consts::PI,
        );
        let t = nalgebra::Translation3::from(c.coords - turn * c.coords);
        Pose::from_parts(t, turn) * pose
    }
}

/// The signed distance from `floor` of `model`'s lowest point at `pose` (negative: sunk into
/// it), metres; `None` for an empty model.
fn floor_gap(model: &ModelCloud, pose: &Pose, floor: &seagrasp_cloud::Plane) -> Option<f64> {
    model
        .points()
        .iter()
        .map(|p| floor.signed_distance(&(pose * p)))
        .min_by(f64::total_cmp)
}

/// The centroid and the direction (in `[0, π)`) of the principal axis of the points' horizontal
/// (north–east) spread.
fn horizontal_axis(points: &[Point3<f64>]) -> (Point3<f64>, f64) {
    let n = points.len().max(1) as f64;
    let c = points.iter().fold(Vector3::zeros(), |s, p| s + p.coords) / n;
    let (mut sxx, mut syy, mut sxy) = (0.0, 0.0, 0.0);
    for p in points {
        let (dx, dy) = (p.x - c.x, p.y - c.y);
        sxx += dx * dx;
        syy += dy * dy;
        sxy += dx * dy;
    }
    let angle = 0.5 * (2.0 * sxy).atan2(sxx - syy);
    (Point3::from(c), angle.rem_euclid(std::f64::consts::PI))
}

/// The length of the points' projections on the horizontal direction `axis` (radians from
/// north), metres.
fn horizontal_span(points: &[Point3<f64>], axis: f64) -> f64 {
    let (s, c) = axis.sin_cos();
    let (lo, hi) = points
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
            let t = p.x * c + p.y * s;
            (lo.min(t), hi.max(t))
        });
    (hi - lo).max(0.0)
}

/// The largest side of the points' axis-aligned box, metres.
fn largest_extent(points: &[Point3<f64>]) -> f64 {
    let mut lo = Vector3::repeat(f64::INFINITY);
    let mut hi = Vector3::repeat(f64::NEG_INFINITY);
    for p in points {
        lo = lo.inf(&p.coords);
        hi = hi.sup(&p.coords);
    }
    (hi - lo).max()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn half_turn_test_turns_on_accumulated_evidence_only() {
        // k = 0.005, h = 0.05: advantages 0.04, 0.04 give S = 0.035 then 0.07 > h: the second
        // sweep turns it, and the new orientation starts with margin 0.07.
        let mut t = HalfTurnTest::new(0.005, 0.05);
        assert!(!t.observe(0.04));
        assert!((t.cusum - 0.035).abs() < 1e-12);
        assert!(t.observe(0.04));
        assert!((t.margin() - 0.07).abs() < 1e-12);
        assert_eq!(t.cusum, 0.0);
        // One large advantage turns it at once.
        let mut t = HalfTurnTest::new(0.005, 0.05);
        assert!(t.observe(0.06));
        // Noise about zero never turns it; a clear disadvantage confirms the estimate.
        let mut t = HalfTurnTest::new(0.005, 0.05);
        for i in 0..1000 {
            let a = if i % 2 == 0 { 0.02 } else { -0.02 };
            assert!(!t.observe(a), "turned on noise at sweep {i}");
        }
        let mut t = HalfTurnTest::new(0.005, 0.05);
        assert!(!t.observe(-0.03));
        assert!(t.margin() < 0.05);
        assert!(!t.observe(-0.03));
        assert!((t.margin() - 0.06).abs() < 1e-12);
        // A NaN is no evidence either way; a restart forgets everything.
        assert!(!t.observe(f64::NAN));
        assert!((t.margin() - 0.06).abs() < 1e-12);
        t.restart();
        assert_eq!(t.margin(), 0.0);
    }
}
