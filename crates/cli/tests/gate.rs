//! End-to-end tests of `cpnav gate` (the exchangeability gate of `docs/interfaces.md`).

#[expect(
    dead_code,
    reason = "these tests use no bundled data: `workspace_root` and `dataset` are unused here"
)]
mod common;

use assert_cmd::Command;
use common::cpnav;
use cpnav_exchangeability::BlockPermutationTest;
use std::path::{Path, PathBuf};

/// Writes `text` to `name` in `dir` and returns the path.
fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, text).expect("write temp file");
    path
}

fn scores_csv(scores: &[f64]) -> String {
    let mut s = String::from("score\n");
    for x in scores {
        s.push_str(&format!("{x}\n"));
    }
    s
}

/// Deterministic, well-mixed scores in [0, 1) (a Weyl sequence).
fn weyl(len: usize, start: usize, shift: f64) -> Vec<f64> {
    (start..start + len)
        .map(|k| shift + (k as f64 * 0.618_033_988_749_895).fract())
        .collect()
}

fn json_of(out: &[u8]) -> serde_json::Value {
    let text = std::str::from_utf8(out).expect("utf-8");
    assert_eq!(
        text.trim().lines().count(),
        1,
        "exactly one JSON line: {text}"
    );
    serde_json::from_str(text).expect("JSON")
}

fn gate(cal: &Path, new: &Path, extra: &[&str]) -> Command {
    let mut cmd = cpnav();
    cmd.arg("gate")
        .arg("--calibration")
        .arg(cal)
        .arg("--new")
        .arg(new);
    cmd.args(extra);
    cmd
}

const OPTS: &[&str] = &[
    "--block",
    "5",
    "--permutations",
    "499",
    "--seed",
    "17",
    "--level",
    "0.05",
    "--json",
];

#[test]
fn json_matches_the_library_exactly() {
    let dir = tempfile::tempdir().unwrap();
    let (c, n) = (weyl(120, 0, 0.0), weyl(80, 1000, 0.05));
    let cal = write(dir.path(), "cal.csv", &scores_csv(&c));
    let new = write(dir.path(), "new.csv", &scores_csv(&n));
    let out = gate(&cal, &new, OPTS)
        .assert()
        .success()
        .get_output()
        .clone();
    let v = json_of(&out.stdout);
    let keys: Vec<&str> = v.as_object().unwrap().keys().map(String::as_str).collect();
    assert_eq!(keys.len(), 5, "{v}");
    for k in ["ks", "p_value", "reject", "n_calibration", "n_new"] {
        assert!(v.get(k).is_some(), "missing {k}: {v}");
    }
    let want = BlockPermutationTest::new(5, 499, 17)
        .unwrap()
        .run(&c, &n)
        .unwrap();
    assert_eq!(v["ks"].as_f64().unwrap().to_bits(), want.ks.to_bits());
    assert_eq!(
        v["p_value"].as_f64().unwrap().to_bits(),
        want.p_value.to_bits()
    );
    assert_eq!(v["reject"].as_bool().unwrap(), want.p_value < 0.05);
    assert_eq!(v["n_calibration"], 120);
    assert_eq!(v["n_new"], 80);
    // same seed, same output, byte for byte
    let again = gate(&cal, &new, OPTS)
        .assert()
        .success()
        .get_output()
        .clone();
    assert_eq!(out.stdout, again.stdout);
}

#[test]
fn shifted_scores_are_rejected_and_comments_are_allowed() {
    let dir = tempfile::tempdir().unwrap();
    let cal = write(
        dir.path(),
        "cal.csv",
        &format!("# calibration scores\n{}", scores_csv(&weyl(200, 0, 0.0))),
    );
    let mut text = scores_csv(&weyl(100, 500, 0.5));
    text.push_str("# trailing comment\n");
    let new = write(dir.path(), "new.csv", &text);
    let v = json_of(
        &gate(&cal, &new, OPTS)
            .assert()
            .success()
            .get_output()
            .stdout,
    );
    assert_eq!(v["reject"], true, "{v}");
    assert_eq!(v["p_value"].as_f64().unwrap(), 1.0 / 500.0);
    assert_eq!(v["n_calibration"], 200);
    // `reject` is p < level, strictly: p = 1/500 = 0.002 is not rejected at level 0.002
    for (level, reject) in [("0.002", false), ("0.0021", true)] {
        let opts = [
            "--block",
            "5",
            "--permutations",
            "499",
            "--seed",
            "17",
            "--level",
            level,
            "--json",
        ];
        let v = json_of(
            &gate(&cal, &new, &opts)
                .assert()
                .success()
                .get_output()
                .stdout,
        );
        assert_eq!(v["reject"], reject, "level {level}: {v}");
    }
    // the same distribution (disjoint stretches of one Weyl sequence) is not rejected
    let same = write(dir.path(), "same.csv", &scores_csv(&weyl(100, 700, 0.0)));
    let v = json_of(
        &gate(&cal, &same, OPTS)
            .assert()
            .success()
            .get_output()
            .stdout,
    );
    assert_eq!(v["reject"], false, "{v}");
}

#[test]
fn hand_checked_ks_with_ties() {
    // x = 1: F_cal = 2/3, F_new = 1/3; x = 2: 1 - 1  =>  D = 1/3
    let dir = tempfile::tempdir().unwrap();
    let cal = write(dir.path(), "cal.csv", "r\n1\n1\n2\n");
    let new = write(dir.path(), "new.csv", "r\n1\n2\n2\n");
    let v = json_of(
        &gate(&cal, &new, OPTS)
            .assert()
            .success()
            .get_output()
            .stdout,
    );
    assert_eq!(v["ks"].as_f64().unwrap(), 1.0 / 3.0);
}

#[test]
fn readable_summary_without_json() {
    let dir = tempfile::tempdir().unwrap();
    let cal = write(dir.path(), "cal.csv", &scores_csv(&weyl(50, 0, 0.0)));
    let new = write(dir.path(), "new.csv", &scores_csv(&weyl(30, 100, 0.6)));
    let out = gate(
        &cal,
        &new,
        &[
            "--block",
            "1",
            "--permutations",
            "99",
            "--seed",
            "1",
            "--level",
            "0.1",
        ],
    )
    .assert()
    .success()
    .get_output()
    .clone();
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(text.contains("KS distance D ="), "{text}");
    assert!(text.contains("reject at level 0.1"), "{text}");
}

#[test]
fn help_lists_the_options() {
    let out = cpnav()
        .args(["gate", "--help"])
        .assert()
        .success()
        .get_output()
        .clone();
    let text = String::from_utf8(out.stdout).unwrap();
    for opt in [
        "--calibration",
        "--new",
        "--block",
        "--permutations",
        "--seed",
        "--level",
        "--json",
    ] {
        assert!(text.contains(opt), "{opt} missing from help: {text}");
    }
}

/// Runs a failing case: exit 2, nothing on stdout, one stderr line containing every `needle`.
fn fails_with(cmd: &mut Command, needles: &[&str]) {
    let out = cmd.assert().code(2).get_output().clone();
    assert!(out.stdout.is_empty(), "stdout: {:?}", out.stdout);
    let err = String::from_utf8(out.stderr).unwrap();
    assert_eq!(err.trim().lines().count(), 1, "one line: {err}");
    for needle in needles {
        assert!(err.contains(needle), "{needle:?} not in {err:?}");
    }
}

#[test]
fn bad_values_exit_2_naming_file_and_line() {
    let dir = tempfile::tempdir().unwrap();
    let good = write(dir.path(), "good.csv", "score\n0.1\n0.2\n0.3\n");
    let cases = [
        ("word.csv", "score\n0.1\nabc\n0.3\n", "line 3"),
        ("nan.csv", "score\n0.1\n0.2\nNaN\n", "line 4"),
        ("inf.csv", "# header next\nscore\ninf\n", "line 3"),
        ("neginf.csv", "score\n-inf\n", "line 2"),
        ("empty.csv", "", "empty.csv"),
        ("header_only.csv", "score\n", "no scores"),
        ("two_cols.csv", "a,b\n1,2\n", "one column"),
        ("ragged.csv", "score\n1\n2,3\n", "line 3"),
    ];
    for (name, text, needle) in cases {
        let bad = write(dir.path(), name, text);
        // as the new file and as the calibration file
        fails_with(&mut gate(&good, &bad, OPTS), &[name, needle]);
        fails_with(&mut gate(&bad, &good, OPTS), &[name, needle]);
    }
    let missing = dir.path().join("missing.csv");
    fails_with(&mut gate(&good, &missing, OPTS), &["missing.csv"]);
}

#[test]
fn bad_options_exit_2_naming_the_option() {
    let dir = tempfile::tempdir().unwrap();
    let good = write(dir.path(), "good.csv", "score\n0.1\n0.2\n0.3\n");
    let with = |block: &str, perms: &str, level: &str| {
        let mut cmd = gate(&good, &good, &[]);
        cmd.args([
            "--block",
            block,
            "--permutations",
            perms,
            "--seed",
            "1",
            "--level",
            level,
        ]);
        cmd
    };
    fails_with(&mut with("0", "99", "0.1"), &["--block"]);
    fails_with(&mut with("1", "0", "0.1"), &["--permutations"]);
    for level in ["0", "1", "1.5", "-0.1", "NaN", "inf"] {
        fails_with(&mut with("1", "99", level), &["--level"]);
    }
    // not a number at all: clap's own usage error, also exit 2
    let out = with("x", "99", "0.1").assert().code(2).get_output().clone();
    assert!(String::from_utf8(out.stderr).unwrap().contains("--block"));
    let out = with("1", "99", "abc").assert().code(2).get_output().clone();
    assert!(String::from_utf8(out.stderr).unwrap().contains("--level"));
    // a required option missing
    cpnav()
        .args(["gate", "--calibration"])
        .arg(&good)
        .arg("--new")
        .arg(&good)
        .assert()
        .code(2);
}

#[test]
fn a_test_that_cannot_reject_warns_on_stderr_and_keeps_its_stdout() {
    let dir = tempfile::tempdir().unwrap();
    let (c, n) = (weyl(100, 0, 0.0), weyl(100, 0, 10.0));
    let cal = write(dir.path(), "cal.csv", &scores_csv(&c));
    let new = write(dir.path(), "new.csv", &scores_csv(&n));
    // block L, N permutations at level 0.05: (stderr, JSON)
    let run = |block: &str, permutations: &str| {
        let opts = [
            "--block",
            block,
            "--permutations",
            permutations,
            "--seed",
            "0",
            "--level",
            "0.05",
            "--json",
        ];
        let out = gate(&cal, &new, &opts)
            .assert()
            .success()
            .get_output()
            .clone();
        (
            String::from_utf8_lossy(&out.stderr).into_owned(),
            json_of(&out.stdout),
        )
    };
    // p >= 1/10 can never be below 0.05, however far apart the samples
    let (stderr, v) = run("1", "9");
    assert!(
        stderr.starts_with("cpnav gate: warning: permutations 9: the p-value is at least 1/10")
            && stderr.contains("use at least 20 permutations"),
        "{stderr}"
    );
    assert_eq!(v["reject"], false);
    assert_eq!(v["ks"], 1.0);
    // one block: nothing to shuffle
    let (stderr, v) = run("200", "99");
    assert!(
        stderr.contains("block 200 >= the 200 pooled scores"),
        "{stderr}"
    );
    assert_eq!(v["p_value"], 1.0);
    // enough permutations: no warning, and the samples are told apart
    let (stderr, v) = run("1", "20");
    assert!(stderr.is_empty(), "{stderr}");
    assert_eq!(v["reject"], true);
}
