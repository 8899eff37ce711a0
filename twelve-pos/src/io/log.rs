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

/// The sensor whose columns a log format reads when none are named
/// ([`LogFormat::with_usual_columns`]). A header is searched for the exact names first
/// (`ax, ay, az`; `gx, gy, gz`, then `wx, wy, wz`), then for one set of three columns
/// named a usual prefix, the axis letter and optionally a unit, compared in lower case
/// with the unit in brackets and every character but letters and digits dropped:
/// `acc_x`, `AccX`, `Acc_X` (Xsens), `accel_x_mg`, `Acceleration x (m/s^2)` (phyphox),
/// `accelerometerAccelerationX(G)` (SensorLog), `ACCEL_XOUT`; `gyro_x`, `Gyr_X`,
/// `Gyroscope x (rad/s)`, `rotationRateX`, `gyro_x_dps` (prefixes [`ACCEL_PREFIXES`],
/// [`GYRO_PREFIXES`]). Gravity-free channels (`linear_acc_x`, Xsens `FreeAcc_X`, `user
/// acceleration`) match no prefix, so they are never taken for the accelerometer, and
/// neither are bare `x, y, z`, which a file of any sensor may use. Two such sets in one
/// header are refused as ambiguous, naming both.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[non_exhaustive]
pub enum Sensor {
    /// Specific force (default).
    #[default]
    Accelerometer,
    /// Angular rate.
    Gyroscope,
}

/// Accelerometer column prefixes recognised before the axis letter ([`Sensor`]).
pub const ACCEL_PREFIXES: [&str; 8] = [
    "a",
    "ac",
    "acc",
    "accel",
    "accelerometer",
    "acceleration",
    "accelerometeracceleration",
    "rawacc",
];

/// Gyroscope column prefixes recognised before the axis letter ([`Sensor`]).
pub const GYRO_PREFIXES: [&str; 9] = [
    "g",
    "w",
    "gyr",
    "gyro",
    "gyroscope",
    "gyrorotation",
    "rotationrate",
    "angularvelocity",
    "rawgyro",
];

/// What may follow the axis letter in a usual column name: nothing, `raw`, `out` (the
/// register names `ACCEL_XOUT`), or a unit.
const USUAL_SUFFIXES: [&str; 13] = [
    "", "raw", "out", "g", "mg", "ms2", "mss", "mps2", "dps", "degs", "rads", "lsb", "counts",
];

impl Sensor {
    /// The exact names tried first, in order.
    fn exact(self) -> &'static [[&'static str; 3]] {
        match self {
            Sensor::Accelerometer => &[["ax", "ay", "az"]],
            Sensor::Gyroscope => &[["gx", "gy", "gz"], ["wx", "wy", "wz"]],
        }
    }

    fn prefixes(self) -> &'static [&'static str] {
        match self {
            Sensor::Accelerometer => &ACCEL_PREFIXES,
            Sensor::Gyroscope => &GYRO_PREFIXES,
        }
    }

    fn name(self) -> &'static str {
        match self {
            Sensor::Accelerometer => "accelerometer",
            Sensor::Gyroscope => "gyroscope",
        }
    }
}

/// Which columns a format reads.
#[derive(Debug, Clone, PartialEq)]
enum Columns {
    /// The sensor's, by their usual names.
    Usual(Sensor),
    /// These (lower case), or 1-based positions in a file without a header.
    Named([String; 3]),
}

impl Columns {
    /// The columns as an error message names them.
    fn describe(&self) -> String {
        match self {
            Columns::Named([x, y, z]) => format!("{x}, {y}, {z}"),
            Columns::Usual(Sensor::Accelerometer) => {
                "ax, ay, az (or acc_x, accel_x, Acc_X, 'Acceleration x', ...)".into()
            }
            Columns::Usual(Sensor::Gyroscope) => {
                "gx, gy, gz (or wx, gyro_x, Gyr_X, 'Gyroscope x', ...)".into()
            }
        }
    }

    /// The positions of the three columns among a header's `cells` (lower case, quotes
    /// trimmed): `Ok(None)` when the header does not have them.
    ///
    /// # Errors
    /// Two sets of usual names (a message naming both).
    fn find(&self, cells: &[String]) -> Result<Option<[usize; 3]>, String> {
        let find = |name: &str| cells.iter().position(|c| c == name);
        let sensor = match self {
            Columns::Named(names) => {
                let [x, y, z] = names.each_ref().map(|n| find(n));
                return Ok(x.zip(y).zip(z).map(|((x, y), z)| [x, y, z]));
            }
            Columns::Usual(sensor) => *sensor,
        };
        // Every set the header holds, exact names and usual ones: more than one is
        // refused naming two, never one taken silently.
        let mut found: Vec<[usize; 3]> = Vec::new();
        for set in sensor.exact() {
            if let [Some(x), Some(y), Some(z)] = set.map(find) {
                found.push([x, y, z]);
            }
        }
        // Each cell's (prefix, axis, suffix) reading, then the sets complete in x, y, z.
        let parsed: Vec<Option<(&str, usize, &str)>> = cells
            .iter()
            .map(|c| usual_name(c, sensor.prefixes()))
            .collect();
        let mut sets: Vec<((&str, &str), [usize; 3])> = Vec::new();
        for (i, p) in parsed.iter().enumerate() {
            let Some((prefix, 0, suffix)) = *p else {
                continue;
            };
            let at = |axis: usize| {
                parsed
                    .iter()
                    .position(|q| *q == Some((prefix, axis, suffix)))
            };
            if let (Some(y), Some(z)) = (at(1), at(2))
                && !sets.iter().any(|(key, _)| *key == (prefix, suffix))
            {
                sets.push(((prefix, suffix), [i, y, z]));
            }
        }
        for (_, set) in sets {
            if !found.contains(&set) {
                found.push(set);
            }
        }
        match found.as_slice() {
            [] => Ok(None),
            [one] => {
                // A name written twice (`acc_x` and `Acc_X`, or `ax` repeated): which
                // column holds the axis cannot be told.
                if let Some((i, j)) = one.iter().find_map(|&i| {
                    (0..cells.len())
                        .find(|&j| j != i && cells[j] == cells[i])
                        .map(|j| (i, j))
                }) {
                    return Err(format!(
                        "the header names '{}' twice (columns {} and {}; names are compared without case): rename one of them",
                        cells[i],
                        i.min(j) + 1,
                        i.max(j) + 1
                    ));
                }
                Ok(Some(*one))
            }
            [a, b, ..] => {
                let names = |s: &[usize; 3]| s.map(|i| cells[i].as_str()).join(",");
                Err(format!(
                    "the header names {} {} column sets ({} and {}); {}",
                    found.len(),
                    sensor.name(),
                    names(a),
                    names(b),
                    crate::hint::Hint::NameColumns
                ))
            }
        }
    }
}

/// A header cell (lower case) read as a usual column name: its prefix (one of
/// `prefixes`), axis (0, 1, 2 for x, y, z) and unit suffix ([`Sensor`]).
fn usual_name<'p>(cell: &str, prefixes: &[&'p str]) -> Option<(&'p str, usize, &'static str)> {
    let bare = cell.split(['(', '[']).next().unwrap_or(cell);
    let key: String = bare.chars().filter(char::is_ascii_alphanumeric).collect();
    prefixes.iter().find_map(|&p| {
        let rest = key.strip_prefix(p)?;
        let axis = match rest.chars().next()? {
            'x' => 0,
            'y' => 1,
            'z' => 2,
            _ => return None,
        };
        let suffix = USUAL_SUFFIXES.iter().find(|&&s| &rest[1..] == s)?;
        Some((p, axis, *suffix))
    })
}

/// How cells are separated on a line.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) enum Separator {
    Char(char),
    Whitespace,
}

impl Separator {
    /// The separator of a header (or first data) line: tab when the tab-separated cells
    /// hold spaces (phyphox's tab export: `"Time (s)"\t"Acceleration x (m/s^2)"`), else
    /// comma, semicolon, else whitespace (tabs included: files mix tabs and spaces).
    fn detect(line: &str) -> Self {
        // A name with spaces, not numbers run together by spaces (a data line that mixes
        // tabs and spaces stays whitespace-separated).
        let spaced_name = |c: &str| {
            let c = c.trim();
            c.contains(' ') && c.split_whitespace().any(|w| w.parse::<f64>().is_err())
        };
        if line.contains('\t') && line.split('\t').any(spaced_name) {
            return Separator::Char('\t');
        }
        [',', ';']
            .into_iter()
            .find(|c| line.contains(*c))
            .map_or(Separator::Whitespace, Separator::Char)
    }

    pub(super) fn split(self, line: &str) -> Vec<&str> {
        match self {
            Separator::Char(c) => line.split(c).map(str::trim).collect(),
            Separator::Whitespace => line.split_whitespace().collect(),
        }
    }
}

/// Where a row's time comes from.
#[derive(Debug, Clone, Copy)]
enum Clock {
    /// A time column (0-based) in a unit.
    Column(usize, TimeUnit),
    /// Row index over a rate (Hz).
    Rate(f64),
    /// A sample-index column (0-based) over a rate (Hz): the rows may come in any order
    /// (imucal's annotated sessions are grouped by part) and are sorted by it.
    Index(usize, f64),
}

/// Sample-index columns (lower case) looked for in a header without a time column when a
/// rate is given: imucal's `samples` and `n_samples`, and their usual relatives. Their
/// value over the rate is the time, so lost samples leave gaps rather than shifting the
/// times, and rows out of order are put back in order.
const INDEX_NAMES: [&str; 6] = [
    "samples",
    "n_samples",
    "sample",
    "sample_index",
    "sample_number",
    "sample_nr",
];

/// Column positions (0-based) once the layout is known.
#[derive(Debug, Clone, Copy)]
struct Layout {
    sep: Separator,
    accel: [usize; 3],
    clock: Clock,
    /// A column of part labels ([`LABEL_NAMES`]), 0-based.
    label: Option<usize>,
}

/// Columns (lower case) of part labels, looked for in a header: imucal's annotated
/// sessions name each part (`x_p`, `x_a`, ..., `z_rot`) in `part`.
const LABEL_NAMES: [&str; 2] = ["part", "label"];

impl Layout {
    fn time_column(&self) -> Option<usize> {
        match self.clock {
            Clock::Column(i, _) | Clock::Index(i, _) => Some(i),
            Clock::Rate(_) => None,
        }
    }

    fn width(&self) -> usize {
        self.accel
            .iter()
            .copied()
            .chain(self.time_column())
            .max()
            .map_or(0, |m| m + 1)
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

/// A log read line by line: what [`parse_log`] does, for a stream (the live session).
/// Memory is constant: only the layout and the last time are kept.
///
/// # Example
/// ```
/// use twelve_pos::io::{LogFormat, LogLines};
/// let mut lines = LogLines::new(LogFormat::default(), "stream");
/// assert_eq!(lines.push("logger v1").unwrap(), None);
/// assert_eq!(lines.push("t,ax,ay,az").unwrap(), None);
/// let (t, a) = lines.push("0.01,0,0,1").unwrap().unwrap();
/// assert_eq!((t, a.z), (0.01, 1.0));
/// assert!(lines.push("0.02,0,x,1").is_err()); // named: stream:4:3
/// ```
#[derive(Debug, Clone)]
pub struct LogLines {
    format: LogFormat,
    source: String,
    /// How rows are split and what they are called, once known.
    layout: Option<(Layout, LogLayout)>,
    line: u64,
    skipped: usize,
    first_header_like: Option<(u64, String)>,
    count: usize,
    last_t: Option<f64>,
    /// The step from the sample before the last to the last, s (a clock's jitter is
    /// judged against it).
    last_step: Option<f64>,
    /// Rows by a sample index may come in any order: the whole-file reader sorts them
    /// afterwards (a stream cannot, and keeps the check).
    reorder: bool,
    /// The last sample's label, when the layout has a label column.
    label: Option<String>,
    /// How the accelerometer cells are written (`;` and tab files: dot thousands
    /// separators, [`super::grouping`]).
    grouping: super::grouping::Grouping,
}

impl LogLines {
    /// A reader of lines in `format`; `source` names the stream in errors.
    pub fn new(format: LogFormat, source: &str) -> Self {
        Self {
            format,
            source: source.to_string(),
            layout: None,
            line: 0,
            skipped: 0,
            first_header_like: None,
            count: 0,
            last_t: None,
            last_step: None,
            reorder: false,
            label: None,
            grouping: super::grouping::Grouping::default(),
        }
    }

    /// Lines read so far.
    pub fn line(&self) -> u64 {
        self.line
    }

    /// Samples read so far.
    pub fn samples(&self) -> usize {
        self.count
    }

    /// The columns read, once the header (or the first line of a file without one) has
    /// been seen.
    pub fn layout(&self) -> Option<&LogLayout> {
        self.layout.as_ref().map(|(_, described)| described)
    }

    /// A time column found by its name (not given) whose first sample is not a number (a
    /// clock time, `2024-01-01 12:00:00`) is left unused when a rate is given: the rate
    /// times the log, as `--time-column none` would.
    fn rate_over_clock_time(&mut self, text: &str) {
        let (Some(hz), TimeColumn::Default, 0) =
            (self.format.rate_hz, &self.format.time_column, self.count)
        else {
            return;
        };
        let Some((lay, described)) = self.layout.as_mut() else {
            return;
        };
        if let Clock::Column(idx, _) = lay.clock {
            let cell = lay
                .sep
                .split(text)
                .get(idx)
                .map(|c| c.trim_matches('"').trim().to_string());
            if cell.is_some_and(|c| number(&c, lay.sep).is_none()) {
                lay.clock = Clock::Rate(hz);
                described.time = None;
            }
        }
    }

    /// How a sample row is split and which cells hold the three columns read, once the
    /// header (or the first row) has been seen.
    pub(super) fn row_cells(&self) -> Option<(Separator, [usize; 3])> {
        self.layout.as_ref().map(|(l, _)| (l.sep, l.accel))
    }

    /// The time column's unit, when the layout has one.
    fn time_unit(&self) -> Option<TimeUnit> {
        self.layout()?.time.as_ref().map(|(_, unit)| *unit)
    }

    /// Reads the next line: `Some((t, a))` for a sample (time in s, raw reading), `None`
    /// for a comment, metadata or header line.
    ///
    /// # Errors
    /// [`FileError::Csv`] naming the line and column, as [`parse_log`]. The reader stays
    /// usable: a stream may report the line and go on.
    pub fn push(&mut self, line: &str) -> Result<Option<(f64, Vector3<f64>)>, Error> {
        self.line += 1;
        let number = self.line;
        let text = line.trim_start_matches('\u{feff}').trim();
        if text.is_empty() || COMMENT_PREFIXES.iter().any(|c| text.starts_with(c)) {
            return Ok(None);
        }
        if self.layout.is_none() {
            match header_or_data(
                text,
                &self.format,
                &self.source,
                number,
                &self.first_header_like,
            )? {
                Found::Header(l, d) => {
                    self.layout = Some((l, d));
                    return Ok(None);
                }
                Found::Headerless(l, d) => self.layout = Some((l, d)),
                Found::Neither => {
                    self.skipped += 1;
                    if self.first_header_like.is_none() && text.chars().any(|c| c.is_alphabetic()) {
                        self.first_header_like = Some((number, text.to_string()));
                    }
                    return Ok(None);
                }
            }
        }
        self.rate_over_clock_time(text);
        let Some((lay, described)) = &self.layout else {
            return Ok(None);
        };
        let by_index = matches!(lay.clock, Clock::Index(..));
        let (t, a) = parse_row(
            text,
            lay,
            &described.columns,
            &self.source,
            number,
            self.count,
            self.last_t
                .filter(|_| !(by_index && self.reorder))
                .map(|t| (t, self.last_step)),
        )?;
        if let Some(i) = lay.label {
            let cells = lay.sep.split(text);
            self.label = cells.get(i).map(|c| c.trim_matches('"').trim().to_string());
        }
        // Only where a decimal comma is accepted can a dot be a thousands separator.
        if matches!(lay.sep, Separator::Char(';' | '\t')) {
            let cells = lay.sep.split(text);
            for (k, &idx) in lay.accel.iter().enumerate() {
                self.grouping.see(k, cells[idx], number, idx + 1);
            }
        }
        self.count += 1;
        self.last_step = self.last_t.map(|prev| t - prev);
        self.last_t = Some(t);
        Ok(Some((t, a)))
    }

    /// The end of the input: the errors for no header or no samples.
    ///
    /// # Errors
    /// [`FileError::Csv`].
    pub fn finish(&self) -> Result<(), Error> {
        self.finished().map(|_| ())
    }

    /// [`finish`](Self::finish), returning the columns read.
    fn finished(&self) -> Result<&LogLayout, Error> {
        let Some(layout) = self.layout() else {
            if self.skipped == 0 {
                return Err(csv_error(
                    &self.source,
                    1,
                    0,
                    "empty file: expected a header naming the accelerometer columns, then samples"
                        .into(),
                ));
            }
            let wanted = self.format.columns.describe();
            let seen = self
                .first_header_like
                .as_ref()
                .map(|(n, t)| {
                    format!(
                        "; line {n} reads '{}'",
                        t.chars().take(60).collect::<String>()
                    )
                })
                .unwrap_or_default();
            return Err(csv_error(
                &self.source,
                1,
                0,
                format!(
                    "no header naming the columns {wanted} found in {} non-comment lines{seen}; {}",
                    self.skipped,
                    crate::hint::Hint::NameColumns
                ),
            ));
        };
        if self.count == 0 {
            return Err(csv_error(
                &self.source,
                self.line + 1,
                0,
                "no samples after the header".into(),
            ));
        }
        self.grouping.check(&self.source, &layout.columns)?;
        Ok(layout)
    }
}

enum Found {
    Header(Layout, LogLayout),
    Headerless(Layout, LogLayout),
    Neither,
}

/// Line starts that mark a comment anywhere in a log: `#`, and `//` and `%` (the
/// preambles of Xsens MT Manager and MATLAB exports).
const COMMENT_PREFIXES: [&str; 3] = ["#", "//", "%"];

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

/// Decides what a line before the header is: the header, the first row of a headerless
/// numeric file, or a metadata line to skip.
fn header_or_data(
    text: &str,
    format: &LogFormat,
    source: &str,
    line: u64,
    header_like: &Option<(u64, String)>,
) -> Result<Found, Error> {
    distinct_columns(format, source, line)?;
    let sep = Separator::detect(text);
    let raw: Vec<&str> = sep
        .split(text)
        .into_iter()
        .map(|c| c.trim_matches('"').trim())
        .collect();
    let cells: Vec<String> = raw.iter().map(|c| c.to_ascii_lowercase()).collect();
    if let Some(accel) = format
        .columns
        .find(&cells)
        .map_err(|e| csv_error(source, line, 0, e))?
    {
        let lay = header_layout(text, format, source, line, sep, accel, &cells)?;
        let described = LogLayout {
            columns: accel.map(|i| raw[i].to_string()),
            by_usual_name: matches!(format.columns, Columns::Usual(_)),
            time: match lay.clock {
                Clock::Column(i, unit) => Some((raw[i].to_string(), unit)),
                Clock::Rate(_) | Clock::Index(..) => None,
            },
            index: match lay.clock {
                Clock::Index(i, _) => Some(raw[i].to_string()),
                _ => None,
            },
            parts: Vec::new(),
        };
        return Ok(Found::Header(lay, described));
    }
    let numeric = !cells.is_empty() && cells.iter().all(|c| number(c, sep).is_some());
    if !numeric {
        return Ok(Found::Neither);
    }
    headerless_layout(format, source, line, header_like, sep, cells.len())
}

/// The three accelerometer columns and the time column must be four different ones.
fn distinct_columns(format: &LogFormat, source: &str, line: u64) -> Result<(), Error> {
    let Columns::Named([x, y, z]) = &format.columns else {
        return Ok(());
    };
    let time = format.time_column.name();
    if x == y || y == z || x == z || time.is_some_and(|t| t == x || t == y || t == z) {
        return Err(csv_error(
            source,
            line,
            0,
            format!(
                "the columns x {x}, y {y}, z {z}{} name one column twice: give three different accelerometer columns (and a time column that is none of them)",
                time.map(|t| format!(", time {t}")).unwrap_or_default()
            ),
        ));
    }
    Ok(())
}

/// The layout of a header line that names the accelerometer columns (at `accel`): its
/// time column by name, or the rate when it has none.
fn header_layout(
    text: &str,
    format: &LogFormat,
    source: &str,
    line: u64,
    sep: Separator,
    accel: [usize; 3],
    cells: &[String],
) -> Result<Layout, Error> {
    let find = |name: &str| cells.iter().position(|c| c == name);
    let time = match &format.time_column {
        TimeColumn::Named(name) => Some(find(name).ok_or_else(|| {
            csv_error(
                source,
                line,
                0,
                format!("no time column '{name}' in the header '{text}'"),
            )
        })?),
        TimeColumn::Unused => None,
        // The best-ranked name, the leftmost among equals.
        TimeColumn::Default => (0..cells.len())
            .filter_map(|i| time_column_rank(&cells[i]).map(|(rank, _)| (rank, i)))
            .min()
            .map(|(_, i)| i),
    };
    let clock = match (time, format.rate_hz) {
        // A unit given wins over the one the column's name implies (a named column's
        // too); seconds without either.
        (Some(i), _) => Clock::Column(
            i,
            format
                .time_unit
                .or_else(|| time_column_rank(&cells[i]).and_then(|(_, unit)| unit))
                .unwrap_or_default(),
        ),
        (None, Some(hz)) => match INDEX_NAMES
            .iter()
            .find_map(|n| find(n))
            .filter(|_| format.time_column == TimeColumn::Default)
        {
            Some(i) => Clock::Index(i, hz),
            None => Clock::Rate(hz),
        },
        (None, None) if format.time_column == TimeColumn::Unused => {
            return Err(rate_needed(source, line));
        }
        (None, None) => {
            return Err(csv_error(
                source,
                line,
                0,
                format!(
                    "the header '{text}' has no time column (t, time or timestamp); {}, or {}",
                    crate::hint::Hint::GiveRate,
                    crate::hint::Hint::NameTimeColumn
                ),
            ));
        }
    };
    let label = LABEL_NAMES.iter().find_map(|n| find(n));
    Ok(Layout {
        sep,
        accel,
        clock,
        label,
    })
}

/// A log read without its time column ([`LogFormat::without_time_column`]) and no rate.
fn rate_needed(source: &str, line: u64) -> Error {
    csv_error(
        source,
        line,
        0,
        format!(
            "without a time column the sample times come from the rate: {}",
            crate::hint::Hint::GiveRate
        ),
    )
}

/// A column name that carries a time unit, split into its base and the unit: `time (s)`,
/// `time[ms]`, `timestamp_us`, `t ns` (lower case, as the header's cells are compared).
/// Loggers write their units into the header this way (phyphox: `"Time (s)"`).
fn unit_in_name(cell: &str) -> Option<(&str, TimeUnit)> {
    let (base, unit) = match cell.find(['(', '[']) {
        Some(k) if cell.ends_with([')', ']']) => (&cell[..k], &cell[k + 1..cell.len() - 1]),
        Some(_) => return None,
        None => cell.rsplit_once(['_', ' ', '-'])?,
    };
    let unit = match unit.trim() {
        "s" | "sec" => TimeUnit::Seconds,
        "ms" => TimeUnit::Milliseconds,
        // Micro as the micro sign or the Greek mu, both used in headers.
        "us" | "\u{b5}s" | "\u{3bc}s" => TimeUnit::Microseconds,
        "ns" => TimeUnit::Nanoseconds,
        _ => return None,
    };
    Some((base.trim_end_matches(['_', ' ', '-']), unit))
}

/// The layout of a first data line without a header (`width` numbers): columns by
/// position, time first unless a rate says there is none.
fn headerless_layout(
    format: &LogFormat,
    source: &str,
    line: u64,
    header_like: &Option<(u64, String)>,
    sep: Separator,
    width: usize,
) -> Result<Found, Error> {
    let positional = format.positions();
    match (&format.columns, positional) {
        (Columns::Usual(Sensor::Gyroscope), _) => {
            return Err(csv_error(
                source,
                line,
                0,
                format!(
                    "data before any header naming the gyroscope columns; in a file without a header, {}",
                    crate::hint::Hint::GyroColumnsByPosition
                ),
            ));
        }
        (Columns::Named(_), None) => {
            return Err(csv_error(
                source,
                line,
                0,
                format!(
                    "data before any header naming the accelerometer columns given by name; in a file without a header, {}",
                    crate::hint::Hint::ColumnsByPosition
                ),
            ));
        }
        _ => {}
    }
    if let (Some((n, h)), None) = (header_like, positional) {
        // Numbers after a line with words: that line was meant as the header (with
        // columns by position, a header that names other things is just skipped).
        return Err(csv_error(
            source,
            *n,
            0,
            format!(
                "the header '{h}' does not name the columns {}; {}",
                format.columns.describe(),
                crate::hint::Hint::NameColumns
            ),
        ));
    }
    let unit = format.time_unit.unwrap_or_default();
    let clock = match (&format.time_column, format.rate_hz) {
        (TimeColumn::Named(name), _) => match position_of(name) {
            Some(i) => Clock::Column(i, unit),
            None => {
                return Err(csv_error(
                    source,
                    line,
                    0,
                    format!(
                        "no header line, so the time column '{name}' cannot be found by name; {}",
                        crate::hint::Hint::TimeColumnByPosition
                    ),
                ));
            }
        },
        // A rate says there is no time column (the MPU-9150 logs: `ax ay az wx wy wz`).
        (_, Some(hz)) => Clock::Rate(hz),
        (TimeColumn::Unused, None) => return Err(rate_needed(source, line)),
        (TimeColumn::Default, None) => Clock::Column(0, unit),
    };
    let accel = positional.unwrap_or(match clock {
        Clock::Column(0, _) => [1, 2, 3],
        _ => [0, 1, 2],
    });
    let lay = Layout {
        sep,
        accel,
        clock,
        label: None,
    };
    if width < lay.width() {
        return Err(csv_error(
            source,
            line,
            0,
            format!(
                "a headerless log needs 't ax ay az ...' (4 or more numbers per line), or 'ax ay az' and the sampling rate (other columns after them); else {} (and the time column's); found {width} numbers, the layout needs {}",
                crate::hint::Hint::ColumnsByPosition,
                lay.width()
            ),
        ));
    }
    let column = |i: usize| format!("column {}", i + 1);
    let described = LogLayout {
        columns: accel.map(column),
        by_usual_name: false,
        time: match clock {
            Clock::Column(i, unit) => Some((column(i), unit)),
            Clock::Rate(_) | Clock::Index(..) => None,
        },
        index: None,
        parts: Vec::new(),
    };
    Ok(Found::Headerless(lay, described))
}

/// A 1-based column position written as a name (`"2"`), 0-based.
fn position_of(name: &str) -> Option<usize> {
    name.trim()
        .parse::<usize>()
        .ok()
        .filter(|&p| p >= 1)
        .map(|p| p - 1)
}

/// A number cell; with a semicolon or tab separator a decimal comma is accepted too.
pub(super) fn number(cell: &str, sep: Separator) -> Option<f64> {
    cell.parse::<f64>().ok().or_else(|| {
        matches!(sep, Separator::Char(';' | '\t'))
            .then(|| cell.replace(',', ".").parse::<f64>().ok())
            .flatten()
    })
}

/// One data row: `(t, a)`; `count` samples came before it, the last at `prev.0` (s),
/// `prev.1` (s) after the one before it.
fn parse_row(
    text: &str,
    lay: &Layout,
    names: &[String; 3],
    source: &str,
    line: u64,
    count: usize,
    prev: Option<(f64, Option<f64>)>,
) -> Result<(f64, Vector3<f64>), Error> {
    let cells = lay.sep.split(text);
    if cells.len() < lay.width() {
        return Err(csv_error(
            source,
            line,
            cells.len() + 1,
            format!(
                "expected at least {} cells, found {}",
                lay.width(),
                cells.len()
            ),
        ));
    }
    let cell = |idx: usize, name: &str| -> Result<f64, Error> {
        let raw = cells[idx];
        match number(raw, lay.sep) {
            Some(v) if v.is_finite() => Ok(v),
            // Same wording as the other readers.
            _ => parse_number(source, line, idx + 1, name, raw),
        }
    };
    let a = Vector3::new(
        cell(lay.accel[0], &names[0])?,
        cell(lay.accel[1], &names[1])?,
        cell(lay.accel[2], &names[2])?,
    );
    // Time may be large (epoch microseconds); only readings have a sensor's range.
    if let Some(k) = (0..3).find(|&k| a[k].abs() > MAX_ABS_READING) {
        let idx = lay.accel[k];
        return Err(csv_error(
            source,
            line,
            idx + 1,
            out_of_range(&names[k], cells[idx]),
        ));
    }
    let t = match lay.clock {
        Clock::Column(idx, unit) => {
            // A clock time or date ("12:00:00.010", "2024-01-01 12:00:00") is not a
            // number of seconds: say what to do rather than only what was found (looked
            // at only for a cell that is not a number).
            let clock_time = |e: Error| match cells[idx] {
                raw if raw.contains(':') => csv_error(
                    source,
                    line,
                    idx + 1,
                    format!(
                        "the time column holds a clock time ('{raw}'), not a number of seconds: {}, or {}",
                        crate::hint::Hint::TimesFromRate,
                        crate::hint::Hint::NameTimeColumn
                    ),
                ),
                _ => e,
            };
            cell(idx, "t").map_err(clock_time)? * unit.seconds()
        }
        Clock::Rate(hz) => count as f64 / hz,
        Clock::Index(idx, hz) => {
            let k = cell(idx, "sample index")?;
            if k < 0.0 || k.fract() != 0.0 {
                return Err(csv_error(
                    source,
                    line,
                    idx + 1,
                    format!(
                        "sample index '{}' is not a whole number >= 0: {}, or {}",
                        cells[idx],
                        crate::hint::Hint::NameTimeColumn,
                        crate::hint::Hint::TimesFromRate
                    ),
                ));
            }
            k / hz
        }
    };
    if let Some((prev, step)) = prev
        && t <= prev
    {
        return Err(csv_error(
            source,
            line,
            lay.time_column().map_or(0, |i| i + 1),
            if t == prev {
                // Arduino's millis() at 1 kHz, a phone's batched events: the clock's
                // step is not the sampling's, so these times cannot place the samples.
                format!(
                    "time {} s repeats the previous row's: the time column's clock is coarser than the sampling (whole milliseconds at 1 kHz?); without lost samples, times from the rate are exact: {}",
                    crate::error::short(t),
                    crate::hint::Hint::TimesFromRate
                )
            } else if count >= 4 && step.is_some_and(|step| step > 0.0 && prev - t <= 2.0 * step) {
                // Back by about one step, a few samples in: the stamps jitter (a phone's
                // sensor events, a radio link's arrival times), the clock did not restart.
                format!(
                    "time {} s is {:.3} ms before the previous row's ({} s), less than two sample steps: the times jitter by more than a step (arrival times of a phone or a radio link?), so they cannot order the samples; if the rows are in sampling order at an even rate, {}",
                    crate::error::short(t),
                    (prev - t) * 1e3,
                    crate::error::short(prev),
                    crate::hint::Hint::TimesFromRate
                )
            } else {
                format!(
                    "time {} s does not increase (previous row: {} s): two logs joined, or a clock reset? Calibrate each part, or, if the rows are evenly sampled, {}",
                    crate::error::short(t),
                    crate::error::short(prev),
                    crate::hint::Hint::TimesFromRate
                )
            },
        ));
    }
    Ok((t, a))
}

/// Rejects a median sampling interval outside [`PLAUSIBLE_INTERVAL_S`], naming the unit
/// that would make it plausible; returns the median interval (s, `None` for one sample).
fn check_interval(log: &Log, source: &str, unit: TimeUnit) -> Result<Option<f64>, Error> {
    if log.t.len() < 2 {
        return Ok(None);
    }
    let mut dts: Vec<f64> = log.t.windows(2).map(|w| w[1] - w[0]).collect();
    let dt = crate::prefilter::median_in_place(&mut dts);
    let (lo, hi) = PLAUSIBLE_INTERVAL_S;
    if (lo..=hi).contains(&dt) {
        return Ok(Some(dt));
    }
    // Which unit brings the raw interval into range?
    let raw = dt / unit.seconds();
    let better = [
        TimeUnit::Seconds,
        TimeUnit::Milliseconds,
        TimeUnit::Microseconds,
        TimeUnit::Nanoseconds,
    ]
    .into_iter()
    .filter(|u| (lo..=hi).contains(&(raw * u.seconds())))
    .map(|u| crate::hint::Hint::TimeUnit(u.name()).to_string())
    .collect::<Vec<_>>();
    let advice = if better.is_empty() {
        format!(
            "check the time column, or {}",
            crate::hint::Hint::TimesFromRate
        )
    } else {
        format!(
            "if the time column is not in {}, {} (or {})",
            unit.name(),
            better.join(" or "),
            crate::hint::Hint::TimesFromRate
        )
    };
    Err(Error::from(FileError::TimeScale {
        path: PathBuf::from(source),
        interval_s: dt,
        unit: unit.name(),
        advice,
    }))
}
