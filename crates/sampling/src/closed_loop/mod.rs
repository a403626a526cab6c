//! The receding-horizon closed loop (paper Sec. 3.2.2, Algorithm 1 run online):
//!
//! ```text
//! for t = 0, 1, ...:
//!     predict every obstacle over 1..=H from its observed history (the scenario's predictor)
//!     issue the conformal radius of every horizon at the schedule's confidence c(k - 1)
//!     ACP-RRT: plan against the predictions inflated by those radii; if no motion is valid,
//!              follow the degraded-operation policy (wait, shrink, escape), labelled
//!     RRT:     plan on the raw predictions, then check the path's confidence post hoc
//!     execute the plan's first step; observe the true obstacles at t + 1: collisions,
//!     clearance, the scores of every earlier prediction that targets t + 1 (fed back to the
//!     conformal layer against the radius issued for it); stop in the goal region
//! ```
//!
//! Collisions are measured against the *true* obstacles along the executed motion (exactly
//! for a disc robot, at 51 samples per piece for a polygon). Every step records its
//! [`Guarantee`] and the radii it planned with, so the report's miscoverage of the regions
//! actually used can be recounted from the log ([`RunOptions::record_predictions`]).
//!
//! The pieces: [`scenario`] (the problem's types), `step` (planning and executing one step;
//! its planner [`plan_step`] is public), [`report`] (what a run reports).

pub mod report;
pub mod scenario;
mod step;

pub use step::{PlannedStep, StepSetting, plan_step, scaled_radii, scaled_radius};

use crate::conformal::ConformalLayer;
use crate::error::{Result, SamplingError};
use crate::obstacles::TrueTrajectory;
use crate::rrt::{Plan, PredictedObstacle};
use cpnav_conformal::Point2;
use rand::SeedableRng;
use rand::rngs::ChaCha8Rng;
use report::{GateReport, GuaranteeCounts, RunReport, Snapshot, StepRecord, TimingReport};
use scenario::{PlannerKind, Scenario, ScenarioPredictor};
use std::time::Instant;

/// RNG stream names: each random purpose gets its own stream of the run seed.
pub(crate) fn rng_for(seed: u64, stream: u64) -> ChaCha8Rng {
    let mut s = [0u8; 32];
    s[..8].copy_from_slice(&seed.to_le_bytes());
    s[8..16].copy_from_slice(&stream.to_le_bytes());
    s[16..24].copy_from_slice(b"cpnavrrt");
    ChaCha8Rng::from_seed(s)
}

const STREAM_TRUTH: u64 = 1;
const STREAM_PLANNER: u64 = 2;
const STREAM_GATE: u64 = 3;

/// Options of [`run_closed_loop`].
#[derive(Debug, Clone, Copy)]
pub struct RunOptions {
    /// Measure and report replan times (wall clock: not reproducible).
    pub timings: bool,
    /// Keep every step's tree, predictions and radii in [`RunReport::snapshots`] (for
    /// figures; large).
    pub snapshots: bool,
    /// Keep every step's predictions in its [`StepRecord`] (for recounts; large).
    pub record_predictions: bool,
}

impl Default for RunOptions {
    fn default() -> Self {
        Self {
            timings: true,
            snapshots: false,
            record_predictions: false,
        }
    }
}

/// Simulates the true obstacle trajectories of a run of `steps` steps.
///
/// # Errors
/// As [`MovingObstacle::simulate`](crate::MovingObstacle::simulate), for an obstacle of a
/// scenario built by hand (a parsed one is valid) or a `steps` too large.
pub fn simulate_obstacles(
    scenario: &Scenario,
    seed: u64,
    steps: usize,
) -> Result<Vec<TrueTrajectory>> {
    let mut rng = rng_for(seed, STREAM_TRUTH);
    let steps = steps.saturating_add(scenario.planner.horizon + 2);
    scenario
        .obstacles
        .iter()
        .enumerate()
        .map(|(i, o)| {
            o.simulate_named(
                &format!("obstacle[{i}]"),
                scenario.history,
                steps,
                Some(scenario.world.bounds()),
                &mut rng,
            )
        })
        .collect()
}

/// The conformal layer of a run (the gate only for ACP-RRT; its seed from the run's).
fn layer_for(scenario: &Scenario, kind: PlannerKind, seed: u64) -> Result<ConformalLayer> {
    let gate = match (kind, scenario.gate) {
        (PlannerKind::AcpRrt, Some(g)) => Some(cpnav_conformal::online::GateSettings {
            horizon: g.horizon,
            window: g.warmup,
            level: g.level,
            block: g.block,
            permutations: g.permutations,
            seed: {
                use rand::Rng;
                rng_for(seed, STREAM_GATE).next_u64()
            },
        }),
        _ => None,
    };
    ConformalLayer::grouped(
        &crate::calibration::MotionGroups::tables_or(
            scenario.groups.as_ref(),
            &scenario.calibration,
        ),
        &scenario.schedule,
        scenario.planner.horizon,
        scenario.miscoverage,
        &scenario.acp,
        gate,
    )
}

fn gate_report(layer: &ConformalLayer) -> GateReport {
    let st = layer.gate_state();
    GateReport {
        horizon: layer.gate_horizon(),
        tests: st.map_or(0, |s| s.tests),
        block: st.map_or(0, |s| s.block),
        last_ks: st.and_then(|s| s.last.map(|l| l.0)),
        last_p_value: st.and_then(|s| s.last.map(|l| l.1)),
        switched_at: st.and_then(|s| s.switched_at),
    }
}

/// The Mondrian group of the predictions made at step `t` (0 without groups).
fn group_at(scenario: &Scenario, truth: &[TrueTrajectory], t: i64) -> usize {
    scenario.groups.as_ref().map_or(0, |g| {
        crate::calibration::MotionGroups::group_of(
            g.parked_step,
            truth.iter().map(|tr| tr.history_until(t)),
        )
    })
}

/// Predicts every obstacle at step `t`: `[i][k - 1]` for `k = 1..=H`, and the obstacles as
/// the planner sees them (observed centre at `k = 0`).
fn predict_step(
    scenario: &Scenario,
    predictor: &ScenarioPredictor<'_>,
    truth: &[TrueTrajectory],
    t: i64,
) -> Result<(Vec<Vec<Point2>>, Vec<PredictedObstacle>, usize)> {
    let h = scenario.planner.horizon;
    let window = predictor.window(scenario.history);
    let histories: Vec<&[Point2]> = truth.iter().map(|tr| tr.window_until(t, window)).collect();
    let (raw, fallbacks) = predictor.predict(scenario, &histories, t, h)?;
    let predicted = scenario
        .obstacles
        .iter()
        .zip(truth)
        .zip(&raw)
        .map(|((o, tr), p)| {
            let mut positions = Vec::with_capacity(h + 1);
            positions.push(tr.at(t));
            positions.extend_from_slice(p);
            PredictedObstacle {
                radius: o.radius,
                positions,
            }
        })
        .collect();
    Ok((raw, predicted, fallbacks))
}

/// Runs one closed loop (see the module docs). The gate of the scenario applies to ACP-RRT
/// only; the baseline uses calibrated CP throughout (for its post-hoc check).
///
/// # Errors
/// A scenario that fails [`Scenario::check`] (a hand-built or edited one: a parsed file has
/// passed it), bad ACP or gate parameters, a predictor that fails, or a start that is not
/// free.
pub fn run_closed_loop(
    scenario: &Scenario,
    kind: PlannerKind,
    seed: u64,
    options: RunOptions,
) -> Result<RunReport> {
    scenario.check()?;
    let fp = &scenario.robot.footprint;
    if !scenario.world.placement_is_free(fp, scenario.start) {
        return Err(SamplingError::bad(
            "robot.start",
            format!("{:?}", scenario.start),
            "the robot at its start leaves the bounds or touches a static obstacle",
        ));
    }
    let truth = simulate_obstacles(scenario, seed, scenario.max_steps)?;
    let predictor = ScenarioPredictor::new(scenario)?;
    let mut layer = layer_for(scenario, kind, seed)?;
    let mut rng = rng_for(seed, STREAM_PLANNER);
    let mut x = scenario.start;
    let mut log: Vec<StepRecord> = Vec::new();
    let mut snapshots = Vec::new();
    let mut reached = scenario.goal.contains(x);
    let (mut min_clearance, mut min_static, mut path_length) = (f64::INFINITY, f64::INFINITY, 0.0);
    let mut fallback_predictions = 0;
    let mut t: i64 = 0;
    while !reached && (t as usize) < scenario.max_steps {
        let (raw, predicted, fallbacks) = predict_step(scenario, &predictor, &truth, t)?;
        fallback_predictions += fallbacks;
        let issued = layer.issue_in(t, x, &raw, group_at(scenario, &truth, t))?;
        let started = Instant::now();
        let planned = step::plan_step(
            &scenario.step_setting(),
            kind,
            x,
            &predicted,
            &issued,
            &mut rng,
        );
        let replan_ms = started.elapsed().as_secs_f64() * 1000.0;
        let p: &Plan = &planned.plan;
        let (avg, next_conf) = step::confidences(&layer, fp, p, &predicted, &issued);
        let done = step::execute(scenario, p, &truth, t);
        tracing::debug!(
            t,
            mode = ?layer.mode(),
            guarantee = planned.guarantee.label(),
            tree = p.nodes.len(),
            clearance = done.clearance,
            "closed-loop step"
        );
        layer.remember(t, raw.clone(), planned.used.clone());
        log.push(StepRecord {
            t,
            position: x,
            obstacles: truth.iter().map(|tr| tr.at(t)).collect(),
            mode: layer.mode(),
            plan: p.status,
            guarantee: planned.guarantee,
            radii: planned.used.clone(),
            tree_nodes: p.nodes.len(),
            path_nodes: p.path.len(),
            avg_node_confidence: avg,
            next_step_confidence: next_conf,
            scheduled_next_confidence: scenario.schedule.at(1.0),
            lambda: layer.lambda(1),
            posthoc_replans: planned.posthoc_replans,
            clearance: done.clearance,
            collision: done.collision,
            predictions: options.record_predictions.then(|| raw.clone()),
            replan_ms: options.timings.then_some(replan_ms),
        });
        if options.snapshots {
            snapshots.push(Snapshot {
                t,
                robot: x,
                nodes: p.nodes.clone(),
                path: p.path.clone(),
                predicted: predicted.iter().map(|o| o.positions.clone()).collect(),
                obstacle_radii: predicted.iter().map(|o| o.radius).collect(),
                radii: planned.used.clone(),
                guarantee: planned.guarantee,
            });
        }
        min_clearance = min_clearance.min(done.clearance);
        path_length += done.length;
        x = done.next;
        t += 1;
        min_static = min_static.min(scenario.world.static_clearance(fp, x));
        let now: Vec<Point2> = truth.iter().map(|tr| tr.at(t)).collect();
        layer.observe(t, &now)?;
        reached = scenario.goal.contains(x);
    }
    let collisions = log.iter().filter(|s| s.collision).count();
    Ok(RunReport {
        planner: kind,
        predictor: scenario.predictor.name(),
        seed,
        reached,
        steps: t as usize,
        collisions,
        success: reached && collisions == 0,
        guarantees: GuaranteeCounts::of(&log),
        min_clearance,
        min_static_clearance: min_static.is_finite().then_some(min_static),
        path_length,
        fallback_predictions,
        avg_node_confidence: log.iter().map(|s| s.avg_node_confidence).collect(),
        next_step_confidence: log.iter().map(|s| s.next_step_confidence).collect(),
        miscoverage: layer.miscoverage(),
        gate: gate_report(&layer),
        replan_time: TimingReport::of(&log),
        final_obstacles: truth.iter().map(|tr| tr.at(t)).collect(),
        log,
        snapshots,
    })
}

/// Runs only the prediction / observation / conformal-update loop for `steps` steps, the
/// robot standing at its start (the long-run coverage experiment), with ACP-RRT's gate.
///
/// # Errors
/// As [`run_closed_loop`].
pub fn run_conformal_stream(
    scenario: &Scenario,
    seed: u64,
    steps: usize,
) -> Result<(crate::conformal::MiscoverageReport, GateReport)> {
    let truth = simulate_obstacles(scenario, seed, steps)?;
    let predictor = ScenarioPredictor::new(scenario)?;
    let mut layer = layer_for(scenario, PlannerKind::AcpRrt, seed)?;
    for t in 0..steps as i64 {
        let (raw, _, _) = predict_step(scenario, &predictor, &truth, t)?;
        let issued = layer.issue_in(t, scenario.start, &raw, group_at(scenario, &truth, t))?;
        layer.remember(t, raw, issued);
        let now: Vec<Point2> = truth.iter().map(|tr| tr.at(t + 1)).collect();
        layer.observe(t + 1, &now)?;
    }
    Ok((layer.miscoverage(), gate_report(&layer)))
}
