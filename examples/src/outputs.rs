//! Output paths checked before any work starts: each output's directory exists, no two
//! outputs share a path, and no output overwrites an input. A session must not run for
//! minutes and then lose its result to a typo in `--output`.

use std::path::{Path, PathBuf};

/// A path as compared: the file itself canonicalised when it exists (so a symbolic link
/// to the input is the input: `--output` through a link must not replace the recording),
/// else its directory canonicalised (so `./x.json` and `x.json` are one file) joined with
/// its file name; the path itself when its directory does not exist.
fn key(path: &str) -> PathBuf {
    let p = Path::new(path);
    if let Ok(real) = std::fs::canonicalize(p) {
        return real;
    }
    let dir = match p.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    match (std::fs::canonicalize(dir), p.file_name()) {
        (Ok(d), Some(name)) => d.join(name),
        _ => p.to_path_buf(),
    }
}

/// Checks `outputs` (option name, path) against each other and against `inputs` (paths;
/// `-` is standard input and skipped). `-` as an output is refused unless `stdout_ok`
/// names that option (`--output -` writes the JSON to standard output).
///
/// # Errors
/// A message naming the option and the path, and what to do.
pub fn check(outputs: &[(&str, &str)], inputs: &[&str], stdout_ok: &[&str]) -> Result<(), String> {
    let mut seen: Vec<(PathBuf, &str)> = Vec::new();
    let ins: Vec<PathBuf> = inputs
        .iter()
        .filter(|p| **p != "-")
        .map(|p| key(p))
        .collect();
    for &(option, path) in outputs {
        if path == "-" {
            if stdout_ok.contains(&option) {
                continue;
            }
            return Err(format!(
                "{option} -: this output is a file; give a path (only --output - writes to standard output)"
            ));
        }
        if path.is_empty() {
            return Err(format!("{option}: empty path"));
        }
        let p = Path::new(path);
        if p.is_dir() {
            return Err(format!("{option} {path}: is a directory; give a file name"));
        }
        // `newdir/`: a directory meant, none there; the run would fail only at the end.
        if path.ends_with('/') || path.ends_with(std::path::MAIN_SEPARATOR) {
            return Err(format!(
                "{option} {path}: ends with a separator, so it names a directory (which does not exist); give a file name, e.g. {path}result.json (nothing was run)"
            ));
        }
        // A device, FIFO or terminal (`/dev/null`, `/dev/stdout`) is written in place by
        // `write_atomically`: no temporary is made beside it, and two outputs may share it.
        if std::fs::metadata(p).is_ok_and(|m| !m.is_file()) {
            continue;
        }
        let dir = match p.parent() {
            Some(d) if !d.as_os_str().is_empty() => d,
            _ => Path::new("."),
        };
        if !dir.is_dir() {
            return Err(format!(
                "{option} {path}: the directory {} does not exist; create it first (nothing was run)",
                dir.display()
            ));
        }
        // Writable: a probe file created and removed (the result itself is written
        // through a temporary in the same directory, so this is what it needs).
        let probe = dir.join(format!(".write-probe-{}", std::process::id()));
        match std::fs::File::create(&probe) {
            Ok(_) => {
                let _ = std::fs::remove_file(&probe);
            }
            Err(e) => {
                return Err(format!(
                    "{option} {path}: cannot write in {}: {e} (nothing was run)",
                    dir.display()
                ));
            }
        }
        let k = key(path);
        if ins.contains(&k) {
            return Err(format!(
                "{option} {path}: is also an input; write the result to another file"
            ));
        }
        if let Some((_, other)) = seen.iter().find(|(s, _)| *s == k) {
            return Err(format!(
                "{option} {path}: {other} writes the same file; give each output its own path"
            ));
        }
        seen.push((k, option));
    }
    Ok(())
}
