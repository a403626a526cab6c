//! The error type of this crate.

use std::path::PathBuf;

/// Everything that can go wrong reading trajectory data, predicting or calibrating.
#[derive(Debug, thiserror::Error)]
pub enum PredictError {
    /// A file cannot be opened, read or written.
    #[error("{file}: {source}")]
    Io {
        /// The file.
        file: PathBuf,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
    /// A malformed line of an input file.
    #[error("{file}: line {line}: {message}")]
    Parse {
        /// The file (or `<input>` for a reader).
        file: PathBuf,
        /// 1-based line number (0 when the fault is the whole file).
        line: u64,
        /// What is wrong.
        message: String,
    },
    /// A history too short for the predictor, or a horizon of zero.
    #[error("predictor input: {0}")]
    BadInput(String),
    /// A predictor returned the wrong number of positions or a non-finite one.
    #[error("predictor output: {0}")]
    BadOutput(String),
    /// Options that cannot work together (empty frame range, stride 0, no samples).
    #[error("{0}")]
    Options(String),
    /// A scores table could not be built or read.
    #[error(transparent)]
    Conformal(#[from] cpnav_conformal::ConformalError),
    /// A model file that cannot be read, written or trained.
    #[error("model {file}: {message}")]
    Model {
        /// The model file (or `<memory>`).
        file: PathBuf,
        /// What is wrong.
        message: String,
    },
}

impl PredictError {
    /// A parse error at `line` of `file`.
    pub fn parse(file: impl Into<PathBuf>, line: u64, message: impl Into<String>) -> Self {
        PredictError::Parse {
            file: file.into(),
            line,
            message: message.into(),
        }
    }

    /// Whether the error is the user's input (a bad file, option or model) rather than a
    /// failure of the machine (I/O). The CLI maps the former to exit code 2.
    pub fn is_input(&self) -> bool {
        !matches!(self, PredictError::Io { source, .. } if source.kind() != std::io::ErrorKind::NotFound)
    }
}

/// Result alias of this crate.
pub type Result<T, E = PredictError> = std::result::Result<T, E>;

/// Opens `path` for reading, naming it in the error.
pub(crate) fn open(path: &std::path::Path) -> Result<std::fs::File> {
    std::fs::File::open(path).map_err(|source| PredictError::Io {
        file: path.to_path_buf(),
        source,
    })
}
