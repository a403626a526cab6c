//! Calibration scores simulated from the obstacles' nominal (pre-shift) motion models.
//!
//! Each calibration sample `j` simulates every obstacle's nominal motion (its [`Shift`]
//! removed) from `t = -history` to `t = s_j + K`, predicts from the history observed at
//! `t = s_j`, and records `R_j(k) = max_i |pred_i(s_j + k) - true_i(s_j + k)|` for
//! `k = 1..=K`: the historical data a calibrated planner would have. The prediction time
//! `s_j` is uniform over `0..=S`, `S` the longest scripted path (0 without scripted
//! obstacles): a scripted obstacle's errors depend on where along its path it is predicted
//! (none on a straight stretch, large where it starts or stops), and predicting it only at
//! `t = 0`, where its history stands still, would calibrate every sample on the one moment
//! it is about to start. Sample `j` uses its own random stream of `seed`.
//!
//! [`Shift`]: crate::Shift

use crate::closed_loop::rng_for;
use crate::error::{Result, SamplingError};
use crate::obstacles::MovingObstacle;
use crate::world::{Bounds, distance};
use cpnav_conformal::ScoreTable;

/// Simulates `samples` calibration rows of `horizon` scores (see the module docs).
///
/// # Errors
/// [`SamplingError::BadParameter`] for zero samples or horizons or a replayed obstacle (it has
/// no motion model to simulate); [`SamplingError::Predictor`] if the predictor fails.
///
/// # Example
/// ```
/// use cpnav_predict::ConstantVelocity;
/// use cpnav_sampling::{simulate_calibration, Bounds, MovingObstacle, ObstacleMotion};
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
    predictor: &dyn cpnav_predict::Predictor,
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
    let span = nominal
        .iter()
        .map(|o| match &o.motion {
            crate::ObstacleMotion::Scripted { path } => path.len(),
            _ => 0,
        })
        .max()
        .unwrap_or(0);
    for j in 0..samples {
        let mut rng = rng_for(seed, 1_000_000 + j as u64);
        let s = if span > 0 {
            use rand::RngExt;
            rng.random_range(0..=span) as i64
        } else {
            0
        };
        let mut row = vec![0.0_f64; horizon];
        for o in &nominal {
            let tr = o.simulate(history, s as usize + horizon, Some(bounds), &mut rng);
            let past = tr.history_until(s);
            let pred = if past.len() < 2 {
                vec![past[past.len() - 1]; horizon]
            } else {
                predictor.predict(past, horizon).map_err(|e| {
                    SamplingError::Predictor(format!("(calibration sample {j}): {e}"))
                })?
            };
            for (k, r) in row.iter_mut().enumerate() {
                *r = r.max(distance(pred[k], tr.at(s + k as i64 + 1)));
            }
        }
        rows.push(row);
    }
    Ok(ScoreTable::from_rows(&rows)?)
}
