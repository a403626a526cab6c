//! # cpnav-sampling
//!
//! ACP-RRT, the sampling-based local planner of Liang et al., *Time-aware Motion Planning in
//! Dynamic Environments with Conformal Prediction* (L4DC 2026), Sec. 3.2, with the baseline
//! reactive RRT of its Sec. 4.2.
//!
//! ## The pieces
//!
//! - **World and robot** ([`World`], [`Footprint`], [`Robot`]): rectangular bounds, static
//!   obstacles as parry2d shapes (discs, boxes, convex polygons), a disc or polygon robot
//!   (a polygon can come from a URDF's collision geometry, [`footprint_from_urdf_file`])
//!   with maximum speed `v_max`.
//! - **Moving obstacles** ([`MovingObstacle`]): scripted, noisy constant velocity with an
//!   optional distribution [`Shift`] (more noise, sudden turns), or replayed ETH/UCY tracks.
//!   They are forecast by the predictors of `cpnav-predict` (constant velocity, the
//!   least-squares line, the shipped Seq2Seq LSTM) or by a predictions CSV, chosen by the
//!   scenario ([`PredictorChoice`]).
//! - **Conformal layer** ([`ConformalLayer`], Sec. 3.2.1): one online region per horizon `k`
//!   at the schedule's confidence `c(k - 1)`, on `cpnav_conformal::online`: calibrated radii
//!   until the exchangeability gate rejects, then calibration-free ACP
//!   ```text
//!   r_k = lambda_k * base_k,   lambda_k <- clip(lambda_k exp(kappa (e - (1 - c(k - 1)))))
//!   ```
//!   with `e` the error of the radius issued `k` steps earlier (delayed feedback).
//!   Optionally Mondrian ([`MotionGroups`], `[conformal] parked_step`): the same quantile per
//!   group of the observed motion (some obstacle moving / all still, one never seen moving /
//!   all parked), each group calibrated, issued and fed back on its own, so a parked
//!   obstacle is no longer inflated by the start-and-stop errors of moving ones
//!   ([`simulate_grouped_calibration`]).
//! - **ACP-RRT** ([`plan`], Algorithm 1): a space-time-confidence tree `(x, t, c)` with
//!   `t_new = t_near + |x_new - x_near| / v_max`, checked waits, committed partial branches,
//!   and the schedule ([`ConfidenceSchedule`])
//!   ```text
//!   c(t) = c_end + (c_start - c_end) (1 - t / H)
//!   ```
//!   every motion checked exactly against the predicted obstacles inflated by the conformal
//!   radius of its horizon ([`motion_is_valid`]).
//! - **Receding horizon** ([`run_closed_loop`]): predict, issue radii, plan over `H`, execute
//!   one step, observe, score, feed back, replan; every step records its [`Guarantee`] (full,
//!   wait, degraded with its scale, escape) and the radii it used; [`PlannerKind::Rrt`] is the
//!   baseline that plans on the raw predictions and checks confidence only afterwards.
//! - **Scenario files** ([`load_scenario`], `docs/rrt-scenario.md`).
//!
//! ## Example
//! ```
//! use cpnav_sampling::*;
//! let world = World::new(Bounds::new([0.0, 0.0], [10.0, 10.0])?, vec![])?;
//! let footprint = Footprint::disc(0.3)?;
//! // one obstacle predicted to stand at (5, 5); conformal radius 0.5 at every horizon
//! let obstacle = PredictedObstacle { radius: 0.5, positions: vec![[5.0, 5.0]; 21] };
//! let radii = vec![0.5; 20];
//! let problem = Problem {
//!     world: &world, footprint: &footprint, v_max: 1.0, start: [1.0, 5.0],
//!     goal: Goal { center: [9.0, 5.0], radius: 0.5 },
//!     obstacles: std::slice::from_ref(&obstacle), radii: &radii,
//!     schedule: ConfidenceSchedule::new(0.95, 0.8, 20.0)?,
//! };
//! let mut rng = rng_from_seed(7);
//! let result = plan(&problem, &RrtConfig::default(), &mut IterationBudget(5000), &mut rng);
//! assert_eq!(result.status, PlanStatus::ReachedGoal);
//! // every node keeps 0.3 + 0.5 + 0.5 away from the obstacle centre
//! for n in result.path_nodes() {
//!     assert!(distance(n.x, [5.0, 5.0]) > 1.3);
//! }
//! # Ok::<(), SamplingError>(())
//! ```

mod calibration;
mod checks;
mod closed_loop;
mod conformal;
mod crossing;
mod error;
mod obstacles;
mod robot;
mod rrt;
mod scenario;
mod schedule;
mod summary;
mod termination;
mod world;

pub use calibration::{
    GroupedSimulation, MotionGroups, simulate_calibration, simulate_grouped_calibration,
};
pub use checks::{MAX_HISTORY, MAX_PLANNER_HORIZON, MAX_RUN_STEPS};
pub use closed_loop::report::{
    GateReport, Guarantee, GuaranteeCounts, RunReport, Snapshot, StepRecord, TimingReport,
};
pub use closed_loop::scenario::{
    DEFAULT_FALLBACK, Fallback, GateSpec, PlannerKind, PlannerSettings, PredictorChoice, Scenario,
};
pub use closed_loop::{
    PlannedStep, RunOptions, StepSetting, plan_step, run_closed_loop, run_conformal_stream,
    scaled_radii, scaled_radius, simulate_obstacles,
};
pub use conformal::{
    AcpConfig, BaseKind, ConformalLayer, CpMode, HorizonMiscoverage, MiscoverageReport,
    horizon_targets,
};
pub use crossing::{crossing_scenario, crossing_scenario_text};
pub use error::{Result, SamplingError, Shown};
pub use obstacles::{
    MovingObstacle, ObstacleMotion, ReplaySource, Shift, TrueTrajectory, predictor_window,
    replay_track,
};
pub use robot::{
    CIRCLE_SIDES, Footprint, Robot, footprint_from_urdf, footprint_from_urdf_file,
    footprint_from_urdf_text,
};
pub use rrt::{
    ESCAPE_HEADINGS, Goal, Node, Plan, PlanStatus, PredictedObstacle, Problem, RrtConfig,
    escape_step, motion_avoids_predictions, motion_is_kinematic, motion_is_valid, plan,
};
pub use scenario::{
    MAX_CELLS, MAX_GATE_WINDOW, MAX_ITERATIONS, MAX_PERMUTATIONS, MAX_POSTHOC_RETRIES,
    MAX_SIMULATED_POSITIONS, MAX_SIMULATED_SAMPLES, MAX_TIME_LIMIT_MS, load_scenario,
    load_scenario_with, parse_scenario, parse_scenario_with,
};
pub use schedule::ConfidenceSchedule;
pub use summary::{GuaranteeMeans, PerHorizon, RunDigest, RunSummary, StreamDigest, StreamSummary};
pub use termination::{Either, IterationBudget, Termination, WallTime};
pub use world::{
    Bounds, StaticObstacle, StaticShape, World, convex_polygon, distance, lerp,
    point_segment_distance,
};

/// The planner's random generator (ChaCha8) from a seed; closed loops derive one stream per
/// purpose from the run seed.
pub fn rng_from_seed(seed: u64) -> rand::rngs::ChaCha8Rng {
    closed_loop::rng_for(seed, 0)
}
