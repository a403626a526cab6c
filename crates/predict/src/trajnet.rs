//! TrajNet++ ndjson: one JSON object per line, `{"scene": {...}}` or `{"track": {...}}`.
//!
//! ```text
//! {"scene": {"id": 0, "p": 1, "s": 10, "e": 200, "fps": 2.5, "tag": [1, []]}}
//! {"track": {"f": 10, "p": 1, "x": 4.1, "y": 2.0}}
//! ```
//! A scene names its primary pedestrian `p` and its frame range `s..=e`; a track row is one
//! pedestrian at one frame. Tracks become [`Tracks`]; scenes are kept as [`TrajNetScene`].

use crate::error::{PredictError, Result};
use crate::tracks::{TrackRow, Tracks};
use std::io::{BufRead, BufReader, Read};
use std::path::Path;

/// A TrajNet++ scene record.
#[derive(Debug, Clone, PartialEq)]
pub struct TrajNetScene {
    /// Scene id.
    pub id: i64,
    /// Primary pedestrian.
    pub ped: i64,
    /// First frame.
    pub start: i64,
    /// Last frame.
    pub end: i64,
    /// Frames per second, if given.
    pub fps: Option<f64>,
}

/// A TrajNet++ file: its scenes and its tracks.
#[derive(Debug, Clone, Default)]
pub struct TrajNet {
    /// The scene records, in file order.
    pub scenes: Vec<TrajNetScene>,
    /// The track rows.
    pub tracks: Tracks,
}

impl TrajNet {
    /// Reads a TrajNet++ ndjson file.
    ///
    /// # Errors
    /// [`PredictError::Io`]; [`PredictError::Parse`] naming the line that is not JSON, is
    /// neither a scene nor a track, lacks a field or has a non-finite coordinate.
    pub fn read(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref();
        Self::from_reader(crate::error::open(path)?, path)
    }

    /// Parses ndjson from a reader; `label` names it in errors. Blank lines are skipped.
    ///
    /// # Errors
    /// As [`TrajNet::read`].
    ///
    /// # Example
    /// ```
    /// use cpnav_predict::TrajNet;
    /// let text = r#"{"scene": {"id": 0, "p": 1, "s": 0, "e": 10}}
    /// {"track": {"f": 0, "p": 1, "x": 0.0, "y": 1.0}}
    /// {"track": {"f": 10, "p": 1, "x": 0.5, "y": 1.0}}"#;
    /// let t = TrajNet::from_reader(text.as_bytes(), "mem")?;
    /// assert_eq!(t.scenes[0].end, 10);
    /// assert_eq!(t.tracks.position(1, 10), Some([0.5, 1.0]));
    /// # Ok::<(), cpnav_predict::PredictError>(())
    /// ```
    pub fn from_reader<R: Read>(reader: R, label: impl AsRef<Path>) -> Result<Self> {
        let label = label.as_ref();
        let mut scenes = Vec::new();
        let mut rows = Vec::new();
        let mut lines = Vec::new();
        let reader = BufReader::new(cpnav_conformal::input::LineLimit::new(reader));
        for (i, line) in reader.lines().enumerate() {
            let n = i as u64 + 1;
            let err = |m: String| PredictError::parse(label, n, m);
            let line = line.map_err(|e| crate::error::line_error(label, n, e))?;
            if line.trim().is_empty() {
                continue;
            }
            let value: serde_json::Value =
                serde_json::from_str(&line).map_err(|e| err(format!("not JSON: {e}")))?;
            if let Some(s) = value.get("scene") {
                scenes.push(TrajNetScene {
                    id: int_field(s, "id").map_err(err)?,
                    ped: int_field(s, "p").map_err(err)?,
                    start: int_field(s, "s").map_err(err)?,
                    end: int_field(s, "e").map_err(err)?,
                    fps: s.get("fps").and_then(serde_json::Value::as_f64),
                });
            } else if let Some(t) = value.get("track") {
                let x = float_field(t, "x").map_err(err)?;
                let y = float_field(t, "y").map_err(err)?;
                rows.push(TrackRow {
                    frame: int_field(t, "f").map_err(err)?,
                    ped: int_field(t, "p").map_err(err)?,
                    position: [x, y],
                });
                lines.push(n);
            } else {
                return Err(err("neither a \"scene\" nor a \"track\" object".into()));
            }
        }
        let tracks = Tracks::from_rows(&rows).map_err(|e| match e {
            PredictError::Parse { line, message, .. } => {
                PredictError::parse(label, lines[line as usize - 1], message)
            }
            other => other,
        })?;
        Ok(TrajNet { scenes, tracks })
    }
}

fn int_field(v: &serde_json::Value, name: &str) -> std::result::Result<i64, String> {
    let f = v
        .get(name)
        .ok_or_else(|| format!("missing field {name:?}"))?;
    if let Some(i) = f.as_i64() {
        return Ok(i);
    }
    match f.as_f64() {
        Some(x) if x.fract() == 0.0 && x.abs() < 9.0e15 => Ok(x as i64),
        _ => Err(format!("field {name:?} = {f} is not an integer")),
    }
}

fn float_field(v: &serde_json::Value, name: &str) -> std::result::Result<f64, String> {
    let f = v
        .get(name)
        .ok_or_else(|| format!("missing field {name:?}"))?;
    f.as_f64()
        .filter(|x| x.is_finite())
        .ok_or_else(|| format!("field {name:?} = {f} is not a finite number"))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn line_of(text: &str) -> u64 {
        match TrajNet::from_reader(text.as_bytes(), "t.ndjson").unwrap_err() {
            PredictError::Parse { line, .. } => line,
            other => panic!("unexpected {other}"),
        }
    }

    #[test]
    fn malformed_lines_are_named() {
        let good = "{\"track\": {\"f\": 0, \"p\": 1, \"x\": 0.0, \"y\": 1.0}}\n";
        assert_eq!(line_of(&format!("{good}{{\"track\": {{\"f\": 1}}}}\n")), 2);
        assert_eq!(line_of(&format!("{good}not json\n")), 2);
        assert_eq!(line_of(&format!("{good}\n{{\"other\": 1}}\n")), 3);
        assert_eq!(
            line_of(&format!(
                "{good}{{\"track\": {{\"f\": 0.5, \"p\": 1, \"x\": 0, \"y\": 0}}}}\n"
            )),
            2
        );
        assert_eq!(
            line_of(&format!(
                "{good}{{\"track\": {{\"f\": 0, \"p\": 1, \"x\": \"a\", \"y\": 0}}}}\n"
            )),
            2
        );
        // repeated (frame, ped) is reported at its own line
        assert_eq!(
            line_of(&format!(
                "{good}{{\"scene\": {{\"id\": 0, \"p\": 1, \"s\": 0, \"e\": 1}}}}\n{good}"
            )),
            3
        );
        assert_eq!(line_of("{\"scene\": {\"id\": 0, \"p\": 1, \"s\": 0}}\n"), 1);
    }
}
