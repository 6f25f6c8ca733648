//! Scan insertion, ray casting, pruning and file round trips against independent expectations:
//! hand-built maps, hand-derived voxel sets, and a naive reference (OctoMap's algorithm with
//! hash sets and one root-to-leaf update per voxel).
#![allow(clippy::unwrap_used, clippy::print_stdout)] // tests, benches and examples may

use proptest::prelude::*;
use seagrasp_geometry::{Point3, Vector3};
use seagrasp_map::scan::compute_update_reference;
use seagrasp_map::synthetic::SeabedPipeScan;
use seagrasp_map::{
    compare_maps, MapError, OcTreeKey, Occupancy, OccupancyOcTree, OccupancyParams, RayCast,
};

fn naive_insert(
    t: &mut OccupancyOcTree,
    pts: &[[f32; 3]],
    origin: [f32; 3],
    max_range: Option<f64>,
) {
    let (free, occ) = compute_update_reference(t, pts, origin, max_range);
    for k in free {
        t.update_key(k, false);
    }
    for k in occ {
        t.update_key(k, true);
    }
}

#[test]
fn single_ray_marks_free_cells_and_end() {
    // res 1 m, sensor at (0.5, 0.5, 0.5), point at (4.5, 0.5, 0.5): voxels x = 0..3 free, x = 4 hit.
    let mut t = OccupancyOcTree::with_resolution(1.0).unwrap();
    let u = t
        .insert_point_cloud(
            &[Point3::new(4.5, 0.5, 0.5)],
            &Point3::new(0.5, 0.5, 0.5),
            None,
        )
        .unwrap();
    assert_eq!((u.free_voxels, u.occupied_voxels), (4, 1));
    for x in 0..4 {
        assert_eq!(
            t.occupancy_at(&Point3::new(x as f64 + 0.5, 0.5, 0.5))
                .unwrap(),
            Occupancy::Free,
            "x = {x}"
        );
    }
    assert_eq!(
        t.occupancy_at(&Point3::new(4.5, 0.5, 0.5)).unwrap(),
        Occupancy::Occupied
    );
    assert_eq!(
        t.occupancy_at(&Point3::new(5.5, 0.5, 0.5)).unwrap(),
        Occupancy::Unknown
    );
    assert_eq!(
        t.occupancy_at(&Point3::new(0.5, 1.5, 0.5)).unwrap(),
        Occupancy::Unknown
    );
    let l = *t.log_odds_params();
    assert_eq!(
        t.search_key(OcTreeKey([32768, 32768, 32768])).unwrap().0,
        l.miss
    );
    assert_eq!(
        t.search_key(OcTreeKey([32772, 32768, 32768])).unwrap().0,
        l.hit
    );
}

#[test]
fn occupied_wins_within_a_scan_and_each_voxel_once() {
    // Two rays: one ends at x = 2, the other passes x = 2 and ends at x = 4. Voxel 2 is
    // occupied (once), voxels 0 and 1 free once each although two rays cross them.
    let mut t = OccupancyOcTree::with_resolution(1.0).unwrap();
    let o = Point3::new(0.5, 0.5, 0.5);
    t.insert_point_cloud(
        &[Point3::new(2.5, 0.5, 0.5), Point3::new(4.5, 0.5, 0.5)],
        &o,
        None,
    )
    .unwrap();
    let l = *t.log_odds_params();
    let v = |x: u16| {
        t.search_key(OcTreeKey([32768 + x, 32768, 32768]))
            .unwrap()
            .0
    };
    assert_eq!(v(0), l.miss);
    assert_eq!(v(1), l.miss);
    assert_eq!(v(2), l.hit);
    assert_eq!(v(3), l.miss);
    assert_eq!(v(4), l.hit);
}

#[test]
fn max_range_frees_up_to_the_range_without_a_hit() {
    let mut t = OccupancyOcTree::with_resolution(1.0).unwrap();
    let u = t
        .insert_point_cloud(
            &[Point3::new(10.5, 0.5, 0.5)],
            &Point3::new(0.5, 0.5, 0.5),
            Some(3.2),
        )
        .unwrap();
    assert_eq!(u.beyond_max_range, 1);
    assert_eq!(u.occupied_voxels, 0);
    // ray truncated at x = 3.7: voxels 0, 1, 2 free, 3 (the truncated end) not updated
    for x in 0..3 {
        assert_eq!(
            t.occupancy_at(&Point3::new(x as f64 + 0.5, 0.5, 0.5))
                .unwrap(),
            Occupancy::Free
        );
    }
    assert_eq!(
        t.occupancy_at(&Point3::new(3.5, 0.5, 0.5)).unwrap(),
        Occupancy::Unknown
    );
    assert_eq!(
        t.occupancy_at(&Point3::new(10.5, 0.5, 0.5)).unwrap(),
        Occupancy::Unknown
    );
}

#[test]
fn bad_scans_are_errors_not_panics() {
    let mut t = OccupancyOcTree::with_resolution(0.1).unwrap();
    let o = Point3::new(0.0, 0.0, 0.0);
    let e = t.insert_point_cloud(
        &[Point3::new(1.0, 0.0, 0.0), Point3::new(f64::NAN, 0.0, 0.0)],
        &o,
        None,
    );
    assert!(
        matches!(e, Err(MapError::NonFinite { index: 1, .. })),
        "{e:?}"
    );
    assert!(t.insert_point_cloud(&[], &o, Some(-1.0)).is_err());
    assert!(t
        .insert_point_cloud(&[], &Point3::new(1e9, 0.0, 0.0), None)
        .is_err());
    assert!(OccupancyOcTree::with_resolution(0.0).is_err());
    assert!(OccupancyOcTree::with_resolution(f64::NAN).is_err());
    // a point outside the tree: skipped and counted, like OctoMap
    let u = t
        .insert_point_cloud(&[Point3::new(5000.0, 0.0, 0.0)], &o, None)
        .unwrap();
    assert_eq!(u.out_of_tree, 1);
    assert!(t.is_empty());
}

/// A hand-built map: a wall of occupied voxels at x = 5 (res 1), free space before it.
fn wall_map() -> OccupancyOcTree {
    let mut t = OccupancyOcTree::with_resolution(1.0).unwrap();
    for y in -3..=3 {
        for z in -3..=3 {
            t.update_point(&Point3::new(5.5, y as f64 + 0.5, z as f64 + 0.5), true)
                .unwrap();
            for x in 0..5 {
                t.update_point(
                    &Point3::new(x as f64 + 0.5, y as f64 + 0.5, z as f64 + 0.5),
                    false,
                )
                .unwrap();
            }
        }
    }
    t
}

#[test]
fn ray_cast_hits_the_hand_built_wall() {
    let t = wall_map();
    let o = Point3::new(0.5, 0.5, 0.5);
    match t
        .cast_ray(&o, &Vector3::new(1.0, 0.0, 0.0), false, None)
        .unwrap()
    {
        RayCast::Occupied { key, center } => {
            assert_eq!(key, OcTreeKey([32773, 32768, 32768]));
            assert_eq!(center, Point3::new(5.5, 0.5, 0.5));
        }
        r => panic!("{r:?}"),
    }
    // oblique ray: from (0.5, 0.5, 0.5) towards (5.5, 2.5, 0.5): enters x = 5 at y ≈ 2.3
    match t
        .cast_ray(&o, &Vector3::new(5.0, 2.0, 0.0), false, None)
        .unwrap()
    {
        RayCast::Occupied { center, .. } => assert_eq!(center, Point3::new(5.5, 2.5, 0.5)),
        r => panic!("{r:?}"),
    }
    // max range 3 m stops before the wall
    assert_eq!(
        t.cast_ray(&o, &Vector3::new(1.0, 0.0, 0.0), false, Some(3.0))
            .unwrap(),
        RayCast::MaxRange
    );
    // backwards: unknown at x = -1
    match t
        .cast_ray(&o, &Vector3::new(-1.0, 0.0, 0.0), false, None)
        .unwrap()
    {
        RayCast::Unknown { key, .. } => assert_eq!(key.0[0], 32767),
        r => panic!("{r:?}"),
    }
    // ignoring unknown space, a ray upward leaves the tree
    assert_eq!(
        t.cast_ray(&o, &Vector3::new(0.0, 0.0, 1.0), true, None)
            .unwrap(),
        RayCast::LeftTree
    );
    // starting inside the wall is a hit at once
    assert!(matches!(
        t.cast_ray(
            &Point3::new(5.2, 0.1, 0.1),
            &Vector3::new(-1.0, 0.0, 0.0),
            false,
            None
        )
        .unwrap(),
        RayCast::Occupied { .. }
    ));
    assert!(matches!(
        t.cast_ray(&o, &Vector3::zeros(), false, None),
        Err(MapError::DegenerateRay)
    ));
}

#[test]
fn hand_built_wall_prunes_to_few_nodes() {
    let t = wall_map();
    // 7 × 7 occupied + 5 × 7 × 7 free voxels known; every leaf is one of them
    let mut voxels = 0u64;
    t.for_each_leaf(|l| voxels += 1u64 << (3 * (16 - l.depth)));
    assert_eq!(voxels, 49 * 6);
    // pruning: the free block x = 0..4, y = 0..3, z = 0..3 holds two full 2×2×2 cubes
    let mut coarse = 0;
    t.for_each_leaf(|l| {
        if l.depth < 16 {
            coarse += 1;
        }
    });
    assert!(coarse > 0);
    assert!(t.num_leaf_nodes() < 49 * 6);
    let occ = t
        .occupied_leaves_in_box(&Point3::new(0.0, 0.0, 0.0), &Point3::new(10.0, 10.0, 10.0))
        .unwrap();
    assert_eq!(occ.len(), 16); // y, z in 0..=3 at x = 5; x = 4 is free, so no occupied cube prunes
}

#[test]
fn seabed_scan_matches_naive_reference_and_round_trips() {
    let scan = SeabedPipeScan {
        grid: 61,
        ..Default::default()
    };
    let pts = scan.points();
    let origin = scan.origin();
    let mut fast = OccupancyOcTree::with_resolution(0.05).unwrap();
    let mut naive = OccupancyOcTree::with_resolution(0.05).unwrap();
    for (k, shift) in [0.0f32, 0.3, -0.2].iter().enumerate() {
        let p: Vec<[f32; 3]> = pts.iter().map(|q| [q[0] + shift, q[1], q[2]]).collect();
        let o = [origin[0] + shift, origin[1], origin[2] - 0.1 * k as f32];
        let range = if k == 2 { Some(1.6) } else { None };
        fast.insert_point_cloud_f32(&p, o, range).unwrap();
        naive_insert(&mut naive, &p, o, range);
    }
    let a = compare_maps(&fast, &naive).unwrap();
    assert_eq!(a.agreeing_voxels, a.known_voxels, "{a:?}");
    assert_eq!(a.log_odds_mismatch_voxels, 0, "{a:?}");
    assert_eq!(fast.num_nodes(), naive.num_nodes());
    assert!(a.known_voxels > 10_000);

    // .ot keeps every log-odds value
    let ot = OccupancyOcTree::from_ot_bytes(&fast.to_ot_bytes(), OccupancyParams::default(), "mem")
        .unwrap();
    let a = compare_maps(&fast, &ot).unwrap();
    assert_eq!(
        (a.log_odds_mismatch_voxels, ot.num_nodes()),
        (0, fast.num_nodes())
    );
    assert_eq!(ot.to_ot_bytes(), fast.to_ot_bytes());
    // .bt keeps every state, and writing what was read gives the same bytes
    let bt = fast.to_bt_bytes();
    let back = OccupancyOcTree::from_bt_bytes(&bt, OccupancyParams::default(), "mem").unwrap();
    let a = compare_maps(&fast, &back).unwrap();
    assert_eq!(a.agreeing_voxels, a.known_voxels);
    assert_eq!(back.to_bt_bytes(), bt);
    // the maximum-likelihood tree is no larger than the full one
    assert!(back.num_nodes() <= fast.num_nodes());
}

#[test]
fn far_scan_takes_the_brick_path_and_matches_reference() {
    // Points up to 40 m away at 1 cm: the scan's key box is ~8000 × 8000 × 60 voxels, far above
    // the dense bit map's 2^27 bits, so the rays go into the hash map of bricks instead.
    let mut fast = OccupancyOcTree::with_resolution(0.01).unwrap();
    let mut naive = OccupancyOcTree::with_resolution(0.01).unwrap();
    let origin = [0.0f32, 0.0, 0.3];
    let pts: Vec<[f32; 3]> = (0..40)
        .map(|i| {
            let a = i as f32 * 0.157;
            let r = 5.0 + i as f32;
            [r * a.cos(), r * a.sin(), -0.2 + 0.01 * i as f32]
        })
        .collect();
    fast.insert_point_cloud_f32(&pts, origin, None).unwrap();
    naive_insert(&mut naive, &pts, origin, None);
    fast.insert_point_cloud_f32(&pts, [0.5, 0.5, 0.3], Some(20.0))
        .unwrap();
    naive_insert(&mut naive, &pts, [0.5, 0.5, 0.3], Some(20.0));
    let a = compare_maps(&fast, &naive).unwrap();
    assert!(a.known_voxels > 50_000, "{a:?}");
    assert_eq!(a.agreeing_voxels, a.known_voxels, "{a:?}");
    assert_eq!(a.log_odds_mismatch_voxels, 0);
    assert_eq!(fast.num_nodes(), naive.num_nodes());
}

#[test]
fn scan_in_sensor_frame_equals_scan_in_map_frame() {
    use seagrasp_geometry::Pose;
    let pose = Pose::new(Vector3::new(0.2, -0.1, 1.0), Vector3::new(0.1, -0.2, 0.3));
    let local: Vec<Point3> = (0..50)
        .map(|i| Point3::new(0.02 * i as f64 - 0.5, 0.3, -1.0 - 0.01 * i as f64))
        .collect();
    let world: Vec<Point3> = local.iter().map(|p| pose * p).collect();
    let mut a = OccupancyOcTree::with_resolution(0.05).unwrap();
    let mut b = OccupancyOcTree::with_resolution(0.05).unwrap();
    a.insert_scan_in_frame(&local, &pose, None).unwrap();
    let t = pose.translation.vector;
    b.insert_point_cloud(&world, &Point3::new(t.x, t.y, t.z), None)
        .unwrap();
    let r = compare_maps(&a, &b).unwrap();
    assert!(r.known_voxels > 100);
    assert_eq!(r.agreeing_voxels, r.known_voxels);
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    /// Random small scans in random order: the brick insertion equals OctoMap's algorithm
    /// (naive reference) exactly, log-odds included, and the node counts agree (same pruning).
    #[test]
    fn brick_insertion_equals_naive_reference(
        scans in prop::collection::vec(
            (
                (-1.0f32..1.0, -1.0f32..1.0, -1.0f32..1.0),
                prop::collection::vec((-2.0f32..2.0, -2.0f32..2.0, -2.0f32..2.0), 1..60),
                prop::option::of(0.5f64..3.0),
            ),
            1..5,
        ),
        res in prop::sample::select(vec![0.05f64, 0.1, 0.25]),
    ) {
        let mut fast = OccupancyOcTree::with_resolution(res).unwrap();
        let mut naive = OccupancyOcTree::with_resolution(res).unwrap();
        for (o, pts, range) in &scans {
            let o = [o.0, o.1, o.2];
            let pts: Vec<[f32; 3]> = pts.iter().map(|p| [p.0, p.1, p.2]).collect();
            fast.insert_point_cloud_f32(&pts, o, *range).unwrap();
            naive_insert(&mut naive, &pts, o, *range);
        }
        let a = compare_maps(&fast, &naive).unwrap();
        prop_assert_eq!(a.agreeing_voxels, a.known_voxels);
        prop_assert_eq!(a.log_odds_mismatch_voxels, 0);
        prop_assert_eq!(fast.num_nodes(), naive.num_nodes());
        // .bt round trip keeps every voxel's state
        let back = OccupancyOcTree::from_bt_bytes(&fast.to_bt_bytes(), OccupancyParams::default(), "mem").unwrap();
        let b = compare_maps(&fast, &back).unwrap();
        prop_assert_eq!(b.agreeing_voxels, b.known_voxels);
    }

    /// Ray keys form a face-connected chain from the origin's voxel towards the end's.
    #[test]
    fn ray_keys_are_a_connected_chain(
        o in (-3.0f32..3.0, -3.0f32..3.0, -3.0f32..3.0),
        e in (-3.0f32..3.0, -3.0f32..3.0, -3.0f32..3.0),
    ) {
        let t = OccupancyOcTree::with_resolution(0.1).unwrap();
        let ks = t.key_space();
        let (o, e) = ([o.0, o.1, o.2], [e.0, e.1, e.2]);
        let mut keys = Vec::new();
        prop_assert!(seagrasp_map::ray::for_each_ray_key(ks, o, e, |k| keys.push(k.0)));
        let ko = ks.point_to_key(o).unwrap().0;
        let ke = ks.point_to_key(e).unwrap().0;
        if ko == ke {
            prop_assert!(keys.is_empty());
        } else {
            prop_assert_eq!(keys[0], ko);
            for w in keys.windows(2) {
                let d: i32 = (0..3).map(|a| (i32::from(w[1][a]) - i32::from(w[0][a])).abs()).sum();
                prop_assert_eq!(d, 1);
            }
            prop_assert!(!keys.contains(&ke));
            // never farther from the end voxel than the origin voxel is (per axis)
            for k in &keys {
                for a in 0..3 {
                    let lo = ko[a].min(ke[a]).saturating_sub(1);
                    let hi = ko[a].max(ke[a]).saturating_add(1);
                    prop_assert!(k[a] >= lo && k[a] <= hi);
                }
            }
        }
    }
}
