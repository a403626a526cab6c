//! `cpnav calibrate`: tracks + a predictor (or a predictions CSV) -> a scores file.

use super::source::SourceArgs;
use super::{outln, print_json};
use crate::error::CliError;
use std::path::{Path, PathBuf};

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
    // the model of `lstm:MODEL` is an input too
    let model =
        args.source.predictor.as_deref().and_then(|name| {
            match super::source::predictor_name(name) {
                Ok(cpnav_predict::PredictorName::Lstm(Some(path))) => Some(path),
                _ => None,
            }
        });
    let inputs = [
        Some(args.source.tracks.as_path()),
        args.source.predictions.as_deref(),
        model.as_deref(),
    ];
    if inputs
        .into_iter()
        .flatten()
        .any(|i| same_file(&args.out, i))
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

/// Whether two paths name one existing file: the same device and inode on Unix, so a hard
/// link or a symbolic one is caught as well as a second spelling of the path.
fn same_file(a: &Path, b: &Path) -> bool {
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        match (std::fs::metadata(a), std::fs::metadata(b)) {
            (Ok(x), Ok(y)) => x.dev() == y.dev() && x.ino() == y.ino(),
            _ => false,
        }
    }
    #[cfg(not(unix))]
    match (a.canonicalize(), b.canonicalize()) {
        (Ok(x), Ok(y)) => x == y,
        _ => false,
    }
}
