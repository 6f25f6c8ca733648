//! Simulated calibration data sets (paper 2, §4): rendered chessboard views for the in-air
//! camera calibration (§4.1.1) and an end-effector marker seen over many arm poses for the
//! scanner-to-arm calibration (§4.2), with a fixed camera or a camera on a pan-tilt head.
//!
//! Everything a calibration consumes is what a real rig gives: 8-bit images and encoder
//! readings (quantised and noisy as [`crate::arm::SimArm`]'s). The truth is returned beside it
//! for scoring only.

use image::GrayImage;
use nalgebra::{Matrix3, Rotation3, Translation3, UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use seagrasp_arm::{ArmModel, DhRow, JointSpec};
use seagrasp_geometry::{BrownConrady, CameraModel, PinholeIntrinsics, Point3, Pose};
use seagrasp_sim::arm::{ServoConfig, SimArm};
use seagrasp_sim::board::{random_board_pose, BoardImaging, BoardRenderer, ChessboardTarget};
use seagrasp_sim::SimError;
use serde::Serialize;
use std::collections::BTreeMap;
use std::sync::Arc;

/// The camera whose calibration the data sets exercise: seagrasp's default 640 × 480 low-light
/// camera (see [`crate::camera`]) **in air**, where §4.1.1 calibrates it: an 80° horizontal
/// field of view (`fx = 320 / tan 40° ≈ 381 px`), with all five Brown–Conrady terms non-zero and
/// a principal point off the image centre, so every parameter is tested.
pub fn calibration_camera() -> CameraModel {
    CameraModel {
        intrinsics: PinholeIntrinsics {
            width_px: 1280,
            height_px: 960,
            fx_px: 762.8,
            fy_px: 759.2,
            cx_px: 644.8,
            cy_px: 474.2,
        },
        distortion: BrownConrady {
            k1: -0.2,
            k2: 0.05,
            k3: -0.008,
            p1: 0.0008,
            p2: -0.0005,
        },
    }
}

/// The calibration chessboard: 9 × 6 inner corners of 25 mm (OpenCV's sample layout).
pub fn calibration_board() -> ChessboardTarget {
    ChessboardTarget {
        cols: 9,
        rows: 6,
        square_m: 0.025,
        margin_m: 0.02,
    }
}

/// The end-effector marker: a 4 × 3 inner-corner chessboard of 12 mm squares (`cols + rows`
/// odd, so its colours fix its orientation).
pub fn marker_board() -> ChessboardTarget {
    ChessboardTarget {
        cols: 4,
        rows: 3,
        square_m: 0.012,
        margin_m: 0.006,
    }
}

/// One rendered chessboard view with its true pose.
#[derive(Debug, Clone)]
pub struct BoardView {
    /// File name to write it under.
    pub name: String,
    /// The image.
    pub image: GrayImage,
    /// True `camera_from_board` (scoring only).
    pub camera_from_board: Pose,
}

/// Renders `n` views of `board` at random poses (seeded): 0.25–0.55 m away, tilted up to 50°,
/// centred anywhere in the image so the corners of the image are covered too.
///
/// # Errors
/// [`SimError::InvalidParameter`] for an invalid board, camera or imaging setting.
pub fn camera_views(
    camera: &CameraModel,
    board: &ChessboardTarget,
    imaging: &BoardImaging,
    n: usize,
    seed: u64,
) -> Result<Vec<BoardView>, SimError> {
    board.validate()?;
    let renderer = BoardRenderer::new(*camera, *imaging)?;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut out = Vec::with_capacity(n);
    for i in 0..n {
        let pose = random_board_pose(camera, board, (0.25, 0.55), 0.87, 4.0, &mut rng)?;
        let image = renderer.render(board, &pose, seed.wrapping_mul(1000).wrapping_add(i as u64));
        out.push(BoardView {
            name: format!("board_{i:03}.png"),
            image,
            camera_from_board: pose,
        });
    }
    Ok(out)
}

/// A small pan-tilt head as a 2-DoF DH arm: pan about the base z axis, then tilt about an
/// axis perpendicular to it, 4 cm of offsets between them; frame 2 is the head.
pub fn pan_tilt_unit() -> ArmModel {
    use std::f64::consts::FRAC_PI_2;
    let joint = |name: &str| JointSpec {
        name: name.to_owned(),
        lower_rad: -1.5,
        upper_rad: 1.5,
        max_velocity_rad_s: 1.0,
    };
    ArmModel {
        name: "pan_tilt".to_owned(),
        rows: vec![
            DhRow::joint(0.06, 0.0, 0.0, FRAC_PI_2, 0).into(),
            DhRow::joint(0.0, 0.0, 0.04, 0.0, 1).into(),
        ],
        joints: vec![joint("pan"), joint("tilt")],
        gripper: None,
        named_frames: [("head".to_owned(), 2)]
            .into_iter()
            .collect::<BTreeMap<_, _>>(),
    }
}

/// How the camera is mounted relative to the arm base.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum Mount {
    /// Fixed to the arm base (vehicle-mounted scanner).
    Fixed,
    /// On a pan-tilt head whose base is fixed to the arm base.
    PanTilt,
}

/// The true constant transforms of a hand-eye set-up (scoring only).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct HandEyeTruth {
    /// `t3 = {A_ee}t{M}`.
    pub ee_from_marker: Pose,
    /// Fixed mount: `{A_b}t{S}` (the optical frame). For the pan-tilt mount, at zero head angles.
    pub base_from_camera: Pose,
    /// Pan-tilt only: `t4 = {A_b}t{P_b}`.
    pub base_from_pan_tilt: Option<Pose>,
    /// Pan-tilt only: `t6 = {P_t}t{S}`.
    pub pan_tilt_from_camera: Option<Pose>,
}

/// One hand-eye sample: the marker image and the joint readings when it was taken.
#[derive(Debug, Clone)]
pub struct HandEyeSample {
    /// File name.
    pub name: String,
    /// The rendered image of the marker.
    pub image: GrayImage,
    /// Arm encoder readings, radians.
    pub arm_q: Vec<f64>,
    /// Pan-tilt encoder readings, radians (empty for the fixed mount).
    pub pan_tilt_q: Vec<f64>,
    /// True `camera_from_marker` (scoring only).
    pub camera_from_marker: Pose,
}

/// A hand-eye calibration data set.
#[derive(Debug, Clone)]
pub struct HandEyeDataset {
    /// The mount.
    pub mount: Mount,
    /// The arm (SeaArm-2).
    pub arm: ArmModel,
    /// Arm frame carrying the marker (8, the wrist).
    pub ee_frame: usize,
    /// The pan-tilt head, for [`Mount::PanTilt`].
    pub pan_tilt: Option<ArmModel>,
    /// Head frame of the pan-tilt model.
    pub head_frame: usize,
    /// The marker.
    pub marker: ChessboardTarget,
    /// The samples.
    pub samples: Vec<HandEyeSample>,
    /// The truth (scoring only).
    pub truth: HandEyeTruth,
}

/// The optical frame at `eye` looking at `target` with image "up" along world `up`.
pub fn look_at(eye: &Point3, target: &Point3, up: &Vector3<f64>) -> Pose {
    let z = (target - eye).normalize();
    let x = z.cross(up).normalize();
    let y = z.cross(&x);
    let r = Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[x, y, z]));
    Pose::from_parts(
        Translation3::from(eye.coords),
        UnitQuaternion::from_rotation_matrix(&r),
    )
}

/// Generates a hand-eye data set: SeaArm-2 carries the marker on its wrist (frame 8) through
/// random joint configurations; only those where the whole marker is in the image and faces the
/// camera within 55° are kept (as an operator would), `n_per_head` of them per head
/// configuration (one configuration for the fixed mount, six for the pan-tilt). Joint readings
/// come from [`SimArm`]'s quantised, noisy encoders.
///
/// # Errors
/// [`SimError::InvalidParameter`] if too few visible poses are found.
pub fn hand_eye_dataset(
    mount: Mount,
    camera: &CameraModel,
    imaging: &BoardImaging,
    n_per_head: usize,
    seed: u64,
) -> Result<HandEyeDataset, SimError> {
    let arm = ArmModel::seaarm2();
    let arm_arc = Arc::new(arm.clone());
    let ee_frame = 8;
    let marker = marker_board();
    let renderer = BoardRenderer::new(*camera, *imaging)?;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    // Marker on the wrist, tilted, its centre 3 cm out.
    let ee_from_marker = Pose::from_parts(
        Translation3::new(0.03, 0.01, 0.02),
        UnitQuaternion::from_euler_angles(0.3, -1.2, 0.4),
    ) * Pose::translation(-marker.centre().x, -marker.centre().y, 0.0);
    // Where the marker goes: mean wrist position over the joint ranges used.
    let q_range = [(-1.2, 1.2), (-0.6, 1.2), (-1.2, 1.2), (-1.6, 1.6)];
    let mut centre = Vector3::zeros();
    for _ in 0..200 {
        let q: Vec<f64> = q_range
            .iter()
            .map(|&(a, b)| rng.random_range(a..b))
            .collect();
        centre += (arm.fk(&q, 0.0, ee_frame)? * ee_from_marker * marker.centre()).coords;
    }
    let centre = Point3::from(centre / 200.0);
    let eye = centre + Vector3::new(0.45, -0.15, 0.2);
    let base_from_camera0 = look_at(&eye, &centre, &Vector3::z());
    let (pan_tilt, head_frame, heads, base_from_pt, pt_from_camera) = match mount {
        Mount::Fixed => (None, 0, vec![Vec::new()], None, None),
        Mount::PanTilt => {
            let pt = pan_tilt_unit();
            let pt_from_camera = Pose::from_parts(
                Translation3::new(0.02, -0.03, 0.05),
                UnitQuaternion::from_euler_angles(0.2, 0.1, -0.3),
            );
            let head0 = pt.fk(&[0.0, 0.0], 0.0, 2)?;
            let base_from_pt = base_from_camera0 * (head0 * pt_from_camera).inverse();
            let heads = vec![
                vec![0.0, 0.0],
                vec![0.3, 0.15],
                vec![-0.3, 0.12],
                vec![0.25, -0.2],
                vec![-0.2, -0.2],
                vec![0.05, 0.3],
            ];
            (Some(pt), 2, heads, Some(base_from_pt), Some(pt_from_camera))
        }
    };
    let servo = ServoConfig::default();
    let mut samples = Vec::new();
    for (h, head_q) in heads.iter().enumerate() {
        let base_from_camera = match (&pan_tilt, base_from_pt, pt_from_camera) {
            (Some(pt), Some(b), Some(c)) => b * pt.fk(head_q, 0.0, 2)? * c,
            _ => base_from_camera0,
        };
        let camera_from_base = base_from_camera.inverse();
        let mut found = 0;
        let mut tries = 0;
        while found < n_per_head {
            tries += 1;
            if tries > 20_000 {
                return Err(SimError::InvalidParameter {
                    name: "n_per_head".to_owned(),
                    value: n_per_head.to_string(),
                    reason: format!("only {found} visible marker poses in 20000 draws"),
                });
            }
            let q: Vec<f64> = q_range
                .iter()
                .map(|&(a, b)| rng.random_range(a..b))
                .collect();
            let camera_from_marker = camera_from_base * arm.fk(&q, 0.0, ee_frame)? * ee_from_marker;
            let normal = camera_from_marker.rotation * Vector3::z();
            let to_marker = (camera_from_marker * marker.centre()).coords;
            let range = to_marker.norm();
            if !(0.25..0.8).contains(&range) || normal.dot(&to_marker) / range < 0.57 {
                continue;
            }
            let s = marker.square_m;
            let inside = [
                Point3::new(-s, -s, 0.0),
                Point3::new(f64::from(marker.cols) * s, -s, 0.0),
                Point3::new(-s, f64::from(marker.rows) * s, 0.0),
                Point3::new(f64::from(marker.cols) * s, f64::from(marker.rows) * s, 0.0),
            ]
            .iter()
            .all(|p| {
                camera.project(&(camera_from_marker * p)).is_ok_and(|px| {
                    px.x > 5.0
                        && px.y > 5.0
                        && px.x < f64::from(camera.intrinsics.width_px) - 6.0
                        && px.y < f64::from(camera.intrinsics.height_px) - 6.0
                })
            });
            if !inside {
                continue;
            }
            let k = samples.len() as u64;
            let arm_q = SimArm::new(arm_arc.clone(), servo, &q, seed ^ (k << 20)).read_positions();
            let pan_tilt_q = match &pan_tilt {
                Some(pt) => SimArm::new(Arc::new(pt.clone()), servo, head_q, seed ^ (k << 21) ^ 1)
                    .read_positions(),
                None => Vec::new(),
            };
            let image = renderer.render(
                &marker,
                &camera_from_marker,
                seed.wrapping_add(7919 * (k + 1)),
            );
            samples.push(HandEyeSample {
                name: format!("marker_{h}_{found:03}.png"),
                image,
                arm_q,
                pan_tilt_q,
                camera_from_marker,
            });
            found += 1;
        }
    }
    Ok(HandEyeDataset {
        mount,
        arm,
        ee_frame,
        pan_tilt,
        head_frame,
        marker,
        samples,
        truth: HandEyeTruth {
            ee_from_marker,
            base_from_camera: base_from_camera0,
            base_from_pan_tilt: base_from_pt,
            pan_tilt_from_camera: pt_from_camera,
        },
    })
}
