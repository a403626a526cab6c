//! The crate's errors.

use std::path::PathBuf;

/// What can go wrong in a crowd run.
#[derive(Debug, thiserror::Error)]
pub enum CrowdError {
    /// A parameter out of range; `name` is the option or field at fault.
    #[error("{name} = {value}: {reason}")]
    BadParameter {
        /// The option or field.
        name: String,
        /// Its value, as text.
        value: String,
        /// Why it is refused.
        reason: String,
    },
    /// The scene's tracks have no pedestrian data at or after the run's first frame.
    #[error("{file}: start index {start_index} (frame {frame}) is past the last frame {last}")]
    StartPastData {
        /// The tracks file.
        file: PathBuf,
        /// The start sample index.
        start_index: usize,
        /// Its frame id.
        frame: i64,
        /// The tracks' last frame id.
        last: i64,
    },
    /// Reading tracks or predictions, or a predictor's failure.
    #[error(transparent)]
    Predict(#[from] cpnav_predict::PredictError),
    /// The online conformal layer.
    #[error(transparent)]
    Conformal(#[from] cpnav_conformal::ConformalError),
    /// ACP-RRT and the robot model.
    #[error(transparent)]
    Sampling(#[from] cpnav_sampling::SamplingError),
    /// CP-SIPP on the rasterised scene.
    #[error(transparent)]
    Discrete(#[from] cpnav_discrete::DiscreteError),
}

impl CrowdError {
    /// A [`CrowdError::BadParameter`].
    pub fn bad(
        name: impl Into<String>,
        value: impl std::fmt::Display,
        reason: impl Into<String>,
    ) -> Self {
        CrowdError::BadParameter {
            name: name.into(),
            value: value.to_string(),
            reason: reason.into(),
        }
    }

    /// Whether the error is the caller's (bad parameters, files or data) rather than an
    /// internal failure.
    pub fn is_input(&self) -> bool {
        match self {
            CrowdError::BadParameter { .. } | CrowdError::StartPastData { .. } => true,
            CrowdError::Predict(e) => e.is_input(),
            CrowdError::Conformal(_) => true,
            CrowdError::Sampling(e) => !matches!(e, cpnav_sampling::SamplingError::Geometry(_)),
            CrowdError::Discrete(_) => true,
        }
    }
}

/// The crate's result type.
pub type Result<T> = std::result::Result<T, CrowdError>;
