//! `cpnav`: conformal-prediction motion planning from the command line.
//!
//! Every command takes `--help`; with `--json` it prints exactly one JSON object on stdout.
//! Exit codes: 0 success, 2 bad input or usage (one line on stderr naming the file, line or
//! option at fault), 1 any other failure. See `shared/interfaces.md` for the contract.

mod cmd;
mod error;

use clap::{Parser, Subcommand};
use error::CliError;
use std::process::ExitCode;

/// Time-aware motion planning among moving obstacles with conformal prediction.
#[derive(Debug, Parser)]
#[command(name = "cpnav", version, about, long_about = None, propagate_version = true)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Per-horizon split-conformal quantiles of a scores file.
    Quantiles(cmd::quantiles::Args),
    /// Calibration-free adaptive CP (the paper's lambda update) on a score stream.
    Acp(cmd::acp::Args),
    /// Tracks + a predictor (or a predictions CSV) -> a calibration scores file.
    Calibrate(cmd::calibrate::Args),
    /// Per-horizon coverage of calibration quantiles on test scores.
    Coverage(cmd::coverage::Args),
    /// ADE/FDE of a trajectory predictor on a tracks file.
    PredictEval(cmd::predict_eval::Args),
}

fn run(cli: Cli) -> Result<(), CliError> {
    match cli.command {
        Command::Quantiles(args) => cmd::quantiles::run(args),
        Command::Acp(args) => cmd::acp::run(args),
        Command::Calibrate(args) => cmd::calibrate::run(args),
        Command::Coverage(args) => cmd::coverage::run(args),
        Command::PredictEval(args) => cmd::predict_eval::run(args),
    }
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => {
            // clap prints help/version to stdout (exit 0) and usage errors to stderr (exit 2)
            let code = e.exit_code();
            let _ = e.print();
            return ExitCode::from(code.clamp(0, 255) as u8);
        }
    };
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("cpnav: {e}");
            ExitCode::from(e.exit_code())
        }
    }
}
