//! Trajectory predictors: observed history -> future positions.
//!
//! A [`Predictor`] maps the `n` observed positions of one pedestrian (oldest first, one every
//! 0.4 s) to its `K` next positions. Any closure `Fn(&[Point2], usize) -> Vec<Point2>` is a
//! predictor, so tests and experiments can pass a lambda. Built in:
//!
//! ```text
//! constant velocity   p(n-1+h) = p(n-1) + h (p(n-1) - p(n-2))
//! linear fit          p(t) = a + b t  by least squares over the n observations, t = n-1+h
//! Seq2Seq LSTM        crate::lstm (feature `lstm`)
//! ```

use crate::error::{PredictError, Result};
use cpnav_conformal::Point2;
use faer::Mat;
use faer::linalg::solvers::SolveLstsq;

/// Observed positions of one pedestrian -> its next `horizon` positions.
pub trait Predictor {
    /// Predicts positions at horizons `1..=horizon` from `observed` (oldest first).
    ///
    /// # Errors
    /// [`PredictError::BadInput`] for a history the predictor cannot use (too short,
    /// non-finite) or a zero horizon.
    fn predict(&self, observed: &[Point2], horizon: usize) -> Result<Vec<Point2>>;

    /// Predicts many pedestrians at once (one frame's pedestrians, or a test set). The default
    /// calls [`Predictor::predict`] on each; batched models override it.
    ///
    /// # Errors
    /// As [`Predictor::predict`].
    fn predict_batch(&self, observed: &[Vec<Point2>], horizon: usize) -> Result<Vec<Vec<Point2>>> {
        observed.iter().map(|o| self.predict(o, horizon)).collect()
    }

    /// The number of observed positions the predictor was trained on, if it was trained on
    /// one (the LSTM: its file's `cpnav.observe`); it predicts from any length of at least
    /// two, but other lengths are outside what it learned. `None` (the default): any.
    fn trained_observe(&self) -> Option<usize> {
        None
    }
}

impl<F> Predictor for F
where
    F: Fn(&[Point2], usize) -> Vec<Point2>,
{
    fn predict(&self, observed: &[Point2], horizon: usize) -> Result<Vec<Point2>> {
        check_input(observed, 1, horizon)?;
        let out = self(observed, horizon);
        check_output(&out, horizon)?;
        Ok(out)
    }
}

/// Checks a history: at least `min_len` finite positions, and `horizon >= 1`.
///
/// # Errors
/// [`PredictError::BadInput`].
pub fn check_input(observed: &[Point2], min_len: usize, horizon: usize) -> Result<()> {
    if horizon == 0 {
        return Err(PredictError::BadInput("horizon must be >= 1".into()));
    }
    if horizon > MAX_HORIZON {
        return Err(PredictError::BadInput(format!(
            "horizon {horizon} is larger than the supported {MAX_HORIZON}"
        )));
    }
    if observed.len() < min_len {
        return Err(PredictError::BadInput(format!(
            "{} observed positions, need at least {min_len}",
            observed.len()
        )));
    }
    if let Some(p) = observed
        .iter()
        .find(|p| !(p[0].is_finite() && p[1].is_finite()))
    {
        return Err(PredictError::BadInput(format!(
            "observed position {p:?} is not finite"
        )));
    }
    Ok(())
}

/// The largest horizon a predictor is asked for ([`check_input`]): 10,000 steps (over an hour
/// of ETH/UCY samples), so a mistyped count is an error, not an allocation that aborts.
pub const MAX_HORIZON: usize = 10_000;

/// Checks a prediction: exactly `horizon` finite positions.
///
/// # Errors
/// [`PredictError::BadOutput`].
pub fn check_output(predicted: &[Point2], horizon: usize) -> Result<()> {
    if predicted.len() != horizon {
        return Err(PredictError::BadOutput(format!(
            "{} positions predicted, {horizon} asked for",
            predicted.len()
        )));
    }
    if let Some(p) = predicted
        .iter()
        .find(|p| !(p[0].is_finite() && p[1].is_finite()))
    {
        return Err(PredictError::BadOutput(format!(
            "predicted position {p:?} is not finite"
        )));
    }
    Ok(())
}

/// Constant velocity: the last observed displacement, repeated.
///
/// # Example
/// ```
/// use cpnav_predict::{ConstantVelocity, Predictor};
/// let p = ConstantVelocity.predict(&[[0.0, 0.0], [0.5, 1.0]], 2)?;
/// assert_eq!(p, vec![[1.0, 2.0], [1.5, 3.0]]);
/// # Ok::<(), cpnav_predict::PredictError>(())
/// ```
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ConstantVelocity;

impl Predictor for ConstantVelocity {
    fn predict(&self, observed: &[Point2], horizon: usize) -> Result<Vec<Point2>> {
        check_input(observed, 2, horizon)?;
        let last = observed[observed.len() - 1];
        let prev = observed[observed.len() - 2];
        let v = [last[0] - prev[0], last[1] - prev[1]];
        let out: Vec<Point2> = (1..=horizon)
            .map(|h| {
                let h = h as f64;
                [last[0] + h * v[0], last[1] + h * v[1]]
            })
            .collect();
        check_output(&out, horizon)?;
        Ok(out)
    }
}

/// Least-squares straight line through the observations, `p(t) = a + b t` with `t = 0..n-1`,
/// extrapolated to `t = n - 1 + h` (faer QR least squares). One observation predicts standing
/// still.
///
/// # Example
/// ```
/// use cpnav_predict::{LinearFit, Predictor};
/// // noisy-free line x = 1 + 2t, y = -t
/// let obs: Vec<[f64; 2]> = (0..4).map(|t| [1.0 + 2.0 * t as f64, -(t as f64)]).collect();
/// let p = LinearFit.predict(&obs, 1)?;
/// assert!((p[0][0] - 9.0).abs() < 1e-9 && (p[0][1] + 4.0).abs() < 1e-9);
/// # Ok::<(), cpnav_predict::PredictError>(())
/// ```
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct LinearFit;

impl Predictor for LinearFit {
    fn predict(&self, observed: &[Point2], horizon: usize) -> Result<Vec<Point2>> {
        check_input(observed, 1, horizon)?;
        let n = observed.len();
        if n == 1 {
            return Ok(vec![observed[0]; horizon]);
        }
        let design = Mat::from_fn(n, 2, |i, j| if j == 0 { 1.0 } else { i as f64 });
        let targets = Mat::from_fn(n, 2, |i, j| observed[i][j]);
        // coef[(0, d)] = a_d, coef[(1, d)] = b_d
        let coef = design.qr().solve_lstsq(&targets);
        let out: Vec<Point2> = (1..=horizon)
            .map(|h| {
                let t = (n - 1 + h) as f64;
                [
                    coef[(0, 0)] + t * coef[(1, 0)],
                    coef[(0, 1)] + t * coef[(1, 1)],
                ]
            })
            .collect();
        check_output(&out, horizon)?;
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn a_horizon_beyond_the_cap_is_an_error_not_an_allocation() {
        let walk = [[0.0, 0.0], [1.0, 0.0]];
        for h in [MAX_HORIZON + 1, 1 << 40, usize::MAX] {
            let e = ConstantVelocity.predict(&walk, h).expect_err("too long");
            assert!(e.to_string().contains("horizon"), "{e}");
        }
        assert_eq!(
            ConstantVelocity
                .predict(&walk, MAX_HORIZON)
                .expect("ok")
                .len(),
            MAX_HORIZON
        );
    }

    fn line(p0: Point2, v: Point2, n: usize) -> Vec<Point2> {
        (0..n)
            .map(|t| [p0[0] + v[0] * t as f64, p0[1] + v[1] * t as f64])
            .collect()
    }

    proptest! {
        #[test]
        fn constant_velocity_is_exact_on_straight_lines(
            x in -50.0..50.0f64, y in -50.0..50.0f64, vx in -2.0..2.0f64, vy in -2.0..2.0f64,
            n in 2usize..10, k in 1usize..20,
        ) {
            let all = line([x, y], [vx, vy], n + k);
            let p = ConstantVelocity.predict(&all[..n], k).unwrap();
            for (a, b) in p.iter().zip(&all[n..]) {
                prop_assert!((a[0] - b[0]).abs() < 1e-9 && (a[1] - b[1]).abs() < 1e-9);
            }
        }

        #[test]
        fn linear_fit_matches_closed_form_least_squares(
            pts in proptest::collection::vec((-20.0..20.0f64, -20.0..20.0f64), 2..12),
            k in 1usize..13,
        ) {
            let obs: Vec<Point2> = pts.iter().map(|&(a, b)| [a, b]).collect();
            let n = obs.len() as f64;
            // oracle: closed-form simple regression on t = 0..n-1
            let tm = (n - 1.0) / 2.0;
            let stt: f64 = (0..obs.len()).map(|t| (t as f64 - tm).powi(2)).sum();
            let p = LinearFit.predict(&obs, k).unwrap();
            #[expect(clippy::needless_range_loop, reason = "d is the coordinate of several arrays")]
            for d in 0..2 {
                let ym = obs.iter().map(|p| p[d]).sum::<f64>() / n;
                let sty: f64 = obs.iter().enumerate().map(|(t, p)| (t as f64 - tm) * (p[d] - ym)).sum();
                let b = sty / stt;
                for h in 1..=k {
                    let t = n - 1.0 + h as f64;
                    let want = ym + b * (t - tm);
                    prop_assert!((p[h - 1][d] - want).abs() < 1e-6 * (1.0 + want.abs()));
                }
            }
        }
    }

    #[test]
    fn bad_inputs_are_errors() {
        assert!(ConstantVelocity.predict(&[[0.0, 0.0]], 3).is_err());
        assert!(
            ConstantVelocity
                .predict(&[[0.0, 0.0], [1.0, 0.0]], 0)
                .is_err()
        );
        assert!(LinearFit.predict(&[], 3).is_err());
        assert!(
            LinearFit
                .predict(&[[f64::NAN, 0.0], [1.0, 0.0]], 3)
                .is_err()
        );
        assert_eq!(
            LinearFit.predict(&[[1.0, 2.0]], 2).unwrap(),
            vec![[1.0, 2.0]; 2]
        );
    }

    #[test]
    fn closures_are_predictors_and_outputs_are_checked() {
        let stay = |obs: &[Point2], k: usize| vec![obs[obs.len() - 1]; k];
        assert_eq!(stay.predict(&[[1.0, 1.0]], 2).unwrap(), vec![[1.0, 1.0]; 2]);
        let short = |_: &[Point2], _: usize| vec![[0.0, 0.0]];
        assert!(matches!(
            short.predict(&[[1.0, 1.0]], 2),
            Err(PredictError::BadOutput(_))
        ));
        let nan = |_: &[Point2], k: usize| vec![[f64::NAN, 0.0]; k];
        assert!(nan.predict(&[[1.0, 1.0]], 2).is_err());
        let batch = ConstantVelocity
            .predict_batch(
                &[
                    line([0.0, 0.0], [1.0, 0.0], 3),
                    line([0.0, 0.0], [0.0, 1.0], 3),
                ],
                1,
            )
            .unwrap();
        assert_eq!(batch, vec![vec![[3.0, 0.0]], vec![[0.0, 3.0]]]);
    }
}
