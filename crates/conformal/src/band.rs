//! Tolerance bands for measured rates: the statistics behind `cargo xtask coverage`.
//!
//! A regression suite measures rates (coverage, rejection rate, collision rate) by simulation
//! and must tell a real change from sampling noise. Every band here is a nominal interval
//! widened by `z` standard deviations of the estimator, with the standard deviation stated in
//! closed form:
//!
//! ```text
//! binomial rate over m trials:        sd(p) = sqrt(p (1 - p) / m)
//! split-CP coverage, exchangeable,    E[coverage] = k / (n + 1),  k = ceil((n + 1)(1 - a))
//!   n calibration scores, m tests     Var(coverage of one repetition)
//!   per repetition, r repetitions:        = p (1 - p) (1/m + (1 - 1/m) / (n + 2))
//!                                     sd(mean) = sqrt(that / r)
//! ```
//!
//! The split-CP variance is exact for continuous scores: given the calibration set, the
//! coverage `C` of the `k`-th order statistic is `Beta(k, n + 1 - k)` (variance
//! `p (1 - p) / (n + 2)`), and the `m` test indicators are binomial given `C`. The paper's
//! Sec. 2.1 guarantee `1 - a <= P(R <= C_t) <= 1 - a + 1 / (n + 1)` is the looser statement of
//! the same fact; the band around `k / (n + 1)` is what can tell `k / (n + 1)` from `k / n`
//! ([`RateBand::excludes`]).
//!
//! # Example
//! ```
//! use cpnav_conformal::{Miscoverage, RateBand};
//! let a = Miscoverage::new(0.05)?;
//! // n = 19: rank 19, expected coverage 19/20 = 0.95 (k/n would be 1.0)
//! let band = RateBand::split_coverage(19, a, 20_000, 1, 4.0)?;
//! assert_eq!(band.expected, 0.95);
//! assert!(band.contains(0.951) && band.excludes(19.0 / 19.0));
//! # Ok::<(), cpnav_conformal::ConformalError>(())
//! ```

use crate::{ConformalError, Miscoverage, Result};

/// The binomial standard deviation `sqrt(p (1 - p) / trials)` of a rate `p` over `trials`.
pub fn binomial_sd(p: f64, trials: usize) -> f64 {
    (p.clamp(0.0, 1.0) * (1.0 - p.clamp(0.0, 1.0)) / trials.max(1) as f64).sqrt()
}

/// A band `[lower, upper]` a measured rate must fall in, around an expected value.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct RateBand {
    /// The rate the theory predicts (the midpoint of the nominal interval for an interval).
    pub expected: f64,
    /// The lowest rate accepted.
    pub lower: f64,
    /// The highest rate accepted.
    pub upper: f64,
}

fn check_z(z: f64) -> Result<()> {
    if z.is_finite() && z > 0.0 {
        Ok(())
    } else {
        Err(ConformalError::BadParameter {
            name: "z",
            value: z,
            reason: "the tolerance in standard deviations must be finite and > 0",
        })
    }
}

fn check_count(name: &'static str, value: usize) -> Result<()> {
    if value == 0 {
        Err(ConformalError::BadParameter {
            name,
            value: 0.0,
            reason: "must be at least 1",
        })
    } else {
        Ok(())
    }
}

impl RateBand {
    /// A band for a rate whose true value lies in `[low, high]` (a point when equal), measured
    /// over `trials` independent Bernoulli trials: `[low - z sd(low), high + z sd(high)]`,
    /// clipped to `[0, 1]`.
    ///
    /// # Errors
    /// [`ConformalError::BadParameter`] for `low > high`, values outside `[0, 1]`, no trials
    /// or a `z` that is not finite and positive.
    pub fn binomial(low: f64, high: f64, trials: usize, z: f64) -> Result<Self> {
        check_z(z)?;
        check_count("trials", trials)?;
        for (name, v) in [("low", low), ("high", high)] {
            if !(0.0..=1.0).contains(&v) {
                return Err(ConformalError::BadParameter {
                    name,
                    value: v,
                    reason: "a rate must be in [0, 1]",
                });
            }
        }
        if low > high {
            return Err(ConformalError::BadParameter {
                name: "low",
                value: low,
                reason: "must not exceed high",
            });
        }
        Ok(Self {
            expected: 0.5 * (low + high),
            lower: (low - z * binomial_sd(low, trials)).max(0.0),
            upper: (high + z * binomial_sd(high, trials)).min(1.0),
        })
    }

    /// A one-sided band `[0, bound + z sd(bound)]` for a rate that theory only bounds from
    /// above (a collision rate under a union bound), over `trials` trials.
    ///
    /// # Errors
    /// As [`RateBand::binomial`]; a NaN bound (`f64::min` would read it as 1) or a negative
    /// one, named `bound`.
    pub fn at_most(bound: f64, trials: usize, z: f64) -> Result<Self> {
        if bound.is_nan() || bound < 0.0 {
            return Err(ConformalError::BadParameter {
                name: "bound",
                value: bound,
                reason: "must be a number >= 0",
            });
        }
        let b = Self::binomial(bound.min(1.0), bound.min(1.0), trials, z)?;
        Ok(Self {
            expected: bound,
            lower: 0.0,
            upper: b.upper,
        })
    }

    /// The expected coverage `k / (n + 1)` of split CP with `n` continuous exchangeable
    /// calibration scores (`k = ceil((n + 1)(1 - a))`; 1 when `k > n`, the infinite quantile).
    pub fn split_coverage_expected(n: usize, miscoverage: Miscoverage) -> f64 {
        let k = miscoverage.rank(n);
        if k > n {
            1.0
        } else {
            k as f64 / (n as f64 + 1.0)
        }
    }

    /// The band of the mean coverage of split CP over `reps` independent repetitions, each
    /// with its own `n` calibration scores and `tests` test scores: `k / (n + 1)` widened by `z`
    /// exact standard deviations (module docs).
    ///
    /// # Errors
    /// [`ConformalError::BadParameter`] for `n`, `reps` or `tests` of 0 or a bad `z`.
    pub fn split_coverage(
        n: usize,
        miscoverage: Miscoverage,
        reps: usize,
        tests: usize,
        z: f64,
    ) -> Result<Self> {
        check_z(z)?;
        check_count("n", n)?;
        check_count("reps", reps)?;
        check_count("tests", tests)?;
        let p = Self::split_coverage_expected(n, miscoverage);
        let m = tests as f64;
        let var = p * (1.0 - p) * (1.0 / m + (1.0 - 1.0 / m) / (n as f64 + 2.0)) / reps as f64;
        let tol = z * var.sqrt();
        Ok(Self {
            expected: p,
            lower: (p - tol).max(0.0),
            upper: (p + tol).min(1.0),
        })
    }

    /// A band for split CP over random calibration / test splits of one finite data set (real
    /// data): the pair is exchangeable by the random split, so the coverage lies in
    /// `[1 - a, k / (n + 1)]` (above `k / (n + 1)` only through ties); widened by `z` times the
    /// standard deviation of [`RateBand::split_coverage`] (conservative: sampling without
    /// replacement only lowers it).
    ///
    /// # Errors
    /// As [`RateBand::split_coverage`].
    pub fn split_coverage_random_splits(
        n: usize,
        miscoverage: Miscoverage,
        splits: usize,
        tests: usize,
        z: f64,
    ) -> Result<Self> {
        let b = Self::split_coverage(n, miscoverage, splits, tests, z)?;
        let tol = b.expected - b.lower;
        Ok(Self {
            expected: b.expected,
            lower: (miscoverage.confidence() - tol).max(0.0),
            upper: (b.expected + tol).min(1.0),
        })
    }

    /// A deterministic band `[center - half_width, center + half_width]` (a bound that holds
    /// for every sequence, such as ACP's time-average identity).
    ///
    /// # Errors
    /// [`ConformalError::BadParameter`] for a negative or non-finite half width, or a
    /// non-finite centre.
    pub fn deterministic(center: f64, half_width: f64) -> Result<Self> {
        if !center.is_finite() {
            return Err(ConformalError::BadParameter {
                name: "center",
                value: center,
                reason: "must be finite",
            });
        }
        if !(half_width.is_finite() && half_width >= 0.0) {
            return Err(ConformalError::BadParameter {
                name: "half_width",
                value: half_width,
                reason: "must be finite and >= 0",
            });
        }
        Ok(Self {
            expected: center,
            lower: center - half_width,
            upper: center + half_width,
        })
    }

    /// Whether `rate` lies in the band.
    pub fn contains(&self, rate: f64) -> bool {
        rate >= self.lower && rate <= self.upper
    }

    /// Whether `rate` lies outside the band: a measurement inside the band rules `rate` out.
    pub fn excludes(&self, rate: f64) -> bool {
        !self.contains(rate)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::rngs::ChaCha8Rng;
    use rand::{RngExt, SeedableRng};

    #[test]
    fn binomial_sd_of_known_values() {
        assert_eq!(binomial_sd(0.5, 100), 0.05);
        assert_eq!(binomial_sd(0.0, 100), 0.0);
        assert_eq!(binomial_sd(1.0, 7), 0.0);
    }

    #[test]
    fn binomial_band_widens_by_z_sd_and_clips() {
        let b = RateBand::binomial(0.1, 0.1, 400, 3.0).unwrap();
        assert!((b.lower - (0.1 - 3.0 * 0.015)).abs() < 1e-12);
        assert!((b.upper - (0.1 + 3.0 * 0.015)).abs() < 1e-12);
        let b = RateBand::binomial(0.0, 0.99, 10, 4.0).unwrap();
        assert_eq!((b.lower, b.upper), (0.0, 1.0));
        assert!(RateBand::binomial(0.2, 0.1, 10, 4.0).is_err());
        assert!(RateBand::binomial(0.1, 1.1, 10, 4.0).is_err());
        assert!(RateBand::binomial(0.1, 0.1, 0, 4.0).is_err());
        assert!(RateBand::binomial(0.1, 0.1, 10, f64::NAN).is_err());
    }

    #[test]
    fn at_most_is_one_sided() {
        let b = RateBand::at_most(0.2, 10_000, 4.0).unwrap();
        assert_eq!(b.lower, 0.0);
        assert!((b.upper - (0.2 + 4.0 * 0.004)).abs() < 1e-12);
    }

    /// k/(n+1) in exact ranks: n = 19, a = 0.05 -> 19/20; n = 9, a = 0.2 -> 8/10; n = 3, a =
    /// 0.1 -> rank 4 > 3, infinite quantile, coverage 1.
    #[test]
    fn expected_split_coverage_is_k_over_n_plus_one() {
        let a = |s: &str| s.parse::<Miscoverage>().unwrap();
        assert_eq!(RateBand::split_coverage_expected(19, a("0.05")), 0.95);
        assert_eq!(RateBand::split_coverage_expected(9, a("0.2")), 0.8);
        assert_eq!(RateBand::split_coverage_expected(3, a("0.1")), 1.0);
    }

    /// The closed-form variance against a simulation of uniform scores: the sample sd of the
    /// per-repetition coverage is within 10% of the formula (2000 repetitions: the relative
    /// standard error of a sample sd is about 1/sqrt(2 * 2000) = 1.6%).
    #[test]
    fn split_coverage_variance_matches_simulation() {
        let a = Miscoverage::new(0.1).unwrap();
        let (n, m, reps) = (29, 20, 2000);
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let k = a.rank(n);
        let covs: Vec<f64> = (0..reps)
            .map(|_| {
                let mut cal: Vec<f64> = (0..n).map(|_| rng.random::<f64>()).collect();
                cal.sort_by(f64::total_cmp);
                let q = cal[k - 1];
                (0..m).filter(|_| rng.random::<f64>() <= q).count() as f64 / m as f64
            })
            .collect();
        let mean = covs.iter().sum::<f64>() / reps as f64;
        let var = covs.iter().map(|c| (c - mean).powi(2)).sum::<f64>() / (reps - 1) as f64;
        let band = RateBand::split_coverage(n, a, 1, m, 1.0).unwrap();
        let sd_formula = band.expected - band.lower;
        assert!(
            (var.sqrt() / sd_formula - 1.0).abs() < 0.1,
            "simulated sd {} vs formula {sd_formula}",
            var.sqrt()
        );
        // and the mean over the repetitions is in the band over all of them
        let band = RateBand::split_coverage(n, a, reps, m, 4.0).unwrap();
        assert!(band.contains(mean), "{mean} outside {band:?}");
    }

    /// The quick suite's claim: at n = 19, a = 0.05 with 20,000 one-test repetitions the band
    /// around k/(n+1) = 0.95 excludes k/n = 1; at n = 999 it could not (the difference 0.001
    /// is below the tolerance).
    #[test]
    fn band_resolves_k_over_n_only_at_small_n() {
        let a = Miscoverage::new(0.05).unwrap();
        let small = RateBand::split_coverage(19, a, 20_000, 1, 4.0).unwrap();
        assert!(small.excludes(19.0 / 19.0));
        let k = a.rank(999) as f64;
        let large = RateBand::split_coverage(999, a, 20_000, 1, 4.0).unwrap();
        assert!(large.contains(k / 999.0));
    }

    #[test]
    fn random_split_band_spans_the_guarantee() {
        let a = Miscoverage::new(0.1).unwrap();
        let b = RateBand::split_coverage_random_splits(100, a, 50, 100, 4.0).unwrap();
        assert!(b.lower < 0.9 && b.upper > RateBand::split_coverage_expected(100, a));
    }

    #[test]
    fn deterministic_band() {
        let b = RateBand::deterministic(0.1, 0.02).unwrap();
        assert!(b.contains(0.12) && b.excludes(0.1201));
        assert!(RateBand::deterministic(0.1, -1.0).is_err());
        // a NaN centre or bound made a band that contains nothing and excludes nothing
        assert!(RateBand::deterministic(f64::NAN, 0.02).is_err());
        assert!(RateBand::at_most(f64::NAN, 100, 3.0).is_err());
        let negative = RateBand::at_most(-0.1, 100, 3.0).unwrap_err().to_string();
        assert!(negative.contains("bound"), "{negative}");
        assert!(RateBand::at_most(0.05, 100, 3.0).is_ok());
    }
}
