//! PNG plots of a vehicle–manipulator (UVMS) run — paper 2 §5.3: the vehicle's pose (navigation
//! vs truth), the controller's task errors, the thrusts, and Fig. 15's six 3-D snapshots of the
//! scan, the amphora model at its estimate, the vehicle and the arm.
//!
//! Plain data in (no mission types): [`UvmsSeries`] for the time series, [`Fig15Snapshot`] for
//! the snapshots. The world is the tank's NED frame (x north, y east, z down).

use crate::plot::{e, register_font};
use anyhow::Result;
use nalgebra::{Isometry3, Point3};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;

/// The time series of one UVMS run, one entry per control tick (all vectors as long as `t_s`).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct UvmsSeries {
    /// Time, seconds.
    pub t_s: Vec<f64>,
    /// Navigated pose: north, east, down (m), roll, pitch, yaw (rad).
    pub nav_pose: Vec<[f64; 6]>,
    /// True pose (simulator), same layout; may be empty.
    pub true_pose: Vec<[f64; 6]>,
    /// Each thruster's force at each tick, newtons.
    pub thrust_n: Vec<Vec<f64>>,
    /// Claw position error, metres.
    pub claw_error_m: Vec<f64>,
    /// Claw orientation error, radians.
    pub claw_error_rad: Vec<f64>,
    /// Vehicle yaw error, radians.
    pub yaw_error_rad: Vec<f64>,
    /// Arm posture error (norm), radians.
    pub posture_error_rad: Vec<f64>,
    /// Mission phases: name and start time (s), in order; each lasts until the next one starts.
    pub phases: Vec<(String, f64)>,
}

/// One panel of paper 2's Fig. 15: what the vehicle sees and believes at one instant.
#[derive(Debug, Clone, PartialEq)]
pub struct Fig15Snapshot {
    /// Time, seconds.
    pub t_s: f64,
    /// Panel title (the phase, the event).
    pub label: String,
    /// The scanner's point cloud, tank NED, metres.
    pub cloud: Vec<[f64; 3]>,
    /// Model points placed at the estimated pose, tank NED.
    pub model_estimate: Vec<[f64; 3]>,
    /// Model points placed at the true pose, tank NED (drawn grey; may be empty).
    pub model_truth: Vec<[f64; 3]>,
    /// `tank_from_vehicle`.
    pub vehicle: Isometry3<f64>,
    /// Half the hull's size along the vehicle's x, y, z, metres (a box centred on the vehicle
    /// frame's origin).
    pub hull_half_extents_m: [f64; 3],
    /// The arm's frame origins in tank NED, base to claw (a polyline).
    pub arm_points: Vec<[f64; 3]>,
}

/// Pastel band colours for the phases, cycled.
fn phase_colour(i: usize) -> RGBColor {
    const P: [RGBColor; 6] = [
        RGBColor(230, 230, 250),
        RGBColor(220, 245, 220),
        RGBColor(250, 240, 210),
        RGBColor(250, 220, 220),
        RGBColor(225, 240, 250),
        RGBColor(240, 225, 245),
    ];
    P[i % P.len()]
}

/// Line colours for several series (thrusters).
fn line_colour(i: usize) -> RGBColor {
    const P: [RGBColor; 8] = [
        RGBColor(31, 119, 180),
        RGBColor(255, 127, 14),
        RGBColor(44, 160, 44),
        RGBColor(214, 39, 40),
        RGBColor(148, 103, 189),
        RGBColor(140, 86, 75),
        RGBColor(227, 119, 194),
        RGBColor(23, 190, 207),
    ];
    P[i % P.len()]
}

/// A named line: label, colour, stroke width, (t, value) points.
type Line = (String, RGBColor, u32, Vec<(f64, f64)>);

/// One time panel.
struct Panel {
    y_label: String,
    lines: Vec<Line>,
    /// Logarithmic y axis (only positive values are drawn).
    log_y: bool,
    /// Common y range instead of the panel's own data range.
    y_range: Option<(f64, f64)>,
}

/// Phase bands `(name, start, end)`, the last ending at `t_end`.
fn bands(phases: &[(String, f64)], t_end: f64) -> Vec<(&str, f64, f64)> {
    phases
        .iter()
        .enumerate()
        .map(|(i, (name, start))| {
            let end = phases.get(i + 1).map_or(t_end, |p| p.1);
            (name.as_str(), *start, end.max(*start))
        })
        .collect()
}

/// The data range of a panel's lines, padded, with room above the data for the legend and the
/// phase names (so neither covers a curve).
fn y_bounds(panel: &Panel) -> (f64, f64) {
    if let Some(r) = panel.y_range {
        return r;
    }
    let vals = panel
        .lines
        .iter()
        .flat_map(|l| l.3.iter().map(|p| p.1))
        .filter(|v| v.is_finite() && (!panel.log_y || *v > 0.0));
    let (lo, hi) = vals.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
        (lo.min(v), hi.max(v))
    });
    if panel.log_y {
        if !lo.is_finite() {
            return (1e-3, 1.0);
        }
        let (lo, hi) = (lo / 2.0, hi.max(lo * 10.0));
        // A third of the decades on top for the legend.
        (lo, hi * (hi / lo).powf(0.5))
    } else {
        if !lo.is_finite() {
            return (-1.0, 1.0);
        }
        let pad = ((hi - lo) * 0.08).max(1e-3);
        (lo - pad, hi + pad + (hi - lo + 2.0 * pad) * 0.45)
    }
}

/// Draws one panel in `area` (the body of the macro is the same for linear and log y axes,
/// whose chart types differ).
macro_rules! draw_panel {
    ($area:expr, $path:expr, $panel:expr, $bands:expr, $t_end:expr, $lo:expr, $hi:expr, $y:expr, $first:expr) => {{
        let (lo, hi): (f64, f64) = ($lo, $hi);
        let mut chart = ChartBuilder::on($area)
            .margin(8)
            .x_label_area_size(30)
            .y_label_area_size(80)
            .build_cartesian_2d(0.0..$t_end, $y)
            .map_err(e($path))?;
        chart
            .configure_mesh()
            .x_desc("time [s]")
            .y_desc($panel.y_label.as_str())
            .label_style(("sans-serif", 14))
            .draw()
            .map_err(e($path))?;
        for (i, (name, start, end)) in $bands.iter().enumerate() {
            chart
                .draw_series(std::iter::once(Rectangle::new(
                    [(*start, lo), (*end, hi)],
                    phase_colour(i).filled(),
                )))
                .map_err(e($path))?;
            if $first {
                chart
                    .draw_series(std::iter::once(Text::new(
                        name.to_string(),
                        (*start, hi),
                        ("sans-serif", 13).into_font().color(&BLACK),
                    )))
                    .map_err(e($path))?;
            }
        }
        for (name, colour, width, pts) in &$panel.lines {
            let style = colour.stroke_width(*width);
            let pts: Vec<(f64, f64)> = pts
                .iter()
                .copied()
                .filter(|p| p.1.is_finite() && p.1 >= lo && p.1 <= hi)
                .collect();
            chart
                .draw_series(LineSeries::new(pts, style))
                .map_err(e($path))?
                .label(name.as_str())
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], style));
        }
        if $panel.lines.len() > 1 {
            chart
                .configure_series_labels()
                .position(SeriesLabelPosition::UpperRight)
                .border_style(BLACK)
                .background_style(WHITE.mix(0.85))
                .label_font(("sans-serif", 13))
                .draw()
                .map_err(e($path))?;
        }
    }};
}

/// Stacked time panels sharing the time axis, phases shaded.
fn time_panels(
    path: &Path,
    title: &str,
    phases: &[(String, f64)],
    t_end: f64,
    panels: &[Panel],
) -> Result<()> {
    register_font();
    let n = panels.len().max(1);
    let root = BitMapBackend::new(path, (1200, 220 * n as u32 + 60)).into_drawing_area();
    root.fill(&WHITE).map_err(e(path))?;
    let (head, body) = root.split_vertically(50);
    head.titled(title, ("sans-serif", 24)).map_err(e(path))?;
    let t_end = t_end.max(1e-3);
    let bands = bands(phases, t_end);
    for (i, (area, panel)) in body.split_evenly((n, 1)).iter().zip(panels).enumerate() {
        let (lo, hi) = y_bounds(panel);
        if panel.log_y {
            draw_panel!(
                area,
                path,
                panel,
                bands,
                t_end,
                lo,
                hi,
                (lo..hi).log_scale(),
                i == 0
            );
        } else {
            draw_panel!(area, path, panel, bands, t_end, lo, hi, lo..hi, i == 0);
        }
    }
    root.present().map_err(e(path))?;
    Ok(())
}

/// `(t, f(sample))` for every tick that has a sample.
fn pairs<T>(t_s: &[f64], v: &[T], f: impl Fn(&T) -> f64) -> Vec<(f64, f64)> {
    t_s.iter().zip(v).map(|(t, x)| (*t, f(x))).collect()
}

fn t_end(s: &UvmsSeries) -> f64 {
    s.t_s
        .iter()
        .copied()
        .filter(|t| t.is_finite())
        .fold(0.0, f64::max)
}

/// The vehicle's pose over time: north, east, depth (m) and roll, pitch, yaw (deg), navigation
/// (blue) vs truth (black), phases shaded.
pub fn plot_vehicle_pose(path: &Path, s: &UvmsSeries) -> Result<()> {
    let names = [
        "north [m]",
        "east [m]",
        "depth [m]",
        "roll [deg]",
        "pitch [deg]",
        "yaw [deg]",
    ];
    let panels: Vec<Panel> = names
        .iter()
        .enumerate()
        .map(|(k, name)| {
            let scale = if k < 3 {
                1.0
            } else {
                180.0 / std::f64::consts::PI
            };
            let mut lines = vec![(
                "navigation".to_string(),
                BLUE,
                2,
                pairs(&s.t_s, &s.nav_pose, |p| p[k] * scale),
            )];
            if !s.true_pose.is_empty() {
                lines.push((
                    "truth".to_string(),
                    BLACK,
                    1,
                    pairs(&s.t_s, &s.true_pose, |p| p[k] * scale),
                ));
            }
            Panel {
                y_label: (*name).to_string(),
                lines,
                log_y: false,
                y_range: None,
            }
        })
        .collect();
    time_panels(
        path,
        "Vehicle pose (tank NED) — blue: navigation, black: truth (phases shaded)",
        &s.phases,
        t_end(s),
        &panels,
    )
}

/// The controller's task errors: claw position (mm, log scale), claw orientation, vehicle yaw
/// and arm posture (deg), phases shaded.
pub fn plot_task_errors(path: &Path, s: &UvmsSeries) -> Result<()> {
    let deg = 180.0 / std::f64::consts::PI;
    let panel = |label: &str, v: &[f64], k: f64, log_y: bool| Panel {
        y_label: label.to_string(),
        lines: vec![(label.to_string(), RED, 2, pairs(&s.t_s, v, |x| x * k))],
        log_y,
        y_range: None,
    };
    let panels = [
        panel("claw position error [mm]", &s.claw_error_m, 1000.0, true),
        panel(
            "claw orientation error [deg]",
            &s.claw_error_rad,
            deg,
            false,
        ),
        panel("yaw error [deg]", &s.yaw_error_rad, deg, false),
        panel("posture error [deg]", &s.posture_error_rad, deg, false),
    ];
    time_panels(
        path,
        "Task errors (phases shaded)",
        &s.phases,
        t_end(s),
        &panels,
    )
}

/// Each thruster's force over time (N), one panel per thruster on a common scale, phases shaded.
pub fn plot_thrusts(path: &Path, s: &UvmsSeries) -> Result<()> {
    let n = s.thrust_n.iter().map(Vec::len).max().unwrap_or(0);
    let (lo, hi) = s
        .thrust_n
        .iter()
        .flatten()
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
            (lo.min(*v), hi.max(*v))
        });
    let (lo, hi) = if lo.is_finite() {
        let pad = ((hi - lo) * 0.08).max(0.1);
        (lo - pad, hi + pad)
    } else {
        (-1.0, 1.0)
    };
    let panels: Vec<Panel> = (0..n)
        .map(|k| Panel {
            y_label: format!("thruster {} [N]", k + 1),
            lines: vec![(
                format!("thruster {}", k + 1),
                line_colour(k),
                2,
                s.t_s
                    .iter()
                    .zip(&s.thrust_n)
                    .filter_map(|(t, f)| f.get(k).map(|f| (*t, *f)))
                    .collect(),
            )],
            log_y: false,
            y_range: Some((lo, hi)),
        })
        .collect();
    time_panels(
        path,
        "Thruster forces (phases shaded)",
        &s.phases,
        t_end(s),
        &panels,
    )
}

/// Common cubic bounds (same span on every axis, so the 3-D view is not distorted) of every
/// point of every snapshot, in plot axes (east, height, north).
fn fig15_bounds(snaps: &[Fig15Snapshot]) -> ([f64; 3], [f64; 3]) {
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    let mut add = |p: [f64; 3]| {
        let q = to_plot(p);
        if q.iter().all(|v| v.is_finite()) {
            for k in 0..3 {
                lo[k] = lo[k].min(q[k]);
                hi[k] = hi[k].max(q[k]);
            }
        }
    };
    for s in snaps {
        s.cloud
            .iter()
            .chain(&s.model_estimate)
            .chain(&s.model_truth)
            .chain(&s.arm_points)
            .for_each(|p| add(*p));
        hull_corners(s).into_iter().for_each(&mut add);
    }
    if !lo[0].is_finite() {
        return ([-1.0; 3], [1.0; 3]);
    }
    let span = (0..3).map(|k| hi[k] - lo[k]).fold(0.5, f64::max) * 1.05;
    let mut a = [0.0; 3];
    let mut b = [0.0; 3];
    for k in 0..3 {
        let c = 0.5 * (lo[k] + hi[k]);
        a[k] = c - span / 2.0;
        b[k] = c + span / 2.0;
    }
    (a, b)
}

/// Tank NED to the plot's axes: x = east (to the right when looking north), y = height (−down),
/// z = −north (towards the viewer), a right-handed triple.
fn to_plot(p: [f64; 3]) -> [f64; 3] {
    [p[1], -p[2], -p[0]]
}

fn tup(p: [f64; 3]) -> (f64, f64, f64) {
    let q = to_plot(p);
    (q[0], q[1], q[2])
}

/// The hull's eight corners in tank NED.
fn hull_corners(s: &Fig15Snapshot) -> Vec<[f64; 3]> {
    let [hx, hy, hz] = s.hull_half_extents_m;
    let mut out = Vec::with_capacity(8);
    for sx in [-1.0, 1.0] {
        for sy in [-1.0, 1.0] {
            for sz in [-1.0, 1.0] {
                let p = s.vehicle * Point3::new(sx * hx, sy * hy, sz * hz);
                out.push([p.x, p.y, p.z]);
            }
        }
    }
    out
}

/// Colour of a cloud point by its height in `[lo, hi]`: dark blue (low) through magenta to
/// orange (high) — no green, which is the estimate's.
fn height_colour(h: f64, lo: f64, hi: f64) -> RGBColor {
    let u = ((h - lo) / (hi - lo).max(1e-9)).clamp(0.0, 1.0);
    let (a, m, b) = (
        [30.0, 60.0, 200.0],
        [200.0, 50.0, 160.0],
        [245.0, 150.0, 30.0],
    );
    let (from, to, v) = if u < 0.5 {
        (a, m, u * 2.0)
    } else {
        (m, b, (u - 0.5) * 2.0)
    };
    let c = |k: usize| (from[k] + (to[k] - from[k]) * v).round() as u8;
    RGBColor(c(0), c(1), c(2))
}

/// One Fig. 15 panel.
fn fig15_panel(
    path: &Path,
    area: &DrawingArea<BitMapBackend<'_>, Shift>,
    s: &Fig15Snapshot,
    (lo, hi): ([f64; 3], [f64; 3]),
) -> Result<()> {
    let title = format!("{} — t = {:.1} s", s.label, s.t_s);
    let mut chart = ChartBuilder::on(area)
        .caption(title, ("sans-serif", 18))
        .margin(10)
        .build_cartesian_3d(lo[0]..hi[0], lo[1]..hi[1], lo[2]..hi[2])
        .map_err(e(path))?;
    // Looking north from behind (south of) the scene and above it.
    chart.with_projection(|mut p| {
        p.yaw = 0.25;
        p.pitch = 0.55;
        p.scale = 0.85;
        p.into_matrix()
    });
    chart
        .configure_axes()
        .label_style(("sans-serif", 11))
        .max_light_lines(3)
        .x_formatter(&|v: &f64| format!("E {v:.1}"))
        .y_formatter(&|v: &f64| format!("h {v:.1}"))
        .z_formatter(&|v: &f64| format!("N {:.1}", 0.0 - v))
        .draw()
        .map_err(e(path))?;
    chart
        .draw_series(s.cloud.iter().map(|p| {
            let q = tup(*p);
            Circle::new(q, 1, height_colour(q.1, lo[1], hi[1]).filled())
        }))
        .map_err(e(path))?;
    chart
        .draw_series(
            s.model_truth
                .iter()
                .map(|p| Circle::new(tup(*p), 1, RGBColor(150, 150, 150).filled())),
        )
        .map_err(e(path))?;
    chart
        .draw_series(
            s.model_estimate
                .iter()
                .map(|p| Circle::new(tup(*p), 2, RGBColor(0, 190, 0).filled())),
        )
        .map_err(e(path))?;
    // The hull: twelve edges between corners that differ in one sign (corner index bits).
    let c = hull_corners(s);
    let hull = RGBColor(60, 60, 60).stroke_width(2);
    for i in 0..8usize {
        for bit in [1usize, 2, 4] {
            let j = i | bit;
            if j != i {
                chart
                    .draw_series(std::iter::once(PathElement::new(
                        vec![tup(c[i]), tup(c[j])],
                        hull,
                    )))
                    .map_err(e(path))?;
            }
        }
    }
    if s.arm_points.len() > 1 {
        chart
            .draw_series(std::iter::once(PathElement::new(
                s.arm_points.iter().map(|p| tup(*p)).collect::<Vec<_>>(),
                RGBColor(200, 30, 30).stroke_width(4),
            )))
            .map_err(e(path))?;
    }
    Ok(())
}

/// Paper 2's Fig. 15: six 3-D snapshots (2 rows × 3), each the scan (dots coloured by height),
/// the model at the estimate (green) and the truth (grey), the vehicle's hull (wire box) and the
/// arm (red polyline to the claw), on common bounds, looking north from above and behind.
/// Snapshots beyond six are left out; fewer leave panels empty.
pub fn plot_fig15(path: &Path, snaps: &[Fig15Snapshot]) -> Result<()> {
    register_font();
    let root = BitMapBackend::new(path, (1500, 1060)).into_drawing_area();
    root.fill(&WHITE).map_err(e(path))?;
    let (head, body) = root.split_vertically(50);
    head.titled(
        "Amphora grasp: scan (by height), estimate (green), truth (grey), hull, arm (red)",
        ("sans-serif", 22),
    )
    .map_err(e(path))?;
    let bounds = fig15_bounds(snaps);
    for (area, s) in body.split_evenly((2, 3)).iter().zip(snaps) {
        fig15_panel(path, area, s, bounds)?;
    }
    root.present().map_err(e(path))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::print_stdout)]

    use super::*;
    use nalgebra::Vector3;
    use std::collections::HashSet;

    fn temp(name: &str) -> std::path::PathBuf {
        let dir = std::env::temp_dir().join(format!("seagrasp-uvms-plot-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        dir.join(name)
    }

    fn series() -> UvmsSeries {
        let t_s: Vec<f64> = (0..200).map(|k| 0.1 * k as f64).collect();
        let nav_pose = t_s
            .iter()
            .map(|t| {
                [
                    t * 0.1,
                    0.5 * (t * 0.3).sin(),
                    1.0 + 0.02 * t,
                    0.01,
                    -0.02,
                    0.3 * t.cos(),
                ]
            })
            .collect();
        let true_pose = t_s
            .iter()
            .map(|t| {
                [
                    t * 0.1 + 0.03,
                    0.5 * (t * 0.3).sin() - 0.02,
                    1.0 + 0.02 * t,
                    0.0,
                    0.0,
                    0.3 * t.cos(),
                ]
            })
            .collect();
        let thrust_n = t_s
            .iter()
            .map(|t| (0..5).map(|k| 20.0 * (t * 0.2 + k as f64).sin()).collect())
            .collect();
        UvmsSeries {
            claw_error_m: t_s.iter().map(|t| 0.5 * (-t / 4.0).exp()).collect(),
            claw_error_rad: t_s.iter().map(|t| 0.4 * (-t / 5.0).exp()).collect(),
            yaw_error_rad: t_s.iter().map(|t| 0.1 * (t * 0.5).sin()).collect(),
            posture_error_rad: t_s.iter().map(|t| 0.2 / (1.0 + t)).collect(),
            phases: vec![
                ("approach".into(), 0.0),
                ("scan".into(), 6.0),
                ("grasp".into(), 14.0),
            ],
            t_s,
            nav_pose,
            true_pose,
            thrust_n,
        }
    }

    /// Decodes the PNG, checks its size, and returns its set of distinct colours.
    fn colours(path: &Path, size: (u32, u32)) -> (image::RgbImage, HashSet<[u8; 3]>) {
        let img = image::open(path).unwrap().to_rgb8();
        assert_eq!(img.dimensions(), size);
        let set = img.pixels().map(|p| p.0).collect();
        (img, set)
    }

    #[test]
    fn vehicle_pose_plot_is_a_picture() {
        let path = temp("pose.png");
        plot_vehicle_pose(&path, &series()).unwrap();
        let (_, c) = colours(&path, (1200, 220 * 6 + 60));
        assert!(c.len() > 10, "{} colours", c.len());
        // The navigation's blue and a phase band's colour are there.
        assert!(c.contains(&[0, 0, 255]));
        assert!(c.contains(&[220, 245, 220]));
    }

    #[test]
    fn task_error_plot_is_a_picture_also_with_zero_errors() {
        let path = temp("tasks.png");
        plot_task_errors(&path, &series()).unwrap();
        let (_, c) = colours(&path, (1200, 220 * 4 + 60));
        assert!(c.len() > 10 && c.contains(&[255, 0, 0]));
        // All-zero errors cannot go on a log axis; the plot is still written.
        let mut s = series();
        s.claw_error_m.iter_mut().for_each(|v| *v = 0.0);
        let path = temp("tasks_zero.png");
        plot_task_errors(&path, &s).unwrap();
        colours(&path, (1200, 220 * 4 + 60));
    }

    #[test]
    fn thrust_plot_has_a_panel_per_thruster() {
        let path = temp("thrusts.png");
        plot_thrusts(&path, &series()).unwrap();
        let (_, c) = colours(&path, (1200, 220 * 5 + 60));
        assert!(c.len() > 10);
        for k in 0..5 {
            let RGBColor(r, g, b) = line_colour(k);
            assert!(c.contains(&[r, g, b]), "thruster {k}");
        }
    }

    fn is_green(p: &[u8; 3]) -> bool {
        p[1] > 150 && p[0] < 80 && p[2] < 80
    }

    #[test]
    fn fig15_draws_the_estimate_where_it_is() {
        // The model far west (image left when looking north), the cloud far east.
        let model: Vec<[f64; 3]> = (0..200)
            .map(|k| {
                [
                    5.0 + 0.01 * (k % 20) as f64,
                    -4.0 + 0.01 * (k / 20) as f64,
                    3.0,
                ]
            })
            .collect();
        let cloud: Vec<[f64; 3]> = (0..400)
            .map(|k| {
                [
                    5.0 + 0.02 * (k % 20) as f64,
                    4.0 + 0.02 * (k / 20) as f64,
                    3.0 + 0.01 * (k % 7) as f64,
                ]
            })
            .collect();
        let snap = |i: usize| Fig15Snapshot {
            t_s: 10.0 * i as f64,
            label: format!("phase {i}"),
            cloud: cloud.clone(),
            model_estimate: model.clone(),
            model_truth: vec![],
            vehicle: Isometry3::new(Vector3::new(3.0, 0.0, 1.5), Vector3::zeros()),
            hull_half_extents_m: [0.75, 0.5, 0.5],
            arm_points: vec![[3.5, 0.0, 1.9], [3.9, 0.0, 2.1], [4.3, 0.1, 2.4]],
        };
        let snaps: Vec<Fig15Snapshot> = (0..6).map(snap).collect();
        let path = temp("fig15.png");
        plot_fig15(&path, &snaps).unwrap();
        let (img, c) = colours(&path, (1500, 1060));
        assert!(c.len() > 10);
        // In the first panel (top left third), green only in its left half.
        let (pw, top, ph) = (500u32, 50u32, 505u32);
        let mut left = 0;
        let mut right = 0;
        for y in top..top + ph {
            for x in 0..pw {
                if is_green(&img.get_pixel(x, y).0) {
                    if x < pw / 2 {
                        left += 1;
                    } else {
                        right += 1;
                    }
                }
            }
        }
        assert!(left > 50, "{left} green pixels on the left");
        assert_eq!(right, 0);
        // The arm's red is drawn too.
        assert!(c.contains(&[200, 30, 30]));
    }
}
