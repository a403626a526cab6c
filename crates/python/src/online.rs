//! Online conformal regions with delayed feedback (`cpnav_conformal::online`): the methods,
//! a region object with an internal clock, and the replay of a whole stream.

use crate::arrays;
use crate::errors;
use cpnav_conformal::online::{
    AcpBase, AcpSettings, GateSettings, Method, OnlineConformal, PidSettings, Tally, replay,
};
use cpnav_conformal::{ConformalError, Miscoverage};
use pyo3::prelude::*;
use std::sync::Mutex;

/// An online conformal method and its parameters; build one with the static methods
/// :meth:`split`, :meth:`aci`, :meth:`acp`, :meth:`pid` or :meth:`gate`.
///
/// With target miscoverage ``a``, per horizon ``h``::
///
///     split  r = the split-conformal quantile of the calibration scores (fixed)
///     aci    r = the quantile at a_t of the known scores, a_{t+1} = a_t + step (a - e_t)
///     acp    r = lambda_t * base_t, lambda_{t+1} = clip(lambda_t exp(step (e_t - a)))
///     pid    r = q_t + r_t(E_t): quantile tracking with an integrator (conformal PID)
///     gate   split until the exchangeability gate rejects, then acp
///
/// where ``e_t = 1`` when the score exceeded the radius that was handed out for it.
///
/// Example:
///     >>> cpnav.Method.aci(step=0.05).name
///     'aci'
///     >>> cpnav.Method.acp(step=0).name
///     Traceback (most recent call last):
///     ...
///     cpnav.InputError: parameter step = 0: must be finite and > 0
#[pyclass(module = "cpnav", name = "Method", frozen, eq)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PyMethod(pub Method);

fn acp_base(base: &str, window: usize) -> PyResult<AcpBase> {
    Ok(match base {
        "calibrated" => AcpBase::Calibrated,
        "running" => AcpBase::Running,
        "window" => AcpBase::Window(window),
        "external" => AcpBase::External,
        other => {
            return Err(errors::input(format!(
                "base {other:?}: expected calibrated, running, window or external"
            )));
        }
    })
}

impl PyMethod {
    /// Checks the parameters by building the method once (the same checks as every use).
    fn checked(method: Method) -> PyResult<Self> {
        let horizons = match method {
            Method::Gate { gate, .. } => gate.horizon.max(1),
            _ => 1,
        };
        // the parameters' own checks; the target's (an ACP window too small for a finite
        // quantile at it) come when the method meets its target, so check at a = 1/2, the
        // target every window of >= 1 score serves
        let a = Miscoverage::from_ratio(1, 2).map_err(errors::conformal)?;
        OnlineConformal::new(method, &[a], horizons, 1).map_err(|e| method_error(e, method, a))?;
        Ok(PyMethod(method))
    }
}

/// A library error as Python names it: an ACP window too small for the target names its
/// argument (`window_base` of [`PyMethod::gate`], `window` of [`PyMethod::acp`]) and the
/// number of scores it needs.
fn method_error(e: ConformalError, method: Method, a: Miscoverage) -> PyErr {
    let arg = match method {
        Method::Gate { .. } => "window_base",
        _ => "window",
    };
    match e {
        ConformalError::BadParameter {
            name: "window",
            value,
            reason,
        } if matches!(method, Method::Gate { .. } | Method::Acp(_)) => {
            if value < 1.0 {
                errors::input(format!("{arg} {value}: must be >= 1"))
            } else if reason.contains("too few scores") {
                errors::input(format!(
                    "{arg} {value}: holds too few scores for a finite quantile at miscoverage \
                     {} (at least {})",
                    a.value(),
                    a.min_samples()
                ))
            } else {
                errors::input(format!("{arg} {value}: {reason}"))
            }
        }
        // the permutation work of a test: both arguments size it
        ConformalError::BadParameter {
            name: "gate.permutations",
            value,
            reason,
        } if matches!(method, Method::Gate { .. }) && reason.starts_with("times gate.window") => {
            let (window, least) = match method {
                Method::Gate { gate, .. } if gate.block.is_none() => (gate.window, "8"),
                Method::Gate { gate, .. } => (gate.window, "1"),
                _ => (0, "1"),
            };
            errors::input(format!(
                "permutations {value}, window {window}: permutations x (window + {least}) must \
                 be at most 10^9 (the permutation work cap, see docs/limits.md; a test pools \
                 the batch with at least {least} reference scores)"
            ))
        }
        // the gate's horizon is what sizes the layer here (the library names its count)
        ConformalError::BadParameter {
            name: "horizons",
            value,
            reason,
        } if matches!(method, Method::Gate { .. }) => {
            errors::input(format!("horizon {value}: {reason}"))
        }
        e => errors::conformal(e),
    }
}

#[pymethods]
impl PyMethod {
    /// Fixed split-conformal quantiles of the calibration scores.
    #[staticmethod]
    fn split() -> Self {
        PyMethod(Method::Split)
    }

    /// Gibbs and Candes' adaptive conformal inference: ``a_{t+1} = a_t + step (a - e_t)``,
    /// radius the quantile at ``a_t`` of every known score (infinite while ``a_t <= 0``).
    ///
    /// Args:
    ///     step: the step ``gamma > 0``.
    #[staticmethod]
    #[pyo3(signature = (step = 0.05))]
    fn aci(step: f64) -> PyResult<Self> {
        Self::checked(Method::Aci { step })
    }

    /// The paper's calibration-free adaptive CP: radius ``lambda * base``,
    /// ``lambda <- clip(lambda exp(step (e - a)), lambda_min, lambda_max)``.
    ///
    /// Args:
    ///     step: the step ``kappa > 0``.
    ///     lambda0: ``lambda_1``, in ``[lambda_min, lambda_max]``.
    ///     lambda_min: lower clip, ``> 0``.
    ///     lambda_max: upper clip.
    ///     base: what ``lambda`` multiplies: ``"calibrated"`` (the split quantile of the
    ///         calibration scores), ``"running"`` (of every known score), ``"window"`` (of
    ///         the latest ``window`` known scores) or ``"external"`` (set by
    ///         :meth:`OnlineConformal.set_base` before each step, the paper's ``d_min``).
    ///     window: the window of ``base="window"``.
    #[staticmethod]
    #[pyo3(signature = (step = 0.05, lambda0 = 1.0, lambda_min = 0.01, lambda_max = 100.0, base = "calibrated", window = 100))]
    fn acp(
        step: f64,
        lambda0: f64,
        lambda_min: f64,
        lambda_max: f64,
        base: &str,
        #[pyo3(from_py_with = crate::args::window)] window: usize,
    ) -> PyResult<Self> {
        Self::checked(Method::Acp(AcpSettings {
            step,
            lambda0,
            lambda_min,
            lambda_max,
            base: acp_base(base, window)?,
        }))
    }

    /// Conformal PID control (Angelopoulos, Candes and Tibshirani 2023): quantile tracking
    /// ``q_{t+1} = q_t + eta (e_t - a)`` plus the integrator ``K_I tan(E_t ln t / (t c_sat))``,
    /// with ``eta = lr * scale`` and ``K_I = k_i * scale`` relative to the calibrated quantile.
    ///
    /// Args:
    ///     lr: quantile-tracking step (relative), ``>= 0``.
    ///     k_i: integrator gain (relative), ``>= 0``; 0 turns it off.
    ///     c_sat: the saturation constant, ``> 0``.
    #[staticmethod]
    #[pyo3(signature = (lr = 0.1, k_i = 1.0, c_sat = 1.0))]
    fn pid(lr: f64, k_i: f64, c_sat: f64) -> PyResult<Self> {
        Self::checked(Method::Pid(PidSettings { lr, k_i, c_sat }))
    }

    /// Split until the exchangeability gate rejects, then ACP (the paper's pipeline). The
    /// gate tests the calibration scores of ``horizon`` against consecutive batches of
    /// ``window`` newly known scores with the block-permutation KS test, batch ``k`` at level
    /// ``level / 2**k``; the ACP regions learn in the shadow until the switch.
    ///
    /// Args:
    ///     horizon: the horizon whose scores are tested.
    ///     window: newly known scores per test, ``>= 2``.
    ///     level: the gate's level ``alpha_gate`` in (0, 1).
    ///     block: block length of the permutations, or ``None`` for the automatic choice.
    ///     permutations: permutations per test.
    ///     seed: seed of the permutations.
    ///     step, lambda0, lambda_min, lambda_max, base, window_base: ACP after the switch, as
    ///         for :meth:`acp` (``window_base`` is its ``window``).
    #[staticmethod]
    #[pyo3(signature = (horizon = 1, window = 50, level = 0.05, block = None, permutations = 999, seed = 0, step = 0.05, lambda0 = 1.0, lambda_min = 0.01, lambda_max = 100.0, base = "calibrated", window_base = 100))]
    #[expect(clippy::too_many_arguments, reason = "the Python keyword arguments")]
    fn gate(
        #[pyo3(from_py_with = crate::args::horizon)] horizon: usize,
        #[pyo3(from_py_with = crate::args::window)] window: usize,
        level: f64,
        #[pyo3(from_py_with = crate::args::block_or_auto)] block: Option<usize>,
        #[pyo3(from_py_with = crate::args::permutations)] permutations: usize,
        #[pyo3(from_py_with = crate::args::seed)] seed: u64,
        step: f64,
        lambda0: f64,
        lambda_min: f64,
        lambda_max: f64,
        base: &str,
        #[pyo3(from_py_with = crate::args::window_base)] window_base: usize,
    ) -> PyResult<Self> {
        Self::checked(Method::Gate {
            gate: GateSettings {
                horizon,
                window,
                level,
                block,
                permutations,
                seed,
            },
            acp: AcpSettings {
                step,
                lambda0,
                lambda_min,
                lambda_max,
                base: acp_base(base, window_base)?,
            },
        })
    }

    /// The method's name as ``cpnav online --method`` spells it.
    #[getter]
    fn name(&self) -> &'static str {
        self.0.name()
    }

    /// The parameters as a dict (``{"method": name, ...}``).
    fn settings<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        arrays::json(py, &self.0)
    }

    /// Pickling (``pickle``, ``copy``, ``multiprocessing``): rebuilt from its settings as
    /// JSON, through the same checks as the constructors (serde_json reads every float back
    /// to the bit: the workspace builds it with `float_roundtrip`).
    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<(Bound<'py, PyAny>, (String,))> {
        let restore = py.get_type::<PyMethod>().getattr("_from_settings")?;
        let settings = serde_json::to_string(&self.0).map_err(errors::internal)?;
        Ok((restore, (settings,)))
    }

    /// The method of :meth:`__reduce__`'s settings (JSON text).
    #[staticmethod]
    fn _from_settings(settings: &str) -> PyResult<Self> {
        let method: Method = serde_json::from_str(settings)
            .map_err(|e| errors::input(format!("settings {settings:?}: {e}")))?;
        PyMethod::checked(method)
    }

    /// Methods equal by their settings hash alike (a method can key a dict).
    fn __hash__(&self) -> u64 {
        use std::hash::{Hash, Hasher};
        // the settings' text, with -0 written as 0 (equal to it, as `==` compares); no
        // parameter can be NaN
        fn zero(v: &mut serde_json::Value) {
            match v {
                serde_json::Value::Number(n) if n.as_f64() == Some(0.0) => *v = 0.into(),
                serde_json::Value::Object(m) => m.values_mut().for_each(zero),
                _ => {}
            }
        }
        let mut settings = serde_json::to_value(self.0).unwrap_or_default();
        zero(&mut settings);
        let mut h = std::collections::hash_map::DefaultHasher::new();
        settings.to_string().hash(&mut h);
        h.finish()
    }

    fn __repr__(&self) -> String {
        let acp = |s: &AcpSettings| {
            let base = match s.base {
                AcpBase::Calibrated => "'calibrated'".to_string(),
                AcpBase::Running => "'running'".to_string(),
                AcpBase::Window(n) => format!("'window', window={n}"),
                AcpBase::External => "'external'".to_string(),
            };
            format!(
                "step={:?}, lambda0={:?}, lambda_min={:?}, lambda_max={:?}, base={base}",
                s.step, s.lambda0, s.lambda_min, s.lambda_max
            )
        };
        let args = match &self.0 {
            Method::Split => String::new(),
            Method::Aci { step } => format!("step={step:?}"),
            Method::Acp(s) => acp(s),
            Method::Pid(p) => format!("lr={:?}, k_i={:?}, c_sat={:?}", p.lr, p.k_i, p.c_sat),
            Method::Gate { gate: g, acp: s } => format!(
                "horizon={}, window={}, level={:?}, block={}, permutations={}, seed={}, {}",
                g.horizon,
                g.window,
                g.level,
                g.block.map_or("None".to_string(), |b| b.to_string()),
                g.permutations,
                g.seed,
                acp(s).replace("window=", "window_base=")
            ),
        };
        format!("cpnav.Method.{}({args})", self.0.name())
    }
}

/// The state behind [`PyOnline`].
#[derive(Debug)]
struct Online {
    oc: OnlineConformal,
    miscoverage: Miscoverage,
    /// The clock `t`.
    now: i64,
    /// The radii handed out at `now`, if any.
    issued: Option<Vec<f64>>,
    /// Per horizon, the last step at which its score was observed.
    observed: Vec<Option<i64>>,
}

/// Why a call on [`Online`] failed, found with the GIL released and raised only once the lock
/// is given back and the GIL is held again (building a Python exception takes the GIL, and a
/// thread holding the GIL may be waiting on the lock: a deadlock; as `PyGate`'s pushes).
#[derive(Debug)]
enum Fail {
    /// Bad input, with its message.
    Input(String),
    /// A refusal of the regions.
    Conformal(ConformalError),
}

impl Fail {
    fn raise(self) -> PyErr {
        match self {
            Fail::Input(message) => errors::input(message),
            Fail::Conformal(e) => errors::conformal(e),
        }
    }
}

impl Online {
    fn check_h(&self, h: usize) -> Result<usize, Fail> {
        if (1..=self.oc.horizons()).contains(&h) {
            Ok(h)
        } else {
            Err(Fail::Input(format!(
                "h {h}: must be in 1..={}",
                self.oc.horizons()
            )))
        }
    }

    /// Hands out this step's radii, once.
    fn issue(&mut self) -> Result<&[f64], Fail> {
        if self.issued.is_none() {
            let issued = self.oc.issue(self.now).map_err(Fail::Conformal)?;
            self.issued = issued.radii.into_iter().next();
        }
        Ok(self.issued.as_deref().unwrap_or_default())
    }

    /// Adds the calibration scores of the argument `name`.
    fn calibrate(&mut self, table: &[Vec<f64>], width: usize, name: &str) -> Result<(), Fail> {
        let k = self.oc.horizons();
        // the array's width, checked without a row too (a (0, 5) table for 1 horizon passed)
        if width != k {
            return Err(Fail::Input(format!(
                "{name}: {width} columns, the regions have {k} horizons"
            )));
        }
        // every score checked before any is added: a refused table leaves the regions as
        // they were (a bad score in column 2 had already added column 1)
        if !table.is_empty() {
            cpnav_conformal::ScoreTable::from_rows(table)
                .map_err(|e| Fail::Input(format!("{name}: {e}")))?;
        }
        for h in 1..=k {
            let column: Vec<f64> = table.iter().map(|r| r[h - 1]).collect();
            self.oc
                .calibrate(h, &column)
                .map_err(|e| Fail::Input(format!("{name}: {e}")))?;
        }
        Ok(())
    }

    /// Records the score of horizon `h` of the prediction made `h` steps before now.
    fn observe(&mut self, score: f64, h: usize) -> Result<(), Fail> {
        let h = self.check_h(h)?;
        // named as the argument (the library's check says "score at sample 0")
        if !(score.is_finite() && score >= 0.0) {
            return Err(Fail::Input(format!(
                "score {score}: must be finite and >= 0"
            )));
        }
        if self.observed[h - 1] == Some(self.now) {
            return Err(Fail::Input(format!(
                "h {h}: the score of this horizon was already observed at step {}",
                self.now
            )));
        }
        let made_at = self.now - h as i64;
        self.oc.record(made_at, h, score).map_err(Fail::Conformal)?;
        self.observed[h - 1] = Some(self.now);
        Ok(())
    }

    /// Moves the clock one step on, delivering the scores whose truth exists then.
    fn step(&mut self) -> Result<(), Fail> {
        let next = self.now + 1;
        // the library's clock moves even when a delivery fails, so this one moves with it
        // (observe delivers every score at once here: none is held past its step)
        let delivered = self.oc.advance(next);
        self.now = next;
        self.issued = None;
        delivered.map(drop).map_err(Fail::Conformal)
    }

    fn tallies(&self) -> &[Tally] {
        &self.oc.tallies()[0]
    }
}

/// Online conformal regions for horizons ``1..K`` with delayed feedback, on an internal clock
/// ``t = 0, 1, 2, ...`` (one step per prediction).
///
/// At every step ``t`` a robot predicts each obstacle ``h = 1..K`` steps ahead and plans with
/// a region of radius :meth:`radius` ``(h)`` around each prediction; the score of that
/// prediction (its largest error) is known only at step ``t + h``, when the truth exists. The
/// loop is::
///
///     for t in range(T):
///         for h in 1..K:  oc.observe(score of the prediction made at t - h, h)
///         radii = oc.radii()          # the regions of the prediction made now
///         ...plan with radii...
///         oc.step()                   # t -> t + 1
///
/// * :meth:`radius` / :meth:`radii` hand out the regions of the prediction made at the
///   current step, all horizons at once, on the first call of the step; later calls in the
///   same step return the same values. Observe this step's scores first so that they count.
/// * :meth:`observe` ``(score, h)`` is the score of horizon ``h`` of the prediction made
///   ``h`` steps before the current step. Its error ``1{score > r}`` is measured against the
///   radius that was handed out for that prediction; a prediction that was never handed out
///   (before the first step, or a step without :meth:`radius`) only calibrates.
/// * No method ever sees a score before its truth exists.
///
/// Args:
///     method: a :class:`Method`.
///     miscoverage: the target ``a`` in (0, 1), as for :func:`quantiles`.
///     horizons: ``K >= 1``.
///     calibration: optional ``(n, K)`` scores known from the start.
///
/// Example:
///     >>> oc = cpnav.OnlineConformal(cpnav.Method.split(), 0.2, 1,
///     ...                            calibration=np.arange(1, 10.0).reshape(9, 1))
///     >>> oc.radius(1)
///     8.0
///     >>> oc.step(); oc.observe(9.0, 1)   # the prediction of t = 0 missed
///     >>> oc.realized
///     array([1.])
#[pyclass(module = "cpnav", name = "OnlineConformal", frozen)]
pub struct PyOnline {
    inner: Mutex<Online>,
}

impl PyOnline {
    /// Runs `f` on the regions with the GIL released: a `step` or `observe` may run the
    /// gate's permutation tests for a while, and neither that nor waiting for the lock held by
    /// another thread's call may stop every Python thread. Every method goes through here, so
    /// no thread waits on the lock with the GIL held (a deadlock with one that holds the lock
    /// and waits for the GIL).
    fn with<T: Send>(
        &self,
        py: Python<'_>,
        f: impl FnOnce(&mut Online) -> Result<T, Fail> + Send,
    ) -> PyResult<T> {
        py.detach(|| self.inner.lock().map(|mut s| f(&mut s)).map_err(|_| ()))
            .map_err(|()| errors::internal("the regions were poisoned by a panic"))?
            .map_err(Fail::raise)
    }

    /// One value of every horizon's tally as an array (``nan`` where there is none).
    fn per_horizon<'py>(
        &self,
        py: Python<'py>,
        value: fn(&Tally) -> Option<f64>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let v = self.read(py, |s| {
            s.tallies()
                .iter()
                .map(|t| value(t).unwrap_or(f64::NAN))
                .collect()
        })?;
        Ok(arrays::to_vector(py, v))
    }

    /// [`PyOnline::with`] for a read that cannot fail.
    fn read<T: Send>(&self, py: Python<'_>, f: impl FnOnce(&Online) -> T + Send) -> PyResult<T> {
        self.with(py, |s| Ok(f(s)))
    }
}

#[pymethods]
impl PyOnline {
    #[new]
    #[pyo3(signature = (method, miscoverage, horizons, calibration = None))]
    fn new(
        method: &Bound<'_, PyMethod>,
        miscoverage: &Bound<'_, PyAny>,
        #[pyo3(from_py_with = crate::args::horizons)] horizons: usize,
        calibration: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let a = arrays::miscoverage(miscoverage, "miscoverage")?;
        let mut oc = OnlineConformal::new(method.get().0, &[a], horizons, 1)
            .map_err(|e| method_error(e, method.get().0, a))?;
        oc.advance(0).map_err(errors::conformal)?;
        let mut online = Online {
            oc,
            miscoverage: a,
            now: 0,
            issued: None,
            observed: vec![None; horizons],
        };
        if let Some(c) = calibration {
            let (rows, width) = arrays::rows_and_width(c, "calibration", "(n, K)")?;
            online
                .calibrate(&rows, width, "calibration")
                .map_err(Fail::raise)?;
        }
        Ok(PyOnline {
            inner: Mutex::new(online),
        })
    }

    /// Adds ``(n, K)`` calibration scores known from the start (historical data).
    fn calibrate(&self, py: Python<'_>, scores: &Bound<'_, PyAny>) -> PyResult<()> {
        let (rows, width) = arrays::rows_and_width(scores, "scores", "(n, K)")?;
        self.with(py, |s| s.calibrate(&rows, width, "scores"))
    }

    /// The radius of horizon ``h`` handed out for the prediction made at the current step
    /// (``inf`` when no finite radius is valid yet).
    fn radius(
        &self,
        py: Python<'_>,
        #[pyo3(from_py_with = crate::args::h)] h: usize,
    ) -> PyResult<f64> {
        self.with(py, |s| {
            let h = s.check_h(h)?;
            Ok(s.issue()?[h - 1])
        })
    }

    /// The radii of horizons ``1..K`` handed out for the prediction made at the current step.
    fn radii<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        // the lock is released before Python builds the array
        let v = self.with(py, |s| Ok(s.issue()?.to_vec()))?;
        Ok(arrays::to_vector(py, v))
    }

    /// Records the score of horizon ``h`` of the prediction made ``h`` steps ago (its truth
    /// exists now); the regions learn from it at once.
    ///
    /// Raises:
    ///     InputError: a NaN, infinite or negative score, ``h`` outside ``1..K``, or a second
    ///         score for the same horizon in one step.
    fn observe(
        &self,
        py: Python<'_>,
        score: f64,
        #[pyo3(from_py_with = crate::args::h)] h: usize,
    ) -> PyResult<()> {
        self.with(py, |s| s.observe(score, h))
    }

    /// Moves the clock one step on (``t -> t + 1``).
    fn step(&self, py: Python<'_>) -> PyResult<()> {
        self.with(py, Online::step)
    }

    /// Sets the ACP base of horizon ``h`` for the regions handed out from now on (methods
    /// with ``base="external"``; ignored otherwise).
    fn set_base(
        &self,
        py: Python<'_>,
        #[pyo3(from_py_with = crate::args::h)] h: usize,
        base: f64,
    ) -> PyResult<()> {
        self.with(py, |s| {
            let h = s.check_h(h)?;
            s.oc.set_base(0, h, base).map_err(Fail::Conformal)
        })
    }

    /// The clock: the current step ``t``.
    #[getter]
    fn t(&self, py: Python<'_>) -> PyResult<i64> {
        self.read(py, |s| s.now)
    }

    /// The number of horizons ``K``.
    #[getter]
    fn horizons(&self, py: Python<'_>) -> PyResult<usize> {
        self.read(py, |s| s.oc.horizons())
    }

    /// The target miscoverage.
    #[getter]
    fn miscoverage(&self, py: Python<'_>) -> PyResult<f64> {
        self.read(py, |s| s.miscoverage.value())
    }

    /// The method.
    #[getter]
    fn method(&self, py: Python<'_>) -> PyResult<PyMethod> {
        self.read(py, |s| PyMethod(s.oc.method()))
    }

    /// Whether the regions in use are ACP's (always for ``acp``, after the switch for
    /// ``gate``).
    #[getter]
    fn adaptive(&self, py: Python<'_>) -> PyResult<bool> {
        self.read(py, |s| s.oc.adaptive())
    }

    /// Per horizon, the realised miscoverage of the handed-out regions whose score is known
    /// (``nan`` before the first).
    #[getter]
    fn realized<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        self.per_horizon(py, Tally::realized)
    }

    /// Per horizon, the number of handed-out regions whose score is known.
    #[getter]
    fn scored(&self, py: Python<'_>) -> PyResult<Vec<usize>> {
        self.read(py, |s| s.tallies().iter().map(|t| t.scored).collect())
    }

    /// Per horizon, the mean finite radius handed out (``nan`` if none was finite).
    #[getter]
    fn mean_radius<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        self.per_horizon(py, Tally::mean_radius)
    }

    /// Per horizon, ACP's current ``lambda`` (``acp`` and ``gate``; ``None`` otherwise).
    #[getter]
    fn lambdas<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyAny>>> {
        let lambdas: Option<Vec<f64>> = self.read(py, |s| {
            let regions = s.oc.acp_regions();
            let row = regions.first().filter(|r| !r.is_empty());
            row.map(|r| r.iter().map(|x| x.lambda()).collect())
        })?;
        Ok(lambdas.map(|v| arrays::to_vector(py, v)))
    }

    /// The gate's state (``gate`` only, else ``None``): ``{"tests", "block", "last":
    /// [ks, p_value] or None, "switched_at": step or None}``.
    #[getter]
    fn gate<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyAny>>> {
        let state = self.read(py, |s| s.oc.gate_state())?;
        state.map(|g| arrays::json(py, &g)).transpose()
    }

    fn __repr__(&self, py: Python<'_>) -> PyResult<String> {
        self.read(py, |s| {
            format!(
                "cpnav.OnlineConformal({}, miscoverage={}, horizons={}, t={})",
                s.oc.method().name(),
                s.miscoverage.value(),
                s.oc.horizons(),
                s.now
            )
        })
    }
}

/// Replays a stream of score rows the way a robot meets it, as ``cpnav online``: sample ``j``
/// is predicted at ``times[j]`` (strictly increasing), its score of horizon ``h``
/// (``scores[j, h-1]``) becomes known at ``times[j] + h * delay``; the first ``warmup``
/// samples only calibrate, every later one is handed a region per horizon from what is known
/// at its time and scored against it.
///
/// Args:
///     times: ``(n,)`` integer times (frames for ETH/UCY, ``delay=10``).
///     scores: ``(n, K)`` scores.
///     method: a :class:`Method`.
///     miscoverage: the target, as for :func:`quantiles`.
///     warmup: samples that only calibrate.
///     delay: clock units per horizon step.
///
/// Returns:
///     The dict of ``cpnav online --json``: ``method``, ``samples``, ``scored``,
///     ``miscoverage``, ``realized``, ``mean_radius``, ``infinite``, ``switched_at``,
///     ``hindsight_radius`` (and ``gate`` for the gate).
///
/// Example:
///     >>> cal = cpnav.calibrate("datasets/eth-ucy/biwi_hotel.txt", "cv")
///     >>> out = cpnav.replay(cal["frames"], cal["scores"], cpnav.Method.aci(), 0.1, delay=10)
///     >>> out["scored"], bool(abs(out["realized"][0] - 0.1) < 0.05)
///     (395, True)
#[pyfunction(name = "replay")]
#[pyo3(signature = (times, scores, method, miscoverage, *, warmup = 50, delay = 1))]
pub fn replay_stream<'py>(
    py: Python<'py>,
    times: &Bound<'py, PyAny>,
    scores: &Bound<'py, PyAny>,
    method: &Bound<'py, PyMethod>,
    miscoverage: &Bound<'py, PyAny>,
    #[pyo3(from_py_with = crate::args::warmup)] warmup: usize,
    #[pyo3(from_py_with = crate::args::delay)] delay: i64,
) -> PyResult<Bound<'py, PyAny>> {
    let a = arrays::miscoverage(miscoverage, "miscoverage")?;
    let rows = arrays::rows(scores, "scores", "(n, K)")?;
    let times = crate::args::times(times, rows.len())?;
    if warmup >= rows.len() {
        return Err(errors::input(format!(
            "warmup {warmup} leaves none of the {} samples to score",
            rows.len()
        )));
    }
    if times.len() != rows.len() {
        return Err(errors::input(format!(
            "times: {} values for {} score rows (one time per row)",
            times.len(),
            rows.len()
        )));
    }
    if let Some(j) = (1..times.len()).find(|&j| times[j] <= times[j - 1]) {
        return Err(errors::input(format!(
            "times: not strictly increasing at index {j} ({} after {})",
            times[j],
            times[j - 1]
        )));
    }
    let method = method.get().0;
    let report = py
        .detach(|| replay(&times, &rows, warmup, method, a, delay))
        .map_err(|e| match e {
            // the argument named, as quantiles() names it
            ConformalError::BadScore { .. } => errors::input(format!("scores: {e}")),
            e => method_error(e, method, a),
        })?;
    // as the command line warns on stderr
    if let (Method::Gate { gate, .. }, Some(state)) = (method, &report.gate)
        && let Some(w) = gate.exhausted_warning(state)
    {
        errors::warn(py, &w)?;
    }
    arrays::json(py, &report)
}
