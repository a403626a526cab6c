//! End-to-end regression tests of the hardening issue, each named after the case it pins
//! down: panics, hangs, unbounded memory, nonsense accepted with exit 0, and messages that
//! mislead. (The malformed-input corpus is `corpus.rs`; library-level cases live in the
//! crates' own `tests/hardening.rs`.)

mod common;

use common::{cpnav, dataset, workspace_root};
use std::path::{Path, PathBuf};
use std::process::Stdio;

fn corpus(rel: &str) -> PathBuf {
    workspace_root().join("tests/corpus").join(rel)
}

/// Runs cpnav; returns (exit code, stdout, stderr).
fn run(args: &[&str]) -> (i32, String, String) {
    let out = cpnav().args(args).output().unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).to_string(),
        String::from_utf8_lossy(&out.stderr).to_string(),
    )
}

/// Asserts exit 2 with one stderr line containing every `needle`; returns the line.
fn bad_input(args: &[&str], needles: &[&str]) -> String {
    let (code, stdout, stderr) = run(args);
    assert_eq!(code, 2, "{args:?}: stderr {stderr:?}");
    assert!(stdout.is_empty(), "{stdout}");
    assert_eq!(stderr.lines().count(), 1, "{stderr:?}");
    for n in needles {
        assert!(stderr.contains(n), "{args:?}: {stderr:?} lacks {n:?}");
    }
    stderr
}

fn p(path: &Path) -> &str {
    path.to_str().unwrap()
}

/// `cpnav gate`'s options after the two files: 9 permutations, which cannot reject at 0.05
/// (a warning on stderr).
const GATE_OPTIONS: [&str; 8] = [
    "--block",
    "1",
    "--permutations",
    "9",
    "--seed",
    "0",
    "--level",
    "0.05",
];

/// One invocation of every command with a text summary on stdout.
fn text_commands(dir: &Path) -> Vec<Vec<String>> {
    let scores = corpus("good/scores.csv");
    let tracks = corpus("good/tracks.txt");
    let stream = dir.join("stream.csv");
    std::fs::write(&stream, "score,base\n1,2\n3,1\n").unwrap();
    let s = |x: &Path| x.display().to_string();
    let room = dataset("scenarios/room-32-32-4.toml");
    // the paper's RRT scenario, short enough for a debug build
    let paper = std::fs::read_to_string(dataset("scenarios/acp-rrt-paper.toml")).unwrap();
    let rrt = dir.join("rrt.toml");
    std::fs::write(
        &rrt,
        paper
            .replace("iterations = 1500", "iterations = 200")
            .replace("max_steps = 150", "max_steps = 5"),
    )
    .unwrap();
    [
        vec!["quantiles", "--scores", &s(&scores), "--miscoverage", "0.1"],
        vec![
            "coverage",
            "--calibration",
            &s(&scores),
            "--test",
            &s(&scores),
            "--miscoverage",
            "0.1",
        ],
        [
            vec!["gate", "--calibration", &s(&scores), "--new", &s(&scores)],
            GATE_OPTIONS.to_vec(),
        ]
        .concat(),
        vec![
            "acp",
            "--stream",
            &s(&stream),
            "--miscoverage",
            "0.1",
            "--step-size",
            "0.1",
        ],
        vec!["plan", &s(&room), "--planner", "cp-sipp"],
        vec!["rrt", &s(&rrt), "--no-timings"],
        vec!["plan", &s(&room), "--planner", "st-astar", "--json"],
        vec![
            "calibrate",
            "--tracks",
            &s(&tracks),
            "--predictor",
            "cv",
            "--out",
            &s(&dir.join("out.csv")),
        ],
        vec![
            "online",
            "--tracks",
            &s(&tracks),
            "--predictor",
            "cv",
            "--miscoverage",
            "0.1",
            "--method",
            "split",
            "--warmup",
            "10",
        ],
        vec!["predict-eval", "--tracks", &s(&tracks), "--predictor", "cv"],
        vec!["--help"],
    ]
    .into_iter()
    .map(|v| v.into_iter().map(str::to_string).collect())
    .collect()
}

#[test]
fn text_output_to_a_full_disk_is_exit_1_not_a_panic() {
    let dir = tempfile::tempdir().unwrap();
    for args in text_commands(dir.path()) {
        let full = std::fs::OpenOptions::new()
            .write(true)
            .open("/dev/full")
            .unwrap();
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_cpnav"))
            .args(&args)
            .stdout(full)
            .stderr(Stdio::piped())
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{args:?}: {stderr}");
        assert!(
            stderr
                .trim_end()
                .ends_with("cannot write to stdout: No space left on device (os error 28)")
                && !stderr.contains("panicked"),
            "{args:?}: {stderr}"
        );
    }
}

#[test]
fn a_scores_file_on_a_full_disk_names_the_os_error_once() {
    // a machine failure (exit 1) printed its message and then its source again
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_cpnav"))
        .args(["calibrate", "--tracks"])
        .arg(dataset("eth-ucy/biwi_eth.txt"))
        .args(["--predictor", "cv", "--out", "/dev/full"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(
        stderr.trim_end(),
        "cpnav: /dev/full: No space left on device (os error 28)"
    );
}

#[test]
fn a_warning_to_a_full_stderr_loses_nothing() {
    // 9 permutations cannot reject at 0.05: a warning on stderr, which panicked on a full
    // disk (exit 1, and the JSON was never printed)
    let scores = corpus("good/scores.csv");
    let full = std::fs::OpenOptions::new()
        .write(true)
        .open("/dev/full")
        .unwrap();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_cpnav"))
        .args(["gate", "--calibration"])
        .arg(&scores)
        .arg("--new")
        .arg(&scores)
        .args(GATE_OPTIONS)
        .arg("--json")
        .stderr(full)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(0));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("the JSON");
    assert_eq!(v["reject"], false);
}

#[test]
fn text_output_to_a_closed_pipe_is_exit_1_not_a_panic() {
    let dir = tempfile::tempdir().unwrap();
    for args in text_commands(dir.path()) {
        let (reader, writer) = std::io::pipe().unwrap();
        drop(reader); // `| head -1` that has already gone
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_cpnav"))
            .args(&args)
            .stdout(writer)
            .stderr(Stdio::piped())
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{args:?}: {stderr}");
        assert!(
            stderr.contains("Broken pipe") && !stderr.contains("panicked"),
            "{args:?}: {stderr}"
        );
    }
}

#[test]
fn calibrate_horizon_9223372036854775808_is_refused_not_a_capacity_overflow() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("o.csv");
    let tracks = corpus("good/tracks.txt");
    for h in ["9223372036854775808", "18446744073709551615", "10001"] {
        bad_input(
            &[
                "calibrate",
                "--tracks",
                p(&tracks),
                "--predictor",
                "cv",
                "--horizon",
                h,
                "--out",
                p(&out),
            ],
            &[&format!("--horizon {h}: must be in 1..=10000")],
        );
        bad_input(
            &[
                "predict-eval",
                "--tracks",
                p(&tracks),
                "--predictor",
                "cv",
                "--horizon",
                h,
            ],
            &[&format!("--horizon {h}")],
        );
    }
}

#[test]
fn gate_permutations_18446744073709551615_is_refused_not_a_hang() {
    let s = corpus("good/scores.csv");
    bad_input(
        &[
            "gate",
            "--calibration",
            p(&s),
            "--new",
            p(&s),
            "--block",
            "1",
            "--permutations",
            "18446744073709551615",
            "--seed",
            "1",
            "--level",
            "0.05",
        ],
        &["--permutations 18446744073709551615", "cap of 1000000"],
    );
}

#[test]
fn st_astar_horizon_10m_with_a_never_admissible_goal_stops_at_the_state_budget() {
    let dir = tempfile::tempdir().unwrap();
    let scenario = dir.path().join("never.toml");
    let row = format!("\"{}\"", ".".repeat(32));
    let rows = vec![row; 8].join(", ");
    std::fs::write(
        &scenario,
        format!(
            "[map]\nrows = [{rows}]\n[robot]\nstart = [0, 0]\ngoal = [31, 7]\n[time]\nhorizon = 10000000\n\
             [conformal]\nscores = [[0.1], [0.2], [0.3], [0.4], [0.5], [0.6], [0.7], [0.8], [0.9]]\n\
             confidence_levels = [0.9, 0.8]\nmin_confidence = 0.8\n\
             [[obstacles]]\nradius = 0.5\npath = [[31.0, 7.0]]\n"
        ),
    )
    .unwrap();
    // the default budget (4 M states, ~400 MB) is the same code path; a small one keeps the
    // debug test fast
    bad_input(
        &[
            "plan",
            p(&scenario),
            "--planner",
            "st-astar",
            "--max-states",
            "100000",
        ],
        &[
            "--max-states 100000",
            "st-astar stored 100000 search states",
            "--planner cp-sipp",
        ],
    );
    bad_input(
        &[
            "plan",
            p(&scenario),
            "--planner",
            "st-astar",
            "--max-states",
            "0",
        ],
        &["--max-states 0"],
    );
    let (code, stdout, stderr) = run(&["plan", p(&scenario), "--planner", "cp-sipp", "--json"]);
    assert_eq!(code, 0, "{stderr}");
    assert!(stdout.contains("\"status\":\"no_path\""), "{stdout}");
}

#[test]
fn quantiles_scores_dev_zero_is_refused_not_an_endless_line() {
    bad_input(
        &["quantiles", "--scores", "/dev/zero", "--miscoverage", "0.1"],
        &["/dev/zero: line 1 is longer than 1048576 bytes"],
    );
}

#[test]
fn a_start_or_path_point_with_three_coordinates_is_refused() {
    bad_input(
        &[
            "plan",
            p(&corpus("grid-scenario/start-three-coordinates.toml")),
            "--planner",
            "cp-sipp",
        ],
        &[
            "start-three-coordinates.toml: line 6",
            "3 coordinates, expected two",
        ],
    );
    bad_input(
        &[
            "plan",
            p(&corpus("grid-scenario/path-point-three-coordinates.toml")),
            "--planner",
            "st-astar",
        ],
        &[
            "path-point-three-coordinates.toml: line 22",
            "3 coordinates",
        ],
    );
}

#[test]
fn acp_stream_with_no_rows_is_refused_not_steps_0() {
    bad_input(
        &[
            "acp",
            "--stream",
            p(&corpus("stream-csv/header-only.csv")),
            "--miscoverage",
            "0.1",
            "--step-size",
            "0.1",
            "--json",
        ],
        &["header-only.csv: line 1: no rows"],
    );
}

#[test]
fn negative_scores_or_bases_in_acp_and_gate_are_refused() {
    bad_input(
        &[
            "acp",
            "--stream",
            p(&corpus("stream-csv/negative-score.csv")),
            "--miscoverage",
            "0.1",
            "--step-size",
            "0.1",
        ],
        &["negative-score.csv: line 3, column 1", "must be >= 0"],
    );
    bad_input(
        &[
            "acp",
            "--stream",
            p(&corpus("stream-csv/negative-base.csv")),
            "--miscoverage",
            "0.1",
            "--step-size",
            "0.1",
        ],
        &["negative-base.csv: line 3, column 2"],
    );
    let good = corpus("good/scores.csv");
    let neg = corpus("scores-csv/negative.csv");
    for (cal, new) in [(&neg, &good), (&good, &neg)] {
        let files = ["gate", "--calibration", p(cal), "--new", p(new)];
        bad_input(
            &[&files[..], &GATE_OPTIONS[..]].concat(),
            &["negative.csv: line 3, column 1", "a score must be >= 0"],
        );
    }
}

#[test]
fn movingai_type_hex_missing_type_and_unknown_characters_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let base = std::fs::read_to_string(corpus("good/scenario.toml")).unwrap();
    for (map, needle) in [
        (
            "type-hex.map",
            "line 1, column 6: map type \"hex\" is not supported",
        ),
        ("no-type-line.map", "no `type octile` line"),
        (
            "unknown-character.map",
            "line 6, column 2: '#' is not a map character",
        ),
        (
            "header-65535x65535.map",
            "exceeds the cap of 16777216 cells",
        ),
    ] {
        let s = dir.path().join(format!("{map}.toml"));
        let file = format!("file = {:?}", p(&corpus(&format!("movingai-map/{map}"))));
        std::fs::write(
            &s,
            base.replace("rows = [\".....\", \".@@@.\", \".....\"]", &file),
        )
        .unwrap();
        bad_input(&["plan", p(&s), "--planner", "cp-sipp"], &[map, needle]);
    }
}

#[test]
fn acp_step_size_0_names_the_step_size_option_not_a_parameter_option() {
    let stream = corpus("stream-csv/negative-score.csv");
    let e = bad_input(
        &[
            "acp",
            "--stream",
            p(&stream),
            "--miscoverage",
            "0.1",
            "--step-size",
            "0",
        ],
        &["--step-size 0: must be finite and > 0"],
    );
    assert!(!e.contains("--parameter"), "{e}");
    bad_input(
        &[
            "acp",
            "--stream",
            p(&stream),
            "--miscoverage",
            "0.1",
            "--step-size",
            "0.1",
            "--lambda-min",
            "-1",
        ],
        &["--lambda-min -1"],
    );
}

#[test]
fn overflowing_observe_names_the_option_not_0_observed_positions() {
    let dir = tempfile::tempdir().unwrap();
    let tracks = corpus("good/tracks.txt");
    let big = "18446744073709551615";
    for args in [
        vec![
            "calibrate",
            "--tracks",
            p(&tracks),
            "--predictor",
            "cv",
            "--observe",
            big,
            "--out",
            p(&dir.path().join("o.csv")),
        ],
        vec![
            "predict-eval",
            "--tracks",
            p(&tracks),
            "--predictor",
            "cv",
            "--observe",
            big,
        ],
        vec![
            "online",
            "--tracks",
            p(&tracks),
            "--predictor",
            "cv",
            "--observe",
            big,
            "--miscoverage",
            "0.1",
            "--method",
            "split",
        ],
    ] {
        let e = bad_input(
            &args,
            &["--observe 18446744073709551615: must be in 1..=10000"],
        );
        assert!(!e.contains("0 observed"), "{e}");
    }
}

#[test]
fn miscoverage_1e_300_says_too_many_decimal_places_not_not_a_decimal_number() {
    let e = bad_input(
        &[
            "quantiles",
            "--scores",
            p(&corpus("good/scores.csv")),
            "--miscoverage",
            "1e-300",
        ],
        &["--miscoverage 1e-300", "more than 18 decimal places"],
    );
    assert!(!e.contains("not a decimal number"), "{e}");
}

#[test]
fn scores_5_in_a_plan_scenario_names_the_key_not_a_serde_internal() {
    let e = bad_input(
        &[
            "plan",
            p(&corpus("grid-scenario/scores-5.toml")),
            "--planner",
            "cp-sipp",
        ],
        &[
            "scores-5.toml: line 14",
            "expected a scores file name (a string) or inline rows",
        ],
    );
    assert!(!e.contains("untagged") && !e.contains("RawScores"), "{e}");
}

#[test]
fn a_predictor_producing_non_finite_positions_names_the_tracks_and_the_model() {
    let dir = tempfile::tempdir().unwrap();
    let tracks = corpus("good/tracks.txt");
    let model = corpus("safetensors/huge-weights.safetensors");
    let name = format!("lstm:{}", p(&model));
    for args in [
        vec!["predict-eval", "--tracks", p(&tracks), "--predictor", &name],
        vec![
            "calibrate",
            "--tracks",
            p(&tracks),
            "--predictor",
            &name,
            "--out",
            p(&dir.path().join("o.csv")),
        ],
        vec![
            "online",
            "--tracks",
            p(&tracks),
            "--predictor",
            &name,
            "--miscoverage",
            "0.1",
            "--method",
            "split",
            "--warmup",
            "10",
        ],
    ] {
        bad_input(
            &args,
            &[
                "huge-weights.safetensors",
                "tracks.txt",
                "predicted position",
                "is not finite",
            ],
        );
    }
}

#[test]
fn html_passed_as_urdf_says_not_a_urdf_not_no_root_link() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(dataset("scenarios/acp-rrt-urdf.toml")).unwrap();
    let s = dir.path().join("html.toml");
    let urdf = format!("urdf = {:?}", p(&corpus("urdf/html.urdf")));
    std::fs::write(
        &s,
        text.replace("urdf = \"../robots/small-diff-drive.urdf\"", &urdf),
    )
    .unwrap();
    let e = bad_input(
        &["rrt", p(&s)],
        &["html.urdf", "the root element is <html>, not <robot>"],
    );
    assert!(!e.contains("root link"), "{e}");
}

#[test]
fn bare_cpnav_prints_the_help_laid_out_on_stderr_with_exit_2() {
    let (code, stdout, stderr) = run(&[]);
    assert_eq!(code, 2);
    assert!(stdout.is_empty());
    assert!(stderr.lines().count() > 10, "{stderr}");
    assert!(
        stderr.lines().any(|l| l.trim_start().starts_with("plan ")),
        "{stderr}"
    );
    assert!(stderr.contains("Usage: cpnav <COMMAND>"), "{stderr}");
}
