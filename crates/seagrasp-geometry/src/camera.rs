//! Camera models: pinhole intrinsics with Brown–Conrady distortion, in OpenCV's convention.
//!
//! Points are given in the **optical frame** (z forward, x along image columns u, y along image
//! rows v, see [`crate::frames`]). A point `(X, Y, Z)` has normalised coordinates
//! `(x, y) = (X/Z, Y/Z)`, distorted as
//!
//! ```text
//! r² = x² + y²,  radial = 1 + k1 r² + k2 r⁴ + k3 r⁶
//! x_d = x·radial + 2 p1 x y + p2 (r² + 2x²)
//! y_d = y·radial + p1 (r² + 2y²) + 2 p2 x y
//! u = fx x_d + cx,  v = fy y_d + cy
//! ```
//!
//! exactly as OpenCV's `projectPoints` with the 5-coefficient model `(k1, k2, p1, p2, k3)`.
//! Pixel centres are at integer coordinates (OpenCV's convention): pixel `(0, 0)` covers
//! `[-0.5, 0.5)²`.

use crate::{GeometryError, Point2, Point3, UnitVector3, Vector3};
use nalgebra::Unit;
use serde::{Deserialize, Serialize};

/// Pinhole intrinsics and image size.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PinholeIntrinsics {
    /// Image width, pixels.
    pub width_px: u32,
    /// Image height, pixels.
    pub height_px: u32,
    /// Focal length along u, pixels.
    pub fx_px: f64,
    /// Focal length along v, pixels.
    pub fy_px: f64,
    /// Principal point, column, pixels.
    pub cx_px: f64,
    /// Principal point, row, pixels.
    pub cy_px: f64,
}

/// Brown–Conrady distortion coefficients (OpenCV order is `k1, k2, p1, p2, k3`).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BrownConrady {
    /// Radial, r².
    pub k1: f64,
    /// Radial, r⁴.
    pub k2: f64,
    /// Radial, r⁶.
    pub k3: f64,
    /// Tangential (decentring), first.
    pub p1: f64,
    /// Tangential (decentring), second.
    pub p2: f64,
}

impl BrownConrady {
    /// True if all coefficients are zero (an ideal pinhole).
    pub fn is_zero(&self) -> bool {
        self.k1 == 0.0 && self.k2 == 0.0 && self.k3 == 0.0 && self.p1 == 0.0 && self.p2 == 0.0
    }

    /// Distorts normalised coordinates `(x, y)` (module docs).
    pub fn distort(&self, x: f64, y: f64) -> (f64, f64) {
        let r2 = x * x + y * y;
        let radial = 1.0 + r2 * (self.k1 + r2 * (self.k2 + r2 * self.k3));
        let xd = x * radial + 2.0 * self.p1 * x * y + self.p2 * (r2 + 2.0 * x * x);
        let yd = y * radial + self.p1 * (r2 + 2.0 * y * y) + 2.0 * self.p2 * x * y;
        (xd, yd)
    }

    /// The distorted point and the 2×2 Jacobian `∂(x_d, y_d)/∂(x, y)` as `[[a, b], [c, d]]`.
    pub fn distort_with_jacobian(&self, x: f64, y: f64) -> ((f64, f64), [[f64; 2]; 2]) {
        let r2 = x * x + y * y;
        let radial = 1.0 + r2 * (self.k1 + r2 * (self.k2 + r2 * self.k3));
        let dr = self.k1 + r2 * (2.0 * self.k2 + 3.0 * self.k3 * r2); // d radial / d r²
        let xd = x * radial + 2.0 * self.p1 * x * y + self.p2 * (r2 + 2.0 * x * x);
        let yd = y * radial + self.p1 * (r2 + 2.0 * y * y) + 2.0 * self.p2 * x * y;
        let a = radial + 2.0 * x * x * dr + 2.0 * self.p1 * y + 6.0 * self.p2 * x;
        let b = 2.0 * x * y * dr + 2.0 * self.p1 * x + 2.0 * self.p2 * y;
        let c = 2.0 * x * y * dr + 2.0 * self.p1 * x + 2.0 * self.p2 * y;
        let d = radial + 2.0 * y * y * dr + 6.0 * self.p1 * y + 2.0 * self.p2 * x;
        ((xd, yd), [[a, b], [c, d]])
    }

    /// Inverts [`Self::distort`] by Newton's method, starting from the distorted point.
    ///
    /// # Errors
    /// [`GeometryError::UndistortNotConverged`] if the residual is not below `1e-12` after 50
    /// iterations or the Jacobian becomes singular; [`GeometryError::UndistortBeyondFold`] if the
    /// only root lies where the model folds back on itself (strong distortion far outside the
    /// calibrated field).
    pub fn undistort(&self, xd: f64, yd: f64) -> Result<(f64, f64), GeometryError> {
        const MAX_ITERATIONS: usize = 50;
        const TOLERANCE: f64 = 1e-12;
        if self.is_zero() {
            return Ok((xd, yd));
        }
        let (mut x, mut y) = (xd, yd);
        let mut residual = f64::INFINITY;
        for it in 0..MAX_ITERATIONS {
            let ((fx, fy), [[a, b], [c, d]]) = self.distort_with_jacobian(x, y);
            let (ex, ey) = (fx - xd, fy - yd);
            // (A plain square root: libm's `hypot` guards against overflow these residuals never
            // approach, at several times the cost, in a loop run for every pixel of a camera.)
            residual = (ex * ex + ey * ey).sqrt();
            let det = a * d - b * c;
            if residual < TOLERANCE {
                // A root beyond the fold of the model (the radial factor or the Jacobian changed
                // sign) maps a different ray onto this pixel: it is not a physical inverse.
                let r2 = x * x + y * y;
                let radial = 1.0 + r2 * (self.k1 + r2 * (self.k2 + r2 * self.k3));
                if radial <= 0.0 || det <= 0.0 {
                    return Err(GeometryError::UndistortBeyondFold { xd, yd });
                }
                return Ok((x, y));
            }
            if !(det.is_finite() && det.abs() > 1e-12) {
                return Err(GeometryError::UndistortNotConverged {
                    iterations: it,
                    residual,
                });
            }
            x -= (d * ex - b * ey) / det;
            y -= (-c * ex + a * ey) / det;
            if !(x.is_finite() && y.is_finite()) {
                break;
            }
        }
        Err(GeometryError::UndistortNotConverged {
            iterations: MAX_ITERATIONS,
            residual,
        })
    }
}

/// A pinhole camera with Brown–Conrady distortion.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CameraModel {
    /// Pinhole intrinsics and image size.
    pub intrinsics: PinholeIntrinsics,
    /// Lens distortion.
    #[serde(default)]
    pub distortion: BrownConrady,
}

impl CameraModel {
    /// An undistorted camera with square pixels, the principal point at the image centre and
    /// horizontal field of view `hfov_rad`.
    ///
    /// # Errors
    /// [`GeometryError::InvalidParameter`] for a zero size or a FOV outside (0, π).
    pub fn from_hfov(width_px: u32, height_px: u32, hfov_rad: f64) -> Result<Self, GeometryError> {
        if !(hfov_rad > 0.0 && hfov_rad < std::f64::consts::PI) {
            return Err(GeometryError::InvalidParameter {
                name: "hfov_rad",
                value: hfov_rad,
                reason: "field of view must be in (0, π)",
            });
        }
        let f = f64::from(width_px) / 2.0 / (hfov_rad / 2.0).tan();
        let cam = Self {
            intrinsics: PinholeIntrinsics {
                width_px,
                height_px,
                fx_px: f,
                fy_px: f,
                cx_px: (f64::from(width_px) - 1.0) / 2.0,
                cy_px: (f64::from(height_px) - 1.0) / 2.0,
            },
            distortion: BrownConrady::default(),
        };
        cam.validate()?;
        Ok(cam)
    }

    /// Checks that the size is non-zero and the focal lengths positive and finite.
    ///
    /// # Errors
    /// [`GeometryError::InvalidParameter`] naming the first bad parameter.
    pub fn validate(&self) -> Result<(), GeometryError> {
        let k = &self.intrinsics;
        if k.width_px == 0 {
            return Err(GeometryError::InvalidParameter {
                name: "width_px",
                value: 0.0,
                reason: "image width must be at least 1 pixel",
            });
        }
        if k.height_px == 0 {
            return Err(GeometryError::InvalidParameter {
                name: "height_px",
                value: 0.0,
                reason: "image height must be at least 1 pixel",
            });
        }
        for (name, value) in [("fx_px", k.fx_px), ("fy_px", k.fy_px)] {
            if !(value.is_finite() && value > 0.0) {
                return Err(GeometryError::InvalidParameter {
                    name,
                    value,
                    reason: "focal length must be positive and finite",
                });
            }
        }
        for (name, value) in [("cx_px", k.cx_px), ("cy_px", k.cy_px)] {
            if !value.is_finite() {
                return Err(GeometryError::InvalidParameter {
                    name,
                    value,
                    reason: "principal point must be finite",
                });
            }
        }
        let d = &self.distortion;
        for (name, value) in [
            ("k1", d.k1),
            ("k2", d.k2),
            ("k3", d.k3),
            ("p1", d.p1),
            ("p2", d.p2),
        ] {
            if !value.is_finite() {
                return Err(GeometryError::InvalidParameter {
                    name,
                    value,
                    reason: "distortion coefficient must be finite",
                });
            }
        }
        Ok(())
    }

    /// Horizontal field of view of the undistorted pinhole, radians.
    pub fn hfov_rad(&self) -> f64 {
        2.0 * (f64::from(self.intrinsics.width_px) / 2.0 / self.intrinsics.fx_px).atan()
    }

    /// Vertical field of view of the undistorted pinhole, radians.
    pub fn vfov_rad(&self) -> f64 {
        2.0 * (f64::from(self.intrinsics.height_px) / 2.0 / self.intrinsics.fy_px).atan()
    }

    /// Projects a point in the optical frame to pixel coordinates (with distortion).
    ///
    /// # Errors
    /// [`GeometryError::BehindCamera`] if `z ≤ 1e-9` m.
    pub fn project(&self, p: &Point3) -> Result<Point2, GeometryError> {
        if p.z.is_nan() || p.z <= 1e-9 {
            return Err(GeometryError::BehindCamera { z_m: p.z });
        }
        let (xd, yd) = self.distortion.distort(p.x / p.z, p.y / p.z);
        Ok(self.normalized_to_pixel(xd, yd))
    }

    /// Projects ignoring distortion (the ideal pinhole of the same intrinsics).
    ///
    /// # Errors
    /// [`GeometryError::BehindCamera`] if `z ≤ 1e-9` m.
    pub fn project_undistorted(&self, p: &Point3) -> Result<Point2, GeometryError> {
        if p.z.is_nan() || p.z <= 1e-9 {
            return Err(GeometryError::BehindCamera { z_m: p.z });
        }
        Ok(self.normalized_to_pixel(p.x / p.z, p.y / p.z))
    }

    /// Pixel coordinates of (distorted) normalised coordinates.
    pub fn normalized_to_pixel(&self, x: f64, y: f64) -> Point2 {
        let k = &self.intrinsics;
        Point2::new(k.fx_px * x + k.cx_px, k.fy_px * y + k.cy_px)
    }

    /// (Distorted) normalised coordinates of a pixel.
    pub fn pixel_to_normalized(&self, pixel: &Point2) -> (f64, f64) {
        let k = &self.intrinsics;
        ((pixel.x - k.cx_px) / k.fx_px, (pixel.y - k.cy_px) / k.fy_px)
    }

    /// The unit direction, in the optical frame, of the ray through `pixel` (with undistortion).
    ///
    /// # Errors
    /// [`GeometryError::UndistortNotConverged`] where the distortion model cannot be inverted.
    pub fn unproject(&self, pixel: &Point2) -> Result<UnitVector3, GeometryError> {
        let (xd, yd) = self.pixel_to_normalized(pixel);
        let (x, y) = self.distortion.undistort(xd, yd)?;
        Ok(Unit::new_normalize(Vector3::new(x, y, 1.0)))
    }

    /// True if `pixel` lies inside the image (pixel-centre convention, module docs).
    pub fn contains(&self, pixel: &Point2) -> bool {
        pixel.x >= -0.5
            && pixel.y >= -0.5
            && pixel.x < f64::from(self.intrinsics.width_px) - 0.5
            && pixel.y < f64::from(self.intrinsics.height_px) - 0.5
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn cam() -> CameraModel {
        CameraModel {
            intrinsics: PinholeIntrinsics {
                width_px: 640,
                height_px: 480,
                fx_px: 500.0,
                fy_px: 505.0,
                cx_px: 320.5,
                cy_px: 239.0,
            },
            distortion: BrownConrady {
                k1: -0.28,
                k2: 0.09,
                k3: -0.01,
                p1: 0.001,
                p2: -0.0005,
            },
        }
    }

    #[test]
    fn project_hand_computed() {
        // Undistorted: (0.1, -0.2, 2.0) → x = 0.05, y = -0.1 → u = 500·0.05 + 320.5 = 345.5,
        // v = 505·(-0.1) + 239 = 188.5.
        let mut c = cam();
        c.distortion = BrownConrady::default();
        let p = c.project(&Point3::new(0.1, -0.2, 2.0)).unwrap();
        assert!((p.x - 345.5).abs() < 1e-12 && (p.y - 188.5).abs() < 1e-12);
        // With k1 = -0.2 only: r² = 0.0125, radial = 0.9975 → u = 500·0.049875 + 320.5.
        c.distortion.k1 = -0.2;
        let p = c.project(&Point3::new(0.1, -0.2, 2.0)).unwrap();
        assert!((p.x - (500.0 * 0.049875 + 320.5)).abs() < 1e-9);
        assert!((p.y - (505.0 * -0.09975 + 239.0)).abs() < 1e-9);
    }

    #[test]
    fn behind_camera_is_error() {
        assert!(matches!(
            cam().project(&Point3::new(0.0, 0.0, -1.0)),
            Err(GeometryError::BehindCamera { .. })
        ));
    }

    #[test]
    fn undistort_reports_non_convergence() {
        // Strong barrel distortion folds back on itself beyond its extremum: no inverse.
        let d = BrownConrady {
            k1: -0.6,
            ..Default::default()
        };
        assert!(matches!(
            d.undistort(3.0, 3.0),
            Err(GeometryError::UndistortNotConverged { .. }
                | GeometryError::UndistortBeyondFold { .. })
        ));
        // Inside the fold (r_d = 0.3 < max 0.497) the inverse exists and round-trips.
        let (x, y) = d.undistort(0.3, 0.0).unwrap();
        let (xd, yd) = d.distort(x, y);
        assert!((xd - 0.3).abs() < 1e-12 && yd.abs() < 1e-12);
    }

    #[test]
    fn from_hfov_rejects_bad_values() {
        assert!(CameraModel::from_hfov(0, 480, 1.0).is_err());
        assert!(CameraModel::from_hfov(640, 480, 0.0).is_err());
        assert!(CameraModel::from_hfov(640, 480, 4.0).is_err());
        let c = CameraModel::from_hfov(640, 480, 1.2).unwrap();
        assert!((c.hfov_rad() - 1.2).abs() < 1e-12);
    }

    proptest! {
        #[test]
        fn unproject_inverts_project(x in -0.6f64..0.6, y in -0.45f64..0.45, z in 0.1f64..5.0) {
            let c = cam();
            let p = Point3::new(x * z, y * z, z);
            let px = c.project(&p).unwrap();
            let d = c.unproject(&px).unwrap();
            let expected = p.coords.normalize();
            prop_assert!((d.into_inner() - expected).norm() < 1e-10);
        }

        #[test]
        fn distortion_jacobian_matches_finite_differences(x in -0.5f64..0.5, y in -0.5f64..0.5) {
            let d = cam().distortion;
            let (_, j) = d.distort_with_jacobian(x, y);
            let h = 1e-6;
            let (a1, c1) = d.distort(x + h, y);
            let (a0, c0) = d.distort(x - h, y);
            let (b1, d1) = d.distort(x, y + h);
            let (b0, d0) = d.distort(x, y - h);
            prop_assert!((j[0][0] - (a1 - a0) / (2.0 * h)).abs() < 1e-6);
            prop_assert!((j[1][0] - (c1 - c0) / (2.0 * h)).abs() < 1e-6);
            prop_assert!((j[0][1] - (b1 - b0) / (2.0 * h)).abs() < 1e-6);
            prop_assert!((j[1][1] - (d1 - d0) / (2.0 * h)).abs() < 1e-6);
        }
    }
}
