//! The mission's perception from `seagrasp-vision`: the classical detector on the rendered (or
//! real) frame, the SORT/ByteTrack tracker, boxes undistorted for ranging, and each object's
//! image orientation from the second moments of its foreground pixels (for the grasp angle).

use crate::grasp::{Perception, PerceptionError, Sighting};
use crate::MissionError;
use seagrasp_geometry::CameraModel;
use seagrasp_hal::Frame;
use seagrasp_ranging::{undistort_box, BoxPx as RangeBox};
use seagrasp_vision::{
    Class, ClassicalConfig, ClassicalDetector, Detection, Detector, Tracker, TrackerConfig,
};

/// Detector + tracker, optionally wrapped (fault injection) through `D`.
pub struct VisionPerception<D: Detector> {
    detector: D,
    tracker: Tracker,
    /// Foreground mask source for orientations (the classical detector's, when `D` exposes it).
    orientation_from_mask: bool,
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
        })
    }

    /// The detector.
    pub fn detector(&self) -> &D {
        &self.detector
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
        let detections: Vec<Detection> = self.detector.detect(&frame.image)?;
        let tracks = self.tracker.update(&detections);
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
}
