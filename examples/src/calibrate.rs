//! The `calibrate` program's logic, kept in the library so that its behaviour on bad
//! input is tested (`tests/calibrate_cli.rs`).

use std::{
    cell::RefCell,
    io::{IsTerminal, Write},
    time::{Duration, Instant},
};

use crate::{PAPER_NOISE_MPS2, calibration_text, nominal_mps2, paper_like_sensor};
use accel_model::sim::SensorSim;
use attitude::sweep::{self, Axis, RmseTable, SweepTable};
use nalgebra::Vector3;
use rand::{SeedableRng, rngs::StdRng};
use twelve_pos::{
    Calibration, IntervalRecord, Level, PositionTable,
    detect::Detector,
    io, levels_with_progress,
    prefilter::{KernelKind, Likelihood, Mean, Median, Prefilter, ResamplerKind, RpfPrefilter},
    quality::NormModel,
    solver::{Auto, Faces, Ferraris, LeastSquares, ModelSelection, OrientationFree, Paper, Solver},
};

pub use crate::settings::{
    Args, BatchArgs, DEFAULT_SEED, DetectArgs, KernelArg, LikelihoodArg, LiveArgs, Method,
    ModelArg, OutputArgs, PaperArgs, PrefilterArgs, PrefilterKind, ResamplerArg, SolveArgs,
    TableArgs, ThermalArgs,
};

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
            let _ = writeln!(self.err.borrow_mut(), "{}", crate::hints::with_flags(text));
        }
    }

    /// A line on the error stream (warnings, estimates), also with --quiet; the
    /// library's hints named by their options ([`crate::hints`]).
    pub(crate) fn warn(&self, text: &str) {
        let _ = writeln!(self.err.borrow_mut(), "{}", crate::hints::with_flags(text));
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
            crate::log_cli::from_log(args, path, prefilter.as_ref(), solver.as_ref(), streams)?;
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
pub(crate) fn rpf_gate<S: AsRef<[Vector3<f64>]>>(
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
pub(crate) fn progress_lines(show: bool) -> impl Fn(usize, usize) + Sync {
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
