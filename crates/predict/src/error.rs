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
    /// Options that cannot work together (tables of different horizons, no samples, an
    /// unknown predictor name).
    #[error("{0}")]
    Options(String),
    /// A parameter out of range; `name` is the library's name for it (`horizon`, `observe`,
    /// `frame_step`, `selection.stride`, ...), which a front end maps to its own spelling.
    #[error("{name} = {value}: {reason}")]
    Parameter {
        /// The parameter.
        name: &'static str,
        /// Its value as text.
        value: String,
        /// What is required.
        reason: String,
    },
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
    /// A [`PredictError::Parameter`].
    pub fn parameter(name: &'static str, value: impl ToString, reason: impl Into<String>) -> Self {
        PredictError::Parameter {
            name,
            value: value.to_string(),
            reason: reason.into(),
        }
    }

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
        match self {
            PredictError::Io { source, .. } => cpnav_conformal::input::is_input_io(source.kind()),
            _ => true,
        }
    }
}

/// Result alias of this crate.
pub type Result<T, E = PredictError> = std::result::Result<T, E>;

/// A failure reading line `line` of a line-oriented file: the line-length cap (its message
/// names the line) or another read error at that line (e.g. not UTF-8).
pub(crate) fn line_error(file: &std::path::Path, line: u64, e: std::io::Error) -> PredictError {
    if cpnav_conformal::input::LineTooLong::of(&e).is_some() {
        PredictError::Io {
            file: file.to_path_buf(),
            source: e,
        }
    } else if e.kind() == std::io::ErrorKind::InvalidData {
        PredictError::parse(file, line, format!("{e}"))
    } else {
        PredictError::Io {
            file: file.to_path_buf(),
            source: e,
        }
    }
}

/// Opens `path` for reading, naming it in the error.
pub(crate) fn open(path: &std::path::Path) -> Result<std::fs::File> {
    std::fs::File::open(path).map_err(|source| PredictError::Io {
        file: path.to_path_buf(),
        source,
    })
}
