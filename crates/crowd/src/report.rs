//! What a crowd run reports: the protocol's metrics, their parts, and the step log they can
//! be recounted from.
//!
//! ```text
//! steps            n: steps executed, until the robot is within 0.6 m of the goal or the cap
//! exit_time        n (the cap when the goal is never reached)
//! collision_ratio  #{k in 1..=n : |x_k - p_i(frame_k)| < 0.4 + 1/sqrt 2 for some i} / n
//! infeasible_ratio #{planning steps without a plan at the full conformal margin} / #{planning steps}
//! miscoverage      #{(t, h) : R_t(h) > u_t(h)} / #{scored (t, h)} over the regions used (u_t(h) kept by the plan)
//! ```
//!
//! Step `k` moves the robot from `x_{k-1}` (at frame `f_{k-1}`) to `x_k` (at frame `f_k`); the
//! first 15 are the warm-up (standing still, no plan). A planning step is *infeasible* when its
//! guarantee is not a full one: degraded, escape or stuck for ACP-RRT, CP-SIPP and ACP-MPC, a failed
//! post-hoc check (or no motion) for the baseline RRT. The protocol's collision is checked at
//! the step's end; `motion_collision_steps` also checks the executed motion in between (20
//! samples, pedestrians on straight lines between frames). A collision after the warm-up is
//! *cornered* when no command of the step, on a fine grid, avoids it
//! (`cornered_collision_steps`): the planner's decision that mattered came earlier.

use crate::conformal::MiscoverageReport;
use crate::crowd::{Forecast, ForecastCounts};
use crate::ecp::EcpSettings;
use crate::mpc::MpcSettings;
use crate::protocol::Pose;
use crate::robot::Command;
use crate::run::CrowdScore;
use cpnav_conformal::Point2;
use cpnav_conformal::online::Method;
use cpnav_sampling::{Guarantee, GuaranteeCounts};

/// One step of a run.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct CrowdStep {
    /// `k`, 1-based: the step that ends at `pose`.
    pub step: usize,
    /// The time the step was planned at, `t = k - 1`.
    pub t: i64,
    /// The frame id of `pose`, `f_k`.
    pub frame: i64,
    /// The robot at the step's end, `x_k`.
    pub pose: Pose,
    /// The command executed.
    pub command: Command,
    /// The plan's guarantee (`None` in the warm-up).
    pub guarantee: Option<Guarantee>,
    /// Whether the plan kept the full conformal margin (`None` in the warm-up).
    pub feasible: Option<bool>,
    /// Radii issued at `t`, `[h - 1]` (empty in the warm-up); `null` is infinite. With the
    /// egocentric score, the radii issued at the plan's positions.
    pub radii: Vec<f64>,
    /// Radii planned with: the issued ones times the fallback scale on a degraded step, 0 on
    /// an escape and for the baseline RRT unless its post-hoc check passed (then the issued).
    pub used: Vec<f64>,
    /// The scores `R_t(h)` of the prediction made at `t`, once known (`null`: no predicted
    /// pedestrian was present at `t + h`); empty in the warm-up.
    pub scores: Vec<Option<f64>>,
    /// The plan's positions at `t, t + 1, ..., t + H` (empty in the warm-up).
    pub plan: Vec<Point2>,
    /// CP-SIPP: the certified horizon `h*` (the largest with a plan). ACP-MPC: the chosen
    /// sequence's certified horizon, which need only reach `min(D, best)` (`D =`
    /// [`MpcSettings::depth`](crate::MpcSettings::depth)), so a step can count below 12 although
    /// some sequence was certified for all 12. Measured at the radii the step kept: on a
    /// degraded step, at its shrunk radii (the run's `mean_certified_horizon` counts such a
    /// step as 0, for it keeps the full margin nowhere).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub certified_horizon: Option<usize>,
    /// Pedestrians present at `f_k`.
    pub pedestrians: usize,
    /// `min_i |x_k - p_i(f_k)| - (0.4 + 1/sqrt 2)` (m; `+inf`, written `null`, with nobody).
    pub clearance: f64,
    /// The protocol's collision: `clearance < 0`.
    pub collision: bool,
    /// A collision on a planning step that no command of the step avoids: from the pose
    /// before the step, every end in [`one_step_reach`](crate::one_step_reach) (a fine grid
    /// of the robot's commands) is in collision with the true pedestrians at `frame`, so the
    /// robot was cornered earlier. `false` without a collision, in the warm-up (the protocol
    /// keeps the robot standing) and for a collision some command of the grid avoids.
    pub cornered: bool,
    /// The smallest clearance along the executed motion.
    pub motion_clearance: f64,
    /// A collision anywhere along the motion.
    pub motion_collision: bool,
    /// The forecasts made at `t` (with `record_predictions`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub predictions: Option<Vec<Forecast>>,
}

/// Everything a crowd run reports (`cpnav crowd --json`).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct CrowdReport {
    /// The scene (`eth`, `hotel`, `univ`, `zara1`, `zara2`).
    pub scene: &'static str,
    /// The planner (`acp-rrt`, `rrt`, `cp-sipp`, `acp-mpc`).
    pub planner: &'static str,
    /// The start sample index.
    pub start_index: usize,
    /// Steps executed `n`.
    pub steps: usize,
    /// Whether the robot came within 0.6 m of the goal.
    pub reached: bool,
    /// Steps until the goal was reached, the cap if never.
    pub exit_time: usize,
    /// Steps in collision / steps.
    pub collision_ratio: f64,
    /// Steps in collision after the warm-up / steps after the warm-up (0 with none): how
    /// ECP-MPC's published evaluation counts collisions, up to one step (`docs/crowd.md`).
    pub collision_ratio_after_warmup: f64,
    /// Infeasible planning steps / planning steps (0 with none).
    pub infeasible_ratio: f64,
    /// Target and realised miscoverage of the conformal regions.
    pub miscoverage: MiscoverageReport,
    /// Planning steps run by the degraded-operation policy (shrunk radii, escape, stuck).
    pub degraded_steps: usize,
    /// `unicycle` (the protocol's robot) or `holonomic` (the labelled variant).
    pub robot: &'static str,
    /// The predictions' source (`cv`, `lstm`, `predictions:FILE`, ...).
    pub predictor: String,
    /// The online conformal method and its parameters (not used by `ecp-mpc`, whose regions
    /// are `ecp`'s).
    pub method: Method,
    /// `ecp-mpc`: its ACI step, window and segment length (absent for the other planners).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub ecp: Option<EcpSettings>,
    /// `acp-mpc`: its settings (first segment, certificate depth, bonus, clear depth; absent
    /// for the other planners).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mpc: Option<MpcSettings>,
    /// `ecp-mpc`: the mean miss over every candidate and horizon scored, the rate ECP-MPC's
    /// published miscoverage counts, without its dilution by zero-padded steps (see
    /// [`crate::EcpMpc::candidate_miscoverage`]; absent for the other planners).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub candidate_miscoverage: Option<f64>,
    /// The nonconformity score (`max`, ECP-MPC's `egocentric`, or `normalized`).
    pub score: CrowdScore,
    /// The egocentric score's window `W` (absent for the others).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub score_window: Option<usize>,
    /// The normalized score's scale `rho(h)`, `[h - 1]` ([`crate::first_seen`]): the region
    /// around a pedestrian forecast standing is `rho(h)` times the step's radius (absent for
    /// the other scores).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub first_seen_scale: Option<Vec<f64>>,
    /// The seed.
    pub seed: u64,
    /// The step cap.
    pub max_steps: usize,
    /// Warm-up steps (standing still).
    pub warmup_steps: usize,
    /// Steps at which the planner ran.
    pub planning_steps: usize,
    /// Of those, infeasible.
    pub infeasible_steps: usize,
    /// Steps in collision (the protocol's definition).
    pub collision_steps: usize,
    /// Of those, in the warm-up (the robot standing at its start).
    pub warmup_collision_steps: usize,
    /// Of those, after the warm-up and [`cornered`](CrowdStep::cornered): no command of the
    /// step (on a fine grid) avoids them.
    pub cornered_collision_steps: usize,
    /// Steps with a collision anywhere along the executed motion.
    pub motion_collision_steps: usize,
    /// `motion_collision_steps / steps`.
    pub motion_collision_ratio: f64,
    /// The smallest clearance at a step's end over the run (m; `null` if nobody was near).
    pub min_clearance: f64,
    /// Length of the executed path (m): the unicycle's arcs, the holonomic robot's segments.
    pub path_length: f64,
    /// Planning steps by guarantee.
    pub guarantees: GuaranteeCounts,
    /// CP-SIPP, ACP-MPC and ECP-MPC: planning steps without a plan that keeps the full margin
    /// over the whole horizon / planning steps (a degraded, escape or stuck step counts as
    /// certified for 0 steps).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub full_horizon_infeasible_ratio: Option<f64>,
    /// CP-SIPP, ACP-MPC and ECP-MPC: the mean over the planning steps of the leading steps
    /// that keep the full margin: [`CrowdStep::certified_horizon`] on a step at the full
    /// margin ([`is_feasible`]), 0 on a degraded, escape or stuck step.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mean_certified_horizon: Option<f64>,
    /// Method `gate`: the step at whose observation the gate rejected exchangeability.
    pub gate_switched_at: Option<i64>,
    /// Forecasts by kind (fallbacks counted).
    pub forecasts: ForecastCounts,
    /// The first and last frame ids of the run (`f_0`, `f_n`).
    pub frames: [i64; 2],
    /// The robot's last pose.
    pub final_pose: Pose,
    /// The step log.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub log: Vec<CrowdStep>,
}

/// Counts the guarantees of the planning steps of a log.
pub(crate) fn guarantee_counts(log: &[CrowdStep]) -> GuaranteeCounts {
    let mut c = GuaranteeCounts::default();
    for g in log.iter().filter_map(|s| s.guarantee) {
        match g {
            Guarantee::Full => c.full += 1,
            Guarantee::Wait => c.wait += 1,
            Guarantee::Degraded { .. } => c.degraded += 1,
            Guarantee::Escape => c.escape += 1,
            Guarantee::Stuck => c.stuck += 1,
            Guarantee::Posthoc { passed: true } => c.posthoc_passed += 1,
            Guarantee::Posthoc { passed: false } => c.posthoc_failed += 1,
        }
    }
    c
}

/// The realised miscoverage of the regions actually used whose truth is known by step `k`:
/// `#{(t, h) : t + h <= k, R_t(h) > u_t(h)} / #{scored (t, h) : t + h <= k}` over the planning
/// steps of `log`, recounted from their `scores` and `used` radii (`None` before the first
/// score). With `k = usize::MAX` it is the report's `miscoverage.realized`, which also counts
/// the regions whose truth comes after the run's end.
pub fn realized_until(log: &[CrowdStep], k: usize) -> Option<f64> {
    let (mut scored, mut misses) = (0_usize, 0_usize);
    for s in log.iter().filter(|s| s.guarantee.is_some()) {
        let t = usize::try_from(s.t).unwrap_or(0);
        for (h, (score, &used)) in (1_usize..).zip(s.scores.iter().zip(&s.used)) {
            if let Some(score) = score
                && t.saturating_add(h) <= k
            {
                scored += 1;
                misses += usize::from(*score > used);
            }
        }
    }
    (scored > 0).then(|| misses as f64 / scored as f64)
}

/// Whether a step's guarantee keeps the full conformal margin.
pub fn is_feasible(g: Guarantee) -> bool {
    matches!(
        g,
        Guarantee::Full | Guarantee::Wait | Guarantee::Posthoc { passed: true }
    )
}

/// Whether a step ran the degraded-operation policy.
pub fn is_degraded(g: Guarantee) -> bool {
    matches!(
        g,
        Guarantee::Degraded { .. } | Guarantee::Escape | Guarantee::Stuck
    )
}
