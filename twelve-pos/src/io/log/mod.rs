//! The continuous-log reader: one reader for logs as people record them.
//!
//! What it accepts (see [`LogFormat`] for the settings):
//! - free-form metadata lines before the header (device names, dates, `key: value` lines)
//!   and comment lines anywhere (`#`, `//`, `%`); the header is the first line that names
//!   the three accelerometer columns;
//! - the accelerometer columns by name, anywhere among other columns (gyro, temperature,
//!   counters), which are ignored: named ones, or by default `ax,ay,az` or one set of
//!   their usual names (`acc_x`, `Acc_X`, `Acceleration x (m/s^2)`, ...; [`Sensor`]),
//!   case-insensitive;
//! - a time column by name (`t`, `time` or `timestamp` unless named, bare or with a unit
//!   in the name that then sets the unit unless one is given: `Time (s)`, `time_ms`), in seconds,
//!   milliseconds, microseconds or nanoseconds ([`TimeUnit`]), or none and a sample rate;
//! - comma, semicolon, tab or whitespace separators, detected from the header line (tab
//!   when its tab-separated names hold spaces, as phyphox's `Acceleration x (m/s^2)`; a
//!   semicolon or such a tab file may use decimal commas);
//! - no header at all when every line is numbers: `t ax ay az [gx gy gz ...]` (the imu_tk
//!   layout), or with a rate `ax ay az [wx wy wz ...]` (no time column unless one is named
//!   by its 1-based position); columns may be named by 1-based position (`"2"`).
//!
//! The separators are split by hand rather than with the `csv` crate because whitespace
//! runs and free-form preambles are outside what a CSV parser accepts; no log format
//! quotes its numbers.

use std::{
    io::{BufRead, BufReader, Read},
    path::{Path, PathBuf},
};

use nalgebra::Vector3;

use super::{csv_error, io_error, open, out_of_range, parse_number};
use crate::{Error, FileError, Log, MAX_ABS_READING};

mod columns;
mod layout;
mod lines;
use columns::*;
pub use columns::{ACCEL_PREFIXES, GYRO_PREFIXES, Sensor};
pub(super) use layout::Separator;
use layout::*;
pub use lines::LogLines;
pub(super) use lines::number;
use lines::*;

/// Unit of a log's time column.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[non_exhaustive]
pub enum TimeUnit {
    /// Seconds (default).
    #[default]
    Seconds,
    /// Milliseconds.
    Milliseconds,
    /// Microseconds.
    Microseconds,
    /// Nanoseconds (Android's `SensorEvent.timestamp`, ROS stamps written as integers).
    Nanoseconds,
    /// Ticks of a 10 kHz clock, 100 us each: Xsens' `SampleTimeFine`, which the reader
    /// takes as the time column of an MT Manager export.
    Ticks100us,
}

impl TimeUnit {
    /// Seconds per unit.
    pub fn seconds(self) -> f64 {
        match self {
            TimeUnit::Seconds => 1.0,
            TimeUnit::Milliseconds => 1e-3,
            TimeUnit::Microseconds => 1e-6,
            TimeUnit::Nanoseconds => 1e-9,
            TimeUnit::Ticks100us => 1e-4,
        }
    }

    fn name(self) -> &'static str {
        match self {
            TimeUnit::Seconds => "s",
            TimeUnit::Milliseconds => "ms",
            TimeUnit::Microseconds => "us",
            TimeUnit::Nanoseconds => "ns",
            TimeUnit::Ticks100us => "100 us ticks",
        }
    }
}

/// Plausible sampling intervals of an accelerometer log, seconds: 1 Hz to 50 kHz.
/// Outside, the time unit is almost surely wrong (100 Hz in ms read as seconds gives
/// 10 s), and the reader says so instead of reading on.
pub const PLAUSIBLE_INTERVAL_S: (f64, f64) = (2e-5, 1.0);

/// How to read a continuous log. Defaults: accelerometer columns `ax, ay, az`; time column
/// `t`, `time` or `timestamp` (the first present) in seconds; no rate; separator detected.
///
/// # Example
/// ```
/// use twelve_pos::io::{LogFormat, TimeUnit, parse_log};
/// // A logger's file: a preamble, gyro columns, no time column, 100 Hz.
/// let text = "MPU6050 logger v2\nrate: 100 Hz\nax,ay,az,gx,gy,gz\n12,-40,16390,1,2,3\n10,-38,16385,1,2,3\n";
/// let log = parse_log(text.as_bytes(), "log.csv", &LogFormat::default().with_rate(100.0)?)?;
/// assert_eq!(log.t, vec![0.0, 0.01]);
/// assert_eq!(log.samples[1].z, 16385.0);
/// // Time in milliseconds, semicolons, custom names.
/// let text = "time;acc_x;acc_y;acc_z\n0;0;0;1\n10;0;0;1\n";
/// let fmt = LogFormat::default().with_columns(["acc_x", "acc_y", "acc_z"]).with_time_unit(TimeUnit::Milliseconds);
/// assert_eq!(parse_log(text.as_bytes(), "l.csv", &fmt)?.t[1], 0.01);
/// # Ok::<(), twelve_pos::Error>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct LogFormat {
    columns: Columns,
    time_column: TimeColumn,
    time_unit: Option<TimeUnit>,
    rate_hz: Option<f64>,
}

/// Which column of a log holds the time.
#[derive(Debug, Clone, PartialEq)]
enum TimeColumn {
    /// `t`, `time` or `timestamp`, bare or with a unit in the name, the first present; in
    /// a file without a header the first column, unless a rate says there is none.
    Default,
    /// This one (lower case; in a file without a header, a 1-based position).
    Named(String),
    /// None, even if the file has one: times come from the rate.
    Unused,
}

impl TimeColumn {
    fn name(&self) -> Option<&str> {
        match self {
            TimeColumn::Named(n) => Some(n),
            _ => None,
        }
    }
}

impl Default for LogFormat {
    fn default() -> Self {
        Self {
            columns: Columns::Usual(Sensor::Accelerometer),
            time_column: TimeColumn::Default,
            time_unit: None,
            rate_hz: None,
        }
    }
}

/// Time column names looked for when none is given, in order.
const TIME_NAMES: [&str; 3] = ["t", "time", "timestamp"];

/// Time columns of particular loggers, with their unit, looked for after [`TIME_NAMES`]
/// and the names that carry a unit ([`time_column_rank`]): Xsens MT Manager's
/// `SampleTimeFine`, 10 kHz ticks.
const LOGGER_TIME_COLUMNS: [(&str, TimeUnit); 1] = [("sampletimefine", TimeUnit::Ticks100us)];

/// A header cell (lower case) as a default time column: its place in the search order
/// (a bare [`TIME_NAMES`] entry first, in that list's order; then one with a unit in its
/// name, `Time (s)`; then [`LOGGER_TIME_COLUMNS`]) and the unit its name implies.
fn time_column_rank(cell: &str) -> Option<(usize, Option<TimeUnit>)> {
    if let Some(k) = TIME_NAMES.iter().position(|n| *n == cell) {
        return Some((k, None));
    }
    if let Some((base, unit)) = unit_in_name(cell)
        && TIME_NAMES.contains(&base)
    {
        return Some((TIME_NAMES.len(), Some(unit)));
    }
    LOGGER_TIME_COLUMNS
        .iter()
        .find(|(n, _)| *n == cell)
        .map(|(_, unit)| (TIME_NAMES.len() + 1, Some(*unit)))
}

impl LogFormat {
    /// Names of the x, y, z columns to read (case-insensitive; default: the
    /// accelerometer's by their usual names, see [`Sensor`]). In a file without a header,
    /// 1-based positions written as numbers (`["2", "3", "4"]`) name the columns instead.
    #[must_use]
    pub fn with_columns(mut self, names: [&str; 3]) -> Self {
        self.columns = Columns::Named(names.map(|n| n.trim().to_ascii_lowercase()));
        self
    }

    /// Reads `sensor`'s columns, found by their usual names ([`Sensor`]), instead of named
    /// ones: `LogFormat::default().with_usual_columns(Sensor::Gyroscope)` reads a log's
    /// gyroscope (`gx`, `gyro_x`, `Gyr_X`, ...) with the accelerometer's time settings.
    #[must_use]
    pub fn with_usual_columns(mut self, sensor: Sensor) -> Self {
        self.columns = Columns::Usual(sensor);
        self
    }

    /// Name of the time column (default: `t`, `time` or `timestamp`, whichever is present).
    /// A named column must exist. In a file without a header, its 1-based position
    /// (`"1"`); without a header and with a rate, the file has no time column unless this
    /// names one.
    #[must_use]
    pub fn with_time_column(mut self, name: &str) -> Self {
        self.time_column = TimeColumn::Named(name.trim().to_ascii_lowercase());
        self
    }

    /// Leaves the file's time column unused, even one named `t`: times come from the
    /// rate ([`with_rate`](Self::with_rate), then required), as in a log whose
    /// timestamps are arrival times (a USB or radio link's bursts) rather than sampling
    /// times. `accel-cal log --time-column none`.
    #[must_use]
    pub fn without_time_column(mut self) -> Self {
        self.time_column = TimeColumn::Unused;
        self
    }

    /// Unit of the time column (default seconds).
    #[must_use]
    pub fn with_time_unit(mut self, unit: TimeUnit) -> Self {
        self.time_unit = Some(unit);
        self
    }

    /// Sample rate in Hz, used when the log has no time column (time = row / rate). A
    /// headerless file read with a rate has no time column unless
    /// [`with_time_column`](Self::with_time_column) names its position.
    ///
    /// # Errors
    /// [`Error::InvalidSetting`] unless finite and > 0.
    pub fn with_rate(mut self, hz: f64) -> Result<Self, Error> {
        self.rate_hz = Some(crate::setting::positive("rate", hz)?);
        Ok(self)
    }
}

impl LogFormat {
    /// The accelerometer columns as 0-based positions, when all three are given as 1-based
    /// numbers.
    fn positions(&self) -> Option<[usize; 3]> {
        let Columns::Named([x, y, z]) = &self.columns else {
            return None;
        };
        Some([position_of(x)?, position_of(y)?, position_of(z)?])
    }
}

/// [`read_log`], with the columns it read (see [`parse_log_with_layout`]).
///
/// # Errors
/// As [`read_log`].
pub fn read_log_with_layout(
    path: impl AsRef<Path>,
    format: &LogFormat,
) -> Result<(Log, LogLayout), Error> {
    let path = path.as_ref();
    parse_log_with_layout(open(path)?, &path.display().to_string(), format)
}

/// Reads a continuous log in `format`.
///
/// # Errors
/// [`FileError::Io`]; [`FileError::Csv`] (file, line, column) for a missing header or column, a
/// short row, a cell that is not a finite number, or a time that does not increase;
/// [`FileError::TimeScale`] when the sampling interval is implausible for the time unit.
pub fn read_log(path: impl AsRef<Path>, format: &LogFormat) -> Result<Log, Error> {
    let path = path.as_ref();
    parse_log(open(path)?, &path.display().to_string(), format)
}

/// Reads a continuous log with the default [`LogFormat`] (`t,ax,ay,az` and its relatives).
///
/// # Errors
/// As [`read_log`].
pub fn read_log_csv(path: impl AsRef<Path>) -> Result<Log, Error> {
    read_log(path, &LogFormat::default())
}

/// [`read_log_csv`] from any reader; `source` names it in errors.
///
/// # Errors
/// As [`read_log`].
pub fn parse_log_csv<R: Read>(reader: R, source: &str) -> Result<Log, Error> {
    parse_log(reader, source, &LogFormat::default())
}

/// [`read_log`] from any reader; `source` names it in errors.
///
/// # Errors
/// As [`read_log`].
pub fn parse_log<R: Read>(reader: R, source: &str, format: &LogFormat) -> Result<Log, Error> {
    parse_log_with_layout(reader, source, format).map(|(log, _)| log)
}

/// [`read_log`], with the columns it read ([`LogLayout`]: as the header names them,
/// whether found by their usual names, the time column and its unit), so that a program
/// can say what it read.
///
/// # Errors
/// As [`read_log`].
///
/// # Example
/// ```
/// use twelve_pos::io::{LogFormat, parse_log_with_layout};
/// // An Xsens MT Manager export: `//` preamble, tabs, `Acc_X` columns, time in ms.
/// let text = "// MT Manager\ntime_ms\tAcc_X\tAcc_Y\tAcc_Z\n0\t0\t0\t9.81\n10\t0\t0\t9.81\n";
/// let (log, layout) = parse_log_with_layout(text.as_bytes(), "x.txt", &LogFormat::default())?;
/// assert_eq!(layout.columns, ["Acc_X", "Acc_Y", "Acc_Z"]);
/// assert!(layout.by_usual_name);
/// assert_eq!(log.t[1], 0.01);
/// # Ok::<(), twelve_pos::Error>(())
/// ```
pub fn parse_log_with_layout<R: Read>(
    reader: R,
    source: &str,
    format: &LogFormat,
) -> Result<(Log, LogLayout), Error> {
    let mut log = Log::default();
    let mut lines = LogLines::new(format.clone(), source);
    lines.reorder = true;
    let mut labels: Vec<String> = Vec::new();
    let mut reader = BufReader::new(super::TextReader::new(reader));
    let mut bytes = Vec::new();
    loop {
        bytes.clear();
        let number = lines.line() + 1;
        let read = reader.read_until(b'\n', &mut bytes).map_err(|e| {
            if super::text::fault_of(&e).is_some() {
                return io_error(source, e);
            }
            io_error(
                source,
                std::io::Error::new(e.kind(), format!("line {number}: {e}")),
            )
        })?;
        if read == 0 {
            break;
        }
        // Bytes decoded lossily, not refused: a logger's Latin-1 preamble ("21\xb0C")
        // must not make the file unreadable; a bad byte in a sample is then a cell
        // that is not a number, named by line and column.
        let text = String::from_utf8_lossy(&bytes);
        if let Some((t, a)) = lines.push(text.trim_end_matches(['\n', '\r']))? {
            log.t.push(t);
            log.samples.push(a);
            if let Some(l) = lines.label.take() {
                labels.push(l);
            }
        }
    }
    let mut layout = lines.finished()?.clone();
    if let (Some(index), Some(hz)) = (&layout.index, format.rate_hz) {
        in_index_order(&mut log, &mut labels, source, index, hz)?;
    }
    if labels.len() == log.t.len() {
        layout.parts = runs(&labels);
    }
    if let Some(unit) = lines.time_unit() {
        let dt = check_interval(&log, source, unit)?;
        // A rate given for a log whose time column was used: they must agree, or the
        // caller (who takes the rate as the truth) would be silently wrong.
        if let (Some(dt), Some(hz)) = (dt, format.rate_hz)
            && ((1.0 / dt) / hz - 1.0).abs() > 0.01
        {
            return Err(Error::from(FileError::RateConflict {
                path: PathBuf::from(source),
                column_hz: 1.0 / dt,
                given_hz: hz,
            }));
        }
    }
    Ok((log, layout))
}

/// Sorts a log timed by a sample index into the index's order; refuses an index that
/// repeats (two recordings joined, or a column that is not an index).
fn in_index_order(
    log: &mut Log,
    labels: &mut Vec<String>,
    source: &str,
    index: &str,
    hz: f64,
) -> Result<(), Error> {
    if log.t.windows(2).all(|w| w[0] < w[1]) {
        return Ok(());
    }
    let mut order: Vec<usize> = (0..log.t.len()).collect();
    order.sort_by(|&i, &j| log.t[i].total_cmp(&log.t[j]).then(i.cmp(&j)));
    if let Some(w) = order.windows(2).find(|w| log.t[w[0]] == log.t[w[1]]) {
        return Err(Error::from(FileError::RepeatedIndex {
            path: PathBuf::from(source),
            column: index.to_string(),
            value: (log.t[w[0]] * hz).round() as u64,
            first: w[0] + 1,
            second: w[1] + 1,
        }));
    }
    log.t = order.iter().map(|&i| log.t[i]).collect();
    log.samples = order.iter().map(|&i| log.samples[i]).collect();
    if labels.len() == order.len() {
        *labels = order
            .iter()
            .map(|&i| std::mem::take(&mut labels[i]))
            .collect();
    }
    Ok(())
}

/// The runs of equal labels, in order.
fn runs(labels: &[String]) -> Vec<Part> {
    let mut out: Vec<Part> = Vec::new();
    for (k, l) in labels.iter().enumerate() {
        match out.last_mut() {
            Some(p) if p.label == *l => p.end = k + 1,
            _ => out.push(Part {
                label: l.clone(),
                start: k,
                end: k + 1,
            }),
        }
    }
    out
}

/// The columns a log is read from, as its header names them (see [`LogLines::layout`],
/// [`read_log_with_layout`]), so that a program can say what it read.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct LogLayout {
    /// The x, y, z columns as the header writes them (quotes trimmed), or `column N`
    /// (1-based) in a file without a header.
    pub columns: [String; 3],
    /// Whether they were found by their usual names ([`Sensor`]) rather than named.
    pub by_usual_name: bool,
    /// The time column as the header writes it (or `column N`) and its unit; `None` when
    /// times come from the rate.
    pub time: Option<(String, TimeUnit)>,
    /// The sample-index column the times come from (index over the rate), as the header
    /// writes it; the samples are in its order, whatever the rows' order was.
    pub index: Option<String>,
    /// The log's labelled parts in sample order, when it has a label column (imucal's
    /// `part`): each run of one label, `start..end` in samples. Filled by the whole-file
    /// readers ([`read_log_with_layout`]), empty from a stream.
    pub parts: Vec<Part>,
}

/// A run of samples with one label (see [`LogLayout::parts`]).
#[derive(Debug, Clone, PartialEq, Eq)]
#[non_exhaustive]
pub struct Part {
    /// The label as the file writes it.
    pub label: String,
    /// First sample (0-based, in the log's order).
    pub start: usize,
    /// One past the last sample.
    pub end: usize,
}

impl std::fmt::Display for LogLayout {
    /// `columns: acc_x, acc_y, acc_z (found by their usual names); time: timestamp in s`.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "columns: {}", self.columns.join(", "))?;
        if self.by_usual_name {
            write!(f, " (found by their usual names)")?;
        }
        match (&self.time, &self.index) {
            (Some((name, unit)), _) => write!(f, "; time: {name} in {}", unit.name()),
            (None, Some(index)) => write!(f, "; time: sample index {index} over the rate"),
            (None, None) => write!(f, "; time: from the rate"),
        }
    }
}
