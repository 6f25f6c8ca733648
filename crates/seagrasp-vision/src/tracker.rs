//! Multi-object tracking in the SORT family: a constant-velocity Kalman filter per track,
//! Hungarian assignment on IoU fused with a gated appearance cue (DeepSORT), ByteTrack's
//! two-stage association, tentative → confirmed → deleted life cycle, and camera-motion
//! compensation from the arm's kinematics.
//!
//! Per frame ([`Tracker::update`]):
//! 1. every track's filter predicts one frame ahead;
//! 2. **stage 1**: detections with confidence ≥ `high_confidence` are matched to all tracks
//!    with cost `(1 − w) · (1 − IoU) + w · d_app` (`d_app` the cosine distance between the
//!    detection's descriptor and the track's running mean), gated by `IoU ≥ min_iou` and
//!    `d_app ≤ max_appearance_distance`, and class equality;
//! 3. **stage 2** (ByteTrack): detections with `low_confidence ≤ confidence <
//!    high_confidence` are matched on IoU alone (`IoU ≥ min_iou_low`) to the tracks left over
//!    that were matched in the previous frame — a detector whose confidence drops while the
//!    object is partly hidden keeps its track alive without spawning false tracks;
//! 4. **stage 3** (OC-SORT's observation-centric recovery, when `recovery_min_iou` is set):
//!    tracks still unmatched are matched to the high-confidence detections left over by the
//!    IoU with their *last observed* box (moved with the camera) instead of their prediction,
//!    which drifts while an object is hidden;
//! 5. matched tracks are updated (a track re-found after a gap restarts its filter at the
//!    detection when `restart_after_gap`: the velocity it coasted on is stale); unmatched tentative tracks are deleted, unmatched confirmed
//!    ones coast on their prediction and are deleted after more than `max_age` consecutive
//!    misses; unmatched high-confidence detections start tentative tracks, confirmed after
//!    `n_init` consecutive hits.
//!
//! Between frames, [`Tracker::apply_camera_motion`] moves every track to where a static object
//! would appear after the camera's motion (see [`crate::motion`]), so the arm's own motion is
//! not mistaken for object motion.

use crate::hungarian::assign;
use crate::kalman::{BoxKalman, KalmanNoise};
use crate::motion::{warp_box, DepthPrior};
use crate::types::{cosine_distance, BoxPx, Class, Detection, APPEARANCE_LEN};
use crate::VisionError;
use seagrasp_geometry::{CameraModel, Pose};

/// Parameters of [`Tracker`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackerConfig {
    /// Stage-1 detections have at least this confidence.
    pub high_confidence: f64,
    /// Detections below this are ignored; between the two they go to stage 2.
    pub low_confidence: f64,
    /// Whether stage 2 runs (false: plain SORT/DeepSORT, low detections ignored).
    pub two_stage: bool,
    /// Stage-1 gate on IoU between prediction and detection.
    pub min_iou: f64,
    /// Stage-2 gate on IoU.
    pub min_iou_low: f64,
    /// Whether stage 1 uses the appearance cue (DeepSORT's re-identification): its cost term
    /// and its gate. `false`: IoU alone, as SORT and ByteTrack associate.
    pub appearance: bool,
    /// Weight `w` of the appearance distance in the stage-1 cost.
    pub appearance_weight: f64,
    /// Stage-1 gate on the appearance cosine distance.
    pub max_appearance_distance: f64,
    /// Running-mean factor of a track's appearance: `a ← α a + (1 − α) d`.
    pub appearance_momentum: f64,
    /// Cost added to a detection whose class differs from the track's (`None`: such pairs are
    /// never matched). A classifier may call a partly hidden fish a skeleton for a frame or
    /// two; a finite penalty keeps its track, which then takes the class most of its
    /// detections had.
    pub class_mismatch_cost: Option<f64>,
    /// Report a matched track's box as its detection measured it (`true`) rather than the
    /// filter's estimate: the filter smooths the box's size, and lags when an object comes
    /// into view or out from behind another.
    pub report_measured_box: bool,
    /// Consecutive hits before a track is confirmed (and reported).
    pub n_init: u32,
    /// A confirmed track missed more than this many consecutive frames is deleted.
    pub max_age: u32,
    /// The Kalman filter's noise.
    pub noise: KalmanNoise,
    /// Stage 3's IoU gate between a track's last observed box and a detection (`None`: no
    /// stage 3). OC-SORT's observation-centric recovery (Cao et al., CVPR 2023, §3.3).
    pub recovery_min_iou: Option<f64>,
    /// A track matched after one or more missed frames restarts its filter at the detection
    /// (zero velocity) instead of updating the one it coasted on: a simple form of OC-SORT's
    /// observation-centric re-update (§3.2), right for objects that are still in the world
    /// once the camera's motion is compensated.
    pub restart_after_gap: bool,
    /// Each missed frame multiplies a track's rates by this (1: constant velocity while
    /// coasting; 0: the track stands still where it was last seen).
    pub coast_velocity_decay: f64,
    /// Depth used for camera-motion compensation of tracks without their own depth.
    pub depth_prior: DepthPrior,
}

impl Default for TrackerConfig {
    fn default() -> Self {
        Self {
            high_confidence: 0.5,
            low_confidence: 0.1,
            two_stage: true,
            min_iou: 0.2,
            min_iou_low: 0.5,
            appearance: true,
            appearance_weight: 0.3,
            max_appearance_distance: 0.5,
            appearance_momentum: 0.9,
            class_mismatch_cost: None,
            report_measured_box: false,
            n_init: 3,
            max_age: 30,
            noise: KalmanNoise::default(),
            depth_prior: DepthPrior::Infinite,
            recovery_min_iou: None,
            restart_after_gap: false,
            coast_velocity_decay: 1.0,
        }
    }
}

impl TrackerConfig {
    /// For several objects that overlap and hide each other in view (`seagrasp experiment
    /// tracking`): a class mismatch costs 0.2 instead of forbidding the match (a partly hidden
    /// object's class flickers), the appearance distance weighs in the cost without a gate
    /// (merged and split boxes change the colour mix), stage 1 takes detections from 0.6, the
    /// filter trusts the boxes less (measurement noise 1/10 of the box scale), a matched
    /// track reports its detection's box, and stage 3 (OC-SORT's recovery) re-finds tracks by
    /// their last observed box from an IoU of 0.1. Chosen on the experiment's development seeds
    /// 100–103 (`examples/tracking_dev.rs`), never on the seeds it is reported on: stage 3 at
    /// IoU 0.1 / 0.2 / 0.3 / 0.5 took their HOTA from 46.7 to 53.8 / 50.1 / 49.8 / 49.3 and IDF1
    /// from 44.8 to 52.4 / 48.0 / 48.1 / 47.2; restarting the filter after a gap (47.6) or
    /// damping the coasting rates (48.5 at 0) added nothing on top of it.
    pub fn multi_object() -> Self {
        Self {
            high_confidence: 0.6,
            max_appearance_distance: 2.0,
            class_mismatch_cost: Some(0.2),
            report_measured_box: true,
            recovery_min_iou: Some(0.1),
            noise: KalmanNoise {
                measurement: 1.0 / 10.0,
                ..KalmanNoise::default()
            },
            ..Self::default()
        }
    }

    fn validate(&self) -> Result<(), VisionError> {
        let bad = |name: &'static str, value: f64, reason: &'static str| {
            Err(VisionError::InvalidParameter {
                name,
                value,
                reason,
            })
        };
        let unit = [
            ("high_confidence", self.high_confidence),
            ("low_confidence", self.low_confidence),
            ("min_iou", self.min_iou),
            ("min_iou_low", self.min_iou_low),
            ("appearance_weight", self.appearance_weight),
            ("appearance_momentum", self.appearance_momentum),
            ("coast_velocity_decay", self.coast_velocity_decay),
            ("recovery_min_iou", self.recovery_min_iou.unwrap_or(0.5)),
        ];
        for (name, v) in unit {
            if !(v.is_finite() && (0.0..=1.0).contains(&v)) {
                return bad(name, v, "must be in [0, 1]");
            }
        }
        if self.low_confidence > self.high_confidence {
            return bad(
                "low_confidence",
                self.low_confidence,
                "must not exceed high_confidence",
            );
        }
        if !(self.max_appearance_distance.is_finite() && self.max_appearance_distance >= 0.0) {
            return bad(
                "max_appearance_distance",
                self.max_appearance_distance,
                "must be finite and ≥ 0",
            );
        }
        if let Some(p) = self.class_mismatch_cost {
            if !(p.is_finite() && p >= 0.0) {
                return bad("class_mismatch_cost", p, "must be finite and ≥ 0");
            }
        }
        if self.n_init == 0 {
            return bad("n_init", 0.0, "must be at least 1");
        }
        let n = self.noise;
        for (name, v) in [
            ("noise.position", n.position),
            ("noise.velocity", n.velocity),
            ("noise.measurement", n.measurement),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return bad(name, v, "must be positive and finite");
            }
        }
        match self.depth_prior {
            DepthPrior::Depth(d) if !(d.is_finite() && d > 0.0) => {
                return bad("depth_prior", d, "must be positive and finite");
            }
            DepthPrior::Plane { normal, offset_m }
                if !(offset_m.is_finite()
                    && normal.iter().all(|x| x.is_finite())
                    && normal.norm() > 1e-12) =>
            {
                return bad(
                    "depth_prior",
                    offset_m,
                    "plane must be finite with a non-zero normal",
                );
            }
            _ => {}
        }
        Ok(())
    }
}

/// Life-cycle state of a track.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TrackState {
    /// Seen fewer than `n_init` consecutive times: not reported yet.
    Tentative,
    /// Confirmed.
    Confirmed,
}

/// One track.
#[derive(Debug, Clone, PartialEq)]
pub struct Track {
    /// Stable identifier (1, 2, … in order of birth; never reused).
    pub id: u64,
    /// Class (from the detections it was built from).
    pub class: Class,
    /// State.
    pub state: TrackState,
    /// The filter.
    pub filter: BoxKalman,
    /// Consecutive frames with a match (reset by a miss).
    pub hits: u32,
    /// Frames since the last match (0: matched in the last update).
    pub misses: u32,
    /// Frames since birth.
    pub age: u32,
    /// Running mean of the matched detections' descriptors (L2-normalised).
    pub appearance: [f32; APPEARANCE_LEN],
    /// Confidence of the last matched detection.
    pub confidence: f64,
    /// The box of the detection matched in the last update (`None` after a miss).
    pub measured: Option<BoxPx>,
    /// Matched detections of each class ([`Class::index`]); the track's class is the one
    /// with more.
    pub class_votes: [u32; 2],
    /// The object's outline from its latest detection that had one (box-normalised, see
    /// [`Detection::outline`]), moved with the camera motion.
    pub outline: Vec<[f32; 2]>,
    /// z-depth of the object in the camera frame, metres, if known (for camera-motion
    /// compensation).
    pub depth_m: Option<f64>,
    /// The box of the last matched detection, moved with the camera motion since (stage 3's
    /// box).
    pub last_observed: BoxPx,
}

/// A confirmed track's output for one frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackOutput {
    /// Track identifier.
    pub id: u64,
    /// Filtered box.
    pub bbox: BoxPx,
    /// Class.
    pub class: Class,
    /// Confidence of the detection matched in this frame.
    pub confidence: f64,
}

/// The tracker (module docs).
#[derive(Debug, Clone)]
pub struct Tracker {
    config: TrackerConfig,
    tracks: Vec<Track>,
    next_id: u64,
    frame: u64,
}

fn normalised(a: &[f32; APPEARANCE_LEN]) -> [f32; APPEARANCE_LEN] {
    let n = a.iter().map(|x| x * x).sum::<f32>().sqrt();
    if n > 0.0 && n.is_finite() {
        a.map(|x| x / n)
    } else {
        [0.0; APPEARANCE_LEN]
    }
}

impl Tracker {
    /// A tracker with `config`.
    ///
    /// # Errors
    /// [`VisionError::InvalidParameter`] for an out-of-range parameter.
    pub fn new(config: TrackerConfig) -> Result<Self, VisionError> {
        config.validate()?;
        Ok(Self {
            config,
            tracks: Vec::new(),
            next_id: 1,
            frame: 0,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &TrackerConfig {
        &self.config
    }

    /// All live tracks, tentative and confirmed.
    pub fn tracks(&self) -> &[Track] {
        &self.tracks
    }

    /// Frames processed so far.
    pub fn frames(&self) -> u64 {
        self.frame
    }

    /// Where each live track is expected in the next frame (constant velocity from its current
    /// state, after any camera-motion compensation): `(id, box)`.
    pub fn predictions(&self) -> Vec<(u64, BoxPx)> {
        self.tracks
            .iter()
            .map(|t| (t.id, t.filter.predicted_bbox()))
            .collect()
    }

    /// Sets the z-depth (metres, camera frame) of track `id`'s object for camera-motion
    /// compensation, e.g. from a range estimate.
    ///
    /// # Errors
    /// [`VisionError::InvalidParameter`] for a non-positive depth, [`VisionError::UnknownTrack`]
    /// if there is no such track.
    pub fn set_track_depth(&mut self, id: u64, depth_m: f64) -> Result<(), VisionError> {
        if !(depth_m.is_finite() && depth_m > 0.0) {
            return Err(VisionError::InvalidParameter {
                name: "depth_m",
                value: depth_m,
                reason: "must be positive and finite",
            });
        }
        let t = self
            .tracks
            .iter_mut()
            .find(|t| t.id == id)
            .ok_or(VisionError::UnknownTrack { id })?;
        t.depth_m = Some(depth_m);
        Ok(())
    }

    /// Moves every track to where a static object would appear after the camera moved by
    /// `prev_camera_from_curr` (current optical frame → previous optical frame, from the arm's
    /// kinematics), using each track's depth or the configured prior. Call it between two
    /// [`Tracker::update`]s. Tracks whose box cannot be warped (it leaves the field of the
    /// distortion model, or goes behind the camera) are left as they were.
    ///
    /// Returns how many tracks could not be warped.
    pub fn apply_camera_motion(
        &mut self,
        prev_camera_from_curr: &Pose,
        camera: &CameraModel,
    ) -> usize {
        let prior = self.config.depth_prior;
        self.apply_camera_motion_with(prev_camera_from_curr, camera, prior)
    }

    /// As [`Tracker::apply_camera_motion`], with `prior` instead of the configured depth prior
    /// for tracks without their own depth (e.g. the floor plane in the previous camera frame,
    /// which changes with the camera's pose).
    pub fn apply_camera_motion_with(
        &mut self,
        prev_camera_from_curr: &Pose,
        camera: &CameraModel,
        prior: DepthPrior,
    ) -> usize {
        let mut failed = 0;
        for t in &mut self.tracks {
            let depth = t.depth_m.map_or(prior, DepthPrior::Depth);
            if let Ok(w) = warp_box(&t.last_observed, &[], prev_camera_from_curr, camera, depth) {
                t.last_observed = w.bbox;
            }
            let bbox = t.filter.bbox();
            match warp_box(&bbox, &t.outline, prev_camera_from_curr, camera, depth) {
                Ok(w) => {
                    t.outline = w.outline;
                    let sw = if bbox.w_px > 0.0 {
                        w.bbox.w_px / bbox.w_px
                    } else {
                        1.0
                    };
                    let sh = if bbox.h_px > 0.0 {
                        w.bbox.h_px / bbox.h_px
                    } else {
                        1.0
                    };
                    t.filter.transform(&w.bbox, w.jacobian, sw, sh);
                    // The depth follows the camera's motion along its optical axis.
                    if let Some(d) = t.depth_m {
                        let p_prev = seagrasp_geometry::Point3::new(0.0, 0.0, d);
                        let p_curr = prev_camera_from_curr.inverse() * p_prev;
                        if p_curr.z > 0.0 {
                            t.depth_m = Some(p_curr.z);
                        }
                    }
                }
                Err(_) => failed += 1,
            }
        }
        failed
    }

    /// Processes one frame of detections; returns the confirmed tracks matched in it.
    pub fn update(&mut self, detections: &[Detection]) -> Vec<TrackOutput> {
        self.frame += 1;
        let c = self.config;
        let valid = |d: &&Detection| d.bbox.is_valid() && d.confidence.is_finite();
        let high: Vec<usize> = (0..detections.len())
            .filter(|&i| {
                let d = &detections[i];
                valid(&d) && d.confidence >= c.high_confidence
            })
            .collect();
        let low: Vec<usize> = (0..detections.len())
            .filter(|&i| {
                let d = &detections[i];
                valid(&d) && d.confidence >= c.low_confidence && d.confidence < c.high_confidence
            })
            .collect();
        let was_tracked: Vec<bool> = self.tracks.iter().map(|t| t.misses == 0).collect();
        for t in &mut self.tracks {
            t.filter.predict();
            t.age += 1;
        }
        let predicted: Vec<BoxPx> = self.tracks.iter().map(|t| t.filter.bbox()).collect();
        let mut track_det: Vec<Option<usize>> = vec![None; self.tracks.len()];

        // Stage 1: high-confidence detections, IoU + appearance.
        let all_tracks: Vec<usize> = (0..self.tracks.len()).collect();
        let gate = if c.appearance {
            (c.appearance_weight, c.min_iou)
        } else {
            (0.0, c.min_iou_low)
        };
        let matches = self.associate(&all_tracks, &high, detections, &predicted, gate);
        let mut det_used = vec![false; detections.len()];
        for &(ti, di) in &matches {
            track_det[ti] = Some(di);
            det_used[di] = true;
        }
        // Stage 2: low-confidence detections, IoU only, tracks matched last frame.
        if c.two_stage && !low.is_empty() {
            let remaining: Vec<usize> = (0..self.tracks.len())
                .filter(|&t| track_det[t].is_none() && was_tracked[t])
                .collect();
            let gate = (0.0, c.min_iou_low);
            for (ti, di) in self.associate(&remaining, &low, detections, &predicted, gate) {
                track_det[ti] = Some(di);
                det_used[di] = true;
            }
        }
        // Stage 3: the tracks left over against the high-confidence detections left over, by
        // the tracks' last observed boxes.
        if let Some(min_iou) = c.recovery_min_iou {
            let tracks: Vec<usize> = (0..self.tracks.len())
                .filter(|&t| track_det[t].is_none())
                .collect();
            let dets: Vec<usize> = high.iter().copied().filter(|&d| !det_used[d]).collect();
            let observed: Vec<BoxPx> = self.tracks.iter().map(|t| t.last_observed).collect();
            let w = if c.appearance {
                c.appearance_weight
            } else {
                0.0
            };
            for (ti, di) in self.associate(&tracks, &dets, detections, &observed, (w, min_iou)) {
                track_det[ti] = Some(di);
                det_used[di] = true;
            }
        }

        // Updates and life cycle.
        for (t, m) in self.tracks.iter_mut().zip(&track_det) {
            match m {
                Some(di) => {
                    let d = &detections[*di];
                    if c.restart_after_gap && t.misses > 0 {
                        t.filter = BoxKalman::new(&d.bbox, c.noise);
                    } else {
                        t.filter.update(&d.bbox);
                    }
                    t.measured = Some(d.bbox);
                    t.last_observed = d.bbox;
                    t.hits += 1;
                    t.misses = 0;
                    t.confidence = d.confidence;
                    t.class_votes[d.class.index()] += 1;
                    let other = Class::from_index(1 - d.class.index());
                    if t.class_votes[other.index()] > t.class_votes[t.class.index()] {
                        t.class = other;
                    }
                    let a = c.appearance_momentum as f32;
                    let mut mix = [0.0f32; APPEARANCE_LEN];
                    for (k, m) in mix.iter_mut().enumerate() {
                        *m = a * t.appearance[k] + (1.0 - a) * d.appearance[k];
                    }
                    t.appearance = normalised(&mix);
                    if !d.outline.is_empty() {
                        t.outline.clone_from(&d.outline);
                    }
                    if t.state == TrackState::Tentative && t.hits >= c.n_init {
                        t.state = TrackState::Confirmed;
                    }
                }
                None => {
                    t.measured = None;
                    t.hits = 0;
                    t.misses += 1;
                    if c.coast_velocity_decay < 1.0 {
                        t.filter.scale_rates(c.coast_velocity_decay);
                    }
                }
            }
        }
        self.tracks.retain(|t| match t.state {
            TrackState::Tentative => t.misses == 0,
            TrackState::Confirmed => t.misses <= c.max_age,
        });
        // Births from unmatched high-confidence detections.
        for &di in &high {
            if det_used[di] {
                continue;
            }
            let d = &detections[di];
            let state = if c.n_init <= 1 {
                TrackState::Confirmed
            } else {
                TrackState::Tentative
            };
            self.tracks.push(Track {
                id: self.next_id,
                class: d.class,
                state,
                filter: BoxKalman::new(&d.bbox, c.noise),
                hits: 1,
                misses: 0,
                age: 0,
                appearance: normalised(&d.appearance),
                confidence: d.confidence,
                measured: Some(d.bbox),
                class_votes: {
                    let mut v = [0; 2];
                    v[d.class.index()] = 1;
                    v
                },
                outline: d.outline.clone(),
                depth_m: None,
                last_observed: d.bbox,
            });
            self.next_id += 1;
        }
        self.tracks
            .iter()
            .filter(|t| t.state == TrackState::Confirmed && t.misses == 0)
            .map(|t| TrackOutput {
                id: t.id,
                bbox: match (c.report_measured_box, t.measured) {
                    (true, Some(b)) => b,
                    _ => t.filter.bbox(),
                },
                class: t.class,
                confidence: t.confidence,
            })
            .collect()
    }

    /// Hungarian assignment of `dets` to `tracks` (indices) under the stage's cost and gates:
    /// IoU between `boxes[track]` and the detection, `(w_app, min_iou)` the appearance weight
    /// (0: IoU alone, no appearance gate) and the IoU gate.
    fn associate(
        &self,
        tracks: &[usize],
        dets: &[usize],
        detections: &[Detection],
        boxes: &[BoxPx],
        (w_app, min_iou): (f64, f64),
    ) -> Vec<(usize, usize)> {
        if tracks.is_empty() || dets.is_empty() {
            return Vec::new();
        }
        let c = &self.config;
        let use_appearance = w_app > 0.0;
        let mut costs = vec![f64::INFINITY; tracks.len() * dets.len()];
        for (r, &ti) in tracks.iter().enumerate() {
            let t = &self.tracks[ti];
            for (k, &di) in dets.iter().enumerate() {
                let d = &detections[di];
                let class_cost = match (d.class == t.class, c.class_mismatch_cost) {
                    (true, _) => 0.0,
                    (false, Some(p)) => p,
                    (false, None) => continue,
                };
                let iou = boxes[ti].iou(&d.bbox);
                if iou < min_iou || iou <= 0.0 {
                    continue;
                }
                let mut cost = 1.0 - iou;
                // Detections without a descriptor (all zeros) are matched on IoU alone.
                let known = t.appearance.iter().any(|&x| x != 0.0)
                    && d.appearance.iter().any(|&x| x != 0.0);
                if use_appearance && known {
                    let app = cosine_distance(&t.appearance, &d.appearance);
                    if app > c.max_appearance_distance {
                        continue;
                    }
                    cost = (1.0 - w_app) * cost + w_app * app;
                }
                costs[r * dets.len() + k] = cost + class_cost;
            }
        }
        assign(&costs, tracks.len(), dets.len(), f64::MAX)
            .into_iter()
            .map(|(r, k)| (tracks[r], dets[k]))
            .collect()
    }
}
