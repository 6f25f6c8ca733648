//! `seagrasp detect`: a detector over image files, with its per-frame cost, writing COCO-style
//! results for an independent evaluator (`models/evaluate.py` runs pycocotools on them).

use crate::args::detect::DetectArgs;
use crate::output::{emit, Report};
use anyhow::{bail, Context, Result};
use seagrasp_vision::Detector;
use serde::Serialize;
use std::fmt::Write;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// One image of the results file.
#[derive(Debug, Serialize)]
struct ImageEntry {
    id: usize,
    file_name: String,
    width: u32,
    height: u32,
}

/// One detection, COCO results format.
#[derive(Debug, Serialize)]
struct CocoResult {
    image_id: usize,
    category_id: u32,
    bbox: [f64; 4],
    score: f64,
}

/// The file `--out` writes.
#[derive(Debug, Serialize)]
struct ResultsFile<'a> {
    detector: String,
    images: &'a [ImageEntry],
    results: &'a [CocoResult],
}

/// `detect`'s summary.
#[derive(Debug, Serialize)]
pub struct DetectReport {
    detector: String,
    images: usize,
    detections: usize,
    per_class: [usize; 2],
    /// Detector time per frame (decoding the file excluded), median and mean, milliseconds.
    ms_per_frame_median: f64,
    ms_per_frame_mean: f64,
    out: Option<String>,
}

impl Report for DetectReport {
    fn write_text(&self, out: &mut String) -> std::fmt::Result {
        writeln!(out, "detector            {}", self.detector)?;
        writeln!(out, "images              {}", self.images)?;
        writeln!(
            out,
            "detections          {} ({} fish, {} fish skeletons)",
            self.detections, self.per_class[0], self.per_class[1]
        )?;
        writeln!(
            out,
            "time per frame      {:.2} ms median, {:.2} ms mean (one core)",
            self.ms_per_frame_median, self.ms_per_frame_mean
        )?;
        if let Some(p) = &self.out {
            writeln!(out, "results             {p}")?;
        }
        Ok(())
    }
}

fn is_image(p: &Path) -> bool {
    p.extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| matches!(e.to_ascii_lowercase().as_str(), "png" | "jpg" | "jpeg"))
}

/// The image files named by `inputs` (files as given, folders' images sorted).
fn image_files(inputs: &[PathBuf]) -> Result<Vec<PathBuf>> {
    let mut files = Vec::new();
    for p in inputs {
        if p.is_dir() {
            let mut in_dir: Vec<PathBuf> = std::fs::read_dir(p)
                .with_context(|| format!("reading folder {}", p.display()))?
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|f| f.is_file() && is_image(f))
                .collect();
            in_dir.sort();
            if in_dir.is_empty() {
                bail!("folder {} holds no .png, .jpg or .jpeg image", p.display());
            }
            files.extend(in_dir);
        } else if p.is_file() {
            files.push(p.clone());
        } else {
            bail!("{}: no such file or folder", p.display());
        }
    }
    Ok(files)
}

/// Runs `seagrasp detect`.
pub fn run(a: DetectArgs) -> Result<()> {
    let files = image_files(&a.images)?;
    let mut det = a
        .detector
        .build(a.min_score)
        .with_context(|| format!("detector {}", a.detector))?;
    let mut images = Vec::with_capacity(files.len());
    let mut results = Vec::new();
    let mut times = Vec::with_capacity(files.len());
    let mut per_class = [0usize; 2];
    for (id, f) in files.iter().enumerate() {
        let img = image::open(f)
            .with_context(|| format!("image {}", f.display()))?
            .to_rgb8();
        let t = Instant::now();
        let found = det
            .detect(&img)
            .with_context(|| format!("detecting in {}", f.display()))?;
        times.push(t.elapsed().as_secs_f64() * 1e3);
        for d in &found {
            let [l, t, r, b] = d.bbox.corners();
            per_class[d.class.id() as usize] += 1;
            results.push(CocoResult {
                image_id: id,
                category_id: d.class.id(),
                bbox: [l, t, r - l, b - t],
                score: d.confidence,
            });
        }
        images.push(ImageEntry {
            id,
            file_name: f.display().to_string(),
            width: img.width(),
            height: img.height(),
        });
    }
    if let Some(out) = &a.out {
        let file = ResultsFile {
            detector: a.detector.to_string(),
            images: &images,
            results: &results,
        };
        let text = serde_json::to_string(&file)?;
        // Written beside and renamed over: an interrupted run leaves no half-written file.
        let tmp = out.with_extension("json.partial");
        std::fs::write(&tmp, text).with_context(|| format!("writing {}", tmp.display()))?;
        std::fs::rename(&tmp, out).with_context(|| format!("writing {}", out.display()))?;
    }
    let mut sorted = times.clone();
    sorted.sort_by(f64::total_cmp);
    let median = sorted.get(sorted.len() / 2).copied().unwrap_or(0.0);
    let mean = times.iter().sum::<f64>() / times.len().max(1) as f64;
    emit(
        &DetectReport {
            detector: a.detector.to_string(),
            images: images.len(),
            detections: results.len(),
            per_class,
            ms_per_frame_median: median,
            ms_per_frame_mean: mean,
            out: a.out.as_ref().map(|p| p.display().to_string()),
        },
        a.json,
    )
}
