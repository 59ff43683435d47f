//! Grids of 2D panels: axes (linear, log, categories), ticks, legends, and
//! lines broken at non-finite points.

use super::*;
use plotters::coord::ranged1d::{AsRangedCoord, ValueFormatter};
use plotters::coord::Shift;

/// Save a grid of panels, `columns` wide (rows as needed), as one PNG of
/// `size` pixels (width, height). Legends are drawn when a series has a name.
pub fn save_panels(
    path: &Path,
    panels: &[Panel],
    columns: usize,
    size: (u32, u32),
) -> Result<(), PlotError> {
    check_size(path, size)?;
    ensure_font()?;
    let root = BitMapBackend::new(path, size).into_drawing_area();
    draw_panels(&root, panels, columns, path)?;
    root.present().map_err(|e| draw_err(path, e))
}

/// [`save_panels`] into an RGB buffer of `3 * width * height` bytes (for
/// tests and for callers that encode images themselves).
pub fn render_panels(
    buf: &mut [u8],
    size: (u32, u32),
    panels: &[Panel],
    columns: usize,
) -> Result<(), PlotError> {
    let label = Path::new("<memory>");
    check_buffer(label, buf, size)?;
    ensure_font()?;
    let root = BitMapBackend::with_buffer(buf, size).into_drawing_area();
    draw_panels(&root, panels, columns, label)?;
    root.present().map_err(|e| draw_err(label, e))
}

pub(super) fn check_buffer(label: &Path, buf: &[u8], size: (u32, u32)) -> Result<(), PlotError> {
    check_size(label, size)?;
    let need = 3 * size.0 as usize * size.1 as usize;
    if buf.len() != need {
        return Err(PlotError::Invalid {
            path: label.to_path_buf(),
            reason: format!(
                "RGB buffer has {} bytes, {}x{} needs {need}",
                buf.len(),
                size.0,
                size.1
            ),
        });
    }
    Ok(())
}

fn draw_panels<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    panels: &[Panel],
    columns: usize,
    path: &Path,
) -> Result<(), PlotError> {
    if columns == 0 {
        return Err(PlotError::Invalid {
            path: path.to_path_buf(),
            reason: "columns must be at least 1".into(),
        });
    }
    root.fill(&WHITE).map_err(|e| draw_err(path, e))?;
    if panels.is_empty() {
        return Ok(());
    }
    let cols = columns.min(panels.len());
    let rows = panels.len().div_ceil(cols);
    let areas = root.split_evenly((rows, cols));
    for (panel, area) in panels.iter().zip(areas.iter()) {
        let (x0, x1) = axis_range(panel, true);
        let (y0, y1) = axis_range(panel, false);
        // Tick values within 1e-9 of the span from zero are rounding noise.
        let eps = (1e-9 * (x1 - x0), 1e-9 * (y1 - y0));
        match (panel.log_x, panel.log_y) {
            (false, false) => draw_panel(area, panel, x0..x1, y0..y1, eps, path)?,
            (true, false) => draw_panel(area, panel, (x0..x1).log_scale(), y0..y1, eps, path)?,
            (false, true) => draw_panel(area, panel, x0..x1, (y0..y1).log_scale(), eps, path)?,
            (true, true) => draw_panel(
                area,
                panel,
                (x0..x1).log_scale(),
                (y0..y1).log_scale(),
                eps,
                path,
            )?,
        }
    }
    Ok(())
}

/// Whether a point can be drawn on the panel's axes.
fn usable(panel: &Panel, (x, y): (f64, f64)) -> bool {
    x.is_finite() && y.is_finite() && (!panel.log_x || x > 0.0) && (!panel.log_y || y > 0.0)
}

/// Data range of one axis with a margin: 5 % of the span on a linear axis,
/// 5 % of the decades on a log axis. Defaults without data: 0..1 (linear),
/// 1..10 (log); a single value is widened to a unit (or a factor of 2).
fn axis_range(panel: &Panel, x_axis: bool) -> (f64, f64) {
    let log = if x_axis { panel.log_x } else { panel.log_y };
    let mut lo = f64::INFINITY;
    let mut hi = f64::NEG_INFINITY;
    for s in &panel.series {
        for &p in &s.points {
            if usable(panel, p) {
                let v = if x_axis { p.0 } else { p.1 };
                lo = lo.min(v);
                hi = hi.max(v);
            }
        }
    }
    if log {
        if lo > hi {
            return (1.0, 10.0);
        }
        if lo == hi {
            return (lo / 2.0, hi * 2.0);
        }
        let f = (hi / lo).powf(0.05);
        (lo / f, hi * f)
    } else {
        if lo > hi {
            return (0.0, 1.0);
        }
        if lo == hi {
            let d = if lo == 0.0 { 0.5 } else { 0.1 * lo.abs() };
            return (lo - d, hi + d);
        }
        let d = 0.05 * (hi - lo);
        (lo - d, hi + d)
    }
}

/// `v`, or 0 if it is within `eps` of 0.
fn snap(v: f64, eps: f64) -> f64 {
    if v.abs() <= eps {
        0.0
    } else {
        v
    }
}

/// Compact tick label: up to 3 decimals, scientific notation outside
/// `[1e-2, 1e4)`.
pub(super) fn tick(v: &f64) -> String {
    let a = v.abs();
    if a == 0.0 {
        return "0".into();
    }
    if !(1e-2..1e4).contains(&a) {
        let s = format!("{v:.1e}");
        return s.replace(".0e", "e");
    }
    let s = format!("{v:.3}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" {
        "0".into()
    } else {
        s.into()
    }
}

fn draw_panel<DB, XS, YS>(
    area: &DrawingArea<DB, Shift>,
    panel: &Panel,
    xs: XS,
    ys: YS,
    (x_eps, y_eps): (f64, f64),
    path: &Path,
) -> Result<(), PlotError>
where
    DB: DrawingBackend,
    XS: AsRangedCoord<Value = f64>,
    YS: AsRangedCoord<Value = f64>,
    XS::CoordDescType: ValueFormatter<f64>,
    YS::CoordDescType: ValueFormatter<f64>,
{
    let e = |e| draw_err(path, e);
    let mut builder = ChartBuilder::on(area);
    builder
        .margin(10)
        .x_label_area_size(40)
        .y_label_area_size(60);
    if !panel.title.is_empty() {
        builder.caption(&panel.title, (FONT, 18));
    }
    let mut chart = builder.build_cartesian_2d(xs, ys).map_err(e)?;
    // About one tick label per 60 px across and per 28 px up.
    let (w, h) = chart.plotting_area().dim_in_pixel();
    let x_fmt = |v: &f64| tick(&snap(*v, x_eps));
    let y_fmt = |v: &f64| tick(&snap(*v, y_eps));
    chart
        .configure_mesh()
        .x_labels((w as usize / 60).clamp(3, 12))
        .y_labels((h as usize / 28).clamp(3, 12))
        .x_desc(&panel.x_label)
        .y_desc(&panel.y_label)
        .x_label_formatter(&x_fmt)
        .y_label_formatter(&y_fmt)
        .label_style((FONT, 13))
        .axis_desc_style((FONT, 14))
        .light_line_style(BLACK.mix(0.05))
        .bold_line_style(BLACK.mix(0.15))
        .draw()
        .map_err(e)?;

    let mut named = false;
    for (k, s) in panel.series.iter().enumerate() {
        let color = s.color.unwrap_or(PALETTE[k % PALETTE.len()]);
        // Each run of drawable points is one plotters series; the first one
        // (possibly empty, so that the legend lists every series) is labelled.
        let anno = match s.style {
            SeriesStyle::Line => {
                let mut runs = finite_runs(&s.points, |p| usable(panel, *p)).into_iter();
                let first = runs.next().unwrap_or_default();
                for run in runs {
                    chart
                        .draw_series(LineSeries::new(run, color.stroke_width(2)))
                        .map_err(e)?;
                }
                chart
                    .draw_series(LineSeries::new(first, color.stroke_width(2)))
                    .map_err(e)?
            }
            SeriesStyle::Points => {
                let pts: Vec<(f64, f64)> = s
                    .points
                    .iter()
                    .copied()
                    .filter(|p| usable(panel, *p))
                    .collect();
                chart
                    .draw_series(pts.into_iter().map(|p| Circle::new(p, 3, color.filled())))
                    .map_err(e)?
            }
        };
        if !s.name.is_empty() {
            anno.label(s.name.clone());
            match s.style {
                SeriesStyle::Line => anno.legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
                }),
                SeriesStyle::Points => {
                    anno.legend(move |(x, y)| Circle::new((x + 10, y), 3, color.filled()))
                }
            };
            named = true;
        }
    }
    if named {
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK.mix(0.5))
            .label_font((FONT, 13))
            .draw()
            .map_err(e)?;
    }
    Ok(())
}

/// Split a polyline into maximal runs of points that pass `ok`.
pub(super) fn finite_runs<P: Copy>(points: &[P], ok: impl Fn(&P) -> bool) -> Vec<Vec<P>> {
    let mut runs = Vec::new();
    let mut cur = Vec::new();
    for p in points {
        if ok(p) {
            cur.push(*p);
        } else if !cur.is_empty() {
            runs.push(std::mem::take(&mut cur));
        }
    }
    if !cur.is_empty() {
        runs.push(cur);
    }
    runs
}
