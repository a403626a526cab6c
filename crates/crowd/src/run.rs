//! One run of the protocol:
//!
//! ```text
//! x_0 = the scene's start pose; for t = 0, 1, ... while t < cap:
//!     observe the pedestrians at frame f_t: score every earlier prediction that targets t,
//!         feed the scores back to the online layer
//!     forecast every present pedestrian over 1..=12
//!     t < 15 (warm-up): stand still; the prediction only calibrates
//!     else: issue r_t(1..=12); plan (ACP-RRT, RRT, CP-SIPP or ACP-MPC); execute one step of
//!           0.4 s towards the plan's position one step ahead (unicycle or holonomic; ACP-MPC's
//!           unicycle executes its planned command itself)
//!     step k = t + 1: collisions against the true pedestrians at f_{t+1}; stop within 0.6 m
//! then score the issued regions whose truth comes after the end, from the tracks
//! ```
//!
//! With [`CrowdScore::Egocentric`] the regions are [`EgocentricConformal`]'s: ACP-MPC asks
//! for `r_t(h; x)` at the positions it considers, and the scores fed back are those at the
//! chosen plan's positions.

use crate::conformal::{CrowdConformal, MiscoverageReport, Scored};
use crate::crowd::{Crowd, Forecast, ForecastCounts};
use crate::ecp::{ECP_WINDOW, EcpMpc, EcpSettings};
use crate::egocentric::{Chosen, DEFAULT_EGOCENTRIC_WINDOW, EgocentricConformal};
use crate::error::{CrowdError, Result};
use crate::first_seen::first_seen_scale;
use crate::mpc::one_step_reach;
use crate::planner::{CrowdPlan, CrowdPlanner, PlannerOptions, StepPlanner};
use crate::protocol::{
    COLLISION_DISTANCE, GOAL_TOLERANCE, HORIZON, Pose, STEP_SECONDS, WARMUP_STEPS,
};
use crate::report::{CrowdReport, CrowdStep, guarantee_counts, is_degraded, is_feasible};
use crate::robot::{Command, RobotModel, Tracker, holonomic_step, integrate_unicycle};
use cpnav_conformal::online::{AcpBase, AcpSettings, GateSettings, Method};
use cpnav_conformal::{Miscoverage, Point2};
use cpnav_predict::{PredictionSource, Scene};
use rand::rngs::ChaCha8Rng;

/// Samples of the executed motion checked for collisions between two frames.
pub const MOTION_SAMPLES: usize = 20;

/// Settings of a run.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct CrowdSettings {
    /// The planner.
    pub planner: CrowdPlanner,
    /// The robot.
    pub robot: RobotModel,
    /// The target miscoverage `a` of every horizon's region.
    pub miscoverage: Miscoverage,
    /// The online conformal method.
    pub method: Method,
    /// Seed of the RRT's sampling (and of the gate's permutations, through `method`).
    pub seed: u64,
    /// The planners' settings.
    pub options: PlannerOptions,
    /// A step cap below the scene's (short runs, tests).
    pub max_steps: Option<usize>,
    /// Keep every step's forecasts in the log.
    pub record_predictions: bool,
    /// The predictions' source as reported (`cv`, `lstm`, `predictions:FILE`).
    pub predictor_label: String,
    /// Unicycle: the plan position the robot heads for, in steps ahead (it drives as far as
    /// the plan's first step).
    pub lookahead: usize,
    /// The nonconformity score of the regions.
    pub score: CrowdScore,
    /// [`CrowdScore::Egocentric`]: the window `W` of predictions its quantile is taken over.
    pub score_window: usize,
}

/// The nonconformity score of a run's conformal regions.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum CrowdScore {
    /// `R_t(h)`, the largest error over the pedestrians ([`CrowdConformal`]): one radius per
    /// horizon, the paper's score. Every planner.
    #[default]
    Max,
    /// ECP-MPC's egocentric score ([`EgocentricConformal`]): one radius per position and
    /// horizon. ACP-MPC with the method `acp` only.
    Egocentric,
    /// The max score with a first-seen pedestrian's error in units of its scale
    /// ([`crate::first_seen`], the scene's [`first_seen_scale`]): one radius per horizon,
    /// that scale times it around a pedestrian forecast standing. ACP-MPC only, any method.
    Normalized,
}

impl CrowdScore {
    /// Every score, in the command line's order.
    pub const ALL: [CrowdScore; 3] = [
        CrowdScore::Max,
        CrowdScore::Egocentric,
        CrowdScore::Normalized,
    ];

    /// The score the command line names `name`, if any.
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|c| c.name() == name)
    }

    /// `max`, `egocentric` or `normalized`.
    pub fn name(self) -> &'static str {
        match self {
            CrowdScore::Max => "max",
            CrowdScore::Egocentric => "egocentric",
            CrowdScore::Normalized => "normalized",
        }
    }

    /// `planner`'s name for files and benchmarks: the name itself with the max score (and for
    /// `ecp-mpc`, whose score is its own), `acp-mpc-egocentric` with the egocentric score,
    /// `acp-mpc-normalized` with the normalized one.
    ///
    /// ```
    /// use cpnav_crowd::{CrowdPlanner, CrowdScore};
    /// assert_eq!(CrowdScore::Max.tag(CrowdPlanner::Rrt), "rrt");
    /// assert_eq!(CrowdScore::Egocentric.tag(CrowdPlanner::AcpMpc), "acp-mpc-egocentric");
    /// assert_eq!(CrowdScore::Egocentric.tag(CrowdPlanner::EcpMpc), "ecp-mpc");
    /// assert_eq!(CrowdScore::Normalized.tag(CrowdPlanner::AcpMpc), "acp-mpc-normalized");
    /// ```
    pub fn tag(self, planner: CrowdPlanner) -> String {
        match self {
            // ECP-MPC has one score, its own
            CrowdScore::Egocentric | CrowdScore::Normalized if planner != CrowdPlanner::EcpMpc => {
                format!("{}-{}", planner.name(), self.name())
            }
            _ => planner.name().to_string(),
        }
    }
}

/// ACP's default step for the crowd (measured in `docs/crowd.md`).
pub const DEFAULT_ACP_STEP: f64 = 0.3;

/// ACP with the crowd's external base (see [`crate::CrowdConformal`]) and step `step`,
/// `lambda_1 = 1` clipped to `[0.01, 100]`.
pub fn acp_settings(step: f64) -> AcpSettings {
    AcpSettings {
        step,
        lambda0: 1.0,
        lambda_min: 0.01,
        lambda_max: 100.0,
        base: AcpBase::External,
    }
}

/// The default online method: the paper's calibration-free ACP, [`acp_settings`] with step
/// [`DEFAULT_ACP_STEP`]. (The gated pipeline is [`gate_method`]; `docs/crowd.md` says why it is
/// not the default with a 15-step warm-up.)
pub fn default_method() -> Method {
    Method::Acp(acp_settings(DEFAULT_ACP_STEP))
}

/// The paper's gated pipeline for the crowd: split conformal on the warm-up's scores until the
/// block-permutation KS gate (horizon 1, batches of 15 newly known scores, blocks of 3, level
/// 0.05 spent as `0.05 / 2^k` on batch `k`) rejects, then ACP ([`acp_settings`] with
/// `acp_step`, learning in the shadow from the start).
pub fn gate_method(acp_step: f64, seed: u64) -> Method {
    Method::Gate {
        gate: GateSettings {
            horizon: 1,
            window: WARMUP_STEPS,
            level: 0.05,
            block: Some(3),
            permutations: 999,
            seed,
        },
        acp: acp_settings(acp_step),
    }
}

impl CrowdSettings {
    /// The defaults: the unicycle, [`default_method`], [`PlannerOptions::default`], seed 0, the
    /// max score ([`CrowdPlanner::EcpMpc`]: its own egocentric score over [`ECP_WINDOW`]
    /// predictions).
    ///
    /// ```
    /// use cpnav_conformal::Miscoverage;
    /// use cpnav_crowd::{CrowdPlanner, CrowdScore, CrowdSettings, ECP_WINDOW};
    /// let a = Miscoverage::new(0.1)?;
    /// assert_eq!(CrowdSettings::new(CrowdPlanner::AcpMpc, a, "cv").score, CrowdScore::Max);
    /// let ecp = CrowdSettings::new(CrowdPlanner::EcpMpc, a, "cv");
    /// assert_eq!((ecp.score, ecp.score_window), (CrowdScore::Egocentric, ECP_WINDOW));
    /// # Ok::<(), cpnav_conformal::ConformalError>(())
    /// ```
    pub fn new(planner: CrowdPlanner, miscoverage: Miscoverage, predictor_label: &str) -> Self {
        let ecp = planner == CrowdPlanner::EcpMpc;
        CrowdSettings {
            planner,
            robot: RobotModel::Unicycle,
            miscoverage,
            method: default_method(),
            seed: 0,
            options: PlannerOptions::default(),
            max_steps: None,
            record_predictions: false,
            predictor_label: predictor_label.to_string(),
            lookahead: 1,
            score: if ecp {
                CrowdScore::Egocentric
            } else {
                CrowdScore::Max
            },
            score_window: if ecp {
                ECP_WINDOW
            } else {
                DEFAULT_EGOCENTRIC_WINDOW
            },
        }
    }
}

/// A run's conformal state, by score (one per run: the size difference does not matter).
#[expect(
    clippy::large_enum_variant,
    reason = "one value per run, matched every step"
)]
enum Regions {
    Max(CrowdConformal),
    Egocentric(EgocentricConformal),
    Ecp(EcpMpc),
}

impl Regions {
    fn new(settings: &CrowdSettings, scene: Scene) -> Result<Self> {
        let a = settings.miscoverage;
        if settings.planner == CrowdPlanner::EcpMpc {
            return Self::new_ecp(settings);
        }
        // a score whose regions only ACP-MPC plans with
        let needs_acp_mpc = |what: &str| {
            if settings.planner == CrowdPlanner::AcpMpc {
                return Ok(());
            }
            Err(CrowdError::bad(
                "score",
                settings.score.name(),
                format!(
                    "needs the planner acp-mpc, the only one with {what} (not {})",
                    settings.planner.name()
                ),
            ))
        };
        match settings.score {
            CrowdScore::Max => Ok(Regions::Max(CrowdConformal::new(
                settings.method,
                a,
                HORIZON,
            )?)),
            CrowdScore::Normalized => {
                needs_acp_mpc("a radius per pedestrian")?;
                let rho = first_seen_scale(scene);
                Ok(Regions::Max(
                    CrowdConformal::new(settings.method, a, HORIZON)?
                        .with_first_seen_scale(&rho)?,
                ))
            }
            CrowdScore::Egocentric => {
                needs_acp_mpc("a radius per position")?;
                let Method::Acp(acp) = settings.method else {
                    return Err(CrowdError::bad(
                        "score",
                        "egocentric",
                        format!("needs the method acp (not {})", settings.method.name()),
                    ));
                };
                Ok(Regions::Egocentric(EgocentricConformal::new(
                    acp,
                    a,
                    HORIZON,
                    settings.score_window,
                )?))
            }
        }
    }

    /// ECP-MPC's own regions: the egocentric score, ACI per candidate, the unicycle.
    fn new_ecp(settings: &CrowdSettings) -> Result<Self> {
        let refuse = |option: &str, value: &str, why: &str| {
            Err(CrowdError::bad(
                option,
                value,
                format!("{why} (planner ecp-mpc)"),
            ))
        };
        if settings.score != CrowdScore::Egocentric {
            return refuse(
                "score",
                settings.score.name(),
                "ECP-MPC scores egocentrically: needs the score egocentric",
            );
        }
        if settings.robot != RobotModel::Unicycle {
            return refuse(
                "robot",
                settings.robot.name(),
                "ECP-MPC drives the unicycle",
            );
        }
        if !matches!(settings.method, Method::Acp(_)) {
            return refuse(
                "method",
                settings.method.name(),
                "ECP-MPC runs its own ACI per candidate: needs the default method acp",
            );
        }
        let ecp = EcpSettings {
            window: settings.score_window,
            ..EcpSettings::default()
        };
        Ok(Regions::Ecp(EcpMpc::new(
            ecp,
            settings.miscoverage,
            HORIZON,
        )?))
    }

    fn observe(&mut self, now: i64, present: &[(i64, Point2)]) -> Result<Vec<Scored>> {
        match self {
            Regions::Max(c) => c.observe(now, present),
            Regions::Egocentric(e) => e.observe(now, present),
            Regions::Ecp(e) => e.observe(now, present),
        }
    }

    /// Issues the radii of step `t` and plans with them: the plan, and the radii issued for it
    /// (per horizon; the egocentric score's at the plan's positions).
    fn plan(
        &mut self,
        t: i64,
        planner: &StepPlanner,
        pose: Pose,
        forecasts: &[Forecast],
        rng: &mut ChaCha8Rng,
    ) -> Result<(CrowdPlan, Vec<f64>)> {
        match self {
            Regions::Max(c) => {
                let issued = c.issue(t)?;
                let plan = planner.plan(pose, forecasts, &issued, c.first_seen_scale(), rng)?;
                Ok((plan, issued))
            }
            Regions::Egocentric(e) => {
                let radius = |h: usize, x: Point2| e.radius(h, x);
                planner.plan_per_position(pose, forecasts, HORIZON, &radius, &[])
            }
            Regions::Ecp(e) => Ok(e.plan(pose, planner.goal(), forecasts)),
        }
    }

    /// Remembers the forecasts of step `t` with what was planned (`None` in the warm-up).
    fn remember(
        &mut self,
        t: i64,
        forecasts: Vec<Forecast>,
        planned: Option<(&CrowdPlan, &[f64])>,
    ) -> Result<()> {
        match self {
            Regions::Max(c) => {
                c.remember(t, forecasts, planned.map(|(p, _)| p.used.clone()));
                Ok(())
            }
            Regions::Egocentric(e) => e.remember(
                t,
                forecasts,
                planned.map(|(p, issued)| Chosen {
                    positions: p.positions[1..].to_vec(),
                    issued: issued.to_vec(),
                    used: p.used.clone(),
                }),
            ),
            Regions::Ecp(e) => {
                e.remember(t, forecasts, planned.is_some());
                Ok(())
            }
        }
    }

    fn report(&self) -> MiscoverageReport {
        match self {
            Regions::Max(c) => c.report(),
            Regions::Egocentric(e) => e.report(),
            Regions::Ecp(e) => e.report(),
        }
    }

    /// `ecp-mpc`'s settings and candidate miscoverage.
    fn ecp(&self) -> (Option<EcpSettings>, Option<f64>) {
        match self {
            Regions::Ecp(e) => (Some(e.settings()), e.candidate_miscoverage()),
            _ => (None, None),
        }
    }

    /// The normalized score's scale (`None` for the other scores).
    fn first_seen_scale(&self) -> Option<Vec<f64>> {
        match self {
            Regions::Max(c) if !c.first_seen_scale().is_empty() => {
                Some(c.first_seen_scale().to_vec())
            }
            _ => None,
        }
    }

    /// The step at whose observation the gate rejected (method `gate`, max score only).
    fn gate_switched_at(&self) -> Option<i64> {
        match self {
            Regions::Max(c) => c.gate_state().and_then(|g| g.switched_at),
            Regions::Egocentric(_) | Regions::Ecp(_) => None,
        }
    }
}

/// The clearance `min_i |x - p_i| - (0.4 + 1/sqrt 2)` (`+inf` with nobody).
fn clearance(x: Point2, peds: &[(i64, Point2)]) -> f64 {
    peds.iter()
        .map(|(_, p)| (x[0] - p[0]).hypot(x[1] - p[1]))
        .fold(f64::INFINITY, f64::min)
        - COLLISION_DISTANCE
}

/// The smallest clearance along a step: the robot at `MOTION_SAMPLES + 1` instants, each
/// pedestrian present at both frames on a straight line, one present at only one frame at
/// that end.
fn motion_clearance(
    robot_at: impl Fn(f64) -> Point2,
    before: &[(i64, Point2)],
    after: &[(i64, Point2)],
) -> f64 {
    let mut m = f64::INFINITY;
    for i in 0..=MOTION_SAMPLES {
        let s = i as f64 / MOTION_SAMPLES as f64;
        let x = robot_at(s);
        for &(ped, a) in before {
            let q = match after.iter().find(|(id, _)| *id == ped) {
                Some(&(_, b)) => [a[0] + s * (b[0] - a[0]), a[1] + s * (b[1] - a[1])],
                None if i == 0 => a,
                None => continue,
            };
            m = m.min((x[0] - q[0]).hypot(x[1] - q[1]));
        }
        if i == MOTION_SAMPLES {
            for &(ped, b) in after {
                if !before.iter().any(|(id, _)| *id == ped) {
                    m = m.min((x[0] - b[0]).hypot(x[1] - b[1]));
                }
            }
        }
    }
    m - COLLISION_DISTANCE
}

/// Runs the protocol once from sample index `start_index` of `crowd`'s scene (see the module
/// docs).
///
/// # Errors
/// [`CrowdError::StartPastData`] for a start after the tracks' last frame; a start whose
/// run would reach frame ids past `i64::MAX` (a tracks file with huge frame ids); bad settings
/// (method parameters, cell size, a step cap of 0 or above the scene's, a method that the 15-step warm-up leaves
/// without a finite radius at the target, e.g. `split` at 0.05); a predictor's failure.
pub fn run_crowd(
    crowd: &Crowd,
    start_index: usize,
    source: PredictionSource<'_>,
    settings: &CrowdSettings,
) -> Result<CrowdReport> {
    let spec = *crowd.spec();
    let first = match spec.checked_frame_at(start_index, 0) {
        Some(f) if f <= crowd.last_frame() => f,
        past => {
            return Err(CrowdError::StartPastData {
                file: spec.tracks_path(),
                start_index,
                frame: past.unwrap_or(i64::MAX),
                last: crowd.last_frame(),
            });
        }
    };
    let cap = settings.max_steps.unwrap_or(spec.max_steps);
    if cap == 0 {
        return Err(CrowdError::bad("max-steps", 0, "must be >= 1"));
    }
    if cap > spec.max_steps {
        return Err(CrowdError::bad(
            "max-steps",
            cap,
            format!(
                "a cap below the scene's: at most {} on {}",
                spec.max_steps,
                spec.scene.name()
            ),
        ));
    }
    // every frame the run reads, to the forecasts' truth past its last step, is an i64
    if spec
        .checked_frame_at(
            start_index,
            i64::try_from(cap.saturating_add(HORIZON + 1)).unwrap_or(i64::MAX),
        )
        .is_none()
    {
        return Err(CrowdError::bad(
            "start-index",
            start_index,
            "the run's frame ids would overflow an i64",
        ));
    }
    settings.options.validate()?;
    let a = settings.miscoverage;
    // the warm-up's predictions are the calibration: split, PID, the gate and ACP on the
    // calibrated base need enough of them for a finite radius
    settings.method.check_warmup(WARMUP_STEPS, a)?;
    let mut conformal = Regions::new(settings, spec.scene)?;
    let planner = StepPlanner::new(
        settings.planner,
        settings.robot,
        &settings.options,
        *crowd.bounds(),
        spec.start.position(),
        spec.goal,
        a.confidence(),
    )?;
    let mut rng = cpnav_sampling::rng_from_seed(
        settings
            .seed
            .wrapping_mul(0x9E37_79B9_7F4A_7C15)
            .wrapping_add(start_index as u64),
    );
    let frame = |t: i64| spec.frame_at(start_index, t);
    let mut pose = spec.start;
    let mut tracker = Tracker::default();
    let mut log: Vec<CrowdStep> = Vec::new();
    let mut counts = ForecastCounts::default();
    let mut path_length = 0.0;
    let mut reached = false;
    let mut t: i64 = 0;
    let deliver = |log: &mut Vec<CrowdStep>, scored: Vec<Scored>| {
        for s in scored {
            if let Some(step) = log.get_mut(s.made_at as usize)
                && let Some(slot) = step.scores.get_mut(s.h - 1)
            {
                *slot = Some(s.score);
            }
        }
    };
    while (t as usize) < cap {
        let now = crowd.pedestrians(frame(t));
        let scored = conformal.observe(t, now)?;
        deliver(&mut log, scored);
        let forecasts = crowd.forecast(source, frame(t), HORIZON)?;
        counts.add(&forecasts);
        let planning = t as usize >= WARMUP_STEPS;
        let (plan, issued) = if planning {
            let (plan, issued) = conformal.plan(t, &planner, pose, &forecasts, &mut rng)?;
            (Some(plan), issued)
        } else {
            (None, Vec::new())
        };
        let recorded = settings.record_predictions.then(|| forecasts.clone());
        conformal.remember(t, forecasts, plan.as_ref().map(|p| (p, &issued[..])))?;
        // execute one step
        let start = pose;
        let (next, command) = match &plan {
            None => (pose, Command::default()),
            // ACP-MPC's unicycle: the planned command itself
            Some(CrowdPlan {
                command: Some(c), ..
            }) => (integrate_unicycle(pose, *c, STEP_SECONDS), *c),
            Some(p) => {
                let target = p.positions.get(1).copied().unwrap_or(pose.position());
                match settings.robot {
                    RobotModel::Holonomic => holonomic_step(pose, target),
                    RobotModel::Unicycle => {
                        let ahead = p.positions[1..]
                            .iter()
                            .copied()
                            .find(|q| (q[0] - pose.x).hypot(q[1] - pose.y) > 1e-9);
                        // aim along the plan `lookahead` steps ahead, as far as its first step
                        let aim = p.positions[settings.lookahead.clamp(1, p.positions.len() - 1)];
                        let reach = (target[0] - pose.x).hypot(target[1] - pose.y);
                        let (ax, ay) = (aim[0] - pose.x, aim[1] - pose.y);
                        let d = ax.hypot(ay);
                        let goal_point = if d > 1e-9 {
                            [pose.x + reach * ax / d, pose.y + reach * ay / d]
                        } else {
                            target
                        };
                        let c = tracker.command(pose, goal_point, ahead);
                        (integrate_unicycle(pose, c, STEP_SECONDS), c)
                    }
                }
            }
        };
        let robot_at = |s: f64| -> Point2 {
            match settings.robot {
                RobotModel::Holonomic => [
                    start.x + s * (next.x - start.x),
                    start.y + s * (next.y - start.y),
                ],
                RobotModel::Unicycle => {
                    integrate_unicycle(start, command, s * STEP_SECONDS).position()
                }
            }
        };
        let after = crowd.pedestrians(frame(t + 1));
        let end_clearance = clearance(next.position(), after);
        let cornered = planning
            && end_clearance < 0.0
            && one_step_reach(start, settings.robot)
                .into_iter()
                .all(|x| clearance(x, after) < 0.0);
        let along = motion_clearance(robot_at, now, after).min(end_clearance);
        // the length of the motion: the unicycle's arc, the holonomic robot's segment
        path_length += match settings.robot {
            RobotModel::Unicycle => command.linear.abs() * STEP_SECONDS,
            RobotModel::Holonomic => (next.x - start.x).hypot(next.y - start.y),
        };
        pose = next;
        log.push(CrowdStep {
            step: t as usize + 1,
            t,
            frame: frame(t + 1),
            pose,
            command,
            guarantee: plan.as_ref().map(|p| p.guarantee),
            feasible: plan.as_ref().map(|p| is_feasible(p.guarantee)),
            radii: issued,
            used: plan.as_ref().map_or_else(Vec::new, |p| p.used.clone()),
            scores: if planning {
                vec![None; HORIZON]
            } else {
                Vec::new()
            },
            plan: plan.as_ref().map_or_else(Vec::new, |p| p.positions.clone()),
            certified_horizon: plan.as_ref().and_then(|p| p.certified),
            pedestrians: after.len(),
            clearance: end_clearance,
            collision: end_clearance < 0.0,
            cornered,
            motion_clearance: along,
            motion_collision: along < 0.0,
            predictions: recorded,
        });
        tracing::debug!(
            scene = spec.scene.name(),
            t,
            guarantee = plan.as_ref().map(|p| p.guarantee.label()),
            clearance = end_clearance,
            "crowd step"
        );
        t += 1;
        if (pose.x - spec.goal[0]).hypot(pose.y - spec.goal[1]) <= GOAL_TOLERANCE {
            reached = true;
            break;
        }
    }
    let steps = t as usize;
    // score the issued regions whose truth comes after the end (the data exists)
    for u in t..=t + HORIZON as i64 {
        let scored = conformal.observe(u, crowd.pedestrians(frame(u)))?;
        deliver(&mut log, scored);
    }
    let planning: Vec<&CrowdStep> = log.iter().filter(|s| s.guarantee.is_some()).collect();
    let (ecp, candidate_miscoverage) = conformal.ecp();
    let infeasible = planning
        .iter()
        .filter(|s| s.feasible == Some(false))
        .count();
    let collisions = log.iter().filter(|s| s.collision).count();
    let motion = log.iter().filter(|s| s.motion_collision).count();
    let warmup = steps.min(WARMUP_STEPS);
    let warmup_collisions = log
        .iter()
        .filter(|s| s.collision && s.guarantee.is_none())
        .count();
    let ratio = |x: usize, n: usize| if n == 0 { 0.0 } else { x as f64 / n as f64 };
    let sipp = matches!(
        settings.planner,
        CrowdPlanner::CpSipp | CrowdPlanner::AcpMpc | CrowdPlanner::EcpMpc
    ) && !planning.is_empty();
    // the leading steps that keep the full margin: none on a degraded, escape or stuck step
    // (its certified horizon in the log is measured at the radii it kept)
    let certified: Vec<usize> = planning
        .iter()
        .filter_map(|s| {
            let full = s.guarantee.is_some_and(is_feasible);
            s.certified_horizon.map(|h| if full { h } else { 0 })
        })
        .collect();
    Ok(CrowdReport {
        scene: spec.scene.name(),
        planner: settings.planner.name(),
        start_index,
        steps,
        reached,
        exit_time: steps,
        collision_ratio: ratio(collisions, steps),
        collision_ratio_after_warmup: ratio(collisions - warmup_collisions, steps - warmup),
        infeasible_ratio: ratio(infeasible, planning.len()),
        miscoverage: conformal.report(),
        degraded_steps: planning
            .iter()
            .filter(|s| s.guarantee.is_some_and(is_degraded))
            .count(),
        robot: settings.robot.name(),
        predictor: settings.predictor_label.clone(),
        method: settings.method,
        ecp,
        mpc: (settings.planner == CrowdPlanner::AcpMpc).then_some(settings.options.mpc),
        candidate_miscoverage,
        score: settings.score,
        score_window: (settings.score == CrowdScore::Egocentric).then_some(settings.score_window),
        first_seen_scale: conformal.first_seen_scale(),
        seed: settings.seed,
        max_steps: cap,
        warmup_steps: warmup,
        planning_steps: planning.len(),
        infeasible_steps: infeasible,
        collision_steps: collisions,
        warmup_collision_steps: warmup_collisions,
        cornered_collision_steps: log.iter().filter(|s| s.cornered).count(),
        motion_collision_steps: motion,
        motion_collision_ratio: ratio(motion, steps),
        min_clearance: log
            .iter()
            .map(|s| s.clearance)
            .fold(f64::INFINITY, f64::min),
        path_length,
        guarantees: guarantee_counts(&log),
        full_horizon_infeasible_ratio: sipp.then(|| {
            ratio(
                certified.iter().filter(|&&h| h < HORIZON).count(),
                planning.len(),
            )
        }),
        mean_certified_horizon: sipp
            .then(|| certified.iter().sum::<usize>() as f64 / planning.len() as f64),
        gate_switched_at: conformal.gate_switched_at(),
        forecasts: counts,
        frames: [first, frame(steps as i64)],
        final_pose: pose,
        log,
    })
}
