//! `seagrasp scan`: a simulated scan with paper 2's underwater laser scanner — frames rendered
//! by the simulator, the line extracted, points triangulated — written as a point cloud (PLY
//! or PCD), optionally with the camera frames and a picture of the cloud coloured by distance
//! to the background (paper 2, Figs. 1b and 12). The pipeline is
//! [`seagrasp_experiments::scan_pipeline`]; this module parses, calls, writes and reports.

use crate::args::scan::{Method, ScanArgs};
use crate::output::{emit, JsonLayout, Report};
use anyhow::{bail, Context, Result};
use indicatif::{ProgressBar, ProgressStyle};
use nalgebra::Point3;
use seagrasp_experiments::scan_pipeline::{
    run_scan, scan_view, MethodComparison, ScanJob, TriangulationKind, PRISM_SCENE,
};
use seagrasp_scanner::cloud::Encoding;
use seagrasp_scanner::peaks::ExtractConfig;
use seagrasp_scanner::planes::{msac_plane, MsacConfig};
use seagrasp_scanner::timing::ScanTiming;
use seagrasp_scanner::{PointCloud, Scanner, ScannerModel};
use seagrasp_sim::laser_scan::StripeConfig;
use serde::Serialize;
use std::fmt::Write;
use std::path::{Path, PathBuf};

fn point3(list: &Option<crate::NumList>, name: &str) -> Result<Option<Point3<f64>>> {
    match list {
        None => Ok(None),
        Some(l) if l.0.len() == 3 => Ok(Some(Point3::new(l.0[0], l.0[1], l.0[2]))),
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

/// The library's triangulation kind of the command line's method.
pub fn triangulation_kind(m: Method) -> TriangulationKind {
    match m {
        Method::Cone => TriangulationKind::Cone,
        Method::RayRay => TriangulationKind::RayRay,
    }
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

/// The worst cone-fit residuals, metres.
#[derive(Debug, Serialize)]
struct ConeResidual {
    worst_rms: f64,
    worst_max: f64,
}

/// `scan`: what was scanned and written, and how long it took.
#[derive(Debug, Serialize)]
pub struct ScanReport {
    scene: String,
    out: String,
    points: usize,
    frames: usize,
    untriangulated: usize,
    method: String,
    estimator: &'static str,
    cone_fit_s: f64,
    cone_residual_m: ConeResidual,
    cone_vs_ray_ray_m: Option<MethodComparison>,
    scan_s: f64,
    ms_per_frame: f64,
    frame_rate_model: Option<ScanTiming>,
}

impl Report for ScanReport {
    fn json_layout(&self) -> JsonLayout {
        JsonLayout::Pretty
    }

    fn write_text(&self, out: &mut String) -> std::fmt::Result {
        writeln!(
            out,
            "{} points from {} frames ({} detections not triangulated) → {}",
            self.points, self.frames, self.untriangulated, self.out
        )?;
        writeln!(
            out,
            "simulated scan {:.2} s ({:.1} ms/frame, rendering + extraction + triangulation); cone fits {:.2} s",
            self.scan_s, self.ms_per_frame, self.cone_fit_s
        )?;
        let r = &self.cone_residual_m;
        writeln!(
            out,
            "cone fit residual: worst RMS {:.1} µm, worst max {:.1} µm",
            r.worst_rms * 1e6,
            r.worst_max * 1e6
        )?;
        if let Some(c) = &self.cone_vs_ray_ray_m {
            writeln!(
                out,
                "cone vs ray-ray triangulation of {} detections: mean {:.1} µm, max {:.1} µm apart",
                c.points,
                c.mean * 1e6,
                c.max * 1e6
            )?;
        }
        if let Some(t) = self.frame_rate_model {
            writeln!(
                out,
                "frame-rate model at {:.3}° steps: {} lines, {:.2} scans/s",
                t.step_rad.to_degrees(),
                t.lines,
                t.scan_rate_hz
            )?;
        }
        Ok(())
    }
}

/// Runs `seagrasp scan`.
pub fn run(args: ScanArgs) -> Result<()> {
    emit(&scan(&args)?, args.json)
}

fn scan(args: &ScanArgs) -> Result<ScanReport> {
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
    let (scene, world_from_camera) = if args.scene == PRISM_SCENE {
        scan_view(PRISM_SCENE, None, None, args.seed)?
    } else {
        let eye = point3(&args.eye, "eye")?;
        let target = point3(&args.target, "target")?;
        let (scene, pose) =
            scan_view(&args.scene, eye, target, args.seed).map_err(|e| match e {
                seagrasp_experiments::ExperimentError::InvalidArgument { field: "eye", .. } => {
                    anyhow::anyhow!("--eye and --target coincide")
                }
                e => e.into(),
            })?;
        (scene, pose)
    };
    if let Some(dir) = &args.frames {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    let job = ScanJob {
        scene,
        world_from_camera,
        scanner: scanner.clone(),
        lines: args.steps,
        method: triangulation_kind(args.method),
        extract: ExtractConfig {
            estimator: args.estimator.peak(),
            ..ExtractConfig::default()
        },
        stripe: if args.noiseless {
            StripeConfig::noiseless()
        } else {
            StripeConfig::default()
        },
        seed: args.seed,
    };
    let pb = bar(u64::from(args.steps), args.json, "frames");
    let frame_errors = std::sync::Mutex::new(Vec::<String>::new());
    let run = run_scan(&job, &|step, frame| {
        if let Some(dir) = &args.frames {
            let path = dir.join(format!("frame_{:+05}.png", step));
            if let Err(e) = frame.save(&path) {
                if let Ok(mut v) = frame_errors.lock() {
                    v.push(format!("{}: {e}", path.display()));
                }
            }
        }
        pb.inc(1);
    })?;
    pb.finish_and_clear();
    if let Some(e) = frame_errors.lock().ok().and_then(|v| v.first().cloned()) {
        bail!("writing frames: {e}");
    }
    let encoding = if args.ascii {
        Encoding::Ascii
    } else {
        Encoding::Binary
    };
    let scan = &run.scan;
    scan.cloud.save(&args.out, encoding)?;
    if let Some(p) = &args.png {
        cloud_png(
            &scan.cloud,
            &scanner,
            p,
            &format!("{} — distance to background", args.scene),
        )?;
    }
    let (worst_rms, worst_max) = run.cones.worst_residual();
    Ok(ScanReport {
        scene: args.scene.clone(),
        out: args.out.display().to_string(),
        points: scan.cloud.len(),
        frames: scan.frames,
        untriangulated: scan.failed,
        method: format!("{:?}", args.method),
        estimator: args.estimator.peak().name(),
        cone_fit_s: run.cone_fit_s,
        cone_residual_m: ConeResidual {
            worst_rms,
            worst_max,
        },
        cone_vs_ray_ray_m: run.comparison,
        scan_s: run.scan_s,
        ms_per_frame: 1e3 * run.scan_s / scan.frames.max(1) as f64,
        frame_rate_model: run.timing,
    })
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
