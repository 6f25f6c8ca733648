//! The vehicle's own pose from its navigation sensors: the HAL's readings (DVL, AHRS, depth,
//! floor-marker fixes) in time order into `seagrasp_nav`'s filter. The mission never sees the
//! simulator's truth.
//!
//! Two filters, as ROS's REP 105 has a `map` and an `odom` frame: the **tank** filter takes
//! every reading (its pose is right on average but jumps by the fixes' noise), the **odometry**
//! filter takes the first fix only, to start, and then dead-reckons on the DVL, the AHRS and the
//! depth: smooth, drifting slowly. The mission works in the odometry frame (scans, the
//! amphora's pose, the claw), where a fix's jump cannot move the claw relative to what the
//! scanner saw; the operator's search area is carried into it by `world_from_odom`.

use crate::MissionError;
use nalgebra::{UnitQuaternion, Vector3, Vector6};
use seagrasp_geometry::Pose;
use seagrasp_hal::NavigationReadings;
use seagrasp_nav::{
    AhrsMeasurement, DepthMeasurement, DvlMeasurement, FixMeasurement, NavConfig, Navigator,
};

/// The vehicle's navigated state at one instant.
#[derive(Debug, Clone, PartialEq)]
pub struct NavState {
    t_s: f64,
    position: Vector3<f64>,
    rpy: [f64; 3],
    velocity: Vector6<f64>,
}

impl NavState {
    /// Time, seconds.
    pub fn t_s(&self) -> f64 {
        self.t_s
    }
    /// Position in `{N}`, metres.
    pub fn position_ned(&self) -> Vector3<f64> {
        self.position
    }
    /// Roll, pitch, yaw, radians.
    pub fn rpy(&self) -> [f64; 3] {
        self.rpy
    }
    /// Yaw, radians.
    pub fn yaw(&self) -> f64 {
        self.rpy[2]
    }
    /// Body velocity `[u, v, w, p, q, r]`.
    pub fn velocity_body(&self) -> Vector6<f64> {
        self.velocity
    }
    /// Speed over the ground, m/s.
    pub fn speed(&self) -> f64 {
        self.velocity.fixed_rows::<3>(0).norm()
    }
    /// `{N}_from_{B}` at time `t_s` near the estimate's: the pose moved along the body
    /// velocity and turned at the yaw rate for `t_s − t` (constant velocity).
    pub fn pose_at(&self, t_s: f64) -> Pose {
        let dt = t_s - self.t_s;
        if !dt.is_finite() || dt.abs() > 1.0 {
            return self.pose();
        }
        let p = self.pose();
        let v_world = p.rotation * self.velocity.fixed_rows::<3>(0).into_owned();
        let yaw = self.rpy[2] + self.velocity[5] * dt;
        Pose::from_parts(
            (self.position + v_world * dt).into(),
            UnitQuaternion::from_euler_angles(self.rpy[0], self.rpy[1], yaw),
        )
    }

    /// `{N}_from_{B}`.
    pub fn pose(&self) -> Pose {
        Pose::from_parts(
            self.position.into(),
            UnitQuaternion::from_euler_angles(self.rpy[0], self.rpy[1], self.rpy[2]),
        )
    }
}

/// The HAL's readings as `seagrasp-nav`'s measurements, field for field (the navigation crate
/// sits below the HAL and has its own types).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Measurements {
    /// DVL velocities.
    pub dvl: Vec<DvlMeasurement>,
    /// AHRS attitudes and rates.
    pub ahrs: Vec<AhrsMeasurement>,
    /// Depths.
    pub depth: Vec<DepthMeasurement>,
    /// Absolute fixes.
    pub fixes: Vec<FixMeasurement>,
}

/// Converts one batch of HAL readings ([`Measurements`]).
pub fn measurements(r: &NavigationReadings) -> Measurements {
    Measurements {
        dvl: r
            .dvl
            .iter()
            .map(|m| DvlMeasurement {
                t_s: m.t_s,
                velocity_body_m_s: m.velocity_body_m_s,
            })
            .collect(),
        ahrs: r
            .ahrs
            .iter()
            .map(|m| AhrsMeasurement {
                t_s: m.t_s,
                rpy_rad: m.rpy_rad,
                angular_rate_rad_s: m.angular_rate_rad_s,
            })
            .collect(),
        depth: r
            .depth
            .iter()
            .map(|m| DepthMeasurement {
                t_s: m.t_s,
                depth_m: m.depth_m,
            })
            .collect(),
        fixes: r
            .fixes
            .iter()
            .map(|m| FixMeasurement {
                t_s: m.t_s,
                north_east_m: m.north_east_m,
                yaw_rad: m.yaw_rad,
                sigma_m: m.sigma_m,
            })
            .collect(),
    }
}

/// The filter and the readings' conversion.
#[derive(Debug, Clone)]
pub struct NavigationAdapter {
    nav: Navigator,
    odom: Navigator,
}

impl NavigationAdapter {
    /// A filter with `config`.
    ///
    /// # Errors
    /// [`MissionError::Config`] for a bad filter configuration.
    pub fn new(config: NavConfig) -> Result<Self, MissionError> {
        let err = |e| MissionError::Navigation {
            source: seagrasp_geometry::Cause::new(e),
        };
        let nav = Navigator::new(config.clone()).map_err(err)?;
        let odom = Navigator::new(config).map_err(err)?;
        Ok(Self { nav, odom })
    }

    /// Feeds the readings in time order (bad readings are refused by the filter and skipped).
    ///
    /// # Errors
    /// [`MissionError::Navigation`] when the filter fails numerically.
    pub fn process(&mut self, r: &NavigationReadings) -> Result<(), MissionError> {
        let Measurements {
            dvl,
            ahrs,
            depth,
            fixes,
        } = measurements(r);
        let err = |e| MissionError::Navigation {
            source: seagrasp_geometry::Cause::new(e),
        };
        self.nav.process(&dvl, &ahrs, &depth, &fixes).map_err(err)?;
        let odom_fixes: &[FixMeasurement] = if self.odom.is_initialised() {
            &[]
        } else {
            &fixes[..fixes.len().min(1)]
        };
        self.odom
            .process(&dvl, &ahrs, &depth, odom_fixes)
            .map_err(err)?;
        Ok(())
    }

    /// The vehicle in the odometry frame (see the module docs), once initialised.
    pub fn odometry(&self) -> Option<NavState> {
        state(&self.odom)
    }

    /// `tank_from_odom`: the tank filter's pose composed with the odometry's inverse.
    pub fn world_from_odom(&self) -> Option<Pose> {
        Some(self.estimate()?.pose() * self.odometry()?.pose().inverse())
    }

    /// The tank filter's estimate, once initialised.
    pub fn estimate(&self) -> Option<NavState> {
        state(&self.nav)
    }
}

fn state(nav: &Navigator) -> Option<NavState> {
    {
        let e = nav.estimate().ok()?;
        Some(NavState {
            t_s: e.t_s,
            position: Vector3::from(e.position_ned_m),
            rpy: e.rpy_rad,
            velocity: Vector6::new(
                e.velocity_body_m_s[0],
                e.velocity_body_m_s[1],
                e.velocity_body_m_s[2],
                e.angular_rate_rad_s[0],
                e.angular_rate_rad_s[1],
                e.angular_rate_rad_s[2],
            ),
        })
    }
}
