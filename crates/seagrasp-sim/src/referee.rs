//! The referee of [`crate::SimWorld`]: every command the simulator receives and every physics
//! step it takes, judged on ground truth (the papers' motion capture). It only observes: a
//! mission never reads it and nothing it records changes what the simulator does.
//!
//! ## Commands
//! Every joint-velocity command ([`seagrasp_hal::ArmDriver::command_velocities`]) is checked
//! joint by joint: each value must be finite and within the joint's velocity limit
//! ([`seagrasp_arm::JointSpec::max_velocity_rad_s`]; SeaArm-2's 0.6 rad/s for q1–q3 and
//! 1.0 rad/s for q4 are seagrasp's assumptions, the paper gives none, see
//! [`seagrasp_arm::ArmModel::seaarm2`]) up to a relative tolerance of
//! [`RefereeConfig::velocity_tolerance`] (default 1e-9: a controller that scales its output to
//! the limit lands on it up to rounding). A command with a non-finite value is refused by the
//! simulator (the HAL's `NonFinite` error; the previous command stays in force, nothing
//! non-finite is integrated); a too-fast one is clamped to the limit, as a servo would. Either
//! way it is **one invalid command**, recorded with the first offending joint. A gripper PWM
//! duty that is not finite or outside [−1, 1] is refused and counted likewise (joint
//! `"gripper"`). After every physics step each true joint position must lie within its limits
//! (± [`RefereeConfig::joint_tolerance_rad`]); the simulated servos stop at the limits, so this
//! guards the simulator itself; a joint leaving its range counts once per excursion.
//!
//! ## Collisions
//! SeaArm-2 as capsules, the way the planner sees an arm and the mission's grasp planner plans
//! with ([`seagrasp_arm::bodies`]: one capsule between consecutive distinct DH frame origins
//! from frame 0 up to the gripper row's frame, radius [`RefereeConfig::link_radius_m`], 0.03 m,
//! the radius `seagrasp-experiments`' SeaArm-2 planning problem gives every link; `palm` from
//! there to the hinge, [`crate::grasp`]'s hinge frame H; each finger, `fixed finger` and
//! `moving finger`, a plate from the hinge to [`crate::grasp::JawGeometry::finger_length_m`]
//! along its polar angle in H, 0 and the opening angle, `finger_width_m` wide along the hinge
//! and [`RefereeConfig::finger_thickness_m`] thick, as three capsules of half that thickness).
//!
//! Obstacles: the pool's floor (`z = 0`) and its four walls (planes), and every scene object:
//! its mesh's bounding box is the broad phase, and a capsule that enters the box is judged on
//! the mesh itself (the capsule's radius less its axis' distance from the nearest triangle,
//! [`seagrasp_geometry::shapes::capsule_mesh_depth`]), plus its markers (spheres).
//! Penetration depth of a capsule: its radius minus the distance of its axis from the
//! obstacle; depth > 0 is contact: a capsule of radius r whose lowest point is 1 mm above the
//! floor is not in contact, 1 mm below it is, 1 mm deep.
//!
//! A **collision** is a contact episode: a body entering contact with an obstacle counts once,
//! until it leaves it; its record keeps the largest depth of the episode. Not collisions:
//! - `link 1` (from frame 0 along the base's axis) against the floor: the base stands on its
//!   plate on the floor;
//! - a finger against the grasp target: an episode that begins while the gripper is closing
//!   (PWM duty > 0) on the object the current grasp attempt judged
//!   ([`crate::world::GraspAttempt::object`]) or while the gripper holds that object, between
//!   either finger and that object, is allowed for its whole duration (until they part: the
//!   released object drops straight to the floor from between the fingers);
//! - the links and the palm against a held object (it is carried by the gripper).
//!
//! A finger or the palm touching the target *before* closing, or a finger touching the floor
//! at any time, is a collision. Self-collision between links is not judged.

pub use seagrasp_geometry::shapes::{segment_point_distance, Capsule as BodyCapsule, Obstacle};
use serde::{Deserialize, Serialize};

/// How the referee judges (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RefereeConfig {
    /// Radius of every link capsule and the palm, metres.
    pub link_radius_m: f64,
    /// Thickness of each finger plate, metres (seagrasp's assumption: the jaws' geometry gives
    /// only their length and width).
    pub finger_thickness_m: f64,
    /// Relative tolerance on a velocity limit: `|q̇| ≤ (1 + tol) · limit` passes.
    pub velocity_tolerance: f64,
    /// Tolerance on a joint limit, radians.
    pub joint_tolerance_rad: f64,
    /// How many invalid commands and collisions are kept as examples (the counts go on).
    pub max_examples: usize,
}

impl Default for RefereeConfig {
    fn default() -> Self {
        Self {
            link_radius_m: 0.03,
            finger_thickness_m: 0.006,
            velocity_tolerance: 1e-9,
            joint_tolerance_rad: 1e-9,
            max_examples: 5,
        }
    }
}

/// Why a command (or a joint) was judged invalid.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
#[non_exhaustive]
pub enum InvalidReason {
    /// A NaN or infinite value (refused by the simulator).
    NonFinite,
    /// Faster than the joint's velocity limit (clamped by the simulator).
    TooFast,
    /// A command with the wrong number of joints (refused).
    WrongLength,
    /// A gripper PWM duty outside [−1, 1] (refused).
    DutyOutOfRange,
    /// The joint's true position left its limits after a physics step.
    JointLimit,
}

/// One invalid command (or joint excursion).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct InvalidCommand {
    /// Simulated time, seconds.
    pub t_s: f64,
    /// The joint's name (`"gripper"` for the PWM; `"arm"` for a wrong length).
    pub joint: String,
    /// The offending value (rad/s, rad, the duty, or the length given).
    pub value: f64,
    /// The limit it broke (rad/s, rad, 1 for the duty, the arm's joint count).
    pub limit: f64,
    /// Why.
    pub reason: InvalidReason,
}

/// One collision: a contact episode between a body of the arm and an obstacle.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Collision {
    /// Simulated time the contact began, seconds.
    pub t_s: f64,
    /// The arm's body: `"link k"`, `"palm"`, `"fixed finger"`, `"moving finger"`.
    pub link: String,
    /// What it touched: `"floor"`, `"wall x-"` (…`x+`, `y-`, `y+`) or an object's name.
    pub what: String,
    /// Largest penetration depth over the episode so far, metres.
    pub depth_m: f64,
}

/// The referee's totals and first examples.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct RefereeReport {
    /// Invalid commands (and joint excursions).
    pub invalid_commands: usize,
    /// The first few of them.
    pub invalid_command_examples: Vec<InvalidCommand>,
    /// Collisions (contact episodes, allowed ones excluded).
    pub collisions: usize,
    /// The first few of them.
    pub collision_examples: Vec<Collision>,
}

/// A contact this step: (body label, obstacle label, depth, allowed if it begins now).
pub(crate) type ContactNow = (String, String, f64, bool);

/// The referee's running state.
#[derive(Debug, Clone, Default)]
pub(crate) struct RefereeState {
    pub config: RefereeConfig,
    pub report: RefereeReport,
    /// Contacts in progress: (body, obstacle, allowed, index into the examples if kept).
    touching: Vec<(String, String, bool, Option<usize>)>,
    /// Joints out of their limits at the last step.
    out_of_limits: Vec<bool>,
}

impl RefereeState {
    pub(crate) fn new(config: RefereeConfig) -> Self {
        Self {
            config,
            ..Self::default()
        }
    }

    /// Counts one invalid command.
    pub(crate) fn invalid(&mut self, c: InvalidCommand) {
        self.report.invalid_commands += 1;
        if self.report.invalid_command_examples.len() < self.config.max_examples {
            self.report.invalid_command_examples.push(c);
        }
    }

    /// Judges the true joint positions after a step.
    pub(crate) fn joints(&mut self, t_s: f64, q: &[f64], joints: &[seagrasp_arm::JointSpec]) {
        self.out_of_limits.resize(q.len(), false);
        let tol = self.config.joint_tolerance_rad;
        for (i, (v, j)) in q.iter().zip(joints).enumerate() {
            let (out, limit) = if *v < j.lower_rad - tol {
                (true, j.lower_rad)
            } else if *v > j.upper_rad + tol || !v.is_finite() {
                (true, j.upper_rad)
            } else {
                (false, 0.0)
            };
            if out && !self.out_of_limits[i] {
                self.invalid(InvalidCommand {
                    t_s,
                    joint: j.name.clone(),
                    value: *v,
                    limit,
                    reason: InvalidReason::JointLimit,
                });
            }
            self.out_of_limits[i] = out;
        }
    }

    /// Takes this step's contacts: new episodes that are not allowed are collisions.
    pub(crate) fn contacts(&mut self, t_s: f64, now: Vec<ContactNow>) {
        let mut next = Vec::with_capacity(now.len());
        for (body, what, depth, allowed_now) in now {
            let previous = self
                .touching
                .iter()
                .find(|(b, w, _, _)| *b == body && *w == what)
                .cloned();
            let (allowed, example) = match previous {
                Some((_, _, allowed, example)) => {
                    if let Some(e) = example.and_then(|i| self.report.collision_examples.get_mut(i))
                    {
                        e.depth_m = e.depth_m.max(depth);
                    }
                    (allowed, example)
                }
                None if allowed_now => (true, None),
                None => {
                    self.report.collisions += 1;
                    let example = (self.report.collision_examples.len() < self.config.max_examples)
                        .then(|| {
                            self.report.collision_examples.push(Collision {
                                t_s,
                                link: body.clone(),
                                what: what.clone(),
                                depth_m: depth,
                            });
                            self.report.collision_examples.len() - 1
                        });
                    (false, example)
                }
            };
            next.push((body, what, allowed, example));
        }
        self.touching = next;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_episode_counts_once_and_allowed_episodes_not_at_all() {
        let mut r = RefereeState::new(RefereeConfig::default());
        let c = |b: &str, w: &str, d: f64, ok: bool| (b.to_string(), w.to_string(), d, ok);
        r.contacts(0.0, vec![c("link 3", "floor", 0.001, false)]);
        r.contacts(0.1, vec![c("link 3", "floor", 0.004, false)]);
        r.contacts(0.2, vec![c("link 3", "floor", 0.002, true)]);
        assert_eq!(r.report.collisions, 1);
        assert_eq!(r.report.collision_examples[0].depth_m, 0.004);
        // It leaves and comes back: a second episode.
        r.contacts(0.3, vec![]);
        r.contacts(0.4, vec![c("link 3", "floor", 0.001, false)]);
        assert_eq!(r.report.collisions, 2);
        // A finger closing on its target: allowed for the whole episode, even once the
        // permission would lapse.
        r.contacts(0.5, vec![c("fixed finger", "fish", 0.002, true)]);
        r.contacts(0.6, vec![c("fixed finger", "fish", 0.003, false)]);
        assert_eq!(r.report.collisions, 2);
        assert_eq!(r.report.collision_examples.len(), 2);
    }
}
