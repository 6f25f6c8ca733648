//! The occupancy octree: storage, OctoMap's per-voxel update and pruning rules, queries.
//!
//! Storage is hand-written (no crate offers an occupancy octree with OctoMap's semantics): an
//! arena of *child blocks*, one per inner node, each holding its eight children as an `f32`
//! log-odds value and a `u32` link (a child block index, `LEAF` or `UNKNOWN`). That is 64
//! bytes per inner node and nothing per leaf, against OctoMap's 16-byte node plus 64-byte child
//! pointer array. Slot 0 of block 0 holds the root.
//!
//! Invariants, as in OctoMap after `updateNode` with `lazy_eval = false`: an inner node's value is
//! the maximum of its existing children's; eight leaf children with equal values are collapsed
//! into their parent ("pruned"); a leaf above the finest level stands for all voxels below it.

use crate::key::{KeySpace, OcTreeKey, TREE_DEPTH};
use crate::params::{probability, LogOddsParams, OccupancyParams};
use crate::MapError;
use seagrasp_geometry::Point3;

/// Link of a child that does not exist (unknown space).
pub(crate) const UNKNOWN: u32 = u32::MAX;
/// Link of a child that exists and has no children.
pub(crate) const LEAF: u32 = u32::MAX - 1;

/// The eight children of one inner node.
#[derive(Debug, Clone, Copy, PartialEq)]
#[repr(C)]
pub(crate) struct Block {
    pub(crate) value: [f32; 8],
    pub(crate) child: [u32; 8],
}

pub(crate) const EMPTY_BLOCK: Block = Block {
    value: [0.0; 8],
    child: [UNKNOWN; 8],
};

/// State of a point or voxel in the map.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Occupancy {
    /// Never observed: no node covers it.
    Unknown,
    /// Observed, log-odds below the occupancy threshold.
    Free,
    /// Observed, log-odds at or above the occupancy threshold (OctoMap's `isNodeOccupied`).
    Occupied,
}

/// A leaf of the tree: a voxel, or a pruned node standing for the `8^(16 - depth)` voxels below it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Leaf {
    /// Key of the node's lowest-corner voxel (low `16 - depth` bits zero).
    pub key: OcTreeKey,
    /// Depth in the tree: 16 for a single voxel, less for a pruned node.
    pub depth: u32,
    /// Log-odds occupancy.
    pub log_odds: f32,
    /// Centre of the node, metres.
    pub center: [f64; 3],
    /// Edge length of the node, metres.
    pub size_m: f64,
}

/// An occupancy octree with OctoMap's semantics (see the crate docs).
///
/// Immutable parameters (resolution, sensor model) and the mutable tree live together here, as in
/// OctoMap; every query takes `&self`, so a planner can share a snapshot across threads.
#[derive(Debug, Clone)]
pub struct OccupancyOcTree {
    pub(crate) keys: KeySpace,
    params: OccupancyParams,
    pub(crate) lo: LogOddsParams,
    pub(crate) blocks: Vec<Block>,
    free_blocks: Vec<u32>,
    pub(crate) num_nodes: usize,
}

impl OccupancyOcTree {
    /// An empty tree with voxels of `resolution_m` metres and the given sensor model.
    pub fn new(resolution_m: f64, params: OccupancyParams) -> Result<Self, MapError> {
        if !(resolution_m.is_finite() && resolution_m > 0.0) {
            return Err(MapError::Param {
                field: "resolution_m",
                value: resolution_m,
                reason: "must be a positive number of metres",
            });
        }
        let lo = params.validate()?;
        Ok(Self {
            keys: KeySpace::new(resolution_m),
            params,
            lo,
            blocks: vec![EMPTY_BLOCK],
            free_blocks: Vec::new(),
            num_nodes: 0,
        })
    }

    /// An empty tree with OctoMap's default sensor model.
    pub fn with_resolution(resolution_m: f64) -> Result<Self, MapError> {
        Self::new(resolution_m, OccupancyParams::default())
    }

    /// Voxel edge length, metres.
    pub fn resolution(&self) -> f64 {
        self.keys.resolution()
    }

    /// The key space (coordinate ↔ key conversions).
    pub fn key_space(&self) -> &KeySpace {
        &self.keys
    }

    /// The sensor model in probabilities.
    pub fn params(&self) -> &OccupancyParams {
        &self.params
    }

    /// The sensor model in `f32` log-odds.
    pub fn log_odds_params(&self) -> &LogOddsParams {
        &self.lo
    }

    /// Number of nodes (inner nodes and leaves, root included), OctoMap's `size()`.
    pub fn num_nodes(&self) -> usize {
        self.num_nodes
    }

    /// `true` when nothing has been observed.
    pub fn is_empty(&self) -> bool {
        self.blocks[0].child[0] == UNKNOWN
    }

    /// Removes every node (the map becomes all unknown).
    pub fn clear(&mut self) {
        self.blocks.clear();
        self.blocks.push(EMPTY_BLOCK);
        self.free_blocks.clear();
        self.num_nodes = 0;
    }

    /// Bytes of memory the tree holds (arena capacity, free list, the struct itself).
    pub fn memory_usage_bytes(&self) -> usize {
        std::mem::size_of::<Self>()
            + self.blocks.capacity() * std::mem::size_of::<Block>()
            + self.free_blocks.capacity() * std::mem::size_of::<u32>()
    }

    /// Bytes of memory per node, the measure OctoMap's `memoryUsage() / size()` gives.
    pub fn bytes_per_node(&self) -> f64 {
        if self.num_nodes == 0 {
            return 0.0;
        }
        self.memory_usage_bytes() as f64 / self.num_nodes as f64
    }

    /// `true` for a log-odds value at or above the occupancy threshold.
    #[inline]
    pub fn is_occupied_log_odds(&self, log_odds: f32) -> bool {
        log_odds >= self.lo.threshold
    }

    fn occupancy_of(&self, log_odds: f32) -> Occupancy {
        if self.is_occupied_log_odds(log_odds) {
            Occupancy::Occupied
        } else {
            Occupancy::Free
        }
    }

    // ---------------------------------------------------------------- storage primitives

    fn alloc_block(&mut self, block: Block) -> u32 {
        if let Some(i) = self.free_blocks.pop() {
            self.blocks[i as usize] = block;
            i
        } else {
            // grow by a quarter, not the doubling of `Vec::push`: the arena is the map's memory,
            // and a half-empty doubling would cost up to 2× the bytes per node
            if self.blocks.len() == self.blocks.capacity() {
                self.blocks.reserve_exact((self.blocks.len() / 4).max(256));
            }
            self.blocks.push(block);
            (self.blocks.len() - 1) as u32
        }
    }

    fn release_block(&mut self, i: u32) {
        self.free_blocks.push(i);
    }

    /// Makes node `(b, i)` an inner node and returns its child block: an unknown node is created
    /// with log-odds 0 and no children (OctoMap's `createNodeChild`), a leaf is expanded into eight
    /// leaves of its value (`expandNode`).
    #[inline]
    pub(crate) fn descend(&mut self, b: u32, i: usize) -> u32 {
        let link = self.blocks[b as usize].child[i];
        match link {
            UNKNOWN => {
                self.num_nodes += 1;
                let nb = self.alloc_block(EMPTY_BLOCK);
                let blk = &mut self.blocks[b as usize];
                blk.value[i] = 0.0;
                blk.child[i] = nb;
                nb
            }
            LEAF => {
                let v = self.blocks[b as usize].value[i];
                self.num_nodes += 8;
                let nb = self.alloc_block(Block {
                    value: [v; 8],
                    child: [LEAF; 8],
                });
                self.blocks[b as usize].child[i] = nb;
                nb
            }
            cb => cb,
        }
    }

    /// After the children of inner node `(b, i)` changed: prune it if its eight children are
    /// equal leaves (`pruneNode`), otherwise set its value to their maximum
    /// (`updateOccupancyChildren`).
    #[inline]
    pub(crate) fn finish(&mut self, b: u32, i: usize) {
        let cb = self.blocks[b as usize].child[i];
        if cb == UNKNOWN || cb == LEAF {
            return;
        }
        let blk = self.blocks[cb as usize];
        let v0 = blk.value[0];
        let collapsible =
            blk.child.iter().all(|&c| c == LEAF) && blk.value.iter().all(|&v| v == v0);
        if collapsible {
            let parent = &mut self.blocks[b as usize];
            parent.value[i] = v0;
            parent.child[i] = LEAF;
            self.num_nodes -= 8;
            self.release_block(cb);
        } else {
            self.set_inner_value(b, i);
        }
    }

    /// Sets inner node `(b, i)` to the maximum of its children without pruning.
    pub(crate) fn set_inner_value(&mut self, b: u32, i: usize) {
        let cb = self.blocks[b as usize].child[i];
        if cb == UNKNOWN || cb == LEAF {
            return;
        }
        let blk = self.blocks[cb as usize];
        let mut m = -f32::MAX;
        for k in 0..8 {
            if blk.child[k] != UNKNOWN && blk.value[k] > m {
                m = blk.value[k];
            }
        }
        self.blocks[b as usize].value[i] = m;
    }

    /// Adds `delta` to voxel `(b, i)` at the finest level, creating it at log-odds 0 if unknown,
    /// and clamps (`updateNodeLogOdds`).
    #[inline]
    pub(crate) fn apply_voxel(&mut self, b: u32, i: usize, delta: f32) {
        let (min, max) = (self.lo.clamp_min, self.lo.clamp_max);
        let blk = &mut self.blocks[b as usize];
        if blk.child[i] == UNKNOWN {
            blk.child[i] = LEAF;
            blk.value[i] = 0.0;
            self.num_nodes += 1;
        }
        let mut v = blk.value[i] + delta;
        if v < min {
            v = min;
        } else if v > max {
            v = max;
        }
        blk.value[i] = v;
    }

    // ---------------------------------------------------------------- single-voxel updates

    /// Integrates one hit (`occupied = true`) or miss into the voxel `key`, exactly as OctoMap's
    /// `updateNode(key, occupied, lazy_eval = false)`: early return when the covering node is
    /// already clamped in that direction, expansion of a pruned node, pruning on the way back.
    pub fn update_key(&mut self, key: OcTreeKey, occupied: bool) {
        let delta = if occupied { self.lo.hit } else { self.lo.miss };
        self.update_key_log_odds(key, delta);
    }

    /// Adds `delta` log-odds to voxel `key` with OctoMap's `updateNode(key, float, false)` rules.
    pub fn update_key_log_odds(&mut self, key: OcTreeKey, delta: f32) {
        if let Some((v, _)) = self.search_key(key) {
            if (delta >= 0.0 && v >= self.lo.clamp_max) || (delta <= 0.0 && v <= self.lo.clamp_min)
            {
                return;
            }
        }
        let mut path = [(0u32, 0usize); TREE_DEPTH as usize];
        let (mut b, mut i) = (0u32, 0usize);
        for (depth, slot) in path.iter_mut().enumerate() {
            *slot = (b, i);
            b = self.descend(b, i);
            i = key.child_index(depth as u32);
        }
        self.apply_voxel(b, i, delta);
        for &(pb, pi) in path.iter().rev() {
            self.finish(pb, pi);
        }
    }

    /// Integrates a hit or miss at a point; error if the point is outside the tree or not finite.
    pub fn update_point(&mut self, p: &Point3, occupied: bool) -> Result<(), MapError> {
        let key = self.key_of(p)?;
        self.update_key(key, occupied);
        Ok(())
    }

    /// Key of the voxel containing `p` (coordinates rounded to `f32` as OctoMap's `point3d`).
    pub fn key_of(&self, p: &Point3) -> Result<OcTreeKey, MapError> {
        let q = [p.x as f32, p.y as f32, p.z as f32];
        if !q.iter().all(|c| c.is_finite()) {
            return Err(MapError::NonFinite {
                what: "point",
                index: 0,
            });
        }
        self.keys.point_to_key(q).ok_or(MapError::OutOfBounds {
            x: p.x,
            y: p.y,
            z: p.z,
            half_extent_m: self.half_extent_m(),
        })
    }

    /// Half the edge of the cube the tree can address (32768 voxels), metres.
    pub fn half_extent_m(&self) -> f64 {
        self.resolution() * 32768.0
    }

    // ---------------------------------------------------------------- queries

    /// The deepest node on the path to `key`: its log-odds and depth, `None` if unknown
    /// (OctoMap's `search`).
    pub fn search_key(&self, key: OcTreeKey) -> Option<(f32, u32)> {
        let (mut b, mut i) = (0u32, 0usize);
        for depth in 0..=TREE_DEPTH {
            let blk = &self.blocks[b as usize];
            match blk.child[i] {
                UNKNOWN => return None,
                LEAF => return Some((blk.value[i], depth)),
                cb => {
                    if depth == TREE_DEPTH {
                        return None;
                    }
                    b = cb;
                    i = key.child_index(depth);
                }
            }
        }
        None
    }

    /// Occupancy of the voxel `key`.
    pub fn occupancy_key(&self, key: OcTreeKey) -> Occupancy {
        match self.search_key(key) {
            None => Occupancy::Unknown,
            Some((v, _)) => self.occupancy_of(v),
        }
    }

    /// Occupancy at a point: unknown, free or occupied.
    pub fn occupancy_at(&self, p: &Point3) -> Result<Occupancy, MapError> {
        Ok(self.occupancy_key(self.key_of(p)?))
    }

    /// Occupancy probability at a point, `None` where unknown.
    pub fn probability_at(&self, p: &Point3) -> Result<Option<f64>, MapError> {
        Ok(self
            .search_key(self.key_of(p)?)
            .map(|(v, _)| probability(v)))
    }

    /// Calls `f` for every leaf, depth-first in child-index (Morton) order.
    pub fn for_each_leaf(&self, mut f: impl FnMut(&Leaf)) {
        self.visit_leaves([0, 0, 0], [u16::MAX; 3], &mut f);
    }

    /// Calls `f` for every leaf that overlaps the axis-aligned box `[min, max]` (metres; a leaf
    /// counts when any of its voxels' keys lies in the box's key range, as OctoMap's
    /// `leaf_bbx_iterator`). Error for a non-finite or inverted box; the box is clipped to the tree.
    pub fn for_each_leaf_in_box(
        &self,
        min: &Point3,
        max: &Point3,
        mut f: impl FnMut(&Leaf),
    ) -> Result<(), MapError> {
        let (kmin, kmax) = self.box_keys(min, max)?;
        self.visit_leaves(kmin, kmax, &mut f);
        Ok(())
    }

    /// The occupied leaves overlapping the box `[min, max]`.
    pub fn occupied_leaves_in_box(
        &self,
        min: &Point3,
        max: &Point3,
    ) -> Result<Vec<Leaf>, MapError> {
        let mut out = Vec::new();
        let thr = self.lo.threshold;
        self.for_each_leaf_in_box(min, max, |l| {
            if l.log_odds >= thr {
                out.push(*l);
            }
        })?;
        Ok(out)
    }

    /// Number of leaves (OctoMap's `getNumLeafNodes`).
    pub fn num_leaf_nodes(&self) -> usize {
        let mut n = 0;
        self.for_each_leaf(|_| n += 1);
        n
    }

    fn box_keys(&self, min: &Point3, max: &Point3) -> Result<([u16; 3], [u16; 3]), MapError> {
        let mut kmin = [0u16; 3];
        let mut kmax = [0u16; 3];
        for a in 0..3 {
            let (lo, hi) = (min[a], max[a]);
            if !(lo.is_finite() && hi.is_finite()) {
                return Err(MapError::NonFinite {
                    what: "box corner",
                    index: a,
                });
            }
            if lo > hi {
                return Err(MapError::InvertedBox {
                    axis: a,
                    min: lo,
                    max: hi,
                });
            }
            let clip = |c: f64| {
                let s = (c / self.resolution()).floor() + 32768.0;
                s.clamp(0.0, 65535.0) as u16
            };
            kmin[a] = clip(lo);
            kmax[a] = clip(hi);
        }
        Ok((kmin, kmax))
    }

    fn visit_leaves(&self, kmin: [u16; 3], kmax: [u16; 3], f: &mut impl FnMut(&Leaf)) {
        if self.is_empty() {
            return;
        }
        // Explicit stack: (block, slot, depth, key of the node's lowest corner).
        let mut stack: Vec<(u32, usize, u32, [u16; 3])> = vec![(0, 0, 0, [0, 0, 0])];
        while let Some((b, i, depth, key)) = stack.pop() {
            let blk = &self.blocks[b as usize];
            let link = blk.child[i];
            if link == UNKNOWN {
                continue;
            }
            let span = 1u32 << (TREE_DEPTH - depth);
            let overlaps = (0..3).all(|a| {
                let lo = u32::from(key[a]);
                lo <= u32::from(kmax[a]) && lo + span > u32::from(kmin[a])
            });
            if !overlaps {
                continue;
            }
            if link == LEAF || depth == TREE_DEPTH {
                let k = OcTreeKey(key);
                f(&Leaf {
                    key: k,
                    depth,
                    log_odds: blk.value[i],
                    center: self.keys.node_center(k, depth),
                    size_m: self.keys.node_size(depth),
                });
                continue;
            }
            let half = (span / 2) as u16;
            // push in reverse so children pop in index order
            for c in (0..8).rev() {
                let ck = [
                    key[0] + if c & 1 != 0 { half } else { 0 },
                    key[1] + if c & 2 != 0 { half } else { 0 },
                    key[2] + if c & 4 != 0 { half } else { 0 },
                ];
                stack.push((link, c, depth + 1, ck));
            }
        }
    }

    // ---------------------------------------------------------------- whole-tree operations

    /// Collapses every set of eight equal leaf siblings, bottom-up, until none is left. Updates
    /// keep the tree pruned already; this is for trees read from files pruned less.
    pub fn prune(&mut self) {
        if !self.is_empty() {
            self.prune_recurs(0, 0);
        }
    }

    fn prune_recurs(&mut self, b: u32, i: usize) {
        let link = self.blocks[b as usize].child[i];
        if link == UNKNOWN || link == LEAF {
            return;
        }
        for c in 0..8 {
            self.prune_recurs(link, c);
        }
        self.finish(b, i);
    }

    /// Sets every node to the clamping bound on its side of the threshold and prunes
    /// (OctoMap's `toMaxLikelihood` followed by a full prune).
    pub fn to_max_likelihood(&mut self) {
        let (thr, min, max) = (self.lo.threshold, self.lo.clamp_min, self.lo.clamp_max);
        for blk in &mut self.blocks {
            for k in 0..8 {
                if blk.child[k] != UNKNOWN {
                    blk.value[k] = if blk.value[k] >= thr { max } else { min };
                }
            }
        }
        self.prune();
    }

    /// Link and value of the root: `(UNKNOWN | LEAF | block, log-odds)`.
    pub(crate) fn root(&self) -> (u32, f32) {
        (self.blocks[0].child[0], self.blocks[0].value[0])
    }

    /// Builds a tree from a closure that fills it, used by the file readers.
    pub(crate) fn set_root(&mut self, link: u32, value: f32) {
        self.blocks[0].child[0] = link;
        self.blocks[0].value[0] = value;
    }

    pub(crate) fn push_block(&mut self, block: Block) -> u32 {
        self.alloc_block(block)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tree() -> OccupancyOcTree {
        OccupancyOcTree::with_resolution(0.1).unwrap()
    }

    #[test]
    fn first_update_from_unknown() {
        let mut t = tree();
        let k = OcTreeKey([32768, 32768, 32768]);
        assert_eq!(t.occupancy_key(k), Occupancy::Unknown);
        t.update_key(k, true);
        let (v, d) = t.search_key(k).unwrap();
        assert_eq!(v, t.lo.hit);
        assert_eq!(d, 16);
        // root + 16 levels of one node each
        assert_eq!(t.num_nodes(), 17);
        assert_eq!(t.occupancy_key(k), Occupancy::Occupied);
        t.update_key(k, false);
        assert_eq!(t.search_key(k).unwrap().0, t.lo.hit + t.lo.miss);
    }

    #[test]
    fn clamping_holds_at_bounds() {
        let mut t = tree();
        let k = OcTreeKey([1, 2, 3]);
        for _ in 0..20 {
            t.update_key(k, true);
        }
        assert_eq!(t.search_key(k).unwrap().0, t.lo.clamp_max);
        for _ in 0..40 {
            t.update_key(k, false);
        }
        assert_eq!(t.search_key(k).unwrap().0, t.lo.clamp_min);
    }

    #[test]
    fn eight_equal_siblings_prune_and_expand_again() {
        let mut t = tree();
        // the 8 voxels of one depth-15 node: keys 32768..32770 per axis
        for c in 0..8u16 {
            let k = OcTreeKey([
                32768 + (c & 1),
                32768 + ((c >> 1) & 1),
                32768 + ((c >> 2) & 1),
            ]);
            t.update_key(k, false);
            if c < 7 {
                assert_eq!(t.num_nodes(), 17 + c as usize, "after {c}");
            }
        }
        // pruned: the depth-15 node is now a leaf; 16 nodes from root to it
        assert_eq!(t.num_nodes(), 16);
        let (v, d) = t.search_key(OcTreeKey([32769, 32768, 32769])).unwrap();
        assert_eq!((v, d), (t.lo.miss, 15));
        // one more hit on one voxel expands it again (8 children)
        t.update_key(OcTreeKey([32769, 32769, 32769]), true);
        assert_eq!(t.num_nodes(), 24);
        assert_eq!(
            t.search_key(OcTreeKey([32769, 32769, 32769])).unwrap().1,
            16
        );
        // parent value is the max of its children
        let (pv, _) = {
            let mut n = None;
            t.for_each_leaf(|l| {
                if l.log_odds > 0.0 {
                    n = Some((l.log_odds, l.depth));
                }
            });
            n.unwrap()
        };
        assert_eq!(pv, t.lo.miss + t.lo.hit);
        assert_eq!(t.num_leaf_nodes(), 8);
    }

    #[test]
    fn pruned_leaf_at_clamp_skips_update() {
        let mut t = tree();
        for _ in 0..10 {
            for c in 0..8u16 {
                t.update_key(OcTreeKey([c & 1, (c >> 1) & 1, (c >> 2) & 1]), false);
            }
        }
        let n = t.num_nodes();
        t.update_key(OcTreeKey([0, 0, 0]), false);
        assert_eq!(t.num_nodes(), n);
        assert_eq!(
            t.search_key(OcTreeKey([1, 1, 1])).unwrap(),
            (t.lo.clamp_min, 15)
        );
    }

    #[test]
    fn box_query_and_bad_boxes() {
        let mut t = tree();
        t.update_point(&Point3::new(0.05, 0.05, 0.05), true)
            .unwrap();
        t.update_point(&Point3::new(1.05, 0.05, 0.05), true)
            .unwrap();
        t.update_point(&Point3::new(0.55, 0.05, 0.05), false)
            .unwrap();
        let occ = t
            .occupied_leaves_in_box(&Point3::new(-0.1, -0.1, -0.1), &Point3::new(0.6, 0.1, 0.1))
            .unwrap();
        assert_eq!(occ.len(), 1);
        assert!((occ[0].center[0] - 0.05).abs() < 1e-12 && (occ[0].size_m - 0.1).abs() < 1e-12);
        let all = t
            .occupied_leaves_in_box(&Point3::new(-5.0, -5.0, -5.0), &Point3::new(5.0, 5.0, 5.0))
            .unwrap();
        assert_eq!(all.len(), 2);
        assert!(matches!(
            t.occupied_leaves_in_box(&Point3::new(1.0, 0.0, 0.0), &Point3::new(0.0, 1.0, 1.0)),
            Err(MapError::InvertedBox { axis: 0, .. })
        ));
        assert_eq!(
            t.occupancy_at(&Point3::new(0.55, 0.0, 0.0)).unwrap(),
            Occupancy::Free
        );
        assert_eq!(
            t.occupancy_at(&Point3::new(0.75, 0.0, 0.0)).unwrap(),
            Occupancy::Unknown
        );
        assert!(t.occupancy_at(&Point3::new(1e6, 0.0, 0.0)).is_err());
    }
}
