//! Voxel keys: the discrete addresses of the octree, OctoMap's `OcTreeKey`.
//!
//! The tree has 16 levels; a key is three 16-bit integers, one per axis, with the map origin at
//! key 32768 (`tree_max_val`). Conversions copy OctoMap's arithmetic exactly (doubles for the
//! scaling, `floor`, then the offset), so a point falls into the same voxel in both libraries.

/// Number of levels below the root (OctoMap's `tree_depth`).
pub const TREE_DEPTH: u32 = 16;
/// Key of the voxel whose lower corner is the map origin (OctoMap's `tree_max_val`).
pub const TREE_MAX_VAL: i64 = 32768;

/// A voxel address at the finest level: one 16-bit integer per axis.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct OcTreeKey(pub [u16; 3]);

impl OcTreeKey {
    /// Index (0–7) of the child of a node at `depth` (0 = root) that contains this key:
    /// bit 0 from x, bit 1 from y, bit 2 from z (OctoMap's `computeChildIdx`).
    #[inline]
    pub fn child_index(&self, depth: u32) -> usize {
        let bit = TREE_DEPTH - 1 - depth;
        (((self.0[0] >> bit) & 1)
            | (((self.0[1] >> bit) & 1) << 1)
            | (((self.0[2] >> bit) & 1) << 2)) as usize
    }
}

/// The metric frame of a tree: resolution and the key ↔ coordinate conversions.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KeySpace {
    resolution: f64,
    resolution_factor: f64,
}

impl KeySpace {
    /// A key space of the given voxel edge length in metres (caller checks it is positive and
    /// finite).
    pub(crate) fn new(resolution_m: f64) -> Self {
        Self {
            resolution: resolution_m,
            resolution_factor: 1.0 / resolution_m,
        }
    }

    /// Voxel edge length at the finest level, metres.
    pub fn resolution(&self) -> f64 {
        self.resolution
    }

    /// Edge length of a node at `depth` (0 = root, 16 = voxel), metres.
    pub fn node_size(&self, depth: u32) -> f64 {
        self.resolution * f64::from(1u32 << (TREE_DEPTH - depth.min(TREE_DEPTH)))
    }

    /// Key of one coordinate, `None` outside the tree (OctoMap's `coordToKeyChecked`).
    #[inline]
    pub fn coord_to_key_checked(&self, coordinate: f64) -> Option<u16> {
        // `as i64` saturates (NaN → 0 is caught by the callers' finiteness checks), so huge
        // values land outside the range instead of wrapping. `floor` by hand: the baseline x86-64
        // target has no rounding instruction and calls libm, which costs a fifth of the insertion.
        let x = self.resolution_factor * coordinate;
        let t = x as i64;
        let floor = if (t as f64) > x { t - 1 } else { t };
        let scaled = floor.saturating_add(TREE_MAX_VAL);
        if (0..2 * TREE_MAX_VAL).contains(&scaled) {
            Some(scaled as u16)
        } else {
            None
        }
    }

    /// Key of a point given in `f32` (OctoMap's `point3d`), `None` outside the tree.
    #[inline]
    pub fn point_to_key(&self, p: [f32; 3]) -> Option<OcTreeKey> {
        Some(OcTreeKey([
            self.coord_to_key_checked(f64::from(p[0]))?,
            self.coord_to_key_checked(f64::from(p[1]))?,
            self.coord_to_key_checked(f64::from(p[2]))?,
        ]))
    }

    /// Centre coordinate of a voxel key (OctoMap's `keyToCoord`).
    #[inline]
    pub fn key_to_coord(&self, key: u16) -> f64 {
        ((i64::from(key) - TREE_MAX_VAL) as f64 + 0.5) * self.resolution
    }

    /// Centre of the node at `depth` containing `key`.
    pub fn node_center(&self, key: OcTreeKey, depth: u32) -> [f64; 3] {
        let shift = TREE_DEPTH - depth.min(TREE_DEPTH);
        let size = self.node_size(depth);
        let c = |k: u16| {
            let min_key = (i64::from(k) >> shift) << shift;
            (min_key - TREE_MAX_VAL) as f64 * self.resolution + 0.5 * size
        };
        [c(key.0[0]), c(key.0[1]), c(key.0[2])]
    }
}

/// Spreads the low 16 bits of `v` so that bit `i` lands at bit `3 i` (the usual magic-number
/// bit interleave for 21-bit inputs).
#[inline]
pub(crate) fn spread3(v: u64) -> u64 {
    let mut x = v & 0xffff;
    x = (x | (x << 32)) & 0x001f_0000_0000_ffff;
    x = (x | (x << 16)) & 0x001f_0000_ff00_00ff;
    x = (x | (x << 8)) & 0x100f_00f0_0f00_f00f;
    x = (x | (x << 4)) & 0x10c3_0c30_c30c_30c3;
    x = (x | (x << 2)) & 0x1249_2492_4924_9249;
    x
}

/// Morton (Z-order) code of three keys: x in bit 0, y in bit 1, z in bit 2 of each triple, the
/// order of OctoMap's child indices, so sorting by it is a depth-first walk of the tree.
#[inline]
pub fn morton(k: [u16; 3]) -> u64 {
    spread3(u64::from(k[0])) | (spread3(u64::from(k[1])) << 1) | (spread3(u64::from(k[2])) << 2)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn key_conversion_matches_octomap_formula() {
        // res 0.1: coordinate 0.0 → 32768, -0.05 → 32767, 0.25 → 32770 (floor(2.5) = 2).
        let ks = KeySpace::new(0.1);
        assert_eq!(ks.coord_to_key_checked(0.0), Some(32768));
        assert_eq!(ks.coord_to_key_checked(-0.05), Some(32767));
        assert_eq!(ks.coord_to_key_checked(0.25), Some(32770));
        assert!((ks.key_to_coord(32770) - 0.25).abs() < 1e-12);
        // range: ±3276.8 m at 0.1 m
        assert_eq!(ks.coord_to_key_checked(3276.9), None);
        assert_eq!(ks.coord_to_key_checked(-3276.8), Some(0));
    }

    #[test]
    fn morton_interleaves_x_y_z() {
        assert_eq!(morton([1, 0, 0]), 1);
        assert_eq!(morton([0, 1, 0]), 2);
        assert_eq!(morton([0, 0, 1]), 4);
        assert_eq!(morton([2, 0, 0]), 8);
        for v in [0u64, 1, 0x5555, 0xffff, 0x8001, 12345] {
            let slow: u64 = (0..16).map(|i| ((v >> i) & 1) << (3 * i)).sum();
            assert_eq!(spread3(v), slow, "{v:#x}");
        }
        // sorting by Morton code visits children in OctoMap's index order
        let k = OcTreeKey([0x8000, 0, 0x8000]);
        assert_eq!(k.child_index(0), 5);
        assert_eq!(morton(k.0) >> 45, 5);
    }

    #[test]
    fn node_center_of_coarse_node() {
        let ks = KeySpace::new(1.0);
        // depth 15 node containing key 32768 spans keys 32768..32770 → [0, 2) m, centre 1.
        let c = ks.node_center(OcTreeKey([32768, 32769, 32767]), 15);
        assert_eq!(c, [1.0, 1.0, -1.0]);
        assert_eq!(ks.node_center(OcTreeKey([32768; 3]), 16), [0.5; 3]);
    }
}
