//! The "lying on a plane" object model: boxes of a flat ellipse on the floor, computed here
//! independently (dense points of its outline through the geometry crate's pinhole), are
//! explained exactly; the facing-camera model on the same boxes is biased; noise gives
//! calibrated standard deviations.
#![allow(clippy::unwrap_used, clippy::print_stdout)] // tests, benches and examples may

mod common;

use common::camera;
use nalgebra::{Matrix3, Rotation3, Translation3, UnitQuaternion};
use proptest::prelude::*;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use seagrasp_geometry::frames::xforward_from_optical;
use seagrasp_geometry::{CameraModel, Point3, Pose, Vector3};
use seagrasp_ranging::{
    cramer_rao_bound_on_plane, predict_box_on_plane, seagrasp_estimate, BoxPx, NoiseModel,
    ObjectModel, PlaneObject, RangingError, Sample, SeagraspConfig,
};

/// A flat ellipse on the plane z = `centre.z`: full axes `length_m` along the heading `yaw_rad`
/// (from base x) and `width_m` across.
#[derive(Clone, Copy, Debug)]
struct Ellipse {
    centre: Point3,
    length_m: f64,
    width_m: f64,
    yaw_rad: f64,
}

/// The box of `e` seen from `pose`, from 20 000 points of its outline projected one by one.
fn ellipse_box(cam: &CameraModel, pose: &Pose, e: &Ellipse) -> BoxPx {
    let optical_from_frame8 = xforward_from_optical().inverse();
    let (sy, cy) = e.yaw_rad.sin_cos();
    let d1 = Vector3::new(cy, sy, 0.0);
    let d2 = Vector3::new(-sy, cy, 0.0);
    let (mut u0, mut u1, mut v0, mut v1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    let n = 20_000;
    for k in 0..n {
        let t = std::f64::consts::TAU * f64::from(k) / f64::from(n);
        let p = e.centre + d1 * (e.length_m / 2.0 * t.cos()) + d2 * (e.width_m / 2.0 * t.sin());
        let q8 = pose.inverse_transform_point(&p);
        let px = cam
            .project_undistorted(&(optical_from_frame8 * q8))
            .expect("in front");
        u0 = u0.min(px.x);
        u1 = u1.max(px.x);
        v0 = v0.min(px.y);
        v1 = v1.max(px.y);
    }
    BoxPx::from_corners(u0, v0, u1, v1)
}

/// A camera (frame-8 axes) at `position` looking along base azimuth `azimuth_rad`, tilted
/// `tilt_rad` below the horizontal.
fn looking(position: Point3, azimuth_rad: f64, tilt_rad: f64) -> Pose {
    let (sa, ca) = azimuth_rad.sin_cos();
    let (st, ct) = tilt_rad.sin_cos();
    let x = Vector3::new(ca * ct, sa * ct, -st);
    let y = Vector3::new(sa, -ca, 0.0);
    let z = x.cross(&y);
    let rot = Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[x, y, z]));
    Pose::from_parts(
        Translation3::from(position.coords),
        UnitQuaternion::from_rotation_matrix(&rot),
    )
}

/// An approach in steps of `step_m` along the optical axis towards `target`, starting `start_m`
/// away, the azimuth wobbling by a few milliradians (centring).
fn oblique_approach(
    target: &Point3,
    tilt_rad: f64,
    start_m: f64,
    step_m: f64,
    n: usize,
) -> Vec<Pose> {
    (0..n)
        .map(|k| {
            let az = 0.3 + 0.004 * (k as f64).sin();
            let r = start_m - step_m * k as f64;
            let (sa, ca) = f64::sin_cos(az);
            let (st, ct) = tilt_rad.sin_cos();
            let back = Vector3::new(ca * ct, sa * ct, -st) * r;
            looking(target - back, az, tilt_rad)
        })
        .collect()
}

fn samples(cam: &CameraModel, poses: &[Pose], e: &Ellipse) -> Vec<Sample> {
    poses
        .iter()
        .enumerate()
        .map(|(k, p)| Sample::new(k as f64, *p, ellipse_box(cam, p, e)))
        .collect()
}

fn truth_of(e: &Ellipse) -> PlaneObject {
    PlaneObject {
        center_base_m: e.centre,
        length_m: e.length_m,
        width_m: e.width_m,
        long_axis_base: Vector3::new(e.yaw_rad.cos(), e.yaw_rad.sin(), 0.0),
        up_base: Vector3::z(),
    }
}

#[test]
fn predicted_boxes_match_the_projected_outline() {
    let cam = camera(508.3, 502.0);
    let e = fish_like();
    for pose in oblique_approach(&e.centre, 0.9, 0.4, 0.05, 4) {
        let want = ellipse_box(&cam, &pose, &e);
        let got = predict_box_on_plane(&cam, &pose, &truth_of(&e)).unwrap();
        for (g, w) in [
            (got.u_px, want.u_px),
            (got.v_px, want.v_px),
            (got.w_px, want.w_px),
            (got.h_px, want.h_px),
        ] {
            assert!((g - w).abs() < 1e-4, "{got:?} vs {want:?}");
        }
    }
    // Looking away from it: refused, not garbage.
    let away = looking(e.centre + Vector3::new(0.0, 0.0, 0.3), 0.0, -0.5);
    assert!(matches!(
        predict_box_on_plane(&cam, &away, &truth_of(&e)),
        Err(RangingError::BehindCamera { .. })
    ));
}

fn on_floor() -> SeagraspConfig {
    SeagraspConfig {
        object_model: ObjectModel::on_base_floor(),
        ..SeagraspConfig::default()
    }
}

fn fish_like() -> Ellipse {
    Ellipse {
        centre: Point3::new(0.35, 0.1, 0.01),
        length_m: 0.18,
        width_m: 0.05,
        yaw_rad: 0.9,
    }
}

#[test]
fn exact_boxes_of_a_floor_ellipse_are_explained_exactly() {
    let cam = camera(508.3, 508.3);
    let e = fish_like();
    let poses = oblique_approach(&e.centre, 50f64.to_radians(), 0.36, 0.04, 5);
    let s = samples(&cam, &poses, &e);
    let last = poses[poses.len() - 1];
    let truth = last.inverse_transform_point(&e.centre).x;
    let est = seagrasp_estimate(&cam, &on_floor(), &s).unwrap();
    assert_eq!(est.object_model, ObjectModel::on_base_floor());
    assert!(est.rms_residual_px < 1e-3, "{}", est.rms_residual_px);
    assert!(
        (est.distance_m.value - truth).abs() < 1e-5,
        "{} vs {truth}",
        est.distance_m.value
    );
    assert!((est.position_base_m - e.centre).norm() < 1e-5);
    let fp = est.footprint.unwrap();
    assert!((fp.length_m.value - e.length_m).abs() < 1e-4, "{fp:?}");
    assert!((fp.width_m.value - e.width_m).abs() < 1e-4, "{fp:?}");
    // The long axis is along the heading (either sign).
    let axis = Vector3::new(e.yaw_rad.cos(), e.yaw_rad.sin(), 0.0);
    assert!(fp.long_axis_base.dot(&axis).abs() > 1.0 - 1e-6, "{fp:?}");

    // The facing-camera model on the same boxes is biased: the near end of the footprint is
    // closer than its far end, which it cannot represent.
    let facing = seagrasp_estimate(&cam, &SeagraspConfig::default(), &s).unwrap();
    let bias = facing.distance_m.value - truth;
    assert!(bias.abs() > 5e-3, "facing-camera bias {bias}");
    assert!(facing.rms_residual_px > 0.05, "{}", facing.rms_residual_px);
}

#[test]
fn a_camera_looking_straight_down_sees_a_fronto_parallel_ellipse() {
    // Straight down the footprint faces the camera: both models must agree on the distance
    // (the facing model's rectangle and the ellipse have the same box there).
    let cam = camera(508.3, 508.3);
    let e = fish_like();
    let poses: Vec<Pose> = (0..4)
        .map(|k| {
            let h = 0.40 - 0.05 * f64::from(k);
            looking(
                e.centre + Vector3::new(0.002 * f64::from(k), 0.0, h),
                0.2,
                std::f64::consts::FRAC_PI_2 - 1e-4,
            )
        })
        .collect();
    let s = samples(&cam, &poses, &e);
    let truth = poses[3].inverse_transform_point(&e.centre).x;
    let plane = seagrasp_estimate(&cam, &on_floor(), &s).unwrap();
    let facing = seagrasp_estimate(&cam, &SeagraspConfig::default(), &s).unwrap();
    assert!((plane.distance_m.value - truth).abs() < 1e-5);
    assert!(
        (facing.distance_m.value - truth).abs() < 2e-4,
        "{}",
        facing.distance_m.value - truth
    );
}

#[test]
fn noisy_boxes_give_calibrated_standard_deviations() {
    let cam = camera(508.3, 508.3);
    let e = fish_like();
    let poses = oblique_approach(&e.centre, 45f64.to_radians(), 0.40, 0.04, 6);
    let clean = samples(&cam, &poses, &e);
    let truth = poses[poses.len() - 1].inverse_transform_point(&e.centre).x;
    let sigma = 1.0;
    let cfg = SeagraspConfig {
        noise: NoiseModel::isotropic(sigma),
        scale_covariance: false,
        ..on_floor()
    };
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let (mut sq, mut z2, mut n) = (0.0, 0.0, 0);
    for _ in 0..300 {
        let mut s = clean.clone();
        common::add_noise(&mut s, sigma, &mut rng);
        let est = seagrasp_estimate(&cam, &cfg, &s).unwrap();
        let err = est.distance_m.value - truth;
        sq += err * err;
        z2 += (err / est.distance_m.std).powi(2);
        n += 1;
    }
    let rmse = (sq / f64::from(n)).sqrt();
    let z = (z2 / f64::from(n)).sqrt();
    let bound =
        cramer_rao_bound_on_plane(&cam, &poses, &truth_of(&e), &NoiseModel::isotropic(sigma))
            .unwrap()
            .distance_std_m;
    // An efficient estimator: the Monte Carlo RMSE at the bound (300 trials: ±8 %; measured
    // 0.99 of it, normalised error RMS 1.00).
    assert!(
        (0.9..1.15).contains(&(rmse / bound)),
        "rmse {rmse} vs Cramér–Rao bound {bound}"
    );
    assert!((0.75..1.35).contains(&z), "normalised error RMS {z}");
}

#[test]
fn a_zero_plane_normal_is_refused() {
    let cfg = SeagraspConfig {
        object_model: ObjectModel::OnPlane {
            up_base: [0.0, 0.0, 0.0],
        },
        ..SeagraspConfig::default()
    };
    let cam = camera(508.3, 508.3);
    let e = fish_like();
    let poses = oblique_approach(&e.centre, 0.8, 0.36, 0.04, 3);
    let s = samples(&cam, &poses, &e);
    match seagrasp_estimate(&cam, &cfg, &s) {
        Err(RangingError::InvalidConfig { name, .. }) => assert_eq!(name, "object_model.up_base"),
        other => panic!("{other:?}"),
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    /// Exact boxes of any flat ellipse seen obliquely give its exact distance and size.
    #[test]
    fn exact_boxes_give_the_exact_distance(
        length in 0.08f64..0.3,
        ratio in 0.15f64..0.7,
        yaw in -3.2f64..3.2,
        tilt in 0.5f64..1.2,
        start in 0.3f64..0.5,
        n in 3usize..7,
    ) {
        let cam = camera(508.3, 508.3);
        let e = Ellipse { centre: Point3::new(0.4, -0.1, 0.02), length_m: length, width_m: ratio * length, yaw_rad: yaw };
        let poses = oblique_approach(&e.centre, tilt, start, 0.03, n);
        let s = samples(&cam, &poses, &e);
        let truth = poses[n - 1].inverse_transform_point(&e.centre).x;
        let est = seagrasp_estimate(&cam, &on_floor(), &s).unwrap();
        prop_assert!((est.distance_m.value - truth).abs() < 1e-4, "{} vs {}", est.distance_m.value, truth);
        // Seen nearly straight down, a thin ellipse's axes and heading trade off (the box of a
        // turned ellipse is that of a wider one); what the boxes do fix is the footprint's
        // extent along the image's column and row directions on the floor.
        let rt = poses[n - 1].rotation.to_rotation_matrix();
        let e_u = {
            let y = rt * Vector3::y();
            Vector3::new(y.x, y.y, 0.0).normalize()
        };
        let e_v = Vector3::z().cross(&e_u);
        for (dir, got) in [(e_u, est.width_m.value), (e_v, est.height_m.value)] {
            let (c, sn) = (dir.dot(&Vector3::new(yaw.cos(), yaw.sin(), 0.0)), dir.dot(&Vector3::new(-yaw.sin(), yaw.cos(), 0.0)));
            let want = 2.0 * ((length / 2.0 * c).powi(2) + (ratio * length / 2.0 * sn).powi(2)).sqrt();
            prop_assert!((got - want).abs() < 1e-3 * length, "{} vs {}", got, want);
        }
    }
}

#[test]
fn the_object_model_reads_and_writes_as_tagged_json() {
    let m = ObjectModel::on_base_floor();
    let text = serde_json::to_string(&m).unwrap();
    assert_eq!(text, r#"{"kind":"on_plane","up_base":[0.0,0.0,1.0]}"#);
    assert_eq!(serde_json::from_str::<ObjectModel>(&text).unwrap(), m);
    assert_eq!(
        serde_json::from_str::<ObjectModel>(r#"{"kind":"facing_camera"}"#).unwrap(),
        ObjectModel::FacingCamera
    );
    assert!(serde_json::from_str::<ObjectModel>(r#"{"kind":"sphere"}"#).is_err());
}
