//! `seagrasp map …`: look at occupancy maps in OctoMap's `.bt` / `.ot` files.

use crate::args::map::{InfoArgs, MapCommand, RenderArgs};
use crate::output::{emit, Report};
use anyhow::{bail, Result};
use seagrasp_map::render::render_top_view;
use seagrasp_map::{OccupancyOcTree, OccupancyParams};
use serde::Serialize;
use std::fmt::Write;
use std::path::Path;

fn read_map(path: &Path) -> Result<OccupancyOcTree> {
    let p = OccupancyParams::default();
    Ok(match path.extension().and_then(|e| e.to_str()) {
        Some("bt") => OccupancyOcTree::read_bt_file(path, p)?,
        Some("ot") => OccupancyOcTree::read_ot_file(path, p)?,
        _ => bail!("{}: expected a .bt or .ot file", path.display()),
    })
}

/// Runs `seagrasp map …`.
pub fn run(c: MapCommand) -> Result<()> {
    match c {
        MapCommand::Info(a) => emit(&info(&a)?, a.json),
        MapCommand::Render(a) => emit(&render(&a)?, a.json),
    }
}

/// `map info`: size, resolution and voxel counts of a map.
#[derive(Debug, Serialize)]
pub struct InfoReport {
    file: String,
    resolution_m: f64,
    nodes: usize,
    leaves: usize,
    occupied_voxels: u64,
    free_voxels: u64,
}

impl Report for InfoReport {
    fn write_text(&self, out: &mut String) -> std::fmt::Result {
        writeln!(
            out,
            "{}: resolution {} m, {} nodes ({} leaves), {} occupied and {} free voxels",
            self.file,
            self.resolution_m,
            self.nodes,
            self.leaves,
            self.occupied_voxels,
            self.free_voxels
        )
    }
}

fn info(a: &InfoArgs) -> Result<InfoReport> {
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
    Ok(InfoReport {
        file: a.map.display().to_string(),
        resolution_m: t.resolution(),
        nodes: t.num_nodes(),
        leaves: t.num_leaf_nodes(),
        occupied_voxels: occ,
        free_voxels: free,
    })
}

/// `map render`: the top view written.
#[derive(Debug, Serialize)]
pub struct RenderReport {
    png: String,
    width: u32,
    height: u32,
    min_x_m: f64,
    min_y_m: f64,
    pixel_m: f64,
    z_range_m: Option<(f64, f64)>,
}

impl Report for RenderReport {
    fn write_text(&self, out: &mut String) -> std::fmt::Result {
        writeln!(
            out,
            "{}: {} × {} pixels of {} m from ({:.3}, {:.3}) m; height colours {}",
            self.png,
            self.width,
            self.height,
            self.pixel_m,
            self.min_x_m,
            self.min_y_m,
            match self.z_range_m {
                Some((lo, hi)) => format!("{lo:.3} m (blue) to {hi:.3} m (red)"),
                None => "unused (nothing occupied)".into(),
            }
        )
    }
}

fn render(a: &RenderArgs) -> Result<RenderReport> {
    let t = read_map(&a.map)?;
    let v = render_top_view(&t, a.pixel_m.unwrap_or(t.resolution()))?;
    v.image
        .save(&a.png)
        .map_err(|e| anyhow::anyhow!("writing {}: {e}", a.png.display()))?;
    let (width, height) = v.image.dimensions();
    Ok(RenderReport {
        png: a.png.display().to_string(),
        width,
        height,
        min_x_m: v.min_x_m,
        min_y_m: v.min_y_m,
        pixel_m: v.pixel_m,
        z_range_m: v.z_range_m,
    })
}
