//! `cpnav gate`: the exchangeability gate (block-permutation KS test) on two score files.

use super::errln;
use super::{outln, print_json};
use crate::error::CliError;
use cpnav_conformal::read_numeric_csv;
use cpnav_exchangeability::BlockPermutationTest;
use std::path::{Path, PathBuf};

/// Arguments of `cpnav gate`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Calibration scores: a CSV with one header row and one column of scores.
    #[arg(long)]
    calibration: PathBuf,
    /// New (warm-up) scores: a CSV with one header row and one column of scores.
    #[arg(long)]
    new: PathBuf,
    /// Block length L >= 1 of the block permutations (1: ordinary permutation test).
    #[arg(long)]
    block: usize,
    /// Number of permutations N >= 1; p = (1 + #{D* >= D}) / (N + 1).
    #[arg(long)]
    permutations: usize,
    /// Seed of the permutation stream (same seed, same p-value).
    #[arg(long)]
    seed: u64,
    /// Gate level alpha_gate in (0, 1): reject exchangeability when p < level.
    #[arg(long, allow_hyphen_values = true)]
    level: f64,
    /// Print one JSON object instead of a summary.
    #[arg(long)]
    json: bool,
}

#[derive(serde::Serialize)]
struct Output {
    ks: f64,
    p_value: f64,
    reject: bool,
    n_calibration: usize,
    n_new: usize,
}

/// Reads a one-column scores CSV (scores finite and >= 0), naming the file (and line) at
/// fault.
fn read_scores(path: &Path) -> Result<Vec<f64>, CliError> {
    let file = std::fs::File::open(path)
        .map_err(|e| CliError::input(format!("{}: {e}", path.display())))?;
    let csv = read_numeric_csv(file, path, |x| x >= 0.0, "a score must be >= 0")?;
    if csv.header.len() != 1 {
        return Err(CliError::input(format!(
            "{}: line {}: {} columns, expected one column of scores",
            path.display(),
            csv.header_line,
            csv.header.len()
        )));
    }
    if csv.rows.is_empty() {
        return Err(CliError::input(format!(
            "{}: line {}: no scores after the header row",
            path.display(),
            csv.header_line
        )));
    }
    Ok(csv.rows.into_iter().map(|row| row[0]).collect())
}

/// Runs the command.
pub fn run(args: Args) -> Result<(), CliError> {
    // options first, so a bad option is reported before any file is read
    if !(args.level > 0.0 && args.level < 1.0) {
        return Err(CliError::input(format!(
            "--level {}: must be in (0, 1)",
            args.level
        )));
    }
    let test = BlockPermutationTest::new(args.block, args.permutations, args.seed)?;
    let calibration = read_scores(&args.calibration)?;
    let new = read_scores(&args.new)?;
    if let Some(w) = test.cannot_reject(args.level, calibration.len() + new.len()) {
        errln!("cpnav gate: warning: {w}");
    }
    let outcome = test.run(&calibration, &new)?;
    let out = Output {
        ks: outcome.ks,
        p_value: outcome.p_value,
        reject: outcome.reject(args.level),
        n_calibration: outcome.n_calibration,
        n_new: outcome.n_new,
    };
    if args.json {
        return print_json(&out);
    }
    outln!(
        "n_calibration = {}, n_new = {}, KS distance D = {:.6}",
        out.n_calibration,
        out.n_new,
        out.ks
    );
    outln!(
        "block L = {}, permutations N = {}, seed = {}: p = {:.6}",
        args.block,
        args.permutations,
        args.seed,
        out.p_value
    );
    outln!(
        "{} at level {}: {}",
        if out.reject {
            "reject"
        } else {
            "do not reject"
        },
        args.level,
        if out.reject {
            "not exchangeable, switch to adaptive CP"
        } else {
            "exchangeable, keep the calibrated quantiles"
        }
    );
    Ok(())
}
