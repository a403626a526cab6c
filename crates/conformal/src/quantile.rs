//! Split-conformal quantiles (paper Sec. 2.1, `C_t = Quantile_{1-a}{R_j(t)}`).
//!
//! With `n` calibration scores and miscoverage `a`, the conformal quantile is the `r`-th
//! smallest score, `r = ceil((n + 1)(1 - a))`; when `r > n` it is `+infinity`: no finite radius
//! has the guarantee `P(R <= C) >= 1 - a` with so few samples. [`Quantile`] says so in its type.

use crate::error::{ConformalError, Result};
use crate::miscoverage::Miscoverage;

/// A conformal quantile: a finite radius, or infinite when the calibration set is too small.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Quantile {
    /// A finite threshold.
    Finite(f64),
    /// No finite threshold has the requested coverage.
    Infinite,
}

impl Quantile {
    /// The finite value, if any.
    pub fn finite(self) -> Option<f64> {
        match self {
            Quantile::Finite(x) => Some(x),
            Quantile::Infinite => None,
        }
    }

    /// The value as an `f64` (`f64::INFINITY` when infinite).
    pub fn to_f64(self) -> f64 {
        self.finite().unwrap_or(f64::INFINITY)
    }

    /// Whether this threshold covers `score` (`score <= q`; an infinite one covers everything).
    pub fn covers(self, score: f64) -> bool {
        match self {
            Quantile::Finite(q) => score <= q,
            Quantile::Infinite => true,
        }
    }

    /// Whether it is finite.
    pub fn is_finite(self) -> bool {
        matches!(self, Quantile::Finite(_))
    }
}

impl serde::Serialize for Quantile {
    /// A number, or `null` when infinite.
    fn serialize<S: serde::Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        match self {
            Quantile::Finite(x) => s.serialize_f64(*x),
            Quantile::Infinite => s.serialize_none(),
        }
    }
}

/// Checks that every score is finite and non-negative.
pub(crate) fn check_scores(scores: &[f64], horizon: usize) -> Result<()> {
    match scores.iter().position(|x| !(x.is_finite() && *x >= 0.0)) {
        Some(sample) => Err(ConformalError::BadScore {
            sample,
            horizon,
            value: scores[sample],
        }),
        None => Ok(()),
    }
}

/// The `rank`-th smallest (1-based) of ascending `sorted`, or infinite past the end.
pub(crate) fn order_statistic(sorted: &[f64], rank: usize) -> Quantile {
    match rank.checked_sub(1).and_then(|i| sorted.get(i)) {
        Some(&x) => Quantile::Finite(x),
        None if rank == 0 => Quantile::Finite(f64::NEG_INFINITY),
        None => Quantile::Infinite,
    }
}

/// The split-conformal quantile of one column of scores.
///
/// # Errors
/// [`ConformalError::BadScore`] for a NaN, infinite or negative score;
/// [`ConformalError::Shape`] for an empty slice.
///
/// # Example
/// ```
/// use cpnav_conformal::{split_conformal_quantile, Miscoverage, Quantile};
/// let scores = [0.4, 0.1, 0.3, 0.2];
/// // n = 4, a = 0.4: rank ceil(5 * 0.6) = 3, the third smallest score
/// let q = split_conformal_quantile(&scores, Miscoverage::new(0.4)?)?;
/// assert_eq!(q, Quantile::Finite(0.3));
/// // a = 0.1: rank ceil(5 * 0.9) = 5 > 4, infinite
/// let q = split_conformal_quantile(&scores, Miscoverage::new(0.1)?)?;
/// assert_eq!(q, Quantile::Infinite);
/// # Ok::<(), cpnav_conformal::ConformalError>(())
/// ```
pub fn split_conformal_quantile(scores: &[f64], miscoverage: Miscoverage) -> Result<Quantile> {
    if scores.is_empty() {
        return Err(ConformalError::Shape("no calibration scores".into()));
    }
    check_scores(scores, 1)?;
    let mut sorted = scores.to_vec();
    sorted.sort_by(f64::total_cmp);
    Ok(order_statistic(&sorted, miscoverage.rank(sorted.len())))
}
