//! PNG plots of a camera calibration: the residual scatter and the corner coverage of the image.

use crate::plot::{e, register_font};
use anyhow::Result;
use plotters::prelude::*;
use seagrasp_calib::CameraCalibration;
use std::path::Path;

fn view_colour(i: usize) -> RGBColor {
    let palette = [
        RGBColor(31, 119, 180),
        RGBColor(255, 127, 14),
        RGBColor(44, 160, 44),
        RGBColor(214, 39, 40),
        RGBColor(148, 103, 189),
        RGBColor(140, 86, 75),
        RGBColor(227, 119, 194),
        RGBColor(127, 127, 127),
        RGBColor(188, 189, 34),
        RGBColor(23, 190, 207),
    ];
    palette[i % palette.len()]
}

/// Scatter of every corner's reprojection residual `(du, dv)`, pixels, coloured by view, with
/// the RMS circle.
pub fn residuals(path: &Path, cal: &CameraCalibration) -> Result<()> {
    register_font();
    let lim = cal
        .views
        .iter()
        .flat_map(|v| v.residuals.iter().map(|(_, r)| r[0].abs().max(r[1].abs())))
        .fold(1e-3, f64::max)
        * 1.1;
    let root = BitMapBackend::new(path, (800, 800)).into_drawing_area();
    root.fill(&WHITE).map_err(e(path))?;
    let title = format!(
        "Reprojection residuals: RMS {:.4} px, {} corners in {} views",
        cal.rms_px,
        cal.n_points,
        cal.views.len()
    );
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 20))
        .margin(15)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(-lim..lim, lim..-lim)
        .map_err(e(path))?;
    chart
        .configure_mesh()
        .x_desc("du [px]")
        .y_desc("dv [px]")
        .label_style(("sans-serif", 14))
        .draw()
        .map_err(e(path))?;
    for (i, v) in cal.views.iter().enumerate() {
        let c = view_colour(i);
        chart
            .draw_series(
                v.residuals
                    .iter()
                    .map(|(_, r)| Circle::new((r[0], r[1]), 2, c.filled())),
            )
            .map_err(e(path))?;
    }
    let circle: Vec<(f64, f64)> = (0..=100)
        .map(|k| {
            let a = std::f64::consts::TAU * f64::from(k) / 100.0;
            (cal.rms_px * a.cos(), cal.rms_px * a.sin())
        })
        .collect();
    chart
        .draw_series(LineSeries::new(circle, BLACK.stroke_width(2)))
        .map_err(e(path))?;
    root.present().map_err(e(path))?;
    Ok(())
}

/// Every detected corner on the image frame, coloured by view, with its residual drawn 50×
/// enlarged: shows which parts of the image (the corners matter most for distortion) the views
/// cover.
pub fn coverage(path: &Path, cal: &CameraCalibration) -> Result<()> {
    register_font();
    let (w, h) = (
        f64::from(cal.camera.intrinsics.width_px),
        f64::from(cal.camera.intrinsics.height_px),
    );
    let px = 900u32;
    let py = (f64::from(px) * h / w).round() as u32 + 60;
    let root = BitMapBackend::new(path, (px, py)).into_drawing_area();
    root.fill(&WHITE).map_err(e(path))?;
    let mut chart = ChartBuilder::on(&root)
        .caption("Corner coverage (residuals ×50)", ("sans-serif", 20))
        .margin(15)
        .x_label_area_size(30)
        .y_label_area_size(50)
        .build_cartesian_2d(-0.5..w - 0.5, h - 0.5..-0.5)
        .map_err(e(path))?;
    chart
        .configure_mesh()
        .x_desc("u [px]")
        .y_desc("v [px]")
        .label_style(("sans-serif", 13))
        .draw()
        .map_err(e(path))?;
    for (i, v) in cal.views.iter().enumerate() {
        let c = view_colour(i);
        chart
            .draw_series(
                v.residuals
                    .iter()
                    .map(|(p, _)| Circle::new((p[0], p[1]), 2, c.filled())),
            )
            .map_err(e(path))?;
        for (p, r) in &v.residuals {
            chart
                .draw_series(std::iter::once(PathElement::new(
                    vec![(p[0], p[1]), (p[0] + 50.0 * r[0], p[1] + 50.0 * r[1])],
                    c.stroke_width(1),
                )))
                .map_err(e(path))?;
        }
    }
    root.present().map_err(e(path))?;
    Ok(())
}
