//! Outputs that are whole or absent: every file this crate writes goes to a temporary file
//! in the same directory first and is renamed over the target only once it is complete
//! and synced, so a failure (a full disk, a closed pipe, an error half-way) keeps the
//! previous file and leaves no partial file behind (the temporary is removed when
//! dropped). The `tempfile` crate makes the temporary; the rename is atomic on one file
//! system, which "the same directory" guarantees.
//!
//! Two kinds of path are not replaced. A path that names something other than a regular
//! file (a device such as `/dev/null` or `/dev/stdout`, a FIFO, a terminal) is written in
//! place: renaming a regular file over it would replace the device, and a user who runs
//! the program as root with `--output /dev/null` would turn the system's `/dev/null`
//! into a regular file that collects everything later sent there. A symbolic link stays a
//! link: the file it points to is the one replaced.

use std::{
    io::{BufWriter, Write},
    path::Path,
};

use crate::Error;

/// Writes a file at `path` whole or not at all: `write` fills a buffered writer on a
/// temporary file in `path`'s directory, which is then flushed, synced and renamed onto
/// `path`. A device, FIFO or terminal at `path` is written in place instead, and a
/// symbolic link is followed (see the module documentation).
///
/// # Errors
/// [`FileError::Io`](crate::FileError::Io) naming `path` when the directory does not exist or is not writable, when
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
    let given = path.as_ref();
    let name = given.display().to_string();
    let fail = |e: std::io::Error| super::io_error(&name, e);
    if std::fs::metadata(given).is_ok_and(|m| !m.is_file() && !m.is_dir()) {
        return write_in_place(given, write).map_err(fail);
    }
    // A link to an existing file: replace the file it points to and keep the link.
    let resolved = match std::fs::symlink_metadata(given) {
        Ok(m) if m.file_type().is_symlink() => std::fs::canonicalize(given).ok(),
        _ => None,
    };
    let path = resolved.as_deref().unwrap_or(given);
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

/// Writes into an existing device, FIFO or terminal: there is no previous content to
/// keep and no directory entry to replace.
fn write_in_place(
    path: &Path,
    write: impl FnOnce(&mut dyn Write) -> std::io::Result<()>,
) -> std::io::Result<()> {
    let file = std::fs::OpenOptions::new().write(true).open(path)?;
    let mut w = BufWriter::new(file);
    write(&mut w)?;
    w.flush()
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
