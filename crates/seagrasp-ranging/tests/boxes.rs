//! The undistortion helper against the geometry crate's forward distortion model.
#![allow(clippy::unwrap_used, clippy::print_stdout)] // tests, benches and examples may

mod common;

use seagrasp_geometry::frames::xforward_from_optical;
use seagrasp_geometry::{BrownConrady, Point3};
use seagrasp_ranging::{undistort_box, BoxPx};

#[test]
fn zero_distortion_is_identity() {
    let cam = common::camera(508.0, 500.0);
    let b = BoxPx::new(100.5, 300.25, 80.0, 40.0);
    assert_eq!(undistort_box(&cam, &b).unwrap(), b);
}

#[test]
fn centred_box_under_radial_distortion() {
    // A box centred on the principal point under barrel distortion: the centre stays, and the
    // undistorted edge midpoints are the points that the forward model maps onto the raw
    // edges. Barrel distortion pulls edges inwards, so the undistorted box is larger.
    let mut cam = common::camera(500.0, 500.0);
    cam.distortion = BrownConrady {
        k1: -0.25,
        k2: 0.05,
        ..BrownConrady::default()
    };
    let (cx, cy) = (cam.intrinsics.cx_px, cam.intrinsics.cy_px);
    let raw = BoxPx::new(cx, cy, 300.0, 200.0);
    let und = undistort_box(&cam, &raw).unwrap();
    assert!((und.u_px - cx).abs() < 1e-9 && (und.v_px - cy).abs() < 1e-9);
    assert!(
        und.w_px > raw.w_px + 5.0 && und.h_px > raw.h_px + 1.0,
        "{und:?}"
    );
    // Forward check through CameraModel::project (optical frame: z forward).
    let right = cam
        .project(&Point3::new(0.5 * und.w_px / 500.0, 0.0, 1.0))
        .unwrap();
    let bottom = cam
        .project(&Point3::new(0.0, 0.5 * und.h_px / 500.0, 1.0))
        .unwrap();
    assert!((right.x - (cx + 150.0)).abs() < 1e-7, "{right:?}");
    assert!((bottom.y - (cy + 100.0)).abs() < 1e-7, "{bottom:?}");
}

#[test]
fn centre_round_trips_with_tangential_distortion() {
    let mut cam = common::camera(508.0, 508.0);
    cam.distortion = BrownConrady {
        k1: -0.2,
        k2: 0.03,
        k3: 0.0,
        p1: 0.002,
        p2: -0.001,
    };
    let raw = BoxPx::new(450.0, 120.0, 90.0, 60.0);
    let und = undistort_box(&cam, &raw).unwrap();
    // The undistorted centre, re-projected with distortion, lands on the raw centre.
    let ray8 = Point3::new(
        1.0,
        (und.u_px - cam.intrinsics.cx_px) / 508.0,
        (und.v_px - cam.intrinsics.cy_px) / 508.0,
    );
    let optical = xforward_from_optical().inverse() * ray8;
    let back = cam.project(&optical).unwrap();
    assert!(
        (back.x - raw.u_px).abs() < 1e-7 && (back.y - raw.v_px).abs() < 1e-7,
        "{back:?}"
    );
    // Barrel distortion had pulled this corner box towards the image centre; undistorted, it
    // moves back out (right and up).
    assert!(und.u_px > raw.u_px && und.v_px < raw.v_px);
}
