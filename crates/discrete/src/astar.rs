//! Space-time A* with confidence (paper Sec. 3.1.1).
//!
//! States are `(v, t)`, `0 <= t <= T`; the level `c'` of a state is the field's level of
//! `(v, t)` (the paper's `(v, c, t)`, where `c` is a function of `(v, t)`). An action (a move or
//! a wait) takes one step and costs
//! ```text
//! w = (1 - gamma) - gamma ln c'
//! ```
//! **Ties toward higher confidence.** The search minimises the pair `(J, S)` in lexicographic
//! order, with `S = sum_j -ln level_j` the pure-confidence cost: among plans of minimum `J`
//! it returns one of minimum `S`, i.e. the largest product of levels. With `gamma = 0`, `J` is
//! the integer arrival time and the comparison is exact.
//!
//! **Heuristic.** `h(v) = bfs(v) * ((1 - gamma) - gamma ln c_f)`, where `bfs` is the static step
//! distance to the goal and `c_f` the highest level any place can have (the obstacle-free one):
//! every action costs at least that much, so `h` is consistent, and the search keeps a closed
//! set. States with `t + bfs(v) > T` cannot reach the goal in time and are pruned.

use crate::field::{BLOCKED, ConfidenceField};
use crate::problem::{GoalMode, Problem};
use crate::search::{SearchResult, stay_from};
use crate::static_search::{Total, UNREACHABLE};
use rustc_hash::FxHashMap;
use std::cmp::Reverse;
use std::collections::BinaryHeap;

struct Node {
    cell: u32,
    t: u32,
    j: f64,
    s: f64,
    parent: u32,
    closed: bool,
}

const ROOT: u32 = u32::MAX;

/// Space-time A* over `(v, t)` for the levels with index `<= max_level` (levels below `c_min`
/// are pruned); minimum `J` for every `gamma` in `[0, 1]`, ties by `S` (see the module docs).
///
/// `bfs` is [`crate::bfs_steps`] from the goal. The problem must be valid. The search stores
/// at most `max_states` states; past that it stops with [`SearchResult::exhausted`] set.
///
/// # Panics
/// If `bfs` or `field` belongs to another grid (`bfs` shorter than the grid's cells), or the
/// problem is invalid; [`crate::plan()`] validates and builds both itself.
pub fn space_time_astar(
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
    let lmax = max_level.map_or(-1, |l| l as i64);
    let stay = match problem.goal_mode {
        GoalMode::Arrive => 0,
        GoalMode::Stay => stay_from(field, goal, lmax),
    };
    if bfs[start] == UNREACHABLE || bfs[start] > horizon {
        return result;
    }
    let gamma = problem.gamma;
    let top = field.free_level().map_or(1.0, |l| problem.levels.get(l));
    let min_step = ((1.0 - gamma) - gamma * top.ln()).max(0.0);
    let step_cost: Vec<(f64, f64)> = problem
        .levels
        .as_slice()
        .iter()
        .map(|&c| ((1.0 - gamma) - gamma * c.ln(), -c.ln()))
        .collect();
    let h = |cell: usize| bfs[cell] as f64 * min_step;

    let mut nodes: Vec<Node> = vec![Node {
        cell: start as u32,
        t: 0,
        j: 0.0,
        s: 0.0,
        parent: ROOT,
        closed: false,
    }];
    let mut index: FxHashMap<u64, u32> = FxHashMap::default();
    let key = |cell: usize, t: u32| cell as u64 * (horizon as u64 + 1) + t as u64;
    index.insert(key(start, 0), 0);
    let mut heap = BinaryHeap::new();
    heap.push(Reverse((Total(h(start)), Total(0.0), Reverse(0u32), 0u32)));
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
        let (cell, t, j, s) = (node.cell as usize, node.t, node.j, node.s);
        result.expanded += 1;
        if cell == goal && t.max(1) >= stay {
            result.path = Some(reconstruct(&nodes, id, grid.width()));
            result.cost = Some(j);
            return result;
        }
        if t >= horizon {
            continue;
        }
        let nt = t + 1;
        moves.clear();
        moves.push(cell);
        grid.for_each_neighbour(cell, problem.connectivity, |n, _| moves.push(n));
        for &n in &moves {
            if bfs[n] == UNREACHABLE || nt + bfs[n] > horizon {
                continue;
            }
            let code = field.code(n, nt as usize);
            if code == BLOCKED || code as i64 > lmax {
                continue;
            }
            result.generated += 1;
            let (wj, ws) = step_cost[code as usize];
            let (cj, cs) = (j + wj, s + ws);
            let k = key(n, nt);
            let target = match index.get(&k) {
                Some(&existing) => {
                    let e = &nodes[existing as usize];
                    if e.closed || (e.j, e.s) <= (cj, cs) {
                        continue;
                    }
                    existing
                }
                None => {
                    nodes.push(Node {
                        cell: n as u32,
                        t: nt,
                        j: 0.0,
                        s: 0.0,
                        parent: ROOT,
                        closed: false,
                    });
                    if nodes.len() > max_states {
                        result.exhausted = true;
                        return result;
                    }
                    let id = (nodes.len() - 1) as u32;
                    index.insert(k, id);
                    id
                }
            };
            let e = &mut nodes[target as usize];
            e.j = cj;
            e.s = cs;
            e.parent = id;
            heap.push(Reverse((Total(cj + h(n)), Total(cs), Reverse(nt), target)));
        }
    }
    result
}

fn reconstruct(nodes: &[Node], mut id: u32, width: usize) -> Vec<(usize, usize)> {
    let mut path = Vec::new();
    while id != ROOT {
        let n = &nodes[id as usize];
        let c = n.cell as usize;
        path.push((c % width, c / width));
        id = n.parent;
    }
    path.reverse();
    path
}
