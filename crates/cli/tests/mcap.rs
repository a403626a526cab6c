//! `cpnav plan --mcap` and `cpnav rrt --mcap` end to end: the files are read back with the
//! `mcap` crate (channels, schemas, message counts, log times), stdout is the same as without
//! the option, and a bad `--mcap` path exits 2 with one line before any work (for
//! `cpnav crowd` too, whose log is tested in `crowd.rs`).

mod common;
#[path = "common/with_mcap.rs"]
mod with_mcap;

use common::{cpnav, dataset};
use std::collections::BTreeMap;
use std::path::Path;
use with_mcap::stdout_with_and_without_mcap;

/// Per topic: (schema name, message encoding, message count, log times in order).
type Channels = BTreeMap<String, (String, String, usize, Vec<u64>)>;

fn read_back(path: &Path) -> Channels {
    let read = cpnav_viz::mcap::read_channels(path).expect("a valid MCAP file, summary agreeing");
    assert!(read.has_summary, "cpnav writes a summary section");
    let mut out = Channels::new();
    for c in read.channels {
        assert_eq!(c.schema_encoding, "jsonschema", "{}", c.topic);
        let n = c.log_times.len();
        out.insert(c.topic, (c.schema, c.message_encoding, n, c.log_times));
    }
    out
}

#[test]
fn plan_mcap_has_a_message_per_step_on_every_scene_channel() {
    let dir = tempfile::tempdir().expect("tmp");
    let file = dir.path().join("plan.mcap");
    let scenario = dataset("scenarios/room-32-32-4.toml");
    let args = [
        "plan",
        scenario.to_str().expect("utf8"),
        "--planner",
        "cp-sipp",
        "--json",
        "--no-timings",
    ];
    let stdout = stdout_with_and_without_mcap(&args, &file);
    let v: serde_json::Value = serde_json::from_slice(&stdout).expect("json");
    let steps = v["path"].as_array().map(Vec::len).expect("a path");
    let channels = read_back(&file);
    let topics: Vec<&str> = channels.keys().map(String::as_str).collect();
    assert_eq!(
        topics,
        ["/map", "/metrics", "/obstacles", "/path", "/robot"]
    );
    for (topic, (schema, encoding, count, times)) in &channels {
        assert_eq!(encoding, "json", "{topic}");
        let want_schema = if topic == "/metrics" {
            "cpnav.PlanMetrics"
        } else {
            "foxglove.SceneUpdate"
        };
        assert_eq!(schema, want_schema, "{topic}");
        let want = if topic == "/map" { 1 } else { steps };
        assert_eq!(*count, want, "{topic}");
        // one log second per grid step
        for (t, &time) in times.iter().enumerate() {
            assert_eq!(time, t as u64 * 1_000_000_000, "{topic} message {t}");
        }
    }
}

#[test]
fn rrt_mcap_has_tree_predictions_and_metrics_per_step() {
    let dir = tempfile::tempdir().expect("tmp");
    let text = std::fs::read_to_string(dataset("scenarios/acp-rrt-paper.toml")).expect("paper");
    let text = text
        .replace("iterations = 1500", "iterations = 300")
        .replace("max_steps = 150", "max_steps = 40");
    let scenario = dir.path().join("scenario.toml");
    std::fs::write(&scenario, text).expect("write");
    let file = dir.path().join("rrt.mcap");
    let args = [
        "rrt",
        scenario.to_str().expect("utf8"),
        "--seed",
        "3",
        "--json",
        "--no-timings",
    ];
    let stdout = stdout_with_and_without_mcap(&args, &file);
    let v: serde_json::Value = serde_json::from_slice(&stdout).expect("json");
    let steps = v["log"].as_array().map(Vec::len).expect("a log");
    assert!(steps > 0);
    let channels = read_back(&file);
    let topics: Vec<&str> = channels.keys().map(String::as_str).collect();
    assert_eq!(
        topics,
        [
            "/map",
            "/metrics",
            "/obstacles",
            "/path",
            "/predictions",
            "/robot",
            "/tree"
        ]
    );
    for (topic, (schema, _, count, times)) in &channels {
        let want = if topic == "/map" { 1 } else { steps };
        assert_eq!(*count, want, "{topic}");
        if topic == "/metrics" {
            assert_eq!(schema, "cpnav.ClosedLoopMetrics");
        } else {
            assert_eq!(schema, "foxglove.SceneUpdate", "{topic}");
        }
        // 0.4 log seconds per step, in step order
        if topic != "/map" {
            for (i, &time) in times.iter().enumerate() {
                assert_eq!(time, i as u64 * 400_000_000, "{topic} message {i}");
            }
        }
    }
}

#[test]
fn bad_mcap_path_exits_2_with_one_line_before_planning() {
    let dir = tempfile::tempdir().expect("tmp");
    let scenario = dataset("scenarios/room-32-32-4.toml");
    let missing = dir.path().join("no-such-folder/plan.mcap");
    // an existing file that is no MCAP log (a copy of the scenario: an input) is kept
    let input = dir.path().join("scenario.toml");
    std::fs::copy(&scenario, &input).expect("copy");
    // a device: the writer seeks back to finish the log (it overflowed on /dev/null)
    // and a pipe with no reader blocked the run for good
    let device = Path::new("/dev/null");
    let fifo = dir.path().join("pipe.mcap");
    let made = std::process::Command::new("mkfifo")
        .arg(&fifo)
        .status()
        .expect("mkfifo");
    assert!(made.success());
    // a loop of symbolic links, and a link to a file in a missing folder
    let (a, b) = (dir.path().join("a.mcap"), dir.path().join("b.mcap"));
    std::os::unix::fs::symlink(&b, &a).expect("link");
    std::os::unix::fs::symlink(&a, &b).expect("link");
    let dangling = dir.path().join("dangling.mcap");
    std::os::unix::fs::symlink("gone/plan.mcap", &dangling).expect("link");
    // a link to a name ending in / can only be a folder (the run failed at its end)
    let slash = dir.path().join("slash.mcap");
    std::os::unix::fs::symlink("new.mcap/", &slash).expect("link");
    let dot = dir.path().join("gone/.");
    let cases: [(&Path, &str); 9] = [
        (&missing, "does not exist"),
        (dir.path(), "is a folder"),
        (&input, "not an MCAP log"),
        (device, "not a regular file"),
        (&fifo, "not a regular file"),
        (&a, "symbolic links"),
        (&dangling, "does not exist"),
        (&slash, "ends in /"),
        (&dot, "ends in /"),
    ];
    for (path, why) in cases {
        for command in [
            vec![
                "plan",
                scenario.to_str().expect("utf8"),
                "--planner",
                "cp-sipp",
            ],
            vec!["rrt", "no-such-scenario.toml"],
            vec![
                "crowd",
                "--scene",
                "eth",
                "--planner",
                "rrt",
                "--predictor",
                "cv",
            ],
        ] {
            let out = cpnav()
                .args(&command)
                .arg("--mcap")
                .arg(path)
                .output()
                .expect("run");
            assert_eq!(out.status.code(), Some(2), "{command:?} {}", path.display());
            let err = String::from_utf8_lossy(&out.stderr);
            assert_eq!(err.trim_end().lines().count(), 1, "one line: {err}");
            assert!(err.contains("--mcap") && err.contains(why), "{err}");
            assert!(out.stdout.is_empty());
        }
    }
    assert!(!missing.exists());
    assert_eq!(
        std::fs::read(&input).expect("kept"),
        std::fs::read(&scenario).expect("scenario")
    );
}

#[test]
fn an_earlier_mcap_log_is_overwritten() {
    let dir = tempfile::tempdir().expect("tmp");
    let file = dir.path().join("plan.mcap");
    let scenario = dataset("scenarios/room-32-32-4.toml");
    for _ in 0..2 {
        let out = cpnav()
            .arg("plan")
            .arg(&scenario)
            .args(["--planner", "cp-sipp", "--json", "--mcap"])
            .arg(&file)
            .output()
            .expect("run");
        assert_eq!(out.status.code(), Some(0));
        assert!(std::fs::read(&file).expect("log").starts_with(b"\x89MCAP"));
    }
}

#[test]
fn an_empty_file_is_overwritten_and_a_run_of_no_step_writes_no_log() {
    let dir = tempfile::tempdir().expect("tmp");
    // an empty file (as `mktemp` makes) has nothing to lose: it is overwritten
    let file = dir.path().join("empty.mcap");
    std::fs::write(&file, b"").expect("write");
    let out = cpnav()
        .arg("plan")
        .arg(dataset("scenarios/room-32-32-4.toml"))
        .args(["--planner", "cp-sipp", "--json", "--mcap"])
        .arg(&file)
        .output()
        .expect("run");
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(std::fs::read(&file).expect("log").starts_with(b"\x89MCAP"));

    // a start inside the goal: a run of no step, reported as without --mcap, no log
    let text = std::fs::read_to_string(dataset("scenarios/acp-rrt-paper.toml")).expect("paper");
    let text = text.replacen("start = [1.0, 10.0]", "start = [19.0, 10.0]", 1);
    let scenario = dir.path().join("in-goal.toml");
    std::fs::write(&scenario, text).expect("write");
    let log = dir.path().join("none.mcap");
    let run = |mcap: bool| {
        let mut c = cpnav();
        c.arg("rrt").arg(&scenario).args(["--json", "--no-timings"]);
        if mcap {
            c.arg("--mcap").arg(&log);
        }
        c.output().expect("run")
    };
    let (with, without) = (run(true), run(false));
    assert_eq!(
        with.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&with.stderr)
    );
    assert_eq!(with.stdout, without.stdout);
    let v: serde_json::Value = serde_json::from_slice(&with.stdout).expect("json");
    assert_eq!(v["steps"], 0, "{v}");
    assert!(String::from_utf8_lossy(&with.stderr).contains("no MCAP log written"));
    assert!(!log.exists());
}
