//! The simulated camera's automatic exposure: a lamp-lit object close to the lens saturates a
//! fixed-exposure frame; the metering loop turns exposure down until it does not, and opens
//! back up to the camera's limit when the view is dark again.
#![allow(clippy::unwrap_used, clippy::print_stdout)] // tests, benches and examples may

use nalgebra::{Point3, Translation3, Vector3};
use seagrasp_arm::ArmModel;
use seagrasp_hal::CameraSource;
use seagrasp_sim::scene::{Material, ObjectClass, SceneObject};
use seagrasp_sim::{AutoExposure, Scene, SimConfig, SimWorld, TriMesh};
use std::sync::Arc;

/// A world with the arm in the mission's base configuration (camera 0.29 m above the floor,
/// where the pool reads ~0.6 of full scale at the 98th percentile) whose camera looks at a
/// 0.3 m white slab 0.12 m in front of the lens (lamp-lit, far above full scale).
fn world(auto: bool) -> SimWorld {
    let mut scene = Scene::empty("exposure");
    if !auto {
        scene.camera.auto_exposure = None;
    }
    scene.objects.push(SceneObject {
        name: "slab".into(),
        class: ObjectClass::Other,
        mesh: Arc::new(TriMesh::cuboid(Vector3::new(0.3, 0.3, 0.01))),
        material: Material::matte([0.9; 3]),
        pose: nalgebra::Isometry3::identity(),
        markers: vec![],
        length_m: None,
    });
    let config = SimConfig {
        initial_q_rad: vec![0.0, 1.75, -1.95, 0.0],
        ..SimConfig::default()
    };
    let mut w = SimWorld::new(scene, Arc::new(ArmModel::seaarm2()), config).unwrap();
    // The slab, facing the camera (its thin axis along the optical axis), 12 cm out.
    let cam = w.world_from_optical();
    let centre = cam * Point3::new(0.0, 0.0, 0.12);
    w.scene_mut().objects[0].pose =
        nalgebra::Isometry3::from_parts(Translation3::from(centre.coords), cam.rotation);
    w
}

fn saturated_fraction(img: &image::RgbImage) -> f64 {
    let n = img.pixels().filter(|p| p.0.contains(&255)).count();
    n as f64 / f64::from(img.width() * img.height())
}

#[test]
fn auto_exposure_stops_a_close_lamp_lit_object_saturating() {
    let mut fixed = world(false);
    let mut auto = world(true);
    let nominal = fixed.scene().camera.exposure;
    let mut last_fixed = 0.0;
    let mut last_auto = 0.0;
    for _ in 0..8 {
        last_fixed = saturated_fraction(&fixed.capture().unwrap().image);
        last_auto = saturated_fraction(&auto.capture().unwrap().image);
    }
    assert!(
        last_fixed > 0.3,
        "the fixed exposure saturates: {last_fixed}"
    );
    // The loop drives the 98th percentile to 90 % of full scale: at most ~2 % saturate.
    assert!(
        last_auto < 0.03,
        "auto exposure still saturates {last_auto}"
    );
    assert!(
        auto.exposure() < 0.5 * nominal,
        "exposure {}",
        auto.exposure()
    );
    assert_eq!(fixed.exposure(), nominal);
    // Take the slab away: the dark pool is below target at the limit, so exposure opens back
    // up to the camera's maximum.
    auto.scene_mut().objects.clear();
    for _ in 0..20 {
        auto.capture().unwrap();
    }
    assert!(
        (auto.exposure() - nominal).abs() < 1e-12,
        "exposure {} after the view darkened, max {nominal}",
        auto.exposure()
    );
}

#[test]
fn next_exposure_by_hand() {
    let ae = AutoExposure {
        highlight_fraction: 0.02,
        target: 0.9,
        min_ratio: 0.05,
        gain: 1.0,
    };
    // Metered twice the target: dead-beat halves the exposure.
    assert!((ae.next_exposure(0.4, 1.8, 0.4) - 0.2).abs() < 1e-12);
    // Half-way in logarithm: 0.4 · 0.5^0.5.
    let half = AutoExposure { gain: 0.5, ..ae };
    assert!((half.next_exposure(0.4, 1.8, 0.4) - 0.4 * 0.5f64.sqrt()).abs() < 1e-12);
    // Never above the camera's limit, never below min_ratio of it; no light opens fully.
    assert_eq!(ae.next_exposure(0.4, 0.1, 0.4), 0.4);
    assert!((ae.next_exposure(0.4, 1e6, 0.4) - 0.02).abs() < 1e-12);
    assert_eq!(ae.next_exposure(0.1, 0.0, 0.4), 0.4);
    assert_eq!(ae.next_exposure(0.1, f64::NAN, 0.4), 0.4);
}
