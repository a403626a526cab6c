//! The RRT scenario file (TOML), documented in `docs/rrt-scenario.md`.
//!
//! [`load_scenario`] reads and validates a file into a [`Scenario`]; every error names the
//! file and the key at fault. Relative paths (scores, URDF, tracks) are relative to the
//! scenario file.

use crate::calibration::{
    GroupedSimulation, MotionGroups, simulate_calibration, simulate_grouped_calibration,
};
use crate::checks;
use crate::closed_loop::scenario::{
    DEFAULT_FALLBACK, Fallback, GateSpec, PlannerSettings, PredictorChoice, Scenario,
};
use crate::conformal::{AcpConfig, BaseKind, ConformalLayer};
use crate::error::{Result, SamplingError};
use crate::obstacles::{MovingObstacle, ObstacleMotion, ReplaySource, Shift, replay_track};
use crate::robot::{Footprint, Robot, footprint_from_urdf_file};
use crate::rrt::{Goal, RrtConfig};
use crate::schedule::ConfidenceSchedule;
use crate::world::{Bounds, StaticShape, World};
use cpnav_conformal::{Miscoverage, Point2, ScoreTable};
use cpnav_predict::{ConstantVelocity, ExternalPredictions, Predictor, PredictorName, Scene};
use serde::Deserialize;
use std::path::{Path, PathBuf};

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawScenario {
    world: RawWorld,
    robot: RawRobot,
    goal: RawGoal,
    planner: RawPlanner,
    confidence: RawConfidence,
    conformal: RawConformal,
    #[serde(default)]
    acp: Option<RawAcp>,
    #[serde(default)]
    gate: Option<RawGate>,
    #[serde(default)]
    predictor: Option<RawPredictor>,
    #[serde(default)]
    history: Option<usize>,
    #[serde(default, rename = "obstacle")]
    obstacles: Vec<RawObstacle>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawWorld {
    bounds: [Point2; 2],
    #[serde(default, rename = "static")]
    statics: Vec<RawStatic>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields, tag = "shape", rename_all = "kebab-case")]
enum RawStatic {
    Disc {
        center: Point2,
        radius: f64,
    },
    Box {
        center: Point2,
        half_extents: [f64; 2],
        #[serde(default)]
        angle_deg: f64,
    },
    Polygon {
        points: Vec<Point2>,
    },
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawRobot {
    start: Point2,
    v_max: f64,
    #[serde(default)]
    radius: Option<f64>,
    #[serde(default)]
    footprint: Option<Vec<Point2>>,
    #[serde(default)]
    urdf: Option<PathBuf>,
    #[serde(default)]
    base_link: Option<String>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawGoal {
    center: Point2,
    radius: f64,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawPlanner {
    horizon: usize,
    iterations: usize,
    max_steps: usize,
    #[serde(default)]
    step: Option<f64>,
    #[serde(default)]
    goal_bias: Option<f64>,
    #[serde(default)]
    posthoc_retries: Option<usize>,
    #[serde(default)]
    time_limit_ms: Option<f64>,
    #[serde(default)]
    waits: Option<bool>,
    #[serde(default)]
    commit: Option<f64>,
    #[serde(default)]
    fallback: Option<Vec<String>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawPredictor {
    #[serde(default)]
    name: Option<String>,
    #[serde(default)]
    predictions: Option<PathBuf>,
}

#[derive(Deserialize)]
#[serde(untagged, expecting = "gate.block: a length >= 1 or \"auto\"")]
enum RawBlock {
    Length(usize),
    Auto(String),
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawConfidence {
    start: f64,
    end: f64,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawConformal {
    miscoverage: f64,
    #[serde(default)]
    scores: Option<PathBuf>,
    #[serde(default)]
    simulate: Option<RawSimulate>,
    #[serde(default)]
    parked_step: Option<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSimulate {
    samples: usize,
    seed: u64,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawAcp {
    #[serde(default)]
    levels: Option<toml::Value>,
    #[serde(default)]
    kappa: Option<f64>,
    #[serde(default)]
    base: Option<String>,
    #[serde(default)]
    base_scale: Option<toml::Value>,
    #[serde(default)]
    lambda0: Option<f64>,
    #[serde(default)]
    lambda_min: Option<f64>,
    #[serde(default)]
    lambda_max: Option<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawGate {
    #[serde(default = "yes")]
    enabled: bool,
    #[serde(default = "one")]
    horizon: usize,
    warmup: usize,
    level: f64,
    #[serde(default)]
    block: Option<RawBlock>,
    permutations: usize,
}

fn yes() -> bool {
    true
}
fn one() -> usize {
    1
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawShift {
    step: i64,
    noise: f64,
    #[serde(default)]
    turn_probability: f64,
    #[serde(default)]
    turn_deg: f64,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields, tag = "motion", rename_all = "kebab-case")]
enum RawMotion {
    Scripted {
        path: Vec<Point2>,
    },
    NoisyVelocity {
        start: Point2,
        velocity: Point2,
        noise: f64,
        #[serde(default)]
        shift: Option<RawShift>,
    },
    Replay {
        tracks: PathBuf,
        ped: i64,
        frame_start: i64,
        #[serde(default)]
        scale: Option<f64>,
        #[serde(default)]
        offset: Option<Point2>,
    },
}

#[derive(Deserialize)]
struct RawObstacle {
    radius: f64,
    #[serde(flatten)]
    motion: RawMotion,
}

/// Parses scenario text; `file` names the source in errors and anchors relative paths.
///
/// # Errors
/// [`SamplingError::Scenario`] for TOML syntax, unknown or missing keys and bad values (the
/// message names the key); errors reading referenced files.
pub fn parse_scenario(text: &str, file: &Path) -> Result<Scenario> {
    parse_scenario_with(text, file, None)
}

/// [`parse_scenario`] with the file's predictor replaced by `predictor` (`cpnav rrt
/// --predictor`): the replacement also simulates `[conformal.simulate]`'s calibration, so the
/// radii come from its own errors. A relative `lstm:MODEL` path of the replacement is the
/// caller's (not relative to the scenario file).
///
/// # Errors
/// As [`parse_scenario`]; the file's own `[predictor]` is still checked.
pub fn parse_scenario_with(
    text: &str,
    file: &Path,
    predictor: Option<PredictorName>,
) -> Result<Scenario> {
    let replacement = predictor;
    let err = |reason: String| SamplingError::Scenario {
        file: file.to_path_buf(),
        reason,
    };
    let raw: RawScenario = toml::from_str(text).map_err(|e| {
        let line = e
            .span()
            .map(|s| text[..s.start.min(text.len())].matches('\n').count() + 1);
        let msg = e.message().replace('\n', " ");
        match line {
            Some(l) => err(format!("line {l}: {msg}")),
            None => err(msg),
        }
    })?;
    let base = file.parent().unwrap_or(Path::new("."));
    let rel = |p: &Path| {
        if p.is_absolute() {
            p.to_path_buf()
        } else {
            base.join(p)
        }
    };
    let wrap = |e: SamplingError| match e {
        SamplingError::Scenario { .. }
        | SamplingError::Tracks { .. }
        | SamplingError::Urdf { .. } => e,
        SamplingError::Conformal(cpnav_conformal::ConformalError::Csv { .. })
        | SamplingError::Conformal(cpnav_conformal::ConformalError::Io { .. }) => e,
        other => err(other.to_string()),
    };

    let limit = 1e9;
    if raw
        .world
        .bounds
        .iter()
        .flatten()
        .any(|v| v.is_nan() || v.abs() > limit)
    {
        return Err(err(format!(
            "world.bounds = {:?}: coordinates must be finite and within +-1e9",
            raw.world.bounds
        )));
    }
    let bounds = Bounds::new(raw.world.bounds[0], raw.world.bounds[1]).map_err(wrap)?;
    let statics = raw
        .world
        .statics
        .into_iter()
        .map(|s| match s {
            RawStatic::Disc { center, radius } => StaticShape::Disc { center, radius },
            RawStatic::Box {
                center,
                half_extents,
                angle_deg,
            } => StaticShape::Box {
                center,
                half_extents,
                angle: angle_deg.to_radians(),
            },
            RawStatic::Polygon { points } => StaticShape::Polygon { points },
        })
        .collect();
    let world = World::new(bounds, statics).map_err(|e| match e {
        SamplingError::BadParameter {
            name,
            value,
            reason,
        } => err(format!("world.{name} = {value}: {reason}")),
        SamplingError::BadShape { name, reason } => err(format!("world.{name}: {reason}")),
        other => err(other.to_string()),
    })?;

    let footprint = match (raw.robot.radius, raw.robot.footprint, raw.robot.urdf) {
        (Some(r), None, None) => Footprint::disc(r).map_err(wrap)?,
        (None, Some(points), None) => Footprint::polygon(&points).map_err(wrap)?,
        (None, None, Some(urdf)) => {
            footprint_from_urdf_file(&rel(&urdf), raw.robot.base_link.as_deref()).map_err(wrap)?
        }
        _ => {
            return Err(err(
                "robot: give exactly one of robot.radius, robot.footprint, robot.urdf".into(),
            ));
        }
    };
    let robot = Robot::new(footprint, raw.robot.v_max).map_err(wrap)?;
    if !(raw.robot.start[0].is_finite() && raw.robot.start[1].is_finite()) {
        return Err(err("robot.start: coordinates must be finite".into()));
    }
    if !world.placement_is_free(&robot.footprint, raw.robot.start) {
        return Err(err(format!(
            "robot.start = {:?}: the robot leaves the bounds or touches a static obstacle",
            raw.robot.start
        )));
    }
    let goal_ok = raw.goal.radius.is_finite()
        && raw.goal.radius > 0.0
        && raw.goal.center[0].is_finite()
        && raw.goal.center[1].is_finite();
    if !goal_ok {
        return Err(err(
            "goal: center must be finite and radius finite and > 0".into()
        ));
    }
    let goal = Goal {
        center: raw.goal.center,
        radius: raw.goal.radius,
    };
    if !world.bounds().contains(goal.center) {
        return Err(err(format!(
            "goal.center = {:?}: outside world.bounds",
            goal.center
        )));
    }
    if !world.placement_is_free(&robot.footprint, goal.center) {
        return Err(err(format!(
            "goal.center = {:?}: the robot there leaves the bounds or touches a static obstacle",
            goal.center
        )));
    }

    let p = raw.planner;
    checks::check_budget(p.horizon, p.iterations).map_err(wrap)?;
    checks::check_steps(p.max_steps, p.horizon).map_err(wrap)?;
    let rrt = RrtConfig {
        step: p.step.unwrap_or(RrtConfig::default().step),
        goal_bias: p.goal_bias.unwrap_or(RrtConfig::default().goal_bias),
        waits: p.waits.unwrap_or(RrtConfig::default().waits),
        commit: p.commit.unwrap_or(RrtConfig::default().commit),
    };
    let fallback = match &p.fallback {
        None => DEFAULT_FALLBACK.to_vec(),
        Some(rungs) => rungs
            .iter()
            .map(|r| parse_fallback(r).map_err(|m| err(format!("planner.fallback: {r:?}: {m}"))))
            .collect::<Result<Vec<_>>>()?,
    };
    let planner = PlannerSettings {
        horizon: p.horizon,
        iterations: p.iterations,
        time_limit_ms: p.time_limit_ms,
        rrt,
        posthoc_retries: p.posthoc_retries.unwrap_or(3),
        fallback,
    };
    planner.check().map_err(wrap)?;
    let schedule =
        ConfidenceSchedule::new(raw.confidence.start, raw.confidence.end, p.horizon as f64)
            .map_err(wrap)?;

    let predictor = match raw.predictor {
        None => PredictorChoice::Named(PredictorName::ConstantVelocity),
        Some(RawPredictor {
            name: Some(name),
            predictions: None,
        }) => match name
            .parse()
            .map_err(|e| err(format!("predictor.name: {e}")))?
        {
            // a model file relative to the scenario, as every path of the file
            PredictorName::Lstm(Some(model)) => {
                PredictorChoice::Named(PredictorName::Lstm(Some(rel(&model))))
            }
            other => PredictorChoice::Named(other),
        },
        Some(RawPredictor {
            name: None,
            predictions: Some(file),
        }) => {
            let file = rel(&file);
            let predictions = ExternalPredictions::read(&file)
                .map_err(|e| err(format!("predictor.predictions: {e}")))?;
            PredictorChoice::External { file, predictions }
        }
        Some(_) => {
            return Err(err(
                "predictor: give exactly one of predictor.name, predictor.predictions".into(),
            ));
        }
    };
    let predictor = replacement.map_or(predictor, PredictorChoice::Named);
    let history = raw.history.unwrap_or(8);
    checks::check_history(history).map_err(wrap)?;
    if raw.obstacles.is_empty() {
        return Err(err("obstacle: need at least one [[obstacle]]".into()));
    }
    let mut obstacles = Vec::with_capacity(raw.obstacles.len());
    let mut replay_scenes: Vec<Option<Scene>> = Vec::new();
    for (i, o) in raw.obstacles.into_iter().enumerate() {
        let name = format!("obstacle[{i}]");
        let motion = match o.motion {
            RawMotion::Scripted { path } => ObstacleMotion::Scripted { path },
            RawMotion::NoisyVelocity {
                start,
                velocity,
                noise,
                shift,
            } => ObstacleMotion::NoisyVelocity {
                start,
                velocity,
                noise,
                shift: shift.map(|s| Shift {
                    step: s.step,
                    noise: s.noise,
                    turn_probability: s.turn_probability,
                    turn_deg: s.turn_deg,
                }),
            },
            RawMotion::Replay {
                tracks,
                ped,
                frame_start,
                scale,
                offset,
            } => {
                let scale = scale.unwrap_or(1.0);
                let offset = offset.unwrap_or([0.0, 0.0]);
                if !(scale.is_finite() && scale > 0.0) {
                    return Err(err(format!(
                        "{name}.scale = {scale}: must be finite and > 0"
                    )));
                }
                if !offset.iter().all(|v| v.is_finite()) {
                    return Err(err(format!(
                        "{name}.offset = {offset:?}: coordinates must be finite"
                    )));
                }
                let file = rel(&tracks);
                let scene = Scene::of_tracks_file(&file);
                replay_scenes.push(scene);
                // the predictor's error names the tracks file (and its line)
                let data = cpnav_predict::Tracks::read(&file)
                    .map_err(|e| err(format!("{name}.tracks: {e}")))?;
                let source = ReplaySource {
                    ped,
                    frame_start,
                    frame_step: cpnav_predict::FRAME_STEP,
                    scale,
                    offset,
                };
                let (positions, history_len) = replay_track(&data, &file, &source, history)
                    .map_err(|e| err(format!("{name}.ped: {e}")))?;
                // the map into the world overflows for a scale or offset near f64::MAX: a
                // position, or the step between two (what a predictor differences)
                let overflow = positions
                    .iter()
                    .copied()
                    .find(|q| !(q[0].is_finite() && q[1].is_finite()))
                    .or_else(|| {
                        crate::obstacles::first_infinite_step(&positions).map(|k| positions[k])
                    });
                if let Some(q) = overflow {
                    return Err(err(format!(
                        "{name}.scale = {scale:?}, {name}.offset = {offset:?}: map a tracked \
                         position to {q:?}, too large for finite positions and steps"
                    )));
                }
                ObstacleMotion::Replay {
                    positions,
                    history_len,
                    source: Some(source),
                }
            }
        };
        let obstacle = MovingObstacle {
            radius: o.radius,
            motion,
        };
        obstacle.validate(&name).map_err(wrap)?;
        obstacles.push(obstacle);
    }
    checks::check_obstacle_sizes(obstacles.len(), p.horizon, p.max_steps, history).map_err(wrap)?;

    let c = raw.conformal;
    let miscoverage =
        Miscoverage::new(c.miscoverage).map_err(|e| err(format!("conformal.miscoverage: {e}")))?;
    if c.parked_step.is_some() && c.simulate.is_none() {
        return Err(err(
            "conformal.parked_step needs [conformal.simulate]: a scores file does not say which \
             obstacles were parked"
                .into(),
        ));
    }
    let mut groups = None;
    let calibration = match (c.scores, c.simulate) {
        (Some(path), None) => ScoreTable::read_csv(rel(&path))?,
        (None, Some(sim)) => {
            // the simulation's size (samples, positions), before its predictor is built
            crate::calibration::check_simulation_size(
                &obstacles,
                history,
                p.horizon,
                sim.samples,
                c.parked_step.map(|_| p.max_steps),
            )
            .map_err(wrap)?;
            let model: Box<dyn Predictor> = match &predictor {
                PredictorChoice::Named(PredictorName::Lstm(None)) => PredictorName::Lstm(None)
                    .build_for_scene(Scene::Eth)
                    .map_err(|e| err(format!("predictor.name: {e}")))?,
                PredictorChoice::Named(n) => n
                    .build(Path::new(""))
                    .map_err(|e| err(format!("predictor.name: {e}")))?,
                PredictorChoice::External { .. } => Box::new(ConstantVelocity),
            };
            match c.parked_step {
                Some(parked_step) => {
                    let spec = GroupedSimulation {
                        history,
                        horizon: p.horizon,
                        samples: sim.samples,
                        seed: sim.seed,
                        max_steps: p.max_steps,
                        parked_step,
                    };
                    let (pooled, g) = simulate_grouped_calibration(
                        &obstacles,
                        world.bounds(),
                        model.as_ref(),
                        &spec,
                    )
                    .map_err(wrap)?;
                    groups = Some(g);
                    pooled
                }
                None => simulate_calibration(
                    &obstacles,
                    world.bounds(),
                    history,
                    p.horizon,
                    sim.samples,
                    model.as_ref(),
                    sim.seed,
                )
                .map_err(wrap)?,
            }
        }
        _ => {
            return Err(err(
                "conformal: give exactly one of conformal.scores, [conformal.simulate]".into(),
            ));
        }
    };
    let defaults = AcpConfig::default();
    let acp = match raw.acp {
        None => defaults,
        Some(a) => {
            if a.levels.is_some() || a.base_scale.is_some() {
                return Err(err(
                    "acp.levels and acp.base_scale are no longer read: every horizon k has one \
                     region at the schedule's confidence c(k - 1), and ACP's base is set by \
                     acp.base (\"calibrated\" or \"d-min\"); see docs/rrt-scenario.md"
                        .into(),
                ));
            }
            AcpConfig {
                kappa: a.kappa.unwrap_or(defaults.kappa),
                lambda0: a.lambda0.unwrap_or(defaults.lambda0),
                lambda_min: a.lambda_min.unwrap_or(defaults.lambda_min),
                lambda_max: a.lambda_max.unwrap_or(defaults.lambda_max),
                base: match a.base.as_deref() {
                    None | Some("calibrated") => BaseKind::Calibrated,
                    Some("d-min") => BaseKind::DMin,
                    Some(other) => {
                        return Err(err(format!(
                            "acp.base = {other:?}: expected \"calibrated\" or \"d-min\""
                        )));
                    }
                },
            }
        }
    };
    // ACP's own checks name its settings (`step`); these name the scenario's keys
    acp.check().map_err(wrap)?;
    let gate = match raw.gate {
        Some(g) if g.enabled => {
            checks::check_gate_sizes(g.warmup, g.permutations).map_err(wrap)?;
            let block = match g.block {
                None => None,
                Some(RawBlock::Length(b)) => Some(b),
                Some(RawBlock::Auto(a)) if a == "auto" => None,
                Some(RawBlock::Auto(a)) => {
                    return Err(err(format!(
                        "gate.block = {a:?}: expected a length >= 1 or \"auto\""
                    )));
                }
            };
            let spec = GateSpec {
                horizon: g.horizon,
                warmup: g.warmup,
                level: g.level,
                block,
                permutations: g.permutations,
            };
            // with Mondrian groups, each group's gate tests against its own scores
            let fewest = MotionGroups::fewest_samples(groups.as_ref(), &calibration);
            spec.check(p.horizon, fewest).map_err(wrap)?;
            Some(spec)
        }
        _ => None,
    };
    // validate the conformal layer now, so that bad values are input errors naming the key
    let settings = gate.map(|g| cpnav_conformal::online::GateSettings {
        horizon: g.horizon,
        window: g.warmup,
        level: g.level,
        block: g.block,
        permutations: g.permutations,
        seed: 0,
    });
    ConformalLayer::grouped(
        &MotionGroups::tables_or(groups.as_ref(), &calibration),
        &schedule,
        p.horizon,
        miscoverage,
        &acp,
        settings,
    )
    .map_err(|e| err(e.to_string()))?;
    let replay_scene = match replay_scenes.first() {
        Some(&first) if replay_scenes.iter().all(|&s| s == first) => first,
        _ => None,
    };
    Ok(Scenario {
        world,
        robot,
        start: raw.robot.start,
        goal,
        obstacles,
        history,
        max_steps: p.max_steps,
        planner,
        schedule,
        calibration,
        groups,
        miscoverage,
        acp,
        gate,
        predictor,
        replay_scene,
    })
}

/// The largest `planner.posthoc_retries` (the baseline's replans after a failed check).
pub const MAX_POSTHOC_RETRIES: usize = 100;

/// The largest `planner.time_limit_ms`: a day.
pub const MAX_TIME_LIMIT_MS: f64 = 86_400_000.0;

/// The most cells of the run's tables that a scenario may ask for: `max_steps x horizon` (the
/// log's radii), `samples x horizon` (the simulated calibration scores), `obstacles x
/// horizon^2` (the conformal layer's pending predictions) and `obstacles x (history +
/// max_steps + horizon + 3)` (the obstacles' true paths and their logged positions); 2e7,
/// about 160 MB of `f64` each.
pub const MAX_CELLS: usize = 20_000_000;

/// The most simulated calibration samples (`conformal.simulate.samples`).
pub const MAX_SIMULATED_SAMPLES: usize = 100_000;

/// The most obstacle positions `[conformal.simulate]` may simulate before a run:
/// `samples x obstacles x (history + span + horizon + 1)`, the span being the longest
/// scripted path (with `parked_step`, at least `planner.max_steps - 1`); 2e8, a few seconds. The
/// crossing family simulates 1000 x 3 x about 350.
pub const MAX_SIMULATED_POSITIONS: usize = 200_000_000;

/// The largest `planner.iterations` (one replan of 2e5 iterations takes about a second).
pub const MAX_ITERATIONS: usize = 200_000;
/// The largest `gate.permutations`.
pub const MAX_PERMUTATIONS: usize = 100_000;
/// The largest `gate.warmup` (the test batch).
pub const MAX_GATE_WINDOW: usize = 100_000;

fn parse_fallback(text: &str) -> std::result::Result<Fallback, String> {
    match text {
        "wait" => Ok(Fallback::Wait),
        "escape" => Ok(Fallback::Escape),
        _ => match text.strip_prefix("shrink:").map(str::parse::<f64>) {
            Some(Ok(scale)) if (0.0..1.0).contains(&scale) => Ok(Fallback::Shrink { scale }),
            Some(_) => Err("the shrink factor must be a number in [0, 1)".into()),
            None => Err("expected \"wait\", \"shrink:F\" or \"escape\"".into()),
        },
    }
}

/// Reads and parses a scenario file.
///
/// # Errors
/// As [`parse_scenario`], plus an unreadable file.
pub fn load_scenario(path: &Path) -> Result<Scenario> {
    load_scenario_with(path, None)
}

/// [`load_scenario`] with the file's predictor replaced, as [`parse_scenario_with`].
///
/// # Errors
/// As [`parse_scenario_with`], plus an unreadable file.
pub fn load_scenario_with(path: &Path, predictor: Option<PredictorName>) -> Result<Scenario> {
    let text = cpnav_conformal::input::read_text(path).map_err(|e| SamplingError::Scenario {
        file: path.to_path_buf(),
        reason: e.to_string(),
    })?;
    parse_scenario_with(&text, path, predictor)
}
