//! Every file reader fed mutations of valid files (`seagrasp_experiments::fuzz`): arm, scanner,
//! vehicle and scene TOML, camera TOML / ROS YAML / OpenCV YAML, PLY, `.bt` / `.ot`, OBJ and
//! STL, MOT text, image folders, ONNX class names. No input may panic; each reader refuses
//! most mutations with an error and accepts the seeds. Crashers found once live in
//! `tests/fuzz-crashers/<reader>/` and are replayed first. The campaign size per reader is
//! `SEAGRASP_FUZZ_INPUTS` (default 1,500); `examples/fuzz_readers.rs` runs longer ones.
#![allow(clippy::unwrap_used, clippy::print_stdout)] // tests, benches and examples may

use seagrasp_experiments::fuzz::{run_campaign, Campaign};
use std::path::{Path, PathBuf};

fn inputs() -> usize {
    std::env::var("SEAGRASP_FUZZ_INPUTS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(1500)
}

/// The seeds plus the kept crashers of `reader`.
fn with_regressions(reader: &str, mut seeds: Vec<Vec<u8>>) -> Vec<Vec<u8>> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fuzz-crashers")
        .join(reader);
    if let Ok(rd) = std::fs::read_dir(&dir) {
        let mut files: Vec<PathBuf> = rd.filter_map(|e| e.ok().map(|e| e.path())).collect();
        files.sort();
        for f in files {
            seeds.push(std::fs::read(f).unwrap());
        }
    }
    seeds
}

fn check(c: &Campaign, seeds: usize) {
    println!(
        "{:<16} {:>6} inputs, {:>5} accepted, {:>5} refused, {} crashers, {:.3} s in all, slowest {:.1} ms; e.g. {:?}",
        c.reader,
        c.inputs,
        c.accepted,
        c.refused,
        c.crashers.len(),
        c.seconds,
        c.slowest_s * 1e3,
        c.example_error
    );
    if let Some(first) = c.crashers.first() {
        let shown: String = String::from_utf8_lossy(&first[..first.len().min(400)]).into_owned();
        panic!(
            "{}: {} inputs panicked; the first ({} bytes): {shown:?}",
            c.reader,
            c.crashers.len(),
            first.len()
        );
    }
    assert!(
        c.accepted >= 1.min(seeds),
        "{}: not even the seeds were accepted",
        c.reader
    );
    assert!(c.refused > 0, "{}: no mutation was refused", c.reader);
}

/// A reader of files: the input is written to `dir/name` first.
fn via_file<'a>(
    dir: &'a Path,
    name: &'a str,
    read: impl Fn(&Path) -> Result<(), String> + 'a,
) -> impl FnMut(&[u8]) -> Result<(), String> + 'a {
    move |b| {
        let p = dir.join(name);
        std::fs::write(&p, b).map_err(|e| e.to_string())?;
        read(&p)
    }
}

fn tmp(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("seagrasp-fuzz-{tag}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn text(b: &[u8]) -> std::borrow::Cow<'_, str> {
    String::from_utf8_lossy(b)
}

#[test]
fn arm_vehicle_and_scanner_toml() {
    use seagrasp_arm::ArmModel;
    let seeds = with_regressions(
        "arm-toml",
        vec![
            ArmModel::seaarm2().to_toml_string().unwrap().into_bytes(),
            ArmModel::eca_arm5e().to_toml_string().unwrap().into_bytes(),
        ],
    );
    let c = run_campaign("arm TOML", &seeds, inputs(), 1, |b| {
        ArmModel::from_toml_str(&text(b), "fuzz.toml")
            .map(|_| ())
            .map_err(|e| e.to_string())
    });
    check(&c, 2);
    let seeds = with_regressions(
        "vehicle-toml",
        vec![seagrasp_vehicle::VehicleModel::girona500()
            .to_toml_string()
            .unwrap()
            .into_bytes()],
    );
    let c = run_campaign("vehicle TOML", &seeds, inputs(), 2, |b| {
        seagrasp_vehicle::VehicleModel::from_toml_str(&text(b), "fuzz.toml")
            .map(|_| ())
            .map_err(|e| e.to_string())
    });
    check(&c, 1);
    let seeds = with_regressions(
        "scanner-toml",
        vec![seagrasp_scanner::ScannerModel::default()
            .to_toml_string()
            .unwrap()
            .into_bytes()],
    );
    let c = run_campaign("scanner TOML", &seeds, inputs(), 3, |b| {
        seagrasp_scanner::ScannerModel::from_toml_str(&text(b), "fuzz.toml")
            .map(|_| ())
            .map_err(|e| e.to_string())
    });
    check(&c, 1);
}

#[test]
fn scene_toml() {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../seagrasp-sim/scenes");
    let seeds = with_regressions(
        "scene-toml",
        vec![std::fs::read(dir.join("example.toml")).unwrap()],
    );
    let c = run_campaign("scene TOML", &seeds, inputs(), 4, |b| {
        seagrasp_sim::Scene::from_toml_str(&text(b), "fuzz.toml", Some(&dir))
            .map(|_| ())
            .map_err(|e| e.to_string())
    });
    check(&c, 1);
}

#[test]
fn camera_files() {
    use seagrasp_calib::camera_file;
    let cam = seagrasp_sim::Scene::builtin("pool-fish")
        .unwrap()
        .camera
        .model;
    let dir = tmp("camera");
    for (name, seed, k) in [
        (
            "camera_info.yaml",
            camera_file::to_ros_yaml(&cam, "arm_camera"),
            5,
        ),
        ("opencv.yaml", camera_file::to_opencv_yaml(&cam, 0.31), 6),
        ("camera.toml", camera_file::to_toml(&cam).unwrap(), 7),
    ] {
        let seeds = with_regressions("camera", vec![seed.into_bytes()]);
        let c = run_campaign(
            name,
            &seeds,
            inputs(),
            k,
            via_file(&dir, name, |p| {
                camera_file::load(p).map(|_| ()).map_err(|e| e.to_string())
            }),
        );
        check(&c, 1);
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn point_clouds() {
    use seagrasp_scanner::{cloud::Encoding, CloudPoint, PointCloud};
    let cloud = PointCloud {
        points: (0..5)
            .map(|i| CloudPoint {
                xyz: [0.1 * f64::from(i), -0.2, 0.5],
                intensity: 100.0 + i as f32,
                step: i,
                u_px: 10.5,
                v_px: 200.0,
            })
            .collect(),
    };
    let mut huge = cloud.to_ply_bytes(Encoding::Binary);
    let at = String::from_utf8_lossy(&huge)
        .find("element vertex 5")
        .unwrap();
    huge.splice(at..at + 16, b"element vertex 1000000000000".iter().copied());
    let seeds = with_regressions(
        "ply",
        vec![
            cloud.to_ply_bytes(Encoding::Ascii),
            cloud.to_ply_bytes(Encoding::Binary),
            // A header that claims 10¹² vertices: refused, not allocated.
            huge,
        ],
    );
    let dir = tmp("ply");
    let c = run_campaign(
        "PLY",
        &seeds,
        inputs(),
        8,
        via_file(&dir, "cloud.ply", |p| {
            PointCloud::load_ply(p)
                .map(|_| ())
                .map_err(|e| e.to_string())
        }),
    );
    check(&c, 2);
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn occupancy_maps() {
    use seagrasp_map::{OccupancyOcTree, OccupancyParams};
    let mut tree = OccupancyOcTree::with_resolution(0.05).unwrap();
    for i in 0..20 {
        let p = seagrasp_geometry::Point3::new(0.05 * f64::from(i), 0.3, -0.1 * f64::from(i % 3));
        tree.update_point(&p, i % 4 != 0).unwrap();
    }
    let mut huge = tree.to_bt_bytes();
    let s = String::from_utf8_lossy(&huge).into_owned();
    let at = s.find("size ").unwrap();
    let end = at + s[at..].find('\n').unwrap();
    huge.splice(at..end, b"size 1000000000000".iter().copied());
    let params = OccupancyParams::default();
    let seeds = with_regressions("bt", vec![tree.to_bt_bytes(), huge]);
    let c = run_campaign(".bt", &seeds, inputs(), 9, |b| {
        OccupancyOcTree::from_bt_bytes(b, params, "fuzz.bt")
            .map(|_| ())
            .map_err(|e| e.to_string())
    });
    check(&c, 1);
    let seeds = with_regressions("ot", vec![tree.to_ot_bytes()]);
    let c = run_campaign(".ot", &seeds, inputs(), 10, |b| {
        OccupancyOcTree::from_ot_bytes(b, params, "fuzz.ot")
            .map(|_| ())
            .map_err(|e| e.to_string())
    });
    check(&c, 1);
}

/// A unit cube's two faces as binary STL.
fn stl_binary() -> Vec<u8> {
    let mut b = vec![0u8; 80];
    b.extend_from_slice(&2u32.to_le_bytes());
    let tris = [
        [[0.0f32, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]],
        [[1.0, 0.0, 0.0], [1.0, 1.0, 0.0], [0.0, 1.0, 0.0]],
    ];
    for t in tris {
        for v in [[0.0f32, 0.0, 1.0]].iter().chain(t.iter()) {
            for x in v {
                b.extend_from_slice(&x.to_le_bytes());
            }
        }
        b.extend_from_slice(&[0, 0]);
    }
    b
}

#[test]
fn meshes() {
    let obj =
        b"# a square\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvn 0 0 1\nf 1//1 2//1 3//1\nf 1 3 4\n"
            .to_vec();
    let stl_ascii = b"solid s\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 1 0\nendloop\nendfacet\nendsolid s\n".to_vec();
    let dir = tmp("mesh");
    for (name, seeds, k) in [
        ("mesh.obj", vec![obj], 11),
        ("mesh.stl", vec![stl_binary(), stl_ascii], 12),
    ] {
        let seeds = with_regressions("mesh", seeds);
        let c = run_campaign(
            name,
            &seeds,
            inputs(),
            k,
            via_file(&dir, name, |p| {
                seagrasp_sim::TriMesh::load(p, 1.0)
                    .map(|_| ())
                    .map_err(|e| e.to_string())
            }),
        );
        check(&c, 1);
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn mot_text_and_model_names() {
    let seeds = with_regressions(
        "mot",
        vec![b"1,1,10.5,20,30,40,0.9,-1,-1,-1\n2,1,11,21,30,40,0.8,-1,-1,-1\n2,3,100,50,20,20,1,-1,-1,-1\n".to_vec()],
    );
    let c = run_campaign("MOT", &seeds, inputs(), 13, |b| {
        seagrasp_vision::mot::parse_mot(&text(b))
            .map(|_| ())
            .map_err(|e| e.to_string())
    });
    check(&c, 1);
    let seeds = with_regressions("names", vec![b"{0: 'fish', 1: 'fish_skeleton'}".to_vec()]);
    let c = run_campaign("ONNX names", &seeds, inputs(), 14, |b| {
        seagrasp_vision::yolo::parse_names(&text(b))
            .map(|_| ())
            .map_err(|e| e.to_string())
    });
    check(&c, 1);
}

#[test]
fn image_folders() {
    let mut png = Vec::new();
    image::GrayImage::from_fn(16, 12, |x, y| image::Luma([((x * 16 + y * 5) % 256) as u8]))
        .write_with_encoder(image::codecs::png::PngEncoder::new(&mut png))
        .unwrap();
    let seeds = with_regressions("image", vec![png]);
    let dir = tmp("images");
    // Fewer inputs: each decodes an image.
    let c = run_campaign(
        "image folder",
        &seeds,
        inputs() / 3,
        15,
        via_file(&dir, "view_000.png", |_| {
            seagrasp_calib::io::load_image_folder(&dir)
                .map(|_| ())
                .map_err(|e| e.to_string())
        }),
    );
    check(&c, 1);
    std::fs::remove_dir_all(&dir).ok();
}
