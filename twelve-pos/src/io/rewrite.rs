//! A log written back with new values in the columns a format reads: what `apply
//! --thermal` writes, the input's own layout, names and other columns kept.

use nalgebra::Vector3;

use super::log::{LogFormat, LogLines, Separator};
use crate::Error;

/// `text` (a log read as `format` reads it) with the three columns `format` reads
/// replaced, sample by sample, by `values` (in the file's row order). Every other line
/// and cell is kept: preamble, header, comments, the time and any other column. Cells
/// are joined by the file's separator (one space for a whitespace-separated file).
///
/// # Errors
/// The reader's errors ([`FileError::Csv`](crate::FileError::Csv) with line and column,
/// a time that does not increase: a log whose index rows are out of order is not
/// rewritten), and [`Error::InvalidSetting`] when `values` does not hold one value per
/// sample.
///
/// # Example
/// ```
/// use twelve_pos::{io::{LogFormat, rewrite_log}, nalgebra::Vector3};
/// let text = "# logger\nt;ax;ay;az;temp\n0;1;2;3;21.5\n0.01;1;2;3;21.5\n";
/// let out = rewrite_log(text, "l.csv", &LogFormat::default(), &[Vector3::new(0.5, 0.0, 1.0); 2])?;
/// assert_eq!(out, "# logger\nt;ax;ay;az;temp\n0;0.5;0;1;21.5\n0.01;0.5;0;1;21.5\n");
/// # Ok::<(), twelve_pos::Error>(())
/// ```
pub fn rewrite_log(
    text: &str,
    source: &str,
    format: &LogFormat,
    values: &[Vector3<f64>],
) -> Result<String, Error> {
    let mut lines = LogLines::new(format.clone(), source);
    let mut out = String::with_capacity(text.len() + text.len() / 4);
    let mut k = 0usize;
    for raw in text.split_inclusive('\n') {
        let line = raw.trim_end_matches(['\n', '\r']);
        let ending = &raw[line.len()..];
        if lines.push(line)?.is_none() {
            out.push_str(raw);
            continue;
        }
        let Some((sep, cols)) = lines.row_cells() else {
            out.push_str(raw);
            continue;
        };
        let v = values
            .get(k)
            .ok_or_else(|| mismatch(values.len(), None, source))?;
        let mut cells: Vec<String> = sep
            .split(line.trim_start_matches('\u{feff}').trim())
            .into_iter()
            .map(str::to_string)
            .collect();
        for (axis, &c) in cols.iter().enumerate() {
            if let Some(cell) = cells.get_mut(c) {
                *cell = format!("{}", v[axis]);
            }
        }
        let joint = match sep {
            Separator::Char(c) => c.to_string(),
            Separator::Whitespace => " ".to_string(),
        };
        out.push_str(&cells.join(&joint));
        out.push_str(ending);
        k += 1;
    }
    lines.finish()?;
    if k != values.len() {
        return Err(mismatch(values.len(), Some(k), source));
    }
    Ok(out)
}

/// The error for `given` values against `samples` (`None`: more samples than values).
fn mismatch(given: usize, samples: Option<usize>, source: &str) -> Error {
    Error::InvalidSetting {
        name: "values",
        value: given as f64,
        reason: format!(
            "{source}: {given} values for {} samples: one per sample",
            samples.map_or_else(|| "more".to_string(), |n| n.to_string())
        ),
    }
}

/// Names (lower case) a temperature column is found by when none is given: a header cell
/// that starts with `temp` or holds `temperature` or `_temp` (`temp`, `temp_c`,
/// `Temperature (degC)`, `imu_temp`, `die_temp`).
fn is_temperature_name(cell: &str) -> bool {
    cell.starts_with("temp") || cell.contains("temperature") || cell.contains("_temp")
}

/// One more column of a log read as `format` reads it (the samples the format's columns
/// give, in row order): the column `name` (case-insensitive; in a file without a header,
/// its 1-based position), or with `None` the first header cell named like a temperature
/// (`temp`, `temperature`, `temp_c`, `imu_temp`, ...). Returns the values and the
/// column's name as the header writes it.
///
/// # Errors
/// [`FileError::Csv`](crate::FileError::Csv) for no such column (naming the header's
/// cells), a cell that is not a finite number (line and column), and the reader's own.
///
/// # Example
/// ```
/// use twelve_pos::io::{LogFormat, read_log_column};
/// let text = "t,ax,ay,az,Temp_C\n0,0,0,1,21.5\n0.1,0,0,1,21.75\n";
/// let (temp, name) = read_log_column(text, "l.csv", &LogFormat::default(), None)?;
/// assert_eq!((temp, name.as_str()), (vec![21.5, 21.75], "Temp_C"));
/// # Ok::<(), twelve_pos::Error>(())
/// ```
pub fn read_log_column(
    text: &str,
    source: &str,
    format: &LogFormat,
    name: Option<&str>,
) -> Result<(Vec<f64>, String), Error> {
    let mut lines = LogLines::new(format.clone(), source);
    let mut column: Option<(usize, String)> = None;
    let mut values = Vec::new();
    for (number, raw) in text.lines().enumerate() {
        let line = raw.trim_start_matches('\u{feff}').trim();
        let before = lines.row_cells().is_none();
        let sample = lines.push(raw)?;
        let Some((sep, _)) = lines.row_cells() else {
            continue;
        };
        if before {
            column = Some(find_column(
                line,
                sep,
                sample.is_some(),
                name,
                source,
                number,
            )?);
        }
        if sample.is_none() {
            continue;
        }
        let Some((c, header)) = &column else { continue };
        let cells = sep.split(line);
        let cell = cells
            .get(*c)
            .map(|s| s.trim_matches('"').trim())
            .unwrap_or("");
        let v = super::log::number(cell, sep)
            .filter(|v| v.is_finite())
            .ok_or_else(|| {
                super::csv_error(
                    source,
                    number as u64 + 1,
                    c + 1,
                    format!("{header}: expected a finite number, found '{cell}'"),
                )
            })?;
        values.push(v);
    }
    lines.finish()?;
    let (_, header) = column.unwrap_or_default();
    Ok((values, header))
}

/// The column `name` of a header line (or, for a headerless file's first row, the 1-based
/// position `name` gives).
fn find_column(
    line: &str,
    sep: Separator,
    headerless: bool,
    name: Option<&str>,
    source: &str,
    number: usize,
) -> Result<(usize, String), Error> {
    let cells: Vec<&str> = sep
        .split(line)
        .into_iter()
        .map(|c| c.trim_matches('"').trim())
        .collect();
    let at = |message: String| super::csv_error(source, number as u64 + 1, 0, message);
    if headerless {
        let pos = name
            .and_then(|n| n.trim().parse::<usize>().ok())
            .filter(|p| (1..=cells.len()).contains(p))
            .ok_or_else(|| {
                at(format!(
                    "a file without a header: give the temperature column by its 1-based position (1..={})",
                    cells.len()
                ))
            })?;
        return Ok((pos - 1, format!("column {pos}")));
    }
    let lower: Vec<String> = cells.iter().map(|c| c.to_ascii_lowercase()).collect();
    let found = match name {
        Some(n) => {
            let n = n.trim().to_ascii_lowercase();
            lower.iter().position(|c| *c == n)
        }
        None => lower.iter().position(|c| is_temperature_name(c)),
    };
    found.map(|i| (i, cells[i].to_string())).ok_or_else(|| {
        at(format!(
            "no temperature column {}; the header's columns: {}",
            name.map_or_else(
                || "(temp, temperature, temp_c, ...)".to_string(),
                |n| format!("'{n}'")
            ),
            cells.join(", ")
        ))
    })
}
