//! cpnav's task runner (`cargo xtask <task>`).

use anyhow::{Context, Result, bail};
use clap::{Parser, Subcommand};
use std::process::Command;

mod rrt_eval;
mod rrt_figure;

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
    /// ACP-RRT vs baseline RRT over many seeds, and coverage under shift (results/rrt-eval.json).
    RrtEval(rrt_eval::Args),
    /// The ACP-RRT figures (tree frames, confidence curves) for one seed, under results/.
    RrtFigure(rrt_figure::Args),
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
        Task::RrtEval(args) => rrt_eval::run(args),
        Task::RrtFigure(args) => rrt_figure::run(args),
    }
}
