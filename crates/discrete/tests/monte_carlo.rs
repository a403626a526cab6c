//! Monte Carlo check of Theorem 1 on returned plans: true obstacle positions are the prediction
//! plus an error trajectory drawn from the same distribution as the calibration errors; the
//! empirical collision rate of each plan must not exceed its reported union bound (within a
//! binomial tolerance), and no step may collide more often than `1 - c(s_j, j)` allows. Both
//! are one-sided; a second test checks each confidence both ways against the coverage of its
//! own event, `R(t) <= d(s, t)`, on the plans' steps and on cells at confidences 0.5-0.97 (it
//! fails for a confidence taken at horizon `t + 1`, or at 0.9 times the clearance, which the
//! one-sided checks let pass).

use cpnav_conformal::{CalibratedScores, ConfidenceForm, ConfidenceLevels, ScoreTable};
use cpnav_discrete::{
    Connectivity, DiscObstacle, GoalMode, Grid, MinConfidence, Planner, Problem, plan,
};
use rand::SeedableRng;
use rand::rngs::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

const HORIZON: usize = 40;
const K: usize = 30;

/// Random-walk prediction errors of every obstacle, `errors[i][t - 1]` for t = 1..=HORIZON.
fn error_trajectories(rng: &mut ChaCha8Rng, obstacles: usize) -> Vec<Vec<[f64; 2]>> {
    let step = Normal::new(0.0, 0.12).unwrap();
    (0..obstacles)
        .map(|_| {
            let mut e = [0.0, 0.0];
            (0..HORIZON)
                .map(|_| {
                    e[0] += step.sample(rng);
                    e[1] += step.sample(rng);
                    e
                })
                .collect()
        })
        .collect()
}

fn problem(
    obstacles: &[DiscObstacle],
    table: &ScoreTable,
    c_min: MinConfidence,
    gamma: f64,
) -> Problem {
    Problem {
        grid: corridor(),
        connectivity: Connectivity::Eight,
        start: (1, 5),
        goal: (18, 5),
        robot_radius: 0.2,
        horizon: HORIZON,
        scores: CalibratedScores::new(table),
        levels: ConfidenceLevels::new(&[0.99, 0.95, 0.9, 0.8]).unwrap(),
        min_confidence: c_min,
        gamma,
        goal_mode: GoalMode::Arrive,
        obstacles: obstacles.to_vec(),
        form: ConfidenceForm::FiniteSample,
    }
}

#[test]
fn empirical_collision_rate_is_below_the_union_bound() {
    let mut rng = ChaCha8Rng::seed_from_u64(20260);
    let obstacles = crossing_obstacles();
    // calibration: R_j(t) = max_i |e_i(t)| over the obstacles' error trajectories
    let table = calibration(&mut rng, obstacles.len(), 400);
    let trials = trials(4_000, 40_000);
    let mut checked = 0;
    for (planner, c_min, gamma) in [
        (Planner::CpSipp, MinConfidence::Value(0.8), 0.0),
        (Planner::CpSipp, MinConfidence::Auto, 0.0),
        (Planner::SpaceTimeAStar, MinConfidence::Value(0.8), 0.0),
        (Planner::SpaceTimeAStar, MinConfidence::Value(0.8), 0.6),
    ] {
        let p = problem(&obstacles, &table, c_min, gamma);
        let out = plan(&p, planner).unwrap();
        let path = out.path.expect("the corridor has a plan");
        let report = out.report.unwrap();
        assert!(report.fault.is_none());
        // the plan passes near obstacles (otherwise the test says little)
        assert!(
            report.lowest_confidence < 0.99,
            "{}",
            report.lowest_confidence
        );
        let bound = report.violation_bound;
        assert!(bound < 1.0, "bound {bound}");
        let mut collided_runs = 0usize;
        let mut per_step = vec![0usize; path.len()];
        for _ in 0..trials {
            let e = error_trajectories(&mut rng, obstacles.len());
            let mut hit = false;
            for (t, &(x, y)) in path.iter().enumerate().skip(1) {
                let collides = obstacles.iter().zip(&e).any(|(o, ei)| {
                    let p = o.position(t);
                    let truth = [p[0] + ei[t - 1][0], p[1] + ei[t - 1][1]];
                    (x as f64 - truth[0]).hypot(y as f64 - truth[1]) < o.radius + p_radius()
                });
                if collides {
                    per_step[t] += 1;
                    hit = true;
                }
            }
            collided_runs += usize::from(hit);
        }
        let m = trials as f64;
        let rate = collided_runs as f64 / m;
        let tol = 4.0 * (bound * (1.0 - bound) / m).sqrt() + 1.0 / m;
        eprintln!(
            "{} c_min {:?} -> {} gamma {gamma}: k = {}, lowest {:.4}, bound {bound:.4}, empirical {rate:.4}",
            planner.name(),
            c_min,
            out.min_confidence,
            path.len() - 1,
            report.lowest_confidence
        );
        assert!(
            rate <= bound + tol,
            "empirical {rate} > bound {bound} + {tol}"
        );
        for (t, &hits) in per_step.iter().enumerate().skip(1) {
            let allowed = 1.0 - report.steps[t].confidence;
            let tol = 4.0 * (allowed * (1.0 - allowed) / m).sqrt() + 2.0 / m;
            assert!(
                hits as f64 / m <= allowed + tol,
                "step {t}: {hits}/{trials} > {allowed}"
            );
        }
        checked += 1;
    }
    assert_eq!(checked, 4);
}

/// Three obstacles crossing the corridor between start and goal.
fn crossing_obstacles() -> Vec<DiscObstacle> {
    [
        (6.0, -1.0, 0.0, 0.35),
        (10.0, 11.0, 0.0, -0.3),
        (14.0, 5.0, -0.15, 0.0),
    ]
    .iter()
    .map(|&(x, y, vx, vy)| DiscObstacle {
        radius: 0.5,
        path: (0..=HORIZON)
            .map(|t| [x + vx * t as f64, y + vy * t as f64])
            .collect(),
    })
    .collect()
}

/// `R(t) = max_i |e_i(t)|` for `t = 1..=K` of one draw of every obstacle's errors.
fn score_row(e: &[Vec<[f64; 2]>]) -> Vec<f64> {
    (0..K)
        .map(|t| {
            e.iter()
                .map(|ei| ei[t][0].hypot(ei[t][1]))
                .fold(0.0, f64::max)
        })
        .collect()
}

/// A calibration table of `n` draws.
fn calibration(rng: &mut ChaCha8Rng, obstacles: usize, n: usize) -> ScoreTable {
    let rows: Vec<Vec<f64>> = (0..n)
        .map(|_| score_row(&error_trajectories(rng, obstacles)))
        .collect();
    ScoreTable::from_rows(&rows).unwrap()
}

/// Trials of a Monte Carlo check: `short` always, `long` with the long-tests feature.
fn trials(short: usize, long: usize) -> usize {
    if cfg!(feature = "long-tests") {
        long
    } else {
        short
    }
}

/// `c` against the coverage `hits / trials` of its event, both ways: the test draws and the
/// `n` calibration draws both vary, and `c = count / (n + 1)`.
fn assert_coverage(what: &str, c: f64, hits: usize, trials: usize, n: usize) {
    let rate = hits as f64 / trials as f64;
    let var = c * (1.0 - c);
    let tol = 4.5 * ((var / trials as f64).sqrt() + (var / n as f64).sqrt())
        + 1.0 / (n as f64 + 1.0)
        + 1.0 / trials as f64;
    assert!(
        (rate - c).abs() <= tol,
        "{what}: confidence {c}, coverage {rate} (tolerance {tol})"
    );
}

/// The theorem's bound is one-sided, and loose where a step is near one obstacle only: a
/// confidence several times too optimistic still kept the collision rate below it. The
/// event each `c(s_t, t)` measures, `R(t) <= d(s_t, t)` on fresh errors, is checked here
/// both ways, with a calibration large enough that `c` is within a few thousandths of it.
#[test]
fn each_step_s_confidence_is_the_test_time_coverage_of_its_clearance_both_ways() {
    let mut rng = ChaCha8Rng::seed_from_u64(20261);
    let obstacles = crossing_obstacles();
    let n = 100_000;
    let table = calibration(&mut rng, obstacles.len(), n);
    let trials = trials(20_000, 200_000);
    for (planner, gamma) in [(Planner::CpSipp, 0.0), (Planner::SpaceTimeAStar, 0.6)] {
        let p = problem(&obstacles, &table, MinConfidence::Value(0.8), gamma);
        let out = plan(&p, planner).unwrap();
        let path = out.path.expect("the corridor has a plan");
        let report = out.report.unwrap();
        assert!(path.len() - 1 <= K, "every step has a calibrated horizon");
        // the clearance recomputed from the discs: centre distance less both radii
        let clearance: Vec<f64> = path
            .iter()
            .enumerate()
            .map(|(t, &(x, y))| {
                obstacles
                    .iter()
                    .map(|o| {
                        let c = o.path[t.min(o.path.len() - 1)];
                        (x as f64 - c[0]).hypot(y as f64 - c[1]) - o.radius
                    })
                    .fold(f64::INFINITY, f64::min)
                    - p_radius()
            })
            .collect();
        for (step, &d) in report.steps.iter().zip(&clearance).skip(1) {
            assert!((step.clearance - d).abs() < 1e-12, "{step:?}: {d}");
        }
        let mut covered = vec![0usize; path.len()];
        for _ in 0..trials {
            let r = score_row(&error_trajectories(&mut rng, obstacles.len()));
            for (t, (hits, &d)) in covered.iter_mut().zip(&clearance).enumerate().skip(1) {
                *hits += usize::from(r[t - 1] <= d);
            }
        }
        let mut near = 0;
        for (t, (step, &hits)) in report.steps.iter().zip(&covered).enumerate().skip(1) {
            let what = format!("{} step {t}", planner.name());
            assert_coverage(&what, step.confidence, hits, trials, n);
            near += usize::from(step.confidence < 0.999);
        }
        // the path passes near obstacles: the check compares some confidences below 1
        assert!(
            near >= 2,
            "{}: {near} steps near an obstacle",
            planner.name()
        );
    }
    // a plan keeps well clear (its confidences are above 0.98), where an error in c hardly
    // shows: the cells of the map at confidences 0.5-0.97, up to 4 per time, are checked too
    let p = problem(&obstacles, &table, MinConfidence::Value(0.8), 0.0);
    let mut cells = Vec::new();
    for t in 1..=K {
        let mut at_t = 0;
        for y in 3..=7 {
            for x in (0..20).step_by(2) {
                let c = p.confidence(x, y, t);
                if (0.5..=0.97).contains(&c) && at_t < 4 {
                    cells.push((x, y, t, c, p.clearance(x, y, t)));
                    at_t += 1;
                }
            }
        }
    }
    assert!(cells.len() >= 40, "{} cells", cells.len());
    let mut covered = vec![0usize; cells.len()];
    for _ in 0..trials {
        let r = score_row(&error_trajectories(&mut rng, obstacles.len()));
        for (hits, &(_, _, t, _, d)) in covered.iter_mut().zip(&cells) {
            *hits += usize::from(r[t - 1] <= d);
        }
    }
    for (&(x, y, t, c, _), &hits) in cells.iter().zip(&covered) {
        assert_coverage(&format!("cell ({x}, {y}) at t = {t}"), c, hits, trials, n);
    }
}

fn p_radius() -> f64 {
    0.2
}

/// A 20 x 11 map whose rows 3..=7 form an open corridor.
fn corridor() -> Grid {
    let mut g = Grid::open(20, 11).unwrap();
    for y in (0..3).chain(8..11) {
        for x in 0..20 {
            g.set_passable(x, y, false);
        }
    }
    g
}
