//! Weighted split conformal prediction (Barber, Candes, Ramdas, Tibshirani 2023).
//!
//! For non-exchangeable data (drift, recency), calibration sample `j` gets a fixed weight
//! `w_j >= 0` and the test point a weight `w_{n+1}` whose mass sits at `+infinity`:
//!
//! ```text
//! p_j = w_j / (sum_i w_i + w_{n+1})
//! C   = Quantile_{1-a}( sum_j p_j delta_{R_j} + p_{n+1} delta_{+inf} )
//!     = the smallest R_(k) with sum_{i <= k} p_(i) >= 1 - a, or +inf if none
//! ```
//!
//! With all weights equal (the test point's too) this is exactly split CP: the rank
//! `ceil((n+1)(1-a))` is then taken in exact arithmetic ([`Miscoverage::rank`]), not from a
//! float sum. Otherwise the cumulative sum is compared with a relative slack of
//! `(n + 1) * f64::EPSILON`, the rounding a sum of `n + 1` weights can carry.

use crate::error::{ConformalError, Result};
use crate::miscoverage::Miscoverage;
use crate::quantile::{Quantile, check_scores, split_conformal_quantile};

/// The weighted conformal quantile.
///
/// # Arguments
/// * `scores`: calibration scores `R_1..R_n` (finite, `>= 0`).
/// * `weights`: one weight `>= 0` per score, not all zero together with `test_weight`.
/// * `test_weight`: the test point's weight `w_{n+1} >= 0` (placed at `+infinity`).
///
/// # Errors
/// [`ConformalError::BadWeights`] for mismatched lengths, negative or non-finite weights, or a
/// zero total; [`ConformalError::BadScore`] for bad scores.
///
/// # Example
/// ```
/// use cpnav_conformal::{weighted_quantile, split_conformal_quantile, Miscoverage};
/// let scores = [0.5, 0.1, 0.4, 0.2, 0.3];
/// let a = Miscoverage::new(0.3)?;
/// let equal = weighted_quantile(&scores, &[1.0; 5], 1.0, a)?;
/// assert_eq!(equal, split_conformal_quantile(&scores, a)?);
/// assert_eq!(equal.finite(), Some(0.5));           // rank ceil(6 * 0.7) = 5
/// // Down-weighting the two oldest samples (0.5 and 0.1) moves the quantile to 0.4.
/// let recent = weighted_quantile(&scores, &[0.1, 0.1, 1.0, 1.0, 1.0], 1.0, a)?;
/// assert_eq!(recent.finite(), Some(0.4));
/// # Ok::<(), cpnav_conformal::ConformalError>(())
/// ```
pub fn weighted_quantile(
    scores: &[f64],
    weights: &[f64],
    test_weight: f64,
    miscoverage: Miscoverage,
) -> Result<Quantile> {
    if scores.len() != weights.len() {
        return Err(ConformalError::BadWeights(format!(
            "{} scores but {} weights",
            scores.len(),
            weights.len()
        )));
    }
    if scores.is_empty() {
        return Err(ConformalError::Shape("no calibration scores".into()));
    }
    check_scores(scores, 1)?;
    if let Some(w) = weights
        .iter()
        .chain(std::iter::once(&test_weight))
        .find(|w| !(w.is_finite() && **w >= 0.0))
    {
        return Err(ConformalError::BadWeights(format!(
            "weight {w} is not finite and >= 0"
        )));
    }
    // equal weights: the exact split rank, which a float sum can miss by one when
    // (n + 1)(1 - a) lies within rounding of an integer
    if test_weight > 0.0 && weights.iter().all(|&w| w == test_weight) {
        return split_conformal_quantile(scores, miscoverage);
    }
    // the quantile depends on the weights' ratios only: weights whose sum overflows (each
    // finite) are divided by the largest first, which gave the largest score before
    let largest = weights.iter().copied().fold(test_weight, f64::max);
    let scale = if (weights.iter().sum::<f64>() + test_weight).is_finite() {
        1.0
    } else {
        largest
    };
    let total: f64 = weights.iter().map(|w| w / scale).sum::<f64>() + test_weight / scale;
    if total <= 0.0 {
        return Err(ConformalError::BadWeights("all weights are zero".into()));
    }
    let mut order: Vec<usize> = (0..scores.len()).collect();
    order.sort_by(|&i, &j| scores[i].total_cmp(&scores[j]));
    let slack = (scores.len() as f64 + 1.0) * f64::EPSILON;
    let target = miscoverage.confidence() * total * (1.0 - slack);
    let mut cumulative = 0.0;
    for &i in &order {
        cumulative += weights[i] / scale;
        if cumulative >= target {
            return Ok(Quantile::Finite(scores[i]));
        }
    }
    Ok(Quantile::Infinite)
}

/// Recency weights `w_j = decay^(n + 1 - j)` for `j = 1..n`, oldest first: the choice
/// Barber et al. (2023, Sec. 5, `decay = 0.99`) use for drifting data. The newest calibration
/// score has weight `decay` and the test point, whose weight [`weighted_quantile`] takes
/// apart, weight 1, one step newer.
///
/// # Errors
/// [`ConformalError::BadParameter`] unless `0 < decay <= 1`.
pub fn recency_weights(n: usize, decay: f64) -> Result<Vec<f64>> {
    if !(decay > 0.0 && decay <= 1.0) {
        return Err(ConformalError::BadParameter {
            name: "decay",
            value: decay,
            reason: "must be in (0, 1]",
        });
    }
    // the exponent saturates at i32::MAX (only past 2^31 scores)
    Ok((0..n)
        .map(|j| decay.powi(i32::try_from(n - j).unwrap_or(i32::MAX)))
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn weights_whose_sum_overflows_give_the_quantile_of_their_ratios() {
        let a = Miscoverage::new(0.5).unwrap();
        let scores = [1.0, 2.0, 3.0, 4.0];
        let small = weighted_quantile(&scores, &[1.0, 1.0, 1.0, 1.0], 1.0, a).unwrap();
        // each weight finite, their sum not: the same ratios, the same quantile
        let huge = weighted_quantile(&scores, &[f64::MAX; 4], f64::MAX, a).unwrap();
        assert_eq!(small, huge);
        assert_eq!(small, Quantile::Finite(3.0));
        // unequal, so not the equal-weights shortcut: ratios 4 : 1 : 1 : 1 with a test weight
        // of 1 (total 8): the 0.5 quantile is the first score, whose weight is half the total
        let m = f64::MAX / 4.0;
        let skew = weighted_quantile(&scores, &[f64::MAX, m, m, m], m, a).unwrap();
        assert_eq!(skew, Quantile::Finite(1.0));
        let unit = weighted_quantile(&scores, &[4.0, 1.0, 1.0, 1.0], 1.0, a).unwrap();
        assert_eq!(skew, unit);
    }

    #[test]
    fn equal_weights_take_the_exact_split_rank() {
        // (n + 1)(1 - a) = 1000.000000000001: rank 1001 > n, an infinite quantile, which the
        // float sum of 1000 ones (with a relative slack of 1e-12) returned as the largest score
        let scores: Vec<f64> = (1..=1000).map(f64::from).collect();
        let a = Miscoverage::new(0.000999000999).unwrap();
        assert_eq!(a.rank(1000), 1001);
        for w in [1.0, 0.25, 7.0] {
            let q = weighted_quantile(&scores, &vec![w; 1000], w, a).unwrap();
            assert_eq!(q, Quantile::Infinite, "weight {w}");
        }
        // and below that boundary, the exact rank-1000 score
        let b = Miscoverage::new(0.001).unwrap();
        let q = weighted_quantile(&scores, &[1.0; 1000], 1.0, b).unwrap();
        assert_eq!(q, split_conformal_quantile(&scores, b).unwrap());
        assert_eq!(q, Quantile::Finite(1000.0));
    }

    #[test]
    fn recency_weights_are_barber_et_al_s_with_the_test_point_one_step_newer() {
        assert_eq!(recency_weights(3, 0.5).unwrap(), vec![0.125, 0.25, 0.5]);
        assert_eq!(recency_weights(4, 1.0).unwrap(), vec![1.0; 4]);
        assert!(recency_weights(0, 0.9).unwrap().is_empty());
        // scores 1, 2 (oldest first) at a = 0.4: weights 0.25 and 0.5 beside the test point's
        // 1 sum to 0.75 at the largest score, below 0.6 x 1.75 = 1.05, so the quantile is
        // infinite (with the newest score at weight 1, as before, it was 2)
        let a = Miscoverage::new(0.4).unwrap();
        let w = recency_weights(2, 0.5).unwrap();
        assert_eq!(
            weighted_quantile(&[1.0, 2.0], &w, 1.0, a).unwrap(),
            Quantile::Infinite
        );
        // no decay: split conformal
        let scores: Vec<f64> = (1..=19).map(f64::from).collect();
        let b = Miscoverage::new(0.1).unwrap();
        assert_eq!(
            weighted_quantile(&scores, &recency_weights(19, 1.0).unwrap(), 1.0, b).unwrap(),
            split_conformal_quantile(&scores, b).unwrap()
        );
        assert!(recency_weights(3, 0.0).is_err() && recency_weights(3, 1.5).is_err());
    }
}
