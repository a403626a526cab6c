//! Sorted per-horizon score columns: quantile tables and per-cell confidence (paper Sec. 2.1).
//!
//! The confidence that a place with clearance `d` is safe at horizon `t` is
//!
//! ```text
//! c(d, t) = #{ j : R_j(t) <= d } / (n + 1)      (finite-sample valid, the default)
//! c(d, t) = #{ j : R_j(t) <= d } / n            (the paper's form, ConfidenceForm::Paper)
//! ```
//!
//! With each column sorted once, a query is one binary search: O(log n). The inverse question,
//! "what clearance gives confidence >= c?", is answered by [`CalibratedScores::radius`] with one
//! order statistic, which is how the planners turn confidence levels into inflation radii.

use crate::error::{ConformalError, Result};
use crate::levels::{ConfidenceForm, min_count};
use crate::miscoverage::Miscoverage;
use crate::quantile::{Quantile, order_statistic};
use crate::scores::ScoreTable;

/// Sorts like `sort_unstable_by(f64::total_cmp)`, by sorting the integer keys that
/// `f64::total_cmp` compares (flip every bit but the sign of negatives): cheaper per comparison.
fn sort_total(column: &mut [f64]) {
    fn key(bits: i64) -> i64 {
        // an involution: the sign bit is kept, so applying it again gives the bits back
        bits ^ ((((bits >> 63) as u64) >> 1) as i64)
    }
    let mut keys: Vec<i64> = column.iter().map(|x| key(x.to_bits() as i64)).collect();
    keys.sort_unstable();
    for (x, k) in column.iter_mut().zip(keys) {
        *x = f64::from_bits(key(k) as u64);
    }
}

/// Calibration scores with every horizon's column sorted ascending.
#[derive(Debug, Clone)]
pub struct CalibratedScores {
    columns: Vec<Vec<f64>>,
    samples: usize,
}

impl CalibratedScores {
    /// Sorts each column of `table`.
    pub fn new(table: &ScoreTable) -> Self {
        // transpose in one pass over the rows, then sort each column
        let mut columns: Vec<Vec<f64>> = (0..table.horizons())
            .map(|_| Vec::with_capacity(table.samples()))
            .collect();
        for row in table.rows() {
            for (column, &x) in columns.iter_mut().zip(row) {
                column.push(x);
            }
        }
        for column in &mut columns {
            sort_total(column);
        }
        Self {
            columns,
            samples: table.samples(),
        }
    }

    /// Number of calibration samples `n`.
    pub fn samples(&self) -> usize {
        self.samples
    }

    /// Number of horizons `K`.
    pub fn horizons(&self) -> usize {
        self.columns.len()
    }

    /// The sorted column used at time `t`: column `min(t, K)`, and column 1 for `t = 0`.
    pub fn column(&self, t: usize) -> &[f64] {
        &self.columns[t.clamp(1, self.columns.len()) - 1]
    }

    /// `#{j : R_j(t) <= d}` by binary search (0 for a NaN `d`).
    pub fn count_le(&self, t: usize, d: f64) -> usize {
        if d.is_nan() {
            return 0;
        }
        self.column(t).partition_point(|&x| x <= d)
    }

    /// The confidence `c(d, t)` of a clearance `d` at time `t`, see the module docs.
    ///
    /// # Example
    /// ```
    /// use cpnav_conformal::{CalibratedScores, ConfidenceForm, ScoreTable};
    /// let table = ScoreTable::from_rows(&[[0.1], [0.2], [0.3], [0.4]])?;
    /// let cal = CalibratedScores::new(&table);
    /// assert_eq!(cal.confidence(1, 0.25, ConfidenceForm::FiniteSample), 2.0 / 5.0);
    /// assert_eq!(cal.confidence(1, 0.25, ConfidenceForm::Paper), 2.0 / 4.0);
    /// assert_eq!(cal.confidence(7, 1.0, ConfidenceForm::FiniteSample), 4.0 / 5.0);
    /// # Ok::<(), cpnav_conformal::ConformalError>(())
    /// ```
    pub fn confidence(&self, t: usize, d: f64, form: ConfidenceForm) -> f64 {
        form.confidence(self.count_le(t, d), self.samples)
    }

    /// The smallest clearance whose confidence at time `t` is `>= level`: the `k`-th smallest
    /// score with `k` from [`min_count`]; infinite if no clearance reaches `level`.
    ///
    /// `confidence(t, d) >= level` holds exactly when `d >= radius(t, level)`.
    pub fn radius(&self, t: usize, level: f64, form: ConfidenceForm) -> Quantile {
        match min_count(level, self.samples, form) {
            Some(k) => order_statistic(self.column(t), k),
            None => Quantile::Infinite,
        }
    }

    /// The split-conformal quantile of horizon `t` at miscoverage `a`.
    pub fn quantile(&self, t: usize, miscoverage: Miscoverage) -> Quantile {
        order_statistic(self.column(t), miscoverage.rank(self.samples))
    }

    /// Quantiles for every horizon `1..=K` at one miscoverage.
    pub fn quantiles(&self, miscoverage: Miscoverage) -> Vec<Quantile> {
        (1..=self.horizons())
            .map(|t| self.quantile(t, miscoverage))
            .collect()
    }

    /// The quantile table across horizons and a set of miscoverage levels (the paper's
    /// quantile-table figure).
    ///
    /// # Errors
    /// [`ConformalError::Shape`] for an empty set of levels.
    pub fn quantile_table(&self, miscoverages: &[Miscoverage]) -> Result<QuantileTable> {
        if miscoverages.is_empty() {
            return Err(ConformalError::Shape("no miscoverage levels".into()));
        }
        let values = miscoverages.iter().map(|&a| self.quantiles(a)).collect();
        Ok(QuantileTable {
            samples: self.samples,
            miscoverages: miscoverages.to_vec(),
            values,
        })
    }
}

/// Conformal quantiles for several miscoverage levels (rows) and horizons (columns).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct QuantileTable {
    /// Calibration size `n`.
    pub samples: usize,
    /// The miscoverage of each row.
    pub miscoverages: Vec<Miscoverage>,
    /// `values[l][t - 1]` is the quantile at `miscoverages[l]`, horizon `t`.
    pub values: Vec<Vec<Quantile>>,
}

impl QuantileTable {
    /// The quantile at row `level` and horizon `t` (1-based, clamped to `1..=K` as
    /// [`CalibratedScores::column`] does); `None` for a row that does not exist or has no
    /// horizons (possible only in a table built by hand: the fields are public).
    ///
    /// # Example
    /// ```
    /// use cpnav_conformal::{CalibratedScores, Miscoverage, Quantile, ScoreTable};
    /// let table = ScoreTable::from_rows(&[[1.0, 2.0], [3.0, 4.0], [5.0, 6.0]])?;
    /// let q = CalibratedScores::new(&table).quantile_table(&[Miscoverage::new(0.5)?])?;
    /// assert_eq!(q.get(0, 2), Some(Quantile::Finite(4.0)));
    /// assert_eq!(q.get(0, 9), Some(Quantile::Finite(4.0))); // horizon clamped to K = 2
    /// assert_eq!(q.get(1, 1), None); // one row only
    /// # Ok::<(), cpnav_conformal::ConformalError>(())
    /// ```
    pub fn get(&self, level: usize, t: usize) -> Option<Quantile> {
        let row = self.values.get(level)?;
        let last = row.len().checked_sub(1)?;
        row.get(t.saturating_sub(1).min(last)).copied()
    }

    /// Number of horizons.
    pub fn horizons(&self) -> usize {
        self.values.first().map(Vec::len).unwrap_or(0)
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn sort_total_sorts_exactly_as_total_cmp() {
        let mut state = 0x9e37_79b9_7f4a_7c15_u64;
        let mut next = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            state
        };
        let special = [
            0.0,
            -0.0,
            1.0,
            -1.0,
            f64::MIN_POSITIVE,
            5e-324,
            f64::MAX,
            f64::INFINITY,
        ];
        for len in [0, 1, 2, 7, 100, 257] {
            let mut a: Vec<f64> = (0..len)
                .map(|i| match next() % 4 {
                    0 => special[i % special.len()],
                    1 => (next() % 1000) as f64 / 100.0,
                    _ => f64::from_bits(next()),
                })
                .collect();
            let mut b = a.clone();
            super::sort_total(&mut a);
            b.sort_unstable_by(f64::total_cmp);
            let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&a), bits(&b), "{len}");
        }
    }

    #[test]
    fn quantile_table_get_is_none_outside_a_hand_built_table() {
        use crate::{Miscoverage, Quantile, QuantileTable};
        let a = Miscoverage::new(0.1).expect("a");
        let empty_row = QuantileTable {
            samples: 3,
            miscoverages: vec![a],
            values: vec![vec![]],
        };
        assert_eq!(empty_row.get(0, 0), None);
        assert_eq!(empty_row.get(0, 1), None);
        assert_eq!(empty_row.horizons(), 0);
        let no_rows = QuantileTable {
            samples: 3,
            miscoverages: vec![],
            values: vec![],
        };
        assert_eq!(no_rows.get(0, 1), None);
        let one = QuantileTable {
            samples: 3,
            miscoverages: vec![a],
            values: vec![vec![Quantile::Finite(1.0), Quantile::Infinite]],
        };
        assert_eq!(one.get(0, 0), Some(Quantile::Finite(1.0)));
        assert_eq!(one.get(0, 2), Some(Quantile::Infinite));
        assert_eq!(one.get(0, usize::MAX), Some(Quantile::Infinite));
        assert_eq!(one.get(usize::MAX, 1), None);
    }
}
