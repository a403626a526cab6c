//! cpnav's task runner (`cargo xtask <task>`).

use anyhow::{Context, Result, bail};
use clap::{Parser, Subcommand};
use std::process::Command;

mod repro_sipp;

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
    /// Reproduce a figure of the paper under `results/`.
    Repro {
        #[command(subcommand)]
        figure: Figure,
    },
}

#[derive(Debug, Subcommand)]
enum Figure {
    /// A CP-SIPP plan in four frames, obstacles inflated by the 95% quantile.
    CpSipp {
        /// The grid scenario.
        #[arg(long, default_value = "datasets/scenarios/room-32-32-4.toml")]
        scenario: std::path::PathBuf,
        /// Output folder.
        #[arg(long, default_value = "results/cp-sipp")]
        out: std::path::PathBuf,
    },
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
        Task::Repro {
            figure: Figure::CpSipp { scenario, out },
        } => repro_sipp::run(&scenario, &out),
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
    }
}
