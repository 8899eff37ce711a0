//! The `calibrate` program's logic, kept in the library so that its behaviour on bad
//! input is tested (`tests/calibrate_cli.rs`).

use crate::{PAPER_NOISE_MPS2, nominal_mps2, paper_like_sensor, print_calibration};
use accel_model::sim::SensorSim;
use attitude::sweep::{self, Axis, RmseTable, SweepTable};
use clap::{Parser, ValueEnum};
use nalgebra::Vector3;
use rand::{SeedableRng, rngs::StdRng};
use twelve_pos::{
    Calibration, PositionTable,
    detect::Detector,
    io, levels,
    prefilter::{KernelKind, Likelihood, Mean, Median, Prefilter, ResamplerKind, RpfPrefilter},
    quality::NormModel,
    solver::{Ferraris, LeastSquares, ModelSelection, OrientationFree, Paper, Solver},
};

/// `--method` choice.
#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum Method {
    /// Zhu et al. Eqs. 5-10: two groups of six blended by --alpha/--beta (paper's table only).
    Paper,
    /// Least squares over any known positions (>= 4, not coplanar), with std per parameter.
    LeastSquares,
    /// Six-position closed form, per-axis bias from the axis' own pair (imucal's Ferraris).
    Ferraris,
    /// Gravity-norm fit, no orientations needed (hand-placed poses, --log).
    OrientationFree,
}

/// `--model` choice for orientation-free fits.
#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum ModelArg {
    /// Both models; keep the one with the smaller expected norm error (max of the
    /// leave-one-pose-out error and the predicted error over the sphere).
    Auto,
    /// Bias + lower-triangular K^-1: scale factors and cross-axis terms (9 parameters).
    Full,
    /// Bias + diagonal K^-1: scale factors only (6 parameters).
    Scale,
}

/// `--time-unit` choice.
#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum TimeUnitArg {
    /// Seconds.
    S,
    /// Milliseconds.
    Ms,
    /// Microseconds.
    Us,
}

/// `--prefilter` choice.
#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum PrefilterKind {
    /// Sample mean: optimal for white noise.
    Mean,
    /// Sample median: robust to shocks.
    Median,
    /// Regularized particle filter on a static-level model (the paper's choice).
    Rpf,
}

/// `--kernel` choice for the RPF prefilter.
#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum KernelArg {
    Gaussian,
    Epanechnikov,
}

/// `--resampler` choice for the RPF prefilter.
#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum ResamplerArg {
    Systematic,
    Stratified,
    Multinomial,
    Residual,
}

/// `--likelihood` choice for the RPF prefilter.
#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum LikelihoodArg {
    Gaussian,
    StudentT,
}

/// Calibrate a 3-axis accelerometer (A = b + K f) from static positions.
#[derive(Debug, Parser)]
#[command(version, about)]
pub struct Args {
    /// Static samples CSV `position,ax,ay,az` (raw sensor units). Omit to simulate.
    #[arg(long)]
    pub input: Option<String>,
    /// Position table: a CSV `position,fx,fy,fz` (g), or a built-in name: paper-twelve
    /// (default), classic-six (+x, -x, +y, -y, +z, -z), cube-26 (faces, edges, corners).
    #[arg(long)]
    pub positions: Option<String>,
    /// Continuous log of a hand-held session (`t,ax,ay,az` by default; metadata lines,
    /// other columns, no time column, ms/us time, `;` or whitespace separators are read
    /// too): still intervals are detected, then solved orientation-free.
    #[arg(long, conflicts_with = "input")]
    pub log: Option<String>,
    /// Log: the three accelerometer column names, comma-separated [default: ax,ay,az].
    #[arg(long, value_delimiter = ',')]
    pub columns: Option<Vec<String>>,
    /// Log: name of the time column [default: t, time or timestamp, whichever is present].
    #[arg(long)]
    pub time_column: Option<String>,
    /// Log: unit of the time column.
    #[arg(long, value_enum, default_value = "s")]
    pub time_unit: TimeUnitArg,
    /// Log: sample rate in Hz, for logs without a time column (time = row / rate).
    #[arg(long)]
    pub rate: Option<f64>,
    /// Orientation-free model: auto (default), full or scale.
    #[arg(long, value_enum, default_value = "auto")]
    pub model: ModelArg,
    /// Write a calibration report (SVG): pose directions on the sphere coloured by their
    /// norm residual over the predicted norm error, per-pose norm error before and after,
    /// the parameter table and the model choice.
    #[arg(long)]
    pub report: Option<String>,
    /// Solver [default: least-squares, or orientation-free with --log].
    #[arg(long, value_enum)]
    pub method: Option<Method>,
    /// Static detection: moving-variance window, seconds (at least 7 samples).
    #[arg(long, default_value_t = 0.25)]
    pub window: f64,
    /// Static detection: threshold as a multiple of the initial noise variance.
    #[arg(long, default_value_t = 4.0)]
    pub threshold_factor: f64,
    /// Static detection: minimum still duration, seconds.
    #[arg(long, default_value_t = 0.5)]
    pub min_duration: f64,
    /// Prefilter turning each position's samples into one level.
    #[arg(long, value_enum, default_value = "mean")]
    pub prefilter: PrefilterKind,
    /// Paper method: weight of group 1 (positions 1, 3, ..., 11).
    #[arg(long, default_value_t = 0.5)]
    pub alpha: f64,
    /// Paper method: weight of group 2 (positions 2, 4, ..., 12).
    #[arg(long, default_value_t = 0.5)]
    pub beta: f64,
    /// Name of the raw output unit, recorded in the JSON (e.g. counts, V, m/s^2).
    #[arg(long)]
    pub units: Option<String>,
    /// Write the calibration JSON here (`-` for standard output).
    #[arg(long)]
    pub output: Option<String>,
    /// Seed of the simulated session and of the RPF prefilter.
    #[arg(long, default_value_t = 2017)]
    pub seed: u64,
    /// RPF prefilter: number of particles.
    #[arg(long, default_value_t = 1000)]
    pub particles: usize,
    /// RPF prefilter: regularisation kernel.
    #[arg(long, value_enum, default_value = "gaussian")]
    pub kernel: KernelArg,
    /// RPF prefilter: resampling scheme.
    #[arg(long, value_enum, default_value = "systematic")]
    pub resampler: ResamplerArg,
    /// RPF prefilter: observation density (student-t rejects shocks).
    #[arg(long, value_enum, default_value = "student-t")]
    pub likelihood: LikelihoodArg,
    /// RPF prefilter: Student-t degrees of freedom.
    #[arg(long, default_value_t = 4.0)]
    pub nu: f64,
}

/// Runs the calibration described by `args`; every failure comes back as one error.
pub fn run(args: &Args) -> Result<(), Box<dyn std::error::Error>> {
    let table = match args.positions.as_deref() {
        None | Some("paper-twelve") => PositionTable::paper_twelve(),
        Some("classic-six") => PositionTable::classic_six(),
        Some("cube-26") => PositionTable::cube_26(),
        Some(path) => io::read_positions_csv(path)?,
    };
    let method = args.method.unwrap_or(if args.log.is_some() {
        Method::OrientationFree
    } else {
        Method::LeastSquares
    });
    let solver: Box<dyn Solver> = match method {
        Method::Paper => Box::new(Paper::new(args.alpha, args.beta)?),
        Method::LeastSquares => Box::new(LeastSquares::default()),
        Method::Ferraris => Box::new(Ferraris),
        Method::OrientationFree => {
            Box::new(OrientationFree::default().with_model(match args.model {
                ModelArg::Auto => ModelSelection::Auto,
                ModelArg::Full => ModelSelection::Fixed(NormModel::Full),
                ModelArg::Scale => ModelSelection::Fixed(NormModel::Scale),
            }))
        }
    };
    if args.log.is_some() && !matches!(method, Method::OrientationFree) {
        return Err("--log records unknown orientations: use --method orientation-free (the default for logs)".into());
    }
    let prefilter: Box<dyn Prefilter> = match args.prefilter {
        PrefilterKind::Mean => Box::new(Mean),
        PrefilterKind::Median => Box::new(Median),
        PrefilterKind::Rpf => Box::new(rpf_prefilter(args)?),
    };
    // Report text goes to stderr when the JSON goes to stdout, so stdout stays parseable.
    let quiet = args.output.as_deref() == Some("-");
    let mut intervals = Vec::new();
    let cal = match (&args.input, &args.log) {
        (_, Some(path)) => {
            let log = io::read_log(path, &log_format(args)?)?;
            let detector = Detector::default()
                .with_window(args.window)?
                .with_threshold_factor(args.threshold_factor)?
                .with_min_duration(args.min_duration)?;
            let found = detector.detect(&log).map_err(|e| format!("{path}: {e}"))?;
            let series: Vec<Vec<Vector3<f64>>> = found
                .iter()
                .map(|iv| log.samples[iv.start..iv.end].to_vec())
                .collect();
            let lv = levels(prefilter.as_ref(), &series, None)?;
            let cal = solver
                .solve(&lv)
                .map_err(|e| format!("{path}: {} still intervals detected: {e}", found.len()))?;
            if !quiet {
                println!(
                    "{path}: {} samples, {} still intervals detected, prefilter {}",
                    log.t.len(),
                    found.len(),
                    prefilter.name()
                );
                for (k, (iv, r)) in found.iter().zip(&cal.norm_residuals).enumerate() {
                    println!(
                        "  pose {:2}: {:8.2} - {:8.2} s  ({} samples)  norm residual {:+.3} mg",
                        k + 1,
                        iv.t_start,
                        iv.t_end,
                        iv.end - iv.start,
                        r * 1e3
                    );
                }
                print_calibration(&cal, None, "sensor units");
            }
            crate::print_weak(&cal);
            if let Some(report) = &args.report {
                twelve_pos::report::write_svg(report, &cal, &lv, path)?;
                if !quiet {
                    println!("wrote {report}");
                }
            }
            intervals = found
                .iter()
                .zip(&lv)
                .map(|(iv, l)| {
                    serde_json::json!({
                        "t_start": iv.t_start, "t_end": iv.t_end, "samples": iv.end - iv.start,
                        "mean": [l.mean.x, l.mean.y, l.mean.z],
                    })
                })
                .collect();
            cal
        }
        (Some(path), None) => {
            let samples = io::read_static_csv(path, table.len())?;
            let lv = levels(prefilter.as_ref(), &samples, Some(&table))?;
            let cal = solver.solve(&lv)?;
            if !quiet {
                println!(
                    "{path}: {} positions ({}), {} samples, prefilter {}",
                    table.len(),
                    table.name(),
                    samples.iter().map(Vec::len).sum::<usize>(),
                    prefilter.name()
                );
                print_calibration(&cal, None, "sensor units");
            }
            cal
        }
        (None, None) => simulate(args, &table, prefilter.as_ref(), solver.as_ref(), quiet)?,
    };
    if let Some(out) = &args.output {
        let mut file = cal.to_file();
        file.extra
            .insert("prefilter".into(), prefilter.name().into());
        let units = match (&args.units, args.input.is_none() && args.log.is_none()) {
            (Some(u), _) => u.clone(),
            (None, true) => "m/s^2 (simulated)".into(),
            (None, false) => "sensor units".into(),
        };
        file.extra.insert("units".into(), units.into());
        if args.log.is_none() {
            file.extra.insert("positions".into(), table.name().into());
        } else {
            file.extra
                .insert("intervals".into(), serde_json::Value::Array(intervals));
        }
        io::write_calibration_json(out, &file)?;
        if out != "-" {
            println!("wrote {out}");
        }
    }
    Ok(())
}

/// The log format configured from the command line.
pub fn log_format(args: &Args) -> Result<io::LogFormat, Box<dyn std::error::Error>> {
    let mut f = io::LogFormat::default().with_time_unit(match args.time_unit {
        TimeUnitArg::S => io::TimeUnit::Seconds,
        TimeUnitArg::Ms => io::TimeUnit::Milliseconds,
        TimeUnitArg::Us => io::TimeUnit::Microseconds,
    });
    if let Some(c) = &args.columns {
        let [x, y, z] = c.as_slice() else {
            return Err(format!(
                "--columns needs three names, x,y,z (e.g. acc_x,acc_y,acc_z); got {}",
                c.len()
            )
            .into());
        };
        f = f.with_columns([x.as_str(), y.as_str(), z.as_str()]);
    }
    if let Some(t) = &args.time_column {
        f = f.with_time_column(t);
    }
    if let Some(hz) = args.rate {
        f = f.with_rate(hz)?;
    }
    Ok(f)
}

/// The RPF prefilter configured from the command line.
pub fn rpf_prefilter(args: &Args) -> Result<RpfPrefilter, twelve_pos::Error> {
    let likelihood = match args.likelihood {
        LikelihoodArg::Gaussian => Likelihood::Gaussian,
        LikelihoodArg::StudentT => Likelihood::StudentT { nu: args.nu },
    };
    Ok(RpfPrefilter::default()
        .with_particles(args.particles)?
        .with_likelihood(likelihood)?
        .with_kernel(match args.kernel {
            KernelArg::Gaussian => KernelKind::Gaussian,
            KernelArg::Epanechnikov => KernelKind::Epanechnikov,
        })
        .with_resampler(match args.resampler {
            ResamplerArg::Systematic => ResamplerKind::Systematic,
            ResamplerArg::Stratified => ResamplerKind::Stratified,
            ResamplerArg::Multinomial => ResamplerKind::Multinomial,
            ResamplerArg::Residual => ResamplerKind::Residual,
        })
        .with_seed(args.seed))
}

fn simulate(
    args: &Args,
    table: &PositionTable,
    prefilter: &dyn Prefilter,
    solver: &dyn Solver,
    quiet: bool,
) -> Result<Calibration, Box<dyn std::error::Error>> {
    let truth = paper_like_sensor();
    let sim = SensorSim::new(truth.clone()).with_noise(Vector3::repeat(PAPER_NOISE_MPS2));
    let mut rng = StdRng::seed_from_u64(args.seed);
    let rec = sim.static_session(table.forces(), 2000, &mut rng)?;
    let lv = levels(prefilter, &rec.samples, Some(table))?;
    let cal = solver.solve(&lv)?;
    if quiet {
        return Ok(cal);
    }
    println!(
        "simulated session: {} positions ({}), 50 Hz x 40 s each, noise {PAPER_NOISE_MPS2} m/s^2, seed {}, prefilter {}",
        table.len(),
        table.name(),
        args.seed,
        prefilter.name()
    );
    print_calibration(&cal, Some(&truth), "m/s^2");
    // A turntable pitch sweep (paper Table 4) and a roll sweep, 10 s per stop.
    let angles = sweep::paper_angles();
    let pitch = sweep::simulate(&sim, Axis::Pitch, &angles, 500, &mut rng)?;
    let roll = sweep::simulate(&sim, Axis::Roll, &angles, 500, &mut rng)?;
    let nominal = nominal_mps2();
    let pt = SweepTable::evaluate(Axis::Pitch, &pitch, &nominal, &cal.model);
    let rt = SweepTable::evaluate(Axis::Roll, &roll, &nominal, &cal.model);
    println!("\npitch sweep (before = nominal 9.80665 m/s^2 per g, after = calibrated):");
    print!("{pt}");
    let mut rmse = RmseTable::default();
    rmse.push(
        "uncalibrated",
        &SweepTable::evaluate(Axis::Roll, &roll, &nominal, &nominal),
        &SweepTable::evaluate(Axis::Pitch, &pitch, &nominal, &nominal),
    );
    rmse.push(cal.method.clone(), &rt, &pt);
    println!();
    print!("{rmse}");
    Ok(cal)
}
