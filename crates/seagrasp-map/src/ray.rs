//! Ray traversal: the voxels a sensor ray passes (for insertion) and ray casting (for queries).
//!
//! Both are the 3-D DDA of Amanatides & Woo (1987) as OctoMap writes it in `computeRayKeys` and
//! `castRay`, including its mix of `f32` points and `f64` step lengths, so that seagrasp and
//! OctoMap mark the same voxels free.

use crate::key::{KeySpace, OcTreeKey};
use crate::tree::{Occupancy, OccupancyOcTree};
use crate::MapError;
use seagrasp_geometry::{Point3, Vector3};

/// `|v|` as OctoMap's `Vector3::norm`: squares summed in `f32`, square root in `f64`.
#[inline]
pub(crate) fn norm_f32(v: [f32; 3]) -> f64 {
    f64::from(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}

#[inline]
pub(crate) fn sub(a: [f32; 3], b: [f32; 3]) -> [f32; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

/// Calls `f` with every voxel the segment `origin → end` passes through, `end`'s own voxel
/// excluded and `origin`'s included (nothing when both are in one voxel): OctoMap's
/// `computeRayKeys`. Returns `false`, calling nothing, when either end is outside the tree.
#[inline]
pub fn for_each_ray_key(
    keys: &KeySpace,
    origin: [f32; 3],
    end: [f32; 3],
    mut f: impl FnMut(OcTreeKey),
) -> bool {
    walk_ray(keys, origin, end, |p| f(unpack(p)))
}

/// A key packed as `x | y << 16 | z << 32`.
#[inline]
pub(crate) fn pack_key(k: [u16; 3]) -> u64 {
    u64::from(k[0]) | (u64::from(k[1]) << 16) | (u64::from(k[2]) << 32)
}

#[inline]
pub(crate) fn unpack(p: u64) -> OcTreeKey {
    OcTreeKey([p as u16, (p >> 16) as u16, (p >> 32) as u16])
}

/// [`for_each_ray_key`] with packed keys ([`pack_key`]), the form the scan insertion uses.
///
/// The arithmetic is OctoMap's line for line (`f32` direction and length, `f64` step lengths,
/// the same tie-breaking between axes); only the bookkeeping differs: the key lives in one
/// `u64` (or any [`VoxelIndexing`]) and one comparison chain serves the axis choice and the
/// end test. A ray whose keys could leave `[0, 65535]` by a rounding step (only within two
/// voxels of the tree's edge) stops there, where OctoMap's 16-bit key would wrap around.
#[inline]
pub(crate) fn walk_ray(
    keys: &KeySpace,
    origin: [f32; 3],
    end: [f32; 3],
    f: impl FnMut(u64),
) -> bool {
    walk_ray_indexed(keys, origin, end, &PACKED, f)
}

/// How [`walk_ray_indexed`] numbers voxels: `index = Σ (key[a] - base[a]) · stride[a]` (wrapping).
/// The packed key is the encoding with base 0 and strides 1, 2¹⁶, 2³²; a dense bit map over a
/// box of the tree is another.
pub(crate) struct VoxelIndexing {
    pub(crate) base: [u16; 3],
    pub(crate) stride: [u64; 3],
    /// Stop a ray at the tree's edge (needed for the packed key, whose axes would carry into
    /// each other; a dense box is padded instead).
    pub(crate) check_edge: bool,
}

pub(crate) const PACKED: VoxelIndexing = VoxelIndexing {
    base: [0; 3],
    stride: [1, 1 << 16, 1 << 32],
    check_edge: true,
};

impl VoxelIndexing {
    #[inline]
    pub(crate) fn index(&self, k: [u16; 3]) -> u64 {
        (0..3).fold(0u64, |acc, a| {
            acc.wrapping_add(
                u64::from(k[a].wrapping_sub(self.base[a])).wrapping_mul(self.stride[a]),
            )
        })
    }
}

/// [`walk_ray`] numbering voxels by `ix` instead of packing their keys.
#[inline]
pub(crate) fn walk_ray_indexed(
    keys: &KeySpace,
    origin: [f32; 3],
    end: [f32; 3],
    ix: &VoxelIndexing,
    mut f: impl FnMut(u64),
) -> bool {
    let (Some(key_origin), Some(key_end)) = (keys.point_to_key(origin), keys.point_to_key(end))
    else {
        return false;
    };
    if key_origin == key_end {
        return true;
    }
    let start = ix.index(key_origin.0);
    let stop = ix.index(key_end.0);
    f(start);

    let mut direction = sub(end, origin);
    let length = norm_f32(direction) as f32;
    for d in &mut direction {
        *d /= length;
    }
    let res = keys.resolution();
    let mut t_max = [f64::MAX; 3];
    let mut t_delta = [f64::MAX; 3];
    let mut delta = [0u64; 3];
    let mut at_edge = [u16::MAX; 3]; // key value from which a step would leave the tree
    for i in 0..3 {
        let step: i32 = if direction[i] > 0.0 {
            1
        } else if direction[i] < 0.0 {
            -1
        } else {
            0
        };
        if step != 0 {
            let mut border = keys.key_to_coord(key_origin.0[i]);
            border += f64::from((f64::from(step) * res * 0.5) as f32);
            t_max[i] = (border - f64::from(origin[i])) / f64::from(direction[i]);
            t_delta[i] = res / f64::from(direction[i]).abs();
            let unit = ix.stride[i];
            delta[i] = if step > 0 { unit } else { unit.wrapping_neg() };
            at_edge[i] = if step > 0 { u16::MAX } else { 0 };
        }
    }
    let near_edge = ix.check_edge
        && (0..3).any(|i| {
            let (a, b) = (
                key_origin.0[i].min(key_end.0[i]),
                key_origin.0[i].max(key_end.0[i]),
            );
            a < 2 || b > u16::MAX - 2
        });
    // The DDA ends at `key_end` or once past `length`; the guard only bounds a pathological loop.
    let guard = (0..3)
        .map(|i| (i64::from(key_end.0[i]) - i64::from(key_origin.0[i])).unsigned_abs())
        .sum::<u64>()
        + 3;
    let length = f64::from(length);
    let mut current = start;
    let mut key = key_origin.0; // tracked only near the tree's edge
                                // OctoMap's axis choice, t0 < t1 ? (t0 < t2 ? 0 : 2) : (t1 < t2 ? 1 : 2). The chosen axis
                                // also holds the minimum of the three, which is the distance OctoMap compares with the
                                // length after each step, so one set of comparisons serves both. The three times are kept
                                // in scalars so that they stay in registers.
    let choose = |t0: f64, t1: f64, t2: f64| {
        if t0 < t1 {
            if t0 < t2 {
                0
            } else {
                2
            }
        } else if t1 < t2 {
            1
        } else {
            2
        }
    };
    let [mut t0, mut t1, mut t2] = t_max;
    let mut dim = choose(t0, t1, t2);
    for _ in 0..guard {
        if near_edge {
            if key[dim] == at_edge[dim] {
                break;
            }
            key[dim] = if at_edge[dim] == 0 {
                key[dim] - 1
            } else {
                key[dim] + 1
            };
        }
        match dim {
            0 => t0 += t_delta[0],
            1 => t1 += t_delta[1],
            _ => t2 += t_delta[2],
        }
        current = current.wrapping_add(delta[dim]);
        if current == stop {
            break;
        }
        dim = choose(t0, t1, t2);
        let dist = match dim {
            0 => t0,
            1 => t1,
            _ => t2,
        };
        if dist > length {
            break;
        }
        f(current);
    }
    true
}

/// Outcome of [`OccupancyOcTree::cast_ray`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum RayCast {
    /// The ray reached an occupied voxel; its key and centre.
    Occupied {
        /// Key of the occupied voxel.
        key: OcTreeKey,
        /// Its centre, metres.
        center: Point3,
    },
    /// The ray entered unknown space first (only when unknown space is not ignored).
    Unknown {
        /// Key of the first unknown voxel.
        key: OcTreeKey,
        /// Its centre, metres.
        center: Point3,
    },
    /// The ray passed `max_range_m` through free (or ignored unknown) space.
    MaxRange,
    /// The ray left the addressable cube of the tree.
    LeftTree,
}

impl OccupancyOcTree {
    /// Casts a ray from `origin` along `direction` and reports the first occupied voxel, OctoMap's
    /// `castRay`: an occupied start voxel is a hit at once; unknown space ends the cast unless
    /// `ignore_unknown`; `max_range_m` (`None` = unlimited) bounds the distance to a voxel centre.
    pub fn cast_ray(
        &self,
        origin: &Point3,
        direction: &Vector3,
        ignore_unknown: bool,
        max_range_m: Option<f64>,
    ) -> Result<RayCast, MapError> {
        let o = [origin.x as f32, origin.y as f32, origin.z as f32];
        let d = [direction.x as f32, direction.y as f32, direction.z as f32];
        if !o.iter().chain(d.iter()).all(|c| c.is_finite()) {
            return Err(MapError::NonFinite {
                what: "ray origin or direction",
                index: 0,
            });
        }
        crate::check_max_range(max_range_m)?;
        let len = norm_f32(d);
        if len == 0.0 {
            return Err(MapError::DegenerateRay);
        }
        let keys = &self.keys;
        let mut current = self.key_of(origin)?.0;
        let center = |k: [u16; 3]| {
            Point3::new(
                keys.key_to_coord(k[0]),
                keys.key_to_coord(k[1]),
                keys.key_to_coord(k[2]),
            )
        };
        match self.occupancy_key(OcTreeKey(current)) {
            Occupancy::Occupied => {
                return Ok(RayCast::Occupied {
                    key: OcTreeKey(current),
                    center: center(current),
                })
            }
            Occupancy::Unknown if !ignore_unknown => {
                return Ok(RayCast::Unknown {
                    key: OcTreeKey(current),
                    center: center(current),
                })
            }
            _ => {}
        }
        let dir = [d[0] / len as f32, d[1] / len as f32, d[2] / len as f32];
        let res = keys.resolution();
        let mut step = [0i32; 3];
        let mut t_max = [f64::MAX; 3];
        let mut t_delta = [f64::MAX; 3];
        for i in 0..3 {
            if dir[i] > 0.0 {
                step[i] = 1;
            } else if dir[i] < 0.0 {
                step[i] = -1;
            }
            if step[i] != 0 {
                let border = keys.key_to_coord(current[i]) + f64::from(step[i]) * res * 0.5;
                t_max[i] = (border - f64::from(o[i])) / f64::from(dir[i]);
                t_delta[i] = res / f64::from(dir[i]).abs();
            }
        }
        if step == [0, 0, 0] {
            return Err(MapError::DegenerateRay);
        }
        let max_sq = max_range_m.map(|r| r * r);
        // Without a range the walk is bounded by the tree's edge (at most 3 × 65536 steps).
        loop {
            let dim = if t_max[0] < t_max[1] {
                if t_max[0] < t_max[2] {
                    0
                } else {
                    2
                }
            } else if t_max[1] < t_max[2] {
                1
            } else {
                2
            };
            if (step[dim] < 0 && current[dim] == 0) || (step[dim] > 0 && current[dim] == u16::MAX) {
                return Ok(RayCast::LeftTree);
            }
            current[dim] = current[dim].wrapping_add_signed(step[dim] as i16);
            t_max[dim] += t_delta[dim];
            let c = center(current);
            if let Some(m) = max_sq {
                let dsq: f64 = (0..3).map(|j| (c[j] - f64::from(o[j])).powi(2)).sum();
                if dsq > m {
                    return Ok(RayCast::MaxRange);
                }
            }
            match self.occupancy_key(OcTreeKey(current)) {
                Occupancy::Occupied => {
                    return Ok(RayCast::Occupied {
                        key: OcTreeKey(current),
                        center: c,
                    })
                }
                Occupancy::Unknown if !ignore_unknown => {
                    return Ok(RayCast::Unknown {
                        key: OcTreeKey(current),
                        center: c,
                    })
                }
                _ => {}
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ray(keys: &KeySpace, o: [f32; 3], e: [f32; 3]) -> Vec<[u16; 3]> {
        let mut v = Vec::new();
        assert!(for_each_ray_key(keys, o, e, |k| v.push(k.0)));
        v
    }

    #[test]
    fn axis_ray_lists_origin_and_cells_before_end() {
        // res 1: from (0.5, 0.5, 0.5) to (3.5, 0.5, 0.5): voxels x = 0, 1, 2 (end voxel 3 excluded).
        let ks = KeySpace::new(1.0);
        let r = ray(&ks, [0.5, 0.5, 0.5], [3.5, 0.5, 0.5]);
        let m = 32768u16;
        assert_eq!(r, vec![[m, m, m], [m + 1, m, m], [m + 2, m, m]]);
        // same voxel: nothing
        assert!(ray(&ks, [0.1, 0.1, 0.1], [0.9, 0.9, 0.9]).is_empty());
        // negative direction
        let r = ray(&ks, [0.5, 0.5, 0.5], [-1.5, 0.5, 0.5]);
        assert_eq!(r, vec![[m, m, m], [m - 1, m, m]]);
    }

    #[test]
    fn diagonal_ray_is_face_connected_and_monotone() {
        let ks = KeySpace::new(0.1);
        let r = ray(&ks, [0.01, 0.02, 0.03], [1.37, -0.83, 0.51]);
        for w in r.windows(2) {
            let d: i32 = (0..3)
                .map(|a| (i32::from(w[1][a]) - i32::from(w[0][a])).abs())
                .sum();
            assert_eq!(d, 1, "{:?}", w);
        }
        // Manhattan distance between origin and end voxels, minus the end voxel itself
        let e = ks.point_to_key([1.37, -0.83, 0.51]).unwrap().0;
        let o = r[0];
        let manhattan: i32 = (0..3)
            .map(|a| (i32::from(e[a]) - i32::from(o[a])).abs())
            .sum();
        assert_eq!(r.len() as i32, manhattan);
    }

    #[test]
    fn out_of_tree_ray_is_refused() {
        let ks = KeySpace::new(0.01);
        assert!(!for_each_ray_key(&ks, [0.0; 3], [400.0, 0.0, 0.0], |_| {}));
    }
}
