//! Trajectory figures: a top view (X-Y) beside a side view (X-Z), like the paper's Fig. 5, and an
//! animated replay of the same two views.

use std::path::Path;
use std::sync::Once;

use plotters::coord::Shift;
use plotters::prelude::*;
use swarmcast_core::sim::EpisodeLog;
use swarmcast_core::world::WorldBox;

use crate::atomic::{persist_temp_path, temp_path_for};
use crate::OutputError;

static FONT: Once = Once::new();

/// Registers the bundled DejaVu Sans as plotters' "sans-serif" (no system fonts needed).
fn ensure_font() {
    FONT.call_once(|| {
        // The bytes are a valid TrueType font shipped by the `dejavu` crate.
        let _ = plotters::style::register_font(
            "sans-serif",
            FontStyle::Normal,
            dejavu::sans::regular(),
        );
    });
}

fn draw_err<E: std::fmt::Display>(path: &Path) -> impl Fn(E) -> OutputError + '_ {
    move |e| OutputError::Format {
        file: path.display().to_string(),
        reason: format!("drawing failed: {e}"),
    }
}

/// Robot colour by index.
fn robot_color(i: usize) -> RGBColor {
    const COLORS: [RGBColor; 10] = [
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
    COLORS[i % COLORS.len()]
}

/// Splits a polyline where consecutive points jump by more than `max_jump` (an obstacle respawn).
fn split_on_jumps(points: &[(f64, f64)], max_jump: f64) -> Vec<Vec<(f64, f64)>> {
    let mut out: Vec<Vec<(f64, f64)>> = vec![Vec::new()];
    for (k, p) in points.iter().enumerate() {
        if k > 0 {
            let q = points[k - 1];
            if ((p.0 - q.0).powi(2) + (p.1 - q.1).powi(2)).sqrt() > max_jump {
                out.push(Vec::new());
            }
        }
        out.last_mut().unwrap().push(*p);
    }
    out
}

/// Draws one view (axes `a`, `b` of the world) of frames `0..=upto`.
fn draw_view<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    log: &EpisodeLog,
    world: &WorldBox,
    (a, b): (usize, usize),
    upto: usize,
    title: &str,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    let labels = ["X (m)", "Y (m)", "Z (m)"];
    let mut chart = ChartBuilder::on(area)
        .caption(title, ("sans-serif", 22))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(48)
        .build_cartesian_2d(
            world.min_m[a]..world.max_m[a],
            world.min_m[b]..world.max_m[b],
        )?;
    chart
        .configure_mesh()
        .x_desc(labels[a])
        .y_desc(labels[b])
        .label_style(("sans-serif", 14))
        .light_line_style(WHITE.mix(0.0))
        .draw()?;
    let frames = &log.frames[..=upto.min(log.frames.len() - 1)];
    let n = frames[0].states.len();
    let m = frames[0].obstacles.len();
    for o in 0..m {
        let points: Vec<(f64, f64)> = frames
            .iter()
            .filter(|f| f.obstacles.len() > o)
            .map(|f| (f.obstacles[o].position[a], f.obstacles[o].position[b]))
            .collect();
        for piece in split_on_jumps(&points, 1.0) {
            chart.draw_series(LineSeries::new(piece, BLACK.mix(0.25).stroke_width(1)))?;
        }
        if let Some(last) = frames.last().and_then(|f| f.obstacles.get(o)) {
            let axes = last.semi_axes;
            let centre = (last.position[a], last.position[b]);
            let outline: Vec<(f64, f64)> = (0..=48)
                .map(|k| {
                    let t = k as f64 / 48.0 * std::f64::consts::TAU;
                    (centre.0 + axes[a] * t.cos(), centre.1 + axes[b] * t.sin())
                })
                .collect();
            chart.draw_series(std::iter::once(Polygon::new(
                outline,
                BLACK.mix(0.15).filled(),
            )))?;
        }
    }
    for i in 0..n {
        let color = robot_color(i);
        let path: Vec<(f64, f64)> = frames
            .iter()
            .map(|f| (f.states[i][a], f.states[i][b]))
            .collect();
        chart.draw_series(LineSeries::new(path.clone(), color.stroke_width(2)))?;
        let start = path[0];
        chart.draw_series(std::iter::once(Circle::new(start, 4, color.filled())))?;
        let goal = frames.last().unwrap().goals[i];
        chart.draw_series(std::iter::once(Cross::new(
            (goal[a], goal[b]),
            6,
            color.stroke_width(2),
        )))?;
        let now = *path.last().unwrap();
        let radius_px = {
            // Robot sphere to scale on the x axis of this view.
            let (x0, _) = chart.backend_coord(&(world.min_m[a], world.min_m[b]));
            let (x1, _) =
                chart.backend_coord(&(world.min_m[a] + log.robot_radius_m, world.min_m[b]));
            (x1 - x0).max(2)
        };
        chart.draw_series(std::iter::once(Circle::new(
            now,
            radius_px,
            color.stroke_width(1),
        )))?;
    }
    Ok(())
}

fn draw_both<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    log: &EpisodeLog,
    world: &WorldBox,
    upto: usize,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    root.fill(&WHITE)?;
    let (left, right) = root.split_horizontally(root.dim_in_pixel().0 / 2);
    let time = log.frames[upto.min(log.frames.len() - 1)].time_s;
    draw_view(
        &left,
        log,
        world,
        (0, 1),
        upto,
        &format!("Top view (X-Y), t = {time:.2} s"),
    )?;
    draw_view(
        &right,
        log,
        world,
        (0, 2),
        upto,
        &format!("Side view (X-Z) — {}", log.planner),
    )?;
    Ok(())
}

/// Writes `trajectories.png`-style figure of the whole episode to `path` (PNG), atomically.
pub fn write_trajectory_png(
    path: &Path,
    log: &EpisodeLog,
    world: &WorldBox,
) -> Result<(), OutputError> {
    ensure_font();
    if log.frames.is_empty() {
        return Err(OutputError::Format {
            file: path.display().to_string(),
            reason: "episode has no frames".into(),
        });
    }
    let temp = temp_path_for(path)?;
    {
        let root = BitMapBackend::new(&temp, (1400, 640)).into_drawing_area();
        draw_both(&root, log, world, log.frames.len() - 1).map_err(draw_err(path))?;
        root.present().map_err(draw_err(path))?;
    }
    persist_temp_path(temp, path)
}

/// Writes an animated GIF replay of both views to `path`, one picture every `every` frames
/// (at `every·Δt` seconds of simulated time per picture, played in real time), atomically.
pub fn write_replay_gif(
    path: &Path,
    log: &EpisodeLog,
    world: &WorldBox,
    every: usize,
) -> Result<(), OutputError> {
    ensure_font();
    if log.frames.is_empty() {
        return Err(OutputError::Format {
            file: path.display().to_string(),
            reason: "episode has no frames".into(),
        });
    }
    let every = every.max(1);
    let delay_ms = ((every as f64 * log.dt_s) * 1e3).round().max(20.0) as u32;
    let temp = temp_path_for(path)?;
    {
        let root = BitMapBackend::gif(&temp, (1000, 460), delay_ms)
            .map_err(draw_err(path))?
            .into_drawing_area();
        let last = log.frames.len() - 1;
        let mut k = 0;
        loop {
            draw_both(&root, log, world, k).map_err(draw_err(path))?;
            root.present().map_err(draw_err(path))?;
            if k == last {
                break;
            }
            k = (k + every).min(last);
        }
    }
    persist_temp_path(temp, path)
}

/// One line of a panel figure, with a shaded band of ± `band` around it.
#[derive(Clone, Debug)]
pub struct Curve {
    /// Panel it belongs to (one panel per distinct name, in order of appearance).
    pub panel: String,
    /// Legend label (same label, same colour across panels).
    pub label: String,
    /// Abscissae.
    pub x: Vec<f64>,
    /// Ordinates.
    pub y: Vec<f64>,
    /// Half-width of the shaded band (empty for none).
    pub band: Vec<f64>,
}

/// Draws panels of curves side by side (like the paper's Fig. 4) into a PNG, atomically.
pub fn write_curves_png(
    path: &Path,
    curves: &[Curve],
    x_label: &str,
    y_label: &str,
) -> Result<(), OutputError> {
    ensure_font();
    let mut panels: Vec<&str> = Vec::new();
    let mut labels: Vec<&str> = Vec::new();
    for c in curves {
        if !panels.contains(&c.panel.as_str()) {
            panels.push(&c.panel);
        }
        if !labels.contains(&c.label.as_str()) {
            labels.push(&c.label);
        }
    }
    if panels.is_empty() {
        return Err(OutputError::Format {
            file: path.display().to_string(),
            reason: "no curves to draw".into(),
        });
    }
    let temp = temp_path_for(path)?;
    {
        let width = (420 * panels.len()).max(600) as u32;
        let root = BitMapBackend::new(&temp, (width, 420)).into_drawing_area();
        root.fill(&WHITE).map_err(draw_err(path))?;
        let areas = root.split_evenly((1, panels.len()));
        for (area, panel) in areas.iter().zip(&panels) {
            let mine: Vec<&Curve> = curves.iter().filter(|c| c.panel == *panel).collect();
            let x_max = mine
                .iter()
                .flat_map(|c| c.x.iter())
                .cloned()
                .fold(0.0, f64::max);
            let y_max = mine
                .iter()
                .flat_map(|c| {
                    c.y.iter()
                        .zip(c.band.iter().chain(std::iter::repeat(&0.0)))
                        .map(|(y, b)| y + b)
                })
                .fold(0.0, f64::max)
                * 1.05;
            let mut chart = ChartBuilder::on(area)
                .caption(*panel, ("sans-serif", 18))
                .margin(10)
                .x_label_area_size(36)
                .y_label_area_size(48)
                .build_cartesian_2d(0.0..x_max.max(1e-9), 0.0..y_max.max(1e-9))
                .map_err(draw_err(path))?;
            chart
                .configure_mesh()
                .x_desc(x_label)
                .y_desc(y_label)
                .label_style(("sans-serif", 12))
                .draw()
                .map_err(draw_err(path))?;
            for c in mine {
                let color = robot_color(labels.iter().position(|l| *l == c.label).unwrap_or(0));
                if c.band.len() == c.y.len() && !c.band.is_empty() {
                    let upper =
                        c.x.iter()
                            .zip(&c.y)
                            .zip(&c.band)
                            .map(|((x, y), b)| (*x, y + b));
                    let lower =
                        c.x.iter()
                            .zip(&c.y)
                            .zip(&c.band)
                            .rev()
                            .map(|((x, y), b)| (*x, (y - b).max(0.0)));
                    let outline: Vec<(f64, f64)> = upper.chain(lower).collect();
                    chart
                        .draw_series(std::iter::once(Polygon::new(
                            outline,
                            color.mix(0.15).filled(),
                        )))
                        .map_err(draw_err(path))?;
                }
                chart
                    .draw_series(LineSeries::new(
                        c.x.iter().cloned().zip(c.y.iter().cloned()),
                        color.stroke_width(2),
                    ))
                    .map_err(draw_err(path))?
                    .label(c.label.clone())
                    .legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 16, y)], color.stroke_width(2))
                    });
            }
            chart
                .configure_series_labels()
                .background_style(WHITE.mix(0.8))
                .border_style(BLACK.mix(0.3))
                .label_font(("sans-serif", 12))
                .position(SeriesLabelPosition::UpperLeft)
                .draw()
                .map_err(draw_err(path))?;
        }
        root.present().map_err(draw_err(path))?;
    }
    persist_temp_path(temp, path)
}

/// Draws curves on one log-log chart (e.g. cost against team size) into a PNG, atomically; the
/// curves' `panel` is ignored, `band` unused. Non-positive values are left out.
pub fn write_loglog_png(
    path: &Path,
    title: &str,
    curves: &[Curve],
    x_label: &str,
    y_label: &str,
) -> Result<(), OutputError> {
    ensure_font();
    let points = || {
        curves
            .iter()
            .flat_map(|c| c.x.iter().zip(&c.y))
            .filter(|(x, y)| **x > 0.0 && **y > 0.0 && x.is_finite() && y.is_finite())
    };
    let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, 0.0f64, f64::MAX, 0.0f64);
    for (x, y) in points() {
        (x0, x1, y0, y1) = (x0.min(*x), x1.max(*x), y0.min(*y), y1.max(*y));
    }
    if x1 <= 0.0 {
        return Err(OutputError::Format {
            file: path.display().to_string(),
            reason: "no positive points to draw".into(),
        });
    }
    let temp = temp_path_for(path)?;
    {
        let root = BitMapBackend::new(&temp, (720, 480)).into_drawing_area();
        root.fill(&WHITE).map_err(draw_err(path))?;
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 18))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(56)
            .build_cartesian_2d(
                (x0 / 1.2..x1 * 1.2).log_scale(),
                (y0 / 1.5..y1 * 1.5).log_scale(),
            )
            .map_err(draw_err(path))?;
        chart
            .configure_mesh()
            .x_desc(x_label)
            .y_desc(y_label)
            .label_style(("sans-serif", 12))
            .light_line_style(TRANSPARENT)
            .x_label_formatter(&|x| format!("{x:.0}"))
            .y_label_formatter(&|y| format!("{y:.2}"))
            .y_labels(12)
            .draw()
            .map_err(draw_err(path))?;
        for (i, c) in curves.iter().enumerate() {
            let color = robot_color(i);
            let pts: Vec<(f64, f64)> =
                c.x.iter()
                    .cloned()
                    .zip(c.y.iter().cloned())
                    .filter(|(x, y)| *x > 0.0 && *y > 0.0 && x.is_finite() && y.is_finite())
                    .collect();
            chart
                .draw_series(LineSeries::new(pts.clone(), color.stroke_width(2)))
                .map_err(draw_err(path))?
                .label(c.label.clone())
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 16, y)], color.stroke_width(2))
                });
            chart
                .draw_series(pts.into_iter().map(|p| Circle::new(p, 4, color.filled())))
                .map_err(draw_err(path))?;
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK.mix(0.3))
            .label_font(("sans-serif", 12))
            .position(SeriesLabelPosition::UpperLeft)
            .draw()
            .map_err(draw_err(path))?;
        root.present().map_err(draw_err(path))?;
    }
    persist_temp_path(temp, path)
}
