//! `seagrasp estimate`: both size/distance estimators on a user's logged samples.

use anyhow::{bail, Context, Result};
use clap::Args;
use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion};
use seagrasp_calib::camera_file;
use seagrasp_ranging::{
    paper_estimate, seagrasp_estimate, BoxPx, NoiseModel, ObjectModel, PaperConfig, Sample,
    SeagraspConfig,
};
use serde_json::json;
use std::path::PathBuf;

#[derive(Debug, Args)]
pub struct EstimateArgs {
    /// CSV of samples, one row each, with a header naming the columns: the camera's pose in the
    /// arm's base frame `x,y,z,qw,qx,qy,qz` (metres; axes of Table II's frame 8: x along the
    /// optical axis, y along u, z along v), the box `u,v,w,h` (pixels, centre and size), and
    /// optionally the time `t_s`.
    #[arg(long)]
    samples: PathBuf,
    /// The camera calibration: seagrasp TOML (`[intrinsics]`, `[distortion]`) or ROS
    /// `camera_info` YAML.
    #[arg(long)]
    camera: PathBuf,
    /// The boxes were measured in the distorted image: undistort them first.
    #[arg(long)]
    distorted: bool,
    /// Box noise standard deviation for seagrasp's estimator, pixels.
    #[arg(long, default_value_t = 1.0)]
    sigma_px: f64,
    /// The object lies flat on a plane with this normal (base frame, e.g. `0,0,1` for a floor
    /// perpendicular to the base's z axis): seagrasp's estimator fits a flat elliptical
    /// footprint on it instead of a rectangle facing the camera (the right model for objects on
    /// the seabed seen obliquely; it also reports the footprint's length, width and heading).
    #[arg(
        long,
        value_delimiter = ',',
        value_name = "NX,NY,NZ",
        allow_hyphen_values = true
    )]
    on_plane: Option<Vec<f64>>,
    /// Machine-readable output.
    #[arg(long)]
    json: bool,
}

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

pub fn run(a: EstimateArgs) -> Result<()> {
    let camera = camera_file::load(&a.camera)?;
    let samples = read_samples(&a, &camera)?;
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
    let paper_json = match &paper {
        Ok(e) => json!({
            "width_m": e.width_m, "height_m": e.height_m, "distance_m": e.distance_m,
            "position_m": [e.position_base_m.x, e.position_base_m.y, e.position_base_m.z],
            "pairs_used": e.pairs_used,
        }),
        Err(e) => json!({ "error": e.to_string() }),
    };
    let ours_json = match &ours {
        Ok(e) => json!({
            "width_m": e.width_m.value, "width_sd_m": e.width_m.std,
            "height_m": e.height_m.value, "height_sd_m": e.height_m.std,
            "distance_m": e.distance_m.value, "distance_sd_m": e.distance_m.std,
            "position_m": [e.position_base_m.x, e.position_base_m.y, e.position_base_m.z],
            "position_sd_m": [e.position_base_std_m.x, e.position_base_std_m.y, e.position_base_std_m.z],
            "inliers": e.n_inliers,
            "rms_residual_px": e.rms_residual_px,
            "model": match e.object_model {
                ObjectModel::FacingCamera => "facing_camera",
                ObjectModel::OnPlane { .. } => "on_plane",
            },
            "footprint": e.footprint.map(|f| json!({
                "length_m": f.length_m.value, "length_sd_m": f.length_m.std,
                "width_m": f.width_m.value, "width_sd_m": f.width_m.std,
                "long_axis": [f.long_axis_base.x, f.long_axis_base.y, f.long_axis_base.z],
                "heading_sd_rad": f.heading_std_rad,
            })),
        }),
        Err(e) => json!({ "error": e.to_string() }),
    };
    if a.json {
        println!(
            "{}",
            json!({ "samples": samples.len(), "paper": paper_json, "seagrasp": ours_json })
        );
    } else {
        println!("{} samples from {}", samples.len(), a.samples.display());
        match &paper {
            Ok(e) => println!(
                "  paper (Eqs. 1–9):  W {:.4} m  H {:.4} m  distance {:.4} m  position [{:.4}, {:.4}, {:.4}] m",
                e.width_m, e.height_m, e.distance_m, e.position_base_m.x, e.position_base_m.y, e.position_base_m.z
            ),
            Err(e) => println!("  paper (Eqs. 1–9):  no estimate: {e}"),
        }
        match &ours {
            Ok(e) => println!(
                "  seagrasp (robust LM): W {:.4} ± {:.4} m  H {:.4} ± {:.4} m  distance {:.4} ± {:.4} m  position [{:.4}, {:.4}, {:.4}] m  ({} of {} samples inliers, rms {:.2} px)",
                e.width_m.value, e.width_m.std, e.height_m.value, e.height_m.std, e.distance_m.value, e.distance_m.std,
                e.position_base_m.x, e.position_base_m.y, e.position_base_m.z, e.n_inliers, samples.len(), e.rms_residual_px
            ),
            Err(e) => println!("  seagrasp: no estimate: {e}"),
        }
        if let Ok(e) = &ours {
            if let Some(f) = e.footprint {
                println!(
                    "    footprint on the plane: {:.4} ± {:.4} m long, {:.4} ± {:.4} m wide, long axis [{:.3}, {:.3}, {:.3}] ± {:.2}°",
                    f.length_m.value, f.length_m.std, f.width_m.value, f.width_m.std,
                    f.long_axis_base.x, f.long_axis_base.y, f.long_axis_base.z, f.heading_std_rad.to_degrees()
                );
            } else if a.on_plane.is_some() {
                println!("    (the plane fit could not be made; this is the facing-camera fit)");
            }
        }
    }
    Ok(())
}
