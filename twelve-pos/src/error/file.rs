//! Files and named streams that cannot be read or written as asked.

use std::path::PathBuf;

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

#[cfg(feature = "io")]
/// serde_json's message without its trailing " at line L column C" (the error names them
/// first already).
fn json_message(e: &serde_json::Error) -> String {
    let text = e.to_string();
    let tail = format!(" at line {} column {}", e.line(), e.column());
    text.strip_suffix(&tail)
        .map_or(text.clone(), str::to_string)
}
