//! `cpnav rrt`: the receding-horizon closed loop with ACP-RRT or the baseline RRT
//! (paper Sec. 3.2.2 and 4.2). Scenario format: `docs/rrt-scenario.md`.

use super::print_json;
use crate::error::CliError;
use cpnav_sampling::{
    ConstantVelocity, PlannerKind, RunOptions, SamplingError, load_scenario, run_closed_loop,
};
use std::path::PathBuf;

/// Arguments of `cpnav rrt`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The scenario file (TOML, see docs/rrt-scenario.md).
    scenario: PathBuf,
    /// `acp-rrt` (conformally inflated edges) or `rrt` (the baseline, post-hoc confidence).
    #[arg(long, default_value = "acp-rrt")]
    planner: String,
    /// Seed of every random choice (obstacle noise, sampling, gate permutations).
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Leave the replan times out, so that equal seeds give byte-identical output.
    #[arg(long)]
    no_timings: bool,
    /// Leave the per-step log out of the JSON.
    #[arg(long)]
    no_log: bool,
    /// Print one JSON object instead of a summary.
    #[arg(long)]
    json: bool,
}

fn map_err(e: SamplingError) -> CliError {
    match e {
        SamplingError::Geometry(_) => CliError::Other(anyhow::anyhow!(e.to_string())),
        other => CliError::input(other),
    }
}

/// Runs the command.
pub fn run(args: Args) -> Result<(), CliError> {
    let kind: PlannerKind = args
        .planner
        .parse()
        .map_err(|e: String| CliError::input(format!("--planner: {e}")))?;
    let scenario = load_scenario(&args.scenario).map_err(map_err)?;
    eprintln!(
        "cpnav rrt: {} obstacles, H = {}, planner {}, seed {}",
        scenario.obstacles.len(),
        scenario.planner.horizon,
        args.planner,
        args.seed
    );
    let options = RunOptions {
        timings: !args.no_timings,
        ..RunOptions::default()
    };
    let mut report = run_closed_loop(&scenario, kind, args.seed, &ConstantVelocity, options)
        .map_err(|e| match e {
            SamplingError::BadParameter { .. } => {
                CliError::input(format!("{}: {e}", args.scenario.display()))
            }
            other => map_err(other),
        })?;
    if args.no_log {
        report.log.clear();
    }
    if args.json {
        return print_json(&report);
    }
    let m = &report.miscoverage;
    let fmt = |x: Option<f64>| x.map_or("-".to_string(), |v| format!("{v:.3}"));
    println!(
        "planner {}: reached = {}, steps = {}, collisions = {}, success = {}, min clearance = {:.3}",
        args.planner,
        report.reached,
        report.steps,
        report.collisions,
        report.success,
        report.min_clearance
    );
    println!(
        "miscoverage (target {}): active {}, calibrated-only {}, acp {}",
        m.target,
        fmt(m.pooled[0]),
        fmt(m.pooled[1]),
        fmt(m.pooled[2])
    );
    println!(
        "gate: {:?}, switched at {:?}",
        report.gate.status, report.gate.switched_at
    );
    if let Some(t) = &report.replan_time {
        println!(
            "replan: median {:.2} ms, max {:.2} ms",
            t.median_ms, t.max_ms
        );
    }
    Ok(())
}
