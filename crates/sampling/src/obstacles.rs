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
//!   frames), scaled and shifted into the world.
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
        match &self.motion {
            ObstacleMotion::Scripted { path } => {
                if path.is_empty() {
                    return Err(SamplingError::bad(
                        format!("{name}.path"),
                        "[]",
                        "needs at least one position",
                    ));
                }
                path.iter().try_for_each(|p| finite_pt("path", p))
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
                positions.iter().try_for_each(|p| finite_pt("positions", p))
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
    pub fn simulate(
        &self,
        history: usize,
        steps: usize,
        bounds: Option<&Bounds>,
        rng: &mut ChaCha8Rng,
    ) -> TrueTrajectory {
        let total = history + steps + 1;
        let positions = match &self.motion {
            ObstacleMotion::Scripted { path } => (0..total)
                .map(|k| path[k.saturating_sub(history).min(path.len() - 1)])
                .collect(),
            ObstacleMotion::Replay {
                positions,
                history_len,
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
                    out.push(p);
                }
                out
            }
        };
        TrueTrajectory { history, positions }
    }
}

/// Reads one pedestrian's track from an ETH/UCY file (`frame ped x y`, whitespace separated).
///
/// Returns the positions at frames `frame_start + 10 k` for `k = -history ..` as long as the
/// pedestrian is present, each mapped by `p -> scale * p + offset`, and how many lie before
/// `frame_start`.
///
/// # Errors
/// [`SamplingError::Tracks`] for an unreadable file, a malformed line, or a pedestrian absent
/// at `frame_start`.
pub fn read_track(
    path: &Path,
    ped: i64,
    frame_start: i64,
    history: usize,
    scale: f64,
    offset: Point2,
) -> Result<(Vec<Point2>, usize)> {
    let err = |line: usize, reason: String| SamplingError::Tracks {
        file: path.to_path_buf(),
        line,
        reason,
    };
    let text = std::fs::read_to_string(path).map_err(|e| err(0, e.to_string()))?;
    let mut by_frame = std::collections::BTreeMap::new();
    for (i, line) in text.lines().enumerate() {
        let line_no = i + 1;
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let cols: Vec<&str> = line.split_whitespace().collect();
        if cols.len() != 4 {
            return Err(err(
                line_no,
                format!("expected 4 columns, found {}", cols.len()),
            ));
        }
        let num = |c: usize| -> Result<f64> {
            cols[c]
                .parse::<f64>()
                .ok()
                .filter(|x| x.is_finite())
                .ok_or_else(|| {
                    err(
                        line_no,
                        format!("column {}: {:?} is not a finite number", c + 1, cols[c]),
                    )
                })
        };
        let (frame, id, x, y) = (num(0)?, num(1)?, num(2)?, num(3)?);
        if id as i64 == ped {
            by_frame.insert(
                frame.round() as i64,
                [scale * x + offset[0], scale * y + offset[1]],
            );
        }
    }
    if !by_frame.contains_key(&frame_start) {
        return Err(err(
            0,
            format!("pedestrian {ped} is not present at frame {frame_start}"),
        ));
    }
    let mut before = Vec::new();
    for k in 1..=history as i64 {
        match by_frame.get(&(frame_start - 10 * k)) {
            Some(&p) => before.push(p),
            None => break,
        }
    }
    before.reverse();
    let history_len = before.len();
    let mut positions = before;
    let mut f = frame_start;
    while let Some(&p) = by_frame.get(&f) {
        positions.push(p);
        f += 10;
    }
    Ok((positions, history_len))
}
