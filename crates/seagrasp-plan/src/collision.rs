//! Collision checking of the arm's capsules against occupied voxels and static boxes.
//!
//! Hand-written rather than taken from `parry3d-f64`: the only query the planner needs is "does
//! this capsule overlap this axis-aligned cube / this oriented box", which is the exact
//! segment–box distance below (a convex piecewise-quadratic in the segment parameter, minimised
//! in closed form on ≤ 7 pieces) compared with the radius. Parry would answer it through GJK
//! (iterative, slower per test) and would pull a large dependency into the crate for one
//! function. The voxel side is a dense bit grid snapshot of the octree, so the inner loop is a
//! bit test per voxel of the capsule's bounding box and the exact test only where a bit is set —
//! no distance queries, no tree descent.

use std::sync::Arc;

use nalgebra::{Point3, Vector3};
/// The planner's capsule test, in `seagrasp-geometry` beside the referee's shapes.
pub use seagrasp_geometry::shapes::segment_segment_distance_sq;
use seagrasp_geometry::Pose;
use seagrasp_map::{OcTreeKey, OccupancyOcTree, TREE_DEPTH};

use crate::robot::{PlanningRobot, RobotData};
use crate::validity::StateValidityChecker;
use crate::PlanError;

/// A capsule: all points within `radius_m` of the segment `a`–`b` (metres).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Capsule {
    /// First end of the axis.
    pub a: Point3<f64>,
    /// Second end of the axis (equal to `a` for a sphere).
    pub b: Point3<f64>,
    /// Radius, metres (≥ 0).
    pub radius_m: f64,
}

impl Capsule {
    /// Error unless the end points are finite and the radius is finite and ≥ 0.
    pub fn validate(&self) -> Result<(), PlanError> {
        crate::check_finite("capsule.a", self.a.coords.as_slice())?;
        crate::check_finite("capsule.b", self.b.coords.as_slice())?;
        if !(self.radius_m.is_finite() && self.radius_m >= 0.0) {
            return Err(PlanError::Param {
                field: "capsule.radius_m".into(),
                value: self.radius_m,
                reason: "must be finite and ≥ 0",
            });
        }
        Ok(())
    }

    /// Axis-aligned bounds of the capsule.
    pub fn aabb(&self) -> (Point3<f64>, Point3<f64>) {
        let r = Vector3::repeat(self.radius_m);
        (self.a.inf(&self.b) - r, self.a.sup(&self.b) + r)
    }

    /// Whether the capsule overlaps (touches or penetrates) the box `[min, max]`.
    #[inline]
    pub fn intersects_aabb(&self, min: &Point3<f64>, max: &Point3<f64>) -> bool {
        segment_aabb_distance_sq(&self.a, &self.b, min, max) <= self.radius_m * self.radius_m
    }

    /// Whether two capsules overlap (touch or penetrate): their axes are within the sum of the
    /// radii ([`segment_segment_distance_sq`]).
    #[inline]
    pub fn intersects_capsule(&self, other: &Capsule) -> bool {
        let r = self.radius_m + other.radius_m;
        segment_segment_distance_sq(&self.a, &self.b, &other.a, &other.b) <= r * r
    }

    /// Whether the capsule overlaps the oriented box `obb`.
    pub fn intersects_obb(&self, obb: &Obb) -> bool {
        let inv = obb.world_from_box.inverse();
        let h = obb.half_extents_m;
        segment_aabb_distance_sq(
            &(inv * self.a),
            &(inv * self.b),
            &Point3::from(-h),
            &Point3::from(h),
        ) <= self.radius_m * self.radius_m
    }
}

/// An oriented box: half extents along its own axes, placed by `world_from_box` (its centre).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Obb {
    /// Pose of the box centre in the world.
    pub world_from_box: Pose,
    /// Half the edge lengths, metres.
    pub half_extents_m: Vector3<f64>,
}

impl Obb {
    /// A box of full edge lengths `size_m` centred at `world_from_box`. Error for a zero,
    /// negative or non-finite size (degenerate box).
    pub fn new(world_from_box: Pose, size_m: Vector3<f64>) -> Result<Self, PlanError> {
        if !size_m.iter().all(|s| s.is_finite() && *s > 0.0) {
            return Err(PlanError::Degenerate {
                what: format!(
                    "box size ({}, {}, {}) m: every edge must be positive and finite",
                    size_m.x, size_m.y, size_m.z
                ),
            });
        }
        Ok(Self {
            world_from_box,
            half_extents_m: size_m * 0.5,
        })
    }
}

/// Squared distance between the segment `a`–`b` and the axis-aligned box `[min, max]` (0 when
/// they touch).
///
/// `f(t) = Σᵢ dist(aᵢ + t dᵢ, [minᵢ, maxᵢ])²` is convex and piecewise quadratic in `t ∈ [0, 1]`,
/// with breakpoints where a coordinate crosses a face plane. On each piece the set of clamped
/// axes is fixed, so `f(t) = Σ (cᵢ + t dᵢ)²` over those axes and its minimiser is
/// `t* = −Σ cᵢdᵢ / Σ dᵢ²`, clamped to the piece. The minimum over the pieces is exact.
pub fn segment_aabb_distance_sq(
    a: &Point3<f64>,
    b: &Point3<f64>,
    min: &Point3<f64>,
    max: &Point3<f64>,
) -> f64 {
    let d = b - a;
    let mut breaks = [0.0f64; 8];
    let mut n = 0;
    breaks[n] = 0.0;
    n += 1;
    for i in 0..3 {
        if d[i] != 0.0 {
            for bound in [min[i], max[i]] {
                let t = (bound - a[i]) / d[i];
                if t > 0.0 && t < 1.0 {
                    breaks[n] = t;
                    n += 1;
                }
            }
        }
    }
    breaks[n] = 1.0;
    n += 1;
    let breaks = &mut breaks[..n];
    breaks.sort_unstable_by(f64::total_cmp);
    let f = |t: f64| -> f64 {
        let mut s = 0.0;
        for i in 0..3 {
            let x = a[i] + t * d[i];
            let e = if x < min[i] {
                min[i] - x
            } else if x > max[i] {
                x - max[i]
            } else {
                0.0
            };
            s += e * e;
        }
        s
    };
    let mut best = f(0.0).min(f(1.0));
    for w in breaks.windows(2) {
        let (t0, t1) = (w[0], w[1]);
        if t1 <= t0 {
            continue;
        }
        let tm = 0.5 * (t0 + t1);
        let (mut num, mut den) = (0.0, 0.0);
        for i in 0..3 {
            let x = a[i] + tm * d[i];
            let bound = if x < min[i] {
                min[i]
            } else if x > max[i] {
                max[i]
            } else {
                continue;
            };
            let c = a[i] - bound;
            num += c * d[i];
            den += d[i] * d[i];
        }
        let t = if den > 0.0 {
            (-num / den).clamp(t0, t1)
        } else {
            tm
        };
        best = best.min(f(t));
        if best == 0.0 {
            break;
        }
    }
    best
}

/// How a [`VoxelGrid`] is made from an octree (default: both off).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct VoxelGridOptions {
    /// Treat never-observed voxels as obstacles (conservative; the paper's planner treats them as
    /// free, which is what lets it plan through the empty map at the start).
    pub unknown_is_occupied: bool,
    /// Treat everything outside the grid's box as an obstacle (otherwise it is not checked).
    pub outside_is_occupied: bool,
}

/// A dense bit grid of the blocked voxels of an octree inside a box, aligned with the octree's
/// voxel keys: the planner's snapshot of the map. One bit per voxel (a 4 m × 3 m × 1.5 m tank at
/// 2 cm is 2.25 M voxels, 281 kB).
#[derive(Debug, Clone, PartialEq)]
pub struct VoxelGrid {
    resolution_m: f64,
    key_min: [i64; 3],
    dims: [usize; 3],
    bits: Vec<u64>,
    options: VoxelGridOptions,
    blocked: usize,
}

const KEY_CENTER: i64 = 32768;

impl VoxelGrid {
    /// Snapshot of `tree` inside the box `[min, max]` (metres, clipped to whole voxels): a voxel is
    /// blocked when it is occupied (OctoMap's threshold), or unknown and
    /// `options.unknown_is_occupied`. Pruned leaves mark all the voxels they stand for.
    /// Errors: non-finite or inverted box, box outside the tree, more than 2³² voxels.
    pub fn from_octree(
        tree: &OccupancyOcTree,
        min: &Point3<f64>,
        max: &Point3<f64>,
        options: VoxelGridOptions,
    ) -> Result<Self, PlanError> {
        crate::check_finite("grid min", min.coords.as_slice())?;
        crate::check_finite("grid max", max.coords.as_slice())?;
        for i in 0..3 {
            if min[i] >= max[i] {
                return Err(PlanError::Degenerate {
                    what: format!(
                        "voxel grid box axis {i}: min {} m ≥ max {} m",
                        min[i], max[i]
                    ),
                });
            }
        }
        let kmin = tree.key_of(min)?;
        let kmax = tree.key_of(max)?;
        let key_min = [0, 1, 2].map(|i| i64::from(kmin.0[i]));
        let dims = [0, 1, 2].map(|i| (i64::from(kmax.0[i]) - key_min[i] + 1) as usize);
        let total = dims[0] * dims[1] * dims[2];
        if total > u32::MAX as usize {
            return Err(PlanError::Param {
                field: "voxel grid size".into(),
                value: total as f64,
                reason: "more than 2^32 voxels; use a smaller box or a coarser map",
            });
        }
        let fill = if options.unknown_is_occupied {
            !0u64
        } else {
            0
        };
        let mut grid = Self {
            resolution_m: tree.resolution(),
            key_min,
            dims,
            bits: vec![fill; total.div_ceil(64)],
            options,
            blocked: 0,
        };
        let threshold_occupied = |lo: f32| tree.is_occupied_log_odds(lo);
        tree.for_each_leaf_in_box(min, max, |leaf| {
            let occupied = threshold_occupied(leaf.log_odds);
            if occupied == options.unknown_is_occupied {
                // Occupied leaves are already set when unknown counts as occupied; free leaves
                // are already clear otherwise.
                return;
            }
            grid.fill_leaf(leaf.key, leaf.depth, occupied);
        })?;
        // Clear the padding bits past the last voxel so counting is exact.
        grid.recount();
        Ok(grid)
    }

    /// Brings the part of the grid inside the box `[min, max]` up to date with `tree` (after a
    /// scan whose rays all lie in that box: the box of its points and origin), leaving the rest
    /// as it was. The result equals a fresh [`VoxelGrid::from_octree`] when nothing outside the
    /// box changed. Errors: non-finite or inverted box.
    pub fn refresh_box(
        &mut self,
        tree: &OccupancyOcTree,
        min: &Point3<f64>,
        max: &Point3<f64>,
    ) -> Result<(), PlanError> {
        crate::check_finite("refresh min", min.coords.as_slice())?;
        crate::check_finite("refresh max", max.coords.as_slice())?;
        if (0..3).any(|i| min[i] > max[i]) {
            return Err(PlanError::Degenerate {
                what: "refresh box: min above max".into(),
            });
        }
        let inv = 1.0 / self.resolution_m;
        let mut lo = [0usize; 3];
        let mut hi = [0usize; 3];
        for i in 0..3 {
            let k0 = (min[i] * inv).floor() as i64 + KEY_CENTER - self.key_min[i];
            let k1 = (max[i] * inv).floor() as i64 + KEY_CENTER - self.key_min[i];
            let a = k0.max(0);
            let b = k1.min(self.dims[i] as i64 - 1);
            if a > b {
                return Ok(());
            }
            lo[i] = a as usize;
            hi[i] = b as usize;
        }
        let fill = self.options.unknown_is_occupied;
        for z in lo[2]..=hi[2] {
            for y in lo[1]..=hi[1] {
                for x in lo[0]..=hi[0] {
                    let idx = self.index(x, y, z);
                    if fill {
                        self.bits[idx / 64] |= 1 << (idx % 64);
                    } else {
                        self.bits[idx / 64] &= !(1 << (idx % 64));
                    }
                }
            }
        }
        // Leaves overlapping the cleared voxels (the grid box clipped to the refresh box).
        let lower = |i: usize, k: usize| self.lower(i, k as i64) + 0.5 * self.resolution_m;
        let bmin = Point3::new(lower(0, lo[0]), lower(1, lo[1]), lower(2, lo[2]));
        let bmax = Point3::new(lower(0, hi[0]), lower(1, hi[1]), lower(2, hi[2]));
        let unknown = self.options.unknown_is_occupied;
        let mut leaves = Vec::new();
        tree.for_each_leaf_in_box(&bmin, &bmax, |leaf| {
            let occupied = tree.is_occupied_log_odds(leaf.log_odds);
            if occupied != unknown {
                leaves.push((leaf.key, leaf.depth, occupied));
            }
        })?;
        for (key, depth, occupied) in leaves {
            self.fill_leaf(key, depth, occupied);
        }
        self.recount();
        Ok(())
    }

    fn recount(&mut self) {
        let total = self.dims[0] * self.dims[1] * self.dims[2];
        let tail = total % 64;
        if tail != 0 {
            if let Some(last) = self.bits.last_mut() {
                *last &= (1u64 << tail) - 1;
            }
        }
        self.blocked = self.bits.iter().map(|w| w.count_ones() as usize).sum();
    }

    fn fill_leaf(&mut self, key: OcTreeKey, depth: u32, value: bool) {
        let span = 1i64 << (TREE_DEPTH - depth.min(TREE_DEPTH));
        let mut lo = [0usize; 3];
        let mut hi = [0usize; 3];
        for i in 0..3 {
            let k0 = (i64::from(key.0[i]) & !(span - 1)) - self.key_min[i];
            let k1 = k0 + span;
            let a = k0.max(0);
            let b = k1.min(self.dims[i] as i64);
            if a >= b {
                return;
            }
            lo[i] = a as usize;
            hi[i] = b as usize;
        }
        for z in lo[2]..hi[2] {
            for y in lo[1]..hi[1] {
                for x in lo[0]..hi[0] {
                    let idx = self.index(x, y, z);
                    if value {
                        self.bits[idx / 64] |= 1 << (idx % 64);
                    } else {
                        self.bits[idx / 64] &= !(1 << (idx % 64));
                    }
                }
            }
        }
    }

    #[inline]
    fn index(&self, x: usize, y: usize, z: usize) -> usize {
        x + self.dims[0] * (y + self.dims[1] * z)
    }

    /// Whether grid voxel `(x, y, z)` (indices from the box's lowest voxel) is blocked.
    #[inline]
    pub fn is_blocked(&self, x: usize, y: usize, z: usize) -> bool {
        let idx = self.index(x, y, z);
        self.bits[idx / 64] >> (idx % 64) & 1 == 1
    }

    /// Number of blocked voxels.
    pub fn blocked_count(&self) -> usize {
        self.blocked
    }

    /// Grid size in voxels per axis.
    pub fn dims(&self) -> [usize; 3] {
        self.dims
    }

    /// Voxel edge, metres.
    pub fn resolution_m(&self) -> f64 {
        self.resolution_m
    }

    /// Lower corner of grid voxel index `i` along `axis`, metres (OctoMap's key grid).
    #[inline]
    fn lower(&self, axis: usize, i: i64) -> f64 {
        (self.key_min[axis] + i - KEY_CENTER) as f64 * self.resolution_m
    }

    /// Whether the capsule overlaps a blocked voxel (or, with `outside_is_occupied`, leaves
    /// the grid's box). Exact capsule–cube overlap, tested only for blocked voxels of the
    /// capsule's bounding box.
    pub fn capsule_collides(&self, c: &Capsule) -> bool {
        let (bmin, bmax) = c.aabb();
        let mut lo = [0usize; 3];
        let mut hi = [0usize; 3];
        let inv = 1.0 / self.resolution_m;
        for i in 0..3 {
            let k0 = (bmin[i] * inv).floor() as i64 + KEY_CENTER - self.key_min[i];
            let k1 = (bmax[i] * inv).floor() as i64 + KEY_CENTER - self.key_min[i];
            if self.options.outside_is_occupied && (k0 < 0 || k1 >= self.dims[i] as i64) {
                return true;
            }
            let a = k0.max(0);
            let b = k1.min(self.dims[i] as i64 - 1);
            if a > b {
                return false;
            }
            lo[i] = a as usize;
            hi[i] = b as usize;
        }
        let res = self.resolution_m;
        for z in lo[2]..=hi[2] {
            for y in lo[1]..=hi[1] {
                let row = self.index(0, y, z);
                for x in lo[0]..=hi[0] {
                    let idx = row + x;
                    if self.bits[idx / 64] >> (idx % 64) & 1 == 0 {
                        continue;
                    }
                    let vmin = Point3::new(
                        self.lower(0, x as i64),
                        self.lower(1, y as i64),
                        self.lower(2, z as i64),
                    );
                    let vmax = vmin + Vector3::repeat(res);
                    if c.intersects_aabb(&vmin, &vmax) {
                        return true;
                    }
                }
            }
        }
        false
    }
}

/// The arm's validity checker: a state is valid when no link capsule overlaps a blocked voxel of
/// the map snapshot or a static box, and no pair of
/// [`PlanningRobot::self_collision_pairs`] overlaps (self-collision; on by default, see
/// [`ArmCollisionChecker::set_self_collision`]).
#[derive(Debug, Clone)]
pub struct ArmCollisionChecker {
    robot: Arc<PlanningRobot>,
    data: RobotData,
    grid: Option<Arc<VoxelGrid>>,
    boxes: Vec<Obb>,
    self_pairs: Vec<(usize, usize)>,
    check_self: bool,
    /// States checked so far.
    pub states_checked: u64,
}

impl ArmCollisionChecker {
    /// A checker for `robot` (validated here) against an optional map snapshot and static boxes.
    pub fn new(
        robot: Arc<PlanningRobot>,
        grid: Option<Arc<VoxelGrid>>,
        boxes: Vec<Obb>,
    ) -> Result<Self, PlanError> {
        robot.validate()?;
        Ok(Self {
            data: robot.data(),
            self_pairs: robot.self_collision_pairs(),
            check_self: true,
            robot,
            grid,
            boxes,
            states_checked: 0,
        })
    }

    /// Turns the self-collision check of [`StateValidityChecker::is_valid`] on or off.
    pub fn set_self_collision(&mut self, on: bool) {
        self.check_self = on;
    }

    /// The first pair of the robot's capsules (indices into [`RobotData::capsules`], lower
    /// first) that overlap at state `q`, among [`PlanningRobot::self_collision_pairs`];
    /// `Ok(None)` when there is none. Error for a malformed state.
    pub fn self_collision(&mut self, q: &[f64]) -> Result<Option<(usize, usize)>, PlanError> {
        self.robot.capsules(&mut self.data, q)?;
        let caps = &self.data.capsules;
        Ok(self
            .self_pairs
            .iter()
            .copied()
            .find(|&(i, j)| caps[i].intersects_capsule(&caps[j])))
    }

    /// Replaces the map snapshot (after a scan was inserted).
    pub fn set_grid(&mut self, grid: Option<Arc<VoxelGrid>>) {
        self.grid = grid;
    }

    /// Refreshes the map snapshot inside `[min, max]` from `tree` ([`VoxelGrid::refresh_box`]);
    /// copies the snapshot first if someone else shares it. No-op without a snapshot.
    pub fn refresh_grid(
        &mut self,
        tree: &OccupancyOcTree,
        min: &Point3<f64>,
        max: &Point3<f64>,
    ) -> Result<(), PlanError> {
        match &mut self.grid {
            Some(g) => Arc::make_mut(g).refresh_box(tree, min, max),
            None => Ok(()),
        }
    }

    /// The robot.
    pub fn robot(&self) -> &Arc<PlanningRobot> {
        &self.robot
    }

    /// The first collision of state `q` with its surroundings: `(capsule index, Some(box
    /// index))` for a static box, `(capsule index, None)` for the map. `Ok(None)` when the state
    /// is free of them (self-collision is [`Self::self_collision`]). Error for a state of the
    /// wrong length or with non-finite values.
    pub fn first_collision(
        &mut self,
        q: &[f64],
    ) -> Result<Option<(usize, Option<usize>)>, PlanError> {
        self.states_checked += 1;
        self.robot.capsules(&mut self.data, q)?;
        for (ci, c) in self.data.capsules.iter().enumerate() {
            for (bi, b) in self.boxes.iter().enumerate() {
                if c.intersects_obb(b) {
                    return Ok(Some((ci, Some(bi))));
                }
            }
            if let Some(g) = &self.grid {
                if g.capsule_collides(c) {
                    return Ok(Some((ci, None)));
                }
            }
        }
        Ok(None)
    }
}

impl StateValidityChecker for ArmCollisionChecker {
    /// Valid when free of the surroundings and (unless turned off) of self-collision; a
    /// malformed state is invalid.
    fn is_valid(&mut self, q: &[f64]) -> bool {
        if !matches!(self.first_collision(q), Ok(None)) {
            return false;
        }
        // `first_collision` left this state's capsules in `data`.
        let caps = &self.data.capsules;
        !(self.check_self
            && self
                .self_pairs
                .iter()
                .any(|&(i, j)| caps[i].intersects_capsule(&caps[j])))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn p(x: f64, y: f64, z: f64) -> Point3<f64> {
        Point3::new(x, y, z)
    }

    #[test]
    fn segment_box_distance_by_hand() {
        let (mn, mx) = (p(0.0, 0.0, 0.0), p(1.0, 1.0, 1.0));
        // Parallel to the x axis, 0.5 above the top face: distance 0.5 over its whole length.
        let d = segment_aabb_distance_sq(&p(-1.0, 0.5, 1.5), &p(2.0, 0.5, 1.5), &mn, &mx);
        assert!((d - 0.25).abs() < 1e-12);
        // Passing the edge (x = 1, y = 1) diagonally at distance: the line x + y = 3 in z = 0.5;
        // the nearest point of the edge is (1, 1), at distance |1 + 1 − 3| / √2 = 1/√2.
        let d = segment_aabb_distance_sq(&p(3.0, 0.0, 0.5), &p(0.0, 3.0, 0.5), &mn, &mx);
        assert!((d - 0.5).abs() < 1e-12, "{d}");
        // Piercing the box.
        assert_eq!(
            segment_aabb_distance_sq(&p(-1.0, 0.5, 0.5), &p(2.0, 0.5, 0.5), &mn, &mx),
            0.0
        );
        // A point (zero-length segment) off a corner: distance √3 · 1.
        let d = segment_aabb_distance_sq(&p(2.0, 2.0, 2.0), &p(2.0, 2.0, 2.0), &mn, &mx);
        assert!((d - 3.0).abs() < 1e-12);
    }

    proptest! {
        /// The closed form against dense sampling of the segment: never above the sampled
        /// minimum, and below it by no more than the sampling can miss.
        #[test]
        fn segment_box_distance_matches_sampling(
            a in prop::array::uniform3(-2.0f64..2.0),
            b in prop::array::uniform3(-2.0f64..2.0),
            lo in prop::array::uniform3(-1.0f64..0.0),
            size in prop::array::uniform3(0.05f64..1.0),
        ) {
            let (a, b) = (p(a[0], a[1], a[2]), p(b[0], b[1], b[2]));
            let mn = p(lo[0], lo[1], lo[2]);
            let mx = p(lo[0] + size[0], lo[1] + size[1], lo[2] + size[2]);
            let exact = segment_aabb_distance_sq(&a, &b, &mn, &mx).sqrt();
            let n = 4000;
            let mut sampled = f64::INFINITY;
            for j in 0..=n {
                let x = a + (b - a) * (j as f64 / n as f64);
                let c = x.coords.zip_zip_map(&mn.coords, &mx.coords, |v, l, h| v.clamp(l, h));
                sampled = sampled.min((x.coords - c).norm());
            }
            let step = (b - a).norm() / n as f64;
            prop_assert!(exact <= sampled + 1e-9);
            prop_assert!(sampled - exact <= step + 1e-9);
        }
    }

    #[test]
    fn segment_segment_distance_by_hand() {
        let d = |a: Point3<f64>, b: Point3<f64>, c: Point3<f64>, e: Point3<f64>| {
            segment_segment_distance_sq(&a, &b, &c, &e).sqrt()
        };
        // Crossing at right angles 0.3 apart in z.
        let x = d(
            p(-1.0, 0.0, 0.0),
            p(1.0, 0.0, 0.0),
            p(0.0, -1.0, 0.3),
            p(0.0, 1.0, 0.3),
        );
        assert!((x - 0.3).abs() < 1e-15);
        // Parallel, overlapping in x, 0.2 apart.
        let x = d(
            p(0.0, 0.0, 0.0),
            p(1.0, 0.0, 0.0),
            p(0.5, 0.2, 0.0),
            p(2.0, 0.2, 0.0),
        );
        assert!((x - 0.2).abs() < 1e-15);
        // Collinear, a gap of 0.5 between the ends.
        let x = d(
            p(0.0, 0.0, 0.0),
            p(1.0, 0.0, 0.0),
            p(1.5, 0.0, 0.0),
            p(3.0, 0.0, 0.0),
        );
        assert!((x - 0.5).abs() < 1e-15);
        // End to end beyond the lines' closest points: (1, 0, 0) to (2, 1, 0), √2.
        let x = d(
            p(0.0, 0.0, 0.0),
            p(1.0, 0.0, 0.0),
            p(2.0, 1.0, 0.0),
            p(2.0, 3.0, 0.0),
        );
        assert!((x - 2f64.sqrt()).abs() < 1e-15);
        // A point against a segment, and two points (3-4-5).
        let x = d(
            p(0.5, 0.7, 0.0),
            p(0.5, 0.7, 0.0),
            p(0.0, 0.0, 0.0),
            p(1.0, 0.0, 0.0),
        );
        assert!((x - 0.7).abs() < 1e-15);
        let x = d(
            p(0.0, 0.0, 0.0),
            p(0.0, 0.0, 0.0),
            p(3.0, 4.0, 0.0),
            p(3.0, 4.0, 0.0),
        );
        assert!((x - 5.0).abs() < 1e-15);
    }

    proptest! {
        /// The closed form against dense sampling of both segments.
        #[test]
        fn segment_segment_distance_matches_sampling(
            a in prop::array::uniform3(-1.0f64..1.0),
            b in prop::array::uniform3(-1.0f64..1.0),
            c in prop::array::uniform3(-1.0f64..1.0),
            e in prop::array::uniform3(-1.0f64..1.0),
        ) {
            let (a, b) = (p(a[0], a[1], a[2]), p(b[0], b[1], b[2]));
            let (c, e) = (p(c[0], c[1], c[2]), p(e[0], e[1], e[2]));
            let exact = segment_segment_distance_sq(&a, &b, &c, &e).sqrt();
            // For each sample of the first segment, the exact point–segment distance.
            let n = 2000;
            let mut sampled = f64::INFINITY;
            for j in 0..=n {
                let x = a + (b - a) * (j as f64 / n as f64);
                sampled = sampled.min(segment_segment_distance_sq(&x, &x, &c, &e).sqrt());
            }
            let step = (b - a).norm() / n as f64;
            prop_assert!(exact <= sampled + 1e-9);
            prop_assert!(sampled - exact <= step + 1e-9);
            // Symmetric.
            let swapped = segment_segment_distance_sq(&c, &e, &a, &b).sqrt();
            prop_assert!((swapped - exact).abs() < 1e-9);
        }
    }

    #[test]
    fn obb_rotated_by_hand() {
        // A 1 m cube rotated 45° about z at the origin reaches x = √2/2 ≈ 0.707.
        let obb = Obb::new(
            Pose::rotation(Vector3::z() * std::f64::consts::FRAC_PI_4),
            Vector3::repeat(1.0),
        )
        .unwrap();
        let near = Capsule {
            a: p(0.75, -1.0, 0.0),
            b: p(0.75, 1.0, 0.0),
            radius_m: 0.05,
        };
        let far = Capsule {
            a: p(0.8, -1.0, 0.0),
            b: p(0.8, 1.0, 0.0),
            radius_m: 0.05,
        };
        assert!(near.intersects_obb(&obb)); // 0.75 − 0.707 = 0.043 < 0.05
        assert!(!far.intersects_obb(&obb)); // 0.093 > 0.05
        assert!(Obb::new(Pose::identity(), Vector3::new(1.0, 0.0, 1.0)).is_err());
    }
}
