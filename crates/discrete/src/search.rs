//! Shared pieces of the two time-aware planners.

use crate::field::{BLOCKED, ConfidenceField};

/// What one search returns.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SearchResult {
    /// The plan, cell `(x, y)` at `t = 0..=k`, or `None` when no plan exists.
    pub path: Option<Vec<(usize, usize)>>,
    /// The objective value the search minimised (`J` for space-time A*, the arrival time for
    /// CP-SIPP).
    pub cost: Option<f64>,
    /// States taken off the open list and expanded.
    pub expanded: u64,
    /// Successor states generated (before duplicate detection).
    pub generated: u64,
    /// The search stopped because it stored its budget of states, or because its lazy field
    /// ran out of its evaluation budget (set by [`crate::plan_with_limits`]), before finding a
    /// plan or proving that none exists (`path` is then `None` and means nothing).
    pub exhausted: bool,
}

/// For goal mode "stay": the smallest `s` in `1..=T+1` such that the goal is admissible at
/// level index `<= lmax` for every `t` in `s..=T`. A plan arriving at `k` may stop there iff
/// `max(k, 1) >= s`.
pub(crate) fn stay_from(field: &ConfidenceField<'_>, goal: usize, lmax: i64) -> u32 {
    let horizon = field.horizon();
    let mut s = horizon + 1;
    while s > 1 {
        let c = field.code(goal, s - 1);
        if c == BLOCKED || c as i64 > lmax {
            break;
        }
        s -= 1;
    }
    s as u32
}
