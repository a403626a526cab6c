//! # cpnav-predict
//!
//! Real pedestrian data and trajectory predictors for the conformal calibration of Liang et al.,
//! *Time-aware Motion Planning in Dynamic Environments with Conformal Prediction* (L4DC 2026),
//! Sec. 2.1: the planner needs calibration scores
//!
//! ```text
//! R_j(t) = max_i | pred_i(t) - true_i(t) |      t = 1..K
//! ```
//!
//! of a trajectory predictor on held-out data. The paper uses a Seq2Seq LSTM on pedestrian
//! data; this crate provides the data, the predictors and the score pipeline:
//!
//! 1. **Data** ([`Tracks`], [`ExternalPredictions`], [`TrajNet`]): ETH/UCY 4-column tracks
//!    (2.5 Hz, frame ids step 10), Trajectron++ prediction CSVs, TrajNet++ ndjson, with errors
//!    that name the line. [`Scene`] names the five scenes and their leave-one-scene-out splits.
//! 2. **Samples** ([`samples`]): at each frame, each pedestrian with 8 observed and 12 future
//!    positions.
//! 3. **Predictors** ([`Predictor`], any closure is one): [`ConstantVelocity`], [`LinearFit`]
//!    (least squares), the Seq2Seq LSTM [`lstm::LstmPredictor`] (inference on faer, one batch
//!    per frame; the five shipped leave-one-scene-out models are compiled in; training with
//!    burn behind the `train` feature), and external predictions.
//! 4. **Scores and checks** ([`calibration_scores`], [`coverage`], [`evaluate`]): one score row
//!    per frame (max over that frame's pedestrians), per-horizon split-CP coverage, ADE/FDE.
//!
//! ## Example
//! ```
//! use cpnav_conformal::Miscoverage;
//! use cpnav_predict::{ConstantVelocity, FrameSelection, PredictionSource, Tracks, calibration_scores, coverage};
//! // two pedestrians walking straight lines; one of them turns at frame 150
//! let mut text = String::new();
//! for k in 0..30 {
//!     text += &format!("{} 1 {} 0\n", 10 * k, 0.4 * k as f64);
//!     let y = if k < 15 { 0.0 } else { 0.3 * (k - 15) as f64 };
//!     text += &format!("{} 2 5 {}\n", 10 * k, y);
//! }
//! let tracks = Tracks::from_reader(text.as_bytes(), "toy")?;
//! let source = PredictionSource::Model { predictor: &ConstantVelocity, observe: 8 };
//! let cal = calibration_scores(&tracks, source, 12, 10, FrameSelection::default())?;
//! assert_eq!(cal.frames.first(), Some(&70)); // 8 observed: frames 0..=70
//! let table = cal.table()?;
//! let c = coverage(&table, &table, Miscoverage::new(0.5)?)?;
//! assert!(c.coverage.iter().all(|&x| x >= 0.5));
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

mod error;
mod external;
pub mod lstm;
mod named;
mod pipeline;
mod predictor;
mod scene;
mod split_check;
mod tracks;
mod trajnet;

pub use error::{PredictError, Result};
pub use external::{ExternalPredictions, MAX_SLOTS_PER_ROW};
pub use named::PredictorName;
pub use pipeline::{
    Calibration, Coverage, DisplacementErrors, FrameSelection, MAX_STEPS, PredictionSource, Sample,
    SampleSpec, calibration_scores, check_steps, coverage, evaluate, frame_scores, samples,
};
pub use predictor::{
    ConstantVelocity, LinearFit, MAX_HORIZON, Predictor, check_input, check_output,
};
pub use scene::{EXTRA_TRAINING_FILES, Scene, datasets_dir, eth_ucy_dir, models_dir};
pub use split_check::{SceneCoverage, scene_coverage};
pub use tracks::{FRAME_STEP, SAMPLE_PERIOD_S, TrackRow, Tracks};
pub use trajnet::{TrajNet, TrajNetScene};

/// The code examples of the crate's README, run as doctests.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
struct ReadmeDoctests;
