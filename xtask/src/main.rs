//! cpnav's task runner (`cargo xtask <task>`), one file per task.
//!
//! Every task writes `results/<task>/` with a `metrics.json` beside its files through one
//! writer ([`results::Results`]); the commands, files and bands are in `docs/harness.md`.

mod bench;
mod ci;
mod coverage;
mod crossing_eval;
mod crowd;
mod meta;
mod online_report;
mod planner_table;
mod predict_report;
mod repro;
mod repro_sipp;
mod results;
mod rrt_eval;
mod rrt_figure;
mod slurm_check;
mod sweep;
mod train_predictor;

use anyhow::{Context, Result, bail};
use clap::{Parser, Subcommand};
use std::process::Command;

/// cpnav's task runner.
#[derive(Debug, Parser)]
#[command(name = "xtask", about)]
struct Cli {
    #[command(subcommand)]
    task: Task,
}

#[derive(Debug, Subcommand)]
enum Task {
    /// What CI runs (the one definition; `.ci/run` calls it): rustfmt, clippy, rustdoc, the
    /// workspace tests, the LSTM equivalence test, `coverage --quick`, the Python bindings.
    Ci(ci::Args),
    /// The coverage regression suite: one table of rates and bands, non-zero exit when a rate
    /// leaves its band (`--quick` in CI; without it, more repetitions and the long tests).
    Coverage(coverage::Args),
    /// Reproduces the paper's Sec. 4 figures and tables (`repro all` or `repro <name>`).
    Repro(repro::Args),
    /// ACP-RRT vs baseline RRT over many seeds, and coverage under shift (`--shard i/n`).
    RrtEval(rrt_eval::Args),
    /// st-astar vs cp-sipp over seeds and MovingAI maps (`--shard i/n`).
    PlannerTable(planner_table::Args),
    /// Joins the JSON lines of sharded sweeps and writes their summary.
    Merge(sweep::MergeArgs),
    /// Runs a sweep as a Slurm array on a local single-node Slurm (not in CI).
    SlurmCheck(slurm_check::Args),
    /// Runs the criterion benches and writes one summary table.
    Bench(bench::Args),
    /// ACP-RRT with and without the gate vs the baseline on the crossing family.
    CrossingEval(crossing_eval::Args),
    /// The ACP-RRT figures (tree frames, confidence curves) for one seed.
    RrtFigure(rrt_figure::Args),
    /// Train the five leave-one-scene-out Seq2Seq LSTMs into crates/predict/models/.
    TrainPredictor(train_predictor::Args),
    /// Online conformal (split, ACI, ACP, PID, gate) on every ETH/UCY stream (results/online-report/).
    OnlineReport(online_report::Args),
    /// ADE/FDE table, split-CP coverage within and across scenes, inference time.
    PredictReport(predict_report::Args),
    /// Crowd navigation on ETH/UCY (ECP-MPC's protocol): tables and animations, results/crowd/.
    Crowd(crowd::Args),
}

/// The `cargo` that runs this task (`$CARGO`, else `cargo` on the path), in the workspace root.
pub(crate) fn cargo_command() -> Command {
    let mut cargo = Command::new(std::env::var("CARGO").unwrap_or_else(|_| "cargo".into()));
    cargo.current_dir(results::workspace_root());
    cargo
}

/// Runs `cargo` with `args` in the workspace root, failing on a non-zero exit.
pub(crate) fn cargo(args: &[&str]) -> Result<()> {
    cargo_env(args, &[])
}

/// [`cargo`] with extra environment variables.
pub(crate) fn cargo_env(args: &[&str], env: &[(&str, &str)]) -> Result<()> {
    run_checked(cargo_command(), "cargo", args, env)
}

/// Runs `command` (shown as `shown`) with `args` and `env` in the workspace root, echoing the
/// command line first and failing on a non-zero exit.
pub(crate) fn run_checked(
    mut command: Command,
    shown: &str,
    args: &[&str],
    env: &[(&str, &str)],
) -> Result<()> {
    eprintln!("$ {shown} {}", args.join(" "));
    let status = command
        .args(args)
        .envs(env.iter().copied())
        .current_dir(results::workspace_root())
        .status()
        .with_context(|| format!("cannot start {shown}"))?;
    if !status.success() {
        bail!("{shown} {} failed ({status})", args.join(" "));
    }
    Ok(())
}

fn main() -> Result<()> {
    match Cli::parse().task {
        Task::Ci(args) => ci::run(args),
        Task::Coverage(args) => coverage::run(args),
        Task::Repro(args) => repro::run(args),
        Task::RrtEval(args) => rrt_eval::run(args),
        Task::PlannerTable(args) => planner_table::run(args),
        Task::Merge(args) => sweep::merge(args),
        Task::SlurmCheck(args) => slurm_check::run(args),
        Task::Bench(args) => bench::run(args),
        Task::RrtFigure(args) => rrt_figure::run(args),
        Task::CrossingEval(args) => crossing_eval::run(args),
        Task::TrainPredictor(args) => train_predictor::run(args),
        Task::PredictReport(args) => predict_report::run(args),
        Task::OnlineReport(args) => online_report::run(args),
        Task::Crowd(args) => crowd::run(args),
    }
}
