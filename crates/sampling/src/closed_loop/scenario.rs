//! The types of a closed-loop problem: the scenario, the planner settings, the degraded-mode
//! policy and the predictor choice.

use crate::conformal::AcpConfig;
use crate::error::{Result, SamplingError};
use crate::obstacles::{MovingObstacle, ObstacleMotion};
use crate::robot::Robot;
use crate::rrt::{Goal, RrtConfig};
use crate::schedule::ConfidenceSchedule;
use crate::world::World;
use cpnav_conformal::{Miscoverage, Point2, ScoreTable};
use cpnav_predict::{ConstantVelocity, ExternalPredictions, Predictor, PredictorName};
use std::path::PathBuf;

/// The two planners of the paper's comparison.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum PlannerKind {
    /// ACP-RRT: every edge checked against the conformally inflated predictions.
    AcpRrt,
    /// The baseline reactive RRT: raw predictions, confidence checked after planning.
    Rrt,
}

impl PlannerKind {
    /// The name as the command line spells it.
    pub fn name(self) -> &'static str {
        match self {
            PlannerKind::AcpRrt => "acp-rrt",
            PlannerKind::Rrt => "rrt",
        }
    }
}

impl std::str::FromStr for PlannerKind {
    type Err = String;

    /// Parses the command line's name.
    ///
    /// # Example
    /// ```
    /// use cpnav_sampling::PlannerKind;
    /// assert_eq!("acp-rrt".parse::<PlannerKind>(), Ok(PlannerKind::AcpRrt));
    /// assert!("cp-sipp".parse::<PlannerKind>().is_err());
    /// ```
    fn from_str(s: &str) -> std::result::Result<Self, String> {
        match s {
            "acp-rrt" => Ok(PlannerKind::AcpRrt),
            "rrt" => Ok(PlannerKind::Rrt),
            other => Err(format!(
                "unknown planner {other:?}: expected acp-rrt or rrt"
            )),
        }
    }
}

/// Exchangeability-gate settings of a scenario (the gate's seed comes from the run's seed).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct GateSpec {
    /// Horizon whose scores are tested (at most the calibration's horizons).
    pub horizon: usize,
    /// Newly known scores per test (the paper's warm-up batch `W0`).
    pub warmup: usize,
    /// Gate level `alpha_gate`.
    pub level: f64,
    /// Block length, `None` for the automatic choice from the calibration scores.
    pub block: Option<usize>,
    /// Permutations per test.
    pub permutations: usize,
}

/// One rung of ACP-RRT's degraded-operation policy, tried in order when no motion is valid
/// under the full conformal radii.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
#[serde(tag = "kind", rename_all = "kebab-case")]
pub enum Fallback {
    /// Stand still for one step if that is valid against the predictions inflated by the full
    /// radii (a full-guarantee step).
    Wait,
    /// Replan with the radii scaled by this factor in `[0, 1)` (0: the raw predictions).
    Shrink {
        /// The factor.
        scale: f64,
    },
    /// The best-effort escape step: the largest clearance to the raw predictions.
    Escape,
}

/// The default policy: wait, shrink to 1/2 and 1/4, escape, then (only when no escape step is
/// statically free) plan on the raw predictions.
///
/// Escape comes before `shrink:0`: when even a quarter of the margin leaves no valid motion, an
/// obstacle is close, and the step that gets farthest from every prediction is safer than a plan
/// to the goal that trusts them exactly (measured, `docs/rrt-scenario.md`: on the paper scenario
/// ACP-RRT's collision rate over 200 seeds falls from 0.025 to 0.015; on the crossing family it
/// avoids problem 172, whose obstacle starts beside the robot with its velocity still unknown).
pub const DEFAULT_FALLBACK: [Fallback; 5] = [
    Fallback::Wait,
    Fallback::Shrink { scale: 0.5 },
    Fallback::Shrink { scale: 0.25 },
    Fallback::Escape,
    Fallback::Shrink { scale: 0.0 },
];

/// Planner settings of a scenario.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct PlannerSettings {
    /// Planning horizon `H` (steps).
    pub horizon: usize,
    /// Iteration budget per replan.
    pub iterations: usize,
    /// Optional wall-time limit per replan, in ms (not reproducible).
    pub time_limit_ms: Option<f64>,
    /// Steering, sampling, waits and commitment of the tree.
    pub rrt: RrtConfig,
    /// Baseline only: replans allowed when the post-hoc confidence check fails.
    pub posthoc_retries: usize,
    /// ACP-RRT's degraded-operation policy, in order.
    pub fallback: Vec<Fallback>,
}

/// Where the obstacle predictions come from.
#[derive(Debug, Clone)]
pub enum PredictorChoice {
    /// A predictor of `cpnav-predict` by name (`cv`, `linear`, `lstm`, `lstm:MODEL`).
    Named(PredictorName),
    /// A predictions CSV (`frame,ped,horizon,x,y`) for the replayed pedestrians; an obstacle
    /// or step it has no prediction for is predicted by constant velocity (and counted).
    External {
        /// The file.
        file: PathBuf,
        /// Its predictions.
        predictions: ExternalPredictions,
    },
}

impl PredictorChoice {
    /// The name reported (`cv`, `lstm`, `predictions:FILE`).
    pub fn name(&self) -> String {
        match self {
            PredictorChoice::Named(PredictorName::ConstantVelocity) => "cv".into(),
            PredictorChoice::Named(PredictorName::Linear) => "linear".into(),
            PredictorChoice::Named(PredictorName::Lstm(None)) => "lstm".into(),
            PredictorChoice::Named(PredictorName::Lstm(Some(p))) => format!("lstm:{}", p.display()),
            PredictorChoice::External { file, .. } => format!("predictions:{}", file.display()),
        }
    }
}

/// A complete closed-loop problem.
#[derive(Debug, Clone)]
pub struct Scenario {
    /// Bounds and static obstacles.
    pub world: World,
    /// The robot.
    pub robot: Robot,
    /// Start position.
    pub start: Point2,
    /// Goal region.
    pub goal: Goal,
    /// Moving obstacles.
    pub obstacles: Vec<MovingObstacle>,
    /// Observed steps before `t = 0`.
    pub history: usize,
    /// Step limit of a run.
    pub max_steps: usize,
    /// Planner settings.
    pub planner: PlannerSettings,
    /// The confidence schedule (its horizon is `planner.horizon`).
    pub schedule: ConfidenceSchedule,
    /// Calibration scores (`K` horizons; horizons beyond `K` use column `K`).
    pub calibration: ScoreTable,
    /// Mondrian calibration by motion state (`[conformal] parked_step`): the conformal layer
    /// then calibrates and learns per group, `calibration` pooling both.
    pub groups: Option<crate::calibration::MotionGroups>,
    /// The reference miscoverage of the report.
    pub miscoverage: Miscoverage,
    /// ACP settings (used after the gate switches).
    pub acp: AcpConfig,
    /// Gate settings (`None`: calibrated CP throughout).
    pub gate: Option<GateSpec>,
    /// The obstacle predictor.
    pub predictor: PredictorChoice,
    /// The scene of the replayed tracks when they all come from one of the five scenes' files
    /// (plain `lstm` then uses the model trained without it; otherwise the one without ETH).
    pub replay_scene: Option<cpnav_predict::Scene>,
}

impl Scenario {
    /// What [`super::plan_step`] plans each step with: this scenario's world, robot, goal,
    /// schedule and planner settings.
    pub fn step_setting(&self) -> super::StepSetting<'_> {
        super::StepSetting {
            world: &self.world,
            robot: &self.robot,
            goal: self.goal,
            schedule: self.schedule,
            planner: &self.planner,
        }
    }
}

/// The predictor of a run, ready to forecast every obstacle.
pub(crate) struct ScenarioPredictor<'a> {
    model: Option<Box<dyn Predictor>>,
    external: Option<&'a ExternalPredictions>,
    label: String,
}

impl<'a> ScenarioPredictor<'a> {
    /// Builds the scenario's predictor (loads a model file if named).
    pub(crate) fn new(scenario: &'a Scenario) -> Result<Self> {
        let label = scenario.predictor.name();
        match &scenario.predictor {
            PredictorChoice::Named(name) => {
                let model = match name {
                    PredictorName::Lstm(None) => {
                        // the model trained without the replayed scene, else without ETH
                        let scene = scenario.replay_scene.unwrap_or(cpnav_predict::Scene::Eth);
                        name.build_for_scene(scene)
                    }
                    other => other.build(std::path::Path::new("")),
                }
                .map_err(|e| SamplingError::Predictor(format!("{label}: {e}")))?;
                Ok(ScenarioPredictor {
                    model: Some(model),
                    external: None,
                    label,
                })
            }
            PredictorChoice::External { predictions, .. } => Ok(ScenarioPredictor {
                model: None,
                external: Some(predictions),
                label,
            }),
        }
    }

    /// How many observed positions the predictor is given ([`crate::obstacles::predictor_window`]).
    pub(crate) fn window(&self, history: usize) -> usize {
        crate::obstacles::predictor_window(history, self.model.as_deref())
    }

    /// Predicts every obstacle `1..=h` steps after `t` from its history; returns the
    /// predictions and how many obstacles fell back to constant velocity (no external
    /// prediction) or to standing still (a single observed position).
    pub(crate) fn predict(
        &self,
        scenario: &Scenario,
        histories: &[&[Point2]],
        t: i64,
        h: usize,
    ) -> Result<(Vec<Vec<Point2>>, usize)> {
        let mut out: Vec<Option<Vec<Point2>>> = vec![None; histories.len()];
        let mut fallbacks = 0;
        if let Some(ext) = self.external {
            for (i, o) in scenario.obstacles.iter().enumerate() {
                if let ObstacleMotion::Replay {
                    source: Some(src), ..
                } = &o.motion
                {
                    out[i] = src
                        .frame(t)
                        .and_then(|f| ext.get(f, src.ped, h))
                        .map(|p| p.into_iter().map(|q| src.map(q)).collect());
                }
            }
        }
        // the model (or constant velocity for what the file lacks), one batch
        let idx: Vec<usize> = (0..histories.len())
            .filter(|&i| out[i].is_none() && histories[i].len() >= 2)
            .collect();
        let batch: Vec<Vec<Point2>> = idx.iter().map(|&i| histories[i].to_vec()).collect();
        if !batch.is_empty() {
            let predicted = match &self.model {
                Some(m) => m.predict_batch(&batch, h),
                None => {
                    fallbacks += batch.len();
                    ConstantVelocity.predict_batch(&batch, h)
                }
            }
            .map_err(|e| SamplingError::Predictor(format!("{} at step {t}: {e}", self.label)))?;
            for (&i, p) in idx.iter().zip(predicted) {
                out[i] = Some(p);
            }
        }
        Ok((
            out.into_iter()
                .zip(histories)
                .map(|(p, hist)| {
                    p.unwrap_or_else(|| {
                        fallbacks += 1;
                        vec![hist.last().copied().unwrap_or([0.0, 0.0]); h]
                    })
                })
                .collect(),
            fallbacks,
        ))
    }
}
