//! Nonconformity scores (paper Sec. 2.1): `R(t) = max_i |pred_i(t) - true_i(t)|`.
//!
//! A [`ScoreTable`] holds `n` calibration samples by `K` horizons; row `j`, column `t` is
//! `R_j(t)`. It reads and writes the scores CSV: one header row (names are free, e.g.
//! `h1,...,hK`), one row per sample, one column per horizon `t = 1..K`, `#` comment lines allowed.

use crate::csv_number::parse_csv_number;
use crate::error::{ConformalError, Result};
use std::io::{Read, Write};
use std::path::{Path, PathBuf};

/// A 2-D point `[x, y]`.
pub type Point2 = [f64; 2];

/// The nonconformity score at one horizon: the largest Euclidean error over all obstacles.
///
/// # Errors
/// [`ConformalError::Shape`] if the slices differ in length or are empty;
/// [`ConformalError::BadScore`] if a coordinate is not finite.
///
/// # Example
/// ```
/// use cpnav_conformal::nonconformity_score;
/// let predicted = [[0.0, 0.0], [5.0, 5.0]];
/// let truth = [[3.0, 4.0], [5.0, 6.0]];
/// assert_eq!(nonconformity_score(&predicted, &truth)?, 5.0);
/// # Ok::<(), cpnav_conformal::ConformalError>(())
/// ```
pub fn nonconformity_score(predicted: &[Point2], truth: &[Point2]) -> Result<f64> {
    if predicted.len() != truth.len() || predicted.is_empty() {
        return Err(ConformalError::Shape(format!(
            "{} predicted and {} true obstacle positions (need the same, at least one)",
            predicted.len(),
            truth.len()
        )));
    }
    let mut worst = 0.0_f64;
    for (p, q) in predicted.iter().zip(truth) {
        let e = (p[0] - q[0]).hypot(p[1] - q[1]);
        if !e.is_finite() {
            return Err(ConformalError::BadScore {
                sample: 0,
                horizon: 0,
                value: e,
            });
        }
        worst = worst.max(e);
    }
    Ok(worst)
}

/// Calibration nonconformity scores, `n` samples by `K` horizons (row-major).
#[derive(Debug, Clone, PartialEq)]
pub struct ScoreTable {
    data: Vec<f64>,
    samples: usize,
    horizons: usize,
}

impl ScoreTable {
    /// Builds a table from rows, one per sample, each with one score per horizon.
    ///
    /// # Errors
    /// [`ConformalError::Shape`] for no rows, empty or ragged rows;
    /// [`ConformalError::BadScore`] for a NaN, infinite or negative score.
    pub fn from_rows<R: AsRef<[f64]>>(rows: &[R]) -> Result<Self> {
        let horizons = rows.first().map(|r| r.as_ref().len()).unwrap_or(0);
        if rows.is_empty() || horizons == 0 {
            return Err(ConformalError::Shape(
                "need at least one sample and one horizon".into(),
            ));
        }
        let mut data = Vec::with_capacity(rows.len() * horizons);
        for (j, row) in rows.iter().enumerate() {
            let row = row.as_ref();
            if row.len() != horizons {
                return Err(ConformalError::Shape(format!(
                    "sample {j} has {} horizons, sample 0 has {horizons}",
                    row.len()
                )));
            }
            for (t, &x) in row.iter().enumerate() {
                if !(x.is_finite() && x >= 0.0) {
                    return Err(ConformalError::BadScore {
                        sample: j,
                        horizon: t + 1,
                        value: x,
                    });
                }
            }
            data.extend_from_slice(row);
        }
        Ok(Self {
            data,
            samples: rows.len(),
            horizons,
        })
    }

    /// Builds the table from predicted and true obstacle trajectories.
    ///
    /// `predicted[j][i][t]` is obstacle `i`'s predicted position at horizon `t + 1` in sample
    /// `j`; `truth` has the same shape. Row `j` of the result is `R_j(1..=K)`.
    ///
    /// # Errors
    /// Shape mismatches and non-finite coordinates.
    pub fn from_trajectories(
        predicted: &[Vec<Vec<Point2>>],
        truth: &[Vec<Vec<Point2>>],
    ) -> Result<Self> {
        if predicted.len() != truth.len() {
            return Err(ConformalError::Shape(format!(
                "{} predicted samples, {} true samples",
                predicted.len(),
                truth.len()
            )));
        }
        let mut rows = Vec::with_capacity(predicted.len());
        for (j, (p, q)) in predicted.iter().zip(truth).enumerate() {
            let horizons = p.first().map(Vec::len).unwrap_or(0);
            if p.len() != q.len() || p.iter().chain(q).any(|traj| traj.len() != horizons) {
                return Err(ConformalError::Shape(format!(
                    "sample {j}: every obstacle needs the same number of predicted and true positions"
                )));
            }
            let mut row = Vec::with_capacity(horizons);
            for t in 0..horizons {
                let pt: Vec<Point2> = p.iter().map(|traj| traj[t]).collect();
                let qt: Vec<Point2> = q.iter().map(|traj| traj[t]).collect();
                row.push(nonconformity_score(&pt, &qt).map_err(|e| match e {
                    ConformalError::BadScore { value, .. } => ConformalError::BadScore {
                        sample: j,
                        horizon: t + 1,
                        value,
                    },
                    other => other,
                })?);
            }
            rows.push(row);
        }
        Self::from_rows(&rows)
    }

    /// Number of calibration samples `n`.
    pub fn samples(&self) -> usize {
        self.samples
    }

    /// Number of horizons `K`.
    pub fn horizons(&self) -> usize {
        self.horizons
    }

    /// Sample `j`'s scores over horizons `1..=K`.
    pub fn row(&self, j: usize) -> &[f64] {
        &self.data[j * self.horizons..(j + 1) * self.horizons]
    }

    /// Iterates over the rows.
    pub fn rows(&self) -> impl Iterator<Item = &[f64]> {
        self.data.chunks_exact(self.horizons)
    }

    /// The scores of horizon `t` (1-based, `1..=K`), one per sample.
    ///
    /// # Panics
    /// Never for `t` in `1..=K`; a `t` outside is clamped into that range.
    pub fn column(&self, t: usize) -> Vec<f64> {
        let c = t.clamp(1, self.horizons) - 1;
        self.rows().map(|r| r[c]).collect()
    }

    /// Reads a scores CSV (one header row, `#` comments, one column per horizon).
    ///
    /// # Errors
    /// [`ConformalError::Io`] if the file cannot be read; [`ConformalError::Csv`] naming the line
    /// and column of a value that does not parse, is NaN, infinite or negative, or a ragged row.
    pub fn read_csv(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref();
        let file = std::fs::File::open(path).map_err(|source| ConformalError::Io {
            file: path.to_path_buf(),
            source,
        })?;
        Self::from_csv_reader(file, path)
    }

    /// Reads a scores CSV from any reader; `label` names it in errors.
    ///
    /// # Errors
    /// As [`ScoreTable::read_csv`].
    pub fn from_csv_reader<R: Read>(reader: R, label: impl AsRef<Path>) -> Result<Self> {
        let columns =
            read_numeric_csv(reader, label.as_ref(), |x| x >= 0.0, "a score must be >= 0")?;
        let rows = columns.rows;
        if rows.is_empty() {
            return Err(csv_error(
                label.as_ref(),
                columns.header_line,
                0,
                "no data rows",
            ));
        }
        Self::from_rows(&rows)
    }

    /// Writes the table as a scores CSV with header `h1,...,hK`.
    ///
    /// # Errors
    /// [`ConformalError::Io`] on a write failure.
    pub fn write_csv<W: Write>(&self, mut out: W) -> std::io::Result<()> {
        let header: Vec<String> = (1..=self.horizons).map(|t| format!("h{t}")).collect();
        writeln!(out, "{}", header.join(","))?;
        for row in self.rows() {
            let cells: Vec<String> = row.iter().map(|x| format!("{x}")).collect();
            writeln!(out, "{}", cells.join(","))?;
        }
        Ok(())
    }

    /// Writes the table to a file, see [`ScoreTable::write_csv`].
    ///
    /// # Errors
    /// [`ConformalError::Io`].
    pub fn write_csv_file(&self, path: impl AsRef<Path>) -> Result<()> {
        let path = path.as_ref();
        let io = |source| ConformalError::Io {
            file: path.to_path_buf(),
            source,
        };
        let file = std::fs::File::create(path).map_err(io)?;
        let mut w = std::io::BufWriter::new(file);
        self.write_csv(&mut w).map_err(io)?;
        w.flush().map_err(io)
    }
}

fn csv_error(file: &Path, line: u64, column: usize, message: impl Into<String>) -> ConformalError {
    ConformalError::Csv {
        file: file.to_path_buf(),
        line,
        column,
        message: message.into(),
    }
}

/// A reader error of the csv crate: an I/O failure (including the line-length cap, whose
/// message names the line) or a malformed record at its line (`line` where known, else the
/// csv crate's, else `default_line`).
fn csv_reader_error(
    file: &Path,
    e: csv::Error,
    line: Option<u64>,
    default_line: u64,
) -> ConformalError {
    let line = line.unwrap_or_else(|| e.position().map_or(default_line, |p| p.line()));
    let message = e.to_string();
    match e.into_kind() {
        csv::ErrorKind::Io(source) => ConformalError::Io {
            file: file.to_path_buf(),
            source,
        },
        _ => csv_error(file, line, 0, message),
    }
}

/// A reader that notes, as the bytes go through it, the 1-based number of every line the csv
/// crate reads as a record: not blank (`\n`, `\r\n`) and not a `#` comment. The csv crate
/// places a record at the line where it started looking for it, before the blank and comment
/// lines it skipped (and, after a `\r\n`, on the line before); so the `k`-th record starts on
/// the `k`-th line noted here. A line end inside a quoted field does not start a line of its
/// own (the field goes on). A line ends at `\n`, `\r\n` or a lone `\r` (the csv crate ends
/// a record at each; counting only `\n`, a fault on line 3 of a `\r` file was on line 1).
struct RecordLines<R> {
    inner: R,
    line: u64,
    at_start: bool,
    in_quotes: bool,
    /// The byte before was a `\r` (a `\n` after it ends the same line).
    after_cr: bool,
    kept: std::collections::VecDeque<u64>,
}

impl<R> RecordLines<R> {
    fn new(inner: R) -> Self {
        RecordLines {
            inner,
            line: 1,
            at_start: true,
            in_quotes: false,
            after_cr: false,
            kept: std::collections::VecDeque::new(),
        }
    }
}

impl<R: Read> Read for RecordLines<R> {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        let n = self.inner.read(buf)?;
        for &b in &buf[..n] {
            if self.at_start && !matches!(b, b'\n' | b'\r') {
                if b != b'#' {
                    self.kept.push_back(self.line);
                }
                self.at_start = false;
            }
            // a doubled quote inside a quoted field toggles twice: still inside
            if b == b'"' {
                self.in_quotes = !self.in_quotes;
            }
            let ends = match b {
                b'\r' => true,
                b'\n' => !self.after_cr,
                _ => false,
            };
            if ends {
                self.line += 1;
                self.at_start = !self.in_quotes;
            }
            self.after_cr = b == b'\r';
        }
        Ok(n)
    }
}

/// A numeric CSV read into rows.
#[derive(Debug, Clone)]
pub struct NumericCsv {
    /// Header names.
    pub header: Vec<String>,
    /// Line of the header row.
    pub header_line: u64,
    /// Data rows, every one as long as the header.
    pub rows: Vec<Vec<f64>>,
    /// The 1-based line of each data row.
    pub lines: Vec<u64>,
}

/// Reads a CSV of numbers with one header row and `#` comment lines: every value must parse
/// as a finite `f64` (read by [`crate::parse_csv_number`], fields trimmed of ASCII spaces) and
/// pass `check`.
/// A line longer than [`crate::input::MAX_LINE_BYTES`] is an error (no endless lines).
///
/// # Errors
/// [`ConformalError::Csv`] naming line and column (1-based) of the first fault.
pub fn read_numeric_csv<R: Read>(
    reader: R,
    label: &Path,
    check: impl Fn(f64) -> bool,
    check_message: &str,
) -> Result<NumericCsv> {
    let mut rdr = csv::ReaderBuilder::new()
        .comment(Some(b'#'))
        .has_headers(true)
        .flexible(true)
        .trim(csv::Trim::Headers)
        .from_reader(RecordLines::new(crate::input::LineLimit::csv(reader)));
    // the line of the record just read (the csv crate's own is where it started looking)
    let line_of = |rdr: &mut csv::Reader<RecordLines<_>>, at: Option<&csv::Position>| {
        let csv_line = at.map_or(0, csv::Position::line);
        rdr.get_mut().kept.pop_front().unwrap_or(csv_line)
    };
    let (header, at): (Vec<String>, Option<csv::Position>) = match rdr.headers() {
        Ok(h) => (
            h.iter().map(str::to_string).collect(),
            h.position().cloned(),
        ),
        Err(e) => {
            let line = rdr.get_mut().kept.pop_front();
            return Err(csv_reader_error(label, e, line, 1));
        }
    };
    let header_line = line_of(&mut rdr, at.as_ref()).max(1);
    if header.is_empty() || header.iter().all(String::is_empty) {
        return Err(csv_error(label, header_line, 0, "empty header row"));
    }
    let mut rows = Vec::new();
    let mut lines = Vec::new();
    // byte records and `parse_csv_number`: the values are ASCII numbers, and a scores file has
    // ~10^5 of them (a `StringRecord` re-validates UTF-8 and `from_str` was most of the time)
    let mut record = csv::ByteRecord::new();
    loop {
        match rdr.read_byte_record(&mut record) {
            Ok(true) => {}
            Ok(false) => break,
            Err(e) => {
                let line = rdr.get_mut().kept.pop_front();
                return Err(csv_reader_error(label, e, line, 0));
            }
        }
        let at = record.position().cloned();
        let line = line_of(&mut rdr, at.as_ref());
        if record.len() != header.len() {
            return Err(csv_error(
                label,
                line,
                0,
                format!("{} values, the header has {}", record.len(), header.len()),
            ));
        }
        let mut row = Vec::with_capacity(record.len());
        for (c, cell) in record.iter().enumerate() {
            let cell = cell.trim_ascii();
            let shown = || String::from_utf8_lossy(cell);
            let x = parse_csv_number(cell).ok_or_else(|| {
                csv_error(
                    label,
                    line,
                    c + 1,
                    format!("{:?} ({}) is not a number", shown(), header[c]),
                )
            })?;
            if !x.is_finite() {
                return Err(csv_error(
                    label,
                    line,
                    c + 1,
                    format!("{} ({}) is not finite", shown(), header[c]),
                ));
            }
            if !check(x) {
                return Err(csv_error(
                    label,
                    line,
                    c + 1,
                    format!("{} ({}): {check_message}", shown(), header[c]),
                ));
            }
            row.push(x);
        }
        rows.push(row);
        lines.push(line);
    }
    Ok(NumericCsv {
        header,
        header_line,
        rows,
        lines,
    })
}

/// The label used for readers without a file name.
pub fn reader_label() -> PathBuf {
    PathBuf::from("<input>")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn csv_round_trip() {
        let t = ScoreTable::from_rows(&[vec![0.5, 1.0], vec![0.25, 2.0]]).unwrap();
        let mut buf = Vec::new();
        t.write_csv(&mut buf).unwrap();
        let back = ScoreTable::from_csv_reader(&buf[..], "mem").unwrap();
        assert_eq!(t, back);
    }

    #[test]
    fn csv_errors_name_the_line_after_comment_and_blank_lines() {
        // the csv crate placed a record at the line where it started looking for it
        for (text, line) in [
            ("h1,h2\n0.1,0.2\n# comment\n0.3,zz\n", 4),
            ("h1,h2\n0.1,0.2\n\n\n\n0.3,zz\n", 6),
            ("h1,h2\r\n0.1,0.2\r\n\r\n# c\r\n0.3,zz\r\n", 5),
            // a lone \r ends a line too (it was counted as none: line 1)
            ("h1,h2\r1,2\r3,zz\r", 3),
            ("h1,h2\r1,2\r\r3,zz\r", 4),
            ("# a\n\nh1,h2\n# b\n0.1,0.2\n0.3,zz\n", 6),
            ("h1,h2\n0.1,0.2\n0.3,zz\n", 3),
            // a line end inside a quoted field continues the record
            ("h1,h2\n\"0.1\n\",0.2\n0.3,zz\n", 4),
        ] {
            let err = ScoreTable::from_csv_reader(text.as_bytes(), "s.csv").unwrap_err();
            let msg = err.to_string();
            assert!(
                msg.starts_with(&format!("s.csv: line {line}, column 2:")),
                "{text:?}: {msg}"
            );
        }
        let short = "h1,h2\n0.1,0.2\n# c\n\n0.3\n";
        let msg = ScoreTable::from_csv_reader(short.as_bytes(), "s.csv")
            .unwrap_err()
            .to_string();
        assert!(
            msg.starts_with("s.csv: line 5, column 0: 1 values"),
            "{msg}"
        );
        // the header's line too
        let csv = read_numeric_csv(
            "# a\n\n# b\nh1\n1\n# c\n2\n".as_bytes(),
            Path::new("x"),
            |_| true,
            "",
        )
        .unwrap();
        assert_eq!((csv.header_line, csv.lines.clone()), (4, vec![5, 7]));
        // a header that is not UTF-8, after blank and comment lines
        let e = read_numeric_csv(&b"\n# a\n\n\xff\n1\n"[..], Path::new("x"), |_| true, "")
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("x: line 4, column 0:"), "{e}");
    }

    #[test]
    fn csv_errors_name_line_and_column() {
        let text = "# comment\nh1,h2\n0.1,0.2\n0.3,abc\n";
        let err = ScoreTable::from_csv_reader(text.as_bytes(), "s.csv").unwrap_err();
        let msg = err.to_string();
        assert!(
            msg.contains("s.csv") && msg.contains("line 4") && msg.contains("column 2"),
            "{msg}"
        );
        for bad in ["h1\nNaN\n", "h1\ninf\n", "h1\n-1\n", "h1,h2\n1\n", "h1\n"] {
            assert!(
                ScoreTable::from_csv_reader(bad.as_bytes(), "x").is_err(),
                "{bad:?}"
            );
        }
    }

    #[test]
    fn scores_from_trajectories_take_the_max_over_obstacles() {
        let pred = vec![vec![
            vec![[0.0, 0.0], [1.0, 0.0]],
            vec![[0.0, 0.0], [0.0, 0.0]],
        ]];
        let truth = vec![vec![
            vec![[0.0, 1.0], [1.0, 0.0]],
            vec![[0.0, 0.0], [3.0, 4.0]],
        ]];
        let t = ScoreTable::from_trajectories(&pred, &truth).unwrap();
        assert_eq!(t.row(0), &[1.0, 5.0]);
    }
}
