//! Calibration benchmarks on rendered 1280 × 960 chessboards (the `sim calibration-data`
//! camera): detecting one board, calibrating from 20 views' corners (closed form + LM), and
//! the planar pose of one view. `bench/opencv/calibrate.sh` compares with OpenCV.
#![allow(clippy::unwrap_used, clippy::print_stdout)] // tests, benches and examples may

use seagrasp_calib::{
    calibrate_camera, detect_chessboard, estimate_planar_pose, BoardSpec, CalibrationOptions,
    DetectorConfig, View,
};
use seagrasp_experiments::calibration::{calibration_board, calibration_camera, camera_views};
use seagrasp_sim::board::BoardImaging;
use std::sync::OnceLock;

fn main() {
    divan::main();
}

fn spec() -> BoardSpec {
    let b = calibration_board();
    BoardSpec {
        cols: b.cols,
        rows: b.rows,
        square_m: b.square_m,
    }
}

fn data() -> &'static (Vec<image::GrayImage>, Vec<View>) {
    static DATA: OnceLock<(Vec<image::GrayImage>, Vec<View>)> = OnceLock::new();
    DATA.get_or_init(|| {
        let views = camera_views(
            &calibration_camera(),
            &calibration_board(),
            &BoardImaging::default(),
            20,
            1,
        )
        .expect("render");
        let detected = views
            .iter()
            .map(|v| View {
                name: v.name.clone(),
                corners: detect_chessboard(&v.image, &spec(), &DetectorConfig::default())
                    .expect("board"),
            })
            .collect();
        (views.into_iter().map(|v| v.image).collect(), detected)
    })
}

#[divan::bench]
fn detect_one_1280x960_board(bencher: divan::Bencher) {
    let img = &data().0[0];
    bencher.bench(|| detect_chessboard(divan::black_box(img), &spec(), &DetectorConfig::default()));
}

#[divan::bench(sample_count = 10)]
fn calibrate_20_views(bencher: divan::Bencher) {
    let views = &data().1;
    bencher.bench(|| {
        calibrate_camera(
            1280,
            960,
            &spec(),
            divan::black_box(views),
            &CalibrationOptions::default(),
        )
    });
}

#[divan::bench]
fn planar_pose_one_view(bencher: divan::Bencher) {
    let v = &data().1[0];
    let object = spec().object_points();
    let cam = calibration_camera();
    bencher.bench(|| estimate_planar_pose(&cam, &object, divan::black_box(&v.corners)));
}
