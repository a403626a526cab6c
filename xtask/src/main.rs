//! cpnav's task runner (`cargo xtask <task>`).

use anyhow::{Context, Result, bail};
use clap::{Parser, Subcommand};
use std::process::Command;

mod predict_report;
mod train_predictor;

/// cpnav's task runner.
#[derive(Debug, Parser)]
#[command(name = "xtask", about)]
struct Cli {
    #[command(subcommand)]
    task: Task,
}

#[derive(Debug, Subcommand)]
enum Task {
    /// What CI runs: rustfmt check, clippy with warnings denied, the workspace tests.
    Ci,
    /// Train the five leave-one-scene-out Seq2Seq LSTMs into datasets/models/.
    TrainPredictor(train_predictor::Args),
    /// ADE/FDE table, split-CP coverage within and across scenes, inference time.
    PredictReport(predict_report::Args),
}

fn cargo(args: &[&str]) -> Result<()> {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    eprintln!("$ cargo {}", args.join(" "));
    let status = Command::new(cargo)
        .args(args)
        .status()
        .context("cannot start cargo")?;
    if !status.success() {
        bail!("cargo {} failed ({status})", args.join(" "));
    }
    Ok(())
}

fn main() -> Result<()> {
    match Cli::parse().task {
        Task::Ci => {
            cargo(&["fmt", "--all", "--check"])?;
            cargo(&[
                "clippy",
                "--workspace",
                "--all-targets",
                "--",
                "-D",
                "warnings",
            ])?;
            cargo(&["test", "--workspace"])
        }
        Task::TrainPredictor(args) => train_predictor::run(args),
        Task::PredictReport(args) => predict_report::run(args),
    }
}
