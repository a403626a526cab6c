//! Calibration scores simulated from the obstacles' nominal (pre-shift) motion models.
//!
//! Each calibration sample `j` simulates every obstacle's nominal motion (its [`Shift`]
//! removed) from `t = -history` to `t = K`, predicts from the history observed at `t = 0`, and
//! records `R_j(k) = max_i |pred_i(k) - true_i(k)|` for `k = 1..=K`: the historical data a
//! calibrated planner would have. Sample `j` uses its own random stream of `seed`.
//!
//! [`Shift`]: crate::Shift

use crate::closed_loop::rng_for;
use crate::error::{Result, SamplingError};
use crate::obstacles::MovingObstacle;
use crate::predict::ObstaclePredictor;
use crate::world::{Bounds, distance};
use cpnav_conformal::ScoreTable;

/// Simulates `samples` calibration rows of `horizon` scores (see the module docs).
///
/// # Errors
/// [`SamplingError::BadParameter`] for zero samples or horizons, a replayed obstacle (it has
/// no motion model to simulate), or a predictor returning the wrong number of positions.
///
/// # Example
/// ```
/// use cpnav_sampling::{simulate_calibration, Bounds, ConstantVelocity, MovingObstacle, ObstacleMotion};
/// let o = MovingObstacle {
///     radius: 0.5,
///     motion: ObstacleMotion::NoisyVelocity {
///         start: [5.0, 5.0], velocity: [0.1, 0.0], noise: 0.05, shift: None,
///     },
/// };
/// let bounds = Bounds::new([0.0, 0.0], [100.0, 100.0])?;
/// let table = simulate_calibration(&[o], &bounds, 8, 10, 50, &ConstantVelocity, 1)?;
/// assert_eq!((table.samples(), table.horizons()), (50, 10));
/// let (c1, c10) = (table.column(1), table.column(10));
/// assert!(c10.iter().sum::<f64>() > c1.iter().sum::<f64>()); // errors grow with the horizon
/// # Ok::<(), cpnav_sampling::SamplingError>(())
/// ```
pub fn simulate_calibration(
    obstacles: &[MovingObstacle],
    bounds: &Bounds,
    history: usize,
    horizon: usize,
    samples: usize,
    predictor: &dyn ObstaclePredictor,
    seed: u64,
) -> Result<ScoreTable> {
    if samples == 0 || horizon == 0 {
        return Err(SamplingError::bad(
            "conformal.simulate.samples",
            samples,
            "need at least one sample and one horizon",
        ));
    }
    if obstacles.is_empty() {
        return Err(SamplingError::bad(
            "obstacles",
            0,
            "need at least one moving obstacle",
        ));
    }
    if let Some(i) = obstacles.iter().position(|o| !o.is_simulable()) {
        return Err(SamplingError::bad(
            format!("obstacles[{i}].motion"),
            "replay",
            "replayed obstacles have no motion model: give conformal.scores instead",
        ));
    }
    let nominal: Vec<MovingObstacle> = obstacles.iter().map(MovingObstacle::nominal).collect();
    let mut rows = Vec::with_capacity(samples);
    for j in 0..samples {
        let mut rng = rng_for(seed, 1_000_000 + j as u64);
        let mut row = vec![0.0_f64; horizon];
        for o in &nominal {
            let tr = o.simulate(history, horizon, Some(bounds), &mut rng);
            let pred = predictor.predict(tr.history_until(0), horizon);
            if pred.len() != horizon {
                return Err(SamplingError::bad(
                    "predictor",
                    pred.len(),
                    format!("must return {horizon} positions"),
                ));
            }
            for (k, r) in row.iter_mut().enumerate() {
                *r = r.max(distance(pred[k], tr.at(k as i64 + 1)));
            }
        }
        rows.push(row);
    }
    Ok(ScoreTable::from_rows(&rows)?)
}
