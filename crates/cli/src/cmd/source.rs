//! Tracks and predictions -> calibration samples: the options and the pipeline that
//! `cpnav calibrate` and `cpnav online` share (same options, same samples).

use super::errln;
use crate::error::{CliError, predictor_error};
use cpnav_predict::{
    Calibration, ExternalPredictions, FrameSelection, PredictionSource, PredictorName, Tracks,
    calibration_scores, check_steps,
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
    /// Frame-id step S between consecutive positions (10 in ETH/UCY): horizon h is frame
    /// f + S h, in the tracks and for a predictions file's horizons alike.
    #[arg(long, default_value_t = cpnav_predict::FRAME_STEP)]
    pub frame_step: i64,
}

/// Parses `--predictor`, naming the option on error.
pub(crate) fn predictor_name(text: &str) -> Result<PredictorName, CliError> {
    text.parse::<PredictorName>()
        .map_err(|e| CliError::from(e).context("--predictor"))
}

impl SourceArgs {
    /// The calibration samples of the tracks (see `cpnav calibrate` in the interface
    /// contract), with at least one sample.
    ///
    /// # Errors
    /// Bad options or files (exit 2), a predictor failure.
    pub fn samples(&self) -> Result<Calibration, CliError> {
        // the options first: no file is read for a bad one
        check_steps(self.observe, self.horizon, self.frame_step)?;
        let tracks = Tracks::read(&self.tracks)?;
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
                    .map_err(|e| predictor_error(e, Some(name), &self.tracks))?;
                if let Some(n) = model.trained_observe().filter(|&n| n != self.observe) {
                    errln!(
                        "cpnav: warning: --observe {}: the model {name} was trained on {n} \
                         observed positions; from {} it predicts outside what it learned (the \
                         scores are still valid conformal scores of its predictions)",
                        self.observe,
                        self.observe
                    );
                }
                PredictionSource::Model {
                    predictor: model.as_ref(),
                    observe: self.observe,
                }
            }
            (None, Some(csv)) => {
                external = ExternalPredictions::read(csv)?;
                if let Some(w) = external.mismatch_warning(&tracks, csv, &self.tracks) {
                    errln!("cpnav: warning: {w}");
                }
                PredictionSource::External(&external)
            }
            (None, None) => return Err(CliError::input("give --predictor or --predictions")),
        };
        let cal = calibration_scores(&tracks, source, self.horizon, self.frame_step, selection)
            .map_err(|e| predictor_error(e, self.predictor.as_deref(), &self.tracks))?;
        if cal.rows.is_empty() {
            let predictions = self
                .predictions
                .as_ref()
                .map(|p| format!(" with --predictions {}", p.display()))
                .unwrap_or_default();
            let range = |f: Option<i64>| f.map_or_else(|| "-".to_string(), |f| f.to_string());
            return Err(CliError::input(format!(
                "{}{predictions}: no frame in the range has a pedestrian with a prediction and \
                 a true position at every horizon (frames {}..{}, --observe {}, --horizon {})",
                self.tracks.display(),
                range(self.frame_start),
                range(self.frame_end),
                self.observe,
                self.horizon
            )));
        }
        Ok(cal)
    }
}
