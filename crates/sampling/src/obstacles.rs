//! Moving obstacles and their true trajectories.
//!
//! Time is discrete, `t = ..., -1, 0, 1, ...` steps; an obstacle is a disc whose centre follows
//! one of these motions ([`ObstacleMotion`]):
//!
//! - **scripted**: a list of positions at `t = 0, 1, ...`, held at the last one;
//! - **noisy velocity**: `p_{t+1} = p_t + v_t + eps_t`, `eps_t ~ N(0, noise^2 I)`, with `v_t`
//!   constant except for reflections at the world bounds and, after an optional
//!   [`Shift`], a larger noise and sudden turns (with probability `turn_probability` per step
//!   the velocity rotates by a uniform angle in `[-turn_deg, turn_deg]`): the distribution
//!   shift that breaks exchangeability with calibration data taken before it;
//! - **replay**: a recorded pedestrian track (ETH/UCY `frame ped x y`, one sample per 10
//!   frames, read by `cpnav_predict::Tracks`), scaled and shifted into the world.
//!
//! [`TrueTrajectory`] stores the realised positions from `t = -history` on, so predictors have
//! a past at `t = 0`; between integer steps the obstacle moves on a straight line.

use crate::error::{Result, SamplingError, non_negative, positive};
use crate::world::{Bounds, lerp};
use cpnav_conformal::Point2;
use rand::RngExt;
use rand::rngs::ChaCha8Rng;
use rand_distr::StandardNormal;
use std::path::Path;

/// A change of an obstacle's motion statistics from step `step` on.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Shift {
    /// First step with the new statistics.
    pub step: i64,
    /// Position noise standard deviation from then on.
    pub noise: f64,
    /// Probability per step of a sudden turn, in `[0, 1]`.
    pub turn_probability: f64,
    /// Largest turn angle, in degrees.
    pub turn_deg: f64,
}

/// How an obstacle's centre moves.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
#[serde(tag = "motion", rename_all = "kebab-case")]
pub enum ObstacleMotion {
    /// Positions at `t = 0, 1, ...`, held at the last; before `t = 0` at the first.
    Scripted {
        /// The positions.
        path: Vec<Point2>,
    },
    /// Noisy constant velocity, see the module docs.
    NoisyVelocity {
        /// Position at `t = 0` without noise (the motion starts at `start - history * velocity`).
        start: Point2,
        /// Nominal velocity per step.
        velocity: Point2,
        /// Position noise standard deviation per step.
        noise: f64,
        /// Optional distribution shift.
        shift: Option<Shift>,
    },
    /// A recorded track: `positions[k]` is the position at `t = k - history_len`.
    Replay {
        /// The positions.
        positions: Vec<Point2>,
        /// How many of them lie before `t = 0`.
        history_len: usize,
        /// Where it comes from (for external predictions of the same pedestrian).
        source: Option<ReplaySource>,
    },
}

/// A moving disc obstacle.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct MovingObstacle {
    /// Radius (> 0).
    pub radius: f64,
    /// Its motion.
    pub motion: ObstacleMotion,
}

/// An obstacle's realised positions at integer steps `t >= -history`.
#[derive(Debug, Clone, PartialEq)]
pub struct TrueTrajectory {
    history: usize,
    positions: Vec<Point2>,
}

/// How many observed positions a predictor is given: `history + 1`, or fewer for a
/// predictor trained on fewer (the LSTM learned from 8: `Predictor::trained_observe`), so a
/// model sees the length of past it was trained on, in the run and in its calibration alike.
pub fn predictor_window(history: usize, predictor: Option<&dyn cpnav_predict::Predictor>) -> usize {
    let all = history + 1;
    predictor
        .and_then(|p| p.trained_observe())
        .map_or(all, |n| n.clamp(1, all))
}

impl TrueTrajectory {
    /// Position at step `t` (clamped to the simulated range).
    pub fn at(&self, t: i64) -> Point2 {
        let i = (t + self.history as i64).clamp(0, self.positions.len() as i64 - 1);
        self.positions[i as usize]
    }

    /// Position at a real time `t` (straight line between steps).
    pub fn at_time(&self, t: f64) -> Point2 {
        let f = t.floor();
        lerp(self.at(f as i64), self.at(f as i64 + 1), t - f)
    }

    /// Observed positions from `t = -history` up to and including step `t`.
    pub fn history_until(&self, t: i64) -> &[Point2] {
        let end = (t + self.history as i64 + 1).clamp(1, self.positions.len() as i64) as usize;
        &self.positions[..end]
    }

    /// What a predictor sees at step `t`: the latest `len` observed positions up to and
    /// including `t` (at least one; [`predictor_window`] says how many). The closed loop and
    /// the simulated calibration both predict from this window, so their errors are those of
    /// the same predictor on the same length of past; the whole history (which grows with
    /// `t`) made `linear` fit, and the LSTM run over, pasts no calibration sample had, and
    /// cost O(t) a step.
    pub fn window_until(&self, t: i64, len: usize) -> &[Point2] {
        let all = self.history_until(t);
        &all[all.len().saturating_sub(len.max(1))..]
    }

    /// Last simulated step.
    pub fn last_step(&self) -> i64 {
        self.positions.len() as i64 - 1 - self.history as i64
    }
}

impl MovingObstacle {
    /// Validates radius, noise levels and probabilities; `name` prefixes error keys.
    ///
    /// # Errors
    /// [`SamplingError::BadParameter`] naming the key at fault.
    pub fn validate(&self, name: &str) -> Result<()> {
        positive(&format!("{name}.radius"), self.radius)?;
        let finite_pt = |key: &str, p: &Point2| {
            if p[0].is_finite() && p[1].is_finite() {
                Ok(())
            } else {
                Err(SamplingError::bad(
                    format!("{name}.{key}"),
                    format!("{p:?}"),
                    "coordinates must be finite",
                ))
            }
        };
        // a predictor differences consecutive positions: [1e308, 0] then [-1e308, 0] is a
        // step of -inf, which reached the predictor's output check with no key named
        let steps_finite = |key: &str, ps: &[Point2]| match first_infinite_step(ps) {
            None => Ok(()),
            Some(k) => Err(SamplingError::bad(
                format!("{name}.{key}[{k}]"),
                format!("{:?}", ps[k]),
                format!(
                    "too far from the position before it, {:?}, for their difference to be finite",
                    ps[k - 1]
                ),
            )),
        };
        match &self.motion {
            ObstacleMotion::Scripted { path } => {
                if path.is_empty() {
                    return Err(SamplingError::bad(
                        format!("{name}.path"),
                        "[]",
                        "needs at least one position",
                    ));
                }
                path.iter().try_for_each(|p| finite_pt("path", p))?;
                steps_finite("path", path)
            }
            ObstacleMotion::NoisyVelocity {
                start,
                velocity,
                noise,
                shift,
            } => {
                finite_pt("start", start)?;
                finite_pt("velocity", velocity)?;
                non_negative(&format!("{name}.noise"), *noise)?;
                if let Some(s) = shift {
                    non_negative(&format!("{name}.shift.noise"), s.noise)?;
                    if !(0.0..=1.0).contains(&s.turn_probability) {
                        return Err(SamplingError::bad(
                            format!("{name}.shift.turn_probability"),
                            s.turn_probability,
                            "must be in [0, 1]",
                        ));
                    }
                    non_negative(&format!("{name}.shift.turn_deg"), s.turn_deg)?;
                }
                Ok(())
            }
            ObstacleMotion::Replay { positions, .. } => {
                if positions.is_empty() {
                    return Err(SamplingError::bad(
                        format!("{name}.positions"),
                        "[]",
                        "the track is empty",
                    ));
                }
                positions
                    .iter()
                    .try_for_each(|p| finite_pt("positions", p))?;
                steps_finite("positions", positions)
            }
        }
    }

    /// The nominal motion: the same obstacle without its shift (what calibration data saw).
    pub fn nominal(&self) -> MovingObstacle {
        let mut o = self.clone();
        if let ObstacleMotion::NoisyVelocity { shift, .. } = &mut o.motion {
            *shift = None;
        }
        o
    }

    /// Whether its motion is random (and calibration data can be simulated from it).
    pub fn is_simulable(&self) -> bool {
        !matches!(self.motion, ObstacleMotion::Replay { .. })
    }

    /// Simulates the true trajectory for `t = -history ..= steps`, reflecting noisy motions
    /// at `bounds` when given.
    ///
    /// # Errors
    /// [`SamplingError::BadParameter`] for an obstacle that [`MovingObstacle::validate`]
    /// refuses (its keys prefixed `obstacle`: an empty path or track, a bad radius, ...), or
    /// for `history + steps` over [`MAX_CELLS`](crate::MAX_CELLS) positions (key `steps`).
    pub fn simulate(
        &self,
        history: usize,
        steps: usize,
        bounds: Option<&Bounds>,
        rng: &mut ChaCha8Rng,
    ) -> Result<TrueTrajectory> {
        self.simulate_named("obstacle", history, steps, bounds, rng)
    }

    /// [`MovingObstacle::simulate`] with the keys of its errors prefixed `name`.
    pub(crate) fn simulate_named(
        &self,
        name: &str,
        history: usize,
        steps: usize,
        bounds: Option<&Bounds>,
        rng: &mut ChaCha8Rng,
    ) -> Result<TrueTrajectory> {
        self.validate(name)?;
        self.simulate_valid(name, history, steps, bounds, rng)
    }

    /// [`MovingObstacle::simulate`] for an obstacle already validated (the calibration loop
    /// validates once, not once a sample); only the length is checked.
    pub(crate) fn simulate_valid(
        &self,
        name: &str,
        history: usize,
        steps: usize,
        bounds: Option<&Bounds>,
        rng: &mut ChaCha8Rng,
    ) -> Result<TrueTrajectory> {
        let total = history.saturating_add(steps).saturating_add(1);
        if total > crate::MAX_CELLS {
            return Err(SamplingError::bad(
                "steps",
                format!("{history} + {steps}"),
                format!(
                    "history + steps must be below {} (one position per step)",
                    crate::MAX_CELLS
                ),
            ));
        }
        let positions = match &self.motion {
            ObstacleMotion::Scripted { path } => (0..total)
                .map(|k| path[k.saturating_sub(history).min(path.len() - 1)])
                .collect(),
            ObstacleMotion::Replay {
                positions,
                history_len,
                ..
            } => (0..total)
                .map(|k| {
                    let i = (k as i64 - history as i64 + *history_len as i64)
                        .clamp(0, positions.len() as i64 - 1);
                    positions[i as usize]
                })
                .collect(),
            ObstacleMotion::NoisyVelocity {
                start,
                velocity,
                noise,
                shift,
            } => {
                let h = history as f64;
                let mut p = [start[0] - h * velocity[0], start[1] - h * velocity[1]];
                let mut v = *velocity;
                let mut out = Vec::with_capacity(total);
                // a velocity or noise near f64::MAX overflows the simulated positions
                let overflow = |t: i64, p: Point2| {
                    SamplingError::bad(
                        format!("{name}.velocity"),
                        format!("{velocity:?}"),
                        format!(
                            "the simulated position at step {t} is {p:?}: the velocity or the \
                             noise is too large for finite positions"
                        ),
                    )
                };
                if !(p[0].is_finite() && p[1].is_finite()) {
                    return Err(overflow(-(history as i64), p));
                }
                out.push(p);
                for k in 1..total {
                    let t = k as i64 - history as i64; // the step being produced
                    let (sigma, turn) = match shift {
                        Some(s) if t > s.step => (s.noise, Some(s)),
                        _ => (*noise, None),
                    };
                    if let Some(s) = turn
                        && s.turn_probability > 0.0
                        && rng.random_bool(s.turn_probability)
                    {
                        let a = s.turn_deg.to_radians() * rng.random_range(-1.0..=1.0);
                        let (sa, ca) = a.sin_cos();
                        v = [ca * v[0] - sa * v[1], sa * v[0] + ca * v[1]];
                    }
                    let ex: f64 = rng.sample(StandardNormal);
                    let ey: f64 = rng.sample(StandardNormal);
                    p = [p[0] + v[0] + sigma * ex, p[1] + v[1] + sigma * ey];
                    if let Some(b) = bounds {
                        for i in 0..2 {
                            if p[i] < b.min[i] {
                                p[i] = (2.0 * b.min[i] - p[i]).min(b.max[i]);
                                v[i] = v[i].abs();
                            } else if p[i] > b.max[i] {
                                p[i] = (2.0 * b.max[i] - p[i]).max(b.min[i]);
                                v[i] = -v[i].abs();
                            }
                        }
                    }
                    if !(p[0].is_finite() && p[1].is_finite()) {
                        return Err(overflow(t, p));
                    }
                    out.push(p);
                }
                out
            }
        };
        Ok(TrueTrajectory { history, positions })
    }
}

/// The first `k` whose step `ps[k] - ps[k - 1]` is not finite (two finite positions too far
/// apart), if any.
pub(crate) fn first_infinite_step(ps: &[Point2]) -> Option<usize> {
    ps.windows(2)
        .position(|w| !((w[1][0] - w[0][0]).is_finite() && (w[1][1] - w[0][1]).is_finite()))
        .map(|k| k + 1)
}

/// Where a replayed track comes from: the pedestrian, the frame id of `t = 0`, and the map
/// `p -> scale * p + offset` into the world (external predictions of the same pedestrian are
/// mapped the same way).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct ReplaySource {
    /// Pedestrian id.
    pub ped: i64,
    /// Frame id of `t = 0`.
    pub frame_start: i64,
    /// Frame-id step per time step (10 in ETH/UCY).
    pub frame_step: i64,
    /// Scale of the map into the world.
    pub scale: f64,
    /// Offset of the map into the world.
    pub offset: Point2,
}

impl ReplaySource {
    /// The frame id of step `t`; `None` where it does not fit in an `i64` (a track at the
    /// edge of the frame ids must not wrap around, or panic in a debug build).
    pub fn frame(&self, t: i64) -> Option<i64> {
        self.frame_step
            .checked_mul(t)
            .and_then(|d| self.frame_start.checked_add(d))
    }

    /// Maps a position of the tracks into the world.
    pub fn map(&self, p: Point2) -> Point2 {
        [
            self.scale * p[0] + self.offset[0],
            self.scale * p[1] + self.offset[1],
        ]
    }
}

/// One pedestrian's track from ETH/UCY tracks (read with `cpnav_predict::Tracks`).
///
/// Returns the positions at frames `frame_start + 10 k` for `k = -history ..` as long as the
/// pedestrian is present, each mapped by `source`, and how many lie before `frame_start`.
///
/// # Errors
/// [`SamplingError::Tracks`] for a pedestrian absent at `frame_start`;
/// [`SamplingError::BadParameter`] for a `frame_step` below 1 (0 would replay one frame
/// forever).
pub fn replay_track(
    tracks: &cpnav_predict::Tracks,
    file: &Path,
    source: &ReplaySource,
    history: usize,
) -> Result<(Vec<Point2>, usize)> {
    if source.frame_step < 1 {
        return Err(SamplingError::bad(
            "frame_step",
            source.frame_step,
            "must be >= 1",
        ));
    }
    let at = |f: i64| tracks.position(source.ped, f);
    if at(source.frame_start).is_none() {
        return Err(SamplingError::Tracks {
            file: file.to_path_buf(),
            line: 0,
            reason: format!(
                "pedestrian {} is not present at frame {}",
                source.ped, source.frame_start
            ),
        });
    }
    let mut before = Vec::new();
    for k in 1..=history as i64 {
        match source.frame(-k).and_then(at) {
            Some(p) => before.push(source.map(p)),
            None => break,
        }
    }
    before.reverse();
    let history_len = before.len();
    let mut positions = before;
    let mut t = 0;
    while let Some(p) = source.frame(t).and_then(at) {
        positions.push(source.map(p));
        t += 1;
    }
    Ok((positions, history_len))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_track_at_the_edge_of_the_frame_ids_replays_without_overflow() {
        let source = |frame_start: i64, frame_step: i64| ReplaySource {
            ped: 1,
            frame_start,
            frame_step,
            scale: 1.0,
            offset: [0.0, 0.0],
        };
        for frame in [i64::MAX, i64::MIN, i64::MAX - 3] {
            let text = format!("{frame} 1 2 3\n");
            let tracks = cpnav_predict::Tracks::from_reader(text.as_bytes(), "edge").unwrap();
            let (positions, before) =
                replay_track(&tracks, Path::new("edge"), &source(frame, 10), 8).unwrap();
            assert_eq!((positions, before), (vec![[2.0, 3.0]], 0));
        }
        let tracks = cpnav_predict::Tracks::from_reader("0 1 2 3\n".as_bytes(), "z").unwrap();
        let e = replay_track(&tracks, Path::new("z"), &source(0, 0), 8).unwrap_err();
        assert!(matches!(e, SamplingError::BadParameter { .. }), "{e}");
        assert_eq!(source(i64::MAX, 10).frame(1), None);
        assert_eq!(source(5, 10).frame(-1), Some(-5));
    }

    fn scripted(path: Vec<Point2>) -> MovingObstacle {
        MovingObstacle {
            radius: 0.5,
            motion: ObstacleMotion::Scripted { path },
        }
    }

    #[test]
    fn simulate_refuses_what_validate_refuses_and_huge_runs() {
        let mut rng = crate::rng_from_seed(0);
        let key = |e: SamplingError| match e {
            SamplingError::BadParameter { name, .. } => name,
            other => panic!("{other}"),
        };
        // an empty path indexed path[len - 1] and panicked
        let e = scripted(vec![]).simulate(2, 5, None, &mut rng).unwrap_err();
        assert_eq!(key(e), "obstacle.path");
        let mut bad_radius = scripted(vec![[0.0, 0.0]]);
        bad_radius.radius = f64::NAN;
        let e = bad_radius.simulate(2, 5, None, &mut rng).unwrap_err();
        assert_eq!(key(e), "obstacle.radius");
        let empty_track = MovingObstacle {
            radius: 0.5,
            motion: ObstacleMotion::Replay {
                positions: vec![],
                history_len: 0,
                source: None,
            },
        };
        let e = empty_track.simulate(2, 5, None, &mut rng).unwrap_err();
        assert_eq!(key(e), "obstacle.positions");
        // usize::MAX steps aborted on allocation (and overflowed history + steps + 1)
        for (history, steps) in [(0, crate::MAX_CELLS), (2, usize::MAX), (usize::MAX, 1)] {
            let e = scripted(vec![[0.0, 0.0]])
                .simulate(history, steps, None, &mut rng)
                .unwrap_err();
            assert_eq!(key(e), "steps");
        }
        let ok = scripted(vec![[0.0, 0.0], [1.0, 0.0]])
            .simulate(1, 3, None, &mut rng)
            .expect("valid");
        assert_eq!(
            ok.positions,
            vec![[0.0, 0.0], [0.0, 0.0], [1.0, 0.0], [1.0, 0.0], [1.0, 0.0]]
        );
    }
}
