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
use nalgebra::{DMatrix, DVector, Matrix6xX, Point3, Vector3, Vector6};
use seagrasp_arm::task_priority::{SetBasedLimit, Task, TaskPrioritySolver};
use seagrasp_arm::{forward_kinematics, pose_error, ArmData, ArmModel};
use seagrasp_geometry::Pose;
use seagrasp_vehicle::{Allocator, BodyVelocityController, VehicleModel};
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
    mount: Pose,
    claw_frame: usize,
    config: UvmsControllerConfig,
    data: ArmData,
    velocity: BodyVelocityController,
    allocator: Allocator,
    solver: TaskPrioritySolver,
}

fn wrap(a: f64) -> f64 {
    let t = std::f64::consts::TAU;
    (a + std::f64::consts::PI).rem_euclid(t) - std::f64::consts::PI
}

impl UvmsController {
    /// A controller for `arm` mounted at `mount` (`{B}_from_arm base`) on `vehicle`.
    ///
    /// # Errors
    /// [`MissionError::Config`] for an arm or vehicle the controller cannot use.
    pub fn new(
        arm: Arc<ArmModel>,
        mount: Pose,
        claw_frame: usize,
        vehicle: Arc<VehicleModel>,
        config: UvmsControllerConfig,
    ) -> Result<Self, MissionError> {
        let allocator = Allocator::new(&vehicle).map_err(|e| MissionError::Config {
            field: "vehicle.thrusters",
            value: String::new(),
            reason: leak_reason(e.to_string()),
        })?;
        let velocity = BodyVelocityController::new(&vehicle);
        let data = ArmData::new(&arm);
        let n = arm.dof();
        Ok(Self {
            arm,
            mount,
            claw_frame,
            config,
            data,
            velocity,
            allocator,
            solver: TaskPrioritySolver::new(4 + n),
        })
    }

    /// The arm's frames (`arm base_from_k`) at `q` (claw open).
    ///
    /// # Errors
    /// [`MissionError::Arm`] for a bad `q`.
    pub fn frames(&self, q: &[f64]) -> Result<Vec<Pose>, MissionError> {
        let mut data = ArmData::new(&self.arm);
        forward_kinematics(&self.arm, q, 0.0, &mut data)?;
        Ok(data.frames().to_vec())
    }

    /// `{B}_from_claw` at `q`.
    ///
    /// # Errors
    /// [`MissionError::Arm`] for a bad `q`.
    pub fn body_from_claw(&self, q: &[f64]) -> Result<Pose, MissionError> {
        Ok(self.mount * self.arm.fk(q, 0.0, self.claw_frame)?)
    }

    /// Turns the vehicle's body velocity reference into thrusts.
    fn thrusts(&mut self, nav: &NavState, reference: [f64; 4], dt: f64) -> (Vec<f64>, [f64; 6]) {
        let desired = Vector6::new(reference[0], reference[1], reference[2], 0.0, 0.0, reference[3]);
        let wrench = self.velocity.update(&desired, &nav.velocity_body(), dt);
        let thrust = self.allocator.allocate(&wrench);
        (thrust, [wrench[0], wrench[1], wrench[2], wrench[3], wrench[4], wrench[5]])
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
        let (thrust_n, wrench) = self.thrusts(nav, reference, dt);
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
        let (thrust_n, wrench) = self.thrusts(nav, reference, dt);
        let mut tick = self.tick_base(nav, q, phase);
        tick.vehicle_velocity_ref = reference;
        tick.wrench = wrench;
        tick.thrust_n = thrust_n;
        tick.qdot_rad_s = vec![0.0; q.len()];
        Ok(tick)
    }

    /// The claw's pose in `{N}` and its 6 × 8 Jacobian with respect to `ζ` (linear rows
    /// first, `{N}` components), from the navigation pose and the measured joints.
    fn claw_jacobian(
        &mut self,
        world_from_body: &Pose,
        q: &[f64],
    ) -> Result<(Pose, DMatrix<f64>), MissionError> {
        forward_kinematics(&self.arm, q, 0.0, &mut self.data)?;
        self.data.update_jacobian(&self.arm, self.claw_frame)?;
        let arm_j: &Matrix6xX<f64> = self.data.jacobian();
        let w_a = world_from_body * self.mount;
        let claw = w_a * self.data.frame(self.claw_frame)?;
        let j_full = seagrasp_arm::floating::world_jacobian(world_from_body, &w_a, arm_j, &claw)?;
        // ζ = [u, v, w, r, q̇]: body columns 0, 1, 2 and 5, then the joints.
        let n = q.len();
        let mut j = DMatrix::zeros(6, 4 + n);
        for (k, col) in [0usize, 1, 2, 5].iter().enumerate() {
            j.set_column(k, &j_full.column(*col));
        }
        for i in 0..n {
            j.set_column(4 + i, &j_full.column(6 + i));
        }
        Ok((claw, j))
    }

    /// A whole-body tick: the claw towards `target` (`{N}_from_claw`), by task priority.
    ///
    /// # Errors
    /// [`MissionError::Arm`] for a bad `q` or a failed solve.
    pub fn claw_step(
        &mut self,
        nav: &NavState,
        q: &[f64],
        target: &Pose,
        dt: f64,
        phase: Phase,
    ) -> Result<UvmsTick, MissionError> {
        let c = self.config.clone();
        let n = q.len();
        let w_b = nav.pose();
        let (claw, j) = self.claw_jacobian(&w_b, q)?;
        let e = pose_error(&claw, target);
        let mut xdot = e * c.claw_gain;
        let lin = xdot.fixed_rows::<3>(0).norm();
        if lin > c.claw_max_speed_m_s {
            let s = c.claw_max_speed_m_s / lin;
            xdot.fixed_rows_mut::<3>(0).scale_mut(s);
        }
        let ang = xdot.fixed_rows::<3>(3).norm();
        if ang > c.claw_max_rate_rad_s {
            let s = c.claw_max_rate_rad_s / ang;
            xdot.fixed_rows_mut::<3>(3).scale_mut(s);
        }
        // Weighting: the vehicle's columns scaled (solve in scaled variables, unscale after).
        let mut weights = DVector::from_element(4 + n, 1.0);
        for k in 0..4 {
            weights[k] = c.vehicle_weight;
        }
        let mut jw = j.clone();
        for k in 0..4 + n {
            let w = weights[k];
            jw.column_mut(k).scale_mut(w);
        }
        // The yaw and posture tasks below the claw.
        let yaw_des = target_yaw_for(&claw, &w_b);
        let yaw_err = wrap(yaw_des - nav.yaw());
        let mut j_yaw = DMatrix::zeros(1, 4 + n);
        j_yaw[(0, 3)] = weights[3];
        let yaw_task = Task::new(
            j_yaw,
            DVector::from_element(1, c.yaw_gain * yaw_err),
        )?;
        let mut j_post = DMatrix::zeros(n, 4 + n);
        let mut post = DVector::zeros(n);
        let mid: Vec<f64> = self
            .arm
            .joints
            .iter()
            .map(|jt| 0.5 * (jt.lower_rad + jt.upper_rad))
            .collect();
        for i in 0..n {
            j_post[(i, 4 + i)] = weights[4 + i];
            post[i] = c.posture_gain * 0.2 * (mid[i] - q[i]);
        }
        let posture_task = Task::new(j_post, post)?;
        let claw_task = Task::new(jw, DVector::from_column_slice(xdot.as_slice()))?;
        let limits: Vec<SetBasedLimit> = self
            .arm
            .joints
            .iter()
            .enumerate()
            .map(|(i, jt)| SetBasedLimit {
                column: 4 + i,
                value: q[i],
                lower: jt.lower_rad + c.joint_limit_margin_rad,
                upper: jt.upper_rad - c.joint_limit_margin_rad,
                scale: weights[4 + i],
            })
            .collect();
        let sol = self.solver.solve(
            &limits,
            &[claw_task, yaw_task, posture_task],
            c.damping,
            dt,
        )?;
        let mut zeta: Vec<f64> = sol
            .zeta
            .iter()
            .zip(weights.iter())
            .map(|(z, w)| z * w)
            .collect();
        // Uniform scaling into the velocity limits (keeps the direction).
        let mut scale: f64 = 1.0;
        for k in 0..3 {
            if zeta[k].abs() > c.max_vehicle_speed_m_s {
                scale = scale.min(c.max_vehicle_speed_m_s / zeta[k].abs());
            }
        }
        if zeta[3].abs() > c.max_yaw_rate_rad_s {
            scale = scale.min(c.max_yaw_rate_rad_s / zeta[3].abs());
        }
        for i in 0..n {
            let vmax = self.arm.joints[i].max_velocity_rad_s;
            if zeta[4 + i].abs() > vmax {
                scale = scale.min(vmax / zeta[4 + i].abs());
            }
        }
        for z in &mut zeta {
            *z *= scale;
        }
        let reference = [zeta[0], zeta[1], zeta[2], zeta[3]];
        let (thrust_n, wrench) = self.thrusts(nav, reference, dt);
        let mut tick = self.tick_base(nav, q, phase);
        tick.vehicle_velocity_ref = reference;
        tick.wrench = wrench;
        tick.thrust_n = thrust_n;
        tick.qdot_rad_s = zeta[4..].to_vec();
        tick.claw_error_m = e.fixed_rows::<3>(0).norm();
        tick.claw_error_rad = e.fixed_rows::<3>(3).norm();
        tick.yaw_error_rad = yaw_err;
        tick.posture_error_rad = q
            .iter()
            .zip(&mid)
            .map(|(a, b)| (a - b).powi(2))
            .sum::<f64>()
            .sqrt();
        tick.active_limits = sol.active_limits;
        Ok(tick)
    }
}

/// The vehicle yaw that keeps the claw ahead of the vehicle: the heading from the vehicle to
/// the claw in the horizontal plane (the arm then works straight ahead, in its best reach).
fn target_yaw_for(claw: &Pose, world_from_body: &Pose) -> f64 {
    let d: Vector3<f64> = claw.translation.vector - world_from_body.translation.vector;
    if d.x.hypot(d.y) < 0.2 {
        let f = world_from_body.rotation * Vector3::x();
        return f.y.atan2(f.x);
    }
    let _ = Point3::<f64>::origin();
    d.y.atan2(d.x)
}

fn leak_reason(s: String) -> &'static str {
    Box::leak(s.into_boxed_str())
}
