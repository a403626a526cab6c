//! ACP-MPC: receding-horizon sampling model-predictive control of the robot itself against
//! the conformally inflated forecasts.
//!
//! ACP-RRT and CP-SIPP plan holonomically and the unicycle then tracks their plans, so the
//! executed motion leaves the certified one (it turns at most 0.28 rad per step). ACP-MPC plans
//! in the robot's own commands instead, so the step it executes is exactly the step it
//! certified. Every step it scores a fixed set of command sequences over the prediction
//! horizon `H = 12`, integrated exactly (the unicycle's arcs, [`integrate_unicycle`]):
//!
//! ```text
//! unicycle:  (v1, w1) on a 9 x 9 grid of [-0.8, 0.8] m/s x [-0.7, 0.7] rad/s held for steps 1..=4,
//!            then (v2, w2) on a 5 x 5 grid of the same box for steps 5..=12   (2025 sequences)
//! holonomic: a velocity held for steps 1..=4, then another: standing or 0.4 / 0.8 m/s
//!            in one of 16 headings, then standing or 0.8 m/s in one of 16     (561 sequences)
//! ```
//!
//! (the grids contain standing still and turning in place). A sequence's position `x_h` at
//! step `h` keeps the margin of scale `s` when
//!
//! ```text
//! |x_h - pred_i(h)| >= 0.4 + 1/sqrt 2 + s r_t(h)   for every forecast pedestrian i,
//! ```
//!
//! (with the normalized score of [`crate::first_seen`], `s rho(h) r_t(h)` around a pedestrian
//! forecast standing) and `x_h` lies in the navigable area; its *certified horizon* `c` is the
//! number of leading steps that keep it. As CP-SIPP, the step is planned at full margin when
//! some sequence has `c >= 1`; ACP-MPC then picks, among the sequences with
//! `c >= min(D, c_max)` (`D =` [`MpcSettings::depth`], `c_max` the best `c` of any sequence),
//! the one of least cost
//!
//! ```text
//! J = (1/H) sum_h max(0, |x_h - goal| - 0.5) - b c        (b = MpcSettings::certified_bonus)
//! ```
//!
//! (mean distance to a point 0.1 m inside the goal's tolerance over the whole horizon, so
//! early progress counts; a bonus per certified step, so a longer certificate wins near-ties;
//! ties: the first sequence in the grid order). With a *clear depth* `C > 0`
//! ([`MpcSettings::clear_depth`]), when some of those sequences keeps clear of the raw
//! forecasts (`|x_h - pred_i(h)| >= 0.4 + 1/sqrt 2`, no conformal margin) over its first `C`
//! steps, only those are chosen from: past its certificate the plan does not run into a
//! forecast (with perfect forecasts this is ECP-MPC's rule of keeping clear over the whole
//! horizon, without its standing still when nothing is). It executes the first step of the
//! chosen sequence and replans. When no sequence keeps the full margin for one step, the rungs
//! of the degraded-operation policy are tried in order: `shrink:S` repeats the choice with the
//! radii scaled by `S` (0: the raw forecasts), `wait` is already a candidate (standing still
//! is in every grid), and `escape` takes the sequence that violates the full margin least over
//! its first two steps (the largest `min_h (min_i |x_h - pred_i(h)| - 0.4 - 1/sqrt 2 -
//! r_t(h))`, `h = 1, 2`, in metres, `rho(h) r_t(h)` around a first-seen pedestrian; an
//! infinite radius counts as 0 there; ties: standing still, then the grid order). With no rung left, or with no horizon at all, the robot stands still, labelled
//! `stuck`. A forecast shorter than the horizon holds its last point. Nothing is random: the
//! same inputs give the same command.

use crate::crowd::{Forecast, ForecastKind};
use crate::error::{CrowdError, Result};
use crate::protocol::{COLLISION_DISTANCE, MAX_SPEED, MAX_TURN_RATE, Pose, STEP_SECONDS};
use crate::robot::{Command, RobotModel, integrate_unicycle};
use cpnav_conformal::Point2;
use cpnav_conformal::online::MAX_HORIZONS;
use cpnav_sampling::{Bounds, Fallback, Guarantee, scaled_radius};
use std::cell::Cell;

/// The cost's aim inside the goal: distances below this count as 0 (m).
const GOAL_AIM: f64 = 0.5;

/// Settings of ACP-MPC (module docs).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct MpcSettings {
    /// Steps the first command is held (the rest of the horizon holds the second).
    pub first_steps: usize,
    /// The certificate depth `D` a chosen sequence should reach (at most the best available).
    pub depth: usize,
    /// `b`: the cost bonus per certified step (m).
    pub certified_bonus: f64,
    /// `C`: when some sequence that meets the certificate depth also keeps clear of the raw
    /// forecasts (no conformal margin) over its first `C` steps, only those are chosen from
    /// (0: off; at most `H`).
    pub clear_depth: usize,
}

impl Default for MpcSettings {
    /// `first_steps = 4`, `depth = 6`, `certified_bonus = 0.1`, `clear_depth = 0` (measured in
    /// `docs/crowd.md`).
    fn default() -> Self {
        MpcSettings {
            first_steps: 4,
            depth: 6,
            certified_bonus: 0.1,
            clear_depth: 0,
        }
    }
}

/// One ACP-MPC step.
#[derive(Debug, Clone, PartialEq)]
pub struct MpcPlan {
    /// The command of the first step. The holonomic robot keeps only its speed here
    /// ([`Command::linear`]); its direction is `positions[1] - positions[0]`, which a run
    /// steps to.
    pub command: Command,
    /// The chosen sequence's positions at steps `0..=H`.
    pub positions: Vec<Point2>,
    /// The guarantee of the step.
    pub guarantee: Guarantee,
    /// The radii the choice kept, `[h - 1]` (0 on an escape or stuck step).
    pub used: Vec<f64>,
    /// The radii issued at the chosen sequence's positions, `[h - 1]` (the issued radii
    /// themselves unless a radius depends on the position, as the egocentric score's).
    pub issued: Vec<f64>,
    /// The chosen sequence's certified horizon under those radii.
    pub certified: usize,
    /// Sequences scored.
    pub candidates: usize,
}

/// A command sequence: the first command, and the poses at steps `1..=H`.
struct Sequence {
    first: Command,
    poses: Vec<Pose>,
}

fn grid(n: usize, max: f64) -> impl Iterator<Item = f64> {
    (0..n).map(move |i| max * (2.0 * i as f64 / (n - 1) as f64 - 1.0))
}

/// The holonomic robot's velocities: standing, then `speeds` in `headings` headings.
fn velocities(speeds: &[f64], headings: usize) -> Vec<[f64; 2]> {
    let mut out = vec![[0.0, 0.0]];
    for &s in speeds {
        for k in 0..headings {
            let a = std::f64::consts::TAU * k as f64 / headings as f64;
            out.push([s * a.cos(), s * a.sin()]);
        }
    }
    out
}

/// Commands per axis of the grid [`one_step_reach`] integrates (the unicycle: 41 x 41, speeds
/// 0.04 m/s and turn rates 0.035 rad/s apart).
pub const REACH_GRID: usize = 41;

/// Where the robot can be one step (0.4 s) after `pose`, on a fine grid of its commands: the
/// unicycle's [`REACH_GRID`] x [`REACH_GRID`] grid of `[-0.8, 0.8]` m/s x `[-0.7, 0.7]`
/// rad/s (exact arcs); the holonomic robot standing, or at 0.1, 0.2, ..., 0.8 m/s in one of 64
/// headings. A run uses it to tell a collision the step could have avoided from one it could
/// not ([`CrowdStep::cornered`](crate::CrowdStep::cornered)); a grid, so a gap narrower than
/// its spacing can be missed.
///
/// # Example
/// ```
/// use cpnav_crowd::{Pose, RobotModel, REACH_GRID, one_step_reach};
/// let ends = one_step_reach(Pose { x: 0.0, y: 0.0, heading: 0.0 }, RobotModel::Unicycle);
/// assert_eq!(ends.len(), REACH_GRID * REACH_GRID);
/// // full speed ahead, full speed in reverse, and standing still are among them
/// for end in [[0.32, 0.0], [-0.32, 0.0], [0.0, 0.0]] {
///     assert!(ends.iter().any(|e| (e[0] - end[0]).hypot(e[1] - end[1]) < 1e-12));
/// }
/// assert!(ends.iter().all(|e| e[0].hypot(e[1]) <= 0.32 + 1e-12));
/// let holonomic = one_step_reach(Pose { x: 0.0, y: 0.0, heading: 0.0 }, RobotModel::Holonomic);
/// assert_eq!(holonomic.len(), 1 + 8 * 64);
/// ```
pub fn one_step_reach(pose: Pose, model: RobotModel) -> Vec<Point2> {
    match model {
        RobotModel::Unicycle => grid(REACH_GRID, MAX_SPEED)
            .flat_map(|v| {
                grid(REACH_GRID, MAX_TURN_RATE).map(move |w| {
                    let c = Command {
                        linear: v,
                        angular: w,
                    };
                    integrate_unicycle(pose, c, STEP_SECONDS).position()
                })
            })
            .collect(),
        RobotModel::Holonomic => {
            let speeds: Vec<f64> = (1..=8).map(|i| MAX_SPEED * f64::from(i) / 8.0).collect();
            velocities(&speeds, 64)
                .into_iter()
                .map(|v| [pose.x + v[0] * STEP_SECONDS, pose.y + v[1] * STEP_SECONDS])
                .collect()
        }
    }
}

fn sequences(pose: Pose, model: RobotModel, horizon: usize, first_steps: usize) -> Vec<Sequence> {
    let k1 = first_steps.clamp(1, horizon.max(1));
    let mut out = Vec::new();
    match model {
        RobotModel::Unicycle => {
            for v1 in grid(9, MAX_SPEED) {
                for w1 in grid(9, MAX_TURN_RATE) {
                    let c1 = Command {
                        linear: v1,
                        angular: w1,
                    };
                    let head: Vec<Pose> = (1..=k1.min(horizon))
                        .map(|j| integrate_unicycle(pose, c1, STEP_SECONDS * j as f64))
                        .collect();
                    let mid = integrate_unicycle(pose, c1, STEP_SECONDS * k1 as f64);
                    for v2 in grid(5, MAX_SPEED) {
                        for w2 in grid(5, MAX_TURN_RATE) {
                            let c2 = Command {
                                linear: v2,
                                angular: w2,
                            };
                            let mut poses = head.clone();
                            poses.extend((k1 + 1..=horizon).map(|j| {
                                integrate_unicycle(mid, c2, STEP_SECONDS * (j - k1) as f64)
                            }));
                            out.push(Sequence { first: c1, poses });
                        }
                    }
                }
            }
        }
        RobotModel::Holonomic => {
            let at = |p: Pose, v: [f64; 2], steps: usize| {
                let tau = STEP_SECONDS * steps as f64;
                let heading = if v[0] == 0.0 && v[1] == 0.0 {
                    p.heading
                } else {
                    v[1].atan2(v[0])
                };
                Pose {
                    x: p.x + v[0] * tau,
                    y: p.y + v[1] * tau,
                    heading,
                }
            };
            for v1 in velocities(&[0.5 * MAX_SPEED, MAX_SPEED], 16) {
                let mid = at(pose, v1, k1);
                for v2 in velocities(&[MAX_SPEED], 16) {
                    let poses = (1..=horizon)
                        .map(|j| {
                            if j <= k1 {
                                at(pose, v1, j)
                            } else {
                                at(mid, v2, j - k1)
                            }
                        })
                        .collect();
                    out.push(Sequence {
                        first: Command {
                            linear: v1[0].hypot(v1[1]),
                            angular: 0.0,
                        },
                        poses,
                    });
                }
            }
        }
    }
    out
}

/// Plans one ACP-MPC step from `pose` (module docs): `issued[h - 1]` is the conformal radius
/// of horizon `h`, `fallback` the degraded-operation policy. With no radii (`issued` empty)
/// the robot stands still, [`Guarantee::Stuck`].
///
/// # Errors
/// As [`plan_mpc_step_with`]: more than [`MAX_HORIZONS`] radii.
///
/// # Example
/// ```
/// use cpnav_crowd::{Forecast, ForecastKind, MpcSettings, Pose, RobotModel, plan_mpc_step};
/// use cpnav_sampling::{Bounds, Guarantee};
/// // a pedestrian standing 3 m ahead of the robot, on its way to the goal
/// let ped = Forecast { ped: 1, observed: [3.0, 0.0], path: vec![[3.0, 0.0]; 12], kind: ForecastKind::Model };
/// let area = Bounds::new([-10.0, -10.0], [10.0, 10.0])?;
/// let pose = Pose { x: 0.0, y: 0.0, heading: 0.0 };
/// let plan = plan_mpc_step(pose, RobotModel::Unicycle, [6.0, 0.0], &[ped], &[0.3; 12], &area,
///     &cpnav_sampling::DEFAULT_FALLBACK, &MpcSettings::default())?;
/// assert_eq!(plan.guarantee, Guarantee::Full);
/// assert!(plan.certified >= 6);
/// // every certified position keeps 0.4 + 1/sqrt 2 + 0.3 from the pedestrian
/// for x in &plan.positions[1..=plan.certified] {
///     assert!((x[0] - 3.0).hypot(x[1]) >= 0.4 + std::f64::consts::FRAC_1_SQRT_2 + 0.3);
/// }
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[expect(
    clippy::too_many_arguments,
    reason = "one step's inputs: pose, robot, goal, forecasts, radii, area, policy, settings"
)]
pub fn plan_mpc_step(
    pose: Pose,
    model: RobotModel,
    goal: Point2,
    forecasts: &[Forecast],
    issued: &[f64],
    area: &Bounds,
    fallback: &[Fallback],
    settings: &MpcSettings,
) -> Result<MpcPlan> {
    plan_mpc_step_with(
        pose,
        model,
        goal,
        forecasts,
        issued.len(),
        &|h: usize, _: Point2| issued[h - 1],
        &[],
        area,
        fallback,
        settings,
    )
}

/// [`plan_mpc_step`] over `horizon` steps with a radius that may depend on the position:
/// `radius(h, x)` is the conformal radius of horizon `h` at position `x` (e.g.
/// [`EgocentricConformal::radius`](crate::EgocentricConformal::radius)). It is asked only for
/// the positions the choice needs, once each. A `horizon` of 0 stands still,
/// [`Guarantee::Stuck`].
///
/// `first_seen[h - 1]` (the normalized score's scale `rho(h)`, [`crate::first_seen`])
/// multiplies the radius around a pedestrian forecast standing; empty: 1. Clearances are then
/// counted in units of each pedestrian's scale: `x_h` keeps the margin when
/// `(|x_h - pred_i(h)| - 0.4 - 1/sqrt 2) / rho_i(h) >= r_t(h)` for every `i` (`rho_i(h)` is
/// `rho(h)` for a pedestrian forecast standing, 1 for the others); the escape rung's violation
/// stays in metres, `min_i (|x_h - pred_i(h)| - 0.4 - 1/sqrt 2 - rho_i(h) r_t(h))`.
///
/// # Errors
/// [`CrowdError::BadParameter`] naming `horizon` for a horizon over [`MAX_HORIZONS`] (the
/// online layer's cap; the candidates hold `horizon` poses each, so `usize::MAX` aborted on
/// allocation); naming `first-seen scale` for a non-empty scale without one finite value
/// `> 0` per horizon.
#[expect(
    clippy::too_many_arguments,
    reason = "one step's inputs: pose, robot, goal, forecasts, horizon, radius, scale, area, policy, settings"
)]
pub fn plan_mpc_step_with(
    pose: Pose,
    model: RobotModel,
    goal: Point2,
    forecasts: &[Forecast],
    horizon: usize,
    radius: &impl Fn(usize, Point2) -> f64,
    first_seen: &[f64],
    area: &Bounds,
    fallback: &[Fallback],
    settings: &MpcSettings,
) -> Result<MpcPlan> {
    if horizon > MAX_HORIZONS {
        return Err(CrowdError::bad(
            "horizon",
            horizon,
            format!("must be at most {MAX_HORIZONS}"),
        ));
    }
    if horizon > 0 && !first_seen.is_empty() {
        crate::first_seen::check_scale(first_seen, horizon)?;
    }
    let h = horizon;
    let seqs = sequences(pose, model, h, settings.first_steps);
    // clearance[k * h + j]: sequence k's distance at step j + 1 to the nearest forecast, less
    // the collision distance, in units of the pedestrian's scale (-inf outside the area)
    let at = Forecast::per_step(forecasts, h);
    // the forecasts by index in each step's positions (`per_step` keeps the forecasts' order
    // and drops those with an empty path), for their region's scale
    let kept: Vec<&Forecast> = forecasts.iter().filter(|f| !f.path.is_empty()).collect();
    let scale = |i: usize, j: usize| kept[i].region_scale(first_seen, j + 1);
    let scaled = !first_seen.is_empty() && kept.iter().any(|f| f.kind == ForecastKind::Standing);
    let mut clearance = Vec::with_capacity(seqs.len() * h);
    for s in &seqs {
        for (j, (x, peds)) in s.poses.iter().zip(&at).enumerate() {
            let c = if !area.contains(x.position()) {
                f64::NEG_INFINITY
            } else if scaled {
                peds.iter()
                    .enumerate()
                    .map(|(i, q)| {
                        ((x.x - q[0]).hypot(x.y - q[1]) - COLLISION_DISTANCE) / scale(i, j)
                    })
                    .fold(f64::INFINITY, f64::min)
            } else {
                // one square root per position, not per pedestrian: the hot path
                peds.iter()
                    .map(|q| (x.x - q[0]).powi(2) + (x.y - q[1]).powi(2))
                    .fold(f64::INFINITY, f64::min)
                    .sqrt()
                    - COLLISION_DISTANCE
            };
            clearance.push(c);
        }
    }
    let row = |k: usize| &clearance[k * h..(k + 1) * h];
    // the issued radius at sequence k's position j + 1, asked once (NaN: not yet)
    let memo: Vec<Cell<f64>> = vec![Cell::new(f64::NAN); seqs.len() * h];
    let issued_at = |k: usize, j: usize| -> f64 {
        let cell = &memo[k * h + j];
        if cell.get().is_nan() {
            cell.set(radius(j + 1, seqs[k].poses[j].position()));
        }
        cell.get()
    };
    // the chosen sequence k, its radii kept at `scale` of the issued ones (0: none kept)
    let out = |k: usize, guarantee, scale: f64, certified| {
        let s: &Sequence = &seqs[k];
        let mut positions = Vec::with_capacity(h + 1);
        positions.push(pose.position());
        positions.extend(s.poses.iter().map(Pose::position));
        let issued: Vec<f64> = (0..h).map(|j| issued_at(k, j)).collect();
        MpcPlan {
            command: s.first,
            positions,
            guarantee,
            used: issued.iter().map(|&r| scaled_radius(r, scale)).collect(),
            issued,
            certified,
            candidates: seqs.len(),
        }
    };
    // the certified horizon of sequence k at a scale of the radii (a negative clearance
    // fails whatever the radius, which is never negative, so it is not asked for)
    let certified_at = |k: usize, scale: f64| {
        row(k)
            .iter()
            .enumerate()
            .take_while(|&(j, &c)| c >= 0.0 && c >= scaled_radius(issued_at(k, j), scale))
            .count()
    };
    let choose = |scale: f64| -> Option<(usize, usize)> {
        let certified: Vec<usize> = (0..seqs.len()).map(|k| certified_at(k, scale)).collect();
        let best = certified.iter().copied().max().unwrap_or(0);
        if best == 0 {
            return None;
        }
        let need = settings.depth.clamp(1, h).min(best);
        // clear of the raw forecasts over the first `clear_depth` steps (a clearance does not
        // depend on the radii), when some sequence that meets the depth is
        let depth = settings.clear_depth.min(h);
        let clear = |k: usize| row(k)[..depth].iter().all(|&c| c >= 0.0);
        let only_clear = depth > 0 && (0..seqs.len()).any(|k| certified[k] >= need && clear(k));
        let mut pick: Option<(f64, usize)> = None;
        for (k, s) in seqs.iter().enumerate() {
            if certified[k] < need || (only_clear && !clear(k)) {
                continue;
            }
            let cost = s
                .poses
                .iter()
                .map(|x| ((x.x - goal[0]).hypot(x.y - goal[1]) - GOAL_AIM).max(0.0))
                .sum::<f64>()
                / h as f64
                - settings.certified_bonus * certified[k] as f64;
            if pick.is_none_or(|(c, _)| cost < c) {
                pick = Some((cost, k));
            }
        }
        pick.map(|(_, k)| (k, certified[k]))
    };
    // the first standing sequence of the grid (standing still is in every grid)
    let still = seqs
        .iter()
        .position(|s| s.first.linear == 0.0 && s.first.angular == 0.0)
        .unwrap_or(0);
    let stand = |guarantee| {
        let mut plan = out(still, guarantee, 0.0, 0);
        plan.positions = vec![pose.position(); h + 1];
        plan.issued = (1..=h).map(|j| radius(j, pose.position())).collect();
        plan
    };
    if h == 0 {
        return Ok(stand(Guarantee::Stuck));
    }
    if let Some((k, c)) = choose(1.0) {
        return Ok(out(k, Guarantee::Full, 1.0, c));
    }
    for rung in fallback {
        match *rung {
            // standing still is a candidate of every choice
            Fallback::Wait => {}
            Fallback::Shrink { scale } => {
                if let Some((k, c)) = choose(scale) {
                    return Ok(out(k, Guarantee::Degraded { scale }, scale, c));
                }
            }
            Fallback::Escape => {
                // the least violation of the full margin over the first two steps, in metres
                // (an infinite radius counts as 0 there; a first-seen pedestrian's margin is
                // its scale times the radius); ties go to standing still, then to the first
                // sequence in the grid order
                let margin = |k: usize, j: usize| {
                    let r = issued_at(k, j);
                    if r.is_finite() { r } else { 0.0 }
                };
                let violation = |k: usize| {
                    (0..h.min(2))
                        .map(|j| {
                            let x = seqs[k].poses[j];
                            if !scaled || !area.contains(x.position()) {
                                return row(k)[j] - margin(k, j);
                            }
                            at[j]
                                .iter()
                                .enumerate()
                                .map(|(i, q)| {
                                    (x.x - q[0]).hypot(x.y - q[1])
                                        - COLLISION_DISTANCE
                                        - scale(i, j) * margin(k, j)
                                })
                                .fold(f64::INFINITY, f64::min)
                        })
                        .fold(f64::INFINITY, f64::min)
                };
                let mut pick = (violation(still), still);
                for k in 0..seqs.len() {
                    let c = violation(k);
                    if c > pick.0 {
                        pick = (c, k);
                    }
                }
                return Ok(out(pick.1, Guarantee::Escape, 0.0, 0));
            }
        }
    }
    // stuck: stand still
    Ok(stand(Guarantee::Stuck))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::protocol::MAX_SPEED;

    fn standing(ped: i64, at: Point2) -> Forecast {
        Forecast {
            ped,
            observed: at,
            path: vec![at; 12],
            kind: ForecastKind::Model,
        }
    }

    fn area() -> Bounds {
        Bounds::new([-20.0, -20.0], [20.0, 20.0]).expect("area")
    }

    /// One unicycle step in the test area with the default settings.
    fn unicycle(
        pose: Pose,
        goal: Point2,
        forecasts: &[Forecast],
        radii: &[f64],
        fallback: &[Fallback],
    ) -> MpcPlan {
        plan_mpc_step(
            pose,
            RobotModel::Unicycle,
            goal,
            forecasts,
            radii,
            &area(),
            fallback,
            &MpcSettings::default(),
        )
        .expect("plan")
    }

    const ORIGIN: Pose = Pose {
        x: 0.0,
        y: 0.0,
        heading: 0.0,
    };

    #[test]
    fn every_sequence_respects_the_unicycle_limits_and_the_first_step_is_the_command() {
        let seqs = sequences(ORIGIN, RobotModel::Unicycle, 12, 4);
        assert_eq!(seqs.len(), 81 * 25);
        for s in &seqs {
            assert!(s.first.linear.abs() <= MAX_SPEED + 1e-12);
            assert!(s.first.angular.abs() <= MAX_TURN_RATE + 1e-12);
            assert_eq!(
                s.poses[0],
                integrate_unicycle(ORIGIN, s.first, STEP_SECONDS)
            );
            let mut prev = ORIGIN;
            for p in &s.poses {
                assert!((p.x - prev.x).hypot(p.y - prev.y) <= MAX_SPEED * STEP_SECONDS + 1e-9);
                prev = *p;
            }
        }
        assert!(
            seqs.iter()
                .any(|s| s.poses.iter().all(|p| p.position() == [0.0, 0.0]))
        );
    }

    #[test]
    fn a_clear_way_drives_straight_at_the_goal_at_full_speed() {
        let p = unicycle(ORIGIN, [8.0, 0.0], &[], &[0.5; 12], &[]);
        assert_eq!(p.guarantee, Guarantee::Full);
        assert_eq!(p.certified, 12);
        assert_eq!(
            p.command,
            Command {
                linear: MAX_SPEED,
                angular: 0.0
            }
        );
    }

    #[test]
    fn a_robot_inside_every_margin_degrades_then_escapes_away_from_the_pedestrian() {
        // a pedestrian 1.0 m ahead, inside the collision distance 1.107 already
        let ped = standing(1, [1.0, 0.0]);
        let radii = [2.0; 12];
        let run = |fallback: &[Fallback]| {
            unicycle(
                ORIGIN,
                [5.0, 0.0],
                std::slice::from_ref(&ped),
                &radii,
                fallback,
            )
        };
        // half the radius: 1.107 + 1.0 from the pedestrian is out of a step's reach
        let p = run(&[Fallback::Shrink { scale: 0.5 }, Fallback::Escape]);
        assert_eq!(p.guarantee, Guarantee::Escape);
        assert_eq!(p.used, vec![0.0; 12]);
        assert!(p.positions[1][0] < 0.0, "{:?}", p.positions[1]);
        // the raw forecasts: a reverse step keeps 1.107 from it
        let p = run(&[Fallback::Shrink { scale: 0.0 }]);
        assert_eq!(p.guarantee, Guarantee::Degraded { scale: 0.0 });
        let x = p.positions[1];
        assert!((x[0] - 1.0).hypot(x[1]) >= COLLISION_DISTANCE);
        // no rung left: stuck, standing
        let p = run(&[]);
        assert_eq!(p.guarantee, Guarantee::Stuck);
        assert_eq!(p.positions[1], [0.0, 0.0]);
        assert_eq!(p.command, Command::default());
    }

    #[test]
    fn no_horizon_stands_still_and_a_short_forecast_holds_its_last_point() {
        let p = unicycle(ORIGIN, [8.0, 0.0], &[], &[], &[]);
        assert_eq!(p.guarantee, Guarantee::Stuck);
        assert_eq!(p.command, Command::default());
        assert_eq!(p.positions, vec![[0.0, 0.0]]);
        // a pedestrian forecast for one step only, standing 2 m ahead on the way to the goal:
        // held there at every later step, so no certified position comes near it
        let ped = Forecast {
            ped: 1,
            observed: [2.0, 0.0],
            path: vec![[2.0, 0.0]],
            kind: ForecastKind::Model,
        };
        let p = unicycle(ORIGIN, [8.0, 0.0], &[ped], &[0.3; 12], &[]);
        assert_eq!(p.guarantee, Guarantee::Full);
        for x in &p.positions[1..=p.certified] {
            assert!((x[0] - 2.0).hypot(x[1]) >= COLLISION_DISTANCE + 0.3 - 1e-9);
        }
    }

    #[test]
    fn an_escape_with_every_sequence_alike_stands_still() {
        // a robot 10 m outside the navigable area: no position of any sequence is in it, so
        // nothing certifies, every sequence violates the margin alike (-inf), and the tie goes
        // to standing still rather than the grid's first (full reverse, turning)
        let outside = Pose {
            x: 30.0,
            y: 0.0,
            heading: 0.0,
        };
        let p = unicycle(
            outside,
            [8.0, 0.0],
            &[standing(1, [25.0, 0.0])],
            &[0.3; 12],
            &[Fallback::Escape],
        );
        assert_eq!(p.guarantee, Guarantee::Escape);
        assert_eq!(p.command, Command::default());
    }

    #[test]
    fn escape_takes_the_least_violation_of_the_full_margin_over_two_steps() {
        // a pedestrian forecast right beside the robot in one step and on its other side in
        // two, with a small radius at h = 1 and a large one at h = 2: nothing certifies, and
        // the raw forecasts' farthest step (a compromise) is not the least violation
        let mut path = vec![[0.5, 0.3], [-1.2, 0.0]];
        path.resize(12, [-1.2, 0.0]);
        let peds = [Forecast {
            ped: 1,
            observed: [0.5, 0.3],
            path,
            kind: ForecastKind::Model,
        }];
        let mut radii = vec![0.2, 4.0];
        radii.resize(12, 5.0);
        let pose = Pose {
            x: 0.0,
            y: 0.0,
            heading: 0.7,
        };
        let p = unicycle(pose, [5.0, 5.0], &peds, &radii, &[Fallback::Escape]);
        assert_eq!(p.guarantee, Guarantee::Escape);
        let value = |poses: &[Point2]| {
            poses
                .iter()
                .zip(&radii)
                .enumerate()
                .map(|(j, (x, r))| {
                    peds.iter()
                        .map(|f| (x[0] - f.path[j][0]).hypot(x[1] - f.path[j][1]))
                        .fold(f64::INFINITY, f64::min)
                        - COLLISION_DISTANCE
                        - r
                })
                .fold(f64::INFINITY, f64::min)
        };
        let chosen = value(&p.positions[1..3]);
        for s in sequences(pose, RobotModel::Unicycle, 12, 4) {
            let x: Vec<Point2> = s.poses[..2].iter().map(Pose::position).collect();
            assert!(value(&x) <= chosen + 1e-12);
        }
    }

    #[test]
    fn the_certificate_keeps_the_margin_at_every_certified_step() {
        let peds = [standing(1, [2.5, 0.3]), standing(2, [4.0, -1.5])];
        let radii: Vec<f64> = (1..=12).map(|h| 0.1 * h as f64).collect();
        for model in [RobotModel::Unicycle, RobotModel::Holonomic] {
            let p = plan_mpc_step(
                ORIGIN,
                model,
                [7.0, 0.0],
                &peds,
                &radii,
                &area(),
                &cpnav_sampling::DEFAULT_FALLBACK,
                &MpcSettings::default(),
            )
            .expect("plan");
            assert_eq!(p.guarantee, Guarantee::Full, "{model:?}");
            assert!(p.certified >= 6, "{model:?}: {}", p.certified);
            for h in 1..=p.certified {
                let x = p.positions[h];
                for f in &peds {
                    let q = f.path[h - 1];
                    assert!(
                        (x[0] - q[0]).hypot(x[1] - q[1]) >= COLLISION_DISTANCE + radii[h - 1],
                        "{model:?} h = {h}"
                    );
                }
            }
        }
    }

    #[test]
    fn horizons_over_the_cap_are_refused_and_zero_stands_still() {
        let plan = |h: usize| {
            plan_mpc_step_with(
                ORIGIN,
                RobotModel::Unicycle,
                [6.0, 0.0],
                &[],
                h,
                &|_: usize, _: Point2| 0.3,
                &[],
                &area(),
                &cpnav_sampling::DEFAULT_FALLBACK,
                &MpcSettings::default(),
            )
        };
        for h in [MAX_HORIZONS + 1, 1 << 40, usize::MAX] {
            let e = plan(h).unwrap_err();
            assert!(
                matches!(&e, CrowdError::BadParameter { name, .. } if name == "horizon"),
                "{h}: {e}"
            );
        }
        let still = plan(0).expect("plan");
        assert_eq!(still.guarantee, Guarantee::Stuck);
        assert_eq!(still.positions, vec![[0.0, 0.0]]);
        assert!(still.issued.is_empty() && still.used.is_empty());
        assert_eq!(plan(12).expect("plan").guarantee, Guarantee::Full);
    }

    #[test]
    fn positions_outside_the_area_are_never_certified() {
        // the goal lies outside the area: the robot stops at the edge
        let small = Bounds::new([-1.0, -1.0], [1.0, 1.0]).expect("area");
        let p = plan_mpc_step(
            ORIGIN,
            RobotModel::Holonomic,
            [5.0, 0.0],
            &[],
            &[0.1; 12],
            &small,
            &[],
            &MpcSettings::default(),
        )
        .expect("plan");
        for x in &p.positions[1..=p.certified] {
            assert!(small.contains(*x));
        }
        assert!(p.certified >= 6);
    }

    #[test]
    fn a_radius_per_position_is_kept_where_the_plan_goes_and_reported_there() {
        // a pedestrian standing 3 m ahead; the radius is 3 m left of the x axis, 0.1 m right
        // of it, so the way past on the right is the one that certifies far
        let peds = [standing(1, [3.0, 0.0])];
        let radius = |_: usize, x: Point2| if x[1] > 0.0 { 3.0 } else { 0.1 };
        let p = plan_mpc_step_with(
            ORIGIN,
            RobotModel::Unicycle,
            [6.0, 0.0],
            &peds,
            12,
            &radius,
            &[],
            &area(),
            &cpnav_sampling::DEFAULT_FALLBACK,
            &MpcSettings::default(),
        )
        .expect("plan");
        assert_eq!(p.guarantee, Guarantee::Full);
        assert!(p.certified >= 6, "{}", p.certified);
        for h in 1..=12 {
            let x = p.positions[h];
            assert_eq!(p.issued[h - 1], radius(h, x), "h {h}");
            assert_eq!(p.used[h - 1], p.issued[h - 1]);
        }
        for h in 1..=p.certified {
            let x = p.positions[h];
            let margin = COLLISION_DISTANCE + radius(h, x);
            assert!((x[0] - 3.0).hypot(x[1]) >= margin - 1e-9, "h {h}");
        }
        // it passes on the right
        assert!(p.positions[1..=p.certified].iter().all(|x| x[1] <= 0.0));
        // a radius that does not depend on the position plans as plan_mpc_step does
        let uniform = [0.3; 12];
        let a = unicycle(
            ORIGIN,
            [6.0, 0.0],
            &peds,
            &uniform,
            &cpnav_sampling::DEFAULT_FALLBACK,
        );
        let b = plan_mpc_step_with(
            ORIGIN,
            RobotModel::Unicycle,
            [6.0, 0.0],
            &peds,
            12,
            &|_: usize, _: Point2| 0.3,
            &[],
            &area(),
            &cpnav_sampling::DEFAULT_FALLBACK,
            &MpcSettings::default(),
        )
        .expect("plan");
        assert_eq!(a, b);
    }

    /// One unicycle step from the origin to `[6, 0]` with the default fallback, `first_seen`
    /// and `clear_depth`.
    fn with(
        forecasts: &[Forecast],
        radii: &[f64],
        first_seen: &[f64],
        clear_depth: usize,
    ) -> MpcPlan {
        let settings = MpcSettings {
            clear_depth,
            ..MpcSettings::default()
        };
        let policy = &cpnav_sampling::DEFAULT_FALLBACK;
        with_policy(forecasts, radii, first_seen, policy, &settings).expect("plan")
    }

    /// [`plan_mpc_step_with`] from the origin to `[6, 0]` with one radius per horizon.
    fn with_policy(
        forecasts: &[Forecast],
        radii: &[f64],
        first_seen: &[f64],
        fallback: &[Fallback],
        settings: &MpcSettings,
    ) -> Result<MpcPlan> {
        plan_mpc_step_with(
            ORIGIN,
            RobotModel::Unicycle,
            [6.0, 0.0],
            forecasts,
            radii.len(),
            &|h: usize, _: Point2| radii[h - 1],
            first_seen,
            &area(),
            fallback,
            settings,
        )
    }

    /// The radii `0.3` at `h = 1..=6` and infinite after: no certificate past 6 steps.
    fn six_steps() -> Vec<f64> {
        let mut r = vec![0.3; 6];
        r.resize(12, f64::INFINITY);
        r
    }

    fn distance(x: Point2, q: Point2) -> f64 {
        (x[0] - q[0]).hypot(x[1] - q[1])
    }

    #[test]
    fn the_clear_depth_keeps_the_plan_off_the_raw_forecasts_past_its_certificate() {
        // a pedestrian standing 3.5 m ahead on the way: certified for 6 steps, the straight
        // plan reaches its raw forecast at step 8
        let peds = [standing(1, [3.5, 0.0])];
        let plain = with(&peds, &six_steps(), &[], 0);
        let clear = with(&peds, &six_steps(), &[], 12);
        for p in [&plain, &clear] {
            assert_eq!(p.guarantee, Guarantee::Full);
            assert_eq!(p.certified, 6);
        }
        let hits = |p: &MpcPlan| {
            p.positions[1..]
                .iter()
                .any(|&x| distance(x, [3.5, 0.0]) < COLLISION_DISTANCE)
        };
        assert!(hits(&plain), "{:?}", plain.positions);
        assert!(!hits(&clear), "{:?}", clear.positions);
        // a depth of 6 asks nothing the certificate does not already give
        assert_eq!(with(&peds, &six_steps(), &[], 6), plain);
    }

    #[test]
    fn the_clear_depth_applies_to_a_degraded_choice_too() {
        // a pedestrian 1.6 m to the left: no position one step away keeps the full margin
        // 0.4 + 1/sqrt 2 + 0.8, half of it is kept; another standing 3.5 m ahead, reached by
        // the straight plan at step 8, past its certificate of 6 steps
        let peds = [standing(1, [0.0, 1.6]), standing(2, [3.5, 0.0])];
        let mut radii = vec![0.8; 6];
        radii.resize(12, f64::INFINITY);
        let shrink = [Fallback::Shrink { scale: 0.5 }];
        let plan = |clear_depth| {
            let settings = MpcSettings {
                clear_depth,
                ..MpcSettings::default()
            };
            with_policy(&peds, &radii, &[], &shrink, &settings).expect("plan")
        };
        let hits = |p: &MpcPlan| {
            p.positions[1..]
                .iter()
                .any(|&x| distance(x, [3.5, 0.0]) < COLLISION_DISTANCE)
        };
        let (plain, clear) = (plan(0), plan(12));
        for p in [&plain, &clear] {
            assert_eq!(p.guarantee, Guarantee::Degraded { scale: 0.5 });
            assert!(p.certified >= 1);
        }
        assert!(hits(&plain), "{:?}", plain.positions);
        assert!(!hits(&clear), "{:?}", clear.positions);
    }

    #[test]
    fn the_clear_depth_changes_nothing_when_no_certified_sequence_is_clear() {
        // from step 7 on, forecasts 1.5 m apart cover every place the robot can reach (no
        // point is farther than 1.06 m from one, inside the collision distance 1.107 m)
        let mut peds = Vec::new();
        for i in -4..=4 {
            for j in -4..=4 {
                let mut path = vec![[100.0, 100.0]; 6];
                path.resize(12, [1.5 * f64::from(i), 1.5 * f64::from(j)]);
                peds.push(Forecast::of(10 * i64::from(i) + i64::from(j), path));
            }
        }
        let plain = with(&peds, &six_steps(), &[], 0);
        assert_eq!(plain.guarantee, Guarantee::Full);
        assert_eq!(with(&peds, &six_steps(), &[], 12), plain);
    }

    #[test]
    fn a_first_seen_pedestrian_keeps_its_scale_times_the_radius() {
        let at = [3.0, 0.0];
        let first_seen = Forecast {
            kind: ForecastKind::Standing,
            ..standing(1, at)
        };
        let radii = [0.3; 12];
        let scale = [3.0; 12];
        let p = with(std::slice::from_ref(&first_seen), &radii, &scale, 0);
        assert_eq!(p.guarantee, Guarantee::Full);
        assert!(p.certified >= 6);
        for x in &p.positions[1..=p.certified] {
            assert!(distance(*x, at) >= COLLISION_DISTANCE + 0.9 - 1e-9, "{x:?}");
        }
        // the scale is the first-seen pedestrian's only: another keeps the radius itself
        let other = [standing(1, at)];
        assert_eq!(
            with(&other, &radii, &scale, 0),
            with(&other, &radii, &[], 0)
        );
        assert_ne!(p, with(std::slice::from_ref(&first_seen), &radii, &[], 0));
        // a scale needs one finite value > 0 per horizon
        for bad in [&[3.0; 11][..], &[0.0; 12], &[f64::NAN; 12]] {
            let policy = &cpnav_sampling::DEFAULT_FALLBACK;
            let e = with_policy(&other, &radii, bad, policy, &MpcSettings::default())
                .unwrap_err()
                .to_string();
            assert!(e.contains("first-seen scale"), "{e}");
        }
    }

    #[test]
    fn the_escape_rung_ranks_violations_in_metres_with_a_first_seen_scale() {
        // pedestrians forecast on either side of the robot: no sequence keeps the margin at
        // step 1, so the escape rung chooses; the one ahead was seen once (scale 3)
        let ahead = Forecast {
            kind: ForecastKind::Standing,
            ..standing(1, [0.5, 0.0])
        };
        let peds = [ahead, standing(2, [-0.6, 0.0])];
        let scale = [3.0; 12];
        let escape = [Fallback::Escape];
        let plan =
            with_policy(&peds, &[0.3; 12], &scale, &escape, &MpcSettings::default()).expect("plan");
        assert_eq!(plan.guarantee, Guarantee::Escape);
        // the least violation of each pedestrian's own margin over the first two steps, in
        // metres: the chosen sequence attains the best of every sequence's
        let violation = |at: &[Point2]| {
            (0..2)
                .map(|j| {
                    peds.iter()
                        .map(|f| {
                            distance(at[j], f.path[j])
                                - COLLISION_DISTANCE
                                - f.region_scale(&scale, j + 1) * 0.3
                        })
                        .fold(f64::INFINITY, f64::min)
                })
                .fold(f64::INFINITY, f64::min)
        };
        let best = sequences(ORIGIN, RobotModel::Unicycle, 12, 4)
            .iter()
            .map(|s| violation(&s.poses.iter().map(Pose::position).collect::<Vec<_>>()))
            .fold(f64::NEG_INFINITY, f64::max);
        assert_eq!(violation(&plan.positions[1..]), best);
        // it backs away from both, not into the first-seen pedestrian's forecast
        assert!(plan.positions[1][0] < 0.0, "{:?}", plan.positions);
    }
}
