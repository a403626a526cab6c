//! The confidence field: the discrete level of every `(cell, t)`, and safe intervals per
//! `(cell, level)` (paper Sec. 3.1.2).
//!
//! ## From counting to distances
//! For level `c_l` and time `t`, [`CalibratedScores::radius`] gives the smallest clearance
//! `r_l(t)` whose confidence reaches `c_l`, exactly consistent with the float comparison:
//! ```text
//! level(s, t) >= c_l   <=>   d(s, t) >= r_l(t)
//! ```
//! Far from every obstacle, `d = +inf` and the confidence is the obstacle-free `n / (n + 1)`,
//! whose level we call the *free* level `l_f`. Its radius `r_f(t)` is the largest finite radius
//! that matters: a cell whose clearance is at least `r_f(t)` has the free level. So at each `t`
//! only cells within `r_f(t) + radius_i + robot_radius` of some obstacle centre differ from the
//! free level, and the build stamps exactly those:
//! ```text
//! for t in 1..=T, for each obstacle i: the box of cells within r_f(t) + radius_i + robot + 1
//!     of p_i(t): keep the smallest |s - p_i(t)| - radius_i per cell
//! then for each touched cell: d = min - robot; code = the first level l in l_f..=l_max with
//!     d >= r_l(t), or BLOCKED
//! ```
//! The cost is `O(sum_t sum_i box_i(t))`: it grows with obstacles x horizon x radius^2, never with
//! cells x obstacles. Codes are run-length encoded per cell as they are produced (obstacles move
//! a fraction of a cell per step, so a cell keeps its code for several steps), giving per cell a
//! short time-sorted list of runs `[t_a, t_b] -> code`; every time outside a run has the free code.
//!
//! ## Safe intervals
//! The safe intervals of `(v, l)` are the maximal runs of `t in 1..=T` with `code(v, t) <= l`: the
//! complement of the runs whose code exceeds `l`. They are nested: the intervals of a lower level
//! contain those of a higher one. [`IntervalCache`] builds them lazily per cell for all levels.

use crate::grid::Grid;
use crate::problem::{Problem, obstacle_clearance};
use cpnav_conformal::Quantile;
use std::time::Instant;

/// The code of a `(cell, t)` that is not admissible at any level the field was built for.
pub const BLOCKED: u8 = u8::MAX;

/// A time run `[start, end]` (inclusive) with one level code.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Run {
    /// First time of the run.
    pub start: u32,
    /// Last time of the run (inclusive).
    pub end: u32,
    /// Level index, or [`BLOCKED`].
    pub code: u8,
}

/// A closed time interval `[start, end]`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Interval {
    /// First time.
    pub start: u32,
    /// Last time (inclusive).
    pub end: u32,
}

/// The discrete level of every `(cell, t)`, `1 <= t <= T`, for levels `l_f..=l_max`.
#[derive(Debug, Clone)]
pub struct ConfidenceField {
    horizon: u32,
    passable: Vec<bool>,
    free_code: u8,
    max_code: Option<usize>,
    offsets: Vec<u32>,
    runs: Vec<Run>,
    stamped: u64,
    build_ms: f64,
}

impl ConfidenceField {
    /// Builds the field for the levels with index `<= max_level` (`None`: no level is
    /// admissible, every `(cell, t >= 1)` is [`BLOCKED`]).
    ///
    /// The problem must be valid ([`Problem::validate`]).
    pub fn build(problem: &Problem, max_level: Option<usize>) -> Self {
        let clock = Instant::now();
        let grid = &problem.grid;
        let horizon = problem.horizon as u32;
        let passable: Vec<bool> = (0..grid.len()).map(|c| grid.cell_passable(c)).collect();
        let n = problem.scores.samples();
        let free = problem.levels.level_of(problem.form.obstacle_free(n));
        let max_level = max_level.filter(|&m| m < problem.levels.len());
        let mut field = Self {
            horizon,
            passable,
            free_code: BLOCKED,
            max_code: max_level,
            offsets: vec![0; grid.len() + 1],
            runs: Vec::new(),
            stamped: 0,
            build_ms: 0.0,
        };
        let (Some(free), Some(lmax)) = (free, max_level) else {
            field.build_ms = clock.elapsed().as_secs_f64() * 1e3;
            return field;
        };
        if free > lmax {
            field.build_ms = clock.elapsed().as_secs_f64() * 1e3;
            return field;
        }
        field.free_code = free as u8;
        // radii per score column: radii[col - 1][l - free]
        let k = problem.scores.horizons();
        let radii: Vec<Vec<f64>> = (1..=k)
            .map(|col| {
                (free..=lmax)
                    .map(|l| {
                        match problem
                            .scores
                            .radius(col, problem.levels.get(l), problem.form)
                        {
                            Quantile::Finite(r) => r,
                            Quantile::Infinite => f64::INFINITY,
                        }
                    })
                    .collect()
            })
            .collect();
        let mut builder = RunBuilder::new(grid.len());
        let mut best = vec![f64::INFINITY; grid.len()];
        let mut touched: Vec<u32> = Vec::new();
        let robot = problem.robot_radius;
        for t in 1..=problem.horizon {
            let r = &radii[t.min(k) - 1];
            let r_free = r[0];
            for o in &problem.obstacles {
                let p = o.position(t);
                stamp_disc(grid, p, r_free + o.radius + robot, |cell, x, y| {
                    let d = obstacle_clearance(x, y, p, o.radius);
                    let b = &mut best[cell];
                    if b.is_infinite() {
                        touched.push(cell as u32);
                    }
                    if d < *b {
                        *b = d;
                    }
                });
            }
            field.stamped += touched.len() as u64;
            for &cell in &touched {
                let cell = cell as usize;
                let d = best[cell] - robot;
                best[cell] = f64::INFINITY;
                if d >= r_free {
                    continue;
                }
                let code = r[1..]
                    .iter()
                    .position(|&ri| d >= ri)
                    .map_or(BLOCKED, |i| (free + 1 + i) as u8);
                builder.push(cell, t as u32, code);
            }
            touched.clear();
        }
        let (offsets, runs) = builder.finish();
        field.offsets = offsets;
        field.runs = runs;
        field.build_ms = clock.elapsed().as_secs_f64() * 1e3;
        field
    }

    /// The horizon `T`.
    pub fn horizon(&self) -> usize {
        self.horizon as usize
    }

    /// The free level index `l_f` (the level of the obstacle-free confidence), if it is within
    /// the levels the field was built for.
    pub fn free_level(&self) -> Option<usize> {
        (self.free_code != BLOCKED).then_some(self.free_code as usize)
    }

    /// The largest level index the field was built for.
    pub fn max_level(&self) -> Option<usize> {
        self.max_code
    }

    /// The runs of non-free codes of `cell`, time-sorted.
    pub fn runs(&self, cell: usize) -> &[Run] {
        &self.runs[self.offsets[cell] as usize..self.offsets[cell + 1] as usize]
    }

    /// The level code of `(cell, t)`, `1 <= t <= T`: a level index in `l_f..=l_max`, or
    /// [`BLOCKED`] (impassable, below `l_max`, or `t` outside `1..=T`).
    pub fn code(&self, cell: usize, t: usize) -> u8 {
        if t == 0 || t > self.horizon as usize || !self.passable[cell] {
            return BLOCKED;
        }
        let runs = self.runs(cell);
        let t = t as u32;
        let i = runs.partition_point(|r| r.end < t);
        match runs.get(i) {
            Some(r) if r.start <= t => r.code,
            _ => self.free_code,
        }
    }

    /// Whether `(cell, t)` has a level with index `<= max_level` (and `t` in `1..=T`).
    pub fn admissible(&self, cell: usize, t: usize, max_level: usize) -> bool {
        let c = self.code(cell, t);
        c != BLOCKED && (c as usize) <= max_level
    }

    /// How many `(cell, t)` pairs the build stamped (cells near an obstacle).
    pub fn stamped(&self) -> u64 {
        self.stamped
    }

    /// Number of runs stored.
    pub fn run_count(&self) -> usize {
        self.runs.len()
    }

    /// Wall time of the build in milliseconds.
    pub fn build_ms(&self) -> f64 {
        self.build_ms
    }

    /// Whether `cell` is passable.
    pub fn passable(&self, cell: usize) -> bool {
        self.passable[cell]
    }

    /// Number of cells.
    pub fn cells(&self) -> usize {
        self.passable.len()
    }

    /// Writes the safe intervals of `(cell, level)` into `out` (cleared first).
    pub fn safe_intervals_into(&self, cell: usize, level: usize, out: &mut Vec<Interval>) {
        out.clear();
        if !self.passable[cell] || self.free_code == BLOCKED || level < self.free_code as usize {
            return;
        }
        let mut next = 1u32;
        for r in self.runs(cell) {
            if r.code != BLOCKED && (r.code as usize) <= level {
                continue;
            }
            if r.start > next {
                out.push(Interval {
                    start: next,
                    end: r.start - 1,
                });
            }
            next = r.end + 1;
        }
        if next <= self.horizon {
            out.push(Interval {
                start: next,
                end: self.horizon,
            });
        }
    }

    /// The safe intervals of `(cell, level)`: maximal runs of `t in 1..=T` with code `<= level`.
    pub fn safe_intervals(&self, cell: usize, level: usize) -> Vec<Interval> {
        let mut v = Vec::new();
        self.safe_intervals_into(cell, level, &mut v);
        v
    }
}

/// Calls `f(cell, x, y)` for every passable cell of the box `|x - p.x| < reach + 1`,
/// `|y - p.y| < reach + 1` (a one-cell margin keeps the box conservative under rounding).
fn stamp_disc(grid: &Grid, p: [f64; 2], reach: f64, mut f: impl FnMut(usize, usize, usize)) {
    if reach.is_nan() || reach <= -1.0 {
        return;
    }
    let m = reach + 1.0;
    let (w, h) = (grid.width() as f64, grid.height() as f64);
    let x0 = (p[0] - m).ceil().max(0.0);
    let x1 = (p[0] + m).floor().min(w - 1.0);
    let y0 = (p[1] - m).ceil().max(0.0);
    let y1 = (p[1] + m).floor().min(h - 1.0);
    if !(x0 <= x1 && y0 <= y1) {
        return;
    }
    let (x0, x1, y0, y1) = (x0 as usize, x1 as usize, y0 as usize, y1 as usize);
    let m2 = m * m;
    for y in y0..=y1 {
        let dy = y as f64 - p[1];
        let row = y * grid.width();
        for x in x0..=x1 {
            let dx = x as f64 - p[0];
            if dx * dx + dy * dy >= m2 {
                continue;
            }
            let cell = row + x;
            if grid.cell_passable(cell) {
                f(cell, x, y);
            }
        }
    }
}

/// Run-length encodes per-cell codes as they arrive in time order.
struct RunBuilder {
    open: Vec<Run>,
    closed: Vec<(u32, Run)>,
}

const NO_RUN: u8 = BLOCKED - 1;

impl RunBuilder {
    fn new(cells: usize) -> Self {
        Self {
            open: vec![
                Run {
                    start: 0,
                    end: 0,
                    code: NO_RUN,
                };
                cells
            ],
            closed: Vec::new(),
        }
    }

    fn push(&mut self, cell: usize, t: u32, code: u8) {
        let o = &mut self.open[cell];
        if o.code == code && o.end + 1 == t {
            o.end = t;
            return;
        }
        if o.code != NO_RUN {
            self.closed.push((cell as u32, *o));
        }
        *o = Run {
            start: t,
            end: t,
            code,
        };
    }

    /// Counting sort by cell (stable, so each cell's runs stay time-sorted).
    fn finish(mut self) -> (Vec<u32>, Vec<Run>) {
        for (cell, o) in self.open.iter().enumerate() {
            if o.code != NO_RUN {
                self.closed.push((cell as u32, *o));
            }
        }
        let cells = self.open.len();
        let mut offsets = vec![0u32; cells + 1];
        for (cell, _) in &self.closed {
            offsets[*cell as usize + 1] += 1;
        }
        for i in 0..cells {
            offsets[i + 1] += offsets[i];
        }
        let mut fill = offsets.clone();
        let mut runs = vec![
            Run {
                start: 0,
                end: 0,
                code: 0
            };
            self.closed.len()
        ];
        for (cell, r) in self.closed {
            let slot = &mut fill[cell as usize];
            runs[*slot as usize] = r;
            *slot += 1;
        }
        (offsets, runs)
    }
}

/// Lazily built safe intervals of every level for the cells a search touches.
#[derive(Debug)]
pub struct IntervalCache {
    levels: usize,
    first_level: usize,
    slot: Vec<u32>,
    level_offsets: Vec<u32>,
    intervals: Vec<Interval>,
    scratch: Vec<Interval>,
}

const NOT_BUILT: u32 = u32::MAX;

impl IntervalCache {
    /// A cache for the levels `first_level..=last_level` of `field`.
    pub fn new(field: &ConfidenceField, first_level: usize, last_level: usize) -> Self {
        Self {
            levels: (last_level + 1).saturating_sub(first_level),
            first_level,
            slot: vec![NOT_BUILT; field.cells()],
            level_offsets: Vec::new(),
            intervals: Vec::new(),
            scratch: Vec::new(),
        }
    }

    /// Builds the intervals of `cell` for every level of the cache, if not built yet.
    pub fn ensure(&mut self, field: &ConfidenceField, cell: usize) {
        if self.slot[cell] == NOT_BUILT {
            self.slot[cell] = (self.level_offsets.len() / (self.levels + 1)) as u32;
            for l in 0..self.levels {
                self.level_offsets.push(self.intervals.len() as u32);
                field.safe_intervals_into(cell, self.first_level + l, &mut self.scratch);
                self.intervals.extend_from_slice(&self.scratch);
            }
            self.level_offsets.push(self.intervals.len() as u32);
        }
    }

    /// The intervals of `(cell, level)` after [`IntervalCache::ensure`] (empty before).
    pub fn slice(&self, cell: usize, level: usize) -> &[Interval] {
        if self.slot[cell] == NOT_BUILT || level < self.first_level {
            return &[];
        }
        let li = level - self.first_level;
        if li >= self.levels {
            return &[];
        }
        let base = self.slot[cell] as usize * (self.levels + 1);
        let a = self.level_offsets[base + li] as usize;
        let b = self.level_offsets[base + li + 1] as usize;
        &self.intervals[a..b]
    }

    /// The safe intervals of `(cell, level)` (`level` in the cache's range), built on demand.
    pub fn get(&mut self, field: &ConfidenceField, cell: usize, level: usize) -> &[Interval] {
        self.ensure(field, cell);
        self.slice(cell, level)
    }

    /// The interval of `(cell, level)` that contains `t`, if any.
    pub fn find(
        &mut self,
        field: &ConfidenceField,
        cell: usize,
        level: usize,
        t: u32,
    ) -> Option<Interval> {
        let iv = self.get(field, cell, level);
        let i = iv.partition_point(|r| r.end < t);
        iv.get(i).copied().filter(|r| r.start <= t)
    }
}
