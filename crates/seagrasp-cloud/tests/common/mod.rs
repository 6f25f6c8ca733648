//! Test fixtures: an amphora mesh (the simulator's profile, copied: this crate may not depend
//! on the simulator), its model cloud, and synthetic scans of it.
#![allow(dead_code)]

use nalgebra::{Isometry3, Point3, Vector3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use seagrasp_cloud::ModelCloud;
use std::f64::consts::PI;

/// `seagrasp_sim::mesh::AMPHORA_PROFILE`.
pub const PROFILE: [(f64, f64); 20] = [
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
pub const MAX_RADIUS: f64 = 0.135;

fn handle_path(t: f64) -> (f64, f64) {
    let p = [(0.44, 0.115), (0.50, 0.15), (0.565, 0.125), (0.555, 0.040)];
    let u = 1.0 - t;
    let b = [u * u * u, 3.0 * u * u * t, 3.0 * u * t * t, t * t * t];
    p.iter().zip(b).fold((0.0, 0.0), |(x, r), (&(px, pr), w)| {
        (x + w * px, r + w * pr)
    })
}

/// A ring: centre, the two in-plane axes (u × w along the tube), radius.
type Ring = (Point3<f64>, Vector3<f64>, Vector3<f64>, f64);

/// Rings of `seg` vertices around the centres with (u, v) frames, joined and capped.
fn tube(rings: &[Ring], seg: u32, v: &mut Vec<Point3<f64>>, t: &mut Vec<[u32; 3]>) {
    let base = v.len() as u32;
    for (c, u, w, r) in rings {
        for s in 0..seg {
            let a = 2.0 * PI * f64::from(s) / f64::from(seg);
            v.push(c + *r * (u * a.cos() + w * a.sin()));
        }
    }
    let n = rings.len() as u32;
    for i in 0..n - 1 {
        for s in 0..seg {
            let a = base + i * seg + s;
            let b = base + i * seg + (s + 1) % seg;
            t.push([a, b, b + seg]);
            t.push([a, b + seg, a + seg]);
        }
    }
    let c0 = v.len() as u32;
    v.push(rings[0].0);
    let c1 = v.len() as u32;
    v.push(rings[rings.len() - 1].0);
    for s in 0..seg {
        let s1 = (s + 1) % seg;
        t.push([c0, base + s1, base + s]);
        t.push([c1, base + (n - 1) * seg + s, base + (n - 1) * seg + s1]);
    }
}

/// The amphora: toe tip at the origin, axis +x, handles at ±y (as the simulator's).
pub fn amphora_mesh() -> (Vec<Point3<f64>>, Vec<[u32; 3]>) {
    let (mut v, mut t) = (Vec::new(), Vec::new());
    let mut rings: Vec<_> = PROFILE
        .iter()
        .filter(|p| p.1 > 0.0)
        .map(|&(x, r)| (Point3::new(x, 0.0, 0.0), Vector3::y(), Vector3::z(), r))
        .collect();
    // Close the toe with a tiny ring at the apex instead of a point: the caps do the rest.
    rings.insert(0, (Point3::origin(), Vector3::y(), Vector3::z(), 1e-4));
    tube(&rings, 48, &mut v, &mut t);
    for side in [1.0, -1.0] {
        let steps = 24;
        let pts: Vec<Point3<f64>> = (0..=steps)
            .map(|i| {
                let (x, rho) = handle_path(f64::from(i) / f64::from(steps));
                Point3::new(x, side * rho, 0.0)
            })
            .collect();
        let rings: Vec<_> = (0..pts.len())
            .map(|i| {
                let a = pts[i.saturating_sub(1)];
                let b = pts[(i + 1).min(pts.len() - 1)];
                let tan = (b - a).normalize();
                let u = Vector3::z();
                let w = tan.cross(&u);
                (pts[i], u, w, 0.012)
            })
            .collect();
        tube(&rings, 12, &mut v, &mut t);
    }
    (v, t)
}

pub fn model(spacing_m: f64) -> ModelCloud {
    let (v, t) = amphora_mesh();
    ModelCloud::from_mesh(&v, &t, spacing_m, 7).unwrap()
}

/// A scan of the amphora at `world_from_object`: a fresh area-weighted sample (`seed`) of the
/// mesh at `spacing_m`, keeping the points whose normal faces `viewpoint` (world) and that no
/// other part of the mesh hides (crudely: facing only), with isotropic Gaussian noise.
pub fn scan(
    world_from_object: &Isometry3<f64>,
    viewpoint: &Point3<f64>,
    spacing_m: f64,
    noise_m: f64,
    seed: u64,
) -> Vec<Point3<f64>> {
    let (v, t) = amphora_mesh();
    let dense = ModelCloud::from_mesh(&v, &t, spacing_m, seed).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x5eed);
    let normal = Normal::new(0.0, noise_m.max(1e-300)).unwrap();
    dense
        .points()
        .iter()
        .zip(dense.normals())
        .filter_map(|(p, n)| {
            let pw = world_from_object * p;
            let nw = world_from_object.rotation * n;
            (nw.dot(&(viewpoint - pw)) > 0.0).then(|| {
                if noise_m > 0.0 {
                    pw + Vector3::from_fn(|_, _| normal.sample(&mut rng))
                } else {
                    pw
                }
            })
        })
        .collect()
}

/// The amphora lying on its side on the floor z = 0 at (x, y) with heading `yaw` and a roll
/// `roll` about its own axis.
pub fn lying(x: f64, y: f64, yaw: f64, roll: f64) -> Isometry3<f64> {
    let r = nalgebra::UnitQuaternion::from_euler_angles(0.0, 0.0, yaw)
        * nalgebra::UnitQuaternion::from_euler_angles(roll, 0.0, 0.0);
    Isometry3::from_parts(nalgebra::Translation3::new(x, y, MAX_RADIUS), r)
}

/// Position error (m) and rotation error (rad) of `est` against `truth`, the smaller of the
/// two under the amphora's half-turn symmetry about its axis (the origin is on the axis, so
/// the position error is the same for both).
pub fn pose_error(est: &Isometry3<f64>, truth: &Isometry3<f64>) -> (f64, f64) {
    let flip = Isometry3::rotation(Vector3::x() * PI);
    let dt = (est.translation.vector - truth.translation.vector).norm();
    let dr = [truth.rotation, (truth * flip).rotation]
        .iter()
        .map(|r| r.rotation_to(&est.rotation).angle())
        .fold(f64::INFINITY, f64::min);
    (dt, dr)
}
