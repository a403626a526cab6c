//! The two-sample Kolmogorov-Smirnov distance, exact with ties.

use crate::error::{ExchangeabilityError, check_pair};

/// An exact two-sample KS distance `D = numerator / (n m)`.
///
/// Both empirical CDFs jump in multiples of `1/n` and `1/m`, so
/// `|F_a(x) - F_b(x)| = |i m - j n| / (n m)` with the integer counts `i = #{a <= x}`,
/// `j = #{b <= x}`. Keeping the integer numerator makes comparisons such as the permutation
/// test's `D* >= D` exact: no tie is lost to floating-point rounding.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct KsDistance {
    numerator: u64,
    n: usize,
    m: usize,
}

impl KsDistance {
    /// Builds a distance from its integer numerator over `n m` (used by the permutation test).
    pub(crate) fn from_parts(numerator: u64, n: usize, m: usize) -> Self {
        Self { numerator, n, m }
    }

    /// The integer numerator `max_x |i m - j n|`.
    #[must_use]
    pub fn numerator(&self) -> u64 {
        self.numerator
    }

    /// The denominator `n m`.
    #[must_use]
    pub fn denominator(&self) -> u64 {
        self.n as u64 * self.m as u64
    }

    /// Size `n` of the first (calibration) sample.
    #[must_use]
    pub fn n(&self) -> usize {
        self.n
    }

    /// Size `m` of the second (new) sample.
    #[must_use]
    pub fn m(&self) -> usize {
        self.m
    }

    /// The distance as a float in [0, 1] (the correctly rounded quotient for `n m <= 2^53`).
    #[must_use]
    pub fn value(&self) -> f64 {
        self.numerator as f64 / self.denominator() as f64
    }
}

/// The exact two-sample KS distance `sup_x |F_a(x) - F_b(x)|` as an integer fraction.
///
/// Sorts copies of both samples and merges them, evaluating the CDF difference only after all
/// values tied at the current `x` (from both samples) have been counted; `-0.0` and `0.0` are
/// the same value. O((n + m) log(n + m)).
///
/// # Errors
/// [`ExchangeabilityError::EmptySample`], [`ExchangeabilityError::NonFiniteScore`] (naming
/// `a` as the calibration and `b` as the new sample and the 0-based index), and
/// [`ExchangeabilityError::TooManyScores`].
///
/// # Example
/// ```
/// use cpnav_exchangeability::ks_distance_exact;
/// // x = 1: F_a = 2/3, F_b = 1/3, the largest gap
/// let d = ks_distance_exact(&[1.0, 1.0, 2.0], &[1.0, 2.0, 2.0])?;
/// assert_eq!((d.numerator(), d.denominator()), (3, 9));
/// # Ok::<(), cpnav_exchangeability::ExchangeabilityError>(())
/// ```
pub fn ks_distance_exact(a: &[f64], b: &[f64]) -> Result<KsDistance, ExchangeabilityError> {
    check_pair(a, b)?;
    let mut xs = a.to_vec();
    let mut ys = b.to_vec();
    xs.sort_unstable_by(f64::total_cmp);
    ys.sort_unstable_by(f64::total_cmp);
    let (n, m) = (xs.len(), ys.len());
    let (ni, mi) = (n as i64, m as i64);
    let (mut i, mut j) = (0usize, 0usize);
    let mut best = 0i64;
    while i < n && j < m {
        let x = if xs[i] <= ys[j] { xs[i] } else { ys[j] };
        // `<=` groups -0.0 with 0.0 (total_cmp puts them next to each other)
        while i < n && xs[i] <= x {
            i += 1;
        }
        while j < m && ys[j] <= x {
            j += 1;
        }
        best = best.max((i as i64 * mi - j as i64 * ni).abs());
    }
    // once one sample is exhausted its CDF is 1, and the other's only grows towards 1: the
    // gap only shrinks from here, so the loop above has already seen the supremum
    Ok(KsDistance::from_parts(best as u64, n, m))
}

/// The two-sample Kolmogorov-Smirnov distance `D = sup_x |F_a(x) - F_b(x)|` (paper Sec. 3.2.1).
///
/// Exact with ties: see [`ks_distance_exact`], of which this is
/// [`KsDistance::value`]. Symmetric in its arguments.
///
/// # Errors
/// As [`ks_distance_exact`]: an empty sample, a NaN or infinite score (naming the sample and
/// index), or more than [`crate::MAX_POOLED`] scores in all.
///
/// # Example
/// ```
/// use cpnav_exchangeability::ks_distance;
/// assert_eq!(ks_distance(&[1.0, 2.0, 3.0], &[4.0, 5.0, 6.0])?, 1.0);
/// // x = 1 and x = 3 both give |F_a - F_b| = 1/4
/// assert_eq!(ks_distance(&[1.0, 2.0, 3.0, 4.0], &[2.0, 4.0])?, 0.25);
/// # Ok::<(), cpnav_exchangeability::ExchangeabilityError>(())
/// ```
pub fn ks_distance(a: &[f64], b: &[f64]) -> Result<f64, ExchangeabilityError> {
    ks_distance_exact(a, b).map(|d| d.value())
}
