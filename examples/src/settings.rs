//! The settings of a calibration run, in groups that the `accel-cal` subcommands flatten
//! (each takes only the groups its job uses; [`crate::cli`]), and the choices they offer.

use clap::ValueEnum;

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
