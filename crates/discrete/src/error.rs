//! The error type of this crate.

use std::path::PathBuf;

/// Everything that can go wrong when building a planning problem from user input.
///
/// "No path" is not an error: the planners return a [`crate::SearchResult`] without a path.
#[derive(Debug, thiserror::Error)]
pub enum DiscreteError {
    /// A malformed map, scenario (`.scen`) or TOML file, with the place of the fault.
    #[error("{file}: line {line}, column {column}: {message}")]
    Parse {
        /// The file (or a label such as `<rows>`).
        file: PathBuf,
        /// 1-based line (0 when unknown).
        line: usize,
        /// 1-based column (0 when the fault is the whole line).
        column: usize,
        /// What is wrong.
        message: String,
    },
    /// A value of the scenario that is out of range or inconsistent; `key` names it
    /// (e.g. `robot.start`).
    #[error("{file}: {key}: {message}")]
    Invalid {
        /// The scenario file (or `<scenario>` for one built in code).
        file: PathBuf,
        /// The dotted key at fault.
        key: String,
        /// What is wrong.
        message: String,
    },
    /// A search stored its budget of states without finding a plan or proving that none
    /// exists (see [`crate::PlanLimits`] and `docs/limits.md`).
    #[error(
        "{planner} stored {max_states} search states (the max_states budget) without finding a \
         plan or proving that none exists"
    )]
    Budget {
        /// The planner's name (`st-astar`, `cp-sipp`).
        planner: &'static str,
        /// The budget that was reached.
        max_states: usize,
    },
    /// An I/O failure reading a file.
    #[error("{file}: {source}")]
    Io {
        /// The file.
        file: PathBuf,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
    /// A scores file or table that the conformal crate rejected.
    #[error("{file}: {key}: {source}")]
    Scores {
        /// The scenario file.
        file: PathBuf,
        /// The scenario key (`conformal.scores`).
        key: String,
        /// The underlying error.
        #[source]
        source: cpnav_conformal::ConformalError,
    },
}

impl DiscreteError {
    /// An [`DiscreteError::Invalid`] for a problem built in code (no file).
    pub(crate) fn invalid(key: &str, message: impl Into<String>) -> Self {
        DiscreteError::Invalid {
            file: PathBuf::from("<scenario>"),
            key: key.to_string(),
            message: message.into(),
        }
    }
}

/// Result alias of this crate.
pub type Result<T, E = DiscreteError> = std::result::Result<T, E>;
