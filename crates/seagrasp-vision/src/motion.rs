//! Camera-motion compensation: where a box of a static object moves when the camera moves.
//!
//! The camera's motion between two frames comes from the arm's kinematics as
//! `prev_camera_from_curr` (optical-frame convention, [`seagrasp_geometry::frames`]): it maps
//! coordinates in the current camera frame into the previous one. A static point `X_prev` is
//! at `X_curr = prev_camera_from_curr⁻¹ · X_prev` now.
//!
//! * **Rotation only** is exact without depth: the ray of pixel `p` is rotated,
//!   `x_curr ∝ R · x_prev` with `R` the rotation of `curr_camera_from_prev` — the infinite
//!   homography `K R K⁻¹` of a pinhole camera; with lens distortion the pixel is undistorted
//!   before and distorted after ([`CameraModel::unproject`], [`CameraModel::project`]).
//! * **Translation** needs the point's depth: `X_prev = d · x_prev / x_prev.z` for the z-depth
//!   `d` in the previous frame — one depth for the box ([`DepthPrior::Depth`], e.g. from a
//!   range estimate), or the depth where each pixel's ray meets a plane the object lies on
//!   ([`DepthPrior::Plane`]: the pool floor, known from the arm's kinematics).
//!
//! A box with the object's **outline** ([`crate::Detection::outline`], the convex hull of its
//! pixels in box-normalised coordinates) is warped by mapping the outline's vertices and taking
//! their bounding box: exact for a pinhole camera (a projective map keeps the hull a hull), and
//! what lets a box follow a *roll* about the optical axis — under roll a box alone is ambiguous
//! (an object along one diagonal widens, along the other narrows). Without an outline the box
//! is warped as the ellipse inscribed in it: its centre by the exact map, its half extents by
//! the map's secant Jacobian over the box (the images of the centre ± the half width and ± the
//! half height), which moves each edge midpoint exactly for motions without roll.

use crate::types::BoxPx;
use crate::VisionError;
use seagrasp_geometry::{CameraModel, Point2, Point3, Pose};

/// How deep the points of a track are, for the translation part of the camera motion.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum DepthPrior {
    /// Far away: only the rotation moves the box (exact for pure rotations).
    Infinite,
    /// One z-depth in metres in the previous camera frame for the whole box (a fronto-parallel
    /// object).
    Depth(f64),
    /// The object lies on a plane `normal · X = offset_m` of the previous camera frame (the
    /// pool floor, known from the arm's kinematics): every pixel gets the depth where its ray
    /// meets the plane.
    Plane {
        /// Unit normal in the previous camera frame (any length is normalised).
        normal: seagrasp_geometry::Vector3,
        /// Signed distance of the plane from the camera along `normal`, metres.
        offset_m: f64,
    },
}

impl DepthPrior {
    /// The plane `z_world = height_m` (e.g. the pool floor raised to an object's mid-height)
    /// expressed in the camera frame whose pose is `world_from_optical`.
    pub fn horizontal_plane(world_from_optical: &Pose, height_m: f64) -> Self {
        let optical_from_world = world_from_optical.inverse();
        let normal = optical_from_world.rotation * seagrasp_geometry::Vector3::z();
        let p0 = optical_from_world * Point3::new(0.0, 0.0, height_m);
        DepthPrior::Plane {
            normal,
            offset_m: normal.dot(&p0.coords),
        }
    }
}

/// The result of warping a box.
#[derive(Debug, Clone, PartialEq)]
pub struct WarpedBox {
    /// The box in the current image.
    pub bbox: BoxPx,
    /// The outline in the current image, normalised to the new box (empty if none was given).
    pub outline: Vec<[f32; 2]>,
    /// Jacobian of the map at the box centre, `∂(u', v') / ∂(u, v)` (secant over the box).
    pub jacobian: [[f64; 2]; 2],
}

/// Maps one pixel of the previous image to where a static point on its ray at `depth`
/// appears in the current image.
///
/// # Errors
/// [`VisionError::Geometry`] if the pixel cannot be undistorted or the point is behind the
/// current camera; [`VisionError::InvalidParameter`] for a non-positive or non-finite depth.
pub fn warp_pixel(
    pixel: &Point2,
    prev_camera_from_curr: &Pose,
    camera: &CameraModel,
    depth: DepthPrior,
) -> Result<Point2, VisionError> {
    let ray = camera.unproject(pixel)?.into_inner();
    let curr_from_prev = prev_camera_from_curr.inverse();
    let p_curr = match depth {
        DepthPrior::Infinite => Point3::from(curr_from_prev.rotation * ray),
        DepthPrior::Depth(d) => {
            if !(d.is_finite() && d > 0.0) {
                return Err(VisionError::InvalidParameter {
                    name: "depth_m",
                    value: d,
                    reason: "must be positive and finite",
                });
            }
            // unproject gives a unit ray with z > 0 for any pixel it can undistort.
            let p_prev = Point3::from(ray * (d / ray.z.max(1e-12)));
            curr_from_prev * p_prev
        }
        DepthPrior::Plane { normal, offset_m } => {
            let n = normal
                .try_normalize(1e-12)
                .ok_or(VisionError::InvalidParameter {
                    name: "plane normal",
                    value: 0.0,
                    reason: "must be non-zero",
                })?;
            let cos = n.dot(&ray);
            let t = offset_m / cos;
            if !(t.is_finite() && t > 0.0 && cos.abs() > 1e-9) {
                return Err(VisionError::InvalidParameter {
                    name: "plane offset_m",
                    value: offset_m,
                    reason: "the pixel's ray does not meet the plane in front of the camera",
                });
            }
            curr_from_prev * Point3::from(ray * t)
        }
    };
    Ok(camera.project(&p_curr)?)
}

/// Warps `bbox` of an object with `outline` (box-normalised convex hull, see
/// [`crate::Detection::outline`]; empty if unknown) from the previous image into the current
/// one (module docs).
///
/// # Errors
/// As [`warp_pixel`], for any of the points used; [`VisionError::InvalidParameter`] for an
/// invalid box.
pub fn warp_box(
    bbox: &BoxPx,
    outline: &[[f32; 2]],
    prev_camera_from_curr: &Pose,
    camera: &CameraModel,
    depth: DepthPrior,
) -> Result<WarpedBox, VisionError> {
    if !bbox.is_valid() {
        return Err(VisionError::InvalidParameter {
            name: "bbox",
            value: f64::NAN,
            reason: "box must be finite with non-negative size",
        });
    }
    let map = |u: f64, v: f64| warp_pixel(&Point2::new(u, v), prev_camera_from_curr, camera, depth);
    let (a, b) = (0.5 * bbox.w_px, 0.5 * bbox.h_px);
    // Secant steps of at least one pixel, so degenerate boxes still get a Jacobian.
    let (da, db) = (a.max(1.0), b.max(1.0));
    let c = map(bbox.u_px, bbox.v_px)?;
    let ur = map(bbox.u_px + da, bbox.v_px)?;
    let ul = map(bbox.u_px - da, bbox.v_px)?;
    let vd = map(bbox.u_px, bbox.v_px + db)?;
    let vu = map(bbox.u_px, bbox.v_px - db)?;
    let col_u = ((ur.x - ul.x) / (2.0 * da), (ur.y - ul.y) / (2.0 * da));
    let col_v = ((vd.x - vu.x) / (2.0 * db), (vd.y - vu.y) / (2.0 * db));
    let jacobian = [[col_u.0, col_v.0], [col_u.1, col_v.1]];
    let usable = outline.len() >= 2
        && outline.iter().all(|p| {
            p[0].is_finite() && p[1].is_finite() && p[0].abs() <= 1.5 && p[1].abs() <= 1.5
        });
    if usable {
        let mut mapped = Vec::with_capacity(outline.len());
        for p in outline {
            let q = map(
                bbox.u_px + f64::from(p[0]) * a,
                bbox.v_px + f64::from(p[1]) * b,
            )?;
            mapped.push((q.x, q.y));
        }
        if let Some(nb) = BoxPx::enclosing(mapped.iter().copied()) {
            let (na, nbh) = (0.5 * nb.w_px, 0.5 * nb.h_px);
            let norm = |x: f64, centre: f64, half: f64| {
                if half > 0.0 {
                    ((x - centre) / half) as f32
                } else {
                    0.0
                }
            };
            let outline = mapped
                .iter()
                .map(|&(x, y)| [norm(x, nb.u_px, na), norm(y, nb.v_px, nbh)])
                .collect();
            return Ok(WarpedBox {
                bbox: nb,
                outline,
                jacobian,
            });
        }
    }
    // The inscribed ellipse: half extents √((J Σ Jᵀ)ᵢᵢ) with Σ = diag(a², b²).
    let half_w = ((col_u.0 * a).powi(2) + (col_v.0 * b).powi(2)).sqrt();
    let half_h = ((col_u.1 * a).powi(2) + (col_v.1 * b).powi(2)).sqrt();
    Ok(WarpedBox {
        bbox: BoxPx::new(c.x, c.y, 2.0 * half_w, 2.0 * half_h),
        outline: Vec::new(),
        jacobian,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Matrix3, UnitQuaternion, Vector3};

    fn pinhole() -> CameraModel {
        CameraModel::from_hfov(640, 480, 1.1).unwrap()
    }

    #[test]
    fn pure_rotation_is_the_infinite_homography() {
        let cam = pinhole();
        let k = &cam.intrinsics;
        let km = Matrix3::new(k.fx_px, 0.0, k.cx_px, 0.0, k.fy_px, k.cy_px, 0.0, 0.0, 1.0);
        let rot = UnitQuaternion::from_euler_angles(0.02, -0.04, 0.03);
        let prev_from_curr = Pose::from_parts(nalgebra::Translation3::identity(), rot);
        // x_curr ∝ K R_curr_prev K⁻¹ x_prev.
        let r_cp = rot.inverse().to_rotation_matrix().into_inner();
        let h = km * r_cp * km.try_inverse().unwrap();
        for (u, v) in [(320.0, 240.0), (50.0, 400.0), (600.0, 30.0)] {
            let got = warp_pixel(
                &Point2::new(u, v),
                &prev_from_curr,
                &cam,
                DepthPrior::Infinite,
            )
            .unwrap();
            let x = h * Vector3::new(u, v, 1.0);
            assert!((got.x - x.x / x.z).abs() < 1e-9 && (got.y - x.y / x.z).abs() < 1e-9);
            // Depth does not matter for a pure rotation.
            let d = warp_pixel(
                &Point2::new(u, v),
                &prev_from_curr,
                &cam,
                DepthPrior::Depth(0.7),
            )
            .unwrap();
            assert!((d - got).norm() < 1e-9);
        }
    }

    #[test]
    fn translation_moves_by_f_t_over_z() {
        let cam = pinhole();
        // The camera moves 2 cm along its x axis: a point 0.5 m deep moves −f·0.02/0.5 px.
        let prev_from_curr = Pose::translation(0.02, 0.0, 0.0);
        let p = Point2::new(cam.intrinsics.cx_px, cam.intrinsics.cy_px);
        let got = warp_pixel(&p, &prev_from_curr, &cam, DepthPrior::Depth(0.5)).unwrap();
        assert!((got.x - (p.x - cam.intrinsics.fx_px * 0.04)).abs() < 1e-9);
        assert!((got.y - p.y).abs() < 1e-9);
        // Identity motion leaves boxes alone.
        let b = BoxPx::new(100.0, 200.0, 40.0, 30.0);
        let w = warp_box(&b, &[], &Pose::identity(), &cam, DepthPrior::Depth(1.0)).unwrap();
        assert!((w.bbox.u_px - 100.0).abs() < 1e-9 && (w.bbox.w_px - 40.0).abs() < 1e-9);
        assert!(warp_pixel(&p, &prev_from_curr, &cam, DepthPrior::Depth(-1.0)).is_err());
        // A fronto-parallel plane 0.5 m away is the same as a depth of 0.5 m.
        let plane = DepthPrior::Plane {
            normal: Vector3::new(0.0, 0.0, 2.0),
            offset_m: 0.5,
        };
        let q = Point2::new(100.0, 300.0);
        let a = warp_pixel(&q, &prev_from_curr, &cam, plane).unwrap();
        let b = warp_pixel(&q, &prev_from_curr, &cam, DepthPrior::Depth(0.5)).unwrap();
        assert!((a - b).norm() < 1e-9);
        // A plane behind the camera is an error, not a NaN.
        let behind = DepthPrior::Plane {
            normal: Vector3::z(),
            offset_m: -1.0,
        };
        assert!(warp_pixel(&q, &prev_from_curr, &cam, behind).is_err());
    }

    #[test]
    fn roll_of_a_diagonal_segment_follows_its_outline() {
        // A thin segment along a diagonal of an 80 × 60 px box at the principal point; the
        // camera rolls by θ about its axis: image points rotate by −θ.
        let cam = pinhole();
        let (cx, cy) = (cam.intrinsics.cx_px, cam.intrinsics.cy_px);
        let theta = 0.05f64;
        let prev_from_curr = Pose::from_parts(
            nalgebra::Translation3::identity(),
            UnitQuaternion::from_axis_angle(&Vector3::z_axis(), theta),
        );
        let b = BoxPx::new(cx, cy, 80.0, 60.0);
        let (c, s) = (theta.cos(), theta.sin());
        // Top-left to bottom-right: the end (40, 30) goes to (40c + 30s, −40s + 30c); the other
        // diagonal's end (40, −30) to (40c − 30s, −40s − 30c).
        let main = [[-1.0f32, -1.0], [1.0, 1.0]];
        let anti = [[-1.0f32, 1.0], [1.0, -1.0]];
        for (outline, expect) in [
            (&main, (40.0 * c + 30.0 * s, (-40.0 * s + 30.0 * c).abs())),
            (&anti, (40.0 * c - 30.0 * s, (-40.0 * s - 30.0 * c).abs())),
        ] {
            let w = warp_box(&b, outline, &prev_from_curr, &cam, DepthPrior::Infinite).unwrap();
            assert!(
                (w.bbox.w_px / 2.0 - expect.0).abs() < 1e-6,
                "{:?} vs {expect:?}",
                w.bbox
            );
            assert!(
                (w.bbox.h_px / 2.0 - expect.1).abs() < 1e-6,
                "{:?} vs {expect:?}",
                w.bbox
            );
            assert!((w.bbox.u_px - cx).abs() < 1e-6 && (w.bbox.v_px - cy).abs() < 1e-6);
            // The warped outline still spans its new box.
            for p in &w.outline {
                assert!((p[0].abs() - 1.0).abs() < 1e-5 && (p[1].abs() - 1.0).abs() < 1e-5);
            }
        }
        // Without an outline: the inscribed ellipse, symmetric in the two diagonals — a
        // circle's box does not change under roll.
        let sq = BoxPx::new(cx, cy, 50.0, 50.0);
        let w = warp_box(&sq, &[], &prev_from_curr, &cam, DepthPrior::Infinite).unwrap();
        assert!((w.bbox.w_px - 50.0).abs() < 1e-6 && (w.bbox.h_px - 50.0).abs() < 1e-6);
        assert!(w.outline.is_empty());
    }

    #[test]
    fn horizontal_plane_in_the_camera_frame() {
        // A camera 1 m above the floor looking straight down (optical z = −world z).
        let pose = Pose::from_parts(
            nalgebra::Translation3::new(0.0, 0.0, 1.0),
            UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI),
        );
        match DepthPrior::horizontal_plane(&pose, 0.2) {
            DepthPrior::Plane { normal, offset_m } => {
                // Normal (0, 0, −1) in the camera, plane at z_cam = 0.8: −z = −0.8.
                assert!((normal - Vector3::new(0.0, 0.0, -1.0)).norm() < 1e-12);
                assert!((offset_m + 0.8).abs() < 1e-12);
            }
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn approaching_an_object_grows_its_box() {
        let cam = pinhole();
        // Moving 0.25 m forward towards a point 1 m deep: sizes grow by 1/0.75.
        let prev_from_curr = Pose::translation(0.0, 0.0, 0.25);
        let b = BoxPx::new(cam.intrinsics.cx_px, cam.intrinsics.cy_px, 60.0, 30.0);
        let w = warp_box(&b, &[], &prev_from_curr, &cam, DepthPrior::Depth(1.0)).unwrap();
        assert!((w.bbox.w_px - 80.0).abs() < 1e-6, "{}", w.bbox.w_px);
        assert!((w.bbox.h_px - 40.0).abs() < 1e-6);
    }
}
