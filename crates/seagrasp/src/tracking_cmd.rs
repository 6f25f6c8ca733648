//! `seagrasp experiment tracking`: Search and Distance over scenes of several objects, the MOT
//! files, and HOTA, IDF1, MOTA and ID switches per sequence and combined.

use crate::args::experiment::TrackingArgs;
use crate::output::{emit, Report};
use anyhow::Result;
use indicatif::{ProgressBar, ProgressStyle};
use seagrasp_experiments::tracking::{run_tracking, TrackingConfig, TrackingReport};
use seagrasp_vision::mot_metrics::MotMetrics;
use serde::Serialize;
use std::fmt::Write;

/// Runs `seagrasp experiment tracking`.
pub fn run(args: TrackingArgs) -> Result<()> {
    let cfg = TrackingConfig {
        seed: args.seed,
        scenes: args.scenes,
        detector: args.detector.clone(),
        turbidity_max: args.turbidity_max,
        ..TrackingConfig::default()
    };
    cfg.validate()?;
    let bar = if args.json {
        ProgressBar::hidden()
    } else {
        ProgressBar::new(cfg.scenes as u64)
    };
    bar.set_style(
        ProgressStyle::with_template("{spinner} sequences [{bar:40}] {pos}/{len} {elapsed}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let report = run_tracking(&cfg, &args.out, &|| bar.inc(1))?;
    bar.finish_and_clear();
    emit(&TrackingText(report), args.json)
}

/// The tracking report, with its text form.
#[derive(Debug, Serialize)]
#[serde(transparent)]
struct TrackingText(TrackingReport);

fn row(out: &mut String, label: &str, tracker: &str, m: &MotMetrics) -> std::fmt::Result {
    writeln!(
        out,
        "  {label:<18} {tracker:<26} {:>5.1} {:>5.1} {:>5.1} {:>5.1} {:>6.1} {:>5}",
        100.0 * m.hota.hota,
        100.0 * m.hota.det_a,
        100.0 * m.hota.ass_a,
        100.0 * m.identity.idf1,
        100.0 * m.clear.mota,
        m.clear.id_switches
    )
}

impl Report for TrackingText {
    fn write_text(&self, out: &mut String) -> std::fmt::Result {
        let r = &self.0;
        writeln!(
            out,
            "{} sequences (seed {}, detector {}) in {:.1} s",
            r.sequences.len(),
            r.seed,
            r.detector,
            r.wall_time_s
        )?;
        writeln!(
            out,
            "  {:<18} {:<26} {:>5} {:>5} {:>5} {:>5} {:>6} {:>5}",
            "sequence", "tracker", "HOTA", "DetA", "AssA", "IDF1", "MOTA", "IDsw"
        )?;
        for s in &r.sequences {
            for (name, m) in &s.metrics {
                row(out, &s.name, name, m)?;
            }
            writeln!(
                out,
                "  {:<18} {} frames, {} objects ({} across another), {} distractors, {} gt boxes, {} detections{}",
                "",
                s.frames,
                s.objects,
                s.stacked,
                s.distractors,
                s.gt_boxes,
                s.detections,
                s.mission_error
                    .as_ref()
                    .map_or(String::new(), |e| format!("; mission stopped: {e}"))
            )?;
        }
        for (name, m) in &r.combined {
            row(out, "COMBINED", name, m)?;
        }
        Ok(())
    }
}
