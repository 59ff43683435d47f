//! 3D paths in one cube-scaled view, with markers.

use super::panels::{check_buffer, finite_runs, tick};
use super::*;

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
