//! ETH/UCY pedestrian tracks: the 4-column `frame ped x y` files of the field.
//!
//! One row per pedestrian per frame, whitespace separated, `x` and `y` in metres. Frame ids step
//! by [`FRAME_STEP`] (10) per sample, one sample every 0.4 s (2.5 Hz); a frame with nobody in it
//! is absent. Ids may be written as integers or as integral floats (`780.0`); anything else, a
//! NaN, an infinity, a missing or extra column or a repeated `(frame, ped)` is an error naming
//! the line.

use crate::error::{PredictError, Result};
use cpnav_conformal::Point2;
use std::collections::{BTreeMap, HashMap};
use std::io::{BufRead, BufReader, Read};
use std::path::{Path, PathBuf};

/// Frame-id increment between consecutive samples in the ETH/UCY files (0.4 s).
pub const FRAME_STEP: i64 = 10;

/// Seconds between consecutive samples (2.5 Hz).
pub const SAMPLE_PERIOD_S: f64 = 0.4;

/// One row of a tracks file.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackRow {
    /// Frame id.
    pub frame: i64,
    /// Pedestrian id.
    pub ped: i64,
    /// Position in metres.
    pub position: Point2,
}

/// Pedestrian tracks indexed by frame and by `(ped, frame)`.
#[derive(Debug, Clone, Default)]
pub struct Tracks {
    by_frame: BTreeMap<i64, Vec<(i64, Point2)>>,
    positions: HashMap<(i64, i64), Point2>,
    rows: usize,
}

impl Tracks {
    /// Builds tracks from rows.
    ///
    /// # Errors
    /// [`PredictError::Parse`] (line = 1-based row index) for a repeated `(frame, ped)` or a
    /// non-finite coordinate.
    pub fn from_rows(rows: &[TrackRow]) -> Result<Self> {
        let mut t = Tracks::default();
        for (i, r) in rows.iter().enumerate() {
            t.insert(*r)
                .map_err(|m| PredictError::parse("<rows>", i as u64 + 1, m))?;
        }
        Ok(t)
    }

    fn insert(&mut self, r: TrackRow) -> std::result::Result<(), String> {
        if !(r.position[0].is_finite() && r.position[1].is_finite()) {
            return Err(format!("position {:?} is not finite", r.position));
        }
        if self
            .positions
            .insert((r.ped, r.frame), r.position)
            .is_some()
        {
            return Err(format!(
                "pedestrian {} appears twice in frame {}",
                r.ped, r.frame
            ));
        }
        self.by_frame
            .entry(r.frame)
            .or_default()
            .push((r.ped, r.position));
        self.rows += 1;
        Ok(())
    }

    /// Reads an ETH/UCY tracks file.
    ///
    /// # Errors
    /// [`PredictError::Io`] if it cannot be read, [`PredictError::Parse`] naming the line of a
    /// malformed row.
    pub fn read(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref();
        Self::from_reader(crate::error::open(path)?, path)
    }

    /// Parses tracks from a reader; `label` names it in errors. Blank lines and `#` comments
    /// are skipped; a line longer than `cpnav_conformal::input::MAX_LINE_BYTES` is an error.
    ///
    /// # Errors
    /// As [`Tracks::read`].
    ///
    /// # Example
    /// ```
    /// use cpnav_predict::Tracks;
    /// let t = Tracks::from_reader("10 1 0.0 0.0\n20 1 0.5 0.0\n20 2 3.0 4.0\n".as_bytes(), "mem")?;
    /// assert_eq!(t.frames().collect::<Vec<_>>(), vec![10, 20]);
    /// assert_eq!(t.position(2, 20), Some([3.0, 4.0]));
    /// assert!(Tracks::from_reader("10 1 0.0\n".as_bytes(), "mem").is_err());
    /// # Ok::<(), cpnav_predict::PredictError>(())
    /// ```
    pub fn from_reader<R: Read>(reader: R, label: impl AsRef<Path>) -> Result<Self> {
        let label: PathBuf = label.as_ref().to_path_buf();
        let mut tracks = Tracks::default();
        let reader = BufReader::new(cpnav_conformal::input::LineLimit::new(reader));
        for (i, line) in reader.lines().enumerate() {
            let n = i as u64 + 1;
            let line = line.map_err(|e| crate::error::line_error(&label, n, e))?;
            // a byte-order mark before the first line, as the CSV readers accept it
            let line = if i == 0 {
                line.strip_prefix('\u{feff}').unwrap_or(&line)
            } else {
                &line
            };
            let text = line.trim();
            if text.is_empty() || text.starts_with('#') {
                continue;
            }
            let cols: Vec<&str> = text.split_whitespace().collect();
            if cols.len() != 4 {
                return Err(PredictError::parse(
                    &label,
                    n,
                    format!("{} columns, expected 4 (frame ped x y)", cols.len()),
                ));
            }
            let frame = parse_id(cols[0])
                .map_err(|m| PredictError::parse(&label, n, format!("frame: {m}")))?;
            let ped = parse_id(cols[1])
                .map_err(|m| PredictError::parse(&label, n, format!("ped: {m}")))?;
            let x = parse_coord(cols[2])
                .map_err(|m| PredictError::parse(&label, n, format!("x: {m}")))?;
            let y = parse_coord(cols[3])
                .map_err(|m| PredictError::parse(&label, n, format!("y: {m}")))?;
            tracks
                .insert(TrackRow {
                    frame,
                    ped,
                    position: [x, y],
                })
                .map_err(|m| PredictError::parse(&label, n, m))?;
        }
        Ok(tracks)
    }

    /// Number of rows.
    pub fn len(&self) -> usize {
        self.rows
    }

    /// Whether there are no rows.
    pub fn is_empty(&self) -> bool {
        self.rows == 0
    }

    /// Frame ids with at least one pedestrian, ascending.
    pub fn frames(&self) -> impl Iterator<Item = i64> + '_ {
        self.by_frame.keys().copied()
    }

    /// The pedestrians present at `frame` with their positions, in file order.
    pub fn pedestrians_at(&self, frame: i64) -> &[(i64, Point2)] {
        self.by_frame.get(&frame).map_or(&[], Vec::as_slice)
    }

    /// Pedestrian `ped`'s position at `frame`, if recorded.
    pub fn position(&self, ped: i64, frame: i64) -> Option<Point2> {
        self.positions.get(&(ped, frame)).copied()
    }

    /// The `observe` positions of `ped` at frames `frame - step (observe - 1), ..., frame`, if
    /// every one is recorded.
    pub fn history(&self, ped: i64, frame: i64, observe: usize, step: i64) -> Option<Vec<Point2>> {
        (0..i64::try_from(observe).ok()?)
            .rev()
            .map(|k| self.position(ped, frame.checked_sub(k.checked_mul(step)?)?))
            .collect()
    }

    /// The `horizon` positions of `ped` at frames `frame + step h`, `h = 1..=horizon`, if every
    /// one is recorded.
    pub fn future(&self, ped: i64, frame: i64, horizon: usize, step: i64) -> Option<Vec<Point2>> {
        (1..=i64::try_from(horizon).ok()?)
            .map(|h| self.position(ped, frame.checked_add(h.checked_mul(step)?)?))
            .collect()
    }

    /// All rows, by frame then file order.
    pub fn rows(&self) -> impl Iterator<Item = TrackRow> + '_ {
        self.by_frame.iter().flat_map(|(&frame, peds)| {
            peds.iter().map(move |&(ped, position)| TrackRow {
                frame,
                ped,
                position,
            })
        })
    }
}

/// Parses an integral id written as `780` or `780.0`.
pub(crate) fn parse_id(s: &str) -> std::result::Result<i64, String> {
    if let Ok(v) = s.parse::<i64>() {
        return Ok(v);
    }
    let v: f64 = s.parse().map_err(|_| format!("{s:?} is not a number"))?;
    if !v.is_finite() || v.fract() != 0.0 || v.abs() > 9.0e15 {
        return Err(format!("{s:?} is not an integer id"));
    }
    Ok(v as i64)
}

fn parse_coord(s: &str) -> std::result::Result<f64, String> {
    let v: f64 = s.parse().map_err(|_| format!("{s:?} is not a number"))?;
    if !v.is_finite() {
        return Err(format!("{s} is not finite"));
    }
    Ok(v)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn err_line(text: &str) -> (u64, String) {
        match Tracks::from_reader(text.as_bytes(), "t.txt").unwrap_err() {
            PredictError::Parse { line, message, .. } => (line, message),
            other => panic!("unexpected {other}"),
        }
    }

    #[test]
    fn a_byte_order_mark_before_the_first_line_is_accepted_only_there() {
        let t = Tracks::from_reader("\u{feff}10 1 0.5 1.5\n20 1 0.6 1.5\n".as_bytes(), "t.txt")
            .expect("a leading BOM");
        assert_eq!(t.len(), 2);
        assert_eq!(err_line("10 1 0.5 1.5\n\u{feff}20 1 0.6 1.5\n").0, 2);
    }

    #[test]
    fn malformed_lines_are_named() {
        let good = "10\t1\t0.5\t1.5\n";
        assert_eq!(err_line(&format!("{good}20 1 0.5\n")).0, 2);
        assert_eq!(err_line(&format!("{good}20 1 0.5 1 7\n")).0, 2);
        assert_eq!(err_line(&format!("{good}\n20 1 abc 1\n")).0, 3);
        assert_eq!(err_line(&format!("{good}20 1 NaN 1\n")).0, 2);
        assert_eq!(err_line(&format!("{good}20 1 inf 1\n")).0, 2);
        assert_eq!(err_line(&format!("{good}20.5 1 0 1\n")).0, 2);
        assert_eq!(err_line(&format!("{good}20 x 0 1\n")).0, 2);
        let (line, msg) = err_line(&format!("{good}10 1.0 0 1\n"));
        assert_eq!(line, 2);
        assert!(msg.contains("twice"), "{msg}");
        let e = Tracks::from_reader("1 2 3\n".as_bytes(), "t.txt")
            .unwrap_err()
            .to_string();
        assert!(e.contains("t.txt") && e.contains("line 1"), "{e}");
    }

    #[test]
    fn float_ids_history_and_future() {
        let t = Tracks::from_reader(
            "# c\n780.0 1.0 0 0\n790 1 1 0\n800 1 2 0\n810 1 3 0\n800 2.0 9 9\n".as_bytes(),
            "m",
        )
        .unwrap();
        assert_eq!(t.len(), 5);
        assert_eq!(
            t.history(1, 800, 3, 10),
            Some(vec![[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]])
        );
        assert_eq!(t.history(1, 800, 4, 10), None);
        assert_eq!(t.future(1, 790, 2, 10), Some(vec![[2.0, 0.0], [3.0, 0.0]]));
        assert_eq!(t.future(2, 800, 1, 10), None);
        assert_eq!(t.pedestrians_at(800).len(), 2);
        assert_eq!(t.rows().count(), 5);
    }
}
