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
    /// The lazy confidence field's obstacle index would hold more than
    /// [`crate::MAX_INDEX_ENTRIES`] entries: one per time block, obstacle and map bucket that
    /// the obstacle's inflated disc may reach in the block (`docs/limits.md`). They are counted
    /// before anything is allocated.
    #[error(
        "the confidence field's obstacle index would hold {entries} entries (time blocks x \
         obstacles x the map buckets each may reach), more than the cap of {max_entries} \
         (MAX_INDEX_ENTRIES, see docs/limits.md): fewer or smaller obstacles, a smaller robot \
         radius or a shorter horizon need fewer"
    )]
    IndexBudget {
        /// The entries the index would hold.
        entries: u64,
        /// The cap, [`crate::MAX_INDEX_ENTRIES`].
        max_entries: u64,
    },
    /// The lazy confidence field evaluated its budget of obstacle clearances for the cells the
    /// searches touched ([`crate::FIELD_EVALUATIONS_PER_STATE`] x `max_states`, see
    /// [`crate::PlanLimits`] and `docs/limits.md`) without a plan found or proved not to exist.
    #[error(
        "{planner}: the confidence field evaluated {max_evaluations} obstacle clearances (the \
         field budget, FIELD_EVALUATIONS_PER_STATE x the max_states budget of {max_states}) \
         without finding a plan or proving that none exists; raise max_states (see \
         docs/limits.md)"
    )]
    FieldBudget {
        /// The planner's name (`st-astar`, `cp-sipp`).
        planner: &'static str,
        /// The state budget the field budget was derived from.
        max_states: usize,
        /// The field budget that was reached.
        max_evaluations: u64,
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
