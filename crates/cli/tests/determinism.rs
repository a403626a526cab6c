//! Determinism: `plan`, `gate` and `online` run twice with one seed print identical bytes,
//! whatever the thread count (`RAYON_NUM_THREADS` = 1 and 2). The plan's two timing fields
//! are the only part that varies between runs; `--no-timings` reports them as null.

mod common;

use common::{cpnav, dataset, workspace_root};

/// stdout of one run with `threads` rayon threads (must succeed).
fn output(args: &[&str], threads: &str) -> Vec<u8> {
    let out = cpnav()
        .args(args)
        .env("RAYON_NUM_THREADS", threads)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(!out.stdout.is_empty());
    out.stdout
}

/// Four runs (twice each with 1 and 2 threads) give the same bytes.
fn assert_deterministic(args: &[&str]) {
    let first = output(args, "1");
    for threads in ["1", "2", "2"] {
        assert_eq!(
            output(args, threads),
            first,
            "{args:?} with RAYON_NUM_THREADS={threads}"
        );
    }
}

#[test]
fn plan_is_byte_identical_across_runs_and_thread_counts() {
    let scenario = dataset("scenarios/room-32-32-4.toml");
    let s = scenario.to_str().unwrap();
    for planner in ["st-astar", "cp-sipp"] {
        assert_deterministic(&["plan", s, "--planner", planner, "--json", "--no-timings"]);
        assert_deterministic(&["plan", s, "--planner", planner, "--no-timings"]);
    }
    let json = String::from_utf8(output(
        &["plan", s, "--planner", "cp-sipp", "--json", "--no-timings"],
        "2",
    ))
    .unwrap();
    assert!(
        json.contains("\"field_ms\":null,\"search_ms\":null"),
        "{json}"
    );
}

#[test]
fn gate_is_byte_identical_across_runs_and_thread_counts() {
    let good = workspace_root().join("tests/corpus/good/scores.csv");
    let g = good.to_str().unwrap();
    for seed in ["0", "7"] {
        assert_deterministic(&[
            "gate",
            "--calibration",
            g,
            "--new",
            g,
            "--block",
            "2",
            "--permutations",
            "999",
            "--seed",
            seed,
            "--level",
            "0.05",
            "--json",
        ]);
    }
}

#[test]
fn online_is_byte_identical_across_runs_and_thread_counts() {
    let tracks = dataset("eth-ucy/biwi_eth.txt");
    let t = tracks.to_str().unwrap();
    for method in ["gate", "acp", "aci"] {
        assert_deterministic(&[
            "online",
            "--tracks",
            t,
            "--predictor",
            "cv",
            "--miscoverage",
            "0.1",
            "--method",
            method,
            "--permutations",
            "199",
            "--seed",
            "3",
            "--json",
        ]);
    }
}
