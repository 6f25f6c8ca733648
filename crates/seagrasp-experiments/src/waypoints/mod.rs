//! The experiment of paper 2, §5.2, in the simulator: an 8-DoF fixed-base system (a 2-axis
//! Cartesian gantry carrying a 6-DoF arm) cycling its end effector through three way-points in a
//! tank with a box, a cup and a sphere it does not know about at the start; the laser scanner on
//! the gantry head's pan-tilt unit scans while the arm moves; the executor replans when the rest of a path becomes
//! invalid. Collisions are judged against the true shapes, never the map.
//!
//! Numbers (seagrasp's, where the paper gives none):
//! - **Gantry**: x ∈ [0, 3.85] m, y ∈ [0, 2.77] m (paper 2, §3.2; its 0.3 m z axis is unused, as
//!   in the paper), 0.2 m/s, 0.3 m/s². The head is 1.2 m above the tank floor.
//! - **Arm** (HDT Adroit-M-like, standard DH `(d, θ, a, α)`, hanging below the head, z down):
//!   1 `(0.10, q1, 0, π/2)`, 2 `(0, q2, 0.40, 0)`, 3 `(0, q3, 0.05, π/2)`,
//!   4 `(0.35, q4, 0, −π/2)`, 5 `(0, q5, 0, π/2)`, 6 `(0.15, q6, 0, 0)`: 0.95 m reach; limits
//!   ±π (q1, q4, q6), ±2.0 (q2, q3, q5) rad; 0.5 rad/s, 1.0 rad/s². Link capsule radii 0.06,
//!   0.05, 0.05, 0.045, 0.045, 0.04 m; the head and pan-tilt scanner housing as one extra
//!   capsule.
//! - **Scene**: tank floor and walls (known, static boxes); a 0.5 × 0.35 × 0.4 m box, a cup
//!   (closed cylinder r 0.07 m, h 0.2 m) and a 0.12 m-radius sphere between the way-points,
//!   unknown at the start. The planner's map is a 2 cm octree; unknown space counts as free
//!   (as the paper's empty map at the start).
//! - **Sensor** ([`SensorKind`]): by default the laser scanner of paper 2 ([`laser`]) on
//!   a pan-tilt head 0.15 m ahead of the arm's base and 0.08 m above it: the reference scanner
//!   (`ScannerModel::default`: 0.15 m baseline, 18° toe-in, ±9° mechanical mirror range) with
//!   its camera reduced 4× to 320 × 256 pixels (same field of view, ≈ 37° × 30° in water) and
//!   [`LASER_LINES`] mirror steps per scan (281 galvo steps = 2.25° mechanical, 4.5° optical
//!   apart; Fig. 2's frame-rate model gives such a scan 55 ms, 18 Hz), noise on, two laser
//!   samples per image row of the fan, Gaussian peak extraction, cone triangulation, points nearer than 0.4 m dropped; the
//!   head pans ±180° over 8 s and tilts 25° ± 15° from straight down over 1.7 s; a scan every
//!   [`LASER_SCAN_PERIOD_S`], 3 m range. The alternative is a depth sensor that ray-casts the
//!   meshes directly (1.1 × 0.9 rad field of view, 32 × 24 rays, 2.5 m range, panning ±0.6 rad
//!   every 2 s; a scan every 0.1 s). Neither sees the robot itself.
//! - **Way-points**: joint configurations (the same arm posture, end effector pointing down, at
//!   three gantry positions); no IK is involved.

pub mod laser;
pub mod sensor;

use std::f64::consts::{FRAC_PI_2, PI};
use std::sync::Arc;
use std::time::Duration;

use nalgebra::{Point3, Translation3, UnitQuaternion, Vector3};
use seagrasp_arm::{ArmModel, DhRow, JointSpec};
use seagrasp_geometry::Pose;
use seagrasp_map::OccupancyOcTree;
use seagrasp_sim::scene::{Material, ObjectClass, SceneObject};
use seagrasp_sim::{Scene, TriMesh};

use crate::waypoints::laser::{LaserScanSource, LaserScannerConfig, PanTiltHead};
use crate::waypoints::sensor::MeshDepthSensor;
use seagrasp_plan::collision::{Capsule, Obb, VoxelGridOptions};
use seagrasp_plan::execute::{
    ExecutionConfig, ExecutionReport, Executor, PlanRecord, Scan, ScanSource,
};
use seagrasp_plan::robot::{PlanningRobot, PrismaticAxis, RobotData};
use seagrasp_plan::PlanError;

/// Height of the gantry head above the tank floor, m.
pub const HEAD_HEIGHT_M: f64 = 1.2;
/// Tank floor size (x, y), m.
pub const TANK_M: (f64, f64) = (4.2, 3.1);

/// The 8-DoF gantry + arm robot of the experiment (see the module docs).
pub fn gantry_arm() -> PlanningRobot {
    let j = |name: &str, lim: f64| JointSpec {
        name: name.into(),
        lower_rad: -lim,
        upper_rad: lim,
        max_velocity_rad_s: 0.5,
    };
    let arm = ArmModel {
        name: "adroit-m-like".into(),
        rows: vec![
            DhRow::joint(0.10, 0.0, 0.0, FRAC_PI_2, 0).into(),
            DhRow::joint(0.0, 0.0, 0.40, 0.0, 1).into(),
            DhRow::joint(0.0, 0.0, 0.05, FRAC_PI_2, 2).into(),
            DhRow::joint(0.35, 0.0, 0.0, -FRAC_PI_2, 3).into(),
            DhRow::joint(0.0, 0.0, 0.0, FRAC_PI_2, 4).into(),
            DhRow::joint(0.15, 0.0, 0.0, 0.0, 5).into(),
        ],
        joints: vec![
            j("q1", PI),
            j("q2", 2.0),
            j("q3", 2.0),
            j("q4", PI),
            j("q5", 2.0),
            j("q6", PI),
        ],
        gripper: None,
        named_frames: Default::default(),
    };
    let axis = |name: &str, axis: Vector3<f64>, upper_m: f64| PrismaticAxis {
        name: name.into(),
        axis,
        lower_m: 0.0,
        upper_m,
        max_velocity_m_s: 0.2,
        max_acceleration_m_s2: 0.3,
    };
    PlanningRobot {
        // Gantry zero 0.175 m in from the tank corner, head at HEAD_HEIGHT_M.
        world_from_base: Pose::translation(0.175, 0.165, HEAD_HEIGHT_M),
        prismatic: vec![axis("x", Vector3::x(), 3.85), axis("y", Vector3::y(), 2.77)],
        // Arm z axis pointing down.
        base_from_arm: Pose::from_parts(
            Translation3::identity(),
            UnitQuaternion::from_axis_angle(&Vector3::x_axis(), PI),
        ),
        arm,
        arm_max_acceleration_rad_s2: vec![1.0; 6],
        link_radii_m: vec![0.06, 0.05, 0.05, 0.045, 0.045, 0.04],
        // The head with the pan-tilt scanner, above the arm's base (−z of the arm frame is up).
        extra_capsules: vec![Capsule {
            a: Point3::new(-0.05, 0.0, -0.08),
            b: Point3::new(0.2, 0.0, -0.08),
            radius_m: 0.07,
        }],
        gripper_rad: 0.0,
    }
}

/// The arm posture used at every way-point: elbow bent, end effector pointing down.
pub const ARM_POSTURE: [f64; 6] = [0.0, 1.4, 1.3, 0.0, 0.45, 0.0];

/// The three way-points (joint space: gantry x, y, then [`ARM_POSTURE`]).
pub fn waypoints() -> [Vec<f64>; 3] {
    let wp = |x: f64, y: f64| {
        let mut q = vec![x, y];
        q.extend_from_slice(&ARM_POSTURE);
        q
    };
    [wp(0.8, 0.8), wp(2.8, 0.9), wp(1.8, 2.0)]
}

/// A shape of the true scene, for judging collisions exactly.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum TrueShape {
    /// An oriented box.
    Box(Obb),
    /// A sphere (centre, radius m).
    Sphere(Point3<f64>, f64),
    /// An upright cylinder (centre of the base, radius m, height m), judged by its bounding box
    /// (conservative: counts touching the box as a collision).
    Cylinder(Point3<f64>, f64, f64),
}

/// The true scene: the unknown obstacles' shapes and meshes, and the known static boxes.
#[derive(Debug, Clone)]
pub struct TankScene {
    /// Unknown obstacles, exact shapes.
    pub obstacles: Vec<(&'static str, TrueShape)>,
    /// Meshes the sensor sees (obstacles, floor, walls).
    pub meshes: Vec<TriMesh>,
    /// Known static geometry (floor, walls), given to the planner.
    pub static_boxes: Vec<Obb>,
}

fn cylinder_mesh(radius: f64, height: f64, segments: u32) -> TriMesh {
    let mut positions = vec![Point3::new(0.0, 0.0, 0.0), Point3::new(0.0, 0.0, height)];
    for k in 0..segments {
        let a = std::f64::consts::TAU * f64::from(k) / f64::from(segments);
        positions.push(Point3::new(radius * a.cos(), radius * a.sin(), 0.0));
        positions.push(Point3::new(radius * a.cos(), radius * a.sin(), height));
    }
    let mut triangles = Vec::new();
    for k in 0..segments {
        let (b0, t0) = (2 + 2 * k, 3 + 2 * k);
        let (b1, t1) = (2 + 2 * ((k + 1) % segments), 3 + 2 * ((k + 1) % segments));
        triangles.push([b0, b1, t1]);
        triangles.push([b0, t1, t0]);
        triangles.push([0, b1, b0]);
        triangles.push([1, t0, t1]);
    }
    TriMesh {
        positions,
        triangles,
        normals: None,
    }
}

impl TankScene {
    /// The scene of the module docs.
    pub fn paper2() -> Result<Self, PlanError> {
        let mut meshes = Vec::new();
        let mut static_boxes = Vec::new();
        let (tx, ty) = TANK_M;
        let add_box = |center: [f64; 3], size: [f64; 3], meshes: &mut Vec<TriMesh>| {
            let pose = Pose::translation(center[0], center[1], center[2]);
            let size = Vector3::from(size);
            let mut m = TriMesh::cuboid(size);
            m.transform(&pose);
            meshes.push(m);
            Obb::new(pose, size)
        };
        // Floor (top at z = 0) and four walls 1.6 m high.
        for (c, s) in [
            ([tx / 2.0, ty / 2.0, -0.05], [tx, ty, 0.1]),
            ([-0.05, ty / 2.0, 0.8], [0.1, ty, 1.6]),
            ([tx + 0.05, ty / 2.0, 0.8], [0.1, ty, 1.6]),
            ([tx / 2.0, -0.05, 0.8], [tx, 0.1, 1.6]),
            ([tx / 2.0, ty + 0.05, 0.8], [tx, 0.1, 1.6]),
        ] {
            static_boxes.push(add_box(c, s, &mut meshes)?);
        }
        let mut obstacles = Vec::new();
        let bx = add_box([1.95, 1.05, 0.2], [0.5, 0.35, 0.4], &mut meshes)?;
        obstacles.push(("box", TrueShape::Box(bx)));
        let cup_base = Point3::new(2.7, 1.55, 0.0);
        let mut cup = cylinder_mesh(0.07, 0.2, 24);
        cup.transform(&Pose::translation(cup_base.x, cup_base.y, cup_base.z));
        meshes.push(cup);
        obstacles.push(("cup", TrueShape::Cylinder(cup_base, 0.07, 0.2)));
        let sphere_c = Point3::new(1.5, 1.5, 0.12);
        let mut sphere = TriMesh::uv_sphere(0.12, 24, 12);
        sphere.transform(&Pose::translation(sphere_c.x, sphere_c.y, sphere_c.z));
        meshes.push(sphere);
        obstacles.push(("sphere", TrueShape::Sphere(sphere_c, 0.12)));
        Ok(Self {
            obstacles,
            meshes,
            static_boxes,
        })
    }

    /// Whether any capsule of the robot at `q` touches a true obstacle or a static box.
    pub fn collides(
        &self,
        robot: &PlanningRobot,
        data: &mut RobotData,
        q: &[f64],
    ) -> Result<Option<&'static str>, PlanError> {
        robot.capsules(data, q)?;
        for c in &data.capsules {
            for (name, shape) in &self.obstacles {
                let hit = match shape {
                    TrueShape::Box(b) => c.intersects_obb(b),
                    TrueShape::Sphere(center, r) => {
                        seagrasp_plan::collision::segment_aabb_distance_sq(
                            &c.a, &c.b, center, center,
                        ) <= (c.radius_m + r) * (c.radius_m + r)
                    }
                    TrueShape::Cylinder(base, r, h) => {
                        let min = Point3::new(base.x - r, base.y - r, base.z);
                        let max = Point3::new(base.x + r, base.y + r, base.z + h);
                        c.intersects_aabb(&min, &max)
                    }
                };
                if hit {
                    return Ok(Some(name));
                }
            }
            for b in &self.static_boxes {
                if c.intersects_obb(b) {
                    return Ok(Some("tank"));
                }
            }
        }
        Ok(None)
    }
}

/// The depth sensor of the module docs, seeing `scene`'s meshes.
pub fn head_sensor(scene: &TankScene) -> Result<MeshDepthSensor, PlanError> {
    // Optical z along the arm frame's +z (down), on the head 0.15 m ahead of the arm's base.
    let look = Pose::from_parts(
        Translation3::new(0.15, 0.0, -0.08),
        UnitQuaternion::face_towards(&Vector3::z(), &Vector3::x()),
    );
    let mut s = MeshDepthSensor::new(scene.meshes.clone(), look, (1.1, 0.9), (32, 24), 2.5)?;
    s.pan_amplitude_rad = 0.6;
    s.pan_period_s = 2.0;
    Ok(s)
}

impl TankScene {
    /// The scene as the simulator's [`Scene`] (for the laser scanner): every mesh a matte
    /// object (floor and walls albedo 0.45, obstacles 0.6) in clear pool water, inside a pool
    /// larger than the tank (its own walls are never seen).
    pub fn sim_scene(&self) -> Scene {
        let mut scene = Scene::empty("paper2-tank");
        scene.pool.length_m = TANK_M.0 + 2.0;
        scene.pool.width_m = 2.0 * TANK_M.1 + 2.0;
        scene.pool.depth_m = 1.6;
        scene.pool.centre_x_m = TANK_M.0 / 2.0;
        let n_static = self.static_boxes.len();
        for (k, m) in self.meshes.iter().enumerate() {
            let albedo = if k < n_static { 0.45 } else { 0.6 };
            scene.objects.push(SceneObject {
                name: format!("mesh-{k}"),
                class: ObjectClass::Other,
                mesh: Arc::new(m.clone()),
                material: Material::matte([albedo; 3]),
                pose: Pose::identity(),
                markers: vec![],
                length_m: None,
            });
        }
        scene
    }
}

/// Mirror steps (lines) per laser scan in the experiment.
pub const LASER_LINES: u32 = 9;
/// Time between laser scans in the experiment, s.
pub const LASER_SCAN_PERIOD_S: f64 = 0.2;

/// The laser scanner of the module docs on its pan-tilt head, seeing `scene`.
pub fn head_laser(scene: &TankScene, seed: u64) -> Result<LaserScanSource, PlanError> {
    let head = PanTiltHead {
        // Pan axis up (the arm frame's z points down), 0.15 m ahead of and 0.08 m above the
        // arm's base.
        arm_from_pan: Pose::from_parts(
            Translation3::new(0.15, 0.0, -0.08),
            UnitQuaternion::from_axis_angle(&Vector3::x_axis(), PI),
        ),
        pan_amplitude_rad: PI,
        pan_period_s: 8.0,
        tilt_mean_rad: 25f64.to_radians(),
        tilt_amplitude_rad: 15f64.to_radians(),
        tilt_period_s: 1.7,
    };
    let mut config = LaserScannerConfig::reduced(4, LASER_LINES, 3.0, seed)?;
    // Two laser samples per image row of the fan (the default is three): the splats still
    // join into a continuous stripe, for two thirds of the ray casts.
    config.stripe.samples_per_row = 2.0;
    LaserScanSource::new(&scene.sim_scene(), head, config)
}

/// Which sensor fills the map in the way-point experiment.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum SensorKind {
    /// Paper 2's laser scanner on the pan-tilt head ([`head_laser`]).
    #[default]
    Laser,
    /// The mesh ray-casting depth sensor ([`head_sensor`]).
    Depth,
}

/// What the sensor did during a run.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct SensorReport {
    /// Scans taken.
    pub scans: usize,
    /// Points over all scans.
    pub points: usize,
    /// Wall time inside the sensor over all scans, s.
    pub wall_s: f64,
    /// Largest wall time of one scan, s.
    pub max_scan_s: f64,
}

/// Counts and times the scans of another source.
struct Counted<'a> {
    inner: &'a mut dyn ScanSource,
    report: SensorReport,
}

impl ScanSource for Counted<'_> {
    fn scan(&mut self, robot: &PlanningRobot, q: &[f64], t_s: f64) -> Result<Scan, PlanError> {
        let t0 = std::time::Instant::now();
        let scan = self.inner.scan(robot, q, t_s)?;
        let dt = t0.elapsed().as_secs_f64();
        self.report.scans += 1;
        self.report.points += scan.points.len();
        self.report.wall_s += dt;
        self.report.max_scan_s = self.report.max_scan_s.max(dt);
        Ok(scan)
    }
}

/// A map of the whole tank from scans taken by `sensor` with the robot at `posture`, the gantry
/// on a grid of positions `step_m` apart, at eight pan phases each (for benchmarks and tests of
/// planning on a known map).
pub fn survey_map(
    robot: &PlanningRobot,
    sensor: &mut MeshDepthSensor,
    posture: &[f64],
    step_m: f64,
) -> Result<OccupancyOcTree, PlanError> {
    use seagrasp_plan::execute::ScanSource;
    if !(step_m.is_finite() && step_m > 0.05) {
        return Err(PlanError::Param {
            field: "step_m".into(),
            value: step_m,
            reason: "must be more than 0.05 m",
        });
    }
    let mut map = OccupancyOcTree::with_resolution(0.02)?;
    let space = robot.joint_space()?;
    let (lo, hi) = (space.lower().to_vec(), space.upper().to_vec());
    let mut x = lo[0];
    while x <= hi[0] {
        let mut y = lo[1];
        while y <= hi[1] {
            let mut q = vec![x, y];
            q.extend_from_slice(posture);
            for k in 0..8 {
                let scan = sensor.scan(robot, &q, sensor.pan_period_s * f64::from(k) / 8.0)?;
                map.insert_point_cloud(&scan.points, &scan.origin, scan.max_range_m)?;
            }
            y += step_m;
        }
        x += step_m;
    }
    Ok(map)
}

/// The planning setup on a surveyed (known) map: the robot, the true scene, the map and a
/// checker against the map's snapshot and the tank's static boxes (for benchmarks and tests).
pub fn known_map_setup() -> Result<
    (
        Arc<PlanningRobot>,
        TankScene,
        OccupancyOcTree,
        seagrasp_plan::collision::ArmCollisionChecker,
    ),
    PlanError,
> {
    let robot = Arc::new(gantry_arm());
    let scene = TankScene::paper2()?;
    let mut sensor = head_sensor(&scene)?;
    let map = survey_map(&robot, &mut sensor, &ARM_POSTURE, 0.5)?;
    let cfg = execution_config(0);
    let grid = seagrasp_plan::collision::VoxelGrid::from_octree(
        &map,
        &cfg.grid_min,
        &cfg.grid_max,
        cfg.grid_options,
    )?;
    let checker = seagrasp_plan::collision::ArmCollisionChecker::new(
        robot.clone(),
        Some(Arc::new(grid)),
        scene.static_boxes.clone(),
    )?;
    Ok((robot, scene, map, checker))
}

/// The executor settings of the experiment.
pub fn execution_config(seed: u64) -> ExecutionConfig {
    let (tx, ty) = TANK_M;
    ExecutionConfig {
        control_period_s: 0.05,
        scan_period_s: 0.1,
        plan_time: Duration::from_secs(5),
        edge_resolution: 0.02,
        shortcut_attempts: 200,
        max_replans: 50,
        max_time_s: 600.0,
        grid_min: Point3::new(0.0, 0.0, 0.01),
        grid_max: Point3::new(tx, ty, HEAD_HEIGHT_M + 0.3),
        grid_options: VoxelGridOptions::default(),
        seed,
    }
}

/// One leg (way-point to way-point) of the experiment.
#[derive(Debug, Clone, PartialEq)]
pub struct LegRecord {
    /// Cycle index (from 0).
    pub cycle: usize,
    /// Target way-point index (0, 1, 2).
    pub to: usize,
    /// Whether the way-point was reached.
    pub reached: bool,
    /// Replans during the leg.
    pub replans: usize,
    /// Planning queries of the leg.
    pub plans: Vec<PlanRecord>,
    /// Executed arm-joint path length (the six revolute joints), rad.
    pub arm_path_rad: f64,
    /// Executed gantry path length, m.
    pub gantry_path_m: f64,
    /// Executed states (of this leg) touching the true geometry, with what they touched.
    pub collisions: Vec<(f64, &'static str)>,
    /// End-effector positions over time `(t, x, y, z)`.
    pub ee_track: Vec<[f64; 4]>,
    /// Why the leg failed, if it did.
    pub failure: Option<String>,
}

/// The result of [`run_waypoints`].
#[derive(Debug, Clone)]
pub struct WaypointsRun {
    /// The legs, in order (the run stops after the first leg that fails).
    pub legs: Vec<LegRecord>,
    /// The final map.
    pub map: OccupancyOcTree,
    /// The sensor's totals.
    pub sensor: SensorReport,
}

/// Runs `cycles` cycles WP1 → WP2 → WP3 → WP1 from an empty map with `sensor` filling it,
/// calling `progress` after each leg.
pub fn run_waypoints(
    cycles: usize,
    seed: u64,
    sensor: SensorKind,
    mut progress: impl FnMut(&LegRecord),
) -> Result<WaypointsRun, PlanError> {
    let robot = Arc::new(gantry_arm());
    let scene = TankScene::paper2()?;
    let mut config = execution_config(seed);
    let mut laser;
    let mut depth;
    let inner: &mut dyn ScanSource = match sensor {
        SensorKind::Laser => {
            config.scan_period_s = LASER_SCAN_PERIOD_S;
            laser = head_laser(&scene, seed)?;
            &mut laser
        }
        SensorKind::Depth => {
            depth = head_sensor(&scene)?;
            &mut depth
        }
    };
    let mut sensor = Counted {
        inner,
        report: SensorReport::default(),
    };
    let mut map = OccupancyOcTree::with_resolution(0.02)?;
    let mut exec = Executor::new(robot.clone(), scene.static_boxes.clone(), config)?;
    let wps = waypoints();
    let mut data = robot.data();
    {
        // The way-points themselves must be collision-free in the true scene.
        for (i, w) in wps.iter().enumerate() {
            if scene.collides(&robot, &mut data, w)?.is_some() {
                return Err(PlanError::InvalidGoal {
                    reason: if i == 0 {
                        "way-point 1 collides with the scene"
                    } else {
                        "a way-point collides with the scene"
                    },
                });
            }
        }
    }
    let mut legs = Vec::new();
    let mut q = wps[0].clone();
    for cycle in 0..cycles {
        for to in [1usize, 2, 0] {
            let report: ExecutionReport = exec.run(&mut map, &mut sensor, &q, &wps[to])?;
            let mut leg = LegRecord {
                cycle,
                to,
                reached: report.reached,
                replans: report.replans,
                plans: report.plans.clone(),
                arm_path_rad: 0.0,
                gantry_path_m: 0.0,
                collisions: Vec::new(),
                ee_track: Vec::new(),
                failure: report.failure.clone(),
            };
            for w in report.executed.windows(2) {
                let (a, b) = (&w[0].1, &w[1].1);
                leg.gantry_path_m += ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt();
                leg.arm_path_rad += a[2..]
                    .iter()
                    .zip(&b[2..])
                    .map(|(x, y)| (x - y) * (x - y))
                    .sum::<f64>()
                    .sqrt();
            }
            for (t, qs) in &report.executed {
                if let Some(what) = scene.collides(&robot, &mut data, qs)? {
                    leg.collisions.push((*t, what));
                }
                let ee = robot.frame_pose(&mut data, qs, robot.arm.max_frame())?;
                let p = ee.translation.vector;
                leg.ee_track.push([*t, p.x, p.y, p.z]);
            }
            if let Some(last) = report.executed.last() {
                q = last.1.clone();
            }
            progress(&leg);
            let failed = !leg.reached;
            legs.push(leg);
            if failed {
                break;
            }
        }
        if legs.last().is_some_and(|l| !l.reached) {
            break;
        }
    }
    Ok(WaypointsRun {
        legs,
        map,
        sensor: sensor.report,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn waypoints_are_free_point_down_and_the_obstacles_block_the_direct_legs() {
        let robot = gantry_arm();
        robot.validate().unwrap();
        let scene = TankScene::paper2().unwrap();
        let mut data = robot.data();
        let wps = waypoints();
        for w in &wps {
            assert_eq!(scene.collides(&robot, &mut data, w).unwrap(), None);
            let ee = robot.frame_pose(&mut data, w, 6).unwrap();
            let z = ee.rotation * Vector3::z();
            assert!(z.z < -0.99, "end effector not pointing down: {z:?}");
            let h = ee.translation.vector.z;
            assert!((0.15..0.3).contains(&h), "end effector height {h}");
        }
        // Straight joint-space legs, judged on the true shapes: the obstacles are in the way.
        let mut blocked = Vec::new();
        for (a, b) in [(0, 1), (1, 2), (2, 0)] {
            let mut hit = None;
            for k in 0..=200 {
                let t = k as f64 / 200.0;
                let q: Vec<f64> = wps[a]
                    .iter()
                    .zip(&wps[b])
                    .map(|(x, y)| x + t * (y - x))
                    .collect();
                if let Some(w) = scene.collides(&robot, &mut data, &q).unwrap() {
                    hit = Some(w);
                    break;
                }
            }
            blocked.push(hit);
        }
        assert_eq!(blocked, vec![Some("box"), Some("cup"), Some("sphere")]);
    }

    #[test]
    fn sphere_and_cylinder_judgement_by_hand() {
        let scene = TankScene::paper2().unwrap();
        let robot = gantry_arm();
        let mut data = robot.data();
        // Robot parked away from everything: free.
        let mut q = waypoints()[0].clone();
        assert_eq!(scene.collides(&robot, &mut data, &q).unwrap(), None);
        // Gantry moved so the end effector (≈ 0.165 m ahead of the arm base in x) sits on the
        // sphere's centre column: the sphere (top at 0.24 m) is hit.
        q[0] = 1.5 - 0.175 - 0.165;
        q[1] = 1.5 - 0.165;
        assert_eq!(
            scene.collides(&robot, &mut data, &q).unwrap(),
            Some("sphere")
        );
    }
}
