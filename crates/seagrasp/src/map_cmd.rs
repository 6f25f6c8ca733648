//! `seagrasp map …`: look at occupancy maps in OctoMap's `.bt` / `.ot` files.

use anyhow::{bail, Result};
use clap::{Args, Subcommand};
use seagrasp_map::render::render_top_view;
use seagrasp_map::{OccupancyOcTree, OccupancyParams};
use serde_json::json;
use std::path::{Path, PathBuf};

#[derive(Debug, Subcommand)]
pub enum MapCommand {
    /// Size, resolution and counts of a map file.
    Info(InfoArgs),
    /// Top view of a map as a PNG: occupied columns coloured by height, free grey, unknown black.
    Render(RenderArgs),
}

#[derive(Debug, Args)]
pub struct InfoArgs {
    /// The map: OctoMap `.bt` (maximum likelihood) or `.ot` (full log-odds).
    map: PathBuf,
    /// Machine-readable output.
    #[arg(long)]
    json: bool,
}

#[derive(Debug, Args)]
pub struct RenderArgs {
    /// The map: OctoMap `.bt` or `.ot`.
    map: PathBuf,
    /// Output PNG.
    #[arg(long)]
    png: PathBuf,
    /// Metres per pixel (default: the map's resolution).
    #[arg(long)]
    pixel_m: Option<f64>,
    /// Machine-readable output.
    #[arg(long)]
    json: bool,
}

fn read_map(path: &Path) -> Result<OccupancyOcTree> {
    let p = OccupancyParams::default();
    Ok(match path.extension().and_then(|e| e.to_str()) {
        Some("bt") => OccupancyOcTree::read_bt_file(path, p)?,
        Some("ot") => OccupancyOcTree::read_ot_file(path, p)?,
        _ => bail!("{}: expected a .bt or .ot file", path.display()),
    })
}

pub fn run(c: MapCommand) -> Result<()> {
    match c {
        MapCommand::Info(a) => {
            let t = read_map(&a.map)?;
            let (mut occ, mut free) = (0u64, 0u64);
            t.for_each_leaf(|l| {
                let v = 1u64 << (3 * (16 - l.depth));
                if t.is_occupied_log_odds(l.log_odds) {
                    occ += v;
                } else {
                    free += v;
                }
            });
            if a.json {
                println!(
                    "{}",
                    json!({"file": a.map.display().to_string(), "resolution_m": t.resolution(),
                           "nodes": t.num_nodes(), "leaves": t.num_leaf_nodes(),
                           "occupied_voxels": occ, "free_voxels": free})
                );
            } else {
                println!(
                    "{}: resolution {} m, {} nodes ({} leaves), {} occupied and {} free voxels",
                    a.map.display(),
                    t.resolution(),
                    t.num_nodes(),
                    t.num_leaf_nodes(),
                    occ,
                    free
                );
            }
        }
        MapCommand::Render(a) => {
            let t = read_map(&a.map)?;
            let v = render_top_view(&t, a.pixel_m.unwrap_or(t.resolution()))?;
            v.image
                .save(&a.png)
                .map_err(|e| anyhow::anyhow!("writing {}: {e}", a.png.display()))?;
            let (w, h) = v.image.dimensions();
            if a.json {
                println!(
                    "{}",
                    json!({"png": a.png.display().to_string(), "width": w, "height": h,
                           "min_x_m": v.min_x_m, "min_y_m": v.min_y_m, "pixel_m": v.pixel_m,
                           "z_range_m": v.z_range_m})
                );
            } else {
                println!(
                    "{}: {w} × {h} pixels of {} m from ({:.3}, {:.3}) m; height colours {}",
                    a.png.display(),
                    v.pixel_m,
                    v.min_x_m,
                    v.min_y_m,
                    match v.z_range_m {
                        Some((lo, hi)) => format!("{lo:.3} m (blue) to {hi:.3} m (red)"),
                        None => "unused (nothing occupied)".into(),
                    }
                );
            }
        }
    }
    Ok(())
}
