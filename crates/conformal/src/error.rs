//! The error type of this crate.

use std::path::PathBuf;

/// Everything that can go wrong when building conformal objects from user input.
#[derive(Debug, thiserror::Error)]
pub enum ConformalError {
    /// A miscoverage outside the open interval (0, 1), or one that cannot be read.
    #[error("miscoverage {value} is not in the open interval (0, 1)")]
    MiscoverageOutOfRange {
        /// The offending value as written.
        value: String,
    },
    /// A miscoverage whose text is not a decimal number.
    #[error("miscoverage {value:?} is not a decimal number (e.g. 0.05 or 5e-2)")]
    MiscoverageSyntax {
        /// The offending text.
        value: String,
    },
    /// A miscoverage in (0, 1) written with more decimal places than the exact rational
    /// supports (`den` must fit a `u64`): `1e-300` is a number, only too fine.
    #[error(
        "miscoverage {value} has more than {max_decimals} decimal places, the most supported \
         (the smallest miscoverage is 1e-{max_decimals})"
    )]
    MiscoverageTooPrecise {
        /// The offending text.
        value: String,
        /// The most decimal places supported.
        max_decimals: u32,
    },
    /// A confidence level outside (0, 1].
    #[error("confidence level {} is not in (0, 1]", shown(*.value))]
    ConfidenceOutOfRange {
        /// The offending value.
        value: f64,
    },
    /// A score that is NaN, infinite or negative.
    #[error(
        "score at sample {sample}, horizon {horizon} is {}: scores must be finite and >= 0",
        shown(*.value)
    )]
    BadScore {
        /// 0-based sample (row) index.
        sample: usize,
        /// 1-based horizon (column) index.
        horizon: usize,
        /// The offending value.
        value: f64,
    },
    /// Rows of different lengths, no rows, or no columns.
    #[error("score table shape: {0}")]
    Shape(String),
    /// A weight that is NaN, infinite or negative, or weights that do not match the scores.
    #[error("weights: {0}")]
    BadWeights(String),
    /// A warm-up too short for a method whose radii rest on the warm-up's split-conformal
    /// quantile (every radius would be infinite).
    #[error(
        "a warm-up of {warmup} samples gives `{method}` no finite radius at miscoverage {miscoverage}: \
         its regions rest on the split-conformal quantile of the warm-up's scores, which needs at \
         least {needed} of them (use a longer warm-up, or `aci`, or ACP on a running or windowed base)"
    )]
    WarmupTooShort {
        /// The method's name.
        method: &'static str,
        /// The warm-up's samples.
        warmup: usize,
        /// The fewest scores with a finite quantile ([`crate::Miscoverage::min_samples`]).
        needed: usize,
        /// The target miscoverage.
        miscoverage: f64,
    },
    /// The exchangeability gate of an online method could not run its test (its block
    /// length, permutations or the batch it tests).
    #[error("the exchangeability gate: {0}")]
    Gate(String),
    /// A parameter of an online method out of range.
    #[error("parameter {name} = {}: {reason}", shown(*.value))]
    BadParameter {
        /// Parameter name.
        name: &'static str,
        /// Its value.
        value: f64,
        /// What is required.
        reason: &'static str,
    },
    /// A malformed CSV file, with the place of the fault.
    #[error("{file}: line {line}, column {column}: {message}")]
    Csv {
        /// The file (or `<input>` for a reader).
        file: PathBuf,
        /// 1-based line number.
        line: u64,
        /// 1-based column number (0 when the fault is the whole row).
        column: usize,
        /// What is wrong.
        message: String,
    },
    /// An I/O failure reading or writing a file.
    #[error("{file}: {source}")]
    Io {
        /// The file.
        file: PathBuf,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
}

/// Result alias of this crate.
pub type Result<T, E = ConformalError> = std::result::Result<T, E>;

/// A float as a message writes it: in scientific notation where the decimal would be long (a
/// magnitude of at least 1e15, or below 1e-6: `1e308`, not 309 digits), else as `Display`.
///
/// ```
/// assert_eq!(cpnav_conformal::shown(1e308), "1e308");
/// assert_eq!(cpnav_conformal::shown(0.05), "0.05");
/// ```
pub fn shown(x: f64) -> String {
    if x != 0.0 && x.is_finite() && !(1e-6..1e15).contains(&x.abs()) {
        format!("{x:e}")
    } else {
        x.to_string()
    }
}
