//! Scan insertion: OctoMap's `insertPointCloud(scan, origin, maxrange, lazy_eval = false)`.
//!
//! Semantics (OctoMap's `computeUpdate`): every ray from the sensor origin to an end point marks
//! the voxels it passes free and the end point's voxel occupied; a voxel is updated at most once
//! per scan, occupied winning over free; a point farther than the maximum range marks free only
//! the voxels up to the maximum range along its ray, and no hit.
//!
//! How it is fast (OctoMap keeps every key in an `unordered_set` and walks the tree from the root
//! for each): the rays are traversed in parallel (rayon, one task per thread) into a dense bit
//! map over the scan's bounding box, one bit per voxel, the DDA stepping the bit index by a
//! stride per axis (`DenseBox`); a scan whose box would need more than 2²⁷ bits goes into a
//! hash map of *bricks* instead (16³-voxel bit sets by brick coordinate). Either way the bits end
//! up in bricks, Morton order inside each, sorted by Morton code and applied to the tree in one
//! depth-first pass, which visits each touched node once and tests whole sub-cubes for updates
//! with word operations.

use crate::key::{morton, OcTreeKey};
use crate::ray::{for_each_ray_key, norm_f32, sub, walk_ray, walk_ray_indexed, VoxelIndexing};
use crate::tree::{OccupancyOcTree, LEAF};
use crate::MapError;
use rayon::prelude::*;
use rustc_hash::FxHashMap;
use seagrasp_geometry::{Point3, Pose};

/// What a scan insertion did.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct ScanUpdate {
    /// Points in the scan.
    pub points: usize,
    /// Points beyond the maximum range (free space up to it, no hit).
    pub beyond_max_range: usize,
    /// Points whose ray or end point left the tree (skipped as OctoMap skips them).
    pub out_of_tree: usize,
    /// Distinct voxels updated as free.
    pub free_voxels: usize,
    /// Distinct voxels updated as occupied.
    pub occupied_voxels: usize,
}

const BRICK_WORDS: usize = 64; // 4096 voxels

/// One 16³ block of voxels: which are seen free and which occupied in this scan.
#[derive(Clone)]
struct Brick {
    coord: [u16; 3],
    free: [u64; BRICK_WORDS],
    occ: [u64; BRICK_WORDS],
}

/// Bit position inside its brick (Morton order) of a voxel's low 4 bits of x and y
/// (index `x & 15 | (y & 15) << 4`), and of z.
const LOCAL_XY: [u16; 256] = {
    let mut t = [0u16; 256];
    let mut i = 0;
    while i < 256 {
        t[i] = dilate4(i & 15) | (dilate4(i >> 4) << 1);
        i += 1;
    }
    t
};
const LOCAL_Z: [u16; 16] = {
    let mut t = [0u16; 16];
    let mut i = 0;
    while i < 16 {
        t[i] = dilate4(i) << 2;
        i += 1;
    }
    t
};

const fn dilate4(v: usize) -> u16 {
    let mut out = 0u16;
    let mut b = 0;
    while b < 4 {
        out |= (((v >> b) & 1) << (3 * b)) as u16;
        b += 1;
    }
    out
}

/// Packed key (`x | y << 16 | z << 32`) with the low 4 bits of each axis cleared: the brick.
const BRICK_MASK: u64 = 0x0000_fff0_fff0_fff0;

#[inline]
fn local_bit(p: u64) -> usize {
    (LOCAL_XY[((p & 15) | ((p >> 12) & 0xf0)) as usize] | LOCAL_Z[((p >> 32) & 15) as usize])
        as usize
}

/// The voxels one scan touches, as bricks.
#[derive(Default)]
struct BrickSet {
    index: FxHashMap<u64, u32>,
    bricks: Vec<Brick>,
    last: u64,
    last_idx: u32,
    has_last: bool,
    beyond: usize,
    out_of_tree: usize,
}

impl BrickSet {
    #[inline(always)]
    fn brick(&mut self, p: u64) -> &mut Brick {
        let id = p & BRICK_MASK;
        if self.has_last && id == self.last {
            return &mut self.bricks[self.last_idx as usize];
        }
        self.brick_slow(id)
    }

    #[inline(never)]
    fn brick_slow(&mut self, id: u64) -> &mut Brick {
        {
            let next = self.bricks.len() as u32;
            let idx = *self.index.entry(id).or_insert(next);
            if idx == next {
                self.bricks.push(Brick {
                    coord: [
                        (id >> 4) as u16 & 0xfff,
                        (id >> 20) as u16 & 0xfff,
                        (id >> 36) as u16 & 0xfff,
                    ],
                    free: [0; BRICK_WORDS],
                    occ: [0; BRICK_WORDS],
                });
            }
            self.last = id;
            self.last_idx = idx;
            self.has_last = true;
        }
        &mut self.bricks[self.last_idx as usize]
    }

    #[inline]
    fn mark_free(&mut self, p: u64) {
        let bit = local_bit(p);
        self.brick(p).free[bit >> 6] |= 1 << (bit & 63);
    }

    #[inline]
    fn mark_occupied(&mut self, k: [u16; 3]) {
        let p = crate::ray::pack_key(k);
        let bit = local_bit(p);
        self.brick(p).occ[bit >> 6] |= 1 << (bit & 63);
    }

    fn merge(mut self, mut other: BrickSet) -> BrickSet {
        if other.bricks.len() > self.bricks.len() {
            std::mem::swap(&mut self, &mut other);
        }
        self.has_last = false;
        for b in other.bricks {
            let p = brick_id(b.coord);
            match self.index.get(&p) {
                Some(&i) => {
                    let t = &mut self.bricks[i as usize];
                    for w in 0..BRICK_WORDS {
                        t.free[w] |= b.free[w];
                        t.occ[w] |= b.occ[w];
                    }
                }
                None => {
                    self.index.insert(p, self.bricks.len() as u32);
                    self.bricks.push(b);
                }
            }
        }
        self.beyond += other.beyond;
        self.out_of_tree += other.out_of_tree;
        self
    }
}

/// Rays into the hash map of bricks: for scans whose bounding box is too large for a dense bit map.
fn trace_sparse(
    keys: &crate::key::KeySpace,
    origin: [f32; 3],
    rays: &[([f32; 3], bool)],
) -> BrickSet {
    let one = |set: &mut BrickSet, &(end, _): &([f32; 3], bool)| {
        walk_ray(keys, origin, end, |k| set.mark_free(k));
    };
    rays.par_chunks(per_thread_chunk(rays.len()))
        .map(|chunk| {
            let mut set = BrickSet::default();
            chunk.iter().for_each(|r| one(&mut set, r));
            set
        })
        .reduce(BrickSet::default, BrickSet::merge)
}

/// Rays per parallel task: one task per thread (each task owns a whole bit map or brick set,
/// so more tasks would only add maps to clear and merge), at least 1024 rays.
fn per_thread_chunk(n: usize) -> usize {
    n.div_ceil(rayon::current_num_threads().max(1)).max(1024)
}

/// Largest dense bit map per thread, bits (16 MiB).
const DENSE_LIMIT_BITS: u64 = 1 << 27;

/// A box of the tree, brick-aligned, with one bit per voxel in x-fastest order: marking a voxel
/// is one OR, and the ray walk steps the bit index by a stride per axis.
struct DenseBox {
    base: [u16; 3],
    dims: [u64; 3],
}

impl DenseBox {
    /// The brick-aligned box around keys `lo..=hi` padded by two voxels (a DDA step past the
    /// end voxel by rounding stays inside), `None` if its bit map would be too large.
    fn around(lo: [u16; 3], hi: [u16; 3]) -> Option<Self> {
        let mut base = [0u16; 3];
        let mut dims = [0u64; 3];
        for a in 0..3 {
            let l = lo[a].saturating_sub(2) & !15;
            let h = (u32::from(hi[a]) + 2).min(65535) | 15;
            base[a] = l;
            dims[a] = u64::from(h) - u64::from(l) + 1;
        }
        (dims[0] * dims[1] * dims[2] <= DENSE_LIMIT_BITS).then_some(Self { base, dims })
    }

    fn indexing(&self) -> VoxelIndexing {
        VoxelIndexing {
            base: self.base,
            stride: [1, self.dims[0], self.dims[0] * self.dims[1]],
            check_edge: false,
        }
    }

    fn trace(
        &self,
        keys: &crate::key::KeySpace,
        origin: [f32; 3],
        rays: &[([f32; 3], bool)],
    ) -> BrickSet {
        let ix = self.indexing();
        let words = (self.dims[0] * self.dims[1] * self.dims[2] / 64) as usize;
        let mark = |bits: &mut Vec<u64>, &(end, _): &([f32; 3], bool)| {
            walk_ray_indexed(keys, origin, end, &ix, |i| {
                // a ray never leaves the padded box; `get_mut` keeps a rounding surprise harmless
                if let Some(w) = bits.get_mut((i >> 6) as usize) {
                    *w |= 1 << (i & 63);
                }
            });
        };
        let bits = rays
            .par_chunks(per_thread_chunk(rays.len()))
            .map(|chunk| {
                let mut bits = vec![0u64; words];
                chunk.iter().for_each(|r| mark(&mut bits, r));
                bits
            })
            .reduce(Vec::new, |mut a, b| {
                if a.is_empty() {
                    return b;
                }
                for (x, y) in a.iter_mut().zip(&b) {
                    *x |= *y;
                }
                a
            });
        self.to_bricks(&bits)
    }

    /// Regroups the bit map into bricks (Morton order inside each).
    fn to_bricks(&self, bits: &[u64]) -> BrickSet {
        let mut set = BrickSet::default();
        if bits.is_empty() {
            return set;
        }
        let [dx, dy, dz] = self.dims;
        let row = |x: u64, y: u64, z: u64| -> u16 {
            let i = x + y * dx + z * dx * dy; // multiple of 16
            (bits[(i >> 6) as usize] >> (i & 63)) as u16
        };
        for bz in 0..dz / 16 {
            for by in 0..dy / 16 {
                for bx in 0..dx / 16 {
                    let mut brick: Option<usize> = None;
                    for z in 0..16 {
                        for y in 0..16 {
                            let r = row(bx * 16, by * 16 + y, bz * 16 + z);
                            if r == 0 {
                                continue;
                            }
                            let bi = *brick.get_or_insert_with(|| {
                                let k = [
                                    self.base[0] + (bx * 16) as u16,
                                    self.base[1] + (by * 16) as u16,
                                    self.base[2] + (bz * 16) as u16,
                                ];
                                set.brick(crate::ray::pack_key(k));
                                set.last_idx as usize
                            });
                            let b = &mut set.bricks[bi];
                            let yz = LOCAL_XY[(y << 4) as usize] | LOCAL_Z[z as usize];
                            let mut r = r;
                            while r != 0 {
                                let x = r.trailing_zeros() as usize;
                                r &= r - 1;
                                let bit = (LOCAL_XY[x] | yz) as usize;
                                b.free[bit >> 6] |= 1 << (bit & 63);
                            }
                        }
                    }
                }
            }
        }
        set
    }
}

/// End of a ray cut at the maximum range, OctoMap's
/// `origin + (p - origin).normalized() * (float) maxrange`, in its `f32` arithmetic.
fn truncated_end(p: [f32; 3], origin: [f32; 3], max_range_m: f64) -> [f32; 3] {
    let mut d = sub(p, origin);
    let len = norm_f32(d);
    if len > 0.0 {
        for c in &mut d {
            *c /= len as f32;
        }
    }
    let r = max_range_m as f32;
    [
        origin[0] + d[0] * r,
        origin[1] + d[1] * r,
        origin[2] + d[2] * r,
    ]
}

/// Brick id (as in [`BrickSet::brick`]) of a brick coordinate.
#[inline]
fn brick_id(c: [u16; 3]) -> u64 {
    (u64::from(c[0]) << 4) | (u64::from(c[1]) << 20) | (u64::from(c[2]) << 36)
}

/// A brick ready to apply: Morton code of its coordinate, free bits with occupied removed.
struct SortedBrick {
    morton: u64,
    free: [u64; BRICK_WORDS],
    occ: [u64; BRICK_WORDS],
    any_free: bool,
    any_occ: bool,
}

impl OccupancyOcTree {
    /// Inserts a scan taken from `origin` (all in the map frame, metres), with OctoMap's
    /// `insertPointCloud` semantics (see the module docs). `max_range_m = None` is unlimited.
    ///
    /// Coordinates are rounded to `f32` first, as OctoMap's `point3d`. Errors: a non-finite point
    /// or origin (naming its index), a non-positive maximum range, an origin outside the tree.
    pub fn insert_point_cloud(
        &mut self,
        points: &[Point3],
        origin: &Point3,
        max_range_m: Option<f64>,
    ) -> Result<ScanUpdate, MapError> {
        let pts: Vec<[f32; 3]> = points
            .iter()
            .map(|p| [p.x as f32, p.y as f32, p.z as f32])
            .collect();
        self.insert_point_cloud_f32(
            &pts,
            [origin.x as f32, origin.y as f32, origin.z as f32],
            max_range_m,
        )
    }

    /// Inserts a scan given in the sensor frame, with `sensor_pose` the sensor in the map frame:
    /// points are transformed to the map and the ray origin is the pose's translation.
    pub fn insert_scan_in_frame(
        &mut self,
        points_sensor: &[Point3],
        sensor_pose: &Pose,
        max_range_m: Option<f64>,
    ) -> Result<ScanUpdate, MapError> {
        let world: Vec<[f32; 3]> = points_sensor
            .iter()
            .map(|p| {
                let w = sensor_pose * p;
                [w.x as f32, w.y as f32, w.z as f32]
            })
            .collect();
        let t = sensor_pose.translation.vector;
        self.insert_point_cloud_f32(&world, [t.x as f32, t.y as f32, t.z as f32], max_range_m)
    }

    /// [`Self::insert_point_cloud`] on `f32` coordinates (OctoMap's `Pointcloud`).
    pub fn insert_point_cloud_f32(
        &mut self,
        points: &[[f32; 3]],
        origin: [f32; 3],
        max_range_m: Option<f64>,
    ) -> Result<ScanUpdate, MapError> {
        if !origin.iter().all(|c| c.is_finite()) {
            return Err(MapError::NonFinite {
                what: "sensor origin",
                index: 0,
            });
        }
        if let Some(i) = points.iter().position(|p| !p.iter().all(|c| c.is_finite())) {
            return Err(MapError::NonFinite {
                what: "scan point",
                index: i,
            });
        }
        crate::check_max_range(max_range_m)?;
        if self.keys.point_to_key(origin).is_none() {
            return Err(MapError::OutOfBounds {
                x: f64::from(origin[0]),
                y: f64::from(origin[1]),
                z: f64::from(origin[2]),
                half_extent_m: self.half_extent_m(),
            });
        }
        let set = self.collect_updates(points, origin, max_range_m);
        let (beyond, out_of_tree) = (set.beyond, set.out_of_tree);
        let bricks = finalize(set);
        let mut stats = ScanUpdate {
            points: points.len(),
            beyond_max_range: beyond,
            out_of_tree,
            ..Default::default()
        };
        for b in &bricks {
            stats.free_voxels += b
                .free
                .iter()
                .map(|w| w.count_ones() as usize)
                .sum::<usize>();
            stats.occupied_voxels += b.occ.iter().map(|w| w.count_ones() as usize).sum::<usize>();
        }
        if !bricks.is_empty() {
            self.apply_bricks(0, 0, 0, &bricks);
        }
        Ok(stats)
    }

    fn collect_updates(
        &self,
        points: &[[f32; 3]],
        origin: [f32; 3],
        max_range: Option<f64>,
    ) -> BrickSet {
        let keys = self.keys;
        // Where each ray ends and whether its end is a hit (OctoMap's max-range rule).
        let rays: Vec<([f32; 3], bool)> = points
            .iter()
            .map(|&p| match max_range {
                Some(r) if norm_f32(sub(p, origin)) > r => (truncated_end(p, origin, r), false),
                _ => (p, true),
            })
            .collect();
        let mut set = BrickSet::default();
        // the caller checked that the origin is inside the tree
        let mut lo = keys.point_to_key(origin).map_or([0; 3], |k| k.0);
        let mut hi = lo;
        for &(end, hit) in &rays {
            match keys.point_to_key(end) {
                Some(k) => {
                    for a in 0..3 {
                        lo[a] = lo[a].min(k.0[a]);
                        hi[a] = hi[a].max(k.0[a]);
                    }
                }
                None => set.out_of_tree += 1,
            }
            if !hit {
                set.beyond += 1;
            }
        }
        let dense = DenseBox::around(lo, hi);
        let free = match dense {
            Some(d) => d.trace(&keys, origin, &rays),
            None => trace_sparse(&keys, origin, &rays),
        };
        set = set.merge(free);
        for &(end, hit) in &rays {
            if hit {
                if let Some(k) = keys.point_to_key(end) {
                    set.mark_occupied(k.0);
                }
            }
        }
        set
    }

    /// Applies bricks (sorted by Morton code, all inside node `(b, i)` at `depth` < 12).
    fn apply_bricks(&mut self, b: u32, i: usize, depth: u32, bricks: &[SortedBrick]) {
        if self.skip_clamped_leaf(
            b,
            i,
            bricks.iter().any(|x| x.any_free),
            bricks.iter().any(|x| x.any_occ),
        ) {
            return;
        }
        let cb = self.descend(b, i);
        let shift = 3 * (11 - depth);
        let mut start = 0;
        while start < bricks.len() {
            let c = ((bricks[start].morton >> shift) & 7) as usize;
            let mut end = start + 1;
            while end < bricks.len() && ((bricks[end].morton >> shift) & 7) as usize == c {
                end += 1;
            }
            if depth == 11 {
                // the child is the brick's own node (depth 12); exactly one brick maps to it
                for br in &bricks[start..end] {
                    self.apply_bits(cb, c, 12, 0, br);
                }
            } else {
                self.apply_bricks(cb, c, depth + 1, &bricks[start..end]);
            }
            start = end;
        }
        self.finish(b, i);
    }

    /// Applies the bits `[lo, lo + 8^(16 - depth))` of brick `br` to node `(b, i)` at `depth` ≥ 12.
    fn apply_bits(&mut self, b: u32, i: usize, depth: u32, lo: usize, br: &SortedBrick) {
        let span = 1usize << (3 * (16 - depth));
        if self.skip_clamped_leaf(
            b,
            i,
            any_bits(&br.free, lo, span),
            any_bits(&br.occ, lo, span),
        ) {
            return;
        }
        let cb = self.descend(b, i);
        let cspan = span / 8;
        if depth == 15 {
            let shift = lo & 63;
            let free = (br.free[lo >> 6] >> shift) & 0xff;
            let occ = (br.occ[lo >> 6] >> shift) & 0xff;
            let (miss, hit) = (self.lo.miss, self.lo.hit);
            for c in 0..8 {
                if free & (1 << c) != 0 {
                    self.apply_voxel(cb, c, miss);
                } else if occ & (1 << c) != 0 {
                    self.apply_voxel(cb, c, hit);
                }
            }
        } else {
            for c in 0..8 {
                let clo = lo + c * cspan;
                if any_bits(&br.free, clo, cspan) || any_bits(&br.occ, clo, cspan) {
                    self.apply_bits(cb, c, depth + 1, clo, br);
                }
            }
        }
        self.finish(b, i);
    }

    /// `true` when `(b, i)` is a leaf already clamped in the direction of every update below it
    /// (OctoMap's early return in `updateNode`), so nothing would change.
    #[inline]
    fn skip_clamped_leaf(&self, b: u32, i: usize, any_free: bool, any_occ: bool) -> bool {
        let blk = &self.blocks[b as usize];
        if blk.child[i] != LEAF {
            return false;
        }
        let v = blk.value[i];
        (!any_occ && v <= self.lo.clamp_min) || (!any_free && v >= self.lo.clamp_max)
    }
}

#[inline]
fn any_bits(words: &[u64; BRICK_WORDS], lo: usize, len: usize) -> bool {
    if len >= 64 {
        words[lo >> 6..(lo + len) >> 6].iter().any(|&w| w != 0)
    } else {
        (words[lo >> 6] >> (lo & 63)) & ((1u64 << len) - 1) != 0
    }
}

fn finalize(set: BrickSet) -> Vec<SortedBrick> {
    let mut out: Vec<SortedBrick> = set
        .bricks
        .into_iter()
        .map(|b| {
            let mut free = b.free;
            for (f, o) in free.iter_mut().zip(&b.occ) {
                *f &= !o;
            }
            SortedBrick {
                morton: morton(b.coord),
                any_free: free.iter().any(|&w| w != 0),
                any_occ: b.occ.iter().any(|&w| w != 0),
                free,
                occ: b.occ,
            }
        })
        .collect();
    out.sort_unstable_by_key(|b| b.morton);
    out
}

/// The (deduplicated) free and occupied voxel keys a scan would update, computed naively with
/// hash sets exactly as OctoMap's `computeUpdate` does: the reference the brick path is tested
/// against.
pub fn compute_update_reference(
    tree: &OccupancyOcTree,
    points: &[[f32; 3]],
    origin: [f32; 3],
    max_range_m: Option<f64>,
) -> (Vec<OcTreeKey>, Vec<OcTreeKey>) {
    use std::collections::HashSet;
    let keys = tree.keys;
    let mut free = HashSet::new();
    let mut occ = HashSet::new();
    for &p in points {
        if max_range_m.is_none_or(|r| norm_f32(sub(p, origin)) <= r) {
            for_each_ray_key(&keys, origin, p, |k| {
                free.insert(k);
            });
            if let Some(k) = keys.point_to_key(p) {
                occ.insert(k);
            }
        } else {
            let end = truncated_end(p, origin, max_range_m.unwrap_or(0.0));
            for_each_ray_key(&keys, origin, end, |k| {
                free.insert(k);
            });
        }
    }
    let mut free: Vec<_> = free.into_iter().filter(|k| !occ.contains(k)).collect();
    let mut occ: Vec<_> = occ.into_iter().collect();
    free.sort_unstable_by_key(|k| morton(k.0));
    occ.sort_unstable_by_key(|k| morton(k.0));
    (free, occ)
}
