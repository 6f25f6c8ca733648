//! The crate's error type.

use seagrasp_geometry::GeometryError;

/// Everything that can go wrong when estimating an object's size and distance.
///
/// Degenerate input (too few samples, no motion, no size change, parallel rays, …) is always
/// reported as one of these variants, never as a NaN in an estimate.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum RangingError {
    /// The camera model is invalid (zero image size, non-positive focal length, …).
    #[error("invalid camera model: {source}")]
    InvalidCamera {
        /// What the geometry crate's validation reported.
        #[source]
        source: GeometryError,
    },
    /// A configuration value is out of its valid range.
    #[error("invalid configuration {name} = {value}: {reason}")]
    InvalidConfig {
        /// Name of the configuration field.
        name: &'static str,
        /// The value given.
        value: f64,
        /// Why it is invalid.
        reason: &'static str,
    },
    /// A stand-alone bounding box is invalid (non-finite, or zero or negative size).
    #[error("invalid bounding box {field} = {value}: {reason}")]
    InvalidBox {
        /// The offending field (`u_px`, `v_px`, `w_px`, `h_px`).
        field: &'static str,
        /// The value given.
        value: f64,
        /// Why it is invalid.
        reason: &'static str,
    },
    /// A sample has an invalid field (its box, its time or its pose).
    #[error("sample {index}: invalid {field} = {value}: {reason}")]
    InvalidSample {
        /// Index of the sample in the sequence.
        index: usize,
        /// The offending field, e.g. `box_px.w_px` or `base_from_camera.translation`.
        field: &'static str,
        /// The value given (the first non-finite component for vectors).
        value: f64,
        /// Why it is invalid.
        reason: &'static str,
    },
    /// Samples must be pushed in non-decreasing time order ("the latest sample" is the last one).
    #[error("sample {index}: time {t_s} s is before the previous sample's {previous_t_s} s")]
    TimeNotIncreasing {
        /// Index of the offending sample.
        index: usize,
        /// Its time, seconds.
        t_s: f64,
        /// The previous sample's time, seconds.
        previous_t_s: f64,
    },
    /// Fewer samples than the estimator needs.
    #[error("need at least {required} samples, got {got}")]
    TooFewSamples {
        /// Number of samples given.
        got: usize,
        /// Minimum number needed.
        required: usize,
    },
    /// A sample index beyond the number of samples.
    #[error("sample index {index} is out of range for {len} samples")]
    SampleIndexOutOfRange {
        /// The index asked for.
        index: usize,
        /// Number of samples.
        len: usize,
    },
    /// All camera positions coincide: without translation there is no metric scale.
    #[error(
        "no two distinct camera positions: largest baseline {max_baseline_m} m is below {threshold_m} m"
    )]
    NoDistinctPositions {
        /// Largest distance between two camera positions, metres.
        max_baseline_m: f64,
        /// The configured minimum, metres.
        threshold_m: f64,
    },
    /// The camera did not move along its optical axis between any two samples (paper 1's
    /// estimator needs `Δx_ij ≠ 0` in Eqs. (2)–(5)).
    #[error(
        "camera did not move along its optical axis: largest |Δx| = {max_axial_displacement_m} m is below {threshold_m} m"
    )]
    NoAxialMotion {
        /// Largest |Δx_ij| over all pairs, metres.
        max_axial_displacement_m: f64,
        /// The configured minimum, metres.
        threshold_m: f64,
    },
    /// No pair of samples with axial motion has a size change (`w_i = w_j` or `h_i = h_j`
    /// makes Eqs. (4)–(5) divide by zero).
    #[error(
        "no size change between samples: none of the {pairs_with_axial_motion} pairs with axial motion changes w and h by more than {threshold_px} px"
    )]
    NoSizeChange {
        /// Number of pairs whose axial displacement passed the threshold.
        pairs_with_axial_motion: usize,
        /// The configured minimum change of w and h, pixels.
        threshold_px: f64,
    },
    /// Neither cue to depth is present: every sample's ray through the box centre is parallel
    /// to the first one's (no triangulation) and the box never changes size (no scale cue).
    #[error(
        "depth is unobservable: rays are parallel (largest angle {max_ray_angle_rad} rad) and the box does not change size (largest relative change {max_relative_size_change})"
    )]
    DepthUnobservable {
        /// Largest angle between a sample's ray and the first sample's ray, radians.
        max_ray_angle_rad: f64,
        /// Largest |ln(w_k/w_0)| or |ln(h_k/h_0)|.
        max_relative_size_change: f64,
    },
    /// The estimated width or height is not positive (e.g. the box shrinks while the camera
    /// approaches), or not finite.
    #[error("non-physical estimate: width {width_m} m, height {height_m} m")]
    NonPhysicalEstimate {
        /// Estimated width, metres.
        width_m: f64,
        /// Estimated height, metres.
        height_m: f64,
    },
    /// The estimated object lies on or behind the image plane of a sample's camera.
    #[error("object is behind the camera of sample {index} (depth {depth_m} m)")]
    ObjectBehindCamera {
        /// Index of the sample.
        index: usize,
        /// Depth along that camera's optical axis, metres.
        depth_m: f64,
    },
    /// A point given directly (not via a sample) is on or behind the camera.
    #[error("object is behind the camera (depth {depth_m} m)")]
    BehindCamera {
        /// Depth along the optical axis, metres.
        depth_m: f64,
    },
    /// The information matrix of the fit is (numerically) singular.
    #[error(
        "the problem is ill-conditioned (reciprocal condition number {reciprocal_condition:e})"
    )]
    IllConditioned {
        /// Smallest over largest eigenvalue of the scaled information matrix.
        reciprocal_condition: f64,
    },
    /// Outlier rejection left fewer samples than a fit needs.
    #[error("only {inliers} inlier samples remain, need at least {required}")]
    TooFewInliers {
        /// Number of inliers.
        inliers: usize,
        /// Minimum number needed.
        required: usize,
    },
    /// An object description (size, centre) is invalid.
    #[error("invalid object {field} = {value}: {reason}")]
    InvalidObject {
        /// The offending field.
        field: &'static str,
        /// The value given.
        value: f64,
        /// Why it is invalid.
        reason: &'static str,
    },
    /// A pixel could not be undistorted.
    #[error("cannot undistort bounding box: {source}")]
    Undistort {
        /// What the distortion model reported.
        #[source]
        source: GeometryError,
    },
}
