//! Hot-path timings of SeaArm-2 kinematics into preallocated buffers.
//!
//! Run with `cargo bench -p seagrasp-arm`.
#![allow(clippy::unwrap_used, clippy::print_stdout)] // tests, benches and examples may

use divan::{black_box, Bencher};
use nalgebra::{Matrix6xX, Vector3};
use seagrasp_arm::{
    forward_kinematics, frame_jacobian, ArmData, ArmModel, TaskRows, TaskTarget, VelocityController,
};
use seagrasp_geometry::Pose;

fn main() {
    divan::main();
}

const Q: [f64; 4] = [0.3, -0.4, 0.8, 0.2];
const GRIPPER_RAD: f64 = 0.5;

/// Forward kinematics of all 10 SeaArm-2 frames (frame 10 is the last) into `ArmData`.
#[divan::bench]
fn fk_frame10(bencher: Bencher) {
    let model = ArmModel::seaarm2();
    let mut data = ArmData::new(&model);
    bencher.bench_local(|| {
        let r = forward_kinematics(&model, &mut data, black_box(&Q), black_box(GRIPPER_RAD));
        black_box(r.is_ok());
        black_box(data.frames()[10]);
    });
}

/// Geometric Jacobian of the camera frame 8 from precomputed frames.
#[divan::bench]
fn jacobian_frame8(bencher: Bencher) {
    let model = ArmModel::seaarm2();
    let mut data = ArmData::new(&model);
    let fk = forward_kinematics(&model, &mut data, &Q, GRIPPER_RAD);
    assert!(fk.is_ok());
    let mut jac = Matrix6xX::zeros(model.dof());
    bencher.bench_local(|| {
        let r = frame_jacobian(&model, black_box(&data), black_box(8), &mut jac);
        black_box(r.is_ok());
        black_box(&jac);
    });
}

/// Forward kinematics followed by the frame-8 Jacobian.
#[divan::bench]
fn fk_plus_jacobian_frame8(bencher: Bencher) {
    let model = ArmModel::seaarm2();
    let mut data = ArmData::new(&model);
    bencher.bench_local(|| {
        let a = forward_kinematics(&model, &mut data, black_box(&Q), black_box(GRIPPER_RAD));
        let b = data.update_jacobian(&model, black_box(8));
        black_box((a.is_ok(), b.is_ok()));
        black_box(data.jacobian());
    });
}

/// One damped least-squares position step of the camera task (Jacobian + Eqs. (18)–(19) +
/// saturation), after FK.
#[divan::bench]
fn dls_joint_velocities_camera_position(bencher: Bencher) {
    let model = ArmModel::seaarm2();
    let mut data = ArmData::new(&model);
    let fk = forward_kinematics(&model, &mut data, &Q, GRIPPER_RAD);
    assert!(fk.is_ok());
    let here = data.frames()[8];
    let target = TaskTarget::pose(Pose::from_parts(
        (here.translation.vector + Vector3::new(0.01, -0.02, 0.005)).into(),
        here.rotation,
    ));
    let ctl = VelocityController::new(8, TaskRows::POSITION);
    let mut qdot = [0.0; 4];
    bencher.bench_local(|| {
        let r = ctl.joint_velocities(&model, &mut data, black_box(&target), &[], &mut qdot);
        black_box(r.is_ok());
        black_box(qdot);
    });
}

/// A full control step: FK + DLS joint velocities.
#[divan::bench]
fn fk_plus_dls_step(bencher: Bencher) {
    let model = ArmModel::seaarm2();
    let mut data = ArmData::new(&model);
    let target = TaskTarget::pose(Pose::translation(0.3, 0.05, 0.3));
    let ctl = VelocityController::new(8, TaskRows::POSITION);
    let mut qdot = [0.0; 4];
    bencher.bench_local(|| {
        let a = forward_kinematics(&model, &mut data, black_box(&Q), black_box(GRIPPER_RAD));
        let r = ctl.joint_velocities(&model, &mut data, black_box(&target), &[], &mut qdot);
        black_box((a.is_ok(), r.is_ok()));
        black_box(qdot);
    });
}
