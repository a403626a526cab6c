//! End-to-end tests of `cpnav crowd`: the JSON of the interface contract (keys and value
//! ranges), determinism (same seed, same bytes), bad input (exit 2, one line), and `--mcap`
//! (every channel, a message per step, the JSON unchanged).

mod common;
#[path = "common/with_mcap.rs"]
mod with_mcap;

use common::{cpnav, dataset};
use with_mcap::stdout_with_and_without_mcap;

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
    for planner in ["acp-rrt", "rrt", "cp-sipp", "acp-mpc", "ecp-mpc"] {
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

/// `cpnav crowd --scene hotel --planner acp-mpc --start-index 200 --json ARGS`, parsed.
fn hotel_acp_mpc_from_200(args: &[&str]) -> serde_json::Value {
    hotel_run("acp-mpc", "200", args)
}

/// `cpnav crowd --scene hotel --planner PLANNER --start-index START --json ARGS`, parsed.
fn hotel_run(planner: &str, start: &str, args: &[&str]) -> serde_json::Value {
    serde_json::from_slice(&hotel_output(planner, start, args).stdout).unwrap()
}

/// The same command's output, after checking that it succeeded.
fn hotel_output(planner: &str, start: &str, args: &[&str]) -> std::process::Output {
    cpnav()
        .args([
            "crowd",
            "--scene",
            "hotel",
            "--planner",
            planner,
            "--start-index",
            start,
            "--json",
        ])
        .args(args)
        .assert()
        .success()
        .get_output()
        .clone()
}

#[test]
fn the_oracle_predicts_the_truth_no_issued_region_misses() {
    let j = hotel_acp_mpc_from_200(&["--predictor", "oracle", "--no-log"]);
    assert_eq!(j["predictor"], "oracle");
    assert!(j["forecasts"]["external"].as_u64().unwrap() > 0);
    assert_eq!(j["forecasts"]["constant_velocity"], 0);
    let misses: Vec<u64> = j["miscoverage"]["issued"]["misses"]
        .as_array()
        .unwrap()
        .iter()
        .map(|m| m.as_u64().unwrap())
        .collect();
    assert_eq!(misses, vec![0; 12]);
    assert_eq!(j["reached"], true);
}

/// `cpnav crowd --scene hotel --planner ecp-mpc --predictor cv --start-index 100 --no-log ARGS`.
fn hotel_ecp_mpc(args: &[&str]) -> serde_json::Value {
    hotel_run(
        "ecp-mpc",
        "100",
        &[&["--predictor", "cv", "--no-log"], args].concat(),
    )
}

#[test]
fn ecp_mpc_reports_its_settings_and_the_published_count_of_its_miscoverage() {
    let j = hotel_ecp_mpc(&[]);
    assert_eq!(j["planner"], "ecp-mpc");
    assert_eq!(j["score"], "egocentric");
    assert_eq!(j["score_window"], 15);
    assert_eq!(j["ecp"]["step"], 0.02);
    assert_eq!(j["ecp"]["window"], 15);
    assert_eq!(j["ecp"]["segment"], 4);
    // this run (HOTEL from 100, constant velocity): it arrives, stands still on some steps
    // with no safe candidate, and each stand-still step is an infeasible one
    assert_eq!(j["reached"], true);
    let stuck = j["guarantees"]["stuck"].as_u64().unwrap();
    assert!(stuck >= 1);
    assert_eq!(j["infeasible_steps"].as_u64().unwrap(), stuck);
    assert_eq!(
        j["guarantees"]["full"].as_u64().unwrap() + stuck,
        j["planning_steps"].as_u64().unwrap()
    );
    let c = j["candidate_miscoverage"].as_f64().unwrap();
    assert!(c > 0.0 && c < 0.3, "{c}");
    // the window is ECP-MPC's own unless given
    let j = hotel_ecp_mpc(&["--max-steps", "20", "--score-window", "30"]);
    assert_eq!(j["score_window"], 30);
    assert_eq!(j["ecp"]["window"], 30);
    // the other planners report neither
    let acp = hotel_acp_mpc_from_200(&["--predictor", "cv", "--max-steps", "20", "--no-log"]);
    assert!(acp.get("ecp").is_none() && acp.get("candidate_miscoverage").is_none());
}

#[test]
fn the_egocentric_score_is_reported_with_its_window_and_tallied_per_horizon() {
    let run = |extra: &[&str]| -> serde_json::Value {
        let args: Vec<&str> = ["--predictor", "cv", "--max-steps", "40"]
            .into_iter()
            .chain(extra.iter().copied())
            .collect();
        hotel_acp_mpc_from_200(&args)
    };
    let max = run(&[]);
    assert_eq!(max["score"], "max");
    assert!(max.get("score_window").is_none());
    let ego = run(&["--score", "egocentric", "--score-window", "30"]);
    assert_eq!(ego["score"], "egocentric");
    assert_eq!(ego["score_window"], 30);
    let m = &ego["miscoverage"];
    let scored: Vec<u64> = m["issued"]["scored"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_u64().unwrap())
        .collect();
    assert_eq!(scored.len(), 12);
    // one region per planning step and horizon, at the chosen plan's position
    let planning = ego["planning_steps"].as_u64().unwrap();
    assert!(scored.iter().all(|&n| n <= planning), "{scored:?}");
    assert!(scored[0] > 0);
    let realized = m["realized"].as_f64().unwrap();
    assert!((0.0..=1.0).contains(&realized));
    // the log's radii are the ones issued at the plan's positions, finite, and the used ones
    // never exceed them
    for s in ego["log"].as_array().unwrap().iter().skip(15) {
        for (r, u) in s["radii"]
            .as_array()
            .unwrap()
            .iter()
            .zip(s["used"].as_array().unwrap())
        {
            let (r, u) = (r.as_f64().unwrap(), u.as_f64().unwrap());
            assert!(r.is_finite() && u <= r + 1e-12, "{r} {u}");
        }
    }
    // a different score plans differently
    assert_ne!(max["log"], ego["log"]);
}

#[test]
fn the_normalized_score_reports_its_scale_and_the_clear_depth_its_setting() {
    let run = |extra: &[&str]| -> serde_json::Value {
        let args: Vec<&str> = ["--predictor", "cv", "--max-steps", "40", "--no-log"]
            .into_iter()
            .chain(extra.iter().copied())
            .collect();
        hotel_acp_mpc_from_200(&args)
    };
    let max = run(&[]);
    assert!(max.get("first_seen_scale").is_none());
    let normalized = run(&["--score", "normalized", "--clear-depth", "12"]);
    assert_eq!(normalized["score"], "normalized");
    assert!(normalized.get("score_window").is_none());
    // HOTEL's scale, measured on the other four scenes (cpnav_crowd::FIRST_SEEN_SCALE)
    let rho: Vec<f64> = normalized["first_seen_scale"]
        .as_array()
        .expect("a scale per horizon")
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    assert_eq!(rho.len(), 12);
    assert_eq!((rho[0], rho[11]), (3.749, 2.739));
    // the run says how it was planned
    let line = |args: &[&str]| {
        let out = cpnav()
            .args([
                "crowd",
                "--scene",
                "hotel",
                "--planner",
                "acp-mpc",
                "--predictor",
                "cv",
            ])
            .args(["--start-index", "200", "--max-steps", "20"])
            .args(args)
            .assert()
            .success();
        String::from_utf8(out.get_output().stdout.clone()).unwrap()
    };
    assert!(line(&[]).starts_with("hotel acp-mpc from sample 200:"));
    assert!(line(&["--score", "normalized"]).starts_with("hotel acp-mpc (normalized score) from"));
    assert!(
        line(&["--score", "normalized", "--clear-depth", "12"])
            .starts_with("hotel acp-mpc (normalized score, clear depth 12) from")
    );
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
fn predictions_made_for_another_scene_warn_as_every_command_does() {
    // the bundled ETH predictions share frames with HOTEL but cover 3% of its positions
    let trajectron = dataset("trajectron/biwi_eth.csv");
    let args = ["--max-steps", "16", "--no-log", "--predictions"];
    let out = hotel_output(
        "acp-mpc",
        "100",
        &[&args[..], &[trajectron.to_str().unwrap()]].concat(),
    );
    let err = String::from_utf8(out.stderr).unwrap();
    let warnings: Vec<&str> = err.lines().filter(|l| l.contains("warning")).collect();
    assert_eq!(warnings.len(), 1, "{err}");
    assert!(warnings[0].starts_with("cpnav: warning: "), "{err}");
    let j: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(j["steps"], 16);
}

#[test]
fn bad_input_exits_2_with_one_line() {
    let trajectron = dataset("trajectron/biwi_eth.csv");
    let trajectron = trajectron.to_str().unwrap();
    // ETH with constant velocity, and what each case adds
    let eth = |planner: &str, extra: &[&str]| -> Vec<String> {
        ["--scene", "eth", "--planner", planner, "--predictor", "cv"]
            .iter()
            .chain(extra)
            .map(|s| s.to_string())
            .collect()
    };
    let plain = |args: &[&str]| -> Vec<String> { args.iter().map(|s| s.to_string()).collect() };
    // predictions at no frame of ETH's tracks
    let dir = tempfile::tempdir().expect("tmp");
    let elsewhere = dir.path().join("elsewhere.csv");
    std::fs::write(&elsewhere, "frame,ped,horizon,x,y\n5,1,1,0,0\n").expect("write");
    let elsewhere = elsewhere.to_str().unwrap();
    let kalman = plain(&[
        "--scene",
        "eth",
        "--planner",
        "rrt",
        "--predictor",
        "kalman",
    ]);
    let cases: Vec<Vec<String>> = vec![
        plain(&[
            "--scene",
            "eth",
            "--planner",
            "acp-mpc",
            "--predictions",
            elsewhere,
        ]),
        plain(&["--scene", "mars", "--planner", "rrt", "--predictor", "cv"]),
        eth("astar", &[]),
        kalman.clone(),
        plain(&["--scene", "eth", "--planner", "rrt"]),
        eth("rrt", &["--predictions", trajectron]),
        plain(&[
            "--scene",
            "eth",
            "--planner",
            "rrt",
            "--predictions",
            "no-such-file.csv",
        ]),
        eth("rrt", &["--miscoverage", "1.5"]),
        eth("rrt", &["--start-index", "100000"]),
        eth("rrt", &["--max-steps", "0"]),
        // a cap above the scene's (100 on ETH)
        eth("rrt", &["--max-steps", "101"]),
        eth("cp-sipp", &["--cell", "-1"]),
        // an index whose frame id does not fit in 64 bits
        eth("acp-mpc", &["--start-index", "4611686018427387904"]),
        // CP-SIPP's confidence table would need 10^6 rows
        eth("cp-sipp", &["--miscoverage", "0.000001"]),
        // the 15-step warm-up is too short a calibration for split at 0.05 (it needs 19)
        eth("acp-mpc", &["--method", "split", "--miscoverage", "0.05"]),
        // the egocentric score: a radius per position, so ACP-MPC with ACP only
        eth("acp-rrt", &["--score", "egocentric"]),
        eth("acp-mpc", &["--score", "egocentric", "--method", "gate"]),
        eth("acp-mpc", &["--score", "egocentric", "--score-window", "0"]),
        eth("acp-mpc", &["--score-window", "20"]),
        eth("acp-mpc", &["--score", "ego"]),
        // the normalized score and the clear depth: ACP-MPC's, one radius per pedestrian
        eth("cp-sipp", &["--score", "normalized"]),
        eth(
            "acp-mpc",
            &["--score", "normalized", "--score-window", "20"],
        ),
        eth("rrt", &["--clear-depth", "3"]),
        eth("ecp-mpc", &["--clear-depth", "0"]),
        eth("acp-mpc", &["--clear-depth", "13"]),
        eth("acp-mpc", &["--clear-depth", "-1"]),
        // ECP-MPC: its own egocentric regions, the unicycle, its own ACI
        eth("ecp-mpc", &["--score", "max"]),
        eth("ecp-mpc", &["--holonomic"]),
        eth("ecp-mpc", &["--method", "gate"]),
        eth("ecp-mpc", &["--score-window", "0"]),
    ];
    for case in cases {
        let out = cpnav().arg("crowd").args(&case).assert().code(2);
        let err = String::from_utf8(out.get_output().stderr.clone()).unwrap();
        let last = err.trim().lines().last().unwrap_or_default().to_string();
        assert!(!last.is_empty(), "{case:?}: no message");
        assert!(!err.contains("panicked"), "{case:?}: {err}");
    }
    // the message names the option as typed (it said "max-steps = 101", "robot = holonomic")
    for (case, starts) in [
        (
            eth("rrt", &["--max-steps", "101"]),
            "cpnav: --max-steps 101: ",
        ),
        (eth("ecp-mpc", &["--holonomic"]), "cpnav: --holonomic: "),
        (
            eth("ecp-mpc", &["--method", "gate"]),
            "cpnav: --method gate: ",
        ),
        (eth("ecp-mpc", &["--score", "max"]), "cpnav: --score max: "),
        (
            eth("cp-sipp", &["--score", "normalized"]),
            "cpnav: --score normalized: needs the planner acp-mpc",
        ),
        (
            eth("acp-mpc", &["--clear-depth", "13"]),
            "cpnav: --clear-depth 13: must be in 0..=12",
        ),
        (
            eth("rrt", &["--clear-depth", "3"]),
            "cpnav: --clear-depth 3: needs --planner acp-mpc",
        ),
        (
            eth("rrt", &["--miscoverage", "-0.1"]),
            "cpnav: --miscoverage -0.1: ",
        ),
        (
            eth("rrt", &["--max-steps", "-3"]),
            "cpnav: invalid value '-3' for '--max-steps",
        ),
        // the list of predictors names the oracle, which the crowd takes
        (
            kalman,
            "cpnav: --predictor: unknown predictor \"kalman\": expected cv, linear, lstm, \
             lstm:MODEL or oracle",
        ),
    ] {
        let out = cpnav().arg("crowd").args(&case).assert().code(2);
        let err = String::from_utf8(out.get_output().stderr.clone()).unwrap();
        assert!(err.starts_with(starts), "{case:?}: {err}");
        assert_eq!(err.trim().lines().count(), 1, "{err}");
    }
}

#[test]
fn mcap_has_every_channel_with_a_message_per_step_and_leaves_the_json_as_it_was() {
    let dir = tempfile::tempdir().expect("tmp");
    let file = dir.path().join("crowd.mcap");
    let args = [
        "crowd",
        "--scene",
        "eth",
        "--planner",
        "cp-sipp",
        "--predictor",
        "cv",
        "--start-index",
        "200",
        "--max-steps",
        "20",
        "--json",
    ];
    // the forecasts drawn in the log stay out of the JSON
    let stdout = stdout_with_and_without_mcap(&args, &file);
    let j: serde_json::Value = serde_json::from_slice(&stdout).expect("json");
    let steps = j["steps"].as_u64().expect("steps") as usize;
    assert_eq!(steps, 20);
    let channels = cpnav_viz::mcap::summarize(&file).expect("an MCAP file");
    let listed: Vec<(&str, &str, usize)> = channels
        .iter()
        .map(|c| (c.topic.as_str(), c.schema.as_str(), c.messages))
        .collect();
    let scene = "foxglove.SceneUpdate";
    assert_eq!(
        listed,
        [
            ("/map", scene, 1),
            ("/metrics", "cpnav.CrowdMetrics", steps),
            ("/path", scene, steps),
            ("/pedestrians", scene, steps),
            ("/predictions", scene, steps),
            ("/robot", scene, steps),
        ]
    );
    for c in &channels {
        assert_eq!(
            (c.schema_encoding.as_str(), c.message_encoding.as_str()),
            ("jsonschema", "json"),
            "{}",
            c.topic
        );
        // 0.4 log seconds per step: the last step, t = steps - 1
        if c.topic != "/map" {
            assert_eq!(
                c.log_time_range,
                (0, (steps as u64 - 1) * 400_000_000),
                "{}",
                c.topic
            );
        }
    }
    // --no-log empties the JSON's log, not the MCAP file's
    let bare = dir.path().join("bare.mcap");
    cpnav()
        .args(args)
        .arg("--no-log")
        .arg("--mcap")
        .arg(&bare)
        .assert()
        .success();
    let metrics = cpnav_viz::mcap::summarize(&bare).expect("an MCAP file");
    assert!(
        metrics
            .iter()
            .any(|c| c.topic == "/metrics" && c.messages == steps)
    );
}
