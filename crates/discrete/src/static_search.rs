//! Searches on the static map: BFS step distances (the planners' heuristic tables) and an
//! octile A* (diagonal cost `sqrt 2`, no corner cutting), the metric of MovingAI `.scen` files.
//!
//! Every action of the time-aware planners takes one time step, so their exact static bound on
//! the remaining time is the number of moves on the static map, [`bfs_steps`]. The octile A*,
//! [`octile_distance`], reproduces the `.scen` optimal lengths and serves as a check of the
//! grid's neighbourhood rules.

use crate::grid::{Connectivity, Grid};
use std::cmp::Ordering;
use std::collections::{BinaryHeap, VecDeque};

/// Marks a cell that cannot reach the goal in [`bfs_steps`].
pub const UNREACHABLE: u32 = u32::MAX;

/// The number of moves from every cell to `goal` on the static map ([`UNREACHABLE`] where
/// none), by breadth-first search from the goal. Moves are symmetric, so this is also the
/// distance from the goal.
///
/// # Example
/// ```
/// use cpnav_discrete::{bfs_steps, Connectivity, Grid};
/// let g = Grid::from_rows(&["...", ".@.", "..."], "<rows>")?;
/// let goal = g.index(2, 2).unwrap();
/// let d = bfs_steps(&g, goal, Connectivity::Eight);
/// assert_eq!(d[g.index(0, 0).unwrap()], 4); // no diagonal past the corners of `@`
/// assert_eq!(d[g.index(1, 1).unwrap()], cpnav_discrete::UNREACHABLE);
/// # Ok::<(), cpnav_discrete::DiscreteError>(())
/// ```
pub fn bfs_steps(grid: &Grid, goal: usize, connectivity: Connectivity) -> Vec<u32> {
    let mut dist = vec![UNREACHABLE; grid.len()];
    if !grid.cell_passable(goal) {
        return dist;
    }
    dist[goal] = 0;
    let mut queue = VecDeque::from([goal]);
    while let Some(c) = queue.pop_front() {
        let next = dist[c] + 1;
        grid.for_each_neighbour(c, connectivity, |n, _| {
            if dist[n] == UNREACHABLE {
                dist[n] = next;
                queue.push_back(n);
            }
        });
    }
    dist
}

/// A totally ordered `f64` (by [`f64::total_cmp`]) for heap keys.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Total(pub f64);

impl Eq for Total {}

impl PartialOrd for Total {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

impl Ord for Total {
    fn cmp(&self, other: &Self) -> Ordering {
        self.0.total_cmp(&other.0)
    }
}

/// The octile distance between two cells ignoring obstacles: an admissible, consistent
/// heuristic for [`octile_distance`].
pub fn octile_heuristic(a: (usize, usize), b: (usize, usize)) -> f64 {
    let dx = a.0.abs_diff(b.0) as f64;
    let dy = a.1.abs_diff(b.1) as f64;
    let (lo, hi) = if dx < dy { (dx, dy) } else { (dy, dx) };
    (hi - lo) + std::f64::consts::SQRT_2 * lo
}

/// The shortest octile path length from `start` to `goal` (side moves cost 1, diagonals
/// `sqrt 2`, no corner cutting), by A*; `None` when the goal cannot be reached or either end is
/// blocked. With [`Connectivity::Four`] it is the 4-connected step count.
///
/// # Example
/// ```
/// use cpnav_discrete::{octile_distance, Connectivity, Grid};
/// let g = Grid::open(5, 3)?;
/// let d = octile_distance(&g, g.index(0, 0).unwrap(), g.index(4, 2).unwrap(), Connectivity::Eight);
/// assert!((d.unwrap() - (2.0 + 2.0 * 2f64.sqrt())).abs() < 1e-12);
/// # Ok::<(), cpnav_discrete::DiscreteError>(())
/// ```
pub fn octile_distance(
    grid: &Grid,
    start: usize,
    goal: usize,
    connectivity: Connectivity,
) -> Option<f64> {
    if !grid.cell_passable(start) || !grid.cell_passable(goal) {
        return None;
    }
    let goal_xy = grid.coords(goal);
    let h = |c: usize| match connectivity {
        Connectivity::Eight => octile_heuristic(grid.coords(c), goal_xy),
        Connectivity::Four => {
            let (x, y) = grid.coords(c);
            (x.abs_diff(goal_xy.0) + y.abs_diff(goal_xy.1)) as f64
        }
    };
    let mut g = vec![f64::INFINITY; grid.len()];
    let mut closed = vec![false; grid.len()];
    let mut heap = BinaryHeap::new();
    g[start] = 0.0;
    heap.push(std::cmp::Reverse((Total(h(start)), start)));
    while let Some(std::cmp::Reverse((_, c))) = heap.pop() {
        if closed[c] {
            continue;
        }
        if c == goal {
            return Some(g[c]);
        }
        closed[c] = true;
        let gc = g[c];
        grid.for_each_neighbour(c, connectivity, |n, diagonal| {
            let w = if diagonal {
                std::f64::consts::SQRT_2
            } else {
                1.0
            };
            let cand = gc + w;
            if !closed[n] && cand < g[n] {
                g[n] = cand;
                heap.push(std::cmp::Reverse((Total(cand + h(n)), n)));
            }
        });
    }
    None
}
