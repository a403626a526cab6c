//! Receding-horizon CP-SIPP on the scene rasterised to a grid, with its confidence from the
//! online conformal layer: the paper's "gate and ACP feed SIPP".
//!
//! **The grid.** The scene's navigable area is cut into square cells of side
//! [`DEFAULT_CELL`] `= 0.8 m/s x 0.4 s / sqrt 2 = 0.226 m`, anchored so that the robot's start
//! is a cell centre, and turned so that the straight line from the start to the goal runs
//! along the grid's diagonal. The robot makes one 8-connected move (or waits) per step, so a
//! diagonal move is exactly the protocol's top speed (`0.8 m/s`, the direct route) and a side
//! move is `0.57 m/s`. The turned grid covers more than the area: a cell whose centre lies
//! outside the area is blocked, so no plan leaves it (a robot the tracker left just outside
//! gets the cells between it and the area opened for its plan).
//!
//! **The confidence.** The online layer issues a radius `r_t(h)` per horizon at the target
//! miscoverage `a`. CP-SIPP's field is built from calibration scores; a table of `n` identical
//! rows `(r_t(1), ..., r_t(h*))` (in cell units), with the smallest `n` for which
//! `n / (n + 1) >= 1 - a`, makes its one level `c = 1 - a` exactly the online region:
//!
//! ```text
//! c(s, t) = #{j : R_j(t) <= d(s, t)} / (n + 1) >= 1 - a   <=>   d(s, t) >= r_t(t)
//! d(s, t) = min_i |s - pred_i(t)| - 1/sqrt 2 - (0.4 + snap) (cells)
//! ```
//!
//! with `snap` the distance from the robot to the centre of its cell (0 for the holonomic
//! robot, which stays on centres).
//!
//! **The receding horizon.** The pedestrians are predicted `H = 12` steps ahead; beyond the
//! certified horizon `h*` they are unknown and left out (moved off the map), so the plan is the
//! fastest way to the goal that keeps the full conformal margin at every step `1..=h*`, with
//! time bound `T = 2 h* + moves(start, goal)` (enough for any such plan). `h*` is the largest
//! horizon `<= H` with a plan (feasibility is monotone in `h*`: binary search), never past an
//! infinite radius. A step is planned at full margin when `h* >= 1` (as ACP-RRT's partial
//! branches, which are certified up to their own depth); `h* = H` is reported separately.
//! Otherwise the degraded-operation policy of ACP-RRT applies (a wait is already part of the
//! search): the radii scaled down, then the escape move, the neighbour (or staying) farthest
//! from the raw predictions one step ahead.

use crate::crowd::Forecast;
use crate::error::{CrowdError, Result};
use crate::protocol::{MAX_SPEED, PEDESTRIAN_RADIUS, ROBOT_RADIUS, STEP_SECONDS};
use cpnav_conformal::{
    CalibratedScores, ConfidenceForm, ConfidenceLevels, Point2, ScoreTable, min_count,
};
use cpnav_discrete::{
    Connectivity, DiscObstacle, FieldMode, GoalMode, Grid, MinConfidence, Planner, Problem,
    UNREACHABLE, bfs_steps, plan_with,
};
use cpnav_sampling::{Bounds, Fallback, Guarantee};

/// The default cell side (m): a diagonal move per step is `MAX_SPEED * STEP_SECONDS`.
pub const DEFAULT_CELL: f64 = MAX_SPEED * STEP_SECONDS * std::f64::consts::FRAC_1_SQRT_2;

/// Where the grid problem puts a pedestrian outside its predicted horizon (cell units).
const FAR: [f64; 2] = [-1.0e9, -1.0e9];

/// The largest grid side in cells.
const MAX_SIDE: usize = 4096;

/// The scene's area as a grid of square cells, turned by an angle.
///
/// Cell `(x, y)` has its centre at `anchor + cell R(angle) ((x, y) - anchor_cell)`.
#[derive(Debug, Clone)]
pub struct SceneGrid {
    anchor: Point2,
    anchor_cell: [f64; 2],
    /// `(cos, sin)` of the grid's angle.
    rotation: [f64; 2],
    cell: f64,
    grid: Grid,
    area: Bounds,
}

impl SceneGrid {
    /// Cells of side `cell` covering `bounds`, one of whose centres is `anchor`, turned so
    /// that the direction from `anchor` to `toward` is the grid's diagonal `(1, 1)` (no turn
    /// when they coincide).
    ///
    /// # Errors
    /// [`CrowdError::BadParameter`] for a cell that is not finite and `> 0`, non-finite
    /// points, or a grid of more than 4096 cells per side.
    pub fn new(bounds: &Bounds, cell: f64, anchor: Point2, toward: Point2) -> Result<Self> {
        if !(cell.is_finite() && cell > 0.0) {
            return Err(CrowdError::bad("cell", cell, "must be finite and > 0"));
        }
        if !anchor.iter().chain(&toward).all(|v| v.is_finite()) {
            return Err(CrowdError::bad(
                "start",
                format!("{anchor:?} -> {toward:?}"),
                "must be finite",
            ));
        }
        let (dx, dy) = (toward[0] - anchor[0], toward[1] - anchor[1]);
        let angle = if dx.hypot(dy) > 0.0 {
            dy.atan2(dx) - std::f64::consts::FRAC_PI_4
        } else {
            0.0
        };
        let rotation = [angle.cos(), angle.sin()];
        let local = |p: Point2| {
            let (u, v) = (p[0] - anchor[0], p[1] - anchor[1]);
            [
                (rotation[0] * u + rotation[1] * v) / cell,
                (-rotation[1] * u + rotation[0] * v) / cell,
            ]
        };
        let corners = [
            bounds.min,
            [bounds.max[0], bounds.min[1]],
            bounds.max,
            [bounds.min[0], bounds.max[1]],
        ];
        let mut lo = [f64::INFINITY; 2];
        let mut hi = [f64::NEG_INFINITY; 2];
        for c in corners {
            let l = local(c);
            for a in 0..2 {
                lo[a] = lo[a].min(l[a].floor().min(0.0));
                hi[a] = hi[a].max(l[a].ceil().max(0.0));
            }
        }
        let mut size = [0usize; 2];
        for a in 0..2 {
            let n = hi[a] - lo[a] + 1.0;
            if !(n >= 1.0 && n <= MAX_SIDE as f64) {
                // the area or the cell may be at fault: name both
                let (w, h) = (bounds.max[0] - bounds.min[0], bounds.max[1] - bounds.min[1]);
                return Err(CrowdError::bad(
                    "cell",
                    cell,
                    format!(
                        "gives {n} cells across the scene's area of {w:.1} x {h:.1} m (at most \
                         {MAX_SIDE}): a larger cell, or tracks that span less"
                    ),
                ));
            }
            size[a] = n as usize;
        }
        let grid = Grid::open(size[0], size[1])?;
        let mut scene = SceneGrid {
            anchor,
            anchor_cell: [-lo[0], -lo[1]],
            rotation,
            cell,
            grid,
            area: *bounds,
        };
        // the turned grid covers more than the area: the cells whose centre lies outside it
        // are blocked, so a plan never leaves the navigable area
        for y in 0..size[1] {
            for x in 0..size[0] {
                if !bounds.contains(scene.centre((x, y))) {
                    scene.grid.set_passable(x as i64, y as i64, false);
                }
            }
        }
        Ok(scene)
    }

    /// The grid for a plan from `start` (in cell `s`): a robot outside the area (the
    /// tracker's rounding) gets the cells within its distance to the area plus two cells
    /// opened, so it can always come back in.
    fn usable_from(&self, start: Point2, s: (usize, usize)) -> Grid {
        let mut cells = self.grid.clone();
        if self.grid.is_passable(s.0 as i64, s.1 as i64) {
            return cells;
        }
        let b = &self.area;
        let out = |v: f64, lo: f64, hi: f64| (lo - v).max(v - hi).max(0.0);
        let reach = out(start[0], b.min[0], b.max[0]).hypot(out(start[1], b.min[1], b.max[1]))
            + 2.0 * self.cell;
        // only the grid's own cells: a start far outside must not visit (2k + 1)^2 cells
        let (w, h) = (cells.width() as i64, cells.height() as i64);
        // a k past the grid's size opens no more cells (and 1e20 m away must not overflow)
        let k = (reach / self.cell).ceil().min((w + h) as f64) as i64 + 1;
        let (x0, x1) = ((s.0 as i64 - k).max(0), (s.0 as i64 + k).min(w - 1));
        let (y0, y1) = ((s.1 as i64 - k).max(0), (s.1 as i64 + k).min(h - 1));
        for y in y0..=y1 {
            for x in x0..=x1 {
                let c = self.centre((x as usize, y as usize));
                if (c[0] - start[0]).hypot(c[1] - start[1]) <= reach {
                    cells.set_passable(x, y, true);
                }
            }
        }
        cells.set_passable(s.0 as i64, s.1 as i64, true);
        cells
    }

    /// The cell side (m).
    pub fn cell(&self) -> f64 {
        self.cell
    }

    /// The grid.
    pub fn grid(&self) -> &Grid {
        &self.grid
    }

    /// The centre of cell `(x, y)` (m).
    pub fn centre(&self, c: (usize, usize)) -> Point2 {
        let u = (c.0 as f64 - self.anchor_cell[0]) * self.cell;
        let v = (c.1 as f64 - self.anchor_cell[1]) * self.cell;
        let [co, si] = self.rotation;
        [
            self.anchor[0] + co * u - si * v,
            self.anchor[1] + si * u + co * v,
        ]
    }

    /// The cell nearest `p` (clamped to the grid).
    pub fn nearest(&self, p: Point2) -> (usize, usize) {
        let g = self.to_cells(p);
        let clamp = |v: f64, n: usize| v.round().clamp(0.0, (n - 1) as f64) as usize;
        (
            clamp(g[0], self.grid.width()),
            clamp(g[1], self.grid.height()),
        )
    }

    /// `p` in cell coordinates (cell centres at integers).
    pub fn to_cells(&self, p: Point2) -> [f64; 2] {
        let (u, v) = (p[0] - self.anchor[0], p[1] - self.anchor[1]);
        let [co, si] = self.rotation;
        [
            (co * u + si * v) / self.cell + self.anchor_cell[0],
            (-si * u + co * v) / self.cell + self.anchor_cell[1],
        ]
    }
}

/// A plan on the grid, as cells, with the horizon it is certified over.
type Certified = Option<(usize, Vec<(usize, usize)>)>;

/// How a CP-SIPP step keeps its margin.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SippPolicy<'a> {
    /// The confidence `1 - a` of the issued regions.
    pub confidence: f64,
    /// The degraded-operation policy when no plan keeps the full margin.
    pub fallback: &'a [Fallback],
    /// The largest horizon a plan is certified over (`1..=H`).
    pub certify: usize,
}

/// One CP-SIPP step's outcome.
#[derive(Debug, Clone, PartialEq)]
pub struct SippPlan {
    /// The plan's positions at `t = 0, 1, ...` (cell centres; the first is the robot's cell).
    pub path: Vec<Point2>,
    /// The certified horizon `h*` (0 when no plan kept even a scaled margin).
    pub certified: usize,
    /// The guarantee of the step.
    pub guarantee: Guarantee,
    /// The radii planned with, `[h - 1]` (m): the issued ones times the fallback scale.
    pub used: Vec<f64>,
    /// CP-SIPP searches run.
    pub searches: usize,
    /// States expanded over the searches.
    pub expanded: u64,
}

/// The most calibration rows CP-SIPP's confidence table is built from: a miscoverage of at
/// least `1 / (MAX_ROWS + 1)`, about 1e-5 (each search builds the table, so its time grows
/// with the rows: 4 s for a 100-step ETH run at 1e-5, 61 s at 1e-6 with 10^6 rows).
const MAX_ROWS: usize = 100_000;

/// The smallest `n` with `n / (n + 1) >= confidence` (at most [`MAX_ROWS`]).
fn rows_for(confidence: f64) -> Option<usize> {
    (1..=MAX_ROWS)
        .find(|&n| min_count(confidence, n, ConfidenceForm::FiniteSample).is_some_and(|k| k <= n))
}

struct Searcher<'a> {
    grid: &'a SceneGrid,
    problem: Problem,
    forecasts: &'a [Forecast],
    rows: usize,
    to_goal: u32,
    searches: usize,
    expanded: u64,
}

impl Searcher<'_> {
    /// A plan certified over `1..=h` with the radii `radii[..h]` (m), if one exists.
    fn plan(&mut self, radii: &[f64], h: usize) -> Result<Option<Vec<(usize, usize)>>> {
        let cell = self.grid.cell;
        // a finite radius stays finite in cells (1e308 m over a cell of 0.25 m overflowed,
        // and the table refused the infinite score it made): f64::MAX covers any clearance
        let row: Vec<f64> = radii[..h]
            .iter()
            .map(|r| (r / cell).min(f64::MAX))
            .collect();
        let table = ScoreTable::from_rows(&vec![row; self.rows])?;
        self.problem.scores = CalibratedScores::new(&table);
        self.problem.horizon = 2 * h + self.to_goal as usize;
        self.problem.obstacles = self
            .forecasts
            .iter()
            .map(|f| {
                let mut path = Vec::with_capacity(h + 2);
                path.push(FAR);
                // a forecast too far away for cells (1e308 m overflows) is far away
                path.extend(f.path[..h].iter().map(|&p| {
                    let c = self.grid.to_cells(p);
                    if c.iter().all(|v| v.abs() < -FAR[0]) {
                        c
                    } else {
                        FAR
                    }
                }));
                path.push(FAR);
                DiscObstacle {
                    radius: PEDESTRIAN_RADIUS / cell,
                    path,
                }
            })
            .collect();
        let out = plan_with(&self.problem, Planner::CpSipp, FieldMode::Lazy)?;
        self.searches += out.searches;
        self.expanded += out.expanded;
        Ok(out.path)
    }

    /// The largest `h* in 1..=h_max` with a plan, and the plan.
    fn largest(&mut self, radii: &[f64], h_max: usize) -> Result<Certified> {
        if h_max == 0 {
            return Ok(None);
        }
        if let Some(p) = self.plan(radii, h_max)? {
            return Ok(Some((h_max, p)));
        }
        let Some(mut best) = self.plan(radii, 1)? else {
            return Ok(None);
        };
        // invariant: lo has a plan (best), hi has none
        let (mut lo, mut hi) = (1, h_max);
        while hi - lo > 1 {
            let mid = (lo + hi) / 2;
            match self.plan(radii, mid)? {
                Some(p) => {
                    lo = mid;
                    best = p;
                }
                None => hi = mid,
            }
        }
        Ok(Some((lo, best)))
    }
}

/// Plans one CP-SIPP step from `start` to `goal` among the forecast pedestrians with the
/// issued radii `issued[h - 1]` (m) at `policy.confidence = 1 - a` (see the module docs).
///
/// # Errors
/// A confidence outside `(0, 1)`; forecasts shorter than the radii; a start or goal that is
/// not finite.
pub fn plan_sipp_step(
    grid: &SceneGrid,
    start: Point2,
    goal: Point2,
    forecasts: &[Forecast],
    issued: &[f64],
    policy: &SippPolicy<'_>,
) -> Result<SippPlan> {
    let SippPolicy {
        confidence,
        fallback,
        certify,
    } = *policy;
    for (name, p) in [("start", start), ("goal", goal)] {
        if !(p[0].is_finite() && p[1].is_finite()) {
            return Err(CrowdError::bad(name, format!("{p:?}"), "must be finite"));
        }
    }
    let horizon = issued.len();
    if forecasts.iter().any(|f| f.path.len() < horizon) {
        return Err(CrowdError::bad(
            "forecasts",
            horizon,
            "every forecast needs a position per horizon",
        ));
    }
    if !(confidence > 0.0 && confidence < 1.0) {
        return Err(CrowdError::bad(
            "confidence",
            confidence,
            "must be in (0, 1)",
        ));
    }
    let rows = rows_for(confidence).ok_or_else(|| {
        CrowdError::bad(
            "miscoverage",
            format!("{:.3e}", 1.0 - confidence),
            "CP-SIPP's finite-sample confidence table needs a miscoverage of at least 1e-5",
        )
    })?;
    let s = grid.nearest(start);
    let g = grid.nearest(goal);
    let snap = {
        let c = grid.centre(s);
        (start[0] - c[0]).hypot(start[1] - c[1])
    };
    let cells = grid.usable_from(start, s);
    let width = cells.width();
    let to_goal = bfs_steps(&cells, g.1 * width + g.0, Connectivity::Eight)[s.1 * width + s.0];
    if to_goal == UNREACHABLE {
        return Err(CrowdError::bad("goal", format!("{goal:?}"), "unreachable"));
    }
    let problem = Problem {
        grid: cells,
        connectivity: Connectivity::Eight,
        start: s,
        goal: g,
        robot_radius: (ROBOT_RADIUS + snap) / grid.cell,
        horizon: 0,
        scores: CalibratedScores::new(&ScoreTable::from_rows(&[[0.0]])?),
        levels: ConfidenceLevels::new(&[confidence])?,
        min_confidence: MinConfidence::Value(confidence),
        gamma: 0.0,
        goal_mode: GoalMode::Arrive,
        obstacles: Vec::new(),
        form: ConfidenceForm::FiniteSample,
    };
    let mut searcher = Searcher {
        grid,
        problem,
        forecasts,
        rows,
        to_goal,
        searches: 0,
        expanded: 0,
    };
    let finite = |r: &[f64]| r.iter().take_while(|x| x.is_finite()).count().min(certify);
    let world = |p: Vec<(usize, usize)>| p.into_iter().map(|c| grid.centre(c)).collect();
    let done = |path, certified, guarantee, used, s: &Searcher<'_>| SippPlan {
        path,
        certified,
        guarantee,
        used,
        searches: s.searches,
        expanded: s.expanded,
    };
    if let Some((h, p)) = searcher.largest(issued, finite(issued))? {
        return Ok(done(
            world(p),
            h,
            Guarantee::Full,
            issued.to_vec(),
            &searcher,
        ));
    }
    for rung in fallback {
        match *rung {
            // a wait is part of every search: nothing more to try
            Fallback::Wait => {}
            Fallback::Shrink { scale } => {
                let radii = cpnav_sampling::scaled_radii(issued, scale);
                if let Some((h, p)) = searcher.largest(&radii, finite(&radii))? {
                    return Ok(done(
                        world(p),
                        h,
                        Guarantee::Degraded { scale },
                        radii,
                        &searcher,
                    ));
                }
            }
            Fallback::Escape => {
                let path = vec![grid.centre(s), escape_cell(grid, s, forecasts)];
                return Ok(done(
                    path,
                    0,
                    Guarantee::Escape,
                    vec![0.0; horizon],
                    &searcher,
                ));
            }
        }
    }
    Ok(done(
        vec![grid.centre(s)],
        0,
        Guarantee::Stuck,
        vec![0.0; horizon],
        &searcher,
    ))
}

/// The neighbour of `s` (or `s`) farthest from the raw one-step predictions.
fn escape_cell(grid: &SceneGrid, s: (usize, usize), forecasts: &[Forecast]) -> Point2 {
    let (w, h) = (grid.grid.width() as i64, grid.grid.height() as i64);
    let mut best = (f64::NEG_INFINITY, grid.centre(s));
    for dy in -1..=1i64 {
        for dx in -1..=1i64 {
            let (x, y) = (s.0 as i64 + dx, s.1 as i64 + dy);
            let own = dx == 0 && dy == 0;
            if !(0..w).contains(&x) || !(0..h).contains(&y) || !(own || grid.grid.is_passable(x, y))
            {
                continue;
            }
            let c = grid.centre((x as usize, y as usize));
            let clearance = forecasts
                .iter()
                .filter_map(|f| f.path.first())
                .map(|p| (c[0] - p[0]).hypot(c[1] - p[1]))
                .fold(f64::INFINITY, f64::min);
            if clearance > best.0 {
                best = (clearance, c);
            }
        }
    }
    best.1
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::crowd::ForecastKind;

    fn policy(fallback: &[Fallback]) -> SippPolicy<'_> {
        SippPolicy {
            confidence: 0.9,
            fallback,
            certify: 12,
        }
    }

    fn area() -> Bounds {
        Bounds::new([0.0, 0.0], [10.0, 6.0]).expect("bounds")
    }

    #[test]
    fn the_anchor_is_a_cell_centre_and_a_diagonal_is_top_speed() {
        let g = SceneGrid::new(&area(), DEFAULT_CELL, [1.3, 2.9], [9.0, 1.0]).expect("grid");
        let c = g.nearest([1.3, 2.9]);
        let p = g.centre(c);
        assert!((p[0] - 1.3).abs() < 1e-12 && (p[1] - 2.9).abs() < 1e-12);
        // the way to the goal is the diagonal
        let q = g.to_cells([9.0, 1.0]);
        let (ux, uy) = (q[0] - c.0 as f64, q[1] - c.1 as f64);
        assert!((ux - uy).abs() < 1e-9 && ux > 0.0, "{q:?}");
        let back = g.to_cells(g.centre((c.0 + 3, c.1 + 1)));
        assert!(
            (back[0] - (c.0 + 3) as f64).abs() < 1e-9 && (back[1] - (c.1 + 1) as f64).abs() < 1e-9
        );
        assert!((DEFAULT_CELL * 2f64.sqrt() - MAX_SPEED * STEP_SECONDS).abs() < 1e-12);
        assert_eq!(rows_for(0.9), Some(9));
    }

    #[test]
    fn a_start_far_outside_the_area_opens_the_grid_without_visiting_its_distance_squared() {
        // 1e5 m outside: (2k + 1)^2 with k = reach / cell is about 8e11 cells to visit
        let g = SceneGrid::new(&area(), DEFAULT_CELL, [1.0, 3.0], [9.0, 3.0]).expect("grid");
        let far = [1.0e5, 3.0];
        let s = g.nearest(far);
        let t = std::time::Instant::now();
        let cells = g.usable_from(far, s);
        assert!(t.elapsed().as_secs_f64() < 5.0, "{:?}", t.elapsed());
        // the cells within the distance to the area plus two cells open, beyond the area's
        let count = |c: &Grid| {
            (0..c.height())
                .flat_map(|y| (0..c.width()).map(move |x| (x, y)))
                .filter(|&(x, y)| c.is_passable(x as i64, y as i64))
                .count()
        };
        assert!(cells.is_passable(s.0 as i64, s.1 as i64));
        assert!(
            count(&cells) > count(g.grid()),
            "{} {}",
            count(&cells),
            count(g.grid())
        );
    }

    #[test]
    fn the_turned_grid_never_leaves_the_area() {
        // the grid is turned by 45 degrees: its cells cover a square larger than the area
        let a = area();
        let g = SceneGrid::new(&a, DEFAULT_CELL, [1.0, 3.0], [9.0, 3.0]).expect("grid");
        let (mut open, mut blocked) = (0, 0);
        for y in 0..g.grid().height() {
            for x in 0..g.grid().width() {
                let c = g.centre((x, y));
                if g.grid().is_passable(x as i64, y as i64) {
                    assert!(a.contains(c), "open cell {c:?} outside the area");
                    open += 1;
                } else {
                    assert!(!a.contains(c), "blocked cell {c:?} inside the area");
                    blocked += 1;
                }
            }
        }
        assert!(open > 0 && blocked > 0, "{open} open, {blocked} blocked");
        // a pedestrian walking at the robot from the goal with a wide margin pushes it back:
        // the plan retreats, but stays in the area
        let ped = Forecast {
            ped: 1,
            observed: [4.0, 3.0],
            path: (1..=12).map(|h| [4.0 - 0.5 * h as f64, 3.0]).collect(),
            kind: ForecastKind::Model,
        };
        let radii: Vec<f64> = (1..=12).map(|h| 0.3 * h as f64).collect();
        let p = plan_sipp_step(
            &g,
            [1.0, 3.0],
            [9.0, 3.0],
            std::slice::from_ref(&ped),
            &radii,
            &policy(&[]),
        )
        .expect("plan");
        for q in &p.path {
            assert!(a.contains(*q), "{q:?} outside the area");
        }
        // a robot a little outside the area, in a blocked cell (the tracker's rounding), still
        // plans
        let edge = g.nearest([-0.3, 3.0]);
        assert!(!g.grid().is_passable(edge.0 as i64, edge.1 as i64));
        let out = plan_sipp_step(&g, [-0.3, 3.0], [9.0, 3.0], &[], &[0.5; 12], &policy(&[]))
            .expect("plan from the edge");
        assert_eq!(out.guarantee, Guarantee::Full);
        // it comes back in at once and stays in
        let back = out
            .path
            .iter()
            .position(|q| a.contains(*q))
            .expect("back in");
        assert!(back <= 3, "{:?}", &out.path[..4]);
        for q in &out.path[back..] {
            assert!(a.contains(*q), "{q:?} outside the area");
        }
    }

    #[test]
    fn a_start_far_outside_plans_and_a_non_finite_one_is_an_error() {
        let g = SceneGrid::new(&area(), DEFAULT_CELL, [1.0, 3.0], [9.0, 3.0]).expect("grid");
        // 1e20 m away: the opened neighbourhood is the grid's own cells (its size overflowed
        // an i64 before)
        let far = plan_sipp_step(&g, [1e20, 3.0], [9.0, 3.0], &[], &[0.5; 12], &policy(&[]));
        assert!(far.is_ok(), "{far:?}");
        for (start, goal, name) in [
            ([f64::INFINITY, 3.0], [9.0, 3.0], "start"),
            ([1.0, f64::NAN], [9.0, 3.0], "start"),
            ([1.0, 3.0], [9.0, f64::NEG_INFINITY], "goal"),
        ] {
            let e = plan_sipp_step(&g, start, goal, &[], &[0.5; 12], &policy(&[])).unwrap_err();
            assert!(
                matches!(&e, CrowdError::BadParameter { name: n, .. } if n == name),
                "{e}"
            );
        }
    }

    #[test]
    fn free_space_goes_straight_and_a_standing_pedestrian_is_avoided_by_its_margin() {
        let g = SceneGrid::new(&area(), DEFAULT_CELL, [1.0, 3.0], [9.0, 3.0]).expect("grid");
        let free = plan_sipp_step(&g, [1.0, 3.0], [9.0, 3.0], &[], &[0.5; 12], &policy(&[]))
            .expect("plan");
        assert_eq!(free.guarantee, Guarantee::Full);
        assert_eq!(free.certified, 12);
        // diagonal moves at top speed along the straight line
        let moves = free.path.len() - 1;
        assert_eq!(moves, (8.0 / (MAX_SPEED * STEP_SECONDS)).round() as usize);
        for q in &free.path {
            assert!((q[1] - 3.0).abs() < 1e-9, "{q:?}");
        }
        // a pedestrian standing on the way, 1 m margin
        let ped = Forecast {
            ped: 1,
            observed: [4.0, 3.0],
            path: vec![[4.0, 3.0]; 12],
            kind: ForecastKind::Model,
        };
        let p = plan_sipp_step(
            &g,
            [1.0, 3.0],
            [9.0, 3.0],
            std::slice::from_ref(&ped),
            &[1.0; 12],
            &policy(&[]),
        )
        .expect("plan");
        assert_eq!(p.guarantee, Guarantee::Full);
        for q in &p.path[1..=12] {
            let d = (q[0] - 4.0).hypot(q[1] - 3.0);
            assert!(
                d >= PEDESTRIAN_RADIUS + ROBOT_RADIUS + 1.0 - 1e-9,
                "{q:?} at {d}"
            );
        }
    }

    #[test]
    fn a_robot_inside_the_margin_degrades_then_escapes() {
        let g = SceneGrid::new(&area(), DEFAULT_CELL, [5.0, 3.0], [9.0, 3.0]).expect("grid");
        let ped = Forecast {
            ped: 1,
            observed: [5.2, 3.0],
            path: vec![[5.2, 3.0]; 12],
            kind: ForecastKind::Model,
        };
        let peds = std::slice::from_ref(&ped);
        let p = plan_sipp_step(&g, [5.0, 3.0], [9.0, 3.0], peds, &[3.0; 12], &policy(&[]))
            .expect("plan");
        assert_eq!(p.guarantee, Guarantee::Stuck);
        let p = plan_sipp_step(
            &g,
            [5.0, 3.0],
            [9.0, 3.0],
            peds,
            &[3.0; 12],
            &policy(&cpnav_sampling::DEFAULT_FALLBACK),
        )
        .expect("plan");
        assert_eq!(p.guarantee, Guarantee::Escape);
        assert!(
            p.path[1][0] < 5.0,
            "away from the pedestrian: {:?}",
            p.path[1]
        );
        // an infinite radius at h = 4 certifies at most 3 steps
        let mut radii = vec![0.1; 12];
        radii[3] = f64::INFINITY;
        let p =
            plan_sipp_step(&g, [1.0, 1.0], [9.0, 5.0], &[], &radii, &policy(&[])).expect("plan");
        assert_eq!((p.guarantee, p.certified), (Guarantee::Full, 3));
    }

    #[test]
    fn radii_and_forecasts_too_large_for_cells_plan_as_huge_and_far() {
        let g = SceneGrid::new(&area(), DEFAULT_CELL, [1.0, 1.0], [9.0, 5.0]).expect("grid");
        // a forecast at 1e308 m overflowed to an infinite cell ("is not a finite point")
        let far = Forecast {
            ped: 1,
            observed: [1.7e308, 3.0],
            path: vec![[1.7e308, 3.0]; 12],
            kind: ForecastKind::Model,
        };
        let p = plan_sipp_step(&g, [1.0, 1.0], [9.0, 5.0], &[far], &[0.1; 12], &policy(&[]))
            .expect("a far pedestrian");
        assert_eq!((p.guarantee, p.certified), (Guarantee::Full, 12));
        // a radius of 1e308 m overflowed to an infinite score in cells ("score ... is inf");
        // it covers every cell around a pedestrian in the area
        let near = Forecast {
            ped: 2,
            observed: [5.0, 3.0],
            path: vec![[5.0, 3.0]; 12],
            kind: ForecastKind::Model,
        };
        let p = plan_sipp_step(
            &g,
            [1.0, 1.0],
            [9.0, 5.0],
            &[near],
            &[1e308; 12],
            &policy(&[]),
        )
        .expect("a huge radius");
        assert_eq!(p.guarantee, Guarantee::Stuck);
    }
}
