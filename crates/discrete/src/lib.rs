//! # cpnav-discrete
//!
//! Time-aware planning on grids among predicted moving obstacles with conformal confidence,
//! after Liang et al., *Time-aware Motion Planning in Dynamic Environments with Conformal
//! Prediction* (L4DC 2026), Sec. 3.1: Problem 1, space-time planning with confidence (3.1.1),
//! CP-augmented SIPP (3.1.2) and Theorem 1's union bound.
//!
//! ## The pieces
//! 1. **Map** ([`Grid`]): MovingAI `.map` files or inline rows, 4- or 8-connected moves without
//!    corner cutting; `.scen` rows ([`read_scen`]) and a static octile A* ([`octile_distance`])
//!    checked against their optimal lengths.
//! 2. **Problem** ([`Problem`], [`load_scenario`]): start, goal, horizon `T`, robot radius,
//!    disc obstacles with predicted centres, calibration scores, levels `c^1 > ... > c^m`, `c_min`
//!    (or auto), `gamma`, goal mode; obstacles from `[[obstacles]]` tables or a CSV
//!    ([`read_obstacles_csv`]). The exact semantics (`docs/discrete.md`):
//!    ```text
//!    d(s, t) = min_i (|s - p_i(t)| - radius_i) - robot_radius
//!    c(s, t) = #{ j : R_j(min(t, K)) <= d(s, t) } / (n + 1)          (paper Sec. 2.1)
//!    level(s, t) = max { c^l : c^l <= c(s, t) },  admissible iff level >= c_min
//!    J = sum_{j=1..k} ((1 - gamma) - gamma ln level(s_j, j))          (paper Sec. 3.1.1, edge weight)
//!    ```
//!    [`Problem::evaluate`] applies them step by step to a path (cost, confidences and the union
//!    bound `min(1, sum_j (1 - c(s_j, j)))` of Theorem 1).
//! 3. **Confidence field** ([`ConfidenceField`]): each level becomes a per-horizon radius, so
//!    `level >= c^l <=> d >= r_l(t)`; only cells near an obstacle are stamped, and per-cell runs
//!    give the safe intervals of every `(cell, level)`.
//! 4. **Planners**: [`space_time_astar`] (states `(v, t)`, minimum `J` for every `gamma`, ties
//!    toward higher confidence) and [`cp_sipp`] (states `(v, l, I)`, minimum arrival time,
//!    paper constraints (i)-(iv)); [`plan`] runs one query, including `c_min = "auto"` by a
//!    binary search over the levels.
//!
//! ## Example
//! ```
//! use cpnav_discrete::{parse_scenario, plan, Planner};
//! let text = r#"
//! [map]
//! rows = [".....", ".....", "....."]
//! connectivity = 8
//! [robot]
//! start = [0, 1]
//! goal = [4, 1]
//! [time]
//! horizon = 20
//! [conformal]
//! scores = [[0.1], [0.2], [0.3], [0.4], [0.5], [0.6], [0.7], [0.8], [0.9]]
//! confidence_levels = [0.9, 0.8, 0.5]
//! min_confidence = "auto"
//! [[obstacles]]     # crosses the middle row from the top, one cell per step
//! radius = 0.4
//! path = [[2.0, -2.0], [2.0, -1.0], [2.0, 0.0], [2.0, 1.0], [2.0, 2.0], [2.0, 3.0], [2.0, 4.0]]
//! "#;
//! let problem = parse_scenario(text, "demo.toml", ".", Default::default())?;
//! let st = plan(&problem, Planner::SpaceTimeAStar)?;
//! let sipp = plan(&problem, Planner::CpSipp)?;
//! let (a, b) = (st.report.unwrap(), sipp.report.unwrap());
//! assert_eq!(a.steps.len(), b.steps.len());        // the same arrival time
//! assert_eq!(st.min_confidence, 0.9);              // auto picked the highest level
//! assert!(a.fault.is_none() && b.fault.is_none()); // both are plans
//! assert!(b.violation_bound <= 1.0);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

mod astar;
mod error;
mod field;
mod grid;
mod obstacle_csv;
mod placement;
mod plan;
mod problem;
mod scenario;
mod search;
mod sipp;
mod static_search;

pub use astar::space_time_astar;
pub use error::{DiscreteError, Result};
pub use field::{
    BLOCKED, ConfidenceField, FieldMode, Interval, IntervalCache, MAX_INDEX_ENTRIES, Run,
};
pub use grid::{
    Connectivity, Grid, MAX_MAP_CELLS, ScenEntry, is_map_char, is_passable_char, parse_scen,
    read_scen,
};
pub use obstacle_csv::{MAX_OBSTACLES_CSV_BYTES, parse_obstacles_csv, read_obstacles_csv};
pub use plan::{
    DEFAULT_MAX_STATES, FIELD_EVALUATIONS_PER_STATE, PlanLimits, PlanOutput, Planner, plan,
    plan_with, plan_with_limits,
};
pub use problem::{
    DiscObstacle, GoalMode, MAX_HORIZON, MAX_OBSTACLE_STEPS, MinConfidence, PathReport, Problem,
    StepReport, obstacle_clearance,
};
pub use scenario::{load_scenario, parse_scenario};
pub use search::SearchResult;
pub use sipp::cp_sipp;
pub use static_search::{UNREACHABLE, bfs_steps, octile_distance, octile_heuristic};
