//! The replayed crowd: a scene's tracks, stepped at the protocol's 0.4 s, and the forecasts of
//! every pedestrian present at a step.
//!
//! The pedestrians are replayed from the tracks; they do not react to the robot. At step `t`
//! of a run the present pedestrians are those recorded at frame `10 (k_0 + t + s)`. Each is
//! forecast `1..=H` steps ahead from what has been observed of it, as the source says:
//!
//! ```text
//! Model     observed = its last consecutive positions, at most 8, oldest first
//!           >= 2 positions: the predictor (fewer than 8: counted as short histories)
//!           1 position:     standing still (counted)
//! External  the predictions file's row for (frame, ped), if it has all H horizons
//!           otherwise constant velocity from the last two positions, or standing still
//!           (both counted)
//! ```

use crate::error::{CrowdError, Result};
use crate::protocol::{FRAMES_PER_STEP, SceneSpec};
use cpnav_conformal::Point2;
use cpnav_predict::{ConstantVelocity, ExternalPredictions, PredictionSource, Predictor, Tracks};
use cpnav_sampling::Bounds;

/// Margin around the tracks' bounding box (and the start and goal) of the navigable area (m).
pub const AREA_MARGIN: f64 = 2.0;

/// A scene's tracks and its protocol specification.
#[derive(Debug, Clone)]
pub struct Crowd {
    spec: SceneSpec,
    tracks: Tracks,
    bounds: Bounds,
    last_frame: i64,
}

/// How a pedestrian's forecast was made.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum ForecastKind {
    /// The predictor, from 8 observed positions.
    Model,
    /// The predictor, from 2 to 7 observed positions (the pedestrian appeared recently).
    ShortHistory,
    /// The predictions file.
    External,
    /// Constant velocity from the last two positions (no row in the predictions file).
    ConstantVelocity,
    /// Standing still (one observed position only).
    Standing,
}

/// Where a run's forecasts come from, owned: a predictor (fed the protocol's
/// [`OBSERVE`](crate::protocol::OBSERVE) positions) or a predictions file.
pub enum Forecaster {
    /// A predictor of `cpnav-predict`.
    Model(Box<dyn Predictor>),
    /// A predictions file (`frame,ped,horizon,x,y`).
    External(ExternalPredictions),
}

impl Forecaster {
    /// The source [`Crowd::forecast`] and [`crate::run_crowd`] read.
    ///
    /// ```
    /// use cpnav_crowd::Forecaster;
    /// use cpnav_predict::{ConstantVelocity, PredictionSource};
    /// let f = Forecaster::Model(Box::new(ConstantVelocity));
    /// assert!(matches!(f.source(), PredictionSource::Model { observe: 8, .. }));
    /// ```
    pub fn source(&self) -> PredictionSource<'_> {
        match self {
            Forecaster::Model(m) => PredictionSource::Model {
                predictor: m.as_ref(),
                observe: crate::protocol::OBSERVE,
            },
            Forecaster::External(e) => PredictionSource::External(e),
        }
    }

    /// The oracle of `crowd`'s scene: every pedestrian forecast by its true future positions
    /// over the protocol's horizon ([`ExternalPredictions::oracle`]). A bound on what any
    /// predictor can give, not a predictor (`cpnav crowd --predictor oracle`).
    ///
    /// ```
    /// use cpnav_crowd::{Crowd, Forecaster, SceneSpec};
    /// use cpnav_predict::Scene;
    /// let crowd = Crowd::load(SceneSpec::of(Scene::Hotel))?;
    /// let oracle = Forecaster::oracle(&crowd);
    /// let f = crowd.forecast(oracle.source(), 2000, 12)?;
    /// // each forecast is the truth one step later, where the pedestrian is still recorded
    /// for x in &f {
    ///     if let Some(&(_, q)) = crowd.pedestrians(2010).iter().find(|(id, _)| *id == x.ped) {
    ///         assert_eq!(x.path[0], q);
    ///     }
    /// }
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn oracle(crowd: &Crowd) -> Self {
        Forecaster::External(crowd.oracle())
    }
}

impl std::fmt::Debug for Forecaster {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Forecaster::Model(_) => f.write_str("Forecaster::Model"),
            Forecaster::External(_) => f.write_str("Forecaster::External"),
        }
    }
}

/// One pedestrian's forecast at one step.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Forecast {
    /// The pedestrian id.
    pub ped: i64,
    /// Its observed position now.
    pub observed: Point2,
    /// Predicted positions at horizons `1..=H`.
    pub path: Vec<Point2>,
    /// How it was made.
    pub kind: ForecastKind,
}

impl Forecast {
    /// The scale of this pedestrian's region at horizon `h` under the normalized score's
    /// `rho` (`[h - 1]`; empty: the max score, [`crate::first_seen`]): `rho[h - 1]` if it was
    /// forecast standing (seen once), else 1.
    ///
    /// ```
    /// use cpnav_crowd::{Forecast, ForecastKind};
    /// let f = |kind| Forecast { ped: 1, observed: [0.0, 0.0], path: vec![[0.0, 0.0]; 2], kind };
    /// assert_eq!(f(ForecastKind::Standing).region_scale(&[3.0, 2.5], 2), 2.5);
    /// assert_eq!(f(ForecastKind::Model).region_scale(&[3.0, 2.5], 2), 1.0);
    /// assert_eq!(f(ForecastKind::Standing).region_scale(&[], 2), 1.0);
    /// ```
    pub fn region_scale(&self, rho: &[f64], h: usize) -> f64 {
        match self.kind {
            ForecastKind::Standing => h
                .checked_sub(1)
                .and_then(|k| rho.get(k))
                .copied()
                .unwrap_or(1.0),
            _ => 1.0,
        }
    }

    /// `forecasts`' positions at the steps `1..=h`, `[j]` for step `j + 1` (a forecast shorter
    /// than the horizon holds its last point).
    pub(crate) fn per_step(forecasts: &[Forecast], h: usize) -> Vec<Vec<Point2>> {
        (0..h)
            .map(|j| {
                forecasts
                    .iter()
                    .filter_map(|f| f.path.get(j).or(f.path.last()).copied())
                    .collect()
            })
            .collect()
    }

    /// A model forecast of `ped` along `path`, observed at its first point (for tests).
    #[cfg(test)]
    pub(crate) fn of(ped: i64, path: Vec<Point2>) -> Forecast {
        Forecast {
            ped,
            observed: path[0],
            path,
            kind: ForecastKind::Model,
        }
    }
}

/// How many forecasts of each kind a run made.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize)]
pub struct ForecastCounts {
    /// [`ForecastKind::Model`].
    pub model: usize,
    /// [`ForecastKind::ShortHistory`].
    pub short_history: usize,
    /// [`ForecastKind::External`].
    pub external: usize,
    /// [`ForecastKind::ConstantVelocity`].
    pub constant_velocity: usize,
    /// [`ForecastKind::Standing`].
    pub standing: usize,
}

impl ForecastCounts {
    /// Counts the kinds of `forecasts` into `self`.
    pub fn add(&mut self, forecasts: &[Forecast]) {
        for f in forecasts {
            match f.kind {
                ForecastKind::Model => self.model += 1,
                ForecastKind::ShortHistory => self.short_history += 1,
                ForecastKind::External => self.external += 1,
                ForecastKind::ConstantVelocity => self.constant_velocity += 1,
                ForecastKind::Standing => self.standing += 1,
            }
        }
    }
}

impl Crowd {
    /// The scene's bundled tracks (`datasets/eth-ucy/`, [`SceneSpec::tracks_path`]).
    ///
    /// # Errors
    /// A tracks file that cannot be read or parsed.
    pub fn load(spec: &SceneSpec) -> Result<Self> {
        let tracks = Tracks::read(spec.tracks_path())?;
        Self::new(*spec, tracks)
    }

    /// A crowd from any tracks (tests use synthetic ones) under a scene's protocol.
    ///
    /// # Errors
    /// [`CrowdError::BadParameter`] for empty tracks.
    pub fn new(spec: SceneSpec, tracks: Tracks) -> Result<Self> {
        let Some(last_frame) = tracks.frames().last() else {
            return Err(CrowdError::bad(
                "tracks",
                spec.tracks_file,
                "no pedestrian rows",
            ));
        };
        let mut lo = [
            spec.start.x.min(spec.goal[0]),
            spec.start.y.min(spec.goal[1]),
        ];
        let mut hi = [
            spec.start.x.max(spec.goal[0]),
            spec.start.y.max(spec.goal[1]),
        ];
        for r in tracks.rows() {
            for a in 0..2 {
                lo[a] = lo[a].min(r.position[a]);
                hi[a] = hi[a].max(r.position[a]);
            }
        }
        let bounds = Bounds::new(
            [lo[0] - AREA_MARGIN, lo[1] - AREA_MARGIN],
            [hi[0] + AREA_MARGIN, hi[1] + AREA_MARGIN],
        )?;
        Ok(Crowd {
            spec,
            tracks,
            bounds,
            last_frame,
        })
    }

    /// The scene's protocol.
    pub fn spec(&self) -> &SceneSpec {
        &self.spec
    }

    /// The tracks.
    pub fn tracks(&self) -> &Tracks {
        &self.tracks
    }

    /// The navigable area: the tracks' bounding box with the start and goal, grown by
    /// [`AREA_MARGIN`].
    pub fn bounds(&self) -> &Bounds {
        &self.bounds
    }

    /// The scene's oracle predictions: every pedestrian's true positions over the protocol's
    /// horizon ([`ExternalPredictions::oracle`]; [`Forecaster::oracle`] owns them).
    pub fn oracle(&self) -> ExternalPredictions {
        ExternalPredictions::oracle(&self.tracks, crate::protocol::HORIZON, FRAMES_PER_STEP)
    }

    /// The last frame id with a pedestrian.
    pub fn last_frame(&self) -> i64 {
        self.last_frame
    }

    /// The pedestrians present at `frame`, `(id, position)`.
    pub fn pedestrians(&self, frame: i64) -> &[(i64, Point2)] {
        self.tracks.pedestrians_at(frame)
    }

    /// The consecutive observed positions of `ped` ending at `frame`, at most `max`, oldest
    /// first (empty if absent at `frame`).
    pub fn history(&self, ped: i64, frame: i64, max: usize) -> Vec<Point2> {
        // a small reserve, not `max` (usize::MAX overflowed the capacity)
        let mut out = Vec::with_capacity(max.min(64));
        let mut f = frame;
        while out.len() < max {
            match self.tracks.position(ped, f) {
                Some(p) => out.push(p),
                None => break,
            }
            match f.checked_sub(FRAMES_PER_STEP) {
                Some(g) => f = g,
                None => break,
            }
        }
        out.reverse();
        out
    }

    /// Forecasts every pedestrian present at `frame` over horizons `1..=horizon` (see the
    /// module docs), in the tracks' order.
    ///
    /// # Errors
    /// A predictor's failure; a `horizon` outside `1..=MAX_STEPS` or a model's `observe`
    /// above it ([`cpnav_predict::MAX_STEPS`], named `horizon` and `observe`).
    pub fn forecast(
        &self,
        source: PredictionSource<'_>,
        frame: i64,
        horizon: usize,
    ) -> Result<Vec<Forecast>> {
        // observe 0 is read as 1 (the latest position)
        let observe = match source {
            PredictionSource::Model { observe, .. } => observe.max(1),
            _ => 1,
        };
        cpnav_predict::check_steps(observe, horizon, FRAMES_PER_STEP)?;
        let present = self.pedestrians(frame);
        let mut out: Vec<Option<Forecast>> = vec![None; present.len()];
        let mut batch: Vec<(usize, Vec<Point2>)> = Vec::new();
        let standing = |ped: i64, p: Point2| Forecast {
            ped,
            observed: p,
            path: vec![p; horizon],
            kind: ForecastKind::Standing,
        };
        match source {
            PredictionSource::Model { predictor, observe } => {
                for (i, &(ped, p)) in present.iter().enumerate() {
                    let h = self.history(ped, frame, observe.max(1));
                    if h.len() >= 2 {
                        batch.push((i, h));
                    } else {
                        out[i] = Some(standing(ped, p));
                    }
                }
                let histories: Vec<Vec<Point2>> = batch.iter().map(|(_, h)| h.clone()).collect();
                if !histories.is_empty() {
                    let paths = predictor.predict_batch(&histories, horizon)?;
                    for ((i, h), path) in batch.iter().zip(paths) {
                        let (ped, p) = present[*i];
                        out[*i] = Some(Forecast {
                            ped,
                            observed: p,
                            path,
                            kind: if h.len() >= observe {
                                ForecastKind::Model
                            } else {
                                ForecastKind::ShortHistory
                            },
                        });
                    }
                }
            }
            PredictionSource::External(ext) => {
                for (i, &(ped, p)) in present.iter().enumerate() {
                    if let Some(path) = ext.get(frame, ped, horizon) {
                        out[i] = Some(Forecast {
                            ped,
                            observed: p,
                            path,
                            kind: ForecastKind::External,
                        });
                        continue;
                    }
                    let h = self.history(ped, frame, 2);
                    out[i] = Some(if h.len() == 2 {
                        Forecast {
                            ped,
                            observed: p,
                            path: ConstantVelocity.predict(&h, horizon)?,
                            kind: ForecastKind::ConstantVelocity,
                        }
                    } else {
                        standing(ped, p)
                    });
                }
            }
        }
        // every present pedestrian has a forecast (one a predictor left out stands)
        Ok(out
            .into_iter()
            .zip(present)
            .map(|(f, &(ped, p))| f.unwrap_or_else(|| standing(ped, p)))
            .collect())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::protocol::SCENES;
    use cpnav_predict::ExternalPredictions;

    fn toy() -> Crowd {
        // ped 1 walks from frame 0; ped 2 appears at frame 30
        let mut text = String::new();
        for k in 0..10 {
            text += &format!("{} 1 {} 0\n", 10 * k, 0.5 * k as f64);
            if k >= 3 {
                text += &format!("{} 2 0 {}\n", 10 * k, 0.3 * (k - 3) as f64);
            }
        }
        Crowd::new(
            SCENES[0],
            Tracks::from_reader(text.as_bytes(), "toy").expect("tracks"),
        )
        .expect("crowd")
    }

    #[test]
    fn histories_are_consecutive_and_capped() {
        let c = toy();
        assert_eq!(c.history(1, 90, 8).len(), 8);
        assert_eq!(c.history(2, 40, 8), vec![[0.0, 0.0], [0.0, 0.3]]);
        assert!(c.history(2, 20, 8).is_empty());
    }

    #[test]
    fn huge_observe_horizon_and_frame_ids_are_errors_not_panics() {
        let c = toy();
        let model = |observe| PredictionSource::Model {
            predictor: &ConstantVelocity,
            observe,
        };
        // usize::MAX reserved a history of that capacity; a standing pedestrian's path of
        // usize::MAX positions was allocated before any predictor could refuse it
        for (source, horizon, name) in [
            (model(usize::MAX), 12, "observe"),
            (model(8), usize::MAX, "horizon"),
            (model(8), 0, "horizon"),
        ] {
            let e = c.forecast(source, 30, horizon).unwrap_err();
            assert!(
                matches!(&e, CrowdError::Predict(cpnav_predict::PredictError::Parameter { name: n, .. }) if *n == name),
                "{e}"
            );
        }
        // observe 0 is the latest position alone: a standing forecast
        let f = c.forecast(model(0), 30, 3).expect("forecast");
        assert!(f.iter().all(|f| f.kind == ForecastKind::Standing));
        // a pedestrian at the smallest frame id: its history stops there, no overflow
        let low = format!("{} 1 0 0\n", i64::MIN + 5);
        let c = Crowd::new(
            SCENES[0],
            Tracks::from_reader(low.as_bytes(), "low").expect("tracks"),
        )
        .expect("crowd");
        assert_eq!(c.history(1, i64::MIN + 5, 8), vec![[0.0, 0.0]]);
    }

    #[test]
    fn a_run_whose_frame_ids_overflow_is_refused() {
        use crate::{CrowdPlanner, CrowdSettings, run_crowd};
        // one line at a frame id near i64::MAX: the start's frame is in the data, the
        // run's later frames are not representable
        let spec = SCENES[0];
        let frame = 9_223_372_036_854_775_800_i64;
        let text = format!("{frame} 1 0 0\n");
        let c = Crowd::new(
            spec,
            Tracks::from_reader(text.as_bytes(), "far").expect("tracks"),
        )
        .expect("crowd");
        let start = (frame / 10 - spec.frame_offset) as usize;
        assert_eq!(spec.checked_frame_at(start, 0), Some(frame));
        let a = cpnav_conformal::Miscoverage::new(0.1).expect("a");
        let settings = CrowdSettings::new(CrowdPlanner::AcpMpc, a, "cv");
        let e = run_crowd(&c, start, c_model(), &settings).unwrap_err();
        assert!(
            matches!(&e, CrowdError::BadParameter { name, .. } if name == "start-index"),
            "{e}"
        );
    }

    fn c_model() -> PredictionSource<'static> {
        PredictionSource::Model {
            predictor: &ConstantVelocity,
            observe: 8,
        }
    }

    #[test]
    fn forecasts_fall_back_and_are_labelled() {
        let c = toy();
        let f = c
            .forecast(
                PredictionSource::Model {
                    predictor: &ConstantVelocity,
                    observe: 8,
                },
                30,
                3,
            )
            .expect("forecast");
        assert_eq!(f.len(), 2);
        assert_eq!(f[0].kind, ForecastKind::ShortHistory); // 4 positions of ped 1
        assert_eq!(f[0].path[0], [2.0, 0.0]);
        assert_eq!(f[1].kind, ForecastKind::Standing); // ped 2's first position
        let ext = ExternalPredictions::from_reader(
            "frame,ped,horizon,x,y\n90,1,1,9,9\n90,1,2,9,9\n".as_bytes(),
            "mem",
        )
        .expect("csv");
        let f = c
            .forecast(PredictionSource::External(&ext), 90, 2)
            .expect("forecast");
        assert_eq!(f[0].kind, ForecastKind::External);
        assert_eq!(f[0].path, vec![[9.0, 9.0]; 2]);
        assert_eq!(f[1].kind, ForecastKind::ConstantVelocity);
        assert!((f[1].path[0][1] - 2.1).abs() < 1e-12);
    }

    #[test]
    fn bounds_hold_tracks_start_and_goal() {
        let c = toy();
        let b = c.bounds();
        assert!(b.contains([5.0, 1.0]) && b.contains([3.0, 10.0]) && b.contains([4.5, 0.0]));
        assert_eq!(b.max[1], 10.0 + AREA_MARGIN);
    }
}
