//! Split-CP coverage checks on one scene's score rows (`cargo xtask predict-report` and
//! `cargo xtask coverage`).
//!
//! Frames of one scene are not exchangeable in time order (the crowd changes), so the check
//! splits them three ways: interleaved frames (even calibrate, odd test), the first half
//! against the second (drift inside the scene), and `splits` random halves. A random split
//! makes calibration and test exchangeable by construction, so its mean coverage must lie in
//! the paper's band `[1 - a, k / (n + 1)]` (Sec. 2.1, `k = ceil((n + 1)(1 - a))`) up to
//! sampling noise (`cpnav_conformal::RateBand::split_coverage_random_splits`).

use crate::{PredictError, Result, coverage};
use cpnav_conformal::{Miscoverage, ScoreTable};
use rand::SeedableRng;
use rand::rngs::ChaCha8Rng;
use rand::seq::SliceRandom;

/// Coverage per horizon of one scene's rows under three splits.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct SceneCoverage {
    /// The miscoverage checked.
    pub miscoverage: f64,
    /// Calibration size of the random and time splits (`rows / 2`).
    pub n_calibration: usize,
    /// Test size of the random and time splits.
    pub n_test: usize,
    /// Random splits averaged.
    pub splits: usize,
    /// Even rows calibrate, odd rows test.
    pub interleaved_frames: Vec<f64>,
    /// First half calibrates, second half tests.
    pub first_half_vs_second_half: Vec<f64>,
    /// Mean over the random halves, per horizon.
    pub random_halves_mean: Vec<f64>,
}

impl SceneCoverage {
    /// The mean over horizons of the random-halves coverage.
    pub fn random_mean_over_horizons(&self) -> f64 {
        mean(&self.random_halves_mean)
    }
}

fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len().max(1) as f64
}

fn cov(cal: &[&Vec<f64>], test: &[&Vec<f64>], a: Miscoverage) -> Result<Vec<f64>> {
    Ok(coverage(
        &ScoreTable::from_rows(cal)?,
        &ScoreTable::from_rows(test)?,
        a,
    )?
    .coverage)
}

/// Coverage of split CP on `rows` (one per frame, one column per horizon) under interleaved,
/// time-ordered and `splits` seeded random half/half splits.
///
/// # Errors
/// [`PredictError::Options`] for fewer than 4 rows or no splits; score errors.
///
/// # Example
/// ```
/// use cpnav_conformal::Miscoverage;
/// use cpnav_predict::scene_coverage;
/// let rows: Vec<Vec<f64>> = (0..200).map(|j| vec![((j * 37) % 101) as f64]).collect();
/// let c = scene_coverage(&rows, Miscoverage::new(0.1)?, 50, 1)?;
/// assert_eq!((c.n_calibration, c.n_test), (100, 100));
/// assert!((c.random_mean_over_horizons() - 0.9).abs() < 0.05);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub fn scene_coverage(
    rows: &[Vec<f64>],
    miscoverage: Miscoverage,
    splits: usize,
    seed: u64,
) -> Result<SceneCoverage> {
    if rows.len() < 4 || splits == 0 {
        return Err(PredictError::Options(format!(
            "coverage splits need at least 4 rows and 1 split, got {} rows and {splits} splits",
            rows.len()
        )));
    }
    let all: Vec<&Vec<f64>> = rows.iter().collect();
    let even: Vec<&Vec<f64>> = rows.iter().step_by(2).collect();
    let odd: Vec<&Vec<f64>> = rows.iter().skip(1).step_by(2).collect();
    let half = rows.len() / 2;
    let interleaved = cov(&even, &odd, miscoverage)?;
    let time_split = cov(&all[..half], &all[half..], miscoverage)?;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut idx: Vec<usize> = (0..rows.len()).collect();
    let mut sum = vec![0.0; rows[0].len()];
    for _ in 0..splits {
        idx.shuffle(&mut rng);
        let c: Vec<&Vec<f64>> = idx[..half].iter().map(|&i| &rows[i]).collect();
        let t: Vec<&Vec<f64>> = idx[half..].iter().map(|&i| &rows[i]).collect();
        for (s, x) in sum.iter_mut().zip(cov(&c, &t, miscoverage)?) {
            *s += x;
        }
    }
    Ok(SceneCoverage {
        miscoverage: miscoverage.value(),
        n_calibration: half,
        n_test: rows.len() - half,
        splits,
        interleaved_frames: interleaved,
        first_half_vs_second_half: time_split,
        random_halves_mean: sum.iter().map(|s| s / splits as f64).collect(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Scores that grow with time: the time split under-covers (every test score is above
    /// every calibration score), the interleaved split covers about 1 - a, random halves about
    /// k/(n+1).
    #[test]
    fn drift_shows_in_the_time_split_only() {
        let rows: Vec<Vec<f64>> = (0..400).map(|j| vec![j as f64, 2.0 * j as f64]).collect();
        let a = Miscoverage::new(0.1).unwrap();
        let c = scene_coverage(&rows, a, 100, 3).unwrap();
        assert_eq!(c.first_half_vs_second_half, vec![0.0, 0.0]);
        assert!((c.interleaved_frames[0] - 0.9).abs() < 0.02);
        let k = a.rank(200) as f64 / 201.0;
        assert!((c.random_halves_mean[1] - k).abs() < 0.01, "{c:?}");
    }

    #[test]
    fn same_seed_same_result_and_bad_input_refused() {
        let rows: Vec<Vec<f64>> = (0..50).map(|j| vec![((j * 13) % 17) as f64]).collect();
        let a = Miscoverage::new(0.2).unwrap();
        assert_eq!(
            scene_coverage(&rows, a, 10, 1).unwrap(),
            scene_coverage(&rows, a, 10, 1).unwrap()
        );
        assert!(scene_coverage(&rows[..3], a, 10, 1).is_err());
        assert!(scene_coverage(&rows, a, 0, 1).is_err());
    }
}
