//! Paper 2 §5.3 as an experiment: Girona 500 with the ECA ARM 5E and the laser scanner grasps
//! an amphora from the floor of a water tank and surfaces with it, over randomised trials,
//! refereed on the simulator's truth.
//!
//! The tank is CIRS's at the University of Girona, where the paper's experiment ran
//! (16 × 8 × 5 m). Each trial (seeded) draws the amphora's pose in a 2 × 2 m area at the tank's
//! centre with any yaw, the vehicle's start 2–4 m from it at 2 m depth with any heading, a
//! current of up to `current_max_m_s` in any horizontal direction, and every sensor's noise. The
//! mission (`seagrasp_mission::amphora`) knows the search area, the amphora's model and its
//! grasp frames; it sees the world through the HAL only.
//!
//! The referee ([`TrialResult`]): a trial succeeds when the mission surfaced holding the
//! amphora by the claw's grasp rule (`seagrasp_sim::uvms::ClawRule`); a collision is any contact
//! of the hull, a link or the claw with the amphora or the floor before the claw closes
//! (`UvmsWorld::contacts`, judged every physics step on the true geometry); the localisation
//! error is the estimate the descent was flown on against the truth, both as the vehicle sees
//! it (relative to the vehicle: what the grasp depends on) and in the tank frame (which adds the
//! navigation's error); the claw error is the true claw point at the closing against the
//! planned grasp point carried onto the true amphora.

use crate::trial_log::{run_trials, LogHeader, LogLine, Shard};
use crate::ExperimentError;
use nalgebra::{Point3, Translation3, UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use seagrasp_arm::ArmModel;
use seagrasp_cloud::ModelCloud;
use seagrasp_geometry::{CameraModel, PinholeIntrinsics, Pose};
use seagrasp_hal::{
    Clock, HalError, LaserScannerSource, NavigationReadings, StripeFrame, VehicleDriver,
};
use seagrasp_mission::amphora::{
    run_amphora_mission, AmphoraMissionConfig, AmphoraObserver, AmphoraOutcome, ObjectSpec,
    SearchArea,
};
use seagrasp_nav::NavConfig;
use seagrasp_scanner::{ScannerModel, StepRange, Triangulation};
use seagrasp_sim::laser_scan::StripeConfig;
use seagrasp_sim::mesh::TriMesh;
use seagrasp_sim::nav_sensors::NavSensorConfig;
use seagrasp_sim::scene::Scene;
use seagrasp_sim::uvms::{ContactShape, HullBox, ScannerRig, UvmsConfig, UvmsWorld};
use seagrasp_vehicle::{VehicleModel, VehicleState};
use serde::{Deserialize, Serialize};
use std::path::Path;
use std::sync::Arc;

/// The experiment's settings.
#[derive(Debug, Clone)]
pub struct AmphoraExperiment {
    /// Trials.
    pub trials: usize,
    /// Seed of the first trial (trial `k` uses `seed + k`).
    pub seed: u64,
    /// Largest current speed, m/s.
    pub current_max_m_s: f64,
    /// Run trials on all of rayon's threads.
    pub parallel: bool,
}

impl Default for AmphoraExperiment {
    fn default() -> Self {
        Self {
            trials: 100,
            seed: 0,
            current_max_m_s: 0.1,
            parallel: true,
        }
    }
}

/// One trial's random draw.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrialSetup {
    /// Seed.
    pub seed: u64,
    /// Amphora north, east, metres, and yaw, radians.
    pub amphora: [f64; 3],
    /// Vehicle start north, east, depth, metres, and heading, radians.
    pub vehicle_start: [f64; 4],
    /// Current north, east, m/s.
    pub current_m_s: [f64; 2],
}

/// One trial as the referee saw it (a trial log's `record`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrialResult {
    /// The draw.
    pub setup: TrialSetup,
    /// Surfaced holding the amphora.
    pub success: bool,
    /// Why not.
    pub failure: Option<String>,
    /// Contacts before the claw closed.
    pub collisions: usize,
    /// What touched what first, when there were.
    pub first_collision: Option<String>,
    /// Amphora position error relative to the vehicle at the descent, millimetres.
    pub localization_mm: Option<f64>,
    /// Amphora yaw error at the descent, degrees.
    pub localization_yaw_deg: Option<f64>,
    /// Amphora position error in the tank frame (adds the navigation's error), millimetres.
    pub localization_world_mm: Option<f64>,
    /// Navigation position error at the descent, millimetres.
    pub navigation_mm: Option<f64>,
    /// True claw point at the closing against the planned grasp point on the true amphora,
    /// millimetres.
    pub grasp_error_mm: Option<f64>,
    /// Time the claw closed, seconds.
    pub time_to_grasp_s: Option<f64>,
    /// Time the vehicle surfaced, seconds.
    pub surfaced_s: Option<f64>,
    /// Simulated seconds.
    pub sim_s: f64,
    /// Registrations of the amphora.
    pub registrations: usize,
}

/// Median and maximum.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Spread {
    /// Median.
    pub median: f64,
    /// Maximum.
    pub max: f64,
}

/// Median only.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Median {
    /// Median.
    pub median: f64,
}

/// Localisation errors.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Localization {
    /// Position error relative to the vehicle, mm.
    pub position_mm: Spread,
    /// Yaw error, degrees.
    pub yaw_deg: Spread,
    /// Position error in the tank frame, mm.
    pub world_position_mm: Spread,
}

/// The experiment's totals.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct AmphoraReport {
    /// Trials run.
    pub trials: usize,
    /// Grasped and surfaced.
    pub successes: usize,
    /// Contacts before the claw closed, over all trials.
    pub collisions: usize,
    /// Localisation at the final approach.
    pub localization_error: Localization,
    /// Claw error at closing, mm.
    pub grasp_error_mm: Spread,
    /// Time to the closing, seconds.
    pub time_to_grasp_s: Median,
    /// Per trial.
    pub per_trial: Vec<TrialResult>,
}

fn median_max(mut v: Vec<f64>) -> Spread {
    v.retain(|x| x.is_finite());
    if v.is_empty() {
        return Spread {
            median: f64::NAN,
            max: f64::NAN,
        };
    }
    v.sort_by(f64::total_cmp);
    let n = v.len();
    let median = if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    };
    Spread {
        median,
        max: v[n - 1],
    }
}

/// The amphora's neck, where it is grasped: x from, x to (object frame), metres
/// (`seagrasp_sim::mesh::AMPHORA_PROFILE`: radius 0.045 m over x = 0.57–0.65 m).
pub const NECK_M: (f64, f64) = (0.57, 0.65);

/// The amphora's contact shape: spheres along its axis with the profile's radius every 5 mm,
/// and along each handle's centre line with the handle's radius; its grasp axis is the neck.
pub fn amphora_contact_shape() -> ContactShape {
    use seagrasp_sim::mesh::{amphora_handle_path, amphora_radius, AMPHORA_HANDLE_RADIUS_M};
    let mut spheres = Vec::new();
    let mut x = 0.0;
    while x <= seagrasp_sim::mesh::AMPHORA_LENGTH_M {
        let r = amphora_radius(x);
        if r > 0.003 {
            spheres.push((Point3::new(x, 0.0, 0.0), r));
        }
        x += 0.005;
    }
    for side in [1.0, -1.0] {
        for i in 0..=24 {
            let (hx, rho) = amphora_handle_path(f64::from(i) / 24.0);
            spheres.push((Point3::new(hx, side * rho, 0.0), AMPHORA_HANDLE_RADIUS_M));
        }
    }
    ContactShape {
        spheres,
        grasp_axis: [
            Point3::new(NECK_M.0, 0.0, 0.0),
            Point3::new(NECK_M.1, 0.0, 0.0),
        ],
    }
}

/// The grasp frames on the neck (object frame; `seagrasp_cloud::neck_grasp_frames` at the
/// neck's middle, every 30° around it), each also turned half a turn about its approach so that
/// the claw may face either end of the amphora.
pub fn amphora_grasp_frames() -> Vec<Pose> {
    let centre = 0.5 * (NECK_M.0 + NECK_M.1);
    let half_turn = Pose::rotation(Vector3::z() * std::f64::consts::PI);
    seagrasp_cloud::neck_grasp_frames(centre, 12)
        .into_iter()
        .flat_map(|g| [g, g * half_turn])
        .collect()
}

/// The scanner on the vehicle: the reference scanner's camera at a quarter of its resolution
/// (320 × 256, same field of view), 16 mirror steps over its range, a frame every 50 ms (one
/// sweep a second, back and forth), fixed in the payload area under the hull, 0.25 m ahead of
/// the origin, looking down and 35° aft, where the arm works (the grasp is scanned as it
/// happens).
pub fn scanner_rig() -> Result<ScannerRig, ExperimentError> {
    let mut model = ScannerModel::default();
    let k = model.camera.intrinsics;
    let s = 4.0;
    model.camera = CameraModel {
        intrinsics: PinholeIntrinsics {
            width_px: k.width_px / 4,
            height_px: k.height_px / 4,
            fx_px: k.fx_px / s,
            fy_px: k.fy_px / s,
            cx_px: (k.cx_px + 0.5) / s - 0.5,
            cy_px: (k.cy_px + 0.5) / s - 0.5,
        },
        distortion: model.camera.distortion,
    };
    let steps: Vec<i32> = StepRange::centred(1125, 16)?.steps().collect();
    // {C}: z (line of sight) down and 35° aft, x (baseline) to starboard: the claw over the
    // neck, 0.55 m aft and 0.95 m below the scanner at the grasp, lies 7° from the optical axis,
    // inside the camera's ±15° (in water) along the track, so the descent is scanned.
    let aft = 35f64.to_radians();
    let z = Vector3::new(-aft.sin(), 0.0, aft.cos());
    let x = Vector3::y();
    let y = z.cross(&x);
    let r = nalgebra::Rotation3::from_matrix_unchecked(nalgebra::Matrix3::from_columns(&[x, y, z]));
    Ok(ScannerRig {
        model,
        vehicle_from_camera: Pose::from_parts(
            Translation3::new(0.25, 0.0, 0.85),
            UnitQuaternion::from_rotation_matrix(&r),
        ),
        steps,
        frame_period_s: 0.05,
        // Two laser samples per image row: the stripe stays continuous (σ ≥ 0.8 px) at two
        // thirds of the default's ray casting.
        stripe: StripeConfig {
            samples_per_row: 2.0,
            ..StripeConfig::default()
        },
    })
}

/// The arm's ready posture: the claw straight down 0.8 m below the arm base, 0.53 m aft of the
/// vehicle origin (the ECA ARM 5E's base faces aft on Girona 500, UWSim's `g500ARM5.urdf`), the
/// jaws closing fore and aft.
pub const READY_Q_RAD: [f64; 4] = [0.0, 0.5, 0.5, 0.0];

/// The arm stowed for the search and transit: nearly straight aft, its lowest point 1.24 m
/// below the vehicle origin (0.56 m above the ready posture's claw).
pub const STOW_Q_RAD: [f64; 4] = [0.0, -0.1, 0.1, 0.0];

/// The grasp point and axes on the ECA ARM 5E's claw frame (`claw_from_tool`): 7 cm beyond
/// the jaw hinges along the approach (a neck of 4.5 cm radius sits there with 2.5 cm between
/// it and the palm), y along the claw frame's x (the jaws, hinged at ±4 cm along it in the URDF,
/// close along x).
pub fn claw_tool() -> Pose {
    Pose::from_parts(
        Translation3::new(0.0, 0.0, 0.07),
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), -std::f64::consts::FRAC_PI_2),
    )
}

/// Girona 500's hull as a box for contacts (1.5 × 1.0 × 0.9 m; paper 2 §3.3.1 gives
/// 1.5 × 1 × 1 m): the body origin is at its top as in UWSim's model, whose arm hangs 0.95 m
/// below it.
pub fn hull() -> HullBox {
    HullBox {
        centre_m: Vector3::new(0.0, 0.0, 0.45),
        half_extents_m: Vector3::new(0.75, 0.5, 0.45),
    }
}

/// The amphora's middle along its axis (object frame x), metres: where the draw puts it.
pub const AMPHORA_MIDDLE_M: f64 = 0.35;

/// The tank with the amphora's middle at `amphora` (north, east, and the yaw of its axis
/// from toe to mouth) on its floor.
pub fn tank_scene(amphora: [f64; 3]) -> Result<Scene, ExperimentError> {
    let mut scene = Scene::empty("cirs-tank");
    scene.pool.length_m = 16.0;
    scene.pool.width_m = 8.0;
    scene.pool.depth_m = 5.0;
    scene.pool.centre_x_m = 0.0;
    // The amphora lies on its side: its axis horizontal, resting on the body's widest ring.
    let r_max = seagrasp_sim::mesh::AMPHORA_MAX_RADIUS_M;
    // Scene frame is z up with y = −east.
    let yaw = -amphora[2];
    let pose = Pose::from_parts(
        Translation3::new(
            amphora[0] - AMPHORA_MIDDLE_M * yaw.cos(),
            -amphora[1] - AMPHORA_MIDDLE_M * yaw.sin(),
            r_max,
        ),
        UnitQuaternion::from_euler_angles(0.0, 0.0, yaw),
    );
    scene.add_amphora("amphora", pose);
    Ok(scene)
}

fn draw(seed: u64, current_max: f64) -> TrialSetup {
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0xA3F0_12B7);
    let an = rng.random_range(-1.0..1.0);
    let ae = rng.random_range(-1.0..1.0);
    let ayaw = rng.random_range(-std::f64::consts::PI..std::f64::consts::PI);
    // The start 2–4 m away, at least 1.5 m from the tank's walls (16 × 8 m, centred): draws
    // outside are drawn again (the stream stays seeded).
    let (mut d, mut bearing);
    loop {
        d = rng.random_range(2.0..4.0);
        bearing = rng.random_range(-std::f64::consts::PI..std::f64::consts::PI);
        let (n, e) = (an + d * f64::cos(bearing), ae + d * f64::sin(bearing));
        if n.abs() <= 6.5 && e.abs() <= 2.5 {
            break;
        }
    }
    let heading = rng.random_range(-std::f64::consts::PI..std::f64::consts::PI);
    let cs = rng.random_range(0.0..=current_max.max(0.0));
    let cdir = rng.random_range(-std::f64::consts::PI..std::f64::consts::PI);
    TrialSetup {
        seed,
        amphora: [an, ae, ayaw],
        vehicle_start: [an + d * bearing.cos(), ae + d * bearing.sin(), 1.5, heading],
        current_m_s: [cs * cdir.cos(), cs * cdir.sin()],
    }
}

/// The scan pipeline for the reduced scanner: its points at 1–1.2 m carry a few millimetres of
/// noise (a 440 px focal length over a 0.15 m baseline: about 2 cm of range per pixel), so the
/// registration's inlier band and residual bound are set to a centimetre.
pub fn perception_config() -> seagrasp_mission::amphora::PerceptionConfig {
    let mut p = seagrasp_mission::amphora::PerceptionConfig::default();
    p.tracker.icp.inlier_threshold_m = 0.012;
    p.tracker.icp.min_correspondence_m = 0.015;
    p.max_rmse_m = 0.012;
    // Successive registrations scatter more than one scan's covariance says (the noise of
    // neighbouring points is correlated): a wide gate keeps them, a flipped one (half a turn
    // off) stays far outside it.
    p.tracker.gate_chi2 = 400.0;
    p.tracker.max_rejections = 6;
    p
}

/// The world, the mission's configuration and what the referee needs, for one draw.
pub struct TrialRig {
    /// The world.
    pub world: UvmsWorld,
    /// The mission's configuration.
    pub mission: AmphoraMissionConfig,
    /// The amphora's index in the scene.
    pub amphora: usize,
}

/// Builds the trial `setup`.
///
/// # Errors
/// Invalid models or configurations (the built-ins are valid).
pub fn build_trial(setup: &TrialSetup) -> Result<TrialRig, ExperimentError> {
    let arm = Arc::new(ArmModel::eca_arm5e());
    let vehicle = Arc::new(VehicleModel::girona500());
    let scene = tank_scene(setup.amphora)?;
    let amphora = scene.objects.len() - 1;
    let mut shapes = vec![None; scene.objects.len()];
    shapes[amphora] = Some(amphora_contact_shape());
    let rig = scanner_rig()?;
    let claw_frame = arm.frame_index("claw")?;
    let mount = seagrasp_arm::floating::UvmsModel::girona500_arm5e().mount;
    let ready_q = READY_Q_RAD.to_vec();
    let inertia = seagrasp_arm::ArmInertia::eca_arm5e();
    let trim = UvmsWorld::trim_for(&arm, &inertia, &mount, &ready_q)?;
    let start = VehicleState::at_rest(
        Vector3::new(
            setup.vehicle_start[0],
            setup.vehicle_start[1],
            setup.vehicle_start[2],
        ),
        UnitQuaternion::from_euler_angles(0.0, 0.0, setup.vehicle_start[3]),
    );
    let gspec = arm.gripper.clone();
    let open = gspec.as_ref().map_or(0.8, |g| g.open_rad);
    let config = UvmsConfig {
        physics_dt_s: 0.005,
        seed: setup.seed,
        servo: seagrasp_sim::arm::ServoConfig {
            time_constant_s: 0.1,
            encoder_counts_per_rev: 4096.0 * 4.0,
            encoder_noise_rad: 0.0005,
            velocity_noise_rad_s: 0.005,
        },
        initial_q_rad: STOW_Q_RAD.to_vec(),
        initial_gripper_rad: open,
        vehicle_start: start,
        current_ned_m_s: Vector3::new(setup.current_m_s[0], setup.current_m_s[1], 0.0),
        nav: NavSensorConfig::default(),
        scanner: rig.clone(),
        vehicle_from_arm_base: mount,
        hull: hull(),
        link_radius_m: 0.05,
        claw_frame,
        claw_tool: claw_tool(),
        arm_inertia: inertia,
        trim_wrench_body: trim,
        claw: Default::default(),
        held_wet_weight_n: 10.0,
    };
    let world = UvmsWorld::new(scene, shapes, arm.clone(), vehicle.clone(), config)?;
    let mesh = TriMesh::amphora();
    let model = ModelCloud::from_mesh(&mesh.positions, &mesh.triangles, 0.01, setup.seed ^ 0x3D)?;
    let scanner = seagrasp_scanner::Scanner::new(rig.model)?;
    let mission = AmphoraMissionConfig {
        arm,
        vehicle_from_arm_base: mount,
        claw_frame,
        claw_tool: claw_tool(),
        vehicle,
        scanner,
        triangulation: Triangulation::RayRay,
        perception: perception_config(),
        // The filter does not know the thrust: a vehicle that accelerates at a few tenths of
        // m/s² needs a white-acceleration density of that order, or its DVL readings are gated
        // out (the default, 0.02, suits a vehicle cruising steadily).
        nav: NavConfig {
            velocity_random_walk_m_s_per_sqrt_s: 0.15,
            ..NavConfig::default()
        },
        control: Default::default(),
        object: ObjectSpec {
            model,
            grasp_frames: amphora_grasp_frames(),
        },
        search: SearchArea {
            centre_ne_m: [0.0, 0.0],
            half_size_m: 1.0,
        },
        survey_depth_m: 3.0,
        viewpoint_standoff_m: 1.0,
        // The footprint over a flat floor at the survey depth (the vehicle trimmed 5.7° nose up
        // with the arm stowed): body x −0.83…0.02 m, y −0.45…0.18 m, 2 % to 98 % of the points
        // (`examples/amphora_trial.rs` prints it).
        footprint_offset_m: -0.4,
        footprint_lateral_m: -0.13,
        pre_grasp_back_off_m: 0.2,
        ready_q_rad: ready_q,
        stow_q_rad: STOW_Q_RAD.to_vec(),
        max_grasp_tilt_rad: 30f64.to_radians(),
        max_position_sigma_m: 0.004,
        max_rotation_sigma_rad: 1f64.to_radians(),
        min_updates: 3,
        reach_tolerance_m: 0.02,
        reach_tolerance_rad: 4f64.to_radians(),
        descent_speed_m_s: 0.05,
        claw_open_rad: open,
        claw_empty_rad: 0.05,
        close_time_s: 2.0,
        surface_depth_m: 0.5,
        link_radius_m: 0.05,
        budgets_s: [150.0, 60.0, 45.0, 30.0, 5.0, 60.0],
        control_period_s: 0.05,
        frames_per_update: 16,
    };
    Ok(TrialRig {
        world,
        mission,
        amphora,
    })
}

/// The world behind the HAL, recording the true vehicle pose at every control tick (for the
/// referee; the mission never reads it).
pub struct Refereed<'a> {
    /// The world.
    pub world: &'a mut UvmsWorld,
    /// `(t, {N}_from_{B}, {N}_from_claw)`, true, at every sleep.
    pub truth: Vec<(f64, Pose, Pose)>,
}

impl Clock for Refereed<'_> {
    fn now_s(&self) -> f64 {
        self.world.now_s()
    }
    fn sleep(&mut self, dt_s: f64) -> Result<(), HalError> {
        self.truth.push((
            self.world.now_s(),
            self.world.world_from_vehicle(),
            self.world.world_from_claw(),
        ));
        self.world.sleep(dt_s)
    }
}

delegate_arm_and_gripper!(Refereed);

impl VehicleDriver for Refereed<'_> {
    fn thruster_count(&self) -> usize {
        self.world.thruster_count()
    }
    fn command_thrusts(&mut self, thrust_n: &[f64]) -> Result<(), HalError> {
        self.world.command_thrusts(thrust_n)
    }
    fn read_navigation(&mut self) -> Result<NavigationReadings, HalError> {
        self.world.read_navigation()
    }
}

impl LaserScannerSource for Refereed<'_> {
    fn mount(&self) -> Pose {
        self.world.mount()
    }
    fn take_frames(&mut self) -> Result<Vec<StripeFrame>, HalError> {
        self.world.take_frames()
    }
}

fn yaw_of_axis(p: &Pose) -> f64 {
    let x = p.rotation * Vector3::x();
    x.y.atan2(x.x)
}

fn wrap(a: f64) -> f64 {
    let t = std::f64::consts::TAU;
    (a + std::f64::consts::PI).rem_euclid(t) - std::f64::consts::PI
}

/// Referees a finished mission.
pub fn referee(
    setup: &TrialSetup,
    world: &UvmsWorld,
    amphora: usize,
    truth: &[(f64, Pose, Pose)],
    outcome: &AmphoraOutcome,
) -> TrialResult {
    let close = outcome.close_s.unwrap_or(f64::INFINITY);
    let collisions: Vec<_> = world
        .contacts()
        .iter()
        .filter(|c| !c.after_grasp && c.t_s < close)
        .collect();
    let held = world.held_object() == Some(amphora);
    let surfaced = outcome.surfaced_s.is_some();
    let success = outcome.abort.is_none() && held && surfaced;
    let failure = if success {
        None
    } else if let Some(a) = &outcome.abort {
        Some(a.to_string())
    } else if !held {
        Some("surfaced without the amphora".into())
    } else {
        Some("did not surface".into())
    };
    // The amphora lay still until the claw closed: its truth then is its pose at the end if not
    // held, else its pose before the grasp — the start pose from the draw.
    let amphora_true = {
        let scene = tank_scene(setup.amphora).ok();
        scene
            .as_ref()
            .and_then(|s| s.objects.last().map(|o| o.pose))
            .map(|p| {
                let s_from_n = world.scene_from_ned();
                s_from_n.inverse() * p
            })
    };
    let mut loc = (None, None, None, None);
    if let (Some(est), Some(odom_b), Some(w_o), Some(t0), Some(truth_obj)) = (
        &outcome.final_estimate,
        &outcome.final_nav_pose,
        &outcome.world_from_odom,
        outcome.final_estimate_s,
        amphora_true,
    ) {
        if let Some((_, veh, _)) = truth
            .iter()
            .min_by(|a, b| (a.0 - t0).abs().total_cmp(&(b.0 - t0).abs()))
        {
            // Relative to the vehicle, both in the odometry frame; in the tank frame through
            // the tank filter's `world_from_odom`.
            // The amphora's position is the middle of its axis.
            let middle = Point3::new(AMPHORA_MIDDLE_M, 0.0, 0.0);
            let rel_est = odom_b.inverse() * (est.pose * middle);
            let rel_true = veh.inverse() * (truth_obj * middle);
            let rel = (rel_est - rel_true).norm();
            let est_world = w_o * est.pose;
            let world_err = (est_world * middle - truth_obj * middle).norm();
            let yaw = wrap(yaw_of_axis(&est_world) - yaw_of_axis(&truth_obj)).abs();
            let nav_world = w_o * odom_b;
            let nav_err = (nav_world.translation.vector - veh.translation.vector).norm();
            loc = (
                Some(rel * 1e3),
                Some(yaw.to_degrees()),
                Some(world_err * 1e3),
                Some(nav_err * 1e3),
            );
        }
    }
    let at = |t: f64| {
        truth
            .iter()
            .min_by(|a, b| (a.0 - t).abs().total_cmp(&(b.0 - t).abs()))
    };
    let grasp_error_mm = match (
        &outcome.grasp_pose,
        &outcome.final_estimate,
        amphora_true,
        outcome.close_s,
    ) {
        (Some(g), Some(est), Some(truth_obj), Some(tc)) => at(tc).map(|(_, _, claw)| {
            let planned_true = truth_obj * est.pose.inverse() * g;
            (claw.translation.vector - planned_true.translation.vector).norm() * 1e3
        }),
        _ => None,
    };
    TrialResult {
        setup: setup.clone(),
        success,
        failure,
        collisions: collisions.len(),
        first_collision: collisions
            .first()
            .map(|c| format!("{} on {} at {:.1} s", c.body, c.obstacle, c.t_s)),
        localization_mm: loc.0,
        localization_yaw_deg: loc.1,
        localization_world_mm: loc.2,
        navigation_mm: loc.3,
        grasp_error_mm,
        time_to_grasp_s: outcome.close_s,
        surfaced_s: outcome.surfaced_s,
        sim_s: world.now_s(),
        registrations: outcome.registrations,
    }
}

/// Runs one trial with `observer` watching the mission.
///
/// # Errors
/// A world that cannot be built or a platform failure.
pub fn run_trial(
    setup: &TrialSetup,
    observer: &mut dyn AmphoraObserver,
) -> Result<(TrialResult, AmphoraOutcome), ExperimentError> {
    let TrialRig {
        mut world,
        mission,
        amphora,
    } = build_trial(setup)?;
    let mut refereed = Refereed {
        world: &mut world,
        truth: Vec::new(),
    };
    let outcome = run_amphora_mission(&mut refereed, &mission, observer)?;
    let truth = std::mem::take(&mut refereed.truth);
    let result = referee(setup, &world, amphora, &truth, &outcome);
    Ok((result, outcome))
}

/// The draws of an experiment.
pub fn setups(exp: &AmphoraExperiment) -> Vec<TrialSetup> {
    (0..exp.trials as u64)
        .map(|k| draw(exp.seed + k, exp.current_max_m_s))
        .collect()
}

/// Runs the experiment.
///
/// # Errors
/// [`ExperimentError::InvalidArgument`] for a bad current; a trial's failure to build or run.
pub fn run_experiment(exp: &AmphoraExperiment) -> Result<AmphoraReport, ExperimentError> {
    run_experiment_with(exp, &|_| {})
}

/// What an amphora trial log records of its [`AmphoraExperiment`] besides the number of
/// trials.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct AmphoraLogConfig {
    seed: u64,
    current_max_m_s: f64,
}

impl AmphoraExperiment {
    /// The header of this experiment's trial log (shard `shard`, or all trials).
    pub fn log_header(&self, shard: Option<Shard>) -> LogHeader {
        let config = AmphoraLogConfig {
            seed: self.seed,
            current_max_m_s: self.current_max_m_s,
        };
        LogHeader::new("amphora", self.trials, &config, shard)
    }

    /// The experiment a trial log's header (of `path`) records (run in parallel).
    ///
    /// # Errors
    /// [`ExperimentError::InvalidArgument`] for another experiment's log; the header's when its
    /// configuration does not read.
    pub fn from_log_header(header: &LogHeader, path: &Path) -> Result<Self, ExperimentError> {
        if header.experiment != "amphora" {
            return Err(ExperimentError::InvalidArgument {
                field: "experiment",
                value: header.experiment.clone(),
                reason: format!("{} is not an amphora log", path.display()),
            });
        }
        let c: AmphoraLogConfig = header.config_as(path)?;
        Ok(Self {
            trials: header.trials,
            seed: c.seed,
            current_max_m_s: c.current_max_m_s,
            parallel: true,
        })
    }

    fn check(&self) -> Result<(), ExperimentError> {
        if !(self.current_max_m_s.is_finite() && self.current_max_m_s >= 0.0) {
            return Err(ExperimentError::InvalidArgument {
                field: "current_max_m_s",
                value: self.current_max_m_s.to_string(),
                reason: "must be finite and ≥ 0".into(),
            });
        }
        Ok(())
    }
}

/// Runs the trials `indices` of the experiment on rayon's threads (trial `k` draws from seed
/// `seed + k` only), handing each finished one to `done` (trial, wall-clock seconds, result:
/// to log it); no trial starts once `stop` is true. Returns the finished trials in the order
/// of `indices`.
///
/// # Errors
/// [`ExperimentError::InvalidArgument`] for a bad current or an index not below `trials`; a
/// trial's failure to build or run; the first error of `done`.
pub fn run_amphora_trials(
    exp: &AmphoraExperiment,
    indices: &[usize],
    stop: &(dyn Fn() -> bool + Sync),
    done: &(dyn Fn(usize, f64, &TrialResult) -> Result<(), ExperimentError> + Sync),
) -> Result<Vec<LogLine<TrialResult>>, ExperimentError> {
    exp.check()?;
    run_trials(
        exp.trials,
        indices,
        stop,
        &|k| {
            let setup = draw(exp.seed + k as u64, exp.current_max_m_s);
            run_trial(&setup, &mut seagrasp_mission::amphora::NoObserver).map(|r| r.0)
        },
        done,
    )
}

/// Runs the experiment, handing every finished trial to `on_trial` (from the worker threads,
/// in the order they finish).
///
/// # Errors
/// As [`run_experiment`].
pub fn run_experiment_with(
    exp: &AmphoraExperiment,
    on_trial: &(dyn Fn(&TrialResult) + Sync),
) -> Result<AmphoraReport, ExperimentError> {
    exp.check()?;
    let draws = setups(exp);
    let one = |s: &TrialSetup| {
        let r = run_trial(s, &mut seagrasp_mission::amphora::NoObserver).map(|r| r.0)?;
        on_trial(&r);
        Ok(r)
    };
    let results: Result<Vec<TrialResult>, ExperimentError> = if exp.parallel {
        draws.par_iter().map(one).collect()
    } else {
        draws.iter().map(one).collect()
    };
    Ok(summarise(results?))
}

/// The totals of a list of trials, in the order given (an experiment's in trial order: the
/// merge of its shards and a resumed run give the same report).
pub fn summarise(per_trial: Vec<TrialResult>) -> AmphoraReport {
    let pick = |f: &dyn Fn(&TrialResult) -> Option<f64>| -> Vec<f64> {
        per_trial.iter().filter_map(f).collect()
    };
    AmphoraReport {
        trials: per_trial.len(),
        successes: per_trial.iter().filter(|t| t.success).count(),
        collisions: per_trial.iter().map(|t| t.collisions).sum(),
        localization_error: Localization {
            position_mm: median_max(pick(&|t| t.localization_mm)),
            yaw_deg: median_max(pick(&|t| t.localization_yaw_deg)),
            world_position_mm: median_max(pick(&|t| t.localization_world_mm)),
        },
        grasp_error_mm: median_max(pick(&|t| t.grasp_error_mm)),
        time_to_grasp_s: Median {
            median: median_max(pick(&|t| t.time_to_grasp_s)).median,
        },
        per_trial,
    }
}

/// One trial of [`amphora_bench`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct AmphoraTrialBench {
    /// Seed.
    pub seed: u64,
    /// Simulated seconds.
    pub sim_time_s: f64,
    /// CPU seconds of the process (one thread).
    pub cpu_time_s: f64,
    /// Simulated over CPU time.
    pub realtime_factor_one_core: f64,
    /// Stripe frames rendered and measured.
    pub frames: usize,
    /// Whether it grasped and surfaced.
    pub success: bool,
}

/// What [`amphora_bench`] measured.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct AmphoraBench {
    /// Trials.
    pub trials: usize,
    /// Total simulated seconds.
    pub sim_time_s: f64,
    /// Total CPU seconds.
    pub cpu_time_s: f64,
    /// Simulated over CPU time, all trials.
    pub realtime_factor_one_core: f64,
    /// CPU milliseconds per stripe frame (rendering, measuring and everything else of the
    /// trial, over the frames).
    pub cpu_ms_per_frame: f64,
    /// Per trial.
    pub per_trial: Vec<AmphoraTrialBench>,
}

/// Whole amphora trials one after another on one thread (rayon's pool of one thread, so the
/// scanner's rendering runs on it too): simulated time over the process's CPU time.
///
/// # Errors
/// [`ExperimentError::InvalidArgument`] for no trials; a trial's failure to build or run.
pub fn amphora_bench(
    trials: usize,
    seed: u64,
    mut on_trial: impl FnMut(&AmphoraTrialBench),
) -> Result<AmphoraBench, ExperimentError> {
    if trials == 0 {
        return Err(ExperimentError::InvalidArgument {
            field: "trials",
            value: "0".into(),
            reason: "must be at least 1".into(),
        });
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .map_err(|e| ExperimentError::InvalidArgument {
            field: "threads",
            value: "1".into(),
            reason: e.to_string(),
        })?;
    let exp = AmphoraExperiment {
        trials,
        seed,
        ..AmphoraExperiment::default()
    };
    let mut per_trial = Vec::with_capacity(trials);
    for s in setups(&exp) {
        let cpu0 = crate::bench::process_cpu_s();
        let (r, o) = pool.install(|| run_trial(&s, &mut seagrasp_mission::amphora::NoObserver))?;
        let cpu = crate::bench::process_cpu_s() - cpu0;
        let t = AmphoraTrialBench {
            seed: s.seed,
            sim_time_s: r.sim_s,
            cpu_time_s: cpu,
            realtime_factor_one_core: r.sim_s / cpu.max(1e-9),
            frames: o.frames,
            success: r.success,
        };
        on_trial(&t);
        per_trial.push(t);
    }
    let sim: f64 = per_trial.iter().map(|t| t.sim_time_s).sum();
    let cpu: f64 = per_trial.iter().map(|t| t.cpu_time_s).sum();
    let frames: usize = per_trial.iter().map(|t| t.frames).sum();
    Ok(AmphoraBench {
        trials,
        sim_time_s: sim,
        cpu_time_s: cpu,
        realtime_factor_one_core: sim / cpu.max(1e-9),
        cpu_ms_per_frame: 1e3 * cpu / frames.max(1) as f64,
        per_trial,
    })
}
