//! Errors of the exchangeability diagnostics.

use std::fmt;

/// Which of the two samples an error is about.
///
/// [`crate::ks_distance`]`(a, b)` reports `a` as [`Sample::Calibration`] and `b` as
/// [`Sample::New`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Sample {
    /// The historical calibration scores `D_cal` (the first argument).
    Calibration,
    /// The new scores `D_new` of the warm-up batch (the second argument).
    New,
}

impl fmt::Display for Sample {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Sample::Calibration => "calibration",
            Sample::New => "new",
        })
    }
}

/// Everything that can go wrong in this crate: all of it is bad input, none of it panics.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ExchangeabilityError {
    /// A sample has no scores.
    #[error("the {sample} sample is empty")]
    EmptySample {
        /// The empty sample.
        sample: Sample,
    },
    /// A score is NaN or infinite.
    #[error("{sample} score {index} (0-based) is {value}: scores must be finite")]
    NonFiniteScore {
        /// The sample holding the bad score.
        sample: Sample,
        /// Its 0-based position in that sample (for the gate: among the scores pushed).
        index: usize,
        /// The bad value.
        value: f64,
    },
    /// The block length of the permutation test is 0.
    #[error("block length must be at least 1, got 0")]
    ZeroBlock,
    /// The number of permutations is 0.
    #[error("number of permutations must be at least 1, got 0")]
    ZeroPermutations,
    /// More permutations than [`crate::MAX_PERMUTATIONS`].
    #[error("number of permutations {value} exceeds the cap of {max}")]
    TooManyPermutations {
        /// The number asked for.
        value: usize,
        /// [`crate::MAX_PERMUTATIONS`].
        max: usize,
    },
    /// Permutations times pooled scores exceed [`crate::MAX_PERMUTATION_WORK`].
    #[error(
        "{permutations} permutations of {pooled} pooled scores exceed the work cap of {max} \
         (permutations x scores)"
    )]
    TooMuchWork {
        /// The number of permutations.
        permutations: usize,
        /// `n + m`.
        pooled: usize,
        /// [`crate::MAX_PERMUTATION_WORK`].
        max: u64,
    },
    /// The gate level `alpha_gate` is not in the open interval (0, 1) (or is NaN).
    #[error("gate level {0} is not in (0, 1)")]
    LevelOutOfRange(f64),
    /// The warm-up batch size `W0` is 0.
    #[error("warm-up batch size must be at least 1, got 0")]
    ZeroWarmup,
    /// Too few or non-finite scores for the automatic block length.
    #[error("automatic block length: {reason} (got {value})")]
    BlockLength {
        /// What is wrong.
        reason: &'static str,
        /// The offending count or value.
        value: f64,
    },
    /// The two samples together exceed [`crate::MAX_POOLED`] scores (the exact integer
    /// arithmetic of the KS numerator would overflow).
    #[error("{total} pooled scores exceed the supported maximum of {max}")]
    TooManyScores {
        /// `n + m`.
        total: usize,
        /// [`crate::MAX_POOLED`].
        max: usize,
    },
}

/// Checks that a sample is non-empty and finite.
pub(crate) fn check_sample(xs: &[f64], sample: Sample) -> Result<(), ExchangeabilityError> {
    if xs.is_empty() {
        return Err(ExchangeabilityError::EmptySample { sample });
    }
    match xs.iter().position(|x| !x.is_finite()) {
        Some(index) => Err(ExchangeabilityError::NonFiniteScore {
            sample,
            index,
            value: xs[index],
        }),
        None => Ok(()),
    }
}

/// Checks both samples and their pooled size.
pub(crate) fn check_pair(a: &[f64], b: &[f64]) -> Result<(), ExchangeabilityError> {
    check_sample(a, Sample::Calibration)?;
    check_sample(b, Sample::New)?;
    check_pooled(a.len().saturating_add(b.len()))
}

/// Refuses a pooled size above [`crate::MAX_POOLED`].
pub(crate) fn check_pooled(total: usize) -> Result<(), ExchangeabilityError> {
    if total > crate::MAX_POOLED {
        return Err(ExchangeabilityError::TooManyScores {
            total,
            max: crate::MAX_POOLED,
        });
    }
    Ok(())
}
