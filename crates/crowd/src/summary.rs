//! The benchmark's tables: one row per run, the mean over a scene's runs, the mean over
//! scenes (ECP-MPC's reporting: the mean over the 3 runs of a scene; UNIV has one).

use crate::report::CrowdReport;

/// One run, in a table's terms.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct RunSummary {
    /// The predictions' source label (`cv`, `lstm`, `trajectron`, ...).
    pub predictor: String,
    /// The scene.
    pub scene: String,
    /// The planner.
    pub planner: String,
    /// The start sample index.
    pub start_index: usize,
    /// The run's seed.
    pub seed: u64,
    /// Whether the goal was reached.
    pub reached: bool,
    /// Exit time (steps).
    pub exit_time: usize,
    /// The protocol's collision ratio.
    pub collision_ratio: f64,
    /// Collisions after the warm-up over the steps after the warm-up (0 with none).
    pub collision_ratio_after_warmup: f64,
    /// Collisions anywhere along the motion over the steps.
    pub motion_collision_ratio: f64,
    /// Infeasible ratio.
    pub infeasible_ratio: f64,
    /// Realised miscoverage of the regions actually used (`None` if none was scored).
    pub miscoverage: Option<f64>,
    /// Degraded steps.
    pub degraded_steps: usize,
    /// Warm-up steps in collision.
    pub warmup_collision_steps: usize,
    /// Steps in collision after the warm-up.
    pub collision_steps_after_warmup: usize,
    /// Of those, cornered: no command of the step (on a fine grid) avoids them
    /// ([`CrowdStep::cornered`](crate::CrowdStep::cornered)).
    pub cornered_collision_steps: usize,
    /// Wall time of the run (s).
    pub wall_seconds: f64,
}

impl RunSummary {
    /// The summary of a report under a predictor label.
    pub fn of(report: &CrowdReport, predictor: &str, wall_seconds: f64) -> Self {
        // (the report's fields are public: a hand-built one may count more in the warm-up)
        let after_collisions = report
            .collision_steps
            .saturating_sub(report.warmup_collision_steps);
        RunSummary {
            predictor: predictor.to_string(),
            scene: report.scene.to_string(),
            planner: report.planner.to_string(),
            start_index: report.start_index,
            seed: report.seed,
            reached: report.reached,
            exit_time: report.exit_time,
            collision_ratio: report.collision_ratio,
            collision_ratio_after_warmup: report.collision_ratio_after_warmup,
            motion_collision_ratio: report.motion_collision_ratio,
            infeasible_ratio: report.infeasible_ratio,
            miscoverage: report.miscoverage.realized,
            degraded_steps: report.degraded_steps,
            warmup_collision_steps: report.warmup_collision_steps,
            collision_steps_after_warmup: after_collisions,
            cornered_collision_steps: report.cornered_collision_steps,
            wall_seconds,
        }
    }
}

/// The mean of a group of runs (a scene's, or the scenes' means).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct TableRow {
    /// The predictions' source label.
    pub predictor: String,
    /// The planner.
    pub planner: String,
    /// The scene, or `mean` for the mean over scenes.
    pub scene: String,
    /// Runs (or scenes) averaged.
    pub runs: usize,
    /// Runs that reached the goal (for `mean`: over all runs).
    pub reached: usize,
    /// Mean collision ratio.
    pub collision_ratio: f64,
    /// Mean collision ratio after the warm-up.
    pub collision_ratio_after_warmup: f64,
    /// Mean collision ratio along the motion.
    pub motion_collision_ratio: f64,
    /// Mean exit time (steps).
    pub exit_time: f64,
    /// Mean infeasible ratio.
    pub infeasible_ratio: f64,
    /// Mean realised miscoverage over the runs that scored a region.
    pub miscoverage: Option<f64>,
    /// Steps in collision after the warm-up, summed over the runs.
    pub collision_steps_after_warmup: usize,
    /// Of those, cornered (no command of the step, on a fine grid, avoids them), summed.
    pub cornered_collision_steps: usize,
}

fn mean(xs: impl Iterator<Item = f64>) -> Option<f64> {
    let v: Vec<f64> = xs.collect();
    (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64)
}

/// One row per `(predictor, planner, scene)` (the mean over its runs), in the order first
/// met, then one `mean` row per `(predictor, planner)`: the mean of its scene rows.
///
/// # Example
/// ```
/// use cpnav_crowd::summary::{RunSummary, table};
/// let run = |scene: &str, c: f64, exit: usize| RunSummary {
///     predictor: "cv".into(), scene: scene.into(), planner: "acp-rrt".into(), start_index: 100, seed: 0,
///     reached: true, exit_time: exit, collision_ratio: c, collision_ratio_after_warmup: c,
///     motion_collision_ratio: c, infeasible_ratio: 0.0, miscoverage: Some(0.1),
///     degraded_steps: 0, warmup_collision_steps: 0, collision_steps_after_warmup: 2,
///     cornered_collision_steps: 1, wall_seconds: 0.0,
/// };
/// let rows = table(&[run("eth", 0.1, 50), run("eth", 0.3, 70), run("univ", 0.0, 90)]);
/// assert_eq!(rows.len(), 3);
/// assert!((rows[0].collision_ratio - 0.2).abs() < 1e-12 && rows[0].exit_time == 60.0);
/// assert_eq!(rows[2].scene, "mean");
/// assert!((rows[2].exit_time - 75.0).abs() < 1e-12); // the mean of the scene means
/// assert_eq!((rows[2].collision_steps_after_warmup, rows[2].cornered_collision_steps), (6, 3)); // sums
/// ```
pub fn table(runs: &[RunSummary]) -> Vec<TableRow> {
    let mut keys: Vec<(String, String, String)> = Vec::new();
    for r in runs {
        let k = (r.predictor.clone(), r.planner.clone(), r.scene.clone());
        if !keys.contains(&k) {
            keys.push(k);
        }
    }
    let mut rows: Vec<TableRow> = keys
        .iter()
        .map(|(pred, planner, scene)| {
            let group: Vec<&RunSummary> = runs
                .iter()
                .filter(|r| &r.predictor == pred && &r.planner == planner && &r.scene == scene)
                .collect();
            let m =
                |f: &dyn Fn(&RunSummary) -> f64| mean(group.iter().map(|r| f(r))).unwrap_or(0.0);
            TableRow {
                predictor: pred.clone(),
                planner: planner.clone(),
                scene: scene.clone(),
                runs: group.len(),
                reached: group.iter().filter(|r| r.reached).count(),
                collision_ratio: m(&|r| r.collision_ratio),
                collision_ratio_after_warmup: m(&|r| r.collision_ratio_after_warmup),
                motion_collision_ratio: m(&|r| r.motion_collision_ratio),
                exit_time: m(&|r| r.exit_time as f64),
                infeasible_ratio: m(&|r| r.infeasible_ratio),
                miscoverage: mean(group.iter().filter_map(|r| r.miscoverage)),
                collision_steps_after_warmup: group
                    .iter()
                    .map(|r| r.collision_steps_after_warmup)
                    .sum(),
                cornered_collision_steps: group.iter().map(|r| r.cornered_collision_steps).sum(),
            }
        })
        .collect();
    let mut pairs: Vec<(String, String)> = Vec::new();
    for (p, pl, _) in &keys {
        if !pairs.contains(&(p.clone(), pl.clone())) {
            pairs.push((p.clone(), pl.clone()));
        }
    }
    let means: Vec<TableRow> = pairs
        .iter()
        .map(|(pred, planner)| {
            let group: Vec<&TableRow> = rows
                .iter()
                .filter(|r| &r.predictor == pred && &r.planner == planner)
                .collect();
            let m = |f: &dyn Fn(&TableRow) -> f64| mean(group.iter().map(|r| f(r))).unwrap_or(0.0);
            TableRow {
                predictor: pred.clone(),
                planner: planner.clone(),
                scene: "mean".into(),
                runs: group.len(),
                reached: group.iter().map(|r| r.reached).sum(),
                collision_ratio: m(&|r| r.collision_ratio),
                collision_ratio_after_warmup: m(&|r| r.collision_ratio_after_warmup),
                motion_collision_ratio: m(&|r| r.motion_collision_ratio),
                exit_time: m(&|r| r.exit_time),
                infeasible_ratio: m(&|r| r.infeasible_ratio),
                miscoverage: mean(group.iter().filter_map(|r| r.miscoverage)),
                collision_steps_after_warmup: group
                    .iter()
                    .map(|r| r.collision_steps_after_warmup)
                    .sum(),
                cornered_collision_steps: group.iter().map(|r| r.cornered_collision_steps).sum(),
            }
        })
        .collect();
    rows.extend(means);
    rows
}
