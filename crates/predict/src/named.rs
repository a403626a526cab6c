//! Predictors by name, as the command line spells them: `cv`, `linear`, `lstm[:MODEL]`.

use crate::error::{PredictError, Result};
use crate::predictor::{ConstantVelocity, LinearFit, Predictor};
use crate::scene::{Scene, models_dir};
use std::path::{Path, PathBuf};

/// A predictor named on the command line.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum PredictorName {
    /// `cv`: [`ConstantVelocity`].
    ConstantVelocity,
    /// `linear`: [`LinearFit`].
    Linear,
    /// `lstm` (the shipped model whose held-out scene is the tracks file's) or `lstm:MODEL`.
    Lstm(Option<PathBuf>),
}

impl std::str::FromStr for PredictorName {
    type Err = PredictError;

    /// # Example
    /// ```
    /// use cpnav_predict::PredictorName;
    /// assert_eq!("cv".parse::<PredictorName>()?, PredictorName::ConstantVelocity);
    /// assert_eq!("lstm:m.safetensors".parse::<PredictorName>()?, PredictorName::Lstm(Some("m.safetensors".into())));
    /// assert!("kalman".parse::<PredictorName>().is_err());
    /// # Ok::<(), cpnav_predict::PredictError>(())
    /// ```
    fn from_str(s: &str) -> Result<Self> {
        match s {
            "cv" => Ok(PredictorName::ConstantVelocity),
            "linear" => Ok(PredictorName::Linear),
            "lstm" => Ok(PredictorName::Lstm(None)),
            _ => match s.strip_prefix("lstm:") {
                Some(p) if !p.is_empty() => Ok(PredictorName::Lstm(Some(PathBuf::from(p)))),
                _ => Err(PredictError::Options(format!(
                    "--predictor {s:?}: expected cv, linear, lstm or lstm:MODEL"
                ))),
            },
        }
    }
}

impl PredictorName {
    /// The model file `lstm` uses for a tracks file: `lstm:MODEL` names it; plain `lstm` takes
    /// `datasets/models/lstm-<scene>.safetensors` for the scene whose test data the tracks file
    /// is (`biwi_eth.txt` -> the model trained without ETH), so the model never saw the data.
    ///
    /// # Errors
    /// [`PredictError::Options`] when the tracks file is none of the five scenes' files.
    pub fn model_path(&self, tracks: &Path) -> Result<Option<PathBuf>> {
        match self {
            PredictorName::Lstm(Some(p)) => Ok(Some(p.clone())),
            PredictorName::Lstm(None) => {
                let scene = Scene::of_tracks_file(tracks).ok_or_else(|| {
                    PredictError::Options(format!(
                        "--predictor lstm: {} is not one of the five scenes' files \
                         (biwi_eth, biwi_hotel, students001/003, crowds_zara01/02); name a model with lstm:MODEL",
                        tracks.display()
                    ))
                })?;
                Ok(Some(models_dir().join(scene.model_file_name())))
            }
            _ => Ok(None),
        }
    }

    /// Builds the predictor for a tracks file.
    ///
    /// # Errors
    /// As [`PredictorName::model_path`]; a model that cannot be loaded; `lstm` in a build
    /// without the `lstm` feature.
    pub fn build(&self, tracks: &Path) -> Result<Box<dyn Predictor>> {
        match self {
            PredictorName::ConstantVelocity => Ok(Box::new(ConstantVelocity)),
            PredictorName::Linear => Ok(Box::new(LinearFit)),
            PredictorName::Lstm(_) => {
                let path = self.model_path(tracks)?.unwrap_or_default();
                load_lstm(&path)
            }
        }
    }
}

#[cfg(feature = "lstm")]
fn load_lstm(path: &Path) -> Result<Box<dyn Predictor>> {
    Ok(Box::new(crate::lstm::LstmPredictor::load(path)?))
}

#[cfg(not(feature = "lstm"))]
fn load_lstm(path: &Path) -> Result<Box<dyn Predictor>> {
    Err(PredictError::Options(format!(
        "--predictor lstm ({}): this build has no LSTM (feature `lstm` of cpnav-predict is off)",
        path.display()
    )))
}
