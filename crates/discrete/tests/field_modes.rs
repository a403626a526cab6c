//! The lazy field (bucket index, cells on first use) and the eager field (stamping) agree
//! with each other and with the direct evaluation on a map larger than the index buckets.

use cpnav_conformal::{CalibratedScores, ConfidenceForm, ConfidenceLevels, ScoreTable};
use cpnav_discrete::{
    ConfidenceField, Connectivity, DiscObstacle, FieldMode, GoalMode, Grid, MinConfidence, Problem,
};
use rand::rngs::ChaCha8Rng;
use rand::{RngExt, SeedableRng};

/// A problem from the start corner to the opposite one, four levels, cost by confidence only.
fn problem_of(
    grid: Grid,
    robot_radius: f64,
    horizon: usize,
    rows: &[Vec<f64>],
    obstacles: Vec<DiscObstacle>,
) -> Problem {
    let (w, h) = (grid.width(), grid.height());
    Problem {
        grid,
        connectivity: Connectivity::Eight,
        start: (0, 0),
        goal: (w - 1, h - 1),
        robot_radius,
        horizon,
        scores: CalibratedScores::new(&ScoreTable::from_rows(rows).unwrap()),
        levels: ConfidenceLevels::new(&[0.95, 0.9, 0.7, 0.5]).unwrap(),
        min_confidence: MinConfidence::Auto,
        gamma: 0.0,
        goal_mode: GoalMode::Arrive,
        obstacles,
        form: ConfidenceForm::FiniteSample,
    }
}

#[test]
fn lazy_and_eager_fields_agree_with_the_direct_evaluation() {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let (w, h, horizon) = (37, 29, 45);
    let mut grid = Grid::open(w, h).unwrap();
    for _ in 0..120 {
        grid.set_passable(
            rng.random_range(0..w as i64),
            rng.random_range(0..h as i64),
            false,
        );
    }
    grid.set_passable(0, 0, true);
    let obstacles: Vec<DiscObstacle> = (0..25)
        .map(|_| {
            let (x, y) = (rng.random_range(-3.0..40.0), rng.random_range(-3.0..32.0));
            let (vx, vy) = (rng.random_range(-0.6..0.6), rng.random_range(-0.6..0.6));
            DiscObstacle {
                radius: rng.random_range(0.0..1.0),
                path: (0..rng.random_range(1..60))
                    .map(|t| [x + vx * t as f64, y + vy * t as f64])
                    .collect(),
            }
        })
        .filter(|o| (o.path[0][0].hypot(o.path[0][1])) > o.radius + 0.5)
        .collect();
    let rows: Vec<Vec<f64>> = (0..40)
        .map(|_| {
            (0..12)
                .map(|t| rng.random_range(0.0..0.3 * (t as f64 + 1.0)))
                .collect()
        })
        .collect();
    let problem = problem_of(grid, 0.3, horizon, &rows, obstacles);
    let eager = ConfidenceField::build_with(&problem, Some(3), FieldMode::Eager);
    let lazy = ConfidenceField::build_with(&problem, Some(3), FieldMode::Lazy);
    let mut near = 0;
    for cell in 0..w * h {
        let (x, y) = problem.grid.coords(cell);
        assert_eq!(eager.runs(cell), lazy.runs(cell), "cell ({x}, {y})");
        near += lazy.runs(cell).len();
        for t in 1..=horizon {
            let direct = if problem.grid.cell_passable(cell) {
                problem.level_index(x, y, t).map_or(u8::MAX, |l| l as u8)
            } else {
                u8::MAX
            };
            assert_eq!(lazy.code(cell, t), direct, "({x}, {y}) at t = {t}");
        }
    }
    assert!(
        near > 100,
        "the instance has cells near obstacles: {near} runs"
    );
    assert_eq!(eager.run_count(), lazy.run_count());
}

/// Paths and score columns that end well before the horizon: past the last change the lazy
/// field evaluates one time per cell and lets its run last to the horizon. The runs are the
/// eager field's and the codes the direct evaluation's, whether the tail starts at a path's end
/// or at the last score column.
#[test]
fn the_lazy_tail_gives_the_eager_runs_and_the_direct_codes() {
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let (w, h, horizon) = (30, 22, 160);
    for (max_path, columns) in [(40, 12), (6, 70), (1, 1)] {
        let obstacles: Vec<DiscObstacle> = (0..12)
            .map(|_| {
                let (x, y) = (rng.random_range(-3.0..33.0), rng.random_range(-3.0..25.0));
                let (vx, vy) = (rng.random_range(-0.6..0.6), rng.random_range(-0.6..0.6));
                DiscObstacle {
                    radius: rng.random_range(0.0..1.5),
                    path: (0..rng.random_range(1..=max_path))
                        .map(|t| [x + vx * t as f64, y + vy * t as f64])
                        .collect(),
                }
            })
            .filter(|o| (o.path[0][0].hypot(o.path[0][1])) > o.radius + 0.5)
            .collect();
        let rows: Vec<Vec<f64>> = (0..30)
            .map(|_| {
                (0..columns)
                    .map(|t| rng.random_range(0.0..0.1 * (t as f64 + 1.0)))
                    .collect()
            })
            .collect();
        let problem = problem_of(Grid::open(w, h).unwrap(), 0.2, horizon, &rows, obstacles);
        let eager = ConfidenceField::build_with(&problem, Some(3), FieldMode::Eager);
        let lazy = ConfidenceField::build_with(&problem, Some(3), FieldMode::Lazy);
        let mut tail_runs = 0;
        for cell in 0..w * h {
            let (x, y) = problem.grid.coords(cell);
            assert_eq!(eager.runs(cell), lazy.runs(cell), "cell ({x}, {y})");
            tail_runs += lazy
                .runs(cell)
                .iter()
                .filter(|r| r.end as usize == horizon)
                .count();
            for t in 1..=horizon {
                let direct = problem.level_index(x, y, t).map_or(u8::MAX, |l| l as u8);
                assert_eq!(lazy.code(cell, t), direct, "({x}, {y}) at t = {t}");
            }
        }
        assert!(
            tail_runs > 10,
            "{max_path}, {columns}: {tail_runs} runs to the horizon"
        );
        // no cell evaluates a time past the tail: the last path point or score column
        let longest = problem.obstacles.iter().map(|o| o.path.len()).max();
        let tail = longest.unwrap_or(1).max(columns) as u64;
        assert!(
            lazy.stamped() <= (w * h) as u64 * tail && 2 * tail < horizon as u64,
            "{max_path}, {columns}: {} stamped",
            lazy.stamped()
        );
    }
}
