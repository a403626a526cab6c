//! cpnav's task runner (`cargo xtask <task>`), one file per task.

mod ci;
mod coverage;
mod crossing_eval;
mod crowd;
mod meta;
mod online_report;
mod repro;
mod repro_sipp;

use anyhow::{Context, Result, bail};
use clap::{Parser, Subcommand};
use std::process::Command;

mod predict_report;
mod rrt_eval;
mod rrt_figure;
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
    /// The long statistical tests (coverage, gate size and power, ACP tracking), release mode.
    Coverage(coverage::Args),
    /// Reproduces a figure of the paper under `results/`.
    Repro(repro::Args),
    /// ACP-RRT vs baseline RRT over many seeds, and coverage under shift (results/rrt-eval.json).
    RrtEval(rrt_eval::Args),
    /// ACP-RRT with and without the gate vs the baseline on the crossing family.
    CrossingEval(crossing_eval::Args),
    /// The ACP-RRT figures (tree frames, confidence curves) for one seed, under results/.
    RrtFigure(rrt_figure::Args),
    /// Train the five leave-one-scene-out Seq2Seq LSTMs into datasets/models/.
    TrainPredictor(train_predictor::Args),
    /// Online conformal (split, ACI, ACP, PID, gate) on every ETH/UCY stream (results/online/).
    OnlineReport(online_report::Args),
    /// ADE/FDE table, split-CP coverage within and across scenes, inference time.
    PredictReport(predict_report::Args),
    /// Crowd navigation on ETH/UCY (ECP-MPC's protocol): tables and animations, results/crowd/.
    Crowd(crowd::Args),
}

/// Runs `cargo` with `args`, failing on a non-zero exit.
pub(crate) fn cargo(args: &[&str]) -> Result<()> {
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
        Task::Ci => ci::run(),
        Task::Coverage(args) => coverage::run(args),
        Task::Repro(args) => repro::run(args),
        Task::RrtEval(args) => rrt_eval::run(args),
        Task::RrtFigure(args) => rrt_figure::run(args),
        Task::CrossingEval(args) => crossing_eval::run(args),
        Task::TrainPredictor(args) => train_predictor::run(args),
        Task::PredictReport(args) => predict_report::run(args),
        Task::OnlineReport(args) => online_report::run(args),
        Task::Crowd(args) => crowd::run(args),
    }
}
