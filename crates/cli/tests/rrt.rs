//! `cpnav rrt` end to end: JSON contract, byte-identical reruns, bad input exits 2.

mod common;

use common::{cpnav, dataset};
use std::path::{Path, PathBuf};

fn paper() -> PathBuf {
    dataset("scenarios/acp-rrt-paper.toml")
}

/// The paper scenario with a small budget, written next to a copy so relative paths hold.
fn small_scenario(dir: &Path, edit: impl Fn(String) -> String) -> PathBuf {
    let text = std::fs::read_to_string(paper()).expect("paper scenario");
    let text = text
        .replace("iterations = 1500", "iterations = 300")
        .replace("max_steps = 150", "max_steps = 60");
    let path = dir.join("scenario.toml");
    std::fs::write(&path, edit(text)).expect("write");
    path
}

/// A change to the scenario text.
type Edit = Box<dyn Fn(String) -> String>;

#[test]
fn json_report_has_the_documented_fields() {
    let dir = tempfile::tempdir().expect("tmp");
    let path = small_scenario(dir.path(), |t| t);
    for planner in ["acp-rrt", "rrt"] {
        let out = cpnav()
            .args([
                "rrt",
                path.to_str().expect("utf8"),
                "--planner",
                planner,
                "--seed",
                "4",
                "--json",
            ])
            .output()
            .expect("run");
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let text = String::from_utf8(out.stdout).expect("utf8");
        assert_eq!(text.trim_end().lines().count(), 1, "exactly one JSON line");
        let v: serde_json::Value = serde_json::from_str(&text).expect("json");
        for key in [
            "reached",
            "steps",
            "collisions",
            "min_clearance",
            "avg_node_confidence",
            "next_step_confidence",
            "miscoverage",
            "gate",
            "replan_time",
            "log",
        ] {
            assert!(v.get(key).is_some(), "{planner}: missing {key}");
        }
        assert_eq!(v["planner"], planner);
        let steps = v["steps"].as_u64().expect("steps") as usize;
        assert_eq!(
            v["next_step_confidence"].as_array().expect("array").len(),
            steps
        );
        let used = &v["miscoverage"]["used"];
        assert_eq!(used["realized"].as_array().expect("array").len(), 50);
        assert!(v["replan_time"]["median_ms"].as_f64().expect("ms") >= 0.0);
        // values: the log agrees with the summary
        let log = v["log"].as_array().expect("log");
        assert_eq!(log.len(), steps);
        let collisions = log.iter().filter(|s| s["collision"] == true).count();
        assert_eq!(v["collisions"].as_u64(), Some(collisions as u64));
        assert_eq!(
            v["success"],
            v["reached"].as_bool() == Some(true) && collisions == 0
        );
        let g = &v["guarantees"];
        let total: u64 = g
            .as_object()
            .expect("counts")
            .values()
            .map(|x| x.as_u64().unwrap())
            .sum();
        assert_eq!(total as usize, steps);
        // the used regions' misses per horizon are a rate of the scored predictions
        for (r, (m, n)) in used["realized"].as_array().unwrap().iter().zip(
            used["misses"]
                .as_array()
                .unwrap()
                .iter()
                .zip(used["scored"].as_array().unwrap()),
        ) {
            let (m, n) = (m.as_f64().unwrap(), n.as_f64().unwrap());
            if n > 0.0 {
                assert!((r.as_f64().unwrap() - m / n).abs() < 1e-12);
            }
        }
        if planner == "acp-rrt" {
            // seed 4 of the paper scenario: the gate rejects at the end of its batch of 8
            assert_eq!(v["gate"]["switched_at"], 8);
            assert_eq!(v["gate"]["tests"], 1);
            assert_eq!(v["reached"], true);
            assert_eq!(v["collisions"], 0);
        } else {
            assert!(v["gate"]["switched_at"].is_null());
            // the baseline plans on the raw predictions: its used regions have radius 0
            assert!(used["pooled"].as_f64().unwrap() > 0.9);
        }
    }
}

#[test]
fn same_seed_gives_the_same_bytes() {
    let dir = tempfile::tempdir().expect("tmp");
    let path = small_scenario(dir.path(), |t| t);
    let run = |seed: &str| {
        cpnav()
            .args([
                "rrt",
                path.to_str().expect("utf8"),
                "--seed",
                seed,
                "--json",
                "--no-timings",
            ])
            .output()
            .expect("run")
            .stdout
    };
    let (a, b, c) = (run("9"), run("9"), run("10"));
    assert!(!a.is_empty());
    assert_eq!(a, b, "same seed, different bytes");
    assert_ne!(a, c, "different seeds, same bytes");
}

#[test]
fn bad_input_exits_2_with_one_line_naming_the_fault() {
    let dir = tempfile::tempdir().expect("tmp");
    let cases: Vec<(Edit, &str)> = vec![
        (
            Box::new(|t| t.replace("v_max = 0.5", "v_max = -1.0")),
            "robot.v_max",
        ),
        (
            Box::new(|t| t.replace("horizon = 50", "horizon = 0")),
            "planner.horizon",
        ),
        (
            Box::new(|t| t.replace("miscoverage = 0.1", "miscoverage = 1.5")),
            "conformal.miscoverage",
        ),
        (
            Box::new(|t| t.replace("start = 0.95", "start = nan")),
            "confidence.start",
        ),
        (
            Box::new(|t| t.replace("start = [1.0, 10.0]", "start = [4.0, 15.0]")),
            "robot.start",
        ),
        (
            Box::new(|t| t.replace("[goal]", "[goal]\nbogus = 1")),
            "bogus",
        ),
        (Box::new(|t| t.replace("warmup = 8", "warmup = 0")), "gate"),
        (
            Box::new(|t| t.replace("warmup = 8", "warmup = 1")),
            "gate.warmup = 1: must be in 2..=",
        ),
        (
            Box::new(|t| t.replace("radius = 0.8\nmotion", "radius = -0.8\nmotion")),
            "obstacle[0].radius",
        ),
        (
            Box::new(|t| {
                t.replace(
                    "points = [[11.5, 5.0], [13.0, 4.2], [12.5, 6.5]]",
                    "points = [[1.0, 1.0], [2.0, 2.0], [3.0, 3.0]]",
                )
            }),
            "statics[2]",
        ),
        (
            Box::new(|t| {
                t + "\n[[obstacle]]\nradius = 0.5\nmotion = \"replay\"\ntracks = \"missing.txt\"\nped = 1\nframe_start = 0\n"
            }),
            "missing.txt",
        ),
        (Box::new(|t| t.replace("[world]", "[world\n")), "line"),
    ];
    for (i, (edit, needle)) in cases.iter().enumerate() {
        let sub = dir.path().join(format!("case{i}"));
        std::fs::create_dir_all(&sub).expect("dir");
        let path = small_scenario(&sub, edit);
        let out = cpnav()
            .args(["rrt", path.to_str().expect("utf8"), "--json"])
            .output()
            .expect("run");
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "case {i} ({needle}): {err}");
        assert!(out.stdout.is_empty(), "case {i}: stdout not empty");
        let last = err.trim_end().lines().last().unwrap_or("");
        assert!(
            last.contains(needle),
            "case {i}: {last:?} does not name {needle}"
        );
        assert!(
            last.contains("scenario.toml") || last.contains("missing.txt"),
            "case {i}: {last:?}"
        );
    }
    // a missing file and an unknown planner
    let out = cpnav()
        .args(["rrt", "/nonexistent.toml"])
        .output()
        .expect("run");
    assert_eq!(out.status.code(), Some(2));
    let path = small_scenario(dir.path(), |t| t);
    let out = cpnav()
        .args(["rrt", path.to_str().expect("utf8"), "--planner", "rrt-star"])
        .output()
        .expect("run");
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--planner"));
}

#[test]
fn the_predictor_flag_also_simulates_the_calibration() {
    // --predictor linear on the paper scenario (whose calibration is simulated) runs exactly
    // as the same scenario with `[predictor] name = "linear"`: the radii come from the
    // replacement's own errors, not from constant velocity's
    let dir = tempfile::tempdir().expect("tmp");
    let plain = small_scenario(dir.path(), |t| t);
    let sub = dir.path().join("linear");
    std::fs::create_dir(&sub).expect("dir");
    let named = small_scenario(&sub, |t| t + "\n[predictor]\nname = \"linear\"\n");
    let run = |path: &Path, extra: &[&str]| {
        cpnav()
            .arg("rrt")
            .arg(path)
            .args([
                "--planner",
                "acp-rrt",
                "--seed",
                "2",
                "--json",
                "--no-timings",
            ])
            .args(extra)
            .assert()
            .success()
            .get_output()
            .stdout
            .clone()
    };
    let flag = run(&plain, &["--predictor", "linear"]);
    assert_eq!(flag, run(&named, &[]));
    assert_ne!(flag, run(&plain, &[]));
}

#[test]
fn a_model_file_in_the_scenario_is_relative_to_the_scenario() {
    let dir = tempfile::tempdir().expect("tmp");
    let sub = dir.path().join("with-model");
    std::fs::create_dir(&sub).expect("dir");
    let model =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../predict/models/lstm-eth.safetensors");
    std::fs::copy(&model, sub.join("m.safetensors")).expect("copy the shipped model");
    let path = small_scenario(&sub, |t| {
        t + "\n[predictor]\nname = \"lstm:m.safetensors\"\n"
    });
    // run from another folder: the model is found beside the scenario
    let out = cpnav()
        .current_dir(dir.path())
        .arg("rrt")
        .arg(&path)
        .args(["--planner", "acp-rrt", "--seed", "1", "--json", "--no-log"])
        .assert()
        .success()
        .get_output()
        .clone();
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
    assert!(
        v["predictor"].as_str().unwrap().ends_with("m.safetensors"),
        "{}",
        v["predictor"]
    );
}
