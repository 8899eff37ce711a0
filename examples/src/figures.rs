//! SVG figures (plotters) for the `paper` example: every chart has a title, axis labels
//! with units, and a legend.

use plotters::prelude::*;

/// One line (or marker set) of a chart.
#[derive(Debug, Clone)]
pub struct Series {
    /// Legend text.
    pub label: String,
    /// Points (x, y).
    pub points: Vec<(f64, f64)>,
    /// Colour.
    pub color: RGBColor,
    /// Draw markers instead of a line.
    pub markers: bool,
}

/// One panel: title, axis labels and series.
#[derive(Debug, Clone)]
pub struct Panel {
    /// Panel title.
    pub title: String,
    /// x-axis label with unit.
    pub x_label: String,
    /// y-axis label with unit.
    pub y_label: String,
    /// The data.
    pub series: Vec<Series>,
}

fn bounds(panel: &Panel) -> ((f64, f64), (f64, f64)) {
    let pts = panel.series.iter().flat_map(|s| s.points.iter());
    let (mut x0, mut x1, mut y0, mut y1) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    for &(x, y) in pts {
        x0 = x0.min(x);
        x1 = x1.max(x);
        y0 = y0.min(y);
        y1 = y1.max(y);
    }
    let d = |a: f64, b: f64| (b - a).abs().max(1e-9);
    let (dx, dy) = (d(x0, x1), d(y0, y1));
    // Headroom above the data for the legend box.
    (
        (x0 - 0.04 * dx, x1 + 0.04 * dx),
        (y0 - 0.08 * dy, y1 + 0.45 * dy),
    )
}

/// Writes `panels` stacked vertically into an SVG file with an overall `title`.
///
/// # Errors
/// Any plotting or file error, as text.
pub fn write_svg(
    path: &str,
    title: &str,
    panels: &[Panel],
) -> Result<(), Box<dyn std::error::Error>> {
    // Drawn in memory, then written whole: a failure keeps the previous file.
    let mut svg = String::new();
    draw(&mut svg, title, panels)?;
    twelve_pos::io::write_file(path, svg)?;
    Ok(())
}

fn draw(svg: &mut String, title: &str, panels: &[Panel]) -> Result<(), Box<dyn std::error::Error>> {
    let height = 60 + 300 * panels.len() as u32;
    let root = SVGBackend::with_string(svg, (960, height)).into_drawing_area();
    root.fill(&WHITE)?;
    let root = root.titled(title, ("sans-serif", 22))?;
    let areas = root.split_evenly((panels.len(), 1));
    for (area, panel) in areas.iter().zip(panels) {
        let ((x0, x1), (y0, y1)) = bounds(panel);
        let mut chart = ChartBuilder::on(area)
            .caption(&panel.title, ("sans-serif", 16))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(70)
            .build_cartesian_2d(x0..x1, y0..y1)?;
        chart
            .configure_mesh()
            .x_desc(panel.x_label.as_str())
            .y_desc(panel.y_label.as_str())
            // Whole-number ticks (positions, degrees, seconds) without a trailing ".0".
            .x_label_formatter(&|v| {
                if v.fract() == 0.0 {
                    format!("{v:.0}")
                } else {
                    format!("{v}")
                }
            })
            .y_label_formatter(&|v| tick(*v, y1 - y0))
            .draw()?;
        for s in &panel.series {
            let color = s.color;
            if s.markers {
                chart
                    .draw_series(s.points.iter().map(|&p| Circle::new(p, 4, color.filled())))?
                    .label(s.label.as_str())
                    .legend(move |(x, y)| Circle::new((x + 10, y), 4, color.filled()));
            } else {
                chart
                    .draw_series(LineSeries::new(
                        s.points.iter().copied(),
                        color.stroke_width(2),
                    ))?
                    .label(s.label.as_str())
                    .legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
                    });
            }
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .draw()?;
    }
    root.present()?;
    Ok(())
}

/// A y tick with the decimals its axis needs (ten ticks over `span`), and never "-0.0":
/// a tick at zero that the axis arithmetic lands a rounding error below it reads "0".
fn tick(v: f64, span: f64) -> String {
    let step = (span / 10.0).abs();
    let decimals = if step > 0.0 && step.is_finite() {
        (-step.log10()).ceil().max(0.0) as usize
    } else {
        1
    };
    let text = format!("{v:.decimals$}");
    match text.trim_start_matches('-').trim_matches(['0', '.']) {
        "" => format!("{:.decimals$}", 0.0),
        _ => text,
    }
}
