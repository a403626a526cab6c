//! The warm-up exchangeability gate placed before the planner (paper Sec. 3.2.1).

use crate::error::{ExchangeabilityError, Sample, check_pooled, check_sample};
use crate::permutation::{BlockPermutationTest, TestOutcome};

/// Settings of an [`ExchangeabilityGate`].
///
/// The fields are public; [`GateConfig::new`] and [`ExchangeabilityGate::new`] validate them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GateConfig {
    /// Size `W0 >= 1` of the warm-up batch of new scores.
    pub warmup: usize,
    /// The gate level `alpha_gate` in (0, 1): reject when `p < alpha_gate`.
    pub level: f64,
    /// Block length `L >= 1` of the permutation test.
    pub block: usize,
    /// Number of permutations `N >= 1`.
    pub permutations: usize,
    /// Seed of the permutation stream.
    pub seed: u64,
}

impl GateConfig {
    /// A validated configuration.
    ///
    /// # Errors
    /// [`ExchangeabilityError::ZeroWarmup`], [`ExchangeabilityError::LevelOutOfRange`],
    /// [`ExchangeabilityError::ZeroBlock`], [`ExchangeabilityError::ZeroPermutations`].
    ///
    /// # Example
    /// ```
    /// use cpnav_exchangeability::{ExchangeabilityError, GateConfig};
    /// assert!(GateConfig::new(50, 0.05, 10, 999, 1).is_ok());
    /// assert_eq!(
    ///     GateConfig::new(50, 1.0, 10, 999, 1),
    ///     Err(ExchangeabilityError::LevelOutOfRange(1.0))
    /// );
    /// ```
    pub fn new(
        warmup: usize,
        level: f64,
        block: usize,
        permutations: usize,
        seed: u64,
    ) -> Result<Self, ExchangeabilityError> {
        let config = Self {
            warmup,
            level,
            block,
            permutations,
            seed,
        };
        config.validate()?;
        Ok(config)
    }

    /// Checks every field.
    ///
    /// # Errors
    /// As [`GateConfig::new`].
    pub fn validate(&self) -> Result<(), ExchangeabilityError> {
        if self.warmup == 0 {
            return Err(ExchangeabilityError::ZeroWarmup);
        }
        if !(self.level > 0.0 && self.level < 1.0) {
            return Err(ExchangeabilityError::LevelOutOfRange(self.level));
        }
        self.test().validate()
    }

    /// The permutation test these settings describe.
    #[must_use]
    pub fn test(&self) -> BlockPermutationTest {
        BlockPermutationTest {
            block: self.block,
            permutations: self.permutations,
            seed: self.seed,
        }
    }
}

/// What the gate says.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
#[serde(tag = "state", rename_all = "snake_case")]
pub enum GateDecision {
    /// Still collecting the warm-up batch: `collected` of `needed = W0` new scores so far.
    Undecided {
        /// New scores collected.
        collected: usize,
        /// The warm-up size `W0`.
        needed: usize,
    },
    /// The test did not reject (`p >= alpha_gate`): keep the calibrated quantiles.
    Exchangeable(TestOutcome),
    /// The test rejected (`p < alpha_gate`): switch to calibration-free adaptive CP.
    NotExchangeable(TestOutcome),
}

impl GateDecision {
    /// The test outcome, once decided.
    #[must_use]
    pub fn outcome(&self) -> Option<&TestOutcome> {
        match self {
            GateDecision::Undecided { .. } => None,
            GateDecision::Exchangeable(o) | GateDecision::NotExchangeable(o) => Some(o),
        }
    }

    /// Whether the warm-up is over.
    #[must_use]
    pub fn is_decided(&self) -> bool {
        !matches!(self, GateDecision::Undecided { .. })
    }
}

/// The exchangeability gate: collects `W0` new scores, tests them once against the calibration
/// scores with the block-permutation KS test, and then keeps its decision.
///
/// # Example
/// ```
/// use cpnav_exchangeability::{ExchangeabilityGate, GateConfig, GateDecision};
/// let calibration: Vec<f64> = (0..100).map(|k| f64::from(k) / 100.0).collect();
/// let config = GateConfig::new(3, 0.05, 1, 199, 42)?;
/// let mut gate = ExchangeabilityGate::new(calibration, config)?;
/// assert_eq!(gate.push(5.0)?, &GateDecision::Undecided { collected: 1, needed: 3 });
/// assert!(gate.uses_calibrated_cp());
/// gate.push(6.0)?;
/// // all three new scores exceed every calibration score: D = 1, and a permutation reaches
/// // D* = 1 only if it puts exactly those three last (1 of C(103, 3) choices), so p = 1/200
/// let decision = gate.push(7.0)?.clone();
/// assert!(matches!(decision, GateDecision::NotExchangeable(o) if o.ks == 1.0 && o.p_value == 1.0 / 200.0));
/// assert!(!gate.uses_calibrated_cp());
/// # Ok::<(), cpnav_exchangeability::ExchangeabilityError>(())
/// ```
#[derive(Debug, Clone)]
pub struct ExchangeabilityGate {
    calibration: Vec<f64>,
    config: GateConfig,
    batch: Vec<f64>,
    decision: GateDecision,
    pushed: usize,
}

impl ExchangeabilityGate {
    /// A gate for these calibration scores, undecided with nothing collected.
    ///
    /// # Errors
    /// An empty calibration sample, a NaN or infinite calibration score (with its index), an
    /// invalid `config` (see [`GateConfig::new`]), and the test's caps on the pooled sample
    /// of the calibration and the `W0` warm-up scores it will run on:
    /// [`ExchangeabilityError::TooManyScores`] and [`ExchangeabilityError::TooMuchWork`]
    /// (refused here, not at the `W0`-th push, where the gate could never decide).
    pub fn new(calibration: Vec<f64>, config: GateConfig) -> Result<Self, ExchangeabilityError> {
        config.validate()?;
        check_sample(&calibration, Sample::Calibration)?;
        let pooled = calibration.len().saturating_add(config.warmup);
        check_pooled(pooled)?;
        config.test().check_work(pooled)?;
        Ok(Self {
            calibration,
            // grown as scores come: `warmup` is a count the caller chose, not a size to reserve
            batch: Vec::new(),
            decision: GateDecision::Undecided {
                collected: 0,
                needed: config.warmup,
            },
            config,
            pushed: 0,
        })
    }

    /// Feeds one new score.
    ///
    /// While undecided the score joins the warm-up batch; when the `W0`-th arrives the block
    /// permutation test runs once and the decision is fixed. After that, pushes are counted
    /// ([`ExchangeabilityGate::pushed`]) but do not change the decision.
    ///
    /// # Errors
    /// [`ExchangeabilityError::NonFiniteScore`] (sample `new`, index = the position it would
    /// have taken among the pushed scores) for a NaN or infinite score; the gate is left exactly
    /// as it was. The pooled size and the test's work were checked by
    /// [`ExchangeabilityGate::new`], so the test that decides does not fail on them.
    pub fn push(&mut self, score: f64) -> Result<&GateDecision, ExchangeabilityError> {
        if !score.is_finite() {
            return Err(ExchangeabilityError::NonFiniteScore {
                sample: Sample::New,
                index: self.pushed,
                value: score,
            });
        }
        if self.decision.is_decided() {
            self.pushed += 1;
            return Ok(&self.decision);
        }
        if self.batch.len() + 1 == self.config.warmup {
            let mut batch = self.batch.clone();
            batch.push(score);
            let outcome = self.config.test().run(&self.calibration, &batch)?;
            self.batch = batch;
            self.decision = if outcome.reject(self.config.level) {
                GateDecision::NotExchangeable(outcome)
            } else {
                GateDecision::Exchangeable(outcome)
            };
        } else {
            self.batch.push(score);
            self.decision = GateDecision::Undecided {
                collected: self.batch.len(),
                needed: self.config.warmup,
            };
        }
        self.pushed += 1;
        Ok(&self.decision)
    }

    /// The current decision.
    #[must_use]
    pub fn decision(&self) -> &GateDecision {
        &self.decision
    }

    /// Whether the planner should use the calibrated CP quantiles: true while undecided or
    /// exchangeable, false once the gate has rejected (then use adaptive CP).
    #[must_use]
    pub fn uses_calibrated_cp(&self) -> bool {
        !matches!(self.decision, GateDecision::NotExchangeable(_))
    }

    /// The settings.
    #[must_use]
    pub fn config(&self) -> &GateConfig {
        &self.config
    }

    /// The calibration scores.
    #[must_use]
    pub fn calibration(&self) -> &[f64] {
        &self.calibration
    }

    /// The warm-up batch collected so far (at most `W0` scores).
    #[must_use]
    pub fn warmup_batch(&self) -> &[f64] {
        &self.batch
    }

    /// How many finite scores have been pushed in all, including those after the decision.
    #[must_use]
    pub fn pushed(&self) -> usize {
        self.pushed
    }
}
