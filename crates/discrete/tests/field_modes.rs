//! The lazy field (bucket index, cells on first use) and the eager field (stamping) agree
//! with each other and with the direct evaluation on a map larger than the index buckets.

use cpnav_conformal::{CalibratedScores, ConfidenceForm, ConfidenceLevels, ScoreTable};
use cpnav_discrete::{
    ConfidenceField, Connectivity, DiscObstacle, FieldMode, GoalMode, Grid, MinConfidence, Problem,
};
use rand::rngs::ChaCha8Rng;
use rand::{RngExt, SeedableRng};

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
    let problem = Problem {
        grid,
        connectivity: Connectivity::Eight,
        start: (0, 0),
        goal: (w - 1, h - 1),
        robot_radius: 0.3,
        horizon,
        scores: CalibratedScores::new(&ScoreTable::from_rows(&rows).unwrap()),
        levels: ConfidenceLevels::new(&[0.95, 0.9, 0.7, 0.5]).unwrap(),
        min_confidence: MinConfidence::Auto,
        gamma: 0.0,
        goal_mode: GoalMode::Arrive,
        obstacles,
        form: ConfidenceForm::FiniteSample,
    };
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
