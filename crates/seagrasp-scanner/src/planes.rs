//! Robust plane fits in point clouds: MSAC (RANSAC with a truncated quadratic score, Torr &
//! Zisserman 2000) followed by least-squares refinement on the inliers, and sequential
//! extraction of several planes. Hand-written: the Rust consensus crates are unmaintained, and
//! the algorithm is short.

use crate::ScannerError;
use nalgebra::{Matrix3, SymmetricEigen, U3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use seagrasp_geometry::{Point3, Vector3};
use serde::{Deserialize, Serialize};

/// A fitted plane `n · p = offset` with its inliers.
#[derive(Debug, Clone, PartialEq)]
pub struct FittedPlane {
    /// Unit normal (sign arbitrary unless oriented by the caller).
    pub normal: Vector3,
    /// Offset, metres.
    pub offset_m: f64,
    /// Indices of the inlier points.
    pub inliers: Vec<usize>,
    /// RMS point–plane distance of the inliers, metres.
    pub rms_m: f64,
}

impl FittedPlane {
    /// Signed distance of `p`, metres.
    pub fn distance(&self, p: &Point3) -> f64 {
        self.normal.dot(&p.coords) - self.offset_m
    }
}

/// MSAC settings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MsacConfig {
    /// Inlier distance threshold, metres.
    pub threshold_m: f64,
    /// Hypotheses tried.
    pub iterations: usize,
    /// Points used to score each hypothesis (a random subset of the candidates).
    pub score_sample: usize,
    /// Least inliers for a plane to count.
    pub min_inliers: usize,
    /// In sequential extraction, a plane claims every point within this many thresholds
    /// (so that the noisy fringe of a large plane does not come back as another plane).
    pub claim_factor: f64,
    /// Seed.
    pub seed: u64,
}

impl Default for MsacConfig {
    fn default() -> Self {
        Self {
            threshold_m: 0.5e-3,
            iterations: 400,
            score_sample: 4000,
            min_inliers: 200,
            claim_factor: 3.0,
            seed: 1,
        }
    }
}

/// The centroid of the points `idx` of `points`, the eigen-decomposition of their scatter
/// matrix and the order of its eigenvalues, smallest first.
fn scatter_eigen(
    points: &[Point3],
    idx: &[usize],
) -> (Vector3, SymmetricEigen<f64, U3>, [usize; 3]) {
    let n = idx.len() as f64;
    let c = idx
        .iter()
        .fold(Vector3::zeros(), |a, &i| a + points[i].coords)
        / n;
    let mut m = Matrix3::zeros();
    for &i in idx {
        let d = points[i].coords - c;
        m += d * d.transpose();
    }
    let eig = SymmetricEigen::new(m);
    let mut order = [0usize, 1, 2];
    order.sort_by(|&a, &b| eig.eigenvalues[a].total_cmp(&eig.eigenvalues[b]));
    (c, eig, order)
}

/// Least-squares plane through the points `idx` of `points`: the centroid and the
/// eigenvector of the smallest eigenvalue of the scatter matrix.
///
/// # Errors
/// [`ScannerError::Degenerate`] for fewer than 3 points or collinear points.
pub fn fit_plane_lsq(points: &[Point3], idx: &[usize]) -> Result<(Vector3, f64), ScannerError> {
    if idx.len() < 3 {
        return Err(ScannerError::Degenerate {
            what: "plane fit",
            reason: format!("{} points; need at least 3", idx.len()),
        });
    }
    let n = idx.len() as f64;
    let (c, eig, order) = scatter_eigen(points, idx);
    if eig.eigenvalues[order[1]] <= 1e-18 * n {
        return Err(ScannerError::Degenerate {
            what: "plane fit",
            reason: "the points are collinear".into(),
        });
    }
    let normal = eig.eigenvectors.column(order[0]).into_owned().normalize();
    Ok((normal, normal.dot(&c)))
}

/// A least-squares plane `normal · p = offset_m` with the shape of its points
/// ([`fit_plane_spread`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlaneSpread {
    /// Unit normal (the scatter matrix's eigenvector, not renormalised; sign arbitrary).
    pub normal: Vector3,
    /// Offset, metres.
    pub offset_m: f64,
    /// RMS point–plane distance, metres.
    pub rms_m: f64,
    /// `√(λ₂/λ₁)`, the ratio of the two larger spreads of the points in the plane (≈ 0 for
    /// collinear points).
    pub spread_ratio: f64,
}

/// [`fit_plane_lsq`] without its collinearity test, with the RMS distance and the spread ratio
/// instead, so that the caller can judge nearly collinear points (the stripe points of one
/// galvanometer step on a target, paper 2 §4.1.2).
///
/// Returns `None` for fewer than 3 points or when the largest eigenvalue of the scatter matrix
/// is not positive (all points equal).
pub fn fit_plane_spread(points: &[Point3], idx: &[usize]) -> Option<PlaneSpread> {
    if idx.len() < 3 {
        return None;
    }
    let (c, eig, order) = scatter_eigen(points, idx);
    let normal = eig.eigenvectors.column(order[0]).into_owned();
    let (l1, l2) = (eig.eigenvalues[order[2]], eig.eigenvalues[order[1]]);
    if l1.is_nan() || l1 <= 0.0 {
        return None;
    }
    Some(PlaneSpread {
        normal,
        offset_m: normal.dot(&c),
        rms_m: (eig.eigenvalues[order[0]].max(0.0) / idx.len() as f64).sqrt(),
        spread_ratio: (l2 / l1).max(0.0).sqrt(),
    })
}

/// One MSAC plane among the `candidates` of `points`.
///
/// # Errors
/// [`ScannerError::Degenerate`] if no plane gathers `min_inliers`.
pub fn msac_plane(
    points: &[Point3],
    candidates: &[usize],
    config: &MsacConfig,
) -> Result<FittedPlane, ScannerError> {
    if candidates.len() < config.min_inliers.max(3) {
        return Err(ScannerError::Degenerate {
            what: "MSAC plane",
            reason: format!(
                "{} candidate points, need {}",
                candidates.len(),
                config.min_inliers.max(3)
            ),
        });
    }
    let mut rng = ChaCha8Rng::seed_from_u64(config.seed);
    let sample: Vec<usize> = if candidates.len() <= config.score_sample {
        candidates.to_vec()
    } else {
        (0..config.score_sample)
            .map(|_| candidates[rng.random_range(0..candidates.len())])
            .collect()
    };
    let t2 = config.threshold_m * config.threshold_m;
    let mut best: Option<(f64, Vector3, f64)> = None;
    for _ in 0..config.iterations {
        let pick = |rng: &mut ChaCha8Rng| points[sample[rng.random_range(0..sample.len())]];
        let (a, b, c) = (pick(&mut rng), pick(&mut rng), pick(&mut rng));
        let Some(n) = (b - a).cross(&(c - a)).try_normalize(1e-12) else {
            continue;
        };
        let off = n.dot(&a.coords);
        let cost: f64 = sample
            .iter()
            .map(|&i| {
                let d = n.dot(&points[i].coords) - off;
                (d * d).min(t2)
            })
            .sum();
        if best.as_ref().is_none_or(|b| cost < b.0) {
            best = Some((cost, n, off));
        }
    }
    let (_, mut normal, mut offset) = best.ok_or(ScannerError::Degenerate {
        what: "MSAC plane",
        reason: "every sample was degenerate".into(),
    })?;
    // Refine: inliers of the hypothesis, least squares, twice.
    let mut inliers = Vec::new();
    for _ in 0..3 {
        inliers = candidates
            .iter()
            .copied()
            .filter(|&i| (normal.dot(&points[i].coords) - offset).abs() <= config.threshold_m)
            .collect();
        if inliers.len() < config.min_inliers.max(3) {
            return Err(ScannerError::Degenerate {
                what: "MSAC plane",
                reason: format!(
                    "best plane has {} inliers, need {}",
                    inliers.len(),
                    config.min_inliers
                ),
            });
        }
        (normal, offset) = fit_plane_lsq(points, &inliers)?;
    }
    let rms = (inliers
        .iter()
        .map(|&i| (normal.dot(&points[i].coords) - offset).powi(2))
        .sum::<f64>()
        / inliers.len() as f64)
        .sqrt();
    Ok(FittedPlane {
        normal,
        offset_m: offset,
        inliers,
        rms_m: rms,
    })
}

/// Extracts up to `max_planes` planes, largest first, each from the points the previous ones
/// did not claim.
pub fn extract_planes(
    points: &[Point3],
    max_planes: usize,
    config: &MsacConfig,
) -> Vec<FittedPlane> {
    let mut remaining: Vec<usize> = (0..points.len()).collect();
    let mut planes = Vec::new();
    for k in 0..max_planes {
        let cfg = MsacConfig {
            seed: config.seed.wrapping_add(k as u64 * 7919),
            ..*config
        };
        let Ok(plane) = msac_plane(points, &remaining, &cfg) else {
            break;
        };
        let claim = config.threshold_m * config.claim_factor.max(1.0);
        remaining.retain(|&i| plane.distance(&points[i]).abs() > claim);
        planes.push(plane);
    }
    planes
}

/// Refits every plane on the points that lie within `threshold_m` of it and of no other
/// plane: points along the intersection lines belong to two planes at once and would pull
/// each fit towards its neighbour. Two rounds.
///
/// # Errors
/// [`ScannerError::Degenerate`] if a plane is left with fewer than 3 points.
pub fn refine_exclusive(
    points: &[Point3],
    planes: &mut [FittedPlane],
    threshold_m: f64,
) -> Result<(), ScannerError> {
    for _ in 0..2 {
        let mut members: Vec<Vec<usize>> = vec![Vec::new(); planes.len()];
        for (i, p) in points.iter().enumerate() {
            let mut owner = None;
            let mut count = 0;
            for (k, pl) in planes.iter().enumerate() {
                if pl.distance(p).abs() <= threshold_m {
                    owner = Some(k);
                    count += 1;
                }
            }
            if let (Some(k), 1) = (owner, count) {
                members[k].push(i);
            }
        }
        for (pl, idx) in planes.iter_mut().zip(members) {
            let (n, d) = fit_plane_lsq(points, &idx)?;
            // Keep the caller's orientation.
            let flip = if n.dot(&pl.normal) < 0.0 { -1.0 } else { 1.0 };
            pl.normal = n * flip;
            pl.offset_m = d * flip;
            pl.rms_m = (idx
                .iter()
                .map(|&i| pl.distance(&points[i]).powi(2))
                .sum::<f64>()
                / idx.len() as f64)
                .sqrt();
            pl.inliers = idx;
        }
    }
    Ok(())
}

/// The point common to three planes `n_i · p = d_i`.
///
/// # Errors
/// [`ScannerError::Degenerate`] when two of them are (nearly) parallel.
pub fn intersect_three(planes: [(&Vector3, f64); 3]) -> Result<Point3, ScannerError> {
    intersect_three_within(planes, 1e-9)
}

/// [`intersect_three`] with the smallest accepted `|det|` of the normals' matrix as a
/// parameter (`0.0`: only an exactly singular system is refused; the solution may then be
/// huge or non-finite, for the caller to judge).
///
/// # Errors
/// [`ScannerError::Degenerate`] when `|det| < min_abs_det` or the system is singular.
pub fn intersect_three_within(
    planes: [(&Vector3, f64); 3],
    min_abs_det: f64,
) -> Result<Point3, ScannerError> {
    let m = Matrix3::from_rows(&[
        planes[0].0.transpose(),
        planes[1].0.transpose(),
        planes[2].0.transpose(),
    ]);
    let d = Vector3::new(planes[0].1, planes[1].1, planes[2].1);
    if m.determinant().abs() < min_abs_det {
        return Err(ScannerError::Degenerate {
            what: "three-plane intersection",
            reason: format!("determinant {:e}: two planes are parallel", m.determinant()),
        });
    }
    m.lu()
        .solve(&d)
        .map(Point3::from)
        .ok_or(ScannerError::Degenerate {
            what: "three-plane intersection",
            reason: "singular system".into(),
        })
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand_distr::{Distribution, Normal};

    #[test]
    fn lsq_plane_hand_computed() {
        let pts = [
            Point3::new(0.0, 0.0, 1.0),
            Point3::new(1.0, 0.0, 1.0),
            Point3::new(0.0, 1.0, 1.0),
            Point3::new(1.0, 1.0, 1.0),
        ];
        let (n, d) = fit_plane_lsq(&pts, &[0, 1, 2, 3]).unwrap();
        assert!((n.z.abs() - 1.0).abs() < 1e-12 && (d * n.z - 1.0).abs() < 1e-12);
        assert!(fit_plane_lsq(&pts[..2], &[0, 1]).is_err());
        let line = [
            Point3::origin(),
            Point3::new(1.0, 1.0, 1.0),
            Point3::new(2.0, 2.0, 2.0),
        ];
        assert!(fit_plane_lsq(&line, &[0, 1, 2]).is_err());
        let fit = fit_plane_spread(&pts, &[0, 1, 2, 3]).unwrap();
        assert!((fit.normal.z.abs() - 1.0).abs() < 1e-12 && fit.rms_m < 1e-12);
        assert!((fit.spread_ratio - 1.0).abs() < 1e-12);
        assert!(fit_plane_spread(&line, &[0, 1, 2]).unwrap().spread_ratio < 1e-9);
        assert!(fit_plane_spread(&pts, &[0, 1]).is_none());
        assert!(fit_plane_spread(&[Point3::origin(); 3], &[0, 1, 2]).is_none());
        let z = Vector3::z();
        assert!(intersect_three([(&z, 0.0), (&z, 1.0), (&Vector3::x(), 0.0)]).is_err());
        assert!(intersect_three_within([(&z, 0.0), (&z, 1.0), (&Vector3::x(), 0.0)], 0.0).is_err());
    }

    #[test]
    fn msac_finds_two_noisy_planes_among_outliers() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let noise = Normal::new(0.0, 1e-4).unwrap();
        let mut pts = Vec::new();
        // z = 0 (600 points), x = 0.5 (400 points), 200 outliers.
        for _ in 0..600 {
            pts.push(Point3::new(
                rng.random::<f64>(),
                rng.random::<f64>(),
                noise.sample(&mut rng),
            ));
        }
        for _ in 0..400 {
            pts.push(Point3::new(
                0.5 + noise.sample(&mut rng),
                rng.random::<f64>(),
                0.1 + rng.random::<f64>(),
            ));
        }
        for _ in 0..200 {
            pts.push(Point3::new(
                rng.random::<f64>(),
                rng.random::<f64>(),
                rng.random::<f64>(),
            ));
        }
        let planes = extract_planes(&pts, 2, &MsacConfig::default());
        assert_eq!(planes.len(), 2);
        assert!(planes[0].normal.z.abs() > 0.99999);
        assert!((planes[0].offset_m).abs() < 2e-5);
        assert!(planes[1].normal.x.abs() > 0.99999);
        assert!((planes[1].offset_m.abs() - 0.5).abs() < 2e-5);
        let corner = intersect_three([
            (&planes[0].normal, planes[0].offset_m),
            (&planes[1].normal, planes[1].offset_m),
            (&Vector3::y(), 0.25),
        ])
        .unwrap();
        assert!((corner - Point3::new(0.5, 0.25, 0.0)).norm() < 1e-4);
    }
}
