//! Input types: bounding boxes, samples, and the undistortion helper.

use crate::RangingError;
use seagrasp_geometry::{CameraModel, Point2, Pose};
use serde::{Deserialize, Serialize};

/// The box type of every seagrasp crate (centre and size, pixels). Here it is a detected box
/// in an **undistorted** pinhole image: `w_px` along image columns u (the camera's frame-8 y
/// axis), `h_px` along rows v (frame-8 z). Boxes from a detector running on the raw, distorted
/// image go through [`undistort_box`] first.
pub use seagrasp_geometry::BoxPx;

/// The estimators' check of a box.
pub trait BoxCheck {
    /// Checks that the centre is finite and the size finite and strictly positive.
    ///
    /// # Errors
    /// [`RangingError::InvalidBox`] naming the first bad field.
    fn validate(&self) -> Result<(), RangingError>;
}

impl BoxCheck for BoxPx {
    fn validate(&self) -> Result<(), RangingError> {
        check_box(self).map_err(|(field, value, reason)| RangingError::InvalidBox {
            field,
            value,
            reason,
        })
    }
}

type FieldProblem = (&'static str, f64, &'static str);

fn check_box(b: &BoxPx) -> Result<(), FieldProblem> {
    for (field, value) in [("u_px", b.u_px), ("v_px", b.v_px)] {
        if !value.is_finite() {
            return Err((field, value, "box centre must be finite"));
        }
    }
    for (field, value) in [("w_px", b.w_px), ("h_px", b.h_px)] {
        if !(value.is_finite() && value > 0.0) {
            return Err((field, value, "box size must be finite and positive"));
        }
    }
    Ok(())
}

/// One observation: where the camera was (from the arm's kinematics) and what box the detector
/// reported there.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Sample {
    /// Time of the image, seconds. Samples are processed in non-decreasing time order.
    pub t_s: f64,
    /// Camera pose in the arm's base frame, in the axes of paper 1's Table II frame 8: x along
    /// the optical axis, y along increasing image column u, z along increasing image row v.
    pub base_from_camera: Pose,
    /// The object's bounding box in the undistorted image.
    pub box_px: BoxPx,
}

impl Sample {
    /// A sample from its parts.
    pub fn new(t_s: f64, base_from_camera: Pose, box_px: BoxPx) -> Self {
        Self {
            t_s,
            base_from_camera,
            box_px,
        }
    }

    /// Checks the box, the time and the pose of sample `index`.
    ///
    /// # Errors
    /// [`RangingError::InvalidSample`] naming the first bad field.
    pub fn validate(&self, index: usize) -> Result<(), RangingError> {
        let bad = |field, value, reason| RangingError::InvalidSample {
            index,
            field,
            value,
            reason,
        };
        if let Err((field, value, reason)) = check_box(&self.box_px) {
            let field = match field {
                "u_px" => "box_px.u_px",
                "v_px" => "box_px.v_px",
                "w_px" => "box_px.w_px",
                _ => "box_px.h_px",
            };
            return Err(bad(field, value, reason));
        }
        if !self.t_s.is_finite() {
            return Err(bad("t_s", self.t_s, "time must be finite"));
        }
        check_pose(&self.base_from_camera)
            .map_err(|(field, value, reason)| bad(field, value, reason))
    }
}

/// Checks that a pose is finite and its quaternion unit-length.
pub(crate) fn check_pose(pose: &Pose) -> Result<(), FieldProblem> {
    if let Some(v) = pose.translation.vector.iter().find(|v| !v.is_finite()) {
        return Err((
            "base_from_camera.translation",
            *v,
            "translation must be finite",
        ));
    }
    let q = pose.rotation.coords;
    if let Some(v) = q.iter().find(|v| !v.is_finite()) {
        return Err(("base_from_camera.rotation", *v, "rotation must be finite"));
    }
    let norm = q.norm();
    if (norm - 1.0).abs() > 1e-6 {
        return Err((
            "base_from_camera.rotation",
            norm,
            "rotation quaternion must have unit norm",
        ));
    }
    Ok(())
}

/// Validates a whole sequence: every sample, and non-decreasing times.
pub(crate) fn validate_samples(samples: &[Sample]) -> Result<(), RangingError> {
    let mut previous: Option<f64> = None;
    for (index, s) in samples.iter().enumerate() {
        validate_next(s, index, previous)?;
        previous = Some(s.t_s);
    }
    Ok(())
}

/// Validates sample `index` given the time of the one before it.
pub(crate) fn validate_next(
    sample: &Sample,
    index: usize,
    previous_t_s: Option<f64>,
) -> Result<(), RangingError> {
    sample.validate(index)?;
    if let Some(previous_t_s) = previous_t_s {
        if sample.t_s < previous_t_s {
            return Err(RangingError::TimeNotIncreasing {
                index,
                t_s: sample.t_s,
                previous_t_s,
            });
        }
    }
    Ok(())
}

/// Undistorts a bounding box measured in a distorted (raw) image, so that it can be fed to the
/// estimators, which assume an ideal pinhole.
///
/// The box's centre and its four edge midpoints `(u ± w/2, v)`, `(u, v ± h/2)` are undistorted
/// with the camera's Brown–Conrady model (Newton inversion, see
/// [`seagrasp_geometry::BrownConrady::undistort`]); the result has the undistorted centre, the
/// width `u(right) − u(left)` and the height `v(bottom) − v(top)` of the undistorted edge
/// midpoints. With zero distortion the box is returned unchanged.
///
/// # Errors
/// [`RangingError::InvalidCamera`], [`RangingError::InvalidBox`] for a bad input or a box that
/// collapses, [`RangingError::Undistort`] where the distortion model cannot be inverted.
pub fn undistort_box(camera: &CameraModel, raw: &BoxPx) -> Result<BoxPx, RangingError> {
    camera
        .validate()
        .map_err(|source| RangingError::InvalidCamera { source })?;
    raw.validate()?;
    if camera.distortion.is_zero() {
        return Ok(*raw);
    }
    let undistort = |u: f64, v: f64| -> Result<Point2, RangingError> {
        let (xd, yd) = camera.pixel_to_normalized(&Point2::new(u, v));
        let (x, y) = camera
            .distortion
            .undistort(xd, yd)
            .map_err(|source| RangingError::Undistort { source })?;
        Ok(camera.normalized_to_pixel(x, y))
    };
    let (hw, hh) = (0.5 * raw.w_px, 0.5 * raw.h_px);
    let centre = undistort(raw.u_px, raw.v_px)?;
    let left = undistort(raw.u_px - hw, raw.v_px)?;
    let right = undistort(raw.u_px + hw, raw.v_px)?;
    let top = undistort(raw.u_px, raw.v_px - hh)?;
    let bottom = undistort(raw.u_px, raw.v_px + hh)?;
    let out = BoxPx::new(centre.x, centre.y, right.x - left.x, bottom.y - top.y);
    out.validate()?;
    Ok(out)
}
