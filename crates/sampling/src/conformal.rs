//! The closed loop's conformal layer (paper Sec. 3.2.1): which radius each horizon uses, and
//! how it learns from the scores observed online, on top of
//! [`cpnav_conformal::online::OnlineConformal`].
//!
//! Every step `t` the predictor forecasts every obstacle `k = 1..=H` steps ahead. The planner
//! checks the motion piece `(k-1, k]` against the predictions inflated by the radius of
//! horizon `k` at the schedule's confidence `c_k = c(k - 1)` (the highest it demands on the
//! piece), so horizon `k` has one online region with target miscoverage `1 - c_k`. When step
//! `t + k` arrives the score of the prediction made at `t`,
//!
//! ```text
//! R_k(t) = max_i | pred_i(t + k | t) - true_i(t + k) |
//! ```
//!
//! is fed back against the radius that was issued at `t` (delayed feedback, handled by
//! `OnlineConformal`). The method:
//!
//! - no `[gate]`: split conformal on the calibration scores throughout;
//! - with `[gate]`: split until the exchangeability gate rejects, then the paper's ACP
//!   `r = lambda * base`, `lambda <- clip(lambda exp(kappa (e - (1 - c_k))))`, learning in the
//!   shadow from the first score on (`OnlineConformal`'s gate method). The base is the
//!   calibrated quantile at `c_k` (default) or the paper's `d_min(s_t)`, the smallest
//!   distance from the robot's position to any predicted obstacle centre over the horizon.
//!
//! With [`MotionGroups`](crate::MotionGroups) (`[conformal] parked_step`) the layer is
//! Mondrian: each group of the taxonomy (some obstacle moving / all still, some never seen
//! moving / all parked, from the histories observed when the prediction is made; see
//! `calibration`) has its own calibration and its own online regions, every
//! prediction is issued its group's radii and its scores are fed back to that group only, so
//! each group's regions keep their target conditionally on the group (and hence marginally).
//! With a gate, each group has its own gate at level `alpha_gate / G` (`G` groups), so the
//! chance that any of them ever switches under exchangeability stays at most `alpha_gate`
//! (union bound).
//!
//! Besides the method's own (issued) regions, [`ConformalLayer`] tallies the regions the robot
//! actually planned with (the issued radii times the fallback scale of that step, 0 for the
//! baseline) and, for comparison, calibrated CP alone.

use crate::error::{Result, SamplingError};
use crate::schedule::ConfidenceSchedule;
use cpnav_conformal::online::{AcpBase, AcpSettings, GateSettings, Method, OnlineConformal};
use cpnav_conformal::{CalibratedScores, ConfidenceForm, Miscoverage, Point2, ScoreTable};

/// ACP's base in the closed loop.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum BaseKind {
    /// The split-conformal quantile of the calibration scores at the horizon's confidence.
    Calibrated,
    /// The paper's `d_min(s_t)`: the smallest distance from the robot to any predicted
    /// obstacle centre over horizons `1..=H`.
    DMin,
}

/// ACP settings of a scenario.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct AcpConfig {
    /// Step size `kappa > 0`.
    pub kappa: f64,
    /// `lambda_1`.
    pub lambda0: f64,
    /// Lower clip of `lambda`.
    pub lambda_min: f64,
    /// Upper clip of `lambda`.
    pub lambda_max: f64,
    /// What `lambda` multiplies.
    pub base: BaseKind,
}

impl Default for AcpConfig {
    fn default() -> Self {
        AcpConfig {
            kappa: 0.1,
            lambda0: 1.0,
            lambda_min: 0.01,
            lambda_max: 100.0,
            base: BaseKind::Calibrated,
        }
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

/// Per-horizon miscoverage of one family of regions.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct HorizonMiscoverage {
    /// Scored predictions per horizon `k = 1..=H`.
    pub scored: Vec<usize>,
    /// Misses per horizon.
    pub misses: Vec<usize>,
    /// `misses / scored` per horizon (`None` before the first score).
    pub realized: Vec<Option<f64>>,
    /// Pooled over horizons.
    pub pooled: Option<f64>,
}

impl HorizonMiscoverage {
    fn from_counts(scored: Vec<usize>, misses: Vec<usize>) -> Self {
        let realized = scored
            .iter()
            .zip(&misses)
            .map(|(&n, &m)| (n > 0).then(|| m as f64 / n as f64))
            .collect();
        let (n, m): (usize, usize) = (scored.iter().sum(), misses.iter().sum());
        HorizonMiscoverage {
            scored,
            misses,
            realized,
            pooled: (n > 0).then(|| m as f64 / n as f64),
        }
    }
}

/// The miscoverage report of a run: targets and realised rates per horizon.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct MiscoverageReport {
    /// The scenario's reference miscoverage `a` (`conformal.miscoverage`).
    pub target: f64,
    /// Per horizon `k`, the target of its regions, `1 - c(k - 1)`.
    pub horizon_targets: Vec<f64>,
    /// The regions the robot planned with (issued radius times the step's fallback scale; 0
    /// for the baseline).
    pub used: HorizonMiscoverage,
    /// The method's own regions (what ACP learns from).
    pub issued: HorizonMiscoverage,
    /// Calibrated CP alone, for comparison.
    pub calibrated_only: HorizonMiscoverage,
}

#[derive(Debug)]
struct Pending {
    made_at: i64,
    /// `[obstacle][k - 1]`.
    predictions: Vec<Vec<Point2>>,
    /// Radii planned with, `[k - 1]`.
    used: Vec<f64>,
    /// The Mondrian group it was issued in.
    group: usize,
    /// What is wrong with it, found when it was remembered ([`ConformalLayer::observe`]
    /// refuses it when it is scored).
    fault: Option<&'static str>,
}

/// One Mondrian group's regions and calibration.
#[derive(Debug)]
struct Group {
    method: OnlineConformal,
    split: OnlineConformal,
    calibration: CalibratedScores,
}

/// The conformal state of one run (see the module docs).
#[derive(Debug)]
pub struct ConformalLayer {
    groups: Vec<Group>,
    /// The group of the latest issue.
    current: usize,
    horizon: usize,
    base: BaseKind,
    targets: Vec<Miscoverage>,
    reference: Miscoverage,
    pending: std::collections::VecDeque<Pending>,
    used_scored: Vec<usize>,
    used_misses: Vec<usize>,
    gate_horizon: usize,
}

/// The per-horizon targets of a schedule: horizon `k` gets `1 - c(k - 1)`, rounded to 12
/// decimals (so that confidence 0.9 means miscoverage 0.1 exactly, not the double
/// `0.09999999999999998` whose conformal rank differs for some `n`).
///
/// # Errors
/// [`SamplingError::BadParameter`] naming `confidence.start` if a demanded confidence is 1
/// (no finite radius has it).
pub fn horizon_targets(schedule: &ConfidenceSchedule, horizon: usize) -> Result<Vec<Miscoverage>> {
    (1..=horizon)
        .map(|k| {
            let c = schedule.at((k - 1) as f64);
            let a = ((1.0 - c) * 1e12).round() / 1e12;
            Miscoverage::new(a).map_err(|_| {
                // the schedule decays from its start to its end: the first step is the start
                let key = if k == 1 {
                    "confidence.start"
                } else {
                    "confidence.end"
                };
                SamplingError::bad(
                    key,
                    c,
                    format!(
                        "the confidence demanded at step {k} must lie in [1e-12, 1 - 1e-12] \
                         (its miscoverage 1 - c, to 12 decimals, in (0, 1); no finite radius \
                         has confidence 1)"
                    ),
                )
            })
        })
        .collect()
}

impl ConformalLayer {
    /// A layer for horizons `1..=H` with per-horizon targets from `schedule`, calibrated on
    /// `calibration` (horizons beyond its `K` columns use column `K`). With `gate`, the method
    /// is split until the gate rejects, then ACP; without, split throughout.
    ///
    /// # Errors
    /// [`SamplingError::BadParameter`] for bad ACP or gate settings, or a gate horizon beyond
    /// the calibration's columns (the gate would compare different horizons).
    pub fn new(
        calibration: &ScoreTable,
        schedule: &ConfidenceSchedule,
        horizon: usize,
        reference: Miscoverage,
        acp: &AcpConfig,
        gate: Option<GateSettings>,
    ) -> Result<Self> {
        Self::grouped(&[calibration], schedule, horizon, reference, acp, gate)
    }

    /// A Mondrian layer: one group per calibration table (the groups of
    /// [`MotionGroups`](crate::MotionGroups), by index), each with its own regions and, with
    /// `gate`, its own gate at level `gate.level / groups` (see the module docs).
    /// [`ConformalLayer::new`] is one group.
    ///
    /// # Errors
    /// As [`ConformalLayer::new`]; no table.
    pub fn grouped(
        calibrations: &[&ScoreTable],
        schedule: &ConfidenceSchedule,
        horizon: usize,
        reference: Miscoverage,
        acp: &AcpConfig,
        gate: Option<GateSettings>,
    ) -> Result<Self> {
        if calibrations.is_empty() {
            return Err(SamplingError::bad(
                "conformal",
                0,
                "need at least one calibration table",
            ));
        }
        if horizon == 0 {
            return Err(SamplingError::bad("planner.horizon", 0, "must be >= 1"));
        }
        let targets = horizon_targets(schedule, horizon)?;
        let k_cal = calibrations.iter().map(|c| c.horizons()).min().unwrap_or(0);
        if let Some(g) = gate
            && g.horizon > k_cal
        {
            return Err(SamplingError::bad(
                "gate.horizon",
                g.horizon,
                format!(
                    "the calibration scores have {k_cal} horizons; the gate would compare another horizon's scores"
                ),
            ));
        }
        let settings = AcpSettings {
            step: acp.kappa,
            lambda0: acp.lambda0,
            lambda_min: acp.lambda_min,
            lambda_max: acp.lambda_max,
            base: match acp.base {
                BaseKind::Calibrated => AcpBase::Calibrated,
                BaseKind::DMin => AcpBase::External,
            },
        };
        let method = match gate {
            Some(gate) => Method::Gate {
                gate: GateSettings {
                    level: gate.level / calibrations.len() as f64,
                    ..gate
                },
                acp: settings,
            },
            None => Method::Split,
        };
        let acp_err = |e: cpnav_conformal::ConformalError| match e {
            cpnav_conformal::ConformalError::BadParameter {
                name,
                value,
                reason,
            } => SamplingError::bad(
                match name {
                    "step-size" => "acp.kappa",
                    "lambda-min" => "acp.lambda_min",
                    "lambda-max" => "acp.lambda_max",
                    "lambda0" => "acp.lambda0",
                    "gate-window" => "gate.warmup",
                    "gate-level" => "gate.level",
                    "gate-horizon" => "gate.horizon",
                    "block" => "gate.block",
                    "permutations" => "gate.permutations",
                    other => other,
                },
                value,
                reason,
            ),
            other => SamplingError::Conformal(other),
        };
        let mut groups = Vec::with_capacity(calibrations.len());
        for calibration in calibrations {
            let mut m = OnlineConformal::per_horizon(method, &targets, 1).map_err(acp_err)?;
            let mut split =
                OnlineConformal::per_horizon(Method::Split, &targets, 1).map_err(acp_err)?;
            let k_cal = calibration.horizons();
            for k in 1..=horizon {
                let col = calibration.column(k.min(k_cal));
                m.calibrate(k, &col)?;
                split.calibrate(k, &col)?;
            }
            groups.push(Group {
                method: m,
                split,
                calibration: CalibratedScores::new(calibration),
            });
        }
        Ok(ConformalLayer {
            groups,
            current: 0,
            horizon,
            base: acp.base,
            targets,
            reference,
            pending: Default::default(),
            used_scored: vec![0; horizon],
            used_misses: vec![0; horizon],
            gate_horizon: gate.map_or(0, |g| g.horizon),
        })
    }

    /// The horizon `H`.
    pub fn horizon(&self) -> usize {
        self.horizon
    }

    /// The Mondrian groups (1 without [`MotionGroups`](crate::MotionGroups)).
    pub fn groups(&self) -> usize {
        self.groups.len()
    }

    /// The group of the latest issue (0 before the first).
    pub fn current_group(&self) -> usize {
        self.current
    }

    fn group(&self) -> &Group {
        &self.groups[self.current]
    }

    /// The mode in use (in the group of the latest issue).
    pub fn mode(&self) -> CpMode {
        if self.group().method.adaptive() {
            CpMode::Adaptive
        } else {
            CpMode::Calibrated
        }
    }

    /// The gate's state, if the run has a gate. With several groups: their tests summed, the
    /// earliest switch, and the block length and last test of the first group that has run a
    /// test (both of the same group; block 0 and no test while none has).
    pub fn gate_state(&self) -> Option<cpnav_conformal::online::GateState> {
        let states: Vec<_> = self
            .groups
            .iter()
            .filter_map(|g| g.method.gate_state())
            .collect();
        let first = states.first()?;
        let tested = states.iter().find(|s| s.last.is_some()).unwrap_or(first);
        Some(cpnav_conformal::online::GateState {
            tests: states.iter().map(|s| s.tests).sum(),
            block: tested.block,
            last: tested.last,
            switched_at: states.iter().filter_map(|s| s.switched_at).min(),
        })
    }

    /// ACP's `lambda_k` of horizon `k` (in use, or learning in the gate's shadow; in the group
    /// of the latest issue); `None` when the layer has no ACP region for `k`.
    pub fn lambda(&self, k: usize) -> Option<f64> {
        let regions = self.group().method.acp_regions();
        let r = regions.first()?.get(k.checked_sub(1)?)?;
        Some(r.lambda())
    }

    /// The gate horizon (0 without a gate).
    pub fn gate_horizon(&self) -> usize {
        self.gate_horizon
    }

    /// Issues the radii for the predictions made at step `now` (`[k - 1]`, `k = 1..=H`) from
    /// the robot's position `robot` (for the `d_min` base), in group 0.
    ///
    /// # Errors
    /// A prediction without `H` positions, or a clock error of the online layer.
    pub fn issue(
        &mut self,
        now: i64,
        robot: Point2,
        predictions: &[Vec<Point2>],
    ) -> Result<Vec<f64>> {
        self.issue_in(now, robot, predictions, 0)
    }

    /// [`ConformalLayer::issue`] in Mondrian group `group` (e.g.
    /// [`MotionGroups::group_of`](crate::MotionGroups::group_of) the observed histories): its
    /// regions issue, and the scores of these predictions will
    /// be fed back to it.
    ///
    /// # Errors
    /// As [`ConformalLayer::issue`]; a group out of range.
    pub fn issue_in(
        &mut self,
        now: i64,
        robot: Point2,
        predictions: &[Vec<Point2>],
        group: usize,
    ) -> Result<Vec<f64>> {
        if group >= self.groups.len() {
            return Err(SamplingError::bad(
                "conformal group",
                group,
                format!("the layer has {} groups", self.groups.len()),
            ));
        }
        if let Some(p) = predictions.iter().find(|p| p.len() != self.horizon) {
            return Err(SamplingError::bad(
                "predictor",
                p.len(),
                format!("must return {} positions", self.horizon),
            ));
        }
        // a NaN position would score 0 (`f64::max` drops it): always covered
        if let Some(q) = predictions
            .iter()
            .flatten()
            .find(|q| !(q[0].is_finite() && q[1].is_finite()))
        {
            return Err(SamplingError::bad(
                "predictor",
                format!("{q:?}"),
                "returned a non-finite position",
            ));
        }
        for g in &mut self.groups {
            g.method.advance(now)?;
            g.split.advance(now)?;
        }
        self.current = group;
        let g = &mut self.groups[group];
        if self.base == BaseKind::DMin {
            let d_min = predictions
                .iter()
                .flatten()
                .map(|q| crate::world::distance(robot, *q))
                .fold(f64::INFINITY, f64::min);
            let d_min = if d_min.is_finite() { d_min } else { 0.0 };
            for k in 1..=self.horizon {
                g.method.set_base(0, k, d_min)?;
            }
        }
        let issued = g.method.issue(now)?;
        g.split.issue(now)?;
        Ok(issued.radii[0].clone())
    }

    /// Remembers the predictions made at `now` (in the group of the latest issue) and the
    /// radii the robot planned with, to score them when their times arrive. They should hold
    /// `H` positions per obstacle and `H` radii; [`ConformalLayer::observe`] refuses them
    /// otherwise.
    pub fn remember(&mut self, now: i64, predictions: Vec<Vec<Point2>>, used: Vec<f64>) {
        let h = self.horizon;
        let fault = if used.len() != h || predictions.iter().any(|x| x.len() != h) {
            Some("its predictions and radii must each hold H horizons")
        } else if predictions
            .iter()
            .flatten()
            .any(|q| !(q[0].is_finite() && q[1].is_finite()))
        {
            Some("a predicted position is not finite")
        } else {
            None
        };
        self.pending.push_back(Pending {
            made_at: now,
            predictions,
            used,
            group: self.current,
            fault,
        });
    }

    /// Observes the true obstacle positions at step `now`: scores every remembered prediction
    /// whose target time is `now` and feeds the scores back. Returns `(k, R_k)`.
    ///
    /// # Errors
    /// A truth vector of another length than the predictions', a non-finite position;
    /// remembered predictions or radii that are not `H` long, or a non-finite one.
    pub fn observe(&mut self, now: i64, truth: &[Point2]) -> Result<Vec<(usize, f64)>> {
        if let Some(q) = truth
            .iter()
            .find(|q| !(q[0].is_finite() && q[1].is_finite()))
        {
            return Err(SamplingError::bad(
                "obstacle position",
                format!("{q:?}"),
                "must be finite",
            ));
        }
        let mut scores = Vec::new();
        for p in &self.pending {
            let k = now - p.made_at;
            if k < 1 || k as usize > self.horizon {
                continue;
            }
            let k = k as usize;
            if let Some(fault) = p.fault {
                return Err(SamplingError::bad(
                    "remembered step",
                    p.made_at,
                    format!("{fault} (H = {})", self.horizon),
                ));
            }
            if p.predictions.len() != truth.len() {
                return Err(SamplingError::bad(
                    "obstacles",
                    truth.len(),
                    format!("{} were predicted", p.predictions.len()),
                ));
            }
            let r = score(&p.predictions, truth, k);
            self.used_scored[k - 1] += 1;
            self.used_misses[k - 1] += usize::from(r > p.used[k - 1]);
            scores.push((p.made_at, k, r, p.group));
        }
        for &(made_at, k, r, group) in &scores {
            let g = &mut self.groups[group];
            g.method.record(made_at, k, r)?;
            g.split.record(made_at, k, r)?;
        }
        for g in &mut self.groups {
            g.method.advance(now)?;
            g.split.advance(now)?;
        }
        let h = self.horizon as i64;
        while self.pending.front().is_some_and(|p| p.made_at + h <= now) {
            self.pending.pop_front();
        }
        Ok(scores.into_iter().map(|(_, k, r, _)| (k, r)).collect())
    }

    /// The confidence, under the regions in use (of the group of the latest issue), of a
    /// clearance `d` at horizon `k`:
    /// calibrated, `#{j : R_j(k) <= d} / (n + 1)`; ACP with the calibrated base, the same at
    /// `d / lambda_k` (ACP's region at confidence `c` is `lambda_k` times the calibrated one);
    /// ACP with `d_min`, `c_k` if `d` reaches the issued radius, else 0.
    pub fn confidence(&self, k: usize, d: f64, issued_radius: f64) -> f64 {
        let k = k.clamp(1, self.horizon);
        let group = self.group();
        let cal = |x: f64| {
            group.calibration.confidence(
                k.min(group.calibration.horizons()),
                x,
                ConfidenceForm::FiniteSample,
            )
        };
        match self.mode() {
            CpMode::Calibrated => cal(d),
            CpMode::Adaptive => match self.base {
                BaseKind::Calibrated => {
                    let lambda = group.method.acp_regions()[0][k - 1].lambda();
                    cal(d / lambda)
                }
                BaseKind::DMin => {
                    if d >= issued_radius {
                        self.targets[k - 1].confidence()
                    } else {
                        0.0
                    }
                }
            },
        }
    }

    /// The miscoverage tallies so far (over every group).
    pub fn miscoverage(&self) -> MiscoverageReport {
        let family = |of: fn(&Group) -> &OnlineConformal| {
            let (mut scored, mut misses) = (vec![0; self.horizon], vec![0; self.horizon]);
            for g in &self.groups {
                for (k, x) in of(g).tallies()[0].iter().enumerate() {
                    scored[k] += x.scored;
                    misses[k] += x.misses;
                }
            }
            HorizonMiscoverage::from_counts(scored, misses)
        };
        MiscoverageReport {
            target: self.reference.value(),
            horizon_targets: self.targets.iter().map(|a| a.value()).collect(),
            used: HorizonMiscoverage::from_counts(
                self.used_scored.clone(),
                self.used_misses.clone(),
            ),
            issued: family(|g| &g.method),
            calibrated_only: family(|g| &g.split),
        }
    }
}

/// `max_i | pred_i[k - 1] - truth_i |`.
pub(crate) fn score(predictions: &[Vec<Point2>], truth: &[Point2], k: usize) -> f64 {
    predictions
        .iter()
        .zip(truth)
        .map(|(p, &q)| crate::world::distance(p[k - 1], q))
        .fold(0.0, f64::max)
}
