//! `accel-cal batch DIR --output-dir OUT`: one recording per unit, solved in parallel
//! (rayon, one unit per task), a JSON per unit and `summary.csv` with acceptance limits.
//! A bad file fails its unit with the reason, never the batch.

use std::{
    path::{Path, PathBuf},
    sync::atomic::{AtomicUsize, Ordering},
};

use twelve_pos::{
    Calibration, PositionTable,
    acceptance::{Limits, Violation},
};

use crate::calibrate::{Args, Streams};

/// A violation worded with the option that set its limit: `bias x 0.1487 g over the limit
/// 0.1 g (--max-bias)`.
pub fn describe(v: &Violation) -> String {
    let flag = match v {
        Violation::Bias { .. } => "--max-bias",
        Violation::Scale { .. } => "--max-scale-error",
        _ => "--max-norm-error-mg",
    };
    format!("{v} ({flag})")
}

/// The recordings of a batch: every entry named `*.csv` in `dir`, sorted by name. One
/// that cannot be read (a dangling or looping link, a directory so named) is kept: it
/// fails as its unit, in the summary and the exit code, rather than being left out.
///
/// # Errors
/// When `dir` cannot be listed or holds no CSV file.
pub fn recordings(dir: &str) -> Result<Vec<PathBuf>, String> {
    let entries = std::fs::read_dir(dir).map_err(|e| format!("{dir}: {e}"))?;
    let mut files: Vec<PathBuf> = entries
        .filter_map(Result::ok)
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x.eq_ignore_ascii_case("csv")))
        .collect();
    files.sort();
    if files.is_empty() {
        return Err(format!("{dir}: no *.csv recordings"));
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
                "batch: {} and {} give the same unit name (their results would overwrite each other); rename one",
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
        .and_then(|f| {
            twelve_pos::io::utf8_reader(f)
                .take(8192)
                .read_to_end(&mut head)
        })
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
        .limits
        .output_dir
        .as_deref()
        .ok_or("batch needs --output-dir OUT for the per-unit JSON and summary.csv")?;
    std::fs::create_dir_all(out_dir).map_err(|e| format!("--output-dir {out_dir}: {e}"))?;
    if std::fs::canonicalize(out_dir).ok() == std::fs::canonicalize(dir).ok() {
        return Err(format!(
            "--output-dir {out_dir} is the batch's own directory: its summary.csv would be read as a unit by the next batch; write the results to another directory"
        )
        .into());
    }
    let files = recordings(dir)?;
    unique_names(&files)?;
    let limits = Limits {
        max_bias_g: args.limits.max_bias,
        max_scale_error: args.limits.max_scale_error,
        max_norm_error_mg: args.limits.max_norm_error_mg,
    };
    let table = crate::calibrate::position_table(args)?;
    // Per unit: no single-recording outputs (they would overwrite each other).
    let mut unit_args = args.clone();
    unit_args.report = None;
    unit_args.out.output = None;
    unit_args.out.export.clear();
    let args = &unit_args;
    let done = AtomicUsize::new(0);
    let progress = streams.wants_progress();
    let total = files.len();
    let named = files.iter().map(|path| {
        let name = path
            .file_stem()
            .map_or("unit".into(), |s| s.to_string_lossy().into_owned());
        (name, path)
    });
    let batch = twelve_pos::acceptance::run_batch(
        named,
        |name, path| {
            let result = calibrate_unit(args, path, &table, out_dir, name);
            let k = done.fetch_add(1, Ordering::Relaxed) + 1;
            if progress && (k.is_multiple_of(10) || k == total) {
                eprintln!("  {k}/{total} units");
            }
            result
        },
        &limits,
        args.limits.nominal_scale.map(|s| [s; 3]),
    );
    // Built in memory, then written whole: a failure keeps the previous summary.
    let summary = format!("{out_dir}/summary.csv");
    not_a_link(&summary)?;
    twelve_pos::io::write_file(&summary, batch.summary_csv_with(describe)?)?;
    let failed = batch.failed();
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
        .map_err(|e| crate::hints::with_flags(&e.to_string()))?;
    let mut file = file;
    file.provenance.unit = Some(name.into());
    let json = format!("{out_dir}/{name}.json");
    not_a_link(&json)?;
    twelve_pos::io::write_calibration_json(&json, &file).map_err(|e| e.to_string())?;
    Ok(cal)
}

/// A batch writes its own files: one of its outputs that is already a symbolic link
/// (perhaps to a recording, this unit's or another's) is refused rather than written
/// through, which would replace what it points to.
fn not_a_link(path: &str) -> Result<(), String> {
    match std::fs::symlink_metadata(path) {
        Ok(m) if m.file_type().is_symlink() => Err(format!(
            "{path} is a symbolic link{}: a batch writes its own files there; remove the link (nothing was written)",
            std::fs::read_link(path)
                .map(|t| format!(" to {}", t.display()))
                .unwrap_or_default()
        )),
        _ => Ok(()),
    }
}
