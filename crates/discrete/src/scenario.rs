//! The grid scenario file (TOML) of `cpnav plan`, read into a [`Problem`]; the format is
//! documented in full in `docs/discrete.md` ("Scenario file").
//!
//! ```toml
//! obstacles_csv = "paths.csv" # optional, top level: obstacles from a CSV instead of tables
//! [map]
//! file = "room-32-32-4.map"   # MovingAI .map, relative to this file; or rows = ["..@.", ...]
//! connectivity = 8            # 4 or 8
//! [robot]
//! start = [1, 1]
//! goal = [30, 30]
//! radius = 0.0
//! [time]
//! horizon = 200
//! [conformal]
//! scores = "scores.csv"       # or inline rows [[...], ...]
//! confidence_levels = [0.95, 0.9, 0.8]
//! min_confidence = 0.8        # or "auto"
//! gamma = 0.0
//! goal_mode = "arrive"        # or "stay"
//! [[obstacles]]               # predicted centre at t = 0, 1, 2, ..., held after the end
//! radius = 0.5
//! path = [[10.0, 4.0], [10.5, 4.0]]
//! ```
//!
//! **`obstacles_csv`** (for many obstacles or long horizons, where a TOML array of arrays is
//! slow to parse): a CSV file, relative to the scenario and not together with `[[obstacles]]`,
//! with header `id,radius,t,x,y` and one row per obstacle and time; each id's rows have
//! `t = 0, 1, 2, ...` in order and one radius. It means exactly what the same `[[obstacles]]`
//! tables mean. Rows of different ids may interleave; obstacle `i` is the `i`-th id to appear.
//! See [`crate::read_obstacles_csv`] for the rules and errors.
//!
//! Every error names the file and the key (or line and column) at fault; a fault in the obstacles
//! CSV names the CSV file, its line and column.

use crate::error::{DiscreteError, Result};
use crate::grid::{Connectivity, Grid, read_text};
use crate::obstacle_csv::{CSV_CHUNK_BYTES, CsvJob, Source, read_unseekable};
use crate::problem::{DiscObstacle, GoalMode, MinConfidence, Problem};
use cpnav_conformal::{CalibratedScores, ConfidenceForm, ConfidenceLevels, ScoreTable};
use serde::Deserialize;
use std::path::{Path, PathBuf};

/// A number written as a TOML integer or float.
#[derive(Debug, Clone, Copy)]
enum Num {
    Int(i64),
    Float(f64),
}

/// Deserializes `Num` with a message that says what is expected (an untagged enum would
/// print serde's internal name).
impl<'de> Deserialize<'de> for Num {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        struct V;
        impl serde::de::Visitor<'_> for V {
            type Value = Num;
            fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str("a number")
            }
            fn visit_i64<E>(self, v: i64) -> std::result::Result<Num, E> {
                Ok(Num::Int(v))
            }
            fn visit_u64<E: serde::de::Error>(self, v: u64) -> std::result::Result<Num, E> {
                Ok(i64::try_from(v).map_or(Num::Float(v as f64), Num::Int))
            }
            fn visit_f64<E>(self, v: f64) -> std::result::Result<Num, E> {
                Ok(Num::Float(v))
            }
        }
        d.deserialize_any(V)
    }
}

/// Exactly two numbers `[x, y]` (serde's fixed-size arrays would drop a third).
fn pair<'de, D, T>(d: D) -> std::result::Result<[T; 2], D::Error>
where
    D: serde::Deserializer<'de>,
    T: Deserialize<'de>,
{
    let v: Vec<T> = Vec::deserialize(d)?;
    let n = v.len();
    <[T; 2]>::try_from(v)
        .map_err(|_| serde::de::Error::custom(format!("{n} coordinates, expected two ([x, y])")))
}

/// A point `[x, y]` of an obstacle path, exactly two numbers.
#[derive(Debug, Clone, Copy)]
struct Point([Num; 2]);

impl<'de> Deserialize<'de> for Point {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        pair(d).map(Point)
    }
}

impl Num {
    fn get(self) -> f64 {
        match self {
            Num::Int(i) => i as f64,
            Num::Float(x) => x,
        }
    }
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawScenario {
    obstacles_csv: Option<String>,
    map: RawMap,
    robot: RawRobot,
    time: RawTime,
    conformal: RawConformal,
    obstacles: Option<Vec<RawObstacle>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawMap {
    file: Option<String>,
    rows: Option<Vec<String>>,
    connectivity: Option<i64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawRobot {
    #[serde(deserialize_with = "pair")]
    start: [i64; 2],
    #[serde(deserialize_with = "pair")]
    goal: [i64; 2],
    radius: Option<Num>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawTime {
    horizon: i64,
}

#[derive(Debug)]
enum RawScores {
    File(String),
    Rows(Vec<Vec<Num>>),
}

impl<'de> Deserialize<'de> for RawScores {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        struct V;
        impl<'de> serde::de::Visitor<'de> for V {
            type Value = RawScores;
            fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str("a scores file name (a string) or inline rows of numbers [[...], ...]")
            }
            fn visit_str<E>(self, v: &str) -> std::result::Result<RawScores, E> {
                Ok(RawScores::File(v.to_string()))
            }
            fn visit_seq<A: serde::de::SeqAccess<'de>>(
                self,
                mut seq: A,
            ) -> std::result::Result<RawScores, A::Error> {
                let mut rows = Vec::new();
                while let Some(row) = seq.next_element::<Vec<Num>>()? {
                    rows.push(row);
                }
                Ok(RawScores::Rows(rows))
            }
        }
        d.deserialize_any(V)
    }
}

#[derive(Debug)]
enum RawMin {
    Value(Num),
    Text(String),
}

impl<'de> Deserialize<'de> for RawMin {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        struct V;
        impl serde::de::Visitor<'_> for V {
            type Value = RawMin;
            fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str("a number in [0, 1] or \"auto\"")
            }
            fn visit_i64<E>(self, v: i64) -> std::result::Result<RawMin, E> {
                Ok(RawMin::Value(Num::Int(v)))
            }
            fn visit_u64<E>(self, v: u64) -> std::result::Result<RawMin, E> {
                Ok(RawMin::Value(Num::Float(v as f64)))
            }
            fn visit_f64<E>(self, v: f64) -> std::result::Result<RawMin, E> {
                Ok(RawMin::Value(Num::Float(v)))
            }
            fn visit_str<E>(self, v: &str) -> std::result::Result<RawMin, E> {
                Ok(RawMin::Text(v.to_string()))
            }
        }
        d.deserialize_any(V)
    }
}

#[derive(Debug, Deserialize)]
#[serde(rename_all = "lowercase")]
enum RawGoalMode {
    Arrive,
    Stay,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawConformal {
    scores: RawScores,
    confidence_levels: Vec<Num>,
    min_confidence: RawMin,
    gamma: Option<Num>,
    goal_mode: Option<RawGoalMode>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawObstacle {
    radius: Num,
    path: Vec<Point>,
}

/// Reads a scenario file into a validated [`Problem`]; relative `map.file`,
/// `conformal.scores` and `obstacles_csv` paths are resolved against the scenario's folder.
///
/// # Errors
/// [`DiscreteError`] naming the file and the key, line or column at fault: bad TOML, a missing
/// or unknown key, a value out of range, a bad map, scores or obstacles file (see
/// [`crate::read_obstacles_csv`]), both `obstacles_csv` and `[[obstacles]]`, a start or goal
/// outside the map or blocked, a start in collision at `t = 0`.
pub fn load_scenario(path: impl AsRef<Path>, form: ConfidenceForm) -> Result<Problem> {
    let path = path.as_ref();
    let text = read_text(path)?;
    let base = path.parent().map(Path::to_path_buf).unwrap_or_default();
    parse_scenario(&text, path, &base, form)
}

/// Parses scenario text; `label` names it in errors and `base` resolves relative paths.
///
/// # Errors
/// As [`load_scenario`].
///
/// # Example
/// ```
/// use cpnav_discrete::parse_scenario;
/// let text = r#"
/// [map]
/// rows = ["....", "....", "...."]
/// connectivity = 4
/// [robot]
/// start = [0, 0]
/// goal = [3, 2]
/// [time]
/// horizon = 10
/// [conformal]
/// scores = [[0.1], [0.2], [0.3]]
/// confidence_levels = [0.5]
/// min_confidence = "auto"
/// "#;
/// let p = parse_scenario(text, "s.toml", ".", Default::default())?;
/// assert_eq!((p.grid.width(), p.goal), (4, (3, 2)));
/// let bad = text.replace("horizon = 10", "horizon = -1");
/// let e = parse_scenario(&bad, "s.toml", ".", Default::default()).unwrap_err();
/// assert!(e.to_string().contains("time.horizon"));
/// # Ok::<(), cpnav_discrete::DiscreteError>(())
/// ```
pub fn parse_scenario(
    text: &str,
    label: impl AsRef<Path>,
    base: impl AsRef<Path>,
    form: ConfidenceForm,
) -> Result<Problem> {
    let label = label.as_ref();
    let base = base.as_ref();
    let raw: RawScenario = toml::from_str(text).map_err(|e| {
        let (line, column) = e.span().map(|s| line_col(text, s.start)).unwrap_or((0, 0));
        DiscreteError::Parse {
            file: label.to_path_buf(),
            line,
            column,
            message: e.message().trim().replace('\n', " "),
        }
    })?;
    let mut raw = raw;
    let tables = raw.obstacles.take();
    let csv_file = match (&raw.obstacles_csv, &tables) {
        (Some(_), Some(_)) => {
            return Err(DiscreteError::Invalid {
                file: label.to_path_buf(),
                key: "obstacles_csv".into(),
                message: "give either `obstacles_csv` or `[[obstacles]]` tables, not both".into(),
            });
        }
        (Some(f), None) => Some(base.join(f)),
        (None, _) => None,
    };
    // The obstacles CSV, often by far the largest input, is parsed in chunks by helper threads
    // (one per further core) while the map and the scores are read here; then this thread helps
    // with the chunks left. A fault in the map or the scores is still reported first.
    // a pipe (`obstacles_csv = "/dev/stdin"`, a FIFO) cannot be read again from an offset
    // as the parts are: it is read once, under the same caps, and its bytes are parsed
    let piped = match csv_file.as_deref() {
        Some(f) => read_unseekable(f).map_err(|source| DiscreteError::Io {
            file: f.to_path_buf(),
            source,
        })?,
        None => None,
    };
    let csv_job = csv_file.as_deref().map(|f| match &piped {
        Some(bytes) => CsvJob::open(Source::Bytes(bytes), f, CSV_CHUNK_BYTES),
        None => CsvJob::open(Source::File(f), f, CSV_CHUNK_BYTES),
    });
    let (problem, csv_obstacles) = std::thread::scope(|scope| {
        let job = csv_job.as_ref().and_then(|job| job.as_ref().ok());
        let helpers = job.map(|job| (job, job.start_helpers(scope)));
        let problem = problem_without_obstacles(&raw, label, base, form);
        let chunks = helpers.map(|(job, helpers)| job.work_and_join(helpers));
        (problem, chunks)
    });
    let mut problem = problem?;
    let csv_obstacles = match (csv_job, csv_obstacles) {
        (Some(job), chunks) => Some(job.and_then(|job| job.finish(chunks.unwrap_or_default()))),
        (None, _) => None,
    };
    problem.obstacles = match csv_obstacles {
        Some(obstacles) => obstacles?,
        None => tables
            .unwrap_or_default()
            .into_iter()
            .map(|o| DiscObstacle {
                radius: o.radius.get(),
                path: o
                    .path
                    .into_iter()
                    .map(|p| [p.0[0].get(), p.0[1].get()])
                    .collect(),
            })
            .collect(),
    };
    problem.validate().map_err(|e| match e {
        DiscreteError::Invalid { key, message, .. } => {
            // obstacles[i] of a CSV is no table of the scenario: say where it is
            let message = match &csv_file {
                Some(f) if key.starts_with("obstacles[") || message.contains("obstacles[") => {
                    format!(
                        "{message} (obstacles[i] is the (i + 1)-th id to appear in obstacles_csv \
                         {})",
                        f.display()
                    )
                }
                _ => message,
            };
            DiscreteError::Invalid {
                file: label.to_path_buf(),
                key,
                message,
            }
        }
        other => other,
    })?;
    Ok(problem)
}

/// Everything of the scenario but its obstacles (not validated yet).
fn problem_without_obstacles(
    raw: &RawScenario,
    label: &Path,
    base: &Path,
    form: ConfidenceForm,
) -> Result<Problem> {
    let invalid = |key: &str, message: String| DiscreteError::Invalid {
        file: label.to_path_buf(),
        key: key.to_string(),
        message,
    };
    let grid = match (&raw.map.file, &raw.map.rows) {
        (Some(f), None) => Grid::read_movingai(base.join(f)).map_err(|e| match e {
            // a map that cannot be read at all: say which key named it
            DiscreteError::Io { file, source } => {
                invalid("map.file", format!("{}: {source}", file.display()))
            }
            other => other,
        })?,
        (None, Some(rows)) => Grid::from_rows(rows, label).map_err(|e| match e {
            DiscreteError::Parse { line, message, .. } => invalid(
                "map.rows",
                if line > 0 {
                    format!("row {}: {message}", line - 1)
                } else {
                    message
                },
            ),
            other => other,
        })?,
        _ => {
            return Err(invalid(
                "map",
                "give exactly one of `file` and `rows`".into(),
            ));
        }
    };
    let connectivity_n = raw.map.connectivity.unwrap_or(8);
    let connectivity = Connectivity::from_number(connectivity_n).ok_or_else(|| {
        invalid(
            "map.connectivity",
            format!("{connectivity_n} is not 4 or 8"),
        )
    })?;
    let cell = |key: &str, v: [i64; 2]| -> Result<(usize, usize)> {
        if v[0] < 0 || v[1] < 0 {
            return Err(invalid(key, format!("{v:?} has a negative coordinate")));
        }
        Ok((v[0] as usize, v[1] as usize))
    };
    let start = cell("robot.start", raw.robot.start)?;
    let goal = cell("robot.goal", raw.robot.goal)?;
    let robot_radius = raw.robot.radius.map_or(0.0, Num::get);
    if raw.time.horizon < 0 {
        return Err(invalid(
            "time.horizon",
            format!("{} is negative", raw.time.horizon),
        ));
    }
    let horizon = raw.time.horizon as usize;
    let c = &raw.conformal;
    let table = match &c.scores {
        RawScores::File(f) => {
            let file: PathBuf = base.join(f);
            ScoreTable::read_csv(&file).map_err(|source| DiscreteError::Scores {
                file: label.to_path_buf(),
                key: "conformal.scores".into(),
                source,
            })?
        }
        RawScores::Rows(rows) => {
            let rows: Vec<Vec<f64>> = rows
                .iter()
                .map(|r| r.iter().map(|x| x.get()).collect())
                .collect();
            ScoreTable::from_rows(&rows).map_err(|source| DiscreteError::Scores {
                file: label.to_path_buf(),
                key: "conformal.scores".into(),
                source,
            })?
        }
    };
    let level_values: Vec<f64> = c.confidence_levels.iter().map(|x| x.get()).collect();
    let levels = ConfidenceLevels::new(&level_values)
        .map_err(|e| invalid("conformal.confidence_levels", e.to_string()))?;
    let min_confidence = match &c.min_confidence {
        RawMin::Value(v) => MinConfidence::Value(v.get()),
        RawMin::Text(s) if s == "auto" => MinConfidence::Auto,
        RawMin::Text(s) => {
            return Err(invalid(
                "conformal.min_confidence",
                format!("{s:?} is neither a number nor \"auto\""),
            ));
        }
    };
    Ok(Problem {
        grid,
        connectivity,
        start,
        goal,
        robot_radius,
        horizon,
        scores: CalibratedScores::new(&table),
        levels,
        min_confidence,
        gamma: c.gamma.map_or(0.0, Num::get),
        goal_mode: match c.goal_mode {
            None | Some(RawGoalMode::Arrive) => GoalMode::Arrive,
            Some(RawGoalMode::Stay) => GoalMode::Stay,
        },
        obstacles: Vec::new(),
        form,
    })
}

fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let before = &text[..offset.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let column = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, column)
}
