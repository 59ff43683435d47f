use super::panels::tick;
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
    let err = save_panels(Path::new("/nonexistent-dir/x/y.png"), &panels, 1, (W, H)).unwrap_err();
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
