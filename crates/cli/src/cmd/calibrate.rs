//! `cpnav calibrate`: tracks + a predictor (or a predictions CSV) -> a scores file.

use super::print_json;
use crate::error::CliError;
use cpnav_predict::{
    ExternalPredictions, FrameSelection, PredictError, PredictionSource, PredictorName, Tracks,
    calibration_scores,
};
use std::path::PathBuf;

/// Arguments of `cpnav calibrate`.
#[derive(Debug, clap::Args)]
#[command(group(clap::ArgGroup::new("source").required(true).args(["predictor", "predictions"])))]
pub struct Args {
    /// ETH/UCY tracks file (whitespace separated `frame ped x y`).
    #[arg(long)]
    tracks: PathBuf,
    /// Predictor: `cv`, `linear`, `lstm` (the shipped model trained without the tracks file's
    /// scene) or `lstm:MODEL` (a safetensors file).
    #[arg(long)]
    predictor: Option<String>,
    /// Predictions CSV `frame,ped,horizon,x,y` (the Trajectron++ format) instead of a predictor.
    #[arg(long)]
    predictions: Option<PathBuf>,
    /// Observed positions per pedestrian fed to the predictor.
    #[arg(long, default_value_t = 8)]
    observe: usize,
    /// Horizons K (columns h1..hK).
    #[arg(long, default_value_t = 12)]
    horizon: usize,
    /// First frame id (inclusive).
    #[arg(long, allow_hyphen_values = true)]
    frame_start: Option<i64>,
    /// Last frame id (inclusive).
    #[arg(long, allow_hyphen_values = true)]
    frame_end: Option<i64>,
    /// Keep every S-th qualifying frame.
    #[arg(long, default_value_t = 1)]
    frame_stride: usize,
    /// Frame-id step between consecutive positions (10 in ETH/UCY).
    #[arg(long, default_value_t = cpnav_predict::FRAME_STEP)]
    frame_step: i64,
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

/// Maps a library error: bad input (exit 2) or another failure (exit 1).
pub(crate) fn predict_error(e: PredictError) -> CliError {
    if e.is_input() {
        CliError::input(e)
    } else {
        CliError::Other(e.into())
    }
}

/// Runs the command.
pub fn run(args: Args) -> Result<(), CliError> {
    if args.observe == 0 {
        return Err(CliError::input("--observe must be >= 1"));
    }
    if args.frame_step <= 0 {
        return Err(CliError::input("--frame-step must be >= 1"));
    }
    let tracks = Tracks::read(&args.tracks).map_err(predict_error)?;
    let selection = FrameSelection {
        start: args.frame_start,
        end: args.frame_end,
        stride: args.frame_stride,
    };
    let external;
    let model;
    let source = match (&args.predictor, &args.predictions) {
        (Some(name), _) => {
            let name: PredictorName = name.parse().map_err(predict_error)?;
            model = name.build(&args.tracks).map_err(predict_error)?;
            PredictionSource::Model {
                predictor: model.as_ref(),
                observe: args.observe,
            }
        }
        (None, Some(csv)) => {
            external = ExternalPredictions::read(csv).map_err(predict_error)?;
            PredictionSource::External(&external)
        }
        (None, None) => return Err(CliError::input("give --predictor or --predictions")),
    };
    let cal = calibration_scores(&tracks, source, args.horizon, args.frame_step, selection)
        .map_err(|e| match e {
            PredictError::BadInput(m) => {
                CliError::input(format!("--predictor on {}: {m}", args.tracks.display()))
            }
            other => predict_error(other),
        })?;
    let table = cal.table().map_err(|e| {
        CliError::input(format!(
            "{}: {e} (frames {:?}..{:?}, --observe {}, --horizon {})",
            args.tracks.display(),
            args.frame_start,
            args.frame_end,
            args.observe,
            args.horizon
        ))
    })?;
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
    println!(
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
