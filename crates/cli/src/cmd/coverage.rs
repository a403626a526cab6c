//! `cpnav coverage`: per-horizon empirical coverage of calibration quantiles on test scores.

use super::{fmt_opt, outln, parse_miscoverage, print_json};
use crate::error::CliError;
use cpnav_conformal::ScoreTable;
use std::path::PathBuf;

/// Arguments of `cpnav coverage`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Calibration scores file.
    #[arg(long)]
    calibration: PathBuf,
    /// Test scores file (same number of horizons).
    #[arg(long)]
    test: PathBuf,
    /// Miscoverage a in (0, 1), read exactly as written.
    #[arg(long, allow_hyphen_values = true)]
    miscoverage: String,
    /// Print one JSON object instead of a table.
    #[arg(long)]
    json: bool,
}

/// Runs the command.
pub fn run(args: Args) -> Result<(), CliError> {
    let a = parse_miscoverage("--miscoverage", &args.miscoverage)?;
    let cal = ScoreTable::read_csv(&args.calibration)?;
    let test = ScoreTable::read_csv(&args.test)?;
    let c = cpnav_predict::coverage(&cal, &test, a).map_err(|e| {
        CliError::from(e).context(format_args!(
            "--calibration {} / --test {}",
            args.calibration.display(),
            args.test.display()
        ))
    })?;
    if args.json {
        return print_json(&c);
    }
    outln!(
        "n_calibration = {}, n_test = {}, target coverage {}",
        c.n_calibration,
        c.n_test,
        a.confidence()
    );
    outln!("horizon  quantile  coverage");
    for (t, (q, cov)) in c.quantiles.iter().zip(&c.coverage).enumerate() {
        outln!("{:>7}  {:>8}  {cov:.4}", t + 1, fmt_opt(q.finite()));
    }
    Ok(())
}
