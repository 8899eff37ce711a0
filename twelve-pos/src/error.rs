use std::path::PathBuf;

/// Errors of the `twelve-pos` crate. Positions are reported **1-based**, as in the files.
///
/// What callers do decides the split: a file that cannot be read or written (malformed
/// text, a missing file, an implausible time column) is one variant,
/// [`File`](Error::File), holding a [`FileError`] with the path, line and column; the
/// other variants are about the data and the settings, and they are all a solver, a
/// prefilter or the detector returns.
#[derive(Debug, Clone, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A file (or named stream) that cannot be read or written as asked.
    #[error(transparent)]
    File(#[from] FileError),
    /// A sample is NaN or infinite.
    #[error("position {position}, sample {sample}, axis {axis}: value is not finite")]
    NonFinite {
        /// 1-based position.
        position: usize,
        /// 1-based sample index within the position.
        sample: usize,
        /// `'x'`, `'y'` or `'z'`.
        axis: char,
    },
    /// A position has no samples.
    #[error("position {position} has no samples")]
    EmptyPosition {
        /// 1-based position.
        position: usize,
    },
    /// The data do not cover every position of the table.
    #[error(
        "position {position} of {expected} has no samples (the table in use has {expected} positions)"
    )]
    MissingPosition {
        /// 1-based position that is missing.
        position: usize,
        /// Number of positions the table has.
        expected: usize,
    },
    /// More sample series than the table has positions: which series belong to which
    /// position cannot be told.
    #[error(
        "{given} sample series for a table of {expected} positions: one series per table position, in order"
    )]
    ExtraPositions {
        /// Number of series given.
        given: usize,
        /// Number of positions the table has.
        expected: usize,
    },
    /// A level without a known reference force was given to a solver that needs one.
    #[error("level {position} has no reference specific force; this solver needs known positions")]
    NoReference {
        /// 1-based level index.
        position: usize,
    },
    /// Too few positions for the solver.
    #[error("{solver} needs at least {needed} position{}, got {got}; {advice}", if *needed == 1 { "" } else { "s" })]
    TooFewPositions {
        /// The solver's name.
        solver: &'static str,
        /// Minimum number.
        needed: usize,
        /// Number given.
        got: usize,
        /// What to record instead.
        advice: &'static str,
    },
    /// The positions do not determine the parameters (coplanar, repeated, badly spread).
    #[error("degenerate position set: {reason} (condition number {condition:.3e})")]
    DegenerateDesign {
        /// Condition number of the (unweighted) design.
        condition: f64,
        /// Why, and what to record instead.
        reason: String,
    },
    /// A closed-form solver did not find a position with the specific force it needs.
    #[error("{solver}: no position with reference {direction} g{context}")]
    MissingDirection {
        /// The solver's name.
        solver: &'static str,
        /// `"+x"`, `"-y"`, ...
        direction: &'static str,
        /// Where it looked (e.g. " in group 2").
        context: String,
    },
    /// A setting is outside its allowed range.
    #[error("invalid {name} = {value}: {reason}")]
    InvalidSetting {
        /// Name of the setting.
        name: &'static str,
        /// The offending value.
        value: f64,
        /// What is allowed.
        reason: String,
    },
    /// The solver did not converge or could not produce a valid model.
    #[error("{solver} failed: {reason}")]
    SolverFailed {
        /// The solver's name.
        solver: &'static str,
        /// What happened and what to do.
        reason: String,
    },
    /// A result the data cannot support (see
    /// [`check_plausible`](crate::solver::check_plausible)): a scale factor not positive
    /// or not significant, or residuals far beyond placement error.
    #[error("implausible calibration: {reason}")]
    Implausible {
        /// What is wrong and the likely cause.
        reason: String,
    },
    /// A continuous log that static detection cannot use.
    #[error("unusable log: {reason}")]
    BadLog {
        /// What is wrong and what to record instead.
        reason: String,
    },
    /// A recording given for noise characterisation cannot be analysed as one: too short
    /// for three terms, or an axis that never changes.
    #[error("not a usable noise recording: {reason}")]
    NotANoiseRecording {
        /// What was found and what to record instead.
        reason: String,
    },
    /// A recording given for noise characterisation moved
    /// ([`check_still`](crate::noise::check_still)); unlike
    /// [`NotANoiseRecording`](Error::NotANoiseRecording) a caller who knows better may
    /// analyse it anyway ([`characterise_with`](crate::noise::characterise_with)).
    #[error("not a still recording: {reason}")]
    NotStill {
        /// When and by how much the sensor moved.
        reason: String,
    },
    /// An unknown or unsupported calibration format name.
    #[error("unknown or unsupported format '{name}'; formats: {known}")]
    InvalidFormat {
        /// The name given.
        name: String,
        /// The names that work here.
        known: String,
    },
    /// The calibration lacks what the format holds (a gyroscope file without a
    /// gyroscope calibration).
    #[error("{format}: {reason}")]
    NothingToExport {
        /// The format's name.
        format: String,
        /// What is missing, and how to get it.
        reason: String,
    },
    /// A calibration whose units do not fit the target format.
    #[error("{what}: {expected}")]
    UnitMismatch {
        /// What was found.
        what: String,
        /// What the format needs.
        expected: String,
    },
    /// The calibration report cannot be drawn for this calibration (not an
    /// orientation-free fit, or levels that are not the fit's).
    #[error("report: {reason}")]
    Report {
        /// What does not fit.
        reason: String,
    },
    /// An error of the underlying error model (e.g. a singular estimated `K`).
    #[error(transparent)]
    Model(#[from] accel_model::Error),
    /// An error of the particle filter.
    #[error(transparent)]
    Filter(#[from] rpf::Error),
    /// A temperature sweep or its correction ([`thermal`](crate::thermal)).
    #[error(transparent)]
    Thermal(#[from] crate::thermal::ThermalError),
}

impl Error {
    /// The hints (ways out) this error's message holds: see [`crate::hint`].
    pub fn hints(&self) -> Vec<crate::hint::Hint> {
        crate::hint::Hint::in_text(&self.to_string())
    }
}

/// A file (or named stream, such as standard input) that cannot be read or written as
/// asked: every variant names it, and a malformed one the 1-based line and column.
#[derive(Debug, Clone, thiserror::Error)]
#[non_exhaustive]
pub enum FileError {
    /// Malformed CSV input: `file:line:column: message`, or `file:line: message` when
    /// the whole line is at fault (column 0 is no column).
    #[error("{}:{line}{}: {message}", path.display(), if *column > 0 { format!(":{column}") } else { String::new() })]
    Csv {
        /// File (or source) name.
        path: PathBuf,
        /// 1-based line number.
        line: u64,
        /// 1-based column number (0 when the whole line is at fault).
        column: usize,
        /// What was wrong and what was expected.
        message: String,
    },
    /// A file could not be read or written.
    #[error("{}: {source}", path.display())]
    Io {
        /// File name.
        path: PathBuf,
        /// The operating system's error; its [`kind`](std::io::Error::kind) is reachable.
        #[source]
        source: std::sync::Arc<std::io::Error>,
    },
    /// Malformed JSON file (calibration, noise model, imported imucal file).
    #[cfg(feature = "io")]
    #[error("{}:{line}:{column}: {}{}", path.display(), if field.is_empty() || field == "." { String::new() } else { format!("field {field}: ") }, json_message(source))]
    Json {
        /// File name.
        path: PathBuf,
        /// 1-based line.
        line: usize,
        /// 1-based column.
        column: usize,
        /// Where in the document, as `white_noise_density[2]` (`.` or empty at the top).
        field: String,
        /// The JSON parser's error.
        #[source]
        source: std::sync::Arc<serde_json::Error>,
    },
    /// A file's rows do not cover every position of the table.
    #[error(
        "{}: position {position} of {expected} has no rows (the table in use has {expected} positions)",
        path.display()
    )]
    MissingPosition {
        /// File name.
        path: PathBuf,
        /// 1-based position that is missing.
        position: usize,
        /// Number of positions the table has.
        expected: usize,
    },
    /// A log's sampling interval is implausible for its time unit (e.g. milliseconds
    /// read as seconds).
    #[error(
        "{}: the median sampling interval is {} s with the time column in {unit}, outside 1 Hz to 50 kHz; {advice}",
        path.display(),
        crate::error::short(*interval_s)
    )]
    TimeScale {
        /// File name.
        path: PathBuf,
        /// Median interval between samples, seconds (as read).
        interval_s: f64,
        /// The time unit used (`"s"`, `"ms"`, `"us"`, `"ns"`).
        unit: &'static str,
        /// Which unit or option would make it plausible.
        advice: String,
    },
    /// A log read with a sample rate also has a time column, and the two disagree by more
    /// than 1 %: one of them is wrong, and which cannot be told from the file.
    #[error(
        "{}: the time column gives {} Hz (median interval) but the rate given is {given_hz} Hz; drop the rate to use the time column, {}, or {}",
        path.display(),
        (column_hz * 1e4).round() / 1e4,
        crate::hint::Hint::NameTimeColumn,
        crate::hint::Hint::TimesFromRate
    )]
    RateConflict {
        /// File name.
        path: PathBuf,
        /// The rate of the time column, Hz (from its median interval).
        column_hz: f64,
        /// The rate given, Hz.
        given_hz: f64,
    },
    /// A log timed by a sample-index column has the same index twice.
    #[error(
        "{}: the sample index {column} is {value} on both data rows {first} and {second}: two recordings joined, or a column that is not an index? Calibrate each recording alone, or {}",
        path.display(),
        crate::hint::Hint::NameTimeColumn
    )]
    RepeatedIndex {
        /// File name.
        path: PathBuf,
        /// The index column, as the header writes it.
        column: String,
        /// The repeated index.
        value: u64,
        /// 1-based data rows (samples in the file's order) that share it.
        first: usize,
        /// The later of the two.
        second: usize,
    },
}

impl FileError {
    /// The file (or stream) at fault.
    pub fn path(&self) -> &std::path::Path {
        match self {
            FileError::Csv { path, .. }
            | FileError::Io { path, .. }
            | FileError::MissingPosition { path, .. }
            | FileError::TimeScale { path, .. }
            | FileError::RateConflict { path, .. }
            | FileError::RepeatedIndex { path, .. } => path,
            #[cfg(feature = "io")]
            FileError::Json { path, .. } => path,
        }
    }
}

/// A number for a message: as written when it is short (`0.01`, `250`), in scientific
/// notation with 4 significant digits otherwise (`1.0000e308`, not 309 digits).
pub(crate) fn short(v: f64) -> String {
    let plain = v.to_string();
    if plain.len() <= 12 {
        plain
    } else {
        format!("{v:.4e}")
    }
}

#[cfg(feature = "io")]
/// serde_json's message without its trailing " at line L column C" (the error names them
/// first already).
fn json_message(e: &serde_json::Error) -> String {
    let text = e.to_string();
    let tail = format!(" at line {} column {}", e.line(), e.column());
    text.strip_suffix(&tail)
        .map_or(text.clone(), str::to_string)
}
