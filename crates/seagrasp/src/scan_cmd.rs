//! `seagrasp scan`: a simulated scan with paper 2's underwater laser scanner — frames rendered
//! by the simulator, the line extracted, points triangulated — written as a point cloud (PLY
//! or PCD), optionally with the camera frames and a picture of the cloud coloured by distance
//! to the background (paper 2, Figs. 1b and 12).

use anyhow::{bail, Context, Result};
use clap::{Args, ValueEnum};
use indicatif::{ProgressBar, ProgressStyle};
use nalgebra::{Point3, Vector3};
use seagrasp_experiments::prism::prism_setup;
use seagrasp_scanner::cloud::Encoding;
use seagrasp_scanner::cone::ConeFitConfig;
use seagrasp_scanner::peaks::{ExtractConfig, PeakEstimator};
use seagrasp_scanner::planes::{msac_plane, MsacConfig};
use seagrasp_scanner::timing::FrameRateModel;
use seagrasp_scanner::Triangulation;
use seagrasp_scanner::{ConeTable, PointCloud, Scanner, ScannerModel, StepRange};
use seagrasp_sim::laser_scan::{look_at, ScanSimulator, StripeConfig};
use seagrasp_sim::Scene;
use serde_json::json;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Triangulation method on the command line.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Method {
    /// Elliptic cone per mirror step, closed-form intersection (paper 2, §4.1.5).
    Cone,
    /// Ray–ray distance minimised over the laser angle α (paper 2, §3.1).
    RayRay,
}

/// Peak estimator on the command line.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Estimator {
    /// Gaussian three-point log fit.
    Gaussian,
    /// Centre of mass.
    CentreOfMass,
    /// Blais–Rioux derivative zero crossing.
    BlaisRioux,
}

impl Estimator {
    pub fn peak(self) -> PeakEstimator {
        match self {
            Self::Gaussian => PeakEstimator::Gaussian,
            Self::CentreOfMass => PeakEstimator::CentreOfMass,
            Self::BlaisRioux => PeakEstimator::BlaisRioux,
        }
    }
}

#[derive(Debug, Args)]
pub struct ScanArgs {
    /// Scene: `prism` (the §5.1 prism, pose 0), a built-in simulator scene or a TOML file.
    #[arg(long, default_value = "prism")]
    scene: String,
    /// Output cloud, `.ply` or `.pcd`.
    #[arg(long)]
    out: PathBuf,
    /// Lines per scan (mirror positions across the ±9° sweep).
    #[arg(long, default_value_t = 226)]
    steps: u32,
    /// Write every camera frame as PNG into this folder.
    #[arg(long)]
    frames: Option<PathBuf>,
    /// Write a PNG of the cloud coloured by distance to the background plane.
    #[arg(long)]
    png: Option<PathBuf>,
    /// Scanner model (TOML); the built-in reference scanner otherwise.
    #[arg(long)]
    model: Option<PathBuf>,
    /// Write the scanner model used to this TOML file.
    #[arg(long)]
    save_model: Option<PathBuf>,
    /// Triangulation method.
    #[arg(long, value_enum, default_value = "cone")]
    method: Method,
    /// Sub-pixel peak estimator.
    #[arg(long, value_enum, default_value = "gaussian")]
    estimator: Estimator,
    /// Camera position in the world, `x,y,z` metres (for non-prism scenes; default 0.65 m above
    /// (0.35, 0, 0), looking down).
    #[arg(long, value_parser = crate::parse_list)]
    eye: Option<crate::NumList>,
    /// Point looked at, `x,y,z` metres.
    #[arg(long, value_parser = crate::parse_list)]
    target: Option<crate::NumList>,
    /// Text encoding of the cloud instead of binary.
    #[arg(long)]
    ascii: bool,
    /// Noise-free frames (no speckle, shot or read noise).
    #[arg(long)]
    noiseless: bool,
    /// Seed of all noise.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Machine-readable output.
    #[arg(long)]
    json: bool,
}

fn point3(list: &Option<crate::NumList>, name: &str, default: [f64; 3]) -> Result<Point3<f64>> {
    match list {
        None => Ok(Point3::from(default)),
        Some(l) if l.0.len() == 3 => Ok(Point3::new(l.0[0], l.0[1], l.0[2])),
        Some(l) => bail!("--{name} takes x,y,z (3 numbers), got {}", l.0.len()),
    }
}

/// Loads the scanner model from a file or the built-in default.
pub fn load_scanner(model: &Option<PathBuf>) -> Result<Scanner> {
    let m = match model {
        Some(p) => ScannerModel::from_toml_file(p)?,
        None => ScannerModel::default(),
    };
    Ok(Scanner::new(m)?)
}

/// Bar for long loops, hidden with `--json`.
pub fn bar(len: u64, json: bool, what: &str) -> ProgressBar {
    let bar = if json {
        ProgressBar::hidden()
    } else {
        ProgressBar::new(len)
    };
    bar.set_style(
        ProgressStyle::with_template(&format!(
            "{{spinner}} {what} [{{bar:40}}] {{pos}}/{{len}} {{elapsed}}"
        ))
        .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    bar
}

/// Fits the cones of every step, in parallel.
pub fn fit_cones(scanner: &Scanner, steps: &StepRange) -> Result<ConeTable> {
    Ok(ConeTable::fit(scanner, steps, &ConeFitConfig::default())?)
}

pub fn run(args: ScanArgs) -> Result<()> {
    if args.steps == 0 || args.steps > 2251 {
        bail!(
            "--steps must be in 1..=2251 (the 0.008° galvanometer steps of a ±9° sweep), got {}",
            args.steps
        );
    }
    let scanner = load_scanner(&args.model)?;
    if let Some(p) = &args.save_model {
        scanner.model().save_toml(p)?;
    }
    let (scene, world_from_camera) = if args.scene == "prism" {
        let s = prism_setup(0, args.seed);
        (s.scene, s.world_from_camera)
    } else {
        let scene = Scene::load(&args.scene)?;
        let eye = point3(&args.eye, "eye", [0.35, 0.0, 0.65])?;
        let target = point3(&args.target, "target", [0.35, 0.0, 0.0])?;
        if (target - eye).norm() < 1e-6 {
            bail!("--eye and --target coincide");
        }
        (scene, look_at(eye, target, Vector3::x()))
    };
    let stripe = if args.noiseless {
        StripeConfig::noiseless()
    } else {
        StripeConfig::default()
    };
    let sim = ScanSimulator::new(
        scanner.clone(),
        &scene,
        world_from_camera,
        stripe,
        args.seed,
    )?;
    let steps = StepRange::centred(1125, args.steps)?;
    let t0 = Instant::now();
    // Cones are fitted either way: with ray–ray triangulation they serve the comparison.
    let cones = fit_cones(&scanner, &steps)?;
    let cone_s = t0.elapsed().as_secs_f64();
    let cone_residual = Some(cones.worst_residual());
    let method = match args.method {
        Method::Cone => Triangulation::Cones(cones.clone()),
        Method::RayRay => Triangulation::RayRay,
    };
    if let Some(dir) = &args.frames {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    let extract = ExtractConfig {
        estimator: args.estimator.peak(),
        ..ExtractConfig::default()
    };
    let pb = bar(u64::from(args.steps), args.json, "frames");
    let frame_errors = std::sync::Mutex::new(Vec::<String>::new());
    let t1 = Instant::now();
    let scan = seagrasp_experiments::scan::scan(&sim, &steps, &extract, &method, &|step, frame| {
        if let Some(dir) = &args.frames {
            let path = dir.join(format!("frame_{:+05}.png", step));
            if let Err(e) = frame.save(&path) {
                if let Ok(mut v) = frame_errors.lock() {
                    v.push(format!("{}: {e}", path.display()));
                }
            }
        }
        pb.inc(1);
    });
    pb.finish_and_clear();
    let scan_s = t1.elapsed().as_secs_f64();
    if let Some(e) = frame_errors.lock().ok().and_then(|v| v.first().cloned()) {
        bail!("writing frames: {e}");
    }
    let encoding = if args.ascii {
        Encoding::Ascii
    } else {
        Encoding::Binary
    };
    scan.cloud.save(&args.out, encoding)?;
    if let Some(p) = &args.png {
        cloud_png(
            &scan.cloud,
            &scanner,
            p,
            &format!("{} — distance to background", args.scene),
        )?;
    }
    let compare = compare_methods(&scan.cloud, &scanner, &cones);
    let timing =
        FrameRateModel::default().timing(f64::from(steps.stride) * scanner.model().mirror.step_rad);
    let report = json!({
        "scene": args.scene,
        "out": args.out.display().to_string(),
        "points": scan.cloud.len(),
        "frames": scan.frames,
        "untriangulated": scan.failed,
        "method": format!("{:?}", args.method),
        "estimator": args.estimator.peak().name(),
        "cone_fit_s": cone_s,
        "cone_residual_m": cone_residual.map(|(rms, max)| json!({"worst_rms": rms, "worst_max": max})),
        "cone_vs_ray_ray_m": compare,
        "scan_s": scan_s,
        "ms_per_frame": 1e3 * scan_s / scan.frames.max(1) as f64,
        "frame_rate_model": timing,
    });
    if args.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        println!(
            "{} points from {} frames ({} detections not triangulated) → {}",
            scan.cloud.len(),
            scan.frames,
            scan.failed,
            args.out.display()
        );
        println!(
            "simulated scan {:.2} s ({:.1} ms/frame, rendering + extraction + triangulation); cone fits {:.2} s",
            scan_s,
            1e3 * scan_s / scan.frames.max(1) as f64,
            cone_s
        );
        if let Some((rms, max)) = cone_residual {
            println!(
                "cone fit residual: worst RMS {:.1} µm, worst max {:.1} µm",
                rms * 1e6,
                max * 1e6
            );
        }
        if let Some(c) = &compare {
            println!(
                "cone vs ray-ray triangulation of {} detections: mean {:.1} µm, max {:.1} µm apart",
                c["points"],
                c["mean"].as_f64().unwrap_or(f64::NAN) * 1e6,
                c["max"].as_f64().unwrap_or(f64::NAN) * 1e6
            );
        }
        if let Some(t) = timing {
            println!(
                "frame-rate model at {:.3}° steps: {} lines, {:.2} scans/s",
                t.step_rad.to_degrees(),
                t.lines,
                t.scan_rate_hz
            );
        }
    }
    Ok(())
}

/// Triangulates up to 4000 of the cloud's detections both ways — (a) ray–ray over α and (b)
/// the step's elliptic cone — and reports how far apart the two points are.
fn compare_methods(
    cloud: &PointCloud,
    scanner: &Scanner,
    table: &ConeTable,
) -> Option<serde_json::Value> {
    use seagrasp_scanner::triangulate::triangulate_ray_ray;
    let every = (cloud.len() / 4000).max(1);
    let sample: Vec<_> = cloud.points.iter().step_by(every).collect();
    let (mut sum, mut max, mut n) = (0.0f64, 0.0f64, 0usize);
    for p in sample {
        let px = nalgebra::Point2::new(f64::from(p.u_px), f64::from(p.v_px));
        let Ok(path) = scanner.trace_pixel(&px) else {
            continue;
        };
        let ray = path.in_water();
        if let (Ok(a), Ok(b)) = (
            triangulate_ray_ray(scanner, p.step, ray),
            table.triangulate(p.step, ray),
        ) {
            let d = (a.point - b.point).norm();
            sum += d;
            max = max.max(d);
            n += 1;
        }
    }
    (n > 0).then(|| json!({"points": n, "mean": sum / n as f64, "max": max}))
}

/// Jet-like colour map on `[0, 1]` (blue → cyan → yellow → red).
fn jet(t: f64) -> (u8, u8, u8) {
    let t = t.clamp(0.0, 1.0);
    let c = |x: f64| (255.0 * (1.5 - (4.0 * t - x).abs()).clamp(0.0, 1.0)) as u8;
    (c(3.0), c(2.0), c(1.0))
}

/// Draws the cloud at its pixels, coloured by the distance of every point to the dominant
/// plane (the background), with a colour bar in millimetres.
pub fn cloud_png(cloud: &PointCloud, scanner: &Scanner, path: &Path, title: &str) -> Result<()> {
    use plotters::prelude::*;
    crate::plot::register_font();
    let pts: Vec<Point3<f64>> = cloud.points.iter().map(|p| Point3::from(p.xyz)).collect();
    let idx: Vec<usize> = (0..pts.len()).collect();
    let bg = msac_plane(
        &pts,
        &idx,
        &MsacConfig {
            threshold_m: 2e-3,
            ..MsacConfig::default()
        },
    )
    .context("no background plane in the cloud")?;
    // Distance towards the camera (positive for points standing out of the background).
    let sign = if bg.offset_m > 0.0 { -1.0 } else { 1.0 };
    let dist: Vec<f64> = pts.iter().map(|p| sign * bg.distance(p)).collect();
    let mut sorted = dist.clone();
    sorted.sort_by(f64::total_cmp);
    let hi = sorted[(sorted.len() as f64 * 0.995) as usize % sorted.len().max(1)].max(1e-3);
    let k = scanner.camera().intrinsics;
    let (w, h) = (k.width_px, k.height_px);
    let err = |e: String| anyhow::anyhow!("plot {}: {e}", path.display());
    let root = BitMapBackend::new(path, (w + 160, h + 60)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(e.to_string()))?;
    let (head, body) = root.split_vertically(50);
    head.titled(title, ("sans-serif", 26))
        .map_err(|e| err(e.to_string()))?;
    let (img, legend) = body.split_horizontally(w);
    img.fill(&BLACK).map_err(|e| err(e.to_string()))?;
    for (p, d) in cloud.points.iter().zip(&dist) {
        let (r, g, b) = jet(d / hi);
        let (u, v) = (p.u_px.round() as i32, p.v_px.round() as i32);
        for (du, dv) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
            img.draw_pixel((u + du, v + dv), &RGBColor(r, g, b))
                .map_err(|e| err(e.to_string()))?;
        }
    }
    let bar_h = h as i32 - 80;
    for y in 0..bar_h {
        let (r, g, b) = jet(1.0 - f64::from(y) / f64::from(bar_h));
        legend
            .draw(&Rectangle::new(
                [(20, 40 + y), (50, 41 + y)],
                RGBColor(r, g, b).filled(),
            ))
            .map_err(|e| err(e.to_string()))?;
    }
    for frac in [0.0, 0.25, 0.5, 0.75, 1.0] {
        let y = 40 + ((1.0 - frac) * f64::from(bar_h)) as i32;
        legend
            .draw(&Text::new(
                format!("{:.0} mm", frac * hi * 1e3),
                (58, y - 7),
                ("sans-serif", 16),
            ))
            .map_err(|e| err(e.to_string()))?;
    }
    legend
        .draw(&Text::new("distance", (10, 12), ("sans-serif", 16)))
        .map_err(|e| err(e.to_string()))?;
    root.present().map_err(|e| err(e.to_string()))?;
    Ok(())
}
