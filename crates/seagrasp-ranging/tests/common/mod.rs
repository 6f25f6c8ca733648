//! Test helpers: an independent projection path (corners of a face-on rectangle through
//! `CameraModel::project_undistorted` in the optical frame) and trajectories.
#![allow(dead_code)]

use nalgebra::{Rotation3, Translation3, Unit, UnitQuaternion};
use rand::Rng;
use rand_distr::{Distribution, StandardNormal};
use seagrasp_geometry::frames::xforward_from_optical;
use seagrasp_geometry::{CameraModel, Point3, Pose, Vector3};
use seagrasp_ranging::{BoxPx, Sample};

/// A 640×480 pinhole camera with the given focal lengths and the principal point at the centre.
pub fn camera(fx: f64, fy: f64) -> CameraModel {
    let mut cam = CameraModel::from_hfov(640, 480, 1.0).expect("valid camera");
    cam.intrinsics.fx_px = fx;
    cam.intrinsics.fy_px = fy;
    cam
}

/// The box of a W×H rectangle centred at `center_base`, facing the camera (its sides along the
/// camera's y and z axes), by projecting its four corners with the geometry crate's pinhole in
/// the optical frame and taking their extent.
pub fn billboard_box(
    cam: &CameraModel,
    base_from_camera: &Pose,
    center_base: &Point3,
    width_m: f64,
    height_m: f64,
) -> BoxPx {
    let q = base_from_camera.inverse_transform_point(center_base);
    let optical_from_frame8 = xforward_from_optical().inverse();
    let mut u_min = f64::INFINITY;
    let mut u_max = f64::NEG_INFINITY;
    let mut v_min = f64::INFINITY;
    let mut v_max = f64::NEG_INFINITY;
    for (sy, sz) in [(-1.0, -1.0), (-1.0, 1.0), (1.0, -1.0), (1.0, 1.0)] {
        let corner8 = Point3::new(q.x, q.y + sy * width_m / 2.0, q.z + sz * height_m / 2.0);
        let optical = optical_from_frame8 * corner8;
        let px = cam
            .project_undistorted(&optical)
            .expect("object in front of the camera");
        u_min = u_min.min(px.x);
        u_max = u_max.max(px.x);
        v_min = v_min.min(px.y);
        v_max = v_max.max(px.y);
    }
    BoxPx::from_corners(u_min, v_min, u_max, v_max)
}

/// Samples of a face-on object seen from `poses`, times 0, 1, 2, … s.
pub fn samples_for(
    cam: &CameraModel,
    poses: &[Pose],
    center_base: &Point3,
    width_m: f64,
    height_m: f64,
) -> Vec<Sample> {
    poses
        .iter()
        .enumerate()
        .map(|(k, pose)| {
            Sample::new(
                k as f64,
                *pose,
                billboard_box(cam, pose, center_base, width_m, height_m),
            )
        })
        .collect()
}

/// Depth of `p` along the optical axis of `pose`.
pub fn depth(pose: &Pose, p: &Point3) -> f64 {
    pose.inverse_transform_point(p).x
}

/// A pose from a translation and roll/pitch/yaw.
pub fn pose(t: [f64; 3], rpy: [f64; 3]) -> Pose {
    Pose::from_parts(
        Translation3::new(t[0], t[1], t[2]),
        UnitQuaternion::from_euler_angles(rpy[0], rpy[1], rpy[2]),
    )
}

/// A realistic approach, like paper 1's Distance mode: the object starts `start_depth_m` ahead
/// and off-centre by `offset_m` (camera y, z); the camera steps `step_m` along its current
/// optical axis `steps` times, and after each step turns half of the way towards the object
/// (the centring controller), so the object drifts to the image centre.
pub fn approach_poses(
    object_base: &Point3,
    start_depth_m: f64,
    offset_m: [f64; 2],
    step_m: f64,
    steps: usize,
) -> Vec<Pose> {
    // The first camera looks along base +x from a point chosen so that the object sits at
    // (start_depth, offset) in its frame; a slight downward tilt and yaw make it general.
    let r0 = UnitQuaternion::from_euler_angles(0.05, 0.35, -0.4);
    let q0 = Vector3::new(start_depth_m, offset_m[0], offset_m[1]);
    let p0 = object_base.coords - r0 * q0;
    let mut poses = vec![Pose::from_parts(Translation3::from(p0), r0)];
    for _ in 0..steps {
        let prev = poses[poses.len() - 1];
        let axis = prev.rotation * Vector3::x();
        let p = prev.translation.vector + axis * step_m;
        let to_object = (object_base.coords - p).normalize();
        let cross = axis.cross(&to_object);
        let angle = cross.norm().atan2(axis.dot(&to_object));
        let rot = if cross.norm() > 1e-15 {
            UnitQuaternion::from_axis_angle(&Unit::new_normalize(cross), 0.5 * angle)
        } else {
            UnitQuaternion::identity()
        };
        poses.push(Pose::from_parts(Translation3::from(p), rot * prev.rotation));
    }
    poses
}

/// Adds independent N(0, σ²) noise to every box component.
pub fn add_noise<R: Rng>(samples: &mut [Sample], sigma_px: f64, rng: &mut R) {
    for s in samples {
        let mut n = || -> f64 {
            let z: f64 = StandardNormal.sample(&mut *rng);
            sigma_px * z
        };
        s.box_px.u_px += n();
        s.box_px.v_px += n();
        s.box_px.w_px += n();
        s.box_px.h_px += n();
    }
}

/// Inflates a box's width and height by `factor` about its centre (the marker merging into the
/// detection in paper 1, §VI–VII).
pub fn inflate(s: &mut Sample, factor: f64) {
    s.box_px.w_px *= factor;
    s.box_px.h_px *= factor;
}

/// A random rotation matrix near the identity-free general case (any orientation).
pub fn rotation_from(v: [f64; 3]) -> UnitQuaternion<f64> {
    UnitQuaternion::from_rotation_matrix(&Rotation3::new(Vector3::new(v[0], v[1], v[2])))
}

/// Relative error |a − b| / |b|.
pub fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}
