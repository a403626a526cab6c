//! The planning problem of paper Problem 1 on a grid, and the exact per-step semantics of
//! `docs/discrete.md` (clearance, confidence, level, admissibility, cost).
//!
//! ```text
//! d(s, t) = min_i ( |s - p_i(t)| - radius_i ) - robot_radius
//! c(s, t) = #{ j : R_j(min(t, K)) <= d(s, t) } / (n + 1)
//! level(s, t) = the largest configured level <= c(s, t)
//! (s, t), t >= 1, admissible  <=>  s passable and level(s, t) exists and is >= c_min
//! J = sum_{j=1..k} ( (1 - gamma) - gamma ln level(s_j, j) )
//! ```
//!
//! [`Problem::evaluate`] applies these definitions directly, step by step, to any path: it is
//! what the CLI reports and what the tests use to recheck the planners.

use crate::error::{DiscreteError, Result};
use crate::grid::{Connectivity, Grid};
use cpnav_conformal::{CalibratedScores, ConfidenceForm, ConfidenceLevels, union_bound};

/// The largest supported horizon `T`.
pub const MAX_HORIZON: usize = 10_000_000;

/// The most obstacle-steps (obstacles x horizon) a problem may have (`docs/limits.md`): the
/// confidence field's index visits every obstacle at every time step, so this bounds its
/// build to well under a second. Berlin_1_256 with 200 obstacles and `H = 5000` is 10^6.
pub const MAX_OBSTACLE_STEPS: usize = 50_000_000;

/// A disc obstacle with a predicted centre trajectory.
#[derive(Debug, Clone, PartialEq)]
pub struct DiscObstacle {
    /// Disc radius (cell units, `>= 0`).
    pub radius: f64,
    /// Predicted centre at `t = 0, 1, 2, ...`, held at the last entry afterwards.
    pub path: Vec<[f64; 2]>,
}

impl DiscObstacle {
    /// The predicted centre at time `t` (the last entry after the end of the path). An
    /// obstacle without a path, which [`Problem::validate`] refuses, is nowhere (infinitely
    /// far): a problem built by hand and queried unvalidated panicked here.
    pub fn position(&self, t: usize) -> [f64; 2] {
        match self.path.len() {
            0 => [f64::INFINITY; 2],
            n => self.path[t.min(n - 1)],
        }
    }
}

/// The clearance term of one obstacle at a cell: `|s - p| - radius`, with
/// `|s - p| = sqrt(dx^2 + dy^2)`. Every part of the crate computes distances with this one
/// function, so the field, the planners and [`Problem::evaluate`] agree to the last bit.
#[inline]
pub fn obstacle_clearance(x: usize, y: usize, centre: [f64; 2], radius: f64) -> f64 {
    let dx = x as f64 - centre[0];
    let dy = y as f64 - centre[1];
    (dx * dx + dy * dy).sqrt() - radius
}

/// When a plan ends.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum GoalMode {
    /// The plan ends on reaching the goal.
    #[default]
    Arrive,
    /// The goal must also stay admissible from the arrival to the horizon.
    Stay,
}

/// The minimum confidence `c_min`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum MinConfidence {
    /// A fixed threshold in `[0, 1]`.
    Value(f64),
    /// The highest configured level for which a plan exists (the paper's adaptive quantile).
    Auto,
}

/// A grid planning problem (paper Problem 1).
#[derive(Debug, Clone)]
pub struct Problem {
    /// The static map.
    pub grid: Grid,
    /// 4- or 8-connected moves.
    pub connectivity: Connectivity,
    /// Start `(x, y)`.
    pub start: (usize, usize),
    /// Goal `(x, y)`.
    pub goal: (usize, usize),
    /// Robot radius (cell units, `>= 0`).
    pub robot_radius: f64,
    /// The horizon `T`: the goal must be reached at some `t <= T`.
    pub horizon: usize,
    /// Sorted calibration score columns.
    pub scores: CalibratedScores,
    /// The discrete confidence levels, highest first.
    pub levels: ConfidenceLevels,
    /// `c_min` or auto.
    pub min_confidence: MinConfidence,
    /// The safety weight `gamma` in `[0, 1]`.
    pub gamma: f64,
    /// Arrive or stay.
    pub goal_mode: GoalMode,
    /// The predicted obstacles.
    pub obstacles: Vec<DiscObstacle>,
    /// `count / (n + 1)` (default) or the paper's `count / n`.
    pub form: ConfidenceForm,
}

/// One step of a path evaluated with the exact semantics.
#[derive(Debug, Clone, PartialEq)]
pub struct StepReport {
    /// Column.
    pub x: usize,
    /// Row.
    pub y: usize,
    /// Time.
    pub t: usize,
    /// `c(s, t)`; 1 at `t = 0` (no prediction is involved there).
    pub confidence: f64,
    /// The level of `(s, t)`, `None` at `t = 0` or when no level is `<= c(s, t)`.
    pub level: Option<f64>,
    /// The clearance `d(s, t)`.
    pub clearance: f64,
}

/// A path checked against the semantics, see [`Problem::evaluate`].
#[derive(Debug, Clone, PartialEq)]
pub struct PathReport {
    /// One entry per `t = 0..=k`.
    pub steps: Vec<StepReport>,
    /// `J = sum_{j>=1} ((1 - gamma) - gamma ln level_j)` (infinite if a level is missing).
    pub cost: f64,
    /// `min_{j>=1} c(s_j, j)` (1 for `k = 0`).
    pub lowest_confidence: f64,
    /// Theorem 1: `min(1, sum_{j>=1} (1 - c(s_j, j)))`.
    pub violation_bound: f64,
    /// The first fault that makes the path not a plan at the given `c_min`, if any.
    pub fault: Option<String>,
}

impl Problem {
    /// A warning when a plan arriving at `arrival` relies on times past the calibration's
    /// horizons `K`: those use horizon `K`'s scores (`c(s, t)` counts `R_j(min(t, K))`), so
    /// their confidences, and the violation bound where it sums them (the path's steps), are
    /// conformal only if the error does not grow past `K`. The times a plan relies on are `1..=arrival`, and with
    /// goal mode `stay` `1..=T`. `None` when every such time is calibrated.
    pub fn calibration_warning(&self, arrival: usize) -> Option<String> {
        let k = self.scores.horizons();
        let last = match self.goal_mode {
            GoalMode::Arrive => arrival,
            GoalMode::Stay => arrival.max(self.horizon),
        };
        (last > k).then(|| {
            format!(
                "the plan relies on times {}..={last}, past horizon {k}, the last of the \
                 calibration scores: they use horizon {k}'s scores, so its confidences at those \
                 times (and the violation bound, over the path's own steps) hold only if the \
                 prediction error does not grow past horizon {k} (calibrate {last} horizons to \
                 cover them)",
                k + 1
            )
        })
    }

    /// Checks ranges and the start: every value finite and in range, start and goal inside,
    /// the start passable with `d(start, 0) >= 0`, the goal passable.
    ///
    /// # Errors
    /// [`DiscreteError::Invalid`] naming the scenario key at fault.
    pub fn validate(&self) -> Result<()> {
        let bad = |key: &str, msg: String| Err(DiscreteError::invalid(key, msg));
        if !(self.robot_radius.is_finite() && self.robot_radius >= 0.0) {
            return bad(
                "robot.radius",
                format!("{} is not a finite radius >= 0", self.robot_radius),
            );
        }
        if !(self.gamma >= 0.0 && self.gamma <= 1.0) {
            return bad(
                "conformal.gamma",
                format!("{} is not in [0, 1]", self.gamma),
            );
        }
        if let MinConfidence::Value(c) = self.min_confidence
            && !(0.0..=1.0).contains(&c)
        {
            return bad("conformal.min_confidence", format!("{c} is not in [0, 1]"));
        }
        if self.levels.len() > 250 {
            return bad(
                "conformal.confidence_levels",
                format!("{} levels, at most 250 are supported", self.levels.len()),
            );
        }
        if self.horizon > MAX_HORIZON {
            return bad(
                "time.horizon",
                format!(
                    "{} is larger than the supported {MAX_HORIZON}",
                    self.horizon
                ),
            );
        }
        if self
            .obstacles
            .len()
            .checked_mul(self.horizon.max(1))
            .is_none_or(|n| n > MAX_OBSTACLE_STEPS)
        {
            return bad(
                "obstacles",
                format!(
                    "{} obstacles over the horizon {} exceed the cap of {MAX_OBSTACLE_STEPS} \
                     obstacle-steps (obstacles x horizon, see docs/limits.md)",
                    self.obstacles.len(),
                    self.horizon
                ),
            );
        }
        for (i, o) in self.obstacles.iter().enumerate() {
            if !(o.radius.is_finite() && o.radius >= 0.0) {
                return bad(
                    &format!("obstacles[{i}].radius"),
                    format!("{} is not a finite radius >= 0", o.radius),
                );
            }
            if o.path.is_empty() {
                return bad(&format!("obstacles[{i}].path"), "is empty".into());
            }
            // one branch-free pass (paths can hold 10^5 points and more); find the point only
            // when there is one to report
            let finite = o
                .path
                .iter()
                .fold(true, |ok, p| ok & p[0].is_finite() & p[1].is_finite());
            if let Some(t) = (!finite)
                .then(|| {
                    o.path
                        .iter()
                        .position(|p| !(p[0].is_finite() && p[1].is_finite()))
                })
                .flatten()
            {
                return bad(
                    &format!("obstacles[{i}].path[{t}]"),
                    "is not a finite point".into(),
                );
            }
        }
        for (key, (x, y)) in [("robot.start", self.start), ("robot.goal", self.goal)] {
            if x >= self.grid.width() || y >= self.grid.height() {
                return bad(
                    key,
                    format!(
                        "[{x}, {y}] is outside the {} x {} map",
                        self.grid.width(),
                        self.grid.height()
                    ),
                );
            }
            if !self.grid.is_passable(x as i64, y as i64) {
                return bad(key, format!("[{x}, {y}] is not a passable cell"));
            }
        }
        let d0 = self.clearance(self.start.0, self.start.1, 0);
        if d0.is_nan() || d0 < 0.0 {
            return bad("robot.start", self.start_collision(d0));
        }
        Ok(())
    }

    /// Why the start collides at `t = 0` (clearance `d0 < 0`): inside the nearest obstacle, or
    /// outside every obstacle and too near the nearest for the robot radius alone.
    fn start_collision(&self, d0: f64) -> String {
        let (x, y) = self.start;
        let nearest = self
            .obstacles
            .iter()
            .enumerate()
            .map(|(i, o)| (i, obstacle_clearance(x, y, o.position(0), o.radius)))
            .min_by(|a, b| a.1.total_cmp(&b.1));
        let Some((i, gap)) = nearest else {
            return format!(
                "the start collides with an obstacle at t = 0 (clearance {})",
                show_number(d0)
            );
        };
        let o = &self.obstacles[i];
        let p = o.position(0);
        let obstacle = format!(
            "obstacles[{i}] (centre [{}, {}], radius {})",
            show_number(p[0]),
            show_number(p[1]),
            show_number(o.radius)
        );
        if gap >= 0.0 {
            format!(
                "the start collides at t = 0 because of the robot radius alone: [{x}, {y}] is \
                 outside every obstacle, {} from the edge of the nearest, {obstacle}, less than \
                 robot.radius = {} (clearance {})",
                show_number(gap),
                show_number(self.robot_radius),
                show_number(d0)
            )
        } else {
            format!(
                "the start collides with {obstacle} at t = 0: [{x}, {y}] is inside it (clearance \
                 {})",
                show_number(d0)
            )
        }
    }

    /// The cell index of the start.
    pub fn start_cell(&self) -> usize {
        self.start
            .1
            .saturating_mul(self.grid.width())
            .saturating_add(self.start.0)
    }

    /// The cell index of the goal.
    pub fn goal_cell(&self) -> usize {
        self.goal
            .1
            .saturating_mul(self.grid.width())
            .saturating_add(self.goal.0)
    }

    /// `d(s, t)` by a direct scan of every obstacle (`+inf` without obstacles).
    pub fn clearance(&self, x: usize, y: usize, t: usize) -> f64 {
        let mut m = f64::INFINITY;
        for o in &self.obstacles {
            m = m.min(obstacle_clearance(x, y, o.position(t), o.radius));
        }
        m - self.robot_radius
    }

    /// `c(s, t)` for `t >= 1`, by a direct evaluation.
    pub fn confidence(&self, x: usize, y: usize, t: usize) -> f64 {
        self.scores
            .confidence(t.max(1), self.clearance(x, y, t), self.form)
    }

    /// The index (0 = highest) of the largest level `<= c(s, t)`, if any.
    pub fn level_index(&self, x: usize, y: usize, t: usize) -> Option<usize> {
        self.levels.level_of(self.confidence(x, y, t))
    }

    /// The largest level index `l` with `level_l >= c_min` for a fixed `c_min` (`None` when
    /// every level is below it); `None` for [`MinConfidence::Auto`] too.
    pub fn fixed_max_level_index(&self) -> Option<usize> {
        match self.min_confidence {
            MinConfidence::Value(c) => max_index_at_least(&self.levels, c),
            MinConfidence::Auto => None,
        }
    }

    /// Evaluates `path` (cell `(x, y)` at `t = 0, 1, ...`) with the exact semantics: legal
    /// moves, admissibility at `c_min`, the goal rule, the cost, the confidences and the union
    /// bound. `fault` says why the path is not a plan, if it is not.
    pub fn evaluate(&self, path: &[(usize, usize)], c_min: f64) -> PathReport {
        let mut steps = Vec::with_capacity(path.len());
        let mut fault = None;
        let mut cost = 0.0;
        let set_fault = |f: &mut Option<String>, msg: String| {
            if f.is_none() {
                *f = Some(msg);
            }
        };
        if path.first() != Some(&self.start) {
            set_fault(&mut fault, "the path does not begin at the start".into());
        }
        if path.last() != Some(&self.goal) {
            set_fault(&mut fault, "the path does not end at the goal".into());
        }
        if path.len() > self.horizon.saturating_add(1) {
            set_fault(&mut fault, "the path is longer than the horizon".into());
        }
        for (t, &(x, y)) in path.iter().enumerate() {
            let clearance = self.clearance(x, y, t);
            if t == 0 {
                steps.push(StepReport {
                    x,
                    y,
                    t,
                    confidence: 1.0,
                    level: None,
                    clearance,
                });
                continue;
            }
            let (px, py) = path[t - 1];
            if !self.is_action(px, py, x, y) {
                set_fault(
                    &mut fault,
                    format!("({px}, {py}) -> ({x}, {y}) at t = {t} is not an action"),
                );
            }
            let confidence = self.scores.confidence(t, clearance, self.form);
            let level_index = self.levels.level_of(confidence);
            let level = level_index.map(|l| self.levels.get(l));
            match level {
                Some(c) if c >= c_min && self.grid.is_passable(x as i64, y as i64) => {}
                _ => set_fault(
                    &mut fault,
                    format!("({x}, {y}, t = {t}) is not admissible (confidence {confidence})"),
                ),
            }
            cost += level.map_or(f64::INFINITY, |c| self.step_cost(c));
            steps.push(StepReport {
                x,
                y,
                t,
                confidence,
                level,
                clearance,
            });
        }
        if self.goal_mode == GoalMode::Stay && path.last() == Some(&self.goal) {
            let k = path.len().saturating_sub(1);
            // an unvalidated horizon past the cap would loop for ever
            for t in k.max(1)..=self.horizon.min(MAX_HORIZON) {
                let ok = self
                    .level_index(self.goal.0, self.goal.1, t)
                    .is_some_and(|l| self.levels.get(l) >= c_min);
                if !ok {
                    set_fault(
                        &mut fault,
                        format!("goal_mode stay: the goal is not admissible at t = {t}"),
                    );
                    break;
                }
            }
        }
        let later = || steps.iter().skip(1).map(|s| s.confidence);
        let lowest_confidence = later().fold(1.0_f64, f64::min);
        let violation_bound = union_bound(later());
        PathReport {
            steps,
            cost,
            lowest_confidence,
            violation_bound,
            fault,
        }
    }

    /// The cost of a step that lands on a place of level `c`: `(1 - gamma) - gamma ln c`.
    pub fn step_cost(&self, level: f64) -> f64 {
        (1.0 - self.gamma) - self.gamma * level.ln()
    }

    /// Whether `(x0, y0) -> (x1, y1)` is a wait or a legal move (no corner cutting).
    pub fn is_action(&self, x0: usize, y0: usize, x1: usize, y1: usize) -> bool {
        let g = &self.grid;
        // a coordinate past i64 is off the map (its difference overflowed)
        let cell = |x: usize, y: usize| Some((i64::try_from(x).ok()?, i64::try_from(y).ok()?));
        let (Some((x1i, y1i)), Some((x0i, y0i))) = (cell(x1, y1), cell(x0, y0)) else {
            return false;
        };
        if !g.is_passable(x1i, y1i) {
            return false;
        }
        match (x1.abs_diff(x0), y1.abs_diff(y0)) {
            (0, 0) | (1, 0) | (0, 1) => true,
            (1, 1) => {
                self.connectivity == Connectivity::Eight
                    && g.is_passable(x1i, y0i)
                    && g.is_passable(x0i, y1i)
            }
            _ => false,
        }
    }
}

/// `x` for a message, compactly: at most 3 decimals (trailing zeros dropped), or 4 significant
/// digits in scientific form when `|x|` is below `10^-3` or from `10^9` on (`1e300`, not 301
/// digits).
pub(crate) fn show_number(x: f64) -> String {
    let trim = |s: &str| -> String {
        if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            s.to_string()
        }
    };
    if x == 0.0 {
        "0".to_string()
    } else if !x.is_finite() || (1e-3..1e9).contains(&x.abs()) {
        trim(&format!("{x:.3}"))
    } else {
        let s = format!("{x:.3e}");
        match s.split_once('e') {
            Some((mantissa, exponent)) => format!("{}e{exponent}", trim(mantissa)),
            None => s,
        }
    }
}

/// The largest index `l` (levels are highest first) with `levels[l] >= c`.
pub(crate) fn max_index_at_least(levels: &ConfidenceLevels, c: f64) -> Option<usize> {
    levels.as_slice().iter().rposition(|&l| l >= c)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_in_messages_are_compact() {
        for (x, want) in [
            (0.0, "0"),
            (-0.0, "0"),
            (0.5, "0.5"),
            (4.242_640_687, "4.243"),
            (-2.0, "-2"),
            (1234567.0, "1234567"),
            (1e300, "1e300"),
            (-1e300, "-1e300"),
            (-1.234_56e-5, "-1.235e-5"),
            (f64::INFINITY, "inf"),
            (f64::NAN, "NaN"),
        ] {
            assert_eq!(show_number(x), want, "{x}");
        }
    }
}
