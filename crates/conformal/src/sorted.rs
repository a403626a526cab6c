//! A sorted multiset of scores for the regions that learn from every known score (ACI, ACP on
//! the running or windowed base): insertion, removal and the `k`-th smallest in `O(sqrt n)`
//! rather than the `O(n)` memory move of inserting into one sorted `Vec`, so a stream of `n`
//! scores costs `O(n sqrt n)`, not `O(n^2)` (`benches/online.rs`).
//!
//! The values are kept in consecutive sorted chunks of at most [`CHUNK`] values, every chunk
//! non-empty and every value of a chunk `<=` every value of the next.

use crate::miscoverage::Miscoverage;
use crate::quantile::{Quantile, order_statistic};

/// The most values a chunk holds before it is split in two: the insertion moves at most this
/// many values, the order statistic walks `n / (CHUNK / 2)` chunk lengths at most.
pub(crate) const CHUNK: usize = 1024;

/// Scores in ascending order, duplicates kept.
#[derive(Debug, Clone, Default)]
pub(crate) struct SortedScores {
    chunks: Vec<Vec<f64>>,
    len: usize,
}

impl PartialEq for SortedScores {
    /// The same values in the same order, however they are chunked.
    fn eq(&self, other: &Self) -> bool {
        self.len == other.len && self.iter().eq(other.iter())
    }
}

impl SortedScores {
    /// Sorts `values` (by `f64::total_cmp`).
    pub(crate) fn from_unsorted(values: &[f64]) -> Self {
        let mut v = values.to_vec();
        v.sort_by(f64::total_cmp);
        let chunks: Vec<Vec<f64>> = v.chunks(CHUNK / 2).map(<[f64]>::to_vec).collect();
        SortedScores {
            len: v.len(),
            chunks,
        }
    }

    /// Inserts `x` after every value `<= x`.
    pub(crate) fn insert(&mut self, x: f64) {
        self.len += 1;
        if self.chunks.is_empty() {
            self.chunks.push(vec![x]);
            return;
        }
        // the first chunk whose largest value exceeds x; the last one if none does
        let i = self
            .chunks
            .partition_point(|c| c[c.len() - 1] <= x)
            .min(self.chunks.len() - 1);
        let c = &mut self.chunks[i];
        let at = c.partition_point(|&y| y <= x);
        c.insert(at, x);
        if c.len() > CHUNK {
            let tail = c.split_off(c.len() / 2);
            self.chunks.insert(i + 1, tail);
        }
    }

    /// Removes one copy of `x`; false (and nothing changes) when there is none.
    pub(crate) fn remove(&mut self, x: f64) -> bool {
        // the first copy of x lies in the first chunk whose largest value is >= x
        let i = self.chunks.partition_point(|c| c[c.len() - 1] < x);
        let Some(c) = self.chunks.get_mut(i) else {
            return false;
        };
        let at = c.partition_point(|&y| y < x);
        if c.get(at) != Some(&x) {
            return false;
        }
        c.remove(at);
        if c.is_empty() {
            self.chunks.remove(i);
        }
        self.len -= 1;
        true
    }

    /// The `rank`-th smallest (1-based), as [`order_statistic`] on the sorted values: `-inf`
    /// for rank 0, infinite past the end.
    pub(crate) fn order_statistic(&self, rank: usize) -> Quantile {
        if rank == 0 || rank > self.len {
            return order_statistic(&[], rank);
        }
        let mut k = rank - 1;
        for c in &self.chunks {
            match c.get(k) {
                Some(&x) => return Quantile::Finite(x),
                None => k -= c.len(),
            }
        }
        Quantile::Infinite
    }

    /// The split-conformal quantile at `a`: the `ceil((n+1)(1-a))`-th smallest, exactly
    /// (infinite past `n`, and when empty).
    pub(crate) fn quantile(&self, a: Miscoverage) -> f64 {
        self.order_statistic(a.rank(self.len)).to_f64()
    }

    /// ACI's rank at its working level `a_t` in `(0, 1)`: the exact split rank of `target`
    /// while `a_t` is still the target's value (the float product can be one off, e.g.
    /// `ceil(10 x (1 - 0.7)) = 4` for 3), `ceil((n+1)(1-a_t))` once ACI has moved it.
    pub(crate) fn aci_rank(&self, working: f64, target: Miscoverage) -> usize {
        if working.to_bits() == target.value().to_bits() {
            target.rank(self.len)
        } else {
            ((self.len as f64 + 1.0) * (1.0 - working)).ceil() as usize
        }
    }

    /// The quantile at ACI's working level `a_t` ([`SortedScores::aci_rank`]): infinite for
    /// `a_t <= 0`, 0 (the prediction point alone) for `a_t >= 1`.
    pub(crate) fn quantile_at(&self, working: f64, target: Miscoverage) -> f64 {
        if working >= 1.0 {
            return 0.0;
        }
        if working <= 0.0 {
            return f64::INFINITY;
        }
        self.order_statistic(self.aci_rank(working, target))
            .to_f64()
    }

    /// The values in ascending order.
    pub(crate) fn iter(&self) -> impl Iterator<Item = f64> + '_ {
        self.chunks.iter().flatten().copied()
    }

    /// The largest value.
    pub(crate) fn last(&self) -> Option<f64> {
        self.chunks.last().and_then(|c| c.last()).copied()
    }

    /// The values in ascending order, collected.
    pub(crate) fn to_vec(&self) -> Vec<f64> {
        self.iter().collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// One operation on both the multiset and the oracle, a plain sorted `Vec`.
    #[derive(Debug, Clone)]
    enum Op {
        Insert(f64),
        Remove(f64),
    }

    fn op() -> impl Strategy<Value = Op> {
        // few distinct values, so that duplicates and removals of present values are common
        let value = prop_oneof![
            (0u8..20).prop_map(|v| f64::from(v) / 4.0),
            0.0..100.0f64,
            Just(-0.0),
        ];
        prop_oneof![
            3 => value.clone().prop_map(Op::Insert),
            1 => value.prop_map(Op::Remove),
        ]
    }

    fn check(s: &SortedScores, oracle: &[f64]) {
        assert_eq!(s.len, oracle.len());
        assert_eq!(s.to_vec(), oracle);
        assert!(s.chunks.iter().all(|c| !c.is_empty() && c.len() <= CHUNK));
        for rank in 0..=oracle.len() + 1 {
            assert_eq!(
                s.order_statistic(rank),
                order_statistic(oracle, rank),
                "{rank}"
            );
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]
        #[test]
        fn agrees_with_a_sorted_vec(ops in prop::collection::vec(op(), 0..3000)) {
            let mut s = SortedScores::default();
            let mut oracle: Vec<f64> = Vec::new();
            for (n, op) in ops.iter().enumerate() {
                match *op {
                    Op::Insert(x) => {
                        s.insert(x);
                        let at = oracle.partition_point(|&y| y <= x);
                        oracle.insert(at, x);
                    }
                    Op::Remove(x) => {
                        let at = oracle.partition_point(|&y| y < x);
                        let present = oracle.get(at) == Some(&x);
                        if present {
                            oracle.remove(at);
                        }
                        prop_assert_eq!(s.remove(x), present);
                    }
                }
                if n % 97 == 0 {
                    check(&s, &oracle);
                }
            }
            check(&s, &oracle);
            prop_assert_eq!(SortedScores::from_unsorted(&oracle), s);
        }
    }

    #[test]
    fn many_chunks_split_and_empty_again() {
        let mut s = SortedScores::default();
        let n = 10 * CHUNK;
        // descending inserts: every one goes to the front chunk, which splits again and again
        for v in (0..n).rev() {
            s.insert(v as f64);
        }
        assert!(s.chunks.len() >= 10, "{}", s.chunks.len());
        let oracle: Vec<f64> = (0..n).map(|v| v as f64).collect();
        check(&s, &oracle);
        for v in 0..n {
            assert!(s.remove(v as f64));
        }
        assert!(!s.remove(0.0));
        check(&s, &[]);
        assert!(s.chunks.is_empty());
    }
}
