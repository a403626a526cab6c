//! What a closed-loop run reports: the step log with every step's guarantee and the radii it
//! actually used, the miscoverage of those regions, the gate, the timings.

use crate::conformal::{CpMode, MiscoverageReport};
use crate::rrt::{Node, PlanStatus};
use cpnav_conformal::Point2;

/// What guarantee an executed step had.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
#[serde(tag = "kind", rename_all = "kebab-case")]
pub enum Guarantee {
    /// Planned against the predictions inflated by the full conformal radii.
    Full,
    /// No motion was valid under the full radii: stood still for the step, which was valid
    /// against the predictions inflated by the full radii.
    Wait,
    /// Planned with the radii scaled by `scale < 1` (0: the raw predictions).
    Degraded {
        /// The factor.
        scale: f64,
    },
    /// The best-effort escape step (largest clearance to the raw predictions): no margin.
    Escape,
    /// Nothing was possible (even escape is statically blocked): stood still, unchecked.
    Stuck,
    /// The baseline RRT: planned on the raw predictions; `passed` when the post-hoc check
    /// found every node at the scheduled confidence.
    Posthoc {
        /// Whether the post-hoc confidence check passed.
        passed: bool,
    },
}

impl Guarantee {
    /// The label used in counts and figures.
    pub fn label(&self) -> &'static str {
        match self {
            Guarantee::Full => "full",
            Guarantee::Wait => "wait",
            Guarantee::Degraded { .. } => "degraded",
            Guarantee::Escape => "escape",
            Guarantee::Stuck => "stuck",
            Guarantee::Posthoc { passed: true } => "posthoc-passed",
            Guarantee::Posthoc { passed: false } => "posthoc-failed",
        }
    }

    /// Whether the step kept the full conformal margin.
    pub fn is_full(&self) -> bool {
        matches!(self, Guarantee::Full | Guarantee::Wait)
    }
}

/// How many steps had each guarantee.
#[derive(Debug, Clone, Default, PartialEq, Eq, serde::Serialize)]
pub struct GuaranteeCounts {
    /// [`Guarantee::Full`].
    pub full: usize,
    /// [`Guarantee::Wait`].
    pub wait: usize,
    /// [`Guarantee::Degraded`].
    pub degraded: usize,
    /// [`Guarantee::Escape`].
    pub escape: usize,
    /// [`Guarantee::Stuck`].
    pub stuck: usize,
    /// [`Guarantee::Posthoc`] with the check passed.
    pub posthoc_passed: usize,
    /// [`Guarantee::Posthoc`] with the check failed.
    pub posthoc_failed: usize,
}

impl GuaranteeCounts {
    /// Counts the guarantees of a log.
    pub fn of(log: &[StepRecord]) -> Self {
        let mut c = GuaranteeCounts::default();
        for s in log {
            match s.guarantee {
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
}

/// One closed-loop step.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct StepRecord {
    /// The step `t` at which the plan was made.
    pub t: i64,
    /// The robot's position at `t`.
    pub position: Point2,
    /// The true obstacle centres at `t`.
    pub obstacles: Vec<Point2>,
    /// Radii of the method in use: calibrated or adaptive.
    pub mode: CpMode,
    /// How planning ended.
    pub plan: PlanStatus,
    /// The guarantee the executed step had.
    pub guarantee: Guarantee,
    /// The radii planned with, `[k - 1]` for the piece `(k - 1, k]` (the issued conformal
    /// radius times the fallback scale; 0 for the baseline and for escape).
    pub radii: Vec<f64>,
    /// Tree size.
    pub tree_nodes: usize,
    /// Nodes on the path (root included).
    pub path_nodes: usize,
    /// Mean confidence of the path's nodes after the root (by the planner's conformal model).
    pub avg_node_confidence: Option<f64>,
    /// Confidence of the position one step ahead on the path.
    pub next_step_confidence: f64,
    /// The schedule's confidence one step ahead, `c(1)`.
    pub scheduled_next_confidence: f64,
    /// ACP's `lambda` of horizon 1 when the step was planned (in use after the gate
    /// switched, learning in its shadow before); `None` when the run has no ACP.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub lambda: Option<f64>,
    /// Baseline: replans caused by the post-hoc check.
    pub posthoc_replans: usize,
    /// Smallest clearance to the true obstacles during the executed step.
    pub clearance: f64,
    /// Whether the executed step touched a true obstacle.
    pub collision: bool,
    /// Predictions made at `t`, `[obstacle][k - 1]` (only with
    /// [`super::RunOptions::record_predictions`]).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub predictions: Option<Vec<Vec<Point2>>>,
    /// Time spent planning this step, in ms (absent with timings off).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub replan_ms: Option<f64>,
}

/// The gate's part of a report.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct GateReport {
    /// The horizon whose scores were tested (0: no gate).
    pub horizon: usize,
    /// Tests run.
    pub tests: usize,
    /// The block length used.
    pub block: usize,
    /// The last test's KS distance.
    pub last_ks: Option<f64>,
    /// The last test's p-value.
    pub last_p_value: Option<f64>,
    /// The step from which ACP was used (the gate rejected at that step's observation).
    pub switched_at: Option<i64>,
}

/// Summary statistics of the replan times.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct TimingReport {
    /// Median, ms.
    pub median_ms: f64,
    /// Maximum, ms.
    pub max_ms: f64,
    /// Mean, ms.
    pub mean_ms: f64,
}

impl TimingReport {
    /// The statistics of a log's replan times (`None` if it has none).
    pub fn of(log: &[StepRecord]) -> Option<Self> {
        let mut ms: Vec<f64> = log.iter().filter_map(|s| s.replan_ms).collect();
        if ms.is_empty() {
            return None;
        }
        ms.sort_by(f64::total_cmp);
        Some(TimingReport {
            median_ms: ms[ms.len() / 2],
            max_ms: ms[ms.len() - 1],
            mean_ms: ms.iter().sum::<f64>() / ms.len() as f64,
        })
    }
}

/// Everything a run reports.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct RunReport {
    /// Which planner.
    pub planner: super::PlannerKind,
    /// The predictor.
    pub predictor: String,
    /// The seed.
    pub seed: u64,
    /// Whether the robot reached the goal region.
    pub reached: bool,
    /// Steps executed.
    pub steps: usize,
    /// Steps whose motion touched a true obstacle.
    pub collisions: usize,
    /// Reached without any collision.
    pub success: bool,
    /// Steps by guarantee.
    pub guarantees: GuaranteeCounts,
    /// Smallest clearance to the true moving obstacles over the run.
    pub min_clearance: f64,
    /// Smallest clearance to the static obstacles over the run.
    pub min_static_clearance: Option<f64>,
    /// Length of the executed path.
    pub path_length: f64,
    /// Predictions that fell back (constant velocity for a missing external prediction,
    /// standing still for a single observed position).
    pub fallback_predictions: usize,
    /// Per step: average node confidence of the planned path.
    pub avg_node_confidence: Vec<Option<f64>>,
    /// Per step: confidence of the next step.
    pub next_step_confidence: Vec<f64>,
    /// Realised miscoverage per horizon (used, issued and calibrated-only regions).
    pub miscoverage: MiscoverageReport,
    /// Gate decisions.
    pub gate: GateReport,
    /// Replan times (absent with timings off).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub replan_time: Option<TimingReport>,
    /// The true obstacle centres at the last step (`t = steps`), to score the log's last
    /// predictions.
    pub final_obstacles: Vec<Point2>,
    /// The step log.
    pub log: Vec<StepRecord>,
    /// Per-step planning state (only with [`super::RunOptions::snapshots`]).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub snapshots: Vec<Snapshot>,
}

/// One step's planning state, for figures.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Snapshot {
    /// The step.
    pub t: i64,
    /// The robot's position.
    pub robot: Point2,
    /// The tree (arena).
    pub nodes: Vec<Node>,
    /// Arena indices of the chosen path.
    pub path: Vec<usize>,
    /// Predicted centres, `[obstacle][k]` for `k = 0..=H`.
    pub predicted: Vec<Vec<Point2>>,
    /// Obstacle radii.
    pub obstacle_radii: Vec<f64>,
    /// Conformal radii used, `[k - 1]` (zeros for the baseline).
    pub radii: Vec<f64>,
    /// The step's guarantee.
    pub guarantee: Guarantee,
}
