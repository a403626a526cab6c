//! `cpnav plan`: time-aware planning on a grid scenario (paper Sec. 3.1) with space-time A* or
//! CP-SIPP; scenario format and JSON in `docs/discrete.md`.

use super::errln;
use super::{outln, print_json};
use crate::error::CliError;
use cpnav_conformal::ConfidenceForm;
use cpnav_discrete::{FieldMode, PlanLimits, Planner, load_scenario, plan_with_limits};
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
    /// The most search states one search may store before it gives up with exit 2 (the
    /// memory budget, about 100 bytes a state; see docs/limits.md).
    #[arg(long, default_value_t = cpnav_discrete::DEFAULT_MAX_STATES, allow_hyphen_values = true)]
    max_states: usize,
    /// Report `field_ms` and `search_ms` as null, so that equal inputs give byte-identical
    /// output (the timings are the only part that varies between runs).
    #[arg(long)]
    no_timings: bool,
    /// Also write the plan as an MCAP log for Foxglove (map, obstacles with their conformal
    /// discs, robot, path, per-step confidence; one log second per step; docs/mcap.md).
    #[arg(long, value_name = "FILE")]
    mcap: Option<PathBuf>,
}

/// Log time per grid step in the MCAP file: one second.
const GRID_STEP_S: f64 = 1.0;

/// Runs the command.
pub fn run(args: Args) -> Result<(), CliError> {
    let form = if args.paper_confidence {
        ConfidenceForm::Paper
    } else {
        ConfidenceForm::FiniteSample
    };
    if let Some(file) = &args.mcap {
        super::mcap::check_path(file)?;
    }
    let problem = load_scenario(&args.scenario, form)?;
    let planner = match args.planner {
        PlannerArg::StAstar => Planner::SpaceTimeAStar,
        PlannerArg::CpSipp => Planner::CpSipp,
    };
    if args.max_states == 0 || args.max_states >= u32::MAX as usize {
        return Err(CliError::input(format!(
            "--max-states {}: must be in 1..{}",
            args.max_states,
            u32::MAX
        )));
    }
    let limits = PlanLimits {
        max_states: args.max_states,
    };
    let mut out = plan_with_limits(&problem, planner, FieldMode::Lazy, limits)?;
    if args.no_timings {
        // not-a-number times are `null` in PlanOutput's JSON
        out.field_ms = f64::NAN;
        out.search_ms = f64::NAN;
    }
    let report = out.report.as_ref();
    if let Some(fault) = report.and_then(|r| r.fault.as_ref()) {
        return Err(CliError::Other(anyhow::anyhow!(
            "internal error: the plan fails its own check: {fault}"
        )));
    }
    if let Some(w) = report.and_then(|r| problem.calibration_warning(r.steps.len() - 1)) {
        errln!("cpnav plan: warning: {w}");
    }
    if let Some(file) = &args.mcap {
        match report {
            Some(r) => {
                cpnav_viz::mcap::write_grid_plan(
                    &problem,
                    r,
                    cpnav_viz::mcap::Clock::seconds_per_step(GRID_STEP_S),
                    file,
                )
                .map_err(|e| super::mcap::write_error(file, e))?;
                errln!("cpnav plan: wrote {}", file.display());
            }
            None => errln!(
                "cpnav plan: no path, so no MCAP log written to {}",
                file.display()
            ),
        }
    }
    if args.json {
        // the JSON is cpnav-discrete's, so the Python bindings print the same object
        return print_json(&out);
    }
    outln!(
        "{}: {} (min_confidence {})",
        planner.name(),
        if report.is_some() { "found" } else { "no_path" },
        out.min_confidence
    );
    if let Some(r) = report {
        outln!(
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
        outln!("path: {}", cells.join(" "));
    }
    if args.no_timings {
        outln!("expanded {}, generated {}", out.expanded, out.generated);
    } else {
        outln!(
            "expanded {}, generated {}, field {:.3} ms, search {:.3} ms",
            out.expanded,
            out.generated,
            out.field_ms,
            out.search_ms
        );
    }
    Ok(())
}
