//! ECP-MPC's egocentric score (Shin, Lee and Yang 2025), for ACP-MPC: a conformal radius per
//! position the robot may take, not one per horizon.
//!
//! The max score of [`crate::CrowdConformal`] is the largest prediction error over every
//! pedestrian, wherever the robot is. The egocentric score measures only what matters at a
//! position `x`: how much closer the pedestrians came to `x` than predicted. For the prediction
//! made at `s` and horizon `h`, with `P` the predicted and `Y` the true positions at `s + h` of
//! the pedestrians predicted at `s` and present at `s + h`, and `d(x, S) = min_{p in S} |x - p|`:
//!
//! ```text
//! E_s(h; x) = max(0, d(x, P) - d(x, Y))        (never above the max score R_s(h))
//! r_t(h; x) = lambda_t(h) * Q_{1 - a}{ E_s(h; x) : the latest W predictions s with s + h <= t }
//! ```
//!
//! `Q` is the split-conformal quantile (rank `ceil((n + 1)(1 - a))`), the largest score while
//! fewer than `ceil(1/a) - 1` are known; a horizon with nothing known extrapolates the longest
//! shorter one linearly, and before any score at all the base is
//! [`PRIOR_SCORE_PER_STEP`]` * h`. A position `x` at horizon `h` keeps the margin when
//! `d(x, pred(h)) >= 0.4 + 1/sqrt 2 + r_t(h; x)`: if `E_t(h; x) <= r_t(h; x)`, every true
//! position at `t + h` is then at least `0.4 + 1/sqrt 2` from `x`.
//!
//! `lambda_t(h)` is the paper's ACP (`lambda <- clip(lambda exp(k (e - a)))`), fed, when the
//! truth of the prediction made at `t` arrives `h` steps later, the score at the position
//! `x_t(h)` the chosen plan had for `h` against the radius issued there:
//! `e = 1{E_t(h; x_t(h)) > r_t(h; x_t(h))}`. Those are also the regions the run tallies: one
//! per planning step and horizon, as for the max score. The warm-up's predictions only fill the
//! windows (no plan, no position).
//!
//! ```
//! use cpnav_crowd::egocentric_score;
//! // predicted 3 m from x, came to 2 m: 1 m closer than predicted
//! assert_eq!(egocentric_score([0.0, 0.0], &[[3.0, 0.0]], &[[0.0, 2.0]]), Some(1.0));
//! // walked away: no score against the robot
//! assert_eq!(egocentric_score([0.0, 0.0], &[[3.0, 0.0]], &[[5.0, 0.0]]), Some(0.0));
//! assert_eq!(egocentric_score([0.0, 0.0], &[], &[]), None);
//! ```

use crate::conformal::{
    MiscoverageReport, PRIOR_SCORE_PER_STEP, RegionTally, Scored, check_horizon, due, matched,
    retire,
};
use crate::crowd::Forecast;
use crate::error::{CrowdError, Result};
use cpnav_conformal::online::{AcpBase, AcpRegion, AcpSettings, OnlineRegion};
use cpnav_conformal::{Miscoverage, Point2};
use std::collections::VecDeque;

/// The window `W` of ECP-MPC's score: the latest predictions whose truth is known.
pub const DEFAULT_EGOCENTRIC_WINDOW: usize = 50;

/// The largest window accepted.
pub const MAX_EGOCENTRIC_WINDOW: usize = 10_000;

/// `d(x, S)`: the distance from `x` to the nearest point of `points` (`+inf` when empty).
pub(crate) fn distance(x: Point2, points: &[Point2]) -> f64 {
    points
        .iter()
        .map(|p| (x[0] - p[0]).powi(2) + (x[1] - p[1]).powi(2))
        .fold(f64::INFINITY, f64::min)
        .sqrt()
}

/// `E(x) = max(0, d(x, predicted) - d(x, truth))` (module docs); `None` with nobody.
pub fn egocentric_score(x: Point2, predicted: &[Point2], truth: &[Point2]) -> Option<f64> {
    if predicted.is_empty() || truth.is_empty() {
        return None;
    }
    Some((distance(x, predicted) - distance(x, truth)).max(0.0))
}

/// The predicted and true positions, at `s + h`, of the pedestrians predicted at `s` and present
/// at `s + h` (`None` with nobody).
pub(crate) fn pairs(
    forecasts: &[Forecast],
    present: &[(i64, Point2)],
    h: usize,
) -> Option<Outcome> {
    let (predicted, truth): (Vec<Point2>, Vec<Point2>) = matched(forecasts, present, h).unzip();
    (!predicted.is_empty()).then_some(Outcome { predicted, truth })
}

/// The predicted and true positions at `s + h` of the pedestrians predicted at `s` and present
/// at `s + h`.
#[derive(Debug, Clone, Default)]
pub(crate) struct Outcome {
    pub(crate) predicted: Vec<Point2>,
    pub(crate) truth: Vec<Point2>,
}

impl Outcome {
    /// `E(x)`, `None` with nobody ([`egocentric_score`]).
    pub(crate) fn score(&self, x: Point2) -> Option<f64> {
        egocentric_score(x, &self.predicted, &self.truth)
    }
}

/// What a planning step chose, for the feedback: the plan's positions at `t + 1..=t + H`, the
/// radii issued there and the radii the plan kept.
#[derive(Debug, Clone, PartialEq)]
pub struct Chosen {
    /// `x_t(h)`, `[h - 1]`.
    pub positions: Vec<Point2>,
    /// `r_t(h; x_t(h))`, `[h - 1]`.
    pub issued: Vec<f64>,
    /// The radii the plan kept there (scaled on a degraded step, 0 on an escape).
    pub used: Vec<f64>,
}

#[derive(Debug)]
struct Pending {
    made_at: i64,
    forecasts: Vec<Forecast>,
    chosen: Option<Chosen>,
}

/// The egocentric conformal state of one run (module docs).
#[derive(Debug)]
pub struct EgocentricConformal {
    target: Miscoverage,
    horizon: usize,
    window: usize,
    regions: Vec<AcpRegion>,
    pending: VecDeque<Pending>,
    /// `[h - 1]`: the latest `window` outcomes of horizon `h`, oldest first.
    known: Vec<VecDeque<Outcome>>,
    issued_scored: Vec<usize>,
    issued_misses: Vec<usize>,
    used_scored: Vec<usize>,
    used_misses: Vec<usize>,
    infinite: Vec<usize>,
    radius_sum: Vec<cpnav_conformal::FiniteSum>,
    radius_count: Vec<usize>,
}

impl EgocentricConformal {
    /// ACP over the egocentric quantile of the latest `window` predictions, per horizon
    /// `1..=horizon` at miscoverage `target` (`acp.base` is ignored: the quantile is the base).
    ///
    /// # Errors
    /// Bad ACP settings, a horizon outside
    /// `1..=`[`MAX_HORIZONS`](cpnav_conformal::online::MAX_HORIZONS), a window outside
    /// `1..=`[`MAX_EGOCENTRIC_WINDOW`].
    pub fn new(
        acp: AcpSettings,
        target: Miscoverage,
        horizon: usize,
        window: usize,
    ) -> Result<Self> {
        check_horizon(horizon)?;
        if !(1..=MAX_EGOCENTRIC_WINDOW).contains(&window) {
            return Err(CrowdError::bad(
                "score-window",
                window,
                format!("must be in 1..={MAX_EGOCENTRIC_WINDOW}"),
            ));
        }
        let settings = AcpSettings {
            base: AcpBase::External,
            ..acp
        };
        let regions = (0..horizon)
            .map(|_| AcpRegion::new(target, settings))
            .collect::<std::result::Result<Vec<_>, _>>()?;
        Ok(EgocentricConformal {
            target,
            horizon,
            window,
            regions,
            pending: VecDeque::new(),
            known: vec![VecDeque::new(); horizon],
            issued_scored: vec![0; horizon],
            issued_misses: vec![0; horizon],
            used_scored: vec![0; horizon],
            used_misses: vec![0; horizon],
            infinite: vec![0; horizon],
            radius_sum: vec![cpnav_conformal::FiniteSum::default(); horizon],
            radius_count: vec![0; horizon],
        })
    }

    /// The horizon `H`.
    pub fn horizon(&self) -> usize {
        self.horizon
    }

    /// `lambda_t(h)`.
    pub fn lambda(&self, h: usize) -> f64 {
        self.regions[h.clamp(1, self.horizon) - 1].lambda()
    }

    /// The quantile of the egocentric scores at `x` of horizon `h` over the window (module
    /// docs), `None` with no outcome known.
    fn quantile(&self, h: usize, x: Point2) -> Option<f64> {
        let known = &self.known[h - 1];
        let mut scores: Vec<f64> = known.iter().filter_map(|o| o.score(x)).collect();
        if scores.is_empty() {
            return None;
        }
        let n = scores.len();
        let rank = self.target.rank(n).clamp(1, n);
        let (_, q, _) = scores.select_nth_unstable_by(rank - 1, f64::total_cmp);
        Some(*q)
    }

    /// The base `Q` at `x` for horizon `h`: the window's quantile, else the longest shorter
    /// horizon's scaled by `h / j`, else the prior (module docs).
    fn base(&self, h: usize, x: Point2) -> f64 {
        for j in (1..=h).rev() {
            if let Some(q) = self.quantile(j, x) {
                return q * h as f64 / j as f64;
            }
        }
        PRIOR_SCORE_PER_STEP * h as f64
    }

    /// `r_t(h; x)` for a horizon `h` in `1..=H` (clamped into it).
    pub fn radius(&self, h: usize, x: Point2) -> f64 {
        let h = h.clamp(1, self.horizon);
        self.regions[h - 1].radius_with(self.base(h, x))
    }

    /// Observes the pedestrians present at step `now`: the outcomes of every remembered
    /// prediction that targets `now` join their horizon's window, and the score at a planning
    /// step's chosen position is fed back against the radius issued there. Returns those scores.
    ///
    /// # Errors
    /// The ACP region's (never for finite scores).
    pub fn observe(&mut self, now: i64, present: &[(i64, Point2)]) -> Result<Vec<Scored>> {
        let mut out = Vec::new();
        for (p, h) in due(&self.pending, |p| p.made_at, now, self.horizon) {
            let Some(outcome) = pairs(&p.forecasts, present, h) else {
                continue;
            };
            if let Some(c) = &p.chosen
                && let Some(score) =
                    egocentric_score(c.positions[h - 1], &outcome.predicted, &outcome.truth)
            {
                let (issued, used) = (c.issued[h - 1], c.used[h - 1]);
                self.issued_scored[h - 1] += 1;
                self.issued_misses[h - 1] += usize::from(score > issued);
                self.used_scored[h - 1] += 1;
                self.used_misses[h - 1] += usize::from(score > used);
                self.regions[h - 1].update(score, issued)?;
                out.push(Scored {
                    made_at: p.made_at,
                    h,
                    score,
                });
            }
            let window = &mut self.known[h - 1];
            window.push_back(outcome);
            while window.len() > self.window {
                window.pop_front();
            }
        }
        retire(&mut self.pending, |p| p.made_at, now, self.horizon);
        Ok(out)
    }

    /// Remembers the forecasts made at `now`, with what the step chose (`None` in the warm-up,
    /// whose outcomes only fill the windows).
    ///
    /// # Errors
    /// A [`Chosen`] without a position, an issued and a used radius for every horizon.
    pub fn remember(
        &mut self,
        now: i64,
        forecasts: Vec<Forecast>,
        chosen: Option<Chosen>,
    ) -> Result<()> {
        if let Some(c) = &chosen {
            let short = [c.positions.len(), c.issued.len(), c.used.len()]
                .into_iter()
                .min()
                .unwrap_or(0);
            if short < self.horizon {
                return Err(CrowdError::bad(
                    "chosen",
                    short,
                    format!(
                        "needs a position, an issued and a used radius for each of the {} horizons",
                        self.horizon
                    ),
                ));
            }
            for (k, &r) in c.issued.iter().enumerate().take(self.horizon) {
                if r.is_finite() {
                    self.radius_sum[k].add(r);
                    self.radius_count[k] += 1;
                } else {
                    self.infinite[k] += 1;
                }
            }
        }
        self.pending.push_back(Pending {
            made_at: now,
            forecasts,
            chosen,
        });
        Ok(())
    }

    /// The miscoverage tallies so far, of the regions at the chosen positions.
    pub fn report(&self) -> MiscoverageReport {
        let issued = RegionTally::of(self.issued_scored.clone(), self.issued_misses.clone());
        let used = RegionTally::of(self.used_scored.clone(), self.used_misses.clone());
        let mean_radius = crate::conformal::mean_radii(&self.radius_sum, &self.radius_count);
        MiscoverageReport::of(
            self.target,
            issued,
            used,
            self.infinite.clone(),
            mean_radius,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::run::acp_settings;

    fn forecast(ped: i64, path: Vec<Point2>) -> Forecast {
        Forecast::of(ped, path)
    }

    proptest::proptest! {
        #[test]
        fn the_score_never_exceeds_the_largest_euclidean_error(
            peds in proptest::collection::vec(((-5.0..5.0f64, -5.0..5.0f64), (-2.0..2.0f64, -2.0..2.0f64)), 1..6),
            x in (-6.0..6.0f64, -6.0..6.0f64),
        ) {
            // triangle inequality: d(x, P) - d(x, Y) <= max_i |p_i - y_i|
            let p: Vec<Point2> = peds.iter().map(|((a, b), _)| [*a, *b]).collect();
            let y: Vec<Point2> = peds.iter().map(|((a, b), (u, v))| [a + u, b + v]).collect();
            let worst = peds.iter().map(|(_, (u, v))| u.hypot(*v)).fold(0.0, f64::max);
            let e = egocentric_score([x.0, x.1], &p, &y).expect("score");
            proptest::prop_assert!((0.0..=worst + 1e-12).contains(&e), "{} {}", e, worst);
        }
    }

    #[test]
    fn the_radius_is_lambda_times_the_window_quantile_at_the_position() {
        let a = Miscoverage::new(0.5).expect("a");
        let mut c = EgocentricConformal::new(acp_settings(0.3), a, 2, 3).expect("state");
        // before any outcome: the prior
        assert_eq!(c.radius(1, [0.0, 0.0]), PRIOR_SCORE_PER_STEP);
        assert_eq!(c.radius(2, [0.0, 0.0]), 2.0 * PRIOR_SCORE_PER_STEP);
        // a pedestrian predicted at (10, 0), truly at (10 - e, 0) a step later: at the origin
        // the score is e, at (20, 0) it is 0 (it came no closer there)
        c.observe(0, &[(1, [10.0, 0.0])]).expect("observe");
        c.remember(0, vec![forecast(1, vec![[10.0, 0.0]])], None)
            .expect("remember");
        for (t, e) in [(1, 2.0), (2, 3.0), (3, 4.0), (4, 5.0)] {
            c.observe(t, &[(1, [10.0 - e, 0.0])]).expect("observe");
            c.remember(t, vec![forecast(1, vec![[10.0, 0.0]])], None)
                .expect("remember");
        }
        // the window keeps the latest three outcomes of h = 1 (scores 3, 4, 5 at the origin);
        // rank ceil(4 * 0.5) = 2 of 3: 4, times lambda = 1
        assert_eq!(c.radius(1, [0.0, 0.0]), 4.0);
        assert_eq!(c.radius(1, [20.0, 0.0]), 0.0);
        // the forecasts are one step long, so h = 2 has no outcome: h = 1's, scaled by 2 / 1
        assert_eq!(c.radius(2, [0.0, 0.0]), 8.0);
        assert_eq!(c.lambda(1), 1.0);
    }

    #[test]
    fn feedback_at_the_chosen_position_moves_lambda_and_the_tallies() {
        let a = Miscoverage::new(0.1).expect("a");
        let mut c = EgocentricConformal::new(acp_settings(0.3), a, 2, 50).expect("state");
        let f = || vec![forecast(1, vec![[4.0, 0.0], [4.0, 0.0]])];
        c.remember(
            0,
            f(),
            Some(Chosen {
                positions: vec![[0.0, 0.0], [0.0, 0.0]],
                issued: vec![0.5, 0.5],
                used: vec![0.25, 0.5],
            }),
        )
        .expect("remember");
        // t = 1: h = 1 truth at (3.6, 0): 0.4 closer, within 0.5 issued, beyond 0.25 used
        let s = c.observe(1, &[(1, [3.6, 0.0])]).expect("observe");
        assert_eq!(s.len(), 1);
        assert!((s[0].score - 0.4).abs() < 1e-12);
        let r = c.report();
        assert_eq!(r.issued.misses, vec![0, 0]);
        assert_eq!(r.used.misses, vec![1, 0]);
        assert!(c.lambda(1) < 1.0);
        // t = 2: h = 2 truth at (1, 0): 3 closer, a miss of the issued region
        c.observe(2, &[(1, [1.0, 0.0])]).expect("observe");
        let r = c.report();
        assert_eq!(r.issued.scored, vec![1, 1]);
        assert_eq!(r.issued.misses, vec![0, 1]);
        assert!((c.lambda(2) - (0.3_f64 * 0.9).exp()).abs() < 1e-12);
        assert_eq!(r.mean_radius, vec![Some(0.5), Some(0.5)]);
        // the pedestrian left: nothing more is scored
        assert!(c.observe(3, &[]).expect("observe").is_empty());
    }

    #[test]
    fn a_choice_without_every_horizon_is_refused() {
        let a = Miscoverage::new(0.1).expect("a");
        let mut c = EgocentricConformal::new(acp_settings(0.3), a, 2, 50).expect("state");
        let short = Chosen {
            positions: vec![[0.0, 0.0]],
            issued: vec![0.5, 0.5],
            used: vec![0.5, 0.5],
        };
        let e = c.remember(0, Vec::new(), Some(short)).expect_err("short");
        assert!(e.to_string().contains("2 horizons"), "{e}");
    }

    #[test]
    fn a_bad_window_is_refused() {
        let a = Miscoverage::new(0.1).expect("a");
        assert!(EgocentricConformal::new(acp_settings(0.3), a, 12, 0).is_err());
        assert!(
            EgocentricConformal::new(acp_settings(0.3), a, 12, MAX_EGOCENTRIC_WINDOW + 1).is_err()
        );
        assert!(EgocentricConformal::new(acp_settings(0.3), a, 0, 50).is_err());
    }

    #[test]
    fn a_horizon_over_the_cap_is_refused_before_allocating() {
        use cpnav_conformal::online::MAX_HORIZONS;
        let a = Miscoverage::new(0.1).expect("a");
        for h in [MAX_HORIZONS + 1, 1 << 40, usize::MAX] {
            let e = EgocentricConformal::new(acp_settings(0.3), a, h, 50).expect_err("cap");
            assert!(e.to_string().contains("horizon"), "{e}");
        }
        assert!(EgocentricConformal::new(acp_settings(0.3), a, MAX_HORIZONS, 1).is_ok());
    }
}
