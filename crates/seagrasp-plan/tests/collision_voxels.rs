//! Collision checks of capsules against hand-built octree maps, with hand-derived distances.
#![allow(clippy::unwrap_used, clippy::print_stdout)] // tests, benches and examples may

mod common;

use std::sync::Arc;

use nalgebra::Point3;
use seagrasp_map::{OcTreeKey, OccupancyOcTree};
use seagrasp_plan::{
    ArmCollisionChecker, Capsule, Obb, StateValidityChecker, VoxelGrid, VoxelGridOptions,
};

fn p(x: f64, y: f64, z: f64) -> Point3<f64> {
    Point3::new(x, y, z)
}

/// One occupied voxel [0.5, 0.6]³ in a 0.1 m map, one free voxel [0.2, 0.3]³.
fn one_voxel_map() -> OccupancyOcTree {
    let mut t = OccupancyOcTree::with_resolution(0.1).unwrap();
    t.update_point(&p(0.55, 0.55, 0.55), true).unwrap();
    t.update_point(&p(0.25, 0.25, 0.25), false).unwrap();
    t
}

fn grid(t: &OccupancyOcTree, unknown: bool) -> VoxelGrid {
    VoxelGrid::from_octree(
        t,
        &p(-1.0, -1.0, -1.0),
        &p(1.5, 1.5, 1.5),
        VoxelGridOptions {
            unknown_is_occupied: unknown,
            outside_is_occupied: false,
        },
    )
    .unwrap()
}

#[test]
fn capsule_against_one_known_voxel() {
    let t = one_voxel_map();
    let g = grid(&t, false);
    assert_eq!(g.blocked_count(), 1);
    // Axis along x at y = 0.55, z = 0.70: 0.10 m above the voxel's top face.
    let axis = |r| Capsule {
        a: p(0.0, 0.55, 0.70),
        b: p(1.0, 0.55, 0.70),
        radius_m: r,
    };
    assert!(!g.capsule_collides(&axis(0.09)));
    assert!(g.capsule_collides(&axis(0.11)));
    // A sphere 0.15 m above the top face's centre. An inflated-centre test (centre distance
    // 0.20 − half diagonal 0.0866 = 0.113) would call r = 0.12 a collision; the exact test
    // does not.
    let sphere = |r| Capsule {
        a: p(0.55, 0.55, 0.75),
        b: p(0.55, 0.55, 0.75),
        radius_m: r,
    };
    assert!(!g.capsule_collides(&sphere(0.12)));
    assert!(!g.capsule_collides(&sphere(0.149)));
    assert!(g.capsule_collides(&sphere(0.151)));
    // Off the corner (0.6, 0.6, 0.6) along the diagonal: distance 0.1·√3 = 0.1732.
    let corner = |r| Capsule {
        a: p(0.7, 0.7, 0.7),
        b: p(0.9, 0.9, 0.9),
        radius_m: r,
    };
    assert!(!g.capsule_collides(&corner(0.17)));
    assert!(g.capsule_collides(&corner(0.175)));
    // Through the free voxel: free, whatever the radius (it does not reach the occupied one).
    let free = Capsule {
        a: p(0.25, 0.25, 0.0),
        b: p(0.25, 0.25, 0.5),
        radius_m: 0.04,
    };
    assert!(!g.capsule_collides(&free));
}

#[test]
fn unknown_space_blocks_only_when_asked() {
    let t = one_voxel_map();
    let g = grid(&t, true);
    // Everything but the one free voxel is blocked (unknown or occupied).
    let d = g.dims();
    assert_eq!(g.blocked_count(), d[0] * d[1] * d[2] - 1);
    let inside_free = Capsule {
        a: p(0.25, 0.25, 0.25),
        b: p(0.26, 0.25, 0.25),
        radius_m: 0.03,
    };
    assert!(!g.capsule_collides(&inside_free));
    let reaching_out = Capsule {
        radius_m: 0.06,
        ..inside_free
    };
    assert!(g.capsule_collides(&reaching_out));
}

#[test]
fn pruned_leaves_block_all_their_voxels() {
    let mut t = OccupancyOcTree::with_resolution(0.1).unwrap();
    // The eight voxels of one aligned 2×2×2 block: the tree prunes them into one leaf.
    for k in 0..8u16 {
        let key = OcTreeKey([
            32768 + (k & 1),
            32768 + ((k >> 1) & 1),
            32768 + ((k >> 2) & 1),
        ]);
        t.update_key(key, true);
    }
    assert_eq!(t.num_leaf_nodes(), 1);
    let g = grid(&t, false);
    assert_eq!(g.blocked_count(), 8);
    // The block spans [0, 0.2]³; a sphere at (0.15, 0.15, 0.25) r 0.06 touches its top face.
    let s = Capsule {
        a: p(0.15, 0.15, 0.25),
        b: p(0.15, 0.15, 0.25),
        radius_m: 0.06,
    };
    assert!(g.capsule_collides(&s));
    assert!(!g.capsule_collides(&Capsule {
        radius_m: 0.04,
        ..s
    }));
}

#[test]
fn arm_link_capsule_from_the_kinematic_model() {
    // Stick robot: link from the gantry head (x, y, 0) to 0.3 m along angle q1 in the xy plane.
    let robot = Arc::new(common::stick_robot(0.02));
    let mut t = OccupancyOcTree::with_resolution(0.02).unwrap();
    // One voxel [0.50, 0.52] × [0, 0.02] × [0, 0.02].
    t.update_point(&p(0.51, 0.01, 0.01), true).unwrap();
    let g = Arc::new(
        VoxelGrid::from_octree(
            &t,
            &p(-1.0, -1.0, -0.5),
            &p(3.0, 1.5, 0.5),
            VoxelGridOptions::default(),
        )
        .unwrap(),
    );
    let mut c = ArmCollisionChecker::new(robot, Some(g), vec![]).unwrap();
    // Head at (0.3, 0): the link along +x reaches x = 0.6 → passes through the voxel.
    assert!(!c.is_valid(&[0.3, 0.0, 0.0]));
    // Pointing along −x it spans x ∈ [0, 0.3]: 0.2 m short of the voxel.
    assert!(c.is_valid(&[0.3, 0.0, std::f64::consts::PI]));
    // Head at (0.15, 0): tip at 0.45 + radius 0.02 = 0.47 < 0.50.
    assert!(c.is_valid(&[0.15, 0.0, 0.0]));
    // Head at (0.19, 0): tip 0.49 + 0.02 = 0.51 > 0.50.
    assert!(!c.is_valid(&[0.19, 0.0, 0.0]));
    // A malformed state is invalid, not a panic.
    assert!(!c.is_valid(&[0.3, 0.0]));
    assert!(!c.is_valid(&[0.3, f64::NAN, 0.0]));
}

#[test]
fn static_boxes_are_checked_too() {
    let robot = Arc::new(common::stick_robot(0.02));
    let wall = Obb::new(
        seagrasp_geometry::Pose::translation(1.0, 0.0, 0.0),
        nalgebra::Vector3::new(0.1, 2.0, 1.0),
    )
    .unwrap();
    let mut c = ArmCollisionChecker::new(robot, None, vec![wall]).unwrap();
    // The wall's near face is at x = 0.95; the tip at x = head + 0.3 + 0.02.
    assert!(c.is_valid(&[0.62, 0.0, 0.0]));
    assert!(!c.is_valid(&[0.64, 0.0, 0.0]));
    assert_eq!(
        c.first_collision(&[0.64, 0.0, 0.0]).unwrap(),
        Some((0, Some(0)))
    );
}

#[test]
fn degenerate_grid_box_is_an_error() {
    let t = one_voxel_map();
    assert!(VoxelGrid::from_octree(
        &t,
        &p(0.0, 0.0, 0.0),
        &p(0.0, 1.0, 1.0),
        VoxelGridOptions::default()
    )
    .is_err());
    assert!(VoxelGrid::from_octree(
        &t,
        &p(0.0, f64::NAN, 0.0),
        &p(1.0, 1.0, 1.0),
        VoxelGridOptions::default()
    )
    .is_err());
}

#[test]
fn refreshing_the_scanned_box_equals_a_fresh_snapshot() {
    let mut t = OccupancyOcTree::with_resolution(0.05).unwrap();
    common::fill_box(&mut t, [0.0, 0.0, 0.0], [0.3, 0.2, 0.1]);
    let (lo, hi) = (p(-0.5, -0.5, -0.5), p(1.0, 1.0, 1.0));
    for unknown in [false, true] {
        let opts = VoxelGridOptions {
            unknown_is_occupied: unknown,
            outside_is_occupied: false,
        };
        let mut g = VoxelGrid::from_octree(&t, &lo, &hi, opts).unwrap();
        let mut t2 = t.clone();
        // A scan from (0.8, 0.8, 0.5) to points on a new obstacle and through the old one.
        let origin = p(0.8, 0.8, 0.5);
        let pts = vec![
            p(0.5, 0.6, 0.1),
            p(0.55, 0.6, 0.1),
            p(0.1, 0.1, 0.05),
            p(0.6, 0.3, 0.0),
        ];
        t2.insert_point_cloud(&pts, &origin, None).unwrap();
        g.refresh_box(&t2, &p(0.0, 0.0, -0.05), &p(0.85, 0.85, 0.55))
            .unwrap();
        let fresh = VoxelGrid::from_octree(&t2, &lo, &hi, opts).unwrap();
        assert_eq!(g, fresh, "unknown_is_occupied = {unknown}");
        assert_ne!(fresh, VoxelGrid::from_octree(&t, &lo, &hi, opts).unwrap());
    }
}
