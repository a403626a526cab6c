//! From tracks to samples, scores, coverage and displacement errors.
//!
//! **Samples.** At frame `f`, a pedestrian with positions at `f - 10 (n-1), ..., f` (observed)
//! and `f + 10, ..., f + 10 K` (future) is one [`Sample`].
//!
//! **Calibration scores** (paper Sec. 2.1, `docs/interfaces.md` `cpnav calibrate`). One
//! calibration sample per qualifying frame `f`; its pedestrians are those present at `f` with a
//! prediction and a true position at every horizon `1..=K`, and
//! ```text
//! R_f(h) = max_i | pred_i(f + 10 h) - true_i(f + 10 h) |
//! ```
//! Frames with no such pedestrian are skipped; of the qualifying frames in `[A, B]` every
//! `S`-th (the 1st, the `S+1`-th, ...) is kept.
//!
//! **Coverage.** The fraction of test samples with `R(h) <= q_h`, `q_h` the split-conformal
//! quantile of the calibration scores.
//!
//! **ADE / FDE.** Mean Euclidean error over all `K` horizons, and at horizon `K`, in metres.

use crate::error::{PredictError, Result};
use crate::external::ExternalPredictions;
use crate::predictor::{Predictor, check_output};
use crate::tracks::{FRAME_STEP, Tracks};
use cpnav_conformal::{
    CalibratedScores, Miscoverage, Point2, Quantile, ScoreTable, nonconformity_score,
};

/// How many positions are observed and predicted, and the frame-id step between them.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SampleSpec {
    /// Observed positions (8: 3.2 s).
    pub observe: usize,
    /// Predicted positions (12: 4.8 s).
    pub horizon: usize,
    /// Frame-id step between consecutive positions (10).
    pub frame_step: i64,
}

/// The most positions a sample may observe or predict (`docs/limits.md`): 10,000 steps are
/// 67 minutes of ETH/UCY data at 2.5 Hz, past any track in the bundled data.
pub const MAX_STEPS: usize = 10_000;

/// Checks `observe` and `horizon` against `1..=MAX_STEPS` and `frame_step >= 1`.
///
/// # Errors
/// [`PredictError::Parameter`] naming `observe`, `horizon` or `frame_step`.
pub fn check_steps(observe: usize, horizon: usize, frame_step: i64) -> Result<()> {
    for (name, v) in [("observe", observe), ("horizon", horizon)] {
        if !(1..=MAX_STEPS).contains(&v) {
            return Err(PredictError::parameter(
                name,
                v,
                format!("must be in 1..={MAX_STEPS} (see docs/limits.md)"),
            ));
        }
    }
    if frame_step < 1 {
        return Err(PredictError::parameter(
            "frame_step",
            frame_step,
            "must be >= 1",
        ));
    }
    Ok(())
}

impl SampleSpec {
    /// Checks the spec, see [`check_steps`].
    ///
    /// # Errors
    /// [`PredictError::Parameter`] naming the field at fault.
    pub fn validate(&self) -> Result<()> {
        check_steps(self.observe, self.horizon, self.frame_step)
    }
}

impl Default for SampleSpec {
    fn default() -> Self {
        SampleSpec {
            observe: 8,
            horizon: 12,
            frame_step: FRAME_STEP,
        }
    }
}

/// One pedestrian at one frame with its observed history and true future.
#[derive(Debug, Clone, PartialEq)]
pub struct Sample {
    /// The present frame id.
    pub frame: i64,
    /// The pedestrian.
    pub ped: i64,
    /// Observed positions, oldest first, the last at `frame`.
    pub observed: Vec<Point2>,
    /// True positions at horizons `1..=K`.
    pub future: Vec<Point2>,
}

/// Every sample of `tracks`: at each frame, each pedestrian with a full history and future.
///
/// # Example
/// ```
/// use cpnav_predict::{SampleSpec, Tracks, samples};
/// let text: String = (0..5).map(|k| format!("{} 1 {} 0\n", 10 * k, k)).collect();
/// let t = Tracks::from_reader(text.as_bytes(), "mem")?;
/// let spec = SampleSpec { observe: 2, horizon: 2, frame_step: 10 };
/// let s = samples(&t, spec)?;
/// assert_eq!(s.iter().map(|s| s.frame).collect::<Vec<_>>(), vec![10, 20]);
/// assert_eq!(s[0].future, vec![[2.0, 0.0], [3.0, 0.0]]);
/// # Ok::<(), cpnav_predict::PredictError>(())
/// ```
///
/// # Errors
/// As [`SampleSpec::validate`]: no observed position, a horizon of 0 or above the cap, a
/// frame step that is not positive (a step of 0 made every history one point repeated).
pub fn samples(tracks: &Tracks, spec: SampleSpec) -> Result<Vec<Sample>> {
    spec.validate()?;
    let mut out = Vec::new();
    for frame in tracks.frames() {
        for &(ped, _) in tracks.pedestrians_at(frame) {
            if let (Some(observed), Some(future)) = (
                tracks.history(ped, frame, spec.observe, spec.frame_step),
                tracks.future(ped, frame, spec.horizon, spec.frame_step),
            ) {
                out.push(Sample {
                    frame,
                    ped,
                    observed,
                    future,
                });
            }
        }
    }
    Ok(out)
}

/// Where the predictions of a calibration come from.
#[derive(Clone, Copy)]
pub enum PredictionSource<'a> {
    /// A predictor fed each pedestrian's last `observe` positions; a pedestrian without that
    /// history has no prediction.
    Model {
        /// The predictor.
        predictor: &'a dyn Predictor,
        /// Observed positions per pedestrian.
        observe: usize,
    },
    /// Predictions read from a CSV.
    External(&'a ExternalPredictions),
}

impl PredictionSource<'_> {
    /// The observed positions per pedestrian (1 for a predictions file: the current one).
    fn observe(&self) -> usize {
        match self {
            PredictionSource::Model { observe, .. } => *observe,
            PredictionSource::External(_) => 1,
        }
    }
}

/// Which frames a calibration uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FrameSelection {
    /// First frame id (inclusive); `None` for the first frame.
    pub start: Option<i64>,
    /// Last frame id (inclusive); `None` for the last frame.
    pub end: Option<i64>,
    /// Keep every `stride`-th qualifying frame (>= 1).
    pub stride: usize,
}

impl Default for FrameSelection {
    fn default() -> Self {
        FrameSelection {
            start: None,
            end: None,
            stride: 1,
        }
    }
}

/// The scores of a calibration: one row per kept frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Calibration {
    /// The kept frames, ascending.
    pub frames: Vec<i64>,
    /// `rows[j][h-1] = R_{frames[j]}(h)`.
    pub rows: Vec<Vec<f64>>,
    /// Pedestrians that entered each row's max.
    pub pedestrians: Vec<usize>,
}

impl Calibration {
    /// The scores as a table (header `h1..hK` when written).
    ///
    /// # Errors
    /// [`PredictError::Options`] when there are no samples.
    pub fn table(&self) -> Result<ScoreTable> {
        if self.rows.is_empty() {
            return Err(PredictError::Options(
                "no frame in the range has a pedestrian with a prediction and a true position at every horizon".into(),
            ));
        }
        Ok(ScoreTable::from_rows(&self.rows)?)
    }
}

/// The score row `R_f(1..=K)` of one frame and how many pedestrians entered it, or `None` when
/// no pedestrian qualifies.
///
/// # Errors
/// [`check_steps`]'s (an `observe`, `horizon` or `frame_step` out of range); a predictor's
/// error.
pub fn frame_scores(
    tracks: &Tracks,
    frame: i64,
    source: PredictionSource<'_>,
    horizon: usize,
    frame_step: i64,
) -> Result<Option<(Vec<f64>, usize)>> {
    // the checks of calibration_scores, for a caller of one frame (a frame step of 0 scored
    // every prediction against the current position)
    check_steps(source.observe(), horizon, frame_step)?;
    checked_frame_scores(tracks, frame, source, horizon, frame_step)
}

/// [`frame_scores`] once [`check_steps`] has passed (once per calibration, not per frame).
fn checked_frame_scores(
    tracks: &Tracks,
    frame: i64,
    source: PredictionSource<'_>,
    horizon: usize,
    frame_step: i64,
) -> Result<Option<(Vec<f64>, usize)>> {
    let mut predicted: Vec<Vec<Point2>> = Vec::new();
    let mut truth: Vec<Vec<Point2>> = Vec::new();
    match source {
        PredictionSource::Model { predictor, observe } => {
            let mut histories = Vec::new();
            for &(ped, _) in tracks.pedestrians_at(frame) {
                if let (Some(h), Some(f)) = (
                    tracks.history(ped, frame, observe, frame_step),
                    tracks.future(ped, frame, horizon, frame_step),
                ) {
                    histories.push(h);
                    truth.push(f);
                }
            }
            if histories.is_empty() {
                return Ok(None);
            }
            predicted = predictor.predict_batch(&histories, horizon)?;
        }
        PredictionSource::External(ext) => {
            for &(ped, _) in tracks.pedestrians_at(frame) {
                if let (Some(p), Some(f)) = (
                    ext.get(frame, ped, horizon),
                    tracks.future(ped, frame, horizon, frame_step),
                ) {
                    predicted.push(p);
                    truth.push(f);
                }
            }
            if predicted.is_empty() {
                return Ok(None);
            }
        }
    }
    if predicted.len() != truth.len() {
        return Err(PredictError::BadOutput(format!(
            "{} predictions for {} pedestrians",
            predicted.len(),
            truth.len()
        )));
    }
    for p in &predicted {
        check_output(p, horizon)?;
    }
    let row = (0..horizon)
        .map(|t| {
            let pt: Vec<Point2> = predicted.iter().map(|p| p[t]).collect();
            let qt: Vec<Point2> = truth.iter().map(|q| q[t]).collect();
            nonconformity_score(&pt, &qt).map_err(|e| match e {
                // the score function knows no frame or horizon: name them here
                cpnav_conformal::ConformalError::BadScore { value, .. } => {
                    PredictError::Options(format!(
                        "frame {frame}, horizon {}: a prediction error is {value} (a prediction \
                         and a true position too far apart for their distance to be finite)",
                        t + 1
                    ))
                }
                other => other.into(),
            })
        })
        .collect::<Result<Vec<f64>>>()?;
    Ok(Some((row, truth.len())))
}

/// The calibration scores of `tracks` over the selected frames, see the module docs.
///
/// # Errors
/// [`PredictError::Parameter`] for `selection.stride == 0`, a `horizon` or a model's
/// `observe` outside `1..=MAX_STEPS`, `frame_step < 1`, or `selection.start > selection.end`;
/// a predictor's error.
pub fn calibration_scores(
    tracks: &Tracks,
    source: PredictionSource<'_>,
    horizon: usize,
    frame_step: i64,
    selection: FrameSelection,
) -> Result<Calibration> {
    if selection.stride == 0 {
        return Err(PredictError::parameter(
            "selection.stride",
            0,
            "must be >= 1",
        ));
    }
    check_steps(source.observe(), horizon, frame_step)?;
    if let (Some(a), Some(b)) = (selection.start, selection.end)
        && a > b
    {
        return Err(PredictError::parameter(
            "selection.start",
            a,
            format!("is after selection.end = {b}"),
        ));
    }
    let start = selection.start.unwrap_or(i64::MIN);
    let end = selection.end.unwrap_or(i64::MAX);
    let mut out = Calibration {
        frames: Vec::new(),
        rows: Vec::new(),
        pedestrians: Vec::new(),
    };
    let mut qualifying = 0usize;
    let frames: Vec<i64> = tracks
        .frames()
        .filter(|f| (start..=end).contains(f))
        .collect();
    for frame in frames {
        if let Some((row, peds)) = checked_frame_scores(tracks, frame, source, horizon, frame_step)?
        {
            if qualifying.is_multiple_of(selection.stride) {
                out.frames.push(frame);
                out.rows.push(row);
                out.pedestrians.push(peds);
            }
            qualifying += 1;
        }
    }
    Ok(out)
}

/// Per-horizon empirical coverage of calibration quantiles on test scores.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Coverage {
    /// Calibration samples `n`.
    pub n_calibration: usize,
    /// Test samples `m`.
    pub n_test: usize,
    /// The split-conformal quantiles `q_1..q_K` (`null` when infinite).
    pub quantiles: Vec<Quantile>,
    /// `coverage[h-1] = #{test j : R_j(h) <= q_h} / m`.
    pub coverage: Vec<f64>,
}

/// Quantiles of `calibration` at `miscoverage` and their coverage on `test`.
///
/// # Errors
/// [`PredictError::Options`] if the tables have different numbers of horizons.
///
/// # Example
/// ```
/// use cpnav_conformal::{Miscoverage, ScoreTable};
/// use cpnav_predict::coverage;
/// let cal = ScoreTable::from_rows(&(1..=9).map(|j| [j as f64]).collect::<Vec<_>>())?;
/// let test = ScoreTable::from_rows(&[[1.0], [8.5], [9.5], [20.0]])?;
/// let c = coverage(&cal, &test, Miscoverage::new(0.2)?)?; // q = 8th smallest = 8
/// assert_eq!(c.coverage, vec![0.25]);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub fn coverage(
    calibration: &ScoreTable,
    test: &ScoreTable,
    miscoverage: Miscoverage,
) -> Result<Coverage> {
    if calibration.horizons() != test.horizons() {
        return Err(PredictError::Options(format!(
            "calibration has {} horizons, test has {}",
            calibration.horizons(),
            test.horizons()
        )));
    }
    let quantiles = CalibratedScores::new(calibration).quantiles(miscoverage);
    let m = test.samples();
    let coverage = quantiles
        .iter()
        .enumerate()
        .map(|(t, q)| test.rows().filter(|r| q.covers(r[t])).count() as f64 / m as f64)
        .collect();
    Ok(Coverage {
        n_calibration: calibration.samples(),
        n_test: m,
        quantiles,
        coverage,
    })
}

/// Average and final displacement errors of a predictor on samples.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct DisplacementErrors {
    /// Number of samples.
    pub samples: usize,
    /// Mean over samples and horizons of the Euclidean error (m).
    pub ade: f64,
    /// Mean over samples of the error at the last horizon (m).
    pub fde: f64,
    /// Mean error at each horizon `1..=K` (m).
    pub per_horizon: Vec<f64>,
}

/// ADE/FDE of `predictor` on `samples` (predicted in batches of 512).
///
/// # Errors
/// [`PredictError::Options`] for no samples or samples of different horizons; a predictor's
/// error; [`PredictError::BadOutput`] for a batch of predictions of another length, or a
/// prediction that is not `K` finite positions.
pub fn evaluate(samples: &[Sample], predictor: &dyn Predictor) -> Result<DisplacementErrors> {
    let k = samples
        .first()
        .map(|s| s.future.len())
        .ok_or_else(|| PredictError::Options("no samples to evaluate".into()))?;
    if k == 0 || samples.iter().any(|s| s.future.len() != k) {
        return Err(PredictError::Options(
            "samples have different horizons".into(),
        ));
    }
    // sums that cannot overflow: errors near f64::MAX gave a mean of inf and an ADE of null
    let mut sums = vec![cpnav_conformal::FiniteSum::default(); k];
    for (c, chunk) in samples.chunks(512).enumerate() {
        let obs: Vec<Vec<Point2>> = chunk.iter().map(|s| s.observed.clone()).collect();
        let pred = predictor.predict_batch(&obs, k)?;
        // a short batch would be averaged over samples it never predicted
        if pred.len() != chunk.len() {
            return Err(PredictError::BadOutput(format!(
                "{} predictions for {} samples",
                pred.len(),
                chunk.len()
            )));
        }
        for (j, (s, p)) in chunk.iter().zip(&pred).enumerate() {
            check_output(p, k)?;
            for (t, (a, b)) in p.iter().zip(&s.future).enumerate() {
                let e = (a[0] - b[0]).hypot(a[1] - b[1]);
                if !e.is_finite() {
                    return Err(PredictError::Options(format!(
                        "sample {}, horizon {}: the displacement error is {e} (a prediction and \
                         a position too far apart for their distance to be finite)",
                        c * 512 + j,
                        t + 1
                    )));
                }
                sums[t].add(e);
            }
        }
    }
    let n = samples.len();
    let per_horizon: Vec<f64> = sums.iter().map(|s| s.mean(n).unwrap_or(0.0)).collect();
    let mut ade = cpnav_conformal::FiniteSum::default();
    per_horizon.iter().for_each(|&e| ade.add(e));
    Ok(DisplacementErrors {
        samples: n,
        ade: ade.mean(k).unwrap_or(0.0),
        fde: per_horizon[k - 1],
        per_horizon,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::predictor::ConstantVelocity;

    /// ped 1 walks along x from frame 0 to 200; ped 2 stands at frames 50..=150 (odd ids).
    fn toy() -> Tracks {
        let mut s = String::new();
        for k in 0..=20 {
            s += &format!("{} 1 {} 0\n", 10 * k, 0.5 * k as f64);
        }
        for k in 5..=15 {
            s += &format!("{} 2 3 3\n", 10 * k);
        }
        Tracks::from_reader(s.as_bytes(), "toy").unwrap()
    }

    #[test]
    fn one_frame_s_scores_check_their_steps_as_the_whole_calibration_does() {
        let t = toy();
        let src = PredictionSource::Model {
            predictor: &ConstantVelocity,
            observe: 2,
        };
        // a frame step of 0 scored every prediction against the current position
        let e = frame_scores(&t, 100, src, 2, 0).unwrap_err();
        assert!(e.to_string().contains("frame_step"), "{e}");
        assert!(frame_scores(&t, 100, src, 0, 10).is_err());
        assert!(frame_scores(&t, 100, src, 2, 10).unwrap().is_some());
    }

    #[test]
    fn calibration_takes_max_over_pedestrians_and_skips_frames() {
        let t = toy();
        // predictor that is 1 m off in y for everyone
        let off = |obs: &[Point2], k: usize| {
            let l = obs[obs.len() - 1];
            vec![[l[0], l[1] + 1.0]; k]
        };
        let src = PredictionSource::Model {
            predictor: &off,
            observe: 2,
        };
        let c = calibration_scores(&t, src, 2, 10, FrameSelection::default()).unwrap();
        // ped 1 qualifies at frames 10..=180
        assert_eq!(c.frames.first(), Some(&10));
        assert_eq!(c.frames.last(), Some(&180));
        assert_eq!(c.frames.len(), 18);
        // at frame 100 both qualify: ped 1 errs hypot(0.5 h, 1), ped 2 errs 1
        let j = c.frames.iter().position(|&f| f == 100).unwrap();
        assert_eq!(c.pedestrians[j], 2);
        assert!((c.rows[j][1] - 1.0f64.hypot(1.0)).abs() < 1e-12);
        // stride and range
        let sel = FrameSelection {
            start: Some(35),
            end: Some(100),
            stride: 3,
        };
        let c = calibration_scores(&t, src, 2, 10, sel).unwrap();
        assert_eq!(c.frames, vec![40, 70, 100]);
        assert!(calibration_scores(&t, src, 2, 10, FrameSelection { stride: 0, ..sel }).is_err());
        let empty = FrameSelection {
            start: Some(500),
            end: None,
            stride: 1,
        };
        assert!(
            calibration_scores(&t, src, 2, 10, empty)
                .unwrap()
                .table()
                .is_err()
        );
    }

    #[test]
    fn external_predictions_join_on_frame_and_ped() {
        let t = toy();
        let csv = "frame,ped,horizon,x,y\n100,1,1,5.5,0\n100,1,2,6.0,2\n100,2,1,3,3\n";
        let ext = ExternalPredictions::from_reader(csv.as_bytes(), "p").unwrap();
        let c = calibration_scores(
            &t,
            PredictionSource::External(&ext),
            2,
            10,
            FrameSelection::default(),
        )
        .unwrap();
        // only ped 1 at frame 100 has both horizons
        assert_eq!(c.frames, vec![100]);
        assert_eq!(c.rows, vec![vec![0.0, 2.0]]);
    }

    #[test]
    fn evaluate_cv_on_a_straight_walk_is_exact() {
        let s = samples(
            &toy(),
            SampleSpec {
                observe: 8,
                horizon: 12,
                frame_step: 10,
            },
        )
        .unwrap();
        assert_eq!(s.len(), 21 - 19);
        // a spec the histories cannot be read with is an error, not repeated points
        let bad = SampleSpec {
            observe: 8,
            horizon: 12,
            frame_step: 0,
        };
        assert!(samples(&toy(), bad).is_err());
        let e = evaluate(&s, &ConstantVelocity).unwrap();
        assert!(e.ade < 1e-12 && e.fde < 1e-12);
        assert!(evaluate(&[], &ConstantVelocity).is_err());
    }

    #[test]
    fn coverage_rejects_mismatched_horizons() {
        let a = ScoreTable::from_rows(&[[1.0, 2.0]]).unwrap();
        let b = ScoreTable::from_rows(&[[1.0]]).unwrap();
        assert!(coverage(&a, &b, Miscoverage::new(0.1).unwrap()).is_err());
        let c = coverage(&a, &a, Miscoverage::new(0.1).unwrap()).unwrap();
        assert_eq!(c.quantiles, vec![Quantile::Infinite; 2]);
        assert_eq!(c.coverage, vec![1.0, 1.0]);
    }
}
