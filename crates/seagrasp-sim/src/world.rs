//! The simulated world on a simulated clock, behind the `seagrasp-hal` traits.

use crate::arm::{ServoConfig, SimArm};
use crate::grasp::{check_grasp, may_reach_fingers, GraspCheck, JawGeometry};
use crate::gripper::SimGripper;
use crate::referee::{
    BodyCapsule, ContactNow, InvalidCommand, InvalidReason, Obstacle, RefereeConfig, RefereeReport,
    RefereeState,
};
use crate::render::Renderer;
use crate::scene::{ObjectClass, Scene};
use crate::SimError;
use nalgebra::Point3;
use seagrasp_arm::bodies::{Body, BodyKind};
use seagrasp_arm::{forward_kinematics, ArmData, ArmModel};
use seagrasp_geometry::{CameraModel, Pose};
use seagrasp_hal::{
    check_command, ArmDriver, CameraSource, Clock, Frame, GripperDriver, GripperState, HalError,
    JointState,
};
use std::sync::Arc;

/// How the world is simulated.
#[derive(Debug, Clone, PartialEq)]
pub struct SimConfig {
    /// Physics step, seconds.
    pub physics_dt_s: f64,
    /// Servo and encoder parameters.
    pub servo: ServoConfig,
    /// Seed of every random quantity (encoder and image noise).
    pub seed: u64,
    /// Initial joint positions, radians.
    pub initial_q_rad: Vec<f64>,
    /// Initial gripper opening, radians.
    pub initial_gripper_rad: f64,
    /// Render camera frames on all of rayon's threads (frames are identical either way).
    pub parallel_render: bool,
    /// The gripper's jaws, for judging grasps ([`crate::grasp`]).
    pub jaws: JawGeometry,
    /// How the referee judges commands and contacts ([`crate::referee`]).
    pub referee: RefereeConfig,
}

impl Default for SimConfig {
    fn default() -> Self {
        Self {
            physics_dt_s: 0.002,
            servo: ServoConfig::default(),
            seed: 0,
            initial_q_rad: vec![0.0; 4],
            initial_gripper_rad: 0.0,
            parallel_render: true,
            jaws: JawGeometry::default(),
            referee: RefereeConfig::default(),
        }
    }
}

/// Ground truth of one object (what motion capture would report).
#[derive(Debug, Clone, PartialEq)]
pub struct ObjectTruth {
    /// Object name.
    pub name: String,
    /// Class.
    pub class: ObjectClass,
    /// `world_from_object`.
    pub pose: Pose,
    /// Marker centres in the world, metres.
    pub markers: Vec<Point3<f64>>,
}

/// Ground truth of the whole world at one instant.
#[derive(Debug, Clone, PartialEq)]
pub struct GroundTruth {
    /// Simulated time, seconds.
    pub t_s: f64,
    /// True joint positions, radians.
    pub q_rad: Vec<f64>,
    /// True joint velocities, rad/s.
    pub qdot_rad_s: Vec<f64>,
    /// True gripper opening, radians.
    pub gripper_rad: f64,
    /// `world_from_base`.
    pub world_from_base: Pose,
    /// `world_from_frame8` (DH camera frame).
    pub world_from_camera_frame: Pose,
    /// `world_from_optical` (the rendering camera).
    pub world_from_optical: Pose,
    /// `world_from_frame10` (gripper centre), if the arm has a gripper frame.
    pub world_from_gripper: Option<Pose>,
    /// Every object.
    pub objects: Vec<ObjectTruth>,
    /// The object the gripper holds, by name.
    pub held_object: Option<String>,
}

/// The referee's record of one closing of the gripper (ground truth, for experiments and
/// debugging — a mission never sees it): what lay in the jaws when the PWM started closing them.
#[derive(Debug, Clone, PartialEq)]
pub struct GraspAttempt {
    /// Simulated time when closing started, seconds.
    pub t_s: f64,
    /// The object nearest the jaws' centre (frame 10), by name, if any object is in the scene.
    pub object: Option<String>,
    /// The verdict on that object at the opening the jaws had when closing started.
    pub check: Option<GraspCheck>,
    /// The object's bounding-box centre in frame 10 (x along the jaws' bisector, y along the
    /// hinge), metres.
    pub object_in_gripper_m: Option<[f64; 3]>,
    /// Whether that closing picked an object up.
    pub held: bool,
}

/// The simulated world: scene, arm, gripper, camera and clock.
#[derive(Debug, Clone)]
pub struct SimWorld {
    scene: Scene,
    model: Arc<ArmModel>,
    arm: SimArm,
    gripper: Option<SimGripper>,
    renderer: Renderer,
    data: ArmData,
    camera_frame: usize,
    gripper_frame: Option<usize>,
    time_s: f64,
    physics_dt_s: f64,
    seed: u64,
    frame_sequence: u64,
    /// Exposure of the next frame (the automatic exposure's state).
    exposure: f64,
    jaws: JawGeometry,
    /// The held object's index and `gripper_from_object`.
    held: Option<(usize, Pose)>,
    /// The object the fingers would close on (index and verdict), from the last step.
    contact: Option<(usize, GraspCheck)>,
    /// Every closing of the gripper, for the referee.
    attempts: Vec<GraspAttempt>,
    /// Commands and contacts judged ([`crate::referee`]).
    referee: RefereeState,
}

impl SimWorld {
    /// A world from a scene and an arm model.
    ///
    /// # Errors
    /// [`SimError::InvalidParameter`] for a bad physics step, an arm without a `camera` frame or
    /// an invalid camera; [`SimError::Arm`] for an invalid arm model.
    pub fn new(scene: Scene, model: Arc<ArmModel>, config: SimConfig) -> Result<Self, SimError> {
        model.validate()?;
        if !(config.physics_dt_s.is_finite()
            && config.physics_dt_s > 0.0
            && config.physics_dt_s <= 0.05)
        {
            return Err(SimError::InvalidParameter {
                name: "physics_dt_s".into(),
                value: config.physics_dt_s.to_string(),
                reason: "must be in (0, 0.05] s".into(),
            });
        }
        let camera_frame = model.frame_index("camera")?;
        let gripper_frame = model.frame_index("gripper").ok();
        let mut renderer = Renderer::new(scene.camera)?;
        renderer.set_parallel(config.parallel_render);
        let arm = SimArm::new(
            model.clone(),
            config.servo,
            &config.initial_q_rad,
            config.seed ^ 0xA5A5,
        );
        let gripper = model
            .gripper
            .as_ref()
            .map(|g| SimGripper::new(g.clone(), config.initial_gripper_rad));
        let data = ArmData::new(&model);
        let scene_exposure = scene.camera.exposure;
        Ok(Self {
            scene,
            model,
            arm,
            gripper,
            renderer,
            data,
            camera_frame,
            gripper_frame,
            time_s: 0.0,
            physics_dt_s: config.physics_dt_s,
            seed: config.seed,
            frame_sequence: 0,
            exposure: scene_exposure,
            jaws: config.jaws,
            held: None,
            contact: None,
            attempts: Vec::new(),
            referee: RefereeState::new(config.referee),
        })
    }

    /// The scene.
    pub fn scene(&self) -> &Scene {
        &self.scene
    }
    /// The scene, mutable (move objects, change the water).
    pub fn scene_mut(&mut self) -> &mut Scene {
        &mut self.scene
    }
    /// The arm model.
    pub fn model(&self) -> &Arc<ArmModel> {
        &self.model
    }
    /// The simulated arm.
    pub fn arm(&self) -> &SimArm {
        &self.arm
    }

    /// Holds joint `joint` at `q_rad` with zero velocity (a stalled servo's brake, for
    /// [`crate::faults`]); the forward kinematics follow at the next step.
    pub fn hold_joint(&mut self, joint: usize, q_rad: f64) {
        self.arm.hold_joint(joint, q_rad);
    }
    /// The simulated gripper.
    pub fn gripper(&self) -> Option<&SimGripper> {
        self.gripper.as_ref()
    }
    /// The simulated gripper, mutable (the world's contact logic sets its contact angle).
    pub fn gripper_mut(&mut self) -> Option<&mut SimGripper> {
        self.gripper.as_mut()
    }

    fn true_fk(&mut self) {
        let g = self.gripper.as_ref().map_or(0.0, |g| g.angle_rad());
        let q = self.arm.true_positions().to_vec();
        // The simulated arm's q is always finite and of the right length.
        if forward_kinematics(&self.model, &mut self.data, &q, g).is_err() {
            debug_assert!(false, "forward kinematics of the simulated arm failed");
        }
    }

    /// True `world_from_optical` of the camera now.
    pub fn world_from_optical(&mut self) -> Pose {
        self.true_fk();
        self.scene.arm_base
            * self.data.frames()[self.camera_frame]
            * self.scene.camera.mount.frame8_from_optical()
    }

    /// Ground truth of everything now (the papers' motion capture).
    pub fn ground_truth(&mut self) -> GroundTruth {
        self.true_fk();
        let base = self.scene.arm_base;
        let cam = base * self.data.frames()[self.camera_frame];
        GroundTruth {
            t_s: self.time_s,
            q_rad: self.arm.true_positions().to_vec(),
            qdot_rad_s: self.arm.true_velocities().to_vec(),
            gripper_rad: self.gripper.as_ref().map_or(0.0, |g| g.angle_rad()),
            world_from_base: base,
            world_from_camera_frame: cam,
            world_from_optical: cam * self.scene.camera.mount.frame8_from_optical(),
            world_from_gripper: self.gripper_frame.map(|k| base * self.data.frames()[k]),
            objects: self
                .scene
                .objects
                .iter()
                .map(|o| ObjectTruth {
                    name: o.name.clone(),
                    class: o.class,
                    pose: o.pose,
                    markers: o.marker_centres(),
                })
                .collect(),
            held_object: self.held.map(|(i, _)| self.scene.objects[i].name.clone()),
        }
    }

    /// The held object's index in the scene, if any.
    pub fn held_object(&self) -> Option<usize> {
        self.held.map(|(i, _)| i)
    }

    /// Every closing of the gripper so far, judged when it started (ground truth).
    pub fn grasp_attempts(&self) -> &[GraspAttempt] {
        &self.attempts
    }

    /// The referee's verdicts so far: invalid commands and collisions ([`crate::referee`];
    /// ground truth, for experiments — a mission never sees it).
    pub fn referee(&self) -> &RefereeReport {
        &self.referee.report
    }

    /// The arm's bodies as the referee sees them now: each body's name (`"link k"`, `"palm"`,
    /// `"fixed finger"`, `"moving finger"`) and its capsules in the world frame.
    pub fn referee_bodies(&mut self) -> Vec<(String, Vec<BodyCapsule>)> {
        self.bodies()
            .into_iter()
            .map(|b| (b.kind.label(), b.capsules))
            .collect()
    }

    /// The arm's bodies now (module [`crate::referee`]; [`seagrasp_arm::bodies`]).
    fn bodies(&mut self) -> Vec<Body> {
        self.true_fk();
        let cfg = self.referee.config;
        let geometry = seagrasp_arm::bodies::BodyGeometry {
            link_radius_m: cfg.link_radius_m,
            finger_length_m: self.jaws.finger_length_m,
            finger_width_m: self.jaws.finger_width_m,
            finger_thickness_m: cfg.finger_thickness_m,
        };
        seagrasp_arm::bodies::arm_bodies(
            &self.model,
            self.data.frames(),
            &self.scene.arm_base,
            self.gripper.as_ref().map(|g| g.angle_rad()),
            &geometry,
        )
    }

    /// The referee's look at the world after a physics step ending at `t_s`: joint limits and
    /// contacts.
    fn referee_step(&mut self, t_s: f64) {
        self.referee
            .joints(t_s, self.arm.true_positions(), &self.model.joints);
        let bodies = self.bodies();
        let pool = self.scene.pool;
        let (x0, x1) = (
            pool.centre_x_m - pool.length_m / 2.0,
            pool.centre_x_m + pool.length_m / 2.0,
        );
        let plane = |normal: nalgebra::Vector3<f64>, offset_m: f64| Obstacle::HalfSpace {
            normal,
            offset_m,
        };
        let v = nalgebra::Vector3::new;
        let walls = [
            ("floor", plane(v(0.0, 0.0, 1.0), 0.0)),
            ("wall x-", plane(v(1.0, 0.0, 0.0), x0)),
            ("wall x+", plane(v(-1.0, 0.0, 0.0), -x1)),
            ("wall y-", plane(v(0.0, 1.0, 0.0), -pool.width_m / 2.0)),
            ("wall y+", plane(v(0.0, -1.0, 0.0), -pool.width_m / 2.0)),
        ];
        let held = self.held.map(|(i, _)| i);
        // The grasp target: the held object, or while the gripper closes, the object the
        // current attempt judged.
        let closing = self.gripper.as_ref().is_some_and(|g| g.duty() > 0.0);
        let target = held.or_else(|| {
            let name = self.attempts.last()?.object.as_ref()?;
            closing
                .then(|| self.scene.objects.iter().position(|o| &o.name == name))
                .flatten()
        });
        let mut now: Vec<ContactNow> = Vec::new();
        for b in &bodies {
            let deepest = |o: &Obstacle| {
                b.capsules
                    .iter()
                    .map(|c| o.depth(c))
                    .fold(f64::NEG_INFINITY, f64::max)
            };
            for (name, o) in &walls {
                if *name == "floor" && b.kind == BodyKind::Link(1) {
                    continue; // the base stands on its plate on the floor
                }
                let d = deepest(o);
                if d > 0.0 {
                    now.push((b.kind.label(), (*name).to_string(), d, false));
                }
            }
            for (i, obj) in self.scene.objects.iter().enumerate() {
                if held == Some(i) && !b.kind.is_finger() {
                    continue; // carried by the gripper
                }
                let aabb = obj.mesh.aabb();
                let centre = Point3::from((aabb.min.coords + aabb.max.coords) / 2.0);
                let half = aabb.size() / 2.0;
                let world_from_box =
                    obj.pose * nalgebra::Isometry3::translation(centre.x, centre.y, centre.z);
                // Far from the body's capsules: skip the exact test.
                let c = world_from_box * Point3::origin();
                let reach = half.norm()
                    + obj
                        .markers
                        .iter()
                        .map(|m| m.offset_m.norm() + m.radius_m)
                        .fold(0.0, f64::max)
                    + centre.coords.norm();
                if b.capsules.iter().all(|k| {
                    crate::referee::segment_point_distance(&k.a, &k.b, &c) > reach + k.radius_m
                }) {
                    continue;
                }
                // The box is the broad phase; a capsule into it is judged on the mesh.
                let bx = Obstacle::Box {
                    world_from_box,
                    half_extents_m: half,
                    rounding_m: 0.0,
                };
                let mut d = b
                    .capsules
                    .iter()
                    .filter(|c| bx.depth(c) > 0.0)
                    .map(|c| {
                        seagrasp_geometry::shapes::capsule_mesh_depth(
                            c,
                            &obj.pose,
                            &obj.mesh.positions,
                            &obj.mesh.triangles,
                        )
                    })
                    .fold(f64::NEG_INFINITY, f64::max);
                for m in &obj.markers {
                    d = d.max(deepest(&Obstacle::Sphere {
                        centre: obj.pose * Point3::from(m.offset_m),
                        radius_m: m.radius_m,
                    }));
                }
                if d > 0.0 {
                    let allowed = b.kind.is_finger() && target == Some(i);
                    now.push((b.kind.label(), obj.name.clone(), d, allowed));
                }
            }
        }
        self.referee.contacts(t_s, now);
    }

    /// Judges a joint-velocity command before the simulator takes (or refuses) it.
    fn judge_command(&mut self, qdot: &[f64]) {
        let t_s = self.time_s;
        let dof = self.model.dof();
        if qdot.len() != dof {
            self.referee.invalid(InvalidCommand {
                t_s,
                joint: "arm".into(),
                value: qdot.len() as f64,
                limit: dof as f64,
                reason: InvalidReason::WrongLength,
            });
            return;
        }
        let tol = 1.0 + self.referee.config.velocity_tolerance;
        let bad = qdot.iter().zip(&self.model.joints).find_map(|(v, j)| {
            let limit = j.max_velocity_rad_s;
            if !v.is_finite() {
                Some((j, *v, InvalidReason::NonFinite))
            } else if v.abs() > limit * tol {
                Some((j, *v, InvalidReason::TooFast))
            } else {
                None
            }
        });
        if let Some((j, value, reason)) = bad {
            let c = InvalidCommand {
                t_s,
                joint: j.name.clone(),
                value,
                limit: j.max_velocity_rad_s,
                reason,
            };
            self.referee.invalid(c);
        }
    }

    /// Records what lies in the jaws as they start closing.
    fn begin_attempt(&mut self) {
        let angle = self.gripper.as_ref().map_or(0.0, SimGripper::angle_rad);
        let (Some(wg), Some(wh)) = (self.world_from_gripper(), self.world_from_hinge()) else {
            return;
        };
        let nearest = self
            .scene
            .objects
            .iter()
            .map(|o| {
                let b = o.mesh.aabb();
                let c = o.pose * Point3::from((b.min.coords + b.max.coords) / 2.0);
                (o, wg.inverse() * c)
            })
            .min_by(|a, b| a.1.coords.norm().total_cmp(&b.1.coords.norm()));
        let attempt = match nearest {
            Some((o, c)) => GraspAttempt {
                t_s: self.time_s,
                object: Some(o.name.clone()),
                check: Some(check_grasp(&self.jaws, &wh, &wg, angle, o)),
                object_in_gripper_m: Some([c.x, c.y, c.z]),
                held: false,
            },
            None => GraspAttempt {
                t_s: self.time_s,
                object: None,
                check: None,
                object_in_gripper_m: None,
                held: false,
            },
        };
        self.attempts.push(attempt);
    }

    /// The object the fingers would close on now and the grasp verdict (module [`crate::grasp`]).
    pub fn grasp_contact(&self) -> Option<&(usize, GraspCheck)> {
        self.contact.as_ref()
    }

    /// `world_from_gripper` (DH frame 10) now, if the arm has a gripper frame.
    pub fn world_from_gripper(&mut self) -> Option<Pose> {
        self.true_fk();
        let k = self.gripper_frame?;
        Some(self.scene.arm_base * self.data.frames()[k])
    }

    /// `world_from_hinge`: the gripper's hinge frame (frame `gripper − 1` moved along its z by
    /// the gripper row's `d`, 0 for a URDF row; see [`crate::grasp`]).
    pub fn world_from_hinge(&mut self) -> Option<Pose> {
        self.true_fk();
        let k = self.gripper_frame?.checked_sub(1)?;
        let d = self.model.rows.get(k)?.as_dh().map_or(0.0, |r| r.d_m);
        Some(
            self.scene.arm_base
                * self.data.frames()[k]
                * nalgebra::Isometry3::translation(0.0, 0.0, d),
        )
    }

    /// Judges every object near the jaws and tells the gripper where its fingers meet one.
    fn update_contact(&mut self) {
        let Some(g) = self.gripper.as_ref() else {
            return;
        };
        let angle = g.angle_rad();
        let (Some(wg), Some(wh)) = (self.world_from_gripper(), self.world_from_hinge()) else {
            return;
        };
        if let Some((i, _)) = self.held {
            // Keep squeezing the held object at its contact angle.
            let c = self.contact.as_ref().and_then(|(_, c)| c.contact_angle_rad);
            if let Some(g) = self.gripper.as_mut() {
                g.set_contact_angle(c);
            }
            let _ = i;
            return;
        }
        let mut best: Option<(usize, GraspCheck)> = None;
        for (i, o) in self.scene.objects.iter().enumerate() {
            let aabb = o.mesh.aabb();
            let reach = aabb.size().norm() + self.jaws.finger_length_m;
            if (o.pose.translation.vector - wh.translation.vector).norm() > reach
                || !may_reach_fingers(&self.jaws, &wh, &o.pose, &aabb)
            {
                continue;
            }
            let c = check_grasp(&self.jaws, &wh, &wg, angle, o);
            if c.between_fingers
                && best
                    .as_ref()
                    .is_none_or(|(_, b)| c.contact_angle_rad > b.contact_angle_rad)
            {
                best = Some((i, c));
            }
        }
        // A moving finger already past the object's edge pushes it towards the fixed finger:
        // turn it about the hinge so its edge stays on the finger.
        if let Some((i, c)) = &mut best {
            let push = angle - c.phi_max_rad;
            if push < 0.0 {
                let turn = nalgebra::Isometry3::rotation(nalgebra::Vector3::z() * push);
                let o = &mut self.scene.objects[*i];
                o.pose = wh * turn * wh.inverse() * o.pose;
                c.phi_max_rad += push;
            }
        }
        if let Some(g) = self.gripper.as_mut() {
            g.set_contact_angle(best.as_ref().and_then(|(_, c)| c.contact_angle_rad));
        }
        self.contact = best;
    }

    /// After a physics step: pick up, carry or drop objects.
    fn update_held(&mut self) {
        let Some(wg) = self.world_from_gripper() else {
            return;
        };
        let Some(g) = self.gripper.as_ref() else {
            return;
        };
        match self.held {
            None => {
                if let Some((i, c)) = &self.contact {
                    if c.aligned && g.in_contact() && g.force_n() >= self.jaws.min_hold_force_n {
                        self.held = Some((*i, wg.inverse() * self.scene.objects[*i].pose));
                        if let Some(a) = self.attempts.last_mut() {
                            a.held = true;
                        }
                    }
                }
            }
            Some((i, gripper_from_object)) => {
                let contact = self.contact.as_ref().and_then(|(_, c)| c.contact_angle_rad);
                let opened = contact.is_none_or(|c| g.angle_rad() > c + 0.02);
                if opened {
                    // Released: it sinks to the floor, keeping its heading.
                    let pose = self.scene.objects[i].pose;
                    let x = pose.rotation * nalgebra::Vector3::x();
                    let yaw = x.y.atan2(x.x);
                    let t = pose.translation.vector;
                    self.scene.objects[i].pose = nalgebra::Isometry3::new(
                        nalgebra::Vector3::new(t.x, t.y, 0.0),
                        nalgebra::Vector3::z() * yaw,
                    );
                    self.held = None;
                    self.contact = None;
                    if let Some(g) = self.gripper.as_mut() {
                        g.set_contact_angle(None);
                    }
                } else {
                    self.scene.objects[i].pose = wg * gripper_from_object;
                }
            }
        }
    }

    /// Renders the camera's current view with the next frame's noise seed.
    pub fn render_now(&mut self) -> image::RgbImage {
        let pose = self.world_from_optical();
        let seed = self
            .seed
            .wrapping_mul(0x9E37_79B9_7F4A_7C15)
            .wrapping_add(self.frame_sequence);
        self.frame_sequence += 1;
        let camera = self.scene.camera;
        self.renderer.set_exposure(self.exposure);
        let image = self.renderer.render(&self.scene, &pose, seed);
        if let Some(ae) = camera.auto_exposure {
            let level = self
                .renderer
                .brightness_quantile(1.0 - ae.highlight_fraction)
                .unwrap_or(0.0);
            self.exposure = ae.next_exposure(self.exposure, level, camera.exposure);
        }
        image
    }

    /// The exposure the next camera frame will be taken with (the camera's `exposure` unless
    /// its automatic exposure turned it down).
    pub fn exposure(&self) -> f64 {
        self.exposure
    }

    /// The renderer (for noise-free linear renders in measurements).
    pub fn renderer_mut(&mut self) -> &mut Renderer {
        &mut self.renderer
    }
}

impl Clock for SimWorld {
    fn now_s(&self) -> f64 {
        self.time_s
    }

    fn sleep(&mut self, dt_s: f64) -> Result<(), HalError> {
        seagrasp_hal::check_duration(dt_s)?;
        let steps = (dt_s / self.physics_dt_s).ceil().max(0.0) as usize;
        if steps == 0 {
            return Ok(());
        }
        let h = dt_s / steps as f64;
        for i in 0..steps {
            self.update_contact();
            self.arm.step(h);
            if let Some(g) = &mut self.gripper {
                g.step(h);
            }
            self.update_held();
            self.referee_step(self.time_s + h * (i + 1) as f64);
        }
        self.time_s += dt_s;
        Ok(())
    }
}

impl ArmDriver for SimWorld {
    fn dof(&self) -> usize {
        self.model.dof()
    }

    fn read_joints(&mut self) -> Result<JointState, HalError> {
        Ok(JointState {
            t_s: self.time_s,
            position_rad: self.arm.read_positions(),
            velocity_rad_s: self.arm.read_velocities(),
        })
    }

    fn command_velocities(&mut self, qdot_rad_s: &[f64]) -> Result<(), HalError> {
        // The referee first: a non-finite command is refused below (the last command stays in
        // force), a too-fast one clamped by the servos; both are counted.
        self.judge_command(qdot_rad_s);
        check_command("joint velocity", qdot_rad_s, self.model.dof())?;
        self.arm.set_command(qdot_rad_s);
        Ok(())
    }
}

impl GripperDriver for SimWorld {
    fn set_pwm(&mut self, duty: f64) -> Result<(), HalError> {
        if !(duty.is_finite() && (-1.0..=1.0).contains(&duty)) {
            self.referee.invalid(InvalidCommand {
                t_s: self.time_s,
                joint: "gripper".into(),
                value: duty,
                limit: 1.0,
                reason: if duty.is_finite() {
                    InvalidReason::DutyOutOfRange
                } else {
                    InvalidReason::NonFinite
                },
            });
        }
        seagrasp_hal::check_duty("gripper PWM duty", duty)?;
        let closing = self.gripper.as_ref().is_some_and(|g| g.duty() > 0.0);
        if duty > 0.0 && !closing && self.gripper.is_some() {
            self.begin_attempt();
        }
        match &mut self.gripper {
            Some(g) => {
                g.set_duty(duty);
                Ok(())
            }
            None => Err(HalError::Device {
                message: "this arm has no gripper".into(),
            }),
        }
    }

    fn read_gripper(&mut self) -> Result<GripperState, HalError> {
        match &self.gripper {
            Some(g) => Ok(GripperState {
                t_s: self.time_s,
                angle_rad: g.angle_rad(),
                velocity_rad_s: g.velocity_rad_s(),
                pwm_duty: g.duty(),
            }),
            None => Err(HalError::Device {
                message: "this arm has no gripper".into(),
            }),
        }
    }
}

impl CameraSource for SimWorld {
    fn camera_model(&self) -> &CameraModel {
        &self.scene.camera.model
    }

    fn mount(&self) -> Pose {
        self.scene.camera.mount.frame8_from_camera()
    }

    fn capture(&mut self) -> Result<Frame, HalError> {
        let sequence = self.frame_sequence;
        let image = self.render_now();
        Ok(Frame {
            t_s: self.time_s,
            sequence,
            image,
        })
    }
}
