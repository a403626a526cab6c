//! The Python exceptions and the mapping from each crate's error to them.
//!
//! ```text
//! CpnavError(Exception)                   every error raised by cpnav
//! ├── InputError(CpnavError, ValueError)  bad input: what `cpnav` exits with code 2 for
//! └── InternalError(CpnavError, RuntimeError)  any other failure: exit code 1
//! ```
//!
//! The message is the command line's (`cpnav: MESSAGE` on stderr) without the `cpnav: `
//! prefix: the library errors' own text, which names the file, line, key or value at fault.
//! Where the command line prefixes an option (`--miscoverage 1.5: ...`), Python prefixes the
//! argument (`miscoverage 1.5: ...`). Each class carries the exit code as `exit_code`.

use pyo3::exceptions::{PyException, PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::{PyDict, PyTuple, PyType};

static CPNAV_ERROR: PyOnceLock<Py<PyType>> = PyOnceLock::new();
static INPUT_ERROR: PyOnceLock<Py<PyType>> = PyOnceLock::new();
static INTERNAL_ERROR: PyOnceLock<Py<PyType>> = PyOnceLock::new();

/// Builds `class NAME(*bases)` with a docstring and an `exit_code` attribute.
fn new_type<'py>(
    py: Python<'py>,
    name: &str,
    bases: Bound<'py, PyTuple>,
    doc: &str,
    exit_code: Option<u8>,
) -> PyResult<Bound<'py, PyType>> {
    let dict = PyDict::new(py);
    dict.set_item("__doc__", doc)?;
    dict.set_item("__module__", "cpnav")?;
    if let Some(code) = exit_code {
        dict.set_item("exit_code", code)?;
    }
    let ty = py.get_type::<PyType>().call1((name, bases, dict))?;
    Ok(ty.cast_into::<PyType>()?)
}

/// Creates the three classes and adds them to the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    let base = new_type(
        py,
        "CpnavError",
        PyTuple::new(py, [py.get_type::<PyException>()])?,
        "Base class of every error raised by cpnav: an :class:`InputError` or an \
         :class:`InternalError`, whose message is the command line's.\n\n\
         Example:\n\
         \x20   >>> try:\n\
         \x20   ...     cpnav.quantiles([[0.1]], 1.5)\n\
         \x20   ... except cpnav.CpnavError as e:\n\
         \x20   ...     print(type(e).__name__, e.exit_code, e)\n\
         \x20   InputError 2 miscoverage 1.5: miscoverage 1.5 is not in the open interval (0, 1)\n",
        None,
    )?;
    let input = new_type(
        py,
        "InputError",
        PyTuple::new(py, [base.clone(), py.get_type::<PyValueError>()])?,
        "Bad input: a file, key, argument or value that cpnav rejects (the command line's \
         exit code 2). The message names what is at fault, as the command line does.",
        Some(2),
    )?;
    let internal = new_type(
        py,
        "InternalError",
        PyTuple::new(py, [base.clone(), py.get_type::<PyRuntimeError>()])?,
        "Any other failure (the command line's exit code 1).",
        Some(1),
    )?;
    m.add("CpnavError", &base)?;
    m.add("InputError", &input)?;
    m.add("InternalError", &internal)?;
    // a second import of the module (e.g. a sub-interpreter) keeps the first classes
    let _ = CPNAV_ERROR.set(py, base.unbind());
    let _ = INPUT_ERROR.set(py, input.unbind());
    let _ = INTERNAL_ERROR.set(py, internal.unbind());
    Ok(())
}

fn raise(cell: &PyOnceLock<Py<PyType>>, message: String) -> PyErr {
    // the command line prints one line
    let message = message.replace('\n', " ");
    Python::attach(|py| match cell.get(py) {
        Some(ty) => PyErr::from_type(ty.bind(py).clone(), message),
        None => PyRuntimeError::new_err(message),
    })
}

/// A `UserWarning` with this message (the command line's `warning:` line on stderr).
pub fn warn(py: Python<'_>, message: &str) -> PyResult<()> {
    let category = py.get_type::<pyo3::exceptions::PyUserWarning>();
    let text = std::ffi::CString::new(message).unwrap_or_default();
    PyErr::warn(py, &category, &text, 1)
}

/// An `InputError` (exit code 2) with this message.
pub fn input(message: impl std::fmt::Display) -> PyErr {
    raise(&INPUT_ERROR, message.to_string())
}

/// An `InternalError` (exit code 1) with this message.
pub fn internal(message: impl std::fmt::Display) -> PyErr {
    raise(&INTERNAL_ERROR, message.to_string())
}

/// Bad input, as on the command line, unless reading failed for a reason of the machine's
/// (an I/O error outside `cpnav_conformal::input::is_input_io`: the command line's exit 1).
fn io_or_input(e: impl std::fmt::Display, io: Option<std::io::ErrorKind>) -> PyErr {
    match io {
        Some(kind) if !cpnav_conformal::input::is_input_io(kind) => internal(e),
        _ => input(e),
    }
}

/// Conformal errors are bad input, as on the command line (an I/O failure of the machine's
/// is an `InternalError`).
pub fn conformal(e: cpnav_conformal::ConformalError) -> PyErr {
    let io = match &e {
        cpnav_conformal::ConformalError::Io { source, .. } => Some(source.kind()),
        _ => None,
    };
    io_or_input(e, io)
}

/// Exchangeability errors are bad input.
pub fn exchangeability(e: cpnav_exchangeability::ExchangeabilityError) -> PyErr {
    input(e)
}

/// Scenario and planning errors are bad input (an I/O failure of the machine's is an
/// `InternalError`, as on the command line).
pub fn discrete(e: cpnav_discrete::DiscreteError) -> PyErr {
    let io = match &e {
        cpnav_discrete::DiscreteError::Io { source, .. } => Some(source.kind()),
        _ => None,
    };
    io_or_input(e, io)
}

/// Predictor errors: bad input unless the machine failed (I/O), as `cpnav calibrate`.
pub fn predict(e: cpnav_predict::PredictError) -> PyErr {
    if e.is_input() { input(e) } else { internal(e) }
}

/// As `cpnav rrt` and `cpnav crowd`: a geometry query parry cannot answer is a failure, the
/// rest bad input.
pub fn sampling(e: cpnav_sampling::SamplingError) -> PyErr {
    match e {
        cpnav_sampling::SamplingError::Geometry(_) => internal(e),
        other => input(other),
    }
}
