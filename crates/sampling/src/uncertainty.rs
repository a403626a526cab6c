//! The conformal state of the closed loop: which safety radius to use at each horizon and
//! confidence, and how it learns from the scores observed online (paper Sec. 3.2.1).
//!
//! Every step the predictor makes predictions for horizons `k = 1..=H`. When the target time of
//! a prediction made `k` steps ago arrives, the true positions give its nonconformity score
//!
//! ```text
//! R_k(t) = max_i | pred_i(t | t - k) - true_i(t) |
//! ```
//!
//! and three things happen:
//!
//! 1. the score of the gate horizon goes to the exchangeability gate ([`ScoreGate`]); while
//!    the gate has not rejected, the radius at horizon `k` and confidence `c` is the calibrated
//!    one, the smallest `r` with `#{j : R_j(k) <= r} / (n + 1) >= c`
//!    ([`cpnav_conformal::CalibratedScores::radius`]);
//! 2. the calibration-free ACP controllers learn, one [`AdaptiveCp`] per horizon `k` and per
//!    confidence level `l` of a small set (the schedule's values are rounded up to the next
//!    level), all running from the first score on:
//!    ```text
//!    H_{k,l}(t) = lambda_{k,l}(t) * base_k,        base_k = base_scale * k
//!    lambda_{k,l}(t+1) = clamp(lambda_{k,l}(t) exp(kappa (e - (1 - c_l))))
//!    ```
//!    The base radius `base_scale * k` is calibration-free (prediction errors of a
//!    velocity-extrapolating predictor grow about linearly with the horizon); `lambda` carries
//!    the units and the shape. Once the gate rejects exchangeability these thresholds are the
//!    radii (the switch is permanent);
//! 3. miscoverage is tallied at the target level `1 - a` for the radius actually used (the
//!    "active" one), for calibrated-only CP and for ACP alone, per horizon.

use crate::error::{Result, SamplingError, positive};
use crate::world::distance;
use cpnav_conformal::{
    AdaptiveCp, CalibratedScores, ConfidenceForm, Miscoverage, Point2, ScoreTable,
};
use std::collections::VecDeque;

/// What an exchangeability gate says after a new score.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
#[serde(tag = "decision", rename_all = "kebab-case")]
pub enum GateStatus {
    /// Still collecting the warm-up batch.
    Undecided {
        /// Scores collected.
        collected: usize,
        /// Scores needed.
        needed: usize,
    },
    /// The test did not reject: keep the calibrated quantiles.
    Exchangeable {
        /// KS distance.
        ks: f64,
        /// Permutation p-value.
        p_value: f64,
    },
    /// The test rejected: switch to calibration-free ACP.
    NotExchangeable {
        /// KS distance.
        ks: f64,
        /// Permutation p-value.
        p_value: f64,
    },
}

/// An exchangeability gate fed one score at a time (the extension point; closures
/// `FnMut(f64) -> GateStatus` are gates too, and so is `cpnav_exchangeability`'s gate).
pub trait ScoreGate {
    /// Adds a new score and returns the gate's status.
    ///
    /// # Errors
    /// A gate may refuse a bad score.
    fn push(&mut self, score: f64) -> Result<GateStatus>;
}

impl<F: FnMut(f64) -> GateStatus> ScoreGate for F {
    fn push(&mut self, score: f64) -> Result<GateStatus> {
        Ok(self(score))
    }
}

/// Which radii the planner uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum CpMode {
    /// Calibrated quantiles (before the gate rejects, or with no gate).
    Calibrated,
    /// Calibration-free ACP (after the gate rejected).
    Adaptive,
}

/// Parameters of the ACP controllers.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct AcpConfig {
    /// Confidence levels with a controller each, in (0, 1).
    pub levels: Vec<f64>,
    /// Step size `kappa > 0`.
    pub kappa: f64,
    /// `base_k = base_scale * k`.
    pub base_scale: f64,
    /// `lambda_0`.
    pub lambda0: f64,
    /// Lower clamp of lambda.
    pub lambda_min: f64,
    /// Upper clamp of lambda.
    pub lambda_max: f64,
}

impl Default for AcpConfig {
    fn default() -> Self {
        Self {
            levels: vec![0.95, 0.9, 0.85, 0.8, 0.75],
            kappa: 0.1,
            base_scale: 0.1,
            lambda0: 1.0,
            lambda_min: 0.01,
            lambda_max: 100.0,
        }
    }
}

#[derive(Debug, Clone)]
struct Pending {
    made_at: i64,
    /// `[obstacle][k - 1]`
    predictions: Vec<Vec<Point2>>,
    /// active radius at the target level, `[k - 1]`
    active_radius: Vec<f64>,
}

/// Per-horizon miscoverage tallies.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct MiscoverageReport {
    /// The target miscoverage `a`.
    pub target: f64,
    /// Number of scores seen per horizon `k = 1..=H`.
    pub samples: Vec<usize>,
    /// Realised miscoverage of the radius in use (calibrated, then ACP after a switch).
    pub active: Vec<Option<f64>>,
    /// Realised miscoverage of calibrated CP alone.
    pub calibrated_only: Vec<Option<f64>>,
    /// Realised miscoverage of ACP alone (its controller at the target level).
    pub acp: Vec<Option<f64>>,
    /// Pooled over all horizons: active, calibrated-only, ACP.
    pub pooled: [Option<f64>; 3],
}

/// The conformal state of one run, see the module docs.
pub struct ConformalState {
    calibration: CalibratedScores,
    form: ConfidenceForm,
    horizon: usize,
    target: Miscoverage,
    target_level: usize,
    levels: Vec<f64>,
    base_scale: f64,
    acp: Vec<Vec<AdaptiveCp>>,
    gate: Option<Box<dyn ScoreGate>>,
    gate_horizon: usize,
    gate_status: Option<GateStatus>,
    gate_decided_at: Option<i64>,
    mode: CpMode,
    switched_at: Option<i64>,
    pending: VecDeque<Pending>,
    n: Vec<usize>,
    miss_active: Vec<usize>,
    miss_cal: Vec<usize>,
}

impl std::fmt::Debug for ConformalState {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ConformalState")
            .field("horizon", &self.horizon)
            .field("mode", &self.mode)
            .field("levels", &self.levels)
            .field("gate_status", &self.gate_status)
            .finish_non_exhaustive()
    }
}

impl ConformalState {
    /// A new state for horizons `1..=horizon`.
    ///
    /// `target` is the miscoverage at which coverage is tallied; its confidence `1 - a` is
    /// added to the ACP levels if missing. `gate` (fed the scores of `gate_horizon`) decides
    /// the switch to ACP; without a gate the calibrated radii are used throughout.
    ///
    /// # Errors
    /// [`SamplingError::BadParameter`] for bad ACP parameters, a level outside (0, 1), a zero
    /// horizon or a gate horizon outside `1..=horizon`.
    pub fn new(
        calibration: &ScoreTable,
        horizon: usize,
        target: Miscoverage,
        acp: &AcpConfig,
        gate: Option<(Box<dyn ScoreGate>, usize)>,
    ) -> Result<Self> {
        if horizon == 0 {
            return Err(SamplingError::bad("planner.horizon", 0, "must be >= 1"));
        }
        positive("acp.base_scale", acp.base_scale)?;
        let mut levels = acp.levels.clone();
        if let Some(&bad) = levels.iter().find(|&&c| !(c > 0.0 && c < 1.0)) {
            return Err(SamplingError::bad(
                "acp.levels",
                bad,
                "levels must be in (0, 1)",
            ));
        }
        let target_conf = target.confidence();
        if !levels.iter().any(|&c| (c - target_conf).abs() < 1e-12) {
            levels.push(target_conf);
        }
        levels.sort_by(|a, b| b.total_cmp(a));
        levels.dedup_by(|a, b| (*a - *b).abs() < 1e-12);
        let target_level = levels
            .iter()
            .position(|&c| (c - target_conf).abs() < 1e-12)
            .unwrap_or(0);
        let mut controllers = Vec::with_capacity(levels.len());
        for &c in &levels {
            let a = Miscoverage::new(1.0 - c).map_err(|_| {
                SamplingError::bad("acp.levels", c, "1 - level must be a miscoverage in (0, 1)")
            })?;
            let one =
                AdaptiveCp::with_bounds(a, acp.kappa, acp.lambda0, acp.lambda_min, acp.lambda_max)
                    .map_err(|e| SamplingError::bad("acp", acp.kappa, e.to_string()))?;
            controllers.push(vec![one; horizon]);
        }
        let (gate, gate_horizon) = match gate {
            Some((g, k)) => {
                if !(1..=horizon).contains(&k) {
                    return Err(SamplingError::bad(
                        "gate.horizon",
                        k,
                        format!("must be in 1..={horizon}"),
                    ));
                }
                (Some(g), k)
            }
            None => (None, 1),
        };
        Ok(Self {
            calibration: CalibratedScores::new(calibration),
            form: ConfidenceForm::FiniteSample,
            horizon,
            target,
            target_level,
            levels,
            base_scale: acp.base_scale,
            acp: controllers,
            gate,
            gate_horizon,
            gate_status: None,
            gate_decided_at: None,
            mode: CpMode::Calibrated,
            switched_at: None,
            pending: VecDeque::new(),
            n: vec![0; horizon],
            miss_active: vec![0; horizon],
            miss_cal: vec![0; horizon],
        })
    }

    /// The horizon `H`.
    pub fn horizon(&self) -> usize {
        self.horizon
    }

    /// The mode in use.
    pub fn mode(&self) -> CpMode {
        self.mode
    }

    /// The step at whose observation the gate rejected (the switch to ACP), if it did.
    pub fn switched_at(&self) -> Option<i64> {
        self.switched_at
    }

    /// The gate's last status (`None` before its first score or without a gate).
    pub fn gate_status(&self) -> Option<GateStatus> {
        self.gate_status
    }

    /// The step at which the gate decided, if it has.
    pub fn gate_decided_at(&self) -> Option<i64> {
        self.gate_decided_at
    }

    /// The ACP confidence levels (highest first).
    pub fn levels(&self) -> &[f64] {
        &self.levels
    }

    /// The calibration scores.
    pub fn calibration(&self) -> &CalibratedScores {
        &self.calibration
    }

    fn base(&self, k: usize) -> f64 {
        self.base_scale * k as f64
    }

    fn level_for(&self, confidence: f64) -> usize {
        // the smallest level >= confidence (levels are decreasing), else the highest
        self.levels
            .iter()
            .rposition(|&c| c >= confidence - 1e-12)
            .unwrap_or(0)
    }

    /// The calibrated radius at horizon `k` and confidence `c` (`+inf` if unreachable).
    pub fn calibrated_radius(&self, k: usize, confidence: f64) -> f64 {
        self.calibration.radius(k, confidence, self.form).to_f64()
    }

    /// The ACP radius at horizon `k` for confidence `c` (rounded up to the next level).
    pub fn acp_radius(&self, k: usize, confidence: f64) -> f64 {
        let k = k.clamp(1, self.horizon);
        self.acp[self.level_for(confidence)][k - 1].threshold(self.base(k))
    }

    /// The radius in use at horizon `k` (`0` for `k = 0`: the present is observed).
    pub fn radius(&self, k: usize, confidence: f64) -> f64 {
        if k == 0 {
            return 0.0;
        }
        match self.mode {
            CpMode::Calibrated => self.calibrated_radius(k, confidence),
            CpMode::Adaptive => self.acp_radius(k, confidence),
        }
    }

    /// The confidence, under the radii in use, of a clearance `d` at horizon `k`: calibrated,
    /// `#{j : R_j(k) <= d} / (n + 1)`; ACP, the highest level whose radius is `<= d` (0 if
    /// none).
    pub fn confidence(&self, k: usize, d: f64) -> f64 {
        match self.mode {
            CpMode::Calibrated => self.calibrated_confidence(k, d),
            CpMode::Adaptive => {
                let k = k.clamp(1, self.horizon);
                self.levels
                    .iter()
                    .enumerate()
                    .find(|(l, _)| self.acp[*l][k - 1].threshold(self.base(k)) <= d)
                    .map_or(0.0, |(_, &c)| c)
            }
        }
    }

    /// The calibrated confidence of clearance `d` at horizon `k`.
    pub fn calibrated_confidence(&self, k: usize, d: f64) -> f64 {
        self.calibration.confidence(k.max(1), d, self.form)
    }

    /// Records the predictions made at step `now` (`predictions[i][k - 1]`, `k = 1..=H`) so
    /// their scores can be computed when their times arrive.
    ///
    /// # Errors
    /// [`SamplingError::BadParameter`] if a prediction has not `H` positions.
    pub fn record_predictions(&mut self, now: i64, predictions: Vec<Vec<Point2>>) -> Result<()> {
        if let Some(p) = predictions.iter().find(|p| p.len() != self.horizon) {
            return Err(SamplingError::bad(
                "predictor",
                p.len(),
                format!("must return {} positions", self.horizon),
            ));
        }
        let c = self.target.confidence();
        let active_radius = (1..=self.horizon).map(|k| self.radius(k, c)).collect();
        self.pending.push_back(Pending {
            made_at: now,
            predictions,
            active_radius,
        });
        while self
            .pending
            .front()
            .is_some_and(|p| p.made_at + (self.horizon as i64) < now)
        {
            self.pending.pop_front();
        }
        Ok(())
    }

    /// Observes the true obstacle positions at step `now`: scores every pending prediction
    /// whose target time is `now`, updates the gate, the ACP controllers and the tallies.
    /// Returns the scores `(k, R_k)` computed.
    ///
    /// # Errors
    /// A gate error, or a truth vector whose length differs from the predictions'.
    pub fn observe(&mut self, now: i64, truth: &[Point2]) -> Result<Vec<(usize, f64)>> {
        let mut scores = Vec::new();
        for p in &self.pending {
            let k = now - p.made_at;
            if k < 1 || k as usize > self.horizon {
                continue;
            }
            let k = k as usize;
            if p.predictions.len() != truth.len() {
                return Err(SamplingError::bad(
                    "obstacles",
                    truth.len(),
                    format!("{} were predicted", p.predictions.len()),
                ));
            }
            let r = p
                .predictions
                .iter()
                .zip(truth)
                .map(|(pred, &q)| distance(pred[k - 1], q))
                .fold(0.0, f64::max);
            scores.push((k, r, p.active_radius[k - 1]));
        }
        scores.sort_by_key(|s| s.0);
        let target_q = |cal: &CalibratedScores, k: usize| cal.quantile(k, self.target);
        for &(k, r, active) in &scores {
            if !r.is_finite() {
                return Err(SamplingError::bad("obstacle position", r, "must be finite"));
            }
            self.n[k - 1] += 1;
            self.miss_active[k - 1] += usize::from(r > active);
            self.miss_cal[k - 1] += usize::from(!target_q(&self.calibration, k).covers(r));
            let base = self.base(k);
            for row in &mut self.acp {
                row[k - 1].update(r, base)?;
            }
            if k == self.gate_horizon
                && let Some(gate) = self.gate.as_mut()
            {
                let status = gate.push(r)?;
                let newly_decided = !matches!(status, GateStatus::Undecided { .. })
                    && self.gate_decided_at.is_none();
                if newly_decided {
                    self.gate_decided_at = Some(now);
                }
                if matches!(status, GateStatus::NotExchangeable { .. })
                    && self.mode == CpMode::Calibrated
                {
                    self.mode = CpMode::Adaptive;
                    self.switched_at = Some(now);
                }
                self.gate_status = Some(status);
            }
        }
        Ok(scores.into_iter().map(|(k, r, _)| (k, r)).collect())
    }

    /// The miscoverage tallies so far.
    pub fn miscoverage(&self) -> MiscoverageReport {
        let rate = |m: usize, n: usize| (n > 0).then(|| m as f64 / n as f64);
        let acp_row = &self.acp[self.target_level];
        let acp: Vec<Option<f64>> = acp_row
            .iter()
            .map(|c| (c.steps() > 0).then(|| c.realized_miscoverage()))
            .collect();
        let total: usize = self.n.iter().sum();
        let acp_misses: f64 = acp_row
            .iter()
            .map(|c| c.realized_miscoverage() * c.steps() as f64)
            .sum();
        MiscoverageReport {
            target: self.target.value(),
            samples: self.n.clone(),
            active: (0..self.horizon)
                .map(|k| rate(self.miss_active[k], self.n[k]))
                .collect(),
            calibrated_only: (0..self.horizon)
                .map(|k| rate(self.miss_cal[k], self.n[k]))
                .collect(),
            acp,
            pooled: [
                rate(self.miss_active.iter().sum(), total),
                rate(self.miss_cal.iter().sum(), total),
                (total > 0).then(|| acp_misses / total as f64),
            ],
        }
    }
}
