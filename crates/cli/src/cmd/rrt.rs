//! `cpnav rrt`: the receding-horizon closed loop with ACP-RRT or the baseline RRT
//! (paper Sec. 3.2.2 and 4.2). Scenario format: `docs/rrt-scenario.md`.

use super::print_json;
use super::source::predictor_name;
use super::{errln, outln};
use crate::error::CliError;
use cpnav_sampling::{PlannerKind, RunOptions, SamplingError, load_scenario_with, run_closed_loop};
use std::path::PathBuf;

/// The planners.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum PlannerName {
    /// ACP-RRT: edges checked against the conformally inflated predictions.
    AcpRrt,
    /// The baseline RRT: raw predictions, confidence checked after planning.
    Rrt,
}

/// Arguments of `cpnav rrt`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The scenario file (TOML, see docs/rrt-scenario.md).
    scenario: PathBuf,
    /// The planner.
    #[arg(long, value_enum, default_value_t = PlannerName::AcpRrt)]
    planner: PlannerName,
    /// Override the scenario's predictor: `cv`, `linear`, `lstm` or `lstm:MODEL`.
    #[arg(long)]
    predictor: Option<String>,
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
    /// Also write the run as an MCAP log for Foxglove (map, obstacles, predictions with their
    /// conformal discs, tree, path, robot, confidence, radius and lambda per step; 0.4 log
    /// seconds per step, the ETH/UCY frame interval; docs/mcap.md).
    #[arg(long, value_name = "FILE")]
    mcap: Option<PathBuf>,
}

fn map_err(e: SamplingError) -> CliError {
    match e {
        SamplingError::Geometry(_) => CliError::Other(anyhow::anyhow!(e.to_string())),
        other => CliError::input(other),
    }
}

/// Runs the command.
pub fn run(args: Args) -> Result<(), CliError> {
    let kind = match args.planner {
        PlannerName::AcpRrt => PlannerKind::AcpRrt,
        PlannerName::Rrt => PlannerKind::Rrt,
    };
    if let Some(file) = &args.mcap {
        super::mcap::check_path(file)?;
    }
    // the replacement predictor also simulates the calibration scores, if the file has them
    let predictor = args.predictor.as_deref().map(predictor_name).transpose()?;
    let scenario = load_scenario_with(&args.scenario, predictor).map_err(map_err)?;
    errln!(
        "cpnav rrt: {} obstacles, H = {}, planner {}, predictor {}, seed {}",
        scenario.obstacles.len(),
        scenario.planner.horizon,
        kind.name(),
        scenario.predictor.name(),
        args.seed
    );
    let options = RunOptions {
        timings: !args.no_timings,
        // the tree and the predictions of every step, for the log
        snapshots: args.mcap.is_some(),
        ..RunOptions::default()
    };
    let mut report = run_closed_loop(&scenario, kind, args.seed, options).map_err(|e| match e {
        SamplingError::BadParameter { .. } | SamplingError::Predictor(_) => {
            CliError::input(format!("{}: {e}", args.scenario.display()))
        }
        other => map_err(other),
    })?;
    if let Some(file) = &args.mcap {
        if report.log.is_empty() {
            // a start inside the goal: a valid run of no step, as `cpnav plan` without a path
            errln!(
                "cpnav rrt: the run has no step (it starts in the goal), so no MCAP log \
                 written to {}",
                file.display()
            );
        } else {
            cpnav_viz::mcap::write_closed_loop(
                &scenario,
                &report,
                cpnav_viz::mcap::Clock::default(),
                file,
            )
            .map_err(|e| super::mcap::write_error(file, e))?;
            errln!("cpnav rrt: wrote {}", file.display());
        }
        // the snapshots were taken for the log only: the JSON stays as without --mcap
        report.snapshots.clear();
    }
    if args.no_log {
        report.log.clear();
    }
    if args.json {
        return print_json(&report);
    }
    let m = &report.miscoverage;
    let fmt = |x: Option<f64>| x.map_or("-".to_string(), |v| format!("{v:.3}"));
    let g = &report.guarantees;
    outln!(
        "planner {}: reached = {}, steps = {}, collisions = {}, success = {}, min clearance = {:.3}",
        kind.name(),
        report.reached,
        report.steps,
        report.collisions,
        report.success,
        report.min_clearance
    );
    outln!(
        "steps by guarantee: full {}, wait {}, degraded {}, escape {}, stuck {}, post-hoc passed {}, failed {}",
        g.full,
        g.wait,
        g.degraded,
        g.escape,
        g.stuck,
        g.posthoc_passed,
        g.posthoc_failed
    );
    outln!(
        "miscoverage pooled over horizons: regions used {}, issued {}, calibrated-only {} (horizon 1 target {})",
        fmt(m.used.pooled),
        fmt(m.issued.pooled),
        fmt(m.calibrated_only.pooled),
        m.horizon_targets.first().copied().unwrap_or(0.0)
    );
    outln!(
        "gate: {} tests, block {}, {}",
        report.gate.tests,
        report.gate.block,
        match report.gate.switched_at {
            Some(t) => format!("switched to ACP at step {t}"),
            None => "did not switch".into(),
        }
    );
    if let Some(t) = &report.replan_time {
        outln!(
            "replan: median {:.2} ms, max {:.2} ms",
            t.median_ms,
            t.max_ms
        );
    }
    Ok(())
}
