//! Text input with bounded lines: every reader of this crate reads through
//! [`TextReader`], so a file that is not text (`/dev/zero`, a binary dump) is refused at
//! its line and column instead of growing one "line" until memory runs out, and a UTF-16
//! file with its byte-order mark (Windows PowerShell's `>` writes one) is read as text.

use std::io::Read;

use encoding_rs_io::{DecodeReaderBytes, DecodeReaderBytesBuilder};

/// Longest line accepted, bytes (1 MiB). A log line of a hundred 20-digit columns is
/// 2 KiB and a calibration JSON written on one line a few KiB; a longer line is not a
/// line of a text log.
pub const MAX_LINE_BYTES: usize = 1 << 20;

/// Why a [`TextReader`] stopped: carried inside the [`std::io::Error`] it returns, and
/// turned by the crate's readers into [`crate::FileError::Csv`] at `line`, `column`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TextFault {
    /// 1-based line.
    pub line: u64,
    /// 1-based byte column.
    pub column: usize,
    /// What was found and what to do.
    pub message: String,
}

impl std::fmt::Display for TextFault {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "line {}, column {}: {}",
            self.line, self.column, self.message
        )
    }
}

impl std::error::Error for TextFault {}

/// A [`Read`] adapter that passes text through and fails, with a [`TextFault`], at the
/// first NUL byte (binary data, or UTF-16 without a byte-order mark, which no CSV log
/// contains) or at a line longer than [`MAX_LINE_BYTES`]. Input that starts with a UTF-16
/// byte-order mark is transcoded to UTF-8 first (`encoding_rs_io`); other bytes pass
/// through unchanged (a Latin-1 byte is the caller's to decode lossily). Lines and columns
/// count the UTF-8 bytes. Memory is constant: it counts, it does not buffer lines.
///
/// # Example
/// ```
/// use std::io::Read;
/// use twelve_pos::io::TextReader;
/// let mut text = String::new();
/// TextReader::new("t,ax\n0,1\n".as_bytes()).read_to_string(&mut text).unwrap();
/// assert_eq!(text, "t,ax\n0,1\n");
/// let err = TextReader::new("t,ax\n0,\0\n".as_bytes())
///     .read_to_string(&mut text)
///     .unwrap_err();
/// assert!(err.to_string().starts_with("line 2, column 3: a NUL byte"));
/// // UTF-16 with its byte-order mark, as Windows PowerShell writes files.
/// let utf16: Vec<u8> = [0xFF, 0xFE].into_iter()
///     .chain("t,ax\n".encode_utf16().flat_map(u16::to_le_bytes)).collect();
/// let mut text = String::new();
/// TextReader::new(utf16.as_slice()).read_to_string(&mut text).unwrap();
/// assert_eq!(text, "t,ax\n");
/// ```
#[derive(Debug)]
pub struct TextReader<R> {
    inner: DecodeReaderBytes<R, Vec<u8>>,
    line: u64,
    column: usize,
    max_line: usize,
    /// The last buffer ended in a `\r`, passed on as `\n`: a `\n` that starts the next
    /// is the rest of that `\r\n` and is dropped.
    after_cr: bool,
}

impl<R: Read> TextReader<R> {
    /// Wraps `inner` with the limit [`MAX_LINE_BYTES`].
    pub fn new(inner: R) -> Self {
        Self::with_max_line(inner, MAX_LINE_BYTES)
    }

    /// Wraps `inner` with a line limit of `max_line` bytes (at least 1).
    pub fn with_max_line(inner: R, max_line: usize) -> Self {
        Self {
            inner: utf8_passthru(inner),
            line: 1,
            column: 0,
            max_line: max_line.max(1),
            after_cr: false,
        }
    }

    fn fault(&self, column: usize, message: String) -> std::io::Error {
        std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            TextFault {
                line: self.line,
                column,
                message,
            },
        )
    }
}

impl<R: Read> Read for TextReader<R> {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        let mut n = self.inner.read(buf)?;
        // A `\n` left of a `\r\n` split between two reads.
        while self.after_cr && n > 0 && buf[0] == b'\n' {
            buf.copy_within(1..n, 0);
            n -= 1;
            self.after_cr = false;
            if n == 0 {
                n = self.inner.read(buf)?;
            }
        }
        self.after_cr = false;
        // Classic Mac line ends (`\r` alone) become `\n`, so such a file reads as lines
        // (it read as one line: "no samples after the header"); `\r\n` stays.
        for k in 0..n {
            if buf[k] == b'\r' {
                match buf.get(k + 1).filter(|_| k + 1 < n) {
                    Some(b'\n') => {}
                    Some(_) => buf[k] = b'\n',
                    None => {
                        buf[k] = b'\n';
                        self.after_cr = true;
                    }
                }
            }
        }
        for &b in &buf[..n] {
            if b == b'\n' {
                self.line += 1;
                self.column = 0;
                continue;
            }
            self.column += 1;
            if b == 0 {
                return Err(self.fault(
                    self.column,
                    "a NUL byte: binary data, not a text log (a UTF-16 export? save it as UTF-8)"
                        .into(),
                ));
            }
            if self.column > self.max_line {
                return Err(self.fault(
                    self.column,
                    format!(
                        "the line is longer than {} bytes without a line end: not a text log",
                        self.max_line
                    ),
                ));
            }
        }
        Ok(n)
    }
}

/// `inner` as UTF-8 bytes: transcoded when it starts with a UTF-16 byte-order mark,
/// passed through unchanged otherwise (as [`TextReader`] reads). For a caller that splits
/// lines itself, such as a live stream.
///
/// # Example
/// ```
/// use std::io::Read;
/// let utf16: Vec<u8> = [0xFE, 0xFF].into_iter()
///     .chain("0,1\n".encode_utf16().flat_map(u16::to_be_bytes)).collect();
/// let mut bytes = Vec::new();
/// twelve_pos::io::utf8_reader(utf16.as_slice()).read_to_end(&mut bytes).unwrap();
/// assert!(bytes.ends_with(b"0,1\n"));
/// ```
pub fn utf8_reader<R: Read>(inner: R) -> impl Read {
    utf8_passthru(inner)
}

fn utf8_passthru<R: Read>(inner: R) -> DecodeReaderBytes<R, Vec<u8>> {
    // UTF-8 passes through as bytes even after a UTF-8 byte-order mark: the readers
    // decode lossily and name a bad byte at its line and column. The mark itself is
    // dropped: passed on through this decoder, the csv crate's reader read a static file
    // that starts with it as empty (hardening.rs).
    DecodeReaderBytesBuilder::new()
        .utf8_passthru(true)
        .strip_bom(true)
        .build(inner)
}

/// The [`TextFault`] inside an I/O error, if a [`TextReader`] raised it.
pub(crate) fn fault_of(e: &std::io::Error) -> Option<&TextFault> {
    e.get_ref()
        .and_then(|inner| inner.downcast_ref::<TextFault>())
}

/// Reads a whole text file through a [`TextReader`], decoding bytes lossily (as the log
/// reader does: a Latin-1 byte in a comment must not make the file unreadable; in a
/// number cell it is then named by the parser).
///
/// # Errors
/// [`crate::FileError::Io`] (missing, unreadable, a directory);
/// [`crate::FileError::Csv`] at the line and column of a NUL byte or an overlong line.
pub fn read_text(path: impl AsRef<std::path::Path>) -> Result<String, crate::Error> {
    read_text_with(path.as_ref(), MAX_LINE_BYTES)
}

/// The longest JSON file read (256 MiB): a JSON file may be one line (minified, or
/// written by `json.dump` without an indent), so the per-line limit of a log does not
/// apply, only this bound on memory.
pub const MAX_JSON_BYTES: usize = 1 << 28;

/// [`read_text`] for a JSON file: one line may be as long as [`MAX_JSON_BYTES`] (a
/// minified calibration of a long session is over 1 MiB on one line).
///
/// # Errors
/// As [`read_text`].
pub fn read_json_text(path: impl AsRef<std::path::Path>) -> Result<String, crate::Error> {
    read_text_with(path.as_ref(), MAX_JSON_BYTES)
}

fn read_text_with(path: &std::path::Path, max_line: usize) -> Result<String, crate::Error> {
    let name = path.display().to_string();
    let mut bytes = Vec::new();
    TextReader::with_max_line(super::open(path)?, max_line)
        .read_to_end(&mut bytes)
        .map_err(|e| super::io_error(&name, e))?;
    Ok(match String::from_utf8(bytes) {
        Ok(text) => text,
        Err(e) => String::from_utf8_lossy(e.as_bytes()).into_owned(),
    })
}
