//! The README's figure of the particle filter's speed: ns per particle-step against the
//! number of particles N for each engine, D = 1 or 3 (`--dim`), one thread, in one run (the minimal
//! bootstrap baseline of the `benches` package, the scalar `Rpf`, and the batch engine
//! at the portable, AVX2 and best detected level). Each point is the best of 5 runs of
//! T = max(20, 2e7 / N) steps (the engines in turn within each repeat) on the same simulated track (random walk, systematic
//! resampling at N_eff < N/2, Gaussian kernel, as `throughput`).
//!
//! ```text
//! cargo run --release --example throughput_figure -- [--out figures/throughput.svg]
//! cargo run --release --example throughput_figure -- --dim 3 --out figures/throughput_d3.svg
//! cargo run --release --example throughput_figure -- --sizes 100000 --repeats 9   # table only
//! ```

use std::time::Instant;

use benches::{Bootstrap, track};
use clap::Parser;
use nalgebra::SVector;
use plotters::prelude::*;
use rand::{SeedableRng, rngs::Xoshiro256PlusPlus};
use rpf::batch::{BatchRpf, Parallel, Simd};
use rpf::{Config, Gaussian, Rpf, Systematic, model::RandomWalk};

#[derive(Debug, Parser)]
#[command(name = "throughput_figure", version)]
struct Args {
    /// Write the figure (SVG) here.
    #[arg(long, default_value = "figures/throughput.svg")]
    out: String,
    /// State dimension D: 1 or 3.
    #[arg(long, default_value_t = 1, value_parser = parse_dim)]
    dim: usize,
    /// Numbers of particles to measure, comma-separated (one size: the table only, a
    /// figure needs two).
    #[arg(long, value_delimiter = ',', default_values_t = SIZES)]
    sizes: Vec<usize>,
    /// Runs per point; the best is kept.
    #[arg(long, default_value_t = REPEATS, value_parser = clap::value_parser!(u32).range(1..=100))]
    repeats: u32,
}

/// `--dim`: the dimensions the figure is built for.
fn parse_dim(s: &str) -> Result<usize, String> {
    match s {
        "1" => Ok(1),
        "3" => Ok(3),
        _ => Err(format!("{s}: expected 1 or 3")),
    }
}

/// Runs per point by default; the best is kept.
const REPEATS: u32 = 5;
const SIZES: [usize; 7] = [1_000, 3_000, 10_000, 30_000, 100_000, 300_000, 1_000_000];
const ENGINES: [&str; 5] = [
    "bootstrap baseline",
    "scalar Rpf",
    "batch, portable",
    "batch, AVX2",
    "batch, best level",
];

/// The name of engine `e` in the table and the legend; the best level says which it is
/// on this machine ("batch, best level (avx512)"), so the figure reads without the text.
fn engine_label(e: usize) -> String {
    match e {
        4 => format!("{} ({})", ENGINES[4], Simd::Auto.resolved()),
        _ => ENGINES[e].to_string(),
    }
}

/// Seconds per run of `engine` on `zs` with `n` particles.
fn time<const D: usize>(
    engine: usize,
    n: usize,
    zs: &[SVector<f64, D>],
) -> Result<f64, Box<dyn std::error::Error>> {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(1);
    let model = RandomWalk::<D>::new(1.0, 1.0)?;
    let batch = |simd| -> Result<f64, Box<dyn std::error::Error>> {
        let mut f = BatchRpf::new(model, Gaussian, Systematic, Config::new(n)?, 1)?
            .with_parallel(Parallel::Never)
            .with_simd(simd);
        let t0 = Instant::now();
        for z in zs {
            f.step(z)?;
        }
        Ok(t0.elapsed().as_secs_f64())
    };
    Ok(match engine {
        0 => {
            let mut b = Bootstrap::<D>::new(n, &mut rng);
            let t0 = Instant::now();
            for z in zs {
                b.step(z, &mut rng);
            }
            t0.elapsed().as_secs_f64()
        }
        1 => {
            let mut f = Rpf::new(model, Gaussian, Systematic, Config::new(n)?, &mut rng)?;
            let t0 = Instant::now();
            for z in zs {
                f.step(z, &mut rng)?;
            }
            t0.elapsed().as_secs_f64()
        }
        2 => batch(Simd::Portable)?,
        3 => batch(Simd::Avx2)?,
        _ => batch(Simd::Auto)?,
    })
}

fn main() -> std::process::ExitCode {
    accel_cal::exit_code(run(Args::parse()))
}

fn run(mut a: Args) -> Result<(), Box<dyn std::error::Error>> {
    // In increasing order, once each (the figure's lines join them in that order).
    a.sizes.sort_unstable();
    a.sizes.dedup();
    if a.sizes.contains(&0) {
        return Err("--sizes: a filter needs at least one particle".into());
    }
    let plotted = a.sizes.len() >= 2;
    // Checked before minutes of measuring, so that a bad path loses nothing.
    if plotted {
        accel_cal::outputs::check(&[("--out", &a.out)], &[], &[])?;
    }
    let ns = match a.dim {
        3 => measure::<3>(&a)?,
        _ => measure::<1>(&a)?,
    };
    if plotted {
        plot(&a.out, &a.sizes, &ns, a.dim)?;
        accel_cal::say(format_args!("wrote {}", a.out));
    } else {
        accel_cal::say(format_args!("one size: the table only, no figure"));
    }
    Ok(())
}

/// ns per particle-step of every engine at every size (printed as a table too).
fn measure<const D: usize>(a: &Args) -> Result<Vec<Vec<f64>>, Box<dyn std::error::Error>> {
    let mut ns = vec![vec![0.0; a.sizes.len()]; ENGINES.len()];
    let labels: Vec<String> = (0..ENGINES.len()).map(engine_label).collect();
    accel_cal::say(format_args!("| N | {} |", labels.join(" | ")));
    accel_cal::say(format_args!("|---:|{}", "---:|".repeat(ENGINES.len())));
    for (k, &n) in a.sizes.iter().enumerate() {
        let steps = (20_000_000 / n).max(20);
        let zs = track::<D, _>(steps, &mut Xoshiro256PlusPlus::seed_from_u64(7));
        // The engines take turns within each repeat, so that a burst of load on the
        // machine does not fall on one engine's runs only.
        let mut best = [f64::INFINITY; ENGINES.len()];
        for _ in 0..a.repeats {
            for (e, b) in best.iter_mut().enumerate() {
                *b = b.min(time(e, n, &zs)?);
            }
        }
        let mut row = format!("| {n} |");
        for (per, b) in ns.iter_mut().zip(best) {
            per[k] = b * 1e9 / (n * steps) as f64;
            row.push_str(&format!(" {:.2} |", per[k]));
        }
        accel_cal::say(format_args!("{row}"));
    }
    Ok(ns)
}

/// ns per particle-step against N (log axis), one line with markers per engine.
fn plot(
    path: &str,
    sizes: &[usize],
    ns: &[Vec<f64>],
    dim: usize,
) -> Result<(), Box<dyn std::error::Error>> {
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (900, 560)).into_drawing_area();
        root.fill(&WHITE)?;
        let top = ns.iter().flatten().fold(0.0f64, |m, v| m.max(*v)) * 1.6; // room above the lines for the legend
        let (lo, hi) = sizes.iter().fold((f64::INFINITY, 0.0f64), |(l, h), &n| {
            (l.min(n as f64), h.max(n as f64))
        });
        let mut chart = ChartBuilder::on(&root)
            .caption(
                format!("Particle filter speed, D = {dim}, one thread (lower is faster)"),
                ("sans-serif", 22),
            )
            .margin(15)
            .x_label_area_size(45)
            .y_label_area_size(60)
            .build_cartesian_2d((0.8 * lo..1.25 * hi).log_scale(), 0f64..top)?;
        chart
            .configure_mesh()
            .x_desc("particles N")
            .y_desc("ns per particle-step")
            .x_label_formatter(&|x| format!("{x:.0e}"))
            .y_label_formatter(&|y| format!("{y:.0}"))
            .draw()?;
        let colours = [
            RGBColor(120, 120, 120),
            RGBColor(214, 39, 40),
            RGBColor(255, 127, 14),
            RGBColor(44, 160, 44),
            RGBColor(31, 119, 180),
        ];
        for (e, per) in ns.iter().enumerate() {
            let c = colours[e];
            let pts: Vec<(f64, f64)> = sizes
                .iter()
                .map(|&n| n as f64)
                .zip(per.iter().copied())
                .collect();
            chart
                .draw_series(LineSeries::new(pts.clone(), c.stroke_width(2)))?
                .label(engine_label(e))
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2))
                });
            chart.draw_series(pts.iter().map(|&p| Circle::new(p, 4, c.filled())))?;
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.9))
            .border_style(BLACK)
            .label_font(("sans-serif", 15))
            .draw()?;
        root.present()?;
    }
    twelve_pos::io::write_file(path, svg)?;
    Ok(())
}
