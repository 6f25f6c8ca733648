//! Euclidean cluster extraction (PCL's `EuclideanClusterExtraction`; Rusu, *Semantic 3D
//! object maps for everyday manipulation*, 2009, §4.2): the connected components of the graph
//! joining points closer than a tolerance, by breadth-first search over k-d tree radius
//! queries.

use crate::kd::PointIndex;
use crate::{check_positive, CloudError, Point3};
use std::collections::VecDeque;

/// The clusters of `points` (index lists, each sorted) whose sizes lie in
/// `[min_size, max_size]`, largest first (ties by smallest first index): two points are in the
/// same cluster when a chain of points, each within `tolerance_m` of the next, joins them.
/// No points give no clusters.
///
/// # Errors
/// [`CloudError::InvalidParameter`] for a non-positive tolerance or `min_size > max_size`,
/// [`CloudError::NonFinite`] for a non-finite point.
pub fn euclidean_clusters(
    points: &[Point3],
    tolerance_m: f64,
    min_size: usize,
    max_size: usize,
) -> Result<Vec<Vec<usize>>, CloudError> {
    check_positive("tolerance_m", tolerance_m)?;
    if min_size > max_size {
        return Err(CloudError::InvalidParameter {
            name: "min_size",
            value: format!("{min_size} (max_size {max_size})"),
            reason: "must not exceed max_size",
        });
    }
    if points.is_empty() {
        return Ok(Vec::new());
    }
    let index = PointIndex::new(points)?;
    let mut seen = vec![false; points.len()];
    let mut clusters = Vec::new();
    let mut queue = VecDeque::new();
    for start in 0..points.len() {
        if seen[start] {
            continue;
        }
        seen[start] = true;
        queue.push_back(start);
        let mut cluster = Vec::new();
        while let Some(i) = queue.pop_front() {
            cluster.push(i);
            for j in index.within(&points[i], tolerance_m) {
                if !seen[j] {
                    seen[j] = true;
                    queue.push_back(j);
                }
            }
        }
        if (min_size..=max_size).contains(&cluster.len()) {
            cluster.sort_unstable();
            clusters.push(cluster);
        }
    }
    clusters.sort_by(|a: &Vec<usize>, b| b.len().cmp(&a.len()).then(a[0].cmp(&b[0])));
    Ok(clusters)
}
