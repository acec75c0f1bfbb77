//! PNG plots of a run's series against strain: `D.png`, `theta.png`, `yc.png`;
//! and `shape.png`, the particle's section by the shear plane through its centre.
//!
//! Text (titles, tick labels, axis names) needs a TrueType font, read once at
//! run time from `SOFTBEAD_PLOT_FONT` or else Debian's DejaVu Sans
//! ([`DEFAULT_FONT`], package fonts-dejavu-core). Without a readable font the
//! plots are drawn all the same, without text. Each file is drawn to a
//! temporary name and renamed, so a viewer never sees half a picture.

use plotters::chart::MeshStyle;
use plotters::prelude::*;
use softbead::run::SeriesRow;
use std::path::Path;
use std::sync::OnceLock;

/// The font used when `SOFTBEAD_PLOT_FONT` is not set.
pub const DEFAULT_FONT: &str = "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf";

/// Size of every plot (pixels).
pub const WIDTH: u32 = 900;
pub const HEIGHT: u32 = 560;
/// The family name the font is registered under.
pub const FAMILY: &str = "sans-serif";

/// Registers the font once; whether plots can carry text.
pub fn have_font() -> bool {
    static HAVE: OnceLock<bool> = OnceLock::new();
    *HAVE.get_or_init(|| {
        let path = std::env::var_os("SOFTBEAD_PLOT_FONT")
            .map(std::path::PathBuf::from)
            .unwrap_or_else(|| DEFAULT_FONT.into());
        let Ok(bytes) = std::fs::read(path) else {
            return false;
        };
        // plotters keeps fonts for the whole process: leak the bytes once.
        let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
        plotters::style::register_font(FAMILY, FontStyle::Normal, bytes).is_ok()
    })
}

/// One plot: a quantity against strain.
struct Plot<'a> {
    file: &'a str,
    title: &'a str,
    y_desc: &'a str,
    value: fn(&SeriesRow) -> f64,
}

const PLOTS: [Plot<'static>; 3] = [
    Plot {
        file: "D.png",
        title: "Deformation D = (L - B)/(L + B)",
        y_desc: "D",
        value: |r| r.deformation,
    },
    Plot {
        file: "theta.png",
        title: "Orientation of the major axis from the flow direction",
        y_desc: "theta [deg]",
        value: |r| r.theta_deg,
    },
    Plot {
        file: "yc.png",
        title: "Height of the particle centre",
        y_desc: "y_c / H",
        value: |r| r.y_c_over_h,
    },
];

/// Draws the three plots into `dir` from `rows` (nothing to draw for no rows).
pub fn write_plots(dir: &Path, rows: &[SeriesRow]) -> Result<(), String> {
    if rows.is_empty() {
        return Ok(());
    }
    let text = have_font();
    for plot in &PLOTS {
        let points: Vec<(f64, f64)> = rows
            .iter()
            .map(|r| (r.strain, (plot.value)(r)))
            .filter(|(x, y)| x.is_finite() && y.is_finite())
            .collect();
        let target = dir.join(plot.file);
        let partial = dir.join(partial_name(plot.file));
        draw(&partial, plot, &points, text)
            .map_err(|e| format!("cannot draw {}: {e}", target.display()))?;
        std::fs::rename(&partial, &target)
            .map_err(|e| format!("cannot write {}: {e}", target.display()))?;
    }
    Ok(())
}

/// The particle's section by the plane `z = z_c` (segments in `(x, y)`, see
/// `softbead::analysis::shape::cross_section`) between the walls `y = ±H/2`,
/// drawn to `shape.png` with equal scales on both axes; `caption` says when.
pub fn write_shape(
    dir: &Path,
    segments: &[[[f64; 2]; 2]],
    height: f64,
    caption: &str,
) -> Result<(), String> {
    if segments.is_empty() {
        return Ok(());
    }
    let target = dir.join(SHAPE_FILE);
    let partial = dir.join(partial_name(SHAPE_FILE));
    draw_shape(&partial, segments, height, caption, have_font())
        .map_err(|e| format!("cannot draw {}: {e}", target.display()))?;
    std::fs::rename(&partial, &target)
        .map_err(|e| format!("cannot write {}: {e}", target.display()))
}

/// [`write_shape`] of the section of the particle surface `surface` (six-node
/// triangles) by the shear plane `z = z_c`, captioned with `strain`.
pub fn write_particle_section(
    dir: &Path,
    surface: &[[softbead::mesh::Point; 6]],
    z_c: f64,
    height: f64,
    strain: f64,
) -> Result<(), String> {
    let section = softbead::analysis::shape::cross_section(surface, z_c);
    let caption = format!("Particle section in the shear plane z = z_c, strain {strain:.2}");
    write_shape(dir, &section, height, &caption)
}

/// The axes' tick labels and descriptions `x_desc`, `y_desc` in [`FAMILY`], or no
/// tick labels at all when no font is available (`text` false).
pub fn label_axes<X: Ranged, Y: Ranged, DB: DrawingBackend>(
    mesh: &mut MeshStyle<'_, '_, X, Y, DB>,
    x_desc: &str,
    y_desc: &str,
    text: bool,
) {
    if text {
        mesh.x_desc(x_desc)
            .y_desc(y_desc)
            .label_style((FAMILY, 15))
            .axis_desc_style((FAMILY, 17));
    } else {
        mesh.x_labels(0).y_labels(0);
    }
}

/// The file of [`write_shape`].
pub const SHAPE_FILE: &str = "shape.png";

fn draw_shape(
    path: &Path,
    segments: &[[[f64; 2]; 2]],
    height: f64,
    caption: &str,
    text: bool,
) -> Result<(), Box<dyn std::error::Error>> {
    let root = BitMapBackend::new(path, (WIDTH, HEIGHT)).into_drawing_area();
    root.fill(&WHITE)?;
    let n = (2 * segments.len()) as f64;
    let x_mid = segments.iter().flatten().map(|p| p[0]).sum::<f64>() / n;
    let (label_x, label_y) = if text { (45, 60) } else { (8, 8) };
    // Equal scales: the x range follows the drawing area's aspect.
    let (area_w, area_h) = (
        (WIDTH - 40 - label_y) as f64,
        (HEIGHT - 40 - label_x - if text { 30 } else { 0 }) as f64,
    );
    let y_half = 0.55 * height;
    let x_half = y_half * area_w / area_h;
    let mut builder = ChartBuilder::on(&root);
    builder.margin(20);
    if text {
        builder
            .caption(caption, (FAMILY, 20))
            .x_label_area_size(label_x)
            .y_label_area_size(label_y);
    } else {
        builder
            .x_label_area_size(label_x)
            .y_label_area_size(label_y);
    }
    let mut chart = builder.build_cartesian_2d(x_mid - x_half..x_mid + x_half, -y_half..y_half)?;
    let mut mesh = chart.configure_mesh();
    mesh.disable_mesh();
    label_axes(&mut mesh, "x / R (flow)", "y / R (gradient)", text);
    mesh.draw()?;
    for y in [-0.5 * height, 0.5 * height] {
        chart.draw_series(std::iter::once(PathElement::new(
            vec![(x_mid - x_half, y), (x_mid + x_half, y)],
            ShapeStyle::from(&BLACK).stroke_width(3),
        )))?;
    }
    chart.draw_series(segments.iter().map(|[a, b]| {
        PathElement::new(
            vec![(a[0], a[1]), (b[0], b[1])],
            ShapeStyle::from(&BLUE).stroke_width(3),
        )
    }))?;
    root.present()?;
    Ok(())
}

/// The name a plot is drawn under before it is renamed to `file` (the
/// encoder picks the format from the extension, so `.png` stays last).
pub fn partial_name(file: &str) -> String {
    format!(".{}.partial.png", file.trim_end_matches(".png"))
}

/// A range around `[lo, hi]` with a margin, never empty.
pub fn padded(lo: f64, hi: f64) -> (f64, f64) {
    let span = hi - lo;
    let pad = if span > 1e-12 * hi.abs().max(lo.abs()).max(1e-300) {
        0.05 * span
    } else {
        0.05 * lo.abs().max(1e-6)
    };
    (lo - pad, hi + pad)
}

/// The frame of a chart: a 20-pixel margin, and with `text` the caption `title`
/// at `size` and room for the tick labels (`y_labels` pixels wide); without it,
/// thin label areas only (no font on this machine).
pub fn frame<DB: DrawingBackend>(
    builder: &mut ChartBuilder<'_, '_, DB>,
    text: bool,
    title: &str,
    size: u32,
    y_labels: u32,
) {
    builder.margin(20);
    if text {
        builder
            .caption(title, (FAMILY, size))
            .x_label_area_size(45)
            .y_label_area_size(y_labels);
    } else {
        builder.x_label_area_size(8).y_label_area_size(8);
    }
}

/// [`padded`] around the finite ones of `values`; `(-1, 1)` when there are none.
pub fn range_of(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = values
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
            (lo.min(v), hi.max(v))
        });
    if lo <= hi {
        padded(lo, hi)
    } else {
        (-1.0, 1.0)
    }
}

fn draw(
    path: &Path,
    plot: &Plot<'_>,
    points: &[(f64, f64)],
    text: bool,
) -> Result<(), Box<dyn std::error::Error>> {
    let root = BitMapBackend::new(path, (WIDTH, HEIGHT)).into_drawing_area();
    root.fill(&WHITE)?;
    let x_max = points.iter().map(|p| p.0).fold(0.0, f64::max).max(1e-6);
    let (y_lo, y_hi) = points
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
            (lo.min(p.1), hi.max(p.1))
        });
    let (y_lo, y_hi) = if y_lo <= y_hi {
        padded(y_lo, y_hi)
    } else {
        (-1.0, 1.0)
    };
    let mut builder = ChartBuilder::on(&root);
    frame(&mut builder, text, plot.title, 22, 80);
    let mut chart = builder.build_cartesian_2d(0.0..x_max, y_lo..y_hi)?;
    let mut mesh = chart.configure_mesh();
    label_axes(&mut mesh, "strain", plot.y_desc, text);
    mesh.draw()?;
    chart.draw_series(LineSeries::new(
        points.iter().copied(),
        ShapeStyle::from(&BLUE).stroke_width(2),
    ))?;
    root.present()?;
    Ok(())
}
