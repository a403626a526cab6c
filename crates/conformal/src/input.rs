//! Bounded reading of user files: the caps every cpnav reader shares.
//!
//! cpnav reads files written by hand, downloaded or logged by robots. A file can be
//! malformed in ways that cost unbounded memory before any parser sees a fault: `/dev/zero`
//! is one endless line, a binary file may have no newline in gigabytes. Every reader of the
//! workspace therefore goes through this module:
//!
//! - line-oriented formats (CSV, tracks, ndjson) wrap their reader in a [`LineLimit`]: a line
//!   longer than [`MAX_LINE_BYTES`] is an [`std::io::ErrorKind::InvalidData`] error naming
//!   the line;
//! - whole-file formats (TOML, MovingAI maps, URDF, model files) read with [`read_bounded`]:
//!   a file longer than [`MAX_FILE_BYTES`] is an error before it is held in memory.
//!
//! The values and their reasons are listed in `docs/limits.md`.
//!
//! # Example
//! ```
//! use cpnav_conformal::input::{LineLimit, MAX_LINE_BYTES};
//! use std::io::Read;
//! let long = vec![b'x'; MAX_LINE_BYTES + 1];
//! let mut text = Vec::new();
//! let e = LineLimit::new(&long[..]).read_to_end(&mut text).unwrap_err();
//! assert!(e.to_string().contains("line 1 is longer than"));
//! let mut ok = String::new();
//! LineLimit::new("a,b\n1,2\n".as_bytes()).read_to_string(&mut ok)?;
//! assert_eq!(ok, "a,b\n1,2\n");
//! # Ok::<(), std::io::Error>(())
//! ```

use std::io::{self, Read};
use std::path::Path;

/// The longest line a line-oriented reader accepts, in bytes (1 MiB): 50,000 scores of 20
/// characters each, far more than any scores, tracks or ndjson line in use.
pub const MAX_LINE_BYTES: usize = 1 << 20;

/// The largest file a whole-file reader accepts, in bytes (64 MiB): a 4096 x 4096 MovingAI
/// map is 16.8 MB, a scenario with 200 obstacle paths of 5000 points about 20 MB.
pub const MAX_FILE_BYTES: u64 = 64 << 20;

/// The error inside the [`io::Error`] of a [`LineLimit`] (find it with
/// `e.get_ref().and_then(|e| e.downcast_ref::<LineTooLong>())`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct LineTooLong {
    /// The 1-based line that is too long.
    pub line: u64,
    /// The limit in bytes.
    pub max: usize,
}

impl std::fmt::Display for LineTooLong {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "line {} is longer than {} bytes (the line-length cap, see docs/limits.md)",
            self.line, self.max
        )
    }
}

impl std::error::Error for LineTooLong {}

impl LineTooLong {
    /// The [`LineTooLong`] inside an I/O error, if that is what it is.
    pub fn of(e: &io::Error) -> Option<LineTooLong> {
        e.get_ref()
            .and_then(|inner| inner.downcast_ref::<LineTooLong>())
            .copied()
    }
}

/// A reader that fails once a line (the bytes between two `\n`; in [`LineLimit::csv`] mode
/// also a lone `\r`, as the csv crate ends records) exceeds a length.
#[derive(Debug)]
pub struct LineLimit<R> {
    inner: R,
    max: usize,
    current: usize,
    line: u64,
    /// A lone `\r` ends a line too (`\r\n` is one end).
    cr_ends_lines: bool,
    /// The last byte read was a `\r` that ended a line.
    after_cr: bool,
}

impl<R: Read> LineLimit<R> {
    /// Wraps `inner` with the limit [`MAX_LINE_BYTES`].
    pub fn new(inner: R) -> Self {
        Self::with_limit(inner, MAX_LINE_BYTES)
    }

    /// Wraps `inner` with a limit of `max` bytes per line (without the newline).
    pub fn with_limit(inner: R, max: usize) -> Self {
        LineLimit {
            inner,
            max,
            current: 0,
            line: 1,
            cr_ends_lines: false,
            after_cr: false,
        }
    }

    /// [`LineLimit::new`] for CSV text: `\n`, `\r\n` and a lone `\r` each end a line, as
    /// they end a record for the csv crate (a file with `\r` line ends is many short lines,
    /// not one long one).
    pub fn csv(inner: R) -> Self {
        LineLimit {
            cr_ends_lines: true,
            ..Self::new(inner)
        }
    }
}

impl<R: Read> Read for LineLimit<R> {
    fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
        let n = self.inner.read(buf)?;
        for &b in &buf[..n] {
            let after_cr = std::mem::take(&mut self.after_cr);
            if b == b'\n' {
                // the `\n` of `\r\n` ends the line its `\r` ended
                if !after_cr {
                    self.line += 1;
                }
                self.current = 0;
            } else if b == b'\r' && self.cr_ends_lines {
                self.line += 1;
                self.current = 0;
                self.after_cr = true;
            } else {
                self.current += 1;
                if self.current > self.max {
                    return Err(io::Error::new(
                        io::ErrorKind::InvalidData,
                        LineTooLong {
                            line: self.line,
                            max: self.max,
                        },
                    ));
                }
            }
        }
        Ok(n)
    }
}

/// Whether an I/O error reading a named input file is the input's fault rather than the
/// machine's: a missing, unreadable or directory path, or content that breaks a cap or is
/// not text. Front ends map the former to "bad input".
pub fn is_input_io(kind: io::ErrorKind) -> bool {
    use io::ErrorKind as K;
    matches!(
        kind,
        K::NotFound | K::PermissionDenied | K::InvalidData | K::InvalidInput | K::IsADirectory
    )
}

/// Reads a whole file of at most `max` bytes.
///
/// # Errors
/// The file's I/O error, or [`io::ErrorKind::InvalidData`] when it is longer than `max`
/// bytes (nothing more than `max + 1` bytes is read).
pub fn read_bounded(path: &Path, max: u64) -> io::Result<Vec<u8>> {
    let file = std::fs::File::open(path)?;
    let mut bytes = Vec::new();
    // `max = u64::MAX` has no `max + 1` (it wrapped to 0: an empty read); saturate instead
    file.take(max.saturating_add(1)).read_to_end(&mut bytes)?;
    if bytes.len() as u64 > max {
        return Err(io::Error::new(
            io::ErrorKind::InvalidData,
            format!("longer than {max} bytes (the file-size cap, see docs/limits.md)"),
        ));
    }
    Ok(bytes)
}

/// Reads a whole UTF-8 text file of at most [`MAX_FILE_BYTES`] bytes.
///
/// # Errors
/// As [`read_bounded`], and [`io::ErrorKind::InvalidData`] for text that is not UTF-8 (naming
/// the line of the first bad byte).
pub fn read_text(path: &Path) -> io::Result<String> {
    let bytes = read_bounded(path, MAX_FILE_BYTES)?;
    String::from_utf8(bytes).map_err(|e| {
        let at = e.utf8_error().valid_up_to();
        let line = e.as_bytes()[..at].iter().filter(|&&b| b == b'\n').count() + 1;
        io::Error::new(
            io::ErrorKind::InvalidData,
            format!("line {line}: not UTF-8 text"),
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dev_zero_is_one_endless_line() {
        let zero = std::io::repeat(0).take(10 * MAX_LINE_BYTES as u64);
        let mut sink = Vec::new();
        let e = LineLimit::new(zero).read_to_end(&mut sink).unwrap_err();
        assert_eq!(e.kind(), io::ErrorKind::InvalidData);
        assert_eq!(
            LineTooLong::of(&e),
            Some(LineTooLong {
                line: 1,
                max: MAX_LINE_BYTES
            })
        );
        assert!(sink.len() <= 2 * MAX_LINE_BYTES, "{}", sink.len());
    }

    #[test]
    fn the_line_number_is_counted() {
        let text = "ok\nok\ntoo long\n";
        let mut sink = Vec::new();
        let e = LineLimit::with_limit(text.as_bytes(), 4)
            .read_to_end(&mut sink)
            .unwrap_err();
        assert!(e.to_string().contains("line 3"), "{e}");
    }

    #[test]
    fn in_csv_mode_a_lone_cr_ends_a_line_and_cr_lf_ends_one() {
        let read = |limit: LineLimit<&[u8]>| {
            let mut sink = Vec::new();
            let mut limit = limit;
            limit.read_to_end(&mut sink).map(|_| sink)
        };
        // many short lines ended by a lone \r: one long line for the plain limit
        let cr = "ab\rcd\ref\r";
        assert!(read(LineLimit::with_limit(cr.as_bytes(), 4)).is_err());
        let csv = |text: &'static str| LineLimit {
            cr_ends_lines: true,
            ..LineLimit::with_limit(text.as_bytes(), 4)
        };
        assert_eq!(read(csv(cr)).unwrap(), cr.as_bytes());
        // the line numbers: \r\n is one line end, a lone \r and a lone \n one each
        for text in [
            "ok\r\nok\r\ntoo long\r\n",
            "ok\rok\ntoo long",
            "ok\n\rtoo long",
        ] {
            let e = read(csv(text)).unwrap_err();
            assert!(e.to_string().contains("line 3"), "{text:?}: {e}");
        }
        // the same bytes through a reader that hands them over one at a time
        struct OneByte<'a>(&'a [u8]);
        impl Read for OneByte<'_> {
            fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
                let Some((&b, rest)) = self.0.split_first() else {
                    return Ok(0);
                };
                buf[0] = b;
                self.0 = rest;
                Ok(1)
            }
        }
        let mut limit = LineLimit::csv(OneByte(b"ok\r\nok\r\n"));
        limit.max = 2;
        let mut sink = Vec::new();
        limit.read_to_end(&mut sink).unwrap();
        assert_eq!(limit.line, 3);
    }

    #[test]
    fn bounded_reads_stop_at_the_cap() {
        let dir = std::env::temp_dir().join(format!("cpnav-input-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let f = dir.join("big.txt");
        std::fs::write(&f, vec![b'a'; 101]).unwrap();
        assert!(read_bounded(&f, 100).is_err());
        assert_eq!(read_bounded(&f, 101).unwrap().len(), 101);
        std::fs::write(&f, b"ok\n\xff\n").unwrap();
        let e = read_text(&f).unwrap_err();
        assert!(e.to_string().contains("line 2"), "{e}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
