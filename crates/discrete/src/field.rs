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
use std::cell::{Cell, OnceCell};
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

/// How the field computes its per-cell runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum FieldMode {
    /// Per cell on first use, from a space-time bucket index of the obstacles: the cost follows
    /// the cells a search touches (the default of [`crate::plan`]).
    #[default]
    Lazy,
    /// Every cell at build time, by stamping the cells near each obstacle at each time.
    Eager,
}

/// Smallest and largest cells per side of a bucket of the lazy obstacle index; in between, the
/// bucket side follows the largest inflated obstacle reach.
const BUCKET_MIN: usize = 4;
const BUCKET_MAX: usize = 16;
/// Time steps per block of the lazy obstacle index.
const BLOCK: usize = 8;

/// Obstacles by (time block, bucket): obstacle `i` is listed for a block and a bucket when its
/// inflated disc may reach the bucket at some time of the block.
#[derive(Debug, Clone)]
struct ObstacleIndex {
    bucket: usize,
    block: usize,
    buckets_x: usize,
    buckets: usize,
    offsets: Vec<u32>,
    ids: Vec<u32>,
}

/// The discrete level of every `(cell, t)`, `1 <= t <= T`, for levels `l_f..=l_max`.
///
/// The per-cell runs are computed on first use in [`FieldMode::Lazy`] (interior caching:
/// the field is not `Sync`), or all at build time in [`FieldMode::Eager`]; both give the same
/// runs.
#[derive(Debug)]
pub struct ConfidenceField<'a> {
    problem: &'a Problem,
    horizon: u32,
    free_code: u8,
    max_code: Option<usize>,
    /// `radii[col - 1][l - l_f]`
    radii: Vec<Vec<f64>>,
    cells: Vec<OnceCell<Box<[Run]>>>,
    index: Option<ObstacleIndex>,
    stamped: Cell<u64>,
    runs_total: Cell<u64>,
    lazy_ns: Cell<u64>,
    build_ms: f64,
}

impl<'a> ConfidenceField<'a> {
    /// Builds the field for the levels with index `<= max_level` (`None`: no level is
    /// admissible, every `(cell, t >= 1)` is [`BLOCKED`]), eagerly.
    ///
    /// The problem must be valid ([`Problem::validate`]).
    pub fn build(problem: &'a Problem, max_level: Option<usize>) -> Self {
        Self::build_with(problem, max_level, FieldMode::Eager)
    }

    /// Builds the field in the given mode.
    pub fn build_with(problem: &'a Problem, max_level: Option<usize>, mode: FieldMode) -> Self {
        let clock = Instant::now();
        let grid = &problem.grid;
        let n = problem.scores.samples();
        let free = problem.levels.level_of(problem.form.obstacle_free(n));
        let max_level = max_level.filter(|&m| m < problem.levels.len());
        let mut field = Self {
            problem,
            horizon: problem.horizon as u32,
            free_code: BLOCKED,
            max_code: max_level,
            radii: Vec::new(),
            cells: (0..grid.len()).map(|_| OnceCell::new()).collect(),
            index: None,
            stamped: Cell::new(0),
            runs_total: Cell::new(0),
            lazy_ns: Cell::new(0),
            build_ms: 0.0,
        };
        if let (Some(free), Some(lmax)) = (free, max_level)
            && free <= lmax
        {
            field.free_code = free as u8;
            let k = problem.scores.horizons();
            field.radii = (1..=k)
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
            match mode {
                FieldMode::Eager => field.stamp_all(),
                FieldMode::Lazy => field.index = Some(field.build_index()),
            }
        } else {
            // nothing is admissible at t >= 1: every cell has no runs and the BLOCKED free code
            for c in &field.cells {
                let _ = c.set(Box::new([]));
            }
        }
        field.build_ms = clock.elapsed().as_secs_f64() * 1e3;
        field
    }

    /// The radii of the levels `l_f..=l_max` at time `t >= 1`.
    fn radii_at(&self, t: usize) -> &[f64] {
        &self.radii[t.min(self.radii.len()) - 1]
    }

    /// Eager build: stamp the cells near every obstacle at every time (see the module docs).
    fn stamp_all(&mut self) {
        let problem = self.problem;
        let grid = &problem.grid;
        let free = self.free_code as usize;
        let mut builder = RunBuilder::new(grid.len());
        let mut best = vec![f64::INFINITY; grid.len()];
        let mut touched: Vec<u32> = Vec::new();
        let robot = problem.robot_radius;
        let mut stamped = 0u64;
        for t in 1..=problem.horizon {
            let r = self.radii_at(t);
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
            stamped += touched.len() as u64;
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
        for (cell, slot) in self.cells.iter().enumerate() {
            let (a, b) = (offsets[cell] as usize, offsets[cell + 1] as usize);
            let _ = slot.set(runs[a..b].into());
        }
        self.stamped.set(stamped);
        self.runs_total.set(runs.len() as u64);
    }

    /// Lazy build: list each obstacle in the buckets its inflated disc may reach during each
    /// time block (one-cell margin, so the lists are conservative under rounding).
    fn build_index(&self) -> ObstacleIndex {
        let problem = self.problem;
        let grid = &problem.grid;
        let horizon = problem.horizon;
        let max_reach = self.radii.iter().map(|r| r[0]).fold(0.0, f64::max)
            + problem.robot_radius
            + problem
                .obstacles
                .iter()
                .map(|o| o.radius)
                .fold(0.0, f64::max);
        let bucket = (max_reach.ceil() as usize).clamp(BUCKET_MIN, BUCKET_MAX);
        let buckets_x = grid.width().div_ceil(bucket);
        let buckets_y = grid.height().div_ceil(bucket);
        let buckets = buckets_x * buckets_y;
        // longer blocks for very long horizons keep the index within ~4M slots
        let block = BLOCK.max((horizon.saturating_mul(buckets)).div_ceil(1 << 22));
        let blocks = horizon.div_ceil(block);
        let mut pairs: Vec<(u32, u32)> = Vec::new();
        for b in 0..blocks {
            let (t0, t1) = (1 + b * block, ((b + 1) * block).min(horizon));
            let reach = (t0..=t1)
                .map(|t| self.radii_at(t)[0])
                .fold(f64::NEG_INFINITY, f64::max)
                + problem.robot_radius
                + 1.0;
            for (i, o) in problem.obstacles.iter().enumerate() {
                let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
                for t in t0..=t1 {
                    let p = o.position(t);
                    for a in 0..2 {
                        lo[a] = lo[a].min(p[a]);
                        hi[a] = hi[a].max(p[a]);
                    }
                }
                let m = reach + o.radius;
                let range = |lo: f64, hi: f64, cells: usize| -> Option<(usize, usize)> {
                    let a = (lo - m).ceil().max(0.0);
                    let z = (hi + m).floor().min(cells as f64 - 1.0);
                    (a <= z).then_some((a as usize / bucket, z as usize / bucket))
                };
                let (Some((bx0, bx1)), Some((by0, by1))) = (
                    range(lo[0], hi[0], grid.width()),
                    range(lo[1], hi[1], grid.height()),
                ) else {
                    continue;
                };
                for by in by0..=by1 {
                    for bx in bx0..=bx1 {
                        pairs.push(((b * buckets + by * buckets_x + bx) as u32, i as u32));
                    }
                }
            }
        }
        let slots = blocks * buckets;
        let mut offsets = vec![0u32; slots + 1];
        for &(k, _) in &pairs {
            offsets[k as usize + 1] += 1;
        }
        for i in 0..slots {
            offsets[i + 1] += offsets[i];
        }
        let mut fill = offsets.clone();
        let mut ids = vec![0u32; pairs.len()];
        for (k, i) in pairs {
            let s = &mut fill[k as usize];
            ids[*s as usize] = i;
            *s += 1;
        }
        ObstacleIndex {
            bucket,
            block,
            buckets_x,
            buckets,
            offsets,
            ids,
        }
    }

    /// Lazy evaluation of one cell's runs from the obstacle index.
    fn compute_cell(&self, cell: usize) -> Box<[Run]> {
        let Some(index) = &self.index else {
            return Box::new([]);
        };
        if !self.passable(cell) {
            return Box::new([]);
        }
        let clock = Instant::now();
        let problem = self.problem;
        let (x, y) = problem.grid.coords(cell);
        let bucket = (y / index.bucket) * index.buckets_x + x / index.bucket;
        let free = self.free_code as usize;
        let robot = problem.robot_radius;
        let mut runs: Vec<Run> = Vec::new();
        let mut stamped = 0u64;
        let horizon = problem.horizon;
        let block = index.block;
        for b in 0..horizon.div_ceil(block) {
            let slot = b * index.buckets + bucket;
            let ids = &index.ids[index.offsets[slot] as usize..index.offsets[slot + 1] as usize];
            if ids.is_empty() {
                continue;
            }
            let (t0, t1) = (1 + b * block, ((b + 1) * block).min(horizon));
            stamped += (t1 + 1 - t0) as u64;
            for t in t0..=t1 {
                let mut m = f64::INFINITY;
                for &i in ids {
                    let o = &problem.obstacles[i as usize];
                    let d = obstacle_clearance(x, y, o.position(t), o.radius);
                    if d < m {
                        m = d;
                    }
                }
                let d = m - robot;
                let r = self.radii_at(t);
                if d >= r[0] {
                    continue;
                }
                let code = r[1..]
                    .iter()
                    .position(|&ri| d >= ri)
                    .map_or(BLOCKED, |i| (free + 1 + i) as u8);
                let t = t as u32;
                match runs.last_mut() {
                    Some(last) if last.code == code && last.end + 1 == t => last.end = t,
                    _ => runs.push(Run {
                        start: t,
                        end: t,
                        code,
                    }),
                }
            }
        }
        self.stamped.set(self.stamped.get() + stamped);
        self.runs_total
            .set(self.runs_total.get() + runs.len() as u64);
        self.lazy_ns
            .set(self.lazy_ns.get() + clock.elapsed().as_nanos() as u64);
        runs.into_boxed_slice()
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

    /// The runs of non-free codes of `cell`, time-sorted (computed on first use when lazy).
    pub fn runs(&self, cell: usize) -> &[Run] {
        self.cells[cell].get_or_init(|| self.compute_cell(cell))
    }

    /// The level code of `(cell, t)`, `1 <= t <= T`: a level index in `l_f..=l_max`, or
    /// [`BLOCKED`] (impassable, below `l_max`, or `t` outside `1..=T`).
    pub fn code(&self, cell: usize, t: usize) -> u8 {
        if t == 0 || t > self.horizon as usize || !self.passable(cell) {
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

    /// How many `(cell, t)` pairs were evaluated so far: cells near an obstacle (eager), or
    /// the times of the touched cells that have an obstacle nearby (lazy).
    pub fn stamped(&self) -> u64 {
        self.stamped.get()
    }

    /// Number of runs stored so far.
    pub fn run_count(&self) -> usize {
        self.runs_total.get() as usize
    }

    /// Wall time of the build in milliseconds (the index only, when lazy).
    pub fn build_ms(&self) -> f64 {
        self.build_ms
    }

    /// Milliseconds spent so far computing cells on first use (lazy mode).
    pub fn lazy_ms(&self) -> f64 {
        self.lazy_ns.get() as f64 * 1e-6
    }

    /// Whether `cell` is passable.
    pub fn passable(&self, cell: usize) -> bool {
        self.problem.grid.cell_passable(cell)
    }

    /// Number of cells.
    pub fn cells(&self) -> usize {
        self.cells.len()
    }

    /// Writes the safe intervals of `(cell, level)` into `out` (cleared first).
    pub fn safe_intervals_into(&self, cell: usize, level: usize, out: &mut Vec<Interval>) {
        out.clear();
        if !self.passable(cell) || self.free_code == BLOCKED || level < self.free_code as usize {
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
    pub fn new(field: &ConfidenceField<'_>, first_level: usize, last_level: usize) -> Self {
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
    pub fn ensure(&mut self, field: &ConfidenceField<'_>, cell: usize) {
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
    pub fn get(&mut self, field: &ConfidenceField<'_>, cell: usize, level: usize) -> &[Interval] {
        self.ensure(field, cell);
        self.slice(cell, level)
    }

    /// The interval of `(cell, level)` that contains `t`, if any.
    pub fn find(
        &mut self,
        field: &ConfidenceField<'_>,
        cell: usize,
        level: usize,
        t: u32,
    ) -> Option<Interval> {
        let iv = self.get(field, cell, level);
        let i = iv.partition_point(|r| r.end < t);
        iv.get(i).copied().filter(|r| r.start <= t)
    }
}
