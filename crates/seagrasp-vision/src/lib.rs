//! # seagrasp-vision
//!
//! Perception for seagrasp, after paper 1's §III (a YOLOv5 detector of the blue 3D-printed
//! fish and the fish skeleton, followed by a DeepSORT tracker), built without learned
//! features so it runs anywhere and can be reasoned about:
//!
//! * [`ClassicalDetector`] ([`Detector`] trait): finds [`Class::Fish`] and
//!   [`Class::FishSkeleton`] in an RGB frame from its **pixels only** — it never sees the
//!   simulator's ground truth;
//! * [`FaultInjector`]: wraps any detector with seeded dropouts, false positives and inflated
//!   boxes for robustness runs;
//! * [`Tracker`]: SORT-family tracking (Kalman filter, Hungarian assignment on IoU plus a gated
//!   appearance cue, ByteTrack's two-stage association) with camera-motion compensation from
//!   the arm's kinematics ([`motion`]);
//! * [`mot`]: tracks in the MOT Challenge text format; [`mot_metrics`]: HOTA, CLEAR MOT (MOTA,
//!   ID switches) and IDF1 as TrackEval computes them.
//!
//! ## The detector's pipeline
//!
//! 1. **Linearise and smooth.** sRGB is decoded to linear RGB (the image formation model is
//!    linear), a binomial 3 × 3 filter cuts sensor noise by ~2.7×, and each pixel gets two
//!    chroma coordinates, `(B − R)/(R + G + B)` (blue–warm) and `(2G − R − B)/(R + G + B)`
//!    (green–magenta), and its log-luminance.
//! 2. **Background model** (the pool floor, a grey-blue checkerboard under the lamp's fall-off,
//!    fading into blue-green veiling light): per 24 × 24 cell, from 8 × 8 samples (every
//!    third row and column), medians of chroma and log-luminance and a noise scale from
//!    differences of pixels three columns apart. Cells
//!    an object covers are rejected by their chroma against a robust cubic trend and the
//!    median of their 9 × 9 neighbourhood, and refilled from their neighbours. Luminance is
//!    compared with an *upper envelope*: a robust cubic trend plus the largest brighter-tile
//!    residual of the 3 × 3 cell neighbourhood (a cell's brighter tile is found by an Otsu
//!    split of its samples into two clusters of equal chroma), so a dark tile never makes the
//!    adjacent light tile look like an object. The model is estimated twice: the second time
//!    without the pixels the first pass called foreground (dilated by half a cell; the first
//!    pass classifies every second row and column, since it only feeds that dilated mask).
//! 3. **Pixel classes by hysteresis.** A pixel is *blue* if its blue chroma excess over the
//!    background is large in units of the local noise, *bone* (bone or the silver marker) if
//!    it is brighter than the envelope and/or warmer than the background. Regions of pixels
//!    ≥ 3 σ are kept if they contain a pixel ≥ 6 σ (per class, 8-connected): faint ribs
//!    survive when attached to the spine, isolated noise does not. Absolute minimum excesses
//!    keep noise-free renders from amplifying tiny differences.
//! 4. **Morphology and components.** A closing (L∞ radius 2) joins fragments — the thin ribs
//!    and tail rays onto the spine, so the skeleton is one component — and 8-connected
//!    components with at least 120 foreground pixels are candidates. The silver marker on the
//!    fish's tail touches the fish's pixels, so the closing merges it into the fish's component
//!    and box: paper 1's failure mode (its detector sometimes included the marker) arises
//!    here from the pixels, not from a rule. The skeleton's marker sits ~2 cm behind its tail
//!    and merges only when foreshortening brings it within the closing's reach.
//! 5. **Classifier.** Each candidate's features ([`detector::ComponentFeatures`]):
//!    * *blue fraction* — share of its pixels that are blue (colour saturation towards blue:
//!      the fish is saturated blue, bone is off-white);
//!    * *solidity* — pixels over convex-hull area (a fish body is solid, ribs on a spine are
//!      not);
//!    * *thickness* — pixels per boundary pixel, over √(hull area): a scale-free texture
//!      measure, high for blobs, low for thin bone structure at any distance;
//!    * *elongation* — √(λ₁/λ₂) of the pixel scatter (aspect independent of orientation);
//!    * *mean blue excess* and *mean brightness excess* over the background (appearance);
//!    * *extent* — pixels over bounding-box area.
//!
//!    A three-way linear-softmax classifier (fish, fish skeleton, clutter such as a lone
//!    marker or floor artefacts) maps them to probabilities; its weights
//!    ([`detector::ClassifierWeights`]) were fitted by the `fit_classifier` example of
//!    `seagrasp-experiments` (`crates/seagrasp-experiments/examples/fit_classifier.rs`) on
//!    seeded rendered views disjoint from the tests'. The detection's confidence is the winning
//!    class's probability (the classifier's margin through the softmax); candidates whose
//!    winner is clutter are dropped.
//! 6. **Appearance descriptor** for the tracker: an L2-normalised 8-bin histogram of the
//!    component's pixels over four chroma directions relative to the background × darker or
//!    brighter than it; and the **outline**, the component's convex hull reduced to at most
//!    [`OUTLINE_MAX`] vertices, with which the tracker moves the box exactly when the camera
//!    rolls.
//!
//! ## Tracking
//!
//! See [`tracker`]. The latency paper 1 reports (§VI–VII: in Search mode the object's box
//! grows as more of it enters the field of view, faster than the tracker follows) is a
//! property of any filter that smooths box size; [`TrackerConfig::noise`] sets how much, and
//! [`Tracker::apply_camera_motion`] removes the part of the motion the arm causes itself.
//!
//! Everything random takes a seed; the library never prints.

#![warn(missing_docs)]

pub(crate) mod background;
pub mod box_pixels;
pub mod choice;
pub mod detector;
pub mod fault;
pub mod hungarian;
pub mod kalman;
pub mod mot;
pub mod mot_metrics;
pub mod motion;
#[cfg(feature = "onnx")]
pub mod onnx;
pub mod tracker;
pub mod types;
pub mod yolo;

pub use choice::{AnyDetector, DetectorSpec};
pub use detector::{ClassicalConfig, ClassicalDetector, Detector};
pub use fault::{FaultConfig, FaultInjector, FaultStats};
pub use motion::DepthPrior;
#[cfg(feature = "onnx")]
pub use onnx::{OnnxConfig, OnnxDetector};
pub use tracker::{Track, TrackOutput, TrackState, Tracker, TrackerConfig};
pub use types::{cosine_distance, BoxPx, Class, Detection, APPEARANCE_LEN, OUTLINE_MAX};

/// Errors of the vision crate.
///
/// `PartialEq` compares an `Io` cause by its `Display` text.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum VisionError {
    /// The image is too small or too large.
    #[error("image of {width_px} × {height_px} pixels: {reason}")]
    ImageSize {
        /// Width.
        width_px: u32,
        /// Height.
        height_px: u32,
        /// Why it cannot be processed.
        reason: &'static str,
    },
    /// A parameter is out of range.
    #[error("invalid {name} = {value}: {reason}")]
    InvalidParameter {
        /// Name.
        name: &'static str,
        /// Value.
        value: f64,
        /// Why it is invalid.
        reason: &'static str,
    },
    /// No track has this id.
    #[error("no track with id {id}")]
    UnknownTrack {
        /// The id asked for.
        id: u64,
    },
    /// A camera-model operation failed (a point behind the camera, undistortion failure).
    #[error("geometry: {source}")]
    Geometry {
        /// The geometry error.
        #[from]
        source: seagrasp_geometry::GeometryError,
    },
    /// Writing failed.
    #[error("I/O: {source}")]
    Io {
        /// The OS error.
        #[source]
        source: seagrasp_geometry::Cause,
    },
    /// A detector model (an ONNX file) cannot be used: unreadable, not ONNX, or inputs and
    /// outputs this crate cannot read.
    #[error(transparent)]
    Model(Box<ModelError>),
    /// A MOT file line is malformed.
    #[error("MOT line {line}: {message}")]
    MotParse {
        /// 1-based line number.
        line: usize,
        /// What is wrong.
        message: String,
    },
}

/// What is wrong with a detector model file ([`VisionError::Model`]).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("model {path}: {reason}")]
#[non_exhaustive]
pub struct ModelError {
    /// The file (or what stands for it).
    pub path: String,
    /// What is wrong, with the values found.
    pub reason: String,
    /// The underlying error, when there is one.
    #[source]
    pub source: Option<seagrasp_geometry::Cause>,
}

impl VisionError {
    /// A [`VisionError::Model`] error about `path`.
    pub fn model_at(
        path: impl Into<String>,
        reason: impl Into<String>,
        source: Option<seagrasp_geometry::Cause>,
    ) -> Self {
        Self::Model(Box::new(ModelError {
            path: path.into(),
            reason: reason.into(),
            source,
        }))
    }

    /// A [`VisionError::Model`] error without a file name yet (filled in by the loader).
    pub(crate) fn model(reason: String) -> Self {
        Self::model_at("<model>", reason, None)
    }
}
