//! The classical detector on rendered frames, scored against ground truth projected from the
//! simulator's meshes (ground truth is used only here, never by the detector).
#![allow(clippy::unwrap_used, clippy::print_stdout)] // tests, benches and examples may

use seagrasp_experiments::detection as common;

use seagrasp_vision::{Class, ClassicalDetector, Detector};

/// How one view went.
#[derive(Debug)]
struct Outcome {
    class: Class,
    distance_m: f64,
    turbidity: f64,
    /// Best IoU of a right-class detection with the object-only box, and with object+marker.
    iou_object: f64,
    iou_with_marker: f64,
    /// The matched detection's box covers ≥ 90 % of the marker's box.
    includes_marker: bool,
    /// The object-only box alone covers ≥ 90 % of the marker's box (the marker lies inside
    /// the object's silhouette box from this view, so including it costs nothing).
    marker_inside_object_box: bool,
    wrong_class: usize,
    false_positives: usize,
}

fn run(views: &[common::View]) -> Vec<Outcome> {
    let mut det = ClassicalDetector::default();
    views
        .iter()
        .map(|v| {
            let class = v.class.expect("object views");
            let gt = v.ground_truth().expect("object in view");
            let img = v.render();
            let dets = det.detect(&img).expect("detect");
            let score = |d: &seagrasp_vision::Detection| {
                d.bbox
                    .iou(&gt.object)
                    .max(d.bbox.iou(&gt.object_and_marker))
            };
            let best = dets
                .iter()
                .filter(|d| d.class == class)
                .max_by(|a, b| score(a).total_cmp(&score(b)));
            let marker = gt.marker.expect("marker in front of the camera");
            let matched = |d: &&seagrasp_vision::Detection| score(d) >= 0.5;
            Outcome {
                class,
                distance_m: v.distance_m,
                turbidity: v.turbidity,
                iou_object: best.map_or(0.0, |d| d.bbox.iou(&gt.object)),
                iou_with_marker: best.map_or(0.0, |d| d.bbox.iou(&gt.object_and_marker)),
                includes_marker: best.is_some_and(|d| d.bbox.coverage_of(&marker) >= 0.9),
                marker_inside_object_box: gt.object.coverage_of(&marker) >= 0.9,
                wrong_class: dets
                    .iter()
                    .filter(|d| d.class != class && matched(d))
                    .count(),
                false_positives: dets.iter().filter(|d| !matched(d)).count(),
            }
        })
        .collect()
}

fn quantile(mut v: Vec<f64>, q: f64) -> f64 {
    v.sort_by(f64::total_cmp);
    v[((v.len() - 1) as f64 * q).round() as usize]
}

#[test]
fn detects_fish_and_skeletons_in_varied_views() {
    let views = common::object_views(42, 40);
    let out = run(&views);
    let mut hits = 0;
    for (i, o) in out.iter().enumerate() {
        let iou = o.iou_object.max(o.iou_with_marker);
        let which = if o.iou_object >= o.iou_with_marker {
            "object"
        } else {
            "object+marker"
        };
        eprintln!(
            "view {i:2} {:13} d {:.2} m turbidity {:.2}: IoU {iou:.3} ({which}), box includes marker: {}, FP {}",
            o.class.name(),
            o.distance_m,
            o.turbidity,
            o.includes_marker,
            o.false_positives
        );
        if iou >= 0.7 {
            hits += 1;
        }
    }
    let recall = hits as f64 / out.len() as f64;
    let ious: Vec<f64> = out
        .iter()
        .map(|o| o.iou_object.max(o.iou_with_marker))
        .collect();
    eprintln!(
        "recall at IoU ≥ 0.7 with the right class: {hits}/{} = {recall:.3}; IoU min {:.3}, 10% {:.3}, median {:.3}, 90% {:.3}",
        out.len(),
        quantile(ious.clone(), 0.0),
        quantile(ious.clone(), 0.1),
        quantile(ious.clone(), 0.5),
        quantile(ious, 0.9)
    );
    for class in [Class::Fish, Class::FishSkeleton] {
        let of: Vec<&Outcome> = out.iter().filter(|o| o.class == class).collect();
        let found: Vec<&&Outcome> = of
            .iter()
            .filter(|o| o.iou_object.max(o.iou_with_marker) >= 0.7)
            .collect();
        let with_marker = found.iter().filter(|o| o.includes_marker).count();
        let outside = found.iter().filter(|o| !o.marker_inside_object_box).count();
        let outside_included = found
            .iter()
            .filter(|o| !o.marker_inside_object_box && o.includes_marker)
            .count();
        let better_with = found
            .iter()
            .filter(|o| o.iou_with_marker > o.iou_object)
            .count();
        eprintln!(
            "{}: {}/{} found; box includes the marker in {with_marker}; marker outside the object's own box in {outside} views, of which the detection included it in {outside_included}; object+marker box fits better in {better_with}",
            class.name(),
            found.len(),
            of.len()
        );
    }
    let wrong: usize = out.iter().map(|o| o.wrong_class).sum();
    let fp: usize = out.iter().map(|o| o.false_positives).sum();
    eprintln!("wrong-class detections {wrong}, unmatched detections {fp}");
    assert!(recall >= 0.95, "recall {recall}");
    assert_eq!(wrong, 0, "detections of the wrong class");
    assert!(fp <= 2, "{fp} unmatched detections in 40 views");
}

#[test]
fn no_false_positives_on_the_empty_pool() {
    let mut det = ClassicalDetector::default();
    let mut total = 0;
    for (i, v) in common::empty_views(7, 30).iter().enumerate() {
        let dets = det.detect(&v.render()).expect("detect");
        if !dets.is_empty() {
            eprintln!(
                "empty view {i} (turbidity {:.2}, d {:.2}, elevation {:.0}°): {dets:?}",
                v.turbidity, v.distance_m, v.elevation_deg
            );
        }
        total += dets.len();
    }
    // The built-in empty scene from the arm's default camera too.
    let scene = seagrasp_sim::Scene::builtin("pool-empty").expect("built-in");
    let pose = common::look_at(
        nalgebra::Vector3::new(0.0, 0.0, 0.6),
        nalgebra::Vector3::new(0.7, 0.0, 0.0),
    );
    let mut r = seagrasp_sim::Renderer::new(scene.camera).expect("camera");
    total += det
        .detect(&r.render(&scene, &pose, 3))
        .expect("detect")
        .len();
    assert_eq!(total, 0, "false positives on empty-pool views");
}

#[test]
fn builtin_scenes_seen_by_the_arms_camera() {
    use seagrasp_sim::{Scene, SimConfig, SimWorld};
    let model = std::sync::Arc::new(seagrasp_arm::ArmModel::seaarm2());
    let mut det = ClassicalDetector::default();
    let mut checked = 0;
    for name in ["pool-fish", "turbid-fish", "pool-skeleton", "pool-both"] {
        let scene = Scene::builtin(name).expect("built-in scene");
        for (index, object) in scene.objects.iter().enumerate() {
            let class = match object.class {
                seagrasp_sim::ObjectClass::Fish => Class::Fish,
                seagrasp_sim::ObjectClass::FishSkeleton => Class::FishSkeleton,
                seagrasp_sim::ObjectClass::Amphora | seagrasp_sim::ObjectClass::Other => continue,
            };
            let (q, pose) = common::arm_view_of(&scene, index)
                .unwrap_or_else(|| panic!("{name}: no arm pose sees object {index}"));
            let config = SimConfig {
                initial_q_rad: q.clone(),
                seed: 5,
                ..SimConfig::default()
            };
            let mut world = SimWorld::new(scene.clone(), model.clone(), config).expect("world");
            let gt = common::ground_truth(&scene, &pose, index).expect("projects");
            let dets = det.detect(&world.render_now()).expect("detect");
            let best = dets
                .iter()
                .filter(|d| d.class == class)
                .map(|d| {
                    d.bbox
                        .iou(&gt.object)
                        .max(d.bbox.iou(&gt.object_and_marker))
                })
                .fold(0.0, f64::max);
            eprintln!(
                "{name}, {} at q {q:?}: {} detections, best IoU {best:.3}",
                class.name(),
                dets.len()
            );
            assert!(best >= 0.7, "{name}: {dets:?} vs {gt:?}");
            checked += 1;
        }
    }
    assert_eq!(checked, 5);
}

/// Paper 1 §VI-A's failure from the pixels: the fish's marker, in the fork of its tail, joins
/// the fish's box from afar and stays out of it close up (the distances of case study 1's first
/// and last samples). Views of a 0.18 m fish from 50° above the floor, all around it.
#[test]
fn fish_marker_joins_the_box_from_afar_not_close_up() {
    let mut det = ClassicalDetector::default();
    let elevation = 50f64.to_radians();
    let mut included = |distance_m: f64| -> usize {
        (0..8)
            .filter(|&i| {
                let yaw = f64::from(i) * std::f64::consts::PI / 8.0;
                let mut scene = seagrasp_sim::Scene::empty("marker");
                scene
                    .add_fish("fish", 0.18, 0.6, 0.0, yaw, true)
                    .expect("fish");
                let target = nalgebra::Vector3::new(0.6, 0.0, 0.01);
                let eye = target
                    + nalgebra::Vector3::new(-elevation.cos(), 0.0, elevation.sin()) * distance_m;
                let pose = common::look_at(eye, target);
                let gt = common::ground_truth(&scene, &pose, 0).expect("in view");
                let marker = gt.marker.expect("marker in view");
                let mut r = seagrasp_sim::Renderer::new(scene.camera).expect("camera");
                let dets = det.detect(&r.render(&scene, &pose, 3)).expect("detect");
                let best = dets
                    .iter()
                    .filter(|d| d.class == Class::Fish)
                    .max_by(|a, b| a.bbox.iou(&gt.object).total_cmp(&b.bbox.iou(&gt.object)))
                    .expect("fish found");
                // The marker is outside the fish's own box, and the detection took it in.
                gt.object.coverage_of(&marker) < 0.5 && best.bbox.coverage_of(&marker) >= 0.5
            })
            .count()
    };
    let (far, near) = (included(0.6), included(0.28));
    eprintln!("marker in the fish's box: {far}/8 views at 0.6 m, {near}/8 at 0.28 m");
    assert!(
        far >= 2,
        "the marker joins the box from afar in only {far}/8 views"
    );
    assert_eq!(
        near, 0,
        "the marker joins the box close up in {near}/8 views"
    );
}
