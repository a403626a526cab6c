//! Discrete confidence levels (paper Sec. 3.1: the finite set `C = {c^1 > ... > c^m}`).
//!
//! A place's empirical confidence `c(s, t)` is mapped to the largest level `<= c(s, t)`.
//! For a level `c` the planners need the integer threshold `k` with
//! `count / (n + 1) >= c  <=>  count >= k`; [`min_count`] computes it so that it agrees exactly
//! with the floating-point comparison that a direct evaluation of `c(s, t) >= c` would make.

use crate::error::{ConformalError, Result};

/// Which denominator the per-cell confidence uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ConfidenceForm {
    /// `count / (n + 1)`: finite-sample valid (the default).
    #[default]
    FiniteSample,
    /// `count / n`: the paper's form.
    Paper,
}

impl ConfidenceForm {
    /// The denominator for `n` samples (`n + 1` saturates at `usize::MAX`).
    pub fn denominator(self, n: usize) -> usize {
        match self {
            ConfidenceForm::FiniteSample => n.saturating_add(1),
            ConfidenceForm::Paper => n,
        }
    }

    /// `count / denominator(n)` as `f64` (0 when `n = 0` in the paper form).
    pub fn confidence(self, count: usize, n: usize) -> f64 {
        let den = self.denominator(n);
        if den == 0 {
            0.0
        } else {
            count as f64 / den as f64
        }
    }

    /// The confidence of a place far from every obstacle (every score covered).
    pub fn obstacle_free(self, n: usize) -> f64 {
        self.confidence(n, n)
    }
}

/// The smallest count `k <= n` with `confidence(k, n) >= level`, or `None` if even `k = n`
/// falls short. Consistent with the float comparison by construction.
pub fn min_count(level: f64, n: usize, form: ConfidenceForm) -> Option<usize> {
    if level.is_nan() {
        return None;
    }
    if level <= 0.0 {
        return Some(0);
    }
    let den = form.denominator(n) as f64;
    let guess = (level * den).ceil().clamp(0.0, n as f64 + 1.0) as usize;
    // adjust the guess by the exact float predicate
    let ok = |k: usize| form.confidence(k, n) >= level;
    let mut k = guess.min(n);
    while k > 0 && ok(k - 1) {
        k -= 1;
    }
    // k < n: with n = usize::MAX, k + 1 past n overflowed
    while k < n && !ok(k) {
        k += 1;
    }
    ok(k).then_some(k)
}

/// A validated set of confidence levels in (0, 1], kept in decreasing order without repeats.
///
/// # Example
/// ```
/// use cpnav_conformal::ConfidenceLevels;
/// let levels = ConfidenceLevels::new(&[0.8, 0.95, 0.9])?;
/// assert_eq!(levels.as_slice(), &[0.95, 0.9, 0.8]);
/// assert_eq!(levels.level_of(0.93), Some(1));     // 0.9 is the largest level <= 0.93
/// assert_eq!(levels.level_of(0.5), None);
/// # Ok::<(), cpnav_conformal::ConformalError>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct ConfidenceLevels {
    levels: Vec<f64>,
}

impl ConfidenceLevels {
    /// Validates and sorts the levels.
    ///
    /// # Errors
    /// [`ConformalError::ConfidenceOutOfRange`] for a level outside (0, 1] or NaN;
    /// [`ConformalError::Shape`] for an empty set.
    pub fn new(levels: &[f64]) -> Result<Self> {
        if levels.is_empty() {
            return Err(ConformalError::Shape("no confidence levels".into()));
        }
        if let Some(&value) = levels.iter().find(|&&c| !(c > 0.0 && c <= 1.0)) {
            return Err(ConformalError::ConfidenceOutOfRange { value });
        }
        let mut levels = levels.to_vec();
        levels.sort_by(|a, b| b.total_cmp(a));
        levels.dedup();
        Ok(Self { levels })
    }

    /// The levels, highest first.
    pub fn as_slice(&self) -> &[f64] {
        &self.levels
    }

    /// Number of levels `m`.
    pub fn len(&self) -> usize {
        self.levels.len()
    }

    /// Always false (a set has at least one level).
    pub fn is_empty(&self) -> bool {
        self.levels.is_empty()
    }

    /// Level `i` (0 is the highest).
    ///
    /// # Panics
    /// For `i >= len()`, as slice indexing does; [`ConfidenceLevels::as_slice`] gives `get`
    /// with an `Option`.
    pub fn get(&self, i: usize) -> f64 {
        self.levels[i]
    }

    /// The index of the largest level `<= confidence`, if any.
    pub fn level_of(&self, confidence: f64) -> Option<usize> {
        self.levels.iter().position(|&c| c <= confidence)
    }

    /// For each level, the count threshold of [`min_count`].
    pub fn min_counts(&self, n: usize, form: ConfidenceForm) -> Vec<Option<usize>> {
        self.levels.iter().map(|&c| min_count(c, n, form)).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_largest_sample_count_does_not_overflow() {
        assert_eq!(
            ConfidenceForm::FiniteSample.denominator(usize::MAX),
            usize::MAX
        );
        assert_eq!(
            min_count(0.5, usize::MAX, ConfidenceForm::FiniteSample),
            min_count(0.5, usize::MAX, ConfidenceForm::Paper)
        );
    }

    #[test]
    fn min_count_agrees_with_the_float_predicate() {
        for n in 0..300 {
            for form in [ConfidenceForm::FiniteSample, ConfidenceForm::Paper] {
                for level in [0.01, 0.1, 0.5, 0.8, 0.9, 0.95, 0.99, 0.999, 1.0, 1.0 / 3.0] {
                    let brute = (0..=n).find(|&k| form.confidence(k, n) >= level);
                    assert_eq!(
                        min_count(level, n, form),
                        brute,
                        "n={n} level={level} {form:?}"
                    );
                }
            }
        }
    }

    #[test]
    fn bad_levels_are_rejected() {
        for bad in [0.0, -0.1, 1.5, f64::NAN] {
            assert!(ConfidenceLevels::new(&[0.9, bad]).is_err());
        }
        assert!(ConfidenceLevels::new(&[]).is_err());
    }
}
