//! Triangle meshes: primitives, the procedural fish and fish skeleton of paper 1's case
//! studies, the procedural amphora of paper 2's §5.3 grasp, and loading from OBJ and STL files.
//!
//! Meshes are in their object's frame, metres. The fish and the skeleton lie on the floor plane
//! `z = 0` of their frame, long axis along +x (head at +x), centred on the origin in x and y.
//! The amphora has its own frame (see [`TriMesh::amphora`]): toe tip at the origin, axis +x.

use crate::SimError;
use nalgebra::{Point3, Vector3};
use std::f64::consts::PI;
use std::path::Path;

/// An indexed triangle mesh with optional per-vertex normals (smooth shading where present).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct TriMesh {
    /// Vertex positions, metres.
    pub positions: Vec<Point3<f64>>,
    /// Counter-clockwise (outward-facing) vertex index triples.
    pub triangles: Vec<[u32; 3]>,
    /// Per-vertex unit normals, if the surface is smooth; flat face normals are used otherwise.
    pub normals: Option<Vec<Vector3<f64>>>,
}

/// An axis-aligned bounding box.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Aabb {
    /// Minimum corner.
    pub min: Point3<f64>,
    /// Maximum corner.
    pub max: Point3<f64>,
}

impl Aabb {
    /// Extent along each axis, metres.
    pub fn size(&self) -> Vector3<f64> {
        self.max - self.min
    }
}

impl TriMesh {
    /// Checks indices, finiteness and that the mesh has non-zero extent.
    ///
    /// # Errors
    /// [`SimError::InvalidMesh`] describing the first problem.
    pub fn validate(&self, name: &str) -> Result<(), SimError> {
        let bad = |reason: String| SimError::InvalidMesh {
            name: name.to_string(),
            reason,
        };
        if self.triangles.is_empty() {
            return Err(bad("mesh has no triangles".into()));
        }
        let n = self.positions.len();
        if let Some((i, t)) = self
            .triangles
            .iter()
            .enumerate()
            .find(|(_, t)| t.iter().any(|&k| k as usize >= n))
        {
            return Err(bad(format!(
                "triangle {i} references vertex {:?} but the mesh has {n} vertices",
                t
            )));
        }
        if let Some(i) = self
            .positions
            .iter()
            .position(|p| !p.coords.iter().all(|c| c.is_finite()))
        {
            return Err(bad(format!("vertex {i} is not finite")));
        }
        if let Some(normals) = &self.normals {
            if normals.len() != n {
                return Err(bad(format!("{} normals for {n} vertices", normals.len())));
            }
        }
        let size = self.aabb().size();
        if size.iter().filter(|&&s| s > 0.0).count() < 2 {
            return Err(bad(format!(
                "zero-size mesh: bounding box {:.3e} × {:.3e} × {:.3e} m",
                size.x, size.y, size.z
            )));
        }
        Ok(())
    }

    /// The axis-aligned bounding box (a degenerate box at the origin for an empty mesh).
    pub fn aabb(&self) -> Aabb {
        let mut min = Point3::new(f64::INFINITY, f64::INFINITY, f64::INFINITY);
        let mut max = Point3::new(f64::NEG_INFINITY, f64::NEG_INFINITY, f64::NEG_INFINITY);
        for p in &self.positions {
            min = min.inf(p);
            max = max.sup(p);
        }
        if self.positions.is_empty() {
            min = Point3::origin();
            max = Point3::origin();
        }
        Aabb { min, max }
    }

    /// Appends another mesh.
    pub fn append(&mut self, other: &TriMesh) {
        let offset = self.positions.len() as u32;
        // Keep smooth normals only if both sides have them.
        match (&mut self.normals, &other.normals) {
            (Some(a), Some(b)) => a.extend_from_slice(b),
            (Some(_), None) => self.normals = None,
            (None, Some(_)) if self.positions.is_empty() => self.normals = other.normals.clone(),
            _ => {}
        }
        self.positions.extend_from_slice(&other.positions);
        self.triangles.extend(
            other
                .triangles
                .iter()
                .map(|t| [t[0] + offset, t[1] + offset, t[2] + offset]),
        );
    }

    /// Applies a rigid transform (and rotates normals).
    pub fn transform(&mut self, pose: &nalgebra::Isometry3<f64>) {
        for p in &mut self.positions {
            *p = pose * *p;
        }
        if let Some(ns) = &mut self.normals {
            for n in ns {
                *n = pose.rotation * *n;
            }
        }
    }

    /// Scales all positions uniformly about the origin.
    pub fn scale(&mut self, s: f64) {
        for p in &mut self.positions {
            p.coords *= s;
        }
    }

    /// Outward unit normal of triangle `i` (zero for a degenerate triangle).
    pub fn face_normal(&self, i: usize) -> Vector3<f64> {
        let [a, b, c] = self.triangles[i].map(|k| self.positions[k as usize]);
        (b - a)
            .cross(&(c - a))
            .try_normalize(0.0)
            .unwrap_or_else(Vector3::zeros)
    }

    /// An axis-aligned box of the given full size centred on the origin (flat shaded).
    pub fn cuboid(size: Vector3<f64>) -> TriMesh {
        let h = size / 2.0;
        let positions = (0..8)
            .map(|i| {
                Point3::new(
                    if i & 1 == 0 { -h.x } else { h.x },
                    if i & 2 == 0 { -h.y } else { h.y },
                    if i & 4 == 0 { -h.z } else { h.z },
                )
            })
            .collect();
        let quads = [
            [0u32, 2, 3, 1], // -z
            [4, 5, 7, 6],    // +z
            [0, 1, 5, 4],    // -y
            [2, 6, 7, 3],    // +y
            [0, 4, 6, 2],    // -x
            [1, 3, 7, 5],    // +x
        ];
        let triangles = quads
            .iter()
            .flat_map(|q| [[q[0], q[1], q[2]], [q[0], q[2], q[3]]])
            .collect();
        TriMesh {
            positions,
            triangles,
            normals: None,
        }
    }

    /// A UV sphere of `radius` centred on the origin with smooth normals.
    pub fn uv_sphere(radius: f64, segments: u32, rings: u32) -> TriMesh {
        let segments = segments.max(3);
        let rings = rings.max(2);
        let mut positions = Vec::new();
        let mut normals = Vec::new();
        for r in 0..=rings {
            let phi = PI * f64::from(r) / f64::from(rings);
            for s in 0..=segments {
                let theta = 2.0 * PI * f64::from(s) / f64::from(segments);
                let n = Vector3::new(phi.sin() * theta.cos(), phi.sin() * theta.sin(), phi.cos());
                normals.push(n);
                positions.push(Point3::from(n * radius));
            }
        }
        let stride = segments + 1;
        let mut triangles = Vec::new();
        for r in 0..rings {
            for s in 0..segments {
                let a = r * stride + s;
                let b = a + stride;
                if r != 0 {
                    triangles.push([a, b, a + 1]);
                }
                if r != rings - 1 {
                    triangles.push([a + 1, b, b + 1]);
                }
            }
        }
        TriMesh {
            positions,
            triangles,
            normals: Some(normals),
        }
    }

    /// A flat, upward-facing (+z) rectangle centred on the origin in the z = 0 plane.
    pub fn quad(size_x: f64, size_y: f64) -> TriMesh {
        let (hx, hy) = (size_x / 2.0, size_y / 2.0);
        TriMesh {
            positions: vec![
                Point3::new(-hx, -hy, 0.0),
                Point3::new(hx, -hy, 0.0),
                Point3::new(hx, hy, 0.0),
                Point3::new(-hx, hy, 0.0),
            ],
            triangles: vec![[0, 1, 2], [0, 2, 3]],
            normals: None,
        }
    }

    /// A generalised tube along +x: for each station `(x, half_y, half_z)` an elliptic
    /// cross-section of `segments` vertices, capped at both ends, with smooth normals.
    fn loft(stations: &[(f64, f64, f64)], segments: u32) -> TriMesh {
        let mut positions = Vec::new();
        for &(x, hy, hz) in stations {
            for s in 0..segments {
                let t = 2.0 * PI * f64::from(s) / f64::from(segments);
                positions.push(Point3::new(x, hy * t.cos(), hz * t.sin()));
            }
        }
        let mut triangles = Vec::new();
        let n = stations.len() as u32;
        for i in 0..n.saturating_sub(1) {
            for s in 0..segments {
                let a = i * segments + s;
                let b = i * segments + (s + 1) % segments;
                let c = a + segments;
                let d = b + segments;
                triangles.push([a, b, d]);
                triangles.push([a, d, c]);
            }
        }
        // End caps as fans around centre vertices.
        if let (Some(first), Some(last)) = (stations.first(), stations.last()) {
            let c0 = positions.len() as u32;
            positions.push(Point3::new(first.0, 0.0, 0.0));
            let c1 = positions.len() as u32;
            positions.push(Point3::new(last.0, 0.0, 0.0));
            for s in 0..segments {
                let s1 = (s + 1) % segments;
                triangles.push([c0, s1, s]);
                let base = (n - 1) * segments;
                triangles.push([c1, base + s, base + s1]);
            }
        }
        let mut mesh = TriMesh {
            positions,
            triangles,
            normals: None,
        };
        mesh.normals = Some(mesh.vertex_normals());
        mesh
    }

    /// Area-weighted per-vertex normals.
    pub fn vertex_normals(&self) -> Vec<Vector3<f64>> {
        let mut normals = vec![Vector3::zeros(); self.positions.len()];
        for t in &self.triangles {
            let [a, b, c] = t.map(|k| self.positions[k as usize]);
            let n = (b - a).cross(&(c - a));
            for &k in t {
                normals[k as usize] += n;
            }
        }
        normals
            .into_iter()
            .map(|n| n.try_normalize(1e-300).unwrap_or_else(Vector3::z))
            .collect()
    }

    /// The procedural fish of case studies 1 and 2: a laterally compressed body lying on its
    /// side on the floor (body depth in the floor plane along y, thickness along z) with a
    /// forked tail fin at −x. Total length `length_m` (snout at +x/2, tail tip at −x/2).
    ///
    /// # Errors
    /// [`SimError::InvalidParameter`] for a non-positive or non-finite length.
    pub fn fish(length_m: f64) -> Result<TriMesh, SimError> {
        check_positive("fish length_m", length_m)?;
        let l = length_m;
        let body_len = 0.78 * l;
        let depth = 0.27 * l; // dorsal–ventral, lies along y
        let thick = 0.11 * l; // left–right, lies along z
        let head_x = l / 2.0;
        let n = 18;
        let stations: Vec<(f64, f64, f64)> = (0..=n)
            .map(|i| {
                let s = f64::from(i) / f64::from(n); // 0 at snout, 1 at tail base
                let profile = (PI * s.powf(0.75)).sin().max(0.0).powf(0.7);
                let taper = 0.12 + 0.88 * profile; // the peduncle keeps some thickness
                let x = head_x - s * body_len;
                let tail_taper = if s > 0.7 { 1.0 - (s - 0.7) * 1.6 } else { 1.0 };
                (
                    x,
                    (depth / 2.0 * taper * tail_taper).max(0.01 * l),
                    (thick / 2.0 * taper).max(0.01 * l),
                )
            })
            .collect();
        let mut mesh = Self::loft(&stations, 16);
        // Forked tail fin: a thin plate in the xy plane.
        let x0 = head_x - body_len + 0.02 * l;
        let x1 = -l / 2.0;
        let fin_half = 0.16 * l;
        let fin_t = 0.012 * l;
        let outline = [
            (x0, 0.04 * l),
            (x1, fin_half),
            (x1 + 0.07 * l, 0.0),
            (x1, -fin_half),
            (x0, -0.04 * l),
        ];
        let fin = extrude_polygon(&outline, fin_t);
        mesh.append(&smooth_copy(&fin));
        // Lift so the body rests on z = 0.
        let min_z = mesh.aabb().min.z;
        for p in &mut mesh.positions {
            p.z -= min_z;
        }
        Ok(mesh)
    }

    /// The procedural fish skeleton: a skull, a spine, paired ribs and tail-fin rays, all thin
    /// enough that the floor shows between them, as in the 3D-printed skeleton of paper 1
    /// Fig. 7. Total length `length_m`.
    ///
    /// # Errors
    /// [`SimError::InvalidParameter`] for a non-positive or non-finite length.
    pub fn fish_skeleton(length_m: f64) -> Result<TriMesh, SimError> {
        check_positive("fish_skeleton length_m", length_m)?;
        let l = length_m;
        let bone = 0.022 * l;
        let mut mesh = TriMesh {
            normals: Some(Vec::new()),
            ..Default::default()
        };
        // Skull: a flattened ellipsoid at the head.
        let mut skull = TriMesh::uv_sphere(1.0, 14, 8);
        for p in &mut skull.positions {
            p.x *= 0.10 * l;
            p.y *= 0.09 * l;
            p.z *= 0.035 * l;
            p.x += 0.38 * l;
        }
        skull.normals = Some(skull.vertex_normals());
        mesh.append(&skull);
        // Spine along x.
        let mut spine = TriMesh::cuboid(Vector3::new(0.72 * l, bone * 1.3, bone * 1.3));
        spine.transform(&nalgebra::Isometry3::translation(-0.02 * l, 0.0, 0.0));
        mesh.append(&smooth_copy(&spine));
        // Ribs: pairs, longest in the middle, slanted backwards.
        let ribs = 8;
        for i in 0..ribs {
            let s = (f64::from(i) + 0.5) / f64::from(ribs);
            let x = 0.26 * l - s * 0.5 * l;
            let len = 0.13 * l * (PI * (0.15 + 0.75 * s)).sin();
            for side in [-1.0f64, 1.0] {
                let mut rib = TriMesh::cuboid(Vector3::new(bone, len, bone));
                let pose = nalgebra::Isometry3::new(
                    Vector3::new(x - 0.2 * len * 0.5, side * len / 2.0, 0.0),
                    Vector3::new(0.0, 0.0, side * 0.2),
                );
                rib.transform(&pose);
                mesh.append(&smooth_copy(&rib));
            }
        }
        // Tail-fin rays.
        for k in -2..=2 {
            let ang = f64::from(k) * 0.28;
            let len = 0.14 * l;
            let mut ray = TriMesh::cuboid(Vector3::new(len, bone * 0.8, bone * 0.8));
            let pose = nalgebra::Isometry3::new(
                Vector3::new(
                    -0.38 * l - len / 2.0 * ang.cos(),
                    -len / 2.0 * ang.sin(),
                    0.0,
                ),
                Vector3::new(0.0, 0.0, ang),
            );
            ray.transform(&pose);
            mesh.append(&smooth_copy(&ray));
        }
        let min_z = mesh.aabb().min.z;
        for p in &mut mesh.positions {
            p.z -= min_z;
        }
        Ok(mesh)
    }

    /// The procedural Roman amphora (a Dressel 1-like profile, after Peacock & Williams,
    /// *Amphorae and the Roman economy*, 1986, class 4): a closed surface of revolution of the
    /// radius profile [`AMPHORA_PROFILE`] (pointed toe, ovoid body, sloping shoulder, long
    /// narrow neck, collared rim; the mouth is closed by a flat disc, since a scanner sees no
    /// deeper into it) plus two handles, swept tubes of radius [`AMPHORA_HANDLE_RADIUS_M`] along
    /// [`amphora_handle_path`], from the shoulder to the neck, in the object's x–y plane at ±y.
    ///
    /// Object frame: origin at the toe tip, axis of revolution along +x from the toe to the
    /// mouth (length [`AMPHORA_LENGTH_M`]), handles at +y and −y, metres. It is symmetric under
    /// a half turn about x and under the mirrors y → −y and z → −z. To lay it on its side on a
    /// floor `z = 0` with heading `yaw`, use the pose
    /// `Isometry3::new([x, y, AMPHORA_MAX_RADIUS_M], [0, 0, yaw])` (the belly touches the floor,
    /// the handles are horizontal). 36 segments around the axis, 10 around each handle: about
    /// 2,400 triangles, outward-facing, smooth normals.
    pub fn amphora() -> TriMesh {
        let mut mesh = revolve(&AMPHORA_PROFILE, 36);
        for side in [1.0, -1.0] {
            let path: Vec<(f64, f64)> = (0..=AMPHORA_HANDLE_STEPS)
                .map(|i| amphora_handle_path(f64::from(i) / f64::from(AMPHORA_HANDLE_STEPS)))
                .collect();
            let centres: Vec<Point3<f64>> = path
                .iter()
                .map(|&(x, rho)| Point3::new(x, side * rho, 0.0))
                .collect();
            mesh.append(&sweep_tube(&centres, AMPHORA_HANDLE_RADIUS_M, 10));
        }
        mesh
    }

    /// Loads a mesh from an OBJ or STL file (chosen by extension), scaled by `scale` (files
    /// have no units: 0.001 for millimetres).
    ///
    /// # Errors
    /// [`SimError::Io`] when the file cannot be read, [`SimError::MeshFormat`] when it cannot be
    /// parsed or has an unknown extension, [`SimError::InvalidMesh`] for an empty or zero-size
    /// mesh.
    pub fn load(path: &Path, scale: f64) -> Result<TriMesh, SimError> {
        check_positive("mesh scale", scale)?;
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase)
            .unwrap_or_default();
        let mut mesh = match ext.as_str() {
            "obj" => load_obj(path)?,
            "stl" => load_stl(path)?,
            _ => {
                return Err(SimError::MeshFormat {
                    path: path.display().to_string(),
                    message: format!("unknown mesh extension '{ext}' (expected .obj or .stl)"),
                    source: None,
                })
            }
        };
        mesh.scale(scale);
        mesh.validate(&path.display().to_string())?;
        Ok(mesh)
    }
}

/// Length of the procedural amphora from toe tip to rim, metres.
pub const AMPHORA_LENGTH_M: f64 = 0.70;
/// The amphora's largest body radius (at x = 0.33 m), metres: the height of its axis above the
/// floor when it lies on its side.
pub const AMPHORA_MAX_RADIUS_M: f64 = 0.135;
/// The amphora's neck radius (x = 0.57–0.65 m), metres.
pub const AMPHORA_NECK_RADIUS_M: f64 = 0.045;
/// Radius of the amphora's handle tubes, metres.
pub const AMPHORA_HANDLE_RADIUS_M: f64 = 0.012;
/// Steps along each handle's path.
const AMPHORA_HANDLE_STEPS: u32 = 24;

/// The amphora's radius profile `(x, r)`, metres, in its object frame (toe tip at x = 0,
/// mouth at x = [`AMPHORA_LENGTH_M`]); the surface is the piecewise-linear interpolation
/// revolved about x ([`amphora_radius`]). Toe 0–0.08 m, body 0.08–0.45 m (widest,
/// [`AMPHORA_MAX_RADIUS_M`], at 0.33 m), shoulder 0.45–0.57 m, neck 0.57–0.65 m (radius
/// [`AMPHORA_NECK_RADIUS_M`]), rim 0.65–0.70 m (radius 0.055 m). The last station closes the
/// mouth with a flat disc.
pub const AMPHORA_PROFILE: [(f64, f64); 20] = [
    (0.000, 0.000),
    (0.010, 0.012),
    (0.030, 0.022),
    (0.060, 0.026),
    (0.080, 0.030),
    (0.110, 0.055),
    (0.150, 0.085),
    (0.200, 0.110),
    (0.260, 0.128),
    (0.330, 0.135),
    (0.400, 0.133),
    (0.450, 0.125),
    (0.490, 0.105),
    (0.520, 0.075),
    (0.545, 0.052),
    (0.570, 0.045),
    (0.650, 0.045),
    (0.660, 0.055),
    (0.700, 0.055),
    (0.700, 0.000),
];

/// The amphora's body radius at `x_m` along its axis (linear interpolation of
/// [`AMPHORA_PROFILE`]; 0 outside the amphora), metres.
pub fn amphora_radius(x_m: f64) -> f64 {
    AMPHORA_PROFILE
        .windows(2)
        .find(|w| x_m >= w[0].0 && x_m <= w[1].0 && w[1].0 > w[0].0)
        .map_or(0.0, |w| {
            let t = (x_m - w[0].0) / (w[1].0 - w[0].0);
            w[0].1 + t * (w[1].1 - w[0].1)
        })
}

/// The centre line of the amphora's handles as `(x, ρ)` at `t ∈ [0, 1]`, metres: a cubic
/// Bézier curve from inside the shoulder (x = 0.44 m, ρ = 0.115 m) out to ρ ≈ 0.14 m and back
/// into the foot of the neck (x = 0.555 m, ρ = 0.04 m), ρ being the distance from the axis in
/// the handle's plane (the object's x–y plane, at +y and −y). The neck above it
/// (x = 0.57–0.65 m) stays clear for a claw.
pub fn amphora_handle_path(t: f64) -> (f64, f64) {
    let p = [(0.44, 0.115), (0.50, 0.15), (0.565, 0.125), (0.555, 0.040)];
    let u = 1.0 - t;
    let b = [u * u * u, 3.0 * u * u * t, 3.0 * u * t * t, t * t * t];
    p.iter().zip(b).fold((0.0, 0.0), |(x, r), (&(px, pr), w)| {
        (x + w * px, r + w * pr)
    })
}

/// The closed surface of revolution about x of a profile `(x, r)` whose first and last
/// stations have r = 0 (toe apex, flat end disc) and the others r > 0, with `segments`
/// vertices per ring and smooth normals (the flat end disc keeps its own vertices).
fn revolve(profile: &[(f64, f64)], segments: u32) -> TriMesh {
    let rings: Vec<(f64, f64)> = profile.iter().copied().filter(|s| s.1 > 0.0).collect();
    let ring = |x: f64, r: f64| {
        (0..segments).map(move |s| {
            let t = 2.0 * PI * f64::from(s) / f64::from(segments);
            Point3::new(x, r * t.cos(), r * t.sin())
        })
    };
    let mut positions: Vec<Point3<f64>> = rings.iter().flat_map(|&(x, r)| ring(x, r)).collect();
    let mut triangles = Vec::new();
    let n = rings.len() as u32;
    for i in 0..n.saturating_sub(1) {
        for s in 0..segments {
            let a = i * segments + s;
            let b = i * segments + (s + 1) % segments;
            triangles.push([a, b, b + segments]);
            triangles.push([a, b + segments, a + segments]);
        }
    }
    let apex = positions.len() as u32;
    positions.push(Point3::new(profile.first().map_or(0.0, |p| p.0), 0.0, 0.0));
    for s in 0..segments {
        triangles.push([apex, (s + 1) % segments, s]);
    }
    let mut mesh = TriMesh {
        positions,
        triangles,
        normals: None,
    };
    mesh.normals = Some(mesh.vertex_normals());
    // The flat end disc, with its own (flat-normal) vertices.
    if let (Some(&(x, r)), Some(last)) = (rings.last(), profile.last()) {
        let mut disc = TriMesh {
            positions: ring(x, r).collect(),
            ..Default::default()
        };
        let c = segments;
        disc.positions.push(Point3::new(last.0, 0.0, 0.0));
        disc.triangles = (0..segments).map(|s| [c, s, (s + 1) % segments]).collect();
        disc.normals = Some(vec![Vector3::x(); disc.positions.len()]);
        mesh.append(&disc);
    }
    mesh
}

/// A closed tube of `radius` swept along the polyline `centres` (rotation-minimising frames,
/// Wang et al. 2008's double reflection reduced to one projection per step), capped with flat
/// discs, smooth normals.
fn sweep_tube(centres: &[Point3<f64>], radius: f64, segments: u32) -> TriMesh {
    let n = centres.len();
    let tangent = |i: usize| {
        let (a, b) = (centres[i.saturating_sub(1)], centres[(i + 1).min(n - 1)]);
        (b - a).try_normalize(0.0).unwrap_or_else(Vector3::x)
    };
    let mut positions = Vec::new();
    let t0 = tangent(0);
    let seed = if t0.z.abs() < 0.9 {
        Vector3::z()
    } else {
        Vector3::x()
    };
    let mut u = (seed - t0 * t0.dot(&seed)).normalize();
    for (i, centre) in centres.iter().enumerate() {
        let t = tangent(i);
        u = (u - t * t.dot(&u)).try_normalize(0.0).unwrap_or(u);
        let v = t.cross(&u); // u × v = t: the ring winds as `revolve`'s.
        for s in 0..segments {
            let a = 2.0 * PI * f64::from(s) / f64::from(segments);
            positions.push(centre + radius * (u * a.cos() + v * a.sin()));
        }
    }
    let mut triangles = Vec::new();
    for i in 0..(n as u32).saturating_sub(1) {
        for s in 0..segments {
            let a = i * segments + s;
            let b = i * segments + (s + 1) % segments;
            triangles.push([a, b, b + segments]);
            triangles.push([a, b + segments, a + segments]);
        }
    }
    let c0 = positions.len() as u32;
    positions.push(centres[0]);
    let c1 = positions.len() as u32;
    positions.push(centres[n - 1]);
    let last = (n as u32 - 1) * segments;
    for s in 0..segments {
        let s1 = (s + 1) % segments;
        triangles.push([c0, s1, s]);
        triangles.push([c1, last + s, last + s1]);
    }
    let mut mesh = TriMesh {
        positions,
        triangles,
        normals: None,
    };
    mesh.normals = Some(mesh.vertex_normals());
    mesh
}

fn check_positive(name: &'static str, value: f64) -> Result<(), SimError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(SimError::InvalidParameter {
            name: name.to_string(),
            value: value.to_string(),
            reason: "must be positive and finite".into(),
        })
    }
}

/// A copy of a flat-shaded mesh with per-vertex normals, so it can join a smooth mesh.
fn smooth_copy(mesh: &TriMesh) -> TriMesh {
    // Split vertices per face so flat faces stay flat in a smooth-normal mesh.
    let mut out = TriMesh {
        positions: Vec::with_capacity(mesh.triangles.len() * 3),
        triangles: Vec::with_capacity(mesh.triangles.len()),
        normals: Some(Vec::with_capacity(mesh.triangles.len() * 3)),
    };
    for (i, t) in mesh.triangles.iter().enumerate() {
        let n = mesh.face_normal(i);
        let base = out.positions.len() as u32;
        for &k in t {
            out.positions.push(mesh.positions[k as usize]);
            if let Some(ns) = &mut out.normals {
                ns.push(n);
            }
        }
        out.triangles.push([base, base + 1, base + 2]);
    }
    out
}

/// Extrudes a simple polygon in the xy plane (listed counter-clockwise or clockwise) to a slab
/// of thickness `t` centred on z = 0 (fan triangulation: the polygon must be star-shaped
/// about its first vertex's neighbourhood, as the fin outline is).
fn extrude_polygon(outline: &[(f64, f64)], t: f64) -> TriMesh {
    let n = outline.len() as u32;
    let mut positions = Vec::new();
    for &(x, y) in outline {
        positions.push(Point3::new(x, y, -t / 2.0));
    }
    for &(x, y) in outline {
        positions.push(Point3::new(x, y, t / 2.0));
    }
    // Orientation: make the top face point up.
    let area: f64 = (0..outline.len())
        .map(|i| {
            let (x0, y0) = outline[i];
            let (x1, y1) = outline[(i + 1) % outline.len()];
            x0 * y1 - x1 * y0
        })
        .sum();
    let ccw = area > 0.0;
    let mut triangles = Vec::new();
    // Fan from the centroid-like vertex: use a centre vertex for robustness.
    let (cx, cy) = outline
        .iter()
        .fold((0.0, 0.0), |(a, b), &(x, y)| (a + x, b + y));
    let (cx, cy) = (cx / f64::from(n), cy / f64::from(n));
    let cb = positions.len() as u32;
    positions.push(Point3::new(cx, cy, -t / 2.0));
    let ct = positions.len() as u32;
    positions.push(Point3::new(cx, cy, t / 2.0));
    for i in 0..n {
        let j = (i + 1) % n;
        if ccw {
            triangles.push([ct, n + i, n + j]);
            triangles.push([cb, j, i]);
            triangles.push([i, j, n + j]);
            triangles.push([i, n + j, n + i]);
        } else {
            triangles.push([ct, n + j, n + i]);
            triangles.push([cb, i, j]);
            triangles.push([j, i, n + i]);
            triangles.push([j, n + i, n + j]);
        }
    }
    TriMesh {
        positions,
        triangles,
        normals: None,
    }
}

fn load_obj(path: &Path) -> Result<TriMesh, SimError> {
    let opts = tobj::LoadOptions {
        triangulate: true,
        single_index: true,
        ..Default::default()
    };
    let (models, _materials) = tobj::load_obj(path, &opts).map_err(|e| SimError::MeshFormat {
        path: path.display().to_string(),
        message: e.to_string(),
        source: Some(seagrasp_geometry::Cause::new(e)),
    })?;
    let mut mesh = TriMesh::default();
    for m in models {
        let pos = &m.mesh.positions;
        let part = TriMesh {
            positions: pos
                .chunks_exact(3)
                .map(|c| Point3::new(f64::from(c[0]), f64::from(c[1]), f64::from(c[2])))
                .collect(),
            triangles: m
                .mesh
                .indices
                .chunks_exact(3)
                .map(|c| [c[0], c[1], c[2]])
                .collect(),
            normals: None,
        };
        mesh.append(&part);
    }
    Ok(mesh)
}

fn load_stl(path: &Path) -> Result<TriMesh, SimError> {
    let mut file = std::fs::File::open(path).map_err(|e| SimError::Io {
        path: path.display().to_string(),
        source: seagrasp_geometry::Cause::new(e),
    })?;
    let stl = stl_io::read_stl(&mut file).map_err(|e| SimError::MeshFormat {
        path: path.display().to_string(),
        message: e.to_string(),
        source: Some(seagrasp_geometry::Cause::new(e)),
    })?;
    let positions = stl
        .vertices
        .iter()
        .map(|v| Point3::new(f64::from(v[0]), f64::from(v[1]), f64::from(v[2])))
        .collect();
    let mut triangles = Vec::with_capacity(stl.faces.len());
    for f in &stl.faces {
        let idx: Result<Vec<u32>, _> = f.vertices.iter().map(|&v| u32::try_from(v)).collect();
        let idx = idx.map_err(|_| SimError::MeshFormat {
            path: path.display().to_string(),
            message: "vertex index exceeds u32".into(),
            source: None,
        })?;
        triangles.push([idx[0], idx[1], idx[2]]);
    }
    Ok(TriMesh {
        positions,
        triangles,
        normals: None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Signed volume by the divergence theorem: Σ a · (b × c) / 6 over the triangles.
    fn mesh_volume(m: &TriMesh) -> f64 {
        m.triangles
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|k| m.positions[k as usize].coords);
                a.dot(&b.cross(&c)) / 6.0
            })
            .sum()
    }

    /// Each undirected edge is used exactly twice, once in each direction: closed, oriented.
    fn assert_closed(m: &TriMesh) {
        let mut edges = std::collections::HashMap::new();
        for t in &m.triangles {
            for k in 0..3 {
                let (a, b) = (t[k], t[(k + 1) % 3]);
                *edges.entry((a, b)).or_insert(0) += 1;
            }
        }
        // Vertices are not shared between the end disc and the side: weld by position.
        let key = |i: u32| {
            let p = m.positions[i as usize];
            [p.x, p.y, p.z].map(|c| (c * 1e9).round() as i64)
        };
        let mut welded = std::collections::HashMap::new();
        for (&(a, b), &c) in &edges {
            *welded.entry((key(a), key(b))).or_insert(0) += c;
        }
        for (&(a, b), &c) in &welded {
            assert_eq!(c, 1, "edge {a:?}→{b:?} used {c} times");
            assert_eq!(
                welded.get(&(b, a)),
                Some(&1),
                "edge {a:?}→{b:?} has no twin"
            );
        }
    }

    #[test]
    fn amphora_is_closed_and_its_volume_is_the_profiles() {
        let m = TriMesh::amphora();
        m.validate("amphora").unwrap();
        assert!(m.triangles.len() <= 4000, "{} triangles", m.triangles.len());
        assert_closed(&m);
        let b = m.aabb();
        assert!((b.max.x - AMPHORA_LENGTH_M).abs() < 1e-12 && b.min.x.abs() < 1e-12);
        assert!((b.max.z - AMPHORA_MAX_RADIUS_M).abs() < 1e-3, "{}", b.max.z);
        // Solid of revolution: π ∫ r² dx over the piecewise-linear profile, each piece a frustum.
        let body: f64 = AMPHORA_PROFILE
            .windows(2)
            .map(|w| {
                let ((x0, r0), (x1, r1)) = (w[0], w[1]);
                PI * (x1 - x0) * (r0 * r0 + r0 * r1 + r1 * r1) / 3.0
            })
            .sum();
        let arc: f64 = (0..AMPHORA_HANDLE_STEPS)
            .map(|i| {
                let f =
                    |i: u32| amphora_handle_path(f64::from(i) / f64::from(AMPHORA_HANDLE_STEPS));
                let ((x0, r0), (x1, r1)) = (f(i), f(i + 1));
                (x1 - x0).hypot(r1 - r0)
            })
            .sum();
        // The handles are separate closed tubes: their volume adds, overlap included.
        let handles = 2.0 * PI * AMPHORA_HANDLE_RADIUS_M.powi(2) * arc;
        let v = mesh_volume(&m);
        let expected = body + handles;
        assert!(
            (v / expected - 1.0).abs() < 0.02,
            "mesh {v:.6} m³ vs profile {expected:.6} m³"
        );
        // The profile function interpolates the table.
        assert!((amphora_radius(0.33) - AMPHORA_MAX_RADIUS_M).abs() < 1e-12);
        assert!((amphora_radius(0.60) - AMPHORA_NECK_RADIUS_M).abs() < 1e-12);
        assert_eq!(amphora_radius(-0.1), 0.0);
        assert_eq!(amphora_radius(0.8), 0.0);
    }

    #[test]
    fn fish_has_requested_length_and_rests_on_floor() {
        for l in [0.15, 0.3] {
            let m = TriMesh::fish(l).unwrap();
            m.validate("fish").unwrap();
            let b = m.aabb();
            assert!((b.size().x - l).abs() < 1e-9, "length {}", b.size().x);
            assert!(b.min.z.abs() < 1e-12);
            // Body depth ≈ 0.27 L, fin span 0.32 L: the wider of the two sets the y extent.
            assert!((b.size().y - 0.32 * l).abs() < 0.01 * l);
        }
        assert!(TriMesh::fish(0.0).is_err());
        assert!(TriMesh::fish(f64::NAN).is_err());
    }

    #[test]
    fn skeleton_scales_with_length() {
        let a = TriMesh::fish_skeleton(0.2).unwrap().aabb().size();
        let b = TriMesh::fish_skeleton(0.4).unwrap().aabb().size();
        assert!((b.x / a.x - 2.0).abs() < 1e-9);
        assert!((b.y / a.y - 2.0).abs() < 1e-9);
    }

    #[test]
    fn sphere_vertices_are_on_the_sphere_and_faces_point_out() {
        let s = TriMesh::uv_sphere(0.5, 16, 8);
        s.validate("sphere").unwrap();
        for p in &s.positions {
            assert!((p.coords.norm() - 0.5).abs() < 1e-12);
        }
        for i in 0..s.triangles.len() {
            let c = s.triangles[i]
                .iter()
                .fold(Vector3::zeros(), |a, &k| a + s.positions[k as usize].coords);
            assert!(s.face_normal(i).dot(&c) > 0.0, "face {i} points inwards");
        }
    }

    #[test]
    fn cuboid_faces_point_out() {
        let c = TriMesh::cuboid(Vector3::new(1.0, 2.0, 3.0));
        for i in 0..c.triangles.len() {
            let centre = c.triangles[i]
                .iter()
                .fold(Vector3::zeros(), |a, &k| a + c.positions[k as usize].coords);
            assert!(c.face_normal(i).dot(&centre) > 0.0);
        }
    }

    #[test]
    fn obj_and_stl_round_trip_a_tetrahedron() {
        let dir = std::env::temp_dir().join(format!("seagrasp-mesh-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let obj = dir.join("tet.obj");
        std::fs::write(
            &obj,
            "v 0 0 0\nv 100 0 0\nv 0 100 0\nv 0 0 100\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n",
        )
        .unwrap();
        let m = TriMesh::load(&obj, 0.001).unwrap();
        assert_eq!(m.triangles.len(), 4);
        assert!((m.aabb().size().x - 0.1).abs() < 1e-9);
        let stl = dir.join("tet.stl");
        let tris: Vec<stl_io::Triangle> = m
            .triangles
            .iter()
            .map(|t| {
                let v = t.map(|k| {
                    let p = m.positions[k as usize];
                    stl_io::Vertex::new([p.x as f32, p.y as f32, p.z as f32])
                });
                stl_io::Triangle {
                    normal: stl_io::Normal::new([0.0, 0.0, 1.0]),
                    vertices: v,
                }
            })
            .collect();
        let mut f = std::fs::File::create(&stl).unwrap();
        stl_io::write_stl(&mut f, tris.iter()).unwrap();
        drop(f);
        let s = TriMesh::load(&stl, 1.0).unwrap();
        assert_eq!(s.triangles.len(), 4);
        assert!((s.aabb().size().z - 0.1).abs() < 1e-6);
        // Bad inputs name the file.
        let bad = dir.join("bad.obj");
        std::fs::write(&bad, "v 0 0 0\n").unwrap();
        let e = TriMesh::load(&bad, 1.0).unwrap_err().to_string();
        assert!(e.contains("bad.obj"), "{e}");
        let flat = dir.join("flat.obj");
        std::fs::write(&flat, "v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\n").unwrap();
        let e = TriMesh::load(&flat, 1.0).unwrap_err().to_string();
        assert!(e.contains("zero-size"), "{e}");
        assert!(TriMesh::load(&dir.join("x.ply"), 1.0).is_err());
        assert!(TriMesh::load(&dir.join("missing.stl"), 1.0).is_err());
        std::fs::remove_dir_all(&dir).ok();
    }
}
