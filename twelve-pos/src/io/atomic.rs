//! Outputs that are whole or absent: every file this crate writes goes to a temporary file
//! in the same directory first and is renamed over the target only once it is complete
//! and synced, so a failure (a full disk, a closed pipe, an error half-way) keeps the
//! previous file and leaves no partial file behind (the temporary is removed when
//! dropped). The `tempfile` crate makes the temporary; the rename is atomic on one file
//! system, which "the same directory" guarantees.

use std::{
    io::{BufWriter, Write},
    path::Path,
};

use crate::Error;

/// Writes a file at `path` whole or not at all: `write` fills a buffered writer on a
/// temporary file in `path`'s directory, which is then flushed, synced and renamed onto
/// `path`.
///
/// # Errors
/// [`Error::Io`] naming `path` when the directory does not exist or is not writable, when
/// `write` fails, or when the rename fails; `path` is then unchanged.
///
/// # Example
/// ```
/// let dir = std::env::temp_dir().join(format!("atomic-doc-{}", std::process::id()));
/// std::fs::create_dir_all(&dir)?;
/// let path = dir.join("x.txt");
/// twelve_pos::io::write_atomically(&path, |w| w.write_all(b"first"))?;
/// // A failed write keeps the previous file.
/// let failed = twelve_pos::io::write_atomically(&path, |w| {
///     w.write_all(b"half")?;
///     Err(std::io::Error::other("disk full"))
/// });
/// assert!(failed.is_err());
/// assert_eq!(std::fs::read_to_string(&path)?, "first");
/// assert_eq!(std::fs::read_dir(&dir)?.count(), 1); // no temporary left
/// # std::fs::remove_dir_all(&dir)?;
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub fn write_atomically(
    path: impl AsRef<Path>,
    write: impl FnOnce(&mut dyn Write) -> std::io::Result<()>,
) -> Result<(), Error> {
    let path = path.as_ref();
    let name = path.display().to_string();
    let fail = |e: std::io::Error| super::io_error(&name, e);
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    if !dir.is_dir() {
        return Err(fail(std::io::Error::new(
            std::io::ErrorKind::NotFound,
            format!("the directory {} does not exist", dir.display()),
        )));
    }
    if path.is_dir() {
        return Err(fail(std::io::Error::new(
            std::io::ErrorKind::IsADirectory,
            "is a directory; give a file name",
        )));
    }
    // The temporary's own name is left out of errors: the user named `path`.
    let tmp = tempfile::Builder::new()
        .prefix(".tmp-")
        .tempfile_in(dir)
        .map_err(|e| {
            use std::io::ErrorKind as K;
            let why = match e.kind() {
                K::PermissionDenied => "permission denied".to_string(),
                K::ReadOnlyFilesystem => "a read-only file system".to_string(),
                K::StorageFull => "no space left".to_string(),
                K::NotFound => "files cannot be created there".to_string(),
                other => other.to_string(),
            };
            fail(std::io::Error::new(
                e.kind(),
                format!("cannot create a file in {}: {why}", dir.display()),
            ))
        })?;
    // The temporary is private (0600); the result gets the permissions of the file it
    // replaces, or those of a new file (0644 before the umask on Unix).
    let perms = match std::fs::metadata(path) {
        Ok(m) => Some(m.permissions()),
        Err(_) => default_permissions(),
    };
    if let Some(p) = perms {
        tmp.as_file().set_permissions(p).map_err(fail)?;
    }
    {
        let mut w = BufWriter::new(tmp.as_file());
        write(&mut w).map_err(fail)?;
        w.flush().map_err(fail)?;
    }
    tmp.as_file().sync_all().map_err(fail)?;
    tmp.persist(path).map_err(|e| fail(e.error))?;
    Ok(())
}

/// [`write_atomically`] for bytes in memory.
///
/// # Errors
/// As [`write_atomically`].
pub fn write_file(path: impl AsRef<Path>, bytes: impl AsRef<[u8]>) -> Result<(), Error> {
    write_atomically(path, |w| w.write_all(bytes.as_ref()))
}

/// A new file's permissions: 0644 less the umask is not readable without `libc`, so 0644.
#[cfg(unix)]
fn default_permissions() -> Option<std::fs::Permissions> {
    use std::os::unix::fs::PermissionsExt;
    Some(std::fs::Permissions::from_mode(0o644))
}

#[cfg(not(unix))]
fn default_permissions() -> Option<std::fs::Permissions> {
    None
}
