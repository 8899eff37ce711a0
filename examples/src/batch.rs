//! `calibrate --batch DIR --output-dir OUT`: one recording per unit, solved in parallel
//! (rayon, one unit per task), a JSON per unit and `summary.csv` with acceptance limits.
//! A bad file fails its unit with the reason, never the batch.

use std::{
    path::{Path, PathBuf},
    sync::atomic::{AtomicUsize, Ordering},
};

use rayon::prelude::*;
use twelve_pos::{
    Calibration, PositionTable,
    acceptance::{Limits, Violation},
};

use crate::calibrate::{Args, Streams};

/// One unit's outcome.
#[derive(Debug, Clone, PartialEq)]
pub struct Unit {
    /// The file stem.
    pub name: String,
    /// The calibration, or why there is none.
    pub result: Result<Calibration, String>,
}

/// The unit's figures checked against the limits ([`Limits::violations`]), each named
/// with the option that set its limit; empty when it passes.
pub fn violations(cal: &Calibration, nominal: &[f64; 3], limits: &Limits) -> Vec<String> {
    limits
        .violations(cal, nominal)
        .iter()
        .map(|v| {
            let flag = match v {
                Violation::Bias { .. } => "--max-bias",
                Violation::Scale { .. } => "--max-scale-error",
                _ => "--max-norm-error-mg",
            };
            format!("{v} ({flag})")
        })
        .collect()
}

/// The recordings of a batch: every `*.csv` in `dir`, sorted by name.
///
/// # Errors
/// When `dir` cannot be listed or holds no CSV file.
pub fn recordings(dir: &str) -> Result<Vec<PathBuf>, String> {
    let entries = std::fs::read_dir(dir).map_err(|e| format!("--batch {dir}: {e}"))?;
    let mut files: Vec<PathBuf> = entries
        .filter_map(Result::ok)
        .map(|e| e.path())
        .filter(|p| p.is_file() && p.extension().is_some_and(|x| x.eq_ignore_ascii_case("csv")))
        .collect();
    files.sort();
    if files.is_empty() {
        return Err(format!("--batch {dir}: no *.csv recordings"));
    }
    Ok(files)
}

/// The unit names (file stems) of `files`, checked to be distinct ignoring case: `dup.csv`
/// and `dup.CSV` would write one `dup.json` over the other (and on a case-insensitive file
/// system they are one file).
fn unique_names(files: &[PathBuf]) -> Result<(), String> {
    let mut seen: Vec<(String, &PathBuf)> = Vec::new();
    for f in files {
        let stem = f
            .file_stem()
            .map_or(String::new(), |s| s.to_string_lossy().to_lowercase());
        if let Some((_, other)) = seen.iter().find(|(s, _)| *s == stem) {
            return Err(format!(
                "--batch: {} and {} give the same unit name (their results would overwrite each other); rename one",
                other.display(),
                f.display()
            ));
        }
        seen.push((stem, f));
    }
    Ok(())
}

/// Whether a file is static samples (`position,...` header) rather than a log.
/// Only the start of the file is read (the header is in the first lines; the file is
/// read in full once, by its reader).
fn is_static(path: &Path) -> bool {
    use std::io::Read;
    let mut head = Vec::with_capacity(8192);
    std::fs::File::open(path)
        .and_then(|f| f.take(8192).read_to_end(&mut head))
        .is_ok_and(|_| twelve_pos::io::is_static_samples(&String::from_utf8_lossy(&head)))
}

/// Calibrates every recording of `args.batch`, writes `OUT/UNIT.json` and
/// `OUT/summary.csv`; returns an error when any unit failed (exit code 1), naming how
/// many.
///
/// # Errors
/// Unusable settings or directories; and "N of M units failed" after the summary is
/// written.
pub fn run(args: &Args, dir: &str, streams: &Streams) -> Result<(), Box<dyn std::error::Error>> {
    let out_dir = args
        .output_dir
        .as_deref()
        .ok_or("--batch needs --output-dir OUT for the per-unit JSON and summary.csv")?;
    std::fs::create_dir_all(out_dir).map_err(|e| format!("--output-dir {out_dir}: {e}"))?;
    if std::fs::canonicalize(out_dir).ok() == std::fs::canonicalize(dir).ok() {
        return Err(format!(
            "--output-dir {out_dir} is the --batch directory: its summary.csv would be read as a unit by the next batch; write the results to another directory"
        )
        .into());
    }
    let files = recordings(dir)?;
    unique_names(&files)?;
    let limits = Limits {
        max_bias_g: args.max_bias,
        max_scale_error: args.max_scale_error,
        max_norm_error_mg: args.max_norm_error_mg,
    };
    let table = crate::calibrate::position_table(args)?;
    // Per unit: no single-recording outputs (they would overwrite each other).
    let mut unit_args = args.clone();
    unit_args.report = None;
    unit_args.output = None;
    unit_args.export.clear();
    let args = &unit_args;
    let done = AtomicUsize::new(0);
    let progress = streams.wants_progress();
    let total = files.len();
    let units: Vec<Unit> = files
        .par_iter()
        .map(|path| {
            let name = path
                .file_stem()
                .map_or("unit".into(), |s| s.to_string_lossy().into_owned());
            let result = calibrate_unit(args, path, &table, out_dir, &name);
            let k = done.fetch_add(1, Ordering::Relaxed) + 1;
            if progress && (k.is_multiple_of(10) || k == total) {
                eprintln!("  {k}/{total} units");
            }
            Unit { name, result }
        })
        .collect();
    let nominal = nominal_scale(args, &units);
    let failed = write_summary(out_dir, &units, &nominal, &limits)?;
    streams.say(&format!(
        "{dir}: {total} units, {} passed, {failed} failed; wrote {out_dir}/summary.csv",
        total - failed
    ));
    if failed > 0 {
        return Err(format!("{failed} of {total} units failed (see {out_dir}/summary.csv)").into());
    }
    Ok(())
}

/// One unit: calibrate its recording with the run's settings, write its JSON.
fn calibrate_unit(
    args: &Args,
    path: &Path,
    table: &PositionTable,
    out_dir: &str,
    name: &str,
) -> Result<Calibration, String> {
    let p = path.display().to_string();
    let (mut sink_out, mut sink_err) = (std::io::sink(), std::io::sink());
    let quiet = Streams::new(args, &mut sink_out, &mut sink_err, false).silenced();
    let (cal, file, _) = crate::calibrate::calibrate_file(args, &p, is_static(path), table, &quiet)
        .map_err(|e| e.to_string())?;
    let mut file = file;
    file.extra.insert("unit".into(), name.into());
    let json = format!("{out_dir}/{name}.json");
    twelve_pos::io::write_calibration_json(&json, &file).map_err(|e| e.to_string())?;
    Ok(cal)
}

/// The nominal scale per axis: `--nominal-scale`, else the median over the units that
/// calibrated (units of one batch are one part type).
fn nominal_scale(args: &Args, units: &[Unit]) -> [f64; 3] {
    match args.nominal_scale {
        Some(s) => [s; 3],
        None => twelve_pos::acceptance::nominal_scale(
            units.iter().filter_map(|u| u.result.as_ref().ok()),
        ),
    }
}

/// Writes `summary.csv`; returns the number of failed units (error or out of limits).
fn write_summary(
    out_dir: &str,
    units: &[Unit],
    nominal: &[f64; 3],
    limits: &Limits,
) -> Result<usize, Box<dyn std::error::Error>> {
    let path = format!("{out_dir}/summary.csv");
    // Built in memory, then written whole: a failure keeps the previous summary.
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record([
        "unit",
        "status",
        "reason",
        "method",
        "bias_x",
        "bias_y",
        "bias_z",
        "scale_x",
        "scale_y",
        "scale_z",
        "cross_xy",
        "cross_xz",
        "cross_yx",
        "cross_yz",
        "cross_zx",
        "cross_zy",
        "predicted_norm_error_mg",
        "pass",
    ])?;
    let mut failed = 0;
    for u in units {
        let mut row: Vec<String> = vec![u.name.clone()];
        match &u.result {
            Err(reason) => {
                failed += 1;
                row.extend(["error".into(), reason.clone()]);
                row.extend(std::iter::repeat_n(String::new(), 14));
                row.push("false".into());
            }
            Ok(cal) => {
                let v = violations(cal, nominal, limits);
                let pass = v.is_empty();
                if !pass {
                    failed += 1;
                }
                row.push(if pass { "pass" } else { "fail" }.into());
                row.push(v.join("; "));
                row.push(cal.method.clone());
                let b = cal.model.bias();
                let d = cal.model.decompose();
                row.extend((0..3).map(|i| format!("{:?}", b[i])));
                row.extend((0..3).map(|i| format!("{:?}", d.scale[i])));
                for (i, j) in [(0, 1), (0, 2), (1, 0), (1, 2), (2, 0), (2, 1)] {
                    row.push(format!("{:?}", d.misalignment[(i, j)]));
                }
                row.push(cal.quality.as_ref().map_or(String::new(), |q| {
                    format!("{:.4}", q.predicted_norm_error.rms_mg)
                }));
                row.push(pass.to_string());
            }
        }
        w.write_record(&row)?;
    }
    let bytes = w.into_inner().map_err(|e| format!("{path}: {e}"))?;
    twelve_pos::io::write_file(&path, bytes)?;
    Ok(failed)
}
