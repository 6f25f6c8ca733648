use super::*;
use crate::ScannerError;
use nalgebra::Unit;
use proptest::prelude::*;
use seagrasp_geometry::{reflect, GeometryError, Point2, Point3, Ray, UnitVector3, Vector3};

fn scanner() -> Scanner {
    Scanner::new(ScannerModel::default()).unwrap()
}

#[test]
fn default_central_ray_at_step_zero_hand_computed() {
    let s = scanner();
    let path = s.trace_laser(0, 0.0).unwrap();
    // Emitted towards −x, reflected 18° inwards of +z.
    let d = path.rays[1].direction;
    let toe = DEFAULT_TOE_IN_RAD;
    assert!((d.into_inner() - Vector3::new(-toe.sin(), 0.0, toe.cos())).norm() < 1e-12);
    // Snell at a port perpendicular to z: sin θ_w = sin 18° / 1.333, still in the x–z plane.
    let w = path.in_water().direction;
    assert!((w.x + toe.sin() / 1.333).abs() < 1e-12 && w.y.abs() < 1e-15);
    // Hit: n = (1 − sin 18°, 0, cos 18°)/|·| = (0.5878, 0, 0.8090); the mirror plane
    // n·(p − (0.15, 0, 0)) = δ meets the ray y = z = 0 at x = 0.15 + δ / n_x.
    let nx = (1.0 - toe.sin()) / ((1.0 - toe.sin()).powi(2) + toe.cos().powi(2)).sqrt();
    assert!((nx - 0.5878).abs() < 1e-4);
    assert!((path.rays[1].origin.x - (0.15 + 0.002 / nx)).abs() < 1e-12);
    // Port exit at z = 0.05 + 0.006.
    assert!((path.in_water().origin.z - 0.056).abs() < 1e-12);
}

#[test]
fn mirror_step_rotates_the_beam_by_twice_the_angle() {
    let s = scanner();
    let d0 = s.trace_laser(0, 0.0).unwrap().rays[1].direction;
    let k = 500; // 4° mechanical
    let d = s.trace_laser(k, 0.0).unwrap().rays[1].direction;
    let angle = d.dot(&d0).clamp(-1.0, 1.0).acos();
    assert!((angle - 2.0 * s.mirror_angle_rad(k).abs()).abs() < 1e-9);
}

#[test]
fn toml_round_trip_and_bad_field_named() {
    let m = ScannerModel::default();
    let text = m.to_toml_string().unwrap();
    let back = ScannerModel::from_toml_str(&text, "mem").unwrap();
    // rpy ↔ quaternion round trips to rounding.
    let a = Scanner::new(m).unwrap();
    let b = Scanner::new(back).unwrap();
    let pa = a.trace_laser(100, 0.1).unwrap();
    let pb = b.trace_laser(100, 0.1).unwrap();
    assert!((pa.in_water().origin - pb.in_water().origin).norm() < 1e-12);
    let bad = text.replace("thickness_m = 0.012", "thickness_m = -0.012");
    let err = ScannerModel::from_toml_str(&bad, "mem").unwrap_err();
    assert!(err.to_string().contains("laser_port.thickness_m"), "{err}");
    let bad = text.replace("n_water = 1.333", "n_water = \"x\"");
    let err = ScannerModel::from_toml_str(&bad, "mem").unwrap_err();
    assert!(err.to_string().contains("media.n_water"), "{err}");
}

#[test]
fn ray_missing_the_mirror_is_an_error() {
    let mut m = ScannerModel::default();
    m.mirror.half_size_m = [0.005, 0.02];
    let s = Scanner::new(m).unwrap();
    // The edge of the fan spreads 5 cm · tan(22.5°) ≈ 2 cm along the axis: off a 5 mm mirror.
    let e = s.trace_laser(0, 0.39).unwrap_err();
    assert!(matches!(e, ScannerError::MissesMirror { .. }), "{e}");
    // A mirror turned to face away (θ = 180°) is met from behind.
    let half_turn = (std::f64::consts::PI / s.model().mirror.step_rad).round() as i32;
    let e = s.trace_laser(half_turn, 0.0).unwrap_err();
    assert!(matches!(e, ScannerError::MissesMirror { .. }), "{e}");
}

#[test]
fn total_internal_reflection_in_the_port_is_an_error() {
    // An oil-filled housing (n = 1.47) used in air: a steep camera ray (59° off the port
    // normal) cannot leave the port, 1.47 · sin 59° > 1.
    let mut m = ScannerModel::default();
    m.media.n_water = 1.0;
    m.media.n_air = 1.47;
    let s = Scanner::new(m).unwrap();
    let d = Unit::new_normalize(Vector3::new(1.0, 0.0, 0.6));
    let e = s.trace_camera_direction(d).unwrap_err();
    assert!(
        matches!(
            e,
            ScannerError::Trace {
                source: GeometryError::TotalInternalReflection { .. },
                ..
            }
        ),
        "{e}"
    );
}

#[test]
fn zero_thickness_equal_index_port_reduces_to_pinhole() {
    let mut m = ScannerModel::default();
    m.camera_port.thickness_m = 0.0;
    m.camera_port.n_material = 1.0;
    m.media.n_water = 1.0;
    let s = Scanner::new(m).unwrap();
    for (u, v) in [
        (10.0, 20.0),
        (639.5, 511.5),
        (1200.3, 900.7),
        (300.0, 1000.0),
    ] {
        let px = Point2::new(u, v);
        let path = s.trace_pixel(&px).unwrap();
        let r = path.in_water();
        // The ray in water is the pinhole ray through the camera centre.
        let pinhole = s.camera().unproject(&px).unwrap();
        assert!((r.direction.into_inner() - pinhole.into_inner()).norm() < 1e-14);
        assert!(r.distance_to_point(&Point3::origin()) < 1e-14);
        // And forward projection is the camera's own projection.
        let p = r.at(0.8);
        let f = s.project_water_point(&p).unwrap();
        let q = s.camera().project(&p).unwrap();
        assert!((f - q).norm() < 1e-6, "{f} vs {q}");
    }
}

#[test]
fn forward_projection_inverts_backward_trace() {
    let s = scanner();
    for (u, v, t) in [(5.0, 7.0, 0.3), (640.0, 512.0, 1.0), (1270.0, 1010.0, 4.0)] {
        let px = Point2::new(u, v);
        let p = s.trace_pixel(&px).unwrap().in_water().at(t);
        let back = s.project_water_point(&p).unwrap();
        assert!((back - px).norm() < 1e-6, "{back} vs {px}");
    }
}

proptest! {
    #[test]
    fn laser_rays_unit_and_snell_at_every_interface(step in -1100i32..1100, a in -0.39f64..0.39) {
        let s = scanner();
        let path = s.trace_laser(step, a).unwrap();
        let n_air = s.model().media.n_air;
        let n_p = s.model().laser_port.n_material;
        let n_w = s.model().media.n_water;
        let n = Unit::new_normalize(Vector3::from(s.model().laser_port.normal));
        for r in &path.rays {
            prop_assert!((r.direction.norm() - 1.0).abs() < 1e-12);
        }
        // Reflection: equal angles about the mirror normal, coplanar.
        let mn = s.mirror_plane(step).normal;
        let (d0, d1) = (path.rays[0].direction, path.rays[1].direction);
        prop_assert!((d0.dot(&mn) + d1.dot(&mn)).abs() < 1e-12);
        prop_assert!(d1.dot(&d0.cross(&mn)).abs() < 1e-12);
        // Snell at both port interfaces: n1 sin θ1 = n2 sin θ2.
        let sin = |d: &UnitVector3| d.cross(&n).norm();
        let (d2, d3) = (path.rays[2].direction, path.rays[3].direction);
        prop_assert!((n_air * sin(&d1) - n_p * sin(&d2)).abs() < 1e-12);
        prop_assert!((n_p * sin(&d2) - n_w * sin(&d3)).abs() < 1e-12);
        // Interface points lie on their planes.
        let off = s.model().laser_port.offset_m;
        let t = s.model().laser_port.thickness_m;
        prop_assert!((n.dot(&path.rays[2].origin.coords) - (off - t / 2.0)).abs() < 1e-12);
        prop_assert!((n.dot(&path.rays[3].origin.coords) - (off + t / 2.0)).abs() < 1e-12);
        // Reversibility: light sent back along −r_{α,3} retraces the path to the laser.
        let back = Ray { origin: path.rays[3].at(0.5), direction: Unit::new_unchecked(-d3.into_inner()) };
        let b2 = s.laser_port.outer.refract_ray(&back).unwrap();
        let b1 = s.laser_port.inner.refract_ray(&b2).unwrap();
        let plane = s.mirror_plane(step);
        let tm = plane.intersect_ray(&b1).unwrap();
        let b0 = Ray { origin: b1.at(tm), direction: reflect(&b1.direction, &plane.normal) };
        prop_assert!((b0.direction.into_inner() + d0.into_inner()).norm() < 1e-12);
        prop_assert!(b0.distance_to_point(&path.rays[0].origin) < 1e-12);
    }

    #[test]
    fn camera_path_reversible_and_snell(u in 0.0f64..1279.0, v in 0.0f64..1023.0, t in 0.2f64..5.0) {
        let s = scanner();
        let path = s.trace_pixel(&Point2::new(u, v)).unwrap();
        let n = Unit::new_normalize(Vector3::from(s.model().camera_port.normal));
        let sin = |d: &UnitVector3| d.cross(&n).norm();
        let m = s.model();
        let [r0, r1, r2] = path.rays;
        for r in &path.rays {
            prop_assert!((r.direction.norm() - 1.0).abs() < 1e-12);
        }
        prop_assert!((m.media.n_air * sin(&r0.direction) - m.camera_port.n_material * sin(&r1.direction)).abs() < 1e-12);
        prop_assert!((m.camera_port.n_material * sin(&r1.direction) - m.media.n_water * sin(&r2.direction)).abs() < 1e-12);
        // Reversibility: light leaving a water point towards the port along −r2 comes back
        // through the port interfaces to the camera centre.
        let p = r2.at(t);
        let back = Ray { origin: p, direction: Unit::new_unchecked(-r2.direction.into_inner()) };
        let ports = &s.camera_port;
        let b1 = ports.outer.refract_ray(&back).unwrap();
        let b0 = ports.inner.refract_ray(&b1).unwrap();
        prop_assert!(b0.distance_to_point(&Point3::origin()) < 1e-12);
        prop_assert!((b0.direction.into_inner() + r0.direction.into_inner()).norm() < 1e-12);
    }
}
