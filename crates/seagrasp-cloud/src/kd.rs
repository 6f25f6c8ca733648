//! Nearest neighbours: a thin wrapper over `kiddo`'s `ImmutableKdTree` (balanced, built once,
//! and, unlike kiddo's mutable tree, fine with many points sharing a coordinate, as a flat
//! floor or a voxel grid does). Distances are Euclidean, metres.

use crate::{CloudError, Point3};
use kiddo::{ImmutableKdTree, SquaredEuclidean};
use std::num::NonZero;

/// A k-d tree over a point set; items are indices into that set.
#[derive(Debug, Clone)]
pub struct PointIndex {
    tree: ImmutableKdTree<f64, 3>,
    len: usize,
}

impl PointIndex {
    /// Builds the tree over `points`.
    ///
    /// # Errors
    /// [`CloudError::Degenerate`] for no points, [`CloudError::NonFinite`] for a non-finite one.
    pub fn new(points: &[Point3]) -> Result<Self, CloudError> {
        if points.is_empty() {
            return Err(CloudError::Degenerate {
                what: "k-d tree",
                reason: "no points".into(),
            });
        }
        crate::check_finite("k-d tree", points)?;
        let coords: Vec<[f64; 3]> = points.iter().map(|p| [p.x, p.y, p.z]).collect();
        Ok(Self {
            tree: ImmutableKdTree::new_from_slice(&coords),
            len: points.len(),
        })
    }

    /// Number of indexed points.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Always false: an index has at least one point.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// The nearest indexed point to `q`: (index, distance in metres).
    pub fn nearest(&self, q: &Point3) -> (usize, f64) {
        let n = self.tree.nearest_one::<SquaredEuclidean>(&[q.x, q.y, q.z]);
        (n.item as usize, n.distance.sqrt())
    }

    /// The `k` nearest indexed points to `q` (fewer if the set is smaller), nearest first:
    /// (index, distance in metres).
    pub fn k_nearest(&self, q: &Point3, k: usize) -> Vec<(usize, f64)> {
        let Some(k) = NonZero::new(k.min(self.len)) else {
            return Vec::new();
        };
        self.tree
            .nearest_n::<SquaredEuclidean>(&[q.x, q.y, q.z], k)
            .into_iter()
            .map(|n| (n.item as usize, n.distance.sqrt()))
            .collect()
    }

    /// Every indexed point within `radius_m` of `q` (inclusive), in no particular order.
    pub fn within(&self, q: &Point3, radius_m: f64) -> Vec<usize> {
        self.tree
            .within_unsorted::<SquaredEuclidean>(&[q.x, q.y, q.z], radius_m * radius_m)
            .into_iter()
            .map(|n| n.item as usize)
            .collect()
    }
}
