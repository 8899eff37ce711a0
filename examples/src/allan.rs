//! The `allan` program's logic: the noise of a still recording as an Allan deviation
//! table, a [`NoiseModel`] JSON and a log-log SVG.

use clap::Parser;
use nalgebra::Vector3;
use plotters::prelude::*;
use twelve_pos::{io, noise::NoiseModel};

/// Noise of a still recording: Allan deviation and a noise model.
///
/// Noise of a still sensor: overlapping Allan deviation per axis with confidence
/// intervals, and the fitted white noise N (units/sqrt(Hz)), bias instability B (units)
/// and rate random walk K (units/sqrt(s)).
#[derive(Debug, Parser)]
#[command(
    name = "allan",
    version,
    allow_negative_numbers = true,
    after_help = "Example: accel-cal allan --input still.csv --output noise.json --plot allan.svg"
)]
pub struct Args {
    /// A still recording: a log, or static samples of one position.
    ///
    /// A still recording: a log in any layout `accel-cal log` reads, or static samples
    /// `position,ax,ay,az` of one position (then --rate is required).
    #[arg(long)]
    pub input: String,
    /// A calibration JSON: also print the white noise in ug/sqrt(Hz).
    #[arg(long)]
    pub calibration: Option<String>,
    /// Write the noise model JSON here (for `accel-cal log --noise`).
    #[arg(long)]
    pub output: Option<String>,
    /// Write the log-log plot (SVG) here.
    #[arg(long)]
    pub plot: Option<String>,
    /// Analyse a recording that is not still.
    ///
    /// Analyse a recording whose mean moves (refused otherwise as not still), and print
    /// the ug/sqrt(Hz) of a --calibration whose corrected mean is not 1 g.
    #[arg(long)]
    pub force: bool,
    /// Write the gyroscope's noise model JSON here (in its raw unit).
    #[arg(long)]
    pub gyro_output: Option<String>,
    /// How the log is laid out (a static file's rate: --rate).
    #[command(flatten)]
    pub layout: crate::log_args::LogArgs,
    /// The log's gyroscope columns, characterised too (in the unit of --gyro-unit; angle
    /// random walk in deg/sqrt(h), bias instability in deg/h, rate random walk in
    /// deg/h/sqrt(h)).
    #[command(flatten)]
    pub gyro: crate::log_args::GyroArgs,
}

/// Still samples (sensor units), their rate (Hz), and whether the input is a log (which
/// may have gyroscope columns) rather than static samples.
type Still = (Vec<Vector3<f64>>, f64, bool);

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
            false,
        ));
    }
    let log = io::parse_log(text.as_bytes(), &a.input, &a.layout.format()?)?;
    if log.t.len() < 2 {
        return Err(format!("{}: one sample", a.input).into());
    }
    // The mean rate over the whole log: written times are rounded, their span is not.
    // (A --rate that disagrees with a time column is refused by the reader.) Lost samples
    // (gaps) are not in the span: the samples are taken as contiguous, which the Allan
    // deviation assumes, and the user is told.
    let holes = twelve_pos::detect::gaps(&log.t);
    let lost: f64 = holes.iter().map(|g| g.length_s).sum();
    let span = log.t[log.t.len() - 1] - log.t[0];
    let rate = (log.t.len() - 1 - holes.len()) as f64 / (span - lost);
    if !holes.is_empty() {
        eprintln!(
            "warning: {}: {} gaps in the time column ({lost:.3} s of {span:.1} s): the samples are analysed as contiguous at {rate:.4} Hz; a long-tau figure assumes nothing happened in the gaps",
            a.input,
            holes.len()
        );
    }
    Ok((log.samples, rate, true))
}

/// The table: one line per cluster time.
pub fn table(noise: &NoiseModel) -> String {
    use twelve_pos::numbers::{significant as sig, trimmed};
    let mut out = format!(
        "{:>10} | {:<32} | {:<32} | z\n",
        "tau_s", "x: adev [68.3 % interval]", "y"
    );
    for p in &noise.points {
        out.push_str(&format!("{:>10} |", trimmed(p.tau_s, 6)));
        for k in 0..3 {
            let cell = format!(
                "{} [{}, {}]",
                sig(p.deviation[k], 5),
                sig(p.low[k], 4),
                sig(p.high[k], 4)
            );
            out.push_str(&format!(" {cell:<32} |"));
        }
        out.truncate(out.trim_end_matches([' ', '|']).len());
        out.push('\n');
    }
    for (k, axis) in ["x", "y", "z"].iter().enumerate() {
        let walk = match (noise.random_walk[k], noise.random_walk_se[k]) {
            (Some(v), Some(se)) => format!("K {} +- {} units/sqrt(s)", sig(v, 5), sig(se, 2)),
            _ => format!(
                "K not resolved, below {} units/sqrt(s)",
                sig(noise.random_walk_bound[k].unwrap_or(f64::NAN), 3)
            ),
        };
        out.push_str(&format!(
            "{axis}: N {} +- {} units/sqrt(Hz), B {} +- {} units (minimum at {} s), {walk}; IEEE 952 tangents N {}, K {}\n",
            sig(noise.white_noise_density[k], 5),
            sig(noise.white_noise_density_se[k], 2),
            sig(noise.bias_instability[k], 5),
            sig(noise.bias_instability_se[k], 2),
            trimmed(noise.bias_instability_tau_s[k], 6),
            sig(noise.white_noise_tangent[k], 5),
            sig(noise.random_walk_tangent[k], 5),
        ));
    }
    out
}

/// Runs the analysis; the table goes to `out`.
///
/// # Errors
/// Reader and analysis errors, naming the file.
pub fn run(a: &Args, out: &mut dyn std::io::Write) -> Result<(), Box<dyn std::error::Error>> {
    let outs: Vec<(&str, &str)> = [
        ("--output", &a.output),
        ("--plot", &a.plot),
        ("--gyro-output", &a.gyro_output),
    ]
    .into_iter()
    .filter_map(|(o, p)| p.as_deref().map(|p| (o, p)))
    .collect();
    let ins: Vec<&str> = std::iter::once(a.input.as_str())
        .chain(a.calibration.as_deref())
        .collect();
    crate::outputs::check(&outs, &ins, &[])?;
    let (samples, rate, is_log) = read(a)?;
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
            e @ twelve_pos::Error::Noise(twelve_pos::NoiseError::NotStill { .. }) => {
                format!("{}: {e} (or --force)", a.input)
            }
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
    gyro(a, samples.len(), rate, is_log, out)
}

/// The gyroscope columns' noise, when the log has them: the same table in the raw unit,
/// then per axis the angle random walk, bias instability and rate random walk in the
/// units gyroscope datasheets state.
///
/// # Errors
/// `--gyro-output` without gyroscope columns; column and analysis errors.
fn gyro(
    a: &Args,
    n: usize,
    rate: f64,
    is_log: bool,
    out: &mut dyn std::io::Write,
) -> Result<(), Box<dyn std::error::Error>> {
    let rates = if is_log {
        a.gyro.read_rates(&a.layout, &a.input, n)?
    } else {
        None
    };
    let Some((rates, unit)) = rates else {
        if let Some(p) = &a.gyro_output {
            return Err(format!(
                "--gyro-output {p}: {} has no gyroscope columns (name them with --gyro-columns)",
                a.input
            )
            .into());
        }
        return Ok(());
    };
    let unit = unit.unwrap_or_default();
    let noise = twelve_pos::noise::characterise_with(&rates, rate, None, !a.force).map_err(
        |e| match e {
            e @ twelve_pos::Error::Noise(twelve_pos::NoiseError::NotStill { .. }) => {
                format!("{}: gyroscope: {e} (or --force)", a.input)
            }
            e => format!("{}: gyroscope: {e}", a.input),
        },
    )?;
    writeln!(out, "gyroscope ({}, units below):", unit.name())?;
    write!(out, "{}", table(&noise))?;
    match unit
        .per_rad_s()
        .or(a.gyro.gyro_counts_per_dps.map(f64::to_degrees))
    {
        Some(per_rad_s) => write!(out, "{}", gyro_terms(&noise, per_rad_s))?,
        None => writeln!(
            out,
            "  (datasheet terms in deg/h need the sensitivity of counts: give --gyro-counts-per-dps X)"
        )?,
    }
    if let Some(path) = &a.gyro_output {
        let text = serde_json::to_string_pretty(&noise)?;
        twelve_pos::io::write_file(path, text + "\n")?;
        writeln!(out, "wrote {path}")?;
    }
    Ok(())
}

/// A gyroscope's noise terms in datasheet units: angle random walk (deg/sqrt(h), from
/// N), bias instability (deg/h, from B) and rate random walk (deg/h/sqrt(h), from K);
/// `per_rad_s` the raw unit's nominal scale (raw units per rad/s).
pub fn gyro_terms(noise: &NoiseModel, per_rad_s: f64) -> String {
    use twelve_pos::numbers::significant as sig;
    let deg_s = |v: f64| (v / per_rad_s).to_degrees();
    let mut o = String::new();
    for (k, axis) in ["x", "y", "z"].iter().enumerate() {
        // N in deg/s/sqrt(Hz) = deg/sqrt(s); times sqrt(3600 s/h) = 60.
        let arw = deg_s(noise.white_noise_density[k]) * 60.0;
        let arw_se = deg_s(noise.white_noise_density_se[k]) * 60.0;
        let bi = deg_s(noise.bias_instability[k]) * 3600.0;
        // K in deg/s/sqrt(s); deg/h/sqrt(h) is 3600 * 60 times that.
        let rrw = match noise.random_walk[k] {
            Some(v) => format!("{} deg/h/sqrt(h)", sig(deg_s(v) * 216_000.0, 4)),
            None => format!(
                "not resolved, below {} deg/h/sqrt(h)",
                sig(
                    deg_s(noise.random_walk_bound[k].unwrap_or(f64::NAN)) * 216_000.0,
                    3
                )
            ),
        };
        o.push_str(&format!(
            "{axis}: angle random walk {} +- {} deg/sqrt(h), bias instability {} deg/h, rate random walk {rrw}\n",
            sig(arw, 4),
            sig(arw_se, 2),
            sig(bi, 4),
        ));
    }
    o
}

/// The log-log plot: points with their intervals per axis, and every axis's fitted terms
/// in its colour (dashed: white noise, slope -1/2; dotted: bias instability, slope 0;
/// long dashes: rate random walk, slope +1/2), with the legend beside the chart.
pub fn plot(
    path: &str,
    noise: &NoiseModel,
    source: &str,
) -> Result<(), Box<dyn std::error::Error>> {
    // Drawn in memory, then written whole: a failure keeps the previous file.
    let mut svg = String::new();
    draw_plot(&mut svg, noise, crate::title_name(source))
        .map_err(|e| format!("--plot {path}: {e}"))?;
    twelve_pos::io::write_file(path, svg)?;
    Ok(())
}

/// A range widened to whole decades (and a hair beyond, so that rounding in the log axis
/// keeps the end ticks), so that each end carries a labelled tick.
fn decades(lo: f64, hi: f64) -> (f64, f64) {
    (
        10f64.powf(lo.log10().floor()) * 0.98,
        10f64.powf(hi.log10().ceil()) * 1.02,
    )
}

/// Whether axis `k` has a deviation to draw (positive and finite at some cluster time); a
/// constant axis (allowed with `--force`) is left out and said so in the legend.
fn drawable(noise: &NoiseModel, k: usize) -> bool {
    noise
        .points
        .iter()
        .any(|p| p.deviation[k] > 0.0 && p.deviation[k].is_finite())
}

/// The axes' colours in the plot (x, y, z).
const COLOURS: [RGBColor; 3] = [
    RGBColor(31, 119, 180),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
];
/// (dash, gap) in pixels of the fitted terms: white noise, bias instability, rate random
/// walk.
const DASHES: [(u32, u32); 3] = [(9, 5), (2, 4), (18, 5)];

/// The chart of the Allan deviation on log axes.
type AllanChart<'a, 'b> = ChartContext<
    'a,
    SVGBackend<'b>,
    Cartesian2d<
        plotters::coord::combinators::LogCoord<f64>,
        plotters::coord::combinators::LogCoord<f64>,
    >,
>;

fn draw_plot(
    svg: &mut String,
    noise: &NoiseModel,
    source: &str,
) -> Result<(), Box<dyn std::error::Error>> {
    use twelve_pos::numbers::tick_label;
    let taus: Vec<f64> = noise.points.iter().map(|p| p.tau_s).collect();
    let (Some(first), Some(last)) = (taus.first(), taus.last()) else {
        return Err("nothing to plot: no cluster times".into());
    };
    let shown: Vec<usize> = (0..3).filter(|&k| drawable(noise, k)).collect();
    let values = |pick: fn(&twelve_pos::noise::AllanPoint, usize) -> f64| {
        let shown = &shown;
        noise
            .points
            .iter()
            .flat_map(move |p| shown.iter().map(move |&k| pick(p, k)))
            .filter(|v| *v > 0.0 && v.is_finite())
    };
    let lo = values(|p, k| p.low[k]).chain(values(|p, k| p.deviation[k]));
    let hi = values(|p, k| p.high[k]).chain(values(|p, k| p.deviation[k]));
    let (y0, y1) = decades(lo.fold(f64::INFINITY, f64::min), hi.fold(0.0, f64::max));
    let (t0, t1) = decades(first * 0.9, last * 1.1);
    // A log axis needs a positive, finite, non-empty range (the analysis refuses constant
    // axes; this keeps a hand-built model from drawing an unbounded plot).
    if !(y0 > 0.0 && y1 > y0 && y1.is_finite() && t0 > 0.0 && t1 > t0 && t1.is_finite()) {
        return Err(format!(
            "nothing to plot: the deviations span [{y0:e}, {y1:e}] over tau [{t0:e}, {t1:e}] s"
        )
        .into());
    }
    let root = SVGBackend::with_string(svg, (1250, 700)).into_drawing_area();
    root.fill(&WHITE)?;
    let root = root.titled(
        &format!("Overlapping Allan deviation: {source}"),
        ("sans-serif", 22),
    )?;
    let (left, legend) = root.split_horizontally(900);
    let mut chart = ChartBuilder::on(&left)
        .margin(15)
        .x_label_area_size(50)
        .y_label_area_size(80)
        .build_cartesian_2d((t0..t1).log_scale(), (y0..y1).log_scale())?;
    chart
        .configure_mesh()
        .x_desc("cluster time tau, s")
        .y_desc("Allan deviation, sensor units")
        .x_label_formatter(&|v| tick_label(*v))
        .y_label_formatter(&|v| tick_label(*v))
        .draw()?;
    draw_points(&mut chart, noise, &shown, (y0, y1))?;
    draw_terms(&mut chart, noise, &shown, (t0, t1), (y0, y1))?;
    draw_legend(&legend, noise, &shown)?;
    root.present()?;
    Ok(())
}

/// Each shown axis's deviations with their 68.3 % intervals (clipped to `y`).
fn draw_points(
    chart: &mut AllanChart,
    noise: &NoiseModel,
    shown: &[usize],
    (y0, y1): (f64, f64),
) -> Result<(), Box<dyn std::error::Error>> {
    for &k in shown {
        let c = COLOURS[k];
        chart.draw_series(
            noise
                .points
                .iter()
                .filter(|p| p.deviation[k] > 0.0 && p.deviation[k].is_finite())
                .map(|p| {
                    ErrorBar::new_vertical(
                        p.tau_s,
                        p.low[k].max(y0),
                        p.deviation[k],
                        p.high[k].min(y1),
                        c.filled(),
                        6,
                    )
                }),
        )?;
    }
    Ok(())
}

/// Each shown axis's fitted terms as lines over the whole range, in its colour.
fn draw_terms(
    chart: &mut AllanChart,
    noise: &NoiseModel,
    shown: &[usize],
    (t0, t1): (f64, f64),
    (y0, y1): (f64, f64),
) -> Result<(), Box<dyn std::error::Error>> {
    let grid: Vec<f64> = (0..=80)
        .map(|i| t0 * (t1 / t0).powf(i as f64 / 80.0))
        .collect();
    type Curve = Box<dyn Fn(f64) -> f64>;
    for &k in shown {
        let n = noise.white_noise_density[k];
        let b = noise.bias_instability[k] * twelve_pos::noise::FLICKER_FLOOR;
        let curves: [Option<Curve>; 3] = [
            Some(Box::new(move |t: f64| n / t.sqrt())),
            Some(Box::new(move |_| b)),
            noise.random_walk[k]
                .map(|kk| -> Curve { Box::new(move |t: f64| kk * (t / 3.0).sqrt()) }),
        ];
        for (f, (dash, gap)) in curves.into_iter().zip(DASHES) {
            let Some(f) = f else { continue };
            let pts: Vec<(f64, f64)> = grid
                .iter()
                .map(|&t| (t, f(t)))
                .filter(|&(_, v)| v >= y0 && v <= y1)
                .collect();
            if pts.len() < 2 {
                continue;
            }
            let style = ShapeStyle::from(COLOURS[k]).stroke_width(2);
            chart.draw_series(DashedLineSeries::new(pts, dash, gap, style))?;
        }
    }
    Ok(())
}

/// The legend, beside the chart so that it never covers a point: per axis its N, B and K
/// with the line style of each, then what the dashes mean.
fn draw_legend(
    legend: &DrawingArea<SVGBackend, plotters::coord::Shift>,
    noise: &NoiseModel,
    shown: &[usize],
) -> Result<(), Box<dyn std::error::Error>> {
    let mut y = 40;
    let text = |area: &DrawingArea<SVGBackend, _>, s: String, x: i32, y: i32, size: u32| {
        area.draw(&Text::new(s, (x, y), ("sans-serif", size)))
    };
    text(legend, "points: 68.3 % intervals".into(), 10, y, 14)?;
    y += 30;
    for k in 0..3 {
        let axis = ["x", "y", "z"][k];
        let c = COLOURS[k];
        if !shown.contains(&k) {
            text(legend, format!("{axis}: constant, not drawn"), 10, y, 14)?;
            y += 30;
            continue;
        }
        legend.draw(&Circle::new((18, y + 7), 5, c.filled()))?;
        text(legend, format!("{axis} axis"), 32, y, 15)?;
        y += 22;
        let k_text = match (noise.random_walk[k], noise.random_walk_bound[k]) {
            (Some(v), _) => format!("K = {} units/sqrt(s)", tick_label_sig(v)),
            (None, Some(bound)) => {
                format!(
                    "K not resolved, below {} units/sqrt(s)",
                    tick_label_sig(bound)
                )
            }
            (None, None) => "K not resolved".into(),
        };
        let rows = [
            format!(
                "N = {} units/sqrt(Hz)",
                tick_label_sig(noise.white_noise_density[k])
            ),
            format!("B = {} units", tick_label_sig(noise.bias_instability[k])),
            k_text,
        ];
        for (row, (dash, gap)) in rows.into_iter().zip(DASHES) {
            let style = ShapeStyle::from(c).stroke_width(2);
            legend.draw(&PathElement::new(
                vec![(20, y + 7), (20 + dash as i32, y + 7)],
                style,
            ))?;
            if 20 + dash + gap < 48 {
                let x = (20 + dash + gap) as i32;
                legend.draw(&PathElement::new(
                    vec![(x, y + 7), ((x + dash as i32).min(50), y + 7)],
                    style,
                ))?;
            }
            text(legend, row, 58, y, 13)?;
            y += 20;
        }
        y += 14;
    }
    y += 10;
    for line in [
        "dashed: white noise N / sqrt(tau)",
        "dotted: bias instability 0.664 B",
        "long dashes: rate random walk K sqrt(tau / 3)",
    ] {
        text(legend, line.into(), 10, y, 13)?;
        y += 20;
    }
    Ok(())
}

/// A fitted value to 4 significant digits (`6.550`, `0.1764`, `2.200e-4`).
fn tick_label_sig(v: f64) -> String {
    twelve_pos::numbers::significant(v, 4)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{SeedableRng, rngs::StdRng};
    use rand_distr::{Distribution, Normal};

    /// The texts of an SVG's `<text>` elements.
    fn texts(svg: &str) -> Vec<String> {
        svg.split("<text")
            .skip(1)
            .filter_map(|t| {
                Some(
                    t.split_once('>')?
                        .1
                        .split_once("</text>")?
                        .0
                        .trim()
                        .to_string(),
                )
            })
            .collect()
    }

    /// A low-noise recording (2e-4 units per sample, so the deviations span 1e-5..1e-3
    /// units, where the old plot labelled only part of the range), with z's deviation
    /// zeroed as a hand-edited model might have it: a labelled tick in every decade the
    /// data span, no `.0` tick, z left out and said so, the file name (not the path) in
    /// the title, and the fitted terms of every drawn axis in the legend with units.
    #[test]
    fn the_plot_labels_every_decade_and_leaves_out_a_constant_axis() {
        let mut rng = StdRng::seed_from_u64(7);
        let normal = Normal::new(0.0, 2e-4).unwrap();
        let samples: Vec<Vector3<f64>> = (0..60_000)
            .map(|_| {
                Vector3::new(
                    normal.sample(&mut rng),
                    normal.sample(&mut rng),
                    1.0 + normal.sample(&mut rng),
                )
            })
            .collect();
        let noise = twelve_pos::noise::characterise(&samples, 100.0, None).unwrap();
        let mut json = serde_json::to_value(&noise).unwrap();
        for p in json["points"].as_array_mut().unwrap() {
            for key in ["deviation", "low", "high"] {
                p[key][2] = 0.0.into();
            }
        }
        let edited: NoiseModel = serde_json::from_value(json).unwrap();
        let mut svg = String::new();
        draw_plot(&mut svg, &edited, crate::title_name("/some/dir/still.csv")).unwrap();
        let t = texts(&svg);
        let devs = edited.points.iter().flat_map(|p| p.deviation[..2].to_vec());
        let (lo, hi) = devs.fold((f64::INFINITY, 0.0f64), |(a, b), v| (a.min(v), b.max(v)));
        for k in (lo.log10().floor() as i32)..=(hi.log10().ceil() as i32) {
            let label = twelve_pos::numbers::tick_label(10f64.powi(k));
            assert!(t.contains(&label), "no tick {label} in {t:?}");
        }
        assert!(!t.iter().any(|s| s.ends_with(".0")), "{t:?}");
        assert!(t.iter().any(|s| s == "z: constant, not drawn"), "{t:?}");
        assert!(
            t.iter()
                .any(|s| s.contains("still.csv") && !s.contains("/some/dir"))
        );
        for axis in 0..2 {
            let n = twelve_pos::numbers::significant(edited.white_noise_density[axis], 4);
            assert!(t.contains(&format!("N = {n} units/sqrt(Hz)")), "{t:?}");
        }
    }
}
