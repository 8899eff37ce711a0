//! The `calibrate` program's logic, kept in the library so that its behaviour on bad
//! input is tested (`tests/calibrate_cli.rs`).

use std::{
    cell::RefCell,
    collections::BTreeMap,
    io::{IsTerminal, Write},
    time::{Duration, Instant},
};

use crate::{PAPER_NOISE_MPS2, calibration_text, nominal_mps2, paper_like_sensor};
use accel_model::sim::SensorSim;
use attitude::sweep::{self, Axis, RmseTable, SweepTable};
use clap::ValueEnum;
use nalgebra::Vector3;
use rand::{SeedableRng, rngs::StdRng};
use twelve_pos::{
    Calibration, CrossValidated, IntervalRecord, Level, PositionTable,
    detect::Detector,
    io, levels_with_progress,
    prefilter::{KernelKind, Likelihood, Mean, Median, Prefilter, ResamplerKind, RpfPrefilter},
    quality::NormModel,
    session::{LogCalibrated, LogCalibration},
    solver::{Auto, Faces, Ferraris, LeastSquares, ModelSelection, OrientationFree, Paper, Solver},
};

/// `--method` choice.
#[derive(Debug, Clone, Copy, PartialEq, ValueEnum)]
pub enum Method {
    /// Zhu et al. Eqs. 5-10: two groups of six blended by --alpha/--beta (paper's table only).
    Paper,
    /// Least squares over any known positions (>= 4, not coplanar), with std per parameter.
    LeastSquares,
    /// Six-position closed form, per-axis bias from the axis' own pair (imucal's Ferraris).
    Ferraris,
    /// Gravity-norm fit, no orientations needed (hand-placed poses, logs).
    OrientationFree,
    /// Poses near the faces of a box as known positions (six-face protocols: imucal,
    /// ArduPilot, PX4), tilted poses by their gravity norm; refused without faces on all
    /// three axes.
    Faces,
    /// Faces where the poses lie on faces of all three axes, else orientation-free.
    Auto,
}

impl Method {
    /// Whether the method needs no orientations (logs, live sessions, hand-placed poses).
    pub fn orientation_unknown(self) -> bool {
        matches!(self, Method::OrientationFree | Method::Faces | Method::Auto)
    }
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

/// `--prefilter` choice.
#[derive(Debug, Clone, Copy, PartialEq, ValueEnum)]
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

/// A calibration run: which recording (set by the `accel-cal` subcommand) and the
/// settings of its groups. Built by [`crate::cli`] from a subcommand, which offers only
/// the groups its job uses; a group left out keeps its defaults.
///
/// The model is `A = b + K f`: bias `b` and matrix `K` in raw sensor units, specific
/// force `f` in g (an upward axis reads +1 g).
#[derive(Debug, Clone, Default)]
pub struct Args {
    /// `static`: static samples CSV `position,ax,ay,az` (raw sensor units).
    pub input: Option<String>,
    /// `log` (and `turntable`): a continuous log of a hand-held session.
    pub log: Option<String>,
    /// `live`: a stream, `-` for standard input.
    pub live: Option<String>,
    /// `batch`: a directory of units.
    pub batch: Option<String>,
    /// `thermal`: a still recording through a temperature sweep.
    pub thermal: Option<String>,
    /// Position table (`static`, `demo`, `batch`).
    pub positions: Option<String>,
    /// How a log is laid out.
    pub layout: crate::log_args::LogArgs,
    /// A log's gyroscope columns.
    pub gyro: crate::log_args::GyroArgs,
    /// The still detector.
    pub detect: DetectArgs,
    /// The solver.
    pub solve: SolveArgs,
    /// The paper method's blend.
    pub paper: PaperArgs,
    /// The prefilter and the run's seed.
    pub filter: PrefilterArgs,
    /// The calibration JSON and its exports.
    pub out: OutputArgs,
    /// A calibration report (SVG).
    pub report: Option<String>,
    /// Log: K-fold cross-validation of the poses.
    pub cross_validate: Option<usize>,
    /// Log: imucal's session list (labelled regions).
    pub regions: Option<String>,
    /// Log: turntable speeds, rpm (the `turntable` subcommand).
    pub turntable_rpm: Option<Vec<f64>>,
    /// A noise model JSON from `allan`.
    pub noise: Option<String>,
    /// A live session's stopping rules.
    pub session: LiveArgs,
    /// A batch's outputs and acceptance limits.
    pub limits: BatchArgs,
    /// A temperature sweep's columns and reference.
    pub sweep: ThermalArgs,
    /// Run a slow RPF prefilter, or keep an implausible result (marked as forced).
    pub force: bool,
    /// No report and no progress.
    pub quiet: bool,
}

/// The position table of static samples.
#[derive(Debug, Clone, Default, clap::Args)]
#[command(next_help_heading = "Positions")]
pub struct TableArgs {
    /// Position table: a CSV file, or paper-twelve, classic-six, cube-26.
    ///
    /// Position table: a CSV `position,fx,fy,fz` (g), or a built-in name: paper-twelve
    /// (default), classic-six (+x, -x, +y, -y, +z, -z), cube-26 (faces, edges, corners).
    /// Without it, `static` with an orientation-free method reads each position number
    /// as one hand-placed pose.
    #[arg(long)]
    pub positions: Option<String>,
}

/// The solver and its model.
#[derive(Debug, Clone, Default, clap::Args)]
#[command(next_help_heading = "Solver")]
pub struct SolveArgs {
    /// Solver [default: least-squares, or auto for logs].
    ///
    /// Solver [default: least-squares for known positions, auto (faces, else
    /// orientation-free) for logs and live sessions].
    #[arg(long, value_enum)]
    pub method: Option<Method>,
    /// Orientation-free model [default: auto].
    #[arg(long, value_enum)]
    pub model: Option<ModelArg>,
    /// Angle within which a pose counts as a box face, deg [default: 5].
    ///
    /// A pose within this angle of a box face counts as that face (--method auto or faces),
    /// degrees [default: 5].
    #[arg(long, value_name = "DEG")]
    pub face_tolerance_deg: Option<f64>,
    /// Placement tilt of a face, 1 sd, deg [default: 1].
    ///
    /// Placement tilt of each face, 1 sd per axis, carried into the stated uncertainty,
    /// degrees [default: 1].
    #[arg(long, value_name = "DEG")]
    pub face_tilt_deg: Option<f64>,
    /// Name of the raw output unit, recorded in the JSON (e.g. counts, V, m/s^2).
    #[arg(long)]
    pub units: Option<String>,
}

/// The paper method's blend of its two groups of six (Zhu et al. Eq. 10).
#[derive(Debug, Clone, Default, clap::Args)]
#[command(next_help_heading = "Paper method")]
pub struct PaperArgs {
    /// Paper method: weight of group 1 (positions 1, 3, ..., 11) [default: 0.5].
    #[arg(long, value_parser = crate::numbers::finite, allow_hyphen_values = true)]
    pub alpha: Option<f64>,
    /// Paper method: weight of group 2 (positions 2, 4, ..., 12) [default: 0.5].
    #[arg(long, value_parser = crate::numbers::finite, allow_hyphen_values = true)]
    pub beta: Option<f64>,
}

/// The prefilter that turns each position's samples into one level.
#[derive(Debug, Clone, clap::Args)]
#[command(next_help_heading = "Prefilter")]
pub struct PrefilterArgs {
    /// Prefilter turning each position's samples into one level.
    #[arg(long, value_enum, default_value = "mean")]
    pub prefilter: PrefilterKind,
    /// RPF prefilter: number of particles [default: 1000].
    #[arg(long, value_parser = crate::numbers::count, allow_hyphen_values = true)]
    pub particles: Option<usize>,
    /// RPF prefilter: regularisation kernel [default: gaussian].
    #[arg(long, value_enum)]
    pub kernel: Option<KernelArg>,
    /// RPF prefilter: resampling scheme [default: systematic].
    #[arg(long, value_enum)]
    pub resampler: Option<ResamplerArg>,
    /// RPF prefilter: observation density [default: student-t].
    ///
    /// RPF prefilter: observation density, student-t rejects shocks [default: student-t].
    #[arg(long, value_enum)]
    pub likelihood: Option<LikelihoodArg>,
    /// RPF prefilter: Student-t degrees of freedom [default: 30].
    #[arg(long, value_parser = crate::numbers::positive, allow_hyphen_values = true)]
    pub nu: Option<f64>,
    /// Seed of the simulation and of the RPF prefilter.
    ///
    /// Seed of the simulated session and of the RPF prefilter's generator (which derives
    /// one stream per position and axis from it).
    #[arg(long, default_value_t = DEFAULT_SEED)]
    pub seed: u64,
}

/// The seed of a run that names none.
pub const DEFAULT_SEED: u64 = 2017;

impl Default for PrefilterArgs {
    fn default() -> Self {
        Self {
            prefilter: PrefilterKind::Mean,
            particles: None,
            kernel: None,
            resampler: None,
            likelihood: None,
            nu: None,
            seed: DEFAULT_SEED,
        }
    }
}

/// The still detector of logs, live sessions and batches.
#[derive(Debug, Clone, Default, clap::Args)]
#[command(next_help_heading = "Still detection")]
pub struct DetectArgs {
    /// Still detection: moving-variance window, s [default: 0.25].
    ///
    /// Static detection: moving-variance window, seconds (at least 7 samples) [default: 0.25].
    #[arg(long, value_parser = crate::numbers::positive, allow_hyphen_values = true)]
    pub window: Option<f64>,
    /// Still detection: threshold over the still noise variance [default: 4].
    ///
    /// Static detection: threshold as a multiple of the still noise variance (learnt from
    /// the whole log; from the first 2 s in a live session) [default: 4].
    #[arg(long, value_parser = crate::numbers::above_one, allow_hyphen_values = true)]
    pub threshold_factor: Option<f64>,
    /// Still detection: minimum still duration, s [default: 0.5].
    #[arg(long, value_parser = crate::numbers::positive, allow_hyphen_values = true)]
    pub min_duration: Option<f64>,
}

/// The calibration JSON and the other formats it is exported to.
#[derive(Debug, Clone, Default, clap::Args)]
#[command(next_help_heading = "Outputs")]
pub struct OutputArgs {
    /// Write the calibration JSON here (`-` for standard output).
    ///
    /// Write the calibration JSON here (`-` for standard output; the report then goes to
    /// standard error).
    #[arg(long)]
    pub output: Option<String>,
    /// Also write FORMAT=PATH: imu-tk, imucal, ardupilot, px4, c-header, rust, json.
    ///
    /// Also write the result as FORMAT=PATH: imu-tk, imucal, ardupilot, px4, c-header,
    /// rust or json (repeatable). What a format cannot hold is a warning on stderr.
    #[arg(long)]
    pub export: Vec<String>,
    /// Gravity of the exports, m/s^2 per g [default: 9.80665; imucal 9.81].
    ///
    /// Gravity for --export formats in m/s^2, m/s^2 per g [default: 9.81 for imucal
    /// (its default), 9.80665 otherwise].
    #[arg(long, value_parser = crate::numbers::positive, allow_hyphen_values = true)]
    pub gravity: Option<f64>,
}

/// When a live session stops.
#[derive(Debug, Clone, Default, clap::Args)]
#[command(next_help_heading = "Live session")]
pub struct LiveArgs {
    /// Stop at this predicted rms norm error, mg [default: 1.5; 0: never].
    ///
    /// Stop when the predicted rms norm error over the sphere is below this (mg), with at
    /// least 12 poses [default: 1.5; 0 runs to the end of input].
    #[arg(long, value_parser = crate::numbers::non_negative, allow_hyphen_values = true)]
    pub target_mg: Option<f64>,
    /// End the session after this many seconds without data [default: 5].
    #[arg(long, value_parser = crate::numbers::timeout_s, allow_hyphen_values = true)]
    pub stall_timeout: Option<f64>,
}

/// A batch's output directory and acceptance limits.
#[derive(Debug, Clone, Default, clap::Args)]
#[command(next_help_heading = "Batch")]
pub struct BatchArgs {
    /// Where UNIT.json and summary.csv go.
    #[arg(long)]
    pub output_dir: Option<String>,
    /// Largest bias |b_i| / K_ii, g.
    #[arg(long, value_parser = crate::numbers::positive, allow_hyphen_values = true)]
    pub max_bias: Option<f64>,
    /// Largest scale error |K_ii / nominal - 1| (e.g. 0.05 for 5 %).
    #[arg(long, value_parser = crate::numbers::positive, allow_hyphen_values = true)]
    pub max_scale_error: Option<f64>,
    /// Largest predicted rms norm error over the sphere, mg.
    ///
    /// Largest predicted rms norm error over the sphere, mg (logs, orientation-free).
    #[arg(long, value_parser = crate::numbers::positive, allow_hyphen_values = true)]
    pub max_norm_error_mg: Option<f64>,
    /// Nominal scale, sensor units per g [default: the batch median].
    ///
    /// Nominal scale factor, sensor units per g [default: the batch's median per axis].
    #[arg(long, value_parser = crate::numbers::positive, allow_hyphen_values = true)]
    pub nominal_scale: Option<f64>,
}

/// A temperature sweep's temperature column and reference.
#[derive(Debug, Clone, Default, clap::Args)]
#[command(next_help_heading = "Temperature")]
pub struct ThermalArgs {
    /// Temperature column (degC): a name or 1-based position.
    ///
    /// The temperature column (degC), by name or 1-based position [default: the first
    /// named temp, temperature, temp_c, imu_temp, ...].
    #[arg(long, value_name = "NAME")]
    pub temperature_column: Option<String>,
    /// Reference temperature, degC [default: the sweep's median].
    ///
    /// The reference temperature, degC, where the change is zero (the static
    /// calibration's temperature) [default: the sweep's median].
    #[arg(long, value_name = "C", value_parser = crate::numbers::finite, allow_hyphen_values = true)]
    pub reference_temp_c: Option<f64>,
}

/// An RPF prefilter estimated to take longer than this is refused without `--force`.
pub const MAX_PREFILTER_TIME: Duration = Duration::from_secs(3600);

/// An RPF prefilter estimated to take longer than this prints its estimate and progress.
const SLOW_PREFILTER: Duration = Duration::from_secs(10);

/// Where the program's text goes: the report to `out` (or to `err` when the JSON goes to
/// `out`), warnings and progress to `err`. Injected so that tests see both streams.
pub struct Streams<'a> {
    out: RefCell<&'a mut dyn Write>,
    err: RefCell<&'a mut dyn Write>,
    report_to_err: bool,
    quiet: bool,
    progress: bool,
}

impl<'a> Streams<'a> {
    /// Streams for `args`; `progress` says whether progress lines are wanted (a terminal).
    pub fn new(
        args: &Args,
        out: &'a mut dyn Write,
        err: &'a mut dyn Write,
        progress: bool,
    ) -> Self {
        Self {
            out: RefCell::new(out),
            err: RefCell::new(err),
            report_to_err: args.out.output.as_deref() == Some("-"),
            quiet: args.quiet,
            progress: progress && !args.quiet,
        }
    }

    /// The same streams with the report and progress off (a batch unit).
    #[must_use]
    pub fn silenced(self) -> Self {
        Self {
            quiet: true,
            progress: false,
            ..self
        }
    }

    /// Whether progress lines are wanted (a terminal, not --quiet).
    pub fn wants_progress(&self) -> bool {
        self.progress
    }

    /// One or more report lines. A closed stream (`| head`) is the reader's choice and
    /// is not an error, so write failures are ignored here.
    pub(crate) fn say(&self, text: &str) {
        if self.quiet {
            return;
        }
        let text = text.trim_end_matches('\n');
        let mut w = if self.report_to_err {
            self.err.borrow_mut()
        } else {
            self.out.borrow_mut()
        };
        let _ = writeln!(w, "{text}");
    }

    /// Text on the output stream (`--output -`).
    pub(crate) fn write_text(&self, text: &str) -> std::io::Result<()> {
        self.out.borrow_mut().write_all(text.as_bytes())
    }

    /// The JSON on the output stream (`--output -`).
    pub(crate) fn write_json(
        &self,
        file: &twelve_pos::CalibrationFile,
    ) -> Result<(), twelve_pos::Error> {
        io::write_calibration(&mut *self.out.borrow_mut(), "standard output", file)
    }

    /// A line of guidance on the error stream (a live session's poses), left out with
    /// --quiet.
    pub(crate) fn note(&self, text: &str) {
        if !self.quiet {
            let _ = writeln!(self.err.borrow_mut(), "{text}");
        }
    }

    /// A line on the error stream (warnings, estimates), also with --quiet.
    pub(crate) fn warn(&self, text: &str) {
        let _ = writeln!(self.err.borrow_mut(), "{text}");
    }
}

/// Runs the calibration described by `args` with the process' standard streams.
///
/// # Errors
/// Every failure, as one error.
pub fn run(args: &Args) -> Result<(), Box<dyn std::error::Error>> {
    let (mut out, mut err) = (std::io::stdout(), std::io::stderr());
    let terminal = err.is_terminal();
    run_with(args, &Streams::new(args, &mut out, &mut err, terminal))
}

/// Runs the calibration described by `args`, writing to `streams`; every failure comes
/// back as one error.
pub fn run_with(args: &Args, streams: &Streams) -> Result<(), Box<dyn std::error::Error>> {
    let method = args
        .solve
        .method
        .unwrap_or(if args.log.is_some() || args.live.is_some() {
            Method::Auto
        } else {
            Method::LeastSquares
        });
    for w in ignored_options(args, method) {
        streams.warn(&format!("warning: {w}"));
    }
    if (args.log.is_some() || args.live.is_some()) && !method.orientation_unknown() {
        return Err("a log records unknown orientations: use --method auto (the default for logs), faces or orientation-free".into());
    }
    let table = position_table(args)?;
    if method == Method::Paper && args.log.is_none() && table.len() != 12 {
        return Err(format!(
            "--method paper needs the paper's twelve-position table (Table 2); --positions {} has {} positions: use --method least-squares or ferraris",
            table.name(),
            table.len()
        )
        .into());
    }
    if let Some(path) = &args.thermal {
        return crate::thermal_cli::fit(args, path, streams);
    }
    let exports = export_targets(args)?;
    if let Some(rpm) = &args.turntable_rpm {
        let Some(path) = &args.log else {
            return Err("a turntable calibration needs the turntable session's log".into());
        };
        // Its JSON is the result: no accelerometer calibration to export or draw.
        if !exports.is_empty() || args.report.is_some() {
            return Err("--export and --report take an accelerometer calibration; turntable writes the gyroscope's own JSON with --output".into());
        }
        check_outputs(args, &exports)?;
        return crate::turntable_cli::run(args, path, rpm, streams);
    }
    if let Some(dir) = &args.batch {
        return crate::batch::run(args, dir, streams);
    }
    if let Some(src) = &args.live {
        return crate::live::run(args, src, streams);
    }
    let (file, report) = match (&args.input, &args.log) {
        (_, Some(path)) => {
            let (_, file, report) = calibrate_file(args, path, false, &table, streams)?;
            (file, report)
        }
        (Some(path), None) => {
            let (_, file, report) = calibrate_file(args, path, true, &table, streams)?;
            (file, report)
        }
        (None, None) => {
            let prefilter = prefilter(args)?;
            let solver = solver(args, method)?;
            let cal = simulate(args, &table, prefilter.as_ref(), solver.as_ref(), streams)?;
            (
                json_file(
                    args,
                    &cal,
                    prefilter.name(),
                    Recording::Positions(table.name()),
                ),
                None,
            )
        }
    };
    write_outputs(args, &file, report, &exports, streams)
}

/// The `--export` targets, parsed, with every output checked before any work; a gyroscope
/// file asked of a mode that calibrates no gyroscope is refused here.
fn export_targets(args: &Args) -> Result<Vec<crate::convert::Target>, Box<dyn std::error::Error>> {
    let exports: Vec<crate::convert::Target> = args
        .out
        .export
        .iter()
        .map(|t| crate::convert::parse_target(t))
        .collect::<Result<_, _>>()?;
    check_outputs(args, &exports)?;
    // A gyroscope file needs a log with gyroscope columns: said before the work.
    if exports
        .iter()
        .any(|t| t.format == Some(twelve_pos::interop::Format::ImuTkGyro))
        && (args.log.is_none() || args.gyro.no_gyro)
    {
        return Err(
            "--export imu-tk-gyro writes the gyroscope: only `log` with gyroscope columns (and without --no-gyro) calibrates one"
                .into(),
        );
    }
    Ok(exports)
}

/// Writes the calibration (`--output`), then the report and the exports.
fn write_outputs(
    args: &Args,
    file: &twelve_pos::CalibrationFile,
    report: Option<String>,
    exports: &[crate::convert::Target],
    streams: &Streams,
) -> Result<(), Box<dyn std::error::Error>> {
    use crate::convert::{Rendered, render_target};
    // Every output made in memory first: an export the calibration cannot be written in
    // (counts for ArduPilot) leaves nothing written, not the JSON alone.
    let mut all: Vec<Rendered> = Vec::new();
    if let Some(out) = args.out.output.as_deref().filter(|o| *o != "-") {
        let target = crate::convert::Target {
            format: None,
            path: out.to_string(),
        };
        all.push(render_target(file, &target, None)?);
    }
    if let (Some(path), Some(svg)) = (&args.report, report) {
        all.push(Rendered {
            path: path.clone(),
            text: svg,
            warning: None,
        });
    }
    for t in exports {
        all.push(render_target(file, t, args.out.gravity)?);
    }
    if args.out.output.as_deref() == Some("-") {
        io::write_calibration(&mut *streams.out.borrow_mut(), "standard output", file)?;
    }
    crate::convert::write_rendered(&all, |r| {
        if let Some(w) = &r.warning {
            streams.warn(w);
        }
        streams.say(&format!("wrote {}", r.path));
    })
}

/// A result refused unless it is plausible ([`twelve_pos::solver::check_plausible`]) or
/// `--force` is given (then a warning, and `forced` in the JSON).
pub(crate) fn accept(
    args: &Args,
    cal: &Calibration,
    source: &str,
    streams: &Streams,
) -> Result<(), String> {
    match twelve_pos::solver::check_plausible(cal) {
        Ok(()) => Ok(()),
        Err(e) if args.force => {
            streams.warn(&format!("warning: {source}: {e} (kept: --force)"));
            Ok(())
        }
        Err(e) => Err(format!(
            "{source}: {e}; nothing was written (--force writes it anyway, marked as forced)"
        )),
    }
}

/// Every output of `args` checked before the work starts (see [`crate::outputs::check`]).
fn check_outputs(args: &Args, exports: &[crate::convert::Target]) -> Result<(), String> {
    let mut outs: Vec<(&str, &str)> = Vec::new();
    outs.extend(args.out.output.as_deref().map(|p| ("--output", p)));
    outs.extend(args.report.as_deref().map(|p| ("--report", p)));
    outs.extend(exports.iter().map(|t| ("--export", t.path.as_str())));
    let ins: Vec<&str> = [
        &args.input,
        &args.log,
        &args.live,
        &args.noise,
        &args.positions,
        &args.regions,
    ]
    .into_iter()
    .flatten()
    .map(String::as_str)
    .collect();
    crate::outputs::check(&outs, &ins, &["--output"])
}

/// The calibration of one recording, its JSON file, and the report SVG when asked for.
pub(crate) type FileResult = (Calibration, twelve_pos::CalibrationFile, Option<String>);

/// The method `args` ask for (least squares for static files, auto for logs).
fn method_of(args: &Args, is_static: bool) -> Method {
    args.solve.method.unwrap_or(if is_static {
        Method::LeastSquares
    } else {
        Method::Auto
    })
}

/// Calibrates one recording (static samples, or a log) with the settings of `args`;
/// returns the calibration, its JSON file with the run's provenance and the report SVG
/// (logs with `--report`), which the caller writes after the JSON.
pub(crate) fn calibrate_file(
    args: &Args,
    path: &str,
    is_static: bool,
    table: &PositionTable,
    streams: &Streams,
) -> Result<FileResult, Box<dyn std::error::Error>> {
    let method = method_of(args, is_static);
    if !is_static && !method.orientation_unknown() {
        return Err(format!("{path}: a log records unknown orientations: use --method auto (the default for logs), faces or orientation-free").into());
    }
    let solver = solver(args, method)?;
    let prefilter = prefilter(args)?;
    if !is_static {
        let (cal, intervals, cv, report, gyro) =
            from_log(args, path, prefilter.as_ref(), solver.as_ref(), streams)?;
        let mut file = json_file(
            args,
            &cal,
            prefilter.name(),
            Recording::Intervals(intervals),
        );
        file.provenance.cross_validation = cv;
        file.provenance.gyro = gyro;
        return Ok((cal, file, report));
    }
    // Orientation-free without --positions: every position number present is one
    // hand-placed pose (any count, numbers need not be contiguous), as a log's still
    // intervals are.
    let no_table = method.orientation_unknown() && args.positions.is_none();
    let (samples, table_used, positions) = if no_table {
        let poses = io::read_static_by_number(path)?.into_iter().map(|(_, s)| s);
        (poses.collect(), None, NO_TABLE)
    } else {
        (
            io::read_static_csv(path, table.len())?,
            Some(table),
            table.name(),
        )
    };
    let lv = solve_levels(args, prefilter.as_ref(), &samples, table_used, streams)?;
    let cal = solver.solve(&lv).map_err(|e| format!("{path}: {e}"))?;
    accept(args, &cal, path, streams)?;
    streams.say(&format!(
        "{path}: {} positions ({positions}), {} samples, prefilter {}",
        lv.len(),
        samples.iter().map(Vec::len).sum::<usize>(),
        prefilter.name()
    ));
    streams.say(&calibration_text(&cal, None, "sensor units"));
    let file = json_file(
        args,
        &cal,
        prefilter.name(),
        Recording::Positions(positions),
    );
    Ok((cal, file, None))
}

/// The `positions` of a static file solved without a table.
const NO_TABLE: &str = "none: hand-placed poses by position number";

/// Options given whose use depends on another option's value, each as a warning line
/// (the options a job does not take at all are not offered by its subcommand).
pub fn ignored_options(args: &Args, method: Method) -> Vec<String> {
    let mut out = Vec::new();
    let mut check = |given: bool, what: &str, needs: &str| {
        if given {
            out.push(format!("{what} is ignored without {needs}"));
        }
    };
    let f = &args.filter;
    let rpf = f.prefilter == PrefilterKind::Rpf;
    for (given, name) in [
        (f.particles.is_some(), "--particles"),
        (f.kernel.is_some(), "--kernel"),
        (f.resampler.is_some(), "--resampler"),
        (f.likelihood.is_some(), "--likelihood"),
        (f.nu.is_some(), "--nu"),
    ] {
        check(given && !rpf, name, "--prefilter rpf");
    }
    let paper = method == Method::Paper;
    check(
        args.paper.alpha.is_some() && !paper,
        "--alpha",
        "--method paper",
    );
    check(
        args.paper.beta.is_some() && !paper,
        "--beta",
        "--method paper",
    );
    // A batch may hold logs and static files: its --model is not ignored.
    let s = &args.solve;
    check(
        s.model.is_some()
            && !matches!(method, Method::OrientationFree | Method::Auto)
            && args.batch.is_none(),
        "--model",
        "--method orientation-free or auto",
    );
    let faces = matches!(method, Method::Faces | Method::Auto);
    for (given, name) in [
        (s.face_tolerance_deg.is_some(), "--face-tolerance-deg"),
        (s.face_tilt_deg.is_some(), "--face-tilt-deg"),
    ] {
        check(given && !faces, name, "--method faces or auto");
    }
    check(
        args.gyro.gyro_counts_per_dps.is_some()
            && args.gyro.gyro_unit != Some(crate::gyro_cli::GyroUnit::Counts),
        "--gyro-counts-per-dps",
        "--gyro-unit counts",
    );
    check(
        args.out.gravity.is_some() && args.out.export.is_empty(),
        "--gravity",
        "--export",
    );
    out
}

pub(crate) fn position_table(args: &Args) -> Result<PositionTable, Box<dyn std::error::Error>> {
    let Some(name) = args.positions.as_deref() else {
        return Ok(PositionTable::paper_twelve());
    };
    if let Some(table) = PositionTable::built_in(name) {
        return Ok(table);
    }
    if !std::path::Path::new(name).exists() {
        return Err(format!(
            "--positions {name}: neither a table file (no such file) nor a built-in table ({})",
            PositionTable::BUILT_IN.join(", ")
        )
        .into());
    }
    Ok(io::read_positions_csv(name)?)
}

pub(crate) fn solver(args: &Args, method: Method) -> Result<Box<dyn Solver>, twelve_pos::Error> {
    Ok(match method {
        Method::Paper => Box::new(Paper::new(
            args.paper.alpha.unwrap_or(0.5),
            args.paper.beta.unwrap_or(0.5),
        )?),
        Method::LeastSquares => Box::new(LeastSquares::default()),
        Method::Ferraris => Box::new(Ferraris),
        Method::OrientationFree => Box::new(orientation_free(args)),
        Method::Faces => Box::new(faces(args)?),
        Method::Auto => Box::new(
            Auto::default()
                .with_faces(faces(args)?)
                .with_orientation_free(orientation_free(args)),
        ),
    })
}

fn orientation_free(args: &Args) -> OrientationFree {
    OrientationFree::default().with_model(match args.solve.model.unwrap_or(ModelArg::Auto) {
        ModelArg::Auto => ModelSelection::Auto,
        ModelArg::Full => ModelSelection::Fixed(NormModel::Full),
        ModelArg::Scale => ModelSelection::Fixed(NormModel::Scale),
    })
}

fn faces(args: &Args) -> Result<Faces, twelve_pos::Error> {
    let mut f = Faces::default();
    if let Some(deg) = args.solve.face_tolerance_deg {
        f = f.with_tolerance_deg(deg)?;
    }
    if let Some(deg) = args.solve.face_tilt_deg {
        f = f.with_tilt_sd_deg(deg)?;
    }
    Ok(f)
}

fn prefilter(args: &Args) -> Result<Box<dyn Prefilter>, Box<dyn std::error::Error>> {
    Ok(match args.filter.prefilter {
        PrefilterKind::Mean => Box::new(Mean),
        PrefilterKind::Median => Box::new(Median),
        PrefilterKind::Rpf => Box::new(rpf_prefilter(args)?),
    })
}

/// The levels of `samples`, with the RPF prefilter's running time estimated first
/// ([`rpf_gate`]) and progress lines when it is long.
fn solve_levels<S: AsRef<[Vector3<f64>]> + Sync>(
    args: &Args,
    prefilter: &dyn Prefilter,
    samples: &[S],
    table: Option<&PositionTable>,
    streams: &Streams,
) -> Result<Vec<Level>, Box<dyn std::error::Error>> {
    let progress = progress_lines(rpf_gate(args, samples, streams)?);
    Ok(levels_with_progress(prefilter, samples, table, &progress)?)
}

/// The RPF prefilter's running time estimated before it runs: refused above
/// [`MAX_PREFILTER_TIME`] (unless `--force`), announced above 10 s. Returns whether to
/// print progress lines.
fn rpf_gate<S: AsRef<[Vector3<f64>]>>(
    args: &Args,
    samples: &[S],
    streams: &Streams,
) -> Result<bool, Box<dyn std::error::Error>> {
    if args.filter.prefilter != PrefilterKind::Rpf {
        return Ok(false);
    }
    let estimate = estimate_rpf_time(args, samples)?;
    if estimate > MAX_PREFILTER_TIME && !args.force {
        return Err(format!(
            "the RPF prefilter with {} particles would take about {} on this machine; use fewer particles (the default 1000 reaches the noise limit at these lengths, see the README) or --force",
            args.filter.particles.unwrap_or(1000),
            human(estimate)
        )
        .into());
    }
    if estimate > SLOW_PREFILTER {
        streams.warn(&format!(
            "RPF prefilter: {} positions, estimated {}",
            samples.len(),
            human(estimate)
        ));
        return Ok(streams.progress);
    }
    Ok(false)
}

/// Progress lines with elapsed and remaining time, when `show`. Called from the worker
/// threads: straight to the process' stderr, which is where progress was asked for (a
/// terminal).
fn progress_lines(show: bool) -> impl Fn(usize, usize) + Sync {
    let start = Instant::now();
    move |done: usize, total: usize| {
        if show {
            let t = start.elapsed();
            let left = t.mul_f64((total - done) as f64 / done as f64);
            eprintln!(
                "  {done}/{total} positions, {} elapsed, about {} left",
                human(t),
                human(left)
            );
        }
    }
}

/// The RPF prefilter's time on `samples` with the command line's settings
/// ([`RpfPrefilter::estimate_duration`]).
fn estimate_rpf_time<S: AsRef<[Vector3<f64>]>>(
    args: &Args,
    samples: &[S],
) -> Result<Duration, Box<dyn std::error::Error>> {
    let particles = args.filter.particles.unwrap_or(1000);
    Ok(rpf_prefilter_with(args, particles)?.estimate_duration(samples)?)
}

/// "3.2 s", "4 min", "2.5 h".
fn human(d: Duration) -> String {
    let s = d.as_secs_f64();
    if s < 120.0 {
        format!("{s:.1} s")
    } else if s < 7200.0 {
        format!("{:.0} min", s / 60.0)
    } else {
        format!("{:.1} h", s / 3600.0)
    }
}

/// A `--window` shorter than the detector's least window (7 samples at the log's rate) is
/// widened to it: said, with the width used, rather than silently.
fn warn_short_window(args: &Args, log: &twelve_pos::Log, path: &str, report: &Streams) {
    let (Some(w), [t0, .., t1]) = (args.detect.window, log.t.as_slice()) else {
        return;
    };
    let dt = (t1 - t0) / (log.t.len() - 1) as f64;
    if dt > 0.0 && w < 7.0 * dt {
        report.warn(&format!(
            "warning: {path}: --window {w} s is {:.1} samples at {:.4} Hz; the detector uses its least window, 7 samples ({:.3} s)",
            w / dt,
            1.0 / dt,
            7.0 * dt
        ));
    }
}

/// The log's result: the calibration, its intervals and its cross-validation (JSON), and
/// the report SVG when asked for, and the gyroscope's calibration (JSON) when the log has one.
type LogResult = (
    Calibration,
    Vec<IntervalRecord>,
    Option<BTreeMap<String, CrossValidated>>,
    Option<String>,
    Option<twelve_pos::gyro::GyroRecord>,
);

/// Calibrates from a continuous log: detects the still intervals, reduces and solves
/// them; returns the calibration, the intervals and the cross-validation for the JSON.
fn from_log(
    args: &Args,
    path: &str,
    prefilter: &dyn Prefilter,
    solver: &dyn Solver,
    report: &Streams,
) -> Result<LogResult, Box<dyn std::error::Error>> {
    let (mut log, layout) = io::read_log_with_layout(path, &log_format(args)?)?;
    warn_short_window(args, &log, path, report);
    // A part column marks a session cut into parts and joined; a session list labels
    // regions of one continuous recording, which is not cut.
    cut_at_parts(&mut log, &layout.parts);
    let parts = match &args.regions {
        Some(list) => {
            let parts = io::read_regions_json(list)?;
            if let Some(p) = parts.iter().find(|p| p.end > log.t.len()) {
                return Err(format!(
                    "--regions {list}: region {} ends at sample {}, after the log's {} samples",
                    p.label,
                    p.end,
                    log.t.len()
                )
                .into());
            }
            parts
        }
        None => layout.parts.clone(),
    };
    twelve_pos::detect::check_axes(&log).map_err(|e| format!("{path}: {e}"))?;
    let found = detector(args)?
        .detect(&log)
        .map_err(|e| format!("{path}: {e}"))?;
    twelve_pos::detect::check_moved(&log, &found).map_err(|e| format!("{path}: {e}"))?;
    // Short holds against every still interval found: a clipped one left out next is
    // not a hold "too short to use".
    let short = short_holds(args, &log, &found)?;
    let found = without_clipped(found, &log, path, report);
    let series: Vec<&[Vector3<f64>]> = found
        .iter()
        .map(|iv| &log.samples[iv.start..iv.end])
        .collect();
    let progress = progress_lines(rpf_gate(args, &series, report)?);
    let detected = found.len();
    // The library's steps after detection (plausibility is `accept`'s, with --force).
    let LogCalibrated {
        calibration: cal,
        intervals: found,
        levels: lv,
        ..
    } = LogCalibration::default()
        .with_prefilter(prefilter)
        .with_solver(solver)
        .with_plausibility_check(false)
        .with_progress(&progress)
        .solve(&log, found)
        .map_err(|e| format!("{path}: {detected} still intervals detected: {e}"))?;
    accept(args, &cal, path, report)?;
    report.say(&format!(
        "{path}: {} samples, {} still intervals detected, prefilter {}",
        log.t.len(),
        found.len(),
        prefilter.name()
    ));
    report.say(&format!("  read: {layout}"));
    if args.regions.is_some() {
        let names: Vec<&str> = parts.iter().map(|p| p.label.as_str()).collect();
        report.say(&format!("  regions: {}", names.join(", ")));
    }
    if layout.parts.len() > 1 {
        let parts: Vec<String> = layout
            .parts
            .iter()
            .map(|p| format!("{} ({} samples)", p.label, p.end - p.start))
            .collect();
        report.say(&format!(
            "  parts: {}; each part its own recording (a session cut into parts and joined): no still interval or gyroscope move runs across a part boundary, whose times are held {PART_HOLE_S} s apart",
            parts.join(", ")
        ));
    }
    let holes: Vec<_> = twelve_pos::detect::gaps(&log.t)
        .into_iter()
        .filter(|g| !layout.parts.iter().any(|p| p.start == g.before + 1))
        .collect();
    if let Some(longest) = holes
        .iter()
        .max_by(|a, b| a.length_s.total_cmp(&b.length_s))
    {
        report.say(&format!(
            "  {} gap{} in the time column (samples lost; the longest {:.3} s at t = {:.2} s): no still interval (nor gyroscope move) runs across one",
            holes.len(),
            if holes.len() == 1 { "" } else { "s" },
            longest.length_s,
            longest.t
        ));
    }
    for (k, (iv, r)) in found.iter().zip(&cal.norm_residuals).enumerate() {
        let mid = (iv.start + iv.end) / 2;
        let label = parts
            .iter()
            .find(|p| (p.start..p.end).contains(&mid))
            .map_or(String::new(), |p| format!("  part {}", p.label));
        let face = cal
            .faces
            .as_ref()
            .and_then(|f| f.per_pose.get(k).copied().flatten())
            .map_or(String::new(), |f| format!("  face {f}"));
        report.say(&format!(
            "  pose {:2}: {:8.2} - {:8.2} s  ({} samples)  norm residual {:+.3} mg{face}{label}",
            k + 1,
            iv.t_start,
            iv.t_end,
            iv.end - iv.start,
            r * 1e3
        ));
    }
    if !short.is_empty() {
        let list: Vec<String> = short
            .iter()
            .map(|iv| format!("{:.2} s at {:.2} s", iv.t_end - iv.t_start, iv.t_start))
            .collect();
        report.warn(&format!(
            "note: {path}: {} hold{} too short to use (under --min-duration {} s): {}; hold each pose for a second or more, or give --min-duration {:.2} to use them (their levels are noisier)",
            short.len(),
            if short.len() == 1 { " was" } else { "s were" },
            detector(args)?.min_duration_s(),
            list.join(", "),
            short
                .iter()
                .map(|iv| iv.t_end - iv.t_start)
                .fold(f64::INFINITY, f64::min)
                .max(0.05)
                * 0.95
        ));
    }
    report.say(&calibration_text(&cal, None, "sensor units"));
    for w in crate::weak_warnings(&cal) {
        report.warn(&w);
    }
    let intervals = found
        .iter()
        .zip(&lv)
        .map(|(iv, l)| IntervalRecord::new(iv, l))
        .collect();
    let cv = match args.cross_validate {
        Some(k) => Some(cross_validation(solver, &lv, k, report)?),
        None => None,
    };
    // A session list's turn regions are the turns themselves, between detected poses;
    // a part column's turn parts hold their holds too, cut off from the poses.
    let held = with_turn_holds(&log, &found, &layout.parts, report);
    let gyro = crate::gyro_cli::calibrate(args, path, &log.t, &held, &cal, report)?;
    let title = crate::title_name(path);
    let svg = match (&args.report, &gyro) {
        (None, _) => None,
        (Some(_), None) => Some(twelve_pos::report::render_svg(&cal, &lv, title)?),
        (Some(_), Some(g)) => Some(twelve_pos::report::render_svg_with_gyro(
            &cal, &lv, title, g,
        )?),
    };
    Ok((cal, intervals, cv, svg, gyro))
}

/// Parts whose label ends in `rot` (imucal's `x_rot`, `y_rot`, `z_rot`) are turns: the
/// hand holds the box briefly before and after, and the part's first and last
/// [`TURN_HOLD_SEARCH_S`] hold its quietest [`TURN_HOLD_S`]. Those holds join the
/// detected poses for the gyroscope (not for the accelerometer), so each turn is a move
/// from its start to its end; a hold that overlaps a detected pose is that pose.
/// The still intervals less those with an axis at the sensor's limit
/// ([`twelve_pos::clipping`]), each left out named on stderr.
fn without_clipped(
    found: Vec<twelve_pos::detect::StillInterval>,
    log: &twelve_pos::Log,
    path: &str,
    report: &Streams,
) -> Vec<twelve_pos::detect::StillInterval> {
    let ranges: Vec<_> = found.iter().map(|iv| iv.start..iv.end).collect();
    let clipped = twelve_pos::clipping::clipped_poses(&log.samples, &ranges);
    if clipped.is_empty() {
        return found;
    }
    let what: Vec<String> = clipped
        .iter()
        .map(|c| {
            format!(
                "t = {:.1} s: {} at {} ({:.0} % of its samples)",
                found[c.interval].t_start,
                ["x", "y", "z"][c.axis],
                c.value,
                100.0 * c.share
            )
        })
        .collect();
    report.warn(&format!(
        "warning: {path}: {} still interval{} clipped (an axis at the sensor's limit, its reading not gravity's): {}; left out (a wider range records them)",
        what.len(),
        if what.len() == 1 { "" } else { "s" },
        what.join("; ")
    ));
    found
        .into_iter()
        .enumerate()
        .filter(|(k, _)| !clipped.iter().any(|c| c.interval == *k))
        .map(|(_, iv)| iv)
        .collect()
}

fn with_turn_holds(
    log: &twelve_pos::Log,
    found: &[twelve_pos::detect::StillInterval],
    parts: &[io::Part],
    report: &Streams,
) -> Vec<twelve_pos::detect::StillInterval> {
    let mut out = found.to_vec();
    // The median step (parts are held apart by holes, which the median ignores).
    let mut steps: Vec<f64> = log.t.windows(2).map(|w| w[1] - w[0]).collect();
    if steps.is_empty() {
        return out;
    }
    steps.sort_by(f64::total_cmp);
    let dt = steps[steps.len() / 2];
    let samples = |s: f64| (s / dt).round() as usize;
    let (hold, search) = (samples(TURN_HOLD_S).max(3), samples(TURN_HOLD_SEARCH_S));
    let mut added = Vec::new();
    for p in parts
        .iter()
        .filter(|p| p.label.to_ascii_lowercase().ends_with("rot"))
    {
        let ends = [
            p.start..(p.start + search).min(p.end),
            p.end.saturating_sub(search).max(p.start)..p.end,
        ];
        for range in ends {
            let Some(iv) = twelve_pos::detect::quietest(log, range, hold) else {
                continue;
            };
            if !out.iter().any(|f| f.start < iv.end && iv.start < f.end) {
                out.push(iv);
                added.push(p.label.as_str());
            }
        }
    }
    if !added.is_empty() {
        added.dedup();
        report.say(&format!(
            "  turn parts {}: the quietest {TURN_HOLD_S} s of each one's first and last {TURN_HOLD_SEARCH_S} s taken as its holds for the gyroscope",
            added.join(", ")
        ));
    }
    out.sort_by_key(|iv| iv.start);
    out
}

/// Holds still long enough for a level (half the minimum duration, at least one detection
/// window) that the minimum duration left out and that overlap no pose used: what a
/// session of short holds (cheap boards, 0.7-2 s) should be told it lost.
fn short_holds(
    args: &Args,
    log: &twelve_pos::Log,
    found: &[twelve_pos::detect::StillInterval],
) -> Result<Vec<twelve_pos::detect::StillInterval>, Box<dyn std::error::Error>> {
    let d = detector(args)?;
    let shortest = (d.min_duration_s() / 2.0).max(d.window_s());
    if shortest >= d.min_duration_s() {
        return Ok(Vec::new());
    }
    // A log the relaxed rule cannot read is not this note's to report.
    let Ok(relaxed) = d.with_min_duration(shortest)?.detect(log) else {
        return Ok(Vec::new());
    };
    Ok(relaxed
        .into_iter()
        .filter(|iv| !found.iter().any(|f| f.start < iv.end && iv.start < f.end))
        .collect())
}

/// The length of a labelled turn's hold, s.
const TURN_HOLD_S: f64 = 0.25;
/// Where a labelled turn's holds are looked for: its first and last this many s.
const TURN_HOLD_SEARCH_S: f64 = 1.5;

/// The hole left between two parts of a log with a label column, s.
const PART_HOLE_S: f64 = 1.0;

/// A log whose label column cuts it into parts (imucal's annotated session: the parts of
/// a longer recording, joined, their sample index renumbered) is not continuous at a part
/// boundary: the sensor turned from one face to the next between the two samples, unseen.
/// Each boundary gets a hole of [`PART_HOLE_S`] in the times, which the library reads as
/// lost samples: no still interval, and no gyroscope move, runs across it.
fn cut_at_parts(log: &mut twelve_pos::Log, parts: &[io::Part]) {
    if parts.len() < 2 {
        return;
    }
    for (k, p) in parts.iter().enumerate().skip(1) {
        for t in &mut log.t[p.start..p.end] {
            *t += PART_HOLE_S * k as f64;
        }
    }
}

/// `--cross-validate K`: the chosen solver and the fixed full and scale models scored on
/// held-out poses, printed and as JSON.
fn cross_validation(
    solver: &dyn Solver,
    lv: &[Level],
    folds: usize,
    report: &Streams,
) -> Result<BTreeMap<String, CrossValidated>, Box<dyn std::error::Error>> {
    let full = OrientationFree::default().with_model(ModelSelection::Fixed(NormModel::Full));
    let scale = OrientationFree::default().with_model(ModelSelection::Fixed(NormModel::Scale));
    let candidates: [(&str, &dyn Solver); 3] =
        [("chosen", solver), ("full", &full), ("scale", &scale)];
    // More folds than a session has poses to hold out is leave-one-out: said, not refused
    // (the pose count is known only after detection).
    let asked = folds;
    let folds = folds.min(lv.len().saturating_sub(1)).max(2);
    let lowered = if folds < asked {
        format!(
            " (lowered from {asked}: {} poses, one held out per fold)",
            lv.len()
        )
    } else {
        String::new()
    };
    report.say(&format!(
        "cross-validation, {folds} folds{lowered} (poses i mod {folds} held out, pose 1 kept): held-out norm error, mg"
    ));
    let mut scores = BTreeMap::new();
    for (name, s) in candidates {
        match twelve_pos::validate::cross_validate(s, lv, folds) {
            Ok(cv) => {
                let z = cv
                    .z_rms
                    .map_or(String::new(), |z| format!(", rms of error / stated {z:.2}"));
                report.say(&format!("  {name:6}: rms {:.3} mg{z}", cv.rms_mg));
                scores.insert(name.into(), CrossValidated::Scored(cv));
            }
            Err(e) => {
                report.say(&format!("  {name:6}: not scored: {e}"));
                let error = e.to_string();
                scores.insert(name.into(), CrossValidated::Failed { error });
            }
        }
    }
    Ok(scores)
}

/// The noise model of `--noise`, if given.
fn noise_model(
    args: &Args,
) -> Result<Option<twelve_pos::noise::NoiseModel>, Box<dyn std::error::Error>> {
    let Some(path) = &args.noise else {
        return Ok(None);
    };
    let model = twelve_pos::noise::read_noise_model(path).map_err(|e| match e {
        twelve_pos::Error::InvalidSetting { .. } => format!("--noise {path}: {e}"),
        e => format!("--noise {e}"),
    })?;
    Ok(Some(model))
}

pub(crate) fn detector(args: &Args) -> Result<Detector, Box<dyn std::error::Error>> {
    let mut d = Detector::default();
    if let Some(n) = noise_model(args)? {
        d = d.with_noise_model(&n)?;
    }
    if let Some(w) = args.detect.window {
        d = d.with_window(w)?;
    }
    if let Some(f) = args.detect.threshold_factor {
        d = d.with_threshold_factor(f)?;
    }
    if let Some(m) = args.detect.min_duration {
        d = d.with_min_duration(m)?;
    }
    Ok(d)
}

/// The calibration JSON with the run's provenance.
pub(crate) fn json_file(
    args: &Args,
    cal: &Calibration,
    prefilter: &str,
    recording: Recording,
) -> twelve_pos::CalibrationFile {
    let mut file = cal.to_file();
    let p = &mut file.provenance;
    p.prefilter = Some(prefilter.into());
    // Only a forced result gets here implausible: the file says so.
    p.forced = twelve_pos::solver::check_plausible(cal)
        .err()
        .map(|e| e.to_string());
    let simulated =
        args.input.is_none() && args.log.is_none() && args.live.is_none() && args.batch.is_none();
    let units = match (&args.solve.units, simulated) {
        (Some(u), _) => u.clone(),
        (None, true) => "m/s^2 (simulated)".into(),
        (None, false) => "sensor units".into(),
    };
    p.units = Some(units);
    match recording {
        Recording::Positions(name) => p.positions = Some(name.into()),
        Recording::Intervals(iv) => p.intervals = Some(iv),
    }
    file
}

/// What a calibration file records of its recording: the position table used (static
/// samples), or the still intervals found (a log or a live stream).
pub(crate) enum Recording<'a> {
    /// The name of the position table, or [`NO_TABLE`].
    Positions(&'a str),
    /// Each still interval.
    Intervals(Vec<IntervalRecord>),
}

/// The log format configured from the command line.
pub fn log_format(args: &Args) -> Result<io::LogFormat, Box<dyn std::error::Error>> {
    args.layout.format()
}

/// The RPF prefilter configured from the command line.
pub fn rpf_prefilter(args: &Args) -> Result<RpfPrefilter, Box<dyn std::error::Error>> {
    let particles = args.filter.particles.unwrap_or(1000);
    if particles < MIN_PARTICLES && !args.force {
        return Err(format!(
            "--particles {particles}: below {MIN_PARTICLES} particles the filter's posterior is a handful of points and its stated standard error does not hold (with 2-10, levels 10-41 stated standard deviations off were seen); use the default 1000, or --force"
        )
        .into());
    }
    rpf_prefilter_with(args, particles)
}

/// Fewest RPF particles accepted without `--force`.
pub const MIN_PARTICLES: usize = 100;

fn rpf_prefilter_with(
    args: &Args,
    particles: usize,
) -> Result<RpfPrefilter, Box<dyn std::error::Error>> {
    let likelihood = match args.filter.likelihood.unwrap_or(LikelihoodArg::StudentT) {
        LikelihoodArg::Gaussian => Likelihood::Gaussian,
        LikelihoodArg::StudentT => Likelihood::StudentT {
            nu: args.filter.nu.unwrap_or(twelve_pos::prefilter::DEFAULT_NU),
        },
    };
    let mut pf = RpfPrefilter::default();
    if let Some(n) = noise_model(args)? {
        pf = pf.with_noise_model(&n)?;
    }
    Ok(pf
        .with_particles(particles)?
        .with_likelihood(likelihood)?
        .with_kernel(match args.filter.kernel.unwrap_or(KernelArg::Gaussian) {
            KernelArg::Gaussian => KernelKind::Gaussian,
            KernelArg::Epanechnikov => KernelKind::Epanechnikov,
        })
        .with_resampler(
            match args.filter.resampler.unwrap_or(ResamplerArg::Systematic) {
                ResamplerArg::Systematic => ResamplerKind::Systematic,
                ResamplerArg::Stratified => ResamplerKind::Stratified,
                ResamplerArg::Multinomial => ResamplerKind::Multinomial,
                ResamplerArg::Residual => ResamplerKind::Residual,
            },
        )
        .with_seed(args.filter.seed))
}

fn simulate(
    args: &Args,
    table: &PositionTable,
    prefilter: &dyn Prefilter,
    solver: &dyn Solver,
    report: &Streams,
) -> Result<Calibration, Box<dyn std::error::Error>> {
    let truth = paper_like_sensor();
    let sim = SensorSim::new(truth.clone()).with_noise(Vector3::repeat(PAPER_NOISE_MPS2));
    let mut rng = StdRng::seed_from_u64(args.filter.seed);
    let rec = sim.static_session(table.forces(), 2000, &mut rng)?;
    let lv = solve_levels(args, prefilter, &rec.samples, Some(table), report)?;
    let cal = solver.solve(&lv)?;
    if args.quiet {
        return Ok(cal);
    }
    report.say(&format!(
        "simulated session: {} positions ({}), 50 Hz x 40 s each, noise {PAPER_NOISE_MPS2} m/s^2, seed {}, prefilter {}",
        table.len(),
        table.name(),
        args.filter.seed,
        prefilter.name()
    ));
    report.say(&calibration_text(&cal, Some(&truth), "m/s^2"));
    // A turntable pitch sweep (paper Table 4) and a roll sweep, 10 s per stop.
    let angles = sweep::paper_angles();
    let pitch = sweep::simulate(&sim, Axis::Pitch, &angles, 500, &mut rng)?;
    let roll = sweep::simulate(&sim, Axis::Roll, &angles, 500, &mut rng)?;
    let nominal = nominal_mps2();
    let pt = SweepTable::evaluate(Axis::Pitch, &pitch, &nominal, &cal.model);
    let rt = SweepTable::evaluate(Axis::Roll, &roll, &nominal, &cal.model);
    report.say("\npitch sweep (before = nominal 9.80665 m/s^2 per g, after = calibrated):");
    report.say(&pt.to_string());
    let mut rmse = RmseTable::default();
    rmse.push(
        "uncalibrated",
        &SweepTable::evaluate(Axis::Roll, &roll, &nominal, &nominal),
        &SweepTable::evaluate(Axis::Pitch, &pitch, &nominal, &nominal),
    );
    rmse.push(cal.method.clone(), &rt, &pt);
    report.say("");
    report.say(&rmse.to_string());
    Ok(cal)
}
