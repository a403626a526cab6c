//! Obstacle paths from a CSV file: the `obstacles_csv` form of the grid scenario, for scenarios
//! with many obstacles or long horizons (a TOML array of arrays is slow to parse and large in
//! memory).
//!
//! ```text
//! # comment lines start with '#'
//! id,radius,t,x,y
//! 7,0.5,0,10.0,4.0
//! 7,0.5,1,10.5,4.0
//! 3,0.25,0,2.0,2.0
//! 7,0.5,2,11.0,4.0
//! ```
//!
//! - The header is exactly `id,radius,t,x,y` (after a UTF-8 byte-order mark, if any); one row
//!   per obstacle and time.
//! - `id` is an integer naming the obstacle; `t` a non-negative integer. Each id's rows have
//!   `t = 0, 1, 2, ...` in order, without gaps, and one radius (`>= 0`). `x`, `y` are the
//!   predicted centre at `t` (cell units); after an id's last `t` the centre is held there.
//! - One id's rows need not be contiguous: rows of several ids may interleave (as when a file is
//!   written time by time), as long as each id's own `t` runs `0, 1, 2, ...` in file order.
//!   Obstacle `i` of the problem is the `i`-th id to appear in the file.
//! - Fields may be padded with spaces (and quoted, as CSV allows). A value that does not parse,
//!   a NaN or an infinity is an error naming the file, the line and the column.
//!
//! Row `id, radius, t, x, y` means exactly `path[t] = [x, y]` of an `[[obstacles]]` table with
//! that `radius`.
//!
//! ## How it is read
//! The rows are cut into *segments*, maximal runs of consecutive rows of one id, each checked
//! on its own (values, `t` consecutive, one radius); a merge then appends the segments, in file
//! order, to their ids' paths, checking that each continues its id (`t0` = the path's length, the
//! same radius). So the first fault in file order is the one reported, and interleaved ids cost
//! nothing special. The rows are cut at line ends into chunks of about 256 KiB, which the
//! calling thread and one helper thread per further core take in turn (each helper first moves
//! to another core than the caller's, see `placement.rs`; each chunk streams its
//! byte range through a file handle of its own: the file is never held whole); the merge takes
//! them in file order. The result and the first error are those of one chunk, since a cut only
//! splits a segment in two and the merge checks the second half like any other segment. A quoted
//! field may hold a line end, so if a chunk sees a `"` the rows are parsed again as one chunk.
//! The line of an error is counted only when there is one (for a file, by streaming it again).
//!
//! ## Caps
//! Every line is held to the line cap of [`cpnav_conformal::input`]: a line longer than
//! `cpnav_conformal::input::MAX_LINE_BYTES` (1 MiB) is a [`DiscreteError::Io`] naming the file,
//! whose source is a [`LineTooLong`] with the file's line, as with
//! [`cpnav_conformal::input::LineLimit`]. (The check is made per read rather than per byte:
//! `LineLimit`'s loop over every byte cost 3.8 ms on a 5 MB file the parse reads in about 10.)
//! The file may hold at most
//! [`MAX_OBSTACLES_CSV_BYTES`] (1 GiB): a longer one is refused from its length before any read,
//! and a file whose length is not known in advance (`/dev/zero`, a pipe) fails once that many
//! bytes came through. So `/dev/zero` or a huge file without a line end is an error, never an
//! allocation failure. A pipe (`/dev/stdin`, a FIFO, `<(...)`), which cannot be read again
//! from an offset as the parallel parts are, is read once under both caps and parsed in memory.

use crate::error::{DiscreteError, Result};
use crate::placement::Spread;
use crate::problem::DiscObstacle;
use cpnav_conformal::input::{LineTooLong, MAX_LINE_BYTES};
use cpnav_conformal::{parse_csv_integer, parse_csv_number};
use rustc_hash::FxHashMap;
use std::io::{self, Read, Seek, SeekFrom};
use std::path::Path;
use std::sync::atomic::{AtomicUsize, Ordering};

/// The required header.
const HEADER: [&str; 5] = ["id", "radius", "t", "x", "y"];

/// Input is cut into chunks of about this many bytes (the last may be shorter), parsed by as
/// many threads as there are cores (so input under 2 chunks is parsed by the caller alone).
pub(crate) const CSV_CHUNK_BYTES: u64 = 1 << 18;

/// The largest obstacles CSV accepted, in bytes (1 GiB, `docs/limits.md`): the largest problem
/// [`Problem::validate`](crate::Problem::validate) accepts, [`crate::MAX_OBSTACLE_STEPS`] rows,
/// written with short rows of about 21 bytes. The parsed paths take 16 bytes a row. (The
/// whole-file cap [`cpnav_conformal::input::MAX_FILE_BYTES`], 64 MiB, would refuse 500 obstacles
/// over `H = 5000`, the kind of scenario the CSV form is for.)
pub const MAX_OBSTACLES_CSV_BYTES: u64 = 1 << 30;

/// Reads an obstacles CSV file (format in the module docs) into obstacles, in order of first
/// appearance of their ids. The file is streamed, in parallel parts when it is large.
///
/// # Errors
/// [`DiscreteError::Io`] naming the file if it cannot be read, is longer than
/// [`MAX_OBSTACLES_CSV_BYTES`] ([`io::ErrorKind::InvalidData`]) or has a line longer than
/// `cpnav_conformal::input::MAX_LINE_BYTES` (`InvalidData` whose source is a [`LineTooLong`]
/// naming the line); [`DiscreteError::Parse`] naming the file, line and column of the first
/// fault: a bad header, a row without 5 values, a non-integer `id` or `t`, a `t` out of order or
/// with a gap for its id, a value that is not a number or not finite, a negative radius, or a
/// radius that differs from the id's first one.
pub fn read_obstacles_csv(path: impl AsRef<Path>) -> Result<Vec<DiscObstacle>> {
    let path = path.as_ref();
    let unseekable = read_unseekable(path).map_err(|source| DiscreteError::Io {
        file: path.to_path_buf(),
        source,
    })?;
    match unseekable {
        Some(bytes) => parse_obstacles_csv(&bytes, path),
        None => CsvJob::open(Source::File(path), path, CSV_CHUNK_BYTES)?.run_with_helpers(),
    }
}

/// The bytes of a source that cannot be read again from an offset, as the parallel parts
/// are (a pipe: `/dev/stdin`, a FIFO, `<(...)`), read once under the size cap and the line
/// cap; `None` for a file that can (or that cannot be opened: the streamed read reports it).
pub(crate) fn read_unseekable(path: &Path) -> io::Result<Option<Vec<u8>>> {
    if path.is_dir() {
        return Ok(None);
    }
    let Ok(mut file) = std::fs::File::open(path) else {
        return Ok(None);
    };
    if file.stream_position().is_ok() {
        return Ok(None);
    }
    let mut bytes = Vec::new();
    cpnav_conformal::input::LineLimit::csv(SizeCap {
        inner: file,
        left: MAX_OBSTACLES_CSV_BYTES,
        max_bytes: MAX_OBSTACLES_CSV_BYTES,
    })
    .read_to_end(&mut bytes)?;
    Ok(Some(bytes))
}

/// Parses the text of an obstacles CSV (format in the module docs); `label` names it in errors.
///
/// # Errors
/// As [`read_obstacles_csv`].
///
/// # Example
/// ```
/// use cpnav_discrete::parse_obstacles_csv;
/// let text = "id,radius,t,x,y\n7,0.5,0,10,4\n3,0.25,0,2,2\n7,0.5,1,10.5,4\n";
/// let obstacles = parse_obstacles_csv(text.as_bytes(), "paths.csv")?;
/// assert_eq!(obstacles.len(), 2);
/// assert_eq!((obstacles[0].radius, obstacles[0].path.clone()), (0.5, vec![[10.0, 4.0], [10.5, 4.0]]));
/// assert_eq!(obstacles[1].path, vec![[2.0, 2.0]]);
///
/// let gap = "id,radius,t,x,y\n7,0.5,0,10,4\n# a comment\n7,0.5,2,11,4\n";
/// let e = parse_obstacles_csv(gap.as_bytes(), "paths.csv").unwrap_err();
/// assert!(e.to_string().starts_with("paths.csv: line 4, column 3: id 7: t = 2 after t = 0"), "{e}");
/// # Ok::<(), cpnav_discrete::DiscreteError>(())
/// ```
pub fn parse_obstacles_csv(data: &[u8], label: impl AsRef<Path>) -> Result<Vec<DiscObstacle>> {
    CsvJob::open(Source::Bytes(data), label.as_ref(), CSV_CHUNK_BYTES)?.run_with_helpers()
}

/// Where the text comes from.
#[derive(Clone, Copy)]
pub(crate) enum Source<'a> {
    /// In memory.
    Bytes(&'a [u8]),
    /// A file, opened once per part and streamed (never held whole).
    File(&'a Path),
}

impl<'a> Source<'a> {
    /// A reader of bytes `from..to` (`None`: to the end) that fails once it passed byte
    /// `max_bytes` of the source (the size cap, for a file whose length was not known).
    fn open(
        self,
        from: u64,
        to: Option<u64>,
        max_bytes: u64,
    ) -> io::Result<Box<dyn Read + Send + 'a>> {
        match self {
            Source::Bytes(data) => {
                let end = data.len() as u64;
                let (from, to) = (from.min(end), to.map_or(end, |t| t.min(end)));
                // both within data.len(), so the conversions are exact
                let (from, to) = (from as usize, (to as usize).max(from as usize));
                Ok(Box::new(&data[from..to]))
            }
            Source::File(path) => {
                // a folder opens on Linux and fails only on the first read, which the CSV
                // reader would report at line 0: say what it is instead
                if path.is_dir() {
                    return Err(std::io::Error::new(
                        std::io::ErrorKind::InvalidInput,
                        "is a folder, not a file",
                    ));
                }
                let mut file = std::fs::File::open(path)?;
                file.seek(SeekFrom::Start(from))?;
                let to = to.map_or(u64::MAX, |to| to.saturating_sub(from));
                Ok(Box::new(SizeCap {
                    inner: file.take(to),
                    left: max_bytes.saturating_sub(from),
                    max_bytes,
                }))
            }
        }
    }

    /// The length in bytes.
    fn len(self) -> std::io::Result<u64> {
        match self {
            Source::Bytes(data) => Ok(data.len() as u64),
            Source::File(path) => Ok(std::fs::metadata(path)?.len()),
        }
    }

    /// The first byte after the first line end at or after `at`, if there is one.
    fn line_start_after(self, at: u64, max_bytes: u64) -> io::Result<Option<u64>> {
        let mut reader = self.open(at, None, max_bytes)?;
        let mut buf = vec![0; 1 << 12];
        let mut pos = at;
        loop {
            let n = reader.read(&mut buf)?;
            if n == 0 {
                return Ok(None);
            }
            if let Some(i) = buf[..n].iter().position(|&b| b == b'\n') {
                return Ok(Some(pos + i as u64 + 1));
            }
            pos += n as u64;
        }
    }

    /// The 1-based line of byte `offset` (see [`line_at`]), streaming the first `max_bytes`
    /// bytes of the source again (an error only: the text is never held whole).
    fn line_at(self, offset: u64, skip: bool, max_bytes: u64) -> io::Result<u64> {
        line_at(self.open(0, Some(max_bytes), max_bytes)?, offset, skip)
    }
}

/// A reader that fails once more than `left` bytes would come through it: the size cap of
/// [`MAX_OBSTACLES_CSV_BYTES`] for a file whose length is not known in advance (`/dev/zero`,
/// a pipe; a regular file is refused from its length before it is read).
struct SizeCap<R> {
    inner: R,
    left: u64,
    max_bytes: u64,
}

impl<R: Read> Read for SizeCap<R> {
    fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
        // one byte more than is allowed tells a source at the cap from a longer one
        let want =
            usize::try_from(self.left.saturating_add(1)).map_or(buf.len(), |w| w.min(buf.len()));
        let n = self.inner.read(&mut buf[..want])?;
        if n as u64 > self.left {
            return Err(too_big(self.max_bytes));
        }
        self.left -= n as u64;
        Ok(n)
    }
}

/// The line-length cap of [`cpnav_conformal::input::LineLimit`] (a line of more than `max`
/// bytes without its line end fails the read), checked per read rather than per byte: only the
/// line that runs across reads can grow long unless a read is longer than `max`, so the first
/// and last line ends of each read, usually a row's length from its ends, are all it needs.
/// The error holds a [`LongLine`] at the line's first byte.
struct LineCap<R> {
    inner: R,
    max: u64,
    /// The source offset of the next byte.
    pos: u64,
    /// The source offset of the current line's first byte.
    line_start: u64,
}

impl<R: Read> LineCap<R> {
    /// Reads `inner`, which starts at a line start at source offset `from`.
    fn new(inner: R, from: u64) -> Self {
        LineCap {
            inner,
            max: MAX_LINE_BYTES as u64,
            pos: from,
            line_start: from,
        }
    }

    /// The error of the line that starts at `start`.
    fn too_long(&mut self, start: u64) -> io::Error {
        self.line_start = start;
        io::Error::new(
            io::ErrorKind::InvalidData,
            LongLine {
                start,
                max: self.max,
            },
        )
    }
}

impl<R: Read> Read for LineCap<R> {
    fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
        let n = self.inner.read(buf)?;
        let got = &buf[..n];
        let start = self.pos;
        if let Some(first) = got.iter().position(|&b| b == b'\n') {
            if start + first as u64 - self.line_start > self.max {
                return Err(self.too_long(self.line_start));
            }
            let last = got.iter().rposition(|&b| b == b'\n').unwrap_or(first);
            if n as u64 > self.max && last > first {
                // lines wholly inside this read
                let mut at = first + 1;
                for line in got[first + 1..last].split(|&b| b == b'\n') {
                    if line.len() as u64 > self.max {
                        return Err(self.too_long(start + at as u64));
                    }
                    at += line.len() + 1;
                }
            }
            self.line_start = start + last as u64 + 1;
        }
        self.pos = start + n as u64;
        if self.pos - self.line_start > self.max {
            return Err(self.too_long(self.line_start));
        }
        Ok(n)
    }
}

/// The error inside the I/O error of a [`LineCap`]: the line that starts at source offset
/// `start` is longer than `max` bytes ([`CsvJob::fail`] makes it a [`LineTooLong`] naming
/// the line).
#[derive(Debug)]
struct LongLine {
    start: u64,
    max: u64,
}

impl std::fmt::Display for LongLine {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "the line at byte {} is longer than {} bytes (the line-length cap, see docs/limits.md)",
            self.start, self.max
        )
    }
}

impl std::error::Error for LongLine {}

/// The error of a source longer than `max_bytes`.
fn too_big(max_bytes: u64) -> io::Error {
    io::Error::new(
        io::ErrorKind::InvalidData,
        format!(
            "longer than {max_bytes} bytes (the obstacles CSV size cap MAX_OBSTACLES_CSV_BYTES, see \
             docs/limits.md)"
        ),
    )
}

/// A reader that notes whether a `"` went through it (a quoted field may hold a line end, so
/// parts cut at line ends are only right for text without quotes).
struct QuoteWatch<R> {
    inner: R,
    quoted: bool,
}

impl<R: Read> Read for QuoteWatch<R> {
    fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
        let n = self.inner.read(buf)?;
        self.quoted |= buf[..n].contains(&b'"');
        Ok(n)
    }
}

/// A fault at the record read from byte `offset` on (see [`line_at`]); or, with `read`, a
/// failure of the reader of the part that starts at byte `offset`: the size cap, the
/// line-length cap ([`LongLine`]) or another I/O error.
struct Fault {
    offset: u64,
    column: usize,
    message: String,
    read: Option<io::Error>,
}

impl Fault {
    /// A fault of the text.
    fn text(offset: u64, column: usize, message: String) -> Self {
        Fault {
            offset,
            column,
            message,
            read: None,
        }
    }

    /// The fault of a `csv` reader error in the part that starts at byte `base`.
    fn reader(e: csv::Error, base: u64) -> Self {
        let offset = base + e.position().map_or(0, csv::Position::byte);
        let message = e.to_string();
        match e.into_kind() {
            csv::ErrorKind::Io(io) => Fault {
                offset: base,
                column: 0,
                message,
                read: Some(io),
            },
            _ => Fault::text(offset, 0, message),
        }
    }
}

/// A run of consecutive rows of one id: `t = t0, t0 + 1, ...`. In a file grouped by id a
/// segment is a whole path (or the piece of one in a part), which the merge moves, not copies.
struct Segment {
    id: i64,
    radius: f64,
    t0: u64,
    /// Where the reader stood before the segment's first row.
    offset: u64,
    points: Vec<[f64; 2]>,
}

/// One part of the file, parsed: its segments in file order and the fault that ended it, if any.
pub(crate) struct Part {
    segments: Vec<Segment>,
    fault: Option<Fault>,
}

/// The parse of one obstacles CSV, cut into chunks at line ends that any number of threads
/// take in turn ([`CsvJob::work`]); [`CsvJob::finish`] merges them in file order. So a caller
/// with other work (the scenario reader, with the map and the scores) starts helpers, does its
/// own work, then helps with the chunks left.
pub(crate) struct CsvJob<'a> {
    source: Source<'a>,
    label: &'a Path,
    /// The size cap ([`MAX_OBSTACLES_CSV_BYTES`]; smaller in tests).
    max_bytes: u64,
    /// Chunk `k` is bytes `bounds[k]..bounds[k + 1]`; `bounds[0]` is the first byte after the
    /// header.
    bounds: Vec<u64>,
    next: AtomicUsize,
}

/// Chunk `k` parsed, or `None` if it held a quote or could not be opened.
pub(crate) type Chunk = (usize, Option<Part>);

impl<'a> CsvJob<'a> {
    /// Reads the header and cuts the rows into chunks of about `chunk_bytes`.
    ///
    /// # Errors
    /// The header's fault ([`DiscreteError::Parse`]), a source over the size cap or with a line
    /// over the line cap, or another I/O error ([`DiscreteError::Io`]).
    pub(crate) fn open(source: Source<'a>, label: &'a Path, chunk_bytes: u64) -> Result<Self> {
        Self::open_capped(source, label, chunk_bytes, MAX_OBSTACLES_CSV_BYTES)
    }

    /// [`CsvJob::open`] with a size cap of `max_bytes`.
    fn open_capped(
        source: Source<'a>,
        label: &'a Path,
        chunk_bytes: u64,
        max_bytes: u64,
    ) -> Result<Self> {
        let mut job = Self {
            source,
            label,
            max_bytes,
            bounds: Vec::new(),
            next: AtomicUsize::new(0),
        };
        // a regular file (or text in memory) over the cap is refused before it is read
        if source.len().map_err(|e| job.io(e))? > max_bytes {
            return Err(job.io(too_big(max_bytes)));
        }
        let mut rdr = csv_reader(job.lines(0, None).map_err(|e| job.io(e))?);
        read_header(&mut rdr).map_err(|f| job.fail(f))?;
        let body = rdr.position().byte();
        drop(rdr);
        let len = source.len().map_err(|e| job.io(e))?.max(body);
        job.bounds.push(body);
        let mut aim = body.saturating_add(chunk_bytes.max(1));
        while aim < len {
            match source
                .line_start_after(aim, max_bytes)
                .map_err(|e| job.io(e))?
            {
                Some(cut) if cut < len => {
                    job.bounds.push(cut);
                    aim = cut.saturating_add(chunk_bytes.max(1));
                }
                _ => break,
            }
        }
        job.bounds.push(len);
        Ok(job)
    }

    /// Threads worth starting besides the caller: one per further core, at most one per chunk.
    pub(crate) fn helpers(&self) -> usize {
        let cores = std::thread::available_parallelism().map_or(1, usize::from);
        (cores - 1).min(self.bounds.len().saturating_sub(2))
    }

    /// Parses chunks not taken yet until none is left.
    pub(crate) fn work(&self) -> Vec<Chunk> {
        let mut done = Vec::new();
        loop {
            let k = self.next.fetch_add(1, Ordering::Relaxed);
            let (Some(&from), Some(&to)) = (self.bounds.get(k), self.bounds.get(k + 1)) else {
                return done;
            };
            done.push((k, self.parse_chunk(from, to)));
        }
    }

    /// A reader of the lines of bytes `from..to` (`None`: to the end; `from` a line start),
    /// under the size cap and the line-length cap.
    fn lines(&self, from: u64, to: Option<u64>) -> io::Result<LineCap<Box<dyn Read + Send + 'a>>> {
        Ok(LineCap::new(
            self.source.open(from, to, self.max_bytes)?,
            from,
        ))
    }

    /// Parses bytes `from..to`, noting quotes.
    fn parse_chunk(&self, from: u64, to: u64) -> Option<Part> {
        let watch = QuoteWatch {
            inner: self.lines(from, Some(to)).ok()?,
            quoted: false,
        };
        let mut rdr = csv_reader(watch);
        let part = parse_rows(&mut rdr, from);
        (!rdr.into_inner().quoted).then_some(part)
    }

    /// Merges the chunks parsed by every thread (all of them, after [`CsvJob::work`] returned
    /// on each); if one held a quote, parses the rows again as one chunk.
    ///
    /// # Errors
    /// The first fault in file order ([`DiscreteError::Parse`]), or an I/O error.
    pub(crate) fn finish(&self, mut chunks: Vec<Chunk>) -> Result<Vec<DiscObstacle>> {
        chunks.sort_unstable_by_key(|c| c.0);
        let whole = chunks.len() == self.bounds.len() - 1
            && chunks
                .iter()
                .enumerate()
                .all(|(k, c)| c.0 == k && c.1.is_some());
        let parts: Vec<Part> = if whole {
            chunks.into_iter().filter_map(|c| c.1).collect()
        } else {
            // a quote (a quoted field may hold a line end), or a chunk that could not be opened
            let mut rdr = csv_reader(self.lines(0, None).map_err(|e| self.io(e))?);
            read_header(&mut rdr).map_err(|f| self.fail(f))?;
            vec![parse_rows(&mut rdr, 0)]
        };
        merge(parts).map_err(|f| self.fail(f))
    }

    /// Starts [`CsvJob::helpers`] threads on `scope`, each first moved to another core than
    /// the caller's (`placement.rs`), each running [`CsvJob::work`]; a thread that cannot be
    /// started is left out (the caller takes its chunks).
    pub(crate) fn start_helpers<'scope, 'env>(
        &'env self,
        scope: &'scope std::thread::Scope<'scope, 'env>,
    ) -> Vec<std::thread::ScopedJoinHandle<'scope, Vec<Chunk>>> {
        let spread = Spread::here();
        (0..self.helpers())
            .filter_map(|i| {
                std::thread::Builder::new()
                    .name("obstacles_csv".into())
                    .spawn_scoped(scope, move || {
                        spread.enter(i);
                        self.work()
                    })
                    .ok()
            })
            .collect()
    }

    /// [`CsvJob::work`] on this thread, then the chunks of `helpers` (from
    /// [`CsvJob::start_helpers`]): every chunk, for [`CsvJob::finish`].
    pub(crate) fn work_and_join(
        &self,
        helpers: Vec<std::thread::ScopedJoinHandle<'_, Vec<Chunk>>>,
    ) -> Vec<Chunk> {
        let mut chunks = self.work();
        for h in helpers {
            chunks.extend(h.join().unwrap_or_else(|p| std::panic::resume_unwind(p)));
        }
        chunks
    }

    /// [`CsvJob::work`] on [`CsvJob::helpers`] threads and this one, then [`CsvJob::finish`].
    pub(crate) fn run_with_helpers(&self) -> Result<Vec<DiscObstacle>> {
        let chunks = std::thread::scope(|scope| self.work_and_join(self.start_helpers(scope)));
        self.finish(chunks)
    }

    fn io(&self, source: io::Error) -> DiscreteError {
        DiscreteError::Io {
            file: self.label.to_path_buf(),
            source,
        }
    }

    fn fail(&self, f: Fault) -> DiscreteError {
        if let Some(e) = f.read {
            let long = e
                .get_ref()
                .and_then(|inner| inner.downcast_ref::<LongLine>())
                .map(|long| (long.start, long.max));
            let source = match long {
                Some((start, max)) => io::Error::new(
                    io::ErrorKind::InvalidData,
                    LineTooLong {
                        // 0 if the source cannot be read again
                        line: self
                            .source
                            .line_at(start, false, self.max_bytes)
                            .unwrap_or(0),
                        max: usize::try_from(max).unwrap_or(usize::MAX),
                    },
                ),
                None => e,
            };
            return self.io(source);
        }
        DiscreteError::Parse {
            file: self.label.to_path_buf(),
            // 0 if the source cannot be read again
            line: self
                .source
                .line_at(f.offset, true, self.max_bytes)
                .map_or(0, |line| usize::try_from(line).unwrap_or(usize::MAX)),
            column: f.column,
            message: f.message,
        }
    }
}

/// A `csv` reader with the project's conventions (`#` comments; the header is checked by hand).
fn csv_reader<R: Read>(reader: R) -> csv::Reader<R> {
    csv::ReaderBuilder::new()
        .comment(Some(b'#'))
        .has_headers(false)
        .flexible(true)
        .buffer_capacity(1 << 16)
        .from_reader(reader)
}

/// Reads and checks the header row.
fn read_header<R: Read>(rdr: &mut csv::Reader<R>) -> Result<(), Fault> {
    let mut record = csv::ByteRecord::new();
    let read = rdr
        .read_byte_record(&mut record)
        .map_err(|e| Fault::reader(e, 0))?;
    if !read {
        return Err(Fault::text(
            rdr.position().byte(),
            0,
            format!("no header row (expected `{}`)", HEADER.join(",")),
        ));
    }
    // a UTF-8 byte-order mark (Excel's "CSV UTF-8") before the first name is not part of it
    let field = |i: usize, f: &'_ [u8]| -> Vec<u8> {
        let f = if i == 0 {
            f.strip_prefix(b"\xef\xbb\xbf").unwrap_or(f)
        } else {
            f
        };
        f.trim_ascii().to_vec()
    };
    let header_ok = record.len() == HEADER.len()
        && record
            .iter()
            .enumerate()
            .zip(HEADER)
            .all(|((i, got), want)| field(i, got) == want.as_bytes());
    if header_ok {
        return Ok(());
    }
    let got: Vec<String> = record
        .iter()
        .enumerate()
        .map(|(i, f)| String::from_utf8_lossy(&field(i, f)).into_owned())
        .collect();
    Err(Fault::text(
        offset_of(&record),
        0,
        format!(
            "header `{}`, expected `{}`",
            got.join(","),
            HEADER.join(",")
        ),
    ))
}

/// Where the reader stood before `record`.
fn offset_of(record: &csv::ByteRecord) -> u64 {
    record.position().map_or(0, csv::Position::byte)
}

/// Parses the remaining rows of `rdr` into segments; `base` is the source offset of its start.
fn parse_rows<R: Read>(rdr: &mut csv::Reader<R>, base: u64) -> Part {
    let mut part = Part {
        segments: Vec::new(),
        fault: None,
    };
    let mut record = csv::ByteRecord::new();
    loop {
        match rdr.read_byte_record(&mut record) {
            Ok(true) => {}
            Ok(false) => break,
            Err(e) => {
                part.fault = Some(Fault::reader(e, base));
                break;
            }
        }
        let offset = base + offset_of(&record);
        if let Err(fault) = add_row(&mut part, &record, offset) {
            part.fault = Some(fault);
            break;
        }
    }
    part
}

/// Checks one row and appends it to the part's current segment or a new one.
fn add_row(part: &mut Part, record: &csv::ByteRecord, offset: u64) -> Result<(), Fault> {
    let fault = |column: usize, message: String| Fault::text(offset, column, message);
    if record.len() != HEADER.len() {
        return Err(fault(
            0,
            format!("{} values, the header has {}", record.len(), HEADER.len()),
        ));
    }
    let field = |i| trim(record.get(i).unwrap_or_default());
    let (id_text, radius_text, t_text, x_text, y_text) =
        (field(0), field(1), field(2), field(3), field(4));
    let id = parse_csv_integer(id_text)
        .ok_or_else(|| fault(1, format!("{} (id) is not an integer", show(id_text))))?;
    let t = parse_csv_integer(t_text)
        .and_then(|t| u64::try_from(t).ok())
        .ok_or_else(|| {
            fault(
                3,
                format!("{} (t) is not a non-negative integer", show(t_text)),
            )
        })?;
    let numbers = [
        parse_csv_number(radius_text),
        parse_csv_number(x_text),
        parse_csv_number(y_text),
    ];
    let [Some(radius), Some(x), Some(y)] = numbers else {
        return Err(number_fault(offset, [radius_text, x_text, y_text], numbers));
    };
    if !(radius.is_finite() && x.is_finite() && y.is_finite()) {
        return Err(number_fault(offset, [radius_text, x_text, y_text], numbers));
    }
    if radius < 0.0 {
        return Err(fault(2, format!("radius {radius} of id {id} is negative")));
    }
    let point = [x, y];
    match part.segments.last_mut() {
        Some(s) if s.id == id => {
            let expected = s.t0 + s.points.len() as u64;
            if t != expected {
                return Err(fault(3, t_message(id, t, expected)));
            }
            if radius != s.radius {
                return Err(fault(2, radius_message(id, radius, s.radius)));
            }
            s.points.push(point);
        }
        last => {
            // paths are usually all as long: reserve the previous segment's length
            let mut points = Vec::with_capacity(last.map_or(1, |s| s.points.len()));
            points.push(point);
            part.segments.push(Segment {
                id,
                radius,
                t0: t,
                offset,
                points,
            });
        }
    }
    Ok(())
}

/// The fault of the first of radius, x, y (columns 2, 4, 5) that is not a finite number.
#[cold]
fn number_fault(offset: u64, texts: [&[u8]; 3], numbers: [Option<f64>; 3]) -> Fault {
    let columns = [2, 4, 5];
    let (i, what) = numbers
        .iter()
        .enumerate()
        .find_map(|(i, x)| match x {
            None => Some((i, "is not a number")),
            Some(x) if !x.is_finite() => Some((i, "is not finite")),
            Some(_) => None,
        })
        .unwrap_or((0, "is not a finite number"));
    let c = columns[i];
    Fault::text(
        offset,
        c,
        format!("{} ({}) {what}", show(texts[i]), HEADER[c - 1]),
    )
}

/// Appends the segments, in file order, to their ids' paths; the first fault in file order.
fn merge(parts: Vec<Part>) -> Result<Vec<DiscObstacle>, Fault> {
    let mut obstacles: Vec<DiscObstacle> = Vec::new();
    let mut index: FxHashMap<i64, usize> = FxHashMap::default();
    for part in parts {
        for s in part.segments {
            let i = *index.entry(s.id).or_insert_with(|| {
                obstacles.push(DiscObstacle {
                    radius: s.radius,
                    path: Vec::new(),
                });
                obstacles.len() - 1
            });
            let o = &mut obstacles[i];
            let expected = o.path.len() as u64;
            let fault = |column, message| Fault::text(s.offset, column, message);
            if s.t0 != expected {
                return Err(fault(3, t_message(s.id, s.t0, expected)));
            }
            if s.radius != o.radius {
                return Err(fault(2, radius_message(s.id, s.radius, o.radius)));
            }
            if o.path.is_empty() {
                o.path = s.points;
            } else {
                o.path.extend_from_slice(&s.points);
            }
        }
        if let Some(fault) = part.fault {
            return Err(fault);
        }
    }
    Ok(obstacles)
}

/// The message for a `t` that does not continue its id.
fn t_message(id: i64, t: u64, expected: u64) -> String {
    if expected == 0 {
        format!("id {id} starts at t = {t}, expected t = 0")
    } else {
        format!(
            "id {id}: t = {t} after t = {}, expected t = {expected} (each id's t runs 0, 1, 2, ... in order)",
            expected - 1
        )
    }
}

/// The message for a radius that differs from the id's first one.
fn radius_message(id: i64, radius: f64, first: f64) -> String {
    format!("radius {radius} of id {id} differs from its radius {first} at t = 0")
}

/// The 1-based line of byte `offset` of the text `reader` streams (the last line if the text
/// is shorter). With `skip`, the line of the record read from byte `offset` on: the `csv`
/// reader gives each record the position where it started looking, before any comment or blank
/// lines it then skipped, so skip those here. Only on an error: the cost is a scan of the text
/// so far, in blocks, never holding it whole.
fn line_at(mut reader: impl Read, offset: u64, skip: bool) -> io::Result<u64> {
    #[derive(PartialEq)]
    enum State {
        Before,
        Blank,
        Comment,
    }
    let mut state = State::Before;
    let mut buf = vec![0u8; 1 << 16];
    let (mut pos, mut line) = (0u64, 1u64);
    loop {
        let n = match reader.read(&mut buf) {
            Ok(0) => return Ok(line),
            Ok(n) => n,
            Err(e) if e.kind() == io::ErrorKind::Interrupted => continue,
            Err(e) => return Err(e),
        };
        for &b in &buf[..n] {
            if state == State::Before && pos >= offset {
                if !skip {
                    return Ok(line);
                }
                state = State::Blank;
            }
            match state {
                State::Before => {}
                State::Blank => match b {
                    b'\r' | b'\n' => {}
                    b'#' => state = State::Comment,
                    _ => return Ok(line),
                },
                State::Comment => {
                    if b == b'\n' {
                        state = State::Blank;
                    }
                }
            }
            if b == b'\n' {
                line += 1;
            }
            pos += 1;
        }
    }
}

/// `field.trim_ascii()`, quicker for the usual field without spaces (every ASCII space is
/// `<= b' '`).
#[inline]
fn trim(field: &[u8]) -> &[u8] {
    match (field.first(), field.last()) {
        (Some(&a), Some(&b)) if a > b' ' && b > b' ' => field,
        _ => field.trim_ascii(),
    }
}

/// A field for an error message.
fn show(text: &[u8]) -> String {
    format!("{:?}", String::from_utf8_lossy(text))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn read(text: &str) -> Result<Vec<DiscObstacle>> {
        parse_obstacles_csv(text.as_bytes(), "paths.csv")
    }

    /// The error message of `text`, which must start with `paths.csv: line L, column C:`.
    fn error(text: &str, line: usize, column: usize) -> String {
        let e = read(text).expect_err(text);
        let msg = e.to_string();
        assert!(
            matches!(e, DiscreteError::Parse { .. }),
            "{text:?}: not a parse error: {msg}"
        );
        let want = format!("paths.csv: line {line}, column {column}: ");
        assert!(msg.starts_with(&want), "{text:?}: {msg:?} lacks {want:?}");
        msg
    }

    #[test]
    fn reads_grouped_and_interleaved_rows_in_order_of_first_appearance() {
        let grouped = "id,radius,t,x,y\n5,0.5,0,1,2\n5,0.5,1,1.5,2\n2,1,0,0,0\n";
        let interleaved =
            "# written time by time\nid,radius,t,x,y\n5,0.5,0,1,2\n2,1,0,0,0\n5,0.5,1,1.5,2\n";
        for text in [grouped, interleaved] {
            let o = read(text).unwrap();
            assert_eq!(
                o,
                vec![
                    DiscObstacle {
                        radius: 0.5,
                        path: vec![[1.0, 2.0], [1.5, 2.0]]
                    },
                    DiscObstacle {
                        radius: 1.0,
                        path: vec![[0.0, 0.0]]
                    },
                ]
            );
        }
    }

    #[test]
    fn spaces_comments_crlf_negative_ids_and_no_rows_are_fine() {
        let o =
            read("# a\r\n id , radius , t , x , y \r\n-3, 0.5 ,0, 1e1 ,-2.5\r\n# b\r\n").unwrap();
        assert_eq!(o[0].path, vec![[10.0, -2.5]]);
        assert!(read("id,radius,t,x,y\n").unwrap().is_empty());
        // the same radius written two ways
        assert_eq!(
            read("id,radius,t,x,y\n1,0.5,0,0,0\n1,.50,1,0,0\n").unwrap()[0]
                .path
                .len(),
            2
        );
    }

    #[test]
    fn bad_header_names_the_file_and_line() {
        let msg = error("# c\nid,t,radius,x,y\n1,0,0.5,1,1\n", 2, 0);
        assert!(msg.contains("expected `id,radius,t,x,y`"), "{msg}");
        error("id,radius,t,x\n", 1, 0);
        error("id,radius,t,x,y,z\n", 1, 0);
        let msg = error("", 1, 0);
        assert!(msg.contains("no header"), "{msg}");
        // the line where the header was due
        error("# only a comment\n", 2, 0);
    }

    #[test]
    fn wrong_value_count_names_the_line() {
        let msg = error("id,radius,t,x,y\n1,0.5,0,1,1\n1,0.5,1,1\n", 3, 0);
        assert!(msg.contains("4 values"), "{msg}");
    }

    #[test]
    fn non_integer_id_or_t_names_line_and_column() {
        let msg = error("id,radius,t,x,y\n1.5,0.5,0,1,1\n", 2, 1);
        assert!(msg.contains("\"1.5\" (id) is not an integer"), "{msg}");
        error("id,radius,t,x,y\nabc,0.5,0,1,1\n", 2, 1);
        let msg = error("id,radius,t,x,y\n1,0.5,0,1,1\n1,0.5,1.0,1,1\n", 3, 3);
        assert!(msg.contains("(t) is not a non-negative integer"), "{msg}");
        error("id,radius,t,x,y\n1,0.5,-1,1,1\n", 2, 3);
        error("id,radius,t,x,y\n1,0.5,,1,1\n", 2, 3);
    }

    #[test]
    fn t_out_of_order_or_with_gaps_names_the_line() {
        let msg = error("id,radius,t,x,y\n1,0.5,1,1,1\n", 2, 3);
        assert!(
            msg.contains("id 1 starts at t = 1, expected t = 0"),
            "{msg}"
        );
        let msg = error("id,radius,t,x,y\n1,0.5,0,1,1\n1,0.5,2,1,1\n", 3, 3);
        assert!(msg.contains("t = 2 after t = 0, expected t = 1"), "{msg}");
        // backwards, and a repeated t, with another id in between
        error(
            "id,radius,t,x,y\n1,0.5,0,1,1\n1,0.5,1,1,1\n2,0.5,0,1,1\n1,0.5,0,1,1\n",
            5,
            3,
        );
        error("id,radius,t,x,y\n1,0.5,0,1,1\n1,0.5,0,1,1\n", 3, 3);
    }

    #[test]
    fn lines_count_comment_and_blank_lines_before_the_faulty_row() {
        error(
            "id,radius,t,x,y\n1,0.5,0,1,1\n# c1\n\n# c2\n1,0.5,5,1,1\n",
            6,
            3,
        );
        error(
            "id,radius,t,x,y\r\n1,0.5,0,1,1\r\n# c\r\n1,x,1,1,1\r\n",
            4,
            2,
        );
        error("# a\n# b\n\nid,radius,t,x\n", 4, 0);
        // the last row without a line end
        error("id,radius,t,x,y\n1,0.5,0,1,1\n# c\n1,0.5,1,1,nan", 4, 5);
    }

    #[test]
    fn a_changing_radius_names_the_line() {
        let msg = error(
            "id,radius,t,x,y\n1,0.5,0,1,1\n1,0.5,1,1,1\n1,0.6,2,1,1\n",
            4,
            2,
        );
        assert!(msg.contains("differs from its radius 0.5"), "{msg}");
    }

    #[test]
    fn nan_inf_and_non_numbers_name_line_and_column() {
        for (bad, column) in [
            ("1,NaN,0,1,1", 2),
            ("1,inf,0,1,1", 2),
            ("1,0.5,0,nan,1", 4),
            ("1,0.5,0,1,-inf", 5),
            ("1,0.5,0,1,infinity", 5),
            ("1,0.5,0,1e999,1", 4),
            ("1,0.5,0,x,1", 4),
            ("1,0.5,0,1,", 5),
            ("1,half,0,1,1", 2),
        ] {
            let text = format!("id,radius,t,x,y\n# c\n{bad}\n");
            let msg = error(&text, 3, column);
            assert!(
                msg.contains("is not finite") || msg.contains("is not a number"),
                "{msg}"
            );
        }
    }

    #[test]
    fn a_negative_radius_names_line_and_column() {
        let msg = error("id,radius,t,x,y\n1,-0.5,0,1,1\n", 2, 2);
        assert!(msg.contains("negative"), "{msg}");
    }

    #[test]
    fn a_missing_file_is_an_io_error_naming_it() {
        let e = read_obstacles_csv("/nonexistent/cpnav/paths.csv").unwrap_err();
        assert!(matches!(e, DiscreteError::Io { .. }));
        assert!(
            e.to_string().starts_with("/nonexistent/cpnav/paths.csv: "),
            "{e}"
        );
    }

    /// [`CsvJob::open`] + [`CsvJob::work`] on `threads` threads + [`CsvJob::finish`].
    fn parse_with(
        source: Source<'_>,
        label: &Path,
        chunk_bytes: u64,
        threads: usize,
    ) -> Result<Vec<DiscObstacle>> {
        let job = CsvJob::open(source, label, chunk_bytes)?;
        let chunks = std::thread::scope(|scope| {
            let helpers: Vec<_> = (1..threads).map(|_| scope.spawn(|| job.work())).collect();
            let mut chunks = job.work();
            for h in helpers {
                chunks.extend(h.join().unwrap());
            }
            chunks
        });
        job.finish(chunks)
    }

    /// Chunks of every size, on 1 to 3 threads, from memory and from a file, give what one
    /// chunk from memory gives, on valid files (grouped, interleaved, with comments, with quotes)
    /// and on faulty ones (the same first error, at the same line).
    #[test]
    fn parts_give_the_same_obstacles_and_the_same_first_error() {
        let mut grouped = String::from("# c\nid,radius,t,x,y\n");
        let mut interleaved = String::from("id,radius,t,x,y\n");
        for id in 0..7 {
            for t in 0..(5 + id) {
                grouped += &format!("{id},0.{id},{t},{}.25,-{t}.5\n", id * t);
                if t % 3 == 0 {
                    grouped += "# comment\n\n";
                }
            }
        }
        for t in 0..9 {
            for id in [4, -2, 9] {
                interleaved += &format!("{id}, 1 ,{t},{t}.5,{id}\r\n");
            }
        }
        let mut texts = vec![grouped.clone(), interleaved.clone()];
        // faults late in the file, in a segment's first row and inside a segment
        texts.push(grouped.replace("6,0.6,3,", "6,0.6,4,"));
        texts.push(grouped.replace("6,0.6,0,", "6,0.6,1,"));
        texts.push(grouped.replace("5,0.5,2,", "5,0.7,2,"));
        texts.push(grouped.replace("3,0.3,6,18.25", "3,0.3,6,nan"));
        texts.push(grouped.replace("2,0.2,5,", "0,0.2,5,"));
        texts.push(interleaved.replace("9, 1 ,7,", "9, 1 ,9,"));
        texts.push(interleaved.replace("-2, 1 ,8,", "-2, 2 ,8,"));
        texts.push(format!("{interleaved}4,1,9,1\n"));
        // a quoted field holding a line end (split parts would be wrong: one part is used)
        texts.push(grouped.replace("4,0.4,2,8.25,-2.5", "4,0.4,2,\"8.25\",\"-2\n.5\""));
        texts.push(grouped.replace("4,0.4,2,8.25,-2.5", "4,0.4,2,\"8.25\",-2.5"));
        let file = std::env::temp_dir().join(format!("cpnav-parts-{}.csv", std::process::id()));
        let label = file.as_path();
        let bytes = |text: &str, chunk_bytes, threads| {
            parse_with(Source::Bytes(text.as_bytes()), label, chunk_bytes, threads)
                .map_err(|e| e.to_string())
        };
        for text in &texts {
            let one = bytes(text, u64::MAX, 1);
            std::fs::write(&file, text).unwrap();
            for chunk_bytes in [1, 2, 3, 5, 8, 13, 21, 34, 55, 89, 144, 1000] {
                for threads in 1..=3 {
                    let got = bytes(text, chunk_bytes, threads);
                    assert_eq!(
                        got, one,
                        "{chunk_bytes}-byte chunks, {threads} threads: {text:?}"
                    );
                    let streamed = parse_with(Source::File(label), label, chunk_bytes, threads);
                    assert_eq!(streamed.map_err(|e| e.to_string()), one, "from the file");
                }
            }
        }
        let _ = std::fs::remove_file(&file);
        let quoted = bytes(&texts[texts.len() - 2], 20, 2);
        assert!(quoted.unwrap_err().contains("is not a number"));
        assert_eq!(
            bytes(&texts[texts.len() - 1], 20, 2).unwrap()[4].path[2],
            [8.25, -2.5]
        );
        assert_eq!(bytes(&grouped, 30, 2).unwrap().len(), 7);
        let o = bytes(&interleaved, 30, 3).unwrap();
        assert_eq!(o.len(), 3);
        assert!(o.iter().all(|o| o.path.len() == 9 && o.radius == 1.0));
        assert_eq!(o[1].path[8], [8.5, -2.0]);
    }

    #[test]
    fn invalid_utf8_and_quotes() {
        error("id,radius,t,x,y\n1,0.5,0,\u{fffd}1,1\n", 2, 4);
        let bytes = b"id,radius,t,x,y\n1,0.5,0,\xff,1\n";
        let e = parse_obstacles_csv(bytes, "paths.csv").unwrap_err();
        assert!(
            e.to_string().starts_with("paths.csv: line 2, column 4:"),
            "{e}"
        );
        // quoted fields are CSV: "1" is the number 1
        assert_eq!(
            read("id,radius,t,x,y\n\"1\",0.5,0,\"1\",1\n").unwrap()[0].path,
            vec![[1.0, 1.0]]
        );
    }

    /// The line of the [`LineTooLong`] inside `e`, which must be an I/O error naming `label`.
    fn too_long_line(e: &DiscreteError, label: &str) -> u64 {
        let DiscreteError::Io { file, source } = e else {
            panic!("not an I/O error: {e}");
        };
        assert_eq!(file, Path::new(label), "{e}");
        assert_eq!(source.kind(), io::ErrorKind::InvalidData, "{e}");
        let long = LineTooLong::of(source).unwrap_or_else(|| panic!("not the line cap: {e}"));
        assert_eq!(long.max, cpnav_conformal::input::MAX_LINE_BYTES);
        assert!(
            e.to_string()
                .starts_with(&format!("{label}: line {} is longer than", long.line)),
            "{e}"
        );
        long.line
    }

    /// A line over the 1 MiB cap is an I/O error naming the file and the line, in memory and
    /// from a file, whatever the chunks (the long line in a later chunk than the first), and a
    /// fault before it is still the one reported.
    #[test]
    fn a_line_over_the_cap_names_the_file_and_the_line() {
        let long = "9".repeat(cpnav_conformal::input::MAX_LINE_BYTES + 1);
        let mut text = String::from("# c\nid,radius,t,x,y\n");
        for t in 0..50 {
            text += &format!("1,0.5,{t},1,1\n# c\n");
        }
        // line 3 + 2 * 50 = 103
        text += &format!("1,0.5,50,1,{long}\n1,0.5,51,1,1\n");
        let file = std::env::temp_dir().join(format!("cpnav-long-{}.csv", std::process::id()));
        std::fs::write(&file, &text).unwrap();
        let label = file.to_str().unwrap();
        for (chunk_bytes, threads) in [(u64::MAX, 1), (100, 1), (100, 2), (1000, 3)] {
            let e = parse_with(
                Source::Bytes(text.as_bytes()),
                Path::new("paths.csv"),
                chunk_bytes,
                threads,
            )
            .unwrap_err();
            assert_eq!(
                too_long_line(&e, "paths.csv"),
                103,
                "{chunk_bytes}, {threads}"
            );
            let e = parse_with(Source::File(&file), &file, chunk_bytes, threads).unwrap_err();
            assert_eq!(too_long_line(&e, label), 103, "{chunk_bytes}, {threads}");
        }
        let e = read_obstacles_csv(&file).unwrap_err();
        assert_eq!(too_long_line(&e, label), 103);
        // the header line, and a line without a line end
        let e = read(&format!("id,radius,t,{long}")).unwrap_err();
        assert_eq!(too_long_line(&e, "paths.csv"), 1);
        // an earlier fault is the first in file order
        let bad = text.replace("1,0.5,7,1,1", "1,0.5,7,x,1");
        std::fs::write(&file, &bad).unwrap();
        let e = read_obstacles_csv(&file).unwrap_err().to_string();
        assert!(
            e.starts_with(&format!("{label}: line 17, column 4:")),
            "{e}"
        );
        let _ = std::fs::remove_file(&file);
    }

    #[test]
    fn a_byte_order_mark_before_the_header_is_not_part_of_it() {
        let text = "id,radius,t,x,y\n0,0.5,0,1,1\n";
        let marked = format!("\u{feff}{text}");
        assert_eq!(
            parse_obstacles_csv(marked.as_bytes(), "p.csv").unwrap(),
            parse_obstacles_csv(text.as_bytes(), "p.csv").unwrap()
        );
        // elsewhere it is still a fault, and the message shows no invisible character
        let e = parse_obstacles_csv("\u{feff}id,oops,t,x,y\n".as_bytes(), "p.csv").unwrap_err();
        assert!(
            e.to_string()
                .contains("header `id,oops,t,x,y`, expected `id,radius,t,x,y`"),
            "{e}"
        );
    }

    /// A pipe cannot be read again from an offset (the header's seek failed with "Illegal
    /// seek", exit 1): it is read once and parsed in memory, with the same errors.
    #[cfg(unix)]
    #[test]
    fn a_fifo_is_read_once_and_parsed() {
        let fifo = std::env::temp_dir().join(format!("cpnav-fifo-{}.csv", std::process::id()));
        let _ = std::fs::remove_file(&fifo);
        let made = std::process::Command::new("mkfifo").arg(&fifo).status();
        if !made.is_ok_and(|s| s.success()) {
            return; // no mkfifo here
        }
        let write = |text: &'static str| {
            let fifo = fifo.clone();
            std::thread::spawn(move || std::fs::write(fifo, text).unwrap())
        };
        let text = "id,radius,t,x,y\n7,0.5,0,10,4\n3,0.25,0,2,2\n7,0.5,1,10.5,4\n";
        let writer = write(text);
        let from_fifo = read_obstacles_csv(&fifo).expect("parsed");
        writer.join().unwrap();
        assert_eq!(
            from_fifo,
            parse_obstacles_csv(text.as_bytes(), "x").unwrap()
        );
        let writer = write("id,radius,t,x,y\n7,0.5,0,10,4\n7,0.5,2,11,4\n");
        let e = read_obstacles_csv(&fifo).unwrap_err();
        writer.join().unwrap();
        assert!(
            e.to_string().starts_with(&format!(
                "{}: line 3, column 3: id 7: t = 2 after t = 0",
                fifo.display()
            )),
            "{e}"
        );
        std::fs::remove_file(&fifo).unwrap();
    }

    /// `/dev/zero` is one endless line: the line cap ends it (it aborted on an allocation of
    /// 2 GiB before), and under a smaller size cap the size cap does.
    #[test]
    fn dev_zero_is_an_error_not_an_allocation_failure() {
        let zero = Path::new("/dev/zero");
        if !zero.exists() {
            return;
        }
        let e = read_obstacles_csv(zero).unwrap_err();
        assert_eq!(too_long_line(&e, "/dev/zero"), 1);
        let e = CsvJob::open_capped(Source::File(zero), zero, CSV_CHUNK_BYTES, 1000)
            .err()
            .expect("over the size cap");
        let DiscreteError::Io { source, .. } = &e else {
            panic!("not an I/O error: {e}");
        };
        assert_eq!(source.kind(), io::ErrorKind::InvalidData, "{e}");
        assert_eq!(
            e.to_string(),
            "/dev/zero: longer than 1000 bytes (the obstacles CSV size cap MAX_OBSTACLES_CSV_BYTES, \
             see docs/limits.md)"
        );
    }

    /// A file (or text) over the size cap is refused from its length, before it is read: a
    /// sparse file of [`MAX_OBSTACLES_CSV_BYTES`] + 1 bytes takes no time.
    #[test]
    fn a_file_over_the_size_cap_is_refused_before_it_is_read() {
        let file = std::env::temp_dir().join(format!("cpnav-big-{}.csv", std::process::id()));
        let f = std::fs::File::create(&file).unwrap();
        f.set_len(MAX_OBSTACLES_CSV_BYTES + 1).unwrap();
        drop(f);
        let e = read_obstacles_csv(&file).unwrap_err();
        let msg = e.to_string();
        assert!(matches!(e, DiscreteError::Io { .. }), "{msg}");
        assert!(
            msg.starts_with(&format!(
                "{}: longer than {MAX_OBSTACLES_CSV_BYTES} bytes",
                file.display()
            )),
            "{msg}"
        );
        let _ = std::fs::remove_file(&file);
        // at the cap is fine, one byte more is not (in memory and from a file)
        let text = "id,radius,t,x,y\n1,0.5,0,1,1\n";
        let n = text.len() as u64;
        let label = Path::new("paths.csv");
        assert!(CsvJob::open_capped(Source::Bytes(text.as_bytes()), label, 4, n).is_ok());
        let e = CsvJob::open_capped(Source::Bytes(text.as_bytes()), label, 4, n - 1)
            .err()
            .expect("over the cap");
        assert!(e.to_string().contains("longer than"), "{e}");
    }

    /// The size cap of a source whose length is not known: exactly `max` bytes pass.
    #[test]
    fn the_size_cap_passes_exactly_max_bytes() {
        for max in [0u64, 1, 5, 9] {
            let mut capped = SizeCap {
                inner: &b"012345678"[..],
                left: max,
                max_bytes: max,
            };
            let mut out = Vec::new();
            let r = capped.read_to_end(&mut out);
            assert_eq!(r.is_ok(), max >= 9, "{max}");
            assert!(out.len() as u64 <= max);
        }
    }

    /// The per-read line cap finds the first line over `max` bytes (its first byte), whatever
    /// the sizes of the reads: within one read, across reads, or still running at the end.
    #[test]
    fn the_line_cap_finds_the_first_long_line() {
        struct Pieces<'a>(&'a [u8], usize);
        impl Read for Pieces<'_> {
            fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
                let n = self.1.min(buf.len()).min(self.0.len());
                buf[..n].copy_from_slice(&self.0[..n]);
                self.0 = &self.0[n..];
                Ok(n)
            }
        }
        let cases = [
            ("abc\nde\n", None),
            ("abcd\n", None),
            ("abcd", None),
            ("abcd\r\n", Some(0)),
            ("abcde\n", Some(0)),
            ("ab\nabcde", Some(3)),
            ("ab\nabcd\nx\nabcdef\nab", Some(10)),
            ("\n\n\nabcdefgh", Some(3)),
            ("a\nb\nc\nd\ne\nf\nabcd\nabcde\n", Some(17)),
        ];
        for piece in [1, 2, 3, 5, 7, 64] {
            for (text, want) in cases {
                let mut cap = LineCap {
                    inner: Pieces(text.as_bytes(), piece),
                    max: 4,
                    pos: 100,
                    line_start: 100,
                };
                let mut out = Vec::new();
                let got = cap.read_to_end(&mut out).err().map(|e| {
                    let long = e.get_ref().and_then(|i| i.downcast_ref::<LongLine>());
                    long.expect("a long line").start - 100
                });
                assert_eq!(got, want, "{text:?} in reads of {piece}");
            }
        }
    }

    /// The line of a fault is counted by streaming the text, as the old whole-text count did.
    #[test]
    fn lines_are_counted_by_streaming() {
        let text = b"a\n\n# c\r\n\nb\n# d";
        let at = |offset, skip| line_at(&text[..], offset, skip).unwrap();
        assert_eq!(at(0, true), 1);
        assert_eq!(at(2, true), 5);
        assert_eq!(at(2, false), 2);
        assert_eq!(at(9, true), 5);
        assert_eq!(at(11, true), 6);
        assert_eq!(at(100, true), 6);
        assert_eq!(at(100, false), 6);
    }
}
