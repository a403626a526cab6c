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
//! - The header is exactly `id,radius,t,x,y`; one row per obstacle and time.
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
//! nothing special. Input over 1 MiB is cut at line ends into one part per available core,
//! each parsed on its own thread (a file part streams its byte range through its own handle; the
//! file is never held whole) and merged in order: the same result and the same first error as
//! one part, since a cut only splits a segment in two and the merge checks the second half like
//! any other segment. A quoted field may hold a line end, so if a part sees a `"` the text is
//! parsed again as one part. The line of an error is counted only when there is one (for a file,
//! by reading it again).

use crate::error::{DiscreteError, Result};
use crate::problem::DiscObstacle;
use cpnav_conformal::{parse_csv_integer, parse_csv_number};
use rustc_hash::FxHashMap;
use std::io::{Read, Seek, SeekFrom};
use std::path::Path;

/// The required header.
const HEADER: [&str; 5] = ["id", "radius", "t", "x", "y"];

/// Files at least this large are parsed in parallel parts ...
const PARALLEL_BYTES: u64 = 1 << 20;

/// ... of at least this many bytes each.
const PART_BYTES: u64 = 1 << 19;

/// Reads an obstacles CSV file (format in the module docs) into obstacles, in order of first
/// appearance of their ids. The file is streamed, in parallel parts when it is large.
///
/// # Errors
/// [`DiscreteError::Io`] if the file cannot be read; [`DiscreteError::Parse`] naming the file,
/// line and column of the first fault: a bad header, a row without 5 values, a non-integer `id`
/// or `t`, a `t` out of order or with a gap for its id, a value that is not a number or not
/// finite, a negative radius, or a radius that differs from the id's first one.
pub fn read_obstacles_csv(path: impl AsRef<Path>) -> Result<Vec<DiscObstacle>> {
    let path = path.as_ref();
    let io = |source| DiscreteError::Io {
        file: path.to_path_buf(),
        source,
    };
    let len = std::fs::metadata(path).map_err(io)?.len();
    parse_source(Source::File(path), path, parts_for(len))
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
    parse_source(
        Source::Bytes(data),
        label.as_ref(),
        parts_for(data.len() as u64),
    )
}

/// How many parts to parse `len` bytes in: one per available core for large inputs.
fn parts_for(len: u64) -> usize {
    if len < PARALLEL_BYTES {
        return 1;
    }
    let cores = std::thread::available_parallelism().map_or(1, usize::from);
    cores.min(usize::try_from(len / PART_BYTES).unwrap_or(usize::MAX))
}

/// Where the text comes from.
#[derive(Clone, Copy)]
enum Source<'a> {
    /// In memory.
    Bytes(&'a [u8]),
    /// A file, opened once per part and streamed (never held whole).
    File(&'a Path),
}

impl<'a> Source<'a> {
    /// A reader of bytes `from..to` (`None`: to the end).
    fn open(self, from: u64, to: Option<u64>) -> std::io::Result<Box<dyn Read + Send + 'a>> {
        match self {
            Source::Bytes(data) => {
                let end = data.len() as u64;
                let (from, to) = (from.min(end), to.map_or(end, |t| t.min(end)));
                // both within data.len(), so the conversions are exact
                let (from, to) = (from as usize, (to as usize).max(from as usize));
                Ok(Box::new(&data[from..to]))
            }
            Source::File(path) => {
                let mut file = std::fs::File::open(path)?;
                file.seek(SeekFrom::Start(from))?;
                Ok(match to {
                    Some(to) => Box::new(file.take(to.saturating_sub(from))),
                    None => Box::new(file),
                })
            }
        }
    }

    /// The first byte after the first line end at or after `at`, if there is one.
    fn line_start_after(self, at: u64) -> std::io::Result<Option<u64>> {
        let mut reader = self.open(at, None)?;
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

    /// The line of the record read from byte `offset` on (0 if the file cannot be read again).
    fn line_of(self, offset: u64) -> usize {
        let offset = usize::try_from(offset).unwrap_or(usize::MAX);
        match self {
            Source::Bytes(data) => record_line(data, offset),
            // an error only: read the file again to count its lines
            Source::File(path) => std::fs::read(path).map_or(0, |data| record_line(&data, offset)),
        }
    }
}

/// A reader that notes whether a `"` went through it (a quoted field may hold a line end, so
/// parts cut at line ends are only right for text without quotes).
struct QuoteWatch<R> {
    inner: R,
    quoted: bool,
}

impl<R: Read> Read for QuoteWatch<R> {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        let n = self.inner.read(buf)?;
        self.quoted |= buf[..n].contains(&b'"');
        Ok(n)
    }
}

/// A fault at the record read from byte `offset` on (see [`record_line`]).
struct Fault {
    offset: u64,
    column: usize,
    message: String,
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
struct Part {
    segments: Vec<Segment>,
    fault: Option<Fault>,
}

/// Reads the header and the rows of `source`, in `parts` parallel parts if it is worth it.
fn parse_source(source: Source<'_>, label: &Path, parts: usize) -> Result<Vec<DiscObstacle>> {
    let io = |source| DiscreteError::Io {
        file: label.to_path_buf(),
        source,
    };
    let fail = |f: Fault| DiscreteError::Parse {
        file: label.to_path_buf(),
        line: source.line_of(f.offset),
        column: f.column,
        message: f.message,
    };
    let mut rdr = csv_reader(source.open(0, None).map_err(io)?);
    read_header(&mut rdr).map_err(fail)?;
    let bounds = if parts > 1 {
        part_bounds(source, rdr.position().byte(), parts).map_err(io)?
    } else {
        Vec::new()
    };
    let parsed = if bounds.len() > 2 {
        drop(rdr);
        match parse_parts(source, &bounds) {
            Some(parsed) => parsed,
            // a quote (or a part that could not be opened): one part after all
            None => {
                let mut rdr = csv_reader(source.open(0, None).map_err(io)?);
                read_header(&mut rdr).map_err(fail)?;
                vec![parse_rows(&mut rdr, 0)]
            }
        }
    } else {
        vec![parse_rows(&mut rdr, 0)]
    };
    merge(parsed).map_err(fail)
}

/// Part boundaries `[body, ..., len]`: up to `parts` pieces, each cut just after a line end.
fn part_bounds(source: Source<'_>, body: u64, parts: usize) -> std::io::Result<Vec<u64>> {
    let len = match source {
        Source::Bytes(data) => data.len() as u64,
        Source::File(path) => std::fs::metadata(path)?.len(),
    };
    let mut bounds = vec![body];
    for k in 1..parts as u64 {
        let last = bounds[bounds.len() - 1];
        let aim = (body + (len.saturating_sub(body)) * k / parts as u64).max(last);
        match source.line_start_after(aim)? {
            Some(cut) if cut < len && cut > last => bounds.push(cut),
            Some(_) => {}
            None => break,
        }
    }
    bounds.push(len.max(body));
    Ok(bounds)
}

/// Parses the parts `bounds[k]..bounds[k + 1]` on threads of their own (the first here); `None`
/// if a part held a quote or could not be opened.
fn parse_parts(source: Source<'_>, bounds: &[u64]) -> Option<Vec<Part>> {
    let job = move |from: u64, to: u64| -> Option<Part> {
        let watch = QuoteWatch {
            inner: source.open(from, Some(to)).ok()?,
            quoted: false,
        };
        let mut rdr = csv_reader(watch);
        let part = parse_rows(&mut rdr, from);
        (!rdr.into_inner().quoted).then_some(part)
    };
    std::thread::scope(|scope| {
        let spawned: Vec<_> = bounds[1..]
            .windows(2)
            .map(|w| {
                let (from, to) = (w[0], w[1]);
                let thread = std::thread::Builder::new()
                    .name("obstacles_csv part".into())
                    .spawn_scoped(scope, move || job(from, to));
                (from, to, thread.ok())
            })
            .collect();
        let mut parsed = vec![job(bounds[0], bounds[1])];
        for (from, to, thread) in spawned {
            parsed.push(match thread {
                Some(h) => h.join().unwrap_or_else(|p| std::panic::resume_unwind(p)),
                // no thread to be had: parse it here
                None => job(from, to),
            });
        }
        parsed.into_iter().collect()
    })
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
    let read = rdr.read_byte_record(&mut record).map_err(|e| Fault {
        offset: e.position().map_or(0, csv::Position::byte),
        column: 0,
        message: e.to_string(),
    })?;
    if !read {
        return Err(Fault {
            offset: rdr.position().byte(),
            column: 0,
            message: format!("no header row (expected `{}`)", HEADER.join(",")),
        });
    }
    let header_ok = record.len() == HEADER.len()
        && record
            .iter()
            .zip(HEADER)
            .all(|(got, want)| got.trim_ascii() == want.as_bytes());
    if header_ok {
        return Ok(());
    }
    let got: Vec<String> = record
        .iter()
        .map(|f| String::from_utf8_lossy(f.trim_ascii()).into_owned())
        .collect();
    Err(Fault {
        offset: offset_of(&record),
        column: 0,
        message: format!(
            "header `{}`, expected `{}`",
            got.join(","),
            HEADER.join(",")
        ),
    })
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
                part.fault = Some(Fault {
                    offset: base + e.position().map_or(0, csv::Position::byte),
                    column: 0,
                    message: e.to_string(),
                });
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
    let fault = |column: usize, message: String| Fault {
        offset,
        column,
        message,
    };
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
    Fault {
        offset,
        column: c,
        message: format!("{} ({}) {what}", show(texts[i]), HEADER[c - 1]),
    }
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
            let fault = |column, message| Fault {
                offset: s.offset,
                column,
                message,
            };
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

/// The 1-based line of the record read from byte `offset` on. The `csv` reader gives each
/// record the position where it started looking, before any comment or blank lines it then
/// skipped, so skip those here (only on an error: the cost is a scan of the text so far).
fn record_line(data: &[u8], offset: usize) -> usize {
    let mut at = offset.min(data.len());
    loop {
        match data.get(at) {
            Some(b'\r' | b'\n') => at += 1,
            Some(b'#') => {
                at = data[at..]
                    .iter()
                    .position(|&b| b == b'\n')
                    .map_or(data.len(), |p| at + p + 1);
            }
            _ => break,
        }
    }
    1 + data[..at].iter().filter(|&&b| b == b'\n').count()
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

    /// `parse_source` with every number of parts, from memory and from a file, gives what one
    /// part from memory gives, on valid files (grouped, interleaved, with comments, with quotes)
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
        let bytes = |text: &str, parts| {
            parse_source(Source::Bytes(text.as_bytes()), label, parts).map_err(|e| e.to_string())
        };
        for text in &texts {
            let one = bytes(text, 1);
            std::fs::write(&file, text).unwrap();
            for parts in 1..=12 {
                assert_eq!(bytes(text, parts), one, "{parts} parts of {text:?}");
                let streamed = parse_source(Source::File(label), label, parts);
                assert_eq!(
                    streamed.map_err(|e| e.to_string()),
                    one,
                    "{parts} file parts"
                );
            }
        }
        let _ = std::fs::remove_file(&file);
        assert!(
            bytes(&texts[texts.len() - 2], 1)
                .unwrap_err()
                .contains("is not a number")
        );
        assert_eq!(
            bytes(&texts[texts.len() - 1], 3).unwrap()[4].path[2],
            [8.25, -2.5]
        );
        assert_eq!(bytes(&grouped, 1).unwrap().len(), 7);
        let o = bytes(&interleaved, 5).unwrap();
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
}
