//! The parameters of the whole grasp mission.

use serde::Serialize;

/// Parameters of the whole mission.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct GraspConfig {
    /// Base and Search parameters (base pose, sweep, rates).
    pub search: crate::SearchConfig,
    /// Consecutive frames a track must be seen before Search locks on it.
    pub lock_frames: usize,
    /// Only lock on this label (`None`: any).
    pub target_label: Option<String>,
    /// Search the whole preset interval and log every object (Table IV's second option), then
    /// turn back to the first one logged; `false` locks on the first object seen.
    pub sweep_all: bool,
    /// Centring tolerance, pixels.
    pub centre_tolerance_px: f64,
    /// Centring gain, 1/s.
    pub centre_gain_per_s: f64,
    /// Standing still before sampling, seconds. The mission does not use the camera while
    /// the arm settles: no frames are captured or perceived then (unless
    /// `capture_when_blind`), and sampling starts with the first frame after it.
    pub settle_s: f64,
    /// Frames whose median box makes one sample.
    pub frames_per_sample: usize,
    /// Step along the optical axis between samples, metres.
    pub step_m: f64,
    /// Approach speed, m/s.
    pub approach_speed_m_s: f64,
    /// Most samples in Distance.
    pub max_steps: usize,
    /// Stop approaching when the box fills this fraction of the image width or height.
    pub fill_fraction: f64,
    /// Stop approaching when the estimated distance is below this, metres.
    pub stop_distance_m: f64,
    /// DLS damping λ of Eq. (19).
    pub damping: f64,
    /// Weight of the zero-lateral-speed rows of the approach task.
    pub lateral_weight: f64,
    /// A step towards the object ends when its box comes this close to the image border,
    /// pixels (samples need the whole object in view, 2 px clear of the border).
    pub step_border_margin_px: f64,
    /// Back away (when the object fills the view before there are enough samples) by rising
    /// straight up rather than retreating along the optical axis. Off by default: SeaArm-2
    /// folded at its base position can rarely rise either, and the damped least-squares
    /// solution then slides the camera sideways, which changes the view rather than the depth
    /// (on the seven hardest of 200 randomised trials it rescued two grasps but lost one of
    /// the mission tests' five poses).
    pub rise_to_back_away: bool,
    /// With both ways along the optical axis blocked (the object fills the view when the arm
    /// approaches, and the folded arm cannot back away), the camera steps sideways (along the
    /// image's u axis, centring the object) by this much, metres, for a baseline across the
    /// line of sight. The sample after it counts only if the camera moved at least 2.5 cm: a
    /// shorter slide gives too little parallax for a near object (case study 2, seed 8, trial
    /// 8: a 2.4 cm slide at 0.26 m put seagrasp's estimate at 0.45 m, 19 cm out; with this
    /// step at 5 cm the camera moves 6.5 cm and the estimate is 7 cm out). 5 cm from case study
    /// 2's seeds 1–10: at 6.5 cm and more seed 3's trial 6 loses its object from view, at 3 cm
    /// seed 8's trial 8 is 10 cm out, and stopping the step where the box nears the border did
    /// worse than both.
    pub sideways_step_m: f64,
    /// Weight of the centring (pan/tilt) rows while stepping along the axis (1 while centring
    /// at a stop); see [`TwistWeights::turn`](crate::servo::TwistWeights::turn).
    pub step_turn_weight: f64,
    /// The point between the jaws that goes to the object, in frame 10, metres (4 cm beyond
    /// frame 10 along the bisector: 8 cm from the hinge, where the open jaws are 8 cm apart,
    /// as deep as an object a few centimetres wide can sit and stay within the 10 cm fingers;
    /// the wider gap there absorbs more of the position estimate's error than 7 cm from the
    /// hinge did: 40/43 grasps against 37/43 on the first 43 trials of `experiment grasp
    /// --seed 11 --turbidity-max 0.6`).
    pub grip_point_m: [f64; 3],
    /// The grasp planner: where the jaws go so that nothing of the arm touches the floor or
    /// the object ([`super::GraspPlanner`]; the pre-grasp height is its).
    pub planner: super::PlannerConfig,
    /// PWM duty closing the gripper (caps the force at this fraction of stall).
    pub grip_duty: f64,
    /// Deposit configuration, radians.
    pub deposit_q_rad: Vec<f64>,
    /// Joint-space move gain, 1/s, and its tolerance, radians.
    pub move_gain_per_s: f64,
    /// End the mission after Distance (case study 1: estimation only).
    pub stop_after_distance: bool,
    /// Tolerance of joint-space moves, radians.
    pub move_tolerance_rad: f64,
    /// Where the floor the objects lie on is, as the base frame's z, metres, if the mission
    /// knows it (`None`: no height check). SeaArm-2 stands on a 1 cm steel plate on the pool
    /// floor (`seagrasp-sim`'s `Scene::empty`), so −0.01 m.
    pub floor_z_m: Option<f64>,
    /// Height of an object's centre above the floor, metres, and the largest distance of the
    /// estimate's height from it that the mission grasps on. Paper 1's objects are a few
    /// centimetres tall (the simulator's fish 3–4 cm, skeletons about 2 cm): centre 1.5 cm up.
    /// 3 cm: on `experiment grasp --seed 5151`'s first 50 fault-free trials the estimate's
    /// height error was within −34…+27 mm, mostly ±11 mm (all grasped; at 3 cm one of them looks
    /// again and grasps); under `--faults all` the misses were 32–112 mm off. With the check at
    /// 4 cm, `--faults all` grasped 42 of those 50 trials; at 3 cm, 46.
    pub object_centre_height_m: f64,
    /// See [`Self::object_centre_height_m`], metres.
    pub max_height_error_m: f64,
    /// Largest standard deviation of the estimated position along any base axis that the
    /// mission grasps on, metres (from the estimator's covariance, where it has one); more
    /// sends it back for a fresh look, or aborts. 8 cm: at 2 cm, 7 of `experiment grasp --seed
    /// 5151`'s first 200 fault-free trials aborted (their standard deviations 25–47 mm: the
    /// covariance scaled by the residuals is pessimistic along the line of sight), and those
    /// trials grasp without the gate; at 5 cm the mission tests' fish at (0.28, −0.08) m, seen
    /// from two stops only, aborted at 57 mm and grasps without it. Depth errors show in the
    /// height check (`max_height_error_m`) first; this catches fits with no depth at all.
    pub max_position_std_m: f64,
    /// A view's heading more than this from the views' axial mean is an outlier (a false
    /// positive or a box that took in something else), radians.
    pub heading_outlier_rad: f64,
    /// Least agreement of the kept headings (mean resultant length of their doubled angles,
    /// 1 when all agree) and least fraction of the views kept, to grasp on the heading.
    pub min_heading_agreement: f64,
    /// Largest shift of the object's box centre, relative to the estimate's projection, between
    /// the last sample and a fresh look after Distance, pixels: more means the object moved
    /// (see `trust` in the mission's Grasp docs).
    pub max_reprojection_px: f64,
    /// Fresh looks (back to Base, Search and Distance) before giving up.
    pub max_reobservations: usize,
    /// Longest wait for the gripper to open before the descent, seconds.
    pub gripper_open_timeout_s: f64,
    /// Capture and perceive frames in the modes and phases that do not use the camera (Base,
    /// Grasp, Retrieve, and the settling before each Distance sample), for a log or a live
    /// view; `false` saves the rendering and detection time.
    pub capture_when_blind: bool,
}

impl Default for GraspConfig {
    fn default() -> Self {
        Self {
            search: crate::SearchConfig::default(),
            lock_frames: 3,
            target_label: None,
            sweep_all: false,
            centre_tolerance_px: 10.0,
            centre_gain_per_s: 1.2,
            settle_s: 0.4,
            frames_per_sample: 3,
            step_m: 0.03,
            approach_speed_m_s: 0.04,
            max_steps: 8,
            fill_fraction: 0.8,
            stop_distance_m: 0.15,
            damping: 1e-4,
            lateral_weight: 0.3,
            rise_to_back_away: false,
            step_border_margin_px: 12.0,
            step_turn_weight: 0.3,
            sideways_step_m: 0.05,
            grip_point_m: [0.04, 0.0, 0.0],
            planner: super::PlannerConfig::default(),
            grip_duty: 0.4,
            deposit_q_rad: vec![1.4, 1.35, -1.85, 0.0],
            move_gain_per_s: 2.0,
            stop_after_distance: false,
            move_tolerance_rad: 0.01,
            capture_when_blind: false,
            max_position_std_m: 0.08,
            floor_z_m: Some(-0.01),
            object_centre_height_m: 0.015,
            max_height_error_m: 0.03,
            heading_outlier_rad: 0.5,
            min_heading_agreement: 0.6,
            max_reprojection_px: 30.0,
            max_reobservations: 2,
            gripper_open_timeout_s: 30.0,
        }
    }
}
