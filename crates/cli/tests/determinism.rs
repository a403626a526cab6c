//! Determinism: `plan`, `predict-eval`, `gate` and `online` run twice with one seed print
//! identical bytes, whatever the thread count (`RAYON_NUM_THREADS` = 1 and 2). The plan's two
//! timing fields and predict-eval's one are the only parts that vary between runs;
//! `--no-timings` reports them as null. `demo`'s figures do not depend on the fonts installed.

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
    let v: serde_json::Value = serde_json::from_str(&json).unwrap();
    assert!(
        v["stats"]["field_ms"].is_null() && v["stats"]["search_ms"].is_null(),
        "{json}"
    );
}

#[test]
fn predict_eval_is_byte_identical_without_its_timing() {
    let tracks = dataset("eth-ucy/biwi_hotel.txt");
    let t = tracks.to_str().unwrap();
    for predictor in ["cv", "lstm"] {
        let args = [
            "predict-eval",
            "--tracks",
            t,
            "--predictor",
            predictor,
            "--json",
            "--no-timings",
        ];
        assert_deterministic(&args);
        let v: serde_json::Value = serde_json::from_slice(&output(&args, "2")).unwrap();
        assert!(v["predict_ms"].is_null() && v["ade"].is_f64(), "{v}");
    }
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

/// The files `cpnav demo --quick` writes into `out`, by name, with `env` set.
fn demo_files(out: &std::path::Path, env: &[(&str, &std::path::Path)]) -> Vec<(String, Vec<u8>)> {
    let mut cmd = cpnav();
    cmd.args(["demo", "--quick", "--out"]).arg(out);
    for (k, v) in env {
        cmd.env(k, v);
    }
    let run = cmd.output().unwrap();
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let mut files: Vec<(String, Vec<u8>)> = std::fs::read_dir(out)
        .unwrap()
        .map(|e| {
            let p = e.unwrap().path();
            let name = p.file_name().unwrap().to_string_lossy().into_owned();
            (name, std::fs::read(&p).unwrap())
        })
        .collect();
    files.sort();
    files
}

#[test]
fn figures_do_not_depend_on_the_fonts_a_machine_has() {
    // no font at all for fontconfig, and no user configuration: the embedded font draws the
    // same bytes (with font-kit this run failed, "No such font: sans-serif normal")
    let dir = tempfile::tempdir().unwrap();
    let conf = dir.path().join("fonts.conf");
    std::fs::write(
        &conf,
        "<?xml version=\"1.0\"?>\n<fontconfig></fontconfig>\n",
    )
    .unwrap();
    let plain = demo_files(&dir.path().join("plain"), &[]);
    let bare = demo_files(
        &dir.path().join("bare"),
        &[("FONTCONFIG_FILE", &conf), ("HOME", dir.path())],
    );
    assert!(plain.iter().filter(|(n, _)| n.ends_with(".png")).count() >= 3);
    assert_eq!(plain, bare);
}
