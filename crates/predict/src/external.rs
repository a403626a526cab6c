//! External predictions: the Trajectron++ CSV `frame,ped,horizon,x,y`.
//!
//! At frame `frame` (the present), a predictor said that pedestrian `ped` will be at `(x, y)` at
//! frame `frame + 10 * horizon`, `horizon >= 1`. One header row, `#` comments; columns are found
//! by name (`frame`, `ped`, `horizon`, `x`, `y`), in any order.

use crate::error::{PredictError, Result};
use crate::tracks::parse_id;
use cpnav_conformal::Point2;
use std::collections::HashMap;
use std::io::Read;
use std::path::Path;

/// Predictions made elsewhere, keyed by `(frame, ped)`.
#[derive(Debug, Clone, Default)]
pub struct ExternalPredictions {
    // index h - 1 holds the prediction for horizon h
    paths: HashMap<(i64, i64), Vec<Option<Point2>>>,
    rows: usize,
}

/// A predictions file holds horizons `1..=H` of each frame and pedestrian; one that leaves
/// more than this many horizons empty per row (a row of horizon 10,000 alone) is refused,
/// not allocated (docs/limits.md).
pub const MAX_SLOTS_PER_ROW: usize = 16;

/// Below this many horizons held in all, any file is read (short files with long horizons).
const MIN_SLOT_CAP: usize = 1 << 20;

impl ExternalPredictions {
    /// Reads a predictions CSV.
    ///
    /// # Errors
    /// [`PredictError::Io`] if it cannot be read; [`PredictError::Parse`] naming the line of a
    /// malformed row (a value that does not parse, NaN, a non-integral frame, ped or horizon, a
    /// horizon < 1, a repeated `(frame, ped, horizon)`), or a missing column.
    pub fn read(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref();
        Self::from_reader(crate::error::open(path)?, path)
    }

    /// Parses predictions from a reader; `label` names it in errors.
    ///
    /// # Errors
    /// As [`ExternalPredictions::read`].
    ///
    /// # Example
    /// ```
    /// use cpnav_predict::ExternalPredictions;
    /// let text = "frame,ped,horizon,x,y\n10,1,1,0.5,0\n10,1,2,1.0,0\n";
    /// let p = ExternalPredictions::from_reader(text.as_bytes(), "mem")?;
    /// assert_eq!(p.get(10, 1, 2), Some(vec![[0.5, 0.0], [1.0, 0.0]]));
    /// assert_eq!(p.get(10, 1, 3), None);
    /// # Ok::<(), cpnav_predict::PredictError>(())
    /// ```
    pub fn from_reader<R: Read>(reader: R, label: impl AsRef<Path>) -> Result<Self> {
        let label = label.as_ref();
        let csv =
            cpnav_conformal::read_numeric_csv(reader, label, |_| true, "").map_err(
                |e| match e {
                    cpnav_conformal::ConformalError::Csv {
                        file,
                        line,
                        column,
                        message,
                    } => PredictError::parse(file, line, format!("column {column}: {message}")),
                    other => PredictError::Conformal(other),
                },
            )?;
        let find = |name: &str| {
            csv.header
                .iter()
                .position(|h| h.eq_ignore_ascii_case(name))
                .ok_or_else(|| {
                    PredictError::parse(
                        label,
                        csv.header_line,
                        format!("no column {name:?} (need frame,ped,horizon,x,y)"),
                    )
                })
        };
        let (cf, cp, ch, cx, cy) = (
            find("frame")?,
            find("ped")?,
            find("horizon")?,
            find("x")?,
            find("y")?,
        );
        let mut out = ExternalPredictions::default();
        // slots reserved so far: a (frame, ped) key holds horizons 1..=h once one row has h
        let mut slots = 0usize;
        for (row, &line) in csv.rows.iter().zip(&csv.lines) {
            let id = |c: usize, what: &str| {
                parse_id(&row[c].to_string())
                    .map_err(|m| PredictError::parse(label, line, format!("{what}: {m}")))
            };
            let frame = id(cf, "frame")?;
            let ped = id(cp, "ped")?;
            let horizon = id(ch, "horizon")?;
            if !(1..=10_000).contains(&horizon) {
                return Err(PredictError::parse(
                    label,
                    line,
                    format!("horizon {horizon} is not in 1..=10000"),
                ));
            }
            let h = horizon as usize;
            let path = out.paths.entry((frame, ped)).or_default();
            if path.len() < h {
                slots += h - path.len();
                let cap = MAX_SLOTS_PER_ROW
                    .saturating_mul(out.rows + 1)
                    .max(MIN_SLOT_CAP);
                if slots > cap {
                    return Err(PredictError::parse(
                        label,
                        line,
                        format!(
                            "horizon {horizon}: the rows so far leave most horizons empty \
                             ({slots} horizons held for {} rows; at most \
                             {MAX_SLOTS_PER_ROW} per row): predictions are read as horizons \
                             1..H of each frame and pedestrian",
                            out.rows + 1
                        ),
                    ));
                }
                path.resize(h, None);
            }
            if path[h - 1].replace([row[cx], row[cy]]).is_some() {
                return Err(PredictError::parse(
                    label,
                    line,
                    format!("frame {frame}, ped {ped}, horizon {horizon} appears twice"),
                ));
            }
            out.rows += 1;
        }
        Ok(out)
    }

    /// The oracle: every pedestrian of `tracks` at every frame "predicted" by its true
    /// positions at `frame + step h`, `h = 1..=horizon`; a pedestrian who is not recorded at
    /// a later frame (it left, or the tracks end) is held at its last recorded position. Not a
    /// predictor: a bound on what any predictor can give (its scores are 0 wherever the truth
    /// exists). At most [`MAX_HORIZON`](crate::MAX_HORIZON) horizons are held, the furthest
    /// any prediction reaches (a horizon of `usize::MAX` overflowed the allocation).
    ///
    /// # Example
    /// ```
    /// use cpnav_predict::{ExternalPredictions, Tracks};
    /// let t = Tracks::from_reader("0 1 0.0 0.0\n10 1 1.0 0.0\n20 1 3.0 0.0\n".as_bytes(), "t")?;
    /// let oracle = ExternalPredictions::oracle(&t, 3, 10);
    /// // the truth at frames 10 and 20, then held (the track ends)
    /// assert_eq!(oracle.get(0, 1, 3), Some(vec![[1.0, 0.0], [3.0, 0.0], [3.0, 0.0]]));
    /// assert_eq!(oracle.len(), 9); // 3 frames x 3 horizons
    /// # Ok::<(), cpnav_predict::PredictError>(())
    /// ```
    pub fn oracle(tracks: &crate::Tracks, horizon: usize, step: i64) -> Self {
        let horizon = horizon.min(crate::MAX_HORIZON);
        let mut out = ExternalPredictions::default();
        for row in tracks.rows() {
            let mut last = row.position;
            let path: Vec<Option<Point2>> = (1..=horizon)
                .map(|h| {
                    let at = i64::try_from(h)
                        .ok()
                        .and_then(|h| h.checked_mul(step))
                        .and_then(|d| row.frame.checked_add(d));
                    if let Some(p) = at.and_then(|f| tracks.position(row.ped, f)) {
                        last = p;
                    }
                    Some(last)
                })
                .collect();
            out.rows += path.len();
            out.paths.insert((row.frame, row.ped), path);
        }
        out
    }

    /// The predicted positions of `ped` made at `frame` for horizons `1..=horizon`, if all exist.
    pub fn get(&self, frame: i64, ped: i64, horizon: usize) -> Option<Vec<Point2>> {
        let path = self.paths.get(&(frame, ped))?;
        path.get(..horizon)?.iter().copied().collect()
    }

    /// Whether any pedestrian has a prediction made at `frame`.
    ///
    /// # Example
    /// ```
    /// use cpnav_predict::ExternalPredictions;
    /// let csv = "frame,ped,horizon,x,y\n10,1,1,0.5,0.5\n";
    /// let p = ExternalPredictions::from_reader(csv.as_bytes(), "p.csv").unwrap();
    /// assert!(p.has_frame(10) && !p.has_frame(20));
    /// ```
    pub fn has_frame(&self, frame: i64) -> bool {
        self.paths.keys().any(|&(f, _)| f == frame)
    }

    /// How many of `tracks`' rows inside this file's frame range have a prediction made at
    /// their frame for their pedestrian, and how many rows that range holds. A file for
    /// another scene covers few: the bundled Trajectron++ file covers 93% of ETH's rows and
    /// 3% of HOTEL's.
    ///
    /// ```
    /// use cpnav_predict::{ExternalPredictions, Tracks};
    /// let p = ExternalPredictions::from_reader("frame,ped,horizon,x,y\n10,1,1,0,0\n".as_bytes(), "p.csv")?;
    /// let t = Tracks::from_reader("10 1 0 0\n10 2 1 1\n30 1 2 2\n".as_bytes(), "t.txt")?;
    /// assert_eq!(p.coverage_of(&t), (1, 2)); // frame 30 is outside the file's frames
    /// # Ok::<(), cpnav_predict::PredictError>(())
    /// ```
    pub fn coverage_of(&self, tracks: &crate::Tracks) -> (usize, usize) {
        let (Some(lo), Some(hi)) = (
            self.paths.keys().map(|k| k.0).min(),
            self.paths.keys().map(|k| k.0).max(),
        ) else {
            return (0, 0);
        };
        let mut covered = 0;
        let mut in_range = 0;
        for row in tracks.rows().filter(|r| (lo..=hi).contains(&r.frame)) {
            in_range += 1;
            covered += usize::from(self.paths.contains_key(&(row.frame, row.ped)));
        }
        (covered, in_range)
    }

    /// A one-line warning when this file covers under half of `tracks`' rows in its frames
    /// ([`ExternalPredictions::coverage_of`]): predictions made for another scene, most likely.
    /// `file` and `tracks_file` name the two in the line.
    pub fn mismatch_warning(
        &self,
        tracks: &crate::Tracks,
        file: &Path,
        tracks_file: &Path,
    ) -> Option<String> {
        let (covered, in_range) = self.coverage_of(tracks);
        (in_range > 0 && 2 * covered < in_range).then(|| {
            format!(
                "{}: only {covered} of the {in_range} pedestrian positions of {} in its frames have a prediction (predictions for another scene?); the others are predicted by constant velocity or left out",
                file.display(),
                tracks_file.display()
            )
        })
    }

    /// Number of prediction rows read.
    pub fn len(&self) -> usize {
        self.rows
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.rows == 0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn line_of(text: &str) -> u64 {
        match ExternalPredictions::from_reader(text.as_bytes(), "p.csv").unwrap_err() {
            PredictError::Parse { line, .. } => line,
            other => panic!("unexpected {other}"),
        }
    }

    #[test]
    fn malformed_rows_are_named() {
        let head = "frame,ped,horizon,x,y\n10,1,1,0,0\n";
        assert_eq!(line_of(&format!("{head}10,1,2,abc,0\n")), 3);
        assert_eq!(line_of(&format!("{head}10,1,2,NaN,0\n")), 3);
        assert_eq!(line_of(&format!("{head}10,1,0,1,0\n")), 3);
        assert_eq!(line_of(&format!("{head}10,1,1.5,1,0\n")), 3);
        assert_eq!(line_of(&format!("{head}10,1,1,1,0\n")), 3);
        assert_eq!(line_of(&format!("{head}10,1,2,1\n")), 3);
        assert_eq!(line_of("frame,ped,x,y\n10,1,0,0\n"), 1);
    }

    #[test]
    fn rows_of_long_horizons_alone_are_refused_not_allocated() {
        // 20,000 such rows (349 KB) asked for 4.8 GB: each reserved 10,000 horizons
        let mut text = String::from("frame,ped,horizon,x,y\n");
        for f in 0..20_000 {
            text.push_str(&format!("{},1,10000,0,0\n", 10 * f));
        }
        let e = ExternalPredictions::from_reader(text.as_bytes(), "p.csv").unwrap_err();
        let PredictError::Parse { line, .. } = &e else {
            panic!("unexpected {e}");
        };
        // the 105th row passes the floor of 2^20 horizons held (10,000 each)
        assert_eq!(*line, 106, "{e}");
        assert!(e.to_string().contains("leave most horizons empty"), "{e}");
        // a few of them are read: a short file may have long horizons
        let few: String = text.lines().take(51).map(|l| format!("{l}\n")).collect();
        let p = ExternalPredictions::from_reader(few.as_bytes(), "p.csv").unwrap();
        assert_eq!(p.len(), 50);
    }

    #[test]
    fn columns_by_name_and_gaps() {
        let text = "# c\nped,frame,x,y,horizon\n1,10,0.5,0,1\n1,10,1.5,0,3\n";
        let p = ExternalPredictions::from_reader(text.as_bytes(), "m").unwrap();
        assert_eq!(p.len(), 2);
        assert_eq!(p.get(10, 1, 1), Some(vec![[0.5, 0.0]]));
        assert_eq!(p.get(10, 1, 3), None);
        assert_eq!(p.get(20, 1, 1), None);
    }
}
