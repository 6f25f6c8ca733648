//! Self-collision of the arm's link capsules, on configurations worked out by hand from the DH
//! tables (standard DH, `T = Rz(θ) Tz(d) Tx(a) Rx(α)`; positions in the arm's frame 0).
#![allow(clippy::unwrap_used, clippy::print_stdout)] // tests, benches and examples may

use std::f64::consts::FRAC_PI_2;
use std::sync::Arc;

use seagrasp_experiments::problems::seaarm2_4dof;
use seagrasp_experiments::waypoints::{gantry_arm, waypoints};
use seagrasp_plan::{ArmCollisionChecker, StateValidityChecker};

/// 4-DoF SeaArm-2 (rows 0–8, capsule radius 0.03 m on every row with a length, so capsule k is
/// link k for k = 0…7). At q = 0 the links 0 (frame 0 → (0, 0, 0.1454)), 1 (→ (0, 0.0501,
/// 0.1454)) and 2 (→ (0, 0.0501, 0.2254)) go up the base; link 3 (0.112 m, rotating with q2
/// about frame 3's z = −y of frame 0) points along +x from there, and the rest of the arm
/// continues along +x, at least 0.08 m from links 0–2: no self-collision. At q2 = −π/2 link 3
/// folds straight back down along link 2 to (0, 0.0501, 0.1134): it passes 0.0501 m from
/// link 0's axis (< 0.03 + 0.03) and through link 1's end. The pair (0, 3) is checked (0.13 m
/// of chain between them), the adjacent (2, 3) is not.
#[test]
fn seaarm2_folded_back_collides_with_itself_and_stretched_out_does_not() {
    let p = seaarm2_4dof().unwrap();
    let robot = p.robot.clone();
    let pairs = robot.self_collision_pairs();
    assert!(pairs.contains(&(0, 3)) && pairs.contains(&(1, 3)));
    assert!(!pairs.contains(&(2, 3)) && !pairs.contains(&(0, 1)));
    // Links 0 and 2 are only 0.0501 m of chain apart (< 0.06): always touching, skipped.
    assert!(!pairs.contains(&(0, 2)));
    let mut c = ArmCollisionChecker::new(robot, None, vec![]).unwrap();
    assert_eq!(c.self_collision(&[0.0, 0.0, 0.0, 0.0]).unwrap(), None);
    assert!(c.is_valid(&[0.0, 0.0, 0.0, 0.0]));
    let folded = [0.0, -FRAC_PI_2, 0.0, 0.0];
    assert_eq!(c.self_collision(&folded).unwrap(), Some((0, 3)));
    assert!(!c.is_valid(&folded));
    c.set_self_collision(false);
    assert!(c.is_valid(&folded));
    // The benchmark's queries are free of self-collision.
    let mut c = p.checker.clone();
    for (s, g) in &p.queries {
        assert!(c.is_valid(s) && c.is_valid(g));
    }
}

/// The 8-DoF gantry arm (capsules 0–5 the links, 6 the head at z = −0.08 m, x ∈ [−0.05, 0.2] m,
/// radius 0.07 m). Arm joints at 0: the upper arm runs from (0, 0, 0.1) to (0.4, 0, 0.1), the
/// elbow to (0.45, 0, 0.1), forearm and hand straight up (−z) to (0.45, 0, −0.40), 0.25 m or more
/// from the head: free. At q2 = −π/2 the upper arm points up, from (0, 0, 0.1) to (0, 0, −0.3),
/// straight through the head's axis: collision of the pair (1, 6).
#[test]
fn gantry_arm_upper_arm_into_the_head_collides_and_the_waypoints_do_not() {
    let robot = Arc::new(gantry_arm());
    let pairs = robot.self_collision_pairs();
    // The head is 0.08 m from frame 0: always touching link 0 (0.08 ≤ 0.07 + 0.06), skipped.
    assert!(!pairs.contains(&(0, 6)) && pairs.contains(&(1, 6)));
    let mut c = ArmCollisionChecker::new(robot, None, vec![]).unwrap();
    let mut q = vec![1.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0];
    assert_eq!(c.self_collision(&q).unwrap(), None);
    q[3] = -FRAC_PI_2;
    assert_eq!(c.self_collision(&q).unwrap(), Some((1, 6)));
    assert!(!c.is_valid(&q));
    for w in waypoints() {
        assert_eq!(c.self_collision(&w).unwrap(), None);
    }
}
