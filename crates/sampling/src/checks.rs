//! The ranges of a closed-loop problem, one definition for a parsed scenario file and a
//! hand-built (or edited) [`Scenario`]: [`parse_scenario`](crate::parse_scenario) checks each
//! part as it reads it, and [`run_closed_loop`](crate::run_closed_loop) checks the whole
//! before it runs. The errors name the scenario file's keys.

use crate::closed_loop::scenario::{Fallback, GateSpec, PlannerSettings, Scenario};
use crate::conformal::AcpConfig;
use crate::error::{Result, SamplingError, shown};
use crate::scenario::{
    MAX_CELLS, MAX_GATE_WINDOW, MAX_ITERATIONS, MAX_PERMUTATIONS, MAX_POSTHOC_RETRIES,
    MAX_TIME_LIMIT_MS,
};
use crate::schedule::ConfidenceSchedule;

/// The longest planning horizon `planner.horizon`.
pub const MAX_PLANNER_HORIZON: usize = 10_000;
/// The longest observed history before `t = 0` (`history`).
pub const MAX_HISTORY: usize = 10_000;
/// The longest run (`planner.max_steps`).
pub const MAX_RUN_STEPS: usize = 1_000_000;

/// A count of a scenario key in `range` (`must be in LO..=HI` and the `note`, e.g. where the
/// cap is documented).
pub(crate) fn count_in(
    name: &str,
    value: usize,
    range: std::ops::RangeInclusive<usize>,
    note: &str,
) -> Result<()> {
    if range.contains(&value) {
        return Ok(());
    }
    Err(SamplingError::bad(
        name,
        value,
        format!("must be in {}..={}{note}", range.start(), range.end()),
    ))
}

fn shape(name: &str, reason: impl Into<String>) -> SamplingError {
    SamplingError::BadShape {
        name: name.into(),
        reason: reason.into(),
    }
}

impl PlannerSettings {
    /// Checks every setting's range (`[planner]` of `docs/rrt-scenario.md`).
    ///
    /// # Errors
    /// [`SamplingError::BadParameter`] naming the `planner.*` key.
    pub fn check(&self) -> Result<()> {
        check_budget(self.horizon, self.iterations)?;
        let rrt = &self.rrt;
        if !(rrt.commit.is_finite() && rrt.commit >= 0.0) {
            return Err(SamplingError::bad(
                "planner.commit",
                rrt.commit,
                "must be finite and >= 0",
            ));
        }
        for (i, rung) in self.fallback.iter().enumerate() {
            if let Fallback::Shrink { scale } = *rung
                && !(0.0..1.0).contains(&scale)
            {
                return Err(SamplingError::bad(
                    format!("planner.fallback[{i}]"),
                    format!("shrink:{scale}"),
                    "the shrink factor must be a number in [0, 1)",
                ));
            }
        }
        if !(rrt.step.is_finite() && rrt.step > 0.0) {
            return Err(SamplingError::bad(
                "planner.step",
                rrt.step,
                "must be finite and > 0",
            ));
        }
        if !(0.0..=1.0).contains(&rrt.goal_bias) {
            return Err(SamplingError::bad(
                "planner.goal_bias",
                rrt.goal_bias,
                "must be in [0, 1]",
            ));
        }
        if let Some(ms) = self.time_limit_ms
            && !(ms > 0.0 && ms <= MAX_TIME_LIMIT_MS)
        {
            return Err(SamplingError::bad(
                "planner.time_limit_ms",
                ms,
                format!("must be > 0 and at most {MAX_TIME_LIMIT_MS} (a day)"),
            ));
        }
        if self.posthoc_retries > MAX_POSTHOC_RETRIES {
            return Err(SamplingError::bad(
                "planner.posthoc_retries",
                self.posthoc_retries,
                format!("must be at most {MAX_POSTHOC_RETRIES}"),
            ));
        }
        Ok(())
    }
}

/// The horizon and the iterations per replan (checked first: every other size is per step
/// and horizon).
pub(crate) fn check_budget(horizon: usize, iterations: usize) -> Result<()> {
    count_in("planner.horizon", horizon, 1..=MAX_PLANNER_HORIZON, "")?;
    count_in(
        "planner.iterations",
        iterations,
        1..=MAX_ITERATIONS,
        " (docs/limits.md)",
    )
}

/// The run's length: `max_steps` in `1..=MAX_RUN_STEPS`, and the log's one radius per step and
/// horizon within [`MAX_CELLS`].
pub(crate) fn check_steps(max_steps: usize, horizon: usize) -> Result<()> {
    count_in("planner.max_steps", max_steps, 1..=MAX_RUN_STEPS, "")?;
    if max_steps.saturating_mul(horizon) > MAX_CELLS {
        return Err(SamplingError::bad(
            "planner.max_steps x planner.horizon",
            format!("{max_steps} x {horizon}"),
            format!(
                "must be at most {MAX_CELLS} (the run's log holds one radius per step and horizon)"
            ),
        ));
    }
    Ok(())
}

/// The observed history before `t = 0`: at most [`MAX_HISTORY`] steps.
pub(crate) fn check_history(history: usize) -> Result<()> {
    if history > MAX_HISTORY {
        return Err(SamplingError::bad(
            "history",
            history,
            format!("must be <= {MAX_HISTORY}"),
        ));
    }
    Ok(())
}

/// What a run holds per obstacle: the conformal layer keeps every obstacle's `H` predicted
/// positions for `H` steps, and the run simulates every obstacle's true path over the whole
/// run before its first step and logs its position at every step.
pub(crate) fn check_obstacle_sizes(
    obstacles: usize,
    horizon: usize,
    max_steps: usize,
    history: usize,
) -> Result<()> {
    let pending = obstacles.saturating_mul(horizon).saturating_mul(horizon);
    if pending > MAX_CELLS {
        return Err(SamplingError::bad(
            format!("{obstacles} obstacles x planner.horizon^2"),
            format!("{obstacles} x {horizon}^2"),
            format!(
                "must be at most {MAX_CELLS} (the conformal layer keeps each obstacle's \
                 predictions for every horizon until its scores are known)"
            ),
        ));
    }
    let path = history
        .saturating_add(max_steps)
        .saturating_add(horizon)
        .saturating_add(3);
    if obstacles.saturating_mul(path) > MAX_CELLS {
        return Err(SamplingError::bad(
            format!("{obstacles} obstacles x (history + planner.max_steps + planner.horizon + 3)"),
            format!("{obstacles} x {path}"),
            format!(
                "must be at most {MAX_CELLS} (the run holds every obstacle's true path and logs \
                 its position at every step)"
            ),
        ));
    }
    Ok(())
}

impl AcpConfig {
    /// Checks ACP's settings (`[acp]`).
    ///
    /// # Errors
    /// [`SamplingError::BadParameter`] naming the `acp.*` key.
    pub fn check(&self) -> Result<()> {
        if !(self.kappa.is_finite() && self.kappa > 0.0) {
            return Err(SamplingError::bad(
                "acp.kappa",
                self.kappa,
                "must be finite and > 0",
            ));
        }
        if !(self.lambda_min.is_finite() && self.lambda_min > 0.0) {
            return Err(SamplingError::bad(
                "acp.lambda_min",
                self.lambda_min,
                "must be finite and > 0",
            ));
        }
        if !(self.lambda_max.is_finite() && self.lambda_max >= self.lambda_min) {
            return Err(SamplingError::bad(
                "acp.lambda_max",
                self.lambda_max,
                format!(
                    "must be finite and >= acp.lambda_min ({})",
                    shown(self.lambda_min)
                ),
            ));
        }
        if !(self.lambda0 >= self.lambda_min && self.lambda0 <= self.lambda_max) {
            return Err(SamplingError::bad(
                "acp.lambda0",
                self.lambda0,
                format!(
                    "must lie in [acp.lambda_min, acp.lambda_max] = [{}, {}]",
                    shown(self.lambda_min),
                    shown(self.lambda_max)
                ),
            ));
        }
        Ok(())
    }
}

/// The gate's batch and permutation counts (before its block, which a file may spell as text).
pub(crate) fn check_gate_sizes(warmup: usize, permutations: usize) -> Result<()> {
    // a test batch of one score has no two values to compare (1 became 2 silently)
    count_in(
        "gate.warmup",
        warmup,
        2..=MAX_GATE_WINDOW,
        " (docs/limits.md)",
    )?;
    count_in(
        "gate.permutations",
        permutations,
        1..=MAX_PERMUTATIONS,
        " (docs/limits.md)",
    )
}

impl GateSpec {
    /// Checks the gate's settings (`[gate]`) for a run planning `horizon` steps ahead whose
    /// gate (each group's gate, with Mondrian groups) tests against at least `calibration`
    /// scores: a tested horizon it has, a permutation test within
    /// the work cap, and a block length that a test can permute (a block at least as long as
    /// the scores a test pools is never moved, so such a gate could never reject).
    ///
    /// # Errors
    /// [`SamplingError::BadParameter`] naming the `gate.*` key.
    pub fn check(&self, horizon: usize, calibration: usize) -> Result<()> {
        check_gate_sizes(self.warmup, self.permutations)?;
        count_in(
            "gate.horizon",
            self.horizon,
            1..=horizon,
            " (planner.horizon)",
        )?;
        // a test pools its batch with at least one reference score; with the automatic
        // block length, the 8 its choice needs
        let least = if self.block.is_none() { 8 } else { 1 };
        let work = cpnav_exchangeability::MAX_PERMUTATION_WORK;
        if (self.permutations as u64).saturating_mul(self.warmup as u64 + least) > work {
            return Err(SamplingError::bad(
                "gate.permutations",
                self.permutations,
                format!(
                    "times gate.warmup + {least} must be at most 10^9 (the permutation work \
                     cap, docs/limits.md)"
                ),
            ));
        }
        // the reference sample stops growing where a test would pass the work cap
        let reference = (work / self.permutations as u64)
            .saturating_sub(self.warmup as u64)
            .min(calibration as u64);
        let pooled = reference.saturating_add(self.warmup as u64);
        let fewest = format!(
            "{reference} reference scores: the calibration scores of the run's smallest gate, \
             as many as the work cap lets a test pool"
        );
        match self.block {
            Some(0) => {
                return Err(SamplingError::bad(
                    "gate.block",
                    0,
                    "must be >= 1 or \"auto\"",
                ));
            }
            Some(b) if b as u64 >= pooled => {
                return Err(SamplingError::bad(
                    "gate.block",
                    b,
                    format!(
                        "must be below the {pooled} scores a test pools (gate.warmup {} and \
                         {fewest}): one block is never permuted, so that gate could never reject",
                        self.warmup
                    ),
                ));
            }
            None if reference < least => {
                return Err(SamplingError::bad(
                    "gate.block",
                    "\"auto\"",
                    format!(
                        "the automatic block length needs at least {least} reference scores, and \
                         a test has {fewest}; give a length"
                    ),
                ));
            }
            _ => {}
        }
        // checked before a Mondrian layer divides it among its groups
        if !(self.level > 0.0 && self.level < 1.0) {
            return Err(SamplingError::bad(
                "gate.level",
                self.level,
                "must be in (0, 1)",
            ));
        }
        Ok(())
    }
}

impl Scenario {
    /// Checks what a scenario file's parse checks of the whole problem, for a scenario built
    /// or edited by hand: the start (finite; [`run_closed_loop`](crate::run_closed_loop)
    /// checks that it is free) and the goal (finite, inside the bounds and free), the
    /// planner, ACP and gate settings, the schedule over the planning horizon, the obstacles
    /// and the run's size caps (`docs/limits.md`). [`run_closed_loop`](crate::run_closed_loop)
    /// calls it first; what only a file has (paths, the simulated calibration's size) is
    /// checked when it is read.
    ///
    /// # Errors
    /// [`SamplingError::BadParameter`] or [`SamplingError::BadShape`] naming the scenario key.
    pub fn check(&self) -> Result<()> {
        if !(self.start[0].is_finite() && self.start[1].is_finite()) {
            return Err(shape("robot.start", "coordinates must be finite"));
        }
        let g = &self.goal;
        if !(g.radius.is_finite() && g.radius > 0.0 && g.center.iter().all(|v| v.is_finite())) {
            return Err(shape(
                "goal",
                "center must be finite and radius finite and > 0",
            ));
        }
        if !self.world.bounds().contains(g.center) {
            return Err(SamplingError::bad(
                "goal.center",
                format!("{:?}", g.center),
                "outside world.bounds",
            ));
        }
        if !self
            .world
            .placement_is_free(&self.robot.footprint, g.center)
        {
            return Err(SamplingError::bad(
                "goal.center",
                format!("{:?}", g.center),
                "the robot there leaves the bounds or touches a static obstacle",
            ));
        }
        self.planner.check()?;
        check_steps(self.max_steps, self.planner.horizon)?;
        check_history(self.history)?;
        let s = self.schedule;
        ConfidenceSchedule::new(s.start, s.end, s.horizon)?;
        if s.horizon != self.planner.horizon as f64 {
            return Err(SamplingError::bad(
                "schedule.horizon",
                s.horizon,
                format!("must be planner.horizon ({})", self.planner.horizon),
            ));
        }
        if self.obstacles.is_empty() {
            return Err(shape("obstacle", "need at least one [[obstacle]]"));
        }
        for (i, o) in self.obstacles.iter().enumerate() {
            o.validate(&format!("obstacle[{i}]"))?;
        }
        check_obstacle_sizes(
            self.obstacles.len(),
            self.planner.horizon,
            self.max_steps,
            self.history,
        )?;
        self.acp.check()?;
        if let Some(gate) = &self.gate {
            let fewest = crate::calibration::MotionGroups::fewest_samples(
                self.groups.as_ref(),
                &self.calibration,
            );
            gate.check(self.planner.horizon, fewest)?;
        }
        Ok(())
    }
}
