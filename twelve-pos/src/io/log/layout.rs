//! A log's layout: its separator, header (or its absence), columns and clock, found
//! from the first lines.

use super::*;

/// How cells are separated on a line.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(in crate::io) enum Separator {
    Char(char),
    Whitespace,
}

impl Separator {
    /// The separator of a header (or first data) line: tab when the tab-separated cells
    /// hold spaces (phyphox's tab export: `"Time (s)"\t"Acceleration x (m/s^2)"`), else
    /// comma, semicolon, else whitespace (tabs included: files mix tabs and spaces).
    pub(super) fn detect(line: &str) -> Self {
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

    pub(in crate::io) fn split(self, line: &str) -> Vec<&str> {
        match self {
            Separator::Char(c) => line.split(c).map(str::trim).collect(),
            Separator::Whitespace => line.split_whitespace().collect(),
        }
    }
}

/// Where a row's time comes from.
#[derive(Debug, Clone, Copy)]
pub(super) enum Clock {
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
pub(super) const INDEX_NAMES: [&str; 6] = [
    "samples",
    "n_samples",
    "sample",
    "sample_index",
    "sample_number",
    "sample_nr",
];

/// Column positions (0-based) once the layout is known.
#[derive(Debug, Clone, Copy)]
pub(super) struct Layout {
    pub(super) sep: Separator,
    pub(super) accel: [usize; 3],
    pub(super) clock: Clock,
    /// A column of part labels ([`LABEL_NAMES`]), 0-based.
    pub(super) label: Option<usize>,
}

/// Columns (lower case) of part labels, looked for in a header: imucal's annotated
/// sessions name each part (`x_p`, `x_a`, ..., `z_rot`) in `part`.
pub(super) const LABEL_NAMES: [&str; 2] = ["part", "label"];

impl Layout {
    pub(super) fn time_column(&self) -> Option<usize> {
        match self.clock {
            Clock::Column(i, _) | Clock::Index(i, _) => Some(i),
            Clock::Rate(_) => None,
        }
    }

    pub(super) fn width(&self) -> usize {
        self.accel
            .iter()
            .copied()
            .chain(self.time_column())
            .max()
            .map_or(0, |m| m + 1)
    }
}

pub(super) enum Found {
    Header(Layout, LogLayout),
    Headerless(Layout, LogLayout),
    Neither,
}

/// Decides what a line before the header is: the header, the first row of a headerless
/// numeric file, or a metadata line to skip.
pub(super) fn header_or_data(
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
pub(super) fn distinct_columns(format: &LogFormat, source: &str, line: u64) -> Result<(), Error> {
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
pub(super) fn header_layout(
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
pub(super) fn rate_needed(source: &str, line: u64) -> Error {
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
pub(super) fn unit_in_name(cell: &str) -> Option<(&str, TimeUnit)> {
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
pub(super) fn headerless_layout(
    format: &LogFormat,
    source: &str,
    line: u64,
    header_like: &Option<(u64, String)>,
    sep: Separator,
    width: usize,
) -> Result<Found, Error> {
    let positional = format.positions();
    names_needed(format, source, line, header_like, positional)?;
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

/// Data before any header, where the columns are wanted by name: the gyroscope's by
/// their usual names, named accelerometer columns, or a header-like line before the data
/// that does not name them.
fn names_needed(
    format: &LogFormat,
    source: &str,
    line: u64,
    header_like: &Option<(u64, String)>,
    positional: Option<[usize; 3]>,
) -> Result<(), Error> {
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
    Ok(())
}

/// A 1-based column position written as a name (`"2"`), 0-based.
pub(super) fn position_of(name: &str) -> Option<usize> {
    name.trim()
        .parse::<usize>()
        .ok()
        .filter(|&p| p >= 1)
        .map(|p| p - 1)
}
