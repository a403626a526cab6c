//! One module per subcommand.

pub mod acp;
pub mod calibrate;
pub mod coverage;
pub mod gate;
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
    text.parse()
        .map_err(|e| CliError::input(format!("{option} {text}: {e}")))
}

/// Prints one JSON object on stdout followed by a newline.
pub fn print_json<T: serde::Serialize>(value: &T) -> Result<(), CliError> {
    let mut out = std::io::stdout().lock();
    serde_json::to_writer(&mut out, value)?;
    writeln!(out)?;
    Ok(())
}

/// Formats an optional float for the readable summaries (`inf` for `None`).
pub fn fmt_opt(x: Option<f64>) -> String {
    x.map_or_else(|| "inf".to_string(), |v| format!("{v:.6}"))
}
