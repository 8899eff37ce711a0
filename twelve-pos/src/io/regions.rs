//! imucal's session list: labelled sample regions of a log (`{"x_p": {"start": 540,
//! "end": 1271}, ...}`, end exclusive), read as [`Part`]s.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use super::{FileError, Part, parse_json, read_json_text};
use crate::Error;

#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct Region {
    start: usize,
    end: usize,
}

/// Reads a session list (imucal's `*_session_list.json`): per label, the region's first
/// sample and one past its last (0-based indices into the log's samples, in its order),
/// sorted by start.
///
/// # Errors
/// [`FileError::Io`], [`FileError::Json`] (file, line, column, field), and
/// [`FileError::Csv`] (line 0: the whole file) for an empty region or two that overlap.
///
/// # Example
/// ```
/// let parts = twelve_pos::io::parse_regions_json(
///     r#"{"x_p": {"start": 540, "end": 1271}, "x_rot": {"start": 6770, "end": 7093}}"#, "list.json")?;
/// assert_eq!((parts[0].label.as_str(), parts[0].start, parts[0].end), ("x_p", 540, 1271));
/// # Ok::<(), twelve_pos::Error>(())
/// ```
pub fn parse_regions_json(text: &str, source: &str) -> Result<Vec<Part>, Error> {
    let map: BTreeMap<String, Region> = parse_json(text, source)?;
    let mut parts: Vec<Part> = map
        .into_iter()
        .map(|(label, r)| Part {
            label,
            start: r.start,
            end: r.end,
        })
        .collect();
    parts.sort_by_key(|p| p.start);
    let bad = |reason: String| {
        Error::from(FileError::Csv {
            path: PathBuf::from(source),
            line: 0,
            column: 0,
            message: reason,
        })
    };
    if let Some(p) = parts.iter().find(|p| p.end <= p.start) {
        return Err(bad(format!(
            "region {}: end {} is not after start {}",
            p.label, p.end, p.start
        )));
    }
    if let Some(w) = parts.windows(2).find(|w| w[1].start < w[0].end) {
        return Err(bad(format!(
            "regions {} and {} overlap",
            w[0].label, w[1].label
        )));
    }
    Ok(parts)
}

/// [`parse_regions_json`] from a file.
///
/// # Errors
/// As [`parse_regions_json`], and [`FileError::Io`].
pub fn read_regions_json(path: impl AsRef<Path>) -> Result<Vec<Part>, Error> {
    let path = path.as_ref();
    parse_regions_json(&read_json_text(path)?, &path.display().to_string())
}
