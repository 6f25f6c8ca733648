//! Frame conventions.
//!
//! seagrasp uses two camera-frame conventions and converts between them only here:
//!
//! * **Frame 8 of the SeaArm-2 DH table** (paper 1, Table II, and the `estimate` CSV format):
//!   x along the optical axis, y along increasing image column u, z along increasing image row v.
//! * **The optical frame** (OpenCV's and ROS's `*_optical_frame`): z along the optical axis, x
//!   along u, y along v. Camera models in [`crate::camera`] work in this frame.

use crate::Pose;
use nalgebra::{Matrix3, Rotation3, UnitQuaternion};

/// Rotation `frame8_from_optical`: the optical axes expressed in a frame-8-style (x-forward) frame.
/// Columns are the optical x (= frame-8 y), y (= frame-8 z) and z (= frame-8 x) axes.
pub fn xforward_from_optical() -> UnitQuaternion<f64> {
    let m = Matrix3::new(0.0, 0.0, 1.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0);
    UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(m))
}

/// The pose `xforward_from_optical` as an isometry with no translation.
pub fn xforward_from_optical_pose() -> Pose {
    Pose::from_parts(nalgebra::Translation3::identity(), xforward_from_optical())
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector3;

    #[test]
    fn optical_axes_map_to_frame8_axes() {
        let r = xforward_from_optical();
        assert!((r * Vector3::z() - Vector3::x()).norm() < 1e-15);
        assert!((r * Vector3::x() - Vector3::y()).norm() < 1e-15);
        assert!((r * Vector3::y() - Vector3::z()).norm() < 1e-15);
    }
}
