//! The `accel-cal` command line: one subcommand per job, each offering only the options
//! its job uses (clap derive), turned into the settings the programs run on.
//!
//! ```text
//! accel-cal demo                                  a simulated paper-like session
//! accel-cal static samples.csv --positions classic-six
//! accel-cal log imu0.log --rate 100 --gyro-columns 4,5,6 --output imu0.json
//! cat /dev/ttyACM0 | accel-cal live - --rate 100 --output cal.json
//! accel-cal batch units/ --output-dir out/
//! accel-cal turntable spin.csv --rpm 33.333,45
//! accel-cal thermal sweep.csv --rate 10 --export px4=thermal.params
//! accel-cal apply --calibration imu0.json --input imu0.log --rate 100
//! accel-cal allan --input still.csv --output noise.json
//! accel-cal convert --from json=imu0.json --to px4=imu0.params
//! ```
//!
//! The calibration model is `A = b + K f`: bias `b` and matrix `K` in raw sensor units,
//! specific force `f` in g (an upward axis reads +1 g); see `docs/conventions.md`.

use clap::{Parser, Subcommand};

use crate::calibrate::{
    Args, BatchArgs, DetectArgs, LiveArgs, OutputArgs, PaperArgs, PrefilterArgs, SolveArgs,
    TableArgs, ThermalArgs,
};
use crate::log_args::{GyroArgs, LogArgs};

/// Calibrate MEMS accelerometers and gyroscopes: static positions, hand-held logs, live
/// streams, batches of units, turntables and temperature sweeps.
#[derive(Debug, Parser)]
#[command(
    after_help = "Example: accel-cal log imu0.log --rate 100 --gyro-columns 4,5,6 --output imu0.json",
    name = "accel-cal",
    version,
    arg_required_else_help = true
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

/// The jobs.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Simulate a paper-like session (12 positions, 50 Hz x 40 s) and calibrate it.
    Demo(Demo),
    /// Calibrate from static samples at known positions (or hand-placed poses).
    Static(Static),
    /// Calibrate from a continuous hand-held log: still poses are detected.
    Log(Log),
    /// Calibrate while recording: guidance per pose, stops when good enough.
    Live(Live),
    /// Calibrate every recording in a directory, one unit each, in parallel.
    Batch(Batch),
    /// Calibrate a gyroscope turned at known speeds (a rate table, a record player).
    Turntable(Turntable),
    /// Fit offsets against temperature from a still sweep (chamber, warming board).
    Thermal(Thermal),
    /// Correct raw samples with a calibration (and a thermal calibration).
    Apply(crate::apply::Args),
    /// Noise of a still recording: Allan deviation and a noise model.
    Allan(crate::allan::Args),
    /// Convert a calibration to or from other tools' formats.
    Convert(crate::convert::Args),
}

/// The options every calibrating job takes.
#[derive(Debug, Clone, Default, clap::Args)]
#[command(next_help_heading = "Run")]
pub struct Run {
    /// Keep an implausible result (marked as forced) or run a slow RPF prefilter.
    #[arg(long)]
    pub force: bool,
    /// No report and no progress; errors and warnings still go to standard error.
    #[arg(long)]
    pub quiet: bool,
}

/// A noise model from `allan`.
#[derive(Debug, Clone, Default, clap::Args)]
pub struct Noise {
    /// Noise model JSON from `accel-cal allan` (still threshold, RPF noise).
    ///
    /// Noise model JSON from `accel-cal allan` on a still recording of the same sensor:
    /// sets the still threshold and the RPF's noise instead of guessing them.
    #[arg(long, value_name = "JSON")]
    pub noise: Option<String>,
}

/// Simulate a paper-like session and calibrate it.
///
/// Compares the result with the simulator's truth and with a pitch sweep (the paper's
/// Table 4).
#[derive(Debug, clap::Args)]
#[command(
    after_help = "Example: accel-cal demo --prefilter rpf --method paper",
    allow_negative_numbers = true
)]
pub struct Demo {
    #[command(flatten)]
    pub table: TableArgs,
    #[command(flatten)]
    pub solve: SolveArgs,
    #[command(flatten)]
    pub paper: PaperArgs,
    #[command(flatten)]
    pub filter: PrefilterArgs,
    #[command(flatten)]
    pub out: OutputArgs,
    #[command(flatten)]
    pub run: Run,
}

/// Calibrate from static samples `position,ax,ay,az` (raw sensor units).
#[derive(Debug, clap::Args)]
#[command(
    after_help = "Example: accel-cal static samples.csv --positions classic-six --output cal.json",
    allow_negative_numbers = true
)]
pub struct Static {
    /// Static samples CSV `position,ax,ay,az` (raw sensor units, one sample per row).
    #[arg(value_name = "FILE")]
    pub file: String,
    #[command(flatten)]
    pub table: TableArgs,
    #[command(flatten)]
    pub solve: SolveArgs,
    #[command(flatten)]
    pub paper: PaperArgs,
    #[command(flatten)]
    pub filter: PrefilterArgs,
    #[command(flatten)]
    pub out: OutputArgs,
    #[command(flatten)]
    pub run: Run,
}

/// Calibrate from a continuous log of a hand-held session.
///
/// Still poses are detected, then solved orientation-free (or as box faces); gyroscope
/// columns calibrate the gyroscope from the moves between them.
#[derive(Debug, clap::Args)]
#[command(
    after_help = "Example: accel-cal log imu0.log --rate 100 --gyro-columns 4,5,6 --output imu0.json",
    allow_negative_numbers = true
)]
pub struct Log {
    /// The log (`t,ax,ay,az` by default; most loggers' layouts are read).
    ///
    /// The log: `t,ax,ay,az` by default; metadata lines, other columns, ms/us/ns time,
    /// `;` or whitespace separators are read too.
    #[arg(value_name = "FILE")]
    pub file: String,
    /// Write a calibration report (SVG).
    ///
    /// Write a calibration report (SVG): the poses on the sphere, the norm error per
    /// pose before and after, the parameters and the model choice.
    #[arg(long, value_name = "SVG")]
    pub report: Option<String>,
    /// Also score the poses by K-fold cross-validation (held-out norm error, mg).
    #[arg(long, num_args = 0..=1, default_missing_value = "5", value_name = "K", value_parser = crate::numbers::folds)]
    pub cross_validate: Option<usize>,
    /// imucal's session list: labelled regions of the log (JSON).
    ///
    /// imucal's session list: labelled sample regions of the log
    /// (`{"x_p": {"start": 540, "end": 1271}, ...}`; a `*_rot` region is a turn).
    #[arg(long, value_name = "JSON")]
    pub regions: Option<String>,
    #[command(flatten)]
    pub noise: Noise,
    #[command(flatten)]
    pub layout: LogArgs,
    #[command(flatten)]
    pub gyro: GyroArgs,
    #[command(flatten)]
    pub detect: DetectArgs,
    #[command(flatten)]
    pub solve: SolveArgs,
    #[command(flatten)]
    pub filter: PrefilterArgs,
    #[command(flatten)]
    pub out: OutputArgs,
    #[command(flatten)]
    pub run: Run,
}

/// Calibrate while recording, from a stream.
///
/// Prints each captured pose and the direction to hold next on stderr; stops at
/// --target-mg, at the end of input, after --stall-timeout or on Ctrl-C (or SIGTERM),
/// then writes what `log` writes.
#[derive(Debug, clap::Args)]
#[command(
    after_help = "Example: cat /dev/ttyACM0 | accel-cal live - --rate 100 --output cal.json",
    allow_negative_numbers = true
)]
pub struct Live {
    /// `-` for standard input, or a device, FIFO or growing file.
    ///
    /// `-` for standard input, or a device, FIFO or growing file (the formats of `log`).
    #[arg(value_name = "SOURCE")]
    pub source: String,
    /// Write the calibration JSON here (`-` for standard output).
    #[arg(long)]
    pub output: Option<String>,
    /// Write a calibration report (SVG) after the JSON.
    #[arg(long, value_name = "SVG")]
    pub report: Option<String>,
    #[command(flatten)]
    pub noise: Noise,
    #[command(flatten)]
    pub layout: LogArgs,
    #[command(flatten)]
    pub gyro: GyroArgs,
    #[command(flatten)]
    pub detect: DetectArgs,
    #[command(flatten)]
    pub solve: SolveArgs,
    #[command(flatten)]
    pub session: LiveArgs,
    #[command(flatten)]
    pub run: Run,
}

/// Calibrate every *.csv in a directory (one unit each) in parallel.
///
/// Each is a log, or static samples with --positions; writes UNIT.json and summary.csv
/// to --output-dir and exits 1 when any unit fails.
#[derive(Debug, clap::Args)]
#[command(
    after_help = "Example: accel-cal batch units/ --output-dir out/ --max-scale-error 0.05",
    allow_negative_numbers = true
)]
pub struct Batch {
    /// The directory of recordings.
    #[arg(value_name = "DIR")]
    pub dir: String,
    #[command(flatten)]
    pub noise: Noise,
    #[command(flatten)]
    pub limits: BatchArgs,
    #[command(flatten)]
    pub table: TableArgs,
    #[command(flatten)]
    pub layout: LogArgs,
    #[command(flatten)]
    pub gyro: GyroArgs,
    #[command(flatten)]
    pub detect: DetectArgs,
    #[command(flatten)]
    pub solve: SolveArgs,
    #[command(flatten)]
    pub filter: PrefilterArgs,
    #[command(flatten)]
    pub run: Run,
}

/// Calibrate a gyroscope from a log on a turntable at known speeds.
///
/// Scale and non-orthogonality from |K_g^-1 (G - b_g)| = speed over the constant-rate
/// segments; the gyroscope's own JSON with --output.
#[derive(Debug, clap::Args)]
#[command(
    after_help = "Example: accel-cal turntable spin.csv --rpm 33.333,45 --output gyro.json",
    allow_negative_numbers = true
)]
pub struct Turntable {
    /// The log (gyroscope columns needed).
    #[arg(value_name = "FILE")]
    pub file: String,
    /// The turntable's speeds, rpm, comma-separated (e.g. 33.333,45).
    #[arg(long, alias = "turntable-rpm", required = true, value_delimiter = ',', value_name = "RPM", value_parser = crate::numbers::positive)]
    pub rpm: Vec<f64>,
    /// Write the gyroscope calibration JSON here (`-` for standard output).
    #[arg(long)]
    pub output: Option<String>,
    /// No report; errors and warnings still go to standard error.
    #[arg(long)]
    pub quiet: bool,
    #[command(flatten)]
    pub layout: LogArgs,
    #[command(flatten)]
    pub gyro: GyroArgs,
    #[command(flatten)]
    pub detect: DetectArgs,
}

/// Fit each axis's offset change against temperature from a still sweep.
///
/// Accelerometer and gyroscope, with a lag term where it predicts held-out data better;
/// --export writes PX4, ArduPilot or C parameters.
#[derive(Debug, clap::Args)]
#[command(
    after_help = "Example: accel-cal thermal sweep.csv --rate 10 --output thermal.json",
    allow_negative_numbers = true
)]
pub struct Thermal {
    /// The sweep: a still log with a temperature column.
    #[arg(value_name = "SWEEP")]
    pub sweep: String,
    /// Name of the raw output unit, recorded in the JSON (e.g. counts, m/s^2).
    #[arg(long)]
    pub units: Option<String>,
    /// Write the curves against temperature (SVG).
    ///
    /// Write the curves (SVG): readings, model and firmware curves against temperature.
    #[arg(long, value_name = "SVG")]
    pub report: Option<String>,
    /// No report; errors and warnings still go to standard error.
    #[arg(long)]
    pub quiet: bool,
    #[command(flatten)]
    pub layout: LogArgs,
    #[command(flatten)]
    pub gyro: GyroArgs,
    #[command(flatten)]
    pub columns: ThermalArgs,
    #[command(flatten)]
    pub out: OutputArgs,
}

/// What a parsed command line runs.
#[derive(Debug)]
pub enum Job {
    /// A calibration (`demo` to `thermal`).
    Calibrate(Box<Args>),
    /// `apply`.
    Apply(crate::apply::Args),
    /// `allan`.
    Allan(crate::allan::Args),
    /// `convert`.
    Convert(crate::convert::Args),
}

impl Command {
    /// The job this subcommand runs, its options in the programs' settings.
    pub fn job(self) -> Job {
        let args: Args = match self {
            Command::Apply(a) => return Job::Apply(a),
            Command::Allan(a) => return Job::Allan(a),
            Command::Convert(a) => return Job::Convert(a),
            Command::Demo(c) => c.into(),
            Command::Static(c) => c.into(),
            Command::Log(c) => c.into(),
            Command::Live(c) => c.into(),
            Command::Batch(c) => c.into(),
            Command::Turntable(c) => c.into(),
            Command::Thermal(c) => c.into(),
        };
        Job::Calibrate(Box::new(args))
    }
}

// Each calibrating subcommand's options as the run's settings ([`Args`]).
impl From<Demo> for Args {
    fn from(c: Demo) -> Self {
        Args {
            positions: c.table.positions,
            solve: c.solve,
            paper: c.paper,
            filter: c.filter,
            out: c.out,
            force: c.run.force,
            quiet: c.run.quiet,
            ..Args::default()
        }
    }
}

impl From<Static> for Args {
    fn from(c: Static) -> Self {
        Args {
            input: Some(c.file),
            positions: c.table.positions,
            solve: c.solve,
            paper: c.paper,
            filter: c.filter,
            out: c.out,
            force: c.run.force,
            quiet: c.run.quiet,
            ..Args::default()
        }
    }
}

impl From<Log> for Args {
    fn from(c: Log) -> Self {
        Args {
            log: Some(c.file),
            layout: c.layout,
            gyro: c.gyro,
            detect: c.detect,
            solve: c.solve,
            filter: c.filter,
            out: c.out,
            report: c.report,
            cross_validate: c.cross_validate,
            regions: c.regions,
            noise: c.noise.noise,
            force: c.run.force,
            quiet: c.run.quiet,
            ..Args::default()
        }
    }
}

impl From<Live> for Args {
    fn from(c: Live) -> Self {
        Args {
            live: Some(c.source),
            layout: c.layout,
            gyro: c.gyro,
            detect: c.detect,
            solve: c.solve,
            session: c.session,
            out: OutputArgs {
                output: c.output,
                ..OutputArgs::default()
            },
            report: c.report,
            noise: c.noise.noise,
            force: c.run.force,
            quiet: c.run.quiet,
            ..Args::default()
        }
    }
}

impl From<Batch> for Args {
    fn from(c: Batch) -> Self {
        Args {
            batch: Some(c.dir),
            limits: c.limits,
            positions: c.table.positions,
            layout: c.layout,
            gyro: c.gyro,
            detect: c.detect,
            solve: c.solve,
            filter: c.filter,
            noise: c.noise.noise,
            force: c.run.force,
            quiet: c.run.quiet,
            ..Args::default()
        }
    }
}

impl From<Turntable> for Args {
    fn from(c: Turntable) -> Self {
        Args {
            log: Some(c.file),
            turntable_rpm: Some(c.rpm),
            layout: c.layout,
            gyro: c.gyro,
            detect: c.detect,
            out: OutputArgs {
                output: c.output,
                ..OutputArgs::default()
            },
            quiet: c.quiet,
            ..Args::default()
        }
    }
}

impl From<Thermal> for Args {
    fn from(c: Thermal) -> Self {
        Args {
            thermal: Some(c.sweep),
            layout: c.layout,
            gyro: c.gyro,
            sweep: c.columns,
            solve: SolveArgs {
                units: c.units,
                ..SolveArgs::default()
            },
            out: c.out,
            report: c.report,
            quiet: c.quiet,
            ..Args::default()
        }
    }
}

/// The command line's definition: [`Cli`] with `-h`/`--help` printing the summary (one
/// line per option, so that it fits a terminal) and `--help-long` every option's detail,
/// on the program and on each subcommand.
pub fn command() -> clap::Command {
    fn helps(cmd: clap::Command) -> clap::Command {
        cmd.disable_help_flag(true)
            .arg(
                clap::Arg::new("help")
                    .short('h')
                    .long("help")
                    .action(clap::ArgAction::HelpShort)
                    .help("Print help (--help-long: every option in detail)"),
            )
            .arg(
                clap::Arg::new("help-long")
                    .long("help-long")
                    .action(clap::ArgAction::HelpLong)
                    .help("Print help with every option in detail")
                    .hide(true),
            )
    }
    helps(<Cli as clap::CommandFactory>::command()).mut_subcommands(helps)
}

/// Parses `argv` (the program's name first) into its job.
///
/// # Errors
/// clap's error for a malformed command line (its `exit` prints it with status 2).
pub fn parse<I, T>(argv: I) -> Result<Job, clap::Error>
where
    I: IntoIterator<Item = T>,
    T: Into<std::ffi::OsString> + Clone,
{
    let matches = command().try_get_matches_from(argv)?;
    Ok(<Cli as clap::FromArgMatches>::from_arg_matches(&matches)?
        .command
        .job())
}

/// The settings of a calibrating subcommand's command line (`demo` to `thermal`), for a
/// program that runs [`crate::calibrate::run_with`] itself.
///
/// # Errors
/// clap's error for a malformed command line or another subcommand.
pub fn calibration<I, T>(argv: I) -> Result<Args, clap::Error>
where
    I: IntoIterator<Item = T>,
    T: Into<std::ffi::OsString> + Clone,
{
    match parse(argv)? {
        Job::Calibrate(args) => Ok(*args),
        _ => Err(clap::Error::raw(
            clap::error::ErrorKind::InvalidSubcommand,
            "not a calibrating subcommand (demo, static, log, live, batch, turntable, thermal)\n",
        )),
    }
}

/// Runs `job` with the process' standard streams.
///
/// # Errors
/// Every failure, as one error.
pub fn run(job: &Job) -> Result<(), Box<dyn std::error::Error>> {
    match job {
        Job::Calibrate(args) => crate::calibrate::run(args),
        Job::Apply(a) => crate::apply::run(a, &mut std::io::stdout().lock()),
        Job::Allan(a) => crate::allan::run(a, &mut std::io::stdout().lock()),
        Job::Convert(a) => crate::convert::run(a, &mut std::io::stderr()),
    }
}

/// The subcommand form of a command line written for the former `calibrate` program,
/// whose mode was a flag: `--input F` is `static F`, `--log F` is `log F` (or `turntable
/// F` with `--turntable-rpm`), `--live S` is `live S`, `--batch D` is `batch D`,
/// `--thermal F` is `thermal F`, and no mode flag is `demo`. The other options are kept
/// as they are, so one a job does not take is refused by that job's parser.
///
/// ```
/// let old = ["calibrate", "--rate", "100", "--log", "imu0.log"];
/// let new = accel_cal::cli::from_mode_flags(old.map(String::from).to_vec());
/// assert_eq!(new, ["calibrate", "log", "imu0.log", "--rate", "100"]);
/// ```
pub fn from_mode_flags<I, T>(argv: I) -> Vec<String>
where
    I: IntoIterator<Item = T>,
    T: Into<String>,
{
    const MODES: [(&str, &str); 5] = [
        ("--input", "static"),
        ("--log", "log"),
        ("--live", "live"),
        ("--batch", "batch"),
        ("--thermal", "thermal"),
    ];
    let mut rest: Vec<String> = argv.into_iter().map(Into::into).collect();
    let program = if rest.is_empty() {
        "accel-cal".to_string()
    } else {
        rest.remove(0)
    };
    let mut mode: Option<(&str, String)> = None;
    let mut i = 0;
    while i < rest.len() && mode.is_none() {
        for (flag, sub) in MODES {
            if rest[i] == flag && i + 1 < rest.len() {
                let value = rest.remove(i + 1);
                rest.remove(i);
                mode = Some((sub, value));
                break;
            }
            if let Some(value) = rest[i].strip_prefix(&format!("{flag}=")) {
                let value = value.to_string();
                rest.remove(i);
                mode = Some((sub, value));
                break;
            }
        }
        i += 1;
    }
    let mut out = vec![program];
    match mode {
        Some(("log", file)) if rest.iter().any(|a| a.starts_with("--turntable-rpm")) => {
            out.extend(["turntable".to_string(), file]);
        }
        Some((sub, value)) => out.extend([sub.to_string(), value]),
        // Help and version are the program's, not the demo's.
        None if rest
            .first()
            .is_some_and(|a| matches!(a.as_str(), "--help" | "-h" | "--version" | "-V")) => {}
        None => out.push("demo".to_string()),
    }
    out.extend(rest);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rewrite(argv: &[&str]) -> Vec<String> {
        from_mode_flags(argv.iter().copied())
    }

    #[test]
    fn mode_flags_become_subcommands() {
        assert_eq!(rewrite(&["c"]), ["c", "demo"]);
        assert_eq!(rewrite(&["c", "--seed", "3"]), ["c", "demo", "--seed", "3"]);
        assert_eq!(
            rewrite(&["c", "--input", "s.csv"]),
            ["c", "static", "s.csv"]
        );
        assert_eq!(rewrite(&["c", "--log=a b.csv"]), ["c", "log", "a b.csv"]);
        assert_eq!(
            rewrite(&["c", "--log", "t.csv", "--turntable-rpm", "45"]),
            ["c", "turntable", "t.csv", "--turntable-rpm", "45"]
        );
        assert_eq!(
            rewrite(&["c", "--quiet", "--live", "-"]),
            ["c", "live", "-", "--quiet"]
        );
        assert_eq!(rewrite(&["c", "--help"]), ["c", "--help"]);
        // A second mode flag stays, for the subcommand's parser to refuse.
        let twice = rewrite(&["c", "--log", "a", "--batch", "d"]);
        assert_eq!(twice, ["c", "log", "a", "--batch", "d"]);
        assert!(parse(twice).is_err());
    }

    #[test]
    fn each_subcommand_gets_its_own_settings() {
        let Job::Calibrate(a) = parse(["accel-cal", "log", "x.csv", "--rate", "100"]).unwrap()
        else {
            panic!("a calibration")
        };
        assert_eq!(a.log.as_deref(), Some("x.csv"));
        assert_eq!(a.layout.rate, Some(100.0));
        assert!(a.input.is_none() && a.batch.is_none());
        let Job::Calibrate(a) =
            parse(["accel-cal", "turntable", "t.csv", "--rpm", "33.3,45"]).unwrap()
        else {
            panic!("a calibration")
        };
        assert_eq!(a.turntable_rpm, Some(vec![33.3, 45.0]));
        assert!(parse(["accel-cal", "static", "s.csv", "--window", "1"]).is_err());
        assert!(parse(["accel-cal", "live", "-", "--export", "px4=x"]).is_err());
        assert!(matches!(
            parse(["accel-cal", "convert", "--from", "json=a", "--to", "px4=b"]),
            Ok(Job::Convert(_))
        ));
        // The definition is consistent (clap's own checks).
        command().debug_assert();
    }
}
