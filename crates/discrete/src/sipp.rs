//! CP-SIPP: safe interval path planning with confidence levels (paper Sec. 3.1.2).
//!
//! A state is `(v, l, I)`: cell `v`, level index `l` (`l_f <= l <= l_max`, every level below
//! `c_min` is pruned) and one safe interval `I = [a, b]` of `(v, l)`
//! ([`ConfidenceField::safe_intervals`]), with its earliest arrival time `g` in `I`. From
//! `(v, l, [a, b])` reached at `g`, a successor is a neighbour `v'` or `v` itself, any level
//! `l'` and any interval `I' = [a', b']` of `(v', l')`, entered at
//! ```text
//! t' = max(g + 1, a')        provided t' - 1 <= b   (departure, paper (iii): wait in I)
//!                            and       t' <= b'     (arrival,   paper (iv))
//! ```
//! (paper (i): `(v, v')` is an edge or a wait, (ii): the move itself takes one step, after
//! waiting `t' - 1 - g` steps at `v`). The start is a root state `(start, [0, e])` where `e`
//! is the end of the start's `c_min` interval that contains `t = 1` (0 if none).
//!
//! **Time optimality.** Every plan maps to a sequence of `c_min`-level states that this search
//! can follow, and waiting is free inside an interval, so the earliest arrival at every state
//! is found and the first goal state taken off the open list has the minimum arrival time: the
//! same as space-time A* with `gamma = 0` (checked by property tests).
//!
//! **Tie rule.** The open list is ordered by `f = g + bfs(v)`, then by level index (higher
//! confidence first, the paper's rule), then by later `g`, then by creation order. This
//! prefers safer states among equally fast ones; it does not promise the safest of all
//! time-optimal plans (space-time A* does that with `gamma = 0`).
//!
//! **gamma > 0.** CP-SIPP optimises arrival time only, for any `gamma`; the cost `J` of its plan
//! under the scenario's `gamma` is reported but is not minimised.

use crate::field::{ConfidenceField, Interval, IntervalCache};
use crate::problem::{GoalMode, Problem};
use crate::search::{SearchResult, stay_from};
use crate::static_search::UNREACHABLE;
use rustc_hash::FxHashMap;
use std::cmp::Reverse;
use std::collections::BinaryHeap;

struct Node {
    cell: u32,
    level: u8,
    interval: Interval,
    g: u32,
    parent: u32,
    closed: bool,
}

const ROOT: u32 = u32::MAX;

/// CP-SIPP for the levels with index `<= max_level`: a plan of minimum arrival time, or
/// `None` (see the module docs for the state space, constraints and tie rule).
///
/// `bfs` is [`crate::bfs_steps`] from the goal. The problem must be valid. The search stores
/// at most `max_states` states; past that it stops with [`SearchResult::exhausted`] set.
///
/// # Panics
/// If `bfs` or `field` belongs to another grid (`bfs` shorter than the grid's cells), or the
/// problem is invalid; [`crate::plan()`] validates and builds both itself.
pub fn cp_sipp(
    problem: &Problem,
    field: &ConfidenceField<'_>,
    bfs: &[u32],
    max_level: Option<usize>,
    max_states: usize,
) -> SearchResult {
    let mut result = SearchResult::default();
    let start = problem.start_cell();
    let goal = problem.goal_cell();
    let horizon = problem.horizon as u32;
    let grid = &problem.grid;
    if bfs[start] == UNREACHABLE || bfs[start] > horizon {
        return result;
    }
    let lmax_i = max_level.map_or(-1, |l| l as i64);
    let stay = match problem.goal_mode {
        GoalMode::Arrive => 0,
        GoalMode::Stay => stay_from(field, goal, lmax_i),
    };
    // levels that can hold an interval: free..=lmax
    let levels = match (field.free_level(), max_level) {
        (Some(f), Some(m)) if f <= m => Some((f, m)),
        _ => None,
    };
    let mut cache = levels.map(|(f, m)| IntervalCache::new(field, f, m));
    let root_end = match (&mut cache, levels) {
        (Some(c), Some((_, m))) => c.find(field, start, m, 1).map_or(0, |i| i.end),
        _ => 0,
    };
    let mut nodes = vec![Node {
        cell: start as u32,
        level: levels.map_or(0, |(_, m)| m as u8),
        interval: Interval {
            start: 0,
            end: root_end,
        },
        g: 0,
        parent: ROOT,
        closed: false,
    }];
    let (first, last) = levels.unwrap_or((1, 0));
    let nlev = (last + 1).saturating_sub(first) as u64;
    let key = |cell: usize, level: usize, start: u32| {
        ((cell as u64 * nlev) + (level - first) as u64) * (horizon as u64 + 2) + start as u64
    };
    let mut index: FxHashMap<u64, u32> = FxHashMap::default();
    let mut heap = BinaryHeap::new();
    heap.push(Reverse((bfs[start], 0u8, Reverse(0u32), 0u32)));
    let mut moves: Vec<usize> = Vec::with_capacity(9);
    while let Some(Reverse((_, _, _, id))) = heap.pop() {
        let node = &mut nodes[id as usize];
        if node.closed {
            continue;
        }
        node.closed = true;
        if field.over_budget() {
            // the field refused a cell: the query is over its field budget
            result.exhausted = true;
            return result;
        }
        let (cell, level, iv, g) = (
            node.cell as usize,
            node.level as usize,
            node.interval,
            node.g,
        );
        result.expanded += 1;
        if cell == goal && g.max(1) >= stay {
            result.path = Some(reconstruct(&nodes, id, grid.width()));
            result.cost = Some(g as f64);
            return result;
        }
        let Some(cache) = cache.as_mut() else {
            continue;
        };
        if g >= horizon {
            continue;
        }
        moves.clear();
        moves.push(cell);
        grid.for_each_neighbour(cell, problem.connectivity, |n, _| moves.push(n));
        for &n in &moves {
            if bfs[n] == UNREACHABLE || bfs[n] > horizon {
                continue;
            }
            // arrival window: after one step, at most one step after the departure interval
            // ends, early enough to still reach the goal by T
            let lo = g + 1;
            let hi = (iv.end + 1).min(horizon - bfs[n]);
            if lo > hi {
                continue;
            }
            cache.ensure(field, n);
            for l2 in first..=last {
                let ivs = cache.slice(n, l2);
                let from = ivs.partition_point(|r| r.end < lo);
                for i2 in &ivs[from..] {
                    if i2.start > hi {
                        break;
                    }
                    let t2 = lo.max(i2.start);
                    if n == cell && l2 == level && i2.start == iv.start {
                        continue; // waiting inside the same interval
                    }
                    result.generated += 1;
                    let k = key(n, l2, i2.start);
                    let target = match index.get(&k) {
                        Some(&e) => {
                            let node = &nodes[e as usize];
                            if node.closed || node.g <= t2 {
                                continue;
                            }
                            e
                        }
                        None => {
                            nodes.push(Node {
                                cell: n as u32,
                                level: l2 as u8,
                                interval: *i2,
                                g: u32::MAX,
                                parent: ROOT,
                                closed: false,
                            });
                            if nodes.len() > max_states {
                                result.exhausted = true;
                                return result;
                            }
                            let e = (nodes.len() - 1) as u32;
                            index.insert(k, e);
                            e
                        }
                    };
                    let node = &mut nodes[target as usize];
                    node.g = t2;
                    node.parent = id;
                    heap.push(Reverse((t2 + bfs[n], l2 as u8, Reverse(t2), target)));
                }
            }
        }
    }
    result
}

/// Expands the chain of states into one cell per time step (waits repeat the cell).
fn reconstruct(nodes: &[Node], id: u32, width: usize) -> Vec<(usize, usize)> {
    let mut chain = Vec::new();
    let mut id = id;
    while id != ROOT {
        chain.push(id);
        id = nodes[id as usize].parent;
    }
    chain.reverse();
    let mut path = Vec::new();
    for w in chain.windows(2) {
        let (a, b) = (&nodes[w[0] as usize], &nodes[w[1] as usize]);
        let c = a.cell as usize;
        for _ in a.g..b.g {
            path.push((c % width, c / width));
        }
    }
    let last = &nodes[*chain.last().unwrap_or(&0) as usize];
    let c = last.cell as usize;
    path.push((c % width, c / width));
    path
}
