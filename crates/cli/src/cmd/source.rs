//! Tracks and predictions -> calibration samples: the options and the pipeline that
//! `cpnav calibrate` and `cpnav online` share (same options, same samples).

use crate::error::CliError;
use cpnav_predict::{
    Calibration, ExternalPredictions, FrameSelection, PredictError, PredictionSource,
    PredictorName, Tracks, calibration_scores,
};
use std::path::PathBuf;

/// Where the samples come from.
#[derive(Debug, clap::Args)]
#[command(group(clap::ArgGroup::new("source").required(true).args(["predictor", "predictions"])))]
pub struct SourceArgs {
    /// ETH/UCY tracks file (whitespace separated `frame ped x y`).
    #[arg(long)]
    pub tracks: PathBuf,
    /// Predictor: `cv`, `linear`, `lstm` (the shipped model trained without the tracks file's
    /// scene) or `lstm:MODEL` (a safetensors file).
    #[arg(long)]
    pub predictor: Option<String>,
    /// Predictions CSV `frame,ped,horizon,x,y` (the Trajectron++ format) instead of a predictor.
    #[arg(long)]
    pub predictions: Option<PathBuf>,
    /// Observed positions per pedestrian fed to the predictor.
    #[arg(long, default_value_t = 8)]
    pub observe: usize,
    /// Horizons K (columns h1..hK).
    #[arg(long, default_value_t = 12)]
    pub horizon: usize,
    /// First frame id (inclusive).
    #[arg(long, allow_hyphen_values = true)]
    pub frame_start: Option<i64>,
    /// Last frame id (inclusive).
    #[arg(long, allow_hyphen_values = true)]
    pub frame_end: Option<i64>,
    /// Keep every S-th qualifying frame.
    #[arg(long, default_value_t = 1)]
    pub frame_stride: usize,
    /// Frame-id step between consecutive positions (10 in ETH/UCY).
    #[arg(long, default_value_t = cpnav_predict::FRAME_STEP)]
    pub frame_step: i64,
}

/// Maps a library error: bad input (exit 2) or another failure (exit 1).
pub(crate) fn predict_error(e: PredictError) -> CliError {
    if e.is_input() {
        CliError::input(e)
    } else {
        CliError::Other(e.into())
    }
}

/// Parses `--predictor`, naming the option on error.
pub(crate) fn predictor_name(text: &str) -> Result<PredictorName, CliError> {
    text.parse()
        .map_err(|e| CliError::input(format!("--predictor: {e}")))
}

impl SourceArgs {
    /// The calibration samples of the tracks (see `cpnav calibrate` in docs/interfaces.md),
    /// with at least one sample.
    ///
    /// # Errors
    /// Bad options or files (exit 2), a predictor failure.
    pub fn samples(&self) -> Result<Calibration, CliError> {
        if self.observe == 0 {
            return Err(CliError::input("--observe must be >= 1"));
        }
        if self.horizon == 0 || self.horizon > 10_000 {
            return Err(CliError::input("--horizon must be in 1..=10000"));
        }
        if self.frame_step <= 0 {
            return Err(CliError::input("--frame-step must be >= 1"));
        }
        let tracks = Tracks::read(&self.tracks).map_err(predict_error)?;
        let selection = FrameSelection {
            start: self.frame_start,
            end: self.frame_end,
            stride: self.frame_stride,
        };
        let external;
        let model;
        let source = match (&self.predictor, &self.predictions) {
            (Some(name), _) => {
                model = predictor_name(name)?
                    .build(&self.tracks)
                    .map_err(|e| match e {
                        PredictError::Options(m) => CliError::input(format!("--predictor {m}")),
                        other => predict_error(other),
                    })?;
                PredictionSource::Model {
                    predictor: model.as_ref(),
                    observe: self.observe,
                }
            }
            (None, Some(csv)) => {
                external = ExternalPredictions::read(csv).map_err(predict_error)?;
                PredictionSource::External(&external)
            }
            (None, None) => return Err(CliError::input("give --predictor or --predictions")),
        };
        let cal = calibration_scores(&tracks, source, self.horizon, self.frame_step, selection)
            .map_err(|e| match e {
                PredictError::BadInput(m) | PredictError::BadOutput(m) => CliError::input(format!(
                    "--predictor {} on {}: {m}",
                    self.predictor.as_deref().unwrap_or("(predictions file)"),
                    self.tracks.display()
                )),
                other => predict_error(other),
            })?;
        if cal.rows.is_empty() {
            return Err(CliError::input(format!(
                "{}: no frame in the range has a pedestrian with a prediction and a true \
                 position at every horizon (frames {:?}..{:?}, --observe {}, --horizon {})",
                self.tracks.display(),
                self.frame_start,
                self.frame_end,
                self.observe,
                self.horizon
            )));
        }
        Ok(cal)
    }
}
