//! `cpnav quantiles`: per-horizon split-conformal quantiles of a scores file.

use super::{fmt_opt, outln, parse_miscoverage, print_json};
use crate::error::CliError;
use cpnav_conformal::{CalibratedScores, Quantile, ScoreTable};
use std::path::PathBuf;

/// Arguments of `cpnav quantiles`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Scores CSV: one row per calibration sample, one column per horizon.
    #[arg(long)]
    scores: PathBuf,
    /// Miscoverage a in (0, 1), read exactly as written (0.1 is 1/10).
    #[arg(long, allow_hyphen_values = true)]
    miscoverage: String,
    /// Print one JSON object instead of a table.
    #[arg(long)]
    json: bool,
}

#[derive(serde::Serialize)]
struct Output {
    n: usize,
    miscoverage: f64,
    rank: usize,
    quantiles: Vec<Quantile>,
}

/// Runs the command.
pub fn run(args: Args) -> Result<(), CliError> {
    let a = parse_miscoverage("--miscoverage", &args.miscoverage)?;
    let table = ScoreTable::read_csv(&args.scores)?;
    let cal = CalibratedScores::new(&table);
    let out = Output {
        n: cal.samples(),
        miscoverage: a.value(),
        rank: a.rank(cal.samples()),
        quantiles: cal.quantiles(a),
    };
    if args.json {
        return print_json(&out);
    }
    outln!(
        "n = {}, miscoverage = {}, rank = ceil((n+1)(1-a)) = {}{}",
        out.n,
        args.miscoverage,
        out.rank,
        if out.rank > out.n {
            " > n: every quantile is infinite"
        } else {
            ""
        }
    );
    outln!("horizon  quantile");
    for (t, q) in out.quantiles.iter().enumerate() {
        outln!("{:>7}  {}", t + 1, fmt_opt(q.finite()));
    }
    Ok(())
}
