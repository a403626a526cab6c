//! ECP-MPC (Shin, Lee and Yang 2025) as its public evaluation runs it, rebuilt in cpnav's
//! harness as a reference controller, so that cpnav's planners compare with it on the same runs
//! (same tracks, forecasts, robot and counts), scene by scene, instead of against published
//! ranges over scenes.
//!
//! **Candidates.** `9^3 = 729` command sequences: the unicycle's `(v, w)` in
//! `{-0.8, 0, 0.8} x {-0.7, 0, 0.7}`, held for [`EcpSettings::segment`] = 4 steps, three times
//! over the 12-step horizon, integrated exactly (as the harness's robot moves).
//!
//! **Regions.** The egocentric score of [`crate::egocentric_score`],
//! `E_s(h; x) = max(0, d(x, pred_s(h)) - d(x, true_{s+h}))`, is evaluated at every candidate's
//! position `x^J_h` against the latest `b` predictions of horizon `h` whose truth is known, with
//! `b = min(n - H, W)` for the `n` observations made so far (`W` = [`EcpSettings::window`] =
//! 15; a prediction whose pedestrians all left scores 0). Each candidate `J` and horizon `h`
//! has its own ACI level `a^J_t(h)` (Gibbs and Candes 2021):
//!
//! ```text
//! q^J_t(h) = Q_{1 - a^J_t(h)}{ E_s(h; x^J_h) }        linear interpolation at (b - 1)(1 - a^J_t(h))
//!          = 0.2 h m   when a^J_t(h) <= 0 (the published code's stand-in for an infinite quantile)
//!          = 0         when a^J_t(h) >= 1
//!          = 0.6 h m   while n <= H (no window yet)
//! a^J_{t+1}(h) = a^J_t(h) + g (a - 1{E_{t-h}(h; x^J_{h|t-h}) > q^J_{t-h}(h)})    g = 0.02
//! ```
//!
//! fed, for every candidate, the score at the position that candidate had `h` steps ago
//! against the quantile issued for it then (the egocentric score exists at every position, not
//! only the executed one).
//!
//! **Choice.** A candidate is safe when every step `h = 1..=12` keeps
//! `d(x^J_h, pred_t(h)) >= 0.4 + 1/sqrt 2 + q^J_t(h)`; among the safe ones the robot takes the
//! least `sum_{k<12} |x_k - g|^2 + 0.001 sum_k (v_k^2 + w_k^2) + 10 |x_12 - g|^2` (ties: the
//! first) and executes its first command. No safe candidate: the robot stands still
//! ([`Guarantee::Stuck`], counted infeasible). Nothing is random.
//!
//! The run tallies the regions at the executed sequence's positions, as for ACP-MPC with the
//! egocentric score (on a stand-still step, the standing sequence's, with no margin kept);
//! [`EcpMpc::candidate_miscoverage`] is the rate the published figure counts, the mean miss
//! over every candidate and horizon scored, but not the figure itself: the published code
//! (`ecp/sim_ecp_mpc.py`) averages the misses per simulation step, counting zeros for the
//! warm-up, its first two planning steps and the horizons not yet known, over every step up
//! to the cap whether or not the goal was reached, which dilutes a steady miss rate `m` to
//! about `0.78 m` on a 100-step run (`0.93 m` on UNIV's 300).
//!
//! What is not ECP-MPC's evaluation: the harness's clock and collision check (the end of each
//! step; the published loop checks the position at the start of steps 15 to exit - 1), exact
//! arcs instead of Euler steps, and the harness's forecasts (the published figures use
//! Trajectron++ on every scene).

use crate::conformal::{MiscoverageReport, RegionTally, Scored, due, retire};
use crate::crowd::Forecast;
use crate::egocentric::{Outcome, distance, pairs};
use crate::error::{CrowdError, Result};
use crate::planner::CrowdPlan;
use crate::protocol::{COLLISION_DISTANCE, MAX_SPEED, MAX_TURN_RATE, Pose, STEP_SECONDS};
use crate::robot::{Command, integrate_unicycle};
use cpnav_conformal::{Miscoverage, Point2};
use cpnav_sampling::Guarantee;
use std::collections::VecDeque;

/// ACI's step `g` of ECP-MPC's published evaluation.
pub const ECP_STEP: f64 = 0.02;

/// The window `W` of ECP-MPC's published evaluation (its calibration set size).
pub const ECP_WINDOW: usize = 15;

/// Steps each command of a candidate is held.
pub const ECP_SEGMENT: usize = 4;

/// The radius per step while no window exists yet (`1.5 * 0.4` m).
pub const ECP_PRIOR_PER_STEP: f64 = 1.5 * STEP_SECONDS;

/// The radius per step that stands in for an infinite quantile (`0.5 * 0.4` m).
pub const ECP_INFINITE_PER_STEP: f64 = 0.5 * STEP_SECONDS;

/// ECP-MPC's settings (module docs).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct EcpSettings {
    /// ACI's step `g`.
    pub step: f64,
    /// The window `W`.
    pub window: usize,
    /// Steps each command is held.
    pub segment: usize,
}

impl Default for EcpSettings {
    /// The published evaluation's: [`ECP_STEP`], [`ECP_WINDOW`], [`ECP_SEGMENT`].
    fn default() -> Self {
        EcpSettings {
            step: ECP_STEP,
            window: ECP_WINDOW,
            segment: ECP_SEGMENT,
        }
    }
}

/// One candidate: its command at every step and its positions at steps `1..=H`.
#[derive(Debug, Clone)]
struct Candidate {
    commands: Vec<Command>,
    positions: Vec<Point2>,
}

/// The 9 commands of a segment: `v` and `w` each at its minimum, 0 and its maximum.
fn segment_commands() -> [Command; 9] {
    let levels = |m: f64| [-m, 0.0, m];
    let mut out = [Command::default(); 9];
    for (i, w) in levels(MAX_TURN_RATE).into_iter().enumerate() {
        for (j, v) in levels(MAX_SPEED).into_iter().enumerate() {
            out[3 * i + j] = Command {
                linear: v,
                angular: w,
            };
        }
    }
    out
}

/// Every candidate from `pose` (module docs), the first segment most significant.
fn candidates(pose: Pose, horizon: usize, segment: usize) -> Vec<Candidate> {
    let segments = horizon.div_ceil(segment);
    let commands = segment_commands();
    let count = commands.len().pow(segments as u32);
    (0..count)
        .map(|mut index| {
            let mut digits = vec![0usize; segments];
            for d in digits.iter_mut().rev() {
                *d = index % commands.len();
                index /= commands.len();
            }
            let cmds: Vec<Command> = (0..horizon)
                .map(|k| commands[digits[k / segment]])
                .collect();
            let mut p = pose;
            let positions = cmds
                .iter()
                .map(|c| {
                    p = integrate_unicycle(p, *c, STEP_SECONDS);
                    p.position()
                })
                .collect();
            Candidate {
                commands: cmds,
                positions,
            }
        })
        .collect()
}

/// One step of ECP-MPC's planner: the plan and what it issued.
#[derive(Debug, Clone)]
struct EcpStep {
    plan: CrowdPlan,
    issue: Issue,
}

/// ECP-MPC's choice (module docs) with the radius `radius(j, h, x)` of candidate `j` at
/// horizon `h` and position `x`.
fn plan_ecp_step(
    pose: Pose,
    goal: Point2,
    forecasts: &[Forecast],
    h: usize,
    segment: usize,
    radius: &dyn Fn(usize, usize, Point2) -> f64,
) -> EcpStep {
    let cands = candidates(pose, h, segment);
    let at = Forecast::per_step(forecasts, h);
    let mut positions = Vec::with_capacity(cands.len() * h);
    let mut quantiles = Vec::with_capacity(cands.len() * h);
    let mut best: Option<(f64, usize)> = None;
    let start = pose.position();
    let d2 = |x: Point2| (x[0] - goal[0]).powi(2) + (x[1] - goal[1]).powi(2);
    for (j, c) in cands.iter().enumerate() {
        let mut safe = true;
        for (k, x) in c.positions.iter().enumerate() {
            let q = radius(j, k + 1, *x);
            positions.push(*x);
            quantiles.push(q);
            safe &= distance(*x, &at[k]) >= COLLISION_DISTANCE + q;
        }
        if safe {
            let intermediate: f64 = std::iter::once(start)
                .chain(c.positions[..h - 1].iter().copied())
                .map(d2)
                .sum();
            let control: f64 = c
                .commands
                .iter()
                .map(|u| u.linear.powi(2) + u.angular.powi(2))
                .sum();
            let cost = intermediate + 0.001 * control + 10.0 * d2(c.positions[h - 1]);
            if best.is_none_or(|(b, _)| cost < b) {
                best = Some((cost, j));
            }
        }
    }
    let standing = cands
        .iter()
        .position(|c| c.commands.iter().all(|u| *u == Command::default()))
        .unwrap_or(0);
    let (executed, feasible) = match best {
        Some((_, j)) => (j, true),
        None => (standing, false),
    };
    let issued: Vec<f64> = quantiles[executed * h..(executed + 1) * h].to_vec();
    let chosen = &cands[executed];
    let plan = CrowdPlan {
        positions: std::iter::once(start)
            .chain(chosen.positions.iter().copied())
            .collect(),
        guarantee: if feasible {
            Guarantee::Full
        } else {
            Guarantee::Stuck
        },
        used: if feasible {
            issued.clone()
        } else {
            vec![0.0; h]
        },
        certified: Some(if feasible { h } else { 0 }),
        effort: cands.len() as u64,
        command: Some(chosen.commands[0]),
    };
    EcpStep {
        plan,
        issue: Issue {
            positions,
            quantiles,
            executed,
            feasible,
        },
    }
}

/// What a planning step issued: every candidate's positions and quantiles, `[j * H + h - 1]`,
/// and the sequence executed.
#[derive(Debug, Clone)]
struct Issue {
    positions: Vec<Point2>,
    quantiles: Vec<f64>,
    executed: usize,
    feasible: bool,
}

#[derive(Debug)]
struct Pending {
    made_at: i64,
    forecasts: Vec<Forecast>,
    issue: Option<Issue>,
}

/// `Q_level` of `scores` by linear interpolation at `(n - 1) level` (ascending; `n >= 1`).
fn interpolated(scores: &mut [f64], level: f64) -> f64 {
    scores.sort_unstable_by(f64::total_cmp);
    let at = (scores.len() - 1) as f64 * level.clamp(0.0, 1.0);
    let (lo, hi) = (at.floor() as usize, at.ceil() as usize);
    scores[lo] + (at - at.floor()) * (scores[hi] - scores[lo])
}

/// ECP-MPC's state over one run (module docs).
#[derive(Debug)]
pub struct EcpMpc {
    target: Miscoverage,
    horizon: usize,
    settings: EcpSettings,
    /// `a^J_t(h)`, `[j * H + h - 1]`.
    alpha: Vec<f64>,
    pending: VecDeque<Pending>,
    /// `[h - 1]`: the latest `W` outcomes of horizon `h`, oldest first.
    known: Vec<VecDeque<Outcome>>,
    observed: usize,
    staged: Option<Issue>,
    issued_scored: Vec<usize>,
    issued_misses: Vec<usize>,
    used_misses: Vec<usize>,
    radius_sum: Vec<cpnav_conformal::FiniteSum>,
    /// Per horizon, the finite quantiles in `radius_sum` (the sum skips an infinite one).
    radius_count: Vec<usize>,
    planned: usize,
    candidate_scored: usize,
    candidate_misses: usize,
}

impl EcpMpc {
    /// The state at miscoverage `target` over `horizon` steps.
    ///
    /// # Errors
    /// A horizon outside `1..=`[`MAX_HORIZONS`](cpnav_conformal::online::MAX_HORIZONS), a step
    /// outside `(0, 1]`, a window outside `1..=10000`, a segment outside `1..=horizon` or one
    /// that makes more than 9^4 candidates.
    pub fn new(settings: EcpSettings, target: Miscoverage, horizon: usize) -> Result<Self> {
        crate::conformal::check_horizon(horizon)?;
        if !(settings.step > 0.0 && settings.step <= 1.0) {
            return Err(CrowdError::bad(
                "ecp-step",
                settings.step,
                "must be in (0, 1]",
            ));
        }
        if !(1..=crate::MAX_EGOCENTRIC_WINDOW).contains(&settings.window) {
            return Err(CrowdError::bad(
                "score-window",
                settings.window,
                format!("must be in 1..={}", crate::MAX_EGOCENTRIC_WINDOW),
            ));
        }
        if !(1..=horizon).contains(&settings.segment) || horizon.div_ceil(settings.segment) > 4 {
            return Err(CrowdError::bad(
                "ecp-segment",
                settings.segment,
                format!("must be in 1..={horizon} with at most 4 segments"),
            ));
        }
        let n = 9usize.pow(horizon.div_ceil(settings.segment) as u32);
        Ok(EcpMpc {
            target,
            horizon,
            settings,
            alpha: vec![target.value(); n * horizon],
            pending: VecDeque::new(),
            known: vec![VecDeque::new(); horizon],
            observed: 0,
            staged: None,
            issued_scored: vec![0; horizon],
            issued_misses: vec![0; horizon],
            used_misses: vec![0; horizon],
            radius_sum: vec![cpnav_conformal::FiniteSum::default(); horizon],
            radius_count: vec![0; horizon],
            planned: 0,
            candidate_scored: 0,
            candidate_misses: 0,
        })
    }

    /// The settings.
    pub fn settings(&self) -> EcpSettings {
        self.settings
    }

    /// `a^J_t(h)` of candidate `j` (`0..729`) at horizon `h` (`1..=H`).
    pub fn alpha(&self, j: usize, h: usize) -> Option<f64> {
        (1..=self.horizon)
            .contains(&h)
            .then(|| self.alpha.get(j * self.horizon + h - 1).copied())
            .flatten()
    }

    /// The mean miss over every candidate and horizon scored so far (`None` before any): the
    /// rate the published figure counts, but not the figure itself. The published code
    /// (`ecp/sim_ecp_mpc.py`) averages the misses per simulation step, counting zeros for the
    /// warm-up, its first two planning steps and the horizons not yet known, over every step
    /// up to the cap whether or not the goal was reached, which dilutes a steady miss rate `m`
    /// to about `0.78 m` on a 100-step run (`0.93 m` on UNIV's 300).
    pub fn candidate_miscoverage(&self) -> Option<f64> {
        (self.candidate_scored > 0)
            .then(|| self.candidate_misses as f64 / self.candidate_scored as f64)
    }

    /// Observes the pedestrians present at step `now`: every candidate of the planning step
    /// `h` steps ago is scored at its position for `h` against its quantile, and its level
    /// moves (not when nobody is present, as in the published code); the outcome joins horizon
    /// `h`'s window. Returns the executed sequence's scores.
    ///
    /// # Errors
    /// Never at present (a `Result` like the other regions' `observe`).
    pub fn observe(&mut self, now: i64, present: &[(i64, Point2)]) -> Result<Vec<Scored>> {
        self.observed += 1;
        let a = self.target.value();
        let mut out = Vec::new();
        for (p, h) in due(&self.pending, |p| p.made_at, now, self.horizon) {
            // nobody predicted and present: an empty outcome, every position scoring 0
            let outcome = pairs(&p.forecasts, present, h).unwrap_or_default();
            if let Some(issue) = &p.issue {
                let n = issue.quantiles.len() / self.horizon;
                for j in 0..n {
                    let k = j * self.horizon + h - 1;
                    let e = outcome.score(issue.positions[k]).unwrap_or(0.0);
                    let miss = e > issue.quantiles[k];
                    // with nobody present the published code returns zero errors before it
                    // updates anything: no level moves (every one rose by g a a step here,
                    // 0.044 at h = 1 over ETH's empty first 23 planning steps from sample 300)
                    if !present.is_empty() {
                        self.alpha[k] += self.settings.step * (a - f64::from(u8::from(miss)));
                    }
                    self.candidate_scored += 1;
                    self.candidate_misses += usize::from(miss);
                    // the executed sequence's regions, scored when someone was predicted and
                    // present (as the other scores'); the candidates' count keeps every one
                    if j == issue.executed && !outcome.predicted.is_empty() {
                        self.issued_scored[h - 1] += 1;
                        self.issued_misses[h - 1] += usize::from(miss);
                        let used = if issue.feasible {
                            issue.quantiles[k]
                        } else {
                            0.0
                        };
                        self.used_misses[h - 1] += usize::from(e > used);
                        out.push(Scored {
                            made_at: p.made_at,
                            h,
                            score: e,
                        });
                    }
                }
            }
            let window = &mut self.known[h - 1];
            window.push_back(outcome);
            while window.len() > self.settings.window {
                window.pop_front();
            }
        }
        retire(&mut self.pending, |p| p.made_at, now, self.horizon);
        Ok(out)
    }

    /// `q^J_t(h)` at `x` with level `1 - alpha` (module docs).
    fn quantile(&self, h: usize, x: Point2, alpha: f64) -> f64 {
        if self.observed <= self.horizon {
            return ECP_PRIOR_PER_STEP * h as f64;
        }
        if alpha <= 0.0 {
            return ECP_INFINITE_PER_STEP * h as f64;
        }
        if alpha >= 1.0 {
            return 0.0;
        }
        let b = (self.observed - self.horizon).min(self.settings.window);
        let known = &self.known[h - 1];
        let mut scores: Vec<f64> = known
            .iter()
            .skip(known.len().saturating_sub(b))
            .map(|o| o.score(x).unwrap_or(0.0))
            .collect();
        if scores.is_empty() {
            return ECP_PRIOR_PER_STEP * h as f64;
        }
        interpolated(&mut scores, 1.0 - alpha)
    }

    /// Plans one step from `pose` towards `goal` against `forecasts` (module docs); returns the
    /// plan and the quantiles issued at the executed sequence's positions. The issue is kept
    /// for [`EcpMpc::remember`].
    pub fn plan(
        &mut self,
        pose: Pose,
        goal: Point2,
        forecasts: &[Forecast],
    ) -> (CrowdPlan, Vec<f64>) {
        let h = self.horizon;
        let step = plan_ecp_step(
            pose,
            goal,
            forecasts,
            h,
            self.settings.segment,
            &|j, k, x| self.quantile(k, x, self.alpha[j * h + k - 1]),
        );
        let issued = step.issue.quantiles[step.issue.executed * h..][..h].to_vec();
        for (k, q) in issued.iter().enumerate() {
            if q.is_finite() {
                self.radius_sum[k].add(*q);
                self.radius_count[k] += 1;
            }
        }
        self.planned += 1;
        self.staged = Some(step.issue);
        (step.plan, issued)
    }

    /// Remembers the forecasts made at `now`, with the issue of the plan made from them
    /// (`planned`; in the warm-up there is none and the outcomes only fill the windows).
    pub fn remember(&mut self, now: i64, forecasts: Vec<Forecast>, planned: bool) {
        let issue = if planned { self.staged.take() } else { None };
        self.pending.push_back(Pending {
            made_at: now,
            forecasts,
            issue,
        });
    }

    /// The miscoverage tallies so far, of the regions at the executed sequences' positions.
    pub fn report(&self) -> MiscoverageReport {
        let issued = RegionTally::of(self.issued_scored.clone(), self.issued_misses.clone());
        let used = RegionTally::of(self.issued_scored.clone(), self.used_misses.clone());
        let mean_radius = crate::conformal::mean_radii(&self.radius_sum, &self.radius_count);
        // an infinite quantile (scores past f64::MAX) is counted apart, not averaged as none
        let infinite = self
            .radius_count
            .iter()
            .map(|&n| self.planned - n)
            .collect();
        MiscoverageReport::of(self.target, issued, used, infinite, mean_radius)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn forecast(ped: i64, path: Vec<Point2>) -> Forecast {
        Forecast::of(ped, path)
    }

    const ORIGIN: Pose = Pose {
        x: 0.0,
        y: 0.0,
        heading: 0.0,
    };

    #[test]
    fn there_are_729_candidates_with_standing_still_and_full_speed_ahead_among_them() {
        let c = candidates(ORIGIN, 12, 4);
        assert_eq!(c.len(), 729);
        assert!(
            c.iter()
                .all(|c| c.commands.len() == 12 && c.positions.len() == 12)
        );
        // v = 0 throughout turns in place: 27 sequences stay at the origin, one of them still
        let still = c
            .iter()
            .filter(|c| c.positions.iter().all(|x| *x == [0.0, 0.0]))
            .count();
        assert_eq!(still, 27);
        let idle = c
            .iter()
            .filter(|c| c.commands.iter().all(|u| *u == Command::default()))
            .count();
        assert_eq!(idle, 1);
        // v = 0.8, w = 0 throughout: 0.32 m a step along x
        let ahead = c
            .iter()
            .find(|c| {
                c.commands
                    .iter()
                    .all(|u| u.linear == 0.8 && u.angular == 0.0)
            })
            .expect("full speed ahead");
        for (k, x) in ahead.positions.iter().enumerate() {
            assert!((x[0] - 0.32 * (k + 1) as f64).abs() < 1e-12 && x[1].abs() < 1e-12);
        }
        // each segment holds its command for 4 steps
        for c in &c {
            for k in 0..12 {
                assert_eq!(c.commands[k], c.commands[4 * (k / 4)]);
            }
        }
    }

    #[test]
    fn the_quantile_interpolates_between_order_statistics() {
        // numpy's default linear rule: position (n - 1) * level of the sorted scores
        assert_eq!(interpolated(&mut [4.0, 1.0, 3.0, 2.0], 0.5), 2.5);
        let mut fifteen: Vec<f64> = (1..=15).rev().map(f64::from).collect();
        assert!((interpolated(&mut fifteen, 0.9) - 13.6).abs() < 1e-12);
        assert_eq!(interpolated(&mut [5.0, 7.0], 1.0), 7.0);
        assert_eq!(interpolated(&mut [5.0, 7.0], 0.0), 5.0);
        assert_eq!(interpolated(&mut [3.0], 0.9), 3.0);
    }

    /// A state over horizon 1 with one command per segment (9 candidates) whose window holds
    /// one pedestrian predicted at (10, 0) and found at each of `truths` a step later.
    fn state_at(truths: &[Point2]) -> EcpMpc {
        let settings = EcpSettings {
            step: 0.1,
            window: 15,
            segment: 1,
        };
        let mut s = EcpMpc::new(settings, Miscoverage::new(0.1).expect("a"), 1).expect("state");
        s.observe(0, &[(1, [10.0, 0.0])]).expect("observe");
        s.remember(0, vec![forecast(1, vec![[10.0, 0.0]])], false);
        for (t, y) in truths.iter().enumerate() {
            let t = t as i64 + 1;
            s.observe(t, &[(1, *y)]).expect("observe");
            s.remember(t, vec![forecast(1, vec![[10.0, 0.0]])], false);
        }
        s
    }

    /// [`state_at`] with the pedestrian found `e` closer to the origin, for each of `errors`.
    fn state_with(errors: &[f64]) -> EcpMpc {
        let truths: Vec<Point2> = errors.iter().map(|e| [10.0 - e, 0.0]).collect();
        state_at(&truths)
    }

    #[test]
    fn the_radius_follows_the_published_rules() {
        let s = state_with(&[1.0, 2.0, 3.0, 4.0]);
        // 5 observations over horizon 1: b = min(5 - 1, 15) = 4 outcomes known
        assert_eq!(s.quantile(1, [0.0, 0.0], 0.5), 2.5);
        // level 1 - a = 0.9 of [1, 2, 3, 4]: 3.7
        assert!((s.quantile(1, [0.0, 0.0], 0.1) - 3.7).abs() < 1e-12);
        // a <= 0: the stand-in for an infinite quantile; a >= 1: 0
        assert_eq!(s.quantile(1, [0.0, 0.0], 0.0), ECP_INFINITE_PER_STEP);
        assert_eq!(s.quantile(1, [0.0, 0.0], -0.3), ECP_INFINITE_PER_STEP);
        assert_eq!(s.quantile(1, [0.0, 0.0], 1.0), 0.0);
        // far from the pedestrian nobody came closer: 0
        assert_eq!(s.quantile(1, [20.0, 0.0], 0.1), 0.0);
        // before H + 1 observations: the prior
        let early = state_with(&[]);
        assert_eq!(early.quantile(1, [0.0, 0.0], 0.1), ECP_PRIOR_PER_STEP);
    }

    #[test]
    fn every_candidate_learns_from_its_own_position() {
        // the window's pedestrian stepped sideways, coming no closer to the origin: radius 0
        let mut s = state_at(&[[10.0, 1.0]; 20]);
        assert_eq!(s.quantile(1, [0.0, 0.0], 0.1), 0.0);
        // a pedestrian predicted at (3, 0), truly at (-3, 0): it came closer to the positions
        // behind the origin only, where the 3 reversing candidates are
        let f = vec![forecast(1, vec![[3.0, 0.0]])];
        let (plan, issued) = s.plan(ORIGIN, [6.0, 0.0], &f);
        assert_eq!(plan.guarantee, Guarantee::Full);
        assert_eq!(issued, vec![0.0]);
        s.remember(21, f, true);
        s.observe(22, &[(1, [-3.0, 0.0])]).expect("observe");
        // each level moved by g (a - e): +0.01 for a hit, -0.09 for a miss
        let mut misses = 0;
        for j in 0..9 {
            let moved = s.alpha(j, 1).expect("alpha") - 0.1;
            let reversing = segment_commands()[j].linear < 0.0;
            let expected = if reversing { -0.09 } else { 0.01 };
            assert!((moved - expected).abs() < 1e-12, "{j}: {moved}");
            misses += usize::from(reversing);
        }
        assert_eq!(misses, 3);
        assert!((s.candidate_miscoverage().expect("scored") - 3.0 / 9.0).abs() < 1e-12);
        // the executed candidate (forward, towards the goal) hit: the run's tally
        let r = s.report();
        assert_eq!(
            (r.issued.scored.clone(), r.issued.misses.clone()),
            (vec![1], vec![0])
        );
        assert_eq!(s.alpha(9, 1), None);
        assert_eq!(s.alpha(0, 2), None);
    }

    #[test]
    fn with_nobody_present_no_level_moves() {
        // the published update_observations returns zero errors for an empty observation
        // before it touches the levels; here every level rose by g a
        let mut s = state_at(&[[10.0, 1.0]; 20]);
        let f = vec![forecast(1, vec![[3.0, 0.0]])];
        s.plan(ORIGIN, [6.0, 0.0], &f);
        s.remember(21, f, true);
        s.observe(22, &[]).expect("observe");
        for j in 0..9 {
            assert_eq!(s.alpha(j, 1), Some(0.1), "{j}");
        }
        // the pairs count as scored without a miss, as the published zeros do
        assert_eq!(s.candidate_miscoverage(), Some(0.0));
    }

    #[test]
    fn with_no_safe_candidate_the_robot_stands_still() {
        let mut s = state_with(&[1.0; 20]);
        // pedestrians predicted on every side, closer than 0.4 + 1/sqrt 2
        let f: Vec<Forecast> = (0..8)
            .map(|k| {
                let a = std::f64::consts::TAU * f64::from(k) / 8.0;
                forecast(k.into(), vec![[0.5 * a.cos(), 0.5 * a.sin()]])
            })
            .collect();
        let (plan, _) = s.plan(ORIGIN, [6.0, 0.0], &f);
        assert_eq!(plan.guarantee, Guarantee::Stuck);
        assert_eq!(plan.command, Some(Command::default()));
        assert_eq!(plan.used, vec![0.0]);
        assert_eq!(plan.certified, Some(0));
    }

    #[test]
    fn bad_settings_are_refused() {
        let a = Miscoverage::new(0.1).expect("a");
        let ok = EcpSettings::default();
        assert!(EcpMpc::new(ok, a, 12).is_ok());
        assert!(EcpMpc::new(ok, a, 0).is_err());
        let cap = cpnav_conformal::online::MAX_HORIZONS;
        for h in [cap + 1, 1 << 40, usize::MAX] {
            assert!(EcpMpc::new(ok, a, h).is_err(), "horizon {h}");
        }
        for bad in [
            EcpSettings { step: 0.0, ..ok },
            EcpSettings {
                step: f64::NAN,
                ..ok
            },
            EcpSettings { window: 0, ..ok },
            EcpSettings { segment: 0, ..ok },
            EcpSettings { segment: 13, ..ok },
            EcpSettings { segment: 2, ..ok }, // six segments: 9^6 candidates
        ] {
            assert!(EcpMpc::new(bad, a, 12).is_err(), "{bad:?}");
        }
    }
}
