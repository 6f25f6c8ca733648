//! Surface normals by PCA of each point's neighbourhood: the eigenvector of the smallest
//! eigenvalue of the neighbours' scatter matrix (Hoppe et al., *Surface reconstruction from
//! unorganized points*, SIGGRAPH 1992; PCL's `NormalEstimation`), oriented towards a viewpoint
//! (PCL's `flipNormalTowardsViewpoint`).

use crate::kd::PointIndex;
use crate::{check_finite, check_positive, CloudError, Point3, Vector3};
use nalgebra::{Matrix3, SymmetricEigen};

/// Which neighbours define a point's tangent plane.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Neighbourhood {
    /// The `k` nearest points (the point itself included).
    K(usize),
    /// Every point within this radius, metres.
    Radius(f64),
}

/// The unit normal of each point, pointing towards `viewpoint` (the scanner), or `None` where
/// the neighbourhood has fewer than 3 points or is collinear.
///
/// # Errors
/// [`CloudError::Degenerate`] for fewer than 3 points, [`CloudError::InvalidParameter`] for
/// `K(k)` with k < 3 or a non-positive radius, [`CloudError::NonFinite`] for a non-finite point.
pub fn estimate_normals(
    points: &[Point3],
    neighbourhood: Neighbourhood,
    viewpoint: &Point3,
) -> Result<Vec<Option<Vector3>>, CloudError> {
    match neighbourhood {
        Neighbourhood::K(k) if k < 3 => {
            return Err(CloudError::InvalidParameter {
                name: "k",
                value: k.to_string(),
                reason: "must be at least 3",
            })
        }
        Neighbourhood::Radius(r) => check_positive("radius_m", r)?,
        Neighbourhood::K(_) => {}
    }
    if points.len() < 3 {
        return Err(CloudError::Degenerate {
            what: "estimate_normals",
            reason: format!("{} points; need at least 3", points.len()),
        });
    }
    check_finite(
        "estimate_normals viewpoint",
        std::slice::from_ref(viewpoint),
    )?;
    let index = PointIndex::new(points)?;
    Ok(points
        .iter()
        .map(|p| {
            let neighbours: Vec<usize> = match neighbourhood {
                Neighbourhood::K(k) => index.k_nearest(p, k).into_iter().map(|n| n.0).collect(),
                Neighbourhood::Radius(r) => index.within(p, r),
            };
            let n = pca_normal(points, &neighbours)?;
            Some(if n.dot(&(viewpoint - p)) < 0.0 { -n } else { n })
        })
        .collect())
}

/// The PCA normal of the points `idx`, `None` for fewer than 3 or collinear points.
pub(crate) fn pca_normal(points: &[Point3], idx: &[usize]) -> Option<Vector3> {
    if idx.len() < 3 {
        return None;
    }
    let c = idx
        .iter()
        .fold(Vector3::zeros(), |a, &i| a + points[i].coords)
        / idx.len() as f64;
    let mut m = Matrix3::zeros();
    for &i in idx {
        let d = points[i].coords - c;
        m += d * d.transpose();
    }
    let eig = SymmetricEigen::new(m);
    let mut order = [0usize, 1, 2];
    order.sort_by(|&a, &b| eig.eigenvalues[a].total_cmp(&eig.eigenvalues[b]));
    let (l1, l2) = (eig.eigenvalues[order[2]], eig.eigenvalues[order[1]]);
    if l1.is_nan() || l1 <= 0.0 || l2 <= 1e-12 * l1 {
        return None;
    }
    eig.eigenvectors
        .column(order[0])
        .into_owned()
        .try_normalize(0.0)
}
