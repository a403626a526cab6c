//! Online, calibration-free conformal methods (paper Sec. 3.2.1).
//!
//! [`AdaptiveCp`] is the paper's rule. A positive scale `lambda_t` multiplies a fixed base
//! radius `base_t` (the paper's `d_min(s_t)`):
//!
//! ```text
//! H_t         = lambda_t * base_t
//! e_t         = 1{ R_t > H_t }
//! lambda_{t+1} = clamp(lambda_t * exp(kappa * (e_t - a)), lambda_min, lambda_max)
//! ```
//!
//! Under the paper's regularity conditions `|mean(e) - a| = O(kappa) + O(T^{-1/2})`.
//!
//! [`AdaptiveConformalInference`] is Gibbs & Candes' ACI (2021) for comparison: the working
//! miscoverage moves as `a_{t+1} = a_t + step * (a - err_t)` and the threshold is the
//! `ceil((m+1)(1 - a_t))`-th smallest of the `m` scores seen so far.

use crate::error::{ConformalError, Result};
use crate::miscoverage::Miscoverage;
use crate::quantile::Quantile;

/// The paper's calibration-free adaptive CP as an online object.
///
/// # Example
/// ```
/// use cpnav_conformal::{AdaptiveCp, Miscoverage};
/// let mut acp = AdaptiveCp::new(Miscoverage::new(0.1)?, 0.05)?;
/// assert_eq!(acp.lambda(), 1.0);
/// assert!(acp.update(2.0, 1.0)?);             // score 2 > 1 * 1: a miss, lambda grows
/// assert!((acp.lambda() - (0.05_f64 * 0.9).exp()).abs() < 1e-15);
/// assert!(!acp.update(0.5, 1.0)?);            // covered, lambda shrinks
/// assert_eq!(acp.steps(), 2);
/// assert_eq!(acp.realized_miscoverage(), 0.5);
/// # Ok::<(), cpnav_conformal::ConformalError>(())
/// ```
#[derive(Debug, Clone)]
pub struct AdaptiveCp {
    miscoverage: f64,
    kappa: f64,
    lambda: f64,
    lambda_min: f64,
    lambda_max: f64,
    steps: usize,
    errors: usize,
}

impl AdaptiveCp {
    /// Default bounds of `lambda` (those of `cpnav acp`).
    pub const DEFAULT_BOUNDS: (f64, f64) = (0.01, 100.0);

    /// A new controller with `lambda_0 = 1` and the default bounds.
    ///
    /// # Errors
    /// [`ConformalError::BadParameter`] for a step size that is not finite and `> 0`.
    pub fn new(miscoverage: Miscoverage, kappa: f64) -> Result<Self> {
        let (lo, hi) = Self::DEFAULT_BOUNDS;
        Self::with_bounds(miscoverage, kappa, 1.0, lo, hi)
    }

    /// A new controller with explicit `lambda_0` and bounds.
    ///
    /// # Errors
    /// [`ConformalError::BadParameter`] unless `kappa > 0`, `0 < lambda_min <= lambda_max`
    /// (all finite) and `lambda_0` in `[lambda_min, lambda_max]`.
    pub fn with_bounds(
        miscoverage: Miscoverage,
        kappa: f64,
        lambda0: f64,
        lambda_min: f64,
        lambda_max: f64,
    ) -> Result<Self> {
        let bad = |name, value, reason| {
            Err(ConformalError::BadParameter {
                name,
                value,
                reason,
            })
        };
        if !(kappa.is_finite() && kappa > 0.0) {
            return bad("kappa", kappa, "must be finite and > 0");
        }
        if !(lambda_min.is_finite() && lambda_min > 0.0) {
            return bad("lambda_min", lambda_min, "must be finite and > 0");
        }
        if !(lambda_max.is_finite() && lambda_max >= lambda_min) {
            return bad("lambda_max", lambda_max, "must be finite and >= lambda_min");
        }
        if !(lambda0 >= lambda_min && lambda0 <= lambda_max) {
            return bad("lambda0", lambda0, "must lie in [lambda_min, lambda_max]");
        }
        Ok(Self {
            miscoverage: miscoverage.value(),
            kappa,
            lambda: lambda0,
            lambda_min,
            lambda_max,
            steps: 0,
            errors: 0,
        })
    }

    /// The current scale `lambda_t`.
    pub fn lambda(&self) -> f64 {
        self.lambda
    }

    /// The current threshold `lambda_t * base`.
    pub fn threshold(&self, base: f64) -> f64 {
        self.lambda * base
    }

    /// Observes `R_t` against the threshold built on `base_t`, updates `lambda`, and returns
    /// `e_t` (true for a miss).
    ///
    /// # Errors
    /// [`ConformalError::BadParameter`] for a NaN or infinite score or base; nothing changes.
    pub fn update(&mut self, score: f64, base: f64) -> Result<bool> {
        if !score.is_finite() {
            return Err(ConformalError::BadParameter {
                name: "score",
                value: score,
                reason: "must be finite",
            });
        }
        if !base.is_finite() {
            return Err(ConformalError::BadParameter {
                name: "base",
                value: base,
                reason: "must be finite",
            });
        }
        let miss = score > self.threshold(base);
        let e = if miss { 1.0 } else { 0.0 };
        self.lambda = (self.lambda * (self.kappa * (e - self.miscoverage)).exp())
            .clamp(self.lambda_min, self.lambda_max);
        self.steps += 1;
        self.errors += usize::from(miss);
        Ok(miss)
    }

    /// Number of updates so far.
    pub fn steps(&self) -> usize {
        self.steps
    }

    /// `mean(e_1..e_t)`, 0 before the first update.
    pub fn realized_miscoverage(&self) -> f64 {
        if self.steps == 0 {
            0.0
        } else {
            self.errors as f64 / self.steps as f64
        }
    }
}

/// Gibbs & Candes' adaptive conformal inference over a growing score history.
#[derive(Debug, Clone)]
pub struct AdaptiveConformalInference {
    /// The target `a` (`a_t` starts there; while it is still there the rank is exact).
    target: Miscoverage,
    step: f64,
    working: f64,
    sorted: crate::sorted::SortedScores,
    steps: usize,
    errors: usize,
}

impl AdaptiveConformalInference {
    /// Starts ACI at `a_1 = a` with an initial score history (may be empty).
    ///
    /// # Errors
    /// [`ConformalError::BadParameter`] for a step that is not finite and `> 0`;
    /// [`ConformalError::BadScore`] for a NaN, infinite or negative score in `history`.
    pub fn new(miscoverage: Miscoverage, step: f64, history: &[f64]) -> Result<Self> {
        if !(step.is_finite() && step > 0.0) {
            return Err(ConformalError::BadParameter {
                name: "step",
                value: step,
                reason: "must be finite and > 0",
            });
        }
        crate::quantile::check_scores(history, 1)?;
        let sorted = crate::sorted::SortedScores::from_unsorted(history);
        Ok(Self {
            target: miscoverage,
            step,
            working: miscoverage.value(),
            sorted,
            steps: 0,
            errors: 0,
        })
    }

    /// The working miscoverage `a_t` (may leave (0, 1)).
    pub fn working_miscoverage(&self) -> f64 {
        self.working
    }

    /// The current threshold: infinite when `a_t <= 0` or the history is too short, the empty
    /// set (`-inf`) when `a_t >= 1`.
    pub fn threshold(&self) -> Quantile {
        if self.working >= 1.0 {
            return Quantile::Finite(f64::NEG_INFINITY);
        }
        if self.working <= 0.0 {
            return Quantile::Infinite;
        }
        self.sorted
            .order_statistic(self.sorted.aci_rank(self.working, self.target))
    }

    /// Observes a score, returns whether it was a miss, updates `a_t` and adds the score to
    /// the history.
    ///
    /// # Errors
    /// [`ConformalError::BadParameter`] for a NaN, infinite or negative score; nothing changes.
    pub fn update(&mut self, score: f64) -> Result<bool> {
        if !(score.is_finite() && score >= 0.0) {
            return Err(ConformalError::BadParameter {
                name: "score",
                value: score,
                reason: "must be finite and >= 0",
            });
        }
        let miss = !self.threshold().covers(score);
        let err = if miss { 1.0 } else { 0.0 };
        self.working += self.step * (self.target.value() - err);
        self.sorted.insert(score);
        self.steps += 1;
        self.errors += usize::from(miss);
        Ok(miss)
    }

    /// `mean(err_1..err_t)`.
    pub fn realized_miscoverage(&self) -> f64 {
        if self.steps == 0 {
            0.0
        } else {
            self.errors as f64 / self.steps as f64
        }
    }
}
