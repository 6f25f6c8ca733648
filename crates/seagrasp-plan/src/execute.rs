//! Execution among obstacles discovered while moving (paper 2, §5.2 and Fig. 14): the arm steps
//! along its timed path while scans update the map; when the rest of the path becomes invalid
//! the arm stops and a new path to the goal is planned from where it stopped.

use std::sync::Arc;
use std::time::{Duration, Instant};

use nalgebra::Point3;
use seagrasp_map::OccupancyOcTree;

use crate::collision::{ArmCollisionChecker, Obb, VoxelGrid, VoxelGridOptions};
use crate::path::{path_length, shortcut};
use crate::planner::{GoalState, Planner, Termination};
use crate::robot::PlanningRobot;
use crate::rrt_connect::RrtConnect;
use crate::space::{JointSpace, StateSpace};
use crate::trajectory::{JointLimits, Trajectory};
use crate::validity::DiscreteMotionValidator;
use crate::PlanError;

/// One range scan in the map frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Scan {
    /// Measured surface points, metres, map frame.
    pub points: Vec<Point3<f64>>,
    /// Sensor origin (where the rays start), map frame.
    pub origin: Point3<f64>,
    /// Sensor's maximum range for the free-space update (`None` = unlimited).
    pub max_range_m: Option<f64>,
}

/// Anything that produces scans as the robot moves: paper 2's laser scanner on a pan-tilt head
/// ([`crate::laser::LaserScanSource`]), the simulated depth sensor
/// ([`crate::sensor::MeshDepthSensor`]), a hardware driver.
pub trait ScanSource {
    /// A scan taken with the robot at state `q` at time `t_s` (seconds since the start).
    fn scan(&mut self, robot: &PlanningRobot, q: &[f64], t_s: f64) -> Result<Scan, PlanError>;
}

/// Settings of the executor.
#[derive(Debug, Clone)]
pub struct ExecutionConfig {
    /// Control period: the arm's state is advanced along the trajectory by this much, s.
    pub control_period_s: f64,
    /// Time between scans, s.
    pub scan_period_s: f64,
    /// Planning time budget per query.
    pub plan_time: Duration,
    /// Edge-check resolution in joint space (rad / m): OMPL's longest valid segment.
    pub edge_resolution: f64,
    /// Shortcutting attempts after each plan.
    pub shortcut_attempts: usize,
    /// Give up after this many replans of one query.
    pub max_replans: usize,
    /// Give up after this much simulated time, s.
    pub max_time_s: f64,
    /// Box of the map snapshot used for collision checking, metres.
    pub grid_min: Point3<f64>,
    /// Upper corner of that box.
    pub grid_max: Point3<f64>,
    /// How the snapshot treats unknown and outside space.
    pub grid_options: VoxelGridOptions,
    /// Seed of the planner and the shortcutter.
    pub seed: u64,
}

/// One planning query the executor made.
#[derive(Debug, Clone, PartialEq)]
pub struct PlanRecord {
    /// Simulated time of the query, s.
    pub at_s: f64,
    /// Wall time of planning + shortcutting, ms.
    pub plan_ms: f64,
    /// Joint-space length of the shortcut path (rad, m mixed for a gantry).
    pub path_length: f64,
    /// RRT-Connect iterations.
    pub iterations: usize,
}

/// What happened during one execution.
#[derive(Debug, Clone, PartialEq)]
pub struct ExecutionReport {
    /// Whether the goal was reached.
    pub reached: bool,
    /// Number of times the path was found invalid and replanned (not counting the first plan).
    pub replans: usize,
    /// Every planning query.
    pub plans: Vec<PlanRecord>,
    /// The executed states with their simulated times (one per control period).
    pub executed: Vec<(f64, Vec<f64>)>,
    /// Scans inserted into the map.
    pub scans: usize,
    /// Simulated time at the end, s.
    pub time_s: f64,
    /// Why execution ended without reaching the goal, if it did.
    pub failure: Option<String>,
}

/// Steps a robot along planned paths while scans update the map (see the module docs).
#[derive(Debug, Clone)]
pub struct Executor {
    robot: Arc<PlanningRobot>,
    space: JointSpace,
    limits: JointLimits,
    static_boxes: Vec<Obb>,
    /// The settings.
    pub config: ExecutionConfig,
    planner: RrtConnect,
    shortcut_seed: u64,
    time_s: f64,
}

impl Executor {
    /// An executor for `robot` with known static boxes (tank walls, the gantry frame).
    pub fn new(
        robot: Arc<PlanningRobot>,
        static_boxes: Vec<Obb>,
        config: ExecutionConfig,
    ) -> Result<Self, PlanError> {
        robot.validate()?;
        for (field, v) in [
            ("control_period_s", config.control_period_s),
            ("scan_period_s", config.scan_period_s),
            ("edge_resolution", config.edge_resolution),
            ("max_time_s", config.max_time_s),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(PlanError::Param {
                    field: field.into(),
                    value: v,
                    reason: "must be positive and finite",
                });
            }
        }
        let space = robot.joint_space()?;
        let limits = JointLimits {
            velocity: robot.velocity_limits(),
            acceleration: robot.acceleration_limits(),
        };
        limits.validate(space.dimension())?;
        Ok(Self {
            planner: RrtConnect::new(config.seed),
            shortcut_seed: config.seed ^ 0x5eed_5eed,
            robot,
            space,
            limits,
            static_boxes,
            config,
            time_s: 0.0,
        })
    }

    /// The joint space planned in.
    pub fn space(&self) -> &JointSpace {
        &self.space
    }

    fn snapshot(&self, map: &OccupancyOcTree) -> Result<Arc<VoxelGrid>, PlanError> {
        Ok(Arc::new(VoxelGrid::from_octree(
            map,
            &self.config.grid_min,
            &self.config.grid_max,
            self.config.grid_options,
        )?))
    }

    /// Takes a scan and inserts it; returns the box holding all its rays (points and origin,
    /// padded by a voxel), outside which the map did not change.
    fn scan_into(
        &self,
        map: &mut OccupancyOcTree,
        scanner: &mut dyn ScanSource,
        q: &[f64],
    ) -> Result<(Point3<f64>, Point3<f64>), PlanError> {
        let scan = scanner.scan(&self.robot, q, self.time_s)?;
        map.insert_point_cloud(&scan.points, &scan.origin, scan.max_range_m)?;
        let (mut lo, mut hi) = (scan.origin, scan.origin);
        for p in &scan.points {
            lo = lo.inf(p);
            hi = hi.sup(p);
        }
        let pad = nalgebra::Vector3::repeat(map.resolution());
        Ok((lo - pad, hi + pad))
    }

    fn plan(
        &mut self,
        checker: &mut ArmCollisionChecker,
        motion: &mut DiscreteMotionValidator,
        start: &[f64],
        goal: &[f64],
    ) -> Result<(Trajectory, PlanRecord), PlanError> {
        let t0 = Instant::now();
        let sol = self.planner.solve(
            &self.space,
            checker,
            motion,
            start,
            &mut GoalState(goal.to_vec()),
            &Termination::time(self.config.plan_time),
        )?;
        let mut path = sol.path;
        self.shortcut_seed = self.shortcut_seed.wrapping_add(1);
        shortcut(
            &self.space,
            checker,
            motion,
            &mut path,
            self.config.shortcut_attempts,
            self.shortcut_seed,
        );
        let traj = Trajectory::from_path(&path, &self.limits)?;
        let record = PlanRecord {
            at_s: self.time_s,
            plan_ms: t0.elapsed().as_secs_f64() * 1e3,
            path_length: path_length(&self.space, &path),
            iterations: sol.stats.iterations,
        };
        Ok((traj, record))
    }

    /// Moves from `start` to `goal`, scanning into `map` every `scan_period_s` (and once before
    /// the first plan) and replanning whenever the rest of the current trajectory collides with
    /// the updated map. The stop is immediate (the arm's deceleration is not modelled).
    ///
    /// Ends with `reached = false` and a `failure` reason when a plan fails, the robot is found
    /// inside a newly seen obstacle, or the replan/time budget runs out. Errors: malformed states,
    /// a failing scan source or map insertion.
    pub fn run(
        &mut self,
        map: &mut OccupancyOcTree,
        scanner: &mut dyn ScanSource,
        start: &[f64],
        goal: &[f64],
    ) -> Result<ExecutionReport, PlanError> {
        let dim = self.space.dimension();
        crate::check_state("start", start, dim)?;
        crate::check_state("goal", goal, dim)?;
        let mut checker =
            ArmCollisionChecker::new(self.robot.clone(), None, self.static_boxes.clone())?;
        let mut motion = DiscreteMotionValidator::new(self.config.edge_resolution)?;
        let mut report = ExecutionReport {
            reached: false,
            replans: 0,
            plans: Vec::new(),
            executed: vec![(self.time_s, start.to_vec())],
            scans: 0,
            time_s: self.time_s,
            failure: None,
        };
        let t_end = self.time_s + self.config.max_time_s;
        let mut q = start.to_vec();
        self.scan_into(map, scanner, &q)?;
        report.scans += 1;
        let mut next_scan = self.time_s + self.config.scan_period_s;
        'plan: loop {
            checker.set_grid(Some(self.snapshot(map)?));
            let (traj, record) = match self.plan(&mut checker, &mut motion, &q, goal) {
                Ok(x) => x,
                Err(e) => {
                    report.failure = Some(format!("planning failed: {e}"));
                    break 'plan;
                }
            };
            report.plans.push(record);
            let mut tl = 0.0;
            loop {
                if tl >= traj.duration() {
                    q.copy_from_slice(goal);
                    report.reached = true;
                    break 'plan;
                }
                if self.time_s >= t_end {
                    report.failure = Some(format!(
                        "time budget of {} s used up",
                        self.config.max_time_s
                    ));
                    break 'plan;
                }
                tl = (tl + self.config.control_period_s).min(traj.duration());
                self.time_s += self.config.control_period_s;
                q = traj.position(tl);
                report.executed.push((self.time_s, q.clone()));
                if self.time_s + 1e-12 >= next_scan {
                    next_scan += self.config.scan_period_s;
                    let (lo, hi) = self.scan_into(map, scanner, &q)?;
                    report.scans += 1;
                    checker.refresh_grid(map, &lo, &hi)?;
                    // The rest of the path: from here to the end of the current edge, then the
                    // remaining edges.
                    let seg = traj.segment_at(tl);
                    let wps = traj.waypoints();
                    let mut ok = checker.first_collision(&q)?.is_none();
                    let mut from = q.clone();
                    for wp in &wps[seg + 1..] {
                        if !ok {
                            break;
                        }
                        ok = motion.check_motion(&self.space, &mut checker, &from, wp);
                        from.clone_from(wp);
                    }
                    if !ok {
                        if checker.first_collision(&q)?.is_some() {
                            report.failure =
                                Some("the robot is inside a newly mapped obstacle".into());
                            break 'plan;
                        }
                        if report.replans >= self.config.max_replans {
                            report.failure = Some(format!(
                                "replan budget of {} used up",
                                self.config.max_replans
                            ));
                            break 'plan;
                        }
                        report.replans += 1;
                        continue 'plan;
                    }
                }
            }
        }
        report.time_s = self.time_s;
        Ok(report)
    }
}
