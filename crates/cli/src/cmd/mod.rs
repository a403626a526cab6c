//! One module per subcommand.

pub mod acp;
pub mod calibrate;
pub mod coverage;
pub mod crowd;
pub mod demo;
pub mod gate;
pub mod mcap;
pub mod online;
pub mod plan;
pub mod predict_eval;
pub mod quantiles;
pub mod rrt;
pub mod source;

use crate::error::CliError;
use cpnav_conformal::Miscoverage;
use std::io::Write;

/// Parses a miscoverage option exactly from its text, naming the option on error.
pub fn parse_miscoverage(option: &str, text: &str) -> Result<Miscoverage, CliError> {
    text.parse::<Miscoverage>()
        .map_err(|e| CliError::from(e).context(format_args!("{option} {text}")))
}

/// Prints one JSON object on stdout followed by a newline; a failed write (a closed pipe, a
/// full disk) is [`CliError::Stdout`], never a panic.
pub fn print_json<T: serde::Serialize>(value: &T) -> Result<(), CliError> {
    let text = serde_json::to_string(value).map_err(|e| CliError::Other(e.into()))?;
    write_line(format_args!("{text}"))
}

/// Writes one line on stdout, returning a failed write as [`CliError::Stdout`] (`println!`
/// would panic on a closed pipe or a full disk). Use it through [`outln!`].
pub fn write_line(args: std::fmt::Arguments<'_>) -> Result<(), CliError> {
    let mut out = std::io::stdout().lock();
    out.write_fmt(args)
        .and_then(|()| out.write_all(b"\n"))
        .map_err(CliError::Stdout)
}

/// `println!` that returns a failed write as [`CliError::Stdout`] from the enclosing function
/// (a closed pipe or a full disk is exit 1, never a panic).
macro_rules! outln {
    ($($arg:tt)*) => {
        $crate::cmd::write_line(format_args!($($arg)*))?
    };
}
pub(crate) use outln;

/// Writes one line on stderr, ignoring a failed write (`eprintln!` panics on one: with
/// `2>/dev/full` a warning cost the run's JSON). Warnings and progress lines use it.
pub fn write_err_line(args: std::fmt::Arguments<'_>) {
    let mut err = std::io::stderr().lock();
    let _ = err.write_fmt(args).and_then(|()| err.write_all(b"\n"));
}

/// `eprintln!` that ignores a failed write ([`write_err_line`]).
macro_rules! errln {
    ($($arg:tt)*) => {
        $crate::cmd::write_err_line(format_args!($($arg)*))
    };
}
pub(crate) use errln;

/// Formats an optional float for the readable summaries (`inf` for `None`).
pub fn fmt_opt(x: Option<f64>) -> String {
    x.map_or_else(|| "inf".to_string(), |v| format!("{v:.6}"))
}
