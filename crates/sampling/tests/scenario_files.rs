//! Scenario files: replayed tracks, scores files, the URDF scenario, and errors naming keys.

use cpnav_sampling::{
    Fallback, ObstacleMotion, PlannerKind, ReplaySource, RunOptions, SamplingError, load_scenario,
    parse_scenario, replay_track, run_closed_loop,
};
use std::path::Path;

const TRACKS: &str = "# frame ped x y\n0 1 1.0 1.0\n10 1 1.5 1.0\n20 1 2.0 1.0\n20 2 9.0 9.0\n30 1 2.5 1.0\n40 1 3.0 1.2\n";

const SCENARIO: &str = r#"
history = 2
[world]
bounds = [[0.0, 0.0], [10.0, 10.0]]
[robot]
start = [1.0, 5.0]
radius = 0.2
v_max = 0.5
[goal]
center = [9.0, 5.0]
radius = 0.5
[planner]
horizon = 10
iterations = 300
max_steps = 40
[confidence]
start = 0.9
end = 0.8
[conformal]
miscoverage = 0.2
scores = "scores.csv"
[[obstacle]]
radius = 0.3
motion = "replay"
tracks = "tracks.txt"
ped = 1
frame_start = 20
scale = 2.0
offset = [0.0, 2.0]
"#;

#[test]
fn replayed_track_and_scores_file_run() {
    let dir = tempfile::tempdir().expect("tmp");
    std::fs::write(dir.path().join("tracks.txt"), TRACKS).expect("write");
    let mut csv = String::from("h1,h2,h3\n");
    for j in 0..30 {
        let x = 0.01 * j as f64;
        csv.push_str(&format!("{x},{},{}\n", 2.0 * x, 3.0 * x));
    }
    std::fs::write(dir.path().join("scores.csv"), csv).expect("write");
    let path = dir.path().join("s.toml");
    std::fs::write(&path, SCENARIO).expect("write");
    let s = load_scenario(&path).expect("scenario");
    match &s.obstacles[0].motion {
        ObstacleMotion::Replay {
            positions,
            history_len,
            source,
        } => {
            assert_eq!(source.map(|s| (s.ped, s.frame_start)), Some((1, 20)));
            // frames 0 and 10 are the history, then 20, 30, 40 (x scaled by 2, y by 2 plus 2)
            assert_eq!(*history_len, 2);
            assert_eq!(
                positions,
                &vec![[2.0, 4.0], [3.0, 4.0], [4.0, 4.0], [5.0, 4.0], [6.0, 4.4]]
            );
        }
        other => panic!("not a replay: {other:?}"),
    }
    let r = run_closed_loop(
        &s,
        PlannerKind::AcpRrt,
        1,
        RunOptions {
            timings: false,
            ..RunOptions::default()
        },
    )
    .expect("run");
    assert!(r.steps > 0);
    let file = dir.path().join("tracks.txt");
    let tracks = cpnav_predict::Tracks::read(&file).expect("tracks");
    let source = |ped| ReplaySource {
        ped,
        frame_start: 20,
        frame_step: 10,
        scale: 1.0,
        offset: [0.0, 0.0],
    };
    let (track, before) = replay_track(&tracks, &file, &source(1), 8).expect("track");
    assert_eq!((track.len(), before), (5, 2));
    assert!(replay_track(&tracks, &file, &source(7), 8).is_err());
}

#[test]
fn replay_cannot_be_simulated_for_calibration_and_errors_name_keys() {
    let dir = tempfile::tempdir().expect("tmp");
    std::fs::write(dir.path().join("tracks.txt"), TRACKS).expect("write");
    let text = SCENARIO.replace(
        "scores = \"scores.csv\"",
        "[conformal.simulate]\nsamples = 10\nseed = 1",
    );
    let err =
        parse_scenario(&text, &dir.path().join("s.toml")).expect_err("replay is not simulable");
    // the table is [[obstacle]] (the message said obstacles[0])
    assert!(err.to_string().contains("obstacle[0].motion"), "{err}");
    let bad = SCENARIO.replace(
        "tracks = \"tracks.txt\"",
        "tracks = \"tracks.txt\"\nspeed = 2",
    );
    let err = parse_scenario(&bad, &dir.path().join("s.toml")).expect_err("unknown key");
    assert!(matches!(err, SamplingError::Scenario { .. }), "{err}");
    let bad_tracks = "0 1 1.0\n";
    std::fs::write(dir.path().join("tracks.txt"), bad_tracks).expect("write");
    let err = parse_scenario(SCENARIO, &dir.path().join("s.toml")).expect_err("bad tracks");
    assert!(err.to_string().contains("line 1"), "{err}");
}

#[test]
fn positions_that_overflow_name_the_key_that_made_them() {
    let dir = tempfile::tempdir().expect("tmp");
    std::fs::write(dir.path().join("tracks.txt"), TRACKS).expect("write");
    let mut csv = String::from("h1,h2,h3\n");
    for j in 0..30 {
        csv.push_str(&format!("{},{},{}\n", 0.01 * j as f64, 0.02, 0.03));
    }
    std::fs::write(dir.path().join("scores.csv"), csv).expect("write");
    let swing = "0 1 1.0 0.0\n10 1 -1.0 0.0\n20 1 1.0 0.0\n30 1 -1.0 0.0\n40 1 1.0 0.0\n";
    std::fs::write(dir.path().join("swing.txt"), swing).expect("write");
    let replay = |from: &str, to: &str| SCENARIO.replace(from, to);
    let scripted = |path: &str| {
        let start = SCENARIO.find("[[obstacle]]").expect("obstacle");
        format!(
            "{}[[obstacle]]\nradius = 0.3\nmotion = \"scripted\"\npath = {path}\n",
            &SCENARIO[..start]
        )
    };
    let noisy = |velocity: &str| {
        let start = SCENARIO.find("[[obstacle]]").expect("obstacle");
        format!(
            "{}[[obstacle]]\nradius = 0.3\nmotion = \"noisy-velocity\"\nstart = [5.0, 5.0]\n\
             velocity = {velocity}\nnoise = 0.0\n",
            &SCENARIO[..start].replace(
                "scores = \"scores.csv\"",
                "[conformal.simulate]\nsamples = 10\nseed = 1"
            )
        )
    };
    for (text, key) in [
        // the replayed positions were reported as obstacle[0].positions, not a key
        (
            replay("scale = 2.0", "scale = 1e308"),
            "obstacle[0].scale = 1e308",
        ),
        // finite positions whose step overflows ([1e308, 0] after [-1e308, 0])
        (
            replay("scale = 2.0", "scale = 1e308")
                .replace("tracks.txt", "swing.txt")
                .replace("offset = [0.0, 2.0]", "offset = [0.0, 0.0]"),
            "obstacle[0].scale = 1e308",
        ),
        (
            replay("offset = [0.0, 2.0]", "offset = [nan, 2.0]"),
            "obstacle[0].offset",
        ),
        // the step between the two points is -inf: a predictor output error named no key
        (
            scripted("[[1e308, 5.0], [-1e308, 5.0]]"),
            "obstacle[0].path[1]",
        ),
        // the simulated positions overflow: a predictor input error named no key
        (noisy("[0.0, 1e308]"), "obstacle[0].velocity"),
    ] {
        let path = dir.path().join("s.toml");
        let err = match parse_scenario(&text, &path) {
            Err(e) => e,
            Ok(s) => run_closed_loop(&s, PlannerKind::AcpRrt, 1, RunOptions::default())
                .expect_err("overflowing positions"),
        };
        assert!(err.to_string().contains(key), "{key}: {err}");
    }
}

#[test]
fn urdf_scenario_loads_a_polygon_robot() {
    let path =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../datasets/scenarios/acp-rrt-urdf.toml");
    let mut s = load_scenario(&path).expect("scenario");
    assert_eq!(s.robot.footprint.vertices().map(|v| v.len()), Some(5));
    s.planner.iterations = 200;
    s.max_steps = 5;
    let r = run_closed_loop(
        &s,
        PlannerKind::AcpRrt,
        2,
        RunOptions {
            timings: false,
            ..RunOptions::default()
        },
    )
    .expect("run");
    assert_eq!(r.steps, 5);
}

/// The paper comparison over many seeds (`cargo test --features long-tests`).
#[cfg(feature = "long-tests")]
#[test]
fn acp_rrt_collides_less_than_the_baseline_over_100_seeds() {
    let path =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../datasets/scenarios/acp-rrt-paper.toml");
    let s = load_scenario(&path).expect("scenario");
    let rate = |kind| {
        (0..100u64)
            .filter(|&seed| {
                run_closed_loop(
                    &s,
                    kind,
                    seed,
                    RunOptions {
                        timings: false,
                        ..RunOptions::default()
                    },
                )
                .expect("run")
                .collisions
                    > 0
            })
            .count()
    };
    let (acp, rrt) = (rate(PlannerKind::AcpRrt), rate(PlannerKind::Rrt));
    assert!(
        acp < rrt,
        "ACP-RRT {acp} vs RRT {rrt} collisions in 100 seeds"
    );
}

#[test]
fn an_edited_scenario_is_checked_before_it_runs_and_names_the_key() {
    let base = cpnav_sampling::crossing_scenario(3, true).expect("crossing");
    base.check().expect("a parsed scenario passes its check");
    type Edit = fn(&mut cpnav_sampling::Scenario);
    let edits: [(Edit, &str); 21] = [
        (|s| s.planner.horizon = 0, "planner.horizon = 0"),
        (|s| s.planner.horizon = 20_000, "planner.horizon = 20000"),
        (|s| s.planner.iterations = 0, "planner.iterations = 0"),
        (|s| s.max_steps = 0, "planner.max_steps = 0"),
        (|s| s.max_steps = usize::MAX, "planner.max_steps"),
        (|s| s.history = usize::MAX, "history"),
        (|s| s.planner.rrt.step = f64::NAN, "planner.step = NaN"),
        (|s| s.planner.rrt.goal_bias = 2.0, "planner.goal_bias = 2"),
        (|s| s.planner.rrt.commit = -1.0, "planner.commit = -1"),
        (
            |s| s.planner.time_limit_ms = Some(-1.0),
            "planner.time_limit_ms",
        ),
        (
            |s| s.planner.posthoc_retries = 1000,
            "planner.posthoc_retries",
        ),
        (
            |s| s.planner.fallback = vec![Fallback::Shrink { scale: 1.5 }],
            "planner.fallback[0] = shrink:1.5",
        ),
        (|s| s.start = [f64::NAN, 1.0], "robot.start"),
        (|s| s.goal.radius = 0.0, "goal"),
        (
            |s| s.goal.center = [1e6, 1e6],
            "goal.center = [1000000.0, 1000000.0]: outside",
        ),
        (|s| s.schedule.horizon = 7.0, "schedule.horizon = 7"),
        (|s| s.obstacles.clear(), "obstacle"),
        (|s| s.obstacles[0].radius = -1.0, "obstacle[0]"),
        (|s| s.acp.kappa = 0.0, "acp.kappa = 0"),
        (
            |s| s.gate.as_mut().expect("gate").warmup = 1,
            "gate.warmup = 1",
        ),
        (
            |s| s.gate.as_mut().expect("gate").block = Some(0),
            "gate.block = 0",
        ),
    ];
    for (edit, key) in edits {
        let mut s = base.clone();
        edit(&mut s);
        let e = s.check().expect_err(key).to_string();
        assert!(e.contains(key), "{key}: {e}");
        let run = run_closed_loop(&s, PlannerKind::AcpRrt, 1, RunOptions::default())
            .expect_err(key)
            .to_string();
        assert_eq!(run, e, "run_closed_loop refuses with the check's error");
    }
    // an edit inside the ranges runs
    let mut s = base;
    s.max_steps = 3;
    run_closed_loop(&s, PlannerKind::AcpRrt, 1, RunOptions::default()).expect("runs");
}

/// Crossing problem 3 with a gate, each `(old, new)` replaced once, parsed.
fn crossing_edited(edits: &[(&str, &str)]) -> Result<cpnav_sampling::Scenario, String> {
    let mut text = cpnav_sampling::crossing_scenario_text(3, true);
    for (old, new) in edits {
        assert!(text.contains(old), "{old}");
        text = text.replacen(old, new, 1);
    }
    parse_scenario(&text, Path::new("edited.toml")).map_err(|e| e.to_string())
}

#[test]
fn a_file_with_two_faults_reports_the_more_basic_one() {
    // the sizes that everything else is per step and horizon of come first, as they did
    // before the checks moved into one module; so does the simulation's size, before its
    // predictor is built
    let with = |edits: &[(&str, &str)]| crossing_edited(edits).expect_err("two faults");
    let cases: [(&[(&str, &str)], &str); 5] = [
        (
            &[("max_steps = 40", "max_steps = 0\nstep = -1.0")],
            "planner.max_steps = 0",
        ),
        (
            &[("horizon = 30", "horizon = 0\nfallback = [\"bogus\"]")],
            "planner.horizon = 0",
        ),
        (
            &[
                ("warmup = 8", "warmup = 1"),
                ("block = 2", "block = \"foo\""),
            ],
            "gate.warmup = 1",
        ),
        (
            &[
                ("samples = 1000", "samples = 0"),
                ("parked_step = 0.05", "parked_step = -1.0"),
            ],
            "conformal.simulate.samples = 0",
        ),
        (
            &[
                ("samples = 1000", "samples = 0"),
                (
                    "history = 2",
                    "history = 2\n[predictor]\nname = \"lstm:nowhere.safetensors\"",
                ),
            ],
            "conformal.simulate.samples = 0",
        ),
    ];
    for (edits, first) in cases {
        let e = with(edits);
        assert!(e.contains(first), "{first}: {e}");
    }
}

#[test]
fn gate_settings_that_could_never_work_name_the_scenario_key() {
    // the crossing family's gate: warmup 8, block 2, 199 permutations, 1000 samples, H = 30
    let parse = crossing_edited;
    let cases: [(&[(&str, &str)], &str); 7] = [
        (
            &[("horizon = 1\n", "horizon = 0\n")],
            "gate.horizon = 0: must be in 1..=30 (planner.horizon)",
        ),
        (
            &[("horizon = 1\n", "horizon = 31\n")],
            "gate.horizon = 31: must be in 1..=30",
        ),
        // the work cap names gate.warmup, this file's key (the library's is gate.window)
        (
            &[
                ("warmup = 8", "warmup = 99999"),
                ("permutations = 199", "permutations = 100000"),
            ],
            "gate.permutations = 100000: times gate.warmup + 1 must be at most 10^9",
        ),
        // one block of all the pooled scores is never moved: p = 1 at every test; the
        // family's 1000 samples fall into three motion groups, the smallest with 17, and each
        // group's gate tests against its own
        (
            &[("block = 2", "block = 25")],
            "gate.block = 25: must be below the 25 scores a test pools (gate.warmup 8 and 17 \
             reference scores: the calibration scores of the run's smallest gate",
        ),
        // the automatic block length needs 8 reference scores; the smallest group has 2
        (
            &[
                ("samples = 1000", "samples = 300"),
                ("block = 2", "block = \"auto\""),
            ],
            "gate.block = \"auto\": the automatic block length needs at least 8 reference \
             scores, and a test has 2 reference scores",
        ),
        (
            &[("block = 2", "block = nan")],
            "gate.block: a length >= 1 or \"auto\"",
        ),
        (
            &[("block = 2", "block = -1")],
            "gate.block: a length >= 1 or \"auto\"",
        ),
    ];
    for (edits, want) in cases {
        let e = parse(edits).expect_err(want);
        assert!(e.contains(want), "{want}: {e}");
    }
    // the longest block a test can permute is accepted
    parse(&[("block = 2", "block = 24")]).expect("a block below the pooled scores");
}
