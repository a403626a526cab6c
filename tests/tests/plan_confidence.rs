//! `cpnav-discrete` on the bundled `room-32-32-4` scenario, checked against an independent
//! recomputation from the obstacle paths and the raw scores file: the level of every
//! `(cell, t)` in the confidence field, and the per-step confidences, levels and union bound
//! (`cpnav_conformal::union_bound`, paper Theorem 1) of the plans of both planners.

use cpnav_conformal::{ConfidenceForm, union_bound};
use cpnav_discrete::{BLOCKED, ConfidenceField, Planner, Problem, load_scenario, plan};

/// The score rows of `datasets/scenarios/room-32-32-4-scores.csv`, parsed here with `str`
/// alone (header `h1..hK`, one calibration sample per line).
fn raw_scores() -> Vec<Vec<f64>> {
    let path = cpnav_integration::dataset("scenarios/room-32-32-4-scores.csv");
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let k = lines.next().unwrap().split(',').count();
    let rows: Vec<Vec<f64>> = lines
        .filter(|l| !l.trim().is_empty())
        .map(|l| l.split(',').map(|x| x.trim().parse().unwrap()).collect())
        .collect();
    assert!(rows.iter().all(|r| r.len() == k));
    rows
}

/// The scenario, with its scores file checked to be the one [`raw_scores`] reads.
fn room(robot_radius: f64) -> Problem {
    let scenario = cpnav_integration::dataset("scenarios/room-32-32-4.toml");
    let text = std::fs::read_to_string(&scenario).unwrap();
    assert!(text.contains("scores = \"room-32-32-4-scores.csv\""));
    assert!(text.contains("radius = 0.0"));
    let mut problem = load_scenario(&scenario, ConfidenceForm::FiniteSample).unwrap();
    assert_eq!(problem.robot_radius, 0.0);
    problem.robot_radius = robot_radius;
    problem
}

/// `c(x, y, t) = #{j : R_j(min(t, K)) <= d} / (n + 1)`, `d` the smallest distance from the cell
/// to an obstacle disc at `t` (each obstacle held at its last position) less the robot radius.
fn recompute(problem: &Problem, scores: &[Vec<f64>], x: usize, y: usize, t: usize) -> f64 {
    let mut d = f64::INFINITY;
    for o in &problem.obstacles {
        let [cx, cy] = o.path[t.min(o.path.len() - 1)];
        d = d.min((x as f64 - cx).hypot(y as f64 - cy) - o.radius);
    }
    d -= problem.robot_radius;
    let column = t.min(scores[0].len()) - 1;
    let count = scores.iter().filter(|r| r[column] <= d).count();
    count as f64 / (scores.len() + 1) as f64
}

const LEVELS: [f64; 3] = [0.95, 0.9, 0.8];

/// The index of the largest level `<= c`.
fn level_index(c: f64) -> Option<usize> {
    LEVELS.iter().position(|&level| level <= c)
}

#[test]
fn field_levels_match_a_direct_evaluation_everywhere() {
    let scores = raw_scores();
    // as bundled, and a robot of radius 2 (larger regions below the obstacle-free level)
    for robot_radius in [0.0, 2.0] {
        let problem = room(robot_radius);
        assert_eq!(problem.scores.samples(), scores.len());
        assert_eq!(problem.levels.as_slice(), LEVELS);
        let field = ConfidenceField::build(&problem, Some(LEVELS.len() - 1));
        let (w, h) = (problem.grid.width(), problem.grid.height());
        let mut below_free = 0;
        for t in 1..=problem.horizon {
            for y in 0..h {
                for x in 0..w {
                    let code = field.code(y * w + x, t);
                    if !problem.grid.is_passable(x as i64, y as i64) {
                        assert_eq!(code, BLOCKED);
                        continue;
                    }
                    let c = recompute(&problem, &scores, x, y, t);
                    let want = level_index(c).map_or(BLOCKED, |l| l as u8);
                    assert_eq!(
                        code, want,
                        "robot radius {robot_radius}: ({x}, {y}, t = {t}), c = {c}"
                    );
                    below_free += usize::from(code != 0);
                }
            }
        }
        assert!(
            below_free > 1000,
            "robot radius {robot_radius}: {below_free}"
        );
    }
}

#[test]
fn room_plans_match_an_independent_recomputation() {
    let scores = raw_scores();
    let free = scores.len() as f64 / (scores.len() + 1) as f64;
    for robot_radius in [0.0, 2.0] {
        let problem = room(robot_radius);
        let mut arrivals = Vec::new();
        for planner in [Planner::CpSipp, Planner::SpaceTimeAStar] {
            let what = format!("{planner:?}, robot radius {robot_radius}");
            let out = plan(&problem, planner).unwrap();
            let report = out.report.expect("the room scenario has a plan");
            assert!(report.fault.is_none(), "{what}: {:?}", report.fault);
            let path = out.path.expect("a plan has a path");
            assert_eq!(path.len(), report.steps.len());
            assert_eq!(path.first(), Some(&problem.start));
            assert_eq!(path.last(), Some(&problem.goal));
            assert!(path.len() <= problem.horizon + 1);
            // auto: the highest level has a plan in this scenario
            assert_eq!(out.min_confidence, 0.95, "{what}");

            let mut confidences = Vec::new();
            for (t, (step, &(x, y))) in report.steps.iter().zip(&path).enumerate() {
                assert_eq!((step.x, step.y, step.t), (x, y, t));
                assert!(problem.grid.is_passable(x as i64, y as i64));
                if t == 0 {
                    assert!(step.level.is_none());
                    continue;
                }
                let (px, py) = path[t - 1];
                assert!(
                    px.abs_diff(x) <= 1 && py.abs_diff(y) <= 1,
                    "{what}: ({px}, {py}) -> ({x}, {y}) is not an 8-connected move"
                );
                let c = recompute(&problem, &scores, x, y, t);
                assert!(
                    (step.confidence - c).abs() < 1e-12,
                    "{what}, t = {t}: reported {} vs recomputed {c}",
                    step.confidence
                );
                let l = level_index(c).expect("an admissible step has a level");
                assert_eq!(step.level, Some(LEVELS[l]), "{what}, t = {t}");
                assert!(LEVELS[l] >= out.min_confidence);
                confidences.push(c);
            }
            // Theorem 1: P(some step unsafe) <= min(1, sum_t (1 - c_t))
            let bound = confidences.iter().map(|c| 1.0 - c).sum::<f64>().min(1.0);
            assert!(
                (report.violation_bound - bound).abs() < 1e-9,
                "{what}: {} vs {bound}",
                report.violation_bound
            );
            assert_eq!(report.violation_bound, union_bound(confidences.clone()));
            let lowest = confidences.iter().copied().fold(1.0, f64::min);
            assert!((report.lowest_confidence - lowest).abs() < 1e-12);
            if robot_radius > 0.0 {
                // the wide robot's plan passes close to moving obstacles
                assert!(lowest < free, "{what}: every step is obstacle-free");
            }
            arrivals.push(path.len() - 1);
        }
        // gamma = 0: both planners minimise the arrival time
        assert_eq!(problem.gamma, 0.0);
        assert_eq!(arrivals[0], arrivals[1], "robot radius {robot_radius}");
    }
}
