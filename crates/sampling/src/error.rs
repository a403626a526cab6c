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
    /// Shorthand for [`SamplingError::BadParameter`].
    pub fn bad(name: impl Into<String>, value: impl ToString, reason: impl Into<String>) -> Self {
        SamplingError::BadParameter {
            name: name.into(),
            value: value.to_string(),
            reason: reason.into(),
        }
    }
}

/// Result alias of this crate.
pub type Result<T, E = SamplingError> = std::result::Result<T, E>;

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
        Err(SamplingError::bad(name, x, "must be finite and >= 0"))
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
