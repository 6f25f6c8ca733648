//! Point filters: the voxel grid (PCL's `VoxelGrid`: one centroid per occupied voxel) and the
//! arm's self-filter (MoveIt's robot self-filter, `robot_self_filter`, with each link as a
//! padded capsule). Hand-written: both are a few lines on a hash map and a segment distance.

use crate::{check_finite, check_positive, CloudError, Point3, Vector3};
use std::collections::BTreeMap;

/// Downsamples `points` to the centroid of the points in each cube of side `leaf_m` of the
/// grid aligned with the world axes (PCL's `VoxelGrid`), in voxel order (x, then y, then z
/// index), so the output is deterministic.
///
/// # Errors
/// [`CloudError::InvalidParameter`] for a non-positive leaf, [`CloudError::NonFinite`] for a
/// non-finite point.
pub fn voxel_downsample(points: &[Point3], leaf_m: f64) -> Result<Vec<Point3>, CloudError> {
    check_positive("leaf_m", leaf_m)?;
    check_finite("voxel_downsample", points)?;
    let mut voxels: BTreeMap<[i64; 3], (Vector3, usize)> = BTreeMap::new();
    for p in points {
        // `as` saturates: points beyond ±9e18 leaves share the outermost voxel.
        let key = [p.x, p.y, p.z].map(|c| (c / leaf_m).floor() as i64);
        let e = voxels.entry(key).or_insert((Vector3::zeros(), 0));
        e.0 += p.coords;
        e.1 += 1;
    }
    Ok(voxels
        .into_values()
        .map(|(sum, n)| Point3::from(sum / n as f64))
        .collect())
}

/// A link of the arm as a capsule: the points within `radius_m` of the segment `a`–`b`
/// (world frame, metres). The caller builds them from the arm's forward kinematics.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Capsule {
    /// One end of the axis.
    pub a: Point3,
    /// The other end of the axis.
    pub b: Point3,
    /// Radius, metres.
    pub radius_m: f64,
}

impl Capsule {
    /// Distance from `p` to the capsule's axis segment, metres.
    pub fn axis_distance(&self, p: &Point3) -> f64 {
        let ab = self.b - self.a;
        let len2 = ab.norm_squared();
        let t = if len2 > 0.0 {
            ((p - self.a).dot(&ab) / len2).clamp(0.0, 1.0)
        } else {
            0.0
        };
        (p - (self.a + ab * t)).norm()
    }
}

/// The robot self-filter (MoveIt's `robot_self_filter`): `true` for each point to keep,
/// `false` for each within `radius_m + padding_m` of any capsule's axis (a point on the arm).
///
/// # Errors
/// [`CloudError::InvalidParameter`] for a negative or non-finite padding or radius,
/// [`CloudError::NonFinite`] for a non-finite point or capsule end.
pub fn self_filter(
    points: &[Point3],
    capsules: &[Capsule],
    padding_m: f64,
) -> Result<Vec<bool>, CloudError> {
    if !(padding_m.is_finite() && padding_m >= 0.0) {
        return Err(CloudError::InvalidParameter {
            name: "padding_m",
            value: padding_m.to_string(),
            reason: "must be non-negative and finite",
        });
    }
    for c in capsules {
        if !(c.radius_m.is_finite() && c.radius_m >= 0.0) {
            return Err(CloudError::InvalidParameter {
                name: "capsule radius_m",
                value: c.radius_m.to_string(),
                reason: "must be non-negative and finite",
            });
        }
    }
    let ends: Vec<Point3> = capsules.iter().flat_map(|c| [c.a, c.b]).collect();
    check_finite("self_filter capsules", &ends)?;
    check_finite("self_filter", points)?;
    Ok(points
        .iter()
        .map(|p| {
            capsules
                .iter()
                .all(|c| c.axis_distance(p) > c.radius_m + padding_m)
        })
        .collect())
}
