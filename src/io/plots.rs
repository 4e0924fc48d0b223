//! Figures as PNG files, drawn with plotters' bitmap back-end. Text uses
//! the embedded DejaVu Sans (`assets/fonts`, its licence beside it), so no
//! system font library is needed and a figure is the same on every machine.
//! Each figure is drawn to a temporary file and renamed into place, so a
//! failed run never leaves half a figure.

use std::path::Path;
use std::sync::OnceLock;

use anyhow::{Context, Result, anyhow};
use plotters::prelude::*;

const FONT: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");

/// Line colours, one per series (colour-blind-safe palette).
const PALETTE: [RGBColor; 9] = [
    RGBColor(0, 0, 0),
    RGBColor(230, 159, 0),
    RGBColor(86, 180, 233),
    RGBColor(0, 158, 115),
    RGBColor(213, 94, 0),
    RGBColor(0, 114, 178),
    RGBColor(204, 121, 167),
    RGBColor(240, 228, 66),
    RGBColor(120, 120, 120),
];

/// The colour of series `i`.
pub fn colour(i: usize) -> RGBColor {
    PALETTE[i % PALETTE.len()]
}

fn register_font() -> Result<()> {
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    let ok = *REGISTERED.get_or_init(|| {
        plotters::style::register_font("sans-serif", FontStyle::Normal, FONT).is_ok()
    });
    if ok {
        Ok(())
    } else {
        Err(anyhow!("the embedded font cannot be read"))
    }
}

/// Draws a `size` PNG at `path` with `draw`, through a temporary file.
pub(crate) fn figure(
    path: &Path,
    size: (u32, u32),
    draw: impl FnOnce(&DrawingArea<BitMapBackend<'_>, plotters::coord::Shift>) -> Result<()>,
) -> Result<()> {
    register_font()?;
    let tmp = path.with_extension("tmp.png");
    {
        let root = BitMapBackend::new(&tmp, size).into_drawing_area();
        root.fill(&WHITE).map_err(|e| anyhow!("{e}"))?;
        draw(&root)?;
        root.present()
            .map_err(|e| anyhow!("{e}"))
            .with_context(|| format!("{}: cannot write", path.display()))?;
    }
    std::fs::rename(&tmp, path).with_context(|| format!("{}: cannot write", path.display()))
}

/// Converts a plotters error.
pub(crate) fn plot_err<E: std::fmt::Display>(e: E) -> anyhow::Error {
    anyhow!("drawing a figure: {e}")
}

/// Box plots of `groups` (one per label) on one axis.
pub(crate) fn box_plots(
    path: &Path,
    caption: &str,
    y_label: &str,
    labels: &[String],
    groups: &[Vec<f64>],
) -> Result<()> {
    let values: Vec<f64> = groups.iter().flatten().copied().collect();
    let lo = values
        .iter()
        .copied()
        .fold(f64::INFINITY, f64::min)
        .min(-0.1);
    let hi = values
        .iter()
        .copied()
        .fold(f64::NEG_INFINITY, f64::max)
        .max(0.1);
    let pad = 0.05 * (hi - lo);
    let (lo, hi) = ((lo - pad) as f32, (hi + pad) as f32);
    figure(path, (1200, 560), |root| {
        let mut chart = ChartBuilder::on(root)
            .caption(caption, ("sans-serif", 22))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d(labels[..].into_segmented(), lo..hi)
            .map_err(plot_err)?;
        chart
            .configure_mesh()
            .y_desc(y_label)
            .x_label_formatter(&|v| match v {
                SegmentValue::Exact(l) | SegmentValue::CenterOf(l) => (*l).clone(),
                SegmentValue::Last => String::new(),
            })
            .light_line_style(WHITE)
            .label_style(("sans-serif", 14))
            .draw()
            .map_err(plot_err)?;
        let quartiles: Vec<Quartiles> = groups.iter().map(|g| Quartiles::new(g)).collect();
        chart
            .draw_series(
                labels
                    .iter()
                    .zip(&quartiles)
                    .enumerate()
                    .map(|(i, (l, q))| {
                        Boxplot::new_vertical(SegmentValue::CenterOf(l), q)
                            .width(40)
                            .whisker_width(0.5)
                            .style(colour(i).stroke_width(2))
                    }),
            )
            .map_err(plot_err)?;
        Ok(())
    })
}

/// One line of a line chart.
pub struct Line<'a> {
    /// Legend text.
    pub label: &'a str,
    /// Points.
    pub points: Vec<(f64, f64)>,
    /// Colour index.
    pub colour: usize,
}

/// Ranges that hold every point, padded by 5 %.
pub fn bounds(
    points: impl Iterator<Item = (f64, f64)>,
) -> (std::ops::Range<f64>, std::ops::Range<f64>) {
    let (mut x0, mut x1, mut y0, mut y1) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    for (x, y) in points {
        x0 = x0.min(x);
        x1 = x1.max(x);
        y0 = y0.min(y);
        y1 = y1.max(y);
    }
    if !x0.is_finite() {
        return (0.0..1.0, 0.0..1.0);
    }
    let px = 0.05 * (x1 - x0).max(1e-3);
    let py = 0.05 * (y1 - y0).max(1e-3);
    (x0 - px..x1 + px, y0 - py..y1 + py)
}

/// A line chart with a legend in `area`; `points` are drawn as dots on top.
pub(crate) fn line_chart<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    caption: &str,
    axes: (&str, &str),
    lines: &[Line<'_>],
    dots: &[Line<'_>],
    range: Option<(std::ops::Range<f64>, std::ops::Range<f64>)>,
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let (xr, yr) = range.unwrap_or_else(|| {
        bounds(
            lines
                .iter()
                .chain(dots)
                .flat_map(|l| l.points.iter().copied()),
        )
    });
    let mut chart = ChartBuilder::on(area)
        .caption(caption, ("sans-serif", 18))
        .margin(10)
        .x_label_area_size(36)
        .y_label_area_size(52)
        .build_cartesian_2d(xr, yr)
        .map_err(plot_err)?;
    chart
        .configure_mesh()
        .x_desc(axes.0)
        .y_desc(axes.1)
        .label_style(("sans-serif", 13))
        .draw()
        .map_err(plot_err)?;
    for line in lines {
        let c = colour(line.colour);
        chart
            .draw_series(LineSeries::new(
                line.points.iter().copied(),
                c.stroke_width(2),
            ))
            .map_err(plot_err)?
            .label(line.label)
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], c.stroke_width(2)));
    }
    for dot in dots {
        let c = colour(dot.colour);
        chart
            .draw_series(dot.points.iter().map(|&p| Circle::new(p, 4, c.filled())))
            .map_err(plot_err)?
            .label(dot.label)
            .legend(move |(x, y)| Circle::new((x + 9, y), 4, c.filled()));
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 13))
        .draw()
        .map_err(plot_err)?;
    Ok(())
}
