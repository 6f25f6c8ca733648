//! Camera-frame velocity control for the Distance mode: approach along the optical axis while
//! turning the camera to keep the object centred (paper 1 §IV-D's "higher-level control
//! procedure"), resolved into joint velocities with the damped least-squares pseudo-inverse of
//! Eq. (19).
//!
//! The task is expressed in DH frame 8 (x along the optical axis, y along image columns, z along
//! image rows): forward speed `v_x`, tilt rate `ω_y`, pan rate `ω_z`, and — with a small weight —
//! zero lateral speeds `v_y = v_z = 0`, so the camera moves along its axis rather than sideways.
//! Five rows for a 4-DoF arm: the DLS solution is the weighted least-squares compromise.

use nalgebra::{DMatrix, DVector};
use seagrasp_arm::{dls_pseudo_inverse, ArmData, ArmError, ArmModel};
use seagrasp_geometry::Pose;

/// A camera-frame velocity command.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CameraTwist {
    /// Speed along the optical axis, m/s (positive: forward).
    pub forward_m_s: f64,
    /// Rotation rate about frame 8's y axis, rad/s (positive turns the view up).
    pub tilt_rad_s: f64,
    /// Rotation rate about frame 8's z axis, rad/s (positive turns the view right).
    pub pan_rad_s: f64,
    /// Speeds across the optical axis `(v_y, v_z)` along frame 8's y and z, m/s: zero for the
    /// paper's approach along the axis; non-zero to move the camera in any other direction
    /// (rising straight up, say), given in the camera frame.
    pub lateral_m_s: [f64; 2],
}

impl CameraTwist {
    /// The twist moving the camera with velocity `v_base_m_s` (in the frame `base_from_camera`
    /// is expressed in: the arm's base frame) while turning at `tilt` and `pan`.
    pub fn moving(
        base_from_camera: &Pose,
        v_base_m_s: nalgebra::Vector3<f64>,
        tilt_rad_s: f64,
        pan_rad_s: f64,
    ) -> Self {
        let v = base_from_camera
            .rotation
            .inverse_transform_vector(&v_base_m_s);
        Self {
            forward_m_s: v.x,
            tilt_rad_s,
            pan_rad_s,
            lateral_m_s: [v.y, v.z],
        }
    }
}

/// Weights of the camera task's rows in the damped least-squares solve.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TwistWeights {
    /// Weight of the lateral-speed rows (`v_y`, `v_z` as the twist asks: zero for the approach).
    pub lateral: f64,
    /// Weight of the pan and tilt rows. A 4-DoF arm cannot move its camera along the optical
    /// axis and hold its pitch at once in every configuration (folded against the shoulder,
    /// the pitch-preserving motion is across the axis): a weight below 1 lets the view tilt
    /// while it travels, to be re-centred at the next stop.
    pub turn: f64,
}

/// Pan and tilt rates that centre a pixel: `ω_z = k·atan((u − cx)/fx)`, `ω_y = −k·atan((v − cy)/fy)`
/// (rotating about z8 turns the optical axis towards +y8 = image right; about y8 towards −z8 =
/// image up).
pub fn centring_rates(
    u_px: f64,
    v_px: f64,
    fx: f64,
    fy: f64,
    cx: f64,
    cy: f64,
    gain_per_s: f64,
) -> (f64, f64) {
    let pan = gain_per_s * ((u_px - cx) / fx).atan();
    let tilt = -gain_per_s * ((v_px - cy) / fy).atan();
    (tilt, pan)
}

/// Joint velocities realising `twist` of the camera (frame `camera_frame` composed with the
/// camera's `mount`, [`seagrasp_hal::CameraSource::mount`]), via Eq. (19) with
/// damping `lambda`; `weights` weight the `v_y = v_z = 0` rows and the pan/tilt rows. `data` must hold forward
/// kinematics at the current joints. The result is scaled uniformly to the joint speed limits.
///
/// # Errors
/// [`ArmError`] from the Jacobian or the pseudo-inverse.
#[allow(clippy::too_many_arguments)]
pub fn camera_twist_to_joint_velocities(
    model: &ArmModel,
    data: &mut ArmData,
    camera_frame: usize,
    mount: &Pose,
    twist: &CameraTwist,
    weights: TwistWeights,
    lambda: f64,
) -> Result<Vec<f64>, ArmError> {
    data.update_jacobian(model, camera_frame)?;
    // The task frame is the camera body: frame 8 composed with its mount. Its origin's velocity
    // differs from frame 8's by ω × r; with a mount offset of a few centimetres and slow turns
    // that term is neglected (the approach is re-measured at every step anyway).
    let r = (data.frame(camera_frame)?.rotation * mount.rotation).to_rotation_matrix();
    let rt = r.matrix().transpose();
    let j = data.jacobian();
    let n = model.dof();
    // Rows of the camera-frame Jacobian: v = Rᵀ J_v, ω = Rᵀ J_ω.
    let jv = rt * j.fixed_rows::<3>(0);
    let jw = rt * j.fixed_rows::<3>(3);
    let mut a = DMatrix::zeros(5, n);
    for c in 0..n {
        a[(0, c)] = jv[(0, c)];
        a[(1, c)] = weights.turn * jw[(1, c)];
        a[(2, c)] = weights.turn * jw[(2, c)];
        a[(3, c)] = weights.lateral * jv[(1, c)];
        a[(4, c)] = weights.lateral * jv[(2, c)];
    }
    let b = DVector::from_vec(vec![
        twist.forward_m_s,
        weights.turn * twist.tilt_rad_s,
        weights.turn * twist.pan_rad_s,
        weights.lateral * twist.lateral_m_s[0],
        weights.lateral * twist.lateral_m_s[1],
    ]);
    let pinv = dls_pseudo_inverse(&a, lambda)?;
    let mut qdot: Vec<f64> = (pinv * b).iter().copied().collect();
    let mut scale: f64 = 1.0;
    for (v, jspec) in qdot.iter().zip(&model.joints) {
        if v.abs() > jspec.max_velocity_rad_s {
            scale = scale.min(jspec.max_velocity_rad_s / v.abs());
        }
    }
    for v in &mut qdot {
        *v *= scale;
    }
    Ok(qdot)
}

#[cfg(test)]
mod tests {
    use super::*;
    use seagrasp_arm::forward_kinematics;

    #[test]
    fn centring_rates_signs_by_hand() {
        // A pixel right of centre pans right; below centre tilts down (negative tilt).
        let (tilt, pan) = centring_rates(420.0, 340.0, 500.0, 500.0, 320.0, 240.0, 1.0);
        assert!((pan - 0.2f64.atan()).abs() < 1e-12);
        assert!((tilt + 0.2f64.atan()).abs() < 1e-12);
    }

    #[test]
    fn moving_expresses_a_base_velocity_in_the_camera_frame() {
        // A camera looking straight down (x8 = −z_base, y8 = +y_base, z8 = x8 × y8 = +x_base):
        // rising (+z_base) is backwards along the optical axis.
        let r = nalgebra::Rotation3::from_matrix_unchecked(nalgebra::Matrix3::from_columns(&[
            -nalgebra::Vector3::z(),
            nalgebra::Vector3::y(),
            nalgebra::Vector3::x(),
        ]));
        let pose = Pose::from_parts(
            nalgebra::Translation3::new(0.3, 0.0, 0.2),
            nalgebra::UnitQuaternion::from_rotation_matrix(&r),
        );
        let t = CameraTwist::moving(&pose, nalgebra::Vector3::new(0.0, 0.0, 0.02), 0.1, 0.0);
        assert!((t.forward_m_s + 0.02).abs() < 1e-12);
        assert!(t.lateral_m_s[0].abs() < 1e-12 && t.lateral_m_s[1].abs() < 1e-12);
        // Moving along +x_base is along +z8 (down the image).
        let t = CameraTwist::moving(&pose, nalgebra::Vector3::new(0.01, 0.0, 0.0), 0.0, 0.0);
        assert!(t.forward_m_s.abs() < 1e-12 && (t.lateral_m_s[1] - 0.01).abs() < 1e-12);
    }

    /// Integrates the command on the kinematic model and checks the camera does what was asked.
    #[test]
    fn camera_twist_moves_the_camera_forward_and_turns_it() {
        let model = ArmModel::seaarm2();
        let mut data = ArmData::new(&model);
        let cam = model.frame_index("camera").unwrap();
        let mut q = vec![0.0, 1.35, -1.85, 0.0];
        forward_kinematics(&model, &mut data, &q, 0.0).unwrap();
        let start = *data.frame(cam).unwrap();
        let twist = CameraTwist {
            forward_m_s: 0.02,
            tilt_rad_s: 0.0,
            pan_rad_s: 0.1,
            lateral_m_s: [0.0, 0.0],
        };
        let dt = 0.01;
        for _ in 0..100 {
            forward_kinematics(&model, &mut data, &q, 0.0).unwrap();
            let qd = camera_twist_to_joint_velocities(
                &model,
                &mut data,
                cam,
                &Pose::identity(),
                &twist,
                TwistWeights {
                    lateral: 0.3,
                    turn: 1.0,
                },
                1e-4,
            )
            .unwrap();
            for (qi, v) in q.iter_mut().zip(&qd) {
                *qi += v * dt;
            }
        }
        forward_kinematics(&model, &mut data, &q, 0.0).unwrap();
        let end = *data.frame(cam).unwrap();
        let axis0 = start.rotation * nalgebra::Vector3::x();
        let moved = end.translation.vector - start.translation.vector;
        // 1 s at 2 cm/s forward.
        assert!((moved.dot(&axis0) - 0.02).abs() < 0.003, "moved {moved}");
        // 1 s at 0.1 rad/s pan: the optical axis turned by ≈ 0.1 rad towards the old +y8.
        let axis1 = end.rotation * nalgebra::Vector3::x();
        let y0 = start.rotation * nalgebra::Vector3::y();
        let turned = axis1.dot(&y0).asin();
        assert!((turned - 0.1).abs() < 0.01, "turned {turned}");
    }
}
