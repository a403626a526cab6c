//! The space-time-confidence RRT of Algorithm 1 (ACP-RRT), one planning cycle.
//!
//! Nodes `(x, t, c)` live in an arena (`Vec` + parent indices); `t` is the time ahead of the
//! present and `c = c(t)` the scheduled confidence. One iteration:
//!
//! ```text
//! x_rand  ~ U(bounds)  (or U(goal region) with probability goal_bias)
//! x_near  = Nearest(T, x_rand)                       (k-d tree, squared Euclidean)
//! x_new   = Steer(x_near, x_rand)                    (at most `step` away)
//! t_new   = t_near + |x_new - x_near| / v_max        (full speed, never back in time)
//! c_new   = c(t_new)
//! add (x_new, t_new, c_new) if the motion is valid; stop when x_new is in the goal region
//! ```
//!
//! Two additions make the tree able to give way (without them a full-speed-only tree among
//! inflated obstacles shrinks to a few nodes and its best partial branch runs into a crossing
//! obstacle's path):
//!
//! - **Waits.** When the extension from `x_near` fails, it is retried from the end of
//!   `x_near`'s chain of waits, and if that fails too a wait `(x_near, t_near + 1)` is added
//!   when standing still for one step is valid. Waits are motions like any other (checked
//!   against the inflated predictions), so the tree can stop and let an obstacle pass.
//! - **Committed partial branches** (optional, `commit > 0`). When the budget ends before the
//!   goal, the chosen node is the one nearest the goal among those whose time is at least
//!   `min(commit, deepest time in the tree)`. The default is 0 (the nearest node that lasts a
//!   step): with waits in the tree the greedy branch no longer runs into a crossing, while a
//!   positive commitment makes the robot retreat whenever the radii grow fast with the
//!   horizon (measured on the crossing family, `docs/rrt-scenario.md`).
//!
//! Every returned path lasts at least one step (the step the closed loop executes): a goal
//! node or partial end reached before `t = 1` is extended by a checked wait to `t = 1`, or not
//! used.
//!
//! A motion `(x_a, t_a) -> (x_b, t_b)` is valid ([`motion_is_valid`]) when time goes forward,
//! the speed is at most `v_max`, `t_b <= H`, the swept footprint misses every static obstacle
//! and stays in bounds, and at every instant it keeps clear of every predicted obstacle
//! inflated by its own radius plus the conformal radius of that horizon. The inflation is
//! piecewise constant: on `(k-1, k]` it is `radii[k-1]` (the planner fills it with the
//! radius for horizon `k` at the confidence `c(k-1)`, the highest the schedule demands on the
//! piece). On each piece robot and predicted obstacle both move on straight lines, so the
//! relative motion is one segment and the check is exact, not sampled.

use crate::robot::Footprint;
use crate::schedule::ConfidenceSchedule;
use crate::termination::Termination;
use crate::world::{World, distance, lerp};
use cpnav_conformal::Point2;
use kiddo::{MutableKdTree, SquaredEuclidean};
use rand::RngExt;
use rand::rngs::ChaCha8Rng;

/// A tree node `(x, t, c)`.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Node {
    /// Position.
    pub x: Point2,
    /// Time ahead of the present (steps).
    pub t: f64,
    /// Scheduled confidence `c(t)`.
    pub c: f64,
    /// Parent index in the arena (`None` for the root).
    pub parent: Option<usize>,
}

/// A predicted obstacle: its radius and centre at horizons `0..=H` (`positions[0]` observed).
#[derive(Debug, Clone, PartialEq)]
pub struct PredictedObstacle {
    /// Radius.
    pub radius: f64,
    /// `positions[k]` is the predicted centre `k` steps ahead.
    pub positions: Vec<Point2>,
}

impl PredictedObstacle {
    /// Predicted centre at a real time `t` ahead (straight lines between steps, held after
    /// the last; NaN without positions, which every check treats as a collision).
    pub fn at(&self, t: f64) -> Point2 {
        if self.positions.is_empty() {
            return [f64::NAN; 2];
        }
        let last = self.positions.len() - 1;
        let t = t.clamp(0.0, last as f64);
        let k = (t.floor() as usize).min(last.saturating_sub(1));
        if last == 0 {
            return self.positions[0];
        }
        lerp(self.positions[k], self.positions[k + 1], t - k as f64)
    }
}

/// A goal region: a disc the robot's position must enter.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Goal {
    /// Centre.
    pub center: Point2,
    /// Radius (> 0).
    pub radius: f64,
}

impl Goal {
    /// Whether `x` lies in the goal region.
    pub fn contains(&self, x: Point2) -> bool {
        distance(x, self.center) <= self.radius
    }
}

/// Everything one planning cycle needs.
#[derive(Debug, Clone, Copy)]
pub struct Problem<'a> {
    /// Bounds and static obstacles.
    pub world: &'a World,
    /// The robot's footprint.
    pub footprint: &'a Footprint,
    /// Maximum speed.
    pub v_max: f64,
    /// The robot's position now.
    pub start: Point2,
    /// The goal region.
    pub goal: Goal,
    /// Predicted obstacles (each with `H + 1` positions).
    pub obstacles: &'a [PredictedObstacle],
    /// Conformal inflation per piece: `radii[k-1]` on `(k-1, k]`; its length is `H`.
    pub radii: &'a [f64],
    /// The confidence schedule (its value is stored in each node).
    pub schedule: ConfidenceSchedule,
}

impl Problem<'_> {
    /// The planning horizon `H` (the length of `radii`).
    pub fn horizon(&self) -> usize {
        self.radii.len()
    }
}

/// RRT parameters.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct RrtConfig {
    /// Steering distance `eta` (> 0).
    pub step: f64,
    /// Probability of sampling the goal region.
    pub goal_bias: f64,
    /// Whether the tree may wait in place (see the module docs).
    pub waits: bool,
    /// The time depth a partial branch should reach (steps, see the module docs).
    pub commit: f64,
}

impl Default for RrtConfig {
    fn default() -> Self {
        Self {
            step: 1.0,
            goal_bias: 0.1,
            waits: true,
            commit: 0.0,
        }
    }
}

/// How a planning cycle ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum PlanStatus {
    /// A node in the goal region was added.
    ReachedGoal,
    /// The budget ran out; the path leads to the node nearest the goal.
    Partial,
    /// No motion from the start is valid under the inflated predictions; the path is the
    /// best-effort escape step (see [`escape_step`]), or the start alone if even that fails.
    NoMotion,
}

/// The result of one planning cycle.
#[derive(Debug, Clone)]
pub struct Plan {
    /// How it ended.
    pub status: PlanStatus,
    /// The tree (arena); node 0 is the root.
    pub nodes: Vec<Node>,
    /// Arena indices from the root to the chosen node.
    pub path: Vec<usize>,
    /// Iterations run.
    pub iterations: usize,
}

impl Plan {
    /// The path's nodes, root first.
    pub fn path_nodes(&self) -> Vec<Node> {
        self.path.iter().map(|&i| self.nodes[i]).collect()
    }

    /// The robot's position `t` ahead along the path (held at its end).
    pub fn position_at(&self, t: f64) -> Point2 {
        let nodes = self.path_nodes();
        for w in nodes.windows(2) {
            if t <= w[1].t {
                let span = w[1].t - w[0].t;
                let s = if span > 0.0 {
                    ((t - w[0].t) / span).clamp(0.0, 1.0)
                } else {
                    1.0
                };
                return lerp(w[0].x, w[1].x, s);
            }
        }
        nodes.last().map_or([f64::NAN; 2], |n| n.x)
    }
}

/// Relative tolerance of the speed check (floating-point rounding of `|dx| / v_max`).
const SPEED_TOL: f64 = 1e-9;

/// Whether a motion goes forward in time at no more than `v_max` (ST-RRT*'s rule).
pub fn motion_is_kinematic(a: (Point2, f64), b: (Point2, f64), v_max: f64) -> bool {
    let dt = b.1 - a.1;
    dt > 0.0 && dt.is_finite() && distance(a.0, b.0) <= v_max * dt * (1.0 + SPEED_TOL)
}

/// The exact dynamic check of a motion against the inflated predicted obstacles (see the
/// module docs): `true` when it keeps clear everywhere.
pub fn motion_avoids_predictions(
    problem: &Problem<'_>,
    a: (Point2, f64),
    b: (Point2, f64),
) -> bool {
    let (t0, t1) = (a.1, b.1);
    if t1.is_nan() || t0.is_nan() || t1 <= t0 {
        return false;
    }
    let h = problem.horizon();
    let robot_at = |t: f64| lerp(a.0, b.0, ((t - t0) / (t1 - t0)).clamp(0.0, 1.0));
    let mut s = t0;
    while s < t1 {
        // the piece (k-1, k] containing (s, next]
        let k = (s.floor() as usize + 1).min(h.max(1));
        let e = (k as f64).min(t1);
        let e = if e <= s { t1 } else { e };
        let inflation = problem.radii.get(k - 1).copied().unwrap_or(f64::INFINITY);
        if !inflation.is_finite() {
            return false;
        }
        let (ra, rb) = (robot_at(s), robot_at(e));
        for o in problem.obstacles {
            let (oa, ob) = (o.at(s), o.at(e));
            let rel_a = [oa[0] - ra[0], oa[1] - ra[1]];
            let rel_b = [ob[0] - rb[0], ob[1] - rb[1]];
            let separation = problem.footprint.separation_to_segment(rel_a, rel_b);
            // NaN (a missing or non-finite prediction) counts as a collision
            if separation.is_nan() || separation <= o.radius + inflation {
                return false;
            }
        }
        s = e;
    }
    true
}

/// The full validity check of a motion (see the module docs).
pub fn motion_is_valid(problem: &Problem<'_>, a: (Point2, f64), b: (Point2, f64)) -> bool {
    motion_is_kinematic(a, b, problem.v_max)
        && b.1 <= problem.horizon() as f64 + 1e-9
        && problem.world.motion_is_free(problem.footprint, a.0, b.0)
        && motion_avoids_predictions(problem, a, b)
}

/// Grows one space-time-confidence tree from `problem.start` until a node reaches the goal
/// region or `termination` stops it (Algorithm 1).
///
/// With `radii` all zero this is the baseline reactive RRT (the predicted obstacles are only
/// inflated by their own radii).
pub fn plan(
    problem: &Problem<'_>,
    config: &RrtConfig,
    termination: &mut dyn Termination,
    rng: &mut ChaCha8Rng,
) -> Plan {
    let root = Node {
        x: problem.start,
        t: 0.0,
        c: problem.schedule.at(0.0),
        parent: None,
    };
    let mut nodes = vec![root];
    let mut tree: MutableKdTree<f64, 2> = MutableKdTree::default();
    let _ = tree.add(&problem.start, 0);
    let bounds = *problem.world.bounds();
    let horizon = problem.horizon() as f64;
    let mut iterations = 0;
    let mut reached = None;
    if problem.goal.contains(problem.start) {
        reached = Some(0);
    }
    // the wait child of each node (a chain of waits at one position)
    let mut wait_child: Vec<Option<usize>> = vec![None];
    // the field is public: a NaN bias (no goal sampling) must not reach `random_bool`
    let goal_bias = if config.goal_bias.is_nan() {
        0.0
    } else {
        config.goal_bias.clamp(0.0, 1.0)
    };
    while reached.is_none() && !termination.should_stop(iterations) {
        iterations += 1;
        let x_rand = if rng.random_bool(goal_bias) {
            let r = problem.goal.radius * rng.random::<f64>().sqrt();
            let a = std::f64::consts::TAU * rng.random::<f64>();
            [
                problem.goal.center[0] + r * a.cos(),
                problem.goal.center[1] + r * a.sin(),
            ]
        } else {
            [
                rng.random_range(bounds.min[0]..=bounds.max[0]),
                rng.random_range(bounds.min[1]..=bounds.max[1]),
            ]
        };
        let nearest = tree
            .query(&x_rand)
            .nearest_one::<SquaredEuclidean<f64>>()
            .execute();
        let mut from = nearest.item as usize;
        let d = distance(nodes[from].x, x_rand);
        if d.is_nan() || d <= 1e-12 {
            continue;
        }
        loop {
            let near = nodes[from];
            let x_new = if d <= config.step {
                x_rand
            } else {
                lerp(near.x, x_rand, config.step / d)
            };
            let t_new = near.t + distance(near.x, x_new) / problem.v_max;
            if t_new <= horizon && motion_is_valid(problem, (near.x, near.t), (x_new, t_new)) {
                let idx = push_node(&mut nodes, &mut tree, problem, x_new, t_new, from);
                wait_child.push(None);
                if problem.goal.contains(x_new) && lasts_a_step(problem, &mut nodes, idx) {
                    reached = Some(nodes.len() - 1);
                }
                break;
            }
            if !config.waits {
                break;
            }
            match wait_child[from] {
                Some(c) => from = c,
                None => {
                    let t_wait = near.t + 1.0;
                    if t_wait <= horizon
                        && motion_is_valid(problem, (near.x, near.t), (near.x, t_wait))
                    {
                        let idx = push_node(&mut nodes, &mut tree, problem, near.x, t_wait, from);
                        wait_child.push(None);
                        wait_child[from] = Some(idx);
                    }
                    break;
                }
            }
        }
    }
    let (status, end) = match reached {
        Some(i) => (PlanStatus::ReachedGoal, i),
        None => match best_partial(problem, config, &mut nodes) {
            Some(i) => (PlanStatus::Partial, i),
            None => match escape_step(problem) {
                Some(e) => {
                    nodes.push(e);
                    (PlanStatus::NoMotion, nodes.len() - 1)
                }
                None => (PlanStatus::NoMotion, 0),
            },
        },
    };
    let mut path = vec![end];
    let mut cur = end;
    while let Some(p) = nodes[cur].parent {
        path.push(p);
        cur = p;
    }
    path.reverse();
    Plan {
        status,
        nodes,
        path,
        iterations,
    }
}

/// Adds a node to the arena and the k-d tree; returns its index.
fn push_node(
    nodes: &mut Vec<Node>,
    tree: &mut MutableKdTree<f64, 2>,
    problem: &Problem<'_>,
    x: Point2,
    t: f64,
    parent: usize,
) -> usize {
    let idx = nodes.len();
    nodes.push(Node {
        x,
        t,
        c: problem.schedule.at(t),
        parent: Some(parent),
    });
    if tree.add(&x, idx as u32).is_err() {
        // the k-d tree refused the point (a full bucket of duplicates, e.g. a long chain of
        // waits): the node stays in the arena, it just cannot be a nearest neighbour
    }
    idx
}

/// Whether the path to `idx` lasts at least one step: true if `t >= 1`, or if standing at the
/// node until `t = 1` is valid, in which case that wait is appended (its index is then the
/// last of the arena).
fn lasts_a_step(problem: &Problem<'_>, nodes: &mut Vec<Node>, idx: usize) -> bool {
    let n = nodes[idx];
    let one = 1.0_f64.min(problem.horizon() as f64);
    if n.t >= one - 1e-12 {
        return true;
    }
    if motion_is_valid(problem, (n.x, n.t), (n.x, one)) {
        nodes.push(Node {
            x: n.x,
            t: one,
            c: problem.schedule.at(one),
            parent: Some(idx),
        });
        return true;
    }
    false
}

/// The end of the partial branch (see the module docs), or `None` when no node but the root
/// lasts a step.
fn best_partial(problem: &Problem<'_>, config: &RrtConfig, nodes: &mut Vec<Node>) -> Option<usize> {
    let deepest = nodes.iter().map(|n| n.t).fold(0.0, f64::max);
    let depth = config.commit.min(deepest);
    let mut order: Vec<usize> = (1..nodes.len())
        .filter(|&i| nodes[i].t >= depth - 1e-12)
        .collect();
    order.sort_by(|&i, &j| {
        let di = distance(nodes[i].x, problem.goal.center);
        let dj = distance(nodes[j].x, problem.goal.center);
        di.total_cmp(&dj).then(nodes[j].t.total_cmp(&nodes[i].t))
    });
    for i in order {
        if lasts_a_step(problem, nodes, i) {
            return Some(if nodes[i].t >= 1.0 - 1e-12 {
                i
            } else {
                nodes.len() - 1
            });
        }
    }
    None
}

/// Number of headings tried by [`escape_step`] (plus standing still).
pub const ESCAPE_HEADINGS: usize = 32;

/// The best-effort step when no motion is valid: among standing still and full-speed moves
/// of one time step in [`ESCAPE_HEADINGS`] directions that are kinematic and miss the static
/// obstacles, the one with the largest smallest clearance to the *raw* predicted obstacles
/// over the step (ties: the first). `None` when no candidate is statically free.
pub fn escape_step(problem: &Problem<'_>) -> Option<Node> {
    let t_end = 1.0_f64.min(problem.horizon() as f64);
    let x0 = problem.start;
    let mut best: Option<(f64, Point2)> = None;
    let candidates = std::iter::once(x0).chain((0..ESCAPE_HEADINGS).map(|i| {
        let a = std::f64::consts::TAU * i as f64 / ESCAPE_HEADINGS as f64;
        let d = problem.v_max * t_end;
        [x0[0] + d * a.cos(), x0[1] + d * a.sin()]
    }));
    for x in candidates {
        if !problem.world.motion_is_free(problem.footprint, x0, x) {
            continue;
        }
        let clearance = problem
            .obstacles
            .iter()
            .map(|o| {
                let rel_a = [o.at(0.0)[0] - x0[0], o.at(0.0)[1] - x0[1]];
                let b = o.at(t_end);
                let rel_b = [b[0] - x[0], b[1] - x[1]];
                problem.footprint.separation_to_segment(rel_a, rel_b) - o.radius
            })
            .fold(f64::INFINITY, f64::min);
        if best.is_none_or(|(c, _)| clearance > c) {
            best = Some((clearance, x));
        }
    }
    best.map(|(_, x)| Node {
        x,
        t: t_end,
        c: problem.schedule.at(t_end),
        parent: Some(0),
    })
}
