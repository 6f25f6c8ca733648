//! Voxel-by-voxel comparison of two maps of one resolution: how many voxels have the same
//! unknown / free / occupied state, and whether the log-odds are bit-identical. This is how the
//! tests hold seagrasp's map against OctoMap's.

use crate::key::TREE_DEPTH;
use crate::tree::{OccupancyOcTree, LEAF, UNKNOWN};
use crate::MapError;

/// Result of [`compare_maps`]. Voxel counts are at the finest level (a pruned leaf at depth `d`
/// counts `8^(16 - d)` voxels); voxels unknown in both maps are not counted anywhere.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Agreement {
    /// Voxels known in at least one map.
    pub known_voxels: u64,
    /// Voxels known in both with the same free / occupied state.
    pub agreeing_voxels: u64,
    /// Voxels known in both, free in one and occupied in the other.
    pub state_mismatch_voxels: u64,
    /// Voxels known only in the first map.
    pub only_first_voxels: u64,
    /// Voxels known only in the second map.
    pub only_second_voxels: u64,
    /// Voxels known in both whose log-odds differ in any bit.
    pub log_odds_mismatch_voxels: u64,
}

impl Agreement {
    /// Fraction of known voxels whose state agrees (1 for two empty maps).
    pub fn fraction(&self) -> f64 {
        if self.known_voxels == 0 {
            1.0
        } else {
            self.agreeing_voxels as f64 / self.known_voxels as f64
        }
    }
}

#[derive(Clone, Copy)]
enum Side {
    Unknown,
    Leaf(f32),
    Inner(u32),
}

fn side(link: u32, value: f32) -> Side {
    match link {
        UNKNOWN => Side::Unknown,
        LEAF => Side::Leaf(value),
        b => Side::Inner(b),
    }
}

/// Compares two maps voxel by voxel. Error if their resolutions differ.
pub fn compare_maps(a: &OccupancyOcTree, b: &OccupancyOcTree) -> Result<Agreement, MapError> {
    if a.resolution() != b.resolution() {
        return Err(MapError::Param {
            field: "resolution_m",
            value: b.resolution(),
            reason: "the maps to compare have different resolutions",
        });
    }
    let mut out = Agreement::default();
    let (ra, va) = a.root();
    let (rb, vb) = b.root();
    walk(a, b, side(ra, va), side(rb, vb), 0, &mut out);
    Ok(out)
}

fn children(t: &OccupancyOcTree, s: Side) -> [Side; 8] {
    match s {
        Side::Unknown => [Side::Unknown; 8],
        Side::Leaf(v) => [Side::Leaf(v); 8],
        Side::Inner(blk) => {
            let b = &t.blocks[blk as usize];
            std::array::from_fn(|i| side(b.child[i], b.value[i]))
        }
    }
}

fn walk(
    a: &OccupancyOcTree,
    b: &OccupancyOcTree,
    sa: Side,
    sb: Side,
    depth: u32,
    out: &mut Agreement,
) {
    let weight = 1u64 << (3 * (TREE_DEPTH - depth.min(TREE_DEPTH)));
    match (sa, sb) {
        (Side::Unknown, Side::Unknown) => {}
        (Side::Leaf(_), Side::Unknown) => {
            out.known_voxels += weight;
            out.only_first_voxels += weight;
        }
        (Side::Unknown, Side::Leaf(_)) => {
            out.known_voxels += weight;
            out.only_second_voxels += weight;
        }
        (Side::Leaf(x), Side::Leaf(y)) => {
            out.known_voxels += weight;
            if a.is_occupied_log_odds(x) == b.is_occupied_log_odds(y) {
                out.agreeing_voxels += weight;
            } else {
                out.state_mismatch_voxels += weight;
            }
            if x.to_bits() != y.to_bits() {
                out.log_odds_mismatch_voxels += weight;
            }
        }
        _ => {
            if depth >= TREE_DEPTH {
                return;
            }
            let ca = children(a, sa);
            let cb = children(b, sb);
            for i in 0..8 {
                walk(a, b, ca[i], cb[i], depth + 1, out);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::key::OcTreeKey;

    #[test]
    fn counts_by_hand() {
        let mut a = OccupancyOcTree::with_resolution(1.0).unwrap();
        let mut b = OccupancyOcTree::with_resolution(1.0).unwrap();
        // a: 8 free voxels pruned into one depth-15 leaf; b: 7 of them free, one occupied
        for c in 0..8u16 {
            let k = OcTreeKey([c & 1, (c >> 1) & 1, (c >> 2) & 1]);
            a.update_key(k, false);
            b.update_key(k, c == 5);
        }
        // one voxel only in b
        b.update_key(OcTreeKey([100, 100, 100]), false);
        let r = compare_maps(&a, &b).unwrap();
        assert_eq!(r.known_voxels, 9);
        assert_eq!(r.agreeing_voxels, 7);
        assert_eq!(r.state_mismatch_voxels, 1);
        assert_eq!(r.only_second_voxels, 1);
        assert_eq!(r.log_odds_mismatch_voxels, 1);
        assert!((r.fraction() - 7.0 / 9.0).abs() < 1e-12);
        assert_eq!(compare_maps(&a, &a).unwrap().fraction(), 1.0);
        assert!(compare_maps(&a, &OccupancyOcTree::with_resolution(0.5).unwrap()).is_err());
    }
}
