//! ACP-RRT (`cpnav-sampling`): the receding-horizon closed loop on a scenario file, and its
//! first replan with the tree.
//!
//! Only the crate's top-level entry points are used, as `cpnav rrt` uses them, so that this
//! file is all that follows a change of that crate: [`load_scenario`], [`run_closed_loop`]
//! with [`PlannerKind`] and [`RunOptions`] (the predictor is the scenario's `[predictor]`), the report's `log` and
//! `snapshots`, and [`SamplingError`].

use crate::arrays;
use crate::errors;
use cpnav_sampling::{
    PlannerKind, RunOptions, RunReport, SamplingError, load_scenario, run_closed_loop,
};
use numpy::IntoPyArray;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::path::{Path, PathBuf};

/// Loads the scenario and runs the closed loop, naming the file in a bad-parameter or
/// predictor error.
fn run(
    py: Python<'_>,
    path: &Path,
    planner: &str,
    seed: u64,
    options: RunOptions,
) -> PyResult<RunReport> {
    let kind: PlannerKind = planner
        .parse()
        .map_err(|e: String| errors::input(format!("planner: {e}")))?;
    let scenario = load_scenario(path).map_err(errors::sampling)?;
    py.detach(|| run_closed_loop(&scenario, kind, seed, options))
        .map_err(|e| match e {
            SamplingError::BadParameter { .. } | SamplingError::Predictor(_) => {
                errors::input(format!("{}: {e}", path.display()))
            }
            other => errors::sampling(other),
        })
}

/// The receding-horizon closed loop with ACP-RRT (``"acp-rrt"``: every edge checked against
/// the conformally inflated predictions) or the baseline RRT (``"rrt"``: raw predictions,
/// confidence checked after planning), as ``cpnav rrt``. Obstacles are predicted by the
/// scenario's ``[predictor]`` (constant velocity unless it names another).
///
/// Args:
///     scenario: an RRT scenario file (TOML, see ``docs/rrt-scenario.md``).
///     planner: ``"acp-rrt"`` or ``"rrt"``.
///     seed: seed of every random choice (obstacle noise, sampling, gate permutations).
///     timings: report the replan times (``False``, like ``--no-timings``, makes equal seeds
///         give equal results).
///     log: keep the per-step log (``False`` is ``--no-log``).
///
/// Returns:
///     The dict of ``cpnav rrt SCENARIO --planner P --seed S --json``: ``reached``,
///     ``steps``, ``collisions``, ``success``, ``min_clearance``, ``path_length``,
///     ``avg_node_confidence``, ``next_step_confidence``, ``miscoverage``, ``gate``,
///     ``replan_time`` (with ``timings``), ``log``, ...
///
/// Raises:
///     InputError: the message ``cpnav rrt`` prints for the same file.
///
/// Example:
///     >>> out = cpnav.rrt("datasets/scenarios/acp-rrt-paper.toml", timings=False)
///     >>> out["reached"], out["gate"]["switched_at"]   # the gate rejects at t = 8
///     (True, 8)
#[pyfunction]
#[pyo3(signature = (scenario, planner = "acp-rrt", *, seed = 0, timings = true, log = true))]
pub fn rrt<'py>(
    py: Python<'py>,
    scenario: PathBuf,
    planner: &str,
    #[pyo3(from_py_with = crate::args::seed)] seed: u64,
    timings: bool,
    log: bool,
) -> PyResult<Bound<'py, PyAny>> {
    let options = RunOptions {
        timings,
        ..RunOptions::default()
    };
    let mut report = run(py, &scenario, planner, seed, options)?;
    if !log {
        report.log.clear();
    }
    arrays::json(py, &report)
}

/// One ACP-RRT replan: the tree, the path and the inflated predictions of the closed loop's
/// step ``t``, exactly as :func:`rrt` with the same arguments made them (for figures).
///
/// Args:
///     scenario, planner, seed: as for :func:`rrt`.
///     t: the step of the run, ``0 <= t < steps``.
///
/// Returns:
///     A dict of numpy arrays: ``robot`` ``(2,)``; ``nodes`` ``(N, 2)`` tree positions,
///     ``node_t`` ``(N,)`` their time ahead (steps), ``node_confidence`` ``(N,)`` their
///     scheduled confidence, ``parent`` ``(N,)`` (``-1`` for the root); ``path`` the indices
///     from the root to the chosen node; ``predicted`` ``(m, H + 1, 2)`` obstacle centres at
///     horizons ``0..H``, ``obstacle_radius`` ``(m,)``, ``radii`` ``(H,)`` the conformal
///     inflation per horizon (zeros for ``"rrt"``); and ``step``, the run's ``log[t]``
///     (``plan`` status, ``tree_nodes``, confidences, ``collision``, ...).
///
/// Raises:
///     InputError: as :func:`rrt`; a step the run did not reach.
///
/// Example:
///     >>> r = cpnav.rrt_replan("datasets/scenarios/acp-rrt-paper.toml", t=0)
///     >>> r["predicted"].shape, r["radii"].shape, r["step"]["plan"]   # 3 obstacles, H = 50
///     ((3, 51, 2), (50,), 'reached-goal')
///     >>> bool((r["parent"][r["path"][1:]] == r["path"][:-1]).all())
///     True
#[pyfunction]
#[pyo3(signature = (scenario, planner = "acp-rrt", *, seed = 0, t = 0))]
pub fn rrt_replan<'py>(
    py: Python<'py>,
    scenario: PathBuf,
    planner: &str,
    #[pyo3(from_py_with = crate::args::seed)] seed: u64,
    #[pyo3(from_py_with = crate::args::t)] t: usize,
) -> PyResult<Bound<'py, PyDict>> {
    let options = RunOptions {
        timings: false,
        snapshots: true,
        ..RunOptions::default()
    };
    let report = run(py, &scenario, planner, seed, options)?;
    let (Some(snap), Some(step)) = (report.snapshots.get(t), report.log.get(t)) else {
        return Err(errors::input(format!(
            "t {t}: the run on {} ended after {} steps",
            scenario.display(),
            report.steps
        )));
    };
    let out = PyDict::new(py);
    out.set_item("robot", arrays::to_vector(py, snap.robot.to_vec()))?;
    let positions: Vec<Vec<f64>> = snap.nodes.iter().map(|n| n.x.to_vec()).collect();
    out.set_item("nodes", arrays::to_matrix(py, &positions, 2)?)?;
    out.set_item(
        "node_t",
        arrays::to_vector(py, snap.nodes.iter().map(|n| n.t).collect()),
    )?;
    out.set_item(
        "node_confidence",
        arrays::to_vector(py, snap.nodes.iter().map(|n| n.c).collect()),
    )?;
    let parent: Vec<i64> = snap
        .nodes
        .iter()
        .map(|n| n.parent.map_or(-1, |p| p as i64))
        .collect();
    out.set_item("parent", parent.into_pyarray(py))?;
    let path: Vec<i64> = snap.path.iter().map(|&i| i as i64).collect();
    out.set_item("path", path.into_pyarray(py))?;
    let len = snap.predicted.first().map_or(0, Vec::len);
    out.set_item("predicted", arrays::to_points(py, &snap.predicted, len)?)?;
    out.set_item(
        "obstacle_radius",
        arrays::to_vector(py, snap.obstacle_radii.clone()),
    )?;
    out.set_item("radii", arrays::to_vector(py, snap.radii.clone()))?;
    out.set_item("step", arrays::json(py, step)?)?;
    Ok(out)
}
