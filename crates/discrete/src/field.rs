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
//! ## The lazy field's index, tail and budget
//! [`FieldMode::Lazy`] lists each obstacle per block of times and bucket of cells it may reach,
//! and computes a cell on first use from the lists of its bucket. From the *tail* on (the time
//! past the last change of the score radii and the end of the longest path) every position and
//! radius stays, so every cell keeps its code: a cell evaluates the times up to the tail, and its
//! code there lasts to the horizon (a parked obstacle over `H = 10^6` costs a cell one time,
//! not `10^6`); the index holds the blocks up to the tail only. The index is counted before it
//! is allocated and refused past [`MAX_INDEX_ENTRIES`] ([`ConfidenceField::try_build_with`]).
//! The clearances the cells evaluate count against a budget set by [`crate::plan_with_limits`]
//! ([`crate::FIELD_EVALUATIONS_PER_STATE`] x `max_states`).
//!
//! ## Safe intervals
//! The safe intervals of `(v, l)` are the maximal runs of `t in 1..=T` with `code(v, t) <= l`: the
//! complement of the runs whose code exceeds `l`. They are nested: the intervals of a lower level
//! contain those of a higher one. [`IntervalCache`] builds them lazily per cell for all levels.

use crate::error::{DiscreteError, Result};
use crate::grid::Grid;
use crate::problem::{Problem, obstacle_clearance};
use cpnav_conformal::Quantile;
use std::cell::{Cell, OnceCell};
use std::convert::Infallible;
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

/// The most entries the lazy field's obstacle index may hold (`docs/limits.md`): one per time
/// block of 8 steps (more for very long horizons) up to the field's tail, obstacle, and map
/// bucket of 4 to 16 cells a side that the obstacle's inflated disc may reach in the block; 4
/// bytes each (256 MiB at the cap). The entries are counted before anything is allocated. The
/// largest problem [`Problem::validate`] accepts ([`crate::MAX_OBSTACLE_STEPS`]) with discs that
/// reach 2 x 2 buckets needs 2.5 x 10^7; Berlin_1_256 with 200 small discs over `H = 5000` under
/// 10^6. Wide discs that move for a long horizon reach past it: 200 discs of radius 300 moving
/// for all of `H = 5000` on a 1000 x 1000 map need 1.4 x 10^8 (2000 such discs asked for
/// gigabytes and aborted before this cap). Since the cap is below `2^32`, the index's `u32`
/// offsets cannot wrap.
pub const MAX_INDEX_ENTRIES: u64 = 1 << 26;

const _: () = assert!(MAX_INDEX_ENTRIES < u32::MAX as u64);

/// Obstacles by (time block, bucket): obstacle `i` is listed for a block and a bucket when its
/// inflated disc may reach the bucket at some time of the block. Slot `k = block * buckets +
/// bucket` lists `ids[offsets[k]..offsets[k + 1]]`. The blocks end with the one that holds the
/// field's tail (the times after it have the codes of its first time).
#[derive(Debug, Clone)]
struct ObstacleIndex {
    bucket: usize,
    block: usize,
    blocks: usize,
    buckets_x: usize,
    buckets: usize,
    offsets: Vec<u32>,
    ids: Vec<u32>,
}

/// The bucket boxes of the lazy index (see [`ConfidenceField::index_boxes`]).
#[derive(Debug, Default)]
struct Boxes {
    bucket: usize,
    block: usize,
    blocks: usize,
    boxes: Vec<BucketBox>,
    /// The entries of all the boxes.
    entries: u64,
}

/// The buckets `x.0..=x.1` by `y.0..=y.1` that obstacle `obstacle` may reach in time block
/// `block` (24 bytes: blocks are at most the horizon, buckets at most the map's cells).
#[derive(Debug)]
struct BucketBox {
    block: u32,
    obstacle: u32,
    x: (u32, u32),
    y: (u32, u32),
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
    /// From this time on every position and radius is that of this time, so every cell keeps
    /// its code (the lazy field evaluates one time of this tail, not all of them).
    tail: usize,
    stamped: Cell<u64>,
    /// Obstacle clearances evaluated by the lazy field, against `max_evaluations`.
    evaluations: Cell<u64>,
    max_evaluations: Cell<u64>,
    /// Set once the lazy field refused a cell for want of `max_evaluations`: every cell
    /// computed from then on is [`BLOCKED`], and what a search finds means nothing.
    over_budget: Cell<bool>,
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
    ///
    /// In [`FieldMode::Lazy`], an obstacle index that would hold more than
    /// [`MAX_INDEX_ENTRIES`] entries is built with one bucket for the whole map instead (the
    /// same codes, at most time blocks x obstacles entries, each cell's first use costing every
    /// obstacle at every time); [`ConfidenceField::try_build_with`], which [`crate::plan()`] uses,
    /// refuses such a problem instead.
    pub fn build_with(problem: &'a Problem, max_level: Option<usize>, mode: FieldMode) -> Self {
        let Ok(field) = Self::build_inner(problem, max_level, mode, |field, _| {
            Ok::<_, Infallible>(field.one_bucket_boxes())
        });
        field
    }

    /// [`ConfidenceField::build_with`] that refuses a lazy obstacle index over its cap.
    ///
    /// # Errors
    /// [`DiscreteError::IndexBudget`] when the lazy obstacle index would hold more than
    /// [`MAX_INDEX_ENTRIES`] entries (counted before they are allocated).
    pub fn try_build_with(
        problem: &'a Problem,
        max_level: Option<usize>,
        mode: FieldMode,
    ) -> Result<Self> {
        Self::build_inner(problem, max_level, mode, |_, entries| {
            Err(DiscreteError::IndexBudget {
                entries,
                max_entries: MAX_INDEX_ENTRIES,
            })
        })
    }

    /// The build; `over_cap(field, entries)` gives the index boxes to use instead of a lazy
    /// index of `entries` entries over [`MAX_INDEX_ENTRIES`], or the error.
    fn build_inner<E>(
        problem: &'a Problem,
        max_level: Option<usize>,
        mode: FieldMode,
        over_cap: impl FnOnce(&Self, u64) -> Result<Boxes, E>,
    ) -> Result<Self, E> {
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
            tail: 1,
            stamped: Cell::new(0),
            evaluations: Cell::new(0),
            max_evaluations: Cell::new(u64::MAX),
            over_budget: Cell::new(false),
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
            field.tail = field.tail_start();
            match mode {
                FieldMode::Eager => field.stamp_all(),
                FieldMode::Lazy => {
                    let (bucket, block) = field.index_layout(false);
                    let boxes = match field.index_boxes(bucket, block, MAX_INDEX_ENTRIES) {
                        Ok(boxes) => boxes,
                        Err(entries) => over_cap(&field, entries)?,
                    };
                    field.index = Some(field.index_from(boxes));
                }
            }
        } else {
            // nothing is admissible at t >= 1: every cell has no runs and the BLOCKED free code
            for c in &field.cells {
                let _ = c.set(Box::new([]));
            }
        }
        field.build_ms = clock.elapsed().as_secs_f64() * 1e3;
        Ok(field)
    }

    /// The radii of the levels `l_f..=l_max` at time `t >= 1`.
    fn radii_at(&self, t: usize) -> &[f64] {
        &self.radii[t.min(self.radii.len()) - 1]
    }

    /// The first time `>= 1` from which the radii and every obstacle's position stay those of
    /// that time (so every cell keeps its code): past the last change of the radii and the end
    /// of the longest path.
    fn tail_start(&self) -> usize {
        let radii = (2..=self.radii.len())
            .rev()
            .find(|&t| self.radii[t - 1] != self.radii[t - 2])
            .unwrap_or(1);
        let paths = self
            .problem
            .obstacles
            .iter()
            .map(|o| o.path.len().saturating_sub(1))
            .max()
            .unwrap_or(0);
        radii.max(paths).max(1)
    }

    /// Limits the obstacle clearances the lazy field may evaluate from now on, over all cells
    /// (`u64::MAX`: no limit, the default). Past it a cell is [`BLOCKED`] at every time and
    /// [`ConfidenceField::over_budget`] is set.
    pub(crate) fn set_max_evaluations(&self, max: u64) {
        self.max_evaluations.set(max);
    }

    /// Whether the lazy field refused a cell for want of its evaluation budget: the codes
    /// handed out since then are not the field's.
    pub(crate) fn over_budget(&self) -> bool {
        self.over_budget.get()
    }

    /// Obstacle clearances (one obstacle at one `(cell, t)`) the lazy field evaluated so far:
    /// what its budget counts (`FIELD_EVALUATIONS_PER_STATE x max_states` in [`crate::plan()`]; 0
    /// when eager).
    pub fn evaluations(&self) -> u64 {
        self.evaluations.get()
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

    /// The bucket side and block length of the lazy obstacle index: buckets after the
    /// largest inflated obstacle reach (`one_bucket`: one bucket for the whole map), blocks of
    /// [`BLOCK`] steps, longer for very long horizons so that the index has ~4M slots at most.
    fn index_layout(&self, one_bucket: bool) -> (usize, usize) {
        let problem = self.problem;
        let grid = &problem.grid;
        let max_reach = self.radii.iter().map(|r| r[0]).fold(0.0, f64::max)
            + problem.robot_radius
            + problem
                .obstacles
                .iter()
                .map(|o| o.radius)
                .fold(0.0, f64::max);
        let bucket = if one_bucket {
            grid.width().max(grid.height()).max(1)
        } else {
            (max_reach.ceil() as usize).clamp(BUCKET_MIN, BUCKET_MAX)
        };
        let buckets = grid.width().div_ceil(bucket) * grid.height().div_ceil(bucket);
        let block = BLOCK.max((problem.horizon.saturating_mul(buckets)).div_ceil(1 << 22));
        (bucket, block)
    }

    /// The boxes of an index with one bucket for the whole map: at most time blocks x
    /// obstacles entries, within [`MAX_INDEX_ENTRIES`] for a valid problem (obstacle-steps / 8 +
    /// obstacles); failing that, with one block too (at most one entry per obstacle).
    fn one_bucket_boxes(&self) -> Boxes {
        let (bucket, block) = self.index_layout(true);
        self.index_boxes(bucket, block, MAX_INDEX_ENTRIES)
            .or_else(|_| self.index_boxes(bucket, usize::MAX, u64::MAX))
            // not reached: without a cap there is no error
            .unwrap_or_default()
    }

    /// The bucket box of every (time block, obstacle) whose inflated disc may reach the map in
    /// the block (one-cell margin, so the lists are conservative under rounding), for buckets
    /// of `bucket` cells a side (at most the map's longer side) and blocks of `block` steps (at
    /// most the horizon). `Err(entries)` when they hold more than `max_entries` entries: they
    /// are counted as they are found, and none is allocated.
    fn index_boxes(&self, bucket: usize, block: usize, max_entries: u64) -> Result<Boxes, u64> {
        let problem = self.problem;
        let grid = &problem.grid;
        let horizon = problem.horizon;
        let bucket = bucket.clamp(1, grid.width().max(grid.height()).max(1));
        let block = block.clamp(1, horizon.max(1));
        // the blocks up to the one that holds the tail's first time: a cell is never looked
        // up past it
        let blocks = horizon.div_ceil(block).min(self.tail.div_ceil(block));
        let mut boxes: Vec<BucketBox> = Vec::new();
        let mut entries = 0u64;
        for b in 0..blocks {
            let (t0, t1) = (1 + b * block, ((b + 1) * block).min(horizon));
            // the radii hold after the last column, and so the reach after the tail
            let reach = (t0..=t1.min(t0.max(self.tail)))
                .map(|t| self.radii_at(t)[0])
                .fold(f64::NEG_INFINITY, f64::max)
                + problem.robot_radius
                + 1.0;
            for (i, o) in problem.obstacles.iter().enumerate() {
                let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
                // the position is held after the path's end
                for t in t0..=t1.min(t0.max(o.path.len().saturating_sub(1))) {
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
                let (Some(x), Some(y)) = (
                    range(lo[0], hi[0], grid.width()),
                    range(lo[1], hi[1], grid.height()),
                ) else {
                    continue;
                };
                entries = entries.saturating_add(((x.1 - x.0 + 1) * (y.1 - y.0 + 1)) as u64);
                if entries > max_entries {
                    // count the rest for the error, keeping nothing
                    boxes = Vec::new();
                    continue;
                }
                boxes.push(BucketBox {
                    block: b as u32,
                    obstacle: i as u32,
                    x: (x.0 as u32, x.1 as u32),
                    y: (y.0 as u32, y.1 as u32),
                });
            }
        }
        if entries > max_entries {
            return Err(entries);
        }
        Ok(Boxes {
            bucket,
            block,
            blocks,
            boxes,
            entries,
        })
    }

    /// The index of `boxes`: each obstacle listed in the slots of its boxes (a counting sort
    /// by slot).
    fn index_from(&self, found: Boxes) -> ObstacleIndex {
        let grid = &self.problem.grid;
        let Boxes {
            bucket,
            block,
            blocks,
            boxes,
            entries,
        } = found;
        let bucket = bucket.max(1);
        let buckets_x = grid.width().div_ceil(bucket);
        let buckets = buckets_x * grid.height().div_ceil(bucket);
        let slots = blocks * buckets;
        // the entries are at most MAX_INDEX_ENTRIES < 2^32 (a valid problem's fallback layout
        // stays under it too), so the u32 offsets do not wrap
        let mut offsets = vec![0u32; slots + 1];
        let slots_of = |bx: &BucketBox| {
            let (x, y, base) = (bx.x, bx.y, bx.block as usize * buckets);
            (y.0..=y.1).flat_map(move |by| {
                (x.0..=x.1).map(move |bx| base + by as usize * buckets_x + bx as usize)
            })
        };
        for bx in &boxes {
            for k in slots_of(bx) {
                offsets[k + 1] += 1;
            }
        }
        for i in 0..slots {
            offsets[i + 1] += offsets[i];
        }
        let mut fill = offsets.clone();
        let mut ids = vec![0u32; usize::try_from(entries).unwrap_or(usize::MAX)];
        for bx in &boxes {
            for k in slots_of(bx) {
                let s = &mut fill[k];
                ids[*s as usize] = bx.obstacle;
                *s += 1;
            }
        }
        ObstacleIndex {
            bucket,
            block: block.max(1),
            blocks,
            buckets_x,
            buckets,
            offsets,
            ids,
        }
    }

    /// Lazy evaluation of one cell's runs from the obstacle index: the times of the blocks that
    /// list obstacles near the cell's bucket, up to the tail (one time of the tail stands for
    /// all of them), each against the obstacles listed, within the evaluation budget.
    fn compute_cell(&self, cell: usize) -> Box<[Run]> {
        let Some(index) = &self.index else {
            return Box::new([]);
        };
        if !self.passable(cell) {
            return Box::new([]);
        }
        let horizon = self.problem.horizon;
        let refused = || -> Box<[Run]> {
            self.over_budget.set(true);
            Box::new([Run {
                start: 1,
                end: horizon as u32,
                code: BLOCKED,
            }])
        };
        if self.over_budget.get() {
            return refused();
        }
        let clock = Instant::now();
        let problem = self.problem;
        let (x, y) = problem.grid.coords(cell);
        let bucket = (y / index.bucket) * index.buckets_x + x / index.bucket;
        let free = self.free_code as usize;
        let robot = problem.robot_radius;
        let tail = self.tail;
        let mut runs: Vec<Run> = Vec::new();
        let mut stamped = 0u64;
        let mut evaluations = self.evaluations.get();
        let block = index.block;
        // the last block holds the tail's first time (or the horizon): its code is that of
        // every later time, so a run at it lasts to the horizon
        for b in 0..index.blocks {
            let slot = b * index.buckets + bucket;
            let ids = &index.ids[index.offsets[slot] as usize..index.offsets[slot + 1] as usize];
            if ids.is_empty() {
                continue;
            }
            let (t0, t1) = (1 + b * block, ((b + 1) * block).min(horizon));
            let last = t1.min(tail);
            let cost = (last + 1 - t0) as u64 * ids.len() as u64;
            if evaluations.saturating_add(cost) > self.max_evaluations.get() {
                self.evaluations.set(evaluations);
                self.stamped.set(self.stamped.get() + stamped);
                return refused();
            }
            evaluations += cost;
            stamped += (last + 1 - t0) as u64;
            for t in t0..=last {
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
            if last >= tail {
                // a run at the tail's first time lasts to the horizon
                if let Some(run) = runs.last_mut()
                    && run.end == last as u32
                {
                    run.end = horizon as u32;
                }
                break;
            }
        }
        self.evaluations.set(evaluations);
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
    /// the times up to the tail of the touched cells that have an obstacle nearby (lazy).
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::Connectivity;
    use crate::problem::{DiscObstacle, GoalMode, MinConfidence};
    use cpnav_conformal::{CalibratedScores, ConfidenceForm, ConfidenceLevels, ScoreTable};

    fn problem(horizon: usize, obstacles: Vec<DiscObstacle>) -> Problem {
        let rows: Vec<Vec<f64>> = (1..=9)
            .map(|j| vec![0.1 * j as f64, 0.2 * j as f64])
            .collect();
        Problem {
            grid: Grid::open(40, 30).unwrap(),
            connectivity: Connectivity::Eight,
            start: (0, 0),
            goal: (39, 29),
            robot_radius: 0.25,
            horizon,
            scores: CalibratedScores::new(&ScoreTable::from_rows(&rows).unwrap()),
            levels: ConfidenceLevels::new(&[0.9, 0.8, 0.5]).unwrap(),
            min_confidence: MinConfidence::Auto,
            gamma: 0.0,
            goal_mode: GoalMode::Arrive,
            obstacles,
            form: ConfidenceForm::FiniteSample,
        }
    }

    fn moving(n: usize, len: usize) -> Vec<DiscObstacle> {
        (0..n)
            .map(|i| DiscObstacle {
                radius: 0.3 + 0.2 * (i % 4) as f64,
                path: (0..len)
                    .map(|t| {
                        let a = 0.05 * (t + 7 * i) as f64;
                        [20.0 + (i as f64 + 3.0) * a.cos(), 15.0 + 9.0 * a.sin()]
                    })
                    .collect(),
            })
            .collect()
    }

    /// The index that `build_with` falls back to past [`MAX_INDEX_ENTRIES`] (one bucket for the
    /// map; one block too) gives the runs of the usual index.
    #[test]
    fn the_one_bucket_index_gives_the_same_runs() {
        let p = problem(90, moving(6, 70));
        let usual = ConfidenceField::build_with(&p, Some(2), FieldMode::Lazy);
        let (bucket, block) = usual.index_layout(true);
        for boxes in [
            usual.one_bucket_boxes(),
            usual.index_boxes(bucket, usize::MAX, u64::MAX).unwrap(),
        ] {
            let mut one = ConfidenceField::build_with(&p, Some(2), FieldMode::Lazy);
            one.index = Some(one.index_from(boxes));
            assert_eq!(one.index.as_ref().unwrap().buckets, 1);
            for cell in 0..p.grid.len() {
                assert_eq!(usual.runs(cell), one.runs(cell), "cell {cell}");
            }
        }
        assert!(block >= BLOCK);
    }

    /// Over its cap the index boxes are counted, not kept; the entries are the sum of the
    /// boxes' buckets either way.
    #[test]
    fn the_index_entries_are_counted_before_they_are_allocated() {
        let p = problem(90, moving(6, 70));
        let field = ConfidenceField::build_with(&p, Some(2), FieldMode::Lazy);
        let (bucket, block) = field.index_layout(false);
        let all = field.index_boxes(bucket, block, u64::MAX).unwrap();
        let index = field.index_from(field.index_boxes(bucket, block, u64::MAX).unwrap());
        assert_eq!(index.ids.len() as u64, all.entries);
        assert_eq!(*index.offsets.last().unwrap() as u64, all.entries);
        assert_eq!(
            field.index_boxes(bucket, block, all.entries - 1).err(),
            Some(all.entries)
        );
        assert!(field.index_boxes(bucket, block, all.entries).is_ok());
    }

    /// The evaluation budget: a cell that would pass it is refused ([`BLOCKED`] at every time)
    /// and every later one too; under it the cell is computed as without a budget.
    #[test]
    fn the_evaluation_budget_refuses_cells_past_it() {
        let p = problem(90, moving(6, 91));
        let free = ConfidenceField::build_with(&p, Some(2), FieldMode::Lazy);
        // where obstacle 0 starts
        let cell = 15 * 40 + 23;
        let runs = free.runs(cell).to_vec();
        let cost = free.evaluations();
        assert!(cost > 0 && !runs.is_empty());
        let enough = ConfidenceField::build_with(&p, Some(2), FieldMode::Lazy);
        enough.set_max_evaluations(cost);
        assert_eq!(enough.runs(cell), &runs[..]);
        assert!(!enough.over_budget());
        let short = ConfidenceField::build_with(&p, Some(2), FieldMode::Lazy);
        short.set_max_evaluations(cost - 1);
        let blocked = [Run {
            start: 1,
            end: 90,
            code: BLOCKED,
        }];
        assert_eq!(short.runs(cell), &blocked[..]);
        assert!(short.over_budget());
        assert_eq!(short.runs(0), &blocked[..]);
        assert!(short.evaluations() < cost);
    }
}
