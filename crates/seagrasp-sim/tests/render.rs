//! End-to-end tests of the camera renderer against the camera model and the water model.
#![allow(clippy::unwrap_used, clippy::print_stdout)] // tests, benches and examples may

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use seagrasp_geometry::{frames, Pose};
use seagrasp_sim::render::{srgb_to_linear, Renderer};
use seagrasp_sim::scene::{Material, ObjectClass, SceneObject};
use seagrasp_sim::{Scene, TriMesh, WaterOptics};
use std::sync::Arc;

/// A camera at `eye` looking along world +x with image u along −y, v along −z (like DH frame 8
/// of SeaArm-2 at q = 0).
fn looking_along_x(eye: Vector3<f64>) -> Pose {
    let r = nalgebra::Rotation3::from_matrix_unchecked(nalgebra::Matrix3::new(
        1.0, 0.0, 0.0, //
        0.0, -1.0, 0.0, //
        0.0, 0.0, -1.0,
    ));
    Isometry3::from_parts(
        Translation3::from(eye),
        UnitQuaternion::from_rotation_matrix(&r),
    ) * frames::xforward_from_optical_pose()
}

/// Intensity-weighted centroid of pixels brighter than `threshold` (8-bit, green channel).
fn bright_centroid(img: &image::RgbImage, threshold: u8) -> Option<(f64, f64, usize)> {
    let (mut su, mut sv, mut sw, mut n) = (0.0, 0.0, 0.0, 0);
    for (u, v, p) in img.enumerate_pixels() {
        if p[1] > threshold {
            let w = srgb_to_linear(p[1]);
            su += w * f64::from(u);
            sv += w * f64::from(v);
            sw += w;
            n += 1;
        }
    }
    (n > 0).then(|| (su / sw, sv / sw, n))
}

#[test]
fn sphere_projects_where_the_renderer_draws_it() {
    let mut scene = Scene::builtin("test-sphere").unwrap();
    let camera = scene.camera;
    let eye = Vector3::new(0.0, 0.0, 0.12);
    let pose = looking_along_x(eye);
    let mut renderer = Renderer::new(camera).unwrap();
    // On axis, off axis (where the default barrel distortion moves it by pixels), and near a
    // corner.
    for centre in [
        Point3::new(0.7, 0.0, 0.12),
        Point3::new(0.7, 0.22, 0.12),
        Point3::new(0.8, -0.28, 0.30),
        Point3::new(0.6, 0.1, 0.03),
    ] {
        scene.objects[0].pose = Isometry3::translation(centre.x, centre.y, centre.z);
        let img = renderer.render(&scene, &pose, 1);
        let (u, v, n) = bright_centroid(&img, 40).expect("sphere visible");
        assert!(n > 50, "sphere covers {n} pixels");
        let p_opt = pose.inverse() * centre;
        let expected = camera.model.project(&p_opt).unwrap();
        let pinhole = camera.model.project_undistorted(&p_opt).unwrap();
        let err = ((u - expected.x).powi(2) + (v - expected.y).powi(2)).sqrt();
        let shift = ((expected.x - pinhole.x).powi(2) + (expected.y - pinhole.y).powi(2)).sqrt();
        eprintln!("centre {centre:?}: error {err:.3} px, distortion moves it {shift:.2} px");
        assert!(
            err < 0.35,
            "centre {centre:?}: drawn at ({u:.2}, {v:.2}), projected to ({:.2}, {:.2}), error {err:.3} px (pinhole would say ({:.2}, {:.2}))",
            expected.x, expected.y, pinhole.x, pinhole.y
        );
    }
}

fn patch_scene(distance_m: f64, turbidity: f64) -> Scene {
    let mut s = Scene::empty("patches");
    s.water = WaterOptics::with_turbidity(turbidity);
    s.ambient = [0.0; 3];
    s.camera.read_noise = 0.0;
    s.camera.shot_noise = 0.0;
    // A white and a black patch facing the camera (normal −x), side by side.
    for (name, albedo, y) in [("white", 0.9, 0.06), ("black", 0.05, -0.06)] {
        let mut quad = TriMesh::quad(0.1, 0.1);
        quad.transform(&Isometry3::new(
            Vector3::zeros(),
            Vector3::y() * -std::f64::consts::FRAC_PI_2,
        ));
        s.objects.push(SceneObject {
            name: name.into(),
            class: ObjectClass::Other,
            mesh: Arc::new(quad),
            material: Material::matte([albedo; 3]),
            pose: Isometry3::translation(distance_m, y, 0.7),
            markers: vec![],
            length_m: None,
        });
    }
    s
}

/// Linear green value at the centre of the patch at world (d, y, 0.7).
fn patch_values(d: f64, turbidity: f64) -> (f64, f64) {
    let s = patch_scene(d, turbidity);
    let pose = looking_along_x(Vector3::new(0.0, 0.0, 0.7));
    let mut r = Renderer::new(s.camera).unwrap();
    let cam = s.camera.model;
    let img = r.render_linear(&s, &pose).clone();
    let sample = |y: f64| {
        let p = cam
            .project(&(pose.inverse() * Point3::new(d, y, 0.7)))
            .unwrap();
        f64::from(img.get(p.x.round() as u32, p.y.round() as u32)[1])
    };
    (sample(0.06), sample(-0.06))
}

#[test]
fn contrast_falls_with_distance_and_turbidity() {
    let michelson = |(w, b): (f64, f64)| (w - b) / (w + b);
    for t in [0.0, 0.5, 1.5] {
        let c: Vec<f64> = [0.4, 0.8, 1.6, 3.0]
            .iter()
            .map(|&d| michelson(patch_values(d, t)))
            .collect();
        for k in 1..c.len() {
            assert!(
                c[k] < c[k - 1],
                "turbidity {t}: contrast {c:?} does not fall with distance"
            );
        }
    }
    for d in [0.5, 1.5] {
        let c: Vec<f64> = [0.0, 0.5, 1.5]
            .iter()
            .map(|&t| michelson(patch_values(d, t)))
            .collect();
        for k in 1..c.len() {
            assert!(
                c[k] < c[k - 1],
                "distance {d}: contrast {c:?} does not fall with turbidity"
            );
        }
    }
}

#[test]
fn signal_difference_decays_as_the_model_says() {
    // White − black removes backscatter: what is left is the lamp-lit direct signal,
    // ∝ beam · cos / d_l² · exp(−β^D (d_l + d)). On axis with the lamp 4 cm above the lens,
    // d_l ≈ √(d² + 0.04²) and the beam/cosine factors are ≈ d/d_l each.
    let t = 0.5;
    let beta = WaterOptics::with_turbidity(t).beta_d_per_m[1];
    let expect = |d: f64| {
        let y: f64 = 0.06;
        let range = (d * d + y * y).sqrt();
        let dl = (d * d + y * y + 0.04f64.powi(2)).sqrt();
        let cos = d / dl;
        cos.powi(2) * cos / (dl * dl) * (-beta * (dl + range)).exp()
    };
    let (w1, b1) = patch_values(0.5, t);
    let (w2, b2) = patch_values(1.5, t);
    let measured = (w2 - b2) / (w1 - b1);
    let predicted = expect(1.5) / expect(0.5);
    assert!(
        (measured / predicted - 1.0).abs() < 0.03,
        "measured ratio {measured:.5}, model {predicted:.5}"
    );
}

#[test]
fn same_seed_same_frame_other_seed_other_noise() {
    let s = Scene::builtin("pool-fish").unwrap();
    let pose = looking_along_x(Vector3::new(0.2, 0.0, 0.25));
    let mut r = Renderer::new(s.camera).unwrap();
    let a = r.render(&s, &pose, 5);
    let b = r.render(&s, &pose, 5);
    let c = r.render(&s, &pose, 6);
    assert_eq!(a, b);
    assert_ne!(a, c);
}

#[test]
fn blur_keeps_mean_brightness_and_softens_edges() {
    let mut s = patch_scene(0.6, 0.2);
    let pose = looking_along_x(Vector3::new(0.0, 0.0, 0.7));
    let sharp = Renderer::new(s.camera)
        .unwrap()
        .render_linear(&s, &pose)
        .clone();
    s.camera.blur_sigma_px = 2.0;
    let blurred = Renderer::new(s.camera)
        .unwrap()
        .render_linear(&s, &pose)
        .clone();
    let mean = |img: &seagrasp_sim::render::LinearImage| {
        img.data.iter().map(|p| f64::from(p[1])).sum::<f64>() / img.data.len() as f64
    };
    // A normalised kernel with clamped borders preserves the mean to well under 1 %.
    assert!((mean(&sharp) / mean(&blurred) - 1.0).abs() < 0.01);
    // Gradient energy Σ(Δ)² along rows drops (sharp edges spread out; total variation would
    // not, smooth ramps keep theirs).
    let energy = |img: &seagrasp_sim::render::LinearImage| {
        let w = img.width as usize;
        img.data
            .chunks(w)
            .flat_map(|row| row.windows(2).map(|p| f64::from(p[1][1] - p[0][1]).powi(2)))
            .sum::<f64>()
    };
    assert!(
        energy(&blurred) < 0.5 * energy(&sharp),
        "{} vs {}",
        energy(&blurred),
        energy(&sharp)
    );
}

#[test]
fn parallel_rendering_is_bit_identical_to_sequential() {
    let s = Scene::builtin("pool-both").unwrap();
    let pose =
        looking_along_x(Vector3::new(0.25, 0.0, 0.2)) * Isometry3::rotation(Vector3::x() * 0.5);
    let mut seq = Renderer::new(s.camera).unwrap();
    let mut par = Renderer::new(s.camera).unwrap();
    par.set_parallel(true);
    assert_eq!(seq.render(&s, &pose, 9), par.render(&s, &pose, 9));
}
