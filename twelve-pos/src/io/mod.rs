//! CSV readers and JSON calibration files.
//!
//! Formats (header required, `#` starts a comment line, cells may be padded with spaces):
//! - static samples `position,ax,ay,az`: one raw sample per row (sensor units), `position`
//!   1-based into the position table in use;
//! - position table `position,fx,fy,fz`: ideal specific force in g, positions 1..=N each once;
//! - continuous log: `t,ax,ay,az` by default (seconds, raw sensor units), and logs as
//!   other tools record them (metadata lines, other column names, extra columns, no time
//!   column, ms/us time, semicolon, tab or whitespace separators): see [`LogFormat`].
//!
//! Every error names the source, the 1-based line and column, and what was expected.

use std::{fs::File, io::Read, path::Path};

use nalgebra::Vector3;

use crate::{CalibrationFile, Error, PositionTable};

mod log;
pub use log::{Log, LogFormat, TimeUnit, parse_log, parse_log_csv, read_log, read_log_csv};

pub(crate) fn open(path: &Path) -> Result<File, Error> {
    File::open(path).map_err(|e| Error::Io {
        path: path.display().to_string(),
        message: e.to_string(),
    })
}

/// Reads static samples; returns the samples of each position, `result[p - 1]` for
/// position p. `positions` is the size of the table in use.
///
/// # Errors
/// [`Error::Io`], [`Error::Csv`] (bad header, wrong number of cells, text or NaN/inf in a
/// number cell, position outside 1..=positions), [`Error::MissingPositionInFile`].
pub fn read_static_csv(
    path: impl AsRef<Path>,
    positions: usize,
) -> Result<Vec<Vec<Vector3<f64>>>, Error> {
    let path = path.as_ref();
    parse_static_csv(open(path)?, &path.display().to_string(), positions)
}

/// [`read_static_csv`] from any reader; `source` names it in errors.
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
    let mut out = vec![Vec::new(); positions];
    parse_rows(
        reader,
        source,
        ["position", "ax", "ay", "az"],
        |line, cells| {
            let p = parse_index(source, line, cells[0], positions)?;
            out[p - 1].push(parse_vector(source, line, &cells, ["ax", "ay", "az"])?);
            Ok(())
        },
    )?;
    if let Some(p) = out.iter().position(Vec::is_empty) {
        return Err(Error::MissingPositionInFile {
            path: source.to_string(),
            position: p + 1,
            expected: positions,
        });
    }
    Ok(out)
}

/// Reads a position table `position,fx,fy,fz` (g). The table's name is the file name.
///
/// # Errors
/// [`Error::Io`], [`Error::Csv`] for malformed rows, a repeated position, or positions
/// that are not 1..=N.
pub fn read_positions_csv(path: impl AsRef<Path>) -> Result<PositionTable, Error> {
    let path = path.as_ref();
    parse_positions_csv(open(path)?, &path.display().to_string())
}

/// [`read_positions_csv`] from any reader.
pub fn parse_positions_csv<R: Read>(reader: R, source: &str) -> Result<PositionTable, Error> {
    let mut rows: Vec<(usize, u64, Vector3<f64>)> = Vec::new();
    parse_rows(
        reader,
        source,
        ["position", "fx", "fy", "fz"],
        |line, cells| {
            let p = parse_index(source, line, cells[0], usize::MAX)?;
            if let Some((_, first, _)) = rows.iter().find(|(q, _, _)| *q == p) {
                return Err(csv_error(
                    source,
                    line,
                    1,
                    format!("position {p} already defined on line {first}"),
                ));
            }
            let f = parse_vector(source, line, &cells, ["fx", "fy", "fz"])?;
            if f.norm() == 0.0 {
                return Err(csv_error(
                    source,
                    line,
                    2,
                    "a zero specific force is not a position".into(),
                ));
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

/// Writes a calibration as pretty JSON to `path`, or to standard output when `path` is `-`.
///
/// # Errors
/// [`Error::Io`].
pub fn write_calibration_json(path: &str, file: &CalibrationFile) -> Result<(), Error> {
    let io_err = |e: std::io::Error| Error::Io {
        path: path.to_string(),
        message: e.to_string(),
    };
    let text = serde_json::to_string_pretty(file).map_err(|e| Error::Io {
        path: path.to_string(),
        message: e.to_string(),
    })?;
    if path == "-" {
        println!("{text}");
        Ok(())
    } else {
        std::fs::write(path, text + "\n").map_err(io_err)
    }
}

/// Reads a calibration JSON file (at least `bias` and `matrix`).
///
/// # Errors
/// [`Error::Io`], [`Error::Json`] with line and column.
pub fn read_calibration_json(path: impl AsRef<Path>) -> Result<CalibrationFile, Error> {
    let path = path.as_ref();
    let mut text = String::new();
    open(path)?
        .read_to_string(&mut text)
        .map_err(|e| Error::Io {
            path: path.display().to_string(),
            message: e.to_string(),
        })?;
    parse_calibration_json(&text, &path.display().to_string())
}

/// [`read_calibration_json`] from a string.
pub fn parse_calibration_json(text: &str, source: &str) -> Result<CalibrationFile, Error> {
    serde_json::from_str(text).map_err(|e| Error::Json {
        path: source.to_string(),
        line: e.line(),
        column: e.column(),
        message: e.to_string(),
    })
}

fn csv_error(source: &str, line: u64, column: usize, message: String) -> Error {
    Error::Csv {
        path: source.to_string(),
        line,
        column,
        message,
    }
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
        .from_reader(reader);
    let want = header.join(",");
    let mut record = csv::StringRecord::new();
    let mut seen_header = false;
    loop {
        match rdr.read_record(&mut record) {
            Ok(false) => break,
            Ok(true) => {}
            Err(e) => {
                let line = e.position().map_or(0, |p| p.line());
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
