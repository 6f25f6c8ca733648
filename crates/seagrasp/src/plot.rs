//! PNG plots with plotters (bitmap backend, DejaVu Sans embedded through ab_glyph).

use anyhow::{anyhow, Result};
use plotters::prelude::*;
use seagrasp_mission::{MissionLog, Mode};
use std::path::Path;
use std::sync::Once;

fn register_font() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        // Registering an embedded, valid TTF cannot fail in practice; if it did, plots would
        // lack text but still be written.
        let _ = plotters::style::register_font(
            "sans-serif",
            FontStyle::Normal,
            dejavu::sans::regular(),
        );
    });
}

fn mode_colour(m: Mode) -> RGBColor {
    match m {
        Mode::Base => RGBColor(230, 230, 250),
        Mode::Search => RGBColor(220, 245, 220),
        Mode::Distance => RGBColor(250, 240, 210),
        Mode::Grasp => RGBColor(250, 220, 220),
        Mode::Retrieve => RGBColor(225, 240, 250),
    }
}

/// Desired (red) vs measured (blue) joint velocities, one panel per joint, modes shaded — like
/// paper 1, Fig. 9.
pub fn joint_velocities(path: &Path, log: &MissionLog, joint_names: &[String]) -> Result<()> {
    register_font();
    let n = joint_names.len().max(1);
    let root = BitMapBackend::new(path, (1200, 220 * n as u32 + 60)).into_drawing_area();
    root.fill(&WHITE)
        .map_err(|e| anyhow!("plot {}: {e}", path.display()))?;
    let (title, body) = root.split_vertically(50);
    title
        .titled(
            "Joint velocities — red: desired, blue: measured (modes shaded)",
            ("sans-serif", 24),
        )
        .map_err(|e| anyhow!("plot {}: {e}", path.display()))?;
    let panels = body.split_evenly((n, 1));
    let t_end = log.telemetry.last().map_or(1.0, |t| t.t_s).max(1e-3);
    for (i, panel) in panels.iter().enumerate() {
        let des: Vec<(f64, f64)> = log
            .telemetry
            .iter()
            .map(|t| (t.t_s, t.qdot_desired_rad_s.get(i).copied().unwrap_or(0.0)))
            .collect();
        let act: Vec<(f64, f64)> = log
            .telemetry
            .iter()
            .map(|t| (t.t_s, t.qdot_measured_rad_s.get(i).copied().unwrap_or(0.0)))
            .collect();
        let vmax = des
            .iter()
            .chain(&act)
            .map(|p| p.1.abs())
            .fold(0.05, f64::max)
            * 1.15;
        let mut chart = ChartBuilder::on(panel)
            .margin(8)
            .x_label_area_size(30)
            .y_label_area_size(70)
            .build_cartesian_2d(0.0..t_end, -vmax..vmax)
            .map_err(|e| anyhow!("plot {}: {e}", path.display()))?;
        chart
            .configure_mesh()
            .x_desc("time [s]")
            .y_desc(format!(
                "{} [rad/s]",
                joint_names.get(i).map_or("q", |s| s.as_str())
            ))
            .label_style(("sans-serif", 14))
            .draw()
            .map_err(|e| anyhow!("plot {}: {e}", path.display()))?;
        for span in &log.modes {
            let colour = mode_colour(span.mode);
            chart
                .draw_series(std::iter::once(Rectangle::new(
                    [(span.start_s, -vmax), (span.end_s, vmax)],
                    colour.filled(),
                )))
                .map_err(|e| anyhow!("plot {}: {e}", path.display()))?;
            if i == 0 {
                chart
                    .draw_series(std::iter::once(Text::new(
                        span.mode.label(),
                        (span.start_s + 0.2, vmax * 0.8),
                        ("sans-serif", 14),
                    )))
                    .map_err(|e| anyhow!("plot {}: {e}", path.display()))?;
            }
        }
        chart
            .draw_series(LineSeries::new(des, RED.stroke_width(2)))
            .map_err(|e| anyhow!("plot {}: {e}", path.display()))?;
        chart
            .draw_series(LineSeries::new(act, BLUE.stroke_width(1)))
            .map_err(|e| anyhow!("plot {}: {e}", path.display()))?;
    }
    root.present()
        .map_err(|e| anyhow!("plot {}: {e}", path.display()))?;
    Ok(())
}
