//! `seagrasp estimate`: both size/distance estimators on a user's logged samples.

use crate::args::estimate::EstimateArgs;
use crate::output::{emit, Report};
use anyhow::{bail, Context, Result};
use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion};
use seagrasp_calib::camera_file;
use seagrasp_ranging::{
    paper_estimate, seagrasp_estimate, BoxPx, NoiseModel, ObjectModel, PaperConfig, Sample,
    SeagraspConfig,
};
use serde::Serialize;
use std::fmt::Write;

const REQUIRED: [&str; 11] = ["x", "y", "z", "qw", "qx", "qy", "qz", "u", "v", "w", "h"];

fn read_samples(a: &EstimateArgs, camera: &seagrasp_geometry::CameraModel) -> Result<Vec<Sample>> {
    let file = a.samples.display().to_string();
    let mut rd = csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .comment(Some(b'#'))
        .from_path(&a.samples)
        .with_context(|| format!("reading {file}"))?;
    let headers = rd
        .headers()
        .with_context(|| format!("{file}: reading the header row"))?
        .clone();
    let col = |name: &str| headers.iter().position(|h| h.eq_ignore_ascii_case(name));
    let mut idx = [0usize; 11];
    for (k, name) in REQUIRED.iter().enumerate() {
        idx[k] = col(name).ok_or_else(|| {
            anyhow::anyhow!(
                "{file}: header has no column '{name}' (needs {})",
                REQUIRED.join(",")
            )
        })?;
    }
    let t_col = col("t_s").or_else(|| col("t"));
    let mut samples = Vec::new();
    for (row, rec) in rd.records().enumerate() {
        let line = row + 2;
        let rec = rec.with_context(|| format!("{file}: line {line}"))?;
        let num = |c: usize, name: &str| -> Result<f64> {
            let s = rec.get(c).unwrap_or("");
            let v: f64 = s.parse().map_err(|_| {
                anyhow::anyhow!("{file}: line {line}, column '{name}': '{s}' is not a number")
            })?;
            if !v.is_finite() {
                bail!("{file}: line {line}, column '{name}': {s} is not finite");
            }
            Ok(v)
        };
        let mut v = [0.0; 11];
        for (k, name) in REQUIRED.iter().enumerate() {
            v[k] = num(idx[k], name)?;
        }
        let q = Quaternion::new(v[3], v[4], v[5], v[6]);
        if (q.norm() - 1.0).abs() > 1e-3 {
            bail!(
                "{file}: line {line}: quaternion (qw,qx,qy,qz) has norm {:.6}, expected 1",
                q.norm()
            );
        }
        let pose = Isometry3::from_parts(
            Translation3::new(v[0], v[1], v[2]),
            UnitQuaternion::from_quaternion(q),
        );
        let mut b = BoxPx {
            u_px: v[7],
            v_px: v[8],
            w_px: v[9],
            h_px: v[10],
        };
        if !(b.w_px > 0.0 && b.h_px > 0.0) {
            bail!(
                "{file}: line {line}: zero-size or negative box (w = {}, h = {})",
                b.w_px,
                b.h_px
            );
        }
        if a.distorted {
            b = seagrasp_ranging::undistort_box(camera, &b)
                .with_context(|| format!("{file}: line {line}"))?;
        }
        let t = match t_col {
            Some(c) => num(c, "t_s")?,
            None => row as f64,
        };
        samples.push(Sample::new(t, pose, b));
    }
    if samples.is_empty() {
        bail!("{file}: no samples (only a header?)");
    }
    Ok(samples)
}

/// The paper's estimate (Eqs. 1–13), or why there is none.
#[derive(Debug, Serialize)]
#[serde(untagged)]
enum PaperResult {
    Estimate {
        width_m: f64,
        height_m: f64,
        distance_m: f64,
        position_m: [f64; 3],
        pairs_used: usize,
    },
    Error {
        error: String,
    },
}

/// seagrasp's footprint of an object lying on the plane.
#[derive(Debug, Serialize)]
struct FootprintReport {
    length_m: f64,
    length_sd_m: f64,
    width_m: f64,
    width_sd_m: f64,
    long_axis: [f64; 3],
    heading_sd_rad: f64,
}

/// seagrasp's estimate with its standard deviations, or why there is none.
#[derive(Debug, Serialize)]
#[serde(untagged)]
enum SeagraspResult {
    Estimate {
        width_m: f64,
        width_sd_m: f64,
        height_m: f64,
        height_sd_m: f64,
        distance_m: f64,
        distance_sd_m: f64,
        position_m: [f64; 3],
        position_sd_m: [f64; 3],
        inliers: usize,
        rms_residual_px: f64,
        model: &'static str,
        footprint: Option<FootprintReport>,
    },
    Error {
        error: String,
    },
}

/// `estimate`: both estimators on the same samples.
#[derive(Debug, Serialize)]
pub struct EstimateReport {
    samples: usize,
    paper: PaperResult,
    seagrasp: SeagraspResult,
    /// The samples file, as given.
    #[serde(skip)]
    file: String,
    /// Whether a plane was given (`--on-plane`).
    #[serde(skip)]
    on_plane: bool,
}

impl Report for EstimateReport {
    fn write_text(&self, out: &mut String) -> std::fmt::Result {
        writeln!(out, "{} samples from {}", self.samples, self.file)?;
        match &self.paper {
            PaperResult::Estimate {
                width_m,
                height_m,
                distance_m,
                position_m: p,
                ..
            } => writeln!(
                out,
                "  paper (Eqs. 1–9):  W {width_m:.4} m  H {height_m:.4} m  distance {distance_m:.4} m  position [{:.4}, {:.4}, {:.4}] m",
                p[0], p[1], p[2]
            )?,
            PaperResult::Error { error } => writeln!(out, "  paper (Eqs. 1–9):  no estimate: {error}")?,
        }
        match &self.seagrasp {
            SeagraspResult::Estimate {
                width_m,
                width_sd_m,
                height_m,
                height_sd_m,
                distance_m,
                distance_sd_m,
                position_m: p,
                inliers,
                rms_residual_px,
                footprint,
                ..
            } => {
                writeln!(
                    out,
                    "  seagrasp (robust LM): W {width_m:.4} ± {width_sd_m:.4} m  H {height_m:.4} ± {height_sd_m:.4} m  distance {distance_m:.4} ± {distance_sd_m:.4} m  position [{:.4}, {:.4}, {:.4}] m  ({inliers} of {} samples inliers, rms {rms_residual_px:.2} px)",
                    p[0], p[1], p[2], self.samples
                )?;
                if let Some(f) = footprint {
                    writeln!(
                        out,
                        "    footprint on the plane: {:.4} ± {:.4} m long, {:.4} ± {:.4} m wide, long axis [{:.3}, {:.3}, {:.3}] ± {:.2}°",
                        f.length_m, f.length_sd_m, f.width_m, f.width_sd_m,
                        f.long_axis[0], f.long_axis[1], f.long_axis[2], f.heading_sd_rad.to_degrees()
                    )?;
                } else if self.on_plane {
                    writeln!(
                        out,
                        "    (the plane fit could not be made; this is the facing-camera fit)"
                    )?;
                }
            }
            SeagraspResult::Error { error } => writeln!(out, "  seagrasp: no estimate: {error}")?,
        }
        Ok(())
    }
}

/// Runs `seagrasp estimate`.
pub fn run(a: EstimateArgs) -> Result<()> {
    emit(&estimate(&a)?, a.json)
}

fn estimate(a: &EstimateArgs) -> Result<EstimateReport> {
    let camera = camera_file::load(&a.camera)?;
    let samples = read_samples(a, &camera)?;
    let paper = paper_estimate(&camera, &PaperConfig::default(), &samples);
    let object_model = match &a.on_plane {
        None => ObjectModel::FacingCamera,
        Some(n) => {
            let &[x, y, z] = n.as_slice() else {
                bail!(
                    "--on-plane: expected three numbers NX,NY,NZ, got {}",
                    n.len()
                );
            };
            if !(x.is_finite() && y.is_finite() && z.is_finite()) || x * x + y * y + z * z == 0.0 {
                bail!("--on-plane: the plane normal {x},{y},{z} must be finite and non-zero");
            }
            ObjectModel::OnPlane { up_base: [x, y, z] }
        }
    };
    let config = SeagraspConfig {
        noise: NoiseModel::isotropic(a.sigma_px),
        object_model,
        ..SeagraspConfig::default()
    };
    let ours = seagrasp_estimate(&camera, &config, &samples);
    if let (Err(p), Err(s)) = (&paper, &ours) {
        bail!(
            "no estimate from {} samples: paper estimator: {p}; seagrasp estimator: {s}",
            samples.len()
        );
    }
    let paper = match &paper {
        Ok(e) => PaperResult::Estimate {
            width_m: e.width_m,
            height_m: e.height_m,
            distance_m: e.distance_m,
            position_m: [
                e.position_base_m.x,
                e.position_base_m.y,
                e.position_base_m.z,
            ],
            pairs_used: e.pairs_used,
        },
        Err(e) => PaperResult::Error {
            error: e.to_string(),
        },
    };
    let seagrasp = match &ours {
        Ok(e) => SeagraspResult::Estimate {
            width_m: e.width_m.value,
            width_sd_m: e.width_m.std,
            height_m: e.height_m.value,
            height_sd_m: e.height_m.std,
            distance_m: e.distance_m.value,
            distance_sd_m: e.distance_m.std,
            position_m: [
                e.position_base_m.x,
                e.position_base_m.y,
                e.position_base_m.z,
            ],
            position_sd_m: [
                e.position_base_std_m.x,
                e.position_base_std_m.y,
                e.position_base_std_m.z,
            ],
            inliers: e.n_inliers,
            rms_residual_px: e.rms_residual_px,
            model: match e.object_model {
                ObjectModel::OnPlane { .. } => "on_plane",
                _ => "facing_camera",
            },
            footprint: e.footprint.map(|f| FootprintReport {
                length_m: f.length_m.value,
                length_sd_m: f.length_m.std,
                width_m: f.width_m.value,
                width_sd_m: f.width_m.std,
                long_axis: [f.long_axis_base.x, f.long_axis_base.y, f.long_axis_base.z],
                heading_sd_rad: f.heading_std_rad,
            }),
        },
        Err(e) => SeagraspResult::Error {
            error: e.to_string(),
        },
    };
    Ok(EstimateReport {
        samples: samples.len(),
        paper,
        seagrasp,
        file: a.samples.display().to_string(),
        on_plane: a.on_plane.is_some(),
    })
}
