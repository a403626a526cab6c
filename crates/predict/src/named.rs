//! Predictors by name, as the command line spells them: `cv`, `linear`, `lstm[:MODEL]`.

use crate::error::{PredictError, Result};
use crate::lstm::LstmPredictor;
use crate::predictor::{ConstantVelocity, LinearFit, Predictor};
use crate::scene::Scene;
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
                    "unknown predictor {s:?}: expected cv, linear, lstm or lstm:MODEL"
                ))),
            },
        }
    }
}

impl PredictorName {
    /// The scene whose shipped model plain `lstm` uses for a tracks file: the scene whose test
    /// data the tracks file is (`biwi_eth.txt` -> the model trained without ETH), so the model
    /// never saw the data. `None` for the other predictors and for `lstm:MODEL`.
    ///
    /// # Errors
    /// [`PredictError::Options`] for plain `lstm` when the tracks file is none of the five
    /// scenes' files.
    pub fn shipped_scene(&self, tracks: &Path) -> Result<Option<Scene>> {
        match self {
            PredictorName::Lstm(None) => Scene::of_tracks_file(tracks).map(Some).ok_or_else(|| {
                PredictError::Options(format!(
                    "lstm: {} is not one of the five scenes' files \
                     (biwi_eth, biwi_hotel, students001/003, crowds_zara01/02); name a model with lstm:MODEL",
                    tracks.display()
                ))
            }),
            _ => Ok(None),
        }
    }

    /// Builds the predictor for a tracks file: plain `lstm` is the shipped model of
    /// [`PredictorName::shipped_scene`] (compiled in), `lstm:MODEL` loads the file.
    ///
    /// # Errors
    /// As [`PredictorName::shipped_scene`]; a model file that cannot be loaded.
    pub fn build(&self, tracks: &Path) -> Result<Box<dyn Predictor>> {
        match self {
            PredictorName::ConstantVelocity => Ok(Box::new(ConstantVelocity)),
            PredictorName::Linear => Ok(Box::new(LinearFit)),
            PredictorName::Lstm(Some(path)) => Ok(Box::new(LstmPredictor::load(path)?)),
            PredictorName::Lstm(None) => {
                let scene = self.shipped_scene(tracks)?.unwrap_or(Scene::Eth);
                Ok(Box::new(LstmPredictor::shipped(scene)))
            }
        }
    }

    /// Builds the predictor for a scene directly: plain `lstm` is the model trained without
    /// `scene`.
    ///
    /// # Errors
    /// A model file that cannot be loaded.
    pub fn build_for_scene(&self, scene: Scene) -> Result<Box<dyn Predictor>> {
        match self {
            PredictorName::Lstm(None) => Ok(Box::new(LstmPredictor::shipped(scene))),
            other => other.build(Path::new(scene.test_files()[0])),
        }
    }
}
