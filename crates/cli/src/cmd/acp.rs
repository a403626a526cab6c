//! `cpnav acp`: the paper's calibration-free adaptive CP on a `score,base` stream.

use super::{outln, parse_miscoverage, print_json};
use crate::error::CliError;
use cpnav_conformal::{AdaptiveCp, read_numeric_csv};
use std::path::PathBuf;

/// Arguments of `cpnav acp`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// CSV with columns `score,base`, one row per time step.
    #[arg(long)]
    stream: PathBuf,
    /// Target miscoverage a in (0, 1).
    #[arg(long, allow_hyphen_values = true)]
    miscoverage: String,
    /// Step size kappa > 0 of lambda_{t+1} = clamp(lambda_t exp(kappa (e_t - a))).
    #[arg(long, allow_hyphen_values = true)]
    step_size: f64,
    /// Initial scale lambda_1.
    #[arg(long, default_value_t = 1.0, allow_hyphen_values = true)]
    lambda0: f64,
    /// Lower clamp of lambda.
    #[arg(long, default_value_t = 0.01, allow_hyphen_values = true)]
    lambda_min: f64,
    /// Upper clamp of lambda.
    #[arg(long, default_value_t = 100.0, allow_hyphen_values = true)]
    lambda_max: f64,
    /// Print one JSON object instead of a summary.
    #[arg(long)]
    json: bool,
}

#[derive(serde::Serialize)]
struct Output {
    steps: usize,
    miscoverage_realized: f64,
    lambda: Vec<f64>,
    errors: Vec<u8>,
}

/// Runs the command.
pub fn run(args: Args) -> Result<(), CliError> {
    let a = parse_miscoverage("--miscoverage", &args.miscoverage)?;
    let mut acp = AdaptiveCp::with_bounds(
        a,
        args.step_size,
        args.lambda0,
        args.lambda_min,
        args.lambda_max,
    )?;
    let file = std::fs::File::open(&args.stream)
        .map_err(|e| CliError::input(format!("{}: {e}", args.stream.display())))?;
    let csv = read_numeric_csv(
        file,
        &args.stream,
        |x| x >= 0.0,
        "scores and bases must be >= 0",
    )?;
    if csv.rows.is_empty() {
        return Err(CliError::input(format!(
            "{}: line {}: no rows after the header (need one score,base row per time step)",
            args.stream.display(),
            csv.header_line
        )));
    }
    let col = |name: &str| {
        csv.header.iter().position(|h| h == name).ok_or_else(|| {
            CliError::input(format!(
                "{}: line {}: no column named {name:?} (need score,base)",
                args.stream.display(),
                csv.header_line
            ))
        })
    };
    let (si, bi) = (col("score")?, col("base")?);
    let mut out = Output {
        steps: csv.rows.len(),
        miscoverage_realized: 0.0,
        lambda: Vec::with_capacity(csv.rows.len()),
        errors: Vec::with_capacity(csv.rows.len()),
    };
    for row in &csv.rows {
        out.lambda.push(acp.lambda());
        let miss = acp.update(row[si], row[bi])?;
        out.errors.push(u8::from(miss));
    }
    out.miscoverage_realized = acp.realized_miscoverage();
    if args.json {
        return print_json(&out);
    }
    outln!(
        "steps = {}, target miscoverage = {}, realized = {:.4}, final lambda = {:.4}",
        out.steps,
        args.miscoverage,
        out.miscoverage_realized,
        acp.lambda()
    );
    Ok(())
}
