//! End to end: one cycle of paper 2's §5.2 experiment in the simulator, map empty at the start.

use seagrasp_plan::waypoints::run_waypoints;

#[test]
fn one_cycle_reaches_every_waypoint_replans_and_never_touches_the_true_scene() {
    let (legs, map) = run_waypoints(1, 1, |_| {}).unwrap();
    assert_eq!(legs.len(), 3);
    for l in &legs {
        assert!(l.reached, "leg to WP{}: {:?}", l.to + 1, l.failure);
        assert!(
            l.collisions.is_empty(),
            "leg to WP{}: {:?}",
            l.to + 1,
            l.collisions
        );
        assert_eq!(l.plans.len(), l.replans + 1);
    }
    // The obstacles lie across the direct legs and were unknown at the start: at least one
    // path had to be abandoned once a scan showed them.
    assert!(legs.iter().map(|l| l.replans).sum::<usize>() >= 1);
    assert!(map.num_leaf_nodes() > 1000);
}
