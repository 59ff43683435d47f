//! PNG figures (plotters with an ab_glyph font): grids of 2D line/point
//! panels ([`panels`]: time series, sweeps, categories) and 3D paths
//! ([`paths3d`]: flown paths, with differently coloured pieces). A plotting
//! library: it knows series, panels and paths, nothing of what they show.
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

mod panels;
mod paths3d;

#[cfg(test)]
mod tests;

pub use panels::{render_panels, save_panels};
pub use paths3d::{render_paths_3d, save_paths_3d};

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
