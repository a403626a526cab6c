//! End-to-end tests of `cpnav plan` (docs/interfaces.md): the JSON fields, the per-step
//! confidence and the union bound recomputed from the scenario, no-path, and bad input.

mod common;

use common::{cpnav, dataset};
use cpnav_conformal::ConfidenceForm;
use serde_json::Value;
use std::path::{Path, PathBuf};

fn example() -> PathBuf {
    dataset("scenarios/room-32-32-4.toml")
}

fn plan_json(scenario: &Path, planner: &str, extra: &[&str]) -> Value {
    let out = cpnav()
        .args(["plan"])
        .arg(scenario)
        .args(["--planner", planner, "--json"])
        .args(extra)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8(out.stdout).unwrap();
    assert_eq!(text.lines().count(), 1, "exactly one JSON object");
    serde_json::from_str(&text).unwrap()
}

/// Recomputes c(s, t) with a direct scan of obstacles and scores, from the scenario itself.
fn recompute(scenario: &Path, form: ConfidenceForm, x: usize, y: usize, t: usize) -> f64 {
    let p = cpnav_discrete::load_scenario(scenario, form).unwrap();
    let mut d = f64::INFINITY;
    for o in &p.obstacles {
        let c = o.path[t.min(o.path.len() - 1)];
        let dist = ((x as f64 - c[0]).powi(2) + (y as f64 - c[1]).powi(2)).sqrt();
        d = d.min(dist - o.radius);
    }
    d -= p.robot_radius;
    let col = p.scores.column(t);
    let count = col.iter().filter(|&&r| r <= d).count();
    let n = p.scores.samples();
    count as f64 / form.denominator(n) as f64
}

fn check_report(v: &Value, scenario: &Path, form: ConfidenceForm) {
    assert_eq!(v["status"], "found");
    let path = v["path"].as_array().unwrap();
    let k = v["arrival_time"].as_u64().unwrap() as usize;
    assert_eq!(path.len(), k + 1);
    let levels = [0.95, 0.9, 0.8];
    let c_min = v["min_confidence"].as_f64().unwrap();
    let mut bound = 0.0;
    let mut lowest = 1.0f64;
    for (t, step) in path.iter().enumerate() {
        assert_eq!(step["t"].as_u64().unwrap() as usize, t);
        let (x, y) = (
            step["x"].as_u64().unwrap() as usize,
            step["y"].as_u64().unwrap() as usize,
        );
        let c = step["confidence"].as_f64().unwrap();
        if t == 0 {
            assert!(step["level"].is_null());
            continue;
        }
        let want = recompute(scenario, form, x, y, t);
        assert!((c - want).abs() < 1e-12, "t = {t}: {c} vs {want}");
        let level = step["level"].as_f64().unwrap();
        let want_level = levels.iter().copied().find(|&l| l <= want).unwrap();
        assert_eq!(level, want_level);
        assert!(level >= c_min);
        bound += 1.0 - want;
        lowest = lowest.min(want);
    }
    let vb = v["violation_bound"].as_f64().unwrap();
    assert!((vb - bound.min(1.0)).abs() < 1e-9, "{vb} vs {bound}");
    assert!((v["lowest_confidence"].as_f64().unwrap() - lowest).abs() < 1e-12);
    for key in ["expanded", "generated", "field_ms", "search_ms"] {
        assert!(v["stats"][key].is_number(), "stats.{key}");
    }
}

#[test]
fn example_scenario_json_matches_a_recomputation() {
    let scenario = example();
    let sipp = plan_json(&scenario, "cp-sipp", &[]);
    assert_eq!(sipp["planner"], "cp-sipp");
    check_report(&sipp, &scenario, ConfidenceForm::FiniteSample);
    let st = plan_json(&scenario, "st-astar", &[]);
    assert_eq!(st["planner"], "st-astar");
    check_report(&st, &scenario, ConfidenceForm::FiniteSample);
    // gamma = 0: the same arrival time, and the cost is the arrival time
    assert_eq!(sipp["arrival_time"], st["arrival_time"]);
    assert_eq!(
        st["cost"].as_f64().unwrap(),
        st["arrival_time"].as_f64().unwrap()
    );
    // auto: the highest level has a plan here
    assert_eq!(sipp["min_confidence"], 0.95);
    let paper = plan_json(&scenario, "cp-sipp", &["--paper-confidence"]);
    check_report(&paper, &scenario, ConfidenceForm::Paper);
}

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

const SMALL: &str = r#"
[map]
rows = [".....", ".@@@.", "....."]
connectivity = 4
[robot]
start = [0, 0]
goal = [4, 2]
radius = 0.1
[time]
horizon = HORIZON
[conformal]
scores = [[0.1, 0.2], [0.2, 0.3], [0.3, 0.5], [0.15, 0.25], [0.05, 0.1], [0.12, 0.4], [0.2, 0.2], [0.3, 0.3], [0.1, 0.6]]
confidence_levels = [0.9, 0.8]
min_confidence = 0.8
gamma = GAMMA
goal_mode = "stay"
[[obstacles]]
radius = 0.3
path = [[2.0, 0.0], [2.0, 0.0], [2.0, 0.0], [2.0, 0.0], [2.0, 2.0]]
"#;

#[test]
fn inline_scenario_found_and_no_path() {
    let dir = tempfile::tempdir().unwrap();
    let ok = write(
        dir.path(),
        "ok.toml",
        &SMALL.replace("HORIZON", "12").replace("GAMMA", "0.5"),
    );
    for planner in ["st-astar", "cp-sipp"] {
        let v = plan_json(&ok, planner, &[]);
        assert_eq!(v["status"], "found", "{planner}");
        let path = v["path"].as_array().unwrap();
        let last = path.last().unwrap();
        assert_eq!((last["x"].as_u64(), last["y"].as_u64()), (Some(4), Some(2)));
    }
    // 6 moves are needed: a horizon of 5 has no plan, which is a normal outcome
    let short = write(
        dir.path(),
        "short.toml",
        &SMALL.replace("HORIZON", "5").replace("GAMMA", "0.0"),
    );
    for planner in ["st-astar", "cp-sipp"] {
        let v = plan_json(&short, planner, &[]);
        assert_eq!(v["status"], "no_path");
        assert!(v["path"].is_null() && v["arrival_time"].is_null());
    }
    // readable output without --json
    cpnav()
        .arg("plan")
        .arg(&ok)
        .args(["--planner", "cp-sipp"])
        .assert()
        .success();
}

fn expect_input_error(file: &Path, planner: &str, needles: &[&str]) {
    let out = cpnav()
        .arg("plan")
        .arg(file)
        .args(["--planner", planner, "--json"])
        .output()
        .unwrap();
    assert_eq!(
        out.status.code(),
        Some(2),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(out.stdout.is_empty());
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    for n in needles {
        assert!(err.contains(n), "{err:?} lacks {n:?}");
    }
}

#[test]
fn bad_input_exits_2_naming_file_and_key() {
    let dir = tempfile::tempdir().unwrap();
    let base = SMALL.replace("HORIZON", "12").replace("GAMMA", "0.0");
    let cases: Vec<(&str, String, Vec<&str>)> = vec![
        ("syntax.toml", base.replace("[time]", "[time"), vec!["syntax.toml", "line"]),
        ("goal.toml", base.replace("goal = [4, 2]", "goal = [9, 2]"), vec!["goal.toml", "robot.goal"]),
        ("wall.toml", base.replace("goal = [4, 2]", "goal = [2, 1]"), vec!["robot.goal", "passable"]),
        ("gamma.toml", base.replace("gamma = 0.0", "gamma = 1.5"), vec!["conformal.gamma"]),
        ("conn.toml", base.replace("connectivity = 4", "connectivity = 6"), vec!["map.connectivity"]),
        ("levels.toml", base.replace("[0.9, 0.8]", "[0.9, 1.8]"), vec!["conformal.confidence_levels"]),
        ("auto.toml", base.replace("min_confidence = 0.8", "min_confidence = \"best\""), vec!["conformal.min_confidence"]),
        ("collide.toml", base.replace("[[2.0, 0.0], [2.0, 0.0]", "[[0.0, 0.0], [2.0, 0.0]"), vec!["robot.start", "collides"]),
        ("unknown.toml", base.replace("radius = 0.1", "radius = 0.1\nspeed = 2"), vec!["unknown.toml", "speed"]),
        ("nan.toml", base.replace("[0.1, 0.2], [0.2, 0.3]", "[0.1, nan], [0.2, 0.3]"), vec!["nan.toml", "conformal.scores"]),
        ("nomap.toml", base.replace("rows = [\".....\", \".@@@.\", \".....\"]", "file = \"missing.map\""), vec!["missing.map"]),
        ("scores.toml", base.replace("scores = [[0.1, 0.2]", "scores = \"bad.csv\"\n#[[0.1, 0.2]").replace("], [0.2, 0.3], [0.3, 0.5], [0.15, 0.25], [0.05, 0.1], [0.12, 0.4], [0.2, 0.2], [0.3, 0.3], [0.1, 0.6]]", ""), vec!["bad.csv", "line 3", "column 2"]),
    ];
    write(dir.path(), "bad.csv", "h1,h2\n0.1,0.2\n0.3,x\n");
    for (name, text, needles) in &cases {
        let f = write(dir.path(), name, text);
        expect_input_error(&f, "cp-sipp", needles);
    }
    expect_input_error(
        &dir.path().join("absent.toml"),
        "st-astar",
        &["absent.toml"],
    );
    cpnav()
        .arg("plan")
        .arg(example())
        .args(["--planner", "dijkstra"])
        .assert()
        .code(2);
    // a negative budget names its option (clap read it as an unknown flag '-1')
    let out = cpnav()
        .arg("plan")
        .arg(example())
        .args(["--planner", "cp-sipp", "--max-states", "-1"])
        .assert()
        .code(2);
    let err = String::from_utf8_lossy(&out.get_output().stderr).to_string();
    assert!(
        err.starts_with("cpnav: invalid value '-1' for '--max-states"),
        "{err}"
    );
}

fn plan_stderr(scenario: &Path) -> String {
    let out = cpnav()
        .arg("plan")
        .arg(scenario)
        .args(["--planner", "cp-sipp", "--json"])
        .output()
        .unwrap();
    assert!(out.status.success());
    String::from_utf8(out.stderr).unwrap()
}

#[test]
fn a_plan_that_relies_on_times_past_the_calibrated_horizons_warns() {
    // the bundled example: 30 calibrated horizons, arrival at 52
    let e = plan_stderr(&example());
    assert!(
        e.contains("warning: the plan relies on times 31..=52, past horizon 30, the last"),
        "{e}"
    );
    // goal mode stay relies on every time up to the horizon T = 12, with 2 calibrated
    let dir = tempfile::tempdir().unwrap();
    let stay = SMALL.replace("HORIZON", "12").replace("GAMMA", "0.5");
    let e = plan_stderr(&write(dir.path(), "stay.toml", &stay));
    assert!(e.contains("times 3..=12, past horizon 2, the last"), "{e}");
    // 12 calibrated horizons cover it: no warning
    let rows: Vec<String> = (1..=9)
        .map(|j| {
            let row: Vec<String> = (1..=12)
                .map(|h| format!("{}", 0.01 * (j * h) as f64))
                .collect();
            format!("[{}]", row.join(", "))
        })
        .collect();
    let covered = stay.lines().map(|l| {
        if l.starts_with("scores = ") {
            format!("scores = [{}]", rows.join(", "))
        } else {
            l.to_string()
        }
    });
    let covered = covered.collect::<Vec<_>>().join("\n");
    let e = plan_stderr(&write(dir.path(), "covered.toml", &covered));
    assert!(!e.contains("warning"), "{e}");
}
