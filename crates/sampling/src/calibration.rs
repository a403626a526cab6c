//! Calibration scores simulated from the obstacles' nominal (pre-shift) motion models.
//!
//! Each calibration sample `j` simulates every obstacle's nominal motion (its [`Shift`]
//! removed) from `t = -history` to `t = s_j + K`, predicts from the history observed at
//! `t = s_j`, and records `R_j(k) = max_i |pred_i(s_j + k) - true_i(s_j + k)|` for
//! `k = 1..=K`: the historical data a calibrated planner would have. The prediction time
//! `s_j` is uniform over `0..=S`, `S` the longest scripted path (0 without scripted
//! obstacles): a scripted obstacle's errors depend on where along its path it is predicted
//! (none on a straight stretch, large where it starts or stops), and predicting it only at
//! `t = 0`, where its history stands still, would calibrate every sample on the one moment
//! it is about to start. Sample `j` uses its own random stream of `seed`.
//!
//! ## Mondrian calibration by motion state ([`simulate_grouped_calibration`])
//!
//! The score is the largest error over the obstacles, so one calibration mixes the moments an
//! obstacle may start or stop (CV's error then grows by the obstacle's speed per horizon step)
//! with the long stretches where every obstacle stands parked (CV predicts standing, error 0).
//! A marginal quantile at `c = 0.95` is set by the first kind: on the crossing family it is
//! about `1 m * k` at every step of a run, also after every obstacle has parked, which walls
//! the parked obstacles off. Group-conditional (Mondrian) split conformal prediction (Vovk et
//! al., *Algorithmic Learning in a Random World*, Sec. 4.5) calibrates each group of a
//! taxonomy on its own scores: with the group a function of what is observed when the
//! prediction is made, `P(R(k) <= r_g(k) | group g) >= c` for every group whose calibration
//! and test scores are exchangeable, so the marginal guarantee of the paper's split quantile
//! `C_t = Quantile_{1-a}{R_j(t)}` (Sec. 2.1, here computed per group) holds as well (it is the
//! average of the conditional ones). An obstacle is *still* when its last
//! observed step is at most `parked_step` long; the taxonomy has three groups: **moving**
//! (some obstacle is not still), **standing** (every obstacle is still and some was never
//! seen moving: it may be about to start) and **parked** (every obstacle is still after
//! having been seen moving). With groups the prediction time `s_j` is uniform over `0..T`,
//! `T = max(S + 1, max_steps)`: the times at which a run predicts, so that the parked stretch
//! at the end of a run is in the calibration as often as in the run.
//!
//! [`Shift`]: crate::Shift

use crate::closed_loop::rng_for;
use crate::error::{Result, SamplingError};
use crate::obstacles::MovingObstacle;
use crate::world::{Bounds, distance};
use cpnav_conformal::{Point2, ScoreTable};

/// Mondrian calibration by motion state (see the module docs): the scores of each group's
/// calibration samples.
#[derive(Debug, Clone, PartialEq)]
pub struct MotionGroups {
    /// An obstacle is still when its last observed step is at most this long (world units).
    pub parked_step: f64,
    /// The scores by group index ([`MotionGroups::MOVING`], [`MotionGroups::STANDING`],
    /// [`MotionGroups::PARKED`]).
    pub tables: [ScoreTable; 3],
}

impl MotionGroups {
    /// The group index of "some obstacle moving".
    pub const MOVING: usize = 0;
    /// The group index of "every obstacle still, some never seen moving".
    pub const STANDING: usize = 1;
    /// The group index of "every obstacle still after having been seen moving".
    pub const PARKED: usize = 2;
    /// The groups' names, by index.
    pub const NAMES: [&'static str; 3] = ["moving", "standing", "parked"];

    /// The group of a prediction made from these observed histories (one per obstacle, the
    /// latest position last; see the module docs).
    ///
    /// # Example
    /// ```
    /// use cpnav_sampling::MotionGroups;
    /// let still: &[[f64; 2]] = &[[1.0, 1.0], [1.0, 1.0]];
    /// let stopped: &[[f64; 2]] = &[[0.5, 1.0], [1.0, 1.0], [1.0, 1.0]];
    /// let walking: &[[f64; 2]] = &[[1.0, 1.0], [1.5, 1.0]];
    /// assert_eq!(MotionGroups::group_of(0.05, [stopped, stopped]), MotionGroups::PARKED);
    /// assert_eq!(MotionGroups::group_of(0.05, [stopped, still]), MotionGroups::STANDING);
    /// assert_eq!(MotionGroups::group_of(0.05, [stopped, walking]), MotionGroups::MOVING);
    /// ```
    pub fn group_of<'a>(
        parked_step: f64,
        histories: impl IntoIterator<Item = &'a [Point2]>,
    ) -> usize {
        let moves = |a: &Point2, b: &Point2| distance(*a, *b) > parked_step;
        let mut group = Self::PARKED;
        for h in histories {
            match h {
                [.., a, b] if moves(a, b) => return Self::MOVING,
                _ if !h.windows(2).any(|w| moves(&w[0], &w[1])) => group = Self::STANDING,
                _ => {}
            }
        }
        group
    }

    /// The calibration of each group of a layer: the groups' tables with `groups`, else the
    /// one `pooled` table.
    pub fn tables_or<'a>(groups: Option<&'a Self>, pooled: &'a ScoreTable) -> Vec<&'a ScoreTable> {
        match groups {
            Some(g) => g.tables.iter().collect(),
            None => vec![pooled],
        }
    }

    /// The fewest samples of any table of [`MotionGroups::tables_or`]: what the smallest of
    /// a layer's gates tests against.
    pub fn fewest_samples(groups: Option<&Self>, pooled: &ScoreTable) -> usize {
        Self::tables_or(groups, pooled)
            .iter()
            .map(|t| t.samples())
            .min()
            .unwrap_or(0)
    }
}

/// What [`simulate_grouped_calibration`] simulates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GroupedSimulation {
    /// Observed steps before `t = 0`.
    pub history: usize,
    /// Horizons `K`.
    pub horizon: usize,
    /// Calibration samples (both groups together).
    pub samples: usize,
    /// The seed of the samples' random streams.
    pub seed: u64,
    /// The run's step limit (`planner.max_steps`): prediction times are uniform over
    /// `0..max(S + 1, max_steps)`.
    pub max_steps: usize,
    /// The parked threshold ([`MotionGroups::parked_step`]).
    pub parked_step: f64,
}

/// The largest prediction time `s` a simulated calibration sample draws: times are uniform
/// over `0..=S`, `S` the longest scripted path, or with groups over the run (`max_steps`)
/// over `0..max(S + 1, max_steps)`.
pub(crate) fn prediction_span(obstacles: &[MovingObstacle], max_steps: Option<usize>) -> usize {
    let scripted = obstacles
        .iter()
        .map(|o| match &o.motion {
            crate::ObstacleMotion::Scripted { path } => path.len(),
            _ => 0,
        })
        .max()
        .unwrap_or(0);
    match max_steps {
        Some(m) => scripted.max(m.saturating_sub(1)),
        None => scripted,
    }
}

/// The simulation's size caps (`docs/limits.md`), named by the scenario keys that set them:
/// every sample is one score per horizon and simulates every obstacle from its past to a
/// prediction time drawn up to the longest scripted path (grouped: up to the run's
/// `max_steps`, `grouped_max_steps`). [`crate::parse_scenario`] checks them before it builds
/// the predictor; the simulation itself checks them again.
pub(crate) fn check_simulation_size(
    obstacles: &[MovingObstacle],
    history: usize,
    horizon: usize,
    samples: usize,
    grouped_max_steps: Option<usize>,
) -> Result<()> {
    use crate::scenario::{MAX_CELLS, MAX_SIMULATED_POSITIONS, MAX_SIMULATED_SAMPLES};
    if horizon == 0 {
        return Err(SamplingError::bad("planner.horizon", 0, "must be >= 1"));
    }
    crate::checks::count_in(
        "conformal.simulate.samples",
        samples,
        1..=MAX_SIMULATED_SAMPLES,
        "",
    )?;
    if samples.saturating_mul(horizon) > MAX_CELLS {
        return Err(SamplingError::bad(
            "conformal.simulate.samples x planner.horizon",
            format!("{samples} x {horizon}"),
            format!("must be at most {MAX_CELLS} (one score per sample and horizon)"),
        ));
    }
    let span = prediction_span(obstacles, grouped_max_steps);
    let positions = samples.saturating_mul(obstacles.len()).saturating_mul(
        history
            .saturating_add(span)
            .saturating_add(horizon)
            .saturating_add(1),
    );
    if positions > MAX_SIMULATED_POSITIONS {
        return Err(SamplingError::BadShape {
            name: "conformal.simulate".into(),
            reason: format!(
                "{samples} samples x {} obstacles x (history + span + horizon + 1 = {history} + \
                 {span} + {horizon} + 1) positions: must be at most {MAX_SIMULATED_POSITIONS} \
                 (span: the longest scripted path{})",
                obstacles.len(),
                if grouped_max_steps.is_some() {
                    " or planner.max_steps"
                } else {
                    ""
                }
            ),
        });
    }
    Ok(())
}

/// Simulates `samples` calibration rows of `horizon` scores (see the module docs).
///
/// # Errors
/// [`SamplingError::BadParameter`] for zero horizons, samples outside `1..=100000`, a replayed
/// obstacle (it has no motion model to simulate) or a simulation past the size caps of
/// `docs/limits.md`; [`SamplingError::Predictor`] if the predictor fails.
///
/// # Example
/// ```
/// use cpnav_predict::ConstantVelocity;
/// use cpnav_sampling::{simulate_calibration, Bounds, MovingObstacle, ObstacleMotion};
/// let o = MovingObstacle {
///     radius: 0.5,
///     motion: ObstacleMotion::NoisyVelocity {
///         start: [5.0, 5.0], velocity: [0.1, 0.0], noise: 0.05, shift: None,
///     },
/// };
/// let bounds = Bounds::new([0.0, 0.0], [100.0, 100.0])?;
/// let table = simulate_calibration(&[o], &bounds, 8, 10, 50, &ConstantVelocity, 1)?;
/// assert_eq!((table.samples(), table.horizons()), (50, 10));
/// let (c1, c10) = (table.column(1), table.column(10));
/// assert!(c10.iter().sum::<f64>() > c1.iter().sum::<f64>()); // errors grow with the horizon
/// # Ok::<(), cpnav_sampling::SamplingError>(())
/// ```
pub fn simulate_calibration(
    obstacles: &[MovingObstacle],
    bounds: &Bounds,
    history: usize,
    horizon: usize,
    samples: usize,
    predictor: &dyn cpnav_predict::Predictor,
    seed: u64,
) -> Result<ScoreTable> {
    let spec = Sampling {
        history,
        horizon,
        samples,
        seed,
        grouping: None,
    };
    let rows = simulate_samples(obstacles, bounds, predictor, &spec)?;
    let rows: Vec<Vec<f64>> = rows.into_iter().map(|(row, _)| row).collect();
    Ok(ScoreTable::from_rows(&rows)?)
}

/// Simulates `spec.samples` calibration rows with prediction times over the whole run and
/// splits them by motion state (see the module docs); returns the pooled table (every sample)
/// and the groups.
///
/// # Errors
/// As [`simulate_calibration`]; [`SamplingError::BadParameter`] naming
/// `conformal.parked_step` for a threshold that is negative or not finite, or when a group
/// has no sample (more samples would fill it).
///
/// # Example
/// ```
/// use cpnav_predict::ConstantVelocity;
/// use cpnav_sampling::*;
/// // an obstacle that moves 1 per step for 5 steps, then parks
/// let path = (0..=5).map(|k| [k as f64, 5.0]).collect();
/// let o = MovingObstacle { radius: 0.5, motion: ObstacleMotion::Scripted { path } };
/// let bounds = Bounds::new([0.0, 0.0], [100.0, 100.0])?;
/// let spec = GroupedSimulation {
///     history: 2, horizon: 10, samples: 200, seed: 1, max_steps: 40, parked_step: 0.05,
/// };
/// let (pooled, groups) = simulate_grouped_calibration(&[o], &bounds, &ConstantVelocity, &spec)?;
/// assert_eq!(pooled.samples(), 200);
/// assert_eq!(groups.tables.iter().map(|t| t.samples()).sum::<usize>(), 200);
/// // it never moves again once parked; it stands only before its start at t = 0
/// assert!(groups.tables[MotionGroups::PARKED].column(10).iter().all(|&r| r == 0.0));
/// assert!(groups.tables[MotionGroups::STANDING].column(10).iter().all(|&r| r > 0.0));
/// # Ok::<(), cpnav_sampling::SamplingError>(())
/// ```
pub fn simulate_grouped_calibration(
    obstacles: &[MovingObstacle],
    bounds: &Bounds,
    predictor: &dyn cpnav_predict::Predictor,
    spec: &GroupedSimulation,
) -> Result<(ScoreTable, MotionGroups)> {
    let step = spec.parked_step;
    if !(step.is_finite() && step >= 0.0) {
        return Err(SamplingError::bad(
            "conformal.parked_step",
            step,
            "must be finite and >= 0",
        ));
    }
    let sampling = Sampling {
        history: spec.history,
        horizon: spec.horizon,
        samples: spec.samples,
        seed: spec.seed,
        grouping: Some((spec.max_steps, step)),
    };
    let rows = simulate_samples(obstacles, bounds, predictor, &sampling)?;
    let pooled: Vec<&Vec<f64>> = rows.iter().map(|(row, _)| row).collect();
    let group = |g: usize| -> Result<ScoreTable> {
        let members: Vec<&Vec<f64>> = rows
            .iter()
            .filter(|(_, of)| *of == g)
            .map(|(row, _)| row)
            .collect();
        if members.is_empty() {
            return Err(SamplingError::bad(
                "conformal.parked_step",
                step,
                format!(
                    "no calibration sample is in the {} group: raise conformal.simulate.samples, or drop conformal.parked_step if it never happens",
                    MotionGroups::NAMES[g]
                ),
            ));
        }
        Ok(ScoreTable::from_rows(&members)?)
    };
    Ok((
        ScoreTable::from_rows(&pooled)?,
        MotionGroups {
            parked_step: step,
            tables: [
                group(MotionGroups::MOVING)?,
                group(MotionGroups::STANDING)?,
                group(MotionGroups::PARKED)?,
            ],
        },
    ))
}

/// What [`simulate_samples`] draws: with `grouping = Some((max_steps, parked_step))` the
/// prediction times cover the run and each sample gets its motion group; without, every
/// sample is in group 0.
struct Sampling {
    history: usize,
    horizon: usize,
    samples: usize,
    seed: u64,
    grouping: Option<(usize, f64)>,
}

/// The rows of the calibration samples and the motion group of each.
fn simulate_samples(
    obstacles: &[MovingObstacle],
    bounds: &Bounds,
    predictor: &dyn cpnav_predict::Predictor,
    spec: &Sampling,
) -> Result<Vec<(Vec<f64>, usize)>> {
    let &Sampling {
        history,
        horizon,
        samples,
        seed,
        grouping,
    } = spec;
    check_simulation_size(
        obstacles,
        history,
        horizon,
        samples,
        grouping.map(|(max_steps, _)| max_steps),
    )?;
    if obstacles.is_empty() {
        return Err(SamplingError::bad(
            "obstacles",
            0,
            "need at least one moving obstacle",
        ));
    }
    if let Some(i) = obstacles.iter().position(|o| !o.is_simulable()) {
        return Err(SamplingError::bad(
            format!("obstacle[{i}].motion"),
            "replay",
            "replayed obstacles have no motion model: give conformal.scores instead",
        ));
    }
    for (i, o) in obstacles.iter().enumerate() {
        o.validate(&format!("obstacle[{i}]"))?;
    }
    let nominal: Vec<MovingObstacle> = obstacles.iter().map(MovingObstacle::nominal).collect();
    let names: Vec<String> = (0..nominal.len())
        .map(|i| format!("obstacle[{i}]"))
        .collect();
    let window = crate::obstacles::predictor_window(history, Some(predictor));
    let mut rows = Vec::with_capacity(samples);
    let span = prediction_span(&nominal, grouping.map(|(max_steps, _)| max_steps));
    for j in 0..samples {
        let mut rng = rng_for(seed, 1_000_000 + j as u64);
        let s = if span > 0 {
            use rand::RngExt;
            rng.random_range(0..=span) as i64
        } else {
            0
        };
        let mut row = vec![0.0_f64; horizon];
        let mut pasts = Vec::new();
        for (o, name) in nominal.iter().zip(&names) {
            let tr =
                o.simulate_valid(name, history, s as usize + horizon, Some(bounds), &mut rng)?;
            if grouping.is_some() {
                pasts.push(tr.history_until(s).to_vec());
            }
            let past = tr.window_until(s, window);
            let pred = if past.len() < 2 {
                vec![past[past.len() - 1]; horizon]
            } else {
                // a predictor of the caller's own may answer with too few positions
                let pred = predictor.predict(past, horizon).and_then(|p| {
                    cpnav_predict::check_output(&p, horizon)?;
                    Ok(p)
                });
                pred.map_err(|e| {
                    SamplingError::Predictor(format!("(calibration sample {j}): {e}"))
                })?
            };
            for (k, r) in row.iter_mut().enumerate() {
                *r = r.max(distance(pred[k], tr.at(s + k as i64 + 1)));
            }
        }
        let group = grouping.map_or(0, |(_, step)| {
            MotionGroups::group_of(step, pasts.iter().map(Vec::as_slice))
        });
        rows.push((row, group));
    }
    Ok(rows)
}
