//! The exchangeability gate (`cpnav-exchangeability`): the exact two-sample KS distance, the
//! block-permutation test, the automatic block length and the warm-up gate.

use crate::arrays;
use crate::errors;
use cpnav_exchangeability::{
    BlockPermutationTest, ExchangeabilityError, ExchangeabilityGate, GateConfig,
};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::sync::Mutex;

/// The two-sample Kolmogorov-Smirnov distance ``sup_x |F_a(x) - F_b(x)|`` of the empirical
/// CDFs, computed exactly (ties included).
///
/// Raises:
///     InputError: an empty sample, a NaN or infinite value.
///
/// Example:
///     >>> cpnav.ks_distance([1.0, 2.0, 3.0, 4.0], [3.5, 4.5])
///     0.75
#[pyfunction]
#[pyo3(signature = (a, b))]
pub fn ks_distance(a: &Bound<'_, PyAny>, b: &Bound<'_, PyAny>) -> PyResult<f64> {
    let a = sample(a, "a")?;
    let b = sample(b, "b")?;
    cpnav_exchangeability::ks_distance(&a, &b).map_err(errors::exchangeability)
}

/// A non-empty 1-D sample of finite values, its faults named by the argument (the library
/// names its roles, "calibration" and "new", which [`ks_distance`]'s `a` and `b` are not).
fn sample(value: &Bound<'_, PyAny>, name: &str) -> PyResult<Vec<f64>> {
    let v = arrays::vector(value, name)?;
    if v.is_empty() {
        return Err(errors::input(format!("{name}: the sample is empty")));
    }
    finite(name, &v)?;
    Ok(v)
}

/// Maps a test-construction error to the argument at fault, as ``cpnav gate`` does.
fn test_error(e: ExchangeabilityError) -> PyErr {
    match e {
        ExchangeabilityError::ZeroBlock => errors::input(format!("block 0: {e}")),
        ExchangeabilityError::ZeroPermutations => errors::input(format!("permutations 0: {e}")),
        ExchangeabilityError::ZeroWarmup => errors::input(format!("warmup 0: {e}")),
        ExchangeabilityError::TooManyPermutations { value, .. } => {
            errors::input(format!("permutations {value}: {e} (see docs/limits.md)"))
        }
        ExchangeabilityError::TooMuchWork { permutations, .. } => errors::input(format!(
            "permutations {permutations}: {e} (see docs/limits.md)"
        )),
        ExchangeabilityError::LevelOutOfRange(level) => {
            errors::input(format!("level {level}: {e}"))
        }
        other => errors::input(other),
    }
}

/// The exchangeability gate on two samples, as ``cpnav gate``: the KS distance ``D`` of the
/// calibration and new scores and its block-permutation p-value. Pool ``Z = (calibration,
/// new)``, cut it into consecutive blocks of ``block`` values (the last may be shorter),
/// shuffle the blocks, split back into the first ``n`` and last ``m`` values and recompute the
/// distance, ``permutations`` times: ``p = (1 + #{D* >= D}) / (permutations + 1)``.
///
/// Args:
///     calibration: ``(n,)`` calibration scores.
///     new: ``(m,)`` new scores.
///     block: block length ``L >= 1`` (1: the ordinary permutation test).
///     permutations: ``N >= 1``.
///     seed: seed of the permutations (same seed, same p-value).
///     level: the gate level in (0, 1); ``reject`` is ``p < level``.
///
/// Returns:
///     The dict of ``cpnav gate --json``: ``{"ks", "p_value", "reject", "n_calibration",
///     "n_new"}``.
///
/// Example:
///     >>> out = cpnav.gate([1.0, 2.0, 3.0, 4.0], [10.0, 11.0, 12.0, 13.0], permutations=199, seed=7)
///     >>> out["ks"], out["reject"]
///     (1.0, True)
#[pyfunction]
#[pyo3(signature = (calibration, new, *, block = 1, permutations = 999, seed = 0, level = 0.05))]
pub fn gate<'py>(
    py: Python<'py>,
    calibration: &Bound<'py, PyAny>,
    new: &Bound<'py, PyAny>,
    #[pyo3(from_py_with = crate::args::block)] block: usize,
    #[pyo3(from_py_with = crate::args::permutations)] permutations: usize,
    #[pyo3(from_py_with = crate::args::seed)] seed: u64,
    level: f64,
) -> PyResult<Bound<'py, PyDict>> {
    if !(level > 0.0 && level < 1.0) {
        return Err(errors::input(format!("level {level}: must be in (0, 1)")));
    }
    let test = BlockPermutationTest::new(block, permutations, seed).map_err(test_error)?;
    let calibration = arrays::vector(calibration, "calibration")?;
    let new = arrays::vector(new, "new")?;
    // as `cpnav gate` reads its files: scores, so finite, none negative and none empty
    // (checked before the warning about the test's power, which would be about nothing)
    for (name, scores) in [("calibration", &calibration), ("new", &new)] {
        if scores.is_empty() {
            return Err(errors::input(format!("{name}: no scores")));
        }
        finite(name, scores)?;
        non_negative(name, 0, scores)?;
    }
    if let Some(w) = test.cannot_reject(level, calibration.len() + new.len()) {
        errors::warn(py, &w)?;
    }
    // the work cap names --permutations, as the command line's
    let outcome = py
        .detach(|| test.run(&calibration, &new))
        .map_err(test_error)?;
    let out = PyDict::new(py);
    out.set_item("ks", outcome.ks)?;
    out.set_item("p_value", outcome.p_value)?;
    out.set_item("reject", outcome.reject(level))?;
    out.set_item("n_calibration", outcome.n_calibration)?;
    out.set_item("n_new", outcome.n_new)?;
    Ok(out)
}

/// Refuses a negative score of `scores`, named `name[first + i]`: the gate's inputs are
/// nonconformity scores, as `cpnav gate` reads them.
fn non_negative(name: &str, first: usize, scores: &[f64]) -> PyResult<()> {
    match scores.iter().position(|&x| x < 0.0) {
        Some(i) => Err(negative(name, first + i, scores[i])),
        None => Ok(()),
    }
}

/// The error of a negative score `x` at `name[index]`.
fn negative(name: &str, index: usize, x: f64) -> PyErr {
    errors::input(format!("{name}[{index}] {x}: a score must be >= 0"))
}

/// Refuses a NaN or infinite value of `values`, named `name[i]`.
fn finite(name: &str, values: &[f64]) -> PyResult<()> {
    match values.iter().position(|x| !x.is_finite()) {
        Some(i) => Err(errors::input(format!(
            "{name}[{i}] = {}: must be finite",
            values[i]
        ))),
        None => Ok(()),
    }
}

/// The automatic block length of a dependent series (Politis and White's estimate, scaled
/// and capped at ``len(x) / 4``), what the online gate uses when no block is given.
///
/// Example:
///     >>> cpnav.automatic_block_length([0.5] * 100)
///     1
#[pyfunction]
#[pyo3(signature = (x))]
pub fn automatic_block_length(py: Python<'_>, x: &Bound<'_, PyAny>) -> PyResult<usize> {
    let x = arrays::vector(x, "x")?;
    py.detach(|| cpnav_exchangeability::automatic_block_length(&x))
        .map_err(errors::exchangeability)
}

/// The warm-up exchangeability gate (the paper's Sec. 3.2.1): collects ``warmup`` new scores,
/// tests them once against the calibration scores with the block-permutation KS test, and
/// keeps its decision.
///
/// Args:
///     calibration: ``(n,)`` calibration scores.
///     warmup: ``W0 >= 1`` new scores to collect.
///     level: the gate level in (0, 1): reject when ``p < level``.
///     block: block length ``>= 1``.
///     permutations: ``>= 1``.
///     seed: seed of the permutations.
///
/// Raises:
///     InputError: an empty, NaN, infinite or negative calibration score, a setting out of
///         range; from :meth:`push`, a NaN, infinite or negative score.
///
/// Example:
///     >>> g = cpnav.ExchangeabilityGate(np.arange(100) / 100, warmup=3, permutations=199, seed=42)
///     >>> g.push(5.0)
///     {'state': 'undecided', 'collected': 1, 'needed': 3}
///     >>> _ = g.push(6.0); g.push(7.0)["state"]
///     'not_exchangeable'
///     >>> g.uses_calibrated_cp
///     False
#[pyclass(module = "cpnav", name = "ExchangeabilityGate", frozen)]
pub struct PyGate {
    inner: Mutex<ExchangeabilityGate>,
}

/// Why a push failed, found with the GIL released and turned into a Python exception only
/// once the lock is given back and the GIL is held again: building an exception needs the GIL,
/// and a thread holding the GIL may be waiting on the lock (a deadlock).
enum PushFailure {
    /// A negative score, at this index among the pushed ones.
    Negative(usize),
    /// The gate refused it (a NaN or infinite score).
    Gate(ExchangeabilityError),
}

impl PyGate {
    /// Runs `f` on the gate with the GIL released: the lock may be held by a `push` whose
    /// permutation test runs for a while, and waiting for it with the GIL held would stop
    /// every Python thread.
    fn with_gate<T: Send>(
        &self,
        py: Python<'_>,
        f: impl FnOnce(&mut ExchangeabilityGate) -> T + Send,
    ) -> PyResult<T> {
        py.detach(|| self.inner.lock().map(|mut g| f(&mut g)).map_err(|_| ()))
            .map_err(|()| errors::internal("the gate was poisoned by a panic"))
    }
}

#[pymethods]
impl PyGate {
    #[new]
    #[pyo3(signature = (calibration, *, warmup = 50, level = 0.05, block = 1, permutations = 999, seed = 0))]
    fn new(
        py: Python<'_>,
        calibration: &Bound<'_, PyAny>,
        #[pyo3(from_py_with = crate::args::warmup)] warmup: usize,
        level: f64,
        #[pyo3(from_py_with = crate::args::block)] block: usize,
        #[pyo3(from_py_with = crate::args::permutations)] permutations: usize,
        #[pyo3(from_py_with = crate::args::seed)] seed: u64,
    ) -> PyResult<Self> {
        let calibration = arrays::vector(calibration, "calibration")?;
        non_negative("calibration", 0, &calibration)?;
        let config = GateConfig {
            warmup,
            level,
            block,
            permutations,
            seed,
        };
        let pooled = calibration.len().saturating_add(warmup);
        let gate = ExchangeabilityGate::new(calibration, config).map_err(|e| match e {
            // the warm-up sizes the test's work as much as the permutations do
            ExchangeabilityError::TooMuchWork { permutations, .. } => errors::input(format!(
                "permutations {permutations}, warmup {warmup}: {e} (see docs/limits.md)"
            )),
            // the warm-up sizes the pooled sample too
            ExchangeabilityError::TooManyScores { .. } => {
                errors::input(format!("warmup {warmup}: {e} (see docs/limits.md)"))
            }
            other => test_error(other),
        })?;
        if let Some(w) = config.test().cannot_reject(level, pooled) {
            errors::warn(py, &w)?;
        }
        Ok(PyGate {
            inner: Mutex::new(gate),
        })
    }

    /// Feeds one new score and returns the decision: ``{"state": "undecided", "collected",
    /// "needed"}`` while collecting, then ``{"state": "exchangeable" | "not_exchangeable",
    /// "ks", "p_value", "n_calibration", "n_new"}``.
    fn push<'py>(&self, py: Python<'py>, score: f64) -> PyResult<Bound<'py, PyAny>> {
        // the test runs without the GIL, and the lock is released before Python builds an
        // exception or turns the decision into a dict (json.loads may hand the GIL to a
        // thread that waits on the lock)
        let decision = self
            .with_gate(py, |gate| {
                if score < 0.0 {
                    return Err(PushFailure::Negative(gate.pushed()));
                }
                gate.push(score).cloned().map_err(PushFailure::Gate)
            })?
            .map_err(|f| match f {
                PushFailure::Negative(i) => negative("new", i, score),
                PushFailure::Gate(e) => errors::exchangeability(e),
            })?;
        arrays::json(py, &decision)
    }

    /// The current decision (as :meth:`push` returns it).
    #[getter]
    fn decision<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let decision = self.with_gate(py, |g| g.decision().clone())?;
        arrays::json(py, &decision)
    }

    /// Whether to use the calibrated quantiles: true while undecided or exchangeable, false
    /// once the gate has rejected (then use adaptive CP).
    #[getter]
    fn uses_calibrated_cp(&self, py: Python<'_>) -> PyResult<bool> {
        self.with_gate(py, |g| g.uses_calibrated_cp())
    }

    /// How many finite scores have been pushed, including those after the decision.
    #[getter]
    fn pushed(&self, py: Python<'_>) -> PyResult<usize> {
        self.with_gate(py, |g| g.pushed())
    }
}
