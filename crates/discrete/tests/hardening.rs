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

/// The audit's case of a robot radius of 1e300: the message said "collides with an obstacle
/// (clearance -1000...0)" with 301 digits; it is short and names the robot radius as the cause.
#[test]
fn a_huge_robot_radius_is_named_as_the_cause_of_a_start_collision() {
    let mut p = never_admissible(20);
    p.robot_radius = 1e300;
    let e = p.validate().unwrap_err().to_string();
    assert!(
        e.contains("robot.start") && e.contains("collides") && e.contains("robot radius alone"),
        "{e}"
    );
    assert!(
        e.contains("robot.radius = 1e300") && e.contains("clearance -1e300"),
        "{e}"
    );
    assert!(e.len() < 300 && !e.contains("00000000"), "{e}");
    // inside an obstacle: said so, with the obstacle and a short clearance
    let mut p = never_admissible(20);
    p.obstacles[0].path = vec![[0.2, 0.0]];
    let e = p.validate().unwrap_err().to_string();
    assert!(
        e.contains("collides with obstacles[0] (centre [0.2, 0], radius 0.5)")
            && e.contains("inside it (clearance -0.3)"),
        "{e}"
    );
    // the robot radius with a start outside the obstacle: the radius is the cause
    let mut p = never_admissible(20);
    p.obstacles[0].path = vec![[2.0, 0.0]];
    p.robot_radius = 1.75;
    let e = p.validate().unwrap_err().to_string();
    assert!(
        e.contains("robot radius alone") && e.contains("1.5 from the edge of the nearest"),
        "{e}"
    );
}

/// Scores whose radii are 0.1, 0.2, ..., 0.9 at every horizon.
fn constant_scores() -> CalibratedScores {
    scores_table(1)
}

/// The audit's A5 case, with moving discs (their paths as long as the horizon): 200 discs of
/// radius 300 over `H = 5000` on a 1000 x 1000 map would need 1.4 x 10^8 index entries (2000 of
/// them asked for gigabytes and aborted); they are counted first and refused. `build_with`
/// builds the index with one bucket instead, and its codes are the direct evaluation's.
#[test]
fn an_obstacle_index_over_its_cap_is_refused_before_it_is_allocated() {
    use cpnav_discrete::{ConfidenceField, MAX_INDEX_ENTRIES};
    let (side, horizon) = (1000usize, 5000usize);
    let mut seed = 7u64;
    let mut next = move || {
        seed = seed
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        (seed >> 11) as f64 / (1u64 << 53) as f64
    };
    let obstacles: Vec<DiscObstacle> = (0..200)
        .map(|_| {
            let mut p = [next() * side as f64, next() * side as f64];
            let mut path = vec![[990.0, 990.0]];
            path.extend((1..=horizon).map(|_| {
                p = [p[0] + next() - 0.5, p[1] + next() - 0.5];
                p
            }));
            DiscObstacle {
                radius: 300.0,
                path,
            }
        })
        .collect();
    let p = Problem {
        grid: Grid::open(side, side).unwrap(),
        connectivity: Connectivity::Eight,
        start: (0, 0),
        goal: (5, 0),
        robot_radius: 0.0,
        horizon,
        scores: constant_scores(),
        levels: ConfidenceLevels::new(&[0.9, 0.8]).unwrap(),
        min_confidence: MinConfidence::Value(0.8),
        gamma: 0.0,
        goal_mode: GoalMode::Arrive,
        obstacles,
        form: ConfidenceForm::FiniteSample,
    };
    let clock = std::time::Instant::now();
    let e = plan(&p, Planner::CpSipp).unwrap_err();
    let DiscreteError::IndexBudget {
        entries,
        max_entries,
    } = e
    else {
        panic!("not the index budget: {e}");
    };
    assert_eq!(max_entries, MAX_INDEX_ENTRIES);
    assert!(entries > MAX_INDEX_ENTRIES, "{entries}");
    let msg = e.to_string();
    assert!(
        msg.contains("obstacle index") && msg.contains("MAX_INDEX_ENTRIES"),
        "{msg}"
    );
    let e =
        ConfidenceField::try_build_with(&p, Some(1), FieldMode::Lazy).expect_err("over the cap");
    assert!(matches!(e, DiscreteError::IndexBudget { .. }), "{e}");
    // the infallible build: one bucket for the map, the same codes
    let field = ConfidenceField::build_with(&p, Some(1), FieldMode::Lazy);
    for (x, y) in [(0, 0), (500, 500), (999, 3)] {
        let cell = y * side + x;
        for t in [1, 2, 17, 2500, horizon] {
            let direct = p.level_index(x, y, t).map_or(u8::MAX, |l| l as u8);
            assert_eq!(field.code(cell, t), direct, "({x}, {y}) at t = {t}");
        }
    }
    assert!(clock.elapsed().as_secs() < 60, "{:?}", clock.elapsed());
}

/// A 64 x 64 open map with one disc of radius 16 in the middle (the audit's B1 case), moving
/// along `path(t)` for `t = 0..len`.
fn one_wide_disc(horizon: usize, len: usize, path: impl Fn(usize) -> [f64; 2]) -> Problem {
    Problem {
        grid: Grid::open(64, 64).unwrap(),
        connectivity: Connectivity::Eight,
        start: (0, 32),
        goal: (63, 32),
        robot_radius: 0.0,
        horizon,
        scores: constant_scores(),
        levels: ConfidenceLevels::new(&[0.9, 0.8]).unwrap(),
        min_confidence: MinConfidence::Value(0.8),
        gamma: 0.0,
        goal_mode: GoalMode::Arrive,
        obstacles: vec![DiscObstacle {
            radius: 16.0,
            path: (0..len).map(path).collect(),
        }],
        form: ConfidenceForm::FiniteSample,
    }
}

/// The audit's B1 repro: a parked disc and `H = 10^6` cost every touched cell near it all `H`
/// steps (4.7 s for 119 expanded states). Past the last path point and score column the codes
/// stay, so a cell costs one step of that tail: the same plan, a few evaluations.
#[test]
fn a_parked_disc_over_a_long_horizon_costs_one_step_per_cell() {
    let p = one_wide_disc(1_000_000, 1, |_| [32.0, 32.0]);
    let clock = std::time::Instant::now();
    for planner in [Planner::CpSipp, Planner::SpaceTimeAStar] {
        let out = plan(&p, planner).unwrap();
        let report = out.report.expect("around the disc");
        assert!(report.fault.is_none());
        // one step per touched cell near the disc (it was 10^6 per cell)
        assert!(out.field_stamped < 10_000, "{}", out.field_stamped);
    }
    // a short horizon gives the same arrival
    let short = one_wide_disc(200, 1, |_| [32.0, 32.0]);
    assert_eq!(
        plan(&short, Planner::CpSipp)
            .unwrap()
            .report
            .unwrap()
            .steps
            .len(),
        plan(&p, Planner::CpSipp)
            .unwrap()
            .report
            .unwrap()
            .steps
            .len()
    );
    assert!(clock.elapsed().as_secs() < 30, "{:?}", clock.elapsed());
}

/// A disc that keeps moving near the route for the whole horizon: each touched cell near it
/// costs up to `H` clearances, which `max_states` did not bound. The field's evaluations now
/// count against `FIELD_EVALUATIONS_PER_STATE x max_states`; the default budget still plans it.
#[test]
fn a_moving_disc_over_a_long_horizon_hits_the_field_budget() {
    use cpnav_discrete::FIELD_EVALUATIONS_PER_STATE;
    let horizon = 100_000;
    let sway = |t: usize| [32.0 + 3.0 * (t as f64 / 10.0).sin(), 32.0];
    let p = one_wide_disc(horizon, horizon + 1, sway);
    for planner in [Planner::CpSipp, Planner::SpaceTimeAStar] {
        let limits = PlanLimits { max_states: 1000 };
        let e = plan_with_limits(&p, planner, FieldMode::Lazy, limits).unwrap_err();
        let DiscreteError::FieldBudget {
            planner: name,
            max_states,
            max_evaluations,
        } = e
        else {
            panic!("not the field budget: {e}");
        };
        assert_eq!((name, max_states), (planner.name(), 1000));
        assert_eq!(max_evaluations, 1000 * FIELD_EVALUATIONS_PER_STATE);
        let msg = e.to_string();
        assert!(
            msg.contains("max_states") && msg.contains("field budget"),
            "{msg}"
        );
    }
    // the default budget decides it
    let out = plan(&p, Planner::CpSipp).unwrap();
    assert!(out.report.is_some_and(|r| r.fault.is_none()));
}

#[test]
fn a_problem_built_by_hand_is_queried_without_a_panic_before_it_is_validated() {
    let mut p = parse_scenario(BASE, "s.toml", ".", ConfidenceForm::default()).unwrap();
    // an obstacle without a path (validate refuses it) indexed path[len - 1] and panicked
    p.obstacles.push(DiscObstacle {
        radius: 0.5,
        path: vec![],
    });
    assert_eq!(p.obstacles[1].position(3), [f64::INFINITY; 2]);
    let d = p.clearance(0, 0, 0);
    assert!(d.is_finite(), "the other obstacle is still there: {d}");
    assert!(p.validate().is_err());
    // coordinates past i64 overflowed the move's difference
    assert!(!p.is_action(1, 0, 1 << 63, 0));
    assert!(p.is_action(0, 0, 1, 0));
    // a horizon past every cap overflowed the length check
    p.horizon = usize::MAX;
    let report = p.evaluate(&[p.start], 0.5);
    assert!(report.fault.is_some());
    // a cell off the map has no neighbours (9 on a 3 x 3 map was given 6)
    let g = Grid::open(3, 3).unwrap();
    assert!(g.neighbours(9, Connectivity::Four).is_empty());
    assert!(g.neighbours(usize::MAX, Connectivity::Eight).is_empty());
    assert_eq!(g.neighbours(4, Connectivity::Four).len(), 4);
}
