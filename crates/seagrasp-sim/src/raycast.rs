//! Ray casting against a scene: the laser scanner's light and its camera's lines of sight.
//!
//! The rasteriser ([`crate::render`]) answers "what does each pixel see"; the scanner needs
//! "where does this one ray land" for a few thousand arbitrary rays per frame. Objects are
//! world-space triangle lists behind an axis-aligned box test (Möller–Trumbore per triangle;
//! both primitives are `seagrasp_geometry::raycast`), markers are exact spheres and the pool
//! is the inside of its box. No BVH: the scenes have at most a few thousand triangles, and a
//! BVH crate (parry) would be the heaviest dependency of the simulator for no measurable gain
//! here.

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

#[derive(Debug, Clone)]
struct Body {
    tris: Vec<[Point3<f64>; 3]>,
    min: Point3<f64>,
    max: Point3<f64>,
    material: Material,
}

/// A scene prepared for ray casting (immutable, `Sync`).
#[derive(Debug, Clone)]
pub struct SceneRaycaster {
    bodies: Vec<Body>,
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
                let mut min = Point3::new(f64::INFINITY, f64::INFINITY, f64::INFINITY);
                let mut max = Point3::new(f64::NEG_INFINITY, f64::NEG_INFINITY, f64::NEG_INFINITY);
                for t in &tris {
                    for p in t {
                        min = min.inf(p);
                        max = max.sup(p);
                    }
                }
                Body {
                    tris,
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
            spheres,
            pool_min: Point3::new(p.centre_x_m - p.length_m / 2.0, -p.width_m / 2.0, 0.0),
            pool_max: Point3::new(p.centre_x_m + p.length_m / 2.0, p.width_m / 2.0, p.depth_m),
            floor: p.floor,
            walls: p.walls,
        }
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
            for tri in &b.tris {
                if let Some(h) = ray_triangle(&o, &d, &tri[0], &tri[1], &tri[2]) {
                    if h.t > t_min_m && h.t < best_t {
                        best_t = h.t;
                        best_tri = Some((tri, b.material));
                    }
                }
            }
        }
        let mut best: Option<(Vector3<f64>, Material)> = best_tri.map(|(tri, m)| {
            let n = (tri[1] - tri[0]).cross(&(tri[2] - tri[0])).normalize();
            (n, m)
        });
        for (c, r, m) in &self.spheres {
            let oc = o - c;
            let bq = oc.dot(&d);
            let disc = bq * bq - (oc.norm_squared() - r * r);
            if disc < 0.0 {
                continue;
            }
            let sq = disc.sqrt();
            for t in [-bq - sq, -bq + sq] {
                if t > t_min_m && t < best_t {
                    best_t = t;
                    best = Some(((o + d * t - c) / *r, *m));
                    break;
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
}
