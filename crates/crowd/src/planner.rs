//! The planners of a crowd step: ACP-RRT and the baseline RRT (through
//! [`cpnav_sampling::plan_step`]), receding-horizon CP-SIPP on the rasterised scene
//! ([`crate::plan_sipp_step`]) and ACP-MPC in the robot's own commands
//! ([`crate::plan_mpc_step`]).
//!
//! The first three plan holonomically at the protocol's top speed, `0.8 m/s x 0.4 s = 0.32 m` per
//! step, over the prediction horizon `H = 12`, against every present pedestrian's forecast
//! inflated by its radius `1/sqrt 2` and the conformal radius of the horizon; the robot is a
//! disc of radius 0.4. ACP-RRT grows its space-time tree in a window of the scene around the
//! robot (the reach of the horizon plus a metre), so its samples fall where the tree can go.
//!
//! **Shortcut.** ACP-RRT's path is a random tree branch; before it is executed, it is
//! shortened greedily: from each kept node, the latest later node that a straight motion
//! (same times, so never faster than the branch) reaches validly under the same radii
//! ([`cpnav_sampling::motion_is_valid`]) is kept next. The certificate is unchanged (every kept
//! motion is checked); the robot no longer zigzags along the branch. The baseline RRT's
//! paths are executed as planned (it is the paper's baseline).
//!
//! **Escape.** When every rung of the degraded-operation policy before it fails (for the
//! baseline: when not even the raw forecasts leave a motion), the robot takes the
//! [`escape_step`] of the crowd: standing still or a full step in one of 32 headings, whichever
//! ends farthest from every pedestrian's forecast one step ahead. (`cpnav-sampling`'s escape
//! maximises the clearance over the whole step, which is 0 for every candidate once the robot
//! already overlaps a pedestrian: it then stands still; the crowd's leaves.)

use crate::crowd::Forecast;
use crate::error::{CrowdError, Result};
use crate::grid::{SceneGrid, SippPolicy, plan_sipp_step};
use crate::mpc::{MpcSettings, plan_mpc_step_with};
use crate::protocol::{
    GOAL_TOLERANCE, HORIZON, MAX_SPEED, PEDESTRIAN_RADIUS, Pose, ROBOT_RADIUS, STEP_SECONDS,
};
use crate::robot::{Command, RobotModel};
use cpnav_conformal::Point2;
use cpnav_sampling::{
    Bounds, ConfidenceSchedule, Fallback, Footprint, Goal, Guarantee, PlannerKind, PlannerSettings,
    PredictedObstacle, Problem, Robot, RrtConfig, StepSetting, World, motion_is_valid, plan_step,
};
use rand::rngs::ChaCha8Rng;

/// Which planner drives the robot.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum CrowdPlanner {
    /// ACP-RRT: every motion checked against the conformally inflated predictions.
    AcpRrt,
    /// The baseline RRT: raw predictions, the conformal margin checked after planning.
    Rrt,
    /// Receding-horizon CP-SIPP on the scene's grid, confidence from the online layer.
    CpSipp,
    /// ACP-MPC: sampled command sequences of the robot itself against the conformally
    /// inflated forecasts (`crate::mpc`).
    AcpMpc,
    /// ECP-MPC as its public evaluation runs it (`crate::ecp`): a reference controller, with
    /// its own egocentric regions (ACI per candidate), not one of the paper's planners.
    EcpMpc,
}

impl CrowdPlanner {
    /// The name as the command line spells it.
    pub fn name(self) -> &'static str {
        match self {
            CrowdPlanner::AcpRrt => "acp-rrt",
            CrowdPlanner::Rrt => "rrt",
            CrowdPlanner::CpSipp => "cp-sipp",
            CrowdPlanner::AcpMpc => "acp-mpc",
            CrowdPlanner::EcpMpc => "ecp-mpc",
        }
    }

    /// The planner the command line names `name`, if any.
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL
            .into_iter()
            .chain([CrowdPlanner::EcpMpc])
            .find(|p| p.name() == name)
    }

    /// cpnav's four, in the order of the tables (the reference [`CrowdPlanner::EcpMpc`] is
    /// not among them).
    pub const ALL: [CrowdPlanner; 4] = [
        CrowdPlanner::AcpRrt,
        CrowdPlanner::Rrt,
        CrowdPlanner::CpSipp,
        CrowdPlanner::AcpMpc,
    ];
}

/// Settings of the planners.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct PlannerOptions {
    /// RRT iterations per replan.
    pub iterations: usize,
    /// The RRT's steering, goal bias, waits and commitment.
    pub rrt: RrtConfig,
    /// Baseline RRT: replans when the post-hoc check fails.
    pub posthoc_retries: usize,
    /// The degraded-operation policy when no plan keeps the full margin (ACP-RRT, CP-SIPP).
    pub fallback: Vec<Fallback>,
    /// CP-SIPP's cell side (m).
    pub cell: f64,
    /// CP-SIPP: the largest horizon a plan is certified over (`1..=H`).
    pub certify: usize,
    /// ACP-RRT: shorten the path before executing it (module docs).
    pub shortcut: bool,
    /// ACP-MPC's settings.
    pub mpc: MpcSettings,
}

impl Default for PlannerOptions {
    fn default() -> Self {
        PlannerOptions {
            iterations: 1000,
            rrt: RrtConfig {
                step: 2.0 * MAX_SPEED * STEP_SECONDS,
                goal_bias: 0.1,
                waits: true,
                commit: 3.0,
            },
            posthoc_retries: 3,
            fallback: cpnav_sampling::DEFAULT_FALLBACK.to_vec(),
            cell: crate::grid::DEFAULT_CELL,
            certify: HORIZON,
            shortcut: true,
            mpc: MpcSettings::default(),
        }
    }
}

impl PlannerOptions {
    /// Checks the options a caller may have set by hand (the fields are public): what the
    /// planners would otherwise meet as a NaN or a zero (a NaN `goal_bias` reached `rand`, a
    /// NaN bonus made ACP-MPC take the first sequence).
    ///
    /// # Errors
    /// [`CrowdError::BadParameter`] naming the field.
    pub fn validate(&self) -> Result<()> {
        let positive = |name: &str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(CrowdError::bad(name, v, "must be finite and > 0"))
            }
        };
        if self.iterations == 0 {
            return Err(CrowdError::bad("iterations", 0, "must be >= 1"));
        }
        positive("rrt.step", self.rrt.step)?;
        positive("cell", self.cell)?;
        if !(0.0..=1.0).contains(&self.rrt.goal_bias) {
            return Err(CrowdError::bad(
                "rrt.goal_bias",
                self.rrt.goal_bias,
                "must be in [0, 1]",
            ));
        }
        if !(self.rrt.commit.is_finite() && self.rrt.commit >= 0.0) {
            return Err(CrowdError::bad(
                "rrt.commit",
                self.rrt.commit,
                "must be finite and >= 0",
            ));
        }
        if !(1..=HORIZON).contains(&self.certify) {
            return Err(CrowdError::bad(
                "certify",
                self.certify,
                format!("must be in 1..={HORIZON}"),
            ));
        }
        let m = &self.mpc;
        if !(1..=HORIZON).contains(&m.first_steps) {
            return Err(CrowdError::bad(
                "mpc.first_steps",
                m.first_steps,
                format!("must be in 1..={HORIZON}"),
            ));
        }
        if m.depth == 0 {
            return Err(CrowdError::bad("mpc.depth", 0, "must be >= 1"));
        }
        if m.clear_depth > HORIZON {
            return Err(CrowdError::bad(
                "mpc.clear_depth",
                m.clear_depth,
                format!("must be in 0..={HORIZON}"),
            ));
        }
        if !m.certified_bonus.is_finite() {
            return Err(CrowdError::bad(
                "mpc.certified_bonus",
                m.certified_bonus,
                "must be finite",
            ));
        }
        Ok(())
    }
}

/// One planned crowd step.
#[derive(Debug, Clone, PartialEq)]
pub struct CrowdPlan {
    /// Planned positions at `t = 0, 1, ..., H` ahead (held at the plan's end).
    pub positions: Vec<Point2>,
    /// The guarantee of the step.
    pub guarantee: Guarantee,
    /// The radii planned with, `[h - 1]`.
    pub used: Vec<f64>,
    /// CP-SIPP: the certified horizon `h*`.
    pub certified: Option<usize>,
    /// RRT: tree size; CP-SIPP: states expanded; ACP-MPC: sequences scored.
    pub effort: u64,
    /// ACP-MPC: the unicycle command of the step, executed as planned instead of tracking
    /// `positions` (`None`: the robot tracks the plan).
    pub command: Option<Command>,
}

/// What a run's steps are planned with.
#[derive(Debug)]
pub(crate) struct StepPlanner {
    kind: CrowdPlanner,
    model: RobotModel,
    area: Bounds,
    robot: Robot,
    goal: Goal,
    schedule: ConfidenceSchedule,
    settings: PlannerSettings,
    fallback: Vec<Fallback>,
    grid: Option<SceneGrid>,
    confidence: f64,
    certify: usize,
    shortcut: bool,
    mpc: MpcSettings,
}

impl StepPlanner {
    /// The planner of a run in `area` from `start` to `goal` at confidence `1 - a`, for the
    /// robot `model`.
    pub(crate) fn new(
        kind: CrowdPlanner,
        model: RobotModel,
        options: &PlannerOptions,
        area: Bounds,
        start: Point2,
        goal: Point2,
        confidence: f64,
    ) -> Result<Self> {
        let robot = Robot::new(Footprint::disc(ROBOT_RADIUS)?, MAX_SPEED * STEP_SECONDS)?;
        let schedule = ConfidenceSchedule::new(confidence, confidence, HORIZON as f64)?;
        let grid = match kind {
            CrowdPlanner::CpSipp => Some(SceneGrid::new(&area, options.cell, start, goal)?),
            _ => None,
        };
        Ok(StepPlanner {
            kind,
            model,
            area,
            robot,
            goal: Goal {
                center: goal,
                radius: GOAL_TOLERANCE,
            },
            schedule,
            settings: PlannerSettings {
                horizon: HORIZON,
                iterations: options.iterations,
                time_limit_ms: None,
                rrt: options.rrt,
                posthoc_retries: options.posthoc_retries,
                // the rungs before `escape`: the crowd's own escape replaces the sampling
                // crate's, and it always finds a step, so no rung after it is ever tried
                // (module docs)
                fallback: options
                    .fallback
                    .iter()
                    .copied()
                    .take_while(|f| *f != Fallback::Escape)
                    .collect(),
            },
            fallback: options.fallback.clone(),
            grid,
            confidence,
            certify: options.certify,
            shortcut: options.shortcut,
            mpc: options.mpc,
        })
    }

    /// Plans one step from `pose` with the issued radii; `first_seen` is the normalized score's
    /// scale (empty on the max score), which only ACP-MPC plans with (`run_crowd` refuses the
    /// normalized score for the other planners before the run).
    pub(crate) fn plan(
        &self,
        pose: Pose,
        forecasts: &[Forecast],
        issued: &[f64],
        first_seen: &[f64],
        rng: &mut ChaCha8Rng,
    ) -> Result<CrowdPlan> {
        let start = pose.position();
        let h = issued.len();
        let hold = |mut p: Vec<Point2>| {
            let last = p.last().copied().unwrap_or(start);
            p.resize(h + 1, last);
            p.truncate(h + 1);
            p
        };
        let kind = match self.kind {
            CrowdPlanner::CpSipp => {
                let Some(grid) = &self.grid else {
                    return Err(CrowdError::bad(
                        "planner",
                        "cp-sipp",
                        "the grid was not built",
                    ));
                };
                let s = plan_sipp_step(
                    grid,
                    start,
                    self.goal.center,
                    forecasts,
                    issued,
                    &SippPolicy {
                        confidence: self.confidence,
                        fallback: &self.fallback,
                        certify: self.certify,
                    },
                )?;
                return Ok(CrowdPlan {
                    positions: hold(s.path),
                    guarantee: s.guarantee,
                    used: s.used,
                    certified: Some(s.certified),
                    effort: s.expanded,
                    command: None,
                });
            }
            CrowdPlanner::AcpMpc => {
                let radius = |j: usize, _: Point2| issued[j - 1];
                return self
                    .plan_per_position(pose, forecasts, h, &radius, first_seen)
                    .map(|(plan, _)| plan);
            }
            CrowdPlanner::AcpRrt => PlannerKind::AcpRrt,
            CrowdPlanner::Rrt => PlannerKind::Rrt,
            CrowdPlanner::EcpMpc => {
                return Err(CrowdError::bad(
                    "planner",
                    "ecp-mpc",
                    "plans with its own regions (crate::EcpMpc), not with issued radii",
                ));
            }
        };
        let predicted: Vec<PredictedObstacle> = forecasts
            .iter()
            .map(|f| {
                let mut positions = Vec::with_capacity(h + 1);
                positions.push(f.observed);
                positions.extend_from_slice(&f.path[..h.min(f.path.len())]);
                PredictedObstacle {
                    radius: PEDESTRIAN_RADIUS,
                    positions,
                }
            })
            .collect();
        let reach = h as f64 * self.robot.v_max + 1.0;
        let b = &self.area;
        let window = Bounds::new(
            [
                (start[0] - reach)
                    .max(b.min[0])
                    .min(start[0] - ROBOT_RADIUS),
                (start[1] - reach)
                    .max(b.min[1])
                    .min(start[1] - ROBOT_RADIUS),
            ],
            [
                (start[0] + reach)
                    .min(b.max[0])
                    .max(start[0] + ROBOT_RADIUS),
                (start[1] + reach)
                    .min(b.max[1])
                    .max(start[1] + ROBOT_RADIUS),
            ],
        )?;
        let world = World::new(window, Vec::new())?;
        let setting = StepSetting {
            world: &world,
            robot: &self.robot,
            goal: self.goal,
            schedule: self.schedule,
            planner: &self.settings,
        };
        let out = plan_step(&setting, kind, start, &predicted, issued, rng);
        if matches!(out.guarantee, Guarantee::Escape | Guarantee::Stuck)
            && self.fallback.contains(&Fallback::Escape)
        {
            let e = escape_step(start, forecasts, &self.area);
            return Ok(CrowdPlan {
                positions: hold(vec![start, e]),
                guarantee: Guarantee::Escape,
                used: vec![0.0; h],
                certified: None,
                effort: out.plan.nodes.len() as u64,
                command: None,
            });
        }
        let mut nodes: Vec<(Point2, f64)> =
            out.plan.path_nodes().iter().map(|n| (n.x, n.t)).collect();
        if self.shortcut && kind == PlannerKind::AcpRrt {
            let problem = Problem {
                world: &world,
                footprint: &self.robot.footprint,
                v_max: self.robot.v_max,
                start,
                goal: self.goal,
                obstacles: &predicted,
                radii: &out.used,
                schedule: self.schedule,
            };
            nodes = shortcut(&problem, &nodes);
        }
        // the regions the executed plan keeps: the baseline's, when its post-hoc check passed,
        // are the issued ones (cpnav-sampling reports 0, the radius it planned with)
        let used = match out.guarantee {
            Guarantee::Posthoc { passed: true } => issued.to_vec(),
            _ => out.used,
        };
        Ok(CrowdPlan {
            positions: (0..=h).map(|j| position_at(&nodes, j as f64)).collect(),
            guarantee: out.guarantee,
            used,
            certified: None,
            effort: out.plan.nodes.len() as u64,
            command: None,
        })
    }

    /// The goal's centre.
    pub(crate) fn goal(&self) -> Point2 {
        self.goal.center
    }

    /// Plans one ACP-MPC step with a radius per position (the egocentric score's) and the
    /// scale of a first-seen pedestrian's radius (the normalized score's; empty: 1); returns
    /// the plan and the radii issued at its positions.
    pub(crate) fn plan_per_position(
        &self,
        pose: Pose,
        forecasts: &[Forecast],
        horizon: usize,
        radius: &impl Fn(usize, Point2) -> f64,
        first_seen: &[f64],
    ) -> Result<(CrowdPlan, Vec<f64>)> {
        if self.kind != CrowdPlanner::AcpMpc {
            return Err(CrowdError::bad(
                "planner",
                self.kind.name(),
                "plans with one radius per horizon (a radius per position needs acp-mpc)",
            ));
        }
        let m = plan_mpc_step_with(
            pose,
            self.model,
            self.goal.center,
            forecasts,
            horizon,
            radius,
            first_seen,
            &self.area,
            &self.fallback,
            &self.mpc,
        )?;
        Ok((
            CrowdPlan {
                positions: m.positions,
                guarantee: m.guarantee,
                used: m.used,
                certified: Some(m.certified),
                effort: m.candidates as u64,
                command: (self.model == RobotModel::Unicycle).then_some(m.command),
            },
            m.issued,
        ))
    }
}

/// Headings tried by [`escape_step`] (besides standing still).
pub const ESCAPE_HEADINGS: usize = 32;

/// The crowd's escape: among standing still and full steps (`0.32 m`) in
/// [`ESCAPE_HEADINGS`] headings that stay in `area`, the one whose end is farthest from every
/// pedestrian's forecast one step ahead (ties: the first).
///
/// # Example
/// ```
/// use cpnav_crowd::{Forecast, ForecastKind, escape_step};
/// use cpnav_sampling::Bounds;
/// let ped = Forecast { ped: 1, observed: [0.5, 0.0], path: vec![[0.5, 0.0]], kind: ForecastKind::Model };
/// let area = Bounds::new([-5.0, -5.0], [5.0, 5.0])?;
/// let e = escape_step([0.0, 0.0], &[ped], &area);
/// assert!((e[0] + 0.32).abs() < 1e-12 && e[1].abs() < 1e-12); // straight away from it
/// # Ok::<(), cpnav_sampling::SamplingError>(())
/// ```
pub fn escape_step(start: Point2, forecasts: &[Forecast], area: &Bounds) -> Point2 {
    let d = MAX_SPEED * STEP_SECONDS;
    let far = |x: Point2| {
        forecasts
            .iter()
            .filter_map(|f| f.path.first())
            .map(|p| (x[0] - p[0]).hypot(x[1] - p[1]))
            .fold(f64::INFINITY, f64::min)
    };
    let mut best = (far(start), start);
    for i in 0..ESCAPE_HEADINGS {
        let a = std::f64::consts::TAU * i as f64 / ESCAPE_HEADINGS as f64;
        let x = [start[0] + d * a.cos(), start[1] + d * a.sin()];
        if !area.contains(x) {
            continue;
        }
        let c = far(x);
        if c > best.0 {
            best = (c, x);
        }
    }
    best.1
}

/// The greedy shortcut of a timed path (module docs): from each kept node, the latest later
/// node reachable by one valid motion.
pub fn shortcut(problem: &Problem<'_>, nodes: &[(Point2, f64)]) -> Vec<(Point2, f64)> {
    let Some(&first) = nodes.first() else {
        return Vec::new();
    };
    let mut out = vec![first];
    let mut i = 0;
    while i + 1 < nodes.len() {
        let mut j = nodes.len() - 1;
        while j > i + 1 && !motion_is_valid(problem, nodes[i], nodes[j]) {
            j -= 1;
        }
        out.push(nodes[j]);
        i = j;
    }
    out
}

/// The position `t` ahead along a timed path (straight between nodes, held at its end).
fn position_at(nodes: &[(Point2, f64)], t: f64) -> Point2 {
    for w in nodes.windows(2) {
        let ((a, ta), (b, tb)) = (w[0], w[1]);
        if t <= tb {
            let s = if tb > ta {
                ((t - ta) / (tb - ta)).clamp(0.0, 1.0)
            } else {
                1.0
            };
            return [a[0] + s * (b[0] - a[0]), a[1] + s * (b[1] - a[1])];
        }
    }
    nodes.last().map_or([f64::NAN; 2], |n| n.0)
}
