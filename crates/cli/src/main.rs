//! `cpnav`: conformal-prediction motion planning from the command line.
//!
//! Every command takes `--help`; with `--json` it prints exactly one JSON object on stdout.
//! Exit codes: 0 success, 2 bad input or usage (one line on stderr naming the file, line or
//! option at fault), 1 any other failure, including a failed write to stdout (a closed pipe,
//! a full disk). No input makes it panic; the panic hook turns a bug into one line and exit 1.

mod cmd;
mod error;

use clap::error::ErrorKind;
use clap::{Parser, Subcommand};
use error::CliError;
use std::io::Write;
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
    /// The whole method on the bundled data: ETH calibration, CP-SIPP, ACP-RRT; figures and MCAP.
    Demo(cmd::demo::Args),
    /// Per-horizon split-conformal quantiles of a scores file.
    Quantiles(cmd::quantiles::Args),
    /// Calibration-free adaptive CP (the paper's lambda update) on a score stream.
    Acp(cmd::acp::Args),
    /// Exchangeability gate: block-permutation KS test of calibration against new scores.
    Gate(cmd::gate::Args),
    /// Time-aware grid planning with confidence: space-time A* or CP-SIPP on a scenario file.
    Plan(cmd::plan::Args),
    /// Receding-horizon ACP-RRT (or the baseline RRT) among moving obstacles.
    Rrt(cmd::rrt::Args),
    /// Tracks + a predictor (or a predictions CSV) -> a calibration scores file.
    Calibrate(cmd::calibrate::Args),
    /// Per-horizon coverage of calibration quantiles on test scores.
    Coverage(cmd::coverage::Args),
    /// ADE/FDE of a trajectory predictor on a tracks file.
    PredictEval(cmd::predict_eval::Args),
    /// Online conformal prediction (split, ACI, ACP, PID, gate) on a real stream, in time order.
    Online(cmd::online::Args),
    /// One run of the crowd-navigation protocol on real ETH/UCY pedestrians.
    Crowd(cmd::crowd::Args),
}

fn run(cli: Cli) -> Result<(), CliError> {
    match cli.command {
        Command::Demo(args) => cmd::demo::run(args),
        Command::Quantiles(args) => cmd::quantiles::run(args),
        Command::Acp(args) => cmd::acp::run(args),
        Command::Gate(args) => cmd::gate::run(args),
        Command::Plan(args) => cmd::plan::run(args),
        Command::Rrt(args) => cmd::rrt::run(args),
        Command::Calibrate(args) => cmd::calibrate::run(args),
        Command::Coverage(args) => cmd::coverage::run(args),
        Command::PredictEval(args) => cmd::predict_eval::run(args),
        Command::Online(args) => cmd::online::run(args),
        Command::Crowd(args) => cmd::crowd::run(args),
    }
}

/// Folds clap's multi-line usage error into one line (without the usage and help hints).
fn one_line_usage_error(e: &clap::Error) -> String {
    let text = e.render().to_string();
    let parts: Vec<&str> = text
        .lines()
        .map(str::trim)
        .filter(|l| {
            !l.is_empty() && !l.starts_with("Usage:") && !l.starts_with("For more information")
        })
        .map(|l| l.strip_prefix("error: ").unwrap_or(l))
        .collect();
    parts.join(" ")
}

/// Logs to stderr when `RUST_LOG` is set (`RUST_LOG=debug`, `RUST_LOG=cpnav_sampling=debug`:
/// `target=level` pairs, comma separated); silent otherwise.
fn init_logging() {
    let Ok(spec) = std::env::var("RUST_LOG") else {
        return;
    };
    match spec.parse::<tracing_subscriber::filter::Targets>() {
        Ok(filter) => {
            use tracing_subscriber::prelude::*;
            let _ = tracing_subscriber::registry()
                .with(tracing_subscriber::fmt::layer().with_writer(std::io::stderr))
                .with(filter)
                .try_init();
        }
        Err(e) => say(format_args!("RUST_LOG={spec:?} ignored: {e}")),
    }
}

/// Writes one line on stderr; a closed stderr is ignored (there is nowhere left to say it).
fn say(line: std::fmt::Arguments<'_>) {
    cmd::write_err_line(format_args!("cpnav: {line}"));
}

/// The last line of defence: a panic (a bug, never an input) prints one line and exits 1
/// instead of a backtrace and exit 101. Commands return errors; this only catches what slips.
fn install_panic_hook() {
    std::panic::set_hook(Box::new(|info| {
        let message = info
            .payload()
            .downcast_ref::<&str>()
            .map(|s| (*s).to_string())
            .or_else(|| info.payload().downcast_ref::<String>().cloned())
            .unwrap_or_default();
        let place = info
            .location()
            .map(|l| format!(" at {}:{}", l.file(), l.line()))
            .unwrap_or_default();
        say(format_args!(
            "internal error: {}{place} (a bug: please report it)",
            message.replace('\n', " ")
        ));
    }));
}

fn main() -> ExitCode {
    install_panic_hook();
    init_logging();
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) if !e.use_stderr() => {
            // --help and --version: print to stdout, exit 0 (a closed stdout is exit 1)
            return match e.print() {
                Ok(()) => ExitCode::SUCCESS,
                Err(io) => {
                    say(format_args!("{}", CliError::Stdout(io)));
                    ExitCode::from(1)
                }
            };
        }
        Err(e) if e.kind() == ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand => {
            // bare `cpnav` (or a command without its subcommand): the help as clap lays it
            // out, on stderr, exit 2
            let _ = e.print();
            return ExitCode::from(2);
        }
        Err(e) => {
            // a usage error: one line on stderr naming the option, exit 2
            say(format_args!("{}", one_line_usage_error(&e)));
            return ExitCode::from(2);
        }
    };
    let result = std::panic::catch_unwind(|| {
        run(cli).and_then(|()| std::io::stdout().flush().map_err(CliError::Stdout))
    });
    match result {
        Ok(Ok(())) => ExitCode::SUCCESS,
        Ok(Err(e)) => {
            say(format_args!("{e}"));
            ExitCode::from(e.exit_code())
        }
        // the hook has said what happened
        Err(_) => ExitCode::from(1),
    }
}
