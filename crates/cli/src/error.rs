//! CLI errors and their exit codes.

use std::fmt;

/// An error of a command: bad input (exit 2) or another failure (exit 1).
#[derive(Debug)]
pub enum CliError {
    /// Bad input or usage: the message names the file, line or option at fault.
    Input(String),
    /// Anything else.
    Other(anyhow::Error),
}

impl CliError {
    /// The process exit code.
    pub fn exit_code(&self) -> u8 {
        match self {
            CliError::Input(_) => 2,
            CliError::Other(_) => 1,
        }
    }

    /// Bad input with a message.
    pub fn input(message: impl fmt::Display) -> Self {
        CliError::Input(message.to_string())
    }
}

impl fmt::Display for CliError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            CliError::Input(m) => write!(f, "{}", m.replace('\n', " ")),
            CliError::Other(e) => write!(f, "{}", format!("{e:#}").replace('\n', " ")),
        }
    }
}

impl From<cpnav_conformal::ConformalError> for CliError {
    fn from(e: cpnav_conformal::ConformalError) -> Self {
        use cpnav_conformal::ConformalError as E;
        match e {
            E::Io { .. } => CliError::Input(e.to_string()),
            other => CliError::Input(other.to_string()),
        }
    }
}

impl From<std::io::Error> for CliError {
    fn from(e: std::io::Error) -> Self {
        CliError::Other(e.into())
    }
}

impl From<serde_json::Error> for CliError {
    fn from(e: serde_json::Error) -> Self {
        CliError::Other(e.into())
    }
}
