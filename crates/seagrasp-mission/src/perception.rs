//! The mission's perception from `seagrasp-vision`: the classical detector on the rendered (or
//! real) frame, the SORT/ByteTrack tracker, boxes undistorted for ranging, and each object's
//! image orientation from the second moments of its foreground pixels (for the grasp angle).

use crate::grasp::{Perception, PerceptionError, Sighting};
use crate::MissionError;
use nalgebra::Vector3;
use seagrasp_geometry::{CameraModel, Pose};
use seagrasp_hal::Frame;
use seagrasp_ranging::{undistort_box, BoxPx as RangeBox};
use seagrasp_vision::{
    Class, ClassicalConfig, ClassicalDetector, DepthPrior, Detection, Detector, TrackOutput,
    Tracker, TrackerConfig,
};

/// Detector + tracker, optionally wrapped (fault injection) through `D`.
pub struct VisionPerception<D: Detector> {
    detector: D,
    tracker: Tracker,
    /// Foreground mask source for orientations (the classical detector's, when `D` exposes it).
    orientation_from_mask: bool,
    /// Camera-motion compensation of the tracks from the arm's kinematics, when set.
    camera_motion: Option<CameraMotion>,
    /// The camera pose of the frame being perceived, and of the one before.
    pose: Option<Pose>,
    last_pose: Option<Pose>,
    /// The last frame's detections and confirmed tracks, in the image's pixels.
    last_detections: Vec<Detection>,
    last_tracks: Vec<TrackOutput>,
}

/// Camera-motion compensation for [`VisionPerception`]: between frames every track is moved to
/// where a static object on the plane `normal · X = offset_m` of the arm's base frame (the pool
/// floor, raised to the objects' mid-height) would appear after the camera's motion
/// ([`Tracker::apply_camera_motion_with`]), the motion from the encoders' kinematics
/// ([`Perception::camera_pose`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CameraMotion {
    /// The plane's normal in the base frame (any length is normalised).
    pub normal_base: Vector3<f64>,
    /// The plane's signed distance from the base origin along `normal_base`, metres.
    pub offset_m: f64,
}

impl CameraMotion {
    /// The plane in the optical frame whose base-frame pose is `base_from_optical`.
    fn prior(&self, base_from_optical: &Pose) -> DepthPrior {
        let n = self.normal_base.normalize();
        let normal = base_from_optical.rotation.inverse() * n;
        DepthPrior::Plane {
            normal,
            offset_m: self.offset_m / self.normal_base.norm().max(1e-12)
                - n.dot(&base_from_optical.translation.vector),
        }
    }
}

impl VisionPerception<ClassicalDetector> {
    /// The default pipeline: [`ClassicalDetector`] with its defaults and the default tracker.
    ///
    /// # Errors
    /// [`MissionError::Vision`] for an invalid detector or tracker configuration.
    pub fn classical() -> Result<Self, MissionError> {
        let detector = ClassicalDetector::new(ClassicalConfig::default())?;
        Self::new(detector, TrackerConfig::default(), true)
    }
}

impl VisionPerception<seagrasp_vision::AnyDetector> {
    /// The pipeline with the detector `spec` names (`classical` or `onnx:PATH`) and the
    /// default tracker; grasp headings from the detector's foreground mask.
    ///
    /// # Errors
    /// [`MissionError::Vision`] for a detector that cannot be built (a model file that cannot
    /// be read, say).
    pub fn from_spec(spec: &seagrasp_vision::DetectorSpec) -> Result<Self, MissionError> {
        Self::new(spec.build(None)?, TrackerConfig::default(), true)
    }
}

impl<D: Detector> VisionPerception<D> {
    /// Wraps any detector.
    ///
    /// # Errors
    /// [`MissionError::Vision`] for an invalid tracker configuration.
    pub fn new(
        detector: D,
        tracker: TrackerConfig,
        orientation_from_mask: bool,
    ) -> Result<Self, MissionError> {
        Ok(Self {
            detector,
            tracker: Tracker::new(tracker)?,
            orientation_from_mask,
            camera_motion: None,
            pose: None,
            last_pose: None,
            last_detections: Vec::new(),
            last_tracks: Vec::new(),
        })
    }

    /// With (or without, `None`) camera-motion compensation of the tracks (off by default).
    #[must_use]
    pub fn with_camera_motion(mut self, motion: Option<CameraMotion>) -> Self {
        self.camera_motion = motion;
        self
    }

    /// The detector.
    pub fn detector(&self) -> &D {
        &self.detector
    }

    /// The detections of the last perceived frame, in the frame's pixels.
    pub fn last_detections(&self) -> &[Detection] {
        &self.last_detections
    }

    /// The confirmed tracks matched in the last perceived frame, boxes in the frame's pixels
    /// (the sightings carry them undistorted).
    pub fn last_tracks(&self) -> &[TrackOutput] {
        &self.last_tracks
    }
}

/// Orientation (radians from +u towards +v) of the long axis of the pixels set in `mask` inside
/// `bbox`, from their second moments; `None` for too few pixels or a round blob.
pub fn mask_orientation(
    mask: &image::GrayImage,
    left: f64,
    top: f64,
    right: f64,
    bottom: f64,
) -> Option<f64> {
    let (w, h) = (mask.width() as i64, mask.height() as i64);
    let (u0, v0) = ((left.floor() as i64).max(0), (top.floor() as i64).max(0));
    let (u1, v1) = (
        (right.ceil() as i64).min(w - 1),
        (bottom.ceil() as i64).min(h - 1),
    );
    let (mut n, mut su, mut sv, mut suu, mut svv, mut suv) = (0.0f64, 0.0, 0.0, 0.0, 0.0, 0.0);
    for v in v0..=v1 {
        for u in u0..=u1 {
            if mask.get_pixel(u as u32, v as u32)[0] > 0 {
                let (fu, fv) = (u as f64, v as f64);
                n += 1.0;
                su += fu;
                sv += fv;
                suu += fu * fu;
                svv += fv * fv;
                suv += fu * fv;
            }
        }
    }
    if n < 20.0 {
        return None;
    }
    let (mu, mv) = (su / n, sv / n);
    let (cuu, cvv, cuv) = (suu / n - mu * mu, svv / n - mv * mv, suv / n - mu * mv);
    let anisotropy = ((cuu - cvv).powi(2) + 4.0 * cuv * cuv).sqrt() / (cuu + cvv).max(1e-12);
    (anisotropy > 0.1).then(|| 0.5 * (2.0 * cuv).atan2(cuu - cvv))
}

/// Access to a foreground mask, for detectors that have one.
pub trait HasMask {
    /// The last frame's foreground mask, if any.
    fn mask(&self) -> Option<&image::GrayImage>;
}

impl HasMask for ClassicalDetector {
    fn mask(&self) -> Option<&image::GrayImage> {
        Some(self.foreground_mask())
    }
}

impl HasMask for seagrasp_vision::AnyDetector {
    fn mask(&self) -> Option<&image::GrayImage> {
        Some(self.foreground_mask())
    }
}

impl<D: Detector + HasMask> HasMask for seagrasp_vision::FaultInjector<D> {
    fn mask(&self) -> Option<&image::GrayImage> {
        self.inner().mask()
    }
}

impl<D: Detector + HasMask> Perception for VisionPerception<D> {
    fn perceive(
        &mut self,
        frame: &Frame,
        camera: &CameraModel,
    ) -> Result<Vec<Sighting>, PerceptionError> {
        if let (Some(m), Some(prev), Some(curr)) = (self.camera_motion, self.last_pose, self.pose) {
            let prev_from_curr = prev.inverse() * curr;
            self.tracker
                .apply_camera_motion_with(&prev_from_curr, camera, m.prior(&prev));
        }
        self.last_pose = self.pose.take();
        let detections: Vec<Detection> = self.detector.detect(&frame.image)?;
        let tracks = self.tracker.update(&detections);
        self.last_detections = detections;
        self.last_tracks.clone_from(&tracks);
        let mut out = Vec::with_capacity(tracks.len());
        for t in tracks {
            let [l, tp, r, b] = t.bbox.corners();
            let raw = RangeBox::from_corners(l, tp, r, b);
            let Ok(box_px) = undistort_box(camera, &raw) else {
                continue;
            };
            let orientation_rad = if self.orientation_from_mask {
                self.detector
                    .mask()
                    .and_then(|m| mask_orientation(m, l, tp, r, b))
            } else {
                None
            };
            out.push(Sighting {
                track_id: t.id,
                label: match t.class {
                    Class::Fish => "fish".into(),
                    Class::FishSkeleton => "fish_skeleton".into(),
                },
                box_px,
                confidence: t.confidence,
                orientation_rad,
            });
        }
        Ok(out)
    }

    fn camera_pose(&mut self, base_from_optical: &Pose) {
        self.pose = Some(*base_from_optical);
    }
}
