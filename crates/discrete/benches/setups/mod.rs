//! The synthetic instances of the planner benchmarks, shared by `benches/planners.rs` and
//! `examples/make_example_scenario.rs` (which writes the Berlin instance as scenario files), so
//! both build the very same obstacles and scores from the same seed.

use cpnav_discrete::{DiscObstacle, Grid};
use rand::rngs::ChaCha8Rng;
use rand::{RngExt, SeedableRng};
use rand_distr::{Distribution, Normal};
use std::path::PathBuf;

/// The Berlin instance: `Berlin_1_256`, 200 obstacles, horizon 1000, a row of
/// `Berlin_1_256-even-1.scen`: (87, 83) -> (107, 246), octile length 171.28; seed 7.
pub struct Berlin;

impl Berlin {
    /// Obstacles.
    pub const OBSTACLES: usize = 200;
    /// Horizon `T` (also the number of score columns).
    pub const HORIZON: usize = 1000;
    /// Start cell.
    pub const START: (usize, usize) = (87, 83);
    /// Goal cell.
    pub const GOAL: (usize, usize) = (107, 246);
    /// The seed of [`instance_rng`].
    pub const SEED: u64 = 7;

    /// `datasets/movingai/Berlin_1_256.map` of this workspace.
    pub fn map_path() -> PathBuf {
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../datasets/movingai/Berlin_1_256.map")
    }
}

/// The random stream of an instance: first the obstacles ([`obstacles`]), then the scores
/// ([`score_rows`]).
pub fn instance_rng(seed: u64) -> ChaCha8Rng {
    ChaCha8Rng::seed_from_u64(seed)
}

/// 100 scores per horizon `1..=horizon`: `R = |e|`, `e ~ N(0, s_t^2 I)`, `s_t = 0.05 sqrt(t)`;
/// `rows[j][t - 1]`.
pub fn score_rows(horizon: usize, rng: &mut ChaCha8Rng) -> Vec<Vec<f64>> {
    (0..100)
        .map(|_| {
            (1..=horizon)
                .map(|t| {
                    let s = 0.05 * (t as f64).sqrt();
                    let n = Normal::new(0.0, s).expect("positive sigma");
                    n.sample(rng).hypot(n.sample(rng))
                })
                .collect()
        })
        .collect()
}

/// Straight-line obstacles of radius 0.5 with velocities in [-0.3, 0.3]^2, reflected at the map
/// borders, starting on passable cells at least 2 cells from the start; paths for
/// `t = 0..=horizon`.
pub fn obstacles(
    grid: &Grid,
    count: usize,
    horizon: usize,
    start: (usize, usize),
    rng: &mut ChaCha8Rng,
) -> Vec<DiscObstacle> {
    let (w, h) = (grid.width() as f64 - 1.0, grid.height() as f64 - 1.0);
    let reflect = |x: f64, hi: f64| {
        let period = 2.0 * hi;
        let m = x.rem_euclid(period);
        if m > hi { period - m } else { m }
    };
    let mut out = Vec::with_capacity(count);
    while out.len() < count {
        let x0 = rng.random_range(0.0..w);
        let y0 = rng.random_range(0.0..h);
        if !grid.is_passable(x0.round() as i64, y0.round() as i64)
            || (x0 - start.0 as f64).hypot(y0 - start.1 as f64) < 2.0
        {
            continue;
        }
        let vx = rng.random_range(-0.3..0.3);
        let vy = rng.random_range(-0.3..0.3);
        let path = (0..=horizon)
            .map(|t| {
                let t = t as f64;
                [reflect(x0 + vx * t, w), reflect(y0 + vy * t, h)]
            })
            .collect();
        out.push(DiscObstacle { radius: 0.5, path });
    }
    out
}
