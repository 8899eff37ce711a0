//! The line-by-line reader ([`LogLines`]): one row at a time, for a file or a stream,
//! with the checks of each row (numbers, times that increase).

use super::*;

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
    pub(super) format: LogFormat,
    pub(super) source: String,
    /// How rows are split and what they are called, once known.
    pub(super) layout: Option<(Layout, LogLayout)>,
    pub(super) line: u64,
    pub(super) skipped: usize,
    pub(super) first_header_like: Option<(u64, String)>,
    pub(super) count: usize,
    pub(super) last_t: Option<f64>,
    /// The step from the sample before the last to the last, s (a clock's jitter is
    /// judged against it).
    pub(super) last_step: Option<f64>,
    /// Rows by a sample index may come in any order: the whole-file reader sorts them
    /// afterwards (a stream cannot, and keeps the check).
    pub(super) reorder: bool,
    /// The last sample's label, when the layout has a label column.
    pub(super) label: Option<String>,
    /// How the accelerometer cells are written (`;` and tab files: dot thousands
    /// separators, [`super::grouping`]).
    pub(super) grouping: crate::io::grouping::Grouping,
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
            grouping: crate::io::grouping::Grouping::default(),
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
    pub(super) fn rate_over_clock_time(&mut self, text: &str) {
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
    pub(in crate::io) fn row_cells(&self) -> Option<(Separator, [usize; 3])> {
        self.layout.as_ref().map(|(l, _)| (l.sep, l.accel))
    }

    /// The time column's unit, when the layout has one.
    pub(super) fn time_unit(&self) -> Option<TimeUnit> {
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
    pub(super) fn finished(&self) -> Result<&LogLayout, Error> {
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

/// Line starts that mark a comment anywhere in a log: `#`, and `//` and `%` (the
/// preambles of Xsens MT Manager and MATLAB exports).
pub(super) const COMMENT_PREFIXES: [&str; 3] = ["#", "//", "%"];

/// A number cell; with a semicolon or tab separator a decimal comma is accepted too.
pub(in crate::io) fn number(cell: &str, sep: Separator) -> Option<f64> {
    cell.parse::<f64>().ok().or_else(|| {
        matches!(sep, Separator::Char(';' | '\t'))
            .then(|| cell.replace(',', ".").parse::<f64>().ok())
            .flatten()
    })
}

/// One data row: `(t, a)`; `count` samples came before it, the last at `prev.0` (s),
/// `prev.1` (s) after the one before it.
pub(super) fn parse_row(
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
    let t = row_time(lay, &cells, &cell, (source, line), count)?;
    if let Some((prev, step)) = prev
        && t <= prev
    {
        return Err(csv_error(
            source,
            line,
            lay.time_column().map_or(0, |i| i + 1),
            not_increasing(t, prev, step, count),
        ));
    }
    Ok((t, a))
}

/// A row's time, s: from its time column (in the column's unit), from the rate and the
/// samples before it (`count`), or from its sample index; `cell` parses a cell, the
/// source and line are for messages.
fn row_time(
    lay: &Layout,
    cells: &[&str],
    cell: &dyn Fn(usize, &str) -> Result<f64, Error>,
    (source, line): (&str, u64),
    count: usize,
) -> Result<f64, Error> {
    Ok(match lay.clock {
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
    })
}

/// Why a time `t` (s) at or before the previous row's `prev` (s) cannot place its
/// sample, and the way out; `step` (s): the step before, `count`: samples read.
fn not_increasing(t: f64, prev: f64, step: Option<f64>, count: usize) -> String {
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
    }
}

/// Rejects a median sampling interval outside [`PLAUSIBLE_INTERVAL_S`], naming the unit
/// that would make it plausible; returns the median interval (s, `None` for one sample).
pub(super) fn check_interval(
    log: &Log,
    source: &str,
    unit: TimeUnit,
) -> Result<Option<f64>, Error> {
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
