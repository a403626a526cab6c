//! Regression tests of the hardening issue for the grid scenario, the MovingAI reader and the
//! planners' state budget, each named after the case it pins down.

use cpnav_conformal::{CalibratedScores, ConfidenceForm, ConfidenceLevels, ScoreTable};
use cpnav_discrete::{
    Connectivity, DEFAULT_MAX_STATES, DiscObstacle, DiscreteError, FieldMode, GoalMode, Grid,
    MAX_HORIZON, MinConfidence, PlanLimits, Planner, Problem, parse_scenario, plan,
    plan_with_limits,
};
use std::path::PathBuf;

const BASE: &str = r#"
[map]
rows = [".....", ".....", "....."]
connectivity = 4
[robot]
start = [0, 0]
goal = [4, 2]
[time]
horizon = 20
[conformal]
scores = [[0.1], [0.2], [0.3]]
confidence_levels = [0.5]
min_confidence = "auto"
[[obstacles]]
radius = 0.5
path = [[2.0, 1.0], [2.0, 1.5]]
"#;

fn parse_err(text: &str) -> String {
    parse_scenario(text, "s.toml", ".", ConfidenceForm::default())
        .unwrap_err()
        .to_string()
}

#[test]
fn the_base_scenario_parses() {
    parse_scenario(BASE, "s.toml", ".", ConfidenceForm::default()).unwrap();
}

#[test]
fn start_with_three_coordinates_is_an_error() {
    let e = parse_err(&BASE.replace("start = [0, 0]", "start = [0, 0, 7]"));
    assert!(
        e.contains("s.toml") && e.contains("line 6") && e.contains("3 coordinates"),
        "{e}"
    );
    let e = parse_err(&BASE.replace("goal = [4, 2]", "goal = [4]"));
    assert!(e.contains("line 7") && e.contains("1 coordinates"), "{e}");
}

#[test]
fn obstacle_path_point_with_three_coordinates_is_an_error() {
    let e = parse_err(&BASE.replace("[2.0, 1.5]]", "[2.0, 1.5, 9.0]]"));
    assert!(
        e.contains("s.toml") && e.contains("line 16") && e.contains("3 coordinates"),
        "{e}"
    );
}

#[test]
fn scores_5_names_the_key_not_a_serde_internal() {
    let e = parse_err(&BASE.replace("scores = [[0.1], [0.2], [0.3]]", "scores = 5"));
    assert!(
        e.contains("s.toml") && e.contains("line 11") && e.contains("scores file name"),
        "{e}"
    );
    assert!(!e.contains("untagged") && !e.contains("RawScores"), "{e}");
    let e = parse_err(&BASE.replace("radius = 0.5", "radius = \"big\""));
    assert!(e.contains("a number") && !e.contains("untagged"), "{e}");
    let e = parse_err(&BASE.replace("min_confidence = \"auto\"", "min_confidence = [1]"));
    assert!(e.contains("\"auto\"") && !e.contains("untagged"), "{e}");
}

#[test]
fn inline_rows_with_unknown_characters_name_the_row() {
    let e = parse_err(&BASE.replace(
        "\".....\", \".....\", \".....\"",
        "\".....\", \"..#..\", \".....\"",
    ));
    assert!(e.contains("map.rows") && e.contains("row 1"), "{e}");
}

fn scores_table(horizon: usize) -> CalibratedScores {
    let rows: Vec<Vec<f64>> = (1..=9).map(|j| vec![0.1 * j as f64; horizon]).collect();
    CalibratedScores::new(&ScoreTable::from_rows(&rows).unwrap())
}

/// A goal that is never admissible: an obstacle parked on it for ever.
fn never_admissible(horizon: usize) -> Problem {
    Problem {
        grid: Grid::open(32, 32).unwrap(),
        connectivity: Connectivity::Eight,
        start: (0, 0),
        goal: (31, 31),
        robot_radius: 0.0,
        horizon,
        scores: scores_table(1),
        levels: ConfidenceLevels::new(&[0.9, 0.8]).unwrap(),
        min_confidence: MinConfidence::Value(0.8),
        gamma: 0.0,
        goal_mode: GoalMode::Arrive,
        obstacles: vec![DiscObstacle {
            radius: 0.5,
            path: vec![[31.0, 31.0]],
        }],
        form: ConfidenceForm::FiniteSample,
    }
}

#[test]
fn st_astar_horizon_10m_never_admissible_goal_hits_the_state_budget() {
    let p = never_admissible(MAX_HORIZON);
    let limits = PlanLimits {
        max_states: 200_000,
    };
    let e = plan_with_limits(&p, Planner::SpaceTimeAStar, FieldMode::Lazy, limits).unwrap_err();
    assert!(
        matches!(
            e,
            DiscreteError::Budget {
                planner: "st-astar",
                max_states: 200_000
            }
        ),
        "{e}"
    );
    assert!(e.to_string().contains("max_states"), "{e}");
    // cp-sipp decides "no path" well inside the default budget
    let out = plan(&p, Planner::CpSipp).unwrap();
    assert!(out.report.is_none());
}

#[test]
fn berlin_1_256_with_h_5000_plans_under_the_default_budget() {
    let path =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../datasets/movingai/Berlin_1_256.map");
    let grid = Grid::read_movingai(path).unwrap();
    let horizon = 5000;
    // a row of Berlin_1_256-even-1.scen: (87, 83) -> (107, 246), octile length 171.28;
    // obstacles walking along the route's middle
    let obstacles = (0..20)
        .map(|i| DiscObstacle {
            radius: 0.5,
            path: (0..=200)
                .map(|t| [90.0 + i as f64 + 0.1 * t as f64, 150.0 + 0.05 * t as f64])
                .collect(),
        })
        .collect();
    let p = Problem {
        grid,
        connectivity: Connectivity::Eight,
        start: (87, 83),
        goal: (107, 246),
        robot_radius: 0.0,
        horizon,
        scores: scores_table(horizon),
        levels: ConfidenceLevels::new(&[0.9, 0.8]).unwrap(),
        min_confidence: MinConfidence::Auto,
        gamma: 0.0,
        goal_mode: GoalMode::Stay,
        obstacles,
        form: ConfidenceForm::FiniteSample,
    };
    for planner in [Planner::CpSipp, Planner::SpaceTimeAStar] {
        let out = plan(&p, planner).unwrap();
        let report = out.report.expect("a plan");
        assert!(report.fault.is_none());
        assert!(
            (out.expanded as usize) < DEFAULT_MAX_STATES / 10,
            "{}",
            out.expanded
        );
    }
}

#[test]
fn fifty_thousand_obstacles_over_h_10m_are_refused_not_a_hang() {
    let mut p = never_admissible(MAX_HORIZON);
    p.obstacles = (0..50_000)
        .map(|i| DiscObstacle {
            radius: 0.3,
            path: vec![[(i % 30) as f64, (i / 30 % 30) as f64 + 0.5]],
        })
        .collect();
    let e = plan(&p, Planner::CpSipp).unwrap_err().to_string();
    assert!(
        e.contains("obstacles") && e.contains("obstacle-steps"),
        "{e}"
    );
    // the largest legitimate use is far inside the cap
    const { assert!(200 * 5000 < cpnav_discrete::MAX_OBSTACLE_STEPS) };
}
