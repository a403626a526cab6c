//! Unsigned integer arguments.
//!
//! PyO3 alone turns `seed=-1` into `OverflowError: can't convert negative int to unsigned`,
//! which is no [`CpnavError`](crate::errors) and does not say which argument is at fault. Each
//! extractor here (`#[pyo3(from_py_with = args::seed)]`) gives an `InputError` (exit code 2,
//! as the command line's refusal of `--seed=-1`) that names the argument and its range:
//!
//! ```text
//! InputError: seed -1: must be an integer in [0, 18446744073709551615]
//! ```
//!
//! A value that is no integer at all (`seed=1.5`, or a bool: `True` is no count) is a
//! `TypeError`, `argument 'seed': ...` (a programming error, not bad data). Anything with
//! `__index__` (a numpy integer) is accepted.

use crate::errors::input;
use pyo3::exceptions::{PyOverflowError, PyTypeError};
use pyo3::prelude::*;
use pyo3::types::PyBool;

/// The argument `name` as an integer in `[min, max]` (`T`'s range, or narrower).
fn integer<T: TryFrom<i128>>(
    obj: &Bound<'_, PyAny>,
    name: &str,
    min: i128,
    max: i128,
) -> PyResult<T> {
    let out_of_range = || {
        let text = obj
            .str()
            .map_or_else(|_| "?".to_string(), |s| s.to_string());
        input(format!(
            "{name} {text}: must be an integer in [{min}, {max}]"
        ))
    };
    // `True` is an int to Python; as a count or a seed it is a slip, not a 1
    if obj.is_instance_of::<PyBool>() {
        return Err(PyTypeError::new_err(format!(
            "argument '{name}': expected an integer, got a bool"
        )));
    }
    match obj.extract::<i128>() {
        Ok(v) => Some(v)
            .filter(|v| (min..=max).contains(v))
            .and_then(|v| T::try_from(v).ok())
            .ok_or_else(out_of_range),
        Err(e) if e.is_instance_of::<PyOverflowError>(obj.py()) => Err(out_of_range()),
        // PyO3 names the argument in its own TypeError; do the same here
        Err(e) if e.is_instance_of::<PyTypeError>(obj.py()) => Err(PyTypeError::new_err(format!(
            "argument '{name}': {}",
            e.value(obj.py())
        ))),
        Err(e) => Err(e),
    }
}

/// The items of an iterable, at most `max` of them (an endless iterator is refused once it
/// passes `max`, and Ctrl-C stops a long one: both hung, growing without bound).
pub fn bounded<'py>(
    obj: &Bound<'py, PyAny>,
    name: &str,
    max: usize,
    what: &str,
) -> PyResult<Vec<Bound<'py, PyAny>>> {
    let mut items = Vec::new();
    for (i, item) in obj.try_iter()?.enumerate() {
        if i == max {
            return Err(crate::errors::input(format!(
                "{name}: more than {max} {what}"
            )));
        }
        if i % 4096 == 4095 {
            obj.py().check_signals()?;
        }
        items.push(item?);
    }
    Ok(items)
}

/// `times` of `cpnav.replay`, one per score row (`rows`): integers in the `i64` range, each
/// out-of-range one an `InputError` naming its index (PyO3's own `Vec<i64>` raised
/// `OverflowError`).
pub fn times(obj: &Bound<'_, PyAny>, rows: usize) -> PyResult<Vec<i64>> {
    let what = format!("values for {rows} score rows (one time per row)");
    bounded(obj, "times", rows, &what)?
        .iter()
        .enumerate()
        .map(|(i, item)| {
            integer(
                item,
                &format!("times[{i}]"),
                i64::MIN.into(),
                i64::MAX.into(),
            )
        })
        .collect()
}

/// The argument `name` as an integer in `[0, max]` (`max` is `T`'s largest value).
fn unsigned<T: TryFrom<i128>>(obj: &Bound<'_, PyAny>, name: &str, max: u128) -> PyResult<T> {
    integer(obj, name, 0, i128::try_from(max).unwrap_or(i128::MAX))
}

/// One extractor per argument name: `name: value T` (the value), `name: optional T` (`None`
/// or the value), `name: pair T` (two of them, a cell `(x, y)`); `f = "name"` when the
/// function's name is not the argument's.
macro_rules! unsigned_arguments {
    ($($f:ident $(= $label:literal)? : $kind:ident $t:ty;)*) => {
        $( unsigned_arguments!(@one $f, unsigned_arguments!(@label $f $($label)?), $kind, $t); )*
    };
    (@label $f:ident) => { stringify!($f) };
    (@label $f:ident $label:literal) => { $label };
    (@one $f:ident, $label:expr, value, $t:ty) => {
        #[doc = concat!("The `", $label, "` argument (module docs).")]
        pub fn $f(obj: &Bound<'_, PyAny>) -> PyResult<$t> {
            unsigned(obj, $label, <$t>::MAX as u128)
        }
    };
    (@one $f:ident, $label:expr, optional, $t:ty) => {
        #[doc = concat!("The `", $label, "` argument, or `None` (module docs).")]
        pub fn $f(obj: &Bound<'_, PyAny>) -> PyResult<Option<$t>> {
            if obj.is_none() {
                return Ok(None);
            }
            unsigned(obj, $label, <$t>::MAX as u128).map(Some)
        }
    };
    (@one $f:ident, $label:expr, signed, $t:ty) => {
        #[doc = concat!("The `", $label, "` argument, signed (module docs).")]
        pub fn $f(obj: &Bound<'_, PyAny>) -> PyResult<$t> {
            integer(obj, $label, <$t>::MIN as i128, <$t>::MAX as i128)
        }
    };
    (@one $f:ident, $label:expr, optional_signed, $t:ty) => {
        #[doc = concat!("The `", $label, "` argument, signed, or `None` (module docs).")]
        pub fn $f(obj: &Bound<'_, PyAny>) -> PyResult<Option<$t>> {
            if obj.is_none() {
                return Ok(None);
            }
            integer(obj, $label, <$t>::MIN as i128, <$t>::MAX as i128).map(Some)
        }
    };
    (@one $f:ident, $label:expr, pair, $t:ty) => {
        #[doc = concat!("The `", $label, "` argument, a pair (module docs).")]
        pub fn $f(obj: &Bound<'_, PyAny>) -> PyResult<($t, $t)> {
            // any sequence of two: a tuple, a list as a scenario file writes it, a row of a
            // numpy array (a plan's last position)
            // at most three items are read (an endless iterator is no pair); text, bytes and
            // mappings are no pairs of indices
            // nor sets, whose order is not the one written ({3, 2} iterated as (2, 3))
            let sequence = !(obj.is_instance_of::<pyo3::types::PyString>()
                || obj.is_instance_of::<pyo3::types::PyBytes>()
                || obj.is_instance_of::<pyo3::types::PyDict>()
                || obj.is_instance_of::<pyo3::types::PySet>()
                || obj.is_instance_of::<pyo3::types::PyFrozenSet>());
            let items: Vec<Bound<'_, PyAny>> = match obj.try_iter() {
                Ok(it) if sequence => it.take(3).collect::<PyResult<_>>()?,
                _ => Vec::new(),
            };
            let [a, b] = <[Bound<'_, PyAny>; 2]>::try_from(items).map_err(|_| {
                pyo3::exceptions::PyTypeError::new_err(format!(
                    "{}: expected a pair (x, y), got {}",
                    $label,
                    obj.repr().map_or_else(|_| "?".to_string(), |r| r.to_string())
                ))
            })?;
            let max = <$t>::MAX as u128;
            Ok((unsigned(&a, $label, max)?, unsigned(&b, $label, max)?))
        }
    };
}

unsigned_arguments! {
    seed: value u64;
    max_steps: optional usize;
    start_index: value usize;
    block: value usize;
    block_or_auto = "block": optional usize;
    permutations: value usize;
    warmup: value usize;
    window: value usize;
    window_base: value usize;
    score_window: optional usize;
    clear_depth: optional usize;
    horizon: value usize;
    horizons: value usize;
    observe: value usize;
    frame_stride: value usize;
    n: value usize;
    t: value usize;
    start: pair usize;
    goal: pair usize;
    h: value usize;
    delay: signed i64;
    frame_step: signed i64;
    frame_start: optional_signed i64;
    frame_end: optional_signed i64;
    connectivity: signed i64;
}
