//! The crowd's conformal state: one online region per horizon at the target miscoverage, on
//! [`cpnav_conformal::online::OnlineConformal`], with scores over a changing set of
//! pedestrians.
//!
//! At step `t` every present pedestrian `i` is forecast `h = 1..=H` steps ahead. When step
//! `t + h` arrives, the score of horizon `h` of the prediction made at `t` is
//!
//! ```text
//! R_t(h) = max { | pred_i(t + h | t) - true_i(t + h) |  :  i predicted at t, present at t + h }
//! ```
//!
//! Pedestrians that left the scene by `t + h` (or are missing from that frame) are left out of
//! the max; a prediction none of whose pedestrians is present at `t + h` has no score for `h`
//! (its region is never scored). A pedestrian who appears after `t` is not in the max (it was
//! not predicted).
//!
//! With [`CrowdConformal::with_first_seen_scale`] the score is the normalized one of
//! [`crate::first_seen`]: the error of a pedestrian forecast standing (seen once) is divided by
//! its scale `rho(h)` before the max, and its region is `rho(h)` times the issued radius.
//!
//! The warm-up's predictions are never issued, so their scores only calibrate (the online
//! layer's rule); from the first planning step on, [`CrowdConformal::issue`] hands out the
//! radii `r_t(h)` and every later score is fed back against the radius issued for it (delayed
//! feedback: the score of horizon `h` arrives `h` steps after its prediction). A radius is
//! infinite while its method has too few scores (split conformal needs
//! `n >= ceil(1/a) - 1`): no motion can be certified past such a horizon.
//!
//! **ACP's base.** With [`AcpBase::External`] (the default method's), the crowd sets ACP's
//! base `b_t(h)` itself before every issue, so that `r_t(h) = lambda_t(h) b_t(h)` is finite from
//! the first score on:
//!
//! ```text
//! b_t(h) = the split-conformal quantile at 1 - a of the scores of horizon h known at t,
//!          or their largest while fewer than ceil(1/a) - 1 are known;
//!          with none known, b_t(j) h / j for the longest horizon j < h with a base,
//!          and PRIOR_SCORE_PER_STEP * h before any score at all
//! ```
//!
//! The realised miscoverage is `#{(t, h) : R_t(h) > u_t(h)} / #{scored (t, h)}` over the regions
//! actually used, pooled over horizons, with `u_t(h)` the radius the step's plan kept (the issued
//! `r_t(h)` at full margin, less on a degraded step); the issued regions are tallied beside it; the run scores every issued region whose truth exists in the
//! tracks, also those whose truth comes after the robot reached the goal.

use crate::crowd::Forecast;
use crate::error::{CrowdError, Result};
use cpnav_conformal::Miscoverage;
use cpnav_conformal::Point2;
use cpnav_conformal::online::{AcpBase, MAX_HORIZONS, Method, OnlineConformal};
use std::collections::VecDeque;

/// `R_t(h)`: the largest error at horizon `h` over the predicted pedestrians present now
/// (`None` if none is).
///
/// # Example
/// ```
/// use cpnav_crowd::{Forecast, ForecastKind, crowd_score};
/// let f = |ped, x: f64| Forecast { ped, observed: [0.0, 0.0], path: vec![[x, 0.0]], kind: ForecastKind::Model };
/// let predicted = [f(1, 1.0), f(2, 5.0)];
/// // ped 2 has left; ped 3 was not predicted
/// assert_eq!(crowd_score(&predicted, &[(1, [1.5, 0.0]), (3, [9.0, 9.0])], 1), Some(0.5));
/// assert_eq!(crowd_score(&predicted, &[(3, [9.0, 9.0])], 1), None);
/// ```
pub fn crowd_score(predicted: &[Forecast], present: &[(i64, Point2)], h: usize) -> Option<f64> {
    normalized_score(predicted, present, h, &[])
}

/// The normalized score of [`crate::first_seen`]: as [`crowd_score`], with the error of a
/// pedestrian forecast standing (seen once, [`ForecastKind::Standing`](crate::ForecastKind))
/// divided by `rho[h - 1]`, its scale at horizon `h` ([`Forecast::region_scale`]; an empty
/// `rho` is the max score). The scale should be finite and `> 0`, as
/// [`CrowdConformal::with_first_seen_scale`] checks: a 0 gives an infinite or NaN score.
///
/// # Example
/// ```
/// use cpnav_crowd::{Forecast, ForecastKind, normalized_score};
/// let f = |ped, kind| Forecast { ped, observed: [0.0, 0.0], path: vec![[0.0, 0.0]], kind };
/// let predicted = [f(1, ForecastKind::Model), f(2, ForecastKind::Standing)];
/// let present = [(1, [0.5, 0.0]), (2, [3.0, 0.0])];
/// // the first-seen pedestrian's 3 m counts as 1 m at scale 3; the other's 0.5 m as itself
/// assert_eq!(normalized_score(&predicted, &present, 1, &[3.0]), Some(1.0));
/// assert_eq!(normalized_score(&predicted, &present, 1, &[12.0]), Some(0.5));
/// ```
pub fn normalized_score(
    predicted: &[Forecast],
    present: &[(i64, Point2)],
    h: usize,
    rho: &[f64],
) -> Option<f64> {
    matched_forecasts(predicted, present, h)
        .map(|(f, p, q)| (p[0] - q[0]).hypot(p[1] - q[1]) / f.region_scale(rho, h))
        .reduce(f64::max)
}

/// Every forecast of a pedestrian predicted and present now, with its position at horizon `h`
/// and the true one now, in the forecasts' order.
pub(crate) fn matched_forecasts<'a>(
    predicted: &'a [Forecast],
    present: &'a [(i64, Point2)],
    h: usize,
) -> impl Iterator<Item = (&'a Forecast, Point2, Point2)> + 'a {
    predicted.iter().filter_map(move |f| {
        let p = f.path.get(h.wrapping_sub(1))?;
        let (_, q) = present.iter().find(|(id, _)| *id == f.ped)?;
        Some((f, *p, *q))
    })
}

/// The forecast position at horizon `h` and the true one now of every pedestrian predicted and
/// present now, in the forecasts' order.
pub(crate) fn matched<'a>(
    predicted: &'a [Forecast],
    present: &'a [(i64, Point2)],
    h: usize,
) -> impl Iterator<Item = (Point2, Point2)> + 'a {
    matched_forecasts(predicted, present, h).map(|(_, p, q)| (p, q))
}

/// The remembered predictions that target `now`, with their horizon `h = now - made_at` in
/// `1..=horizon`.
pub(crate) fn due<T>(
    pending: &VecDeque<T>,
    made_at: impl Fn(&T) -> i64,
    now: i64,
    horizon: usize,
) -> impl Iterator<Item = (&T, usize)> {
    pending.iter().filter_map(move |p| {
        let k = usize::try_from(now - made_at(p)).ok()?;
        (1..=horizon).contains(&k).then_some((p, k))
    })
}

/// Forgets the predictions whose every horizon's truth has come by `now`.
pub(crate) fn retire<T>(
    pending: &mut VecDeque<T>,
    made_at: impl Fn(&T) -> i64,
    now: i64,
    horizon: usize,
) {
    let h = horizon as i64;
    while pending.front().is_some_and(|p| made_at(p) + h <= now) {
        pending.pop_front();
    }
}

/// One delivered score: the prediction's time, the horizon, the score.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Scored {
    /// The step the prediction was made at.
    pub made_at: i64,
    /// The horizon.
    pub h: usize,
    /// `R_t(h)`.
    pub score: f64,
}

/// ACP's external base per step of horizon before any score is known (m): about the 90%
/// score of constant velocity per step of horizon on ZARA (0.26 to 0.30 m; ETH and UNIV 0.44,
/// HOTEL 0.19).
pub const PRIOR_SCORE_PER_STEP: f64 = 0.3;

#[derive(Debug)]
struct Pending {
    made_at: i64,
    forecasts: Vec<Forecast>,
    /// Radii planned with (`None` in the warm-up).
    used: Option<Vec<f64>>,
}

/// Realised miscoverage of a family of regions.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct RegionTally {
    /// Scored regions per horizon.
    pub scored: Vec<usize>,
    /// Misses (`R > r`) per horizon.
    pub misses: Vec<usize>,
    /// Pooled over horizons: `sum misses / sum scored` (`None` before the first score).
    pub realized: Option<f64>,
}

impl RegionTally {
    pub(crate) fn of(scored: Vec<usize>, misses: Vec<usize>) -> Self {
        let (n, m): (usize, usize) = (scored.iter().sum(), misses.iter().sum());
        RegionTally {
            scored,
            misses,
            realized: (n > 0).then(|| m as f64 / n as f64),
        }
    }
}

/// Per horizon, the mean of the finite radii summed in `sums` (`counts` of them), `None`
/// where there was none.
pub(crate) fn mean_radii(
    sums: &[cpnav_conformal::FiniteSum],
    counts: &[usize],
) -> Vec<Option<f64>> {
    sums.iter().zip(counts).map(|(s, &n)| s.mean(n)).collect()
}

/// The miscoverage part of a run's report.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct MiscoverageReport {
    /// The target `a`.
    pub target: f64,
    /// Realised miscoverage of the regions actually used, pooled over horizons: each score
    /// against the radius the step's plan kept for it (the issued one at full margin, the
    /// shrunk one on a degraded step, 0 on an escape or stuck step and on a baseline step whose
    /// post-hoc check failed). `None` if no used region was scored.
    pub realized: Option<f64>,
    /// The issued regions per horizon (what the online method hands out).
    pub issued: RegionTally,
    /// The regions actually used per horizon (`realized` is theirs).
    pub used: RegionTally,
    /// Issued radii that were infinite (too few scores yet), per horizon.
    pub infinite: Vec<usize>,
    /// Mean finite issued radius per horizon (m).
    pub mean_radius: Vec<Option<f64>>,
}

impl MiscoverageReport {
    /// The report of these tallies: `realized` is the used regions'.
    pub(crate) fn of(
        target: Miscoverage,
        issued: RegionTally,
        used: RegionTally,
        infinite: Vec<usize>,
        mean_radius: Vec<Option<f64>>,
    ) -> Self {
        MiscoverageReport {
            target: target.value(),
            realized: used.realized,
            issued,
            used,
            infinite,
            mean_radius,
        }
    }
}

/// The conformal state of one run (see the module docs).
#[derive(Debug)]
pub struct CrowdConformal {
    layer: OnlineConformal,
    method: Method,
    target: Miscoverage,
    horizon: usize,
    pending: VecDeque<Pending>,
    used_scored: Vec<usize>,
    used_misses: Vec<usize>,
    /// The known scores per horizon, sorted (for the external ACP base).
    known: Vec<Vec<f64>>,
    external: bool,
    /// The normalized score's `rho(h)`, `[h - 1]` (empty: the max score).
    first_seen: Vec<f64>,
}

/// Refuses a horizon outside `1..=`[`MAX_HORIZONS`] (the online layer's cap), for the states
/// beside [`CrowdConformal`] that allocate their per-horizon state up front (egocentric,
/// ECP-MPC).
pub(crate) fn check_horizon(horizon: usize) -> Result<()> {
    if !(1..=MAX_HORIZONS).contains(&horizon) {
        return Err(CrowdError::bad(
            "horizon",
            horizon,
            format!("must be in 1..={MAX_HORIZONS}"),
        ));
    }
    Ok(())
}

impl CrowdConformal {
    /// One region per horizon `1..=horizon` at miscoverage `target`.
    ///
    /// # Errors
    /// Bad method parameters (step sizes, bounds, gate settings), a zero horizon.
    pub fn new(method: Method, target: Miscoverage, horizon: usize) -> Result<Self> {
        let layer = OnlineConformal::new(method, &[target], horizon, 1)?;
        let external = match method {
            Method::Acp(s) => s.base == AcpBase::External,
            Method::Gate { acp, .. } => acp.base == AcpBase::External,
            _ => false,
        };
        Ok(CrowdConformal {
            layer,
            method,
            target,
            horizon,
            pending: VecDeque::new(),
            used_scored: vec![0; horizon],
            used_misses: vec![0; horizon],
            known: vec![Vec::new(); horizon],
            external,
            first_seen: Vec::new(),
        })
    }

    /// The same regions on the normalized score ([`crate::first_seen`]): a pedestrian forecast
    /// standing has its error divided by `scale[h - 1]`, and its region is `scale[h - 1]`
    /// times the issued radius.
    ///
    /// # Errors
    /// [`CrowdError::BadParameter`] naming `first-seen scale` for a scale without one finite
    /// value `> 0` per horizon.
    pub fn with_first_seen_scale(mut self, scale: &[f64]) -> Result<Self> {
        crate::first_seen::check_scale(scale, self.horizon)?;
        self.first_seen = scale.to_vec();
        Ok(self)
    }

    /// The scale of a first-seen pedestrian's region, `[h - 1]` (empty on the max score).
    pub fn first_seen_scale(&self) -> &[f64] {
        &self.first_seen
    }

    /// The external ACP base `b_t(h)`, `[h - 1]`, from the scores known now (module docs).
    pub fn external_base(&self) -> Vec<f64> {
        let mut out = Vec::with_capacity(self.horizon);
        let mut last: Option<(usize, f64)> = None;
        for (k, scores) in self.known.iter().enumerate() {
            let h = k + 1;
            let b = if scores.is_empty() {
                match last {
                    Some((j, bj)) => bj * h as f64 / j as f64,
                    None => PRIOR_SCORE_PER_STEP * h as f64,
                }
            } else {
                let rank = self.target.rank(scores.len());
                scores[rank.min(scores.len()).max(1) - 1]
            };
            if !scores.is_empty() {
                last = Some((h, b));
            }
            out.push(b);
        }
        out
    }

    /// The method.
    pub fn method(&self) -> Method {
        self.method
    }

    /// The horizon `H`.
    pub fn horizon(&self) -> usize {
        self.horizon
    }

    /// Observes the pedestrians present at step `now`: scores every remembered prediction
    /// that targets `now`, feeds the scores back and moves the clock. Returns the scores.
    ///
    /// # Errors
    /// The online layer's (a clock that goes back).
    pub fn observe(&mut self, now: i64, present: &[(i64, Point2)]) -> Result<Vec<Scored>> {
        self.layer.advance(now)?;
        let mut out = Vec::new();
        for (p, h) in due(&self.pending, |p| p.made_at, now, self.horizon) {
            let Some(score) = normalized_score(&p.forecasts, present, h, &self.first_seen) else {
                continue;
            };
            if let Some(used) = &p.used {
                // `remember` takes any vector: one radius per horizon is what it needs
                let Some(&u) = used.get(h - 1) else {
                    return Err(CrowdError::bad(
                        "used radii",
                        used.len(),
                        format!(
                            "the step made at {} must hold {} radii",
                            p.made_at, self.horizon
                        ),
                    ));
                };
                self.used_scored[h - 1] += 1;
                self.used_misses[h - 1] += usize::from(score > u);
            }
            out.push(Scored {
                made_at: p.made_at,
                h,
                score,
            });
        }
        for s in &out {
            self.layer.record(s.made_at, s.h, s.score)?;
            let known = &mut self.known[s.h - 1];
            let at = known.partition_point(|&x| x <= s.score);
            known.insert(at, s.score);
        }
        retire(&mut self.pending, |p| p.made_at, now, self.horizon);
        Ok(out)
    }

    /// Issues the radii `r_now(h)`, `h = 1..=H`, for the prediction made at `now` (after
    /// [`observe`](Self::observe) of `now`).
    ///
    /// # Errors
    /// The online layer's (a time before the clock or not after the last issue).
    pub fn issue(&mut self, now: i64) -> Result<Vec<f64>> {
        if self.external {
            for (k, b) in self.external_base().into_iter().enumerate() {
                self.layer.set_base(0, k + 1, b)?;
            }
        }
        let issued = self.layer.issue(now)?;
        Ok(issued.radii.into_iter().next().unwrap_or_default())
    }

    /// Remembers the forecasts made at `now` to score them later, with the radii planned with
    /// (`None` for a warm-up prediction, which only calibrates).
    pub fn remember(&mut self, now: i64, forecasts: Vec<Forecast>, used: Option<Vec<f64>>) {
        self.pending.push_back(Pending {
            made_at: now,
            forecasts,
            used,
        });
    }

    /// Whether the regions in use are ACP's (method `acp`, or `gate` after it rejected).
    pub fn adaptive(&self) -> bool {
        self.layer.adaptive()
    }

    /// The gate's state (method `gate` only).
    pub fn gate_state(&self) -> Option<cpnav_conformal::online::GateState> {
        self.layer.gate_state()
    }

    /// The miscoverage tallies so far.
    pub fn report(&self) -> MiscoverageReport {
        let t = &self.layer.tallies()[0];
        let issued = RegionTally::of(
            t.iter().map(|x| x.scored).collect(),
            t.iter().map(|x| x.misses).collect(),
        );
        let used = RegionTally::of(self.used_scored.clone(), self.used_misses.clone());
        MiscoverageReport::of(
            self.target,
            issued,
            used,
            t.iter().map(|x| x.infinite).collect(),
            t.iter().map(|x| x.mean_radius()).collect(),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::crowd::ForecastKind;

    fn forecast(ped: i64, path: Vec<Point2>) -> Forecast {
        Forecast {
            ped,
            observed: [0.0, 0.0],
            path,
            kind: ForecastKind::Model,
        }
    }

    #[test]
    fn radii_used_of_the_wrong_length_are_an_error_not_a_panic() {
        let a = Miscoverage::new(0.5).expect("a");
        let mut c = CrowdConformal::new(Method::Split, a, 2).expect("layer");
        c.observe(0, &[(1, [0.0, 0.0])]).expect("observe");
        c.remember(0, vec![forecast(1, vec![[0.0, 0.0]; 2])], Some(vec![]));
        let e = c.observe(1, &[(1, [0.5, 0.0])]).unwrap_err().to_string();
        assert!(e.contains("must hold 2 radii"), "{e}");
    }

    #[test]
    fn warmup_scores_calibrate_and_issued_ones_are_scored_once_their_truth_exists() {
        let a = Miscoverage::new(0.5).expect("a");
        let mut c = CrowdConformal::new(Method::Split, a, 2).expect("layer");
        // warm-up: t = 0..3, errors 1.0 at both horizons
        for t in 0..4 {
            c.observe(t, &[(1, [1.0, 0.0])]).expect("observe");
            c.remember(t, vec![forecast(1, vec![[0.0, 0.0]; 2])], None);
        }
        c.observe(4, &[(1, [1.0, 0.0])]).expect("observe");
        let r = c.issue(4).expect("issue");
        assert_eq!(r, vec![1.0, 1.0]); // split quantile of the warm-up scores
        c.remember(4, vec![forecast(1, vec![[0.0, 0.0], [0.0, 0.0]])], Some(r));
        let s = c.observe(5, &[(1, [2.0, 0.0])]).expect("observe");
        // the t = 4 prediction's h = 1 score (2.0) misses; warm-up scores arrive too
        assert!(s.contains(&Scored {
            made_at: 4,
            h: 1,
            score: 2.0
        }));
        let rep = c.report();
        assert_eq!(rep.issued.scored, vec![1, 0]);
        assert_eq!(rep.issued.misses, vec![1, 0]);
        assert_eq!(rep.used.misses, vec![1, 0]);
        // the pedestrian has left at t = 6: no score for h = 2
        let s = c.observe(6, &[(7, [0.0, 0.0])]).expect("observe");
        assert!(s.is_empty());
        assert_eq!(c.report().realized, Some(1.0));
    }
}
