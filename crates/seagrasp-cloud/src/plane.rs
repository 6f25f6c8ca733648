//! The seabed plane: MSAC (RANSAC scored by the truncated quadratic loss; Torr & Zisserman,
//! *MLESAC*, CVIU 2000) over seeded three-point samples, then a least-squares (PCA) refit on
//! the inliers, repeated once with the refit's inliers; optionally only planes whose normal is
//! within an angle of a known direction (the floor is about horizontal), so that the flat-ish
//! side of a large object is never taken for the floor (PCL's `SACMODEL_PERPENDICULAR_PLANE`).
//! Hand-written like `seagrasp-scanner`'s planes (no maintained Rust consensus crate), but
//! returning a mask and a [`Plane`].

use crate::{check_finite, check_positive, CloudError, Plane, Point3, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Settings of [`segment_plane`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlaneConfig {
    /// Inlier distance, metres.
    pub threshold_m: f64,
    /// Hypotheses tried.
    pub iterations: usize,
    /// An approximate normal and the largest angle from it, radians: hypotheses outside the
    /// cone (either sign) are skipped. `None`: any plane.
    pub normal_hint: Option<(Vector3, f64)>,
    /// Seed of the sampling.
    pub seed: u64,
}

impl Default for PlaneConfig {
    fn default() -> Self {
        Self {
            threshold_m: 0.01,
            iterations: 300,
            normal_hint: None,
            seed: 1,
        }
    }
}

impl PlaneConfig {
    /// The floor of a tank with z up: normal within `max_angle_rad` of world +z.
    pub fn horizontal(max_angle_rad: f64) -> Self {
        Self {
            normal_hint: Some((Vector3::z(), max_angle_rad)),
            ..Self::default()
        }
    }
}

/// A segmented plane.
#[derive(Debug, Clone, PartialEq)]
pub struct PlaneSegmentation {
    /// The plane; with a hint its normal is on the hint's side, otherwise its sign is arbitrary.
    pub plane: Plane,
    /// `true` for the points within the threshold of the plane.
    pub inliers: Vec<bool>,
    /// Number of inliers.
    pub inlier_count: usize,
    /// RMS point–plane distance of the inliers, metres.
    pub rms_m: f64,
}

/// Finds the dominant plane of `points` (with [`PlaneConfig::normal_hint`], the dominant plane
/// of about that orientation).
///
/// # Errors
/// [`CloudError::Degenerate`] for fewer than 3 points, or when no hypothesis (within the hint)
/// has 3 inliers, or the inliers are collinear; [`CloudError::InvalidParameter`] for a bad
/// threshold, no iterations or a bad hint; [`CloudError::NonFinite`] for a non-finite point.
pub fn segment_plane(
    points: &[Point3],
    config: &PlaneConfig,
) -> Result<PlaneSegmentation, CloudError> {
    check_positive("threshold_m", config.threshold_m)?;
    if config.iterations == 0 {
        return Err(CloudError::InvalidParameter {
            name: "iterations",
            value: "0".into(),
            reason: "must be at least 1",
        });
    }
    let hint = match config.normal_hint {
        Some((n, angle)) => {
            let n = n
                .try_normalize(0.0)
                .filter(|n| n.iter().all(|c| c.is_finite()));
            match n {
                Some(n) if angle.is_finite() && angle >= 0.0 => Some((n, angle.cos())),
                _ => {
                    return Err(CloudError::InvalidParameter {
                        name: "normal_hint",
                        value: format!("{:?}", config.normal_hint),
                        reason: "needs a non-zero finite normal and a non-negative angle",
                    })
                }
            }
        }
        None => None,
    };
    if points.len() < 3 {
        return Err(CloudError::Degenerate {
            what: "segment_plane",
            reason: format!("{} points; need at least 3", points.len()),
        });
    }
    check_finite("segment_plane", points)?;
    let tau2 = config.threshold_m * config.threshold_m;
    let mut rng = ChaCha8Rng::seed_from_u64(config.seed);
    let n = points.len();
    let mut best: Option<(f64, Vector3, f64)> = None;
    for _ in 0..config.iterations {
        let (i, j, k) = (
            rng.random_range(0..n),
            rng.random_range(0..n),
            rng.random_range(0..n),
        );
        let (a, b, c) = (points[i], points[j], points[k]);
        let Some(normal) = (b - a).cross(&(c - a)).try_normalize(1e-12) else {
            continue;
        };
        if let Some((h, cos_max)) = hint {
            if normal.dot(&h).abs() < cos_max {
                continue;
            }
        }
        let offset = normal.dot(&a.coords);
        let score: f64 = points
            .iter()
            .map(|p| (normal.dot(&p.coords) - offset).powi(2).min(tau2))
            .sum();
        if best.is_none_or(|b| score < b.0) {
            best = Some((score, normal, offset));
        }
    }
    let Some((_, mut normal, mut offset)) = best else {
        return Err(CloudError::Degenerate {
            what: "segment_plane",
            reason: "no three-point sample gave a plane within the normal hint".into(),
        });
    };
    // Least-squares refit on the inliers, twice (the refit's inliers may differ).
    for _ in 0..2 {
        let idx: Vec<usize> = (0..n)
            .filter(|&i| (normal.dot(&points[i].coords) - offset).abs() <= config.threshold_m)
            .collect();
        let Some(refit) = crate::normals::pca_normal(points, &idx) else {
            return Err(CloudError::Degenerate {
                what: "segment_plane",
                reason: format!("{} inliers, fewer than 3 or collinear", idx.len()),
            });
        };
        let c = idx
            .iter()
            .fold(Vector3::zeros(), |s, &i| s + points[i].coords)
            / idx.len() as f64;
        if hint.is_some_and(|(h, cos_max)| refit.dot(&h).abs() < cos_max) {
            break; // keep the hypothesis that met the hint
        }
        normal = refit;
        offset = normal.dot(&c);
    }
    if let Some((h, _)) = hint {
        if normal.dot(&h) < 0.0 {
            normal = -normal;
            offset = -offset;
        }
    }
    let inliers: Vec<bool> = points
        .iter()
        .map(|p| (normal.dot(&p.coords) - offset).abs() <= config.threshold_m)
        .collect();
    let (count, ss) = points
        .iter()
        .zip(&inliers)
        .filter(|(_, &k)| k)
        .fold((0usize, 0.0), |(c, s), (p, _)| {
            (c + 1, s + (normal.dot(&p.coords) - offset).powi(2))
        });
    Ok(PlaneSegmentation {
        plane: Plane {
            normal: nalgebra::Unit::new_unchecked(normal),
            offset_m: offset,
        },
        inliers,
        inlier_count: count,
        rms_m: (ss / count.max(1) as f64).sqrt(),
    })
}

/// [`segment_plane`], then the points that are not its inliers (in their order) with the
/// segmentation.
///
/// # Errors
/// As [`segment_plane`].
pub fn remove_plane(
    points: &[Point3],
    config: &PlaneConfig,
) -> Result<(Vec<Point3>, PlaneSegmentation), CloudError> {
    let seg = segment_plane(points, config)?;
    let rest = points
        .iter()
        .zip(&seg.inliers)
        .filter(|(_, &inlier)| !inlier)
        .map(|(p, _)| *p)
        .collect();
    Ok((rest, seg))
}
