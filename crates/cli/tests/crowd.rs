//! End-to-end tests of `cpnav crowd`: the JSON of the interface contract (keys and value
//! ranges), determinism (same seed, same bytes), and bad input (exit 2, one line).

mod common;

use common::{cpnav, dataset};

/// A short run (the protocol's 15-step warm-up and 15 planning steps) on ETH.
fn short_run(planner: &str, seed: &str) -> Vec<u8> {
    let out = cpnav()
        .args([
            "crowd",
            "--scene",
            "eth",
            "--planner",
            planner,
            "--predictor",
            "cv",
            "--start-index",
            "200",
            "--seed",
            seed,
            "--max-steps",
            "30",
            "--json",
        ])
        .assert()
        .success();
    out.get_output().stdout.clone()
}

#[test]
fn the_json_has_the_contract_keys_in_range_for_every_planner() {
    for planner in ["acp-rrt", "rrt", "cp-sipp"] {
        let text = String::from_utf8(short_run(planner, "3")).unwrap();
        assert_eq!(text.trim().lines().count(), 1, "{text}");
        let j: serde_json::Value = serde_json::from_str(&text).unwrap();
        assert_eq!(j["scene"], "eth");
        assert_eq!(j["planner"], planner);
        assert_eq!(j["start_index"], 200);
        let steps = j["steps"].as_u64().unwrap();
        assert!((16..=30).contains(&steps), "{planner}: {steps} steps");
        let reached = j["reached"].as_bool().unwrap();
        let exit = j["exit_time"].as_u64().unwrap();
        // the cap when never reached; the step it was reached at otherwise
        assert_eq!(exit, steps, "{planner}");
        assert!(reached || steps == 30, "{planner}");
        for key in ["collision_ratio", "infeasible_ratio"] {
            let x = j[key].as_f64().unwrap();
            assert!((0.0..=1.0).contains(&x), "{planner}: {key} = {x}");
        }
        assert_eq!(j["miscoverage"]["target"], 0.1);
        let realized = j["miscoverage"]["realized"].as_f64().unwrap();
        assert!((0.0..=1.0).contains(&realized), "{planner}: {realized}");
        let degraded = j["degraded_steps"].as_u64().unwrap();
        assert!(degraded <= steps - 15, "{planner}: {degraded}");
        // the extensions agree with the contract's keys
        assert_eq!(j["warmup_steps"], 15);
        assert_eq!(j["planning_steps"].as_u64().unwrap(), steps - 15);
        let collisions = j["collision_steps"].as_u64().unwrap();
        let ratio = j["collision_ratio"].as_f64().unwrap();
        assert!((ratio - collisions as f64 / steps as f64).abs() < 1e-12);
        assert_eq!(j["log"].as_array().unwrap().len() as u64, steps);
    }
}

#[test]
fn the_same_seed_gives_the_same_bytes() {
    for planner in ["acp-rrt", "rrt"] {
        let a = short_run(planner, "7");
        let b = short_run(planner, "7");
        assert_eq!(a, b, "{planner}");
    }
}

#[test]
fn bad_input_exits_2_with_one_line() {
    let trajectron = dataset("trajectron/biwi_eth.csv");
    let cases: Vec<Vec<String>> = [
        vec!["--scene", "mars", "--planner", "rrt", "--predictor", "cv"],
        vec!["--scene", "eth", "--planner", "astar", "--predictor", "cv"],
        vec![
            "--scene",
            "eth",
            "--planner",
            "rrt",
            "--predictor",
            "kalman",
        ],
        vec!["--scene", "eth", "--planner", "rrt"],
        vec![
            "--scene",
            "eth",
            "--planner",
            "rrt",
            "--predictor",
            "cv",
            "--predictions",
            trajectron.to_str().unwrap(),
        ],
        vec![
            "--scene",
            "eth",
            "--planner",
            "rrt",
            "--predictions",
            "no-such-file.csv",
        ],
        vec![
            "--scene",
            "eth",
            "--planner",
            "rrt",
            "--predictor",
            "cv",
            "--miscoverage",
            "1.5",
        ],
        vec![
            "--scene",
            "eth",
            "--planner",
            "rrt",
            "--predictor",
            "cv",
            "--start-index",
            "100000",
        ],
        vec![
            "--scene",
            "eth",
            "--planner",
            "rrt",
            "--predictor",
            "cv",
            "--max-steps",
            "0",
        ],
        vec![
            "--scene",
            "eth",
            "--planner",
            "cp-sipp",
            "--predictor",
            "cv",
            "--cell",
            "-1",
        ],
        vec![
            "--scene",
            "eth",
            "--planner",
            "rrt",
            "--predictor",
            "cv",
            "--mcap",
            "run.mcap",
        ],
    ]
    .iter()
    .map(|c| c.iter().map(|s| s.to_string()).collect())
    .collect();
    for case in cases {
        let out = cpnav().arg("crowd").args(&case).assert().code(2);
        let err = String::from_utf8(out.get_output().stderr.clone()).unwrap();
        let last = err.trim().lines().last().unwrap_or_default().to_string();
        assert!(!last.is_empty(), "{case:?}: no message");
        assert!(!err.contains("panicked"), "{case:?}: {err}");
        if case.contains(&"--mcap".to_string()) {
            assert!(last.contains("not yet supported"), "{last}");
        }
    }
}
