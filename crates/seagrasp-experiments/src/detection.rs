//! Shared test scaffolding: random but seeded camera views of a fish or a fish skeleton in the
//! simulated pool, and their ground-truth boxes from the simulator's meshes and poses (used
//! only to score the detector, never by it).

use nalgebra::{Isometry3, Matrix3, Point3, Rotation3, Translation3, UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use seagrasp_geometry::{CameraModel, Pose};
use seagrasp_sim::{Renderer, Scene, TriMesh, WaterOptics};
use seagrasp_vision::{BoxPx, Class};

/// `world_from_optical` of a camera at `eye` looking at `target`, image rows pointing
/// downwards in the world (no roll).
pub fn look_at(eye: Vector3<f64>, target: Vector3<f64>) -> Pose {
    let f = (target - eye).normalize();
    let x = f.cross(&Vector3::z()).normalize();
    let y = f.cross(&x);
    let r = Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[x, y, f]));
    Isometry3::from_parts(
        Translation3::from(eye),
        UnitQuaternion::from_rotation_matrix(&r),
    )
}

/// Ground-truth boxes of one object: its mesh, its marker sphere, and both together.
#[derive(Debug, Clone, Copy)]
pub struct GroundTruth {
    /// The projected mesh's box (unclipped).
    pub object: BoxPx,
    /// The projected marker sphere's box, if it has a marker in front of the camera.
    pub marker: Option<BoxPx>,
    /// Union of the two.
    pub object_and_marker: BoxPx,
}

/// Projects every vertex through `world_from_optical.inverse()` and the camera model.
fn project_points(
    cam: &CameraModel,
    world_from_optical: &Pose,
    pts: impl Iterator<Item = Point3<f64>>,
) -> Option<BoxPx> {
    let inv = world_from_optical.inverse();
    let mut out = Vec::new();
    for p in pts {
        let q = cam.project(&(inv * p)).ok()?;
        out.push((q.x, q.y));
    }
    BoxPx::enclosing(out)
}

/// Ground truth of object `index` of `scene` seen from `world_from_optical`.
pub fn ground_truth(scene: &Scene, world_from_optical: &Pose, index: usize) -> Option<GroundTruth> {
    let cam = scene.camera.model;
    let o = scene.objects.get(index)?;
    let object = project_points(
        &cam,
        world_from_optical,
        o.mesh.positions.iter().map(|p| o.pose * p),
    )?;
    // The renderer draws markers as this UV sphere scaled to the marker's radius.
    let unit = TriMesh::uv_sphere(1.0, 16, 8);
    let marker = o.markers.first().and_then(|m| {
        let c = o.pose * Point3::from(m.offset_m);
        project_points(
            &cam,
            world_from_optical,
            unit.positions.iter().map(|p| c + p.coords * m.radius_m),
        )
    });
    let object_and_marker = marker.map_or(object, |m| object.union_box(&m));
    Some(GroundTruth {
        object,
        marker,
        object_and_marker,
    })
}

/// One seeded test view.
#[derive(Debug, Clone)]
pub struct View {
    /// The pool with the object (and the view's water).
    pub scene: Scene,
    /// The camera's optical frame in the world.
    pub world_from_optical: Pose,
    /// The object's class (`None`: the empty pool).
    pub class: Option<Class>,
    /// Water turbidity of the view (the scene's water model parameter).
    pub turbidity: f64,
    /// Camera-to-object distance, metres.
    pub distance_m: f64,
    /// Elevation of the line of sight above the floor plane, degrees.
    pub elevation_deg: f64,
    /// Seed of the sensor noise.
    pub noise_seed: u64,
}

impl View {
    /// Renders the view (8-bit sRGB with sensor noise).
    pub fn render(&self) -> image::RgbImage {
        // The default camera config is valid, so this cannot fail.
        let mut r = Renderer::new(self.scene.camera).expect("valid camera");
        r.render(&self.scene, &self.world_from_optical, self.noise_seed)
    }

    /// Ground truth of the object (None for the empty pool).
    pub fn ground_truth(&self) -> Option<GroundTruth> {
        self.class?;
        ground_truth(&self.scene, &self.world_from_optical, 0)
    }
}

/// A random view of `class` (or of the empty pool): object anywhere on the floor in front of
/// the arm with any heading, the camera 0.3–1.0 m from it at 35–80° elevation and any azimuth,
/// aimed near it, turbidity 0–1. Views where the object would not lie entirely inside the
/// image (8 px margin) are redrawn.
pub fn random_view(rng: &mut ChaCha8Rng, class: Option<Class>) -> View {
    loop {
        let mut scene = Scene::empty("test");
        let turbidity: f64 = rng.random_range(0.0..1.0);
        scene.water = WaterOptics::with_turbidity(turbidity);
        let yaw: f64 = rng.random_range(-std::f64::consts::PI..std::f64::consts::PI);
        let (ox, oy) = (rng.random_range(0.4..1.2), rng.random_range(-0.6..0.6));
        match class {
            Some(Class::Fish) => {
                let len = rng.random_range(0.22..0.28);
                scene
                    .add_fish("fish", len, ox, oy, yaw, true)
                    .expect("valid fish");
            }
            Some(Class::FishSkeleton) => {
                let len = rng.random_range(0.25..0.31);
                scene
                    .add_skeleton("skeleton", len, ox, oy, yaw, true)
                    .expect("valid skeleton");
            }
            None => {}
        }
        let distance_m: f64 = rng.random_range(0.3..1.0);
        let elevation_deg: f64 = rng.random_range(35.0..80.0);
        let el = elevation_deg.to_radians();
        let az: f64 = rng.random_range(-std::f64::consts::PI..std::f64::consts::PI);
        let target = Vector3::new(ox, oy, 0.01);
        let eye = target
            + Vector3::new(
                -distance_m * el.cos() * az.cos(),
                -distance_m * el.cos() * az.sin(),
                distance_m * el.sin(),
            );
        let aim = target
            + Vector3::new(
                rng.random_range(-0.05..0.05),
                rng.random_range(-0.05..0.05),
                0.0,
            ) * distance_m;
        let view = View {
            world_from_optical: look_at(eye, aim),
            scene,
            class,
            turbidity,
            distance_m,
            elevation_deg,
            noise_seed: rng.random(),
        };
        if class.is_none() {
            return view;
        }
        if let Some(gt) = view.ground_truth() {
            let [l, t, r, b] = gt.object_and_marker.corners();
            if l > 8.0 && t > 8.0 && r < 631.0 && b < 471.0 {
                return view;
            }
        }
    }
}

/// `n` views from `seed`, alternating fish and skeleton.
pub fn object_views(seed: u64, n: usize) -> Vec<View> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..n)
        .map(|i| {
            let class = if i % 2 == 0 {
                Class::Fish
            } else {
                Class::FishSkeleton
            };
            random_view(&mut rng, Some(class))
        })
        .collect()
}

/// `n` views of the empty pool from `seed`.
pub fn empty_views(seed: u64, n: usize) -> Vec<View> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..n).map(|_| random_view(&mut rng, None)).collect()
}

/// `world_from_optical` of SeaArm-2's camera at joint positions `q` in `scene`.
pub fn arm_camera_pose(scene: &Scene, q: &[f64]) -> Option<Pose> {
    let model = seagrasp_arm::ArmModel::seaarm2();
    let mut data = seagrasp_arm::ArmData::new(&model);
    seagrasp_arm::forward_kinematics(&model, &mut data, q, 0.0).ok()?;
    let camera = model.frame_index("camera").ok()?;
    Some(scene.arm_base * data.frames()[camera] * scene.camera.mount.frame8_from_optical())
}

/// A SeaArm-2 joint configuration (on a 0.1 rad grid) from which object `index` of `scene`
/// lies entirely in the image (16 px margin) 0.25–0.8 m from the camera, the one with the
/// object's box centre nearest the image centre; with its camera pose. Found by search so the
/// tests do not depend on where the built-in scenes put their objects.
pub fn arm_view_of(scene: &Scene, index: usize) -> Option<(Vec<f64>, Pose)> {
    arm_view_within(scene, index, 0.25, 0.8)
}

/// As [`arm_view_of`] with the camera-to-object depth in `[min_m, max_m]`.
pub fn arm_view_within(
    scene: &Scene,
    index: usize,
    min_m: f64,
    max_m: f64,
) -> Option<(Vec<f64>, Pose)> {
    let o = scene.objects.get(index)?;
    let cam = scene.camera.model;
    let (w, h) = (
        f64::from(cam.intrinsics.width_px),
        f64::from(cam.intrinsics.height_px),
    );
    let aabb = o.mesh.aabb();
    let corners: Vec<Point3<f64>> = (0..8)
        .map(|i| {
            o.pose
                * Point3::new(
                    if i & 1 == 0 { aabb.min.x } else { aabb.max.x },
                    if i & 2 == 0 { aabb.min.y } else { aabb.max.y },
                    if i & 4 == 0 { aabb.min.z } else { aabb.max.z },
                )
        })
        .collect();
    let centre = o.pose * Point3::new(0.0, 0.0, 0.01);
    let mut best: Option<(f64, Vec<f64>, Pose)> = None;
    for i1 in -15..=15 {
        for i2 in 0..=16 {
            for i3 in -25..=0 {
                let q = vec![
                    0.1 * f64::from(i1),
                    0.1 * f64::from(i2),
                    0.1 * f64::from(i3),
                    0.0,
                ];
                let Some(pose) = arm_camera_pose(scene, &q) else {
                    continue;
                };
                let depth = (pose.inverse() * centre).z;
                if !(min_m..=max_m).contains(&depth) {
                    continue;
                }
                let Some(b) = project_points(&cam, &pose, corners.iter().copied()) else {
                    continue;
                };
                let [l, t, r, bo] = b.corners();
                if l < 16.0 || t < 16.0 || r > w - 16.0 || bo > h - 16.0 {
                    continue;
                }
                let off = (b.u_px - w / 2.0).hypot(b.v_px - h / 2.0);
                if best.as_ref().is_none_or(|(d, _, _)| off < *d) {
                    best = Some((off, q, pose));
                }
            }
        }
    }
    best.map(|(_, q, p)| (q, p))
}
