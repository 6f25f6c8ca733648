//! Simulated calibration data for the laser scanner's four-step calibration (paper 2, §4.1):
//!
//! 1. §4.1.1 in-air chessboard views for the camera;
//! 2. §4.1.2 in-air laser data: a planar target at several poses, each seen once with its
//!    chessboard (for the plane's pose) and once per galvanometer step with the laser stripe on
//!    it;
//! 3. §4.1.3 underwater chessboard views seen through the camera port;
//! 4. §4.1.4 underwater laser data, as (2) but through both ports.
//!
//! The in-air sets are taken **before the viewports are fitted** (camera, galvanometer and laser
//! on the bench): their true model is the scanner's with both ports removed and air outside
//! ([`in_air`]). That is what makes the paper's split exact — the in-air steps estimate no port
//! parameter and see none.
//!
//! Everything a calibration consumes is what a real rig gives: 8-bit images (the board renderer's
//! blur, uneven light, read and shot noise; the stripe renderer's speckle, shot and read noise,
//! backscatter under water) and the galvanometer step of each stripe frame. The target is a
//! large white plane with the chessboard printed on it; the stripe frames are rendered on a
//! uniformly white plane (the renderer does not modulate the stripe by the printed squares). The
//! true model and poses are returned beside the data for scoring only.

use crate::calibration::{calibration_board, BoardView};
use image::GrayImage;
use nalgebra::{Point3, Translation3, UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use seagrasp_geometry::{CameraModel, Pose};
use seagrasp_scanner::{PoseRpy, Scanner, ScannerModel};
use seagrasp_sim::board::{random_board_pose, BoardImaging, BoardRenderer, ChessboardTarget};
use seagrasp_sim::laser_scan::{look_at, ScanSimulator, StripeConfig};
use seagrasp_sim::scene::{Material, ObjectClass, Scene, SceneObject};
use seagrasp_sim::SimError;
use seagrasp_sim::TriMesh;
use seagrasp_sim::WaterOptics;
use std::sync::Arc;

/// What to render.
#[derive(Debug, Clone, PartialEq)]
pub struct ScannerDataConfig {
    /// In-air chessboard views (§4.1.1).
    pub air_camera_views: usize,
    /// In-air target poses with stripes (§4.1.2).
    pub air_laser_poses: usize,
    /// Underwater chessboard views (§4.1.3).
    pub water_camera_views: usize,
    /// Underwater target poses with stripes (§4.1.4).
    pub water_laser_poses: usize,
    /// Galvanometer steps at which a stripe frame is taken for every target pose.
    pub steps: Vec<i32>,
    /// The chessboard.
    pub board: ChessboardTarget,
    /// Board image degradations.
    pub board_imaging: BoardImaging,
    /// Stripe image formation (noise on by default).
    pub stripe: StripeConfig,
    /// Camera-to-target distances of the laser targets, metres.
    pub range_m: (f64, f64),
    /// Camera-to-board distances of the camera views (closer, so the board covers more of the
    /// image and the distortion is seen), metres.
    pub camera_range_m: (f64, f64),
}

impl Default for ScannerDataConfig {
    /// 12 + 12 chessboard views at 0.33–0.6 m, 6 + 6 target poses at 0.4–0.8 m, 9 steps from
    /// −1000 to 1000 (±8° mechanical), the 9 × 6 board of 25 mm squares, noise on.
    fn default() -> Self {
        Self {
            air_camera_views: 12,
            air_laser_poses: 6,
            water_camera_views: 12,
            water_laser_poses: 6,
            steps: (-4..=4).map(|k| 250 * k).collect(),
            board: calibration_board(),
            board_imaging: BoardImaging::default(),
            stripe: StripeConfig::default(),
            range_m: (0.4, 0.8),
            camera_range_m: (0.33, 0.6),
        }
    }
}

/// One target pose: the chessboard image and one stripe frame per step.
#[derive(Debug, Clone)]
pub struct LaserTargetView {
    /// Name (`pose_NN`).
    pub name: String,
    /// The chessboard printed on the target plane.
    pub board_image: GrayImage,
    /// `(step, stripe frame)` in step order.
    pub frames: Vec<(i32, GrayImage)>,
    /// True `camera_from_board` (scoring only).
    pub camera_from_board: Pose,
}

/// A whole scanner calibration data set.
#[derive(Debug, Clone)]
pub struct ScannerCalibrationData {
    /// The true model (scoring only).
    pub truth: ScannerModel,
    /// The chessboard.
    pub board: ChessboardTarget,
    /// §4.1.1 views.
    pub air_camera: Vec<BoardView>,
    /// §4.1.2 target poses.
    pub air_laser: Vec<LaserTargetView>,
    /// §4.1.3 views.
    pub water_camera: Vec<BoardView>,
    /// §4.1.4 target poses.
    pub water_laser: Vec<LaserTargetView>,
}

/// The scanner on the bench: `model` with both viewports removed (zero thickness, the index of
/// air) and air outside. Its rays are the in-air rays of §4.1.1–4.1.2.
pub fn in_air(model: &ScannerModel) -> ScannerModel {
    let mut m = *model;
    m.media.n_water = m.media.n_air;
    for port in [&mut m.laser_port, &mut m.camera_port] {
        port.thickness_m = 0.0;
        port.n_material = m.media.n_air;
    }
    m
}

/// A scanner "as built": `nominal` (the design) with seeded manufacturing and assembly errors
/// on every parameter the calibration estimates — intrinsics ±1 %, principal point ±6 px,
/// distortion, the mirror and laser poses ±2 mm / ±0.4°, ρ ±0.5 %, δ ±0.3 mm, the port normals
/// ±0.4°, offsets ±2 mm and thicknesses ±0.5 mm. Refractive indices, the laser's aperture and
/// the mirror's size are kept (specifications, not calibrated).
pub fn as_built(nominal: &ScannerModel, seed: u64) -> ScannerModel {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut u = |a: f64| rng.random_range(-a..=a);
    let mut m = *nominal;
    let k = &mut m.camera.intrinsics;
    k.fx_px *= 1.0 + u(0.01);
    k.fy_px *= 1.0 + u(0.01);
    k.cx_px += u(6.0);
    k.cy_px += u(6.0);
    let d = &mut m.camera.distortion;
    d.k1 += u(0.02);
    d.k2 += u(0.01);
    d.p1 += u(2e-4);
    d.p2 += u(2e-4);
    let jitter = |p: &PoseRpy, u: &mut dyn FnMut(f64) -> f64| {
        let rot = UnitQuaternion::from_euler_angles(
            u(0.4f64.to_radians()),
            u(0.4f64.to_radians()),
            u(0.4f64.to_radians()),
        );
        let pose = p.to_pose();
        PoseRpy::from_pose(&Pose::from_parts(
            Translation3::from(pose.translation.vector + Vector3::new(u(2e-3), u(2e-3), u(2e-3))),
            pose.rotation * rot,
        ))
    };
    m.mirror.camera_from_mirror = jitter(&m.mirror.camera_from_mirror, &mut u);
    m.camera_from_laser = jitter(&m.camera_from_laser, &mut u);
    m.mirror.step_rad *= 1.0 + u(0.005);
    m.mirror.surface_offset_m += u(3e-4);
    for port in [&mut m.laser_port, &mut m.camera_port] {
        let n = Vector3::from(port.normal).normalize();
        let tilt =
            UnitQuaternion::from_euler_angles(u(0.4f64.to_radians()), u(0.4f64.to_radians()), 0.0);
        let n = tilt * n;
        port.normal = [n.x, n.y, n.z];
        port.offset_m += u(2e-3);
        port.thickness_m = (port.thickness_m + u(5e-4)).max(1e-3);
    }
    m
}

fn invalid(name: &str, value: String, reason: String) -> SimError {
    SimError::InvalidParameter {
        name: name.to_owned(),
        value,
        reason,
    }
}

/// The pinhole that approximates the camera looking into water: focal lengths times
/// `n_water / n_air` (paraxial refraction at a flat port).
fn water_pinhole(model: &ScannerModel) -> CameraModel {
    let mut c = model.camera;
    let r = model.media.n_water / model.media.n_air;
    c.intrinsics.fx_px *= r;
    c.intrinsics.fy_px *= r;
    c
}

/// A random board pose whose outline (plus a square) is inside the image as the scanner sees it:
/// through the camera port under water (`underwater`), directly in air otherwise.
fn board_pose(
    scanner: &Scanner,
    board: &ChessboardTarget,
    range_m: (f64, f64),
    underwater: bool,
    rng: &mut ChaCha8Rng,
) -> Result<Pose, SimError> {
    let cam = if underwater {
        water_pinhole(scanner.model())
    } else {
        *scanner.camera()
    };
    let k = cam.intrinsics;
    let s = board.square_m;
    let outline = [
        Point3::new(-s, -s, 0.0),
        Point3::new(f64::from(board.cols) * s, -s, 0.0),
        Point3::new(-s, f64::from(board.rows) * s, 0.0),
        Point3::new(f64::from(board.cols) * s, f64::from(board.rows) * s, 0.0),
    ];
    for _ in 0..50 {
        let pose = random_board_pose(&cam, board, range_m, 0.6, 12.0, rng)?;
        let inside = outline.iter().all(|p| {
            scanner.project_water_point(&(pose * p)).is_ok_and(|px| {
                px.x > 8.0
                    && px.y > 8.0
                    && px.x < f64::from(k.width_px) - 9.0
                    && px.y < f64::from(k.height_px) - 9.0
            })
        });
        if inside {
            return Ok(pose);
        }
    }
    Err(invalid(
        "range_m",
        format!("{range_m:?}"),
        "no board pose within 50 draws keeps the board inside the image".to_owned(),
    ))
}

/// Renders `n` chessboard views at `range_m`, in air through `scanner` (its ports removed, see
/// [`in_air`]) or under water through its camera port.
///
/// # Errors
/// [`SimError::InvalidParameter`] for a bad board, camera or range.
pub fn board_views(
    scanner: &Scanner,
    config: &ScannerDataConfig,
    n: usize,
    underwater: bool,
    range_m: (f64, f64),
    seed: u64,
) -> Result<Vec<BoardView>, SimError> {
    config.board.validate()?;
    let renderer = BoardRenderer::new(*scanner.camera(), config.board_imaging)?;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let poses = (0..n)
        .map(|_| board_pose(scanner, &config.board, range_m, underwater, &mut rng))
        .collect::<Result<Vec<_>, _>>()?;
    Ok(poses
        .par_iter()
        .enumerate()
        .map(|(i, pose)| {
            let s = seed.wrapping_mul(1000).wrapping_add(i as u64);
            let image = if underwater {
                renderer.render_through_port(&config.board, pose, s, scanner)
            } else {
                renderer.render(&config.board, pose, s)
            };
            BoardView {
                name: format!("board_{i:03}.png"),
                image,
                camera_from_board: *pose,
            }
        })
        .collect())
}

/// Where the scanner stands in the simulated pool for the laser data: mid-depth, looking along
/// the pool, far from every wall.
fn rig_pose() -> Pose {
    let eye = Point3::new(1.5, 0.0, 0.75);
    look_at(eye, eye + Vector3::x(), Vector3::z())
}

/// The target plane (3 m square, matte white: it fills the image) at `camera_from_board` in a pool whose water is
/// `water`, with the scanner at [`rig_pose`].
fn target_scene(camera_from_board: &Pose, board: &ChessboardTarget, water: WaterOptics) -> Scene {
    let mut scene = Scene::empty("scanner calibration target");
    scene.water = water;
    // The quad faces +z of its frame; turn it to face the camera.
    let normal = camera_from_board.rotation * Vector3::z();
    let towards = -(camera_from_board * board.centre()).coords;
    let flip = if normal.dot(&towards) < 0.0 {
        UnitQuaternion::from_euler_angles(std::f64::consts::PI, 0.0, 0.0)
    } else {
        UnitQuaternion::identity()
    };
    let c = board.centre();
    let pose =
        rig_pose() * *camera_from_board * Pose::from_parts(Translation3::new(c.x, c.y, 0.0), flip);
    scene.objects.push(SceneObject {
        name: "target".into(),
        class: ObjectClass::Other,
        mesh: Arc::new(TriMesh::quad(3.0, 3.0)),
        material: Material::matte([0.8, 0.8, 0.8]),
        pose,
        markers: Vec::new(),
        length_m: None,
    });
    scene
}

/// Water without attenuation or scattering (the bench in air).
fn clear_air() -> WaterOptics {
    WaterOptics {
        beta_d_per_m: [0.0; 3],
        beta_b_per_m: [0.0; 3],
        veiling_light: [0.0; 3],
    }
}

/// Renders `n` target poses: a chessboard view and a stripe frame per step each, in air
/// (`scanner` should then be an [`in_air`] model) or under water (the pool's clean water).
///
/// # Errors
/// [`SimError::InvalidParameter`] for a bad board, range or stripe setting.
pub fn laser_views(
    scanner: &Scanner,
    config: &ScannerDataConfig,
    n: usize,
    underwater: bool,
    seed: u64,
) -> Result<Vec<LaserTargetView>, SimError> {
    let boards = board_views(scanner, config, n, underwater, config.range_m, seed)?;
    let water = if underwater {
        WaterOptics::pool()
    } else {
        clear_air()
    };
    boards
        .into_iter()
        .enumerate()
        .map(|(i, b)| {
            let scene = target_scene(&b.camera_from_board, &config.board, water);
            let sim = ScanSimulator::new(
                scanner.clone(),
                &scene,
                rig_pose(),
                config.stripe,
                seed.wrapping_add(7919 * (i as u64 + 1)),
            )?;
            let frames: Vec<(i32, GrayImage)> = config
                .steps
                .par_iter()
                .map(|&s| (s, sim.render_frame(s)))
                .collect();
            Ok(LaserTargetView {
                name: format!("pose_{i:02}"),
                board_image: b.image,
                frames,
                camera_from_board: b.camera_from_board,
            })
        })
        .collect()
}

/// Renders the four data sets of §4.1 for the scanner `truth` (seeded).
///
/// # Errors
/// [`SimError::InvalidParameter`] for an invalid model, board, range or stripe setting.
pub fn scanner_calibration_data(
    truth: &ScannerModel,
    config: &ScannerDataConfig,
    seed: u64,
) -> Result<ScannerCalibrationData, SimError> {
    let model_err =
        |e: seagrasp_scanner::ScannerError| invalid("scanner model", String::new(), e.to_string());
    let water = Scanner::new(*truth).map_err(model_err)?;
    let air = Scanner::new(in_air(truth)).map_err(model_err)?;
    if config.steps.is_empty() {
        return Err(invalid(
            "steps",
            "[]".to_owned(),
            "need at least one galvanometer step".to_owned(),
        ));
    }
    Ok(ScannerCalibrationData {
        truth: *truth,
        board: config.board,
        air_camera: board_views(
            &air,
            config,
            config.air_camera_views,
            false,
            config.camera_range_m,
            seed,
        )?,
        air_laser: laser_views(&air, config, config.air_laser_poses, false, seed + 1)?,
        water_camera: board_views(
            &water,
            config,
            config.water_camera_views,
            true,
            config.camera_range_m,
            seed + 2,
        )?,
        water_laser: laser_views(&water, config, config.water_laser_poses, true, seed + 3)?,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use seagrasp_scanner::peaks::{extract_rows, ExtractConfig};

    #[test]
    fn in_air_model_is_a_pinhole_with_straight_laser_rays() {
        let m = in_air(&ScannerModel::default());
        let s = Scanner::new(m).unwrap();
        // The laser ray after the mirror continues unrefracted.
        let p = s.trace_laser(300, 0.1).unwrap();
        let (d1, d3) = (p.rays[1].direction, p.rays[3].direction);
        assert!((d1.into_inner() - d3.into_inner()).norm() < 1e-12);
        assert!(p.rays[1].distance_to_point(&p.rays[3].origin) < 1e-12);
    }

    #[test]
    fn as_built_differs_from_nominal_but_stays_valid() {
        let n = ScannerModel::default();
        let b = as_built(&n, 3);
        Scanner::new(b).unwrap();
        assert_ne!(b.mirror.step_rad, n.mirror.step_rad);
        assert_ne!(b.camera_port.offset_m, n.camera_port.offset_m);
        assert_eq!(b.media, n.media);
        assert_eq!(as_built(&n, 3), b, "seeded");
    }

    #[test]
    fn underwater_stripe_falls_where_the_true_light_meets_the_target() {
        // A small camera so the test stays fast.
        let mut m = ScannerModel::default();
        m.camera.intrinsics.width_px = 320;
        m.camera.intrinsics.height_px = 256;
        m.camera.intrinsics.fx_px = 350.0;
        m.camera.intrinsics.fy_px = 350.0;
        m.camera.intrinsics.cx_px = 159.5;
        m.camera.intrinsics.cy_px = 127.5;
        let s = Scanner::new(m).unwrap();
        let config = ScannerDataConfig {
            steps: vec![0],
            stripe: StripeConfig::noiseless(),
            ..ScannerDataConfig::default()
        };
        let views = laser_views(&s, &config, 1, true, 5).unwrap();
        let v = &views[0];
        let (_, frame) = &v.frames[0];
        let dets = extract_rows(frame.as_raw(), 320, &ExtractConfig::default());
        assert!(dets.len() > 50, "{} detections", dets.len());
        // Every detection's refracted ray meets the target plane at a point the step-0 light
        // passes through: its distance to the nearest traced laser ray is tiny.
        let cb = v.camera_from_board;
        let n = cb.rotation * Vector3::z();
        let off = n.dot(&cb.translation.vector);
        let rays: Vec<_> = (0..400)
            .filter_map(|k| {
                let a = -0.39 + 0.78 * k as f64 / 399.0;
                s.trace_laser(0, a).ok().map(|p| *p.in_water())
            })
            .collect();
        let mut worst: f64 = 0.0;
        for d in dets.iter().step_by(10) {
            let r = *s
                .trace_pixel(&seagrasp_geometry::Point2::new(
                    d.column_px,
                    f64::from(d.row),
                ))
                .unwrap()
                .in_water();
            let t = (off - n.dot(&r.origin.coords)) / n.dot(&r.direction);
            let p = r.at(t);
            let dist = rays
                .iter()
                .map(|q| q.distance_to_point(&p))
                .fold(f64::INFINITY, f64::min);
            worst = worst.max(dist);
        }
        // Rays 0.11° apart at ≤ 1 m are ≤ 1 mm apart; peak extraction adds a fraction of that.
        assert!(worst < 1.5e-3, "worst {worst} m");
    }
}
