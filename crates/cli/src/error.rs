//! CLI errors, their exit codes, and the one mapping from library errors to messages.
//!
//! Every library error reaches the user through this module, so the exit code and the wording
//! of a fault are decided in one place:
//!
//! - bad input or usage is [`CliError::Input`] (exit 2, one line naming the file, line, key or
//!   option at fault); a failure of the machine is [`CliError::Other`] (exit 1); a failed
//!   write to stdout (a closed pipe, a full disk) is [`CliError::Stdout`] (exit 1);
//! - library errors name *library* parameters (`horizon`, `selection.stride`, `kappa`,
//!   `max_states`); [`flag`] turns each into the option that sets it (`--horizon`,
//!   `--frame-stride`, `--step-size`, `--max-states`);
//! - an I/O error reading a named input file is bad input when the path or the content is at
//!   fault ([`cpnav_conformal::input::is_input_io`]), a machine failure otherwise;
//! - a command adds the context it knows (which option named a file, which predictor ran on
//!   which tracks) with [`CliError::context`] and [`predictor_error`].

use cpnav_conformal::ConformalError;
use cpnav_conformal::input::is_input_io;
use cpnav_discrete::DiscreteError;
use cpnav_exchangeability::ExchangeabilityError;
use cpnav_predict::PredictError;
use cpnav_sampling::SamplingError;
use std::fmt;
use std::path::Path;

/// An error of a command: bad input (exit 2) or another failure (exit 1).
#[derive(Debug)]
pub enum CliError {
    /// Bad input or usage: the message names the file, line or option at fault.
    Input(String),
    /// Anything else.
    Other(anyhow::Error),
    /// Writing the output to stdout failed (a closed pipe, a full disk).
    Stdout(std::io::Error),
}

impl CliError {
    /// The process exit code.
    pub fn exit_code(&self) -> u8 {
        match self {
            CliError::Input(_) => 2,
            CliError::Other(_) | CliError::Stdout(_) => 1,
        }
    }

    /// Bad input with a message.
    pub fn input(message: impl fmt::Display) -> Self {
        CliError::Input(message.to_string())
    }

    /// Prefixes the message of bad input with `prefix: ` (other errors are kept as they are).
    #[must_use]
    pub fn context(self, prefix: impl fmt::Display) -> Self {
        match self {
            CliError::Input(m) => CliError::Input(format!("{prefix}: {m}")),
            other => other,
        }
    }
}

impl fmt::Display for CliError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            CliError::Input(m) => write!(f, "{}", m.replace('\n', " ")),
            CliError::Other(e) => write!(f, "{}", format!("{e:#}").replace('\n', " ")),
            CliError::Stdout(e) => write!(f, "cannot write to stdout: {e}"),
        }
    }
}

/// The command-line option that sets a library parameter, if one does.
///
/// # Example
/// `flag("selection.stride") == Some("--frame-stride")`.
pub fn flag(parameter: &str) -> Option<&'static str> {
    Some(match parameter {
        // cpnav-conformal: AdaptiveCp (kappa) and the online methods (step)
        "kappa" | "step" => "--step-size",
        "lambda0" => "--lambda0",
        "lambda_min" => "--lambda-min",
        "lambda_max" => "--lambda-max",
        "lr" => "--pid-lr",
        "k_i" => "--pid-ki",
        "c_sat" => "--pid-csat",
        "window" => "--acp-window",
        "gate.horizon" => "--gate-horizon",
        "gate.window" => "--gate-window",
        "gate.level" => "--gate-level",
        "gate.block" => "--block",
        "gate.permutations" => "--permutations",
        // cpnav-predict
        "observe" => "--observe",
        "horizon" => "--horizon",
        "frame_step" => "--frame-step",
        "selection.start" => "--frame-start",
        "selection.end" => "--frame-end",
        "selection.stride" => "--frame-stride",
        // cpnav-discrete
        "max_states" => "--max-states",
        _ => return None,
    })
}

/// Rewrites the compound parameter names (`lambda_min`, `selection.end`) inside a library
/// reason into their options.
fn flags_in(reason: &str) -> String {
    const NAMES: [&str; 7] = [
        "gate.window",
        "lambda_min",
        "lambda_max",
        "selection.start",
        "selection.end",
        "selection.stride",
        "max_states",
    ];
    let mut out = reason.to_string();
    for name in NAMES {
        if let Some(f) = flag(name) {
            out = out.replace(name, f);
        }
    }
    out
}

/// `--flag value: reason` for a library parameter (the parameter's own name without a flag).
fn parameter_error(name: &str, value: impl fmt::Display, reason: &str) -> CliError {
    let reason = flags_in(reason);
    match flag(name) {
        Some(f) => CliError::Input(format!("{f} {value}: {reason}")),
        None => CliError::Input(format!("{name} = {value}: {reason}")),
    }
}

/// An I/O error on a named file: bad input or a machine failure.
fn io_error(
    e: impl std::error::Error + Send + Sync + 'static,
    kind: std::io::ErrorKind,
) -> CliError {
    if is_input_io(kind) {
        CliError::input(e)
    } else {
        // the message already ends with the OS error: as a chain it was printed twice
        CliError::Other(anyhow::anyhow!("{e}"))
    }
}

impl From<ConformalError> for CliError {
    fn from(e: ConformalError) -> Self {
        match e {
            ConformalError::BadParameter {
                name,
                value,
                reason,
            } => parameter_error(name, cpnav_conformal::shown(value), reason),
            ConformalError::Io { ref source, .. } => {
                let kind = source.kind();
                io_error(e, kind)
            }
            other => CliError::input(other),
        }
    }
}

impl From<DiscreteError> for CliError {
    fn from(e: DiscreteError) -> Self {
        match e {
            DiscreteError::Budget {
                planner,
                max_states,
            } => CliError::Input(format!(
                "--max-states {max_states}: {planner} stored {max_states} search states without \
                 finding a plan or proving that none exists; raise --max-states{} \
                 (see docs/limits.md)",
                if planner == "st-astar" {
                    " or use --planner cp-sipp"
                } else {
                    ""
                }
            )),
            DiscreteError::Io { ref source, .. } => {
                let kind = source.kind();
                io_error(e, kind)
            }
            other => CliError::input(other),
        }
    }
}

impl From<ExchangeabilityError> for CliError {
    fn from(e: ExchangeabilityError) -> Self {
        use ExchangeabilityError as E;
        match &e {
            E::ZeroBlock => CliError::input(format!("--block 0: {e}")),
            E::ZeroPermutations => CliError::input(format!("--permutations 0: {e}")),
            E::TooManyPermutations { value, .. } => {
                CliError::input(format!("--permutations {value}: {e} (see docs/limits.md)"))
            }
            E::TooMuchWork { permutations, .. } => CliError::input(format!(
                "--permutations {permutations}: {e} (see docs/limits.md)"
            )),
            E::LevelOutOfRange(level) => CliError::input(format!("--level {level}: {e}")),
            _ => CliError::input(e),
        }
    }
}

impl From<PredictError> for CliError {
    fn from(e: PredictError) -> Self {
        match e {
            PredictError::Parameter {
                name,
                value,
                reason,
            } => parameter_error(name, value, &reason),
            PredictError::Io { ref source, .. } => {
                let kind = source.kind();
                io_error(e, kind)
            }
            PredictError::Conformal(c) => c.into(),
            other => CliError::input(other),
        }
    }
}

impl From<SamplingError> for CliError {
    fn from(e: SamplingError) -> Self {
        match e {
            SamplingError::Geometry(_) => CliError::Other(anyhow::anyhow!(e.to_string())),
            SamplingError::Conformal(c) => c.into(),
            other => CliError::input(other),
        }
    }
}

/// A predictor's error with what ran on what: `--predictor NAME on TRACKS: ...` (a model file
/// names itself in its own errors).
pub fn predictor_error(e: PredictError, predictor: Option<&str>, tracks: &Path) -> CliError {
    match e {
        PredictError::BadInput(m) | PredictError::BadOutput(m) => CliError::input(format!(
            "{} on {}: {m}",
            predictor.map_or_else(
                || "--predictions".to_string(),
                |p| format!("--predictor {p}")
            ),
            tracks.display()
        )),
        PredictError::Options(m) => CliError::input(format!(
            "--predictor {}: {m}",
            predictor.unwrap_or("(none)")
        )),
        other => other.into(),
    }
}

impl From<std::io::Error> for CliError {
    fn from(e: std::io::Error) -> Self {
        CliError::Other(e.into())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn acp_step_size_0_names_the_step_size_option_not_parameter() {
        let a = cpnav_conformal::Miscoverage::new(0.1).unwrap();
        let e: CliError = cpnav_conformal::AdaptiveCp::new(a, 0.0).unwrap_err().into();
        let msg = e.to_string();
        assert!(msg.starts_with("--step-size 0: "), "{msg}");
        assert!(!msg.contains("parameter"), "{msg}");
        let e: CliError = cpnav_conformal::AdaptiveCp::with_bounds(a, 0.1, 1.0, 0.5, 0.1)
            .unwrap_err()
            .into();
        assert_eq!(
            e.to_string(),
            "--lambda-max 0.1: must be finite and >= --lambda-min"
        );
    }

    #[test]
    fn every_library_parameter_a_command_sets_has_a_flag() {
        for name in [
            "kappa",
            "step",
            "lambda0",
            "lambda_min",
            "lambda_max",
            "lr",
            "k_i",
            "c_sat",
            "gate.horizon",
            "gate.window",
            "gate.level",
            "gate.block",
            "gate.permutations",
            "observe",
            "horizon",
            "frame_step",
            "selection.start",
            "selection.end",
            "selection.stride",
            "max_states",
        ] {
            let f = flag(name).unwrap_or_else(|| panic!("{name} has no flag"));
            assert!(f.starts_with("--"), "{f}");
        }
    }

    #[test]
    fn write_failures_on_stdout_exit_1() {
        let e = CliError::Stdout(std::io::Error::from(std::io::ErrorKind::BrokenPipe));
        assert_eq!(e.exit_code(), 1);
        assert!(e.to_string().starts_with("cannot write to stdout"));
    }
}
