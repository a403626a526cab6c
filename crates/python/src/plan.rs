//! Grid planning with confidence (`cpnav-discrete`): scenarios from a file or from arrays,
//! space-time A* and CP-SIPP, the result as `cpnav plan --json`'s dict or as numpy arrays.

use crate::arrays;
use crate::errors;
use cpnav_conformal::{CalibratedScores, ConfidenceForm, ConfidenceLevels};
use cpnav_discrete::{
    Connectivity, DiscObstacle, GoalMode, Grid, MinConfidence, PlanOutput, Planner, Problem,
    load_scenario,
};
use numpy::IntoPyArray;
use numpy::ndarray::Array2;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyString, PyTuple};
use std::path::PathBuf;

fn form(paper_confidence: bool) -> ConfidenceForm {
    if paper_confidence {
        ConfidenceForm::Paper
    } else {
        ConfidenceForm::FiniteSample
    }
}

/// A grid planning problem: a map, a start and a goal, a horizon, calibration scores, the
/// confidence levels and the predicted obstacles (the scenario file of ``cpnav plan``).
///
/// Build one from a file with :meth:`load`, or from arrays::
///
///     Scenario(passable, start, goal, horizon, scores, obstacles,
///              obstacle_radius=0.5, confidence_levels=(0.95, 0.9, 0.8),
///              min_confidence="auto", connectivity=8, robot_radius=0.0, gamma=0.0,
///              goal_mode="arrive", paper_confidence=False)
///
/// Args:
///     passable: the map: an ``(H, W)`` boolean array (``True`` = free; row ``y``, column
///         ``x``) or a list of ``H`` MovingAI rows (``.``, ``G``, ``S`` are free).
///     start, goal: cells ``(x, y)``: any pair of indices (a tuple, a list, a numpy row).
///     horizon: ``T``: the goal must be reached at some ``t <= T``.
///     scores: ``(n, K)`` calibration scores in cell units; time ``t`` uses column
///         ``min(t, K)``.
///     obstacles: the predicted centres, an ``(m, L, 2)`` array or a list of ``(L_i, 2)``
///         arrays: obstacle ``i`` is at ``obstacles[i][t]`` at time ``t``, held at its last
///         entry afterwards.
///     obstacle_radius: one radius for all, or one per obstacle (cell units).
///     confidence_levels: the discrete levels, e.g. ``(0.95, 0.9, 0.8)``.
///     min_confidence: ``c_min`` in [0, 1], or ``"auto"`` (the highest level with a plan).
///     connectivity: 4 or 8 (no corner cutting).
///     robot_radius: the robot's radius (cell units).
///     gamma: the safety weight of ``J = sum (1 - gamma) - gamma ln level`` in [0, 1].
///     goal_mode: ``"arrive"`` or ``"stay"`` (the goal must stay admissible until ``T``).
///     paper_confidence: the paper's ``count / n`` instead of ``count / (n + 1)``.
///
/// Raises:
///     InputError: a value out of range (the message names the scenario key, e.g.
///         ``robot.start``), a start in collision at ``t = 0``, bad scores.
///
/// Example:
///     >>> s = cpnav.Scenario.load("datasets/scenarios/room-32-32-4.toml")
///     >>> s.passable.shape, s.start, s.goal, len(s.obstacles)
///     ((32, 32), (1, 1), (30, 30), 5)
///     >>> c = s.confidence(10)          # c(s, 10) of every cell
///     >>> float(c.max()), c.shape
///     (0.9950248756218906, (32, 32))
#[pyclass(module = "cpnav", name = "Scenario", frozen)]
#[derive(Debug, Clone)]
pub struct PyScenario {
    problem: Problem,
}

fn grid(passable: &Bound<'_, PyAny>) -> PyResult<Grid> {
    if passable.cast::<PyList>().is_ok() || passable.cast::<PyTuple>().is_ok() {
        let first_is_text = passable
            .try_iter()?
            .next()
            .transpose()?
            .is_some_and(|r| r.cast::<PyString>().is_ok());
        if first_is_text {
            let rows: Vec<String> = passable.extract()?;
            return Grid::from_rows(&rows, "<rows>").map_err(errors::discrete);
        }
    }
    // booleans, or numbers that are 0 or 1: a float map (NaN for unknown, 0.5) is no map
    let rows = arrays::rows(passable, "passable", "(H, W) boolean")?;
    let (height, width) = (rows.len(), rows.first().map_or(0, Vec::len));
    if height == 0 || width == 0 {
        return Err(errors::input(
            "passable: the map is empty (no rows or no columns)",
        ));
    }
    let mut grid = Grid::open(width, height).map_err(errors::discrete)?;
    for (y, row) in rows.iter().enumerate() {
        for (x, &v) in row.iter().enumerate() {
            if v == 0.0 {
                grid.set_passable(x as i64, y as i64, false);
            } else if v != 1.0 {
                return Err(errors::input(format!(
                    "passable[{y}, {x}] = {v}: expected True / False (or 1 / 0)"
                )));
            }
        }
    }
    Ok(grid)
}

/// `obstacle_radius`: one for all, or one per obstacle.
#[derive(Debug, FromPyObject)]
enum Radius {
    One(f64),
    Each(Vec<f64>),
}

/// `min_confidence`: a number or `"auto"`.
#[derive(Debug, FromPyObject)]
enum MinArg {
    Value(f64),
    Text(String),
}

fn obstacles(
    paths: &Bound<'_, PyAny>,
    radius: Radius,
    horizon: usize,
) -> PyResult<Vec<DiscObstacle>> {
    // no more than the problem's check of obstacles x horizon lets through
    // (a horizon past its own cap is refused by the problem's check, not here as 0 obstacles)
    let max = cpnav_discrete::MAX_OBSTACLE_STEPS / horizon.clamp(1, cpnav_discrete::MAX_HORIZON);
    let what = format!(
        "obstacles over the horizon {horizon} (at most {} obstacle-steps, see docs/limits.md)",
        cpnav_discrete::MAX_OBSTACLE_STEPS
    );
    let paths: Vec<Vec<[f64; 2]>> = crate::args::bounded(paths, "obstacles", max, &what)?
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let name = format!("obstacles[{i}]");
            let rows = arrays::rows(p, &name, "(L, 2)")?;
            rows.into_iter()
                .map(|r| match r[..] {
                    [x, y] => Ok([x, y]),
                    _ => Err(errors::input(format!(
                        "{name}: expected an (L, 2) array, got {} columns",
                        r.len()
                    ))),
                })
                .collect()
        })
        .collect::<PyResult<_>>()?;
    let radii = match radius {
        Radius::One(r) => vec![r; paths.len()],
        Radius::Each(r) => r,
    };
    if radii.len() != paths.len() {
        return Err(errors::input(format!(
            "obstacle_radius: {} radii for {} obstacles",
            radii.len(),
            paths.len()
        )));
    }
    Ok(paths
        .into_iter()
        .zip(radii)
        .map(|(path, radius)| DiscObstacle { radius, path })
        .collect())
}

fn min_confidence(value: MinArg) -> PyResult<MinConfidence> {
    match value {
        MinArg::Value(c) => Ok(MinConfidence::Value(c)),
        MinArg::Text(t) if t == "auto" => Ok(MinConfidence::Auto),
        MinArg::Text(t) => Err(errors::input(format!(
            "min_confidence {t:?}: expected a number in [0, 1] or \"auto\""
        ))),
    }
}

#[pymethods]
impl PyScenario {
    #[new]
    #[pyo3(
        signature = (passable, start, goal, horizon, scores, obstacles, *, obstacle_radius = Radius::One(0.5), confidence_levels = vec![0.95, 0.9, 0.8], min_confidence = MinArg::Text("auto".into()), connectivity = 8, robot_radius = 0.0, gamma = 0.0, goal_mode = "arrive", paper_confidence = false),
        text_signature = "(passable, start, goal, horizon, scores, obstacles, *, obstacle_radius=0.5, confidence_levels=(0.95, 0.9, 0.8), min_confidence='auto', connectivity=8, robot_radius=0.0, gamma=0.0, goal_mode='arrive', paper_confidence=False)"
    )]
    #[expect(clippy::too_many_arguments, reason = "the Python keyword arguments")]
    fn new(
        passable: &Bound<'_, PyAny>,
        #[pyo3(from_py_with = crate::args::start)] start: (usize, usize),
        #[pyo3(from_py_with = crate::args::goal)] goal: (usize, usize),
        #[pyo3(from_py_with = crate::args::horizon)] horizon: usize,
        scores: &Bound<'_, PyAny>,
        obstacles: &Bound<'_, PyAny>,
        obstacle_radius: Radius,
        confidence_levels: Vec<f64>,
        min_confidence: MinArg,
        #[pyo3(from_py_with = crate::args::connectivity)] connectivity: i64,
        robot_radius: f64,
        gamma: f64,
        goal_mode: &str,
        paper_confidence: bool,
    ) -> PyResult<Self> {
        let problem = Problem {
            grid: grid(passable)?,
            connectivity: Connectivity::from_number(connectivity).ok_or_else(|| {
                errors::input(format!("connectivity {connectivity}: expected 4 or 8"))
            })?,
            start,
            goal,
            robot_radius,
            horizon,
            scores: CalibratedScores::new(&arrays::score_table(scores, "scores")?),
            levels: ConfidenceLevels::new(&confidence_levels)
                .map_err(|e| errors::input(format!("confidence_levels: {e}")))?,
            min_confidence: self::min_confidence(min_confidence)?,
            gamma,
            goal_mode: match goal_mode {
                "arrive" => GoalMode::Arrive,
                "stay" => GoalMode::Stay,
                other => {
                    return Err(errors::input(format!(
                        "goal_mode {other:?}: expected \"arrive\" or \"stay\""
                    )));
                }
            },
            obstacles: self::obstacles(obstacles, obstacle_radius, horizon)?,
            form: form(paper_confidence),
        };
        problem.validate().map_err(errors::discrete)?;
        Ok(PyScenario { problem })
    }

    /// Reads a scenario file (TOML, the format of ``cpnav plan``); relative map and scores
    /// paths are resolved against the file's folder.
    ///
    /// Raises:
    ///     InputError: the message of ``cpnav plan`` for the same file (it names the file and
    ///         the key, line or column at fault).
    #[staticmethod]
    #[pyo3(signature = (path, *, paper_confidence = false))]
    fn load(path: PathBuf, paper_confidence: bool) -> PyResult<Self> {
        let problem = load_scenario(&path, form(paper_confidence)).map_err(errors::discrete)?;
        Ok(PyScenario { problem })
    }

    /// Map width ``W`` (cells).
    #[getter]
    fn width(&self) -> usize {
        self.problem.grid.width()
    }

    /// Map height ``H`` (cells).
    #[getter]
    fn height(&self) -> usize {
        self.problem.grid.height()
    }

    /// The start cell ``(x, y)``.
    #[getter]
    fn start(&self) -> (usize, usize) {
        self.problem.start
    }

    /// The goal cell ``(x, y)``.
    #[getter]
    fn goal(&self) -> (usize, usize) {
        self.problem.goal
    }

    /// The horizon ``T``.
    #[getter]
    fn horizon(&self) -> usize {
        self.problem.horizon
    }

    /// The ``(H, W)`` boolean array of free cells.
    #[getter]
    fn passable<'py>(&self, py: Python<'py>) -> Bound<'py, PyAny> {
        let g = &self.problem.grid;
        Array2::from_shape_fn((g.height(), g.width()), |(y, x)| {
            g.is_passable(x as i64, y as i64)
        })
        .into_pyarray(py)
        .into_any()
    }

    /// The predicted obstacle centres, one ``(L_i, 2)`` array per obstacle.
    #[getter]
    fn obstacles<'py>(&self, py: Python<'py>) -> PyResult<Vec<Bound<'py, PyAny>>> {
        self.problem
            .obstacles
            .iter()
            .map(|o| {
                let rows: Vec<Vec<f64>> = o.path.iter().map(|p| p.to_vec()).collect();
                arrays::to_matrix(py, &rows, 2)
            })
            .collect()
    }

    /// Pickling (``pickle``, ``copy``, ``multiprocessing``): the constructor's arguments,
    /// rebuilt through its checks. The scores come back as each horizon's sorted column, all
    /// a scenario keeps of them (``c(s, t)`` counts per horizon, so every result is the same).
    fn __getnewargs_ex__<'py>(
        &self,
        py: Python<'py>,
    ) -> PyResult<(Bound<'py, PyTuple>, Bound<'py, PyDict>)> {
        let p = &self.problem;
        let (n, k) = (p.scores.samples(), p.scores.horizons());
        let scores = Array2::from_shape_fn((n, k), |(j, h)| p.scores.column(h + 1)[j]);
        let args = PyTuple::new(
            py,
            [
                self.passable(py),
                p.start.into_pyobject(py)?.into_any(),
                p.goal.into_pyobject(py)?.into_any(),
                p.horizon.into_pyobject(py)?.into_any(),
                scores.into_pyarray(py).into_any(),
                self.obstacles(py)?.into_pyobject(py)?.into_any(),
            ],
        )?;
        let kwargs = PyDict::new(py);
        let radii: Vec<f64> = p.obstacles.iter().map(|o| o.radius).collect();
        kwargs.set_item("obstacle_radius", radii)?;
        kwargs.set_item("confidence_levels", p.levels.as_slice().to_vec())?;
        match p.min_confidence {
            MinConfidence::Auto => kwargs.set_item("min_confidence", "auto")?,
            MinConfidence::Value(c) => kwargs.set_item("min_confidence", c)?,
        }
        let connectivity = match p.connectivity {
            Connectivity::Four => 4,
            Connectivity::Eight => 8,
        };
        kwargs.set_item("connectivity", connectivity)?;
        kwargs.set_item("robot_radius", p.robot_radius)?;
        kwargs.set_item("gamma", p.gamma)?;
        let goal_mode = match p.goal_mode {
            GoalMode::Arrive => "arrive",
            GoalMode::Stay => "stay",
        };
        kwargs.set_item("goal_mode", goal_mode)?;
        kwargs.set_item("paper_confidence", p.form == ConfidenceForm::Paper)?;
        Ok((args, kwargs))
    }

    /// The obstacle radii, ``(m,)``.
    #[getter]
    fn obstacle_radius<'py>(&self, py: Python<'py>) -> Bound<'py, PyAny> {
        arrays::to_vector(
            py,
            self.problem.obstacles.iter().map(|o| o.radius).collect(),
        )
    }

    /// The clearance ``d(s, t) = min_i (|s - p_i(t)| - r_i) - robot_radius`` of every cell at
    /// time ``t``, an ``(H, W)`` array (``inf`` without obstacles).
    fn clearance<'py>(
        &self,
        py: Python<'py>,
        #[pyo3(from_py_with = crate::args::t)] t: usize,
    ) -> Bound<'py, PyAny> {
        let p = &self.problem;
        Array2::from_shape_fn((p.grid.height(), p.grid.width()), |(y, x)| {
            p.clearance(x, y, t)
        })
        .into_pyarray(py)
        .into_any()
    }

    /// The confidence ``c(s, t)`` of every cell at time ``t >= 1``, an ``(H, W)`` array (the
    /// planners' per-cell confidence, whether or not the cell is free).
    ///
    /// Raises:
    ///     InputError: ``t = 0``, where no prediction is involved (a plan's report gives 1
    ///         there).
    fn confidence<'py>(
        &self,
        py: Python<'py>,
        #[pyo3(from_py_with = crate::args::t)] t: usize,
    ) -> PyResult<Bound<'py, PyAny>> {
        if t == 0 {
            return Err(errors::input(
                "t 0: c(s, t) is defined for t >= 1 (at t = 0 no prediction is involved)",
            ));
        }
        let p = &self.problem;
        Ok(
            Array2::from_shape_fn((p.grid.height(), p.grid.width()), |(y, x)| {
                p.confidence(x, y, t)
            })
            .into_pyarray(py)
            .into_any(),
        )
    }

    fn __repr__(&self) -> String {
        let p = &self.problem;
        format!(
            "cpnav.Scenario({} x {} map, start={:?}, goal={:?}, horizon={}, {} obstacles, {} scores x {} horizons)",
            p.grid.width(),
            p.grid.height(),
            p.start,
            p.goal,
            p.horizon,
            p.obstacles.len(),
            p.scores.samples(),
            p.scores.horizons()
        )
    }
}

/// Runs the planner on a scenario given as a path or a [`PyScenario`].
fn run(
    py: Python<'_>,
    scenario: &Bound<'_, PyAny>,
    planner: &str,
    paper_confidence: bool,
) -> PyResult<PlanOutput> {
    let planner: Planner = planner
        .parse()
        .map_err(|e: String| errors::input(format!("planner: {e}")))?;
    let loaded;
    let problem = if let Ok(s) = scenario.cast::<PyScenario>() {
        if paper_confidence && s.get().problem.form != ConfidenceForm::Paper {
            return Err(errors::input(
                "paper_confidence: set it when building the Scenario (Scenario(..., \
                 paper_confidence=True) or Scenario.load(path, paper_confidence=True))",
            ));
        }
        &s.get().problem
    } else {
        // a wrong type is Python's TypeError, as the README says of every argument
        let path: PathBuf = scenario.extract().map_err(|_| {
            pyo3::exceptions::PyTypeError::new_err(format!(
                "argument 'scenario': {}: expected a path or a cpnav.Scenario",
                arrays::value_text(scenario)
            ))
        })?;
        loaded = load_scenario(&path, form(paper_confidence)).map_err(errors::discrete)?;
        &loaded
    };
    let out = py
        .detach(|| cpnav_discrete::plan(problem, planner))
        .map_err(errors::discrete)?;
    if let Some(fault) = out.report.as_ref().and_then(|r| r.fault.as_ref()) {
        return Err(errors::internal(format!(
            "internal error: the plan fails its own check: {fault}"
        )));
    }
    // `cpnav plan`'s warning line
    if let Some(w) = out
        .report
        .as_ref()
        .and_then(|r| problem.calibration_warning(r.steps.len() - 1))
    {
        errors::warn(py, &w)?;
    }
    Ok(out)
}

/// Plans on a grid scenario with space-time A* (``"st-astar"``: minimum cost ``J`` for any
/// ``gamma``) or CP-SIPP (``"cp-sipp"``: minimum arrival time), as ``cpnav plan``.
///
/// Args:
///     scenario: a scenario file path (``str`` or ``os.PathLike``) or a :class:`Scenario`.
///     planner: ``"cp-sipp"`` or ``"st-astar"``.
///     paper_confidence: for a path, the paper's ``count / n`` (``--paper-confidence``).
///
/// Returns:
///     A dict with exactly the keys and values of ``cpnav plan SCENARIO --planner P
///     --json``: ``status`` (``"found"`` or ``"no_path"``), ``planner``, ``objective``,
///     ``min_confidence``, ``arrival_time``, ``cost``, ``path`` (a list of ``{"x", "y", "t",
///     "confidence", "level"}``, one per ``t = 0..k``), ``lowest_confidence``,
///     ``violation_bound`` (``None`` without a plan) and ``stats``.
///
/// Raises:
///     InputError: the message ``cpnav plan`` prints for the same file.
///     TypeError: a ``scenario`` that is neither a path nor a :class:`Scenario`.
///
/// Example:
///     >>> s = cpnav.Scenario(["....", "....", "...."], (0, 0), (3, 2), 10,
///     ...                    scores=[[0.1], [0.2], [0.3]], obstacles=[],
///     ...                    confidence_levels=[0.5], min_confidence=0.5)
///     >>> out = cpnav.plan(s)
///     >>> out["status"], out["arrival_time"], len(out["path"]), out["path"][0]
///     ('found', 3, 4, {'x': 0, 'y': 0, 't': 0, 'confidence': 1.0, 'level': None})
#[pyfunction]
#[pyo3(signature = (scenario, planner = "cp-sipp", *, paper_confidence = false))]
pub fn plan<'py>(
    py: Python<'py>,
    scenario: &Bound<'py, PyAny>,
    planner: &str,
    paper_confidence: bool,
) -> PyResult<Bound<'py, PyAny>> {
    let out = run(py, scenario, planner, paper_confidence)?;
    arrays::json(py, &out)
}

/// :func:`plan` with the path as numpy arrays.
///
/// Returns:
///     The dict of :func:`plan` where ``path`` is an ``(k + 1, 2)`` integer array of cells
///     ``(x, y)`` at ``t = 0..k``, with ``confidence`` (``c(s_t, t)``, 1 at ``t = 0``),
///     ``level`` (``nan`` where none) and ``clearance`` (``d(s_t, t)``) as ``(k + 1,)`` float
///     arrays beside it; all four are ``None`` when ``status`` is ``"no_path"``.
///
/// Example:
///     >>> # a corridor; an obstacle blocks x = 2 until t = 3, so the robot waits
///     >>> blocker = [[2.0, 0.0], [2.0, 0.0], [2.0, 0.0], [2.0, 9.0]]
///     >>> s = cpnav.Scenario(np.ones((1, 5), bool), (0, 0), (4, 0), 10,
///     ...                    scores=[[0.1], [0.2], [0.3]], obstacles=[blocker],
///     ...                    confidence_levels=[0.5], min_confidence=0.5)
///     >>> out = cpnav.plan_arrays(s)
///     >>> out["arrival_time"], out["path"][3:].tolist(), out["confidence"].tolist()
///     (5, [[2, 0], [3, 0], [4, 0]], [1.0, 0.75, 0.75, 0.75, 0.75, 0.75])
#[pyfunction]
#[pyo3(signature = (scenario, planner = "cp-sipp", *, paper_confidence = false))]
pub fn plan_arrays<'py>(
    py: Python<'py>,
    scenario: &Bound<'py, PyAny>,
    planner: &str,
    paper_confidence: bool,
) -> PyResult<Bound<'py, PyDict>> {
    let out = run(py, scenario, planner, paper_confidence)?;
    let dict = arrays::json(py, &out)?.cast_into::<PyDict>()?;
    let none = py.None().into_bound(py);
    match out.report {
        Some(r) => {
            let cells: Vec<i64> = r
                .steps
                .iter()
                .flat_map(|s| [s.x as i64, s.y as i64])
                .collect();
            let cells = Array2::from_shape_vec((r.steps.len(), 2), cells)
                .map_err(errors::internal)?
                .into_pyarray(py);
            dict.set_item("path", cells)?;
            let column = |f: fn(&cpnav_discrete::StepReport) -> f64| {
                arrays::to_vector(py, r.steps.iter().map(f).collect())
            };
            dict.set_item("confidence", column(|s| s.confidence))?;
            dict.set_item("level", column(|s| s.level.unwrap_or(f64::NAN)))?;
            dict.set_item("clearance", column(|s| s.clearance))?;
        }
        None => {
            for key in ["path", "confidence", "level", "clearance"] {
                dict.set_item(key, &none)?;
            }
        }
    }
    Ok(dict)
}
