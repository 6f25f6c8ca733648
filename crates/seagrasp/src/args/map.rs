//! `seagrasp map …`: the command line.

use clap::{Args, Subcommand};
use std::path::PathBuf;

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
    pub map: PathBuf,
    /// Machine-readable output.
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, Args)]
pub struct RenderArgs {
    /// The map: OctoMap `.bt` or `.ot`.
    pub map: PathBuf,
    /// Output PNG.
    #[arg(long)]
    pub png: PathBuf,
    /// Metres per pixel (default: the map's resolution).
    #[arg(long)]
    pub pixel_m: Option<f64>,
    /// Machine-readable output.
    #[arg(long)]
    pub json: bool,
}
