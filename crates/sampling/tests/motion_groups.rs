//! Mondrian calibration by motion state (`[conformal] parked_step`): the parked obstacles of
//! the crossing family are no longer walled off by the margins of the moving ones, the layer
//! issues and learns per group, the calibrated regions keep their targets, and the key is
//! checked.

use cpnav_conformal::{Miscoverage, ScoreTable};
use cpnav_sampling::{
    AcpConfig, ConfidenceSchedule, ConformalLayer, MotionGroups, PlannerKind, RunOptions,
    crossing_scenario, crossing_scenario_text, horizon_targets, load_scenario, parse_scenario,
    run_closed_loop, run_conformal_stream,
};
use std::path::Path;

fn quiet() -> RunOptions {
    RunOptions {
        timings: false,
        ..RunOptions::default()
    }
}

/// Crossing problem `seed` calibrated as before the groups: one pooled (marginal) table.
fn pooled_crossing(seed: u64) -> cpnav_sampling::Scenario {
    let text = crossing_scenario_text(seed, false).replace("parked_step = 0.05\n", "");
    let s = parse_scenario(&text, Path::new("crossing.toml")).expect("scenario");
    assert!(s.groups.is_none());
    s
}

/// Crossing problem 3: both obstacles park by step 13, one 2.1 m from the goal. Calibrated
/// on the pooled scores, the radius stays about 1 m per horizon step after they park (the
/// quantile is set by the moments an obstacle starts or stops), the tree never gets deeper
/// than a few nodes next to them, and the robot does not reach the goal in 40 steps. With
/// the groups, the parked group's radii beyond `k = 1` are 0 and it reaches the goal.
#[test]
fn parked_obstacles_no_longer_wall_off_the_goal() {
    let pooled = pooled_crossing(3);
    let r = run_closed_loop(&pooled, PlannerKind::AcpRrt, 3, quiet()).expect("run");
    assert!(!r.reached, "the pooled calibration reaches crossing 3");
    let late = r.log.last().expect("steps");
    assert!(
        late.radii[4] > 3.0,
        "pooled radius at k = 5: {}",
        late.radii[4]
    );

    let grouped = crossing_scenario(3, false).expect("scenario");
    let r = run_closed_loop(&grouped, PlannerKind::AcpRrt, 3, quiet()).expect("run");
    assert!(
        r.success,
        "grouped: reached {} in {} steps, {} collisions",
        r.reached, r.steps, r.collisions
    );
    // once both have parked the parked group's radius at k = 5 is (nearly) 0
    let parked_steps = r.log.iter().filter(|st| st.radii[4] < 0.1).count();
    assert!(parked_steps > 0, "no step used the parked group's radii");
}

/// The calibrated regions keep their targets with the groups: 100 crossing problems, the
/// robot standing at its start for the run's 40 steps (the prediction times the calibration
/// is drawn from), realised miscoverage of the issued regions pooled over the problems at
/// most `1 - c(k - 1)` plus 0.02 at every horizon.
#[test]
fn grouped_regions_keep_their_targets_on_crossing_streams() {
    let first = crossing_scenario(0, false).expect("scenario");
    let h = first.planner.horizon;
    let targets = horizon_targets(&first.schedule, h).expect("targets");
    let (mut scored, mut misses) = (vec![0usize; h], vec![0usize; h]);
    for seed in 0..100 {
        let s = crossing_scenario(seed, false).expect("scenario");
        let (m, _) = run_conformal_stream(&s, seed, s.max_steps).expect("stream");
        for k in 0..h {
            scored[k] += m.issued.scored[k];
            misses[k] += m.issued.misses[k];
        }
    }
    for k in 0..h {
        let realised = misses[k] as f64 / scored[k] as f64;
        eprintln!(
            "k = {}: realised {realised:.4}, target {}",
            k + 1,
            targets[k].value()
        );
        assert!(
            realised <= targets[k].value() + 0.02,
            "k = {}: realised {realised:.3} over {} scores, target {}",
            k + 1,
            scored[k],
            targets[k].value()
        );
    }
}

fn table(scores: &[f64]) -> ScoreTable {
    let rows: Vec<[f64; 2]> = scores.iter().map(|&x| [x, x]).collect();
    ScoreTable::from_rows(&rows).expect("table")
}

/// Each group issues from its own calibration and learns only from its own scores.
#[test]
fn the_layer_issues_and_scores_per_group() {
    let schedule = ConfidenceSchedule::new(0.9, 0.9, 2.0).expect("schedule");
    let moving = table(&(1..=19).map(f64::from).collect::<Vec<_>>());
    let parked = table(&[0.0; 19]);
    let mut layer = ConformalLayer::grouped(
        &[&moving, &parked],
        &schedule,
        2,
        Miscoverage::new(0.1).expect("a"),
        &AcpConfig::default(),
        None,
    )
    .expect("layer");
    assert_eq!(layer.groups(), 2);
    let pred = vec![vec![[0.0, 0.0]; 2]];
    // rank ceil(20 * 0.9) = 18 of the 19 scores
    let r = layer.issue_in(0, [5.0, 5.0], &pred, 0).expect("issue");
    assert_eq!(r, vec![18.0, 18.0]);
    layer.remember(0, pred.clone(), r);
    let r = layer.issue_in(1, [5.0, 5.0], &pred, 1).expect("issue");
    assert_eq!((r.clone(), layer.current_group()), (vec![0.0, 0.0], 1));
    layer.remember(1, pred.clone(), r);
    // the truth 0.5 away: a miss of the parked group's regions only
    layer.observe(2, &[[0.5, 0.0]]).expect("observe");
    let m = layer.miscoverage();
    assert_eq!(m.issued.scored, vec![1, 1]);
    assert_eq!(m.issued.misses, vec![1, 0]);
    assert!(layer.issue_in(3, [5.0, 5.0], &pred, 2).is_err());
}

/// With groups, the gate's block length and last test come from one group: the first that
/// has run a test (group 0 here never does, and its block length was reported as 0 beside
/// group 1's test).
#[test]
fn a_grouped_gate_reports_the_block_and_test_of_one_group() {
    let schedule = ConfidenceSchedule::new(0.9, 0.9, 2.0).expect("schedule");
    let moving = table(&(1..=19).map(f64::from).collect::<Vec<_>>());
    let parked = table(&(1..=19).map(|x| f64::from(x) / 100.0).collect::<Vec<_>>());
    let gate = cpnav_conformal::online::GateSettings {
        horizon: 1,
        window: 4,
        level: 0.5,
        // the automatic length: 0 until a group's first test chooses it
        block: None,
        permutations: 99,
        seed: 3,
    };
    let mut layer = ConformalLayer::grouped(
        &[&moving, &parked],
        &schedule,
        2,
        Miscoverage::new(0.1).expect("a"),
        &AcpConfig::default(),
        Some(gate),
    )
    .expect("layer");
    let pred = vec![vec![[0.0, 0.0]; 2]];
    for t in 0..6 {
        let r = layer.issue_in(t, [5.0, 5.0], &pred, 1).expect("issue");
        layer.remember(t, pred.clone(), r);
        layer
            .observe(t + 1, &[[0.1 * t as f64, 0.0]])
            .expect("observe");
    }
    let state = layer.gate_state().expect("a gate");
    assert!(state.tests >= 1, "{state:?}");
    assert!(state.last.is_some(), "{state:?}");
    assert!(state.block >= 1, "{state:?}");
}

/// The key needs simulated calibration, a finite non-negative value, and leaves scenarios
/// without it (the paper's) ungrouped.
#[test]
fn parked_step_is_checked() {
    let text = crossing_scenario_text(1, false);
    let bad = text.replace("parked_step = 0.05", "parked_step = -1.0");
    let e = parse_scenario(&bad, Path::new("c.toml")).expect_err("negative");
    assert!(e.to_string().contains("conformal.parked_step"), "{e}");
    let bad = text.replace("parked_step = 0.05", "parked_step = nan");
    assert!(parse_scenario(&bad, Path::new("c.toml")).is_err());
    let s = crossing_scenario(1, false).expect("scenario");
    let g = s.groups.as_ref().expect("groups");
    let n: usize = g.tables.iter().map(|t| t.samples()).sum();
    assert_eq!(n, s.calibration.samples());
    assert!(
        g.tables.iter().all(|t| t.samples() >= 19),
        "every group can issue at 0.95"
    );

    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../datasets/scenarios");
    let paper = load_scenario(&dir.join("acp-rrt-paper.toml")).expect("paper");
    assert!(paper.groups.is_none());
    let scores_file = text.replace(
        "[conformal.simulate]\nsamples = 1000\nseed = 1\n",
        "scores = \"scores.csv\"\n",
    );
    assert_ne!(scores_file, text);
    let e = parse_scenario(&scores_file, Path::new("c.toml")).expect_err("scores file");
    assert!(e.to_string().contains("conformal.parked_step"), "{e}");
}

/// The group of a history: moving, standing (never seen moving) or parked (stopped).
#[test]
fn groups_of_observed_histories() {
    let step = 0.05;
    let stopped: &[[f64; 2]] = &[[0.0, 0.0], [1.0, 0.0], [1.0, 0.0]];
    let creeping: &[[f64; 2]] = &[[1.0, 0.0], [1.04, 0.0]];
    let single: &[[f64; 2]] = &[[3.0, 3.0]];
    assert_eq!(
        MotionGroups::group_of(step, [stopped]),
        MotionGroups::PARKED
    );
    assert_eq!(
        MotionGroups::group_of(step, [creeping]),
        MotionGroups::STANDING
    );
    assert_eq!(
        MotionGroups::group_of(step, [single]),
        MotionGroups::STANDING
    );
    assert_eq!(
        MotionGroups::group_of(0.01, [creeping]),
        MotionGroups::MOVING
    );
}
