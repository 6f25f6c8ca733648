//! # seagrasp-hal
//!
//! The hardware abstraction layer: the traits through which perception, control and missions
//! talk to an arm, its gripper, its camera and time. `seagrasp-sim` implements every trait here;
//! a driver for real hardware (SeaArm-2's RS485 servos, a USB camera) implements the same traits
//! and the rest of seagrasp runs on it unchanged. A vehicle ([`VehicleDriver`], thrusters and
//! navigation sensors) and a laser scanner ([`LaserScannerSource`]) join them for paper 2 §5.3.
//!
//! Time is part of the interface ([`Clock::sleep`]): on hardware it waits, in the simulator it
//! advances the physics. That is what lets the same mission code run faster than real time.

use seagrasp_geometry::{CameraModel, Pose};

/// Errors a hardware (or simulated) device can report.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum HalError {
    /// A command had the wrong number of joints.
    #[error("expected {expected} joint values, got {got}")]
    JointCount {
        /// Joints the device has.
        expected: usize,
        /// Values given.
        got: usize,
    },
    /// A command value was NaN or infinite.
    #[error("non-finite {what} command at index {index}: {value}")]
    NonFinite {
        /// What was commanded.
        what: &'static str,
        /// Index of the bad value.
        index: usize,
        /// The value.
        value: f64,
    },
    /// A parameter outside its allowed range.
    #[error("{what} = {value} is outside [{min}, {max}]")]
    OutOfRange {
        /// What was commanded.
        what: &'static str,
        /// The value.
        value: f64,
        /// Lower bound.
        min: f64,
        /// Upper bound.
        max: f64,
    },
    /// The device failed (communication, rendering, driver error).
    #[error("device error: {message}")]
    Device {
        /// Human-readable description.
        message: String,
    },
    /// The camera delivered no frame this time (a dropped or late frame); the next capture may
    /// succeed. A mission treats it as a frame not seen, not as a failure.
    #[error("no frame: {reason}")]
    NoFrame {
        /// What happened.
        reason: String,
    },
}

/// Joint positions and velocities at one instant, as the encoders report them.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct JointState {
    /// Time of the reading, seconds.
    pub t_s: f64,
    /// Joint positions, radians, in the arm model's joint order.
    pub position_rad: Vec<f64>,
    /// Joint velocities, rad/s, as reported by the servos.
    pub velocity_rad_s: Vec<f64>,
}

/// The gripper's state as its servo reports it.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct GripperState {
    /// Time of the reading, seconds.
    pub t_s: f64,
    /// Opening angle, radians (0 = closed).
    pub angle_rad: f64,
    /// Opening rate, rad/s (positive opens).
    pub velocity_rad_s: f64,
    /// The PWM duty currently applied, in [-1, 1] (positive closes).
    pub pwm_duty: f64,
}

/// One camera frame.
#[derive(Debug, Clone)]
pub struct Frame {
    /// Capture time (middle of exposure), seconds.
    pub t_s: f64,
    /// Frame counter since the camera started.
    pub sequence: u64,
    /// 8-bit sRGB image.
    pub image: image::RgbImage,
}

/// Time: reading it and waiting.
pub trait Clock {
    /// The current time, seconds since the device started.
    fn now_s(&self) -> f64;
    /// Waits `dt_s` seconds (hardware) or advances the simulation by `dt_s` (simulator).
    ///
    /// # Errors
    /// [`HalError::OutOfRange`] for a negative or non-finite duration.
    fn sleep(&mut self, dt_s: f64) -> Result<(), HalError>;
}

/// An arm whose joints take velocity commands (SeaArm-2's servos run internal PID velocity
/// loops, paper 1 §V.A.2).
pub trait ArmDriver {
    /// Number of joints.
    fn dof(&self) -> usize;
    /// Reads the encoders.
    ///
    /// # Errors
    /// [`HalError::Device`] when the device does not answer.
    fn read_joints(&mut self) -> Result<JointState, HalError>;
    /// Commands joint velocities, rad/s; the device clamps to its limits.
    ///
    /// # Errors
    /// [`HalError::JointCount`] or [`HalError::NonFinite`] for a malformed command.
    fn command_velocities(&mut self, qdot_rad_s: &[f64]) -> Result<(), HalError>;
}

/// A gripper driven directly by PWM duty, which limits its force (paper 1 §V.A.2).
pub trait GripperDriver {
    /// Sets the PWM duty in [-1, 1]: positive closes, negative opens, its magnitude caps the
    /// gripping force at that fraction of the stall force.
    ///
    /// # Errors
    /// [`HalError::OutOfRange`] for a duty outside [-1, 1] or non-finite.
    fn set_pwm(&mut self, duty: f64) -> Result<(), HalError>;
    /// Reads the gripper's state.
    ///
    /// # Errors
    /// [`HalError::Device`] when the device does not answer.
    fn read_gripper(&mut self) -> Result<GripperState, HalError>;
}

/// A camera delivering frames.
pub trait CameraSource {
    /// The camera's calibration (intrinsics and distortion, optical frame).
    fn camera_model(&self) -> &CameraModel;
    /// The camera body's pose (x along the optical axis, y along image columns, z along rows)
    /// in the arm frame it is attached to (SeaArm-2: DH frame 8), from the camera-to-arm
    /// calibration.
    fn mount(&self) -> Pose;
    /// Captures one frame now.
    ///
    /// # Errors
    /// [`HalError::Device`] when no frame can be had.
    fn capture(&mut self) -> Result<Frame, HalError>;
}

/// A Doppler velocity log reading: the vehicle's velocity over the ground, in the vehicle's body
/// frame (x forward, y starboard, z down; Fossen's body frame), m/s.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DvlReading {
    /// Time of the reading, seconds.
    pub t_s: f64,
    /// Body-frame velocity over the ground `[u, v, w]`, m/s.
    pub velocity_body_m_s: [f64; 3],
}

/// An attitude and heading reference system reading (roll, pitch, yaw of the body frame in the
/// north-east-down frame, Fossen's zyx convention, and the gyros' body rates).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AhrsReading {
    /// Time of the reading, seconds.
    pub t_s: f64,
    /// `[roll φ, pitch θ, yaw ψ]`, radians.
    pub rpy_rad: [f64; 3],
    /// Body angular rates `[p, q, r]`, rad/s.
    pub angular_rate_rad_s: [f64; 3],
}

/// A pressure-sensor depth reading.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DepthReading {
    /// Time of the reading, seconds.
    pub t_s: f64,
    /// Depth of the sensor below the surface (the NED z of the vehicle origin), metres.
    pub depth_m: f64,
}

/// An absolute position fix (paper 2 §5.3: visual markers on the tank floor; at sea a USBL):
/// the vehicle origin's north and east and its yaw in the tank's north-east-down frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PositionFix {
    /// Time of the reading, seconds.
    pub t_s: f64,
    /// `[north, east]` of the vehicle origin, metres.
    pub north_east_m: [f64; 2],
    /// Yaw ψ, radians, when the fix gives one (a marker does, a USBL does not).
    pub yaw_rad: Option<f64>,
    /// One-σ accuracy the source claims for the position, metres.
    pub sigma_m: f64,
}

/// Everything the navigation sensors delivered since the previous read, oldest first.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct NavigationReadings {
    /// DVL readings.
    pub dvl: Vec<DvlReading>,
    /// AHRS readings.
    pub ahrs: Vec<AhrsReading>,
    /// Depth readings.
    pub depth: Vec<DepthReading>,
    /// Absolute fixes.
    pub fixes: Vec<PositionFix>,
}

/// A vehicle driven by its thrusters (Girona 500: five thrusters, paper 2 §3.3.1), with its
/// navigation sensors.
pub trait VehicleDriver {
    /// Number of thrusters.
    fn thruster_count(&self) -> usize;
    /// Commands every thruster's force, newtons, in the vehicle file's thruster order; the
    /// device saturates to its limits.
    ///
    /// # Errors
    /// [`HalError::JointCount`] or [`HalError::NonFinite`] for a malformed command.
    fn command_thrusts(&mut self, thrust_n: &[f64]) -> Result<(), HalError>;
    /// Takes the navigation sensors' readings since the previous call.
    ///
    /// # Errors
    /// [`HalError::Device`] when the sensors do not answer.
    fn read_navigation(&mut self) -> Result<NavigationReadings, HalError>;
}

/// One camera frame of a laser-stripe scanner (paper 2 §3.1): the stripe image and the mirror
/// step it was exposed at.
#[derive(Debug, Clone)]
pub struct StripeFrame {
    /// Capture time (middle of exposure), seconds.
    pub t_s: f64,
    /// Frame counter since the scanner started.
    pub sequence: u64,
    /// Galvanometer step of the mirror during the exposure.
    pub step: i32,
    /// 8-bit stripe image (the scanner camera's narrow-band frame).
    pub image: image::GrayImage,
}

/// A laser scanner sweeping its mirror and delivering stripe frames.
pub trait LaserScannerSource {
    /// The scanner's pose (its camera's optical frame `{C}`) in the frame of the body it is
    /// mounted on (the vehicle body frame on Girona 500), from the scanner-to-vehicle calibration.
    fn mount(&self) -> Pose;
    /// Takes the frames exposed since the previous call, oldest first.
    ///
    /// # Errors
    /// [`HalError::Device`] when the scanner fails.
    fn take_frames(&mut self) -> Result<Vec<StripeFrame>, HalError>;
}

/// Checks a [`Clock::sleep`] duration: finite and ≥ 0; shared by clocks.
///
/// # Errors
/// [`HalError::OutOfRange`] naming the duration.
pub fn check_duration(dt_s: f64) -> Result<(), HalError> {
    if dt_s.is_finite() && dt_s >= 0.0 {
        Ok(())
    } else {
        Err(HalError::OutOfRange {
            what: "sleep duration (s)",
            value: dt_s,
            min: 0.0,
            max: f64::INFINITY,
        })
    }
}

/// Checks a [`GripperDriver::set_pwm`] duty: finite and in [-1, 1]; shared by grippers.
///
/// # Errors
/// [`HalError::OutOfRange`] naming the duty.
pub fn check_duty(what: &'static str, duty: f64) -> Result<(), HalError> {
    if duty.is_finite() && (-1.0..=1.0).contains(&duty) {
        Ok(())
    } else {
        Err(HalError::OutOfRange {
            what,
            value: duty,
            min: -1.0,
            max: 1.0,
        })
    }
}

/// Checks a command vector's length and finiteness; shared by drivers.
///
/// # Errors
/// [`HalError::JointCount`] or [`HalError::NonFinite`].
pub fn check_command(what: &'static str, values: &[f64], expected: usize) -> Result<(), HalError> {
    if values.len() != expected {
        return Err(HalError::JointCount {
            expected,
            got: values.len(),
        });
    }
    if let Some((index, &value)) = values.iter().enumerate().find(|(_, v)| !v.is_finite()) {
        return Err(HalError::NonFinite { what, index, value });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn check_command_reports_count_and_nan() {
        assert_eq!(
            check_command("velocity", &[1.0, 2.0], 3),
            Err(HalError::JointCount {
                expected: 3,
                got: 2
            })
        );
        assert!(matches!(
            check_command("velocity", &[1.0, f64::NAN, 0.0], 3),
            Err(HalError::NonFinite { index: 1, .. })
        ));
        assert!(check_command("velocity", &[1.0, 2.0, 3.0], 3).is_ok());
    }

    #[test]
    fn duration_and_duty_checks_name_the_value() {
        assert!(check_duration(0.0).is_ok() && check_duration(0.05).is_ok());
        for bad in [-1e-9, f64::NAN, f64::INFINITY] {
            assert!(matches!(
                check_duration(bad),
                Err(HalError::OutOfRange { min, .. }) if min == 0.0
            ));
        }
        assert!(check_duty("duty", -1.0).is_ok() && check_duty("duty", 1.0).is_ok());
        for bad in [1.0 + 1e-12, -1.5, f64::NAN] {
            assert!(matches!(
                check_duty("duty", bad),
                Err(HalError::OutOfRange { what: "duty", .. })
            ));
        }
    }
}
