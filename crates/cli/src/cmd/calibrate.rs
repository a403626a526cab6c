//! `cpnav calibrate`: tracks + a predictor (or a predictions CSV) -> a scores file.

use super::source::SourceArgs;
use super::{outln, print_json};
use crate::error::CliError;
use std::path::PathBuf;

/// Arguments of `cpnav calibrate`.
#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(flatten)]
    source: SourceArgs,
    /// The scores file to write.
    #[arg(long)]
    out: PathBuf,
    /// Print one JSON object instead of a summary.
    #[arg(long)]
    json: bool,
}

#[derive(serde::Serialize)]
struct Output {
    samples: usize,
    horizon: usize,
    frames: [i64; 2],
    pedestrians: usize,
}

/// Runs the command.
pub fn run(args: Args) -> Result<(), CliError> {
    let same = |a: &std::path::Path, b: &std::path::Path| match (a.canonicalize(), b.canonicalize())
    {
        (Ok(x), Ok(y)) => x == y,
        _ => false,
    };
    if same(&args.out, &args.source.tracks)
        || args
            .source
            .predictions
            .as_deref()
            .is_some_and(|p| same(&args.out, p))
    {
        return Err(CliError::input(format!(
            "--out {} is an input file; it would be overwritten",
            args.out.display()
        )));
    }
    let cal = args.source.samples()?;
    let table = cal.table()?;
    table.write_csv_file(&args.out)?;
    let out = Output {
        samples: table.samples(),
        horizon: table.horizons(),
        frames: [cal.frames[0], cal.frames[cal.frames.len() - 1]],
        pedestrians: cal.pedestrians.iter().sum(),
    };
    if args.json {
        return print_json(&out);
    }
    outln!(
        "{} samples (frames {}..={}, {} pedestrian futures), {} horizons -> {}",
        out.samples,
        out.frames[0],
        out.frames[1],
        out.pedestrians,
        out.horizon,
        args.out.display()
    );
    Ok(())
}
