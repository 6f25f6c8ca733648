//! PNG plots with plotters (bitmap backend, DejaVu Sans embedded through ab_glyph), in the
//! style of paper 1's figures.

use anyhow::{anyhow, Result};
use plotters::prelude::*;
use seagrasp_mission::{Mode, ModeSpan, Telemetry};
use std::path::Path;
use std::sync::Once;

pub(crate) fn register_font() {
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

/// A named line: label, colour, stroke width, (t, value) points.
type Series<'a> = (&'a str, RGBColor, u32, Vec<(f64, f64)>);

/// One panel: named series of (t, value) with colours, modes shaded.
struct Panel<'a> {
    y_label: String,
    series: Vec<Series<'a>>,
}

fn e<E: std::fmt::Display>(path: &Path) -> impl Fn(E) -> anyhow::Error + '_ {
    move |err| anyhow!("plot {}: {err}", path.display())
}

fn panels(path: &Path, title: &str, modes: &[ModeSpan], panels: &[Panel<'_>]) -> Result<()> {
    register_font();
    let n = panels.len().max(1);
    let root = BitMapBackend::new(path, (1200, 220 * n as u32 + 60)).into_drawing_area();
    root.fill(&WHITE).map_err(e(path))?;
    let (head, body) = root.split_vertically(50);
    head.titled(title, ("sans-serif", 24)).map_err(e(path))?;
    let areas = body.split_evenly((n, 1));
    let t_end = panels
        .iter()
        .flat_map(|p| p.series.iter().flat_map(|s| s.3.last().map(|x| x.0)))
        .fold(1e-3, f64::max);
    for (i, (area, panel)) in areas.iter().zip(panels).enumerate() {
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for s in &panel.series {
            for &(_, v) in &s.3 {
                lo = lo.min(v);
                hi = hi.max(v);
            }
        }
        if !lo.is_finite() {
            (lo, hi) = (-1.0, 1.0);
        }
        let pad = ((hi - lo) * 0.1).max(0.02);
        let (lo, hi) = (lo - pad, hi + pad);
        let mut chart = ChartBuilder::on(area)
            .margin(8)
            .x_label_area_size(30)
            .y_label_area_size(80)
            .build_cartesian_2d(0.0..t_end, lo..hi)
            .map_err(e(path))?;
        chart
            .configure_mesh()
            .x_desc("time [s]")
            .y_desc(panel.y_label.as_str())
            .label_style(("sans-serif", 14))
            .draw()
            .map_err(e(path))?;
        for span in modes {
            chart
                .draw_series(std::iter::once(Rectangle::new(
                    [(span.start_s, lo), (span.end_s, hi)],
                    mode_colour(span.mode).filled(),
                )))
                .map_err(e(path))?;
            if i == 0 {
                chart
                    .draw_series(std::iter::once(Text::new(
                        span.mode.label(),
                        (span.start_s + 0.2, hi - 0.15 * (hi - lo)),
                        ("sans-serif", 14),
                    )))
                    .map_err(e(path))?;
            }
        }
        for (name, colour, width, pts) in &panel.series {
            let style = colour.stroke_width(*width);
            chart
                .draw_series(LineSeries::new(pts.iter().copied(), style))
                .map_err(e(path))?
                .label(*name)
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], style));
        }
        if panel.series.len() > 1 {
            chart
                .configure_series_labels()
                .border_style(BLACK)
                .background_style(WHITE.mix(0.8))
                .label_font(("sans-serif", 13))
                .draw()
                .map_err(e(path))?;
        }
    }
    root.present().map_err(e(path))?;
    Ok(())
}

/// Desired (red) vs measured (blue) joint velocities, one panel per joint, modes shaded — like
/// paper 1, Fig. 9.
pub fn joint_velocities(
    path: &Path,
    telemetry: &[Telemetry],
    modes: &[ModeSpan],
    joint_names: &[String],
) -> Result<()> {
    let ps: Vec<Panel<'_>> = joint_names
        .iter()
        .enumerate()
        .map(|(i, name)| Panel {
            y_label: format!("{name} [rad/s]"),
            series: vec![
                (
                    "desired",
                    RED,
                    2,
                    telemetry
                        .iter()
                        .map(|t| (t.t_s, t.qdot_desired_rad_s.get(i).copied().unwrap_or(0.0)))
                        .collect(),
                ),
                (
                    "measured",
                    BLUE,
                    1,
                    telemetry
                        .iter()
                        .map(|t| (t.t_s, t.qdot_measured_rad_s.get(i).copied().unwrap_or(0.0)))
                        .collect(),
                ),
            ],
        })
        .collect();
    panels(
        path,
        "Joint velocities — red: desired, blue: measured (modes shaded)",
        modes,
        &ps,
    )
}

/// End-effector Cartesian velocities (desired vs measured) and the gripper angle — like paper 1,
/// Fig. 10.
pub fn end_effector(
    path: &Path,
    ee: &[([f64; 3], [f64; 3])],
    telemetry: &[Telemetry],
    gripper_rad: &[f64],
    modes: &[ModeSpan],
) -> Result<()> {
    let mut ps: Vec<Panel<'_>> = ["x", "y", "z"]
        .iter()
        .enumerate()
        .map(|(i, axis)| Panel {
            y_label: format!("v_{axis} [m/s]"),
            series: vec![
                (
                    "desired",
                    RED,
                    2,
                    telemetry
                        .iter()
                        .zip(ee)
                        .map(|(t, v)| (t.t_s, v.0[i]))
                        .collect(),
                ),
                (
                    "measured",
                    BLUE,
                    1,
                    telemetry
                        .iter()
                        .zip(ee)
                        .map(|(t, v)| (t.t_s, v.1[i]))
                        .collect(),
                ),
            ],
        })
        .collect();
    ps.push(Panel {
        y_label: "gripper [rad]".into(),
        series: vec![(
            "gripper angle",
            RED,
            2,
            telemetry
                .iter()
                .zip(gripper_rad)
                .map(|(t, g)| (t.t_s, *g))
                .collect(),
        )],
    });
    panels(
        path,
        "End-effector (frame 10) velocities and gripper angle",
        modes,
        &ps,
    )
}

/// Estimated vs true distance after each sample — like paper 1, Figs. 6a and 11.
pub fn distances(path: &Path, rows: &[(f64, f64, Option<f64>, Option<f64>)]) -> Result<()> {
    let p = Panel {
        y_label: "distance [m]".into(),
        series: vec![
            (
                "true (motion capture)",
                BLUE,
                2,
                rows.iter().map(|r| (r.0, r.1)).collect(),
            ),
            (
                "paper estimator",
                RED,
                2,
                rows.iter().filter_map(|r| r.2.map(|d| (r.0, d))).collect(),
            ),
            (
                "seagrasp estimator",
                GREEN,
                2,
                rows.iter().filter_map(|r| r.3.map(|d| (r.0, d))).collect(),
            ),
        ],
    };
    panels(path, "Distance to the object after each sample", &[], &[p])
}
