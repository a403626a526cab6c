//! End-to-end tests of `cpnav online` on real ETH/UCY streams, against an independent
//! recount of the split rule ("only scores known at the sample's frame") from the library's
//! calibration samples.

mod common;

use common::{cpnav, dataset};
use cpnav_predict::{
    ConstantVelocity, FrameSelection, PredictionSource, Tracks, calibration_scores,
};

/// The JSON of `cpnav online` on HOTEL with constant velocity at `a = 0.1`, method `method`
/// and the options `extra`.
fn hotel_cv(method: &str, extra: &[&str]) -> serde_json::Value {
    let tracks = dataset("eth-ucy/biwi_hotel.txt");
    let mut args = vec![
        "online",
        "--tracks",
        tracks.to_str().unwrap(),
        "--predictor",
        "cv",
        "--miscoverage",
        "0.1",
        "--method",
        method,
    ];
    args.extend(extra);
    args.push("--json");
    json(&args)
}

fn json(args: &[&str]) -> serde_json::Value {
    let out = cpnav().args(args).assert().success();
    let text = String::from_utf8(out.get_output().stdout.clone()).unwrap();
    assert_eq!(text.trim().lines().count(), 1, "{text}");
    serde_json::from_str(&text).unwrap()
}

#[test]
fn split_matches_an_independent_recount_on_hotel() {
    let tracks = dataset("eth-ucy/biwi_hotel.txt");
    let t = Tracks::read(&tracks).unwrap();
    let source = PredictionSource::Model {
        predictor: &ConstantVelocity,
        observe: 8,
    };
    let cal = calibration_scores(&t, source, 12, 10, FrameSelection::default()).unwrap();
    let (n, w) = (cal.rows.len(), 200usize);
    // oracle: r_j(h) = the ceil((m+1) 0.9)-th smallest of the warm-up scores known at f_j
    let mut misses = [0usize; 12];
    for j in w..n {
        for (h, miss) in misses.iter_mut().enumerate() {
            let mut known: Vec<f64> = (0..w)
                .filter(|&i| cal.frames[i] + 10 * (h as i64 + 1) <= cal.frames[j])
                .map(|i| cal.rows[i][h])
                .collect();
            known.sort_by(f64::total_cmp);
            let rank = ((known.len() + 1) * 9).div_ceil(10);
            let r = known.get(rank - 1).copied().unwrap_or(f64::INFINITY);
            *miss += usize::from(cal.rows[j][h] > r);
        }
    }
    let j = hotel_cv("split", &["--warmup", "200"]);
    assert_eq!(j["method"], "split");
    assert_eq!(j["samples"], n);
    assert_eq!(j["scored"], n - w);
    assert_eq!(j["miscoverage"], 0.1);
    assert!(j["switched_at"].is_null());
    for (h, &miss) in misses.iter().enumerate() {
        let want = miss as f64 / (n - w) as f64;
        let got = j["realized"][h].as_f64().unwrap();
        assert!((got - want).abs() < 1e-12, "h{}: {got} vs {want}", h + 1);
    }
    // HOTEL drifts: the fixed quantile under-covers the second part of the stream
    assert!(j["realized"][11].as_f64().unwrap() > 0.15);
}

#[test]
fn adaptive_methods_track_the_target_where_split_drifts() {
    for (method, step) in [("aci", "0.05"), ("acp", "0.05"), ("pid", "0.05")] {
        let j = hotel_cv(method, &["--step-size", step, "--warmup", "222"]);
        for h in 0..12 {
            let r = j["realized"][h].as_f64().unwrap();
            assert!((r - 0.1).abs() < 0.04, "{method} h{}: {r}", h + 1);
        }
        assert_eq!(j["infinite"].as_array().unwrap().len(), 12);
        assert_eq!(j["mean_radius"].as_array().unwrap().len(), 12);
    }
}

/// The gate on HOTEL with constant velocity, the first half (222 samples) as warm-up.
const HOTEL_CV_GATE: [&str; 8] = [
    "--predictor",
    "cv",
    "--miscoverage",
    "0.1",
    "--method",
    "gate",
    "--warmup",
    "222",
];

#[test]
fn the_gate_switches_on_drifting_hotel_and_reports_where() {
    let tracks = dataset("eth-ucy/biwi_hotel.txt");
    let args: Vec<&str> = ["online", "--tracks", tracks.to_str().unwrap()]
        .into_iter()
        .chain(HOTEL_CV_GATE)
        .chain(["--block", "1", "--seed", "3", "--json"])
        .collect();
    let j = json(&args);
    // with blocks of 1 (the plain permutation test) the first batch of 50 rejects; the
    // automatic block length of HOTEL's strongly dependent scores (25) keeps split
    let sw = j["switched_at"]
        .as_u64()
        .expect("the gate switches on HOTEL");
    assert!(sw > 222, "{sw}");
    assert!(j["gate"]["tests"].as_u64().unwrap() >= 1);
    // same seed, same bytes
    assert_eq!(j, json(&args));
}

#[test]
fn bad_options_exit_2_naming_the_option() {
    let tracks = dataset("eth-ucy/biwi_eth.txt");
    let t = tracks.to_str().unwrap();
    for (args, needle) in [
        (
            vec!["--miscoverage", "1.5", "--method", "aci"],
            "--miscoverage",
        ),
        (
            vec![
                "--miscoverage",
                "0.1",
                "--method",
                "acp",
                "--step-size",
                "0",
            ],
            "--step-size",
        ),
        (
            vec![
                "--miscoverage",
                "0.1",
                "--method",
                "aci",
                "--warmup",
                "100000",
            ],
            "--warmup",
        ),
        (
            vec!["--miscoverage", "0.1", "--method", "kalman"],
            "--method",
        ),
        // five warm-up scores leave split (and PID, the gate, ACP on the calibrated base) with
        // no finite radius at 0.1: it needs 9
        (
            vec!["--miscoverage", "0.1", "--method", "split", "--warmup", "5"],
            "needs at least 9",
        ),
        (
            vec!["--miscoverage", "0.1", "--method", "acp", "--warmup", "8"],
            "needs at least 9",
        ),
        (
            vec![
                "--miscoverage",
                "0.1",
                "--method",
                "acp",
                "--acp-base",
                "window",
                "--acp-window",
                "8",
            ],
            "--acp-window 8",
        ),
        (
            vec![
                "--miscoverage",
                "0.1",
                "--method",
                "gate",
                "--gate-horizon",
                "13",
            ],
            "--gate-horizon",
        ),
        (
            vec!["--miscoverage", "0.1", "--method", "gate", "--block", "0"],
            "--block",
        ),
        // negative numbers name their option (clap read them as unknown flags: "unexpected
        // argument '-0' found")
        (
            vec!["--miscoverage", "-0.1", "--method", "aci"],
            "--miscoverage -0.1",
        ),
        (
            vec!["--miscoverage", "0.1", "--method", "acp", "--lambda0", "-1"],
            "--lambda0 -1",
        ),
        (
            vec!["--miscoverage", "0.1", "--method", "pid", "--pid-lr", "-1"],
            "--pid-lr",
        ),
        // a test of one batch alone would pass the permutation work cap
        (
            vec![
                "--miscoverage",
                "0.1",
                "--method",
                "gate",
                "--permutations",
                "1000000",
                "--gate-window",
                "1000",
            ],
            "--permutations 1000000: times --gate-window + 8 (the reference scores an automatic",
        ),
        // the fault is the range, not lambda0 in it
        (
            vec![
                "--miscoverage",
                "0.1",
                "--method",
                "acp",
                "--lambda-min",
                "200",
                "--lambda-max",
                "100",
                "--lambda0",
                "150",
            ],
            "--lambda-max 100: must be >= --lambda-min 200",
        ),
        (
            vec!["--miscoverage", "0.1", "--method", "aci", "--warmup", "-3"],
            "--warmup",
        ),
    ] {
        let mut full = vec!["online", "--tracks", t, "--predictor", "cv"];
        full.extend(args);
        let out = cpnav().args(&full).assert().code(2);
        let err = String::from_utf8(out.get_output().stderr.clone()).unwrap();
        assert!(err.contains(needle), "{full:?}: {err}");
        assert_eq!(err.trim().lines().count(), 1, "{err}");
    }
}

#[test]
fn a_gate_past_the_tests_that_can_reject_warns_once_on_stderr() {
    let tracks = dataset("eth-ucy/biwi_hotel.txt");
    let run = |window: &str| {
        let out = cpnav()
            .args(["online", "--tracks"])
            .arg(&tracks)
            .args(HOTEL_CV_GATE)
            .args(["--gate-window", window, "--json"])
            .assert()
            .success();
        let o = out.get_output();
        let j: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        (j, String::from_utf8(o.stderr.clone()).unwrap())
    };
    // 22 batches of 10: at level 0.05 / 2^k with 999 permutations only the first 5 can reject
    let (j, err) = run("10");
    assert_eq!(j["switched_at"], serde_json::Value::Null);
    assert_eq!(j["gate"]["tests"], 22);
    let lines: Vec<&str> = err.lines().collect();
    assert_eq!(lines.len(), 1, "{err}");
    assert!(
        lines[0].starts_with("cpnav online: warning: the gate ran 22 tests"),
        "{err}"
    );
    assert!(lines[0].contains("first 5"), "{err}");
    // 4 batches of 50: every one could have rejected, no warning
    let (j, err) = run("50");
    assert_eq!(j["gate"]["tests"], 4);
    assert!(err.is_empty(), "{err}");
}

#[test]
fn a_mean_of_radii_near_the_largest_float_is_finite() {
    // PID with a step of 1e308 issues radii near f64::MAX: their plain sum overflowed, and
    // the mean radius was null (as if no radius were finite) while none was infinite
    let j = hotel_cv("pid", &["--pid-lr", "1e308"]);
    let infinite = j["infinite"].as_array().unwrap();
    let mean = j["mean_radius"].as_array().unwrap();
    let finite_somewhere = infinite
        .iter()
        .zip(mean)
        .filter(|(inf, _)| inf.as_u64() == Some(0))
        .inspect(|(_, m)| assert!(m.as_f64().is_some_and(f64::is_finite), "{j}"))
        .count();
    assert!(finite_somewhere > 0, "{j}");
    assert!(
        mean.iter().any(|m| m.as_f64().is_some_and(|m| m > 1e300)),
        "{j}"
    );
}
