//! End-to-end tests of the camera renderer against the camera model and the water model, and of
//! its visibility query against hand-computed silhouettes.
#![allow(clippy::unwrap_used, clippy::print_stdout)] // tests, benches and examples may

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use seagrasp_geometry::{frames, BrownConrady, Pose};
use seagrasp_sim::render::{srgb_to_linear, Renderer, Visible};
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

// The visibility query against hand-computed silhouettes: a sphere's image is the disc of its
// tangent cone, cut at the image border, hidden behind a nearer box.

fn object(name: &str, mesh: TriMesh, at: Vector3<f64>) -> SceneObject {
    SceneObject {
        name: name.into(),
        class: ObjectClass::Other,
        mesh: Arc::new(mesh),
        material: Material::matte([0.8; 3]),
        pose: Isometry3::translation(at.x, at.y, at.z),
        markers: Vec::new(),
        length_m: None,
    }
}

/// An empty pool seen by an undistorted camera.
fn pinhole_scene() -> Scene {
    let mut s = Scene::empty("visibility");
    s.camera.model.distortion = BrownConrady::default();
    s
}

/// Inclusive pixel-index range `[ceil(c − r), floor(c + r)]` clipped to `[0, n − 1]`: the
/// pixel centres (integer coordinates) inside a disc of radius `r` about `c`, along one axis.
fn covered(c: f64, r: f64, n: u32) -> (u32, u32) {
    let lo = (c - r).ceil().max(0.0) as u32;
    let hi = (c + r).floor().min(f64::from(n) - 1.0) as u32;
    (lo, hi)
}

/// The sphere's image radius (pixels) at distance `d` on the optical axis: the tangent cone's
/// half-angle `asin(r / d)`, `f · tan` of it.
fn disc_radius(f: f64, r: f64, d: f64) -> f64 {
    f * r / (d * d - r * r).sqrt()
}

#[test]
fn a_sphere_on_the_axis_covers_its_tangent_disc() {
    let (r, d) = (0.05, 0.6);
    let mut scene = pinhole_scene();
    let centre = Vector3::new(1.0, 0.2, 0.4);
    scene
        .objects
        .push(object("ball", TriMesh::uv_sphere(r, 128, 64), centre));
    let k = scene.camera.model.intrinsics;
    let pose = looking_along_x(centre - Vector3::new(d, 0.0, 0.0));
    let mut ren = Renderer::new(scene.camera).unwrap();
    ren.render_linear(&scene, &pose);
    let map = ren.visibility();
    let e = map.object_extents()[0].unwrap();
    let rad = disc_radius(k.fx_px, r, d);
    let (u0, u1) = covered(k.cx_px, rad, k.width_px);
    let (v0, v1) = covered(k.cy_px, rad * k.fy_px / k.fx_px, k.height_px);
    println!("extent {e:?}, expected u {u0}..={u1}, v {v0}..={v1}");
    for (got, want) in [(e.min_u, u0), (e.max_u, u1), (e.min_v, v0), (e.max_v, v1)] {
        assert!(got.abs_diff(want) <= 1, "{got} vs {want}");
    }
    // Its pixel count is the disc's area (the tessellation's polygon is ≥ 99.9 % of it).
    let area = std::f64::consts::PI * rad * rad * k.fy_px / k.fx_px;
    assert!(
        (e.pixels as f64 / area - 1.0).abs() < 0.02,
        "{} vs {area}",
        e.pixels
    );
    // The pixel at the image centre is the ball's, a corner the floor or a wall.
    assert_eq!(map.get(k.cx_px as u32, k.cy_px as u32), Visible::Object(0));
    assert_ne!(map.get(0, 0), Visible::Object(0));
    assert_eq!(map.get(k.width_px, 0), Visible::Nothing);
}

#[test]
fn a_sphere_past_the_left_border_is_cut_there() {
    let (r, d) = (0.05, 0.6);
    let mut scene = pinhole_scene();
    let k = scene.camera.model.intrinsics;
    // Centre 10 px right of the left border: world +y is image −u.
    let du_px = 10.0 - k.cx_px;
    let eye = Vector3::new(0.4, 0.2, 0.4);
    // A sphere off the axis: its image is not a disc, so keep the offset along u only and
    // expect the cut edge exactly and the inner edge from the tangent lines in the u–z plane.
    let theta = (du_px / k.fx_px).atan();
    let centre = eye + Vector3::new(d * theta.cos(), -d * theta.sin(), 0.0);
    scene
        .objects
        .push(object("ball", TriMesh::uv_sphere(r, 128, 64), centre));
    let pose = looking_along_x(eye);
    let mut ren = Renderer::new(scene.camera).unwrap();
    ren.render_linear(&scene, &pose);
    let e = ren.visibility().object_extents()[0].unwrap();
    let half = (r / d).asin();
    let right = k.cx_px + k.fx_px * (theta + half).tan();
    println!("extent {e:?}, right edge {right:.2}");
    assert_eq!(e.min_u, 0, "cut at the left border");
    assert!(e.max_u.abs_diff(right.floor() as u32) <= 1);
    // Vertically the tangent cone (axis (sin θ, 0, cos θ), half-angle α) meets the image
    // plane in an ellipse centred on row cy: (x sin θ + cos θ)² = cos²α (x² + y² + 1), whose
    // largest |y| is at x* = sin θ cos θ / (cos²α − sin²θ).
    let (s, c, ca2) = (theta.sin(), theta.cos(), half.cos().powi(2));
    let x = s * c / (ca2 - s * s);
    let y = ((x * s + c).powi(2) / ca2 - x * x - 1.0).sqrt();
    let (v0, v1) = covered(k.cy_px, k.fy_px * y, k.height_px);
    println!("expected v {v0}..={v1}");
    assert!(e.min_v.abs_diff(v0) <= 1, "{} vs {v0}", e.min_v);
    assert!(e.max_v.abs_diff(v1) <= 1, "{} vs {v1}", e.max_v);
}

#[test]
fn a_sphere_behind_a_box_shows_no_pixel_and_the_box_does() {
    let d = 0.6;
    let mut scene = pinhole_scene();
    let centre = Vector3::new(1.0, 0.2, 0.4);
    scene
        .objects
        .push(object("ball", TriMesh::uv_sphere(0.05, 64, 32), centre));
    scene.objects.push(object(
        "crate",
        TriMesh::cuboid(Vector3::new(0.05, 0.3, 0.3)),
        centre - Vector3::new(0.25, 0.0, 0.0),
    ));
    let pose = looking_along_x(centre - Vector3::new(d, 0.0, 0.0));
    let mut ren = Renderer::new(scene.camera).unwrap();
    ren.render_linear(&scene, &pose);
    let ext = ren.visibility().object_extents();
    assert_eq!(ext[0], None, "hidden ball");
    assert!(ext[1].is_some_and(|e| e.pixels > 1000));
}

#[test]
fn markers_are_not_their_objects_pixels() {
    let scene = Scene::builtin("pool-fish").unwrap();
    let o = &scene.objects[0];
    let m = o.marker_centres()[0];
    // Straight above the marker, 0.4 m up, looking down.
    let eye = Vector3::new(m.x, m.y, m.z + 0.4);
    let down = nalgebra::Rotation3::from_matrix_unchecked(nalgebra::Matrix3::new(
        0.0, -1.0, 0.0, //
        -1.0, 0.0, 0.0, //
        0.0, 0.0, -1.0,
    ));
    let pose = Isometry3::from_parts(
        Translation3::from(eye),
        UnitQuaternion::from_rotation_matrix(&down),
    );
    let mut ren = Renderer::new(scene.camera).unwrap();
    ren.render(&scene, &pose, 1);
    let map = ren.visibility();
    let k = scene.camera.model.intrinsics;
    assert_eq!(map.get(k.cx_px as u32, k.cy_px as u32), Visible::Marker);
    let markers = map.data.iter().filter(|&&s| s == Visible::Marker).count();
    assert!(markers > 100, "{markers} marker pixels");
    assert!(map.object_extents()[0].is_some());
}
