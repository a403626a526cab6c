//! `obstacles_csv`: the same obstacles as `[[obstacles]]` tables or as a CSV (grouped by id or
//! interleaved time by time) give the same `Problem` and the same plans; and every scenario-level
//! error names the file and, for a fault in the CSV, its line.

use cpnav_conformal::ConfidenceForm;
use cpnav_discrete::{DiscObstacle, DiscreteError, Planner, Problem, load_scenario, plan};
use rand::rngs::ChaCha8Rng;
use rand::{RngExt, SeedableRng};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// A fresh empty folder under the system's temporary folder.
fn temp_dir(name: &str) -> PathBuf {
    let dir =
        std::env::temp_dir().join(format!("cpnav-obstacles-csv-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path
}

/// A 12 x 9 map with a wall, scores and levels; `OBSTACLES` is replaced by the obstacle part.
const HEAD: &str = r#"[map]
rows = ["............", "............", "....@@@@....", "............", "............",
        "............", "....@@@@....", "............", "............"]
connectivity = 8
[robot]
start = [0, 4]
goal = [11, 4]
radius = 0.1
[time]
horizon = 40
[conformal]
scores = [[0.1, 0.2, 0.3], [0.2, 0.3, 0.1], [0.05, 0.4, 0.5], [0.3, 0.1, 0.2], [0.15, 0.25, 0.35]]
confidence_levels = [0.8, 0.6, 0.4]
min_confidence = "auto"
"#;

/// Random obstacles: varied counts, radii and path lengths (some of length 1), kept away from
/// the start at `t = 0`; coordinates with up to 17 significant digits and negative values.
fn random_obstacles(rng: &mut ChaCha8Rng) -> Vec<DiscObstacle> {
    let count = rng.random_range(0..6);
    (0..count)
        .map(|_| {
            let len = rng.random_range(1..30);
            let mut p = [rng.random_range(4.0..11.0), rng.random_range(-1.0..9.0)];
            let v = [rng.random_range(-0.4..0.4), rng.random_range(-0.4..0.4)];
            let path = (0..len)
                .map(|_| {
                    let here = p;
                    p = [p[0] + v[0], p[1] + v[1]];
                    here
                })
                .collect();
            let radius = [0.0, 0.25, 0.5, 1.0][rng.random_range(0..4)];
            DiscObstacle { radius, path }
        })
        .collect()
}

/// The `[[obstacles]]` tables of `obstacles` (Rust's `{}` is the shortest round-trip decimal).
fn tables(obstacles: &[DiscObstacle]) -> String {
    let mut out = String::new();
    for o in obstacles {
        let path: Vec<String> = o
            .path
            .iter()
            .map(|p| format!("[{}, {}]", p[0], p[1]))
            .collect();
        write!(
            out,
            "\n[[obstacles]]\nradius = {}\npath = [{}]\n",
            o.radius,
            path.join(", ")
        )
        .unwrap();
    }
    out
}

/// The CSV of `obstacles` under ids `ids[i]`, grouped by id or interleaved (time-major).
fn csv(obstacles: &[DiscObstacle], ids: &[i64], interleaved: bool) -> String {
    let mut out = String::from("# id,radius,t,x,y\nid,radius,t,x,y\n");
    let row = |out: &mut String, i: usize, t: usize| {
        let (o, p) = (&obstacles[i], obstacles[i].path[t]);
        writeln!(out, "{},{},{t},{},{}", ids[i], o.radius, p[0], p[1]).unwrap();
    };
    if interleaved {
        let longest = obstacles.iter().map(|o| o.path.len()).max().unwrap_or(0);
        for t in 0..longest {
            for (i, o) in obstacles.iter().enumerate() {
                if t < o.path.len() {
                    row(&mut out, i, t);
                }
            }
        }
    } else {
        for (i, o) in obstacles.iter().enumerate() {
            for t in 0..o.path.len() {
                row(&mut out, i, t);
            }
        }
    }
    out
}

fn load(path: &Path) -> Result<Problem, DiscreteError> {
    load_scenario(path, ConfidenceForm::FiniteSample)
}

/// Field by field: `Problem` has no `PartialEq` (its scores are sorted columns).
fn assert_same_problem(a: &Problem, b: &Problem) {
    assert_eq!(a.obstacles, b.obstacles);
    assert_eq!((a.start, a.goal, a.horizon), (b.start, b.goal, b.horizon));
    assert_eq!(
        (a.grid.width(), a.grid.height()),
        (b.grid.width(), b.grid.height())
    );
    for t in 0..=a.horizon {
        assert_eq!(a.scores.column(t), b.scores.column(t));
    }
}

#[test]
fn the_toml_and_csv_forms_give_the_same_problem_and_plans() {
    let dir = temp_dir("same");
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let mut found = 0;
    for case in 0..40 {
        let obstacles = random_obstacles(&mut rng);
        // ids need not be 0, 1, 2, ...: any distinct integers, in any order
        let ids: Vec<i64> = (0..obstacles.len() as i64).map(|i| 97 - 13 * i).collect();
        let toml = write(
            &dir,
            &format!("t{case}.toml"),
            &(HEAD.to_string() + &tables(&obstacles)),
        );
        let problem = match load(&toml) {
            Ok(p) => p,
            // an obstacle on the start at t = 0: both forms must say so
            Err(e) => {
                assert!(e.to_string().contains("robot.start"), "{e}");
                continue;
            }
        };
        assert_eq!(problem.obstacles, obstacles, "the tables read back exactly");
        for interleaved in [false, true] {
            let csv_name = format!("c{case}-{interleaved}.csv");
            write(&dir, &csv_name, &csv(&obstacles, &ids, interleaved));
            let scenario = format!("obstacles_csv = \"{csv_name}\"\n{HEAD}");
            let csv_toml = write(&dir, &format!("c{case}-{interleaved}.toml"), &scenario);
            let from_csv = load(&csv_toml).unwrap();
            assert_same_problem(&problem, &from_csv);
            for planner in [Planner::SpaceTimeAStar, Planner::CpSipp] {
                let (a, b) = (
                    plan(&problem, planner).unwrap(),
                    plan(&from_csv, planner).unwrap(),
                );
                assert_eq!(a.path, b.path, "case {case} {planner:?}");
                assert_eq!(a.report, b.report);
                assert_eq!(a.min_confidence, b.min_confidence);
                assert_eq!((a.expanded, a.generated), (b.expanded, b.generated));
                found += usize::from(a.path.is_some());
            }
        }
    }
    assert!(
        found > 20,
        "{found} plans found: the cases are too hard to compare plans"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn no_obstacles_is_a_header_only_csv() {
    let dir = temp_dir("empty");
    write(&dir, "none.csv", "id,radius,t,x,y\n");
    let csv_toml = write(
        &dir,
        "c.toml",
        &format!("obstacles_csv = \"none.csv\"\n{HEAD}"),
    );
    let toml = write(&dir, "t.toml", HEAD);
    let (a, b) = (load(&toml).unwrap(), load(&csv_toml).unwrap());
    assert!(b.obstacles.is_empty());
    assert_same_problem(&a, &b);
    let _ = std::fs::remove_dir_all(&dir);
}

/// Loads `scenario` (with `obstacles_csv = "o.csv"`) and `csv` as `o.csv`: the error message.
fn csv_error(dir: &Path, name: &str, csv: &str) -> (DiscreteError, String) {
    write(dir, &format!("{name}.csv"), csv);
    let scenario = format!("obstacles_csv = \"{name}.csv\"\n{HEAD}");
    let e = load(&write(dir, &format!("{name}.toml"), &scenario)).unwrap_err();
    let msg = e.to_string();
    (e, msg)
}

#[test]
fn every_csv_fault_names_the_csv_file_and_line() {
    let dir = temp_dir("errors");
    let ok = "id,radius,t,x,y\n0,0.5,0,5,5\n0,0.5,1,5,6\n";
    let cases: [(&str, String, &str); 11] = [
        (
            "header",
            "id,r,t,x,y\n0,0.5,0,5,5\n".into(),
            "line 1, column 0: header `id,r,t,x,y`",
        ),
        (
            "id",
            format!("{ok}x,0.5,2,5,7\n"),
            "line 4, column 1: \"x\" (id) is not an integer",
        ),
        (
            "t",
            format!("{ok}0,0.5,2.0,5,7\n"),
            "line 4, column 3: \"2.0\" (t) is not",
        ),
        (
            "gap",
            format!("{ok}0,0.5,3,5,7\n"),
            "line 4, column 3: id 0: t = 3 after t = 1",
        ),
        (
            "order",
            format!("{ok}0,0.5,0,5,7\n"),
            "line 4, column 3: id 0: t = 0 after t = 1",
        ),
        (
            "start",
            format!("{ok}1,0.5,1,5,7\n"),
            "line 4, column 3: id 1 starts at t = 1",
        ),
        (
            "radius",
            format!("{ok}0,0.6,2,5,7\n"),
            "line 4, column 2: radius 0.6 of id 0 differs",
        ),
        (
            "nan",
            format!("{ok}# c\n0,0.5,2,NaN,7\n"),
            "line 5, column 4: \"NaN\" (x) is not finite",
        ),
        (
            "inf",
            format!("{ok}0,0.5,2,5,-inf\n"),
            "line 4, column 5: \"-inf\" (y) is not finite",
        ),
        (
            "negative",
            format!("{ok}2,-1,0,5,7\n"),
            "line 4, column 2: radius -1 of id 2 is negative",
        ),
        (
            "count",
            format!("{ok}0,0.5,2,5\n"),
            "line 4, column 0: 4 values, the header has 5",
        ),
    ];
    for (name, text, want) in &cases {
        let (e, msg) = csv_error(&dir, name, text);
        assert!(matches!(e, DiscreteError::Parse { .. }), "{name}: {msg}");
        let file = dir.join(format!("{name}.csv"));
        assert!(
            msg.starts_with(&format!("{}: ", file.display())),
            "{name}: {msg}"
        );
        assert!(msg.contains(want), "{name}: {msg:?} lacks {want:?}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_missing_csv_names_the_file() {
    let dir = temp_dir("missing");
    let scenario = write(
        &dir,
        "s.toml",
        &format!("obstacles_csv = \"gone.csv\"\n{HEAD}"),
    );
    let e = load(&scenario).unwrap_err();
    assert!(matches!(e, DiscreteError::Io { .. }), "{e}");
    let msg = e.to_string();
    assert!(
        msg.starts_with(&format!("{}: ", dir.join("gone.csv").display())),
        "{msg}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_folder_as_the_csv_says_so_without_a_line_number() {
    let dir = temp_dir("folder");
    std::fs::create_dir_all(dir.join("sub")).expect("folder");
    let scenario = write(&dir, "s.toml", &format!("obstacles_csv = \"sub\"\n{HEAD}"));
    let msg = load(&scenario).unwrap_err().to_string();
    assert!(msg.contains("is a folder, not a file"), "{msg}");
    assert!(!msg.contains("line 0"), "{msg}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn obstacles_csv_together_with_tables_is_an_error_naming_the_scenario_and_key() {
    let dir = temp_dir("both");
    write(&dir, "o.csv", "id,radius,t,x,y\n0,0.5,0,5,5\n");
    let one = tables(&[DiscObstacle {
        radius: 0.5,
        path: vec![[5.0, 5.0]],
    }]);
    for (name, obstacles) in [("tables", one.as_str()), ("empty", "obstacles = []\n")] {
        // `obstacles = []` must go before the tables of HEAD
        let text = match name {
            "empty" => format!("obstacles_csv = \"o.csv\"\n{obstacles}{HEAD}"),
            _ => format!("obstacles_csv = \"o.csv\"\n{HEAD}{obstacles}"),
        };
        let scenario = write(&dir, &format!("{name}.toml"), &text);
        let e = load(&scenario).unwrap_err();
        assert!(matches!(e, DiscreteError::Invalid { .. }), "{e}");
        let msg = e.to_string();
        assert!(
            msg.starts_with(&format!("{}: obstacles_csv: ", scenario.display())),
            "{msg}"
        );
        assert!(msg.contains("not both"), "{msg}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_bad_map_is_reported_before_a_bad_obstacles_csv() {
    // the CSV is read on a thread of its own; the order of the reports stays the file's
    let dir = temp_dir("order");
    write(&dir, "bad.csv", "nonsense\n");
    let text = format!("obstacles_csv = \"bad.csv\"\n{HEAD}")
        .replace("connectivity = 8", "connectivity = 6");
    let e = load(&write(&dir, "s.toml", &text)).unwrap_err();
    assert!(e.to_string().contains("map.connectivity"), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// The audit's `zero.toml` and `noline.toml`: `obstacles_csv = "/dev/zero"` aborted on an
/// allocation of 2 GiB, and so did a large file without a line end. Both are now the line cap's
/// I/O error naming the CSV and its line, as is a long line further down.
#[test]
fn an_endless_or_too_long_line_names_the_csv_and_the_line() {
    use cpnav_conformal::input::{LineTooLong, MAX_LINE_BYTES};
    let dir = temp_dir("long");
    let mut cases = vec![(
        dir.join("noline.csv"),
        "a".repeat(3 * MAX_LINE_BYTES).into_bytes(),
        1,
    )];
    let mut rows = String::from("id,radius,t,x,y\n");
    for t in 0..20_000 {
        writeln!(rows, "0,0.5,{t},5,5").unwrap();
    }
    // line 20_002, past the first chunks
    let long = format!("{rows}0,0.5,20000,5,{}\n", "5".repeat(MAX_LINE_BYTES));
    cases.push((dir.join("late.csv"), long.into_bytes(), 20_002));
    if Path::new("/dev/zero").exists() {
        cases.push((PathBuf::from("/dev/zero"), Vec::new(), 1));
    }
    for (csv, bytes, line) in cases {
        if !bytes.is_empty() {
            std::fs::write(&csv, bytes).unwrap();
        }
        let scenario = format!("obstacles_csv = {:?}\n{HEAD}", csv.display().to_string());
        let e = load(&write(&dir, "s.toml", &scenario)).unwrap_err();
        let DiscreteError::Io { file, source } = &e else {
            panic!("not an I/O error: {e}");
        };
        assert_eq!(file, &csv);
        let long = LineTooLong::of(source).unwrap_or_else(|| panic!("not the line cap: {e}"));
        assert_eq!(long.line, line, "{e}");
        assert!(
            e.to_string().starts_with(&format!(
                "{}: line {line} is longer than {MAX_LINE_BYTES} bytes",
                csv.display()
            )),
            "{e}"
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// A scenario's `obstacles_csv` may be a pipe: read once and parsed in memory (the parts'
/// seek failed with "Illegal seek", exit 1), the same problem as from a file.
#[cfg(unix)]
#[test]
fn a_scenario_s_obstacles_csv_may_be_a_fifo() {
    let dir = temp_dir("fifo");
    let text = "id,radius,t,x,y\n0,0.5,0,6,0\n0,0.5,1,6,1\n";
    write(&dir, "o.csv", text);
    let from_file = load(&write(
        &dir,
        "file.toml",
        &format!("obstacles_csv = \"o.csv\"\n{HEAD}"),
    ))
    .expect("from a file");
    let fifo = dir.join("o.fifo");
    let made = std::process::Command::new("mkfifo").arg(&fifo).status();
    if !made.is_ok_and(|s| s.success()) {
        return; // no mkfifo here
    }
    let scenario = write(
        &dir,
        "fifo.toml",
        &format!("obstacles_csv = \"o.fifo\"\n{HEAD}"),
    );
    let writer = {
        let fifo = fifo.clone();
        std::thread::spawn(move || std::fs::write(fifo, text).unwrap())
    };
    let from_fifo = load(&scenario).expect("from a pipe");
    writer.join().unwrap();
    assert_same_problem(&from_file, &from_fifo);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_start_inside_a_csv_obstacle_says_where_obstacles_i_is() {
    let dir = temp_dir("start-collision");
    // ids 9 then 7: obstacles[1] is id 7, the second id to appear, at the start [0, 4]
    let (e, msg) = csv_error(&dir, "start", "id,radius,t,x,y\n9,0.5,0,6,1\n7,0.5,0,0,4\n");
    assert!(matches!(e, DiscreteError::Invalid { .. }), "{e:?}");
    assert!(
        msg.contains("robot.start") && msg.contains("obstacles[1]"),
        "{msg}"
    );
    assert!(
        msg.contains("(obstacles[i] is the (i + 1)-th id to appear in obstacles_csv")
            && msg.contains("start.csv"),
        "{msg}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
