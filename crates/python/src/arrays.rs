//! Python values in and out: numpy arrays (any array-like is accepted and read as `float64`),
//! miscoverages, and JSON-shaped results.

use crate::errors;
use cpnav_conformal::{Miscoverage, ScoreTable};
use numpy::ndarray::{Array2, Array3};
use numpy::{AllowTypeChange, IntoPyArray, PyArrayLikeDyn};
use pyo3::exceptions::PyTypeError;
use pyo3::prelude::*;
use pyo3::types::PyString;

/// The most numbers an array a call returns may hold, 2^26 (512 MiB of `float64`; twice
/// that while it is copied into numpy): a result sized by the product of arguments that are
/// each within their caps is refused past it rather than aborting on allocation.
pub const MAX_OUTPUT_VALUES: usize = 1 << 26;

/// The most dimensions an array argument may have (numpy's own limit is 64; the reader
/// behind every array argument panics past 32).
const MAX_NDIM: usize = 32;

/// Refuses what `numpy.asarray(value, float)` would read without a word but not as numbers:
/// strings, complex numbers (their imaginary part dropped), dates, objects such as `None`
/// (read as NaN), and a masked array with a masked entry (the mask dropped). Booleans and
/// integers are numbers.
pub fn check_numeric(value: &Bound<'_, PyAny>, name: &str) -> PyResult<()> {
    let np = value.py().import("numpy")?;
    let ma = np.getattr("ma")?;
    if ma.call_method1("isMaskedArray", (value,))?.is_truthy()?
        && ma
            .call_method1("getmaskarray", (value,))?
            .call_method0("any")?
            .is_truthy()?
    {
        return Err(errors::input(format!(
            "{name}: a masked array with masked entries (fill or drop them first)"
        )));
    }
    let dtype = match np.call_method1("asarray", (value,)) {
        Ok(array) => {
            // numpy allows 64 dimensions, the array reader 32: more panicked inside it
            let ndim: usize = array.getattr("ndim")?.extract()?;
            if ndim > MAX_NDIM {
                return Err(errors::input(format!(
                    "{name}: an array of {ndim} dimensions (cpnav reads at most {MAX_NDIM})"
                )));
            }
            array.getattr("dtype")?
        }
        Err(e) => {
            return Err(errors::input(format!(
                "{name}: not an array of numbers ({})",
                e.value(value.py())
            )));
        }
    };
    let kind: String = dtype.getattr("kind")?.extract()?;
    if matches!(kind.as_str(), "b" | "i" | "u" | "f") {
        Ok(())
    } else {
        Err(errors::input(format!(
            "{name}: expected numbers, got numpy dtype {}",
            value_text(&dtype)
        )))
    }
}

/// Reads an array-like as `float64` and checks its number of dimensions.
fn float_array<'py>(
    value: &Bound<'py, PyAny>,
    name: &str,
    ndim: usize,
    shape: &str,
) -> PyResult<PyArrayLikeDyn<'py, f64, AllowTypeChange>> {
    check_numeric(value, name)?;
    let array: PyArrayLikeDyn<'py, f64, AllowTypeChange> = value.extract().map_err(|e| {
        errors::input(format!(
            "{name}: expected an {shape} array of numbers ({e})"
        ))
    })?;
    let got = array.as_array().shape().to_vec();
    if got.len() != ndim {
        return Err(errors::input(format!(
            "{name}: expected an {shape} array, got shape {}",
            shape_text(&got)
        )));
    }
    Ok(array)
}

/// `(3, 2)` as Python prints a shape.
fn shape_text(shape: &[usize]) -> String {
    match shape {
        [n] => format!("({n},)"),
        _ => format!(
            "({})",
            shape
                .iter()
                .map(usize::to_string)
                .collect::<Vec<_>>()
                .join(", ")
        ),
    }
}

/// A 1-D array of floats.
pub fn vector(value: &Bound<'_, PyAny>, name: &str) -> PyResult<Vec<f64>> {
    let a = float_array(value, name, 1, "(n,)")?;
    Ok(a.as_array().iter().copied().collect())
}

/// A 2-D array of floats, row by row.
pub fn rows(value: &Bound<'_, PyAny>, name: &str, shape: &str) -> PyResult<Vec<Vec<f64>>> {
    rows_and_width(value, name, shape).map(|(rows, _)| rows)
}

/// [`rows`] and the array's number of columns (known even without a row).
pub fn rows_and_width(
    value: &Bound<'_, PyAny>,
    name: &str,
    shape: &str,
) -> PyResult<(Vec<Vec<f64>>, usize)> {
    let a = float_array(value, name, 2, shape)?;
    let view = a.as_array();
    let width = view.shape()[1];
    let rows = view
        .outer_iter()
        .map(|row| row.iter().copied().collect())
        .collect();
    Ok((rows, width))
}

/// A 3-D array of floats `(n, L, 2)` as `n` lists of points.
pub fn point_lists(value: &Bound<'_, PyAny>, name: &str) -> PyResult<Vec<Vec<[f64; 2]>>> {
    let a = float_array(value, name, 3, "(n, L, 2)")?;
    let view = a.as_array();
    if view.shape()[2] != 2 {
        return Err(errors::input(format!(
            "{name}: expected an (n, L, 2) array, got shape {}",
            shape_text(view.shape())
        )));
    }
    Ok(view
        .outer_iter()
        .map(|track| track.outer_iter().map(|p| [p[0], p[1]]).collect())
        .collect())
}

/// An `(n, K)` scores array as a validated score table.
pub fn score_table(value: &Bound<'_, PyAny>, name: &str) -> PyResult<ScoreTable> {
    let rows = rows(value, name, "(n, K)")?;
    ScoreTable::from_rows(&rows).map_err(|e| errors::input(format!("{name}: {e}")))
}

/// Whether `value` is a numpy float narrower than `float64` (a `float32` scalar or 0-d
/// array): its shortest decimal is its own, not the widened `float64`'s.
fn is_narrow_float(value: &Bound<'_, PyAny>) -> PyResult<bool> {
    let Ok(dtype) = value.getattr("dtype") else {
        return Ok(false);
    };
    let (Ok(kind), Ok(size)) = (dtype.getattr("kind"), dtype.getattr("itemsize")) else {
        return Ok(false);
    };
    Ok(kind.extract::<String>().is_ok_and(|k| k == "f")
        && size.extract::<usize>().is_ok_and(|s| s < 8)
        && value.getattr("ndim")?.extract::<usize>()? == 0)
}

/// A miscoverage from a float (read as its shortest decimal, `0.1` is exactly 1/10, as the
/// command line reads its text; a numpy `float32` as its own shortest decimal, so
/// `np.float32(0.7)` is 7/10) or from a string (`"0.05"`, `"1/20"`). Anything else (`None`)
/// is a `TypeError`.
pub fn miscoverage(value: &Bound<'_, PyAny>, name: &str) -> PyResult<Miscoverage> {
    let parsed = if let Ok(text) = value.cast::<PyString>() {
        text.to_cow()?.parse::<Miscoverage>()
    } else if is_narrow_float(value)? {
        value_text(value).parse::<Miscoverage>()
    } else {
        let x: f64 = value.extract().map_err(|_| {
            PyTypeError::new_err(format!(
                "argument '{name}': expected a float or a decimal string, got {}",
                value.repr().map_or_else(|_| "?".into(), |r| r.to_string())
            ))
        })?;
        Miscoverage::new(x)
    };
    parsed.map_err(|e| errors::input(format!("{name} {}: {e}", value_text(value))))
}

/// The value as Python prints it (`str`).
pub fn value_text(value: &Bound<'_, PyAny>) -> String {
    value.str().map_or_else(|_| "?".into(), |s| s.to_string())
}

/// A numpy `float64` vector.
pub fn to_vector<'py>(py: Python<'py>, v: Vec<f64>) -> Bound<'py, PyAny> {
    v.into_pyarray(py).into_any()
}

/// A numpy `float64` matrix from equal-length rows.
pub fn to_matrix<'py>(
    py: Python<'py>,
    rows: &[Vec<f64>],
    columns: usize,
) -> PyResult<Bound<'py, PyAny>> {
    let flat: Vec<f64> = rows.iter().flatten().copied().collect();
    let array = Array2::from_shape_vec((rows.len(), columns), flat).map_err(errors::internal)?;
    Ok(array.into_pyarray(py).into_any())
}

/// A numpy `float64` array `(n, L, 2)` from `n` lists of `L` points.
pub fn to_points<'py>(
    py: Python<'py>,
    lists: &[Vec<[f64; 2]>],
    len: usize,
) -> PyResult<Bound<'py, PyAny>> {
    let flat: Vec<f64> = lists.iter().flatten().flat_map(|p| [p[0], p[1]]).collect();
    let array = Array3::from_shape_vec((lists.len(), len, 2), flat).map_err(errors::internal)?;
    Ok(array.into_pyarray(py).into_any())
}

/// A serialisable value as the Python object `json.loads` makes of its JSON: exactly what the
/// command line prints with `--json` (an infinite or NaN float is `None`, as in the JSON).
pub fn json<'py, T: serde::Serialize>(py: Python<'py>, value: &T) -> PyResult<Bound<'py, PyAny>> {
    let text = serde_json::to_string(value).map_err(errors::internal)?;
    py.import("json")?.call_method1("loads", (text,))
}
