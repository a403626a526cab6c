//! Monte Carlo check of Theorem 1 on returned plans: true obstacle positions are the prediction
//! plus an error trajectory drawn from the same distribution as the calibration errors; the
//! empirical collision rate of each plan must not exceed its reported union bound (within a
//! binomial tolerance), and no step may collide more often than `1 - c(s_j, j)` allows.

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
    // three obstacles crossing the corridor between start and goal
    let obstacles: Vec<DiscObstacle> = [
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
    .collect();
    // calibration: R_j(t) = max_i |e_i(t)| over the obstacles' error trajectories
    let n = 400;
    let rows: Vec<Vec<f64>> = (0..n)
        .map(|_| {
            let e = error_trajectories(&mut rng, obstacles.len());
            (0..K)
                .map(|t| {
                    e.iter()
                        .map(|ei| ei[t][0].hypot(ei[t][1]))
                        .fold(0.0, f64::max)
                })
                .collect()
        })
        .collect();
    let table = ScoreTable::from_rows(&rows).unwrap();
    let trials = if cfg!(feature = "long-tests") {
        40_000
    } else {
        4_000
    };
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
