//! The underwater vehicle-manipulator system of paper 2 §3.3 and §5.3 in a water tank: the
//! Girona 500 AUV ([`crate::vehicle`], Fossen's model) carrying the ECA ARM 5E (servos and
//! encoders of [`crate::arm`], the claw of [`crate::gripper`]) and the laser scanner fixed in
//! its payload area ([`crate::laser_scan`]), with its navigation sensors
//! ([`crate::nav_sensors`]), on a simulated clock behind the `seagrasp-hal` traits:
//! [`Clock`], [`ArmDriver`], [`GripperDriver`], [`VehicleDriver`], [`LaserScannerSource`].
//!
//! Frames: the world is the tank's north-east-down frame `{N}` (origin on the water surface
//! above the tank's centre, z down, Fossen's convention), the vehicle's body frame `{B}` is x
//! forward, y starboard, z down. The scene ([`Scene`]) is rendered and ray cast in its own
//! z-up frame (floor at z = 0, surface at z = depth); [`UvmsWorld::scene_from_ned`] maps one to
//! the other.
//!
//! What the physics does each step ([`UvmsConfig::physics_dt_s`]): the arm's servos follow their
//! commands; the wrench the arm exerts on the vehicle (its weight and buoyancy where its links
//! are now, and the reaction of its joint accelerations, by recursive Newton–Euler in
//! `seagrasp-arm`), plus the weight of a held object at the claw, acts on the vehicle with the
//! thrusts; the vehicle integrates Fossen's model. Contacts are judged every step on the true
//! geometry (see [`Contact`]); the claw's grasp rule is [`ClawRule`]. The scanner exposes one
//! stripe frame per [`ScannerRig::frame_period_s`] at the next mirror step of its sweep, from
//! where the vehicle is at that instant, with the arm's links in view as capsules.

use crate::arm::{ServoConfig, SimArm};
use crate::gripper::SimGripper;
use crate::laser_scan::{ScanSimulator, StripeConfig};
use crate::nav_sensors::{NavSensorConfig, NavSensorSim, TruthState};
use crate::raycast::Capsule;
use crate::referee::segment_point_distance;
use crate::scene::{Material, Scene};
use crate::vehicle::{SimVehicle, SimVehicleConfig};
use crate::SimError;
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3, Vector6};
use seagrasp_arm::dynamics::{arm_reaction, Environment};
use seagrasp_arm::floating::UvmsModel;
use seagrasp_arm::{forward_kinematics, ArmData, ArmInertia, ArmModel};
use seagrasp_geometry::Pose;
use seagrasp_hal::{
    check_command, ArmDriver, Clock, GripperDriver, GripperState, HalError, JointState,
    LaserScannerSource, NavigationReadings, StripeFrame, VehicleDriver,
};
use seagrasp_scanner::{Scanner, ScannerModel};
use seagrasp_vehicle::{VehicleModel, VehicleState};
use std::sync::Arc;

/// Standard gravity, m/s².
pub const G: f64 = 9.80665;

/// The laser scanner as mounted on the vehicle.
#[derive(Debug, Clone)]
pub struct ScannerRig {
    /// The scanner (optics, camera, mirror).
    pub model: ScannerModel,
    /// Its camera's optical frame `{C}` in the vehicle body frame.
    pub vehicle_from_camera: Pose,
    /// The mirror steps of one sweep, in order; the sweep runs back and forth over them.
    pub steps: Vec<i32>,
    /// Time between frames, seconds.
    pub frame_period_s: f64,
    /// Image formation.
    pub stripe: StripeConfig,
}

/// A box-shaped hull fixed to the vehicle body (for contacts).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HullBox {
    /// Centre in the body frame, metres.
    pub centre_m: Vector3<f64>,
    /// Half extents along body x, y, z, metres.
    pub half_extents_m: Vector3<f64>,
}

/// The claw's grasp rule: when the claw closes, the object is held if the point between the
/// jaws ([`UvmsWorld::world_from_claw`]'s origin) lies within `max_axis_offset_m` of the
/// object's grasp axis (a segment in the object frame, e.g. the amphora's neck), within the
/// segment, the claw's approach axis (z) is within `max_tilt_rad` of perpendicular to the grasp
/// axis, and the jaws close across it: the claw's y axis (the closing direction) is within
/// `max_tilt_rad` of perpendicular too, and the jaws were open wide enough to pass around it
/// (`opening ≥ contact angle`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ClawRule {
    /// Largest distance of the claw point from the grasp axis, metres.
    pub max_axis_offset_m: f64,
    /// Largest deviation from perpendicular of the claw's z and y axes to the grasp axis,
    /// radians.
    pub max_tilt_rad: f64,
    /// Opening at which the jaws touch the object (they stop there), radians.
    pub contact_angle_rad: f64,
}

impl Default for ClawRule {
    fn default() -> Self {
        Self {
            max_axis_offset_m: 0.025,
            max_tilt_rad: 25f64.to_radians(),
            contact_angle_rad: 0.35,
        }
    }
}

/// An object's shape for contacts: spheres in the object frame (centre, radius), whose union
/// approximates it from inside, and the object's grasp axis (segment) for the [`ClawRule`].
#[derive(Debug, Clone, PartialEq)]
pub struct ContactShape {
    /// Spheres (centre in the object frame, radius), metres.
    pub spheres: Vec<(Point3<f64>, f64)>,
    /// The grasp axis: its two ends in the object frame, metres.
    pub grasp_axis: [Point3<f64>; 2],
}

/// How the UVMS is simulated.
#[derive(Debug, Clone)]
pub struct UvmsConfig {
    /// Physics step, seconds (≤ 0.01: Fossen's model is integrated with RK4 at ≥ 100 Hz).
    pub physics_dt_s: f64,
    /// Seed of every random quantity (encoders, navigation sensors, scanner noise).
    pub seed: u64,
    /// The arm's servos and encoders.
    pub servo: ServoConfig,
    /// Initial joints, radians.
    pub initial_q_rad: Vec<f64>,
    /// Initial claw opening, radians.
    pub initial_gripper_rad: f64,
    /// The vehicle at the start.
    pub vehicle_start: VehicleState,
    /// Water current in `{N}`, m/s.
    pub current_ned_m_s: Vector3<f64>,
    /// The navigation sensors.
    pub nav: NavSensorConfig,
    /// The scanner.
    pub scanner: ScannerRig,
    /// The arm base's pose in the vehicle body frame.
    pub vehicle_from_arm_base: Pose,
    /// The vehicle's hull for contacts.
    pub hull: HullBox,
    /// Radius of every arm link's capsule (contacts and what the scanner sees), metres.
    pub link_radius_m: f64,
    /// Frame index of the claw in the arm model (the ECA ARM 5E: midway between the jaw
    /// hinges).
    pub claw_frame: usize,
    /// The grasp point and axes relative to the claw frame (`claw_from_tool`): z the approach,
    /// y the jaws' closing direction, the origin where a grasped neck's axis sits.
    pub claw_tool: Pose,
    /// The arm's links' masses, volumes and centres (its weight, buoyancy and reaction).
    pub arm_inertia: ArmInertia,
    /// Trim the operators set before the dive (floats and ballast on the payload), a constant
    /// body wrench about the vehicle origin `[X, Y, Z, K, M, N]`; see [`UvmsWorld::trim_for`].
    pub trim_wrench_body: Vector6<f64>,
    /// The claw's grasp rule.
    pub claw: ClawRule,
    /// Weight minus buoyancy of a held object, newtons (pulls the claw down).
    pub held_wet_weight_n: f64,
}

/// A contact between two bodies the referee tracks.
#[derive(Debug, Clone, PartialEq)]
pub struct Contact {
    /// Simulated time, seconds.
    pub t_s: f64,
    /// What touched: `"hull"`, `"link 2"`, `"claw"`.
    pub body: String,
    /// What it touched: `"floor"` or an object's name.
    pub obstacle: String,
    /// Penetration depth, metres (≥ 0).
    pub depth_m: f64,
    /// Whether the claw had already closed on something (contacts after a grasp are expected).
    pub after_grasp: bool,
}

/// One closing of the claw, judged by the [`ClawRule`].
#[derive(Debug, Clone, PartialEq)]
pub struct ClawAttempt {
    /// Simulated time, seconds.
    pub t_s: f64,
    /// The object judged (nearest grasp axis), by index in the scene.
    pub object: Option<usize>,
    /// Distance of the claw point from that object's grasp axis, metres.
    pub axis_offset_m: f64,
    /// The claw point relative to the nearest point of the grasp axis, in `{N}`, metres.
    pub offset_ned_m: [f64; 3],
    /// Largest tilt of the claw's z and y axes from perpendicular to the grasp axis, radians.
    pub tilt_rad: f64,
    /// Whether the object is held.
    pub held: bool,
}

/// The simulated vehicle-manipulator system in its tank (module docs).
#[derive(Debug, Clone)]
pub struct UvmsWorld {
    scene: Scene,
    shapes: Vec<Option<ContactShape>>,
    arm_model: Arc<ArmModel>,
    vehicle_model: Arc<VehicleModel>,
    arm: SimArm,
    gripper: SimGripper,
    vehicle: SimVehicle,
    nav: NavSensorSim,
    nav_pending: NavigationReadings,
    scanner: ScanSimulator,
    rig: ScannerRig,
    frames_pending: Vec<StripeFrame>,
    next_frame_s: f64,
    sweep_index: usize,
    sweep_dir: i64,
    frame_sequence: u64,
    data: ArmData,
    uvms: UvmsModel,
    prev_qdot: Vec<f64>,
    config: UvmsConfig,
    time_s: f64,
    held: Option<(usize, Pose)>,
    contacts: Vec<Contact>,
    touching: Vec<String>,
    attempts: Vec<ClawAttempt>,
    was_closing: bool,
    arm_wrench: Vector6<f64>,
}

impl UvmsWorld {
    /// The UVMS in `scene`, whose objects with a contact shape (`shapes[i]` for object `i`) can
    /// be touched and grasped.
    ///
    /// # Errors
    /// [`SimError::InvalidParameter`] for a bad physics step, claw frame, scanner rig or
    /// shape list; the vehicle's, the arm's and the scanner's own validation errors.
    pub fn new(
        scene: Scene,
        shapes: Vec<Option<ContactShape>>,
        arm_model: Arc<ArmModel>,
        vehicle_model: Arc<VehicleModel>,
        config: UvmsConfig,
    ) -> Result<Self, SimError> {
        let bad = |name: &str, value: String, reason: &str| SimError::InvalidParameter {
            name: name.into(),
            value,
            reason: reason.into(),
        };
        arm_model.validate()?;
        if !(config.physics_dt_s.is_finite()
            && config.physics_dt_s > 0.0
            && config.physics_dt_s <= 0.01)
        {
            return Err(bad(
                "physics_dt_s",
                config.physics_dt_s.to_string(),
                "must be in (0, 0.01] s (≥ 100 Hz)",
            ));
        }
        if shapes.len() != scene.objects.len() {
            return Err(bad(
                "shapes",
                shapes.len().to_string(),
                "one entry per scene object",
            ));
        }
        if config.claw_frame > arm_model.max_frame() {
            return Err(bad(
                "claw_frame",
                config.claw_frame.to_string(),
                "beyond the arm's frames",
            ));
        }
        if config.scanner.steps.is_empty() {
            return Err(bad("scanner.steps", "[]".into(), "needs at least one step"));
        }
        if !(config.scanner.frame_period_s.is_finite() && config.scanner.frame_period_s > 0.0) {
            return Err(bad(
                "scanner.frame_period_s",
                config.scanner.frame_period_s.to_string(),
                "must be positive",
            ));
        }
        let Some(gspec) = arm_model.gripper.clone() else {
            return Err(bad(
                "arm.gripper",
                "none".into(),
                "the UVMS arm needs a claw",
            ));
        };
        let vehicle = SimVehicle::new(
            vehicle_model.clone(),
            config.vehicle_start,
            SimVehicleConfig {
                physics_dt_s: config.physics_dt_s,
                current_ned_m_s: config.current_ned_m_s,
            },
        )?;
        let scanner =
            Scanner::new(config.scanner.model).map_err(|e| SimError::InvalidParameter {
                name: "scanner.model".into(),
                value: String::new(),
                reason: e.to_string(),
            })?;
        let scan = ScanSimulator::new(
            scanner,
            &scene,
            Pose::identity(),
            config.scanner.stripe,
            config.seed ^ 0x5CA7,
        )?;
        let arm = SimArm::new(
            arm_model.clone(),
            config.servo,
            &config.initial_q_rad,
            config.seed ^ 0xA5A5,
        );
        let gripper = SimGripper::new(gspec, config.initial_gripper_rad);
        let nav = NavSensorSim::new(config.nav.clone(), config.seed ^ 0x4E41)?;
        let data = ArmData::new(&arm_model);
        let n = arm_model.dof();
        config.arm_inertia.validate(&arm_model)?;
        let uvms = UvmsModel::floating((*arm_model).clone(), config.vehicle_from_arm_base);
        let mut world = Self {
            scene,
            shapes,
            arm_model,
            vehicle_model,
            arm,
            gripper,
            vehicle,
            nav,
            nav_pending: NavigationReadings::default(),
            scanner: scan,
            rig: config.scanner.clone(),
            frames_pending: Vec::new(),
            next_frame_s: config.scanner.frame_period_s,
            sweep_index: 0,
            sweep_dir: 1,
            frame_sequence: 0,
            data,
            uvms,
            prev_qdot: vec![0.0; n],
            config,
            time_s: 0.0,
            held: None,
            contacts: Vec::new(),
            touching: Vec::new(),
            attempts: Vec::new(),
            was_closing: false,
            arm_wrench: Vector6::zeros(),
        };
        world.update_kinematics();
        Ok(world)
    }

    /// `scene_from_ned`: the scene's z-up frame from the tank's NED frame (a half turn about
    /// north, the surface at the scene's z = depth).
    pub fn scene_from_ned(&self) -> Pose {
        Isometry3::from_parts(
            Translation3::new(0.0, 0.0, self.scene.pool.depth_m),
            UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI),
        )
    }

    /// The scene (z-up frame).
    pub fn scene(&self) -> &Scene {
        &self.scene
    }

    /// The arm model.
    pub fn arm_model(&self) -> &Arc<ArmModel> {
        &self.arm_model
    }

    /// The vehicle model.
    pub fn vehicle_model(&self) -> &Arc<VehicleModel> {
        &self.vehicle_model
    }

    /// The configuration.
    pub fn config(&self) -> &UvmsConfig {
        &self.config
    }

    /// The vehicle's true state (ground truth).
    pub fn vehicle_state(&self) -> &VehicleState {
        self.vehicle.state()
    }

    /// The thrusters' actual forces (after lag and saturation), newtons.
    pub fn thrusts_n(&self) -> Vec<f64> {
        self.vehicle.thrusts_n().to_vec()
    }

    /// The arm's true joint positions, radians.
    pub fn true_q(&self) -> &[f64] {
        self.arm.true_positions()
    }

    /// The claw's true opening, radians.
    pub fn claw_angle_rad(&self) -> f64 {
        self.gripper.angle_rad()
    }

    /// The wrench the arm (and a held object) exerted on the vehicle in the last step, body
    /// frame, about the vehicle origin `[X, Y, Z, K, M, N]`.
    pub fn arm_wrench(&self) -> Vector6<f64> {
        self.arm_wrench
    }

    /// `{N}_from_{B}`: the vehicle's true pose.
    pub fn world_from_vehicle(&self) -> Pose {
        self.vehicle.state().pose()
    }

    /// `{N}_from_frame k` of the arm, true.
    pub fn world_from_arm_frame(&self, k: usize) -> Option<Pose> {
        self.data
            .frames()
            .get(k)
            .map(|f| self.world_from_vehicle() * self.config.vehicle_from_arm_base * f)
    }

    /// `{N}_from_tool`: the grasp point between the jaws and its axes ([`UvmsConfig::claw_tool`]),
    /// true.
    pub fn world_from_claw(&self) -> Pose {
        self.world_from_arm_frame(self.config.claw_frame)
            .unwrap_or_else(|| self.world_from_vehicle())
            * self.config.claw_tool
    }

    /// The trim that cancels the arm's static wrench (weight and buoyancy) with the arm at
    /// `q` and the vehicle level: what operators set with floats and ballast for the arm's
    /// ready posture.
    ///
    /// # Errors
    /// The arm's errors for a bad `q` or inertia.
    pub fn trim_for(
        arm: &ArmModel,
        inertia: &ArmInertia,
        vehicle_from_arm_base: &Pose,
        q: &[f64],
    ) -> Result<Vector6<f64>, SimError> {
        let uvms = UvmsModel::floating(arm.clone(), *vehicle_from_arm_base);
        let zero = vec![0.0; arm.dof()];
        let r = arm_reaction(
            &uvms,
            inertia,
            &Environment::default(),
            &seagrasp_arm::dynamics::VehicleState::at_rest(Pose::identity()),
            q,
            &zero,
            &zero,
        )?;
        let f = r.on_vehicle.force_n;
        let m = r.on_vehicle.torque_nm;
        Ok(-Vector6::new(f.x, f.y, f.z, m.x, m.y, m.z))
    }

    /// `{N}_from_object` of object `i`, true.
    pub fn object_pose_ned(&self, i: usize) -> Option<Pose> {
        self.scene
            .objects
            .get(i)
            .map(|o| self.scene_from_ned().inverse() * o.pose)
    }

    /// The object the claw holds, if any.
    pub fn held_object(&self) -> Option<usize> {
        self.held.map(|(i, _)| i)
    }

    /// Every contact that began, in order (a body touching an obstacle counts once until it
    /// leaves it).
    pub fn contacts(&self) -> &[Contact] {
        &self.contacts
    }

    /// Every closing of the claw.
    pub fn claw_attempts(&self) -> &[ClawAttempt] {
        &self.attempts
    }

    /// The arm's links as capsules in `{N}` (between consecutive distinct frame origins), and
    /// their names.
    pub fn link_capsules_ned(&self) -> Vec<(String, Point3<f64>, Point3<f64>)> {
        let base = self.world_from_vehicle() * self.config.vehicle_from_arm_base;
        let mut out = Vec::new();
        let mut prev = base * Point3::origin();
        let mut link = 0;
        for f in self.data.frames().iter().skip(1) {
            let p = base * (f * Point3::origin());
            if (p - prev).norm() > 1e-6 {
                link += 1;
                out.push((format!("link {link}"), prev, p));
                prev = p;
            }
        }
        out
    }

    fn update_kinematics(&mut self) {
        let q = self.arm.true_positions().to_vec();
        let g = self.gripper.angle_rad();
        // The arm model validated at construction and q has its length.
        let _ = forward_kinematics(&self.arm_model, &mut self.data, &q, g);
    }

    /// The arm's and held object's wrench on the vehicle (body frame, about its origin).
    fn arm_reaction(&mut self, dt: f64) -> Vector6<f64> {
        let q = self.arm.true_positions().to_vec();
        let qd = self.arm.true_velocities().to_vec();
        let qdd: Vec<f64> = qd
            .iter()
            .zip(&self.prev_qdot)
            .map(|(a, b)| (a - b) / dt)
            .collect();
        self.prev_qdot.clone_from(&qd);
        let s = self.vehicle.state();
        let attitude = s.attitude;
        let vehicle = seagrasp_arm::dynamics::VehicleState {
            pose: s.pose(),
            velocity: s.velocity_body,
            acceleration: Vector6::zeros(),
        };
        let mut w = arm_reaction(
            &self.uvms,
            &self.config.arm_inertia,
            &Environment::default(),
            &vehicle,
            &q,
            &qd,
            &qdd,
        )
        .map(|r| {
            let f = r.on_vehicle.force_n;
            let m = r.on_vehicle.torque_nm;
            Vector6::new(f.x, f.y, f.z, m.x, m.y, m.z)
        })
        .unwrap_or_else(|_| Vector6::zeros());
        w += self.config.trim_wrench_body;
        if self.held.is_some() && self.config.held_wet_weight_n != 0.0 {
            // The held object's net weight, straight down in {N}, at the grasp point.
            let claw_b = self.config.vehicle_from_arm_base
                * self.data.frames()[self.config.claw_frame]
                * (self.config.claw_tool * Point3::origin());
            let f_b = attitude.inverse() * Vector3::new(0.0, 0.0, self.config.held_wet_weight_n);
            let m_b = claw_b.coords.cross(&f_b);
            w += Vector6::new(f_b.x, f_b.y, f_b.z, m_b.x, m_b.y, m_b.z);
        }
        w
    }

    fn step_physics(&mut self, dt: f64) {
        self.arm.step(dt);
        self.gripper.step(dt);
        self.update_kinematics();
        let w = self.arm_reaction(dt);
        self.arm_wrench = w;
        // A non-finite state is refused by the vehicle and the step is lost: the world stops
        // there rather than integrating garbage.
        let _ = self.vehicle.step(dt, &w);
        self.time_s += dt;
        self.update_claw();
        self.update_contacts();
        if let Some((i, claw_from_object)) = self.held {
            let pose = self.scene_from_ned() * self.world_from_claw() * claw_from_object;
            if let Some(o) = self.scene.objects.get_mut(i) {
                o.pose = pose;
            }
        }
    }

    fn truth(&self) -> TruthState {
        let s = self.vehicle.state();
        let v = s.velocity_body;
        TruthState {
            position_ned_m: [s.position_ned_m.x, s.position_ned_m.y, s.position_ned_m.z],
            rpy_rad: s.rpy(),
            velocity_body_m_s: [v[0], v[1], v[2]],
            angular_rate_rad_s: [v[3], v[4], v[5]],
            altitude_m: self.scene.pool.depth_m - s.position_ned_m.z,
        }
    }

    fn sample_nav(&mut self) {
        let truth = self.truth();
        let Ok(r) = self.nav.sample(self.time_s, &truth) else {
            return;
        };
        self.nav_pending.dvl.extend(r.dvl);
        self.nav_pending.ahrs.extend(r.ahrs);
        self.nav_pending.depth.extend(r.depth);
        self.nav_pending.fixes.extend(r.fixes);
    }

    fn expose_frame(&mut self) {
        let steps = &self.rig.steps;
        let step = steps[self.sweep_index.min(steps.len() - 1)];
        if steps.len() > 1 {
            let next = self.sweep_index as i64 + self.sweep_dir;
            if next < 0 || next >= steps.len() as i64 {
                self.sweep_dir = -self.sweep_dir;
            }
            self.sweep_index = (self.sweep_index as i64 + self.sweep_dir) as usize;
        }
        let s_from_n = self.scene_from_ned();
        let capsules = self
            .link_capsules_ned()
            .into_iter()
            .map(|(_, a, b)| Capsule {
                a: s_from_n * a,
                b: s_from_n * b,
                radius_m: self.config.link_radius_m,
                material: Material::matte([0.55, 0.55, 0.5]),
            })
            .collect();
        self.scanner.set_capsules(capsules);
        self.scanner.set_world_from_camera(
            s_from_n * self.world_from_vehicle() * self.rig.vehicle_from_camera,
        );
        self.scanner
            .set_seed(self.config.seed ^ self.frame_sequence.wrapping_mul(0x9E37_79B9));
        let image = self.scanner.render_frame(step);
        self.frames_pending.push(StripeFrame {
            t_s: self.time_s,
            sequence: self.frame_sequence,
            step,
            image,
        });
        self.frame_sequence += 1;
    }

    /// Judges a closing of the claw and picks the object up when the rule holds.
    fn update_claw(&mut self) {
        let closing = self.gripper.duty() > 0.0;
        let started = closing && !self.was_closing;
        self.was_closing = closing;
        if !closing {
            if self.held.is_some() && self.gripper.duty() < 0.0 {
                self.held = None;
                self.gripper.set_contact_angle(None);
            }
            return;
        }
        if !started || self.held.is_some() {
            return;
        }
        let claw = self.world_from_claw();
        let c = claw.translation.vector;
        let z = claw.rotation * Vector3::z();
        let y = claw.rotation * Vector3::y();
        let mut best: Option<ClawAttempt> = None;
        for (i, shape) in self.shapes.iter().enumerate() {
            let (Some(shape), Some(pose)) = (shape, self.object_pose_ned(i)) else {
                continue;
            };
            let a = pose * shape.grasp_axis[0];
            let b = pose * shape.grasp_axis[1];
            let ab = b - a;
            let len2 = ab.norm_squared();
            if len2 < 1e-12 {
                continue;
            }
            let s = ((c - a.coords).dot(&ab) / len2).clamp(0.0, 1.0);
            let nearest = a + ab * s;
            let off = c - nearest.coords;
            let u = ab / len2.sqrt();
            let tilt = z.dot(&u).abs().asin().max(y.dot(&u).abs().asin());
            let attempt = ClawAttempt {
                t_s: self.time_s,
                object: Some(i),
                axis_offset_m: off.norm(),
                offset_ned_m: [off.x, off.y, off.z],
                tilt_rad: tilt,
                held: false,
            };
            if best
                .as_ref()
                .is_none_or(|b| attempt.axis_offset_m < b.axis_offset_m)
            {
                best = Some(attempt);
            }
        }
        let rule = self.config.claw;
        let mut attempt = best.unwrap_or(ClawAttempt {
            t_s: self.time_s,
            object: None,
            axis_offset_m: f64::INFINITY,
            offset_ned_m: [f64::NAN; 3],
            tilt_rad: f64::NAN,
            held: false,
        });
        if let Some(i) = attempt.object {
            if attempt.axis_offset_m <= rule.max_axis_offset_m
                && attempt.tilt_rad <= rule.max_tilt_rad
                && self.gripper.angle_rad() >= rule.contact_angle_rad
            {
                attempt.held = true;
                if let Some(pose) = self.object_pose_ned(i) {
                    self.held = Some((i, claw.inverse() * pose));
                }
                self.gripper.set_contact_angle(Some(rule.contact_angle_rad));
            }
        }
        self.attempts.push(attempt);
    }

    fn update_contacts(&mut self) {
        let floor_z = self.scene.pool.depth_m;
        let after = self.held.is_some();
        let mut now: Vec<(String, String, f64)> = Vec::new();
        // The hull's corners against the floor and the objects' spheres (box–sphere).
        let v = self.world_from_vehicle();
        let h = self.config.hull;
        let mut deepest_floor: f64 = 0.0;
        for sx in [-1.0, 1.0] {
            for sy in [-1.0, 1.0] {
                for sz in [-1.0, 1.0] {
                    let p = v * Point3::from(
                        h.centre_m + h.half_extents_m.component_mul(&Vector3::new(sx, sy, sz)),
                    );
                    deepest_floor = deepest_floor.max(p.z - floor_z);
                }
            }
        }
        if deepest_floor > 0.0 {
            now.push(("hull".into(), "floor".into(), deepest_floor));
        }
        let links = self.link_capsules_ned();
        let r_link = self.config.link_radius_m;
        let n_links = links.len();
        for (k, (name, a, b)) in links.iter().enumerate() {
            let is_claw = k + 1 == n_links;
            let body = if is_claw {
                "claw".to_string()
            } else {
                name.clone()
            };
            let d = a.z.max(b.z) + r_link - floor_z;
            if d > 0.0 {
                now.push((body.clone(), "floor".into(), d));
            }
            for (i, shape) in self.shapes.iter().enumerate() {
                if after && self.held.is_some_and(|(j, _)| j == i) {
                    continue;
                }
                let (Some(shape), Some(pose)) = (shape, self.object_pose_ned(i)) else {
                    continue;
                };
                // The claw's jaws close around the grasp axis: its own capsule is judged as a
                // segment (radius 0), so only the claw's centre line entering the object counts.
                let r = if is_claw { 0.0 } else { r_link };
                let depth = shape
                    .spheres
                    .iter()
                    .map(|(c, rs)| {
                        let c = pose * c;
                        rs + r - segment_point_distance(a, b, &c)
                    })
                    .fold(0.0f64, f64::max);
                if depth > 0.0 {
                    now.push((body.clone(), self.scene.objects[i].name.clone(), depth));
                }
            }
        }
        // Hull against objects: the spheres' centres inside the inflated box.
        for (i, shape) in self.shapes.iter().enumerate() {
            if self.held.is_some_and(|(j, _)| j == i) {
                continue;
            }
            let (Some(shape), Some(pose)) = (shape, self.object_pose_ned(i)) else {
                continue;
            };
            let depth = shape
                .spheres
                .iter()
                .map(|(c, rs)| {
                    let p = v.inverse() * (pose * c) - Point3::from(h.centre_m);
                    let q = p.abs() - h.half_extents_m;
                    let outside = q.sup(&Vector3::zeros()).norm();
                    let inside = q.max().min(0.0);
                    rs - (outside + inside)
                })
                .fold(0.0f64, f64::max);
            if depth > 0.0 {
                now.push(("hull".into(), self.scene.objects[i].name.clone(), depth));
            }
        }
        let keys: Vec<String> = now.iter().map(|(b, o, _)| format!("{b}|{o}")).collect();
        for ((b, o, d), key) in now.into_iter().zip(&keys) {
            if !self.touching.contains(key) {
                self.contacts.push(Contact {
                    t_s: self.time_s,
                    body: b,
                    obstacle: o,
                    depth_m: d,
                    after_grasp: after,
                });
            } else if let Some(c) = self
                .contacts
                .iter_mut()
                .rev()
                .find(|c| c.body == b && c.obstacle == o)
            {
                c.depth_m = c.depth_m.max(d);
            }
        }
        self.touching = keys;
    }
}

impl Clock for UvmsWorld {
    fn now_s(&self) -> f64 {
        self.time_s
    }

    fn sleep(&mut self, dt_s: f64) -> Result<(), HalError> {
        seagrasp_hal::check_duration(dt_s)?;
        let end = self.time_s + dt_s;
        while self.time_s < end - 1e-12 {
            let dt = self.config.physics_dt_s.min(end - self.time_s);
            self.step_physics(dt);
            self.sample_nav();
            while self.time_s + 1e-12 >= self.next_frame_s {
                self.expose_frame();
                self.next_frame_s += self.rig.frame_period_s;
            }
        }
        Ok(())
    }
}

impl ArmDriver for UvmsWorld {
    fn dof(&self) -> usize {
        self.arm_model.dof()
    }

    fn read_joints(&mut self) -> Result<JointState, HalError> {
        Ok(JointState {
            t_s: self.time_s,
            position_rad: self.arm.read_positions(),
            velocity_rad_s: self.arm.read_velocities(),
        })
    }

    fn command_velocities(&mut self, qdot_rad_s: &[f64]) -> Result<(), HalError> {
        check_command("joint velocity", qdot_rad_s, self.arm_model.dof())?;
        self.arm.set_command(qdot_rad_s);
        Ok(())
    }
}

impl GripperDriver for UvmsWorld {
    fn set_pwm(&mut self, duty: f64) -> Result<(), HalError> {
        seagrasp_hal::check_duty("claw PWM duty", duty)?;
        self.gripper.set_duty(duty);
        Ok(())
    }

    fn read_gripper(&mut self) -> Result<GripperState, HalError> {
        Ok(GripperState {
            t_s: self.time_s,
            angle_rad: self.gripper.angle_rad(),
            velocity_rad_s: self.gripper.velocity_rad_s(),
            pwm_duty: self.gripper.duty(),
        })
    }
}

impl VehicleDriver for UvmsWorld {
    fn thruster_count(&self) -> usize {
        self.vehicle_model.thruster_count()
    }

    fn command_thrusts(&mut self, thrust_n: &[f64]) -> Result<(), HalError> {
        check_command("thrust", thrust_n, self.thruster_count())?;
        self.vehicle
            .set_thrust_commands(thrust_n)
            .map_err(|e| HalError::Device {
                message: e.to_string(),
            })
    }

    fn read_navigation(&mut self) -> Result<NavigationReadings, HalError> {
        Ok(std::mem::take(&mut self.nav_pending))
    }
}

impl LaserScannerSource for UvmsWorld {
    fn mount(&self) -> Pose {
        self.rig.vehicle_from_camera
    }

    fn take_frames(&mut self) -> Result<Vec<StripeFrame>, HalError> {
        Ok(std::mem::take(&mut self.frames_pending))
    }
}
