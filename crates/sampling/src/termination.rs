//! Termination conditions, polled by the planner once per iteration (after OMPL's
//! `PlannerTerminationCondition`).
//!
//! [`IterationBudget`] makes runs independent of machine speed (use it for experiments and
//! tests); [`WallTime`] bounds the real time per replan. Any `FnMut(usize) -> bool` closure,
//! given the number of iterations done, is a termination condition too.

use std::time::{Duration, Instant};

/// Decides when the planner stops growing its tree.
pub trait Termination {
    /// Called before each iteration with the number of iterations done so far; `true` stops.
    fn should_stop(&mut self, iterations: usize) -> bool;
}

impl<F: FnMut(usize) -> bool> Termination for F {
    fn should_stop(&mut self, iterations: usize) -> bool {
        self(iterations)
    }
}

/// Stop after a fixed number of iterations (deterministic).
///
/// # Example
/// ```
/// use cpnav_sampling::{IterationBudget, Termination};
/// let mut budget = IterationBudget(3);
/// assert!(!budget.should_stop(2));
/// assert!(budget.should_stop(3));
/// let mut never = |_: usize| false;
/// assert!(!never.should_stop(1_000_000));
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct IterationBudget(pub usize);

impl Termination for IterationBudget {
    fn should_stop(&mut self, iterations: usize) -> bool {
        iterations >= self.0
    }
}

/// Stop once a wall-clock duration has passed since construction (not reproducible).
#[derive(Debug, Clone, Copy)]
pub struct WallTime {
    /// `None`: a limit past what the clock can represent, never reached.
    deadline: Option<Instant>,
}

impl WallTime {
    /// A deadline `limit` from now (one the clock cannot represent is never reached).
    pub fn new(limit: Duration) -> Self {
        Self {
            deadline: Instant::now().checked_add(limit),
        }
    }
}

impl Termination for WallTime {
    fn should_stop(&mut self, _iterations: usize) -> bool {
        self.deadline.is_some_and(|d| Instant::now() >= d)
    }
}

/// Stop when either condition says so.
#[derive(Debug, Clone, Copy)]
pub struct Either<A, B>(pub A, pub B);

impl<A: Termination, B: Termination> Termination for Either<A, B> {
    fn should_stop(&mut self, iterations: usize) -> bool {
        self.0.should_stop(iterations) || self.1.should_stop(iterations)
    }
}
