//! Whole-body control of the vehicle-manipulator system: the kinematic task-priority scheme the
//! Girona group flies Girona 500 + ARM 5E with (paper 2 §5.3 defers it to its ref. [15]; see
//! `seagrasp_arm::task_priority` for the solver and its sources), on the 8 controllable
//! velocities `ζ = [u, v, w, r, q̇₁ … q̇₄]` (the vehicle's surge, sway, heave and yaw rate in its
//! body frame, the arm's joint rates; roll and pitch are passive, paper 2 §3.3.1).
//!
//! Tasks, highest priority first: the joint limits (set-based, active only near a limit), the
//! claw's pose in `{N}` (6 rows), the vehicle's yaw, the arm's posture. The solution is scaled
//! uniformly into the vehicle's and the joints' velocity limits. The vehicle's part is tracked by
//! the body-velocity controller and turned into thrusts by the allocator
//! (`seagrasp_vehicle`), the joints' part goes to the arm's servos.
//!
//! The vehicle-only moves (search, approach) fly the vehicle to a pose with a proportional law on
//! the navigation estimate, the arm held at a posture.

use crate::amphora::navigation::NavState;
use crate::amphora::Phase;
use crate::MissionError;
use nalgebra::{DVector, UnitQuaternion, Vector3, Vector6};
use seagrasp_arm::floating::{UvmsData, UvmsModel};
use seagrasp_arm::task_priority::{Task, TaskKind, TaskPriorityController};
use seagrasp_arm::{forward_kinematics, ArmData, ArmModel, TaskRows};
use seagrasp_geometry::Pose;
use seagrasp_vehicle::{
    Allocator, BodyVelocityController, BodyVelocityGains, VehicleModel, VehicleState,
};
use serde::Serialize;
use std::sync::Arc;

/// Gains and limits of the whole-body controller.
#[derive(Debug, Clone, PartialEq)]
pub struct UvmsControllerConfig {
    /// Claw pose gain (position and orientation), 1/s.
    pub claw_gain: f64,
    /// Largest claw speed the task asks for, m/s.
    pub claw_max_speed_m_s: f64,
    /// Largest claw turn rate the task asks for, rad/s.
    pub claw_max_rate_rad_s: f64,
    /// Vehicle position gain of the vehicle-only moves, 1/s.
    pub vehicle_gain: f64,
    /// Yaw gain, 1/s.
    pub yaw_gain: f64,
    /// Arm posture gain, 1/s.
    pub posture_gain: f64,
    /// Largest vehicle speed (each of u, v, w), m/s.
    pub max_vehicle_speed_m_s: f64,
    /// Largest yaw rate, rad/s.
    pub max_yaw_rate_rad_s: f64,
    /// Damping of the least-squares inverses.
    pub damping: f64,
    /// Margin inside each joint limit where the set-based limit task activates, radians.
    pub joint_limit_margin_rad: f64,
    /// Weight of the vehicle's velocities against the joints' in the claw task (smaller moves
    /// the vehicle less).
    pub vehicle_weight: f64,
    /// How far the claw's goal may turn about the tool's x (a grasp on a cylinder about it is
    /// the same grasp turned), radians; 0 holds the goal's orientation exactly.
    pub free_turn_about_tool_x_rad: f64,
}

impl Default for UvmsControllerConfig {
    fn default() -> Self {
        Self {
            claw_gain: 0.6,
            claw_max_speed_m_s: 0.15,
            claw_max_rate_rad_s: 0.3,
            vehicle_gain: 0.4,
            yaw_gain: 0.6,
            posture_gain: 0.5,
            max_vehicle_speed_m_s: 0.3,
            max_yaw_rate_rad_s: 0.25,
            damping: 1e-3,
            joint_limit_margin_rad: 0.1,
            vehicle_weight: 0.5,
            free_turn_about_tool_x_rad: 0.35,
        }
    }
}

/// One control tick: what was asked, measured and commanded.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct UvmsTick {
    /// Time, seconds.
    pub t_s: f64,
    /// Phase.
    pub phase: Phase,
    /// Navigation's pose: north, east, down (metres), roll, pitch, yaw (radians).
    pub nav_pose: [f64; 6],
    /// Measured joints, radians.
    pub q_rad: Vec<f64>,
    /// Body velocity asked of the vehicle `[u, v, w, r]`.
    pub vehicle_velocity_ref: [f64; 4],
    /// The body wrench the velocity controller asked for `[X, Y, Z, K, M, N]`.
    pub wrench: [f64; 6],
    /// Thrust commands, newtons.
    pub thrust_n: Vec<f64>,
    /// Joint velocity commands, rad/s.
    pub qdot_rad_s: Vec<f64>,
    /// Claw position error (navigation and encoders against the goal), metres; 0 when the
    /// claw has no goal.
    pub claw_error_m: f64,
    /// Claw orientation error, radians.
    pub claw_error_rad: f64,
    /// Yaw error, radians.
    pub yaw_error_rad: f64,
    /// Arm posture error (norm over the joints), radians.
    pub posture_error_rad: f64,
    /// Set-based joint-limit tasks active this tick.
    pub active_limits: usize,
}

impl UvmsTick {
    /// A tick that commanded nothing.
    pub fn idle(t_s: f64, phase: Phase) -> Self {
        Self {
            t_s,
            phase,
            nav_pose: [0.0; 6],
            q_rad: Vec::new(),
            vehicle_velocity_ref: [0.0; 4],
            wrench: [0.0; 6],
            thrust_n: Vec::new(),
            qdot_rad_s: Vec::new(),
            claw_error_m: 0.0,
            claw_error_rad: 0.0,
            yaw_error_rad: 0.0,
            posture_error_rad: 0.0,
            active_limits: 0,
        }
    }

    /// What is wrong with the tick's commands, if anything (non-finite values).
    pub fn bad_command(&self) -> Option<String> {
        if let Some(t) = self.thrust_n.iter().find(|t| !t.is_finite()) {
            return Some(format!("thrust {t}"));
        }
        if let Some(v) = self.qdot_rad_s.iter().find(|v| !v.is_finite()) {
            return Some(format!("joint velocity {v}"));
        }
        None
    }
}

/// The whole-body controller (module docs).
#[derive(Debug, Clone)]
pub struct UvmsController {
    arm: Arc<ArmModel>,
    uvms: UvmsModel,
    data: UvmsData,
    claw_frame: usize,
    tool: Pose,
    config: UvmsControllerConfig,
    vehicle: Arc<VehicleModel>,
    velocity: BodyVelocityController,
    allocator: Allocator,
    solver: TaskPriorityController,
    /// The yaw held through the descent (set at its first tick).
    held_yaw: Option<f64>,
}

fn wrap(a: f64) -> f64 {
    let t = std::f64::consts::TAU;
    (a + std::f64::consts::PI).rem_euclid(t) - std::f64::consts::PI
}

impl UvmsController {
    /// A controller for `arm` mounted at `mount` (`{B}_from_arm base`) on `vehicle`, steering
    /// the tool `tool` (`claw frame_from_tool`: the grasp point between the jaws, z the
    /// approach, y the jaws' closing direction) of the arm's frame `claw_frame`.
    ///
    /// # Errors
    /// [`MissionError::Config`] for an arm or vehicle the controller cannot use.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        arm: Arc<ArmModel>,
        mount: Pose,
        claw_frame: usize,
        tool: Pose,
        vehicle: Arc<VehicleModel>,
        config: UvmsControllerConfig,
        control_period_s: f64,
    ) -> Result<Self, MissionError> {
        let allocator = Allocator::new(&vehicle).map_err(|e| MissionError::Vehicle {
            source: seagrasp_geometry::Cause::new(e),
        })?;
        let velocity = BodyVelocityController::new(BodyVelocityGains::default()).map_err(|e| {
            MissionError::Vehicle {
                source: seagrasp_geometry::Cause::new(e),
            }
        })?;
        let mut uvms = UvmsModel::floating((*arm).clone(), mount);
        uvms.controlled_vehicle_dofs = UvmsModel::SURGE_SWAY_HEAVE_YAW;
        uvms.vehicle_max_velocity = [
            config.max_vehicle_speed_m_s,
            config.max_vehicle_speed_m_s,
            config.max_vehicle_speed_m_s,
            f64::INFINITY,
            f64::INFINITY,
            config.max_yaw_rate_rad_s,
        ];
        uvms.validate()?;
        let data = UvmsData::new(&uvms);
        let solver = TaskPriorityController::for_model(&uvms, control_period_s);
        Ok(Self {
            arm,
            uvms,
            data,
            claw_frame,
            tool,
            config,
            vehicle,
            velocity,
            allocator,
            solver,
            held_yaw: None,
        })
    }

    /// The arm's frames (`arm base_from_k`) at `q` (claw open).
    ///
    /// # Errors
    /// [`MissionError::Arm`] for a bad `q`.
    pub fn frames(&self, q: &[f64]) -> Result<Vec<Pose>, MissionError> {
        let mut data = ArmData::new(&self.arm);
        forward_kinematics(&self.arm, &mut data, q, 0.0)?;
        Ok(data.frames().to_vec())
    }

    /// `{B}_from_tool` at `q`.
    ///
    /// # Errors
    /// [`MissionError::Arm`] for a bad `q`.
    pub fn body_from_claw(&self, q: &[f64]) -> Result<Pose, MissionError> {
        Ok(self.uvms.mount * self.arm.fk(q, 0.0, self.claw_frame)? * self.tool)
    }

    /// Turns the vehicle's body velocity reference into thrusts.
    fn thrusts(
        &mut self,
        nav: &NavState,
        reference: [f64; 4],
        dt: f64,
    ) -> Result<(Vec<f64>, [f64; 6]), MissionError> {
        let pose = nav.pose();
        let state = VehicleState {
            position_ned_m: pose.translation.vector,
            attitude: pose.rotation,
            velocity_body: nav.velocity_body(),
        };
        let out = self
            .velocity
            .update(&self.vehicle, &self.allocator, &reference, &state, dt)
            .map_err(|e| MissionError::Vehicle {
                source: seagrasp_geometry::Cause::new(e),
            })?;
        let w = out.wrench_demanded;
        Ok((
            out.allocation.thrust_n,
            [w[0], w[1], w[2], w[3], w[4], w[5]],
        ))
    }

    fn tick_base(&self, nav: &NavState, q: &[f64], phase: Phase) -> UvmsTick {
        let p = nav.position_ned();
        let rpy = nav.rpy();
        UvmsTick {
            nav_pose: [p.x, p.y, p.z, rpy[0], rpy[1], rpy[2]],
            q_rad: q.to_vec(),
            ..UvmsTick::idle(nav.t_s(), phase)
        }
    }

    /// A vehicle-only tick: fly to `ned` and `yaw`, the arm to `q_ref`.
    ///
    /// # Errors
    /// [`MissionError::Arm`] for a bad `q`.
    #[allow(clippy::too_many_arguments)]
    pub fn vehicle_step(
        &mut self,
        nav: &NavState,
        q: &[f64],
        ned: &Vector3<f64>,
        yaw: f64,
        q_ref: &[f64],
        dt: f64,
        phase: Phase,
    ) -> Result<UvmsTick, MissionError> {
        let c = &self.config;
        let err = ned - nav.position_ned();
        let mut v_world = err * c.vehicle_gain;
        let vmax = c.max_vehicle_speed_m_s;
        if v_world.norm() > vmax {
            v_world *= vmax / v_world.norm();
        }
        let v_body = nav.pose().rotation.inverse() * v_world;
        let yaw_err = wrap(yaw - nav.yaw());
        let r = (c.yaw_gain * yaw_err).clamp(-c.max_yaw_rate_rad_s, c.max_yaw_rate_rad_s);
        let qdot = self.posture_rates(q, q_ref);
        let reference = [v_body.x, v_body.y, v_body.z, r];
        let (thrust_n, wrench) = self.thrusts(nav, reference, dt)?;
        let mut tick = self.tick_base(nav, q, phase);
        tick.vehicle_velocity_ref = reference;
        tick.wrench = wrench;
        tick.thrust_n = thrust_n;
        tick.posture_error_rad = q
            .iter()
            .zip(q_ref)
            .map(|(a, b)| (a - b).powi(2))
            .sum::<f64>()
            .sqrt();
        tick.qdot_rad_s = qdot;
        tick.yaw_error_rad = yaw_err;
        Ok(tick)
    }

    fn posture_rates(&self, q: &[f64], q_ref: &[f64]) -> Vec<f64> {
        q.iter()
            .zip(q_ref)
            .zip(&self.arm.joints)
            .map(|((a, b), j)| {
                (self.config.posture_gain * (b - a))
                    .clamp(-j.max_velocity_rad_s, j.max_velocity_rad_s)
            })
            .collect()
    }

    /// A rising tick: up at `speed_m_s` holding the horizontal position still, joints held.
    ///
    /// # Errors
    /// None today; the signature matches the other steps.
    pub fn rise_step(
        &mut self,
        nav: &NavState,
        q: &[f64],
        speed_m_s: f64,
        dt: f64,
        phase: Phase,
    ) -> Result<UvmsTick, MissionError> {
        let v_world = Vector3::new(0.0, 0.0, -speed_m_s);
        let v_body = nav.pose().rotation.inverse() * v_world;
        let reference = [v_body.x, v_body.y, v_body.z, 0.0];
        let (thrust_n, wrench) = self.thrusts(nav, reference, dt)?;
        let mut tick = self.tick_base(nav, q, phase);
        tick.vehicle_velocity_ref = reference;
        tick.wrench = wrench;
        tick.thrust_n = thrust_n;
        tick.qdot_rad_s = vec![0.0; q.len()];
        Ok(tick)
    }

    /// A whole-body tick: the tool towards `target` (`{N}_from_tool`), by task priority:
    /// joint limits (set-based) → tool pose → vehicle yaw → arm posture (towards `q_ref`).
    ///
    /// # Errors
    /// [`MissionError::Arm`] for a bad `q` or a failed solve.
    #[allow(clippy::too_many_arguments)]
    pub fn claw_step(
        &mut self,
        nav: &NavState,
        q: &[f64],
        target: &Pose,
        q_ref: &[f64],
        dt: f64,
        phase: Phase,
    ) -> Result<UvmsTick, MissionError> {
        let c = self.config.clone();
        let n = q.len();
        let w_b = nav.pose();
        self.data.update(&self.uvms, &w_b, q)?;
        let claw = *self.data.frame(self.claw_frame)? * self.tool;
        // The neck is a cylinder about the tool's x: any turn about it grasps as well, so the
        // goal turns about its own x to meet the claw's approach (within the set bound), and
        // the hierarchy spends nothing on that rotation.
        let target = &if c.free_turn_about_tool_x_rad > 0.0 {
            let x_t = target.rotation * Vector3::x();
            let z_t = target.rotation * Vector3::z();
            let z_c = claw.rotation * Vector3::z();
            let z_p = z_c - x_t * z_c.dot(&x_t);
            let phi = z_t.cross(&z_p).dot(&x_t).atan2(z_t.dot(&z_p));
            let phi = phi.clamp(-c.free_turn_about_tool_x_rad, c.free_turn_about_tool_x_rad);
            target * UnitQuaternion::from_axis_angle(&Vector3::x_axis(), phi)
        } else {
            *target
        };
        let err = seagrasp_arm::pose_error(&claw, target);
        // The claw frame's goal for the tool's (a rigid offset: same velocities' frame).
        let goal = target * self.tool.inverse();
        let mut claw_task = Task::frame_pose(
            &self.uvms,
            &mut self.data,
            self.claw_frame,
            &goal,
            TaskRows::FULL,
            c.claw_gain,
            &Vector6::zeros(),
        )?;
        // Limit the asked claw speed and turn rate.
        let r = &mut claw_task.reference;
        let lin = (r[0] * r[0] + r[1] * r[1] + r[2] * r[2]).sqrt();
        if lin > c.claw_max_speed_m_s {
            let s = c.claw_max_speed_m_s / lin;
            for i in 0..3 {
                r[i] *= s;
            }
        }
        let ang = (r[3] * r[3] + r[4] * r[4] + r[5] * r[5]).sqrt();
        if ang > c.claw_max_rate_rad_s {
            let s = c.claw_max_rate_rad_s / ang;
            for i in 3..6 {
                r[i] *= s;
            }
        }
        // Through the descent the yaw is held where it began: the vehicle's yaw and the wrist's
        // roll both turn the claw about the vertical, and a yaw goal that follows the claw's
        // bearing trades one for the other in a slow swing the claw trails by centimetres.
        let yaw_des = if phase == Phase::Grasp {
            *self
                .held_yaw
                .get_or_insert_with(|| target_yaw_for(&claw, &w_b, nav.yaw()))
        } else {
            self.held_yaw = None;
            target_yaw_for(&claw, &w_b, nav.yaw())
        };
        let yaw_err = wrap(yaw_des - nav.yaw());
        let yaw_task = Task::vehicle_attitude(
            &self.uvms,
            &self.data,
            &(UnitQuaternion::from_euler_angles(0.0, 0.0, yaw_des)
                * UnitQuaternion::from_euler_angles(nav.rpy()[0], nav.rpy()[1], 0.0)),
            c.yaw_gain,
        )?;
        let posture_task = Task::joint_posture(&self.uvms, q, q_ref, c.posture_gain)?;
        let mut tasks = Task::joint_limits(&self.uvms, q, c.joint_limit_margin_rad)?;
        tasks.push(claw_task);
        tasks.push(yaw_task);
        tasks.push(posture_task);
        // Weighting: the vehicle's columns scaled by `vehicle_weight` (the solve is in scaled
        // velocities ζ' = ζ / w, with limits scaled alike), so the arm does the fine work.
        let weights: Vec<f64> = (0..4 + n)
            .map(|k| if k < 4 { c.vehicle_weight } else { 1.0 })
            .collect();
        for t in &mut tasks {
            for (k, w) in weights.iter().enumerate() {
                t.jacobian.column_mut(k).scale_mut(*w);
            }
        }
        let limits = self.uvms.velocity_limits();
        self.solver.velocity_limits =
            DVector::from_iterator(4 + n, limits.iter().zip(&weights).map(|(l, w)| l / w));
        self.solver.dt_s = dt;
        let sol = self.solver.solve(&tasks)?;
        let zeta: Vec<f64> = sol.zeta.iter().zip(&weights).map(|(z, w)| z * w).collect();
        let reference = [zeta[0], zeta[1], zeta[2], zeta[3]];
        let (thrust_n, wrench) = self.thrusts(nav, reference, dt)?;
        let mut tick = self.tick_base(nav, q, phase);
        tick.vehicle_velocity_ref = reference;
        tick.wrench = wrench;
        tick.thrust_n = thrust_n;
        tick.qdot_rad_s = zeta[4..].to_vec();
        tick.claw_error_m = err.fixed_rows::<3>(0).norm();
        tick.claw_error_rad = err.fixed_rows::<3>(3).norm();
        tick.yaw_error_rad = yaw_err;
        tick.posture_error_rad = q
            .iter()
            .zip(q_ref)
            .map(|(a, b)| (a - b).powi(2))
            .sum::<f64>()
            .sqrt();
        tick.active_limits = sol
            .active_set_tasks
            .iter()
            .filter(|&&i| matches!(tasks[i].kind, TaskKind::SetBased { .. }))
            .count();
        Ok(tick)
    }
}

/// The vehicle yaw that keeps the claw ahead of the vehicle: the heading from the vehicle to
/// the claw in the horizontal plane (the arm then works straight ahead, in its best reach).
fn target_yaw_for(claw: &Pose, world_from_body: &Pose, yaw_now: f64) -> f64 {
    // The ready posture reaches aft (the ECA ARM 5E's base faces aft on Girona 500): keep
    // the claw straight behind the vehicle origin; near the vertical of the origin, hold.
    let d: Vector3<f64> = claw.translation.vector - world_from_body.translation.vector;
    if d.x.hypot(d.y) < 0.2 {
        return yaw_now;
    }
    wrap((-d.y).atan2(-d.x))
}

impl From<seagrasp_arm::ArmError> for MissionError {
    fn from(e: seagrasp_arm::ArmError) -> Self {
        MissionError::Control {
            source: Box::new(e),
        }
    }
}
