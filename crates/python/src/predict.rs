//! Trajectory predictors and the ETH/UCY calibration pipeline (`cpnav-predict`).

use crate::arrays;
use crate::errors;
use cpnav_predict::lstm::LstmPredictor;
use cpnav_predict::{
    ConstantVelocity, ExternalPredictions, FrameSelection, LinearFit, PredictError,
    PredictionSource, Predictor, PredictorName, Scene, Tracks, calibration_scores,
};
use numpy::IntoPyArray;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};
use std::path::{Path, PathBuf};

/// A built predictor (all of them are plain data, so the Python object can be shared).
#[derive(Debug, Clone)]
enum Model {
    ConstantVelocity,
    Linear,
    Lstm(Box<LstmPredictor>),
}

impl Model {
    fn as_predictor(&self) -> &dyn Predictor {
        match self {
            Model::ConstantVelocity => &ConstantVelocity,
            Model::Linear => &LinearFit,
            Model::Lstm(m) => m.as_ref(),
        }
    }
}

pub(crate) fn scene(name: &str) -> PyResult<Scene> {
    Scene::from_name(name).ok_or_else(|| {
        errors::input(format!(
            "scene {name:?}: expected eth, hotel, univ, zara1 or zara2"
        ))
    })
}

pub(crate) fn predictor_name(text: &str) -> PyResult<PredictorName> {
    text.parse()
        .map_err(|e: PredictError| errors::input(format!("predictor: {e}")))
}

/// A trajectory predictor: observed positions of pedestrians (one every 0.4 s, oldest first)
/// to their next positions.
///
/// Args:
///     name: ``"cv"`` (constant velocity: the last displacement, repeated), ``"linear"``
///         (a least-squares line through the observations), ``"lstm"`` (the shipped Seq2Seq
///         LSTM trained on every ETH/UCY scene but ``scene``) or ``"lstm:PATH"`` (a
///         safetensors model file).
///     scene: the held-out scene of the shipped LSTM (``eth``, ``hotel``, ``univ``,
///         ``zara1``, ``zara2``); needed for ``"lstm"``, checked but unused otherwise.
///
/// Example:
///     >>> walk = np.array([[[0.4 * t, 0.0] for t in range(8)]])   # (1, 8, 2)
///     >>> cpnav.Predictor("cv").predict(walk, horizon=2)
///     array([[[3.2, 0. ],
///             [3.6, 0. ]]])
///     >>> p = cpnav.Predictor("lstm", scene="hotel").predict(walk)
///     >>> p.shape, bool(abs(p[0, 0, 0] - 3.2) < 0.2)
///     ((1, 12, 2), True)
#[pyclass(module = "cpnav", name = "Predictor", frozen)]
#[derive(Debug, Clone)]
pub struct PyPredictor {
    model: Model,
    name: String,
    /// The held-out scene of the shipped LSTM, as given (for the repr).
    scene: Option<String>,
}

impl PyPredictor {
    /// Builds `name`; plain `lstm` is the shipped model whose held-out scene `held_out` says.
    fn build(name: &str, held_out: impl FnOnce() -> PyResult<Scene>) -> PyResult<Self> {
        let model = match predictor_name(name)? {
            PredictorName::ConstantVelocity => Model::ConstantVelocity,
            PredictorName::Linear => Model::Linear,
            PredictorName::Lstm(Some(path)) => Model::Lstm(Box::new(
                LstmPredictor::load(&path).map_err(errors::predict)?,
            )),
            PredictorName::Lstm(None) => Model::Lstm(Box::new(LstmPredictor::shipped(held_out()?))),
        };
        Ok(PyPredictor {
            model,
            name: name.to_string(),
            scene: None,
        })
    }

    /// Builds `name` with the held-out scene named by the caller.
    fn for_scene(name: &str, scene_name: Option<&str>) -> PyResult<Self> {
        // a scene is checked even where it is not used: `scene="mars"` is a slip
        if let Some(s) = scene_name {
            scene(s)?;
        }
        let mut built = Self::build(name, || {
            let held_out = scene_name.ok_or_else(|| {
                errors::input(
                    "predictor \"lstm\" needs scene= (the held-out scene of the shipped \
                     model: eth, hotel, univ, zara1 or zara2), or name a model with \
                     \"lstm:PATH\"",
                )
            })?;
            scene(held_out)
        })?;
        if matches!(built.model, Model::Lstm(_)) && name == "lstm" {
            built.scene = scene_name.map(str::to_string);
        }
        Ok(built)
    }

    /// Builds `name` for a tracks file, as the command line does: plain `lstm` is the shipped
    /// model trained without the file's scene.
    fn for_tracks(name: &str, tracks: &Path) -> PyResult<Self> {
        Self::build(name, || {
            Ok(PredictorName::Lstm(None)
                .shipped_scene(tracks)
                .map_err(|e| errors::input(format!("predictor {e}")))?
                .unwrap_or(Scene::Eth))
        })
    }

    fn run(
        &self,
        py: Python<'_>,
        observed: &[Vec<[f64; 2]>],
        horizon: usize,
    ) -> PyResult<Vec<Vec<[f64; 2]>>> {
        // the horizon's own check, which a batch of no pedestrians never reaches (a horizon
        // of 0 gave an empty array, 2^62 an InternalError from numpy's shape)
        if !(1..=cpnav_predict::MAX_HORIZON).contains(&horizon) {
            return Err(errors::input(format!(
                "horizon {horizon}: must be in 1..={}",
                cpnav_predict::MAX_HORIZON
            )));
        }
        // the output, not each of its sizes: 20,000 pedestrians at horizon 10,000 (2.5 MB in)
        // asked for 3.2 GB and aborted on allocation
        if observed.len().saturating_mul(horizon) > crate::arrays::MAX_OUTPUT_VALUES / 2 {
            return Err(errors::input(format!(
                "horizon {horizon}: {} pedestrians x {horizon} positions exceed the cap of {} \
                 predicted positions (see docs/limits.md); predict in parts",
                observed.len(),
                crate::arrays::MAX_OUTPUT_VALUES / 2
            )));
        }
        let model = &self.model;
        py.detach(|| model.as_predictor().predict_batch(observed, horizon))
            .map_err(|e| errors::input(format!("predictor {}: {e}", self.name)))
    }
}

#[pymethods]
impl PyPredictor {
    #[new]
    #[pyo3(signature = (name, *, scene = None))]
    fn new(name: &str, scene: Option<&str>) -> PyResult<Self> {
        Self::for_scene(name, scene)
    }

    /// Predicts ``horizon`` positions for every pedestrian.
    ///
    /// Args:
    ///     observed: ``(n, L, 2)`` observed positions (``L = 8`` in ETH/UCY), oldest first.
    ///     horizon: positions to predict (12 in ETH/UCY: 4.8 s).
    ///
    /// Returns:
    ///     ``(n, horizon, 2)`` float array.
    ///
    /// Raises:
    ///     InputError: a history the predictor cannot use (too short, not finite) or a zero
    ///         horizon.
    #[pyo3(signature = (observed, horizon = 12))]
    fn predict<'py>(
        &self,
        py: Python<'py>,
        observed: &Bound<'py, PyAny>,
        #[pyo3(from_py_with = crate::args::horizon)] horizon: usize,
    ) -> PyResult<Bound<'py, PyAny>> {
        let observed = arrays::point_lists(observed, "observed")?;
        let predicted = self.run(py, &observed, horizon)?;
        arrays::to_points(py, &predicted, horizon)
    }

    /// The name it was built from.
    #[getter]
    fn name(&self) -> &str {
        &self.name
    }

    /// Pickling (``pickle``, ``copy``, ``multiprocessing``): rebuilt from its name and scene,
    /// so an ``lstm:PATH`` model is loaded again from ``PATH`` (made absolute, so that a
    /// worker in another folder finds it).
    fn __getnewargs_ex__<'py>(
        &self,
        py: Python<'py>,
    ) -> PyResult<(Bound<'py, PyTuple>, Bound<'py, PyDict>)> {
        let kwargs = PyDict::new(py);
        if let Some(s) = &self.scene {
            kwargs.set_item("scene", s)?;
        }
        let name = match self.name.strip_prefix("lstm:").map(Path::new) {
            Some(p) if p.is_relative() => match std::fs::canonicalize(p) {
                Ok(abs) => format!("lstm:{}", abs.display()),
                Err(_) => self.name.clone(),
            },
            _ => self.name.clone(),
        };
        Ok((PyTuple::new(py, [name])?, kwargs))
    }

    fn __repr__(&self) -> String {
        match &self.scene {
            Some(s) => format!("cpnav.Predictor({:?}, scene={s:?})", self.name),
            None => format!("cpnav.Predictor({:?})", self.name),
        }
    }
}

/// ``Predictor(predictor, scene=scene).predict(observed, horizon)`` in one call.
///
/// Example:
///     >>> cpnav.predict([[[0.0, 0.0], [0.5, 1.0]]], "cv", horizon=2).tolist()
///     [[[1.0, 2.0], [1.5, 3.0]]]
#[pyfunction]
#[pyo3(signature = (observed, predictor = "cv", horizon = 12, *, scene = None))]
pub fn predict<'py>(
    py: Python<'py>,
    observed: &Bound<'py, PyAny>,
    predictor: &str,
    #[pyo3(from_py_with = crate::args::horizon)] horizon: usize,
    scene: Option<&str>,
) -> PyResult<Bound<'py, PyAny>> {
    PyPredictor::for_scene(predictor, scene)?.predict(py, observed, horizon)
}

/// Calibration scores from ETH/UCY tracks, as ``cpnav calibrate``: one sample per frame ``f``
/// (every ``frame_stride``-th that qualifies, in ``[frame_start, frame_end]``): the
/// pedestrians present at ``f`` with a prediction and a true position at every horizon
/// ``1..K`` (frame ``f + 10 h``), ``R_f(h) = max_i |pred_i(h) - true_i(h)|`` (metres).
///
/// Args:
///     tracks: an ETH/UCY tracks file (``frame ped x y``, whitespace separated).
///     predictor: a name (``"cv"``, ``"linear"``, ``"lstm"`` = the shipped model trained
///         without the tracks file's scene, ``"lstm:PATH"``) or a :class:`Predictor`.
///     predictions: instead of a predictor, a predictions CSV ``frame,ped,horizon,x,y``
///         (the Trajectron++ format).
///     observe: observed positions fed to the predictor.
///     horizon: ``K``.
///     frame_start, frame_end: the frame range (inclusive), ``None`` for all.
///     frame_stride: keep every ``S``-th qualifying frame.
///     frame_step: frame-id step between positions (10 in ETH/UCY).
///
/// Returns:
///     ``{"frames": (n,) int array, "scores": (n, K) float array, "pedestrians": (n,) int
///     array}`` (how many pedestrians entered each row's max); ``scores`` is the file
///     ``cpnav calibrate --out`` writes.
///
/// Raises:
///     InputError: bad options or files; no qualifying frame.
///
/// Example:
///     >>> cal = cpnav.calibrate("datasets/eth-ucy/biwi_eth.txt", "lstm")
///     >>> cal["scores"].shape, cal["frames"][:3].tolist()
///     ((253, 12), [870, 880, 890])
#[pyfunction]
#[pyo3(signature = (tracks, predictor = None, *, predictions = None, observe = 8, horizon = 12, frame_start = None, frame_end = None, frame_stride = 1, frame_step = 10))]
#[expect(clippy::too_many_arguments, reason = "the Python keyword arguments")]
pub fn calibrate<'py>(
    py: Python<'py>,
    tracks: PathBuf,
    predictor: Option<&Bound<'py, PyAny>>,
    predictions: Option<PathBuf>,
    #[pyo3(from_py_with = crate::args::observe)] observe: usize,
    #[pyo3(from_py_with = crate::args::horizon)] horizon: usize,
    #[pyo3(from_py_with = crate::args::frame_start)] frame_start: Option<i64>,
    #[pyo3(from_py_with = crate::args::frame_end)] frame_end: Option<i64>,
    #[pyo3(from_py_with = crate::args::frame_stride)] frame_stride: usize,
    #[pyo3(from_py_with = crate::args::frame_step)] frame_step: i64,
) -> PyResult<Bound<'py, PyDict>> {
    if observe == 0 {
        return Err(errors::input("observe must be >= 1"));
    }
    if horizon == 0 || horizon > 10_000 {
        return Err(errors::input("horizon must be in 1..=10000"));
    }
    if frame_step <= 0 {
        return Err(errors::input("frame_step must be >= 1"));
    }
    // the library's checks name its fields (`selection.stride`); name the arguments here
    if frame_stride == 0 {
        return Err(errors::input("frame_stride 0: must be >= 1"));
    }
    if let (Some(start), Some(end)) = (frame_start, frame_end)
        && start > end
    {
        return Err(errors::input(format!(
            "frame_start {start}: is after frame_end {end}"
        )));
    }
    let track_data = Tracks::read(&tracks).map_err(errors::predict)?;
    let selection = FrameSelection {
        start: frame_start,
        end: frame_end,
        stride: frame_stride,
    };
    let (model, label) = match (predictor, &predictions) {
        (Some(_), Some(_)) => return Err(errors::input("give predictor or predictions, not both")),
        (None, None) => return Err(errors::input("give predictor or predictions")),
        (Some(p), None) => match p.cast::<PyPredictor>() {
            Ok(built) => (Some(built.get().clone()), built.get().name.clone()),
            Err(_) => {
                let name: String = p.extract()?;
                (Some(PyPredictor::for_tracks(&name, &tracks)?), name)
            }
        },
        (None, Some(_)) => (None, "(predictions file)".to_string()),
    };
    let external = predictions
        .as_ref()
        .map(ExternalPredictions::read)
        .transpose()
        .map_err(errors::predict)?;
    if let (Some(ext), Some(file)) = (&external, &predictions)
        && let Some(w) = ext.mismatch_warning(&track_data, file, &tracks)
    {
        errors::warn(py, &w)?;
    }
    // as cpnav calibrate: a length the model did not learn from is said, not refused
    if let Some(n) = model
        .as_ref()
        .and_then(|m| m.model.as_predictor().trained_observe())
        .filter(|&n| n != observe)
    {
        errors::warn(
            py,
            &format!(
                "observe {observe}: the model {label} was trained on {n} observed positions; \
                 from {observe} it predicts outside what it learned (the scores are still \
                 valid conformal scores of its predictions)"
            ),
        )?;
    }
    let cal = py
        .detach(|| {
            let source = match (&model, &external) {
                (Some(m), _) => PredictionSource::Model {
                    predictor: m.model.as_predictor(),
                    observe,
                },
                (None, Some(e)) => PredictionSource::External(e),
                (None, None) => {
                    return Err(PredictError::Options(
                        "give predictor or predictions".into(),
                    ));
                }
            };
            calibration_scores(&track_data, source, horizon, frame_step, selection)
        })
        .map_err(|e| match e {
            PredictError::BadInput(m) | PredictError::BadOutput(m) => {
                errors::input(format!("predictor {label} on {}: {m}", tracks.display()))
            }
            other => errors::predict(other),
        })?;
    if cal.rows.is_empty() {
        // the command line's message, with its `-` for an open end of the range
        let range = |f: Option<i64>| f.map_or_else(|| "-".to_string(), |f| f.to_string());
        return Err(errors::input(format!(
            "{}: no frame in the range has a pedestrian with a prediction and a true position \
             at every horizon (frames {}..{}, observe {observe}, horizon {horizon})",
            tracks.display(),
            range(frame_start),
            range(frame_end),
        )));
    }
    let out = PyDict::new(py);
    out.set_item("frames", cal.frames.clone().into_pyarray(py))?;
    out.set_item("scores", arrays::to_matrix(py, &cal.rows, horizon)?)?;
    let peds: Vec<i64> = cal.pedestrians.iter().map(|&p| p as i64).collect();
    out.set_item("pedestrians", peds.into_pyarray(py))?;
    Ok(out)
}
