//! Crowd navigation (`cpnav-crowd`): one run of the protocol on real ETH/UCY pedestrians, as
//! `cpnav crowd --json` runs it ([`run_crowd`] with [`CrowdSettings`]; the predictor by name or a
//! predictions file).

use crate::arrays;
use crate::errors;
use crate::predict::{predictor_name, scene as scene_of};
use cpnav_conformal::Miscoverage;
use cpnav_crowd::{
    Crowd, CrowdError, CrowdPlanner, CrowdScore, CrowdSettings, Forecaster, RobotModel, SceneSpec,
    run_crowd,
};
use cpnav_predict::{ExternalPredictions, PredictorName};
use pyo3::prelude::*;
use std::path::PathBuf;

/// As `cpnav crowd`: a failed geometry or I/O query is a failure, the rest bad input.
fn crowd_error(e: CrowdError) -> PyErr {
    match e {
        CrowdError::Predict(p) => errors::predict(p),
        CrowdError::Conformal(c) => errors::conformal(c),
        CrowdError::Discrete(d) => errors::discrete(d),
        CrowdError::Sampling(s) => errors::sampling(s),
        e @ CrowdError::StartPastData { .. } => errors::input(format!("start_index: {e}")),
        CrowdError::BadParameter {
            ref name,
            ref value,
            ref reason,
        } => match argument(name, value) {
            Some(arg) => errors::input(format!("{arg}: {reason}")),
            None => errors::input(e),
        },
    }
}

/// The argument of `cpnav.crowd` that sets a crowd run's parameter `name` to `value`, as
/// `cpnav crowd` names its option (`None` for a parameter no argument sets).
fn argument(name: &str, value: &str) -> Option<String> {
    let with_value = |arg: &str| Some(format!("{arg} {value}"));
    match name {
        "max-steps" => with_value("max_steps"),
        "start-index" => with_value("start_index"),
        "score-window" => with_value("score_window"),
        "mpc.clear_depth" => with_value("clear_depth"),
        "score" | "planner" | "miscoverage" => with_value(name),
        "robot" if value == "holonomic" => Some("holonomic=True".into()),
        _ => None,
    }
}

/// What forecasts the run, before it is built.
enum Source {
    External(ExternalPredictions),
    Oracle,
    Named(PredictorName),
}

/// A failure of the run, raised once the GIL is back.
enum Failure {
    Predictor(String),
    Run(CrowdError),
}

/// One run of the crowd-navigation protocol (ECP-MPC's, on the bundled ETH/UCY tracks), as
/// ``cpnav crowd --json``: the robot waits 15 steps while the conformal state collects scores,
/// then plans every 0.4 s step against the pedestrians' forecasts inflated by the online
/// conformal radii (ACP, target ``miscoverage``).
///
/// Args:
///     scene: ``"eth"``, ``"hotel"``, ``"univ"``, ``"zara1"`` or ``"zara2"``.
///     planner: ``"acp-rrt"``, ``"rrt"`` (the baseline), ``"cp-sipp"``, ``"acp-mpc"``, or
///         ``"ecp-mpc"`` (ECP-MPC as its public evaluation runs it: a reference controller
///         with its own egocentric score and ACI per candidate).
///     predictor: ``"cv"``, ``"linear"``, ``"lstm"`` (the shipped model trained without the
///         scene), ``"lstm:MODEL"``, or ``"oracle"`` (the true future positions: a bound, not
///         a predictor); None: ``"cv"``, unless ``predictions`` is given.
///     predictions: a predictions CSV ``frame,ped,horizon,x,y`` instead of a predictor (e.g.
///         ``datasets/trajectron/biwi_eth.csv``); not with ``predictor``.
///     start_index: the sample index the run starts at (the protocol's are 100, 200, 300).
///     miscoverage: the target of every horizon's region, in ``(0, 1)``, as for
///         :func:`quantiles` (a float or a string such as ``"1/20"``).
///     seed: seed of the RRTs' sampling.
///     holonomic: the labelled holonomic variant instead of the unicycle.
///     max_steps: a step cap below the scene's.
///     log: keep the per-step log (``False`` is ``--no-log``).
///     score: ``"max"`` (the largest error over the pedestrians, one radius per horizon),
///         ``"egocentric"`` (ECP-MPC's score, one radius per position; ``"acp-mpc"`` and
///         ``"ecp-mpc"``) or ``"normalized"`` (the max score with a first-seen pedestrian's
///         error in units of its scale; ``"acp-mpc"``); None: ``"egocentric"`` for
///         ``"ecp-mpc"``, else ``"max"``.
///     score_window: the egocentric score's window of predictions (``--score-window``;
///         default 50, 15 for ``"ecp-mpc"``).
///     clear_depth: ``"acp-mpc"``: choose among the sequences clear of the raw forecasts over
///         their first ``clear_depth`` steps when any meets the certificate depth
///         (``--clear-depth``, at most 12; None: 0, off).
///
/// Returns:
///     The dict of ``cpnav crowd --json``: ``reached``, ``exit_time``, ``collision_ratio``,
///     ``infeasible_ratio``, ``miscoverage`` (``target``, ``realized``, ``issued``, ``used``),
///     ``degraded_steps``, ``guarantees``, ``log``, ...
///
/// Raises:
///     InputError: a bad scene, planner, predictor, file or parameter.
///
/// Example:
///     >>> out = cpnav.crowd("eth", "acp-mpc", start_index=300, log=False)
///     >>> out["reached"], out["exit_time"], out["collision_ratio"]
///     (True, 43, 0.0)
#[pyfunction]
#[pyo3(signature = (
    scene, planner = "acp-rrt", *, predictor = None, predictions = None,
    start_index = 100, miscoverage = None, seed = 0, holonomic = false, max_steps = None,
    log = true, score = None, score_window = None, clear_depth = None
), text_signature = "(scene, planner='acp-rrt', *, predictor=None, predictions=None, start_index=100, miscoverage=0.1, seed=0, holonomic=False, max_steps=None, log=True, score=None, score_window=None, clear_depth=None)")]
#[expect(clippy::too_many_arguments, reason = "the Python keyword arguments")]
pub fn crowd<'py>(
    py: Python<'py>,
    scene: &str,
    planner: &str,
    predictor: Option<&str>,
    predictions: Option<PathBuf>,
    #[pyo3(from_py_with = crate::args::start_index)] start_index: usize,
    miscoverage: Option<&Bound<'py, PyAny>>,
    #[pyo3(from_py_with = crate::args::seed)] seed: u64,
    holonomic: bool,
    #[pyo3(from_py_with = crate::args::max_steps)] max_steps: Option<usize>,
    log: bool,
    score: Option<&str>,
    #[pyo3(from_py_with = crate::args::score_window)] score_window: Option<usize>,
    #[pyo3(from_py_with = crate::args::clear_depth)] clear_depth: Option<usize>,
) -> PyResult<Bound<'py, PyAny>> {
    let scene = scene_of(scene)?;
    let Some(kind) = CrowdPlanner::from_name(planner) else {
        return Err(errors::input(format!(
            "planner {planner:?}: expected acp-rrt, rrt, cp-sipp, acp-mpc or ecp-mpc"
        )));
    };
    let score = score
        .map(|name| {
            CrowdScore::from_name(name).ok_or_else(|| {
                errors::input(format!(
                    "score {name:?}: expected max, egocentric or normalized"
                ))
            })
        })
        .transpose()?;
    let a = match miscoverage {
        Some(value) => arrays::miscoverage(value, "miscoverage")?,
        None => Miscoverage::from_ratio(1, 10).map_err(errors::conformal)?,
    };
    if max_steps == Some(0) {
        return Err(errors::input("max_steps 0: must be >= 1"));
    }
    let spec = SceneSpec::of(scene);
    let crowd = Crowd::load(spec).map_err(crowd_error)?;
    // the forecaster is built where the run is, without the GIL (a model is not `Sync`)
    let (source, label) = match (predictions, predictor) {
        (Some(_), Some(_)) => {
            return Err(errors::input("give predictor or predictions, not both"));
        }
        (Some(file), None) => {
            let ext = ExternalPredictions::read(&file).map_err(errors::predict)?;
            let frames = crowd.tracks();
            if !frames.frames().any(|f| ext.has_frame(f)) {
                return Err(errors::input(format!(
                    "predictions: {}: no frame of {} has a prediction (predictions for another scene?)",
                    file.display(),
                    spec.tracks_path().display()
                )));
            }
            if let Some(w) = ext.mismatch_warning(frames, &file, &spec.tracks_path()) {
                crate::errors::warn(py, &w)?;
            }
            let label = format!("predictions:{}", file.display());
            (Source::External(ext), label)
        }
        (None, Some("oracle")) => (Source::Oracle, "oracle".to_string()),
        (None, name) => {
            let name = name.unwrap_or("cv");
            // the crowd takes the oracle too: the list names it
            let parsed = predictor_name(name).map_err(|_| {
                errors::input(format!(
                    "predictor: unknown predictor {name:?}: expected cv, linear, lstm, \
                     lstm:MODEL or oracle"
                ))
            })?;
            (Source::Named(parsed), name.to_string())
        }
    };
    let mut settings = CrowdSettings::new(kind, a, &label);
    settings.seed = seed;
    settings.max_steps = max_steps;
    // the planner's own score unless given; the library refuses what ECP-MPC cannot run
    if let Some(score) = score {
        settings.score = score;
    }
    match (settings.score, score_window) {
        (CrowdScore::Max | CrowdScore::Normalized, Some(w)) => {
            return Err(errors::input(format!(
                "score_window {w}: needs score=\"egocentric\""
            )));
        }
        (_, Some(w)) => settings.score_window = w,
        (_, None) => {}
    }
    if holonomic {
        settings.robot = RobotModel::Holonomic;
    }
    if let Some(depth) = clear_depth {
        if kind != CrowdPlanner::AcpMpc {
            return Err(errors::input(format!(
                "clear_depth {depth}: needs planner \"acp-mpc\""
            )));
        }
        settings.options.mpc.clear_depth = depth;
    }
    let mut report = py
        .detach(|| {
            let forecaster = match source {
                Source::External(ext) => Forecaster::External(ext),
                Source::Oracle => Forecaster::oracle(&crowd),
                Source::Named(name) => Forecaster::Model(
                    name.build_for_scene(scene)
                        .map_err(|e| Failure::Predictor(format!("predictor {label}: {e}")))?,
                ),
            };
            run_crowd(&crowd, start_index, forecaster.source(), &settings).map_err(Failure::Run)
        })
        .map_err(|f| match f {
            Failure::Predictor(m) => errors::input(m),
            Failure::Run(e) => crowd_error(e),
        })?;
    if !log {
        report.log.clear();
    }
    arrays::json(py, &report)
}
