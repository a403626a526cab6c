//! The confidence schedule of paper Sec. 3.2.2, eq. (adaptive_conf):
//!
//! ```text
//! c(t) = c_end + (c_start - c_end) (1 - t / H),    t in [0, H]
//! ```
//!
//! `t` is the time ahead of the present (the prediction horizon): near-term predictions are
//! trusted and treated conservatively (`c_start`), far ones tolerate more uncertainty
//! (`c_end`), which keeps long horizons feasible.

use crate::error::{Result, SamplingError};

/// The linear confidence schedule.
///
/// # Example
/// ```
/// use cpnav_sampling::ConfidenceSchedule;
/// let c = ConfidenceSchedule::new(0.95, 0.75, 50.0)?;
/// assert_eq!(c.at(0.0), 0.95);
/// assert!((c.at(25.0) - 0.85).abs() < 1e-12);
/// assert_eq!(c.at(50.0), 0.75);
/// assert_eq!(c.at(80.0), 0.75);            // held at c_end beyond the horizon
/// # Ok::<(), cpnav_sampling::SamplingError>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct ConfidenceSchedule {
    /// `c_start`, the confidence demanded now.
    pub start: f64,
    /// `c_end`, the confidence demanded at the horizon.
    pub end: f64,
    /// The horizon `H` (time steps).
    pub horizon: f64,
}

impl ConfidenceSchedule {
    /// Validates `0 < c_end <= c_start <= 1` and `H > 0`: the schedule decays (or is flat), as
    /// the paper's does. Horizon `k`'s region is planned at `c(k - 1)`, the highest
    /// confidence of its piece `(k - 1, k]` only when `c` does not rise.
    ///
    /// # Errors
    /// [`SamplingError::BadParameter`] naming `confidence.start`, `confidence.end` or
    /// `planner.horizon`.
    pub fn new(start: f64, end: f64, horizon: f64) -> Result<Self> {
        for (name, c) in [("confidence.start", start), ("confidence.end", end)] {
            if !(c > 0.0 && c <= 1.0) {
                return Err(SamplingError::bad(name, c, "must be in (0, 1]"));
            }
        }
        if end > start {
            return Err(SamplingError::bad(
                "confidence.end",
                end,
                format!("must be <= confidence.start = {start} (the schedule decays)"),
            ));
        }
        if !(horizon.is_finite() && horizon > 0.0) {
            return Err(SamplingError::bad(
                "planner.horizon",
                horizon,
                "must be > 0",
            ));
        }
        Ok(Self {
            start,
            end,
            horizon,
        })
    }

    /// `c(t)` with `t` clamped to `[0, H]`.
    pub fn at(&self, t: f64) -> f64 {
        if t.is_nan() {
            return self.start.max(self.end);
        }
        // a literal with `horizon <= 0` (the fields are public) is a step at `t = 0`, not NaN
        let s = if self.horizon > 0.0 {
            (t / self.horizon).clamp(0.0, 1.0)
        } else if t > 0.0 {
            1.0
        } else {
            0.0
        };
        self.end + (self.start - self.end) * (1.0 - s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_literal_with_no_horizon_is_a_step_not_nan() {
        let s = ConfidenceSchedule {
            start: 0.95,
            end: 0.75,
            horizon: 0.0,
        };
        assert_eq!((s.at(0.0), s.at(1.0), s.at(f64::NAN)), (0.95, 0.75, 0.95));
        let ok = ConfidenceSchedule::new(0.95, 0.75, 4.0).unwrap();
        assert!((ok.at(2.0) - 0.85).abs() < 1e-12);
    }

    #[test]
    fn a_rising_schedule_is_refused_and_a_flat_one_accepted() {
        // rising, horizon k's region at c(k - 1) would be the lowest of its piece, not the
        // highest
        let e = ConfidenceSchedule::new(0.75, 0.95, 50.0).unwrap_err();
        assert!(
            matches!(&e, SamplingError::BadParameter { name, .. } if name == "confidence.end"),
            "{e}"
        );
        let flat = ConfidenceSchedule::new(0.9, 0.9, 50.0).unwrap();
        assert_eq!((flat.at(0.0), flat.at(50.0)), (0.9, 0.9));
    }
}
