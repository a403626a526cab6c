//! The closed loop: the paper scenario, the report against an independent recount of its log,
//! every degraded-operation path with its label, and the crossing family.

use cpnav_conformal::Point2;
use cpnav_sampling::{
    CpMode, Fallback, Guarantee, PlannerKind, RunOptions, RunReport, Scenario, crossing_scenario,
    load_scenario, parse_scenario, run_closed_loop,
};
use std::path::Path;

fn paper() -> Scenario {
    let path =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../datasets/scenarios/acp-rrt-paper.toml");
    let mut s = load_scenario(&path).expect("paper scenario");
    s.planner.iterations = 400;
    s.max_steps = 100;
    s
}

fn quiet() -> RunOptions {
    RunOptions {
        timings: false,
        ..RunOptions::default()
    }
}

fn recorded() -> RunOptions {
    RunOptions {
        timings: false,
        record_predictions: true,
        ..RunOptions::default()
    }
}

/// Independent recount of the used regions' misses per horizon from the log alone.
fn recount(r: &RunReport, h: usize) -> (Vec<usize>, Vec<usize>) {
    let truth_at = |s: usize| -> &Vec<Point2> {
        if s < r.log.len() {
            &r.log[s].obstacles
        } else {
            &r.final_obstacles
        }
    };
    let (mut scored, mut misses) = (vec![0; h], vec![0; h]);
    for (t, step) in r.log.iter().enumerate() {
        let pred = step.predictions.as_ref().expect("recorded predictions");
        for k in 1..=h {
            if t + k > r.steps {
                continue;
            }
            let truth = truth_at(t + k);
            let score = pred
                .iter()
                .zip(truth)
                .map(|(p, q)| (p[k - 1][0] - q[0]).hypot(p[k - 1][1] - q[1]))
                .fold(0.0, f64::max);
            scored[k - 1] += 1;
            misses[k - 1] += usize::from(score > step.radii[k - 1]);
        }
    }
    (scored, misses)
}

#[test]
fn paper_scenario_report_matches_the_recount_of_its_log() {
    let s = paper();
    for kind in [PlannerKind::AcpRrt, PlannerKind::Rrt] {
        let r = run_closed_loop(&s, kind, 3, recorded()).expect("run");
        let (scored, misses) = recount(&r, s.planner.horizon);
        assert_eq!(r.miscoverage.used.scored, scored, "{kind:?}");
        assert_eq!(r.miscoverage.used.misses, misses, "{kind:?}");
        assert_eq!(r.log.len(), r.steps);
        if kind == PlannerKind::AcpRrt {
            assert!(r.reached, "did not reach the goal in {} steps", r.steps);
            // the shifted obstacles make the gate reject at the end of its first batch
            let warmup = s.gate.expect("gate").warmup as i64;
            assert_eq!(r.gate.switched_at, Some(warmup));
            for st in &r.log {
                assert_eq!(st.mode == CpMode::Adaptive, st.t >= warmup, "step {}", st.t);
                if st.guarantee == Guarantee::Full {
                    assert!(
                        st.next_step_confidence >= s.schedule.start - 1e-12,
                        "step {}",
                        st.t
                    );
                }
            }
        } else {
            // the baseline plans on the raw predictions: every used radius is 0
            assert!(r.log.iter().all(|st| st.radii.iter().all(|&x| x == 0.0)));
            assert_eq!(r.gate.switched_at, None);
            assert!(r.log.iter().all(|st| st.mode == CpMode::Calibrated));
        }
    }
}

const STATIONARY: &str = r#"
history = 8
[world]
bounds = [[0.0, 0.0], [40.0, 40.0]]
[robot]
start = [2.0, 2.0]
radius = 0.3
v_max = 0.3
[goal]
center = [38.0, 38.0]
radius = 0.5
[planner]
horizon = 5
iterations = 200
max_steps = 300
[confidence]
start = 0.9
end = 0.9
[conformal]
miscoverage = 0.1
[conformal.simulate]
samples = 400
seed = 5
[[obstacle]]
radius = 0.5
motion = "noisy-velocity"
start = [20.0, 30.0]
velocity = [0.1, 0.0]
noise = 0.2
"#;

#[test]
fn the_predictor_sees_the_calibration_s_window_of_history_plus_one_positions() {
    // the simulated calibration predicts every sample from `history + 1` positions (or the
    // LSTM's trained 8, if fewer); the loop gave the predictor its whole past (history + 1 +
    // t positions), so a linear fit spanned the run so far and no calibration score was of
    // the predictions it made
    use cpnav_predict::{LinearFit, Predictor, Scene, lstm::LstmPredictor};
    let path =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../datasets/scenarios/acp-rrt-paper.toml");
    let lstm = LstmPredictor::shipped(Scene::Eth);
    let cases: [(&str, &dyn Predictor, usize); 2] = [("linear", &LinearFit, 9), ("lstm", &lstm, 8)];
    for (name, model, window) in cases {
        let text = std::fs::read_to_string(&path).expect("paper scenario")
            + &format!("\n[predictor]\nname = \"{name}\"\n");
        let mut s = parse_scenario(&text, &path).expect("valid");
        assert_eq!(s.history, 8);
        s.planner.iterations = 200;
        s.max_steps = 30;
        let r = run_closed_loop(&s, PlannerKind::AcpRrt, 0, recorded()).expect("runs");
        let h = s.planner.horizon;
        let mut checked = 0;
        for t in window..r.log.len() {
            let pred = r.log[t].predictions.as_ref().expect("recorded");
            // one batch of every obstacle, as the loop predicts them (an LSTM row alone is a
            // matrix-vector product in faer, summed in another order than the batch's GEMM)
            let pasts: Vec<Vec<Point2>> = (0..pred.len())
                .map(|i| {
                    (t + 1 - window..=t)
                        .map(|u| r.log[u].obstacles[i])
                        .collect()
                })
                .collect();
            let want = model.predict_batch(&pasts, h).expect("predicts");
            for (i, (p, w)) in pred.iter().zip(&want).enumerate() {
                assert_eq!(p, w, "{name}: step {t}, obstacle {i}");
                checked += 1;
            }
        }
        assert!(checked > 30, "{name}: {checked}");
    }
}

#[test]
fn stationary_scenario_ends_near_the_target_miscoverage() {
    // the obstacle's noise is the calibration's: split CP covers at 1 - 0.1 per horizon
    let s = parse_scenario(STATIONARY, Path::new("stationary.toml")).expect("scenario");
    let mut pooled = Vec::new();
    for seed in 0..4 {
        let r = run_closed_loop(&s, PlannerKind::AcpRrt, seed, recorded()).expect("run");
        let (scored, misses) = recount(&r, 5);
        assert_eq!(r.miscoverage.used.misses, misses);
        assert_eq!(r.miscoverage.used.scored, scored);
        pooled.push(r.miscoverage.used.pooled.expect("scored"));
    }
    let mean = pooled.iter().sum::<f64>() / pooled.len() as f64;
    // ~4 x 5 x 300 dependent indicators: a band of +-0.04 around 0.1
    assert!((mean - 0.1).abs() < 0.04, "{pooled:?}");
}

#[test]
fn same_seed_same_report() {
    let s = paper();
    for kind in [PlannerKind::AcpRrt, PlannerKind::Rrt] {
        let a = run_closed_loop(&s, kind, 11, quiet()).expect("run");
        let b = run_closed_loop(&s, kind, 11, quiet()).expect("run");
        assert_eq!(
            serde_json::to_string(&a).expect("json"),
            serde_json::to_string(&b).expect("json")
        );
        let c = run_closed_loop(&s, kind, 12, quiet()).expect("run");
        assert_ne!(a.log, c.log, "different seeds should differ");
    }
}

/// A one-step scenario at (5, 5) with calibrated radius 2 at every horizon (20 scores of 2.0),
/// robot radius 0.2, v_max 0.5, the given fallback policy, statics and one standing obstacle
/// of radius 0.5 at `obstacle`.
fn one_step(fallback: &str, statics: &str, obstacle: [f64; 2]) -> Scenario {
    let dir = tempfile::tempdir().expect("tmp");
    std::fs::write(
        dir.path().join("s.csv"),
        "h1\n".to_string() + &"2.0\n".repeat(20),
    )
    .expect("write");
    let text = format!(
        r#"
history = 2
[world]
bounds = [[0.0, 0.0], [10.0, 10.0]]
{statics}
[robot]
start = [5.0, 5.0]
radius = 0.2
v_max = 0.5
[goal]
center = [9.0, 9.0]
radius = 0.3
[planner]
horizon = 5
iterations = 200
max_steps = 1
waits = false
fallback = {fallback}
[confidence]
start = 0.9
end = 0.9
[conformal]
miscoverage = 0.1
scores = "s.csv"
[[obstacle]]
radius = 0.5
motion = "scripted"
path = [[{}, {}]]
"#,
        obstacle[0], obstacle[1]
    );
    parse_scenario(&text, &dir.path().join("one-step.toml")).expect("scenario")
}

/// Four walls 1e-6 from the robot's disc at (5, 5): no motion is possible, standing is.
const CAGE: &str = r#"
[[world.static]]
shape = "box"
center = [4.299999, 5.0]
half_extents = [0.5, 1.0]
[[world.static]]
shape = "box"
center = [5.700001, 5.0]
half_extents = [0.5, 1.0]
[[world.static]]
shape = "box"
center = [5.0, 4.299999]
half_extents = [1.0, 0.5]
[[world.static]]
shape = "box"
center = [5.0, 5.700001]
half_extents = [1.0, 0.5]
"#;

#[test]
fn every_degraded_operation_path_is_reached_and_labelled() {
    // clearance needed: 0.2 + 0.5 + radius; radius 2 (full), 1 (half)
    let cases: Vec<(&str, &str, [f64; 2], &str)> = vec![
        // caged: the tree cannot move; standing is 3.5 > 2.7 from the obstacle: wait
        ("[\"wait\", \"escape\"]", CAGE, [8.5, 5.0], "wait"),
        // 2.0 away: every place the first step reaches is < 2.7 away, but > 1.7: half radius
        (
            "[\"wait\", \"shrink:0.5\", \"escape\"]",
            "",
            [7.0, 5.0],
            "degraded",
        ),
        // 1.0 away: even half the radius fails (1.5 < 1.7): the escape step
        (
            "[\"wait\", \"shrink:0.5\", \"escape\"]",
            "",
            [6.0, 5.0],
            "escape",
        ),
        // no rung left: stuck
        ("[\"shrink:0.5\"]", "", [6.0, 5.0], "stuck"),
    ];
    for (fallback, statics, obstacle, want) in cases {
        let s = one_step(fallback, statics, obstacle);
        let r = run_closed_loop(&s, PlannerKind::AcpRrt, 1, quiet()).expect("run");
        let st = &r.log[0];
        assert_eq!(
            st.guarantee.label(),
            want,
            "{fallback} {obstacle:?}: {:?}",
            st.guarantee
        );
        match st.guarantee {
            Guarantee::Degraded { scale } => {
                assert_eq!(scale, 0.5);
                assert!(st.radii.iter().all(|&x| x == 1.0), "{:?}", st.radii);
                assert!(!st.collision);
            }
            Guarantee::Wait => {
                assert!(st.radii.iter().all(|&x| x == 2.0));
                assert_eq!(r.log.len(), 1);
                assert!(!st.collision);
            }
            Guarantee::Escape => {
                assert!(st.radii.iter().all(|&x| x == 0.0));
                assert!(
                    st.clearance > 0.0,
                    "the escape step keeps clear of the obstacle"
                );
            }
            Guarantee::Stuck => assert!(st.radii.iter().all(|&x| x == 0.0)),
            other => panic!("{other:?}"),
        }
        assert_eq!(r.guarantees.full, 0);
    }
    // the default policy on the 2.0 case: wait fails, shrink to 1/2 works
    let mut s = one_step("[\"escape\"]", "", [7.0, 5.0]);
    s.planner.fallback = cpnav_sampling::DEFAULT_FALLBACK.to_vec();
    let r = run_closed_loop(&s, PlannerKind::AcpRrt, 1, quiet()).expect("run");
    assert_eq!(r.log[0].guarantee, Guarantee::Degraded { scale: 0.5 });
    assert_eq!(s.planner.fallback[0], Fallback::Wait);
}

/// Crossing problem 172: an obstacle starts 0.15 m (clearance) beside the robot and moves
/// across its way, with its velocity still unknown at `t = 0`, so no motion keeps even a
/// quarter of the margin. Planning on the raw predictions (`shrink:0`), which have it
/// standing, drives into its path; the default policy escapes first and succeeds.
#[test]
fn the_default_policy_escapes_before_it_trusts_the_raw_predictions() {
    let mut s = crossing_scenario(172, false).expect("scenario");
    assert_eq!(
        s.planner.fallback,
        cpnav_sampling::DEFAULT_FALLBACK.to_vec()
    );
    let r = run_closed_loop(&s, PlannerKind::AcpRrt, 172, quiet()).expect("run");
    assert!(
        r.success,
        "default: reached {}, {} collisions",
        r.reached, r.collisions
    );
    assert_eq!(
        r.log[0].guarantee,
        Guarantee::Escape,
        "the first step escapes"
    );
    s.planner.fallback = vec![
        Fallback::Wait,
        Fallback::Shrink { scale: 0.5 },
        Fallback::Shrink { scale: 0.25 },
        Fallback::Shrink { scale: 0.0 },
        Fallback::Escape,
    ];
    let r = run_closed_loop(&s, PlannerKind::AcpRrt, 172, quiet()).expect("run");
    assert_eq!(r.log[0].guarantee, Guarantee::Degraded { scale: 0.0 });
    assert!(r.collisions > 0, "shrink:0 first collides");
}

#[test]
fn posthoc_retries_replan_the_baseline_until_the_check_passes_or_the_budget_ends() {
    let s = paper();
    let r = run_closed_loop(&s, PlannerKind::Rrt, 0, quiet()).expect("run");
    let failed: Vec<_> = r
        .log
        .iter()
        .filter(|st| st.guarantee == Guarantee::Posthoc { passed: false })
        .collect();
    assert!(
        !failed.is_empty(),
        "some post-hoc check fails on the paper scenario"
    );
    for st in &failed {
        assert_eq!(
            st.posthoc_replans, s.planner.posthoc_retries,
            "step {}",
            st.t
        );
    }
    let mut no_retry = s.clone();
    no_retry.planner.posthoc_retries = 0;
    let r0 = run_closed_loop(&no_retry, PlannerKind::Rrt, 0, quiet()).expect("run");
    assert!(r0.log.iter().all(|st| st.posthoc_replans == 0));
}

fn crossing_runs(seeds: std::ops::Range<u64>) -> [(usize, usize); 3] {
    let mut out = [(0, 0); 3];
    for seed in seeds {
        for (i, (kind, gate)) in [
            (PlannerKind::AcpRrt, false),
            (PlannerKind::AcpRrt, true),
            (PlannerKind::Rrt, false),
        ]
        .into_iter()
        .enumerate()
        {
            let s = crossing_scenario(seed, gate).expect("crossing");
            let r = run_closed_loop(&s, kind, seed, recorded()).expect("run");
            if !r.success {
                eprintln!(
                    "crossing {seed} {} gate {gate}: reached {} after {} steps, {} collisions, {:?}",
                    kind.name(),
                    r.reached,
                    r.steps,
                    r.collisions,
                    r.guarantees
                );
            }
            out[i].0 += usize::from(r.success);
            out[i].1 += usize::from(r.collisions > 0);
            // a full-margin step never collides with an obstacle whose predictions were exact
            for (t, st) in r.log.iter().enumerate() {
                if !(st.guarantee.is_full() && st.collision) {
                    continue;
                }
                let next = r
                    .log
                    .get(t + 1)
                    .map_or(&r.final_obstacles, |n| &n.obstacles);
                let pred = st.predictions.as_ref().expect("recorded");
                let exact = pred
                    .iter()
                    .zip(next)
                    .all(|(p, q)| (p[0][0] - q[0]).abs() < 1e-9 && (p[0][1] - q[1]).abs() < 1e-9);
                assert!(
                    !exact,
                    "seed {seed} step {t}: full margin, exact prediction, collision"
                );
            }
        }
    }
    out
}

#[test]
fn acp_rrt_gives_way_on_crossings_at_least_as_often_as_the_baseline() {
    let n = 12;
    let [plain, gated, baseline] = crossing_runs(0..n);
    let n = n as usize;
    // small seeded sample: the long-tests feature runs 200 problems (before the Mondrian
    // calibration ACP-RRT reached 10 of these 12: it gave up next to parked obstacles)
    assert!(
        plain.0 >= baseline.0,
        "acp-rrt {plain:?} vs rrt {baseline:?}"
    );
    assert!(
        gated.0 >= baseline.0,
        "acp-rrt+gate {gated:?} vs rrt {baseline:?}"
    );
    assert!(
        plain.0 * 100 >= 95 * n && gated.0 * 100 >= 95 * n,
        "acp-rrt {plain:?}, acp-rrt+gate {gated:?} of {n}"
    );
}

#[cfg(feature = "long-tests")]
#[test]
fn crossing_family_of_200() {
    let [plain, gated, baseline] = crossing_runs(0..200);
    assert!(
        plain.0 >= baseline.0 && gated.0 >= baseline.0,
        "{plain:?} {gated:?} {baseline:?}"
    );
    assert!(plain.0 >= 190 && gated.0 >= 190, "{plain:?} {gated:?}");
}

#[test]
fn posthoc_retries_above_the_cap_are_refused_not_clamped() {
    let with = |r: usize| {
        STATIONARY.replace(
            "iterations = 200",
            &format!("iterations = 200\nposthoc_retries = {r}"),
        )
    };
    let s = parse_scenario(&with(100), Path::new("s.toml")).expect("at the cap");
    assert_eq!(s.planner.posthoc_retries, 100);
    for r in [101, usize::MAX] {
        let e = parse_scenario(&with(r), Path::new("s.toml"))
            .expect_err("above the cap")
            .to_string();
        assert!(e.contains("posthoc_retries") && e.contains("100"), "{e}");
    }
}

#[test]
fn sizes_that_multiply_past_the_cap_and_bad_time_limits_are_refused_naming_the_keys() {
    let refused = |text: String| {
        parse_scenario(&text, Path::new("s.toml"))
            .expect_err("refused")
            .to_string()
    };
    // each factor within its own range, the product not (16 GB of scores, 80 GB of log)
    let e = refused(
        STATIONARY
            .replace("horizon = 5", "horizon = 300")
            .replace("samples = 400", "samples = 100000")
            .replace("max_steps = 300", "max_steps = 1"),
    );
    assert!(
        e.contains("conformal.simulate.samples x planner.horizon = 100000 x 300"),
        "{e}"
    );
    let e = refused(
        STATIONARY
            .replace("max_steps = 300", "max_steps = 1000000")
            .replace("horizon = 5", "horizon = 100"),
    );
    assert!(
        e.contains("planner.max_steps x planner.horizon = 1000000 x 100"),
        "{e}"
    );
    // every obstacle's true path over the run is held (and logged): 30 obstacles over 10^6
    // steps asked for 3 x 10^7 positions up front, which a 1 MB file of 20,000 asked 10^3 times
    let many = STATIONARY
        .replace("max_steps = 300", "max_steps = 1000000")
        .replace("horizon = 5", "horizon = 1")
        + &"[[obstacle]]\nradius = 0.1\nmotion = \"scripted\"\npath = [[15.0, 15.0]]\n".repeat(29);
    let e = refused(many);
    assert!(
        e.contains(
            "30 obstacles x (history + planner.max_steps + planner.horizon + 3) = 30 x 1000012"
        ),
        "{e}"
    );
    let e = refused(
        STATIONARY
            .replace("horizon = 5", "horizon = 5000")
            .replace("max_steps = 300", "max_steps = 1"),
    );
    assert!(
        e.contains("1 obstacles x planner.horizon^2 = 1 x 5000^2"),
        "{e}"
    );
    // a Mondrian calibration draws prediction times up to max_steps: 100000 samples over
    // 10^6 steps simulated 10^11 positions (minutes) before the first step
    let e = refused(
        STATIONARY
            .replace("samples = 400", "samples = 100000")
            .replace("max_steps = 300", "max_steps = 1000000")
            .replace("horizon = 5", "horizon = 20")
            .replace("miscoverage = 0.1", "miscoverage = 0.1\nparked_step = 0.05"),
    );
    assert!(
        e.contains("conformal.simulate: 100000 samples x 1 obstacles")
            && e.contains("must be at most 200000000"),
        "{e}"
    );
    // a limit no clock holds was a panic (Duration / Instant overflow)
    for ms in ["1e30", "1e22", "-1.0", "nan"] {
        let e = refused(STATIONARY.replace(
            "iterations = 200",
            &format!("iterations = 200\ntime_limit_ms = {ms}"),
        ));
        assert!(
            e.contains("planner.time_limit_ms") && e.contains("at most 86400000"),
            "{ms}: {e}"
        );
    }
    let ok = STATIONARY
        .replace(
            "iterations = 200",
            "iterations = 200\ntime_limit_ms = 86400000",
        )
        .replace("max_steps = 300", "max_steps = 3");
    let s = parse_scenario(&ok, Path::new("s.toml")).expect("a day is allowed");
    run_closed_loop(&s, PlannerKind::AcpRrt, 0, RunOptions::default()).expect("runs");
}

#[test]
fn a_gate_level_of_1_or_more_is_refused_before_a_mondrian_layer_divides_it() {
    // an obstacle that stops: `parked_step` makes two groups, each gated at level / 2, and a
    // level of 2 was accepted as two gates at 1
    let gated = |level: &str| {
        format!(
            r#"
history = 2
[world]
bounds = [[0.0, 0.0], [10.0, 10.0]]
[robot]
start = [1.0, 5.0]
radius = 0.3
v_max = 1.0
[goal]
center = [9.0, 5.0]
radius = 0.5
[planner]
horizon = 10
iterations = 200
max_steps = 20
[gate]
warmup = 8
level = {level}
block = 2
permutations = 99
[confidence]
start = 0.95
end = 0.8
[conformal]
miscoverage = 0.1
parked_step = 0.05
[conformal.simulate]
samples = 300
seed = 1
[[obstacle]]
radius = 0.5
motion = "scripted"
path = [[5.0, 5.0], [5.0, 6.0], [5.0, 7.0]]
"#
        )
    };
    parse_scenario(&gated("0.1"), Path::new("s.toml")).expect("a level in (0, 1)");
    for level in ["2.0", "1.0", "0.0"] {
        let e = parse_scenario(&gated(level), Path::new("s.toml"))
            .expect_err("refused")
            .to_string();
        let shown = level.trim_end_matches(".0");
        assert!(
            e.contains(&format!("gate.level = {shown}: must be in (0, 1)")),
            "{e}"
        );
    }
}

#[test]
fn bad_acp_settings_name_the_scenario_key() {
    for (line, key) in [
        ("kappa = 0.0", "acp.kappa"),
        ("kappa = -1.0", "acp.kappa"),
        ("lambda_min = 0.0", "acp.lambda_min"),
        ("lambda_min = 2.0\nlambda_max = 1.0", "acp.lambda_max"),
        ("lambda0 = 1000.0", "acp.lambda0"),
    ] {
        let text = format!("{STATIONARY}\n[acp]\n{line}\n");
        let e = parse_scenario(&text, Path::new("s.toml"))
            .expect_err(line)
            .to_string();
        assert!(e.contains(key) && e.contains("s.toml"), "{line}: {e}");
    }
}

#[test]
fn a_bad_replay_obstacle_names_the_scenario_key_and_no_line_zero() {
    let dir = tempfile::tempdir().expect("tmp");
    std::fs::write(dir.path().join("one.txt"), "780 1 0.0 0.0\n790 1 0.1 0.0\n").expect("tracks");
    for (tracks, ped, key) in [
        ("nope.txt", 1, "obstacle[1].tracks"),
        ("one.txt", 99, "obstacle[1].ped"),
    ] {
        let text = format!(
            "{STATIONARY}\n[[obstacle]]\nradius = 0.3\nmotion = \"replay\"\ntracks = \"{tracks}\"\nped = {ped}\nframe_start = 780\n"
        );
        let e = parse_scenario(&text, &dir.path().join("s.toml"))
            .expect_err(tracks)
            .to_string();
        assert!(e.contains(key) && e.contains(tracks), "{e}");
        assert!(!e.contains("line 0"), "{e}");
    }
}
