//! Obstacle predictors: from an obstacle's observed past positions to its predicted positions
//! at horizons `1..=steps`.
//!
//! [`ObstaclePredictor`] is the extension point (after OMPL): implement it, or pass a closure
//! `Fn(&[Point2], usize) -> Vec<Point2>`. [`ConstantVelocity`] extrapolates the last observed
//! displacement, the baseline of the pedestrian-prediction literature:
//!
//! ```text
//! pred(k) = p_now + k (p_now - p_prev),   k = 1..steps
//! ```

use cpnav_conformal::Point2;

/// Predicts an obstacle's future positions from its observed history.
pub trait ObstaclePredictor {
    /// `history` holds the observed positions, oldest first, the last one observed now
    /// (never empty). Returns exactly `steps` positions: the predictions at horizons
    /// `1..=steps` time steps ahead.
    fn predict(&self, history: &[Point2], steps: usize) -> Vec<Point2>;
}

impl<F> ObstaclePredictor for F
where
    F: Fn(&[Point2], usize) -> Vec<Point2>,
{
    fn predict(&self, history: &[Point2], steps: usize) -> Vec<Point2> {
        self(history, steps)
    }
}

/// Constant velocity from the last two observed positions (a single observation predicts a
/// standing obstacle).
///
/// # Example
/// ```
/// use cpnav_sampling::{ConstantVelocity, ObstaclePredictor};
/// let pred = ConstantVelocity.predict(&[[0.0, 0.0], [1.0, 0.5]], 3);
/// assert_eq!(pred, vec![[2.0, 1.0], [3.0, 1.5], [4.0, 2.0]]);
/// assert_eq!(ConstantVelocity.predict(&[[2.0, 2.0]], 2), vec![[2.0, 2.0]; 2]);
/// ```
#[derive(Debug, Clone, Copy, Default)]
pub struct ConstantVelocity;

impl ObstaclePredictor for ConstantVelocity {
    fn predict(&self, history: &[Point2], steps: usize) -> Vec<Point2> {
        let Some(&now) = history.last() else {
            return vec![[0.0, 0.0]; steps];
        };
        let prev = if history.len() >= 2 {
            history[history.len() - 2]
        } else {
            now
        };
        let v = [now[0] - prev[0], now[1] - prev[1]];
        (1..=steps)
            .map(|k| [now[0] + k as f64 * v[0], now[1] + k as f64 * v[1]])
            .collect()
    }
}
