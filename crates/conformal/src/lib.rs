//! # cpnav-conformal
//!
//! Conformal scoring for motion planning among moving obstacles, after Liang et al.,
//! *Time-aware Motion Planning in Dynamic Environments with Conformal Prediction* (L4DC 2026).
//!
//! ## The pipeline
//!
//! 1. **Scores** (paper Sec. 2.1). For each calibration sample `j` and horizon `t`, the
//!    nonconformity score is the largest prediction error over all obstacles:
//!    ```text
//!    R_j(t) = max_i | pred_i(t) - true_i(t) |
//!    ```
//!    [`nonconformity_score`], [`ScoreTable`] (reads and writes the scores CSV).
//! 2. **Quantiles**. With `n` samples and miscoverage `a` (a validated exact rational,
//!    [`Miscoverage`]), `C_t` is the `ceil((n+1)(1-a))`-th smallest `R_j(t)`, or infinite
//!    ([`Quantile::Infinite`]) when that rank exceeds `n`: [`split_conformal_quantile`],
//!    [`CalibratedScores::quantile_table`] for all horizons and levels at once.
//! 3. **Per-cell confidence**. A place with clearance `d` from every predicted obstacle has
//!    ```text
//!    c(d, t) = #{ j : R_j(t) <= d } / (n + 1)
//!    ```
//!    ([`CalibratedScores::confidence`], O(log n)); the paper's `/ n` form is
//!    [`ConfidenceForm::Paper`]. [`ConfidenceLevels`] maps it to the discrete levels of Sec. 3.1.
//! 4. **Trajectory bound** (Theorem 1): `P(violation) <= min(1, sum_t (1 - c_t))`,
//!    [`union_bound`].
//! 5. **Beyond exchangeability**: weighted CP ([`weighted_quantile`], Barber et al. 2023), the
//!    paper's calibration-free adaptive CP ([`AdaptiveCp`], Sec. 3.2.1) and Gibbs & Candes' ACI
//!    ([`AdaptiveConformalInference`]) on a plain stream.
//! 6. **Online with delayed feedback** ([`online`]): the way a robot meets the stream, where a
//!    horizon-`h` score arrives `h` steps after its prediction: split, ACI, the paper's ACP,
//!    conformal PID and the exchangeability-gated switch behind one interface
//!    ([`online::OnlineConformal`]), each error measured against the radius that was issued.
//! 7. **Regression bands** ([`RateBand`]): the binomial and exact split-CP tolerances the
//!    coverage suite (`cargo xtask coverage`) checks measured rates against.
//!
//! ## Example
//! ```
//! use cpnav_conformal::{CalibratedScores, ConfidenceForm, Miscoverage, Quantile, ScoreTable};
//! // 9 calibration samples, 2 horizons
//! let rows: Vec<[f64; 2]> = (1..=9).map(|j| [0.1 * j as f64, 0.2 * j as f64]).collect();
//! let cal = CalibratedScores::new(&ScoreTable::from_rows(&rows)?);
//! let a = Miscoverage::new(0.2)?;               // rank ceil(10 * 0.8) = 8
//! assert_eq!(cal.quantiles(a)[1], Quantile::Finite(0.2 * 8.0));
//! // a cell 0.45 away from every obstacle, at t = 1: 4 of 9 scores are <= 0.45
//! assert_eq!(cal.confidence(1, 0.45, ConfidenceForm::FiniteSample), 0.4);
//! # Ok::<(), cpnav_conformal::ConformalError>(())
//! ```

mod adaptive;
mod band;
mod bound;
mod calibrated;
mod csv_number;
mod error;
pub mod input;
mod levels;
mod miscoverage;
pub mod online;
mod quantile;
mod scores;
mod sorted;
mod sum;
mod weighted;

pub use adaptive::{AdaptiveConformalInference, AdaptiveCp};
pub use band::{RateBand, binomial_sd};
pub use bound::union_bound;
pub use calibrated::{CalibratedScores, QuantileTable};
pub use csv_number::{parse_csv_integer, parse_csv_number};
pub use error::{ConformalError, Result, shown};
pub use levels::{ConfidenceForm, ConfidenceLevels, min_count};
pub use miscoverage::Miscoverage;
pub use quantile::{Quantile, split_conformal_quantile};
pub use scores::{
    NumericCsv, Point2, ScoreTable, nonconformity_score, read_numeric_csv, reader_label,
};
pub use sum::FiniteSum;
pub use weighted::{recency_weights, weighted_quantile};

/// The code examples of the crate's README, run as doctests.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
struct ReadmeDoctests;

/// The code example of the workspace README (`Use as a library`), run as a doctest.
#[cfg(doctest)]
#[doc = include_str!("../../../README.md")]
struct WorkspaceReadmeDoctests;
