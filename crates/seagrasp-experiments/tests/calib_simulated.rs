//! End-to-end calibration on what the simulator renders: chessboard images → detection →
//! Zhang + Levenberg–Marquardt, scored against the simulator's true camera; marker images +
//! encoder readings → hand-eye calibration, scored against the true mounting transforms.
#![allow(clippy::unwrap_used, clippy::print_stdout)] // tests, benches and examples may

use seagrasp_calib::camera::calibrate_from_images;
use seagrasp_calib::handeye::pose_error;
use seagrasp_calib::{
    calibrate_fixed_mount, calibrate_pan_tilt, detect_chessboard, estimate_planar_pose, BoardSpec,
    CalibrationOptions, CameraCalibration, DetectorConfig, HandEyeObservation,
};
use seagrasp_experiments::calibration::{
    calibration_board, calibration_camera, camera_views, hand_eye_dataset, HandEyeDataset, Mount,
};
use seagrasp_geometry::CameraModel;
use seagrasp_sim::board::BoardImaging;
use std::sync::OnceLock;

fn calibrated() -> &'static CameraCalibration {
    static CAL: OnceLock<CameraCalibration> = OnceLock::new();
    CAL.get_or_init(|| {
        let board = calibration_board();
        let views = camera_views(
            &calibration_camera(),
            &board,
            &BoardImaging::default(),
            40,
            11,
        )
        .unwrap();
        let images: Vec<(String, image::GrayImage)> =
            views.into_iter().map(|v| (v.name, v.image)).collect();
        let spec = BoardSpec {
            cols: board.cols,
            rows: board.rows,
            square_m: board.square_m,
        };
        let (cal, rejected) = calibrate_from_images(
            &images,
            &spec,
            &DetectorConfig::default(),
            &CalibrationOptions::default(),
        )
        .unwrap();
        assert!(rejected.is_empty(), "{rejected:?}");
        cal
    })
}

#[test]
fn rendered_chessboards_recover_the_camera() {
    let cal = calibrated();
    let t = calibration_camera();
    let (k, e) = (&t.intrinsics, &cal.camera.intrinsics);
    for (name, truth, est) in [
        ("fx", k.fx_px, e.fx_px),
        ("fy", k.fy_px, e.fy_px),
        ("cx", k.cx_px, e.cx_px),
        ("cy", k.cy_px, e.cy_px),
    ] {
        let rel = (est - truth).abs() / truth;
        assert!(
            rel < 1e-3,
            "{name}: {est} vs {truth} ({:.4} %)",
            rel * 100.0
        );
    }
    let (d, f) = (&t.distortion, &cal.camera.distortion);
    for (name, truth, est) in [
        ("k1", d.k1, f.k1),
        ("k2", d.k2, f.k2),
        ("k3", d.k3, f.k3),
        ("p1", d.p1, f.p1),
        ("p2", d.p2, f.p2),
    ] {
        assert!((est - truth).abs() < 1e-3, "{name}: {est} vs {truth}");
    }
    // The residual is what sub-pixel detection on noisy, blurred pixels leaves: well below a
    // pixel, and above zero (the images are noisy).
    eprintln!(
        "camera: rms {:.4} px; errors fx {:.4} % fy {:.4} % cx {:.4} % cy {:.4} %; k1 {:.1e} k2 {:.1e} k3 {:.1e} p1 {:.1e} p2 {:.1e}",
        cal.rms_px,
        100.0 * (e.fx_px - k.fx_px) / k.fx_px,
        100.0 * (e.fy_px - k.fy_px) / k.fy_px,
        100.0 * (e.cx_px - k.cx_px) / k.cx_px,
        100.0 * (e.cy_px - k.cy_px) / k.cy_px,
        f.k1 - d.k1,
        f.k2 - d.k2,
        f.k3 - d.k3,
        f.p1 - d.p1,
        f.p2 - d.p2
    );
    assert!(cal.rms_px > 0.005 && cal.rms_px < 0.2, "rms {}", cal.rms_px);
    assert_eq!(cal.views.len(), 40);
}

fn observations(ds: &HandEyeDataset, camera: &CameraModel) -> Vec<HandEyeObservation> {
    let spec = BoardSpec {
        cols: ds.marker.cols,
        rows: ds.marker.rows,
        square_m: ds.marker.square_m,
    };
    let object = spec.object_points();
    ds.samples
        .iter()
        .filter_map(|s| {
            let corners = detect_chessboard(&s.image, &spec, &DetectorConfig::default()).ok()?;
            let pose = estimate_planar_pose(camera, &object, &corners).ok()?;
            Some(HandEyeObservation {
                arm_q: s.arm_q.clone(),
                pan_tilt_q: s.pan_tilt_q.clone(),
                camera_from_marker: pose.camera_from_target,
            })
        })
        .collect()
}

#[test]
fn fixed_mount_hand_eye_within_a_millimetre_and_a_tenth_of_a_degree() {
    let cam = calibrated().camera;
    let ds = hand_eye_dataset(
        Mount::Fixed,
        &calibration_camera(),
        &BoardImaging::default(),
        40,
        21,
    )
    .unwrap();
    let obs = observations(&ds, &cam);
    assert!(
        obs.len() >= 36,
        "marker found in {} of 40 images",
        obs.len()
    );
    let spec = BoardSpec {
        cols: ds.marker.cols,
        rows: ds.marker.rows,
        square_m: ds.marker.square_m,
    };
    let r = calibrate_fixed_mount(&ds.arm, ds.ee_frame, &obs, &spec.object_points()).unwrap();
    let (dt, dr) = pose_error(&r.base_from_camera, &ds.truth.base_from_camera);
    eprintln!(
        "fixed base_from_camera: {:.3} mm {:.4}° (rms {:.3} mm)",
        dt * 1e3,
        dr.to_degrees(),
        r.rms_m * 1e3
    );
    assert!(
        dt < 1e-3 && dr.to_degrees() < 0.1,
        "base_from_camera: {:.3} mm {:.4}°",
        dt * 1e3,
        dr.to_degrees()
    );
    let (dt, dr) = pose_error(&r.ee_from_marker, &ds.truth.ee_from_marker);
    eprintln!(
        "fixed ee_from_marker: {:.3} mm {:.4}°",
        dt * 1e3,
        dr.to_degrees()
    );
    assert!(
        dt < 1e-3 && dr.to_degrees() < 0.1,
        "ee_from_marker: {:.3} mm {:.4}°",
        dt * 1e3,
        dr.to_degrees()
    );
    assert!(r.rms_m <= r.closed_form_rms_m + 1e-12);
}

#[test]
fn pan_tilt_hand_eye_within_a_millimetre_and_a_tenth_of_a_degree() {
    let cam = calibrated().camera;
    let ds = hand_eye_dataset(
        Mount::PanTilt,
        &calibration_camera(),
        &BoardImaging::default(),
        10,
        31,
    )
    .unwrap();
    let obs = observations(&ds, &cam);
    let spec = BoardSpec {
        cols: ds.marker.cols,
        rows: ds.marker.rows,
        square_m: ds.marker.square_m,
    };
    let pt = ds.pan_tilt.as_ref().unwrap();
    let r = calibrate_pan_tilt(
        &ds.arm,
        ds.ee_frame,
        pt,
        ds.head_frame,
        &obs,
        &spec.object_points(),
    )
    .unwrap();
    assert_eq!(r.head_configurations, 6);
    for (name, est, truth) in [
        (
            "t3 ee_from_marker",
            r.ee_from_marker,
            ds.truth.ee_from_marker,
        ),
        (
            "t4 base_from_pan_tilt",
            r.base_from_pan_tilt,
            ds.truth.base_from_pan_tilt.unwrap(),
        ),
        (
            "t6 pan_tilt_from_camera",
            r.pan_tilt_from_camera,
            ds.truth.pan_tilt_from_camera.unwrap(),
        ),
    ] {
        let (dt, dr) = pose_error(&est, &truth);
        eprintln!(
            "pan-tilt {name}: {:.3} mm {:.4}° (closed form rms {:.3} mm, LM rms {:.3} mm)",
            dt * 1e3,
            dr.to_degrees(),
            r.closed_form_rms_m * 1e3,
            r.rms_m * 1e3
        );
        assert!(
            dt < 1e-3 && dr.to_degrees() < 0.1,
            "{name}: {:.3} mm {:.4}°",
            dt * 1e3,
            dr.to_degrees()
        );
    }
}

#[test]
fn detector_handles_blur_dim_uneven_light_and_rejects_partial_boards() {
    use rand::SeedableRng;
    use seagrasp_calib::BoardRejection;
    use seagrasp_sim::board::{random_board_pose, BoardRenderer};
    let cam = calibration_camera();
    let board = calibration_board();
    let spec = BoardSpec {
        cols: board.cols,
        rows: board.rows,
        square_m: board.square_m,
    };
    // What a poor real photo looks like: defocus σ = 2.5 px, light falling by half across the
    // frame, dim exposure and twice the read noise (without the noise the corners are within 0.07 px rms;
    // with it, the noise on the weak gradients dominates).
    let harsh = BoardImaging {
        blur_sigma_px: 2.5,
        light_variation: 1.0,
        exposure: 0.45,
        read_noise: 0.012,
        ..BoardImaging::default()
    };
    let renderer = BoardRenderer::new(cam, harsh).unwrap();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(4);
    let object = spec.object_points();
    for k in 0..3 {
        let pose = random_board_pose(&cam, &board, (0.3, 0.5), 0.7, 4.0, &mut rng).unwrap();
        let img = renderer.render(&board, &pose, k);
        let corners = detect_chessboard(&img, &spec, &DetectorConfig::default()).unwrap();
        // Each detected corner is the projection of the same-index object point (ordering and
        // the colour-fixed half turn included), to sub-pixel accuracy (the noise on these dim,
        // blurred edges allows no better than a few tenths of a pixel).
        let mut sq = 0.0;
        for (c, p) in corners.iter().zip(&object) {
            let truth = cam.project(&(pose * p)).unwrap();
            let d = (c - truth).norm();
            assert!(d < 1.0, "view {k}: corner off by {d} px");
            sq += d * d;
        }
        let rms = (sq / corners.len() as f64).sqrt();
        eprintln!("harsh view {k}: corner rms {rms:.3} px");
        assert!(rms < 0.3, "view {k}: rms {rms}");
    }
    // The same board pushed half out of the image is rejected as partial, with the count.
    let pose = seagrasp_geometry::Pose::translation(0.15, -0.06, 0.35);
    let img = BoardRenderer::new(cam, BoardImaging::default())
        .unwrap()
        .render(&board, &pose, 9);
    match detect_chessboard(&img, &spec, &DetectorConfig::default()) {
        Err(BoardRejection::Partial { found, .. }) => assert!(found > 0 && found < 54),
        other => panic!("expected a partial board, got {other:?}"),
    }
}
