//! Grasp planning: where SeaArm-2's jaws go so that the object lies between the open fingers
//! and no part of the arm touches the floor or the object on the way down.
//!
//! SeaArm-2 has four joints, so once the grip point is on the object and the hinge along its
//! heading nothing is left to choose: the jaws point down at whatever tilt (16–60° off the
//! vertical over the pool) the arm's geometry gives there, and one 10 cm finger then digs into
//! the floor while the palm presses on the object. The planner instead searches the joint
//! space around that first solution for the configuration with the largest **clearance**, the
//! smallest of
//! - every body of the arm ([`seagrasp_arm::bodies`]: links, palm and the open fingers as
//!   capsules, the shapes the simulator's referee judges) from the floor (the base's own link
//!   aside) and from the object's box,
//! - how far the object's box, where it lies within the fingers' reach, stays inside the open
//!   jaws (from each finger's plane), and how deep it is in them,
//!
//! while the hinge stays within [`PlannerConfig::max_misalignment_rad`] of the object's long
//! axis and the moving finger can close past where it meets the object without reaching the
//! floor (the search weighs how deep the fingers would press heavily; a plan whose fingers
//! would press deeper than [`PlannerConfig::finger_floor_allowance_m`] is refused). The
//! object is a rounded box: the estimate's position and heading, its footprint (length,
//! width) where the estimator fitted one, and an assumed height, standing on the known floor,
//! grown by [`PlannerConfig::position_margin_m`] for the estimate's error. The search is
//! centred on the IK solutions with the hinge along the object either way round (the jaws
//! turned half a turn put the other finger lower). The approach from the pre-grasp point is
//! planned too: waypoints back along the jaws' bisector and up, each checked with the jaws
//! open, and the joint-space segments between them at a few points.

use crate::MissionError;
use nalgebra::{Point3, Vector3};
use seagrasp_arm::bodies::{arm_bodies, hinge_frame, BodyGeometry, BodyKind};
use seagrasp_arm::ik::{solve_ik, IkGoal, RollGoal};
use seagrasp_arm::{forward_kinematics, ArmData, ArmModel};
use seagrasp_geometry::shapes::Obstacle;
use seagrasp_geometry::Pose;
use serde::{Deserialize, Serialize};

/// The grasp planner's settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PlannerConfig {
    /// The arm's bodies as the planner sees them (SeaArm-2's, as the simulator's referee
    /// judges them).
    #[serde(skip)]
    pub bodies: BodyGeometry,
    /// The object's box is grown by this much along its length and width for the estimate's
    /// position error, metres (seagrasp's distance RMSE is under 1 cm over 1000 trials).
    pub position_margin_m: f64,
    /// Assumed height of the object, metres, with the floor known: the simulator's fish lie
    /// on their side 1.7–2.4 cm thick, the skeletons' skulls 1–1.5 cm high.
    pub object_height_m: f64,
    /// Length and width of the object when the estimator gives no footprint, metres (the
    /// largest the case studies place: 0.22 m long, a fish a third of that wide).
    pub default_footprint_m: [f64; 2],
    /// Largest angle between the hinge and the object's long axis, radians (the simulator
    /// holds up to 25°).
    pub max_misalignment_rad: f64,
    /// Clearance beyond which more is worth nothing, metres: the search maximises the
    /// smallest clearance capped here.
    pub enough_clearance_m: f64,
    /// The least clearance a plan must have, metres; less is
    /// [`MissionError::NoClearGrasp`].
    pub min_clearance_m: f64,
    /// How close to the fingertips the object's centre may lie, metres.
    pub tip_margin_m: f64,
    /// How far along the hinge the jaws may close off the object's centre, metres.
    pub max_off_centre_m: f64,
    /// Half-widths of the joint-space search box around the first solution, radians.
    pub search_half_width_rad: [f64; 4],
    /// Grid steps of the coarse search, radians (then refined by halving).
    pub search_step_rad: [f64; 4],
    /// Height of the pre-grasp point above the grasp, metres.
    pub pregrasp_height_m: f64,
    /// How far the pre-grasp point lies back along the jaws' bisector from the grasp, metres
    /// (the approach comes in along the jaws, the object staying in the open sector).
    pub approach_m: f64,
    /// Waypoints of the descent (the pre-grasp point included, the grasp not).
    pub descent_waypoints: usize,
    /// Most IK solutions the joint-space search is centred on.
    pub max_search_centres: usize,
    /// How deep the fingers may press into the floor, metres (negative: the clearance they
    /// must keep).
    pub finger_floor_allowance_m: f64,
    /// How many of the best grid configurations are refined by the pattern search.
    pub refined_candidates: usize,
    /// How many of the best configurations are tried for a clear approach before giving up.
    pub descent_tries: usize,
    /// Search for clearance (`false`: the first IK solution as it is, with no checks; the
    /// mission before the planner, for comparison).
    pub search: bool,
}

impl Default for PlannerConfig {
    fn default() -> Self {
        Self {
            bodies: BodyGeometry::default(),
            position_margin_m: 0.0,
            object_height_m: 0.02,
            default_footprint_m: [0.22, 0.075],
            max_misalignment_rad: 0.35,
            enough_clearance_m: 0.012,
            min_clearance_m: 0.002,
            tip_margin_m: 0.005,
            max_off_centre_m: 0.03,
            search_half_width_rad: [0.4, 0.45, 0.45, 0.9],
            search_step_rad: [0.1, 0.09, 0.09, 0.15],
            pregrasp_height_m: 0.05,
            approach_m: 0.04,
            descent_waypoints: 3,
            search: true,
            refined_candidates: 16,
            finger_floor_allowance_m: 0.0,
            max_search_centres: 4,
            descent_tries: 30,
        }
    }
}

/// The object as the planner sees it: a box standing on the floor.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlanObject {
    /// Centre of the box, base frame, metres.
    pub centre_base_m: Point3<f64>,
    /// Heading of its long axis about the base's z, radians.
    pub yaw_rad: f64,
    /// Half its length, width and height, metres (margins included).
    pub half_extents_m: Vector3<f64>,
    /// Radius its edges are rounded to, metres: half its height, a stadium in section, as a
    /// fish lying on its side or a skeleton's rounded bones are.
    pub rounding_m: f64,
}

impl PlanObject {
    /// The box of an object at `position` (only x and y are used when `floor_z_m` is known)
    /// with heading `yaw_rad` and footprint `[length, width]`, grown by the margins of `cfg`.
    pub fn new(
        cfg: &PlannerConfig,
        position: Point3<f64>,
        yaw_rad: f64,
        footprint_m: Option<[f64; 2]>,
        floor_z_m: Option<f64>,
    ) -> Self {
        let [l, w] = footprint_m.unwrap_or(cfg.default_footprint_m);
        let h = cfg.object_height_m;
        let z = floor_z_m.map_or(position.z, |f| f + h / 2.0);
        Self {
            centre_base_m: Point3::new(position.x, position.y, z),
            yaw_rad,
            half_extents_m: Vector3::new(
                l / 2.0 + cfg.position_margin_m,
                w / 2.0 + cfg.position_margin_m,
                h / 2.0,
            ),
            rounding_m: h / 2.0,
        }
    }

    /// The rounded box the clearances are measured from.
    fn obstacle(&self) -> Obstacle {
        Obstacle::Box {
            world_from_box: self.pose(),
            half_extents_m: self.half_extents_m,
            rounding_m: self.rounding_m,
        }
    }

    fn pose(&self) -> Pose {
        Pose::new(self.centre_base_m.coords, Vector3::z() * self.yaw_rad)
    }
}

/// A planned grasp.
#[derive(Debug, Clone, PartialEq)]
pub struct GraspPlan {
    /// The grasp configuration, radians.
    pub q_grasp: Vec<f64>,
    /// The descent: the pre-grasp configuration first, then waypoints down to (not
    /// including) the grasp.
    pub descent: Vec<Vec<f64>>,
    /// The plan's clearance (module docs), metres.
    pub clearance_m: f64,
    /// Heading of the hinge about the base's z, radians.
    pub hinge_heading_rad: f64,
    /// How deep the fingertips would press into the floor at the grasp, over the closing
    /// down to the object, metres (negative: their clearance).
    pub finger_floor_depth_m: f64,
    /// Configurations scored.
    pub evaluated: usize,
}

/// What one configuration scores.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Score {
    /// What the search maximises: the clearance less how deep the fingers would press into
    /// the floor.
    value: f64,
    /// The smallest clearance (module docs), metres; `−∞` when the object is not between the
    /// fingers or the hinge is misaligned.
    clearance_m: f64,
    /// How deep the fingers would press into the floor, metres (0: clear).
    finger_floor_depth_m: f64,
}

/// The parts of a configuration's score.
#[derive(Debug, Clone, Copy)]
struct Measures {
    links_floor_m: f64,
    object_m: f64,
    misalignment_rad: f64,
    inside: usize,
    sector_m: f64,
    off_centre_m: f64,
    depth_m: f64,
    finger_floor_depth_m: f64,
}

/// What [`GraspPlanner::clearances`] measures.
#[derive(Debug, Clone, Copy)]
struct Clearances {
    /// Links and palm from the floor (the base's own link aside), metres.
    links_floor_m: f64,
    /// Fingers from the floor, metres.
    fingers_floor_m: f64,
    /// Every body from the object's box, metres.
    object_m: f64,
    /// The hinge frame.
    hinge: Pose,
}

/// Why a configuration does not qualify.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Reject {
    Kinematics,
    Floor,
    Object,
    Misaligned,
    NotInJaws,
    AtTheTips,
}

const REJECTS: usize = 6;

/// The planner for one arm.
#[derive(Debug, Clone)]
pub struct GraspPlanner<'a> {
    model: &'a ArmModel,
    gripper_frame: usize,
    open_rad: f64,
    floor_z_m: Option<f64>,
    cfg: &'a PlannerConfig,
}

/// Points sampled on the box's surface per axis.
const SAMPLES: [usize; 3] = [7, 5, 3];

impl<'a> GraspPlanner<'a> {
    /// A planner for `model`'s jaws at frame `gripper_frame` (frame 10 for SeaArm-2), the
    /// floor at base-frame height `floor_z_m` if known.
    pub fn new(
        model: &'a ArmModel,
        gripper_frame: usize,
        floor_z_m: Option<f64>,
        cfg: &'a PlannerConfig,
    ) -> Self {
        let open_rad = model.gripper.as_ref().map_or(0.0, |g| g.open_rad);
        Self {
            model,
            gripper_frame,
            open_rad,
            floor_z_m,
            cfg,
        }
    }

    /// Inverse kinematics: the point `grip` of the gripper frame on `target`, the hinge
    /// along `heading_rad`, the best of `seeds` (position error, then roll).
    ///
    /// # Errors
    /// [`MissionError::Unreachable`] when no seed gets within 1 cm.
    pub fn solve(
        &self,
        grip: Point3<f64>,
        heading_rad: f64,
        target: Point3<f64>,
        seeds: &[Vec<f64>],
    ) -> Result<Vec<f64>, MissionError> {
        let goal = IkGoal {
            frame: self.gripper_frame,
            point_in_frame: grip,
            target,
            axes: vec![],
            rolls: vec![RollGoal {
                about: Vector3::x(),
                hinge: Vector3::y(),
                target: Vector3::new(heading_rad.cos(), heading_rad.sin(), 0.0),
                weight: 0.1,
            }],
        };
        let cost = |s: &seagrasp_arm::ik::IkSolution| {
            s.position_error_m + 0.05 * s.roll_errors_rad.first().copied().unwrap_or(0.0)
        };
        let mut best: Option<seagrasp_arm::ik::IkSolution> = None;
        for seed in seeds {
            if let Ok(sol) = solve_ik(self.model, &goal, seed, 1.0, 1e-6, 400) {
                if best.as_ref().is_none_or(|b| cost(&sol) < cost(b)) {
                    best = Some(sol);
                }
            }
        }
        match best {
            Some(s) if s.position_error_m < 0.01 => Ok(s.q),
            Some(s) => Err(MissionError::Unreachable {
                position_error_m: s.position_error_m,
            }),
            None => Err(MissionError::Unreachable {
                position_error_m: f64::INFINITY,
            }),
        }
    }

    /// The IK seeds for a target at `target` (the base's yaw towards it, several elbow
    /// shapes).
    pub fn seeds(target: &Point3<f64>) -> Vec<Vec<f64>> {
        let aim = target.y.atan2(target.x);
        vec![
            vec![aim, 1.0, -2.0, 0.0],
            vec![aim, 0.5, -1.5, 0.0],
            vec![aim, 0.2, -1.0, 0.0],
            vec![aim, 1.2, -2.3, 1.0],
            vec![aim, 0.8, -1.8, -1.0],
        ]
    }

    /// Plans the grasp of `object`, starting from the IK solution with `grip` (a point of the
    /// gripper frame, SeaArm-2's between the fingers) on the box's centre and the hinge along
    /// its heading.
    ///
    /// # Errors
    /// [`MissionError::Unreachable`] when not even the first solution exists;
    /// [`MissionError::NoClearGrasp`] when no configuration clears by
    /// [`PlannerConfig::min_clearance_m`] or no clear descent reaches the best.
    pub fn plan(&self, object: &PlanObject, grip: Point3<f64>) -> Result<GraspPlan, MissionError> {
        let c = object.centre_base_m;
        // The hinge along the object either way: the nearer of the two headings to the base's
        // yaw towards it keeps the wrist from turning half a turn.
        let q0 = self.solve(grip, object.yaw_rad, c, &Self::seeds(&c))?;
        let mut data = ArmData::new(self.model);
        if !self.cfg.search {
            let q_pre = self.solve(
                grip,
                object.yaw_rad,
                c + Vector3::z() * self.cfg.pregrasp_height_m,
                &Self::seeds(&c),
            )?;
            return Ok(GraspPlan {
                q_grasp: q0,
                descent: vec![q_pre],
                clearance_m: f64::NAN,
                finger_floor_depth_m: f64::NAN,
                hinge_heading_rad: object.yaw_rad,
                evaluated: 1,
            });
        }
        let mut evaluated = 0usize;
        let mut rejected = [0usize; REJECTS];
        // Every qualifying configuration: (value, q, score).
        let mut found: Vec<(f64, Vec<f64>, Score)> = Vec::new();
        let mut consider =
            |q: Vec<f64>, data: &mut ArmData, found: &mut Vec<(f64, Vec<f64>, Score)>| {
                evaluated += 1;
                if !self.within_limits(&q) {
                    return None;
                }
                let s = match self.score(data, &q, object) {
                    Ok(s) => s,
                    Err(why) => {
                        rejected[why as usize] += 1;
                        return None;
                    }
                };
                // Ties (every clearance past enough): the configuration nearest the first one.
                let dist: f64 = q
                    .iter()
                    .zip(&q0)
                    .map(|(a, b)| (a - b).powi(2))
                    .sum::<f64>()
                    .sqrt();
                let value = s.value - 1e-4 * dist;
                found.push((value, q, s));
                Some(value)
            };
        // Coarse grid around the first solution.
        let (hw, st) = (self.cfg.search_half_width_rad, self.cfg.search_step_rad);
        let steps: Vec<Vec<f64>> = (0..4)
            .map(|i| {
                let n = (hw[i] / st[i]).round().max(0.0) as i64;
                (-n..=n).map(|k| k as f64 * st[i]).collect()
            })
            .collect();
        // Centres of the search: the IK solution from each seed (other elbow and wrist
        // shapes), and each with the hinge along the object the other way round (the jaws
        // turned half a turn, the other finger the lower one); distinct ones only.
        let mut centres = vec![q0.clone()];
        let add = |q: Vec<f64>, centres: &mut Vec<Vec<f64>>| {
            if centres.len() < self.cfg.max_search_centres
                && centres
                    .iter()
                    .all(|c| q.iter().zip(c).any(|(a, b)| (a - b).abs() > 0.3))
            {
                centres.push(q);
            }
        };
        for seed in Self::seeds(&c) {
            if let Ok(q) = self.solve(grip, object.yaw_rad, c, &[seed]) {
                add(q, &mut centres);
            }
        }
        for k in 0..centres.len() {
            let mut flipped = centres[k].clone();
            if let Some(q4) = flipped.get_mut(3) {
                *q4 += if *q4 > 0.0 {
                    -std::f64::consts::PI
                } else {
                    std::f64::consts::PI
                };
            }
            if let Ok(q) = self.solve(grip, object.yaw_rad + std::f64::consts::PI, c, &[flipped]) {
                add(q, &mut centres);
            }
        }
        if q0.len() == 4 {
            for centre in &centres {
                for &a in &steps[0] {
                    for &b in &steps[1] {
                        for &cc in &steps[2] {
                            for &d in &steps[3] {
                                let q = vec![
                                    centre[0] + a,
                                    centre[1] + b,
                                    centre[2] + cc,
                                    centre[3] + d,
                                ];
                                consider(q, &mut data, &mut found);
                            }
                        }
                    }
                }
            }
        } else {
            consider(q0.clone(), &mut data, &mut found);
        }
        let by_value = |a: &(f64, Vec<f64>, Score), b: &(f64, Vec<f64>, Score)| b.0.total_cmp(&a.0);
        found.sort_by(by_value);
        // Refine the best few by a pattern search, halving the steps; then take the best
        // whose descent is clear.
        let mut refined: Vec<(f64, Vec<f64>, Score)> = Vec::new();
        let starts: Vec<(f64, Vec<f64>)> = found
            .iter()
            .take(self.cfg.refined_candidates)
            .map(|(v, q, _)| (*v, q.clone()))
            .collect();
        for (mut v, mut q) in starts {
            let mut step: Vec<f64> = st.iter().map(|s| s / 2.0).collect();
            for _ in 0..4 {
                let mut improved = true;
                while improved {
                    improved = false;
                    for i in 0..q.len().min(4) {
                        for sign in [-1.0, 1.0] {
                            let mut t = q.clone();
                            t[i] += sign * step[i];
                            if let Some(tv) = consider(t.clone(), &mut data, &mut refined) {
                                if tv > v + 1e-6 {
                                    v = tv;
                                    q = t;
                                    improved = true;
                                }
                            }
                        }
                    }
                }
                step.iter_mut().for_each(|s| *s /= 2.0);
            }
        }
        found.extend(refined);
        found.sort_by(by_value);
        // The shallowest the fingers get among the configurations found, for the error.
        let deepest_best = found
            .iter()
            .map(|f| f.2.finger_floor_depth_m)
            .reduce(f64::min);
        found.retain(|f| f.2.finger_floor_depth_m <= self.cfg.finger_floor_allowance_m);
        let mut last_descent = None;
        let mut chosen = None;
        for (_, q, score) in found.iter().take(self.cfg.descent_tries) {
            match self.descent(&mut data, q, object) {
                Ok(descent) => {
                    chosen = Some((q.clone(), *score, descent));
                    break;
                }
                Err(e) => last_descent = Some(e),
            }
        }
        let Some((q_grasp, score, descent)) = chosen else {
            if let Some(e) = last_descent {
                return Err(e);
            }
            if let Some(d) = deepest_best {
                return Err(MissionError::FingersIntoFloor { depth_m: d });
            }
            let names = [
                "kinematics",
                "floor",
                "object",
                "misaligned",
                "not in the jaws",
                "at the tips",
            ];
            let why = names
                .iter()
                .zip(rejected)
                .filter(|(_, n)| *n > 0)
                .map(|(name, n)| format!("{name} {n}"))
                .collect::<Vec<_>>()
                .join(", ");
            return Err(MissionError::NoClearGrasp {
                clearance_m: f64::NEG_INFINITY,
                evaluated,
                why,
            });
        };
        forward_kinematics(self.model, &mut data, &q_grasp, self.open_rad).map_err(control)?;
        let hinge = hinge_frame(self.model, data.frames()).unwrap_or_else(Pose::identity);
        let axis = hinge.rotation * Vector3::z();
        Ok(GraspPlan {
            q_grasp,
            descent,
            clearance_m: score.clearance_m,
            finger_floor_depth_m: score.finger_floor_depth_m,
            hinge_heading_rad: axis.y.atan2(axis.x),
            evaluated,
        })
    }

    fn within_limits(&self, q: &[f64]) -> bool {
        q.iter()
            .zip(&self.model.joints)
            .all(|(v, j)| *v >= j.lower_rad && *v <= j.upper_rad)
    }

    /// Clearances of the arm at `q` with the jaws at `opening` (module docs): from the floor
    /// and from the object's box (`None` if FK fails).
    fn clearances(
        &self,
        data: &mut ArmData,
        q: &[f64],
        opening: f64,
        object: &Obstacle,
    ) -> Option<Clearances> {
        forward_kinematics(self.model, data, q, opening).ok()?;
        let bodies = arm_bodies(
            self.model,
            data.frames(),
            &Pose::identity(),
            Some(opening),
            &self.cfg.bodies,
        );
        let floor = self.floor_z_m.map(|f| Obstacle::HalfSpace {
            normal: Vector3::z(),
            offset_m: f,
        });
        let mut out = Clearances {
            links_floor_m: f64::INFINITY,
            fingers_floor_m: f64::INFINITY,
            object_m: f64::INFINITY,
            hinge: hinge_frame(self.model, data.frames())?,
        };
        for b in &bodies {
            for c in &b.capsules {
                if let Some(f) = &floor {
                    if b.kind.is_finger() {
                        out.fingers_floor_m = out.fingers_floor_m.min(-f.depth(c));
                    } else if b.kind != BodyKind::Link(1) {
                        out.links_floor_m = out.links_floor_m.min(-f.depth(c));
                    }
                }
                out.object_m = out.object_m.min(-object.depth(c));
            }
        }
        Some(out)
    }

    /// Everything the score of configuration `q` is made of (module docs), `None` if the
    /// kinematics fail.
    /// Stops at the first hard limit missed (the rest of the measures then unset: infinite
    /// or zero).
    fn measure(&self, data: &mut ArmData, q: &[f64], object: &PlanObject) -> Option<Measures> {
        let obstacle = object.obstacle();
        let cl = self.clearances(data, q, self.open_rad, &obstacle)?;
        let hinge = cl.hinge;
        // Alignment, as the simulator judges it: the object's long axis in the gripper frame,
        // projected onto the plane normal to the approach (x), against the hinge (y).
        let gripper = data.frame(self.gripper_frame).ok()?;
        let long = gripper.rotation.inverse()
            * Vector3::new(object.yaw_rad.cos(), object.yaw_rad.sin(), 0.0);
        let misalignment_rad = Vector3::new(0.0, long.y, long.z)
            .try_normalize(1e-9)
            .map_or(std::f64::consts::FRAC_PI_2, |d| d.y.abs().min(1.0).acos());
        let mut m = Measures {
            links_floor_m: cl.links_floor_m,
            object_m: cl.object_m,
            misalignment_rad,
            inside: 0,
            sector_m: f64::NEG_INFINITY,
            off_centre_m: f64::INFINITY,
            depth_m: f64::NEG_INFINITY,
            finger_floor_depth_m: f64::INFINITY,
        };
        let min = self.cfg.min_clearance_m;
        if m.links_floor_m < min
            || m.object_m < min
            || m.misalignment_rad > self.cfg.max_misalignment_rad
        {
            return Some(m);
        }
        // The object in the jaws: every sampled surface point in the fingers' reach must lie
        // in the open sector, clear of both fingers' planes. The rounded box is its core box
        // grown by the rounding: sample the core's surface; the shape's distance from a plane
        // is the core's less the rounding.
        let bodies = &self.cfg.bodies;
        let h_from_obj = hinge.inverse() * object.pose();
        let rounding = object.rounding_m.clamp(0.0, object.half_extents_m.min());
        let e = object.half_extents_m.add_scalar(-rounding);
        let (g, half_t) = (self.open_rad, bodies.finger_thickness_m / 2.0 + rounding);
        let (sg, cg) = g.sin_cos();
        let mut inside = 0usize;
        let mut sector = f64::INFINITY;
        let mut phi_lo = f64::INFINITY;
        let mut phi_hi = f64::NEG_INFINITY;
        for i in 0..SAMPLES[0] {
            for j in 0..SAMPLES[1] {
                for k in 0..SAMPLES[2] {
                    let f = |n: usize, m: usize| 2.0 * n as f64 / (m - 1) as f64 - 1.0;
                    let (u, v, w) = (f(i, SAMPLES[0]), f(j, SAMPLES[1]), f(k, SAMPLES[2]));
                    // Surface points only.
                    if u.abs() < 1.0 && v.abs() < 1.0 && w.abs() < 1.0 {
                        continue;
                    }
                    let p = h_from_obj * Point3::new(u * e.x, v * e.y, w * e.z);
                    let r = p.x.hypot(p.y);
                    if p.z.abs() > bodies.finger_width_m / 2.0 || r > bodies.finger_length_m {
                        continue;
                    }
                    // Signed distances from the fixed finger's plane (y = 0) and the moving
                    // one's (x sin g − y cos g = 0), positive inside the jaws.
                    let d_fixed = p.y - half_t;
                    let d_moving = p.x * sg - p.y * cg - half_t;
                    sector = sector.min(d_fixed).min(d_moving);
                    let phi = p.y.atan2(p.x);
                    phi_lo = phi_lo.min(phi);
                    phi_hi = phi_hi.max(phi);
                    inside += 1;
                }
            }
        }
        let c = h_from_obj * Point3::origin();
        m.inside = inside;
        m.sector_m = sector;
        m.off_centre_m = c.z.abs();
        m.depth_m = bodies.finger_length_m - self.cfg.tip_margin_m - c.x.hypot(c.y);
        if inside == 0
            || sector < min
            || m.off_centre_m > self.cfg.max_off_centre_m
            || m.depth_m < min
        {
            return Some(m);
        }
        // How deep the fingers would press into the floor, over the closing sweep down to
        // where the moving finger meets the object (near φ_hi − max(φ_lo, 0)).
        let contact = if inside > 0 {
            (phi_hi - phi_lo.max(0.0)).max(0.0)
        } else {
            0.0
        };
        let mut finger_depth = -cl.fingers_floor_m;
        let mut phi = g;
        while phi > contact {
            phi = (phi - 0.05).max(contact);
            let c = self.clearances(data, q, phi, &obstacle)?;
            finger_depth = finger_depth.max(-c.fingers_floor_m);
        }
        m.finger_floor_depth_m = finger_depth;
        Some(m)
    }

    /// The score of the grasp configuration `q` (module docs), or why it does not qualify.
    fn score(&self, data: &mut ArmData, q: &[f64], object: &PlanObject) -> Result<Score, Reject> {
        let m = self.measure(data, q, object).ok_or(Reject::Kinematics)?;
        let min = self.cfg.min_clearance_m;
        if m.links_floor_m < min {
            return Err(Reject::Floor);
        }
        if m.object_m < min {
            return Err(Reject::Object);
        }
        if m.misalignment_rad > self.cfg.max_misalignment_rad {
            return Err(Reject::Misaligned);
        }
        if m.inside == 0 || m.sector_m < min || m.off_centre_m > self.cfg.max_off_centre_m {
            return Err(Reject::NotInJaws);
        }
        if m.depth_m < min {
            return Err(Reject::AtTheTips);
        }
        if !m.finger_floor_depth_m.is_finite() {
            return Err(Reject::Kinematics);
        }
        let clearance = m
            .links_floor_m
            .min(m.object_m)
            .min(m.sector_m)
            .min(m.depth_m)
            .min(self.cfg.enough_clearance_m);
        Ok(Score {
            // The fingers pressing into the floor (or within the least clearance of it) cost
            // three times what they press: the search climbs out of the floor first.
            value: clearance - 10.0 * (m.finger_floor_depth_m + min).max(0.0),
            clearance_m: clearance,
            finger_floor_depth_m: m.finger_floor_depth_m,
        })
    }

    /// The descent onto `q_grasp`: waypoints with the object's centre fixed in the gripper
    /// frame, raised by fractions of the pre-grasp height (the highest first), each and the
    /// joint-space segments between them clear of floor and object with the jaws open.
    fn descent(
        &self,
        data: &mut ArmData,
        q_grasp: &[f64],
        object: &PlanObject,
    ) -> Result<Vec<Vec<f64>>, MissionError> {
        forward_kinematics(self.model, data, q_grasp, self.open_rad).map_err(control)?;
        let frame = *data.frame(self.gripper_frame).map_err(control)?;
        let grip = frame.inverse() * object.centre_base_m;
        // Back out along the jaws' bisector (frame 10's x), then up: the object stays in the
        // open sector all the way in.
        let approach = frame.rotation * Vector3::x();
        let hinge = hinge_frame(self.model, data.frames()).unwrap_or_else(Pose::identity);
        let axis = hinge.rotation * Vector3::z();
        let heading = axis.y.atan2(axis.x);
        let obstacle = object.obstacle();
        let n = self.cfg.descent_waypoints.max(1);
        let mut path: Vec<Vec<f64>> = Vec::with_capacity(n);
        let mut next = q_grasp.to_vec();
        for k in 1..=n {
            let f = k as f64 / n as f64;
            let target = object.centre_base_m
                + (Vector3::z() * self.cfg.pregrasp_height_m - approach * self.cfg.approach_m) * f;
            let q = self.solve(grip, heading, target, &[next.clone()])?;
            // The segment from this waypoint to the one nearer the grasp.
            for s in 0..=4 {
                let t = f64::from(s) / 4.0;
                let p: Vec<f64> = q.iter().zip(&next).map(|(a, b)| a + t * (b - a)).collect();
                let Some(cl) = self.clearances(data, &p, self.open_rad, &obstacle) else {
                    return Err(MissionError::NoClearGrasp {
                        clearance_m: f64::NEG_INFINITY,
                        evaluated: 0,
                        why: "the approach's kinematics failed".into(),
                    });
                };
                let c = cl.links_floor_m.min(cl.object_m);
                if c < 0.0 {
                    return Err(MissionError::NoClearGrasp {
                        clearance_m: c,
                        evaluated: 0,
                        why: format!(
                            "the approach touches {:.0} mm before the grasp",
                            1e3 * self.cfg.pregrasp_height_m.hypot(self.cfg.approach_m)
                                * (f - t / n as f64)
                        ),
                    });
                }
            }
            path.push(q.clone());
            next = q;
        }
        path.reverse();
        Ok(path)
    }
}

fn control(e: seagrasp_arm::ArmError) -> MissionError {
    MissionError::Control {
        source: Box::new(e),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    const FLOOR: f64 = -0.01;

    fn plan_for(
        x: f64,
        y: f64,
        yaw: f64,
        width: f64,
    ) -> (PlannerConfig, PlanObject, Result<GraspPlan, MissionError>) {
        let model = ArmModel::seaarm2();
        let cfg = PlannerConfig::default();
        let object = PlanObject::new(
            &cfg,
            Point3::new(x, y, 0.05),
            yaw,
            Some([0.18, width]),
            Some(FLOOR),
        );
        let planner = GraspPlanner::new(&model, 10, Some(FLOOR), &cfg);
        let plan = planner.plan(&object, Point3::new(0.04, 0.0, 0.0));
        (cfg, object, plan)
    }

    /// Checks a plan's claims from first principles: forward kinematics, the arm's bodies,
    /// each capsule's distance from the floor plane and from the object's rounded box, the
    /// object's centre in the jaws' sector and the hinge along the object.
    fn verify(cfg: &PlannerConfig, object: &PlanObject, plan: &GraspPlan) {
        let model = ArmModel::seaarm2();
        let open = model.gripper.as_ref().unwrap().open_rad;
        let mut data = ArmData::new(&model);
        forward_kinematics(&model, &mut data, &plan.q_grasp, open).unwrap();
        let bodies = arm_bodies(
            &model,
            data.frames(),
            &Pose::identity(),
            Some(open),
            &cfg.bodies,
        );
        let obstacle = object.obstacle();
        for b in &bodies {
            for c in &b.capsules {
                let low = c.a.z.min(c.b.z) - c.radius_m;
                if b.kind != BodyKind::Link(1) {
                    assert!(
                        low - FLOOR >= cfg.min_clearance_m - 1e-9 || b.kind.is_finger(),
                        "{:?} at {low}",
                        b.kind
                    );
                }
                if b.kind.is_finger() {
                    assert!(
                        FLOOR - low <= cfg.finger_floor_allowance_m + 1e-9,
                        "{:?} {low}",
                        b.kind
                    );
                }
                assert!(
                    -obstacle.depth(c) >= cfg.min_clearance_m - 1e-9,
                    "{:?} touches the object",
                    b.kind
                );
            }
        }
        // The object's centre lies between the fingers, within their length.
        let hinge = hinge_frame(&model, data.frames()).unwrap();
        let c = hinge.inverse() * object.centre_base_m;
        let phi = c.y.atan2(c.x);
        assert!(phi > 0.0 && phi < open, "centre at {phi} rad in the jaws");
        assert!(c.x.hypot(c.y) < cfg.bodies.finger_length_m);
        assert!(c.z.abs() <= cfg.max_off_centre_m + 1e-12);
        // The hinge along the object, within the limit (3-D angle bounds the projected one
        // from above only loosely, so the plan's own heading is checked against the yaw).
        let axis = hinge.rotation * Vector3::z();
        let d = (axis.y.atan2(axis.x) - object.yaw_rad).rem_euclid(PI);
        assert!(d.min(PI - d) < 0.6, "hinge heading off by {d}");
        // The descent ends where the grasp begins, from above.
        assert!(!plan.descent.is_empty());
        forward_kinematics(&model, &mut data, &plan.descent[0], open).unwrap();
        let pre = data.frame(10).unwrap().translation.z;
        forward_kinematics(&model, &mut data, &plan.q_grasp, open).unwrap();
        assert!(pre > data.frame(10).unwrap().translation.z + 0.02);
    }

    #[test]
    fn every_plan_clears_floor_and_fish_and_refusals_say_why() {
        let mut planned = 0;
        for (x, y, yaw) in [
            (0.30, 0.0, 0.0),
            (0.33, 0.05, 0.8),
            (0.28, -0.05, -0.3),
            (0.31, 0.06, -1.0),
            (0.37, -0.03, 0.3),
        ] {
            let (cfg, object, plan) = plan_for(x, y, yaw, 0.05);
            match plan {
                Ok(plan) => {
                    assert!(plan.clearance_m >= cfg.min_clearance_m);
                    assert!(plan.finger_floor_depth_m <= cfg.finger_floor_allowance_m);
                    verify(&cfg, &object, &plan);
                    planned += 1;
                }
                Err(MissionError::FingersIntoFloor { depth_m }) => assert!(depth_m > 0.0),
                // The approach along the jaws out of reach: also a refusal with its reason.
                Err(MissionError::Unreachable { position_error_m }) => {
                    assert!(position_error_m >= 0.01)
                }
                Err(e) => panic!("({x}, {y}, {yaw}): {e}"),
            }
        }
        // Fish lying along the arm's reach, or nearly: most get a clear grasp.
        assert!(planned >= 3, "{planned} of 5 planned");
    }

    #[test]
    fn a_wide_fish_across_the_reach_is_refused_with_the_reason() {
        // Across the arm's reach at 0.34 m, 8 cm wide: the jaws would have to press a finger
        // into the floor (or touch the fish): an error, never a plan that collides.
        let (_, _, plan) = plan_for(0.342, 0.003, 2.44, 0.079);
        match plan {
            Err(MissionError::FingersIntoFloor { depth_m }) => assert!(depth_m > 0.0),
            Err(MissionError::NoClearGrasp { .. }) => {}
            other => panic!("expected a refusal, got {other:?}"),
        }
    }

    #[test]
    fn without_the_search_the_plan_is_the_first_ik_solution() {
        let model = ArmModel::seaarm2();
        let cfg = PlannerConfig {
            search: false,
            ..PlannerConfig::default()
        };
        let object = PlanObject::new(&cfg, Point3::new(0.3, 0.0, 0.0), 0.0, None, Some(FLOOR));
        let planner = GraspPlanner::new(&model, 10, Some(FLOOR), &cfg);
        let grip = Point3::new(0.04, 0.0, 0.0);
        let plan = planner.plan(&object, grip).unwrap();
        let mut data = ArmData::new(&model);
        forward_kinematics(&model, &mut data, &plan.q_grasp, 1.05).unwrap();
        let p = data.frame(10).unwrap() * grip;
        assert!((p - object.centre_base_m).norm() < 0.01);
        assert_eq!(plan.evaluated, 1);
    }

    #[test]
    fn the_object_box_stands_on_the_floor_with_its_margins() {
        let cfg = PlannerConfig::default();
        let o = PlanObject::new(
            &cfg,
            Point3::new(0.3, 0.1, 0.2),
            0.5,
            Some([0.2, 0.06]),
            Some(FLOOR),
        );
        assert!((o.centre_base_m.z - (FLOOR + cfg.object_height_m / 2.0)).abs() < 1e-12);
        assert!((o.half_extents_m.x - (0.1 + cfg.position_margin_m)).abs() < 1e-12);
        assert!((o.half_extents_m.y - (0.03 + cfg.position_margin_m)).abs() < 1e-12);
        assert!((o.rounding_m - cfg.object_height_m / 2.0).abs() < 1e-12);
        // Unknown floor: the estimate's height stands.
        let o = PlanObject::new(&cfg, Point3::new(0.3, 0.1, 0.2), 0.5, None, None);
        assert_eq!(o.centre_base_m.z, 0.2);
        assert!(
            (o.half_extents_m.x - (cfg.default_footprint_m[0] / 2.0 + cfg.position_margin_m)).abs()
                < 1e-12
        );
    }
}
