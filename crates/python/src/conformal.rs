//! Split conformal prediction on a scores array: quantiles, quantile tables, confidence of
//! clearances, coverage and the union bound (`cpnav-conformal`, `cpnav-predict`).

use crate::arrays::{self, miscoverage, score_table};
use crate::errors;
use cpnav_conformal::{CalibratedScores, ConfidenceForm, Quantile};
use numpy::ndarray::ArrayD;
use numpy::{AllowTypeChange, IntoPyArray, PyArrayLikeDyn};
use pyo3::exceptions::PyTypeError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyString};

/// The most levels [`quantile_table`] takes.
const MAX_LEVELS: usize = 10_000;

fn form(paper_confidence: bool) -> ConfidenceForm {
    if paper_confidence {
        ConfidenceForm::Paper
    } else {
        ConfidenceForm::FiniteSample
    }
}

fn finite_or_inf(q: &[Quantile]) -> Vec<f64> {
    q.iter().map(|q| q.to_f64()).collect()
}

/// Per-horizon split-conformal quantiles, as ``cpnav quantiles``.
///
/// With ``n`` samples the rank is ``r = ceil((n + 1)(1 - miscoverage))``, computed exactly
/// from the miscoverage's shortest decimal (``0.1`` is 1/10, not the nearest double); ``q_t``
/// is the ``r``-th smallest score of column ``t``, or ``inf`` when ``r > n``.
///
/// Args:
///     scores: ``(n, K)`` array, one row per calibration sample, one column per horizon;
///         finite and ``>= 0``.
///     miscoverage: ``a`` in (0, 1), a float or a decimal string (``"0.05"``, ``"1/20"``).
///
/// Returns:
///     ``(K,)`` float array; ``inf`` for an infinite quantile.
///
/// Raises:
///     InputError: a miscoverage outside (0, 1), an empty or non-2-D array, a NaN, infinite
///         or negative score.
///
/// Example:
///     >>> import numpy as np
///     >>> scores = np.arange(1, 10, dtype=float).reshape(9, 1) / 10
///     >>> cpnav.quantiles(scores, 0.2)   # rank ceil(10 * 0.8) = 8
///     array([0.8])
///     >>> cpnav.quantiles(scores, 0.05)  # rank 10 > 9
///     array([inf])
#[pyfunction]
#[pyo3(signature = (scores, miscoverage))]
pub fn quantiles<'py>(
    py: Python<'py>,
    scores: &Bound<'py, PyAny>,
    #[pyo3(from_py_with = parse_miscoverage)] miscoverage: cpnav_conformal::Miscoverage,
) -> PyResult<Bound<'py, PyAny>> {
    let table = score_table(scores, "scores")?;
    let cal = CalibratedScores::new(&table);
    Ok(arrays::to_vector(
        py,
        finite_or_inf(&cal.quantiles(miscoverage)),
    ))
}

fn parse_miscoverage(value: &Bound<'_, PyAny>) -> PyResult<cpnav_conformal::Miscoverage> {
    miscoverage(value, "miscoverage")
}

/// Quantiles for several miscoverage levels at once (the paper's quantile table).
///
/// Args:
///     scores: ``(n, K)`` scores array.
///     miscoverages: the levels, each as for :func:`quantiles`.
///
/// Returns:
///     ``(L, K)`` float array: row ``l`` is ``quantiles(scores, miscoverages[l])``.
///
/// Raises:
///     InputError: no levels (or more than 10,000), a level outside (0, 1), bad scores.
///     TypeError: a string instead of a sequence of levels.
///
/// Example:
///     >>> scores = np.arange(1, 10, dtype=float).reshape(9, 1)
///     >>> cpnav.quantile_table(scores, [0.5, 0.2])
///     array([[5.],
///            [8.]])
#[pyfunction]
#[pyo3(signature = (scores, miscoverages))]
pub fn quantile_table<'py>(
    py: Python<'py>,
    scores: &Bound<'py, PyAny>,
    miscoverages: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyAny>> {
    let table = score_table(scores, "scores")?;
    if miscoverages.is_instance_of::<PyString>()
        || miscoverages.is_instance_of::<pyo3::types::PyBytes>()
    {
        return Err(PyTypeError::new_err(
            "argument 'miscoverages': expected a sequence of levels, got a string or bytes (use [\"0.1\"])",
        ));
    }
    // an endless iterator is read up to one level past the cap, not forever
    let levels = crate::args::bounded(miscoverages, "miscoverages", MAX_LEVELS, "levels")?
        .iter()
        .map(|a| miscoverage(a, "miscoverages"))
        .collect::<PyResult<Vec<_>>>()?;
    if levels.is_empty() {
        return Err(errors::input("miscoverages: no levels"));
    }
    // the table, not each of its sizes: 10,000 levels of 50,000 horizons asked for 4 GB twice
    if levels.len().saturating_mul(table.horizons()) > arrays::MAX_OUTPUT_VALUES {
        return Err(errors::input(format!(
            "miscoverages: {} levels x {} horizons exceed the cap of {} quantiles (see \
             docs/limits.md)",
            levels.len(),
            table.horizons(),
            arrays::MAX_OUTPUT_VALUES
        )));
    }
    let cal = CalibratedScores::new(&table);
    let q = cal.quantile_table(&levels).map_err(errors::conformal)?;
    let rows: Vec<Vec<f64>> = q.values.iter().map(|r| finite_or_inf(r)).collect();
    arrays::to_matrix(py, &rows, table.horizons())
}

/// The split-conformal rank ``ceil((n + 1)(1 - miscoverage))`` in exact integer arithmetic
/// (a rank above ``n`` means an infinite quantile).
///
/// Example:
///     >>> cpnav.rank(999, 0.059)   # the float formula gives 942
///     941
#[pyfunction]
#[pyo3(signature = (n, miscoverage))]
pub fn rank(
    #[pyo3(from_py_with = crate::args::n)] n: usize,
    #[pyo3(from_py_with = parse_miscoverage)] miscoverage: cpnav_conformal::Miscoverage,
) -> usize {
    miscoverage.rank(n)
}

/// The conformal confidence of clearances: ``c(d, t) = #{j : R_j(min(t, K)) <= d} / (n + 1)``
/// (``/ n`` with ``paper_confidence=True``), the per-cell confidence of the planners.
///
/// Args:
///     scores: ``(n, K)`` scores array.
///     clearance: the clearance ``d`` (a float or an array of any shape).
///     t: the time step ``t >= 0``; column ``min(t, K)`` is used (column 1 for ``t = 0``).
///     paper_confidence: divide by ``n`` (the paper) instead of ``n + 1``.
///
/// Returns:
///     A float for a scalar clearance (a float or a 0-d array), else a float array of the
///     clearance's shape.
///
/// Raises:
///     InputError: bad scores; a NaN or non-numeric clearance.
///
/// Example:
///     >>> scores = np.array([[0.1], [0.2], [0.3], [0.4]])
///     >>> cpnav.confidence(scores, 0.25)
///     0.4
///     >>> cpnav.confidence(scores, [0.25, 1.0], paper_confidence=True)
///     array([0.5, 1. ])
#[pyfunction]
#[pyo3(signature = (scores, clearance, t = 1, *, paper_confidence = false))]
pub fn confidence<'py>(
    py: Python<'py>,
    scores: &Bound<'py, PyAny>,
    clearance: &Bound<'py, PyAny>,
    #[pyo3(from_py_with = crate::args::t)] t: usize,
    paper_confidence: bool,
) -> PyResult<Bound<'py, PyAny>> {
    let table = score_table(scores, "scores")?;
    let cal = CalibratedScores::new(&table);
    let form = form(paper_confidence);
    arrays::check_numeric(clearance, "clearance")?;
    let d: PyArrayLikeDyn<'py, f64, AllowTypeChange> = clearance
        .extract()
        .map_err(|e| errors::input(format!("clearance: expected numbers ({e})")))?;
    let d = d.as_array();
    if d.iter().any(|v| v.is_nan()) {
        return Err(errors::input("clearance: NaN has no confidence"));
    }
    // a scalar (a float or a 0-d array) gives a float, anything else an array of its shape
    if d.ndim() == 0 {
        let d = d.iter().next().copied().unwrap_or(f64::NAN);
        return Ok(cal.confidence(t, d, form).into_pyobject(py)?.into_any());
    }
    let c: ArrayD<f64> = d.mapv(|d| cal.confidence(t, d, form));
    Ok(c.into_pyarray(py).into_any())
}

/// The trajectory-level union bound (the paper's Theorem 1): ``min(1, sum_t (1 - c_t))``, an
/// upper bound on the probability that any step is unsafe. Each confidence is clamped into
/// [0, 1]; a NaN counts as 0.
///
/// Example:
///     >>> round(cpnav.union_bound([0.99, 0.98, 0.97]), 12)
///     0.06
#[pyfunction]
#[pyo3(signature = (confidences))]
pub fn union_bound(confidences: &Bound<'_, PyAny>) -> PyResult<f64> {
    let c = arrays::vector(confidences, "confidences")?;
    Ok(cpnav_conformal::union_bound(c))
}

/// Quantiles of the calibration scores and their empirical coverage on test scores, as
/// ``cpnav coverage``.
///
/// Args:
///     calibration: ``(n, K)`` calibration scores.
///     test: ``(m, K)`` test scores (same ``K``).
///     miscoverage: as for :func:`quantiles`.
///
/// Returns:
///     ``{"n_calibration": n, "n_test": m, "quantiles": (K,) array (inf if infinite),
///     "coverage": (K,) array}`` with ``coverage[t-1] = #{j : R_j(t) <= q_t} / m``.
///
/// Example:
///     >>> cal = np.arange(1, 10, dtype=float).reshape(9, 1)
///     >>> out = cpnav.coverage(cal, [[7.5], [8.0], [9.5]], 0.2)
///     >>> out["quantiles"], out["coverage"]
///     (array([8.]), array([0.66666667]))
#[pyfunction]
#[pyo3(signature = (calibration, test, miscoverage))]
pub fn coverage<'py>(
    py: Python<'py>,
    calibration: &Bound<'py, PyAny>,
    test: &Bound<'py, PyAny>,
    #[pyo3(from_py_with = parse_miscoverage)] miscoverage: cpnav_conformal::Miscoverage,
) -> PyResult<Bound<'py, PyDict>> {
    let cal = score_table(calibration, "calibration")?;
    let test = score_table(test, "test")?;
    let c = cpnav_predict::coverage(&cal, &test, miscoverage)
        .map_err(|e| errors::input(format!("calibration / test: {e}")))?;
    let out = PyDict::new(py);
    out.set_item("n_calibration", c.n_calibration)?;
    out.set_item("n_test", c.n_test)?;
    out.set_item(
        "quantiles",
        arrays::to_vector(py, finite_or_inf(&c.quantiles)),
    )?;
    out.set_item("coverage", arrays::to_vector(py, c.coverage))?;
    Ok(out)
}
