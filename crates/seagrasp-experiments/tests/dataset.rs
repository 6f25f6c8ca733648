//! The YOLO data-set exporter: label boxes against the projected mesh of hand-placed objects
//! (whole, cut at the border, hidden), the files it writes parsed back, determinism, the split
//! and bad input.
#![allow(clippy::unwrap_used, clippy::print_stdout)] // tests, benches and examples may

use nalgebra::{Isometry3, Matrix3, Rotation3, Translation3, UnitQuaternion, Vector3};
use seagrasp_experiments::dataset::{labels_of, write_dataset, DatasetConfig, Label, Split};
use seagrasp_experiments::detection::ground_truth;
use seagrasp_experiments::ExperimentError;
use seagrasp_geometry::Pose;
use seagrasp_sim::scene::{Material, SceneObject};
use seagrasp_sim::{ObjectClass, Renderer, Scene, TriMesh};
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// A camera `height` above `(x, y)` looking straight down, image u along world −y.
fn above(x: f64, y: f64, height: f64) -> Pose {
    let r = Rotation3::from_matrix_unchecked(Matrix3::new(
        0.0, -1.0, 0.0, //
        -1.0, 0.0, 0.0, //
        0.0, 0.0, -1.0,
    ));
    Isometry3::from_parts(
        Translation3::new(x, y, height),
        UnitQuaternion::from_rotation_matrix(&r),
    )
}

/// The labels of `scene` seen from `pose`.
fn labels(scene: &Scene, pose: &Pose) -> Vec<Label> {
    let mut r = Renderer::new(scene.camera).unwrap();
    r.render(scene, pose, 3);
    labels_of(&r.visibility(), scene, 12)
}

/// A label's box in pixel edges `[left, top, right, bottom]`.
fn edges(l: &Label, scene: &Scene) -> [f64; 4] {
    let k = scene.camera.model.intrinsics;
    let (w, h) = (f64::from(k.width_px), f64::from(k.height_px));
    [
        (l.cx - l.w / 2.0) * w,
        (l.cy - l.h / 2.0) * h,
        (l.cx + l.w / 2.0) * w,
        (l.cy + l.h / 2.0) * h,
    ]
}

/// The box of the object's projected mesh vertices, as pixel edges: a vertex projecting to
/// `u` lies in pixel `round(u)`, whose edges are `round(u) ∓ 0.5 + 0.5`, so `[l + 0.5,
/// r + 0.5]` up to half a pixel. Seen from straight above, every vertex of an object on the
/// floor that is not on its top projects inside the outline of the top, so this is the box of
/// its visible vertices.
fn vertex_box(scene: &Scene, pose: &Pose, index: usize) -> [f64; 4] {
    let [l, t, r, b] = ground_truth(scene, pose, index).unwrap().object.corners();
    [l + 0.5, t + 0.5, r + 0.5, b + 0.5]
}

fn fish_scene() -> Scene {
    let mut s = Scene::empty("one fish");
    s.add_fish("fish", 0.2, 0.4, 0.05, 0.7, true).unwrap();
    s
}

#[test]
fn a_whole_fish_is_boxed_by_its_projected_vertices() {
    let scene = fish_scene();
    let pose = above(0.4, 0.05, 0.45);
    let got = labels(&scene, &pose);
    assert_eq!(got.len(), 1);
    assert_eq!(got[0].class, 0, "fish is class 0");
    let (e, v) = (edges(&got[0], &scene), vertex_box(&scene, &pose, 0));
    println!("label {e:.2?}, vertices {v:.2?}");
    for (a, b) in e.iter().zip(&v) {
        assert!((a - b).abs() <= 1.5, "{e:?} vs {v:?}");
    }
}

#[test]
fn a_skeleton_half_out_of_the_frame_is_cut_at_the_border() {
    let mut scene = Scene::empty("one skeleton");
    scene
        .add_skeleton("skeleton", 0.22, 0.4, 0.05, 0.2, false)
        .unwrap();
    // Camera moved along world −y: the skeleton moves towards −u, past the left border.
    let pose = above(0.4, 0.05 - 0.24, 0.4);
    let v = vertex_box(&scene, &pose, 0);
    assert!(
        v[0] < 0.0 && v[2] > 40.0,
        "the set-up crosses the border: {v:?}"
    );
    let got = labels(&scene, &pose);
    assert_eq!(got.len(), 1);
    assert_eq!(got[0].class, 1, "skeleton is class 1");
    let e = edges(&got[0], &scene);
    println!("label {e:.2?}, vertices {v:.2?}");
    assert!(e[0].abs() < 1e-9, "cut at the left border: {e:?}");
    for i in 1..4 {
        assert!((e[i] - v[i]).abs() <= 1.5, "{e:?} vs {v:?}");
    }
}

#[test]
fn a_hidden_fish_gets_no_label_and_a_distractor_never_does() {
    let mut scene = fish_scene();
    // A 40 cm board 10 cm above the floor over the fish.
    scene.objects.push(SceneObject {
        name: "board".into(),
        class: ObjectClass::Other,
        mesh: Arc::new(TriMesh::cuboid(Vector3::new(0.4, 0.4, 0.01))),
        material: Material::fish_blue(),
        pose: Isometry3::translation(0.4, 0.05, 0.1),
        markers: Vec::new(),
        length_m: None,
    });
    let pose = above(0.4, 0.05, 0.45);
    assert_eq!(labels(&scene, &pose), vec![]);
    // Lifted out of the way, the fish is labelled again (object 0; the board, object 1, not).
    scene.objects[1].pose = Isometry3::translation(0.4, 0.45, 0.1);
    let got = labels(&scene, &pose);
    assert_eq!(got.len(), 1);
    assert_eq!(got[0].object, 0);
}

#[test]
fn a_fish_with_a_handful_of_visible_pixels_gets_no_label() {
    let scene = fish_scene();
    // Far off to the side: only the tip of the fish inside the frame.
    let k = scene.camera.model.intrinsics;
    let mut pose = above(0.4, 0.05, 0.45);
    let mut r = Renderer::new(scene.camera).unwrap();
    // Walk the camera until between 1 and 11 pixels of the fish remain.
    let mut found = false;
    for step in 0..400 {
        pose.translation.vector.y = 0.05 - 0.001 * f64::from(step);
        // Render only where the projected mesh barely reaches into the frame.
        if vertex_box(&scene, &pose, 0)[2] > 8.0 {
            continue;
        }
        r.render_linear(&scene, &pose);
        let map = r.visibility();
        if let Some(e) = map.object_extents()[0] {
            if e.pixels < 12 {
                assert_eq!(labels_of(&map, &scene, 12), vec![]);
                assert_eq!(labels_of(&map, &scene, 1).len(), 1);
                assert!(e.min_u == 0 && e.max_u < k.width_px);
                found = true;
                break;
            }
        }
    }
    assert!(found, "never down to a handful of pixels");
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("seagrasp-dataset-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn cfg(images: usize, seed: u64) -> DatasetConfig {
    DatasetConfig {
        images,
        seed,
        ..DatasetConfig::default()
    }
}

/// Every file below `root` (relative path → bytes), but data.yaml (it names the folder).
fn files(root: &Path) -> Vec<(PathBuf, Vec<u8>)> {
    let mut out = Vec::new();
    let mut stack = vec![root.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else if p.file_name().unwrap() != "data.yaml" {
                out.push((
                    p.strip_prefix(root).unwrap().to_path_buf(),
                    std::fs::read(&p).unwrap(),
                ));
            }
        }
    }
    out.sort();
    out
}

#[test]
fn the_written_set_parses_back_splits_and_repeats_bytewise() {
    let (a, b, c) = (tmp("a"), tmp("b"), tmp("c"));
    let n = 10;
    let summary = write_dataset(&cfg(n, 5), &a).unwrap();
    assert_eq!((summary.train, summary.val), (8, 2));
    write_dataset(&cfg(n, 5), &b).unwrap();
    write_dataset(&cfg(n, 6), &c).unwrap();
    let (fa, fb, fc) = (files(&a), files(&b), files(&c));
    assert_eq!(
        fa.len(),
        2 * n,
        "one image and one label file each, nothing else"
    );
    assert!(fa == fb, "same seed, same bytes");
    assert!(fa != fc, "another seed, other images");
    // The split: the last 20 % by index are validation images.
    let c5 = cfg(n, 5);
    let mut labels = 0;
    for i in 0..n {
        let split = if i >= 8 { "val" } else { "train" };
        assert_eq!(
            c5.split_of(i),
            if i >= 8 { Split::Val } else { Split::Train }
        );
        let img = a.join(format!("images/{split}/{i:06}.png"));
        let decoded = image::open(&img).unwrap();
        assert_eq!((decoded.width(), decoded.height()), (640, 480));
        let text = std::fs::read_to_string(a.join(format!("labels/{split}/{i:06}.txt"))).unwrap();
        for line in text.lines() {
            let v: Vec<&str> = line.split(' ').collect();
            assert_eq!(v.len(), 5, "{line}");
            let class: u32 = v[0].parse().unwrap();
            assert!(class < 2, "{line}");
            let [cx, cy, w, h] = [1, 2, 3, 4].map(|k| v[k].parse::<f64>().unwrap());
            for x in [cx, cy, w, h] {
                assert!((0.0..=1.0).contains(&x), "{line}");
            }
            assert!(w > 0.0 && h > 0.0, "{line}");
            assert!(
                cx - w / 2.0 >= -1e-6 && cx + w / 2.0 <= 1.0 + 1e-6,
                "{line}"
            );
            assert!(
                cy - h / 2.0 >= -1e-6 && cy + h / 2.0 <= 1.0 + 1e-6,
                "{line}"
            );
            labels += 1;
        }
    }
    assert!(labels >= n / 2, "{labels} labels in {n} images");
    assert_eq!(summary.labels_per_class.iter().sum::<usize>(), labels);
    let yaml = std::fs::read_to_string(a.join("data.yaml")).unwrap();
    let root = std::fs::canonicalize(&a).unwrap();
    for line in [
        format!("path: '{}'", root.display()),
        "train: images/train".into(),
        "val: images/val".into(),
        "  0: fish".into(),
        "  1: fish_skeleton".into(),
    ] {
        assert!(yaml.lines().any(|l| l == line), "{line} not in\n{yaml}");
    }
    for d in [a, b, c] {
        std::fs::remove_dir_all(d).unwrap();
    }
}

#[test]
fn bad_input_is_an_error_naming_it() {
    let out = tmp("bad");
    let field_of = |c: DatasetConfig| match write_dataset(&c, &out) {
        Err(ExperimentError::InvalidArgument { field, value, .. }) => (field, value),
        other => panic!("{other:?}"),
    };
    assert_eq!(field_of(cfg(0, 1)), ("images", "0".to_string()));
    for t in [-1.0, f64::NAN, 3.5] {
        let c = DatasetConfig {
            turbidity_max: t,
            ..cfg(1, 1)
        };
        assert_eq!(field_of(c), ("turbidity_max", t.to_string()));
    }
    let c = DatasetConfig {
        val_fraction: 1.0,
        ..cfg(1, 1)
    };
    assert_eq!(field_of(c).0, "val_fraction");
    assert!(!out.exists(), "nothing written for bad input");
    // A folder that cannot be made: below a regular file.
    let file = tmp("file");
    std::fs::write(&file, b"x").unwrap();
    match write_dataset(&cfg(1, 1), &file.join("set")) {
        Err(ExperimentError::Io { what, path, .. }) => {
            assert_eq!(what, "creating");
            assert!(path.starts_with(&file));
        }
        other => panic!("{other:?}"),
    }
    std::fs::remove_file(file).unwrap();
}

#[test]
fn a_smaller_run_into_the_same_folder_leaves_exactly_its_own_files() {
    let (a, b) = (tmp("rerun"), tmp("fresh"));
    write_dataset(&cfg(7, 9), &a).unwrap();
    let keep = a.join("images/train/notes.md");
    std::fs::write(&keep, b"mine").unwrap();
    std::fs::write(a.join("labels/train.cache"), b"stale").unwrap();
    write_dataset(&cfg(4, 9), &a).unwrap();
    std::fs::remove_file(&keep).unwrap();
    write_dataset(&cfg(4, 9), &b).unwrap();
    assert!(
        files(&a) == files(&b),
        "the rerun's folder holds exactly a fresh set"
    );
    for d in [a, b] {
        std::fs::remove_dir_all(d).unwrap();
    }
}

#[test]
fn close_views_step_along_the_line_of_sight_and_leave_the_rest_of_the_view_alone() {
    use seagrasp_experiments::dataset::draw_view;
    let far = cfg(40, 17);
    let near = DatasetConfig {
        close_fraction: 1.0,
        ..cfg(40, 17)
    };
    let (mut moved, mut area_far, mut area_near) = (0, 0.0, 0.0);
    for i in 0..far.images {
        let (a, b) = (draw_view(&far, i).unwrap(), draw_view(&near, i).unwrap());
        // The same scene, joints and orientation: only the camera's position may differ.
        assert_eq!(a.q_rad, b.q_rad);
        assert_eq!(a.scene.objects.len(), b.scene.objects.len());
        assert!(
            a.world_from_optical
                .rotation
                .angle_to(&b.world_from_optical.rotation)
                < 1e-12
        );
        let (ca, cb) = (
            a.world_from_optical.translation.vector,
            b.world_from_optical.translation.vector,
        );
        if (ca - cb).norm() < 1e-12 {
            continue;
        }
        moved += 1;
        // Moved towards one labelled object along the line through it: that object's centre
        // projects to the same pixel, and the camera ends 0.12–0.35 m from it (or 5 cm over it).
        let cam = a.scene.camera.model;
        let target = a
            .scene
            .objects
            .iter()
            .map(|o| o.pose.translation.vector)
            .find(|t| (ca - t).cross(&(cb - t)).norm() < 1e-9 && (cb - t).norm() < (ca - t).norm())
            .expect("the camera moved along the line to an object");
        let d = (cb - target).norm();
        assert!(
            (0.12 - 1e-9..=0.35 + 1e-9).contains(&d) || (cb.z - target.z - 0.05).abs() < 1e-9,
            "{d}"
        );
        let px = |p: &Pose| {
            cam.project(&(p.inverse() * nalgebra::Point3::from(target)))
                .unwrap()
        };
        assert!((px(&a.world_from_optical) - px(&b.world_from_optical)).norm() < 1e-6);
        let area = |v: &seagrasp_experiments::dataset::DatasetView| {
            labels(&v.scene, &v.world_from_optical)
                .iter()
                .map(|l| l.w * l.h)
                .fold(0.0, f64::max)
        };
        area_far += area(&a);
        area_near += area(&b);
    }
    assert!(moved >= 25, "{moved} of 40 views had an object to step to");
    assert!(
        area_near > 3.0 * area_far,
        "the largest box grows: {area_far} → {area_near}"
    );
    let bad = DatasetConfig {
        close_fraction: 1.5,
        ..cfg(1, 1)
    };
    match write_dataset(&bad, &tmp("badclose")) {
        Err(ExperimentError::InvalidArgument { field, .. }) => assert_eq!(field, "close_fraction"),
        other => panic!("{other:?}"),
    }
}
