//! The object model for registration: points with outward normals in the object's frame,
//! sampled from its CAD mesh by area-weighted uniform sampling (Osada et al., *Shape
//! distributions*, ACM TOG 2002, §4.2: a triangle with probability ∝ its area, then a uniform
//! point by `√r₁` barycentrics).

use crate::kd::PointIndex;
use crate::{check_finite, check_positive, CloudError, Point3, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// A model point cloud in the object frame (metres) with unit outward normals and a k-d tree.
#[derive(Debug, Clone)]
pub struct ModelCloud {
    points: Vec<Point3>,
    normals: Vec<Vector3>,
    index: PointIndex,
}

impl ModelCloud {
    /// A model from points and their unit normals (normalised here).
    ///
    /// # Errors
    /// [`CloudError::Degenerate`] for fewer than 3 points, a length mismatch or a zero normal;
    /// [`CloudError::NonFinite`] for a non-finite point.
    pub fn new(points: Vec<Point3>, normals: Vec<Vector3>) -> Result<Self, CloudError> {
        if points.len() < 3 || points.len() != normals.len() {
            return Err(CloudError::Degenerate {
                what: "model cloud",
                reason: format!("{} points and {} normals", points.len(), normals.len()),
            });
        }
        check_finite("model cloud", &points)?;
        let normals = normals
            .iter()
            .enumerate()
            .map(|(i, n)| {
                n.try_normalize(1e-12)
                    .filter(|n| n.iter().all(|c| c.is_finite()))
                    .ok_or(CloudError::Degenerate {
                        what: "model cloud",
                        reason: format!("normal {i} is zero or not finite"),
                    })
            })
            .collect::<Result<Vec<_>, _>>()?;
        let index = PointIndex::new(&points)?;
        Ok(Self {
            points,
            normals,
            index,
        })
    }

    /// Samples the mesh (`vertices` in the object frame, metres; counter-clockwise, i.e.
    /// outward, index triples) with about one point per `spacing_m²` of area, each with its
    /// triangle's normal. Degenerate (zero-area) triangles are skipped.
    ///
    /// # Errors
    /// [`CloudError::InvalidParameter`] for a non-positive spacing, [`CloudError::Degenerate`]
    /// for an index out of range, a mesh of zero area or more than 10⁷ samples,
    /// [`CloudError::NonFinite`] for a non-finite vertex.
    pub fn from_mesh(
        vertices: &[Point3],
        triangles: &[[u32; 3]],
        spacing_m: f64,
        seed: u64,
    ) -> Result<Self, CloudError> {
        check_positive("spacing_m", spacing_m)?;
        check_finite("model mesh", vertices)?;
        let mut cumulative = Vec::with_capacity(triangles.len());
        let mut faces = Vec::with_capacity(triangles.len());
        let mut total = 0.0;
        for (i, t) in triangles.iter().enumerate() {
            let Some([a, b, c]) = t
                .iter()
                .map(|&k| vertices.get(k as usize).copied())
                .collect::<Option<Vec<_>>>()
                .and_then(|v| <[Point3; 3]>::try_from(v).ok())
            else {
                return Err(CloudError::Degenerate {
                    what: "model mesh",
                    reason: format!(
                        "triangle {i} {t:?} indexes past {} vertices",
                        vertices.len()
                    ),
                });
            };
            let cross = (b - a).cross(&(c - a));
            let area = cross.norm() / 2.0;
            if area > 0.0 {
                total += area;
                cumulative.push(total);
                faces.push(([a, b, c], cross / (2.0 * area)));
            }
        }
        let count = (total / (spacing_m * spacing_m)).ceil();
        if total.is_nan() || total <= 0.0 || count > 1e7 {
            return Err(CloudError::Degenerate {
                what: "model mesh",
                reason: format!("area {total:.3e} m² at {spacing_m} m spacing"),
            });
        }
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut points = Vec::with_capacity(count as usize);
        let mut normals = Vec::with_capacity(count as usize);
        for _ in 0..count as usize {
            let u = rng.random::<f64>() * total;
            let f = cumulative.partition_point(|&c| c < u).min(faces.len() - 1);
            let ([a, b, c], n) = faces[f];
            let (r1, r2): (f64, f64) = (rng.random(), rng.random());
            let s = r1.sqrt();
            points.push(Point3::from(
                a.coords * (1.0 - s) + b.coords * (s * (1.0 - r2)) + c.coords * (s * r2),
            ));
            normals.push(n);
        }
        Self::new(points, normals)
    }

    /// The points, object frame, metres.
    pub fn points(&self) -> &[Point3] {
        &self.points
    }

    /// The unit outward normals, object frame.
    pub fn normals(&self) -> &[Vector3] {
        &self.normals
    }

    /// The k-d tree over [`Self::points`].
    pub fn index(&self) -> &PointIndex {
        &self.index
    }
}
