//! The receding-horizon closed loop (paper Sec. 3.2.2, Fig. "ACP-RRT"):
//!
//! ```text
//! for t = 0, 1, ...:
//!     predict every obstacle over 1..=H from its observed history
//!     ACP-RRT: radii from the conformal state at the scheduled confidences
//!     RRT:     radii 0; afterwards check the path's confidence (post hoc), replan if low
//!     plan a tree over H, execute its first step (one time step along the path)
//!     observe the true obstacles at t + 1: collisions, clearance, new scores
//!     update the conformal state (gate, ACP), stop in the goal region
//! ```
//!
//! Collisions are measured against the *true* obstacles along the executed motion (exactly
//! for a disc robot, at 0.02-step samples for a polygon). The per-step report carries the
//! paper's two curves: the average node confidence of the planned path and the confidence of
//! the next step, both evaluated by the planner's conformal model at the node's clearance.

use crate::error::Result;
use crate::obstacles::{MovingObstacle, TrueTrajectory};
use crate::predict::ObstaclePredictor;
use crate::robot::{Footprint, Robot};
use crate::rrt::{Goal, Plan, PlanStatus, PredictedObstacle, Problem, RrtConfig, plan};
use crate::schedule::ConfidenceSchedule;
use crate::termination::{Either, IterationBudget, Termination, WallTime};
use crate::uncertainty::{
    AcpConfig, ConformalState, CpMode, GateStatus, MiscoverageReport, ScoreGate,
};
use crate::world::{World, distance, point_segment_distance};
use cpnav_conformal::{Miscoverage, Point2, ScoreTable};
use rand::SeedableRng;
use rand::rngs::ChaCha8Rng;
use std::time::{Duration, Instant};

/// The two planners of the paper's comparison.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum PlannerKind {
    /// ACP-RRT: every edge checked against the conformally inflated predictions.
    AcpRrt,
    /// The baseline reactive RRT: raw predictions, confidence checked after planning.
    Rrt,
}

impl std::str::FromStr for PlannerKind {
    type Err = String;
    fn from_str(s: &str) -> std::result::Result<Self, String> {
        match s {
            "acp-rrt" => Ok(PlannerKind::AcpRrt),
            "rrt" => Ok(PlannerKind::Rrt),
            other => Err(format!("unknown planner {other:?} (acp-rrt or rrt)")),
        }
    }
}

/// Exchangeability-gate settings of a scenario.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct GateSettings {
    /// Horizon whose scores are tested.
    pub horizon: usize,
    /// Warm-up batch size `W0`.
    pub warmup: usize,
    /// Gate level `alpha_gate`.
    pub level: f64,
    /// Block length.
    pub block: usize,
    /// Permutations.
    pub permutations: usize,
}

/// Planner settings of a scenario.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct PlannerSettings {
    /// Planning horizon `H` (steps).
    pub horizon: usize,
    /// Iteration budget per replan.
    pub iterations: usize,
    /// Optional wall-time limit per replan, in ms (not reproducible).
    pub time_limit_ms: Option<f64>,
    /// Steering and sampling.
    pub rrt: RrtConfig,
    /// Baseline only: replans allowed when the post-hoc confidence check fails.
    pub posthoc_retries: usize,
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
    /// The target miscoverage of the coverage tallies.
    pub miscoverage: Miscoverage,
    /// ACP settings.
    pub acp: AcpConfig,
    /// Gate settings (`None`: calibrated CP throughout).
    pub gate: Option<GateSettings>,
}

/// One closed-loop step.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct StepRecord {
    /// The step `t` at which the plan was made.
    pub t: i64,
    /// The robot's position at `t`.
    pub position: Point2,
    /// Radii in use: calibrated or adaptive.
    pub mode: CpMode,
    /// How planning ended.
    pub plan: PlanStatus,
    /// Tree size.
    pub tree_nodes: usize,
    /// Nodes on the path (root included).
    pub path_nodes: usize,
    /// Mean confidence of the path's nodes after the root (by the planner's model).
    pub avg_node_confidence: Option<f64>,
    /// Confidence of the position one step ahead on the path.
    pub next_step_confidence: f64,
    /// The schedule's confidence one step ahead, `c(1)`.
    pub scheduled_next_confidence: f64,
    /// Baseline: replans caused by the post-hoc check.
    pub posthoc_replans: usize,
    /// ACP-RRT: the factor applied to the conformal radii (1 normally; less when no motion
    /// was valid and the planner fell back, see [`FALLBACK_SCALES`]).
    pub inflation_scale: f64,
    /// Smallest clearance to the true obstacles during the executed step.
    pub clearance: f64,
    /// Whether the executed step touched a true obstacle.
    pub collision: bool,
    /// Time spent planning this step, in ms (absent with timings off).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub replan_ms: Option<f64>,
}

/// The gate's part of a report.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct GateReport {
    /// The horizon whose scores were tested.
    pub horizon: usize,
    /// The last status.
    pub status: Option<GateStatus>,
    /// The step at which it decided.
    pub decided_at: Option<i64>,
    /// The step from which ACP was used.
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

/// Everything a run reports.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct RunReport {
    /// Which planner.
    pub planner: PlannerKind,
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
    /// Smallest clearance to the true moving obstacles over the run.
    pub min_clearance: f64,
    /// Smallest clearance to the static obstacles over the run.
    pub min_static_clearance: Option<f64>,
    /// Length of the executed path.
    pub path_length: f64,
    /// Per step: average node confidence of the planned path.
    pub avg_node_confidence: Vec<Option<f64>>,
    /// Per step: confidence of the next step.
    pub next_step_confidence: Vec<f64>,
    /// Realised miscoverage per horizon.
    pub miscoverage: MiscoverageReport,
    /// Gate decisions.
    pub gate: GateReport,
    /// Replan times (absent with timings off).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub replan_time: Option<TimingReport>,
    /// The step log.
    pub log: Vec<StepRecord>,
    /// Per-step planning state (only with [`RunOptions::snapshots`]).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub snapshots: Vec<Snapshot>,
}

/// RNG stream names: each random purpose gets its own stream of the run seed.
pub(crate) fn rng_for(seed: u64, stream: u64) -> ChaCha8Rng {
    let mut s = [0u8; 32];
    s[..8].copy_from_slice(&seed.to_le_bytes());
    s[8..16].copy_from_slice(&stream.to_le_bytes());
    s[16..24].copy_from_slice(b"cpnavrrt");
    ChaCha8Rng::from_seed(s)
}

/// ACP-RRT's fallback when no motion is valid: the conformal radii are scaled by these
/// factors in turn (the last, 0, plans on the raw predictions) until a motion is valid; if
/// none is, the best-effort escape step of [`crate::escape_step`] is taken.
pub const FALLBACK_SCALES: [f64; 3] = [0.5, 0.25, 0.0];

const STREAM_TRUTH: u64 = 1;
const STREAM_PLANNER: u64 = 2;
const STREAM_GATE: u64 = 3;

/// Builds the gate a scenario asks for (the real `cpnav-exchangeability` gate).
///
/// # Errors
/// Bad gate settings.
pub fn scenario_gate(
    scenario: &Scenario,
    seed: u64,
) -> Result<Option<(Box<dyn ScoreGate>, usize)>> {
    let Some(g) = scenario.gate else {
        return Ok(None);
    };
    let k = g.horizon.min(scenario.calibration.horizons()).max(1);
    let column = scenario.calibration.column(k);
    let gate_seed = {
        use rand::Rng;
        rng_for(seed, STREAM_GATE).next_u64()
    };
    let config = cpnav_exchangeability::GateConfig {
        warmup: g.warmup,
        level: g.level,
        block: g.block,
        permutations: g.permutations,
        seed: gate_seed,
    };
    Ok(Some((
        crate::gate::exchangeability_gate(column, config)?,
        g.horizon,
    )))
}

/// Simulates the true obstacle trajectories of a run.
pub fn simulate_obstacles(scenario: &Scenario, seed: u64) -> Vec<TrueTrajectory> {
    let mut rng = rng_for(seed, STREAM_TRUTH);
    let steps = scenario.max_steps + scenario.planner.horizon + 2;
    scenario
        .obstacles
        .iter()
        .map(|o| {
            o.simulate(
                scenario.history,
                steps,
                Some(scenario.world.bounds()),
                &mut rng,
            )
        })
        .collect()
}

/// Options of [`run_closed_loop`].
#[derive(Debug, Clone, Copy)]
pub struct RunOptions {
    /// Measure and report replan times.
    pub timings: bool,
    /// Keep every step's tree, predictions and radii in [`RunReport::snapshots`] (for
    /// figures; large).
    pub snapshots: bool,
}

impl Default for RunOptions {
    fn default() -> Self {
        Self {
            timings: true,
            snapshots: false,
        }
    }
}

/// One step's planning state, for figures.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Snapshot {
    /// The step.
    pub t: i64,
    /// The robot's position.
    pub robot: Point2,
    /// The tree (arena).
    pub nodes: Vec<crate::rrt::Node>,
    /// Arena indices of the chosen path.
    pub path: Vec<usize>,
    /// Predicted centres, `[obstacle][k]` for `k = 0..=H`.
    pub predicted: Vec<Vec<Point2>>,
    /// Obstacle radii.
    pub obstacle_radii: Vec<f64>,
    /// Conformal radii used, `[k - 1]` (zeros for the baseline).
    pub radii: Vec<f64>,
}

/// The clearance between the footprint moving from `ra` to `rb` and an obstacle disc
/// moving from `oa` to `ob` over the same interval (negative when overlapping).
fn motion_clearance(
    fp: &Footprint,
    ra: Point2,
    rb: Point2,
    oa: Point2,
    ob: Point2,
    radius: f64,
) -> f64 {
    let rel_a = [oa[0] - ra[0], oa[1] - ra[1]];
    let rel_b = [ob[0] - rb[0], ob[1] - rb[1]];
    match fp {
        Footprint::Disc { radius: r } => {
            point_segment_distance([0.0, 0.0], rel_a, rel_b) - r - radius
        }
        Footprint::Polygon { .. } => {
            let sep = fp.separation_to_segment(rel_a, rel_b);
            if sep > 0.0 {
                return sep - radius;
            }
            (0..=50)
                .map(|i| {
                    let s = i as f64 / 50.0;
                    let q = [
                        rel_a[0] + s * (rel_b[0] - rel_a[0]),
                        rel_a[1] + s * (rel_b[1] - rel_a[1]),
                    ];
                    fp.signed_distance_to_point([0.0, 0.0], q) - radius
                })
                .fold(f64::INFINITY, f64::min)
        }
    }
}

/// The clearance of a planned node at time `t` ahead: footprint to each predicted obstacle
/// centre minus the obstacle radius (negative inside).
fn predicted_clearance(fp: &Footprint, x: Point2, t: f64, obstacles: &[PredictedObstacle]) -> f64 {
    obstacles
        .iter()
        .map(|o| fp.signed_distance_to_point(x, o.at(t)) - o.radius)
        .fold(f64::INFINITY, f64::min)
}

/// Runs one closed loop (see the module docs) with the scenario's gate.
///
/// # Errors
/// Bad scenario parameters (ACP, gate), a predictor returning the wrong number of positions,
/// or a start that is not free.
pub fn run_closed_loop(
    scenario: &Scenario,
    kind: PlannerKind,
    seed: u64,
    predictor: &dyn ObstaclePredictor,
    options: RunOptions,
) -> Result<RunReport> {
    let gate = match kind {
        PlannerKind::AcpRrt => scenario_gate(scenario, seed)?,
        PlannerKind::Rrt => None,
    };
    run_closed_loop_with_gate(scenario, kind, seed, predictor, gate, options)
}

/// [`run_closed_loop`] with an explicit gate (`None`: calibrated CP throughout).
///
/// # Errors
/// As [`run_closed_loop`].
pub fn run_closed_loop_with_gate(
    scenario: &Scenario,
    kind: PlannerKind,
    seed: u64,
    predictor: &dyn ObstaclePredictor,
    gate: Option<(Box<dyn ScoreGate>, usize)>,
    options: RunOptions,
) -> Result<RunReport> {
    let h = scenario.planner.horizon;
    let fp = &scenario.robot.footprint;
    if !scenario.world.placement_is_free(fp, scenario.start) {
        return Err(crate::SamplingError::bad(
            "robot.start",
            format!("{:?}", scenario.start),
            "the robot at its start leaves the bounds or touches a static obstacle",
        ));
    }
    let truth = simulate_obstacles(scenario, seed);
    let mut state = ConformalState::new(
        &scenario.calibration,
        h,
        scenario.miscoverage,
        &scenario.acp,
        gate,
    )?;
    let mut rng = rng_for(seed, STREAM_PLANNER);
    let mut x = scenario.start;
    let mut log = Vec::new();
    let mut reached = scenario.goal.contains(x);
    let mut collisions = 0;
    let mut min_clearance = f64::INFINITY;
    let mut min_static = f64::INFINITY;
    let mut path_length = 0.0;
    let mut snapshots = Vec::new();
    let mut t: i64 = 0;
    while !reached && (t as usize) < scenario.max_steps {
        // predict
        let mut predicted = Vec::with_capacity(truth.len());
        let mut raw = Vec::with_capacity(truth.len());
        for (o, tr) in scenario.obstacles.iter().zip(&truth) {
            let hist = tr.history_until(t);
            let p = predictor.predict(hist, h);
            let mut positions = Vec::with_capacity(h + 1);
            positions.push(tr.at(t));
            positions.extend_from_slice(&p);
            raw.push(p);
            predicted.push(PredictedObstacle {
                radius: o.radius,
                positions,
            });
        }
        state.record_predictions(t, raw)?;
        let radii: Vec<f64> = match kind {
            PlannerKind::AcpRrt => (1..=h)
                .map(|k| state.radius(k, scenario.schedule.at((k - 1) as f64)))
                .collect(),
            PlannerKind::Rrt => vec![0.0; h],
        };
        let problem = Problem {
            world: &scenario.world,
            footprint: fp,
            v_max: scenario.robot.v_max,
            start: x,
            goal: scenario.goal,
            obstacles: &predicted,
            radii: &radii,
            schedule: scenario.schedule,
        };
        let node_conf = |n: &crate::rrt::Node| {
            let k = (n.t.ceil() as usize).clamp(1, h);
            state.confidence(k, predicted_clearance(fp, n.x, n.t, &predicted))
        };
        let started = Instant::now();
        let budget = || -> Box<dyn Termination> {
            match scenario.planner.time_limit_ms {
                Some(ms) => Box::new(Either(
                    IterationBudget(scenario.planner.iterations),
                    WallTime::new(Duration::from_secs_f64(ms / 1000.0)),
                )),
                None => Box::new(IterationBudget(scenario.planner.iterations)),
            }
        };
        // baseline: the post-hoc check compares every node's confidence with the schedule
        let margin = |p: &Plan| {
            p.path_nodes()
                .iter()
                .skip(1)
                .map(|n| node_conf(n) - n.c)
                .fold(f64::INFINITY, f64::min)
        };
        let mut p = plan(&problem, &scenario.planner.rrt, budget().as_mut(), &mut rng);
        let mut attempts = 0;
        let mut inflation_scale = 1.0;
        if kind == PlannerKind::AcpRrt && p.status == PlanStatus::NoMotion {
            // graceful degradation: shrink the conformal inflation until some motion is valid
            for scale in FALLBACK_SCALES {
                let shrunk: Vec<f64> = radii.iter().map(|r| r * scale).collect();
                let relaxed = Problem {
                    radii: &shrunk,
                    ..problem
                };
                let q = plan(&relaxed, &scenario.planner.rrt, budget().as_mut(), &mut rng);
                if q.status != PlanStatus::NoMotion {
                    p = q;
                    inflation_scale = scale;
                    break;
                }
            }
        }
        if kind == PlannerKind::Rrt {
            let mut m = margin(&p);
            while m < 0.0 && attempts < scenario.planner.posthoc_retries {
                attempts += 1;
                let q = plan(&problem, &scenario.planner.rrt, budget().as_mut(), &mut rng);
                let mq = margin(&q);
                if mq > m {
                    (p, m) = (q, mq);
                }
            }
        }
        let replan_ms = started.elapsed().as_secs_f64() * 1000.0;
        let nodes = p.path_nodes();
        let confs: Vec<f64> = nodes.iter().skip(1).map(node_conf).collect();
        let avg = (!confs.is_empty()).then(|| confs.iter().sum::<f64>() / confs.len() as f64);
        let next = p.position_at(1.0);
        let next_conf = if nodes.len() > 1 {
            state.confidence(1, predicted_clearance(fp, next, 1.0, &predicted))
        } else {
            state.confidence(1, predicted_clearance(fp, x, 1.0, &predicted))
        };
        // execute one step along the path, piece by piece
        let mut marks: Vec<f64> = vec![0.0];
        marks.extend(nodes.iter().map(|n| n.t).filter(|&s| s > 0.0 && s < 1.0));
        marks.push(1.0);
        let mut step_clear = f64::INFINITY;
        let mut hit = false;
        for w in marks.windows(2) {
            let (ra, rb) = (p.position_at(w[0]), p.position_at(w[1]));
            for (o, tr) in scenario.obstacles.iter().zip(&truth) {
                let oa = tr.at_time(t as f64 + w[0]);
                let ob = tr.at_time(t as f64 + w[1]);
                let c = motion_clearance(fp, ra, rb, oa, ob, o.radius);
                step_clear = step_clear.min(c);
            }
            if !scenario.world.motion_is_free(fp, ra, rb) {
                hit = true;
            }
            path_length += distance(ra, rb);
        }
        if step_clear < 0.0 {
            hit = true;
        }
        collisions += usize::from(hit);
        min_clearance = min_clearance.min(step_clear);
        log.push(StepRecord {
            t,
            position: x,
            mode: state.mode(),
            plan: p.status,
            tree_nodes: p.nodes.len(),
            path_nodes: nodes.len(),
            avg_node_confidence: avg,
            next_step_confidence: next_conf,
            scheduled_next_confidence: scenario.schedule.at(1.0),
            posthoc_replans: attempts,
            inflation_scale,
            clearance: step_clear,
            collision: hit,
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
                radii: radii.clone(),
            });
        }
        x = next;
        t += 1;
        min_static = min_static.min(scenario.world.static_clearance(fp, x));
        let now: Vec<Point2> = truth.iter().map(|tr| tr.at(t)).collect();
        state.observe(t, &now)?;
        reached = scenario.goal.contains(x);
    }
    let replan_time = options.timings.then(|| {
        let mut ms: Vec<f64> = log.iter().filter_map(|s| s.replan_ms).collect();
        ms.sort_by(f64::total_cmp);
        TimingReport {
            median_ms: ms.get(ms.len() / 2).copied().unwrap_or(0.0),
            max_ms: ms.last().copied().unwrap_or(0.0),
            mean_ms: if ms.is_empty() {
                0.0
            } else {
                ms.iter().sum::<f64>() / ms.len() as f64
            },
        }
    });
    Ok(RunReport {
        planner: kind,
        seed,
        reached,
        steps: t as usize,
        collisions,
        success: reached && collisions == 0,
        min_clearance,
        min_static_clearance: min_static.is_finite().then_some(min_static),
        path_length,
        avg_node_confidence: log.iter().map(|s| s.avg_node_confidence).collect(),
        next_step_confidence: log.iter().map(|s| s.next_step_confidence).collect(),
        miscoverage: state.miscoverage(),
        gate: GateReport {
            horizon: scenario.gate.map_or(0, |g| g.horizon),
            status: state.gate_status(),
            decided_at: state.gate_decided_at(),
            switched_at: state.switched_at(),
        },
        replan_time,
        log,
        snapshots,
    })
}

/// Runs only the prediction / observation / conformal-update loop for `steps` steps (no
/// robot): the long-run coverage experiment. Uses the scenario's gate (seeded by `seed`).
///
/// # Errors
/// As [`run_closed_loop`].
pub fn run_conformal_stream(
    scenario: &Scenario,
    seed: u64,
    steps: usize,
    predictor: &dyn ObstaclePredictor,
) -> Result<(MiscoverageReport, GateReport)> {
    let h = scenario.planner.horizon;
    let mut long = scenario.clone();
    long.max_steps = steps;
    let truth = simulate_obstacles(&long, seed);
    let gate = scenario_gate(scenario, seed)?;
    let mut state = ConformalState::new(
        &scenario.calibration,
        h,
        scenario.miscoverage,
        &scenario.acp,
        gate,
    )?;
    for t in 0..steps as i64 {
        let raw: Vec<Vec<Point2>> = truth
            .iter()
            .map(|tr| predictor.predict(tr.history_until(t), h))
            .collect();
        state.record_predictions(t, raw)?;
        let now: Vec<Point2> = truth.iter().map(|tr| tr.at(t + 1)).collect();
        state.observe(t + 1, &now)?;
    }
    Ok((
        state.miscoverage(),
        GateReport {
            horizon: scenario.gate.map_or(0, |g| g.horizon),
            status: state.gate_status(),
            decided_at: state.gate_decided_at(),
            switched_at: state.switched_at(),
        },
    ))
}
