//! One planning query: field, heuristic, search, `min_confidence = "auto"`, and the report.
//!
//! For `"auto"` the field is built once for every level, and the highest level with a plan is
//! found by binary search over the levels: feasibility is monotone (a plan at `c_min` is a plan
//! at every lower `c_min`), so `ceil(log2 m) + 1` searches replace `m`.

use crate::astar::space_time_astar;
use crate::error::Result;
use crate::field::{ConfidenceField, FieldMode};
use crate::problem::{MinConfidence, PathReport, Problem};
use crate::search::SearchResult;
use crate::sipp::cp_sipp;
use crate::static_search::bfs_steps;
use std::time::Instant;

/// Which planner to run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Planner {
    /// [`space_time_astar`]: minimum `J` for any `gamma`.
    SpaceTimeAStar,
    /// [`cp_sipp`]: minimum arrival time.
    CpSipp,
}

impl Planner {
    /// The CLI name: `st-astar` or `cp-sipp`.
    pub fn name(self) -> &'static str {
        match self {
            Planner::SpaceTimeAStar => "st-astar",
            Planner::CpSipp => "cp-sipp",
        }
    }

    /// What the planner minimises: `cost` (`J`) or `arrival_time`.
    pub fn objective(self) -> &'static str {
        match self {
            Planner::SpaceTimeAStar => "cost",
            Planner::CpSipp => "arrival_time",
        }
    }
}

impl std::str::FromStr for Planner {
    type Err = String;

    /// Parses the CLI name.
    ///
    /// # Example
    /// ```
    /// use cpnav_discrete::Planner;
    /// assert_eq!("cp-sipp".parse::<Planner>(), Ok(Planner::CpSipp));
    /// assert!("rrt".parse::<Planner>().is_err());
    /// ```
    fn from_str(s: &str) -> std::result::Result<Self, String> {
        match s {
            "st-astar" => Ok(Planner::SpaceTimeAStar),
            "cp-sipp" => Ok(Planner::CpSipp),
            other => Err(format!(
                "unknown planner {other:?}: expected st-astar or cp-sipp"
            )),
        }
    }
}

/// The default state budget of a planning query (`docs/limits.md`): 4 million stored search
/// states, about 400 MB for space-time A* (a node, its index entry and its heap entries) and
/// less for CP-SIPP. Plans on the bundled maps store thousands (Berlin_1_256, H = 5000:
/// under 100 k); only a search that must prove "no path" over a huge space-time graph
/// reaches it.
pub const DEFAULT_MAX_STATES: usize = 4_000_000;

/// The lazy confidence field's budget per state of the state budget (`docs/limits.md`): one
/// query may evaluate at most `FIELD_EVALUATIONS_PER_STATE x max_states` obstacle clearances
/// (one obstacle at one `(cell, t)`) for the cells its searches touch, 5.12 x 10^8 under the
/// default budget: a few seconds, about what storing the default 4 million states takes. A
/// touched cell near an obstacle costs up to `H` times the obstacles listed near it (up to the
/// time from which the paths and scores no longer change), which the states alone do not bound:
/// a 64 x 64 map with one disc swaying for `H = 10^5` steps evaluates 1.5 x 10^8 for 1255
/// expanded states. Real queries evaluate far fewer: Berlin_1_256 with 20 discs moving for all
/// of `H = 5000` evaluates 2.4 x 10^6 (st-astar, 6000 states).
pub const FIELD_EVALUATIONS_PER_STATE: u64 = 128;

/// Resource budgets of one planning query.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PlanLimits {
    /// The most search states one search may store; past it the query is a
    /// [`crate::DiscreteError::Budget`] error. At most `u32::MAX - 1`. The lazy field of the
    /// query may evaluate [`FIELD_EVALUATIONS_PER_STATE`] times as many obstacle clearances;
    /// past that the query is a [`crate::DiscreteError::FieldBudget`] error.
    pub max_states: usize,
}

impl Default for PlanLimits {
    fn default() -> Self {
        PlanLimits {
            max_states: DEFAULT_MAX_STATES,
        }
    }
}

/// The outcome of [`plan`].
#[derive(Debug, Clone)]
pub struct PlanOutput {
    /// The planner that ran.
    pub planner: Planner,
    /// The `c_min` used (under auto: the chosen level, or the lowest level if none has a plan).
    pub min_confidence: f64,
    /// The plan evaluated with the exact semantics, or `None` when no plan exists.
    pub report: Option<PathReport>,
    /// The plan, cell `(x, y)` at `t = 0..=k`.
    pub path: Option<Vec<(usize, usize)>>,
    /// States expanded, over all searches.
    pub expanded: u64,
    /// Successors generated, over all searches.
    pub generated: u64,
    /// Searches run (more than one under auto).
    pub searches: usize,
    /// Milliseconds building the confidence field (lazy mode: the index plus the cells
    /// computed on first use during the searches). Not a number means not reported: the
    /// JSON then holds `null` (`cpnav plan --no-timings`).
    pub field_ms: f64,
    /// Milliseconds in the heuristic table and the searches, less the lazy field work (not a
    /// number: not reported, as for `field_ms`).
    pub search_ms: f64,
    /// Cells x times stamped by the field build.
    pub field_stamped: u64,
    /// Runs stored by the field.
    pub field_runs: usize,
}

/// The JSON object of `cpnav plan --json`: `status`, `planner`, `objective`,
/// `min_confidence`, `arrival_time`, `cost`, `path` (one `{x, y, t, confidence, level}` per
/// `t = 0..=k`), `lowest_confidence`, `violation_bound` (all `null` without a plan) and
/// `stats`. The command line and the Python bindings both print this, so they agree field for
/// field.
impl serde::Serialize for PlanOutput {
    fn serialize<S: serde::Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        let report = self.report.as_ref();
        PlanJson {
            status: if report.is_some() { "found" } else { "no_path" },
            planner: self.planner.name(),
            objective: self.planner.objective(),
            min_confidence: self.min_confidence,
            // (a report of no step, from `evaluate(&[])`, has none: null, not 0)
            arrival_time: report.and_then(|r| r.steps.len().checked_sub(1)),
            cost: report.map(|r| r.cost),
            path: report.map(|r| {
                r.steps
                    .iter()
                    .map(|s| StepJson {
                        x: s.x,
                        y: s.y,
                        t: s.t,
                        confidence: s.confidence,
                        level: s.level,
                    })
                    .collect()
            }),
            lowest_confidence: report.map(|r| r.lowest_confidence),
            violation_bound: report.map(|r| r.violation_bound),
            stats: StatsJson {
                expanded: self.expanded,
                generated: self.generated,
                field_ms: self.field_ms.is_finite().then_some(self.field_ms),
                search_ms: self.search_ms.is_finite().then_some(self.search_ms),
                searches: self.searches,
                field_stamped: self.field_stamped,
                field_runs: self.field_runs,
            },
        }
        .serialize(s)
    }
}

#[derive(serde::Serialize)]
struct StepJson {
    x: usize,
    y: usize,
    t: usize,
    confidence: f64,
    level: Option<f64>,
}

#[derive(serde::Serialize)]
struct StatsJson {
    expanded: u64,
    generated: u64,
    field_ms: Option<f64>,
    search_ms: Option<f64>,
    searches: usize,
    field_stamped: u64,
    field_runs: usize,
}

#[derive(serde::Serialize)]
struct PlanJson {
    status: &'static str,
    planner: &'static str,
    objective: &'static str,
    min_confidence: f64,
    arrival_time: Option<usize>,
    cost: Option<f64>,
    path: Option<Vec<StepJson>>,
    lowest_confidence: Option<f64>,
    violation_bound: Option<f64>,
    stats: StatsJson,
}

/// Solves `problem` with `planner` under the default [`PlanLimits`].
///
/// # Errors
/// [`crate::DiscreteError::Invalid`] if the problem is invalid ([`Problem::validate`]);
/// [`crate::DiscreteError::IndexBudget`] if the lazy field's obstacle index would hold more
/// than [`crate::MAX_INDEX_ENTRIES`] entries; [`crate::DiscreteError::Budget`] if a search
/// stores [`DEFAULT_MAX_STATES`] states without deciding;
/// [`crate::DiscreteError::FieldBudget`] if the lazy field evaluates
/// [`FIELD_EVALUATIONS_PER_STATE`] x [`DEFAULT_MAX_STATES`] obstacle clearances without the
/// query deciding. No plan is not an error: `report` is `None`.
///
/// # Example
/// ```
/// use cpnav_conformal::{CalibratedScores, ConfidenceForm, ConfidenceLevels, ScoreTable};
/// use cpnav_discrete::{plan, Connectivity, DiscObstacle, GoalMode, Grid, MinConfidence, Planner, Problem};
/// let scores = ScoreTable::from_rows(&[[0.1], [0.2], [0.3], [0.4], [0.5], [0.6], [0.7], [0.8], [0.9]])?;
/// let problem = Problem {
///     grid: Grid::open(6, 5)?,
///     connectivity: Connectivity::Eight,
///     start: (0, 2),
///     goal: (5, 2),
///     robot_radius: 0.0,
///     horizon: 20,
///     scores: CalibratedScores::new(&scores),
///     levels: ConfidenceLevels::new(&[0.9, 0.8])?,
///     min_confidence: MinConfidence::Value(0.8),
///     gamma: 0.0,
///     goal_mode: GoalMode::Arrive,
///     // an obstacle parked in the middle row
///     obstacles: vec![DiscObstacle { radius: 0.5, path: vec![[2.5, 2.0]] }],
///     form: ConfidenceForm::FiniteSample,
/// };
/// let out = plan(&problem, Planner::CpSipp)?;
/// let report = out.report.expect("a plan exists");
/// assert_eq!(report.steps.len() - 1, 5); // 5 steps: around the obstacle, no wait
/// assert!(report.fault.is_none());
/// assert!(report.lowest_confidence >= 0.8);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub fn plan(problem: &Problem, planner: Planner) -> Result<PlanOutput> {
    plan_with(problem, planner, FieldMode::Lazy)
}

/// [`plan`] with a choice of field mode (both give the same plan; they differ in speed).
///
/// # Errors
/// As [`plan`].
pub fn plan_with(problem: &Problem, planner: Planner, mode: FieldMode) -> Result<PlanOutput> {
    plan_with_limits(problem, planner, mode, PlanLimits::default())
}

/// [`plan_with`] under explicit resource budgets.
///
/// # Errors
/// As [`plan`], with the budget of `limits`.
pub fn plan_with_limits(
    problem: &Problem,
    planner: Planner,
    mode: FieldMode,
    limits: PlanLimits,
) -> Result<PlanOutput> {
    problem.validate()?;
    let max_states = limits.max_states.clamp(1, u32::MAX as usize - 1);
    let levels = &problem.levels;
    let field_levels = match problem.min_confidence {
        MinConfidence::Value(_) => problem.fixed_max_level_index(),
        MinConfidence::Auto => Some(levels.len() - 1),
    };
    let field = ConfidenceField::try_build_with(problem, field_levels, mode)?;
    let max_evaluations = FIELD_EVALUATIONS_PER_STATE.saturating_mul(max_states as u64);
    field.set_max_evaluations(max_evaluations);
    let clock = Instant::now();
    let bfs = bfs_steps(&problem.grid, problem.goal_cell(), problem.connectivity);
    let search = |max_level: Option<usize>| match planner {
        Planner::SpaceTimeAStar => space_time_astar(problem, &field, &bfs, max_level, max_states),
        Planner::CpSipp => cp_sipp(problem, &field, &bfs, max_level, max_states),
    };
    let mut expanded = 0;
    let mut generated = 0;
    let mut searches = 0;
    let mut run = |max_level: Option<usize>| -> Result<SearchResult> {
        let r = search(max_level);
        expanded += r.expanded;
        generated += r.generated;
        searches += 1;
        // what a search found after the field refused a cell means nothing
        if field.over_budget() {
            return Err(crate::DiscreteError::FieldBudget {
                planner: planner.name(),
                max_states,
                max_evaluations,
            });
        }
        if r.exhausted {
            return Err(crate::DiscreteError::Budget {
                planner: planner.name(),
                max_states,
            });
        }
        Ok(r)
    };
    let (c_min, best) = match problem.min_confidence {
        MinConfidence::Value(c) => (c, run(field_levels)?),
        MinConfidence::Auto => {
            let m = levels.len();
            let lowest = run(Some(m - 1))?;
            if lowest.path.is_none() {
                (levels.get(m - 1), lowest)
            } else {
                // invariant: lo-1 infeasible (or lo = 0), hi feasible with result `best`
                let (mut lo, mut hi, mut best) = (0usize, m - 1, lowest);
                while lo < hi {
                    let mid = (lo + hi) / 2;
                    let r = run(Some(mid))?;
                    if r.path.is_some() {
                        hi = mid;
                        best = r;
                    } else {
                        lo = mid + 1;
                    }
                }
                (levels.get(hi), best)
            }
        }
    };
    let field_ms = field.build_ms() + field.lazy_ms();
    let search_ms = clock.elapsed().as_secs_f64() * 1e3 - field.lazy_ms();
    let report = best.path.as_ref().map(|p| problem.evaluate(p, c_min));
    Ok(PlanOutput {
        planner,
        min_confidence: c_min,
        report,
        path: best.path,
        expanded,
        generated,
        searches,
        field_ms,
        search_ms,
        field_stamped: field.stamped(),
        field_runs: field.run_count(),
    })
}
