//! The error type of this crate.

use std::path::PathBuf;

/// Everything that can go wrong when building a world, a robot, a planner or a scenario.
///
/// "No path" is not an error: the planner reports it as a [`crate::PlanStatus`].
#[derive(Debug, thiserror::Error)]
pub enum SamplingError {
    /// A parameter out of range (NaN, negative radius, empty bounds, ...). `name` is the
    /// parameter or scenario key at fault.
    #[error("{name} = {value}: {reason}")]
    BadParameter {
        /// The parameter or key.
        name: String,
        /// Its value as text.
        value: String,
        /// What is required.
        reason: String,
    },
    /// A shape that cannot be built (a degenerate or non-convex polygon, ...).
    #[error("{name}: {reason}")]
    BadShape {
        /// The key or item at fault.
        name: String,
        /// What is wrong.
        reason: String,
    },
    /// A URDF file that cannot be read or turned into a footprint.
    #[error("{file}: {reason}")]
    Urdf {
        /// The URDF file (or `<string>`).
        file: PathBuf,
        /// What is wrong.
        reason: String,
    },
    /// A scenario file that cannot be read or parsed, or a key with a bad value.
    #[error("{file}: {reason}")]
    Scenario {
        /// The scenario file.
        file: PathBuf,
        /// What is wrong (names the key).
        reason: String,
    },
    /// A malformed tracks file (`frame ped x y`).
    #[error("{}{}: {reason}", file.display(), line_of(*line))]
    Tracks {
        /// The tracks file.
        file: PathBuf,
        /// 1-based line number (0 for the whole file).
        line: usize,
        /// What is wrong.
        reason: String,
    },
    /// An error of the conformal layer (scores, miscoverage, ACP parameters).
    #[error(transparent)]
    Conformal(#[from] cpnav_conformal::ConformalError),
    /// An error of the exchangeability gate.
    #[error("exchangeability gate: {0}")]
    Gate(String),
    /// A predictor that cannot be built or fails (names the predictor and the step).
    #[error("predictor {0}")]
    Predictor(String),
    /// A geometric query that parry does not support for the given shapes.
    #[error("geometry query unsupported: {0}")]
    Geometry(String),
}

impl SamplingError {
    /// Shorthand for [`SamplingError::BadParameter`]; a float value is written as
    /// [`Shown`] says (`1e308`, not 309 digits).
    pub fn bad(name: impl Into<String>, value: impl Shown, reason: impl Into<String>) -> Self {
        SamplingError::BadParameter {
            name: name.into(),
            value: value.shown(),
            reason: reason.into(),
        }
    }
}

/// Result alias of this crate.
pub type Result<T, E = SamplingError> = std::result::Result<T, E>;

pub(crate) use cpnav_conformal::shown;

/// A value as an error message writes it: floats by [`shown`], the rest by `Display`.
pub trait Shown {
    /// The text.
    fn shown(&self) -> String;
}

impl Shown for f64 {
    fn shown(&self) -> String {
        shown(*self)
    }
}

macro_rules! shown_by_display {
    ($($t:ty),*) => {
        $(impl Shown for $t {
            fn shown(&self) -> String {
                self.to_string()
            }
        })*
    };
}
shown_by_display!(usize, u64, u32, i64, i32, String, &str, &String);

/// Checks that `x` is finite, naming `name` otherwise.
pub(crate) fn finite(name: &str, x: f64) -> Result<f64> {
    if x.is_finite() {
        Ok(x)
    } else {
        Err(SamplingError::bad(name, x, "must be finite"))
    }
}

/// Checks that `x` is finite and `> 0`.
pub(crate) fn positive(name: &str, x: f64) -> Result<f64> {
    if x.is_finite() && x > 0.0 {
        Ok(x)
    } else {
        Err(SamplingError::bad(name, x, "must be finite and > 0"))
    }
}

/// Checks that `x` is finite and `>= 0`.
pub(crate) fn non_negative(name: &str, x: f64) -> Result<f64> {
    if x.is_finite() && x >= 0.0 {
        Ok(x)
    } else {
        Err(SamplingError::bad(
            name,
            shown(x),
            "must be finite and >= 0",
        ))
    }
}

/// `: line N`, or nothing for the whole file (line 0).
fn line_of(line: usize) -> String {
    if line == 0 {
        String::new()
    } else {
        format!(": line {line}")
    }
}

#[cfg(test)]
mod tests {
    use super::shown;

    #[test]
    fn long_decimals_are_shown_in_scientific_notation() {
        assert_eq!(shown(1e308), "1e308");
        assert_eq!(shown(-2.5e20), "-2.5e20");
        assert_eq!(shown(1e-320), "1e-320");
        assert_eq!(shown(0.5), "0.5");
        assert_eq!(shown(-1.0), "-1");
        assert_eq!(shown(0.0), "0");
        assert_eq!(shown(123456.0), "123456");
        assert_eq!(shown(f64::INFINITY), "inf");
        assert_eq!(shown(f64::NAN), "NaN");
        let e = super::SamplingError::bad("acp.lambda0", shown(1e308), "must lie in ...");
        assert_eq!(e.to_string(), "acp.lambda0 = 1e308: must lie in ...");
    }
}
