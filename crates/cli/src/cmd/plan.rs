//! `cpnav plan`: time-aware planning on a grid scenario (paper Sec. 3.1) with space-time A* or
//! CP-SIPP; the JSON of `shared/interfaces.md`.

use super::print_json;
use crate::error::CliError;
use cpnav_conformal::ConfidenceForm;
use cpnav_discrete::{Planner, load_scenario, plan};
use std::path::PathBuf;

/// The planner to run.
#[derive(Debug, Clone, Copy, clap::ValueEnum)]
pub enum PlannerArg {
    /// Space-time A* over (cell, t): minimum cost J for any gamma.
    StAstar,
    /// CP-SIPP over (cell, level, safe interval): minimum arrival time (for any gamma).
    CpSipp,
}

/// Arguments of `cpnav plan`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Grid scenario file (TOML), see shared/interfaces.md.
    scenario: PathBuf,
    /// Which planner to run.
    #[arg(long, value_enum)]
    planner: PlannerArg,
    /// Print one JSON object instead of a summary.
    #[arg(long)]
    json: bool,
    /// Use the paper's confidence count / n instead of count / (n + 1).
    #[arg(long)]
    paper_confidence: bool,
}

impl From<cpnav_discrete::DiscreteError> for CliError {
    fn from(e: cpnav_discrete::DiscreteError) -> Self {
        CliError::Input(e.to_string())
    }
}

/// Runs the command.
pub fn run(args: Args) -> Result<(), CliError> {
    let form = if args.paper_confidence {
        ConfidenceForm::Paper
    } else {
        ConfidenceForm::FiniteSample
    };
    let problem = load_scenario(&args.scenario, form)?;
    let planner = match args.planner {
        PlannerArg::StAstar => Planner::SpaceTimeAStar,
        PlannerArg::CpSipp => Planner::CpSipp,
    };
    let out = plan(&problem, planner)?;
    let report = out.report.as_ref();
    if let Some(fault) = report.and_then(|r| r.fault.as_ref()) {
        return Err(CliError::Other(anyhow::anyhow!(
            "internal error: the plan fails its own check: {fault}"
        )));
    }
    if args.json {
        // the JSON is cpnav-discrete's, so the Python bindings print the same object
        return print_json(&out);
    }
    println!(
        "{}: {} (min_confidence {})",
        planner.name(),
        if report.is_some() { "found" } else { "no_path" },
        out.min_confidence
    );
    if let Some(r) = report {
        println!(
            "arrival time {}, cost {:.6}, lowest confidence {:.6}, violation bound {:.6}",
            r.steps.len() - 1,
            r.cost,
            r.lowest_confidence,
            r.violation_bound
        );
        let cells: Vec<String> = r
            .steps
            .iter()
            .map(|s| format!("({},{})", s.x, s.y))
            .collect();
        println!("path: {}", cells.join(" "));
    }
    println!(
        "expanded {}, generated {}, field {:.3} ms, search {:.3} ms",
        out.expanded, out.generated, out.field_ms, out.search_ms
    );
    Ok(())
}
