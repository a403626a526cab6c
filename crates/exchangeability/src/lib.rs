//! # cpnav-exchangeability
//!
//! Exchangeability diagnostics for conformal motion planning, after Liang et al.,
//! *Time-aware Motion Planning in Dynamic Environments with Conformal Prediction* (L4DC 2026),
//! Sec. 3.2.1 "Exchangeability Diagnostics".
//!
//! Split conformal prediction is valid only if the deployment scores are exchangeable with the
//! calibration scores `D_cal = {R_j}, j = 1..n`. Before the planner trusts calibrated
//! confidence, the paper collects a warm-up batch of `W0` new scores `D_new` and tests
//! `L(R | cal) = L(R | new)`; if the test rejects, the planner switches to calibration-free
//! adaptive CP (`cpnav_conformal::AdaptiveCp`).
//!
//! ## The statistic
//! The two-sample Kolmogorov-Smirnov distance of the empirical CDFs (the paper's `D`):
//! ```text
//! D = sup_x | F_cal(x) - F_new(x) |
//! ```
//! [`ks_distance`] computes it exactly with ties: both CDFs are step functions in multiples of
//! `1/n` and `1/m`, so `D = max_x |i m - j n| / (n m)` with integer counts
//! `i = #{R in D_cal : R <= x}`, `j = #{R in D_new : R <= x}`, evaluated only after all tied
//! values at `x` have been counted. [`ks_distance_exact`] returns the integer fraction
//! ([`KsDistance`]).
//!
//! ## The time-robust permutation p-value
//! [`BlockPermutationTest`]: pool `Z = (D_cal || D_new)`, cut it into consecutive blocks of `L`
//! values (the paper's `B`; the last block may be shorter), shuffle the blocks, split the
//! result back into the first `n` and the last `m` values, and recompute the statistic (the
//! paper's `D*`). After `N` shuffles the paper's unbiased permutation p-value is
//! ```text
//! p = (1 + sum_{b=1..N} 1{ D*(b) >= D }) / (N + 1)
//! ```
//! and the gate rejects when `p < alpha_gate`. Blocks keep short-range serial dependence
//! intact; with `L = 1` the test is the ordinary permutation test, which is far too liberal on
//! autocorrelated scores (see the crate's tests for measured sizes). Every shuffle comes from a
//! `ChaCha8Rng` seeded by the user: same seed, same p-value, bit for bit. All `D* >= D`
//! comparisons are between integer numerators, so no tie is lost to rounding. The pooled scores
//! are ranked once; each permutation is then a counting pass over ranks, O(n + m) without
//! sorting.
//!
//! ## The gate
//! [`ExchangeabilityGate`] holds the calibration scores and a [`GateConfig`]
//! (`W0`, `alpha_gate`, `L`, `N`, seed). Feed it new scores with
//! [`push`](ExchangeabilityGate::push): it answers [`GateDecision::Undecided`] until the
//! `W0`-th score arrives, then runs the test once and keeps [`GateDecision::Exchangeable`] or
//! [`GateDecision::NotExchangeable`]. [`uses_calibrated_cp`](ExchangeabilityGate::uses_calibrated_cp)
//! tells the planner which CP to use.
//!
//! ## Example
//! ```
//! use cpnav_exchangeability::{BlockPermutationTest, ExchangeabilityGate, GateConfig, ks_distance};
//!
//! // hand-checked KS distance with ties: at x = 1, F_cal = 2/3 and F_new = 1/3
//! assert_eq!(ks_distance(&[1.0, 1.0, 2.0], &[1.0, 2.0, 2.0])?, 1.0 / 3.0);
//!
//! // calibration scores 0, 1, ..., 99 and a new batch 50, 51, ..., 89, both in scrambled
//! // order (a sorted series would be one long trend, which blocks of 5 would keep)
//! let calibration: Vec<f64> = (0..100).map(|k| f64::from(k * 37 % 100)).collect();
//! let shifted: Vec<f64> = (0..40).map(|k| f64::from(50 + k * 7 % 40)).collect();
//! let test = BlockPermutationTest::new(5, 999, 7)?;
//! let outcome = test.run(&calibration, &shifted)?;
//! assert_eq!(outcome.ks, 0.5);                       // at x = 49: 50/100 against 0
//! assert!(outcome.reject(0.05));
//! assert_eq!(test.run(&calibration, &shifted)?, outcome); // same seed, same p-value
//!
//! // the gate: W0 = 40 new scores, alpha_gate = 0.05
//! let config = GateConfig::new(40, 0.05, 5, 999, 7)?;
//! let mut gate = ExchangeabilityGate::new(calibration, config)?;
//! for &score in &shifted {
//!     gate.push(score)?;
//! }
//! assert!(!gate.uses_calibrated_cp());               // switch to adaptive CP
//! assert_eq!(gate.decision().outcome(), Some(&outcome));
//! # Ok::<(), cpnav_exchangeability::ExchangeabilityError>(())
//! ```

mod block_length;
mod error;
mod gate;
mod ks;
mod permutation;

pub use block_length::{
    BLOCK_LENGTH_FACTOR, MIN_BLOCK_LENGTH_SCORES, automatic_block_length,
    politis_white_block_length,
};
pub use error::{ExchangeabilityError, Sample};
pub use gate::{ExchangeabilityGate, GateConfig, GateDecision};
pub use ks::{KsDistance, ks_distance, ks_distance_exact};
pub use permutation::{BlockPermutationTest, ExactOutcome, TestOutcome};

/// The largest pooled sample `n + m` supported (`2^31`): block indices fit in `u32` and the
/// exact KS numerators `|i m - j n| <= n m` fit in 64-bit integers.
pub const MAX_POOLED: usize = 1 << 31;

/// The most permutations one test runs (`docs/limits.md`): a p-value resolution of `1e-6`,
/// three orders finer than any gate level in use, in about a second for 1000 scores.
pub const MAX_PERMUTATIONS: usize = 1_000_000;

/// The most work one test does: permutations times pooled scores (`docs/limits.md`). Each
/// permutation costs `O(n + m)`; `10^9` is a few seconds on one core.
pub const MAX_PERMUTATION_WORK: u64 = 1_000_000_000;

/// The code examples of the crate's README, run as doctests.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
struct ReadmeDoctests;
