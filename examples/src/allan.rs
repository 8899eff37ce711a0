//! The `allan` program's logic: the noise of a still recording as an Allan deviation
//! table, a [`NoiseModel`] JSON and a log-log SVG.

use clap::Parser;
use nalgebra::Vector3;
use plotters::prelude::*;
use twelve_pos::{io, noise::NoiseModel};

/// Noise of a still sensor: overlapping Allan deviation per axis with confidence
/// intervals, and the fitted white noise N (units/sqrt(Hz)), bias instability B (units)
/// and rate random walk K (units/sqrt(s)).
#[derive(Debug, Parser)]
#[command(name = "allan", version, allow_negative_numbers = true)]
pub struct Args {
    /// A still recording: a log in any layout `calibrate --log` reads, or static samples
    /// `position,ax,ay,az` of one position (then --rate is required).
    #[arg(long)]
    pub input: String,
    /// How the log is laid out (a static file's rate: --rate).
    #[command(flatten)]
    pub layout: crate::log_args::LogArgs,
    /// A calibration JSON: also print the white noise in ug/sqrt(Hz).
    #[arg(long)]
    pub calibration: Option<String>,
    /// Write the noise model JSON here (for `calibrate --noise`).
    #[arg(long)]
    pub output: Option<String>,
    /// Write the log-log plot (SVG) here.
    #[arg(long)]
    pub plot: Option<String>,
    /// Analyse a recording whose mean moves (refused otherwise as not still), and print
    /// the ug/sqrt(Hz) of a --calibration whose corrected mean is not 1 g.
    #[arg(long)]
    pub force: bool,
}

/// Still samples (sensor units) and their rate (Hz).
type Still = (Vec<Vector3<f64>>, f64);

/// Reads the still samples and their rate.
fn read(a: &Args) -> Result<Still, Box<dyn std::error::Error>> {
    let text = io::read_text(&a.input)?;
    if io::is_static_samples(&text) {
        let by = io::parse_static_by_number(text.as_bytes(), &a.input)?;
        if by.len() != 1 {
            return Err(format!(
                "{}: {} positions; a noise recording is one still position",
                a.input,
                by.len()
            )
            .into());
        }
        let rate = a
            .layout
            .rate
            .ok_or_else(|| format!("{}: a static file has no times: give --rate HZ", a.input))?;
        return Ok((
            by.into_iter().next().map(|(_, s)| s).unwrap_or_default(),
            rate,
        ));
    }
    let log = io::parse_log(text.as_bytes(), &a.input, &a.layout.format()?)?;
    if log.t.len() < 2 {
        return Err(format!("{}: one sample", a.input).into());
    }
    // The mean rate over the whole log: written times are rounded, their span is not.
    // (A --rate that disagrees with a time column is refused by the reader.)
    let rate = (log.t.len() - 1) as f64 / (log.t[log.t.len() - 1] - log.t[0]);
    Ok((log.samples, rate))
}

/// The table: one line per cluster time.
pub fn table(noise: &NoiseModel) -> String {
    let mut out = String::from(
        "tau_s      | x: adev [68.3 % interval]          | y                                  | z\n",
    );
    for p in &noise.points {
        out.push_str(&format!("{:10.4} |", p.tau_s));
        for k in 0..3 {
            out.push_str(&format!(
                " {:.4e} [{:.3e}, {:.3e}] |",
                p.deviation[k], p.low[k], p.high[k]
            ));
        }
        out.pop();
        out.push('\n');
    }
    for (k, axis) in ["x", "y", "z"].iter().enumerate() {
        let walk = match (noise.random_walk[k], noise.random_walk_se[k]) {
            (Some(v), Some(se)) => format!("K {v:.4e} +- {se:.1e} units/sqrt(s)"),
            _ => format!(
                "K not resolved, below {:.2e} units/sqrt(s)",
                noise.random_walk_bound[k].unwrap_or(f64::NAN)
            ),
        };
        out.push_str(&format!(
            "{axis}: N {:.4e} +- {:.1e} units/sqrt(Hz), B {:.4e} +- {:.1e} units (minimum at {:.4} s), {walk}; IEEE 952 tangents N {:.4e}, K {:.4e}\n",
            noise.white_noise_density[k],
            noise.white_noise_density_se[k],
            noise.bias_instability[k],
            noise.bias_instability_se[k],
            noise.bias_instability_tau_s[k],
            noise.white_noise_tangent[k],
            noise.random_walk_tangent[k],
        ));
    }
    out
}

/// Runs the analysis; the table goes to `out`.
///
/// # Errors
/// Reader and analysis errors, naming the file.
pub fn run(a: &Args, out: &mut dyn std::io::Write) -> Result<(), Box<dyn std::error::Error>> {
    let outs: Vec<(&str, &str)> = [("--output", &a.output), ("--plot", &a.plot)]
        .into_iter()
        .filter_map(|(o, p)| p.as_deref().map(|p| (o, p)))
        .collect();
    let ins: Vec<&str> = std::iter::once(a.input.as_str())
        .chain(a.calibration.as_deref())
        .collect();
    crate::outputs::check(&outs, &ins, &[])?;
    let (samples, rate) = read(a)?;
    // Before the analysis: a calibration that does not fit fails fast.
    let calibration = match &a.calibration {
        Some(c) => {
            let model = io::read_calibration_json(c)?
                .model()
                .map_err(|e| format!("{c}: {e}"))?;
            // The calibration must be of this sensor in these units: its correction of the
            // recording's mean reads 1 g. Another unit's (or a g-unit calibration of a
            // counts recording) would print millions of ug/sqrt(Hz).
            let mean = samples.iter().sum::<Vector3<f64>>() / samples.len() as f64;
            let g = model.correct(&mean).norm();
            if !(0.9..=1.1).contains(&g) && !a.force {
                return Err(format!(
                    "--calibration {c}: corrects the recording's mean to {g:.4} g, not 1 g: a calibration of another sensor, or of other units (counts vs m/s^2); use the calibration of this recording's sensor, or --force"
                )
                .into());
            }
            Some((c, model))
        }
        None => None,
    };
    let noise = twelve_pos::noise::characterise_with(&samples, rate, None, !a.force).map_err(
        |e| match e {
            e @ twelve_pos::Error::NotStill { .. } => format!("{}: {e} (or --force)", a.input),
            e => format!("{}: {e}", a.input),
        },
    )?;
    writeln!(
        out,
        "{}: {} samples at {rate} Hz ({:.1} s)",
        a.input,
        samples.len(),
        samples.len() as f64 / rate
    )?;
    write!(out, "{}", table(&noise))?;
    if let Some((c, model)) = &calibration {
        let ug = noise.white_noise_ug(model);
        writeln!(
            out,
            "white noise once calibrated ({c}): {:.2} {:.2} {:.2} ug/sqrt(Hz)",
            ug.x, ug.y, ug.z
        )?;
    }
    if let Some(path) = &a.output {
        let text = serde_json::to_string_pretty(&noise)?;
        twelve_pos::io::write_file(path, text + "\n")?;
        writeln!(out, "wrote {path}")?;
    }
    if let Some(path) = &a.plot {
        plot(path, &noise, &a.input)?;
        writeln!(out, "wrote {path}")?;
    }
    Ok(())
}

/// The log-log plot: points with their intervals per axis, and the fitted slopes
/// (-1/2 white noise, 0 bias instability, +1/2 rate random walk) of the x axis.
pub fn plot(
    path: &str,
    noise: &NoiseModel,
    source: &str,
) -> Result<(), Box<dyn std::error::Error>> {
    // Drawn in memory, then written whole: a failure keeps the previous file.
    let mut svg = String::new();
    draw_plot(&mut svg, noise, source).map_err(|e| format!("--plot {path}: {e}"))?;
    twelve_pos::io::write_file(path, svg)?;
    Ok(())
}

fn draw_plot(
    svg: &mut String,
    noise: &NoiseModel,
    source: &str,
) -> Result<(), Box<dyn std::error::Error>> {
    let colors = [
        RGBColor(31, 119, 180),
        RGBColor(44, 160, 44),
        RGBColor(214, 39, 40),
    ];
    let taus: Vec<f64> = noise.points.iter().map(|p| p.tau_s).collect();
    let (Some(first), Some(last)) = (taus.first(), taus.last()) else {
        return Err("nothing to plot: no cluster times".into());
    };
    let (t0, t1) = (first * 0.7, last * 1.4);
    let lows = noise.points.iter().flat_map(|p| p.low).filter(|v| *v > 0.0);
    let highs = noise
        .points
        .iter()
        .flat_map(|p| p.high)
        .filter(|v| v.is_finite());
    let y0 = lows.fold(f64::INFINITY, f64::min) * 0.5;
    let y1 = highs.fold(0.0, f64::max) * 2.0;
    // A log axis needs a positive, finite, non-empty range (the analysis refuses constant
    // axes; this keeps a hand-built model from drawing an unbounded plot).
    if !(y0 > 0.0 && y1 > y0 && y1.is_finite() && t0 > 0.0 && t1 > t0 && t1.is_finite()) {
        return Err(format!(
            "nothing to plot: the deviations span [{y0:e}, {y1:e}] over tau [{t0:e}, {t1:e}] s"
        )
        .into());
    }
    let root = SVGBackend::with_string(svg, (1000, 700)).into_drawing_area();
    root.fill(&WHITE)?;
    let mut chart = ChartBuilder::on(&root)
        .caption(
            format!("Overlapping Allan deviation: {source}"),
            ("sans-serif", 22),
        )
        .margin(15)
        .x_label_area_size(50)
        .y_label_area_size(90)
        .build_cartesian_2d((t0..t1).log_scale(), (y0..y1).log_scale())?;
    chart
        .configure_mesh()
        .x_desc("cluster time tau (s)")
        .y_desc("Allan deviation (sensor units)")
        .y_label_formatter(&|v| format!("{v:.1e}"))
        .draw()?;
    for (k, axis) in ["x", "y", "z"].iter().enumerate() {
        let c = colors[k];
        chart
            .draw_series(noise.points.iter().map(|p| {
                ErrorBar::new_vertical(
                    p.tau_s,
                    p.low[k].max(y0),
                    p.deviation[k],
                    p.high[k].min(y1),
                    c.filled(),
                    6,
                )
            }))?
            .label(format!("{axis} (68.3 % intervals)"))
            .legend(move |(x, y)| Circle::new((x + 10, y), 4, c.filled()));
    }
    // The fitted terms of x as lines over the whole range.
    let n = noise.white_noise_density[0];
    let b = noise.bias_instability[0] * twelve_pos::noise::FLICKER_FLOOR;
    let kk = noise.random_walk[0].unwrap_or(0.0);
    let grid: Vec<f64> = (0..=60)
        .map(|i| t0 * (t1 / t0).powf(i as f64 / 60.0))
        .collect();
    let gray = RGBColor(90, 90, 90);
    type Curve = Box<dyn Fn(f64) -> f64>;
    let lines: [(String, Curve); 3] = [
        (
            format!("x, slope -1/2: N = {n:.3e} /sqrt(Hz)"),
            Box::new(move |t: f64| n / t.sqrt()),
        ),
        (
            format!("x, slope 0: 0.664 B, B = {:.3e}", noise.bias_instability[0]),
            Box::new(move |_| b),
        ),
        (
            format!("x, slope +1/2: K = {kk:.3e} /sqrt(s)"),
            Box::new(move |t: f64| kk * (t / 3.0).sqrt()),
        ),
    ];
    for (k, (label, f)) in lines.into_iter().enumerate() {
        let style = ShapeStyle::from(gray).stroke_width(1 + k as u32);
        let pts: Vec<(f64, f64)> = grid
            .iter()
            .map(|&t| (t, f(t)))
            .filter(|&(_, v)| v > y0 && v < y1)
            .collect();
        if pts.is_empty() {
            continue;
        }
        chart
            .draw_series(LineSeries::new(pts, style))?
            .label(label)
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], style));
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .position(SeriesLabelPosition::UpperRight)
        .draw()?;
    root.present()?;
    Ok(())
}
