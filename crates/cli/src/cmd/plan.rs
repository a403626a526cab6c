//! `cpnav plan`: time-aware planning on a grid scenario (paper Sec. 3.1) with space-time A* or
//! CP-SIPP; scenario format and JSON in `docs/discrete.md`.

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
    /// Grid scenario file (TOML; obstacles inline or from `obstacles_csv`), see docs/discrete.md.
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

#[derive(serde::Serialize)]
struct Step {
    x: usize,
    y: usize,
    t: usize,
    confidence: f64,
    level: Option<f64>,
}

#[derive(serde::Serialize)]
struct Stats {
    expanded: u64,
    generated: u64,
    field_ms: f64,
    search_ms: f64,
    searches: usize,
    field_stamped: u64,
    field_runs: usize,
}

#[derive(serde::Serialize)]
struct Output {
    status: &'static str,
    planner: &'static str,
    objective: &'static str,
    min_confidence: f64,
    arrival_time: Option<usize>,
    cost: Option<f64>,
    path: Option<Vec<Step>>,
    lowest_confidence: Option<f64>,
    violation_bound: Option<f64>,
    stats: Stats,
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
    let output = Output {
        status: if report.is_some() { "found" } else { "no_path" },
        planner: planner.name(),
        objective: match planner {
            Planner::SpaceTimeAStar => "cost",
            Planner::CpSipp => "arrival_time",
        },
        min_confidence: out.min_confidence,
        arrival_time: report.map(|r| r.steps.len() - 1),
        cost: report.map(|r| r.cost),
        path: report.map(|r| {
            r.steps
                .iter()
                .map(|s| Step {
                    x: s.x,
                    y: s.y,
                    t: s.t,
                    confidence: s.confidence,
                    level: s.level,
                })
                .collect()
        }),
        lowest_confidence: report.map(|r| r.lowest_confidence),
        violation_bound: report.map(|r| r.violation_bound),
        stats: Stats {
            expanded: out.expanded,
            generated: out.generated,
            field_ms: out.field_ms,
            search_ms: out.search_ms,
            searches: out.searches,
            field_stamped: out.field_stamped,
            field_runs: out.field_runs,
        },
    };
    if let Some(fault) = report.and_then(|r| r.fault.as_ref()) {
        return Err(CliError::Other(anyhow::anyhow!(
            "internal error: the plan fails its own check: {fault}"
        )));
    }
    if args.json {
        return print_json(&output);
    }
    println!(
        "{}: {} (min_confidence {})",
        output.planner, output.status, output.min_confidence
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
