//! Ray casting against a scene: the laser scanner's light and its camera's lines of sight.
//!
//! The rasteriser ([`crate::render`]) answers "what does each pixel see"; the scanner needs
//! "where does this one ray land" for a few thousand arbitrary rays per frame. Objects are
//! world-space triangle lists behind an axis-aligned box test (Möller–Trumbore per triangle;
//! both primitives are `seagrasp_geometry::raycast`), markers are exact spheres and the pool
//! is the inside of its box. No BVH: the scenes have at most a few thousand triangles, and a
//! BVH crate (parry) would be the heaviest dependency of the simulator for no measurable gain
//! here; each object's triangles are grouped in runs of [`CHUNK`] consecutive triangles (the
//! meshes are built row by row, so a run is compact) behind their own box, one level below the
//! object's box. Moving bodies the scanner sees (a robot arm's links) are capsules, replaced
//! whenever they move ([`SceneRaycaster::set_capsules`]).

use crate::scene::{Material, Scene};
use nalgebra::{Point3, Vector3};
use seagrasp_geometry::{ray_hits_aabb, ray_triangle, Ray};

/// Where a ray lands.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hit {
    /// Distance along the ray, metres.
    pub t_m: f64,
    /// World point.
    pub point: Point3<f64>,
    /// Unit surface normal, facing the incoming ray.
    pub normal: Vector3<f64>,
    /// Diffuse albedo, linear R, G, B.
    pub albedo: [f64; 3],
}

/// Triangles per box below an object's box.
pub const CHUNK: usize = 32;

#[derive(Debug, Clone)]
struct Body {
    tris: Vec<[Point3<f64>; 3]>,
    /// Boxes of the runs of [`CHUNK`] triangles, in order.
    chunks: Vec<(Point3<f64>, Point3<f64>)>,
    min: Point3<f64>,
    max: Point3<f64>,
    material: Material,
}

/// A moving body as the ray caster sees it: the capsule of radius `radius_m` around the segment
/// `a`–`b` (world frame).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Capsule {
    /// One end of the axis.
    pub a: Point3<f64>,
    /// The other end.
    pub b: Point3<f64>,
    /// Radius, metres.
    pub radius_m: f64,
    /// Surface.
    pub material: Material,
}

fn bounds(points: impl Iterator<Item = Point3<f64>>) -> (Point3<f64>, Point3<f64>) {
    let mut min = Point3::new(f64::INFINITY, f64::INFINITY, f64::INFINITY);
    let mut max = Point3::new(f64::NEG_INFINITY, f64::NEG_INFINITY, f64::NEG_INFINITY);
    for p in points {
        min = min.inf(&p);
        max = max.sup(&p);
    }
    (min, max)
}

/// The smallest `t > t_min` where the ray `o + t d` (unit `d`) meets the sphere `(c, r)`.
fn ray_sphere(
    o: &Point3<f64>,
    d: &Vector3<f64>,
    c: &Point3<f64>,
    r: f64,
    t_min: f64,
) -> Option<f64> {
    let oc = o - c;
    let bq = oc.dot(d);
    let disc = bq * bq - (oc.norm_squared() - r * r);
    if disc < 0.0 {
        return None;
    }
    let sq = disc.sqrt();
    [-bq - sq, -bq + sq].into_iter().find(|t| *t > t_min)
}

/// The first entry of the ray `o + t d` (unit `d`) into the capsule beyond `t_min`, with the
/// outward normal there: the cylinder's side between the ends, else the end spheres.
fn ray_capsule(
    o: &Point3<f64>,
    d: &Vector3<f64>,
    cap: &Capsule,
    t_min: f64,
) -> Option<(f64, Vector3<f64>)> {
    let axis = cap.b - cap.a;
    let len2 = axis.norm_squared();
    let r = cap.radius_m;
    let mut best: Option<(f64, Vector3<f64>)> = None;
    if len2 > 1e-18 {
        // Side: |(o + t d − a) × u|² = r² with u the unit axis.
        let u = axis / len2.sqrt();
        let oa = o - cap.a;
        let dp = d - u * d.dot(&u);
        let op = oa - u * oa.dot(&u);
        let qa = dp.norm_squared();
        let qb = dp.dot(&op);
        let qc = op.norm_squared() - r * r;
        let disc = qb * qb - qa * qc;
        if qa > 1e-18 && disc >= 0.0 {
            let sq = disc.sqrt();
            for t in [(-qb - sq) / qa, (-qb + sq) / qa] {
                if t <= t_min {
                    continue;
                }
                let p = o + d * t;
                let s = (p - cap.a).dot(&u);
                if s >= 0.0 && s * s <= len2 {
                    let n = (p - (cap.a + u * s)) / r;
                    best = Some((t, n));
                    break;
                }
            }
        }
    }
    for c in [cap.a, cap.b] {
        if let Some(t) = ray_sphere(o, d, &c, r, t_min) {
            if best.is_none_or(|(bt, _)| t < bt) {
                best = Some((t, (o + d * t - c) / r));
            }
        }
    }
    best
}

/// A scene prepared for ray casting (immutable, `Sync`).
#[derive(Debug, Clone)]
pub struct SceneRaycaster {
    bodies: Vec<Body>,
    capsules: Vec<Capsule>,
    spheres: Vec<(Point3<f64>, f64, Material)>,
    pool_min: Point3<f64>,
    pool_max: Point3<f64>,
    floor: Material,
    walls: Material,
}

fn albedo_at(m: &Material, p: &Point3<f64>) -> [f64; 3] {
    match m.checker {
        Some((a2, tile)) if tile > 0.0 => {
            let parity = (p.x / tile).floor() as i64 + (p.y / tile).floor() as i64;
            if parity & 1 == 0 {
                m.albedo
            } else {
                a2
            }
        }
        _ => m.albedo,
    }
}

impl SceneRaycaster {
    /// Prepares `scene`.
    pub fn new(scene: &Scene) -> Self {
        let bodies = scene
            .objects
            .iter()
            .map(|o| {
                let tris: Vec<[Point3<f64>; 3]> = o
                    .mesh
                    .triangles
                    .iter()
                    .map(|t| t.map(|k| o.pose * o.mesh.positions[k as usize]))
                    .collect();
                let (min, max) = bounds(tris.iter().flatten().copied());
                let chunks = tris
                    .chunks(CHUNK)
                    .map(|c| bounds(c.iter().flatten().copied()))
                    .collect();
                Body {
                    tris,
                    chunks,
                    min,
                    max,
                    material: o.material,
                }
            })
            .collect();
        let spheres = scene
            .objects
            .iter()
            .flat_map(|o| {
                o.markers.iter().map(move |m| {
                    (
                        o.pose * Point3::from(m.offset_m),
                        m.radius_m,
                        Material::silver(),
                    )
                })
            })
            .collect();
        let p = &scene.pool;
        Self {
            bodies,
            capsules: Vec::new(),
            spheres,
            pool_min: Point3::new(p.centre_x_m - p.length_m / 2.0, -p.width_m / 2.0, 0.0),
            pool_max: Point3::new(p.centre_x_m + p.length_m / 2.0, p.width_m / 2.0, p.depth_m),
            floor: p.floor,
            walls: p.walls,
        }
    }

    /// Replaces the moving bodies (capsules, world frame): a robot's links where they are now.
    pub fn set_capsules(&mut self, capsules: Vec<Capsule>) {
        self.capsules = capsules;
    }

    /// The moving bodies.
    pub fn capsules(&self) -> &[Capsule] {
        &self.capsules
    }

    /// The nearest surface the ray meets beyond `t_min_m`, if any (the water surface absorbs).
    pub fn cast(&self, ray: &Ray, t_min_m: f64) -> Option<Hit> {
        let o = ray.origin;
        let d = ray.direction.into_inner();
        let inv = Vector3::new(1.0 / d.x, 1.0 / d.y, 1.0 / d.z);
        let mut best_t = f64::INFINITY;
        let mut best_tri: Option<(&[Point3<f64>; 3], Material)> = None;
        for b in &self.bodies {
            if !ray_hits_aabb(&o, &d, &b.min, &b.max, best_t) {
                continue;
            }
            for (tris, (lo, hi)) in b.tris.chunks(CHUNK).zip(&b.chunks) {
                if !ray_hits_aabb(&o, &d, lo, hi, best_t) {
                    continue;
                }
                for tri in tris {
                    if let Some(h) = ray_triangle(&o, &d, &tri[0], &tri[1], &tri[2]) {
                        if h.t > t_min_m && h.t < best_t {
                            best_t = h.t;
                            best_tri = Some((tri, b.material));
                        }
                    }
                }
            }
        }
        let mut best: Option<(Vector3<f64>, Material)> = best_tri.map(|(tri, m)| {
            let n = (tri[1] - tri[0]).cross(&(tri[2] - tri[0])).normalize();
            (n, m)
        });
        for (c, r, m) in &self.spheres {
            if let Some(t) = ray_sphere(&o, &d, c, *r, t_min_m) {
                if t < best_t {
                    best_t = t;
                    best = Some(((o + d * t - c) / *r, *m));
                }
            }
        }
        for cap in &self.capsules {
            if let Some((t, n)) = ray_capsule(&o, &d, cap, t_min_m) {
                if t < best_t {
                    best_t = t;
                    best = Some((n, cap.material));
                }
            }
        }
        // The pool: the far side of its box, from inside.
        let mut wall_t = f64::INFINITY;
        let mut wall_axis = (0usize, 0.0f64);
        for axis in 0..3 {
            if d[axis] == 0.0 {
                continue;
            }
            let bound = if d[axis] > 0.0 {
                self.pool_max[axis]
            } else {
                self.pool_min[axis]
            };
            let t = (bound - o[axis]) * inv[axis];
            if t > t_min_m && t < wall_t {
                wall_t = t;
                wall_axis = (axis, -d[axis].signum());
            }
        }
        if wall_t < best_t {
            let (axis, sign) = wall_axis;
            if axis == 2 && sign < 0.0 {
                return None; // the water surface
            }
            let mut n = Vector3::zeros();
            n[axis] = sign;
            let material = if axis == 2 { self.floor } else { self.walls };
            let point = o + d * wall_t;
            return Some(Hit {
                t_m: wall_t,
                point,
                normal: n,
                albedo: albedo_at(&material, &point),
            });
        }
        let (n, m) = best?;
        let point = o + d * best_t;
        let n = if n.dot(&d) > 0.0 { -n } else { n };
        Some(Hit {
            t_m: best_t,
            point,
            normal: n,
            albedo: albedo_at(&m, &point),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::TriMesh;
    use crate::scene::{ObjectClass, SceneObject};
    use nalgebra::Isometry3;
    use std::sync::Arc;

    #[test]
    fn hits_box_top_then_floor() {
        let mut s = Scene::empty("t");
        s.objects.push(SceneObject {
            name: "box".into(),
            class: ObjectClass::Other,
            mesh: Arc::new(TriMesh::cuboid(Vector3::new(0.2, 0.2, 0.1))),
            material: Material::matte([0.5; 3]),
            pose: Isometry3::translation(1.0, 0.0, 0.05),
            markers: vec![],
            length_m: None,
        });
        let rc = SceneRaycaster::new(&s);
        let down = Ray::new(Point3::new(1.05, 0.02, 1.0), -Vector3::z()).unwrap();
        let h = rc.cast(&down, 0.0).unwrap();
        assert!((h.t_m - 0.9).abs() < 1e-12 && (h.normal - Vector3::z()).norm() < 1e-12);
        let beside = Ray::new(Point3::new(1.5, 0.0, 1.0), -Vector3::z()).unwrap();
        let h = rc.cast(&beside, 0.0).unwrap();
        assert!((h.t_m - 1.0).abs() < 1e-12 && h.point.z.abs() < 1e-12);
        // Upwards: the water surface absorbs.
        let up = Ray::new(Point3::new(1.5, 0.0, 1.0), Vector3::z()).unwrap();
        assert!(rc.cast(&up, 0.0).is_none());
    }

    #[test]
    fn capsule_side_and_caps() {
        let mut rc = SceneRaycaster::new(&Scene::empty("t"));
        rc.set_capsules(vec![Capsule {
            a: Point3::new(1.0, -0.5, 0.5),
            b: Point3::new(1.0, 0.5, 0.5),
            radius_m: 0.1,
            material: Material::matte([0.5; 3]),
        }]);
        // Straight down onto the side: hits at z = 0.6 with the normal up.
        let h = rc
            .cast(
                &Ray::new(Point3::new(1.0, 0.2, 1.0), -Vector3::z()).unwrap(),
                0.0,
            )
            .unwrap();
        assert!((h.t_m - 0.4).abs() < 1e-12 && (h.normal - Vector3::z()).norm() < 1e-12);
        // Along the axis from beyond b: the end sphere at y = 0.6.
        let h = rc
            .cast(
                &Ray::new(Point3::new(1.0, 2.0, 0.5), -Vector3::y()).unwrap(),
                0.0,
            )
            .unwrap();
        assert!((h.t_m - 1.4).abs() < 1e-12 && (h.normal - Vector3::y()).norm() < 1e-12);
        // Off the side by a ray at 45° (hand-derived: enters where |(x − 1, z − 0.5)| = 0.1).
        let d = Vector3::new(1.0, 0.0, -1.0).normalize();
        let h = rc
            .cast(&Ray::new(Point3::new(0.5, 0.0, 1.0), d).unwrap(), 0.0)
            .unwrap();
        let radial = ((h.point.x - 1.0).powi(2) + (h.point.z - 0.5).powi(2)).sqrt();
        assert!((radial - 0.1).abs() < 1e-12);
        // A ray past it reaches the floor.
        let h = rc
            .cast(
                &Ray::new(Point3::new(2.0, 0.0, 1.0), -Vector3::z()).unwrap(),
                0.0,
            )
            .unwrap();
        assert!(h.point.z.abs() < 1e-12);
    }

    #[test]
    fn chunked_boxes_find_the_same_hits_as_the_plain_loop() {
        let mut s = Scene::empty("t");
        s.objects.push(SceneObject {
            name: "ball".into(),
            class: ObjectClass::Other,
            mesh: Arc::new(TriMesh::uv_sphere(0.2, 24, 16)),
            material: Material::matte([0.5; 3]),
            pose: Isometry3::translation(1.0, 0.0, 0.3),
            markers: vec![],
            length_m: None,
        });
        let rc = SceneRaycaster::new(&s);
        let tris = &rc.bodies[0].tris;
        assert!(tris.len() > 3 * CHUNK);
        for k in 0..400 {
            let a = k as f64 * 0.37;
            let o = Point3::new(1.0 + 0.25 * a.cos(), 0.25 * a.sin(), 1.0);
            let d = (Point3::new(1.0, 0.0, 0.3) - o + Vector3::new(0.1 * a.sin(), 0.05, 0.0))
                .normalize();
            let ray = Ray::new(o, d).unwrap();
            let brute = tris
                .iter()
                .filter_map(|t| ray_triangle(&o, &d, &t[0], &t[1], &t[2]).map(|h| h.t))
                .filter(|t| *t > 0.0)
                .fold(f64::INFINITY, f64::min);
            let got = rc.cast(&ray, 0.0).map(|h| h.t_m).unwrap();
            if brute.is_finite() {
                assert!((got - brute).abs() < 1e-12, "{got} vs {brute}");
            }
        }
    }
}
