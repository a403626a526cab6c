//! One step of the closed loop: plan under the issued radii (or the degraded-operation policy,
//! or the baseline's post-hoc check), then execute the first time step against the true
//! obstacles.
//!
//! [`plan_step`] is public: another closed loop (the crowd navigation of `cpnav-crowd`) plans
//! its steps with it, from a [`StepSetting`] of its own.

use super::report::Guarantee;
use super::scenario::{Fallback, PlannerKind, PlannerSettings, Scenario};
use crate::conformal::ConformalLayer;
use crate::obstacles::TrueTrajectory;
use crate::robot::{Footprint, Robot};
use crate::rrt::{
    Goal, Node, Plan, PlanStatus, PredictedObstacle, Problem, escape_step, motion_is_valid, plan,
};
use crate::schedule::ConfidenceSchedule;
use crate::termination::{Either, IterationBudget, Termination, WallTime};
use crate::world::{World, distance, point_segment_distance};
use cpnav_conformal::Point2;
use rand::rngs::ChaCha8Rng;
use std::time::Duration;

/// What one receding-horizon step plans with. A [`Scenario`] lends its own
/// ([`Scenario::step_setting`]); another closed loop builds one.
#[derive(Debug, Clone, Copy)]
pub struct StepSetting<'a> {
    /// Bounds and static obstacles.
    pub world: &'a World,
    /// Footprint and `v_max` (world units per time step).
    pub robot: &'a Robot,
    /// The goal region.
    pub goal: Goal,
    /// The confidence schedule (stored in the tree's nodes).
    pub schedule: ConfidenceSchedule,
    /// Budget, tree settings, post-hoc retries and the degraded-operation policy.
    pub planner: &'a PlannerSettings,
}

/// A step's plan and what it guaranteed.
#[derive(Debug, Clone)]
pub struct PlannedStep {
    /// The plan (the executed step is its first time step).
    pub plan: Plan,
    /// The guarantee the step had.
    pub guarantee: Guarantee,
    /// `[k - 1]`: the radii planned with (the issued ones times the fallback scale; 0 for the
    /// baseline and for escape).
    pub used: Vec<f64>,
    /// Baseline only: replans caused by the post-hoc check.
    pub posthoc_replans: usize,
}

fn budget(planner: &PlannerSettings) -> Box<dyn Termination> {
    // a limit no `Duration` holds (NaN, negative, astronomically long) is no wall-time limit:
    // the iteration budget still ends the search
    match planner
        .time_limit_ms
        .and_then(|ms| Duration::try_from_secs_f64(ms / 1000.0).ok())
    {
        Some(limit) => Box::new(Either(
            IterationBudget(planner.iterations),
            WallTime::new(limit),
        )),
        None => Box::new(IterationBudget(planner.iterations)),
    }
}

/// Radii scaled by a degraded rung's `scale`, with `0 * inf = 0` (the raw predictions), never
/// NaN.
///
/// ```
/// assert_eq!(cpnav_sampling::scaled_radii(&[1.0, f64::INFINITY], 0.0), vec![0.0, 0.0]);
/// assert_eq!(cpnav_sampling::scaled_radii(&[1.0, f64::INFINITY], 0.5), vec![0.5, f64::INFINITY]);
/// ```
pub fn scaled_radii(radii: &[f64], scale: f64) -> Vec<f64> {
    radii.iter().map(|&r| scaled_radius(r, scale)).collect()
}

/// One radius scaled as [`scaled_radii`] scales them.
///
/// ```
/// assert_eq!(cpnav_sampling::scaled_radius(f64::INFINITY, 0.0), 0.0);
/// assert_eq!(cpnav_sampling::scaled_radius(2.0, 0.25), 0.5);
/// ```
pub fn scaled_radius(radius: f64, scale: f64) -> f64 {
    if scale == 0.0 { 0.0 } else { radius * scale }
}

/// A plan that stands still at the start for one step.
fn standing(problem: &Problem<'_>, status: PlanStatus) -> Plan {
    let root = Node {
        x: problem.start,
        t: 0.0,
        c: problem.schedule.at(0.0),
        parent: None,
    };
    let one = 1.0_f64.min(problem.horizon() as f64);
    let stay = Node {
        x: problem.start,
        t: one,
        c: problem.schedule.at(one),
        parent: Some(0),
    };
    Plan {
        status,
        nodes: vec![root, stay],
        path: vec![0, 1],
        iterations: 0,
    }
}

/// The clearance of a planned node at time `t` ahead: footprint to each predicted obstacle
/// centre minus the obstacle radius (negative inside).
pub(crate) fn predicted_clearance(
    fp: &Footprint,
    x: Point2,
    t: f64,
    obstacles: &[PredictedObstacle],
) -> f64 {
    obstacles
        .iter()
        .map(|o| fp.signed_distance_to_point(x, o.at(t)) - o.radius)
        .fold(f64::INFINITY, f64::min)
}

fn problem_of<'a>(
    setting: &StepSetting<'a>,
    start: Point2,
    predicted: &'a [PredictedObstacle],
    radii: &'a [f64],
) -> Problem<'a> {
    Problem {
        world: setting.world,
        footprint: &setting.robot.footprint,
        v_max: setting.robot.v_max,
        start,
        goal: setting.goal,
        obstacles: predicted,
        radii,
        schedule: setting.schedule,
    }
}

/// Plans one receding-horizon step from `start` among `predicted` obstacles (each with its
/// observed centre at `k = 0` and `H` predicted ones) under the issued conformal radii
/// `issued[k - 1]`:
///
/// - ACP-RRT: plan against the predictions inflated by `issued`; if no motion is valid, follow
///   `setting.planner.fallback` in order (wait, shrink, escape), labelled by its
///   [`Guarantee`]; [`Guarantee::Stuck`] if every rung fails;
/// - the baseline RRT: plan on the raw predictions, then check post hoc that every path node
///   keeps the issued radius of its piece, replanning up to `posthoc_retries` times.
pub fn plan_step(
    setting: &StepSetting<'_>,
    kind: PlannerKind,
    start: Point2,
    predicted: &[PredictedObstacle],
    issued: &[f64],
    rng: &mut ChaCha8Rng,
) -> PlannedStep {
    let h = issued.len();
    let zeros = vec![0.0; h];
    let rrt = &setting.planner.rrt;
    match kind {
        PlannerKind::AcpRrt => {
            let full = problem_of(setting, start, predicted, issued);
            let p = plan(&full, rrt, budget(setting.planner).as_mut(), rng);
            if p.status != PlanStatus::NoMotion {
                return PlannedStep {
                    plan: p,
                    guarantee: Guarantee::Full,
                    used: issued.to_vec(),
                    posthoc_replans: 0,
                };
            }
            for rung in &setting.planner.fallback {
                match *rung {
                    Fallback::Wait => {
                        let one = 1.0_f64.min(h as f64);
                        if motion_is_valid(&full, (start, 0.0), (start, one)) {
                            return PlannedStep {
                                plan: standing(&full, PlanStatus::NoMotion),
                                guarantee: Guarantee::Wait,
                                used: issued.to_vec(),
                                posthoc_replans: 0,
                            };
                        }
                    }
                    Fallback::Shrink { scale } => {
                        let radii = scaled_radii(issued, scale);
                        let q = plan(
                            &problem_of(setting, start, predicted, &radii),
                            rrt,
                            budget(setting.planner).as_mut(),
                            rng,
                        );
                        if q.status != PlanStatus::NoMotion {
                            return PlannedStep {
                                plan: q,
                                guarantee: Guarantee::Degraded { scale },
                                used: radii,
                                posthoc_replans: 0,
                            };
                        }
                    }
                    Fallback::Escape => {
                        if let Some(e) = escape_step(&problem_of(setting, start, predicted, &zeros))
                        {
                            let mut q = standing(&full, PlanStatus::NoMotion);
                            q.nodes[1] = e;
                            return PlannedStep {
                                plan: q,
                                guarantee: Guarantee::Escape,
                                used: zeros,
                                posthoc_replans: 0,
                            };
                        }
                    }
                }
            }
            PlannedStep {
                plan: standing(&full, PlanStatus::NoMotion),
                guarantee: Guarantee::Stuck,
                used: zeros,
                posthoc_replans: 0,
            }
        }
        PlannerKind::Rrt => {
            let raw = problem_of(setting, start, predicted, &zeros);
            let fp = &setting.robot.footprint;
            // the post-hoc check: every node at least the issued radius of its piece away
            let margin = |p: &Plan| {
                p.path_nodes()
                    .iter()
                    .skip(1)
                    .map(|n| {
                        // (no radius at all: clamp(1, 0) panicked)
                        let k = (n.t.ceil() as usize).clamp(1, h.max(1));
                        let r = issued.get(k - 1).copied().unwrap_or(0.0);
                        predicted_clearance(fp, n.x, n.t, predicted) - r
                    })
                    .fold(f64::INFINITY, f64::min)
            };
            let mut p = plan(&raw, rrt, budget(setting.planner).as_mut(), rng);
            let mut m = margin(&p);
            let mut attempts = 0;
            while m < 0.0 && attempts < setting.planner.posthoc_retries {
                attempts += 1;
                let q = plan(&raw, rrt, budget(setting.planner).as_mut(), rng);
                let mq = margin(&q);
                if mq > m {
                    (p, m) = (q, mq);
                }
            }
            let guarantee = match p.status {
                PlanStatus::NoMotion if p.path.len() > 1 => Guarantee::Escape,
                PlanStatus::NoMotion => Guarantee::Stuck,
                _ => Guarantee::Posthoc { passed: m >= 0.0 },
            };
            PlannedStep {
                plan: p,
                guarantee,
                used: zeros,
                posthoc_replans: attempts,
            }
        }
    }
}

/// The clearance between the footprint moving from `ra` to `rb` and an obstacle disc moving
/// from `oa` to `ob` over the same interval (negative when overlapping).
fn motion_clearance(
    fp: &Footprint,
    ra: Point2,
    rb: Point2,
    oa: Point2,
    ob: Point2,
    radius: f64,
) -> f64 {
    let rel_a = [oa[0] - ra[0], oa[1] - ra[1]];
    let rel_b = [ob[0] - rb[0], ob[1] - rb[1]];
    match fp {
        Footprint::Disc { radius: r } => {
            point_segment_distance([0.0, 0.0], rel_a, rel_b) - r - radius
        }
        Footprint::Polygon { .. } => {
            let sep = fp.separation_to_segment(rel_a, rel_b);
            if sep > 0.0 {
                return sep - radius;
            }
            // the centre's path touches the footprint: a collision whatever the samples
            // below say (51 of them can all miss a thin footprint crossed in one long step);
            // they only measure how deep it goes
            (0..=50)
                .map(|i| {
                    let s = i as f64 / 50.0;
                    let q = [
                        rel_a[0] + s * (rel_b[0] - rel_a[0]),
                        rel_a[1] + s * (rel_b[1] - rel_a[1]),
                    ];
                    fp.signed_distance_to_point([0.0, 0.0], q) - radius
                })
                .fold(-radius, f64::min)
        }
    }
}

/// What executing the first time step of a plan did.
pub(crate) struct Executed {
    pub next: Point2,
    pub clearance: f64,
    pub collision: bool,
    pub length: f64,
}

/// Executes the first time step of `p` from step `t` against the true obstacles: exact for a
/// disc robot (piecewise linear relative motion), 51 samples per piece for a polygon.
pub(crate) fn execute(scenario: &Scenario, p: &Plan, truth: &[TrueTrajectory], t: i64) -> Executed {
    let fp = &scenario.robot.footprint;
    let nodes = p.path_nodes();
    let mut marks: Vec<f64> = vec![0.0];
    marks.extend(nodes.iter().map(|n| n.t).filter(|&s| s > 0.0 && s < 1.0));
    marks.push(1.0);
    let mut clearance = f64::INFINITY;
    let mut collision = false;
    let mut length = 0.0;
    for w in marks.windows(2) {
        let (ra, rb) = (p.position_at(w[0]), p.position_at(w[1]));
        for (o, tr) in scenario.obstacles.iter().zip(truth) {
            let oa = tr.at_time(t as f64 + w[0]);
            let ob = tr.at_time(t as f64 + w[1]);
            clearance = clearance.min(motion_clearance(fp, ra, rb, oa, ob, o.radius));
        }
        if !scenario.world.motion_is_free(fp, ra, rb) {
            collision = true;
        }
        length += distance(ra, rb);
    }
    if clearance < 0.0 {
        collision = true;
    }
    Executed {
        next: p.position_at(1.0),
        clearance,
        collision,
        length,
    }
}

/// The confidence curves of a step: the mean over the path's nodes after the root, and the
/// position one step ahead, each by the layer's model at its clearance.
pub(crate) fn confidences(
    layer: &ConformalLayer,
    fp: &Footprint,
    p: &Plan,
    predicted: &[PredictedObstacle],
    issued: &[f64],
) -> (Option<f64>, f64) {
    let h = issued.len();
    let conf = |x: Point2, t: f64| {
        let k = (t.ceil() as usize).clamp(1, h);
        layer.confidence(k, predicted_clearance(fp, x, t, predicted), issued[k - 1])
    };
    let nodes = p.path_nodes();
    let c: Vec<f64> = nodes.iter().skip(1).map(|n| conf(n.x, n.t)).collect();
    let avg = (!c.is_empty()).then(|| c.iter().sum::<f64>() / c.len() as f64);
    (avg, conf(p.position_at(1.0), 1.0))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_centre_crossing_a_thin_footprint_in_one_long_step_is_a_collision() {
        // a 2 x 0.04 bar; the obstacle's centre goes from (0, -5.1) to (0, 4.9): its 51
        // samples sit 0.2 apart, the nearest at y = +-0.1, 0.08 from the bar, and the
        // clearance came out +0.03 for an obstacle of radius 0.05 that crossed the bar
        let bar = Footprint::polygon(&[[-1.0, -0.02], [1.0, -0.02], [1.0, 0.02], [-1.0, 0.02]])
            .expect("a convex polygon");
        let c = motion_clearance(&bar, [0.0, 0.0], [0.0, 0.0], [0.0, -5.1], [0.0, 4.9], 0.05);
        assert!(c <= -0.05, "{c}");
        // beside it, the exact separation
        let c = motion_clearance(&bar, [0.0, 0.0], [0.0, 0.0], [2.0, -5.0], [2.0, 5.0], 0.05);
        assert!((c - 0.95).abs() < 1e-9, "{c}");
    }
}
