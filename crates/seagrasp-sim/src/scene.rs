//! Scenes: the pool, the objects in it, the water and where the arm stands.
//!
//! World frame: origin at the pool floor under the arm's base, z up, x along the pool.
//! Built-in scenes are listed by [`Scene::builtin_names`]; a TOML file can describe any other
//! (see [`SceneFile`] and `crates/seagrasp-sim/scenes/example.toml`).

use crate::camera::CameraConfig;
use crate::mesh::TriMesh;
use crate::water::WaterOptics;
use crate::SimError;
use nalgebra::{Isometry3, Vector3};
use seagrasp_geometry::Pose;
use serde::Deserialize;
use std::path::Path;
use std::sync::Arc;

/// What an object is, for ground truth and (later) detector training and scoring.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ObjectClass {
    /// The blue 3D-printed fish of paper 1.
    Fish,
    /// The 3D-printed fish skeleton of paper 1.
    FishSkeleton,
    /// The amphora of paper 2's §5.3 grasp ([`TriMesh::amphora`]).
    Amphora,
    /// Anything else (clutter, loaded meshes, primitives).
    Other,
}

impl ObjectClass {
    /// Lower-case name used in files and logs.
    pub fn name(self) -> &'static str {
        match self {
            ObjectClass::Fish => "fish",
            ObjectClass::FishSkeleton => "fish_skeleton",
            ObjectClass::Amphora => "amphora",
            ObjectClass::Other => "other",
        }
    }
}

/// Surface reflectance.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Material {
    /// Diffuse albedo, linear R, G, B in [0, 1].
    pub albedo: [f64; 3],
    /// Specular reflectance (Blinn–Phong), 0 for matte surfaces.
    pub specular: f64,
    /// Blinn–Phong exponent.
    pub shininess: f64,
    /// An optional checkerboard: second albedo and tile size in metres (world x–y).
    pub checker: Option<([f64; 3], f64)>,
    /// Emitted radiance, linear R, G, B (the bright water surface seen from below).
    pub emissive: [f64; 3],
}

impl Material {
    /// A matte material.
    pub fn matte(albedo: [f64; 3]) -> Self {
        Self {
            albedo,
            specular: 0.0,
            shininess: 1.0,
            checker: None,
            emissive: [0.0; 3],
        }
    }
    /// The blue of paper 1's printed fish.
    pub fn fish_blue() -> Self {
        Self {
            albedo: [0.06, 0.22, 0.62],
            specular: 0.08,
            shininess: 30.0,
            checker: None,
            emissive: [0.0; 3],
        }
    }
    /// Terracotta (the amphora's fired clay).
    pub fn terracotta() -> Self {
        Self::matte([0.62, 0.32, 0.20])
    }
    /// Off-white printed bone.
    pub fn bone() -> Self {
        Self::matte([0.78, 0.74, 0.62])
    }
    /// The silver retro-reflective motion-capture marker.
    pub fn silver() -> Self {
        Self {
            albedo: [0.75, 0.75, 0.78],
            specular: 0.9,
            shininess: 60.0,
            checker: None,
            emissive: [0.0; 3],
        }
    }
}

/// A motion-capture marker sphere attached to an object.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Marker {
    /// Centre in the object's frame, metres.
    pub offset_m: Vector3<f64>,
    /// Radius, metres (Qualisys markers: 9.5 mm).
    pub radius_m: f64,
}

/// One object in the scene.
#[derive(Debug, Clone)]
pub struct SceneObject {
    /// Unique name.
    pub name: String,
    /// Class.
    pub class: ObjectClass,
    /// Geometry in the object frame.
    pub mesh: Arc<TriMesh>,
    /// Surface.
    pub material: Material,
    /// `world_from_object`.
    pub pose: Pose,
    /// Attached markers.
    pub markers: Vec<Marker>,
    /// The procedural size parameter (length), metres, where there is one.
    pub length_m: Option<f64>,
}

impl SceneObject {
    /// World positions of the attached markers' centres.
    pub fn marker_centres(&self) -> Vec<nalgebra::Point3<f64>> {
        self.markers
            .iter()
            .map(|m| self.pose * nalgebra::Point3::from(m.offset_m))
            .collect()
    }
}

/// The pool: a box open at the top (the water surface).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pool {
    /// Length along x, metres.
    pub length_m: f64,
    /// Width along y, metres.
    pub width_m: f64,
    /// Water depth, metres.
    pub depth_m: f64,
    /// Where the arm's base sits in the pool: the pool's centre is at this world x offset.
    pub centre_x_m: f64,
    /// Floor material (tiles).
    pub floor: Material,
    /// Wall material.
    pub walls: Material,
    /// The water surface seen from below (Snell's window: emissive).
    pub surface: Material,
}

impl Default for Pool {
    fn default() -> Self {
        Self {
            // A 6 m stretch of NTNU's MC-lab (40 m × 6.45 m × 1.5 m, paper 1 Fig. 5a).
            length_m: 6.0,
            width_m: 6.45,
            depth_m: 1.5,
            centre_x_m: 1.5,
            floor: Material {
                albedo: [0.42, 0.46, 0.48],
                specular: 0.0,
                shininess: 1.0,
                checker: Some(([0.30, 0.34, 0.37], 0.25)),
                emissive: [0.0; 3],
            },
            walls: Material::matte([0.35, 0.42, 0.46]),
            surface: Material {
                emissive: [0.04, 0.07, 0.08],
                ..Material::matte([0.0; 3])
            },
        }
    }
}

/// A whole scene.
#[derive(Debug, Clone)]
pub struct Scene {
    /// Name.
    pub name: String,
    /// The pool.
    pub pool: Pool,
    /// Water optics.
    pub water: WaterOptics,
    /// Ambient (downwelling) irradiance from the lab lights, linear R, G, B.
    pub ambient: [f64; 3],
    /// Objects.
    pub objects: Vec<SceneObject>,
    /// `world_from_base` of the arm (on its steel plate).
    pub arm_base: Pose,
    /// The camera, unless the user overrides it.
    pub camera: CameraConfig,
}

/// Descriptions of the built-in scenes, by name.
pub const BUILTIN_SCENES: &[(&str, &str)] = &[
    (
        "pool-fish",
        "the default: a 0.18 m blue fish with a silver marker on its tail, 0.34 m from the arm, slightly left (in reach)",
    ),
    ("pool-skeleton", "a 0.2 m fish skeleton with a marker behind it, 0.34 m away, 26° to the right"),
    ("pool-both", "a fish to the left and a skeleton to the right, for the Search sweep"),
    ("pool-empty", "the pool with nothing in it"),
    ("turbid-fish", "pool-fish in turbid harbour water"),
    ("test-sphere", "a 2 cm white sphere in a black, clear tank (for projection tests)"),
];

impl Scene {
    /// An empty pool with the default arm placement and camera.
    pub fn empty(name: &str) -> Self {
        Self {
            name: name.to_string(),
            pool: Pool::default(),
            water: WaterOptics::pool(),
            ambient: [0.35, 0.42, 0.45],
            objects: Vec::new(),
            // The steel plate is 1 cm thick.
            arm_base: Isometry3::translation(0.0, 0.0, 0.01),
            camera: CameraConfig::default(),
        }
    }

    /// Names of the built-in scenes.
    pub fn builtin_names() -> Vec<&'static str> {
        BUILTIN_SCENES.iter().map(|(n, _)| *n).collect()
    }

    /// A built-in scene by name.
    ///
    /// # Errors
    /// [`SimError::UnknownScene`] listing the valid names.
    pub fn builtin(name: &str) -> Result<Self, SimError> {
        let mut s = Self::empty(name);
        match name {
            "pool-fish" => s.add_fish("fish-1", 0.18, 0.33, 0.08, 1.3, true)?,
            "pool-skeleton" => s.add_skeleton("skeleton-1", 0.2, 0.31, -0.15, 1.0, true)?,
            "pool-both" => {
                s.add_fish("fish-1", 0.18, 0.29, 0.16, 2.0, true)?;
                s.add_skeleton("skeleton-1", 0.2, 0.29, -0.16, 1.0, true)?;
            }
            "pool-empty" => {}
            "turbid-fish" => {
                s.water = WaterOptics::turbid();
                s.add_fish("fish-1", 0.18, 0.33, 0.08, 1.3, true)?;
            }
            "test-sphere" => {
                s.water = WaterOptics {
                    beta_d_per_m: [0.0; 3],
                    beta_b_per_m: [0.0; 3],
                    veiling_light: [0.0; 3],
                };
                s.ambient = [0.0; 3];
                s.pool.floor = Material::matte([0.0; 3]);
                s.pool.walls = Material::matte([0.0; 3]);
                s.pool.surface = Material::matte([0.0; 3]);
                s.camera.read_noise = 0.0;
                s.camera.shot_noise = 0.0;
                s.objects.push(SceneObject {
                    name: "sphere".into(),
                    class: ObjectClass::Other,
                    mesh: Arc::new(TriMesh::uv_sphere(0.01, 24, 12)),
                    // Emissive, so its image is a uniformly bright disc whatever the lighting.
                    material: Material {
                        emissive: [0.4; 3],
                        ..Material::matte([0.0; 3])
                    },
                    pose: Isometry3::translation(0.7, 0.05, 0.12),
                    markers: Vec::new(),
                    length_m: None,
                });
            }
            _ => {
                return Err(SimError::UnknownScene {
                    name: name.to_string(),
                    valid: Self::builtin_names().join(", "),
                })
            }
        }
        Ok(s)
    }

    /// A built-in name, or a path to a TOML scene file.
    ///
    /// # Errors
    /// As [`Scene::builtin`] and [`Scene::from_toml_file`].
    pub fn load(spec: &str) -> Result<Self, SimError> {
        if Self::builtin_names().contains(&spec) {
            return Self::builtin(spec);
        }
        let path = Path::new(spec);
        if path.extension().is_some_and(|e| e == "toml") || path.exists() {
            return Self::from_toml_file(path);
        }
        Self::builtin(spec)
    }

    /// Adds the procedural fish lying on the floor at `(x, y)` with heading `yaw_rad`, with an
    /// optional marker on the tail.
    ///
    /// # Errors
    /// [`SimError::InvalidParameter`] for a bad length.
    pub fn add_fish(
        &mut self,
        name: &str,
        length_m: f64,
        x_m: f64,
        y_m: f64,
        yaw_rad: f64,
        marker: bool,
    ) -> Result<(), SimError> {
        // In the tail (paper 1, Fig. 7 and §VI-A: "a Qualisys marker attached to the tail"):
        // in the fork of the tail fin, its centre 16 mm behind the fork's notch (at 0.07 L
        // ahead of the fin's tips, `TriMesh::fish`), so about 5 mm clear of the fin's edges
        // whatever the length. From afar (≳ 0.45 m) the classical detector's closing joins it
        // to the fish and the box takes it in; close up (≲ 0.35 m) the gap shows and the box
        // is the fish's alone — the failure of case study 1, from the pixels. (It used to sit
        // 14 mm beyond the tips, over 2 cm clear of the fin, and joined only beyond ~0.8 m.)
        let marker_at = Vector3::new(
            -0.5 * length_m + 0.07 * length_m - 0.016,
            0.0,
            0.0095 + 0.01 * length_m,
        );
        let mesh = TriMesh::fish(length_m)?;
        self.add_procedural(
            name,
            ObjectClass::Fish,
            mesh,
            Material::fish_blue(),
            length_m,
            [x_m, y_m, yaw_rad],
            marker.then_some(marker_at),
        );
        Ok(())
    }

    /// Adds the procedural fish skeleton, optionally with a marker behind its tail.
    ///
    /// # Errors
    /// [`SimError::InvalidParameter`] for a bad length.
    pub fn add_skeleton(
        &mut self,
        name: &str,
        length_m: f64,
        x_m: f64,
        y_m: f64,
        yaw_rad: f64,
        marker: bool,
    ) -> Result<(), SimError> {
        // Behind the skeleton (paper 1, Fig. 7: "the silver spheres attached behind the fish
        // skeleton"), 45 mm beyond its tail, 35 mm clear of the tail-fin rays: §VI-A puts the
        // failure on the fish's marker alone (the skeleton's RMSE, 27 mm, was the good one), so
        // this one stays out of the box at case study 1's distances (at 0.62 L, 1 cm clear of
        // the rays, it used to join the box from 0.5 m out).
        let marker_at = Vector3::new(-0.5 * length_m - 0.045, 0.0, 0.0095);
        let mesh = TriMesh::fish_skeleton(length_m)?;
        self.add_procedural(
            name,
            ObjectClass::FishSkeleton,
            mesh,
            Material::bone(),
            length_m,
            [x_m, y_m, yaw_rad],
            marker.then_some(marker_at),
        );
        Ok(())
    }

    /// Adds the procedural amphora ([`TriMesh::amphora`]) at `world_from_object` (its frame:
    /// toe tip at the origin, axis +x to the mouth). Lying on its side on the floor with
    /// heading `yaw` is `Isometry3::new([x, y, AMPHORA_MAX_RADIUS_M], [0, 0, yaw])`
    /// ([`crate::mesh::AMPHORA_MAX_RADIUS_M`]).
    pub fn add_amphora(&mut self, name: &str, world_from_object: Pose) {
        self.objects.push(SceneObject {
            name: name.into(),
            class: ObjectClass::Amphora,
            mesh: Arc::new(TriMesh::amphora()),
            material: Material::terracotta(),
            pose: world_from_object,
            markers: Vec::new(),
            length_m: Some(crate::mesh::AMPHORA_LENGTH_M),
        });
    }

    /// Places a procedural object on the floor at `[x, y, yaw]` with an optional 9.5 mm marker.
    #[allow(clippy::too_many_arguments)]
    fn add_procedural(
        &mut self,
        name: &str,
        class: ObjectClass,
        mesh: TriMesh,
        material: Material,
        length_m: f64,
        [x_m, y_m, yaw_rad]: [f64; 3],
        marker_at: Option<Vector3<f64>>,
    ) {
        self.objects.push(SceneObject {
            name: name.into(),
            class,
            mesh: Arc::new(mesh),
            material,
            pose: Isometry3::new(Vector3::new(x_m, y_m, 0.0), Vector3::z() * yaw_rad),
            markers: marker_at
                .map(|offset_m| Marker {
                    offset_m,
                    radius_m: 0.0095,
                })
                .into_iter()
                .collect(),
            length_m: Some(length_m),
        });
    }

    /// Loads a scene from a TOML file; relative mesh paths are relative to the file.
    ///
    /// # Errors
    /// [`SimError::Io`] if unreadable, [`SimError::Config`] naming the file, the field and the
    /// value for anything malformed.
    pub fn from_toml_file(path: &Path) -> Result<Self, SimError> {
        let text = std::fs::read_to_string(path).map_err(|e| SimError::Io {
            path: path.display().to_string(),
            source: seagrasp_geometry::Cause::new(e),
        })?;
        Self::from_toml_str(&text, &path.display().to_string(), path.parent())
    }

    /// Parses a scene from TOML text; `source` names it in errors.
    ///
    /// # Errors
    /// [`SimError::Config`] naming the source, the field path and the value.
    pub fn from_toml_str(
        text: &str,
        source: &str,
        base_dir: Option<&Path>,
    ) -> Result<Self, SimError> {
        let file: SceneFile = crate::config::parse_toml(text, source)?;
        file.build(source, base_dir)
    }
}

/// The TOML form of a scene (every field optional except `objects[*].kind`).
///
/// ```toml
/// name = "two fish"
/// [water]
/// turbidity = 0.3          # or beta_d_per_m / beta_b_per_m / veiling_light
/// [pool]
/// length_m = 6.0
/// [arm]
/// base_xyz_m = [0.0, 0.0, 0.01]
/// base_yaw_rad = 0.0
/// [camera]                  # a CameraConfig; omitted fields keep the defaults
/// [camera.model.intrinsics]
/// width_px = 640
/// ...
/// [[objects]]
/// kind = "fish"             # fish | skeleton | sphere | box | mesh
/// length_m = 0.25
/// xyz_m = [0.6, 0.0, 0.0]
/// yaw_rad = 0.3
/// marker = true
/// ```
#[derive(Debug, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct SceneFile {
    /// Scene name.
    #[serde(default)]
    pub name: Option<String>,
    /// Water.
    #[serde(default)]
    pub water: Option<WaterFile>,
    /// Pool size.
    #[serde(default)]
    pub pool: Option<PoolFile>,
    /// Arm base placement.
    #[serde(default)]
    pub arm: Option<ArmPlacementFile>,
    /// Camera (full [`CameraConfig`] table).
    #[serde(default)]
    pub camera: Option<CameraConfig>,
    /// Objects.
    #[serde(default)]
    pub objects: Vec<ObjectFile>,
}

/// `[water]`: either a turbidity or explicit coefficients.
#[derive(Debug, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct WaterFile {
    /// Turbidity (0 clean pool, 1.5 turbid harbour).
    pub turbidity: Option<f64>,
    /// Explicit β^D, 1/m.
    pub beta_d_per_m: Option<[f64; 3]>,
    /// Explicit β^B, 1/m.
    pub beta_b_per_m: Option<[f64; 3]>,
    /// Explicit veiling light.
    pub veiling_light: Option<[f64; 3]>,
}

/// `[pool]`.
#[derive(Debug, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct PoolFile {
    /// Length, metres.
    pub length_m: Option<f64>,
    /// Width, metres.
    pub width_m: Option<f64>,
    /// Depth, metres.
    pub depth_m: Option<f64>,
}

/// `[arm]`.
#[derive(Debug, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct ArmPlacementFile {
    /// Base position in the world, metres.
    pub base_xyz_m: Option<[f64; 3]>,
    /// Base heading, radians.
    pub base_yaw_rad: Option<f64>,
}

/// One `[[objects]]` entry.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObjectFile {
    /// `fish`, `skeleton`, `sphere`, `box` or `mesh`.
    pub kind: String,
    /// Name (defaults to `kind-N`).
    pub name: Option<String>,
    /// Length for fish and skeleton, metres.
    pub length_m: Option<f64>,
    /// Radius for a sphere, metres.
    pub radius_m: Option<f64>,
    /// Size for a box, metres.
    pub size_m: Option<[f64; 3]>,
    /// Mesh file (OBJ or STL) for `mesh`.
    pub path: Option<String>,
    /// Scale applied to the mesh file (0.001 for millimetres).
    pub scale: Option<f64>,
    /// Position, metres (object frame origin; fish and skeletons rest on z = 0 of it).
    pub xyz_m: Option<[f64; 3]>,
    /// Heading about z, radians.
    pub yaw_rad: Option<f64>,
    /// Attach a motion-capture marker (fish and skeleton).
    pub marker: Option<bool>,
    /// Diffuse albedo override, linear RGB.
    pub albedo: Option<[f64; 3]>,
}

impl SceneFile {
    fn build(self, source: &str, base_dir: Option<&Path>) -> Result<Scene, SimError> {
        let cfg_err = |field: String, value: String, message: &str| SimError::Config {
            source_name: source.to_string(),
            field,
            value,
            message: message.to_string(),
            source: None,
        };
        let mut s = Scene::empty(self.name.as_deref().unwrap_or("custom"));
        if let Some(w) = self.water {
            if let Some(t) = w.turbidity {
                if !(t.is_finite() && (0.0..=10.0).contains(&t)) {
                    return Err(cfg_err(
                        "water.turbidity".into(),
                        t.to_string(),
                        "must be in [0, 10]",
                    ));
                }
                s.water = WaterOptics::with_turbidity(t);
            }
            if let Some(v) = w.beta_d_per_m {
                s.water.beta_d_per_m = v;
            }
            if let Some(v) = w.beta_b_per_m {
                s.water.beta_b_per_m = v;
            }
            if let Some(v) = w.veiling_light {
                s.water.veiling_light = v;
            }
            if let Some((name, v)) = s.water.invalid_field() {
                return Err(cfg_err(
                    format!("water.{name}"),
                    v.to_string(),
                    "must be finite and ≥ 0",
                ));
            }
        }
        if let Some(p) = self.pool {
            for (name, v, slot) in [
                ("length_m", p.length_m, &mut s.pool.length_m),
                ("width_m", p.width_m, &mut s.pool.width_m),
                ("depth_m", p.depth_m, &mut s.pool.depth_m),
            ] {
                if let Some(v) = v {
                    if !(v.is_finite() && v > 0.1 && v < 1000.0) {
                        return Err(cfg_err(
                            format!("pool.{name}"),
                            v.to_string(),
                            "must be in (0.1, 1000) m",
                        ));
                    }
                    *slot = v;
                }
            }
        }
        if let Some(a) = self.arm {
            let xyz = a.base_xyz_m.unwrap_or([0.0, 0.0, 0.01]);
            let yaw = a.base_yaw_rad.unwrap_or(0.0);
            if let Some(v) = xyz
                .iter()
                .chain(std::iter::once(&yaw))
                .find(|v| !v.is_finite())
            {
                return Err(cfg_err("arm".into(), v.to_string(), "must be finite"));
            }
            s.arm_base = Isometry3::new(Vector3::from(xyz), Vector3::z() * yaw);
        }
        if let Some(c) = self.camera {
            if let Some((field, value, reason)) = c.invalid_field() {
                return Err(cfg_err(format!("camera.{field}"), value, &reason));
            }
            s.camera = c;
        }
        for (i, o) in self.objects.into_iter().enumerate() {
            let field = |f: &str| format!("objects[{i}].{f}");
            let xyz = o.xyz_m.unwrap_or([0.6, 0.0, 0.0]);
            let yaw = o.yaw_rad.unwrap_or(0.0);
            if let Some(v) = xyz.iter().find(|v| !v.is_finite()) {
                return Err(cfg_err(field("xyz_m"), v.to_string(), "must be finite"));
            }
            if !yaw.is_finite() {
                return Err(cfg_err(field("yaw_rad"), yaw.to_string(), "must be finite"));
            }
            let name = o
                .name
                .clone()
                .unwrap_or_else(|| format!("{}-{}", o.kind, i + 1));
            let positive = |f: &str, v: Option<f64>, default: f64| -> Result<f64, SimError> {
                let v = v.unwrap_or(default);
                if v.is_finite() && v > 0.0 {
                    Ok(v)
                } else {
                    Err(cfg_err(
                        field(f),
                        v.to_string(),
                        "must be positive (zero-size objects are degenerate)",
                    ))
                }
            };
            match o.kind.as_str() {
                "fish" => {
                    let l = positive("length_m", o.length_m, 0.25)?;
                    s.add_fish(&name, l, xyz[0], xyz[1], yaw, o.marker.unwrap_or(true))?;
                }
                "skeleton" => {
                    let l = positive("length_m", o.length_m, 0.28)?;
                    s.add_skeleton(&name, l, xyz[0], xyz[1], yaw, o.marker.unwrap_or(true))?;
                }
                "sphere" | "box" | "mesh" => {
                    let mesh = match o.kind.as_str() {
                        "sphere" => {
                            TriMesh::uv_sphere(positive("radius_m", o.radius_m, 0.05)?, 24, 12)
                        }
                        "box" => {
                            let sz = o.size_m.unwrap_or([0.1; 3]);
                            for (k, v) in sz.iter().enumerate() {
                                if !(v.is_finite() && *v > 0.0) {
                                    return Err(cfg_err(
                                        field(&format!("size_m[{k}]")),
                                        v.to_string(),
                                        "must be positive (zero-size boxes are degenerate)",
                                    ));
                                }
                            }
                            TriMesh::cuboid(Vector3::from(sz))
                        }
                        _ => {
                            let Some(p) = o.path.as_deref() else {
                                return Err(cfg_err(
                                    field("path"),
                                    "(missing)".into(),
                                    "a mesh object needs a path",
                                ));
                            };
                            let scale = positive("scale", o.scale, 1.0)?;
                            let full = match base_dir {
                                Some(d) if Path::new(p).is_relative() => d.join(p),
                                _ => Path::new(p).to_path_buf(),
                            };
                            TriMesh::load(&full, scale).map_err(|e| SimError::Config {
                                source_name: source.to_string(),
                                field: field("path"),
                                value: p.to_string(),
                                message: e.to_string(),
                                source: Some(seagrasp_geometry::Cause::new(e)),
                            })?
                        }
                    };
                    let mut material = Material::matte([0.6, 0.55, 0.5]);
                    if let Some(a) = o.albedo {
                        material.albedo = a;
                    }
                    s.objects.push(SceneObject {
                        name,
                        class: ObjectClass::Other,
                        mesh: Arc::new(mesh),
                        material,
                        pose: Isometry3::new(Vector3::from(xyz), Vector3::z() * yaw),
                        markers: Vec::new(),
                        length_m: None,
                    });
                    continue;
                }
                other => {
                    return Err(cfg_err(
                        field("kind"),
                        other.to_string(),
                        "expected fish, skeleton, sphere, box or mesh",
                    ));
                }
            }
            if let Some(a) = o.albedo {
                if let Some(obj) = s.objects.last_mut() {
                    obj.material.albedo = a;
                }
            }
        }
        for (i, o) in s.objects.iter().enumerate() {
            if let Some(v) = o
                .material
                .albedo
                .iter()
                .find(|v| !(v.is_finite() && (0.0..=1.0).contains(*v)))
            {
                return Err(cfg_err(
                    format!("objects[{i}].albedo"),
                    v.to_string(),
                    "must be in [0, 1]",
                ));
            }
        }
        Ok(s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_builtin_loads() {
        for name in Scene::builtin_names() {
            let s = Scene::builtin(name).unwrap();
            for o in &s.objects {
                o.mesh.validate(&o.name).unwrap();
            }
        }
        let e = Scene::builtin("nope").unwrap_err().to_string();
        assert!(e.contains("nope") && e.contains("pool-fish"), "{e}");
    }

    #[test]
    fn toml_scene_parses_and_bad_fields_are_named() {
        let ok = r#"
name = "t"
[water]
turbidity = 0.4
[[objects]]
kind = "fish"
length_m = 0.3
xyz_m = [0.5, 0.1, 0.0]
[[objects]]
kind = "box"
size_m = [0.1, 0.2, 0.05]
"#;
        let s = Scene::from_toml_str(ok, "t.toml", None).unwrap();
        assert_eq!(s.objects.len(), 2);
        assert_eq!(s.objects[0].length_m, Some(0.3));
        assert_eq!(s.water, WaterOptics::with_turbidity(0.4));

        let cases = [
            ("[[objects]]\nkind = \"fish\"\nlength_m = \"long\"\n", "objects[0].length_m", "long"),
            ("[[objects]]\nlength_m = 0.2\n", "objects[0]", "kind"),
            ("[[objects]]\nkind = \"box\"\nsize_m = [0.1, 0.0, 0.1]\n", "objects[0].size_m[1]", "0"),
            ("[[objects]]\nkind = \"whale\"\n", "objects[0].kind", "whale"),
            ("[camera.model.intrinsics]\nwidth_px = -640\nheight_px = 480\nfx_px = 500.0\nfy_px = 500.0\ncx_px = 320.0\ncy_px = 240.0\n", "camera.model.intrinsics.width_px", "-640"),
            ("[camera.model.intrinsics]\nwidth_px = 0\nheight_px = 480\nfx_px = 500.0\nfy_px = 500.0\ncx_px = 320.0\ncy_px = 240.0\n", "camera.model.intrinsics.width_px", "0"),
            ("[water]\nturbidity = -1.0\n", "water.turbidity", "-1"),
            ("[pool]\nlength = 3.0\n", "pool", "length"),
        ];
        for (text, field, value) in cases {
            let e = Scene::from_toml_str(text, "bad.toml", None)
                .unwrap_err()
                .to_string();
            assert!(e.contains("bad.toml"), "{e}");
            assert!(e.contains(field), "expected field {field} in: {e}");
            assert!(e.contains(value), "expected value {value} in: {e}");
        }
    }
}

#[cfg(test)]
mod example_file {
    use super::*;

    #[test]
    fn shipped_example_scene_loads() {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/example.toml");
        let s = Scene::from_toml_file(&path).unwrap();
        assert_eq!(s.objects.len(), 3);
        assert_eq!(s.objects[0].class, ObjectClass::Fish);
        assert_eq!(s.objects[1].markers.len(), 0);
        assert!((s.camera.model.intrinsics.fx_px - 508.0).abs() < 1e-12);
    }
}
