//! End-to-end tests of `cpnav plan` with `obstacles_csv`: the example scenario with its obstacles
//! moved to a CSV prints the same JSON (but the timings) as the `[[obstacles]]` original, and a
//! bad CSV exits 2 with one line naming the CSV file and line.

use cpnav_conformal::ConfidenceForm;
mod common;

use common::{cpnav, dataset};
use serde_json::Value;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

fn scenarios() -> PathBuf {
    dataset("scenarios")
}

/// The JSON of `cpnav plan` without the wall-clock fields.
fn plan_json(scenario: &Path, planner: &str) -> Value {
    let out = cpnav()
        .arg("plan")
        .arg(scenario)
        .args(["--planner", planner, "--json"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let mut v: Value = serde_json::from_slice(&out.stdout).unwrap();
    let stats = v["stats"].as_object_mut().unwrap();
    for timing in ["field_ms", "search_ms"] {
        assert!(stats.remove(timing).is_some_and(|t| t.as_f64().is_some()));
    }
    v
}

/// The example scenario with its obstacles in `dir/obstacles.csv` and absolute map and scores
/// paths (everything before its first `[[obstacles]]`).
fn csv_variant(dir: &Path) -> PathBuf {
    let original = scenarios().join("room-32-32-4.toml");
    let problem = cpnav_discrete::load_scenario(&original, ConfidenceForm::FiniteSample).unwrap();
    assert!(problem.obstacles.len() >= 2);
    let mut csv = String::from("id,radius,t,x,y\n");
    for (id, o) in problem.obstacles.iter().enumerate() {
        for (t, p) in o.path.iter().enumerate() {
            writeln!(csv, "{id},{},{t},{},{}", o.radius, p[0], p[1]).unwrap();
        }
    }
    std::fs::write(dir.join("obstacles.csv"), csv).unwrap();
    let text = std::fs::read_to_string(&original).unwrap();
    let head = &text[..text.find("[[obstacles]]").unwrap()];
    let absolute = |p: &str| scenarios().join(p).display().to_string();
    let head = head
        .replace(
            "\"../movingai/room-32-32-4.map\"",
            &format!("{:?}", absolute("../movingai/room-32-32-4.map")),
        )
        .replace(
            "\"room-32-32-4-scores.csv\"",
            &format!("{:?}", absolute("room-32-32-4-scores.csv")),
        );
    let scenario = dir.join("room-csv.toml");
    std::fs::write(
        &scenario,
        format!("obstacles_csv = \"obstacles.csv\"\n{head}"),
    )
    .unwrap();
    scenario
}

#[test]
fn the_csv_form_prints_the_same_plan_as_the_tables() {
    let dir = tempfile::tempdir().unwrap();
    let csv_scenario = csv_variant(dir.path());
    for planner in ["cp-sipp", "st-astar"] {
        let a = plan_json(&scenarios().join("room-32-32-4.toml"), planner);
        let b = plan_json(&csv_scenario, planner);
        assert_eq!(a["status"], "found", "{planner}");
        assert_eq!(a, b, "{planner}");
    }
}

#[test]
fn a_bad_obstacles_csv_exits_2_naming_the_csv_file_and_line() {
    let dir = tempfile::tempdir().unwrap();
    let scenario = csv_variant(dir.path());
    let csv = dir.path().join("obstacles.csv");
    let good = std::fs::read_to_string(&csv).unwrap();
    let cases = [
        (good.replacen("0,0.5,3,", "0,0.5,4,", 1), "line 5, column 3"),
        (good.replacen("\n1,0.5,0,", "\n1,0.5,0.5,", 1), "column 3"),
        (
            good.replacen("id,radius,t,x,y", "id,radius,t,y,x", 1),
            "line 1",
        ),
        (good.replacen("0,0.5,1,", "0,inf,1,", 1), "line 3, column 2"),
    ];
    for (text, place) in &cases {
        std::fs::write(&csv, text).unwrap();
        let out = cpnav()
            .arg("plan")
            .arg(&scenario)
            .args(["--planner", "cp-sipp", "--json"])
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{err}");
        assert!(out.stdout.is_empty());
        assert_eq!(err.trim().lines().count(), 1, "{err}");
        assert!(
            err.contains("obstacles.csv") && err.contains(place),
            "{err:?} lacks {place:?}"
        );
    }
    std::fs::remove_file(&csv).unwrap();
    let out = cpnav()
        .arg("plan")
        .arg(&scenario)
        .args(["--planner", "st-astar"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("obstacles.csv"));
}
