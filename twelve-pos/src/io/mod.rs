//! CSV readers and JSON calibration files.
//!
//! Formats (header required, `#` starts a comment line, cells may be padded with spaces):
//! - static samples `position,ax,ay,az`: one raw sample per row (sensor units), `position`
//!   1-based into the position table in use;
//! - position table `position,fx,fy,fz`: ideal specific force in g, positions 1..=N each once;
//! - continuous log: `t,ax,ay,az` by default (seconds, raw sensor units), and logs as
//!   other tools record them (metadata lines, other column names, extra columns, no time
//!   column, ms/us/ns time, semicolon, tab or whitespace separators): see [`LogFormat`].
//!
//! Every error names the source, the 1-based line and column, and what was expected.

use std::{
    collections::BTreeMap,
    fs::File,
    io::{Read, Write},
    path::{Path, PathBuf},
};

use nalgebra::Vector3;

use crate::{Error, FileError, PositionTable, position::reference_norm_problem};

mod atomic;
mod file;
mod grouping;
mod log;
mod regions;
mod rewrite;
mod text;
pub use crate::{Log, MAX_ABS_READING, position::REFERENCE_NORM_TOLERANCE};
pub use atomic::{write_atomically, write_file};
pub use file::{CalibrationFile, CrossValidated, IntervalRecord, Provenance};
pub use log::{
    ACCEL_PREFIXES, GYRO_PREFIXES, LogFormat, LogLayout, LogLines, PLAUSIBLE_INTERVAL_S, Part,
    Sensor, TimeUnit, parse_log, parse_log_csv, parse_log_with_layout, read_log, read_log_csv,
    read_log_with_layout,
};
pub use regions::{parse_regions_json, read_regions_json};
pub use rewrite::{read_log_column, rewrite_log};
pub use text::{
    MAX_JSON_BYTES, MAX_LINE_BYTES, TextFault, TextReader, read_json_text, read_text, utf8_reader,
};

/// An I/O error of `path`; a [`TextFault`] (a NUL byte, an overlong line) becomes the
/// [`FileError::Csv`] at its line and column.
pub(crate) fn io_error(path: &str, e: std::io::Error) -> Error {
    if let Some(f) = text::fault_of(&e) {
        return csv_error(path, f.line, f.column, f.message.clone());
    }
    Error::from(FileError::Io {
        path: PathBuf::from(path),
        source: std::sync::Arc::new(e),
    })
}

/// Opens a file for reading; a directory is refused here with its own message rather
/// than later as an unreadable first row.
pub(crate) fn open(path: &Path) -> Result<File, Error> {
    let name = path.display().to_string();
    if path.is_dir() {
        return Err(io_error(
            &name,
            std::io::Error::new(
                std::io::ErrorKind::IsADirectory,
                "is a directory, expected a CSV file",
            ),
        ));
    }
    // `-` is standard input in the stream readers (`--live -`); the file readers read a
    // file several times over (accelerometer, gyroscope, temperature columns), so a
    // missing file named `-` is said to be that, not "no such file".
    if path.as_os_str() == "-" && !path.exists() {
        return Err(io_error(
            &name,
            std::io::Error::new(
                std::io::ErrorKind::NotFound,
                "standard input is not read as a file: give the file's path (a stream on standard input is read as a live session)",
            ),
        ));
    }
    File::open(path).map_err(|e| io_error(&name, e))
}

/// Reads static samples; returns the samples of each position, `result[p - 1]` for
/// position p. `positions` is the size of the table in use.
///
/// # Errors
/// [`FileError::Io`], [`FileError::Csv`] (bad header, wrong number of cells, text or NaN/inf in a
/// number cell, a value beyond [`MAX_ABS_READING`], position outside 1..=positions),
/// [`FileError::MissingPosition`].
pub fn read_static_csv(
    path: impl AsRef<Path>,
    positions: usize,
) -> Result<Vec<Vec<Vector3<f64>>>, Error> {
    let path = path.as_ref();
    parse_static_csv(open(path)?, &path.display().to_string(), positions)
}

/// [`read_static_csv`] from any reader; `source` names it in errors.
///
/// Memory follows the rows read, never a position number written in a cell.
///
/// # Example
/// ```
/// let csv = "position,ax,ay,az\n1,0,0,1\n2,0,0,-1\n";
/// let s = twelve_pos::io::parse_static_csv(csv.as_bytes(), "inline", 2)?;
/// assert_eq!(s[1][0].z, -1.0);
/// let bad = twelve_pos::io::parse_static_csv("position,ax,ay,az\n1,0,x,1\n".as_bytes(), "f.csv", 1);
/// assert_eq!(bad.unwrap_err().to_string(), "f.csv:2:3: expected a number for ay, found 'x'");
/// # Ok::<(), twelve_pos::Error>(())
/// ```
pub fn parse_static_csv<R: Read>(
    reader: R,
    source: &str,
    positions: usize,
) -> Result<Vec<Vec<Vector3<f64>>>, Error> {
    let mut by_number = parse_static_rows(reader, source, positions)?;
    (1..=positions)
        .map(|p| {
            by_number.remove(&p).ok_or_else(|| {
                Error::from(FileError::MissingPosition {
                    path: PathBuf::from(source),
                    position: p,
                    expected: positions,
                })
            })
        })
        .collect()
}

/// Whether `text` holds static samples: its first line that is not blank or a comment
/// starts with a `position` cell (any separator, a byte-order mark allowed). Anything
/// else is a log for [`parse_log`]. For programs that take either kind of file.
///
/// # Example
/// ```
/// assert!(twelve_pos::io::is_static_samples("# bench 2\n\u{feff}Position,ax,ay,az\n1,0,0,1\n"));
/// assert!(!twelve_pos::io::is_static_samples("logger v1\nt;ax;ay;az\n"));
/// ```
pub fn is_static_samples(text: &str) -> bool {
    text.lines()
        .map(|l| l.trim_start_matches('\u{feff}').trim())
        .find(|l| !l.is_empty() && !l.starts_with('#'))
        .and_then(|h| h.split([',', ';', ' ', '\t']).next())
        .is_some_and(|c| c.trim().eq_ignore_ascii_case("position"))
}

/// Static samples by position number: `(number, samples)` in increasing number.
pub type SamplesByNumber = Vec<(usize, Vec<Vector3<f64>>)>;

/// Reads static samples `position,ax,ay,az` without a position table: the samples of each
/// position number present, in increasing number (numbers need not be contiguous). For
/// programs that correct static files, such as `apply`.
///
/// # Errors
/// As [`read_static_csv`], without the table's range and completeness checks.
pub fn read_static_by_number(path: impl AsRef<Path>) -> Result<SamplesByNumber, Error> {
    let path = path.as_ref();
    parse_static_by_number(open(path)?, &path.display().to_string())
}

/// [`read_static_by_number`] from any reader.
///
/// # Example
/// ```
/// let csv = "position,ax,ay,az\n7,0,0,1\n3,0,0,-1\n7,0,0,1.1\n";
/// let s = twelve_pos::io::parse_static_by_number(csv.as_bytes(), "inline")?;
/// assert_eq!((s[0].0, s[1].0, s[1].1.len()), (3, 7, 2));
/// # Ok::<(), twelve_pos::Error>(())
/// ```
pub fn parse_static_by_number<R: Read>(reader: R, source: &str) -> Result<SamplesByNumber, Error> {
    Ok(parse_static_rows(reader, source, usize::MAX)?
        .into_iter()
        .collect())
}

/// Static rows grouped by position number (1..=max). A map, so that memory follows the
/// rows: a cell reading 18446744073709551615 is one entry, not a table of that size.
fn parse_static_rows<R: Read>(
    reader: R,
    source: &str,
    max: usize,
) -> Result<BTreeMap<usize, Vec<Vector3<f64>>>, Error> {
    let mut out: BTreeMap<usize, Vec<Vector3<f64>>> = BTreeMap::new();
    parse_rows(
        reader,
        source,
        ["position", "ax", "ay", "az"],
        |line, cells| {
            let p = parse_index(source, line, cells[0], max)?;
            let a = parse_vector(source, line, &cells, ["ax", "ay", "az"])?;
            if let Some(k) = (0..3).find(|&k| a[k].abs() > MAX_ABS_READING) {
                return Err(csv_error(
                    source,
                    line,
                    k + 2,
                    out_of_range(["ax", "ay", "az"][k], cells[k + 1]),
                ));
            }
            out.entry(p).or_default().push(a);
            Ok(())
        },
    )?;
    Ok(out)
}

/// The message for a reading beyond [`MAX_ABS_READING`].
pub(crate) fn out_of_range(name: &str, cell: &str) -> String {
    format!(
        "{name} is {cell}: beyond +-{MAX_ABS_READING:e}, outside any sensor's range (a corrupted cell?)"
    )
}

/// Reads a position table `position,fx,fy,fz` (g). The table's name is the file name.
///
/// # Errors
/// [`FileError::Io`], [`FileError::Csv`] for malformed rows, a repeated position, or positions
/// that are not 1..=N.
pub fn read_positions_csv(path: impl AsRef<Path>) -> Result<PositionTable, Error> {
    let path = path.as_ref();
    parse_positions_csv(open(path)?, &path.display().to_string())
}

/// [`read_positions_csv`] from any reader.
pub fn parse_positions_csv<R: Read>(reader: R, source: &str) -> Result<PositionTable, Error> {
    let mut rows: Vec<(usize, u64, Vector3<f64>)> = Vec::new();
    // The line each position was defined on: a repeat is found in constant time (a
    // search of the rows made 80,000 positions take seconds).
    let mut defined: std::collections::HashMap<usize, u64> = std::collections::HashMap::new();
    parse_rows(
        reader,
        source,
        ["position", "fx", "fy", "fz"],
        |line, cells| {
            let p = parse_index(source, line, cells[0], usize::MAX)?;
            if let Some(first) = defined.get(&p) {
                return Err(csv_error(
                    source,
                    line,
                    1,
                    format!("position {p} already defined on line {first}"),
                ));
            }
            defined.insert(p, line);
            let f = parse_vector(source, line, &cells, ["fx", "fy", "fz"])?;
            if let Some(message) = reference_norm_problem(f.norm()) {
                return Err(csv_error(source, line, 2, message));
            }
            rows.push((p, line, f));
            Ok(())
        },
    )?;
    rows.sort_by_key(|r| r.0);
    for (i, (p, line, _)) in rows.iter().enumerate() {
        if *p != i + 1 {
            return Err(csv_error(
                source,
                *line,
                1,
                format!(
                    "positions must be numbered 1..={} without gaps; position {} is missing",
                    rows.len(),
                    i + 1
                ),
            ));
        }
    }
    if rows.is_empty() {
        return Err(csv_error(
            source,
            2,
            0,
            "no positions: expected rows position,fx,fy,fz".into(),
        ));
    }
    PositionTable::new(source, rows.into_iter().map(|r| r.2).collect())
}

/// Writes a calibration as pretty JSON (with a final newline) to any writer.
///
/// # Errors
/// [`FileError::Io`] (`source` names the destination in the message).
///
/// # Example
/// ```
/// use twelve_pos::{Calibration, io};
/// let cal = Calibration::bare(accel_model::ErrorModel::identity(), "identity");
/// let mut buf = Vec::new();
/// io::write_calibration(&mut buf, "memory", &cal.to_file())?;
/// let back = io::parse_calibration_json(std::str::from_utf8(&buf).unwrap(), "memory")?;
/// assert_eq!(back.model()?, cal.model);
/// # Ok::<(), twelve_pos::Error>(())
/// ```
pub fn write_calibration<W: Write>(
    mut writer: W,
    source: &str,
    file: &CalibrationFile,
) -> Result<(), Error> {
    serde_json::to_writer_pretty(&mut writer, file)
        .map_err(|e| io_error(source, std::io::Error::other(e)))?;
    writer
        .write_all(b"\n")
        .and_then(|()| writer.flush())
        .map_err(|e| io_error(source, e))
}

/// Writes a calibration as pretty JSON to the file `path` (created or replaced, through a
/// temporary file and a rename: a failure keeps the previous file).
///
/// # Errors
/// [`FileError::Io`].
pub fn write_calibration_json(path: impl AsRef<Path>, file: &CalibrationFile) -> Result<(), Error> {
    // Whole or absent: a failure keeps the previous file (see [`write_atomically`]).
    write_atomically(path, |w| {
        serde_json::to_writer_pretty(&mut *w, file).map_err(std::io::Error::other)?;
        w.write_all(b"\n")
    })
}

/// Reads a calibration JSON file (at least `bias` and `matrix`).
///
/// # Errors
/// [`FileError::Io`], [`FileError::Json`] with line and column.
pub fn read_calibration_json(path: impl AsRef<Path>) -> Result<CalibrationFile, Error> {
    let path = path.as_ref();
    let name = path.display().to_string();
    parse_calibration_json(&read_json_text(path)?, &name)
}

/// [`read_calibration_json`] from a string.
pub fn parse_calibration_json(text: &str, source: &str) -> Result<CalibrationFile, Error> {
    parse_json(text, source)
}

/// Any JSON document of this crate from a string (a byte-order mark allowed); errors name
/// the field (`matrix[1]`), not only the line and column.
///
/// # Errors
/// [`FileError::Json`].
pub fn parse_json<T: serde::de::DeserializeOwned>(text: &str, source: &str) -> Result<T, Error> {
    let json = |field: String, e: serde_json::Error| {
        Error::from(FileError::Json {
            path: PathBuf::from(source),
            line: e.line(),
            column: e.column(),
            field,
            source: std::sync::Arc::new(e),
        })
    };
    let mut de = serde_json::Deserializer::from_str(text.trim_start_matches('\u{feff}'));
    let value = serde_path_to_error::deserialize(&mut de).map_err(|e| {
        let field = e.path().to_string();
        json(field, e.into_inner())
    })?;
    // Trailing text after the document.
    de.end().map_err(|e| json(String::new(), e))?;
    Ok(value)
}

fn csv_error(source: &str, line: u64, column: usize, message: String) -> Error {
    Error::from(FileError::Csv {
        path: PathBuf::from(source),
        line,
        column,
        message,
    })
}

/// Drives a four-column CSV: checks the header, then calls `row(line, cells)` per record.
fn parse_rows<R: Read>(
    reader: R,
    source: &str,
    header: [&str; 4],
    mut row: impl FnMut(u64, [&str; 4]) -> Result<(), Error>,
) -> Result<(), Error> {
    let mut rdr = csv::ReaderBuilder::new()
        .has_headers(false)
        .flexible(true)
        .trim(csv::Trim::All)
        .comment(Some(b'#'))
        .from_reader(TextReader::new(reader));
    let want = header.join(",");
    let mut record = csv::StringRecord::new();
    let mut seen_header = false;
    loop {
        match rdr.read_record(&mut record) {
            Ok(false) => break,
            Ok(true) => {}
            Err(e) => {
                let Some(line) = e.position().map(csv::Position::line) else {
                    // No position: the reader itself failed (not a row's fault).
                    let e = match e.into_kind() {
                        csv::ErrorKind::Io(e) => e,
                        other => std::io::Error::other(format!("{other:?}")),
                    };
                    return Err(io_error(source, e));
                };
                return Err(csv_error(source, line, 0, format!("unreadable row: {e}")));
            }
        }
        let line = record.position().map_or(0, |p| p.line());
        if !seen_header {
            let got: Vec<&str> = record.iter().collect();
            if got.len() != 4
                || got
                    .iter()
                    .zip(header)
                    .any(|(g, h)| !g.eq_ignore_ascii_case(h))
            {
                return Err(csv_error(
                    source,
                    line,
                    1,
                    format!("expected the header '{want}', found '{}'", got.join(",")),
                ));
            }
            seen_header = true;
            continue;
        }
        if record.len() != 4 {
            return Err(csv_error(
                source,
                line,
                record.len().min(4) + 1,
                format!("expected 4 cells ({want}), found {}", record.len()),
            ));
        }
        row(line, [&record[0], &record[1], &record[2], &record[3]])?;
    }
    if !seen_header {
        return Err(csv_error(
            source,
            1,
            0,
            format!("empty file: expected the header '{want}' and data rows"),
        ));
    }
    Ok(())
}

fn parse_number(
    source: &str,
    line: u64,
    column: usize,
    name: &str,
    cell: &str,
) -> Result<f64, Error> {
    let v: f64 = cell.parse().map_err(|_| {
        csv_error(
            source,
            line,
            column,
            format!("expected a number for {name}, found '{cell}'"),
        )
    })?;
    if !v.is_finite() {
        return Err(csv_error(
            source,
            line,
            column,
            format!("{name} is '{cell}': values must be finite"),
        ));
    }
    Ok(v)
}

fn parse_vector(
    source: &str,
    line: u64,
    cells: &[&str; 4],
    names: [&str; 3],
) -> Result<Vector3<f64>, Error> {
    let mut v = Vector3::zeros();
    for k in 0..3 {
        v[k] = parse_number(source, line, k + 2, names[k], cells[k + 1])?;
    }
    Ok(v)
}

fn parse_index(source: &str, line: u64, cell: &str, max: usize) -> Result<usize, Error> {
    match cell.parse::<usize>() {
        Ok(p) if p >= 1 && p <= max => Ok(p),
        Ok(0) => Err(csv_error(
            source,
            line,
            1,
            "positions are 1-based; found 0".into(),
        )),
        Ok(p) => Err(csv_error(
            source,
            line,
            1,
            format!("position {p} is outside the table in use (1..={max})"),
        )),
        Err(_) => Err(csv_error(
            source,
            line,
            1,
            format!("expected a 1-based position number, found '{cell}'"),
        )),
    }
}
