//! PNG figures (plotters with an ab_glyph font): grids of 2D line/point
//! panels (thesis Figs. 3.2, 3.4-3.6 and the Chapter 4-5 traces) and 3D
//! flight paths (thesis Fig. 3.3, Chapter 5's LSPB paths with blend and
//! linear segments in different colours).
//!
//! Text needs a TrueType font: plotters' `ab_glyph` backend has no system
//! font lookup, so the first font found among [`FONT_PATHS`] (or the file
//! named by the `COREG_FONT` environment variable) is registered once as
//! `sans-serif`. Without one, every function returns [`PlotError::NoFont`],
//! which names the package to install (`fonts-dejavu-core` on Debian/Ubuntu).
//!
//! Input handling: non-finite points are skipped (a line is broken there, not
//! joined across the gap), a log axis skips non-positive values the same
//! way, empty series and panels draw empty axes, and malformed arguments
//! (zero size, zero columns, category lists of the wrong length) are errors
//! that say what was wrong.

use plotters::coord::ranged1d::{AsRangedCoord, ValueFormatter};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

pub use plotters::style::RGBColor;

/// Fonts tried in order after `COREG_FONT`: Debian/Ubuntu `fonts-dejavu-core`,
/// then the DejaVu and Liberation locations of other distributions, macOS
/// and Windows.
pub const FONT_PATHS: &[&str] = &[
    "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/TTF/DejaVuSans.ttf",
    "/usr/share/fonts/dejavu-sans-fonts/DejaVuSans.ttf",
    "/usr/share/fonts/truetype/liberation/LiberationSans-Regular.ttf",
    "/usr/share/fonts/liberation-sans/LiberationSans-Regular.ttf",
    "/System/Library/Fonts/Supplemental/Arial.ttf",
    "/Library/Fonts/Arial.ttf",
    "C:\\Windows\\Fonts\\arial.ttf",
];

/// Largest image side accepted, pixels (a guard against absurd allocations).
pub const MAX_SIDE: u32 = 16_384;

/// Series colours, in order (the matplotlib "tab10" palette).
pub const PALETTE: [RGBColor; 10] = [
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

const FONT: &str = "sans-serif";

/// A figure could not be drawn or written.
#[derive(Debug, Clone, thiserror::Error)]
pub enum PlotError {
    #[error(
        "no TrueType font for figure text: tried {tried:?}; install one \
         (Debian/Ubuntu: `apt-get install fonts-dejavu-core`) or set COREG_FONT to a .ttf file"
    )]
    NoFont { tried: Vec<PathBuf> },
    #[error("font {path}: {reason}")]
    BadFont { path: PathBuf, reason: String },
    #[error("figure {path}: {reason}")]
    Invalid { path: PathBuf, reason: String },
    #[error("figure {path}: drawing failed: {reason}")]
    Draw { path: PathBuf, reason: String },
}

/// How a series is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SeriesStyle {
    /// A polyline through the points in order.
    Line,
    /// A filled circle at each point.
    Points,
}

/// One named data series of a 2D panel.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    /// Legend label; empty for no legend entry.
    pub name: String,
    pub points: Vec<(f64, f64)>,
    pub style: SeriesStyle,
    /// Colour; `None` takes the next colour of [`PALETTE`].
    pub color: Option<RGBColor>,
}

impl Series {
    /// A line series with a palette colour.
    pub fn line(name: impl Into<String>, points: Vec<(f64, f64)>) -> Self {
        Series {
            name: name.into(),
            points,
            style: SeriesStyle::Line,
            color: None,
        }
    }

    /// A point (scatter) series with a palette colour.
    pub fn points(name: impl Into<String>, points: Vec<(f64, f64)>) -> Self {
        Series {
            style: SeriesStyle::Points,
            ..Series::line(name, points)
        }
    }

    /// The same series in a given colour.
    pub fn with_color(mut self, color: RGBColor) -> Self {
        self.color = Some(color);
        self
    }
}

/// One set of axes.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Panel {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    /// Logarithmic x axis (non-positive x values are skipped).
    pub log_x: bool,
    /// Logarithmic y axis (non-positive y values are skipped).
    pub log_y: bool,
    pub series: Vec<Series>,
}

impl Panel {
    /// Linear axes with the given title and axis labels, no series yet.
    pub fn new(
        title: impl Into<String>,
        x_label: impl Into<String>,
        y_label: impl Into<String>,
    ) -> Self {
        Panel {
            title: title.into(),
            x_label: x_label.into(),
            y_label: y_label.into(),
            ..Panel::default()
        }
    }

    /// Add a series.
    pub fn with(mut self, series: Series) -> Self {
        self.series.push(series);
        self
    }
}

/// A 3D path (world ENU, m: z is drawn upwards).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Path3 {
    /// Legend label; empty for no legend entry.
    pub name: String,
    pub points: Vec<[f64; 3]>,
    /// Colour of the whole path; `None` takes the next colour of [`PALETTE`].
    pub color: Option<RGBColor>,
    /// Optional category of each point (same length as `points`): segment
    /// `i -> i+1` is drawn in the colour of category `categories[i]`, e.g.
    /// LSPB blend vs linear segments. `color` is then unused.
    pub categories: Option<Vec<usize>>,
    /// Legend label of each category index (missing entries: `name [k]`).
    pub category_names: Vec<String>,
    /// Colour of each category index (missing entries: `PALETTE[k % 10]`).
    pub category_colors: Vec<RGBColor>,
}

impl Path3 {
    /// A one-colour path.
    pub fn new(name: impl Into<String>, points: Vec<[f64; 3]>) -> Self {
        Path3 {
            name: name.into(),
            points,
            ..Path3::default()
        }
    }

    /// A path whose segments are coloured by the category of their first point.
    pub fn categorised(
        name: impl Into<String>,
        points: Vec<[f64; 3]>,
        categories: Vec<usize>,
        category_names: Vec<String>,
    ) -> Self {
        Path3 {
            name: name.into(),
            points,
            color: None,
            categories: Some(categories),
            category_names,
            category_colors: Vec::new(),
        }
    }
}

/// Register a TrueType font as `sans-serif` (once per process; the outcome,
/// success or the error, is remembered).
pub fn ensure_font() -> Result<(), PlotError> {
    static DONE: OnceLock<Result<(), PlotError>> = OnceLock::new();
    DONE.get_or_init(register_first_font).clone()
}

fn register_first_font() -> Result<(), PlotError> {
    let mut candidates: Vec<PathBuf> = Vec::new();
    if let Some(p) = std::env::var_os("COREG_FONT") {
        candidates.push(PathBuf::from(p));
    }
    candidates.extend(FONT_PATHS.iter().map(PathBuf::from));
    register_from(&candidates)
}

/// Register the first readable, valid font of `candidates`. If none is, the
/// error is [`PlotError::BadFont`] for the first file that exists but is no
/// font, or [`PlotError::NoFont`] if none exists.
fn register_from(candidates: &[PathBuf]) -> Result<(), PlotError> {
    let mut bad: Option<PlotError> = None;
    for path in candidates {
        let Ok(bytes) = std::fs::read(path) else {
            continue;
        };
        // plotters keeps fonts for the whole process and needs 'static bytes;
        // a rejected file is leaked too (at most a few, once per process).
        let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
        match plotters::style::register_font(FONT, FontStyle::Normal, bytes) {
            Ok(()) => return Ok(()),
            Err(_) => {
                bad.get_or_insert(PlotError::BadFont {
                    path: path.clone(),
                    reason: "not a TrueType/OpenType font".into(),
                });
            }
        }
    }
    Err(bad.unwrap_or(PlotError::NoFont {
        tried: candidates.to_vec(),
    }))
}

fn check_size(path: &Path, (w, h): (u32, u32)) -> Result<(), PlotError> {
    if w == 0 || h == 0 || w > MAX_SIDE || h > MAX_SIDE {
        return Err(PlotError::Invalid {
            path: path.to_path_buf(),
            reason: format!("image size {w}x{h} must be between 1 and {MAX_SIDE} pixels per side"),
        });
    }
    Ok(())
}

fn draw_err(path: &Path, e: impl std::fmt::Display) -> PlotError {
    PlotError::Draw {
        path: path.to_path_buf(),
        reason: e.to_string(),
    }
}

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

fn check_buffer(label: &Path, buf: &[u8], size: (u32, u32)) -> Result<(), PlotError> {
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
fn tick(v: &f64) -> String {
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
fn finite_runs<P: Copy>(points: &[P], ok: impl Fn(&P) -> bool) -> Vec<Vec<P>> {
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

/// Save 3D paths, with `markers` (e.g. waypoints) as black dots, as one PNG
/// of `size` pixels. Axes share one scale (a cube around the data), so the
/// geometry of the path is not distorted; z (up in ENU) is drawn vertically.
pub fn save_paths_3d(
    path: &Path,
    title: &str,
    paths: &[Path3],
    markers: &[[f64; 3]],
    size: (u32, u32),
) -> Result<(), PlotError> {
    check_size(path, size)?;
    check_paths(path, paths)?;
    ensure_font()?;
    let root = BitMapBackend::new(path, size).into_drawing_area();
    draw_paths_3d(&root, title, paths, markers, path)?;
    root.present().map_err(|e| draw_err(path, e))
}

/// [`save_paths_3d`] into an RGB buffer of `3 * width * height` bytes.
pub fn render_paths_3d(
    buf: &mut [u8],
    size: (u32, u32),
    title: &str,
    paths: &[Path3],
    markers: &[[f64; 3]],
) -> Result<(), PlotError> {
    let label = Path::new("<memory>");
    check_buffer(label, buf, size)?;
    check_paths(label, paths)?;
    ensure_font()?;
    let root = BitMapBackend::with_buffer(buf, size).into_drawing_area();
    draw_paths_3d(&root, title, paths, markers, label)?;
    root.present().map_err(|e| draw_err(label, e))
}

fn check_paths(path: &Path, paths: &[Path3]) -> Result<(), PlotError> {
    for p in paths {
        if let Some(c) = &p.categories {
            if c.len() != p.points.len() {
                return Err(PlotError::Invalid {
                    path: path.to_path_buf(),
                    reason: format!(
                        "path '{}' has {} points but {} categories",
                        p.name,
                        p.points.len(),
                        c.len()
                    ),
                });
            }
        }
    }
    Ok(())
}

fn finite3(p: &[f64; 3]) -> bool {
    p.iter().all(|v| v.is_finite())
}

/// A cube around all finite points: centre of the bounding box, side the
/// largest extent plus 10 % (1 m without extent).
fn cube(paths: &[Path3], markers: &[[f64; 3]]) -> [(f64, f64); 3] {
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    let all = paths
        .iter()
        .flat_map(|p| p.points.iter())
        .chain(markers.iter());
    for p in all.filter(|p| finite3(p)) {
        for k in 0..3 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    if lo[0] > hi[0] {
        return [(0.0, 1.0); 3];
    }
    let span = (0..3).map(|k| hi[k] - lo[k]).fold(0.0, f64::max);
    let half = if span > 0.0 { 0.55 * span } else { 0.5 };
    let mut out = [(0.0, 0.0); 3];
    for k in 0..3 {
        let c = 0.5 * (lo[k] + hi[k]);
        out[k] = (c - half, c + half);
    }
    out
}

fn draw_paths_3d<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
    paths: &[Path3],
    markers: &[[f64; 3]],
    path: &Path,
) -> Result<(), PlotError> {
    let e = |e| draw_err(path, e);
    root.fill(&WHITE).map_err(e)?;
    let [rx, ry, rz] = cube(paths, markers);
    // plotters' 3D frame (X, Y, Z) is right-handed with Y vertical: plot
    // (x, z, -y) so that ENU z is up and the picture is not mirrored (a plain
    // swap of y and z would be a reflection); the Z axis labels show y = -Z.
    let to = |p: &[f64; 3]| (p[0], p[2], -p[1]);
    let neg_tick = |v: &f64| tick(&-v);
    let mut builder = ChartBuilder::on(root);
    builder.margin(20);
    if !title.is_empty() {
        builder.caption(title, (FONT, 20));
    }
    let mut chart = builder
        .build_cartesian_3d(rx.0..rx.1, rz.0..rz.1, -ry.1..-ry.0)
        .map_err(e)?;
    chart.with_projection(|mut pb| {
        pb.yaw = 0.6;
        pb.pitch = 0.35;
        pb.scale = 0.85;
        pb.into_matrix()
    });
    chart
        .configure_axes()
        .light_grid_style(BLACK.mix(0.08))
        .max_light_lines(4)
        .label_style((FONT, 12))
        .x_formatter(&tick)
        .y_formatter(&tick)
        .z_formatter(&neg_tick)
        .draw()
        .map_err(e)?;
    // Axis names beside the edges that carry the tick labels (with this
    // projection: x along the front-left edge at Y = min, Z = max; y along
    // the front-right edge at X = max; z up the left edge at X = min,
    // Z = max), pushed outwards past the tick labels. Plot coordinates.
    let (zl, zh) = (-ry.1, -ry.0);
    let mid = |a: (f64, f64)| 0.5 * (a.0 + a.1);
    let out = |a: (f64, f64), f: f64| mid(a) + f * 0.5 * (a.1 - a.0);
    let style = TextStyle::from((FONT, 15).into_font()).color(&BLACK);
    for (text, at) in [
        ("x (m)", (mid(rx), rz.0, out((zl, zh), 1.7))),
        ("y (m)", (out(rx, 1.4), rz.0, mid((zl, zh)))),
        ("z (m)", (rx.0, out(rz, 1.12), zh)),
    ] {
        chart
            .draw_series(std::iter::once(Text::new(text, at, style.clone())))
            .map_err(e)?;
    }

    let mut named = false;
    for (k, p) in paths.iter().enumerate() {
        match &p.categories {
            None => {
                let color = p.color.unwrap_or(PALETTE[k % PALETTE.len()]);
                let runs = finite_runs(&p.points, finite3);
                let mut first = true;
                for run in &runs {
                    let anno = chart
                        .draw_series(LineSeries::new(run.iter().map(to), color.stroke_width(2)))
                        .map_err(e)?;
                    if first && !p.name.is_empty() {
                        anno.label(p.name.clone()).legend(move |(x, y)| {
                            PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
                        });
                        named = true;
                    }
                    first = false;
                }
            }
            Some(cats) => {
                let cat_color = |c: usize| {
                    p.category_colors
                        .get(c)
                        .copied()
                        .unwrap_or(PALETTE[c % PALETTE.len()])
                };
                // Runs of equal category; each run also takes the next point so
                // that consecutive runs join.
                let mut used: Vec<usize> = Vec::new();
                let n = p.points.len();
                let mut i = 0;
                while i + 1 < n {
                    let c = cats[i];
                    let mut j = i;
                    while j + 1 < n && cats[j] == c {
                        j += 1;
                    }
                    // Segments i..j (points i..=j) have category c.
                    let color = cat_color(c);
                    for run in finite_runs(&p.points[i..=j], finite3) {
                        chart
                            .draw_series(LineSeries::new(run.iter().map(to), color.stroke_width(2)))
                            .map_err(e)?;
                    }
                    if !used.contains(&c) {
                        used.push(c);
                    }
                    i = j;
                }
                used.sort_unstable();
                for c in used {
                    let color = cat_color(c);
                    let name = p
                        .category_names
                        .get(c)
                        .cloned()
                        .unwrap_or_else(|| format!("{} [{c}]", p.name));
                    chart
                        .draw_series(std::iter::empty::<PathElement<(f64, f64, f64)>>())
                        .map_err(e)?
                        .label(name)
                        .legend(move |(x, y)| {
                            PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
                        });
                    named = true;
                }
            }
        }
    }
    let marks: Vec<_> = markers.iter().filter(|m| finite3(m)).map(to).collect();
    if !marks.is_empty() {
        chart
            .draw_series(marks.iter().map(|&m| Circle::new(m, 4, BLACK.filled())))
            .map_err(e)?
            .label("waypoints")
            .legend(|(x, y)| Circle::new((x + 10, y), 4, BLACK.filled()));
        named = true;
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

#[cfg(test)]
mod tests {
    use super::*;

    const W: u32 = 480;
    const H: u32 = 320;

    fn sine(n: usize, f: f64) -> Vec<(f64, f64)> {
        (0..n)
            .map(|i| {
                let t = i as f64 * 0.01;
                (t, (f * t).sin())
            })
            .collect()
    }

    /// Number of pixels that are not white, and whether `color` occurs.
    fn count(buf: &[u8], color: RGBColor) -> (usize, bool) {
        let mut ink = 0;
        let mut found = false;
        for px in buf.chunks_exact(3) {
            if px != [255, 255, 255] {
                ink += 1;
            }
            found |= px == [color.0, color.1, color.2];
        }
        (ink, found)
    }

    /// Width and height from a PNG's signature and IHDR chunk.
    fn png_size(bytes: &[u8]) -> Option<(u32, u32)> {
        const SIG: [u8; 8] = [0x89, b'P', b'N', b'G', b'\r', b'\n', 0x1a, b'\n'];
        if bytes.len() < 24 || bytes[..8] != SIG || &bytes[12..16] != b"IHDR" {
            return None;
        }
        let w = u32::from_be_bytes(bytes[16..20].try_into().ok()?);
        let h = u32::from_be_bytes(bytes[20..24].try_into().ok()?);
        Some((w, h))
    }

    fn tmp(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("coreg-plot-test-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        dir.join(name)
    }

    fn demo_panels() -> Vec<Panel> {
        let mut gap = sine(200, 3.0);
        gap[50].1 = f64::NAN;
        gap[120].0 = f64::INFINITY;
        vec![
            Panel::new("Roll response", "t (s)", "phi (rad)")
                .with(Series::line("1 kHz", sine(300, 2.0)))
                .with(Series::line("50 Hz (gaps)", gap))
                .with(Series::points("samples", sine(30, 1.0)).with_color(RGBColor(0, 0, 0))),
            Panel {
                log_x: true,
                log_y: true,
                ..Panel::new("CSE vs rate", "rate (Hz)", "CSE")
            }
            .with(Series::line(
                "CSE",
                vec![
                    (0.0, 1.0),
                    (1.0, 3.0),
                    (10.0, 2.0),
                    (100.0, -1.0),
                    (1000.0, 0.5),
                ],
            )),
            Panel::new("Empty", "x", "y").with(Series::line("nothing", vec![])),
        ]
    }

    #[test]
    fn panels_render_lines_and_text_into_a_buffer() {
        let mut buf = vec![0u8; (3 * W * H) as usize];
        render_panels(&mut buf, (W, H), &demo_panels(), 2).unwrap();
        let (ink, blue) = count(&buf, PALETTE[0]);
        let (_, orange) = count(&buf, PALETTE[1]);
        // Axes, text and three series: a few percent of the image is inked,
        // and the first two palette colours appear exactly (line centres).
        assert!(ink > 2_000, "only {ink} non-white pixels");
        assert!(
            ink < (W * H) as usize / 2,
            "{ink} non-white pixels: background missing?"
        );
        assert!(
            blue && orange,
            "palette colours missing: blue {blue}, orange {orange}"
        );
        // A blank white image gives no ink: the counter is not trivially true.
        let white = vec![255u8; (3 * W * H) as usize];
        assert_eq!(count(&white, PALETTE[0]), (0, false));
    }

    #[test]
    fn save_panels_writes_a_png_of_the_requested_size() {
        let path = tmp("panels.png");
        save_panels(&path, &demo_panels(), 2, (W, H)).unwrap();
        let bytes = std::fs::read(&path).unwrap();
        assert_eq!(png_size(&bytes), Some((W, H)));
        assert!(
            bytes.len() > 2_000,
            "PNG of {} bytes is suspiciously small",
            bytes.len()
        );
    }

    #[test]
    fn degenerate_input_is_drawn_or_reported_not_panicking() {
        let mut buf = vec![0u8; (3 * W * H) as usize];
        // No panels: a white image.
        render_panels(&mut buf, (W, H), &[], 3).unwrap();
        assert_eq!(count(&buf, PALETTE[0]).0, 0);
        // Only unusable points, a constant series, a log axis with no positive data.
        let panels = [
            Panel::new("nan", "x", "y").with(Series::line(
                "nan",
                vec![(f64::NAN, 1.0), (1.0, f64::INFINITY)],
            )),
            Panel::new("flat", "x", "y").with(Series::points("flat", vec![(2.0, 2.0), (2.0, 2.0)])),
            Panel {
                log_y: true,
                ..Panel::new("log", "x", "y")
            }
            .with(Series::line("neg", vec![(0.0, -1.0), (1.0, 0.0)])),
        ];
        render_panels(&mut buf, (W, H), &panels, 5).unwrap();
        assert!(count(&buf, PALETTE[0]).0 > 0);
        // Bad arguments are errors that say what was wrong.
        let err = render_panels(&mut buf, (W, H), &panels, 0).unwrap_err();
        assert!(err.to_string().contains("columns"), "{err}");
        let err = render_panels(&mut buf, (W + 1, H), &panels, 1).unwrap_err();
        assert!(err.to_string().contains("buffer"), "{err}");
        let err = save_panels(&tmp("zero.png"), &panels, 1, (0, 10)).unwrap_err();
        assert!(err.to_string().contains("image size"), "{err}");
        let err =
            save_panels(Path::new("/nonexistent-dir/x/y.png"), &panels, 1, (W, H)).unwrap_err();
        assert!(matches!(err, PlotError::Draw { .. }), "{err}");
    }

    fn helix(n: usize) -> Vec<[f64; 3]> {
        (0..n)
            .map(|i| {
                let s = i as f64 / n as f64;
                [2.0 * s, (6.0 * s).sin(), 1.0 + s]
            })
            .collect()
    }

    #[test]
    fn paths_3d_render_and_save() {
        let pts = helix(300);
        let cats: Vec<usize> = (0..300)
            .map(|i| usize::from((i / 50) % 2 == 1) + 2)
            .collect();
        let mut with_nan = helix(100);
        with_nan[40] = [f64::NAN, 0.0, 0.0];
        let paths = [
            Path3::new("reference", vec![[0.0, 0.0, 1.0], [2.0, 0.0, 2.0]])
                .with_color_for_test(RGBColor(0, 0, 0)),
            Path3::categorised(
                "flight",
                pts,
                cats,
                vec![
                    String::new(),
                    String::new(),
                    "linear".into(),
                    "blend".into(),
                ],
            ),
            Path3 {
                color: Some(RGBColor(148, 103, 189)),
                ..Path3::new("gappy", with_nan)
            },
            Path3::new("empty", vec![]),
        ];
        let markers = [[0.0, 0.0, 1.0], [2.0, 0.0, 2.0], [f64::NAN, 0.0, 0.0]];
        let mut buf = vec![0u8; (3 * W * H) as usize];
        render_paths_3d(&mut buf, (W, H), "Fig. 3.3-like path", &paths, &markers).unwrap();
        let (ink, _) = count(&buf, PALETTE[0]);
        assert!(ink > 2_000, "only {ink} non-white pixels");
        // Both categories' colours are drawn.
        assert!(
            count(&buf, PALETTE[2]).1 && count(&buf, PALETTE[3]).1,
            "category colours missing"
        );

        let path = tmp("paths3d.png");
        save_paths_3d(&path, "Fig. 3.3-like path", &paths, &markers, (W, H)).unwrap();
        assert_eq!(png_size(&std::fs::read(&path).unwrap()), Some((W, H)));

        // Category list of the wrong length.
        let bad = [Path3::categorised("bad", helix(5), vec![0; 4], vec![])];
        let err = render_paths_3d(&mut buf, (W, H), "", &bad, &[]).unwrap_err();
        assert!(
            err.to_string().contains("5 points but 4 categories"),
            "{err}"
        );
        // Nothing at all.
        render_paths_3d(&mut buf, (W, H), "", &[], &[]).unwrap();
    }

    impl Path3 {
        fn with_color_for_test(mut self, c: RGBColor) -> Self {
            self.color = Some(c);
            self
        }
    }

    #[test]
    fn missing_or_invalid_fonts_are_reported() {
        let none = [PathBuf::from("/nonexistent/font.ttf")];
        let err = register_from(&none).unwrap_err();
        assert!(matches!(err, PlotError::NoFont { .. }));
        assert!(err.to_string().contains("fonts-dejavu-core"), "{err}");
        let junk = tmp("not-a-font.ttf");
        std::fs::write(&junk, b"definitely not a font").unwrap();
        let err = register_from(std::slice::from_ref(&junk)).unwrap_err();
        assert!(matches!(err, PlotError::BadFont { .. }), "{err}");
        assert!(err.to_string().contains("not-a-font.ttf"), "{err}");
    }

    #[test]
    fn tick_labels_are_compact() {
        assert_eq!(tick(&0.0), "0");
        assert_eq!(tick(&0.5), "0.5");
        assert_eq!(tick(&2.0), "2");
        assert_eq!(tick(&-0.125), "-0.125");
        assert_eq!(tick(&1000.0), "1000");
        assert_eq!(tick(&1e-3), "1e-3");
        assert_eq!(tick(&25000.0), "2.5e4");
    }
}
