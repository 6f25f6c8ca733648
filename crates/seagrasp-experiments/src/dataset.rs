//! A YOLO data set of simulated views (`seagrasp sim dataset`): what SeaArm-2's end-effector
//! camera sees over the pool during paper 1's grasp mission, with the ground-truth boxes of the
//! fish and the fish skeletons, written in the layout Ultralytics trains on.
//!
//! Each image `i` is drawn from its own random stream (`seed`, stream `i`), so any image can be
//! made alone and the data set is the same bytes whatever the thread count:
//! - the scene: one of the given scenes (`DatasetConfig::scenes`, cycled), or 0–3 objects
//!   (either class, 80 % with their motion-capture marker) placed as case study 1 places its
//!   object ([`Placement::draw`]), kept apart from each other;
//! - 0–3 distractors on the floor near the objects: boxes and balls of random size and colour
//!   (some fish-blue or bone-white, some silver like a loose marker), labelled as nothing;
//! - turbidity uniform in `[0, turbidity_max]`, lamp intensity ×0.6–1.4, ambient light
//!   ×0.5–1.5, exposure ×0.8–1.25;
//! - the arm: a joint configuration near the mission's (joint 1 turned towards one object
//!   ±0.35 rad; joints 2 and 3 from the base pose towards the closer Distance poses; the wrist
//!   rolled ±0.4 rad), with the camera above the floor and looking down and, in three views of
//!   four, that object's centre in the middle half of the image, as Search and Distance centre
//!   it (the other views catch objects at the border, as the Search sweep does);
//! - with probability `close_fraction` (0 by default), the camera moved along its line of sight
//!   to 0.12–0.35 m from that object, as the Distance mode's steps bring it, so that the object
//!   nearly fills the frame;
//! - the sensor noise.
//!
//! Boxes are the extents of each object's *visible pixels* in the render
//! ([`seagrasp_sim::Renderer::visibility`]): occluded parts do not count, markers are not part
//! of their object, a box stops at the image border, and an object showing fewer than
//! `min_pixels` pixels gets no label.
//!
//! Files are written to a temporary name and renamed, so an interrupted run leaves no
//! half-written file; `data.yaml` is written last.

use crate::case_study::Placement;
use crate::detection::arm_camera_pose;
use crate::ExperimentError;
use nalgebra::{Isometry3, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use seagrasp_geometry::Pose;
use seagrasp_sim::render::VisibilityMap;
use seagrasp_sim::scene::{Material, SceneObject};
use seagrasp_sim::{ObjectClass, Renderer, Scene, TriMesh, WaterOptics};
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// The data set's classes, by YOLO class id: paper 1's two object kinds as the simulator names
/// them.
pub const CLASSES: [ObjectClass; 2] = [ObjectClass::Fish, ObjectClass::FishSkeleton];

/// The YOLO class id of an object class (`None`: not labelled).
pub fn class_id(class: ObjectClass) -> Option<u32> {
    CLASSES.iter().position(|&c| c == class).map(|i| i as u32)
}

/// How images are stored.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum ImageFormat {
    /// Lossless PNG (`.png`).
    Png,
    /// JPEG at quality 92 (`.jpg`), about a fifth of the size.
    Jpeg,
}

impl ImageFormat {
    /// The file extension, without the dot.
    pub fn extension(self) -> &'static str {
        match self {
            ImageFormat::Png => "png",
            ImageFormat::Jpeg => "jpg",
        }
    }
}

/// What to export.
#[derive(Debug, Clone)]
pub struct DatasetConfig {
    /// Number of images (≥ 1).
    pub images: usize,
    /// Seed of everything random.
    pub seed: u64,
    /// Scenes to take the pool and objects from, cycled by image index; empty: randomised pool
    /// scenes.
    pub scenes: Vec<Scene>,
    /// Largest water turbidity drawn per image, in [0, 3].
    pub turbidity_max: f64,
    /// Fraction of images in the validation split, in [0, 1): the last
    /// `round(images × val_fraction)` indices (at least one when there are two images or more
    /// and the fraction is positive).
    pub val_fraction: f64,
    /// Fewest visible pixels an object needs for a label (≥ 1).
    pub min_pixels: usize,
    /// Image file format.
    pub format: ImageFormat,
    /// Fraction of images, in [0, 1], whose camera is moved along its line of sight to 0.12–0.35 m
    /// from the object it looks at, as the Distance mode's steps bring it, so that the object
    /// nearly fills the frame. 0 draws no extra random number: the data set is the same bytes as
    /// before this field existed.
    pub close_fraction: f64,
}

impl Default for DatasetConfig {
    fn default() -> Self {
        Self {
            images: 100,
            seed: 0,
            scenes: Vec::new(),
            turbidity_max: 0.6,
            val_fraction: 0.2,
            min_pixels: 12,
            format: ImageFormat::Png,
            close_fraction: 0.0,
        }
    }
}

impl DatasetConfig {
    /// Checks the numbers.
    ///
    /// # Errors
    /// [`ExperimentError::InvalidArgument`] naming the field and the value: no images, a
    /// turbidity outside [0, 3] or NaN, a validation fraction outside [0, 1), no minimum pixel
    /// count.
    pub fn validate(&self) -> Result<(), ExperimentError> {
        let invalid = |field, value: String, reason: &str| {
            Err(ExperimentError::InvalidArgument {
                field,
                value,
                reason: reason.into(),
            })
        };
        if self.images == 0 {
            return invalid("images", "0".into(), "must be at least 1");
        }
        if !(self.turbidity_max.is_finite() && (0.0..=3.0).contains(&self.turbidity_max)) {
            return invalid(
                "turbidity_max",
                self.turbidity_max.to_string(),
                "must be in [0, 3]",
            );
        }
        if !(self.val_fraction.is_finite() && (0.0..1.0).contains(&self.val_fraction)) {
            return invalid(
                "val_fraction",
                self.val_fraction.to_string(),
                "must be in [0, 1)",
            );
        }
        if self.min_pixels == 0 {
            return invalid("min_pixels", "0".into(), "must be at least 1");
        }
        if !(self.close_fraction.is_finite() && (0.0..=1.0).contains(&self.close_fraction)) {
            return invalid(
                "close_fraction",
                self.close_fraction.to_string(),
                "must be in [0, 1]",
            );
        }
        Ok(())
    }

    /// Number of validation images.
    pub fn val_count(&self) -> usize {
        let n = (self.images as f64 * self.val_fraction).round() as usize;
        if self.val_fraction > 0.0 && self.images >= 2 {
            n.clamp(1, self.images - 1)
        } else {
            n.min(self.images.saturating_sub(1))
        }
    }

    /// The split image `index` belongs to.
    pub fn split_of(&self, index: usize) -> Split {
        if index >= self.images - self.val_count().min(self.images) {
            Split::Val
        } else {
            Split::Train
        }
    }
}

/// Training or validation.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum Split {
    /// `images/train`, `labels/train`.
    Train,
    /// `images/val`, `labels/val`.
    Val,
}

impl Split {
    /// The folder name.
    pub fn name(self) -> &'static str {
        match self {
            Split::Train => "train",
            Split::Val => "val",
        }
    }
}

/// One YOLO label: class id and the box, normalised by the image size (centre, size; all in
/// [0, 1]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Label {
    /// Class id (an index of [`CLASSES`]).
    pub class: u32,
    /// Box centre, fraction of the image width.
    pub cx: f64,
    /// Box centre, fraction of the image height.
    pub cy: f64,
    /// Box width, fraction of the image width.
    pub w: f64,
    /// Box height, fraction of the image height.
    pub h: f64,
    /// Index of the object in the scene.
    pub object: usize,
    /// Its visible pixels.
    pub pixels: usize,
}

impl Label {
    /// The label's line in a YOLO label file (`class cx cy w h`, six decimals).
    pub fn line(&self) -> String {
        format!(
            "{} {:.6} {:.6} {:.6} {:.6}",
            self.class, self.cx, self.cy, self.w, self.h
        )
    }
}

/// The labels of a render: one per object of a labelled class with at least `min_pixels`
/// visible pixels, its box the pixels' extent (pixel `u` spans `[u, u + 1)`), so cut at the
/// image border.
pub fn labels_of(map: &VisibilityMap, scene: &Scene, min_pixels: usize) -> Vec<Label> {
    let (w, h) = (f64::from(map.width), f64::from(map.height));
    map.object_extents()
        .into_iter()
        .enumerate()
        .filter_map(|(i, e)| {
            let e = e.filter(|e| e.pixels >= min_pixels)?;
            let class = class_id(scene.objects.get(i)?.class)?;
            let (l, r) = (f64::from(e.min_u), f64::from(e.max_u) + 1.0);
            let (t, b) = (f64::from(e.min_v), f64::from(e.max_v) + 1.0);
            Some(Label {
                class,
                cx: (l + r) / 2.0 / w,
                cy: (t + b) / 2.0 / h,
                w: (r - l) / w,
                h: (b - t) / h,
                object: i,
                pixels: e.pixels,
            })
        })
        .collect()
}

/// One drawn view: the scene, the arm's joints and the camera pose, the noise seed.
#[derive(Debug, Clone)]
pub struct DatasetView {
    /// The scene (pool, objects, distractors, water, lighting).
    pub scene: Scene,
    /// SeaArm-2's joint angles, radians (for a close view, those before the camera was moved
    /// closer: [`DatasetConfig::close_fraction`]).
    pub q_rad: Vec<f64>,
    /// The camera's optical frame in the world.
    pub world_from_optical: Pose,
    /// Seed of the sensor noise.
    pub noise_seed: u64,
}

/// Draws view `index` of the data set (see the module documentation).
///
/// # Errors
/// [`ExperimentError::Sim`] for a mesh that cannot be built (never for the built-in ranges).
pub fn draw_view(cfg: &DatasetConfig, index: usize) -> Result<DatasetView, ExperimentError> {
    let mut rng = ChaCha8Rng::seed_from_u64(cfg.seed);
    rng.set_stream(index as u64);
    let mut scene = match cfg.scenes.get(index % cfg.scenes.len().max(1)) {
        Some(s) => s.clone(),
        None => {
            let mut s = Scene::empty(&format!("dataset {index}"));
            let count = [0, 1, 1, 1, 1, 2, 2, 2, 3, 3][rng.random_range(0..10)];
            let mut placed: Vec<Placement> = Vec::new();
            for _ in 0..count {
                // Redraw an object that would lie on another (a few tries, then leave it out).
                for _ in 0..8 {
                    let p = Placement::draw(&mut rng, false);
                    let clear = placed.iter().all(|q| {
                        (p.x_m - q.x_m).hypot(p.y_m - q.y_m) > 0.55 * (p.length_m + q.length_m)
                    });
                    if clear {
                        p.add_to(&mut s, rng.random_bool(0.5), rng.random_bool(0.8))?;
                        placed.push(p);
                        break;
                    }
                }
            }
            s
        }
    };
    add_distractors(&mut rng, &mut scene);
    scene.water = WaterOptics::with_turbidity(rng.random_range(0.0..=cfg.turbidity_max));
    scene.camera.lamp.intensity *= rng.random_range(0.6..1.4);
    scene.ambient = scene.ambient.map(|a| a * rng.random_range(0.5..1.5));
    scene.camera.exposure *= rng.random_range(0.8..1.25);
    let (q_rad, mut world_from_optical, target) = draw_arm_pose(&mut rng, &scene);
    if cfg.close_fraction > 0.0 && rng.random_bool(cfg.close_fraction) {
        if let Some(t) = target {
            world_from_optical = closer(&world_from_optical, &t, rng.random_range(0.12..0.35));
        }
    }
    Ok(DatasetView {
        scene,
        q_rad,
        world_from_optical,
        noise_seed: rng.random(),
    })
}

/// 0–3 boxes and balls lying on the floor among the objects: some fish-blue or bone-white (the
/// classes' colours on the wrong shapes), some silver like a loose marker, the rest any colour.
pub(crate) fn add_distractors(rng: &mut ChaCha8Rng, scene: &mut Scene) {
    let count = rng.random_range(0..=3);
    for k in 0..count {
        let material = match rng.random_range(0..4) {
            0 => Material::fish_blue(),
            1 => Material::bone(),
            2 => Material::silver(),
            _ => Material::matte([
                rng.random_range(0.05..0.9),
                rng.random_range(0.05..0.9),
                rng.random_range(0.05..0.9),
            ]),
        };
        let (mesh, lift) = if rng.random_bool(0.5) {
            let size = Vector3::new(
                rng.random_range(0.02..0.09),
                rng.random_range(0.02..0.06),
                rng.random_range(0.01..0.04),
            );
            (TriMesh::cuboid(size), size.z / 2.0)
        } else {
            let r = rng.random_range(0.008..0.03);
            (TriMesh::uv_sphere(r, 16, 8), r)
        };
        let radius = rng.random_range(0.25..0.55);
        let bearing: f64 = rng.random_range(-0.5..0.5);
        let yaw = rng.random_range(0.0..std::f64::consts::PI);
        scene.objects.push(SceneObject {
            name: format!("distractor-{k}"),
            class: ObjectClass::Other,
            mesh: Arc::new(mesh),
            material,
            pose: Isometry3::new(
                Vector3::new(radius * bearing.cos(), radius * bearing.sin(), lift),
                Vector3::z() * yaw,
            ),
            markers: Vec::new(),
            length_m: None,
        });
    }
}

/// The camera pose moved along the line from the camera to `target` until it is `distance_m`
/// from it (never further than it was, never below 5 cm over the target), orientation kept: the
/// target's centre stays on the same pixel, as when the Distance mode steps towards an object.
fn closer(world_from_optical: &Pose, target: &Vector3<f64>, distance_m: f64) -> Pose {
    let c = world_from_optical.translation.vector;
    let ray = c - target;
    let d0 = ray.norm();
    if d0 <= f64::EPSILON || ray.z <= 0.0 {
        return *world_from_optical;
    }
    // The smallest scale that keeps the camera 5 cm over the target.
    let s = (distance_m / d0).max(0.05 / ray.z).min(1.0);
    let mut out = *world_from_optical;
    out.translation.vector = target + ray * s;
    out
}

/// A joint configuration near the mission's, its camera pose and the object it was turned to: joint 1 towards a random
/// labelled object (or anywhere in the Search sweep), joints 2–3 between the base pose and the
/// Distance mode's closer poses, the wrist rolled; redrawn until the camera is above the floor
/// looking down and, in three views of four, the object's centre is in the middle half of the
/// image, as Search and Distance keep it (the base pose after 64 tries).
fn draw_arm_pose(rng: &mut ChaCha8Rng, scene: &Scene) -> (Vec<f64>, Pose, Option<Vector3<f64>>) {
    let base = seagrasp_mission::SearchConfig::default().base_q_rad;
    let targets: Vec<Vector3<f64>> = scene
        .objects
        .iter()
        .filter(|o| class_id(o.class).is_some())
        .map(|o| o.pose.translation.vector)
        .collect();
    let target = match targets.len() {
        0 => None,
        n => Some(targets[rng.random_range(0..n)]),
    };
    let centred = rng.random_bool(0.75);
    let cam = scene.camera.model;
    let k = cam.intrinsics;
    let (w, h) = (f64::from(k.width_px), f64::from(k.height_px));
    for _ in 0..64 {
        let q1 = match target {
            None => rng.random_range(-0.7..0.7),
            Some(t) => {
                let p = scene.arm_base.inverse() * t;
                p.y.atan2(p.x) + rng.random_range(-0.35..0.35)
            }
        };
        let q = vec![
            base[0] + q1,
            base[1] + rng.random_range(-0.5..0.2),
            base[2] + rng.random_range(-0.2..0.45),
            base[3] + rng.random_range(-0.4..0.4),
        ];
        let Some(pose) = arm_camera_pose(scene, &q) else {
            continue;
        };
        let down = (pose.rotation * Vector3::z()).z;
        if pose.translation.vector.z <= 0.08 || down >= -0.3 {
            continue;
        }
        let in_middle = |t: &Vector3<f64>| {
            let p = pose.inverse() * nalgebra::Point3::from(*t);
            cam.project(&p).is_ok_and(|uv| {
                (0.25 * w..0.75 * w).contains(&uv.x) && (0.25 * h..0.75 * h).contains(&uv.y)
            })
        };
        if !centred || target.as_ref().is_none_or(in_middle) {
            return (q, pose, target);
        }
    }
    let pose = arm_camera_pose(scene, &base).unwrap_or_else(Pose::identity);
    (base, pose, target)
}

/// One rendered sample: the encoded image file and its labels.
#[derive(Debug, Clone)]
pub struct Sample {
    /// The image file's bytes (PNG or JPEG).
    pub image: Vec<u8>,
    /// The labels.
    pub labels: Vec<Label>,
}

impl Sample {
    /// The label file's text (one line per label, empty for an image without objects).
    pub fn label_text(&self) -> String {
        self.labels.iter().map(|l| l.line() + "\n").collect()
    }
}

/// Draws, renders and labels image `index`.
///
/// # Errors
/// As [`draw_view`]; [`ExperimentError::Sim`] for a camera the renderer refuses (a scene
/// file's); [`ExperimentError::Io`] if the image cannot be encoded.
pub fn render_sample(cfg: &DatasetConfig, index: usize) -> Result<Sample, ExperimentError> {
    let view = draw_view(cfg, index)?;
    let mut renderer = Renderer::new(view.scene.camera)?;
    let img = renderer.render(&view.scene, &view.world_from_optical, view.noise_seed);
    let labels = labels_of(&renderer.visibility(), &view.scene, cfg.min_pixels);
    let mut image = Vec::new();
    let encoded = match cfg.format {
        ImageFormat::Png => img.write_with_encoder(image::codecs::png::PngEncoder::new(&mut image)),
        ImageFormat::Jpeg => img.write_with_encoder(
            image::codecs::jpeg::JpegEncoder::new_with_quality(&mut image, 92),
        ),
    };
    encoded.map_err(|e| ExperimentError::Io {
        what: "encoding",
        path: PathBuf::from(format!("image {index}")),
        source: std::io::Error::other(e),
    })?;
    Ok(Sample { image, labels })
}

/// What [`write_dataset`] wrote.
#[derive(Debug, Clone, Serialize)]
pub struct DatasetSummary {
    /// The data set's folder.
    pub out: PathBuf,
    /// Images written.
    pub images: usize,
    /// Training images.
    pub train: usize,
    /// Validation images.
    pub val: usize,
    /// Labels per class, by class id.
    pub labels_per_class: Vec<usize>,
    /// Images without any label.
    pub empty_images: usize,
    /// Bytes of all files written.
    pub bytes: u64,
}

/// The file stem of image `index`: zero-padded so names sort in index order.
pub fn stem(index: usize) -> String {
    format!("{index:06}")
}

/// An [`ExperimentError::Io`] maker for `what` on `path`.
pub(crate) fn io(
    what: &'static str,
    path: &Path,
) -> impl FnOnce(std::io::Error) -> ExperimentError {
    let path = path.to_path_buf();
    move |source| ExperimentError::Io { what, path, source }
}

/// Writes `bytes` to `path` through a temporary file in the same folder and a rename.
pub(crate) fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), ExperimentError> {
    let name = path
        .file_name()
        .map_or_else(|| "file".into(), |n| n.to_string_lossy().into_owned());
    let tmp = path.with_file_name(format!(".{name}.tmp"));
    std::fs::write(&tmp, bytes).map_err(io("writing", &tmp))?;
    std::fs::rename(&tmp, path).map_err(io("renaming to", path))
}

/// The text of `data.yaml`: the absolute data-set folder, both splits and the class names.
pub fn data_yaml(root: &Path) -> String {
    let path = root.display().to_string().replace('\'', "''");
    let mut s = format!(
        "# seagrasp sim dataset: a YOLO data set of simulated SeaArm-2 camera views\n\
         path: '{path}'\ntrain: images/train\nval: images/val\nnc: {}\nnames:\n",
        CLASSES.len()
    );
    for (i, c) in CLASSES.iter().enumerate() {
        s.push_str(&format!("  {i}: {}\n", c.name()));
    }
    s
}

/// Removes what an earlier, larger or differently split run into the same folder left in the
/// split folders: image and label files named like this exporter's (`NNNNNN.png|jpg|txt`) that
/// this run did not write, and Ultralytics' label caches. Other files are left alone.
fn remove_stale(cfg: &DatasetConfig, root: &Path) -> Result<(), ExperimentError> {
    for split in [Split::Train, Split::Val] {
        for (dir, exts) in [("images", &["png", "jpg"][..]), ("labels", &["txt"][..])] {
            let d = root.join(dir).join(split.name());
            let entries = std::fs::read_dir(&d).map_err(io("reading", &d))?;
            for entry in entries {
                let path = entry.map_err(io("reading", &d))?.path();
                let (Some(stem), Some(ext)) = (
                    path.file_stem().and_then(|s| s.to_str()),
                    path.extension().and_then(|s| s.to_str()),
                ) else {
                    continue;
                };
                if stem.len() != 6
                    || !stem.bytes().all(|b| b.is_ascii_digit())
                    || !exts.contains(&ext)
                {
                    continue;
                }
                let ours = stem.parse::<usize>().is_ok_and(|i| {
                    i < cfg.images
                        && cfg.split_of(i) == split
                        && (dir == "labels" || ext == cfg.format.extension())
                });
                if !ours {
                    std::fs::remove_file(&path).map_err(io("removing", &path))?;
                }
            }
        }
        let cache = root.join("labels").join(format!("{}.cache", split.name()));
        if cache.exists() {
            std::fs::remove_file(&cache).map_err(io("removing", &cache))?;
        }
    }
    Ok(())
}

/// Writes the data set into `out` (created if missing): `images/{train,val}/NNNNNN.png`,
/// `labels/{train,val}/NNNNNN.txt`, then `data.yaml`. An earlier run's `data.yaml` is removed
/// first (a folder without one is an unfinished set) and its images and labels that this run
/// does not rewrite are removed at the end, so the folder holds exactly this data set. Images are rendered on rayon's threads,
/// in batches, and are the same bytes whatever the thread count.
///
/// # Errors
/// As [`DatasetConfig::validate`] and [`render_sample`]; [`ExperimentError::Io`] naming the
/// folder or file that could not be created or written.
pub fn write_dataset(cfg: &DatasetConfig, out: &Path) -> Result<DatasetSummary, ExperimentError> {
    cfg.validate()?;
    for dir in ["images", "labels"] {
        for split in [Split::Train, Split::Val] {
            let d = out.join(dir).join(split.name());
            std::fs::create_dir_all(&d).map_err(io("creating", &d))?;
        }
    }
    let root = std::fs::canonicalize(out).map_err(io("resolving", out))?;
    // A data set is complete when its data.yaml is there: remove an earlier run's first.
    let yaml_path = root.join("data.yaml");
    if yaml_path.exists() {
        std::fs::remove_file(&yaml_path).map_err(io("removing", &yaml_path))?;
    }
    let mut summary = DatasetSummary {
        out: root.clone(),
        images: cfg.images,
        train: cfg.images - cfg.val_count(),
        val: cfg.val_count(),
        labels_per_class: vec![0; CLASSES.len()],
        empty_images: 0,
        bytes: 0,
    };
    // Batches keep memory bounded (a PNG is ~0.5 MB) while both cores render.
    let batch = 4 * rayon::current_num_threads().max(1);
    for start in (0..cfg.images).step_by(batch) {
        let end = (start + batch).min(cfg.images);
        let samples: Vec<Result<Sample, ExperimentError>> = (start..end)
            .into_par_iter()
            .map(|i| render_sample(cfg, i))
            .collect();
        for (i, sample) in (start..end).zip(samples) {
            let sample = sample?;
            let split = cfg.split_of(i).name();
            let img = root.join("images").join(split).join(format!(
                "{}.{}",
                stem(i),
                cfg.format.extension()
            ));
            let txt = root
                .join("labels")
                .join(split)
                .join(format!("{}.txt", stem(i)));
            let text = sample.label_text();
            write_atomic(&img, &sample.image)?;
            write_atomic(&txt, text.as_bytes())?;
            summary.bytes += (sample.image.len() + text.len()) as u64;
            if sample.labels.is_empty() {
                summary.empty_images += 1;
            }
            for l in &sample.labels {
                if let Some(n) = summary.labels_per_class.get_mut(l.class as usize) {
                    *n += 1;
                }
            }
        }
    }
    remove_stale(cfg, &root)?;
    let yaml = data_yaml(&root);
    write_atomic(&yaml_path, yaml.as_bytes())?;
    summary.bytes += yaml.len() as u64;
    Ok(summary)
}
