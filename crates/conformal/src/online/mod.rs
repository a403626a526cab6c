//! Online conformal prediction with delayed feedback: per-horizon regions that learn from the
//! scores a robot observes (paper Sec. 3.2.1, and the methods it builds on).
//!
//! A robot predicts every obstacle `h = 1..K` steps ahead *now*, plans with a region of
//! radius `r(h)` around each prediction, and learns the prediction's score
//!
//! ```text
//! R(h) = max_i | pred_i(now + h | now) - true_i(now + h) |
//! ```
//!
//! only `h` steps later, when the truth exists. [`OnlineConformal`] keeps that bookkeeping for
//! every method the same way:
//!
//! 1. [`issue`](OnlineConformal::issue) at time `s` hands out the radii for every horizon
//!    (and every confidence level of the bank) and remembers them;
//! 2. [`record`](OnlineConformal::record) stores the score of horizon `h` of the prediction
//!    made at `s`; it is held back until the clock reaches `s + h * delay`;
//! 3. [`advance`](OnlineConformal::advance) moves the clock to `now` and delivers every held
//!    score whose truth exists (`s + h * delay <= now`), oldest arrival first, to its region,
//!    *together with the radius that was issued for it*; a score of a prediction that was never
//!    issued (the warm-up) only calibrates.
//!
//! So no method ever sees a score before its truth exists (a property test checks it), and
//! each error `e = 1{R > r}` is the error of the region that was actually handed out.
//!
//! ## Methods ([`Method`]), one region per horizon and level
//!
//! With target miscoverage `a` and the calibration scores `C_h` known so far:
//!
//! ```text
//! split   r = Quantile_{ceil((n+1)(1-a))}(C_h)                        (fixed calibration)
//! aci     r = Quantile_{ceil((m+1)(1-a_t))}(known scores of h),  a_{t+1} = a_t + g (a - e_t)
//!         (Gibbs and Candes 2021; infinite while a_t <= 0, 0 while a_t >= 1)
//! acp     r = lambda_t * base_t,  lambda_{t+1} = clip(lambda_t exp(k (e_t - a)), l_min, l_max)
//!         (the paper's calibration-free rule; base: the calibrated quantile, the running
//!         quantile of all known scores, or the caller's, e.g. the paper's d_min(s_t))
//! pid     r = q_t + r_t(E_t),  q_{t+1} = q_t + eta (e_t - a),  E_t = sum_{i<=t} (e_i - a)
//!         r_t(x) = K_I tan(x ln t / (t C_sat))   (+-inf once |.| >= pi/2)
//!         (quantile tracking with the integrator of conformal PID control, Angelopoulos,
//!         Candes and Tibshirani 2023; e is err_{t|t-h} under the delay)
//! gate    split until the exchangeability gate rejects, then acp (the paper's pipeline)
//! ```
//!
//! The gate tests the calibration scores of one horizon against consecutive batches of `W`
//! newly known scores of that horizon with the block-permutation KS test of
//! `cpnav-exchangeability`; batch `k` is tested at level `alpha_gate / 2^k`, so under
//! exchangeability the chance of ever switching is at most `alpha_gate`. The block length is
//! the user's or chosen from the calibration scores' dependence
//! (`cpnav_exchangeability::automatic_block_length`, at most `W / 2`). While the split regions are in use the
//! ACP regions learn in the shadow (against their own radii), so they are warm at the switch.
//!
//! ## Guarantees
//! ACI: `|mean(e) - a| <= (max(a_1, 1 - a_1) + g) / (g T)` for any score sequence (without
//! delay). ACP: with `z = ln lambda`, every unclipped step moves `z` by `k (e_t - a)`, so
//! `mean(e) - a = (ln lambda_{T+1} - ln lambda_1 + clipped) / (k T)`: without clipping
//! `|mean(e) - a| <= ln(l_max / l_min) / (k T)` ([`AcpRegion::miscoverage_bound`]); under the
//! paper's regularity it is `O(k) + O(T^{-1/2})`.

mod regions;

pub use regions::{AciRegion, AcpRegion, OnlineRegion, PidRegion, SplitRegion, check_feedback};

use crate::error::{ConformalError, Result};
use crate::miscoverage::Miscoverage;
use cpnav_exchangeability::MIN_BLOCK_LENGTH_SCORES;
use std::cmp::Reverse;
use std::collections::{BTreeMap, BinaryHeap};

/// What ACP multiplies `lambda` with.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum AcpBase {
    /// The split-conformal quantile of the calibration scores at the region's level.
    Calibrated,
    /// The split-conformal quantile of every score known so far (calibration and feedback).
    Running,
    /// The split-conformal quantile of the latest `n` known scores (calibration and feedback).
    Window(usize),
    /// Set by the caller at every [`OnlineConformal::issue`] (the paper's `d_min(s_t)`).
    External,
}

/// Parameters of ACP.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct AcpSettings {
    /// Step size `k > 0`.
    pub step: f64,
    /// `lambda_1`.
    pub lambda0: f64,
    /// Lower clip of `lambda`.
    pub lambda_min: f64,
    /// Upper clip of `lambda`.
    pub lambda_max: f64,
    /// The base.
    pub base: AcpBase,
}

impl Default for AcpSettings {
    fn default() -> Self {
        AcpSettings {
            step: 0.1,
            lambda0: 1.0,
            lambda_min: 0.01,
            lambda_max: 100.0,
            base: AcpBase::Calibrated,
        }
    }
}

/// Parameters of conformal PID (quantile tracking + integrator).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PidSettings {
    /// Quantile-tracking step, relative to the scale of the calibration scores: `eta = lr *
    /// scale_h` with `scale_h` the calibrated quantile of horizon `h` at the target level.
    pub lr: f64,
    /// Integrator gain relative to the same scale: `K_I = k_i * scale_h` (0 turns it off).
    pub k_i: f64,
    /// The integrator's saturation constant `C_sat > 0`.
    pub c_sat: f64,
}

impl Default for PidSettings {
    fn default() -> Self {
        PidSettings {
            lr: 0.1,
            k_i: 1.0,
            c_sat: 1.0,
        }
    }
}

/// Settings of the exchangeability gate.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct GateSettings {
    /// The horizon whose scores are tested.
    pub horizon: usize,
    /// Newly known scores per test batch `W`.
    pub window: usize,
    /// The level `alpha_gate` (spent as `alpha_gate / 2^k` on batch `k`).
    pub level: f64,
    /// Block length, or `None` for the automatic choice from the calibration scores.
    pub block: Option<usize>,
    /// Permutations per test.
    pub permutations: usize,
    /// Seed of the permutations.
    pub seed: u64,
}

impl GateSettings {
    /// How many batch tests can reject at all: batch `k` is tested at `level / 2^k` and a
    /// p-value is never below `1 / (permutations + 1)`, so a gate that has not switched by
    /// this many tests never will (999 permutations at level 0.05: 5 tests, 250 scores at the
    /// default window of 50).
    ///
    /// ```
    /// use cpnav_conformal::online::GateSettings;
    /// assert_eq!(GateSettings::default().tests_that_can_reject(), 5);
    /// let more = GateSettings { permutations: 9_999, ..GateSettings::default() };
    /// assert_eq!(more.tests_that_can_reject(), 8);
    /// ```
    pub fn tests_that_can_reject(&self) -> usize {
        let floor = 1.0 / (self.permutations as f64 + 1.0);
        (1..=64)
            .take_while(|&k| floor < self.level * 0.5f64.powi(k))
            .count()
    }

    /// A warning for a gate in `state` that has not switched and has run past
    /// [`tests_that_can_reject`](Self::tests_that_can_reject): it never will. `None` otherwise.
    pub fn exhausted_warning(&self, state: &GateState) -> Option<String> {
        let useful = self.tests_that_can_reject();
        (state.switched_at.is_none() && state.tests > useful).then(|| {
            format!(
                "the gate ran {} tests and did not switch; batch k is tested at level {} / 2^k \
                 and a p-value is at least 1/{}, so no test after the first {useful} could \
                 reject (raise the permutations)",
                state.tests,
                self.level,
                self.permutations.saturating_add(1)
            )
        })
    }
}

impl Default for GateSettings {
    fn default() -> Self {
        GateSettings {
            horizon: 1,
            window: 50,
            level: 0.05,
            block: None,
            permutations: 999,
            seed: 0,
        }
    }
}

/// An online conformal method.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(tag = "method", rename_all = "kebab-case")]
pub enum Method {
    /// Fixed split-conformal quantiles of the calibration scores.
    Split,
    /// Gibbs and Candes' adaptive conformal inference with this step.
    Aci {
        /// Step `g > 0`.
        step: f64,
    },
    /// The paper's calibration-free ACP.
    Acp(AcpSettings),
    /// Conformal PID control (quantile tracking with an integrator).
    Pid(PidSettings),
    /// Split until the exchangeability gate rejects, then ACP.
    Gate {
        /// The gate.
        gate: GateSettings,
        /// ACP after the switch.
        acp: AcpSettings,
    },
}

impl Method {
    /// The method's name as the command line spells it.
    pub fn name(&self) -> &'static str {
        match self {
            Method::Split => "split",
            Method::Aci { .. } => "aci",
            Method::Acp(_) => "acp",
            Method::Pid(_) => "pid",
            Method::Gate { .. } => "gate",
        }
    }

    /// Whether the method's radii rest on the split-conformal quantile of the calibration
    /// (warm-up) scores: `split`, `pid` (its steps are relative to that quantile), `gate`
    /// (split until it switches) and `acp` on [`AcpBase::Calibrated`]. With fewer than
    /// [`Miscoverage::min_samples`] calibration scores such a method has no finite radius
    /// at all; `aci` and ACP on a running, windowed or external base need none.
    ///
    /// # Example
    /// ```
    /// use cpnav_conformal::online::{AcpBase, AcpSettings, Method};
    /// assert!(Method::Split.needs_calibration());
    /// assert!(!Method::Aci { step: 0.05 }.needs_calibration());
    /// let running = AcpSettings { base: AcpBase::Running, ..AcpSettings::default() };
    /// assert!(!Method::Acp(running).needs_calibration());
    /// assert!(Method::Acp(AcpSettings::default()).needs_calibration());
    /// ```
    pub fn needs_calibration(&self) -> bool {
        match self {
            Method::Split | Method::Pid(_) | Method::Gate { .. } => true,
            Method::Acp(s) => s.base == AcpBase::Calibrated,
            Method::Aci { .. } => false,
        }
    }

    /// [`ConformalError::WarmupTooShort`] when `warmup` calibration samples leave the method
    /// without a finite radius at `miscoverage` even once all of them are known (see
    /// [`needs_calibration`](Self::needs_calibration)); the first issues of a horizon `h`
    /// still see only the warm-up scores known by then, so with a warm-up near this minimum
    /// their radius can be infinite;
    /// [`ConformalError::Gate`] when a gate with the automatic block length has fewer than
    /// [`MIN_BLOCK_LENGTH_SCORES`] warm-up scores to estimate it from.
    ///
    /// # Errors
    /// As said.
    pub fn check_warmup(&self, warmup: usize, miscoverage: Miscoverage) -> Result<()> {
        // the automatic block length is estimated from the warm-up's scores: 8 at least
        if let Method::Gate { gate, .. } = self
            && gate.block.is_none()
            && warmup < MIN_BLOCK_LENGTH_SCORES
        {
            return Err(ConformalError::Gate(format!(
                "an automatic block length needs at least {MIN_BLOCK_LENGTH_SCORES} warm-up \
                 scores, the warm-up has {warmup} (give a block length, or a longer warm-up)"
            )));
        }
        let needed = miscoverage.min_samples();
        if self.needs_calibration() && warmup < needed {
            return Err(ConformalError::WarmupTooShort {
                method: self.name(),
                warmup,
                needed,
                miscoverage: miscoverage.value(),
            });
        }
        Ok(())
    }
}

/// Per-horizon tallies of the regions handed out and their errors.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize)]
pub struct Tally {
    /// Scores delivered for issued regions.
    pub scored: usize,
    /// Of those, misses (`score > radius`).
    pub misses: usize,
    /// Regions issued.
    pub issued: usize,
    /// Sum of the finite issued radii (one that cannot overflow).
    pub radius_sum: crate::FiniteSum,
    /// Issued radii that were infinite.
    pub infinite: usize,
}

impl Tally {
    /// `misses / scored`, `None` before the first score.
    pub fn realized(&self) -> Option<f64> {
        (self.scored > 0).then(|| self.misses as f64 / self.scored as f64)
    }

    /// Mean finite issued radius, `None` if none was finite.
    pub fn mean_radius(&self) -> Option<f64> {
        // (the fields are public: a tally with more infinite radii than issued has none)
        let finite = self.issued.saturating_sub(self.infinite);
        self.radius_sum.mean(finite)
    }
}

/// The radii issued for one prediction, `[level][h - 1]` (what the planner uses).
#[derive(Debug, Clone, PartialEq)]
pub struct Issued {
    /// The time of the prediction.
    pub made_at: i64,
    /// Whether the gate had switched to ACP when they were issued.
    pub adaptive: bool,
    /// `radii[level][h - 1]`.
    pub radii: Vec<Vec<f64>>,
}

/// What the gate has decided so far.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct GateState {
    /// Tests run.
    pub tests: usize,
    /// The block length used.
    pub block: usize,
    /// The last test's KS distance and p-value.
    pub last: Option<(f64, f64)>,
    /// The clock time at which it rejected (`None`: still split).
    pub switched_at: Option<i64>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
struct Held {
    arrival: i64,
    made_at: i64,
    h: usize,
    bits: u64,
}

/// The radii, the delayed feedback and the tallies of one online conformal method over
/// horizons `1..=K` and one or more confidence levels (see the module docs).
#[derive(Debug)]
pub struct OnlineConformal {
    method: Method,
    levels: Vec<Miscoverage>,
    horizons: usize,
    delay: i64,
    /// `[level][h - 1]`: the method's regions (split ones for the gate).
    primary: Vec<Vec<Box<dyn OnlineRegion>>>,
    /// `[level][h - 1]`: the gate's ACP regions, learning in the shadow until the switch.
    shadow: Vec<Vec<AcpRegion>>,
    gate: Option<Gate>,
    /// Issued radii by prediction time: `(primary, shadow)` per level and horizon.
    issued: BTreeMap<i64, IssuedRecord>,
    /// Prediction times whose every score was delivered (a later score for one is a repeat).
    closed: std::collections::BTreeSet<i64>,
    held: BinaryHeap<Reverse<Held>>,
    now: Option<i64>,
    tallies: Vec<Vec<Tally>>,
    bases: Vec<Vec<f64>>,
}

#[derive(Debug)]
struct IssuedRecord {
    primary: Vec<Vec<f64>>,
    shadow: Vec<Vec<f64>>,
    adaptive: bool,
    /// Horizons whose score has not been delivered yet.
    open: usize,
    /// `[h - 1]`: whether horizon `h`'s score was delivered.
    delivered: Vec<bool>,
}

#[derive(Debug)]
struct Gate {
    settings: GateSettings,
    block: Option<usize>,
    /// The calibration scores of the gate's horizon in arrival (time) order: the block
    /// permutation and the block-length choice need the order, not the sorted set.
    calibration: Vec<f64>,
    batch: Vec<f64>,
    state: GateState,
}

impl Gate {
    /// The most reference scores the gate keeps: a test pools them with a batch of
    /// `window`, at most [`cpnav_exchangeability::MAX_PERMUTATION_WORK`] / permutations and
    /// [`cpnav_exchangeability::MAX_POOLED`] scores in all.
    fn reference_cap(&self) -> usize {
        let work = cpnav_exchangeability::MAX_PERMUTATION_WORK / self.settings.permutations as u64;
        let pooled = usize::try_from(work)
            .unwrap_or(usize::MAX)
            .min(cpnav_exchangeability::MAX_POOLED);
        pooled.saturating_sub(self.settings.window)
    }
}

/// The most regions (levels x horizons) an [`OnlineConformal`] holds: each is allocated up
/// front, and 10^6 levels of 10^4 horizons asked for 10^10.
pub const MAX_REGIONS: usize = 1_000_000;

fn check_regions(levels: usize, horizons: usize) -> Result<()> {
    if levels.saturating_mul(horizons) > MAX_REGIONS {
        return Err(bad(
            "levels",
            levels as f64,
            "times horizons exceeds MAX_REGIONS (10^6 regions, each allocated up front)",
        ));
    }
    Ok(())
}

/// Why a delivery was refused: a score that can never be delivered (a repeat) is dropped, a
/// valid one the gate cannot take yet is kept for the next delivery.
enum Refusal {
    Drop(ConformalError),
    Keep(ConformalError),
}

/// The most horizons an [`OnlineConformal`] holds (a mistyped count is an error, not an
/// allocation that aborts).
pub const MAX_HORIZONS: usize = 10_000;

fn bad(name: &'static str, value: f64, reason: &'static str) -> ConformalError {
    ConformalError::BadParameter {
        name,
        value,
        reason,
    }
}

impl OnlineConformal {
    /// A method over `horizons` horizons at the given target miscoverages (one region per
    /// level and horizon); a score of horizon `h` arrives `h * delay` clock units after its
    /// prediction.
    ///
    /// # Errors
    /// [`ConformalError::BadParameter`] for no levels, zero horizons, a delay `< 1`, or bad
    /// method parameters (steps, bounds, gate settings).
    pub fn new(
        method: Method,
        levels: &[Miscoverage],
        horizons: usize,
        delay: i64,
    ) -> Result<Self> {
        if horizons == 0 {
            return Err(bad("horizons", 0.0, "must be >= 1"));
        }
        if horizons > MAX_HORIZONS {
            return Err(bad(
                "horizons",
                horizons as f64,
                "must be at most MAX_HORIZONS (10000)",
            ));
        }
        check_regions(levels.len(), horizons)?;
        let rows: Vec<Vec<Miscoverage>> = levels.iter().map(|&a| vec![a; horizons]).collect();
        Self::with_targets(method, &rows, delay)
    }

    /// One row of regions with its own target per horizon, `targets[h - 1]` (a planner whose
    /// confidence schedule demands another confidence at every horizon).
    ///
    /// # Errors
    /// As [`OnlineConformal::new`].
    pub fn per_horizon(method: Method, targets: &[Miscoverage], delay: i64) -> Result<Self> {
        Self::with_targets(method, &[targets.to_vec()], delay)
    }

    /// Rows of regions, `targets[row][h - 1]`, all rows with the same number of horizons.
    ///
    /// # Errors
    /// As [`OnlineConformal::new`]; rows of different lengths.
    pub fn with_targets(method: Method, targets: &[Vec<Miscoverage>], delay: i64) -> Result<Self> {
        if targets.is_empty() {
            return Err(bad(
                "levels",
                0.0,
                "at least one miscoverage level is needed",
            ));
        }
        let horizons = targets[0].len();
        if horizons == 0 || targets.iter().any(|r| r.len() != horizons) {
            return Err(bad(
                "horizons",
                horizons as f64,
                "must be >= 1 and the same in every row",
            ));
        }
        if horizons > MAX_HORIZONS {
            return Err(bad(
                "horizons",
                horizons as f64,
                "must be at most MAX_HORIZONS (10000)",
            ));
        }
        check_regions(targets.len(), horizons)?;
        if delay < 1 {
            return Err(bad("delay", delay as f64, "must be >= 1"));
        }
        let mut primary = Vec::with_capacity(targets.len());
        let mut shadow = Vec::new();
        for row_targets in targets {
            let mut row: Vec<Box<dyn OnlineRegion>> = Vec::with_capacity(horizons);
            let mut shadow_row = Vec::new();
            for &a in row_targets {
                row.push(match method {
                    Method::Split | Method::Gate { .. } => Box::new(SplitRegion::new(a)),
                    Method::Aci { step } => Box::new(AciRegion::new(a, step)?),
                    Method::Acp(s) => Box::new(AcpRegion::new(a, s)?),
                    Method::Pid(s) => Box::new(PidRegion::new(a, s)?),
                });
                if let Method::Gate { acp, .. } = method {
                    shadow_row.push(AcpRegion::new(a, acp)?);
                }
            }
            primary.push(row);
            if !shadow_row.is_empty() {
                shadow.push(shadow_row);
            }
        }
        let levels: Vec<Miscoverage> = targets.iter().map(|r| r[0]).collect();
        let gate = match method {
            Method::Gate { gate, .. } => {
                if !(1..=horizons).contains(&gate.horizon) {
                    return Err(bad(
                        "gate.horizon",
                        gate.horizon as f64,
                        "must be in 1..=horizons",
                    ));
                }
                if !(2..=1_000_000).contains(&gate.window) {
                    return Err(bad(
                        "gate.window",
                        gate.window as f64,
                        "must be in 2..=1000000",
                    ));
                }
                if !(gate.level > 0.0 && gate.level < 1.0) {
                    return Err(bad("gate.level", gate.level, "must be in (0, 1)"));
                }
                if gate.block == Some(0) {
                    return Err(bad("gate.block", 0.0, "must be >= 1"));
                }
                if gate.permutations == 0
                    || gate.permutations > cpnav_exchangeability::MAX_PERMUTATIONS
                {
                    return Err(bad(
                        "gate.permutations",
                        gate.permutations as f64,
                        "must be in 1..=1000000 (the permutation cap, see docs/limits.md)",
                    ));
                }
                // a test pools at least one reference score with a batch of `window`; with
                // the automatic block length, the 8 scores its choice needs
                let (least, why) = if gate.block.is_none() {
                    (
                        MIN_BLOCK_LENGTH_SCORES as u64,
                        "times gate.window + 8 (the reference scores an automatic block length \
                         needs) exceeds the permutation work cap of 10^9 (see docs/limits.md)",
                    )
                } else {
                    (
                        1,
                        "times gate.window + 1 exceeds the permutation work cap of 10^9 (see \
                         docs/limits.md)",
                    )
                };
                if (gate.permutations as u64).saturating_mul(gate.window as u64 + least)
                    > cpnav_exchangeability::MAX_PERMUTATION_WORK
                {
                    return Err(bad("gate.permutations", gate.permutations as f64, why));
                }
                Some(Gate {
                    settings: gate,
                    block: gate.block,
                    calibration: Vec::new(),
                    batch: Vec::new(),
                    state: GateState {
                        tests: 0,
                        block: gate.block.unwrap_or(0),
                        last: None,
                        switched_at: None,
                    },
                })
            }
            _ => None,
        };
        Ok(OnlineConformal {
            method,
            levels,
            horizons,
            delay,
            primary,
            shadow,
            gate,
            issued: BTreeMap::new(),
            closed: std::collections::BTreeSet::new(),
            held: BinaryHeap::new(),
            now: None,
            tallies: vec![vec![Tally::default(); horizons]; targets.len()],
            bases: vec![vec![f64::NAN; horizons]; targets.len()],
        })
    }

    /// The method.
    pub fn method(&self) -> Method {
        self.method
    }

    /// The target miscoverage of horizon 1 of every row (the row's level when the row has one
    /// target for all horizons, as [`OnlineConformal::new`] builds them).
    pub fn levels(&self) -> &[Miscoverage] {
        &self.levels
    }

    /// The number of horizons `K`.
    pub fn horizons(&self) -> usize {
        self.horizons
    }

    /// The clock (the last time passed to [`advance`](Self::advance)).
    pub fn now(&self) -> Option<i64> {
        self.now
    }

    /// Whether the regions in use are ACP's (always for `acp`, after the switch for `gate`).
    pub fn adaptive(&self) -> bool {
        match self.method {
            Method::Acp(_) => true,
            Method::Gate { .. } => self
                .gate
                .as_ref()
                .is_some_and(|g| g.state.switched_at.is_some()),
            _ => false,
        }
    }

    /// The gate's state (`None` unless the method is `gate`).
    pub fn gate_state(&self) -> Option<GateState> {
        self.gate.as_ref().map(|g| g.state)
    }

    /// Adds calibration scores of horizon `h` known from the start (historical data).
    ///
    /// # Errors
    /// [`ConformalError::BadScore`] for a NaN, infinite or negative score; a horizon outside
    /// `1..=K`.
    pub fn calibrate(&mut self, h: usize, scores: &[f64]) -> Result<()> {
        self.check_h(h)?;
        crate::quantile::check_scores(scores, h)?;
        for &s in scores {
            self.add_calibration(h, s)?;
        }
        Ok(())
    }

    /// Adds one calibration score (checked before anything changes).
    fn add_calibration(&mut self, h: usize, score: f64) -> Result<()> {
        regions::check_feedback(score, 0.0)?;
        // the gate's reference sample stops growing where a test of it and one batch would
        // exceed the permutation work cap (a test refused in the middle of a stream)
        if let Some(g) = self.gate.as_mut()
            && g.settings.horizon == h
            && g.calibration.len() < g.reference_cap()
        {
            g.calibration.push(score);
        }
        for (l, row) in self.primary.iter_mut().enumerate() {
            row[h - 1].calibrate(score)?;
            if let Some(sh) = self.shadow.get_mut(l) {
                sh[h - 1].calibrate(score)?;
            }
        }
        Ok(())
    }

    fn check_h(&self, h: usize) -> Result<()> {
        if (1..=self.horizons).contains(&h) {
            Ok(())
        } else {
            Err(bad("horizon", h as f64, "must be in 1..=horizons"))
        }
    }

    /// Sets the ACP base of `(level, h)` for the next [`issue`](Self::issue) (used with
    /// [`AcpBase::External`]; ignored otherwise).
    ///
    /// # Errors
    /// A level or horizon out of range, or a base that is NaN or negative.
    pub fn set_base(&mut self, level: usize, h: usize, base: f64) -> Result<()> {
        self.check_h(h)?;
        if level >= self.levels.len() {
            return Err(bad("level", level as f64, "out of range"));
        }
        if base.is_nan() || base < 0.0 {
            return Err(bad("base", base, "must be >= 0"));
        }
        self.bases[level][h - 1] = base;
        Ok(())
    }

    /// The radius in use for `(level, h)` now (without issuing it).
    pub fn radius(&self, level: usize, h: usize) -> f64 {
        let (l, k) = (
            level.min(self.levels.len() - 1),
            h.clamp(1, self.horizons) - 1,
        );
        let base = self.bases[l][k];
        if self.adaptive() && !self.shadow.is_empty() {
            self.shadow[l][k].radius_with(base)
        } else {
            self.primary[l][k].radius_with(base)
        }
    }

    /// Issues the radii of a prediction made at `made_at` (at or after the clock, and after any
    /// earlier issue), records them for the feedback, and returns them.
    ///
    /// # Errors
    /// [`ConformalError::BadParameter`] for a time before the clock or not after the last
    /// issue, or an external ACP base that was not set.
    pub fn issue(&mut self, made_at: i64) -> Result<Issued> {
        if self.now.is_some_and(|n| made_at < n) {
            return Err(bad("time", made_at as f64, "is before the clock"));
        }
        if self
            .issued
            .last_key_value()
            .is_some_and(|(&t, _)| made_at <= t)
        {
            return Err(bad("time", made_at as f64, "must be after the last issue"));
        }
        let external = |m: &Method| match m {
            Method::Acp(s) => s.base == AcpBase::External,
            Method::Gate { acp, .. } => acp.base == AcpBase::External,
            _ => false,
        };
        if external(&self.method) && self.bases.iter().flatten().any(|b| b.is_nan()) {
            return Err(bad(
                "base",
                f64::NAN,
                "the external ACP base must be set before issue",
            ));
        }
        let adaptive = self.adaptive();
        let mut primary = vec![vec![0.0; self.horizons]; self.levels.len()];
        let mut shadow = vec![Vec::new(); self.shadow.len()];
        for (l, row) in primary.iter_mut().enumerate() {
            for (k, r) in row.iter_mut().enumerate() {
                *r = self.primary[l][k].radius_with(self.bases[l][k]);
            }
            if let Some(sh) = self.shadow.get(l) {
                shadow[l] = (0..self.horizons)
                    .map(|k| sh[k].radius_with(self.bases[l][k]))
                    .collect();
            }
        }
        let used = if adaptive && !shadow.is_empty() {
            shadow.clone()
        } else {
            primary.clone()
        };
        for (tl, ul) in self.tallies.iter_mut().zip(&used) {
            for (t, &r) in tl.iter_mut().zip(ul) {
                t.issued += 1;
                if r.is_finite() {
                    t.radius_sum.add(r);
                } else {
                    t.infinite += 1;
                }
            }
        }
        self.issued.insert(
            made_at,
            IssuedRecord {
                primary,
                shadow,
                adaptive,
                open: self.horizons,
                delivered: vec![false; self.horizons],
            },
        );
        Ok(Issued {
            made_at,
            adaptive,
            radii: used,
        })
    }

    /// Records the score of horizon `h` of the prediction made at `made_at`; it is delivered
    /// when the clock reaches `made_at + h * delay` (at once if it already has). A prediction
    /// that was never issued (warm-up data) only calibrates.
    ///
    /// # Errors
    /// [`ConformalError::BadScore`] for a NaN, infinite or negative score; a horizon outside
    /// `1..=K`; a prediction made after the clock; a score for an issued prediction all of
    /// whose scores were delivered. A second score for the same issued prediction and horizon
    /// while the prediction is still open is refused when it is delivered
    /// ([`OnlineConformal::advance`]).
    pub fn record(&mut self, made_at: i64, h: usize, score: f64) -> Result<()> {
        self.check_h(h)?;
        crate::quantile::check_scores(&[score], h)?;
        if let Some(now) = self.now
            && made_at > now
        {
            return Err(bad(
                "made_at",
                made_at as f64,
                "a score of a prediction not made yet (after the clock)",
            ));
        }
        if self.closed.contains(&made_at) {
            return Err(bad(
                "made_at",
                made_at as f64,
                "every score of this prediction was delivered already: a repeat",
            ));
        }
        let arrival = made_at.saturating_add((h as i64).saturating_mul(self.delay));
        let held = Held {
            arrival,
            made_at,
            h,
            bits: score.to_bits(),
        };
        // whatever is due goes first, so that an error below is this score's own
        if let Some(now) = self.now {
            self.advance(now)?;
        }
        self.held.push(Reverse(held));
        if let Some(now) = self.now
            && let Err(e) = self.advance(now)
        {
            // a refused score is not kept: the caller may give it again
            let mut rest = std::mem::take(&mut self.held).into_vec();
            if let Some(i) = rest.iter().position(|r| r.0 == held) {
                rest.swap_remove(i);
            }
            self.held = rest.into();
            return Err(e);
        }
        Ok(())
    }

    /// Moves the clock to `now` (never back) and delivers every held score whose truth exists
    /// by then, oldest arrival first. Returns how many were delivered.
    ///
    /// # Errors
    /// A clock that goes back; a repeated score of an issued prediction and horizon (dropped);
    /// a score that completes the gate's first batch while the gate has fewer than
    /// [`MIN_BLOCK_LENGTH_SCORES`] reference scores for its automatic block length
    /// ([`ConformalError::Gate`]): that score is kept, unchanged, and delivered by a later
    /// `advance` or [`record`](Self::record) once [`calibrate`](Self::calibrate) has given
    /// the gate enough scores. The clock has moved in every case but the first, and the
    /// scores before the refused one were delivered; a refused score changes nothing.
    pub fn advance(&mut self, now: i64) -> Result<usize> {
        if self.now.is_some_and(|n| now < n) {
            return Err(bad("time", now as f64, "the clock cannot go back"));
        }
        self.now = Some(now);
        let mut delivered = 0;
        while self.held.peek().is_some_and(|Reverse(x)| x.arrival <= now) {
            let Some(Reverse(x)) = self.held.pop() else {
                break;
            };
            match self.deliver(x.made_at, x.h, f64::from_bits(x.bits), x.arrival) {
                Ok(()) => delivered += 1,
                Err(Refusal::Drop(e)) => return Err(e),
                Err(Refusal::Keep(e)) => {
                    // a valid score the gate cannot take yet stays for the next delivery
                    self.held.push(Reverse(x));
                    return Err(e);
                }
            }
        }
        Ok(delivered)
    }

    /// Delivers one score. Every check that can refuse it runs before anything changes, so
    /// a refused score leaves the regions, the tallies and the gate as they were.
    fn deliver(
        &mut self,
        made_at: i64,
        h: usize,
        score: f64,
        arrival: i64,
    ) -> std::result::Result<(), Refusal> {
        let k = h - 1;
        let Some(rec) = self.issued.get(&made_at) else {
            // never issued: warm-up data
            return self.add_calibration(h, score).map_err(Refusal::Drop);
        };
        if rec.delivered[k] {
            return Err(Refusal::Drop(bad(
                "made_at",
                made_at as f64,
                "this horizon's score was delivered already: a repeat",
            )));
        }
        // what every region's update checks, before any of them changes
        let issued = rec.primary.iter().chain(&rec.shadow).map(|row| row[k]);
        for r in issued {
            regions::check_feedback(score, r).map_err(Refusal::Drop)?;
        }
        let gate_h = self.gate.as_ref().map(|g| g.settings.horizon);
        if gate_h == Some(h) {
            self.gate_ready(h).map_err(Refusal::Keep)?;
        }
        let Some(rec) = self.issued.get_mut(&made_at) else {
            return Ok(());
        };
        rec.delivered[k] = true;
        for l in 0..self.levels.len() {
            let used_primary = rec.primary[l][k];
            self.primary[l][k]
                .update(score, used_primary)
                .map_err(Refusal::Drop)?;
            if let Some(sh) = self.shadow.get_mut(l) {
                sh[k]
                    .update(score, rec.shadow[l][k])
                    .map_err(Refusal::Drop)?;
            }
            let used = if rec.adaptive && !rec.shadow.is_empty() {
                rec.shadow[l][k]
            } else {
                used_primary
            };
            let t = &mut self.tallies[l][k];
            t.scored += 1;
            t.misses += usize::from(score > used);
        }
        rec.open -= 1;
        if rec.open == 0 {
            self.issued.remove(&made_at);
            self.closed.insert(made_at);
        }
        if gate_h == Some(h) {
            self.gate_push(score, arrival).map_err(Refusal::Drop)?;
        }
        Ok(())
    }

    /// Chooses the automatic block length before the score that completes the gate's first
    /// batch changes anything: the choice needs [`MIN_BLOCK_LENGTH_SCORES`] reference scores,
    /// and a gate that cannot test yet must refuse the score, not half take it.
    fn gate_ready(&mut self, h: usize) -> Result<()> {
        let Some(gate) = self.gate.as_mut() else {
            return Ok(());
        };
        if gate.state.switched_at.is_some()
            || gate.block.is_some()
            || gate.batch.len() + 1 < gate.settings.window
            || gate.calibration.is_empty()
        {
            return Ok(());
        }
        // at least two blocks in every new batch, or the shuffle cannot move it
        let b = cpnav_exchangeability::automatic_block_length(&gate.calibration)
            .map_err(|e| {
                ConformalError::Gate(format!(
                    "the automatic block length of the gate's first test comes from its \
                     reference scores, the calibration scores of horizon {h}: {e}; calibrate \
                     with more scores, or give a block length"
                ))
            })?
            .min(gate.settings.window / 2)
            .max(1);
        gate.block = Some(b);
        Ok(())
    }

    fn gate_push(&mut self, score: f64, arrival: i64) -> Result<()> {
        let Some(gate) = self.gate.as_mut() else {
            return Ok(());
        };
        if gate.state.switched_at.is_some() {
            return Ok(());
        }
        gate.batch.push(score);
        if gate.batch.len() < gate.settings.window {
            return Ok(());
        }
        let calibration = &gate.calibration;
        if calibration.is_empty() {
            gate.batch.clear();
            return Ok(());
        }
        let Some(block) = gate.block else {
            // gate_ready chose it before this delivery
            return Err(ConformalError::Gate(
                "the automatic block length was not chosen before the first test".into(),
            ));
        };
        gate.state.block = block;
        gate.state.tests += 1;
        let k = gate.state.tests as i32;
        let test_seed = gate.settings.seed.wrapping_add(k as u64);
        let test = cpnav_exchangeability::BlockPermutationTest::new(
            block,
            gate.settings.permutations,
            test_seed,
        )
        .map_err(|e| ConformalError::Gate(e.to_string()))?;
        let outcome = test
            .run(calibration, &gate.batch)
            .map_err(|e| ConformalError::Gate(e.to_string()))?;
        gate.state.last = Some((outcome.ks, outcome.p_value));
        gate.batch.clear();
        if outcome.reject(gate.settings.level * 0.5f64.powi(k)) {
            gate.state.switched_at = Some(arrival);
        }
        Ok(())
    }

    /// The tallies, `[level][h - 1]`.
    pub fn tallies(&self) -> &[Vec<Tally>] {
        &self.tallies
    }

    /// The ACP regions in use (`acp`), or learning in the shadow (`gate`), `[level][h - 1]`.
    pub fn acp_regions(&self) -> Vec<Vec<&AcpRegion>> {
        if !self.shadow.is_empty() {
            return self.shadow.iter().map(|r| r.iter().collect()).collect();
        }
        self.primary
            .iter()
            .map(|r| r.iter().filter_map(|x| x.as_acp()).collect())
            .collect()
    }
}

#[cfg(test)]
mod tests;

/// What [`replay`] reports (the JSON of `cpnav online`).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct StreamReport {
    /// The method's name.
    pub method: &'static str,
    /// Samples in the stream.
    pub samples: usize,
    /// Samples scored (after the warm-up).
    pub scored: usize,
    /// The target miscoverage.
    pub miscoverage: f64,
    /// Realised miscoverage per horizon, `mean_j e_j(h)` over the scored samples.
    pub realized: Vec<f64>,
    /// Mean finite radius per horizon.
    pub mean_radius: Vec<Option<f64>>,
    /// Infinite radii per horizon.
    pub infinite: Vec<usize>,
    /// The first scored sample (1-based) that used ACP after the gate switched, if any.
    pub switched_at: Option<usize>,
    /// Per horizon, the smallest radius that would have covered at least `1 - a` of the
    /// scored samples' own scores in hindsight (the `ceil(m (1 - a))`-th smallest).
    pub hindsight_radius: Vec<f64>,
    /// The gate's state at the end (`gate` only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub gate: Option<GateState>,
}

/// Replays a stream of score rows the way a robot meets it: sample `j` is predicted at time
/// `times[j]` (ascending), its score of horizon `h` (`rows[j][h - 1]`) arrives at
/// `times[j] + h * delay`; the first `warmup` samples only calibrate, every later one is
/// issued a region per horizon from what is known at its time and scored against it.
///
/// # Errors
/// [`ConformalError::Shape`] for rows of different lengths, times out of order or of another
/// count, or a warm-up that leaves nothing to score; [`ConformalError::WarmupTooShort`] for a
/// warm-up that leaves the method without a finite radius ([`Method::check_warmup`]); bad
/// method parameters; bad scores.
///
/// # Example
/// ```
/// use cpnav_conformal::Miscoverage;
/// use cpnav_conformal::online::{Method, replay};
/// // 200 samples 10 frames apart, one horizon; the scores double halfway
/// let times: Vec<i64> = (0..200).map(|j| 10 * j).collect();
/// let rows: Vec<Vec<f64>> = (0..200)
///     .map(|j| vec![(j * 37 % 100) as f64 / 100.0 * if j < 100 { 1.0 } else { 2.0 }])
///     .collect();
/// let a = Miscoverage::new(0.1)?;
/// let split = replay(&times, &rows, 50, Method::Split, a, 10)?;
/// let aci = replay(&times, &rows, 50, Method::Aci { step: 0.05 }, a, 10)?;
/// assert_eq!(split.scored, 150);
/// assert!(split.realized[0] > 0.3);               // the fixed quantile under-covers
/// assert!((aci.realized[0] - 0.1).abs() < 0.06);  // ACI adapts
/// # Ok::<(), cpnav_conformal::ConformalError>(())
/// ```
pub fn replay(
    times: &[i64],
    rows: &[Vec<f64>],
    warmup: usize,
    method: Method,
    miscoverage: Miscoverage,
    delay: i64,
) -> Result<StreamReport> {
    let k = rows.first().map_or(0, Vec::len);
    if rows.is_empty() || k == 0 || rows.iter().any(|r| r.len() != k) {
        return Err(ConformalError::Shape(
            "the stream needs rows of one length >= 1".into(),
        ));
    }
    if times.len() != rows.len() || times.windows(2).any(|w| w[1] <= w[0]) {
        return Err(ConformalError::Shape(
            "one strictly increasing time per row is needed".into(),
        ));
    }
    if warmup >= rows.len() {
        return Err(ConformalError::Shape(format!(
            "a warm-up of {warmup} samples leaves none of the {} to score",
            rows.len()
        )));
    }
    method.check_warmup(warmup, miscoverage)?;
    let mut oc = OnlineConformal::new(method, &[miscoverage], k, delay)?;
    let mut switched_at = None;
    for (j, (&t, row)) in times.iter().zip(rows).enumerate() {
        oc.advance(t)?;
        if j >= warmup {
            let issued = oc.issue(t)?;
            if issued.adaptive && switched_at.is_none() && matches!(method, Method::Gate { .. }) {
                switched_at = Some(j + 1);
            }
        }
        for (h, &score) in row.iter().enumerate() {
            oc.record(t, h + 1, score)?;
        }
    }
    let last = times[times.len() - 1];
    oc.advance(last.saturating_add((k as i64).saturating_mul(delay)))?;
    let tallies = &oc.tallies()[0];
    let a = miscoverage.value();
    let hindsight_radius = (0..k)
        .map(|h| {
            let mut s: Vec<f64> = rows[warmup..].iter().map(|r| r[h]).collect();
            s.sort_by(f64::total_cmp);
            let m = s.len();
            s[miscoverage.empirical_rank(m).clamp(1, m) - 1]
        })
        .collect();
    Ok(StreamReport {
        method: method.name(),
        samples: rows.len(),
        scored: rows.len() - warmup,
        miscoverage: a,
        realized: tallies
            .iter()
            .map(|t| t.realized().unwrap_or(0.0))
            .collect(),
        mean_radius: tallies.iter().map(Tally::mean_radius).collect(),
        infinite: tallies.iter().map(|t| t.infinite).collect(),
        switched_at,
        hindsight_radius,
        gate: oc.gate_state(),
    })
}
