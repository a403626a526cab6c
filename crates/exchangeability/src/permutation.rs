//! The seeded block-permutation test of `H0: L(R | cal) = L(R | new)`.

use crate::error::{ExchangeabilityError, check_pair};
use crate::ks::KsDistance;
use rand::rngs::ChaCha8Rng;
use rand::{RngExt, SeedableRng};

/// The block-permutation KS test of the paper's exchangeability gate (Sec. 3.2.1).
///
/// Pool `Z = (calibration, new)` in order, cut `Z` into consecutive blocks of `block` values
/// (the last one may be shorter), shuffle the blocks (Fisher-Yates driven by a
/// [`ChaCha8Rng`] seeded from `seed`), concatenate, take the first `n` values as the permuted
/// calibration sample and the last `m` as the permuted new sample, and recompute the KS
/// distance `D*`. Repeating `permutations = N` times gives
/// ```text
/// p = (1 + #{ b : D*(b) >= D }) / (N + 1)
/// ```
/// With `block = 1` this is the ordinary permutation test; longer blocks keep short-range
/// serial dependence inside each block, so the null distribution of `D` stays honest for
/// autocorrelated scores.
///
/// Same seed, same p-value, bit for bit: the shuffle draws `u32` indices from the seeded stream
/// and every `D* >= D` comparison is between exact integer numerators over `n m`.
///
/// The Fisher-Yates pass of each permutation starts from the identity order and fixes positions
/// from the last one downwards (swap position `i` with a uniform `j` in `0..=i`); it stops as
/// soon as the fixed positions hold at least `m` values. The draws it skips could only reorder
/// the blocks of the permuted calibration sample, which leaves that sample's multiset, and so
/// `D*`, unchanged; the new sample has exactly the distribution of a full shuffle.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct BlockPermutationTest {
    /// Block length `L >= 1` (the paper's `B`).
    pub block: usize,
    /// Number of permutations `N >= 1`.
    pub permutations: usize,
    /// Seed of the permutation stream.
    pub seed: u64,
}

/// The result of a [`BlockPermutationTest`].
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct TestOutcome {
    /// The observed KS distance `D` of the samples as given.
    pub ks: f64,
    /// The permutation p-value `(1 + #{D* >= D}) / (N + 1)`, in `[1/(N+1), 1]`.
    pub p_value: f64,
    /// Size `n` of the calibration sample.
    pub n_calibration: usize,
    /// Size `m` of the new sample.
    pub n_new: usize,
}

impl TestOutcome {
    /// Whether the test rejects exchangeability at `level` (`alpha_gate`): `p_value < level`.
    #[must_use]
    pub fn reject(&self, level: f64) -> bool {
        self.p_value < level
    }
}

/// A [`TestOutcome`] with the exact integers behind it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct ExactOutcome {
    /// The observed distance `D` as an exact fraction.
    pub ks: KsDistance,
    /// `#{ b : D*(b) >= D }`.
    pub exceedances: usize,
    /// `N`.
    pub permutations: usize,
}

impl ExactOutcome {
    /// The p-value `(1 + exceedances) / (N + 1)`.
    #[must_use]
    pub fn p_value(&self) -> f64 {
        // in floats: the fields are public, and 1 + usize::MAX overflowed
        (self.exceedances as f64 + 1.0) / (self.permutations as f64 + 1.0)
    }

    /// The float summary.
    #[must_use]
    pub fn outcome(&self) -> TestOutcome {
        TestOutcome {
            ks: self.ks.value(),
            p_value: self.p_value(),
            n_calibration: self.ks.n(),
            n_new: self.ks.m(),
        }
    }
}

impl BlockPermutationTest {
    /// A test with block length `block` and `permutations` shuffles from `seed`.
    ///
    /// # Errors
    /// [`ExchangeabilityError::ZeroBlock`], [`ExchangeabilityError::ZeroPermutations`],
    /// [`ExchangeabilityError::TooManyPermutations`] (over [`crate::MAX_PERMUTATIONS`]).
    ///
    /// # Example
    /// ```
    /// use cpnav_exchangeability::BlockPermutationTest;
    /// let test = BlockPermutationTest::new(1, 199, 7)?;
    /// let out = test.run(&[1.0, 2.0, 3.0, 4.0], &[10.0, 11.0, 12.0, 13.0])?;
    /// assert_eq!(out.ks, 1.0);
    /// // D = 1 only when the split separates the two groups: 2 of the C(8,4) = 70 splits
    /// assert!(out.p_value < 0.1 && out.reject(0.1));
    /// # Ok::<(), cpnav_exchangeability::ExchangeabilityError>(())
    /// ```
    pub fn new(block: usize, permutations: usize, seed: u64) -> Result<Self, ExchangeabilityError> {
        let test = Self {
            block,
            permutations,
            seed,
        };
        test.validate()?;
        Ok(test)
    }

    /// Checks `block >= 1` and `1 <= permutations <= MAX_PERMUTATIONS` (the fields are
    /// public).
    ///
    /// # Errors
    /// As [`BlockPermutationTest::new`].
    pub fn validate(&self) -> Result<(), ExchangeabilityError> {
        if self.block == 0 {
            return Err(ExchangeabilityError::ZeroBlock);
        }
        if self.permutations == 0 {
            return Err(ExchangeabilityError::ZeroPermutations);
        }
        if self.permutations > crate::MAX_PERMUTATIONS {
            return Err(ExchangeabilityError::TooManyPermutations {
                value: self.permutations,
                max: crate::MAX_PERMUTATIONS,
            });
        }
        Ok(())
    }

    /// Why this test can never reject at `level` on `pooled = n + m` scores, if it cannot:
    /// its p-value is at least `1 / (N + 1)`, and one block (`L >= n + m`) leaves nothing to
    /// shuffle (`p = 1`). A message for a warning; `None` when a rejection is possible.
    ///
    /// ```
    /// use cpnav_exchangeability::BlockPermutationTest;
    /// let test = BlockPermutationTest::new(1, 9, 0)?;
    /// assert!(test.cannot_reject(0.05, 200).is_some()); // p >= 1/10
    /// assert!(test.cannot_reject(0.2, 200).is_none());
    /// # Ok::<(), cpnav_exchangeability::ExchangeabilityError>(())
    /// ```
    pub fn cannot_reject(&self, level: f64, pooled: usize) -> Option<String> {
        let floor = 1.0 / (self.permutations as f64 + 1.0);
        if self.block >= pooled {
            Some(format!(
                "block {} >= the {pooled} pooled scores: one block, nothing to shuffle, p = 1; \
                 the test cannot reject",
                self.block
            ))
        } else if floor >= level {
            let needed = (1.0 / level).floor();
            let advice = if needed <= crate::MAX_PERMUTATIONS as f64 {
                format!("use at least {} permutations", needed as usize)
            } else {
                format!(
                    "a level this small needs {needed} permutations, more than the {} supported",
                    crate::MAX_PERMUTATIONS
                )
            };
            Some(format!(
                "permutations {}: the p-value is at least 1/{} = {floor}, never below level \
                 {level}; the test cannot reject ({advice})",
                self.permutations,
                self.permutations.saturating_add(1),
            ))
        } else {
            None
        }
    }

    /// Runs the test on `calibration` (the first `n` values of `Z`) and `new` (the last `m`).
    ///
    /// O((n + m) log(n + m)) once to rank the pooled scores, then O(n + m) per permutation:
    /// no sorting inside the loop.
    ///
    /// # Errors
    /// The validation errors of [`BlockPermutationTest::new`]; an empty sample; a NaN or
    /// infinite score (naming the sample and 0-based index); too many scores;
    /// [`ExchangeabilityError::TooMuchWork`] when permutations x (n + m) exceeds
    /// [`crate::MAX_PERMUTATION_WORK`].
    pub fn run(
        &self,
        calibration: &[f64],
        new: &[f64],
    ) -> Result<TestOutcome, ExchangeabilityError> {
        self.run_exact(calibration, new).map(|o| o.outcome())
    }

    /// Refuses `permutations x pooled` above [`crate::MAX_PERMUTATION_WORK`].
    pub(crate) fn check_work(&self, pooled: usize) -> Result<(), ExchangeabilityError> {
        if (self.permutations as u64).saturating_mul(pooled as u64) > crate::MAX_PERMUTATION_WORK {
            return Err(ExchangeabilityError::TooMuchWork {
                permutations: self.permutations,
                pooled,
                max: crate::MAX_PERMUTATION_WORK,
            });
        }
        Ok(())
    }

    /// As [`BlockPermutationTest::run`], returning the exact integers.
    ///
    /// # Errors
    /// As [`BlockPermutationTest::run`].
    pub fn run_exact(
        &self,
        calibration: &[f64],
        new: &[f64],
    ) -> Result<ExactOutcome, ExchangeabilityError> {
        self.validate()?;
        check_pair(calibration, new)?;
        self.check_work(calibration.len() + new.len())?;
        let pooled = Pooled::new(calibration, new);
        let mut counts = vec![0u32; pooled.distinct()];
        let observed = pooled.observed(&mut counts);
        let mut rng = ChaCha8Rng::seed_from_u64(self.seed);
        let blocks = pooled.total().div_ceil(self.block);
        let mut order: Vec<u32> = Vec::with_capacity(blocks);
        let mut exceedances = 0usize;
        for _ in 0..self.permutations {
            order.clear();
            order.extend(0..blocks as u32);
            if pooled.permuted(&mut order, &mut rng, self.block, &mut counts) >= observed {
                exceedances += 1;
            }
        }
        Ok(ExactOutcome {
            ks: KsDistance::from_parts(observed, pooled.n, pooled.m),
            exceedances,
            permutations: self.permutations,
        })
    }
}

/// Fisher-Yates from the end: for `i = k-1 .. 1`, swap `order[i]` with `order[j]`, `j`
/// uniform in `0..=i`, stopping once `order[i..]` holds at least `tail` values (`len` gives the
/// number of values of a block). With `tail` = everything it is the full shuffle. `i` fits in
/// `u32` because the pooled size is at most [`crate::MAX_POOLED`].
#[cfg(test)]
pub(crate) fn shuffle_tail(
    order: &mut [u32],
    rng: &mut ChaCha8Rng,
    len: impl Fn(u32) -> usize,
    tail: usize,
) {
    let mut covered = 0usize;
    for i in (1..order.len()).rev() {
        let j = rng.random_range(0..=i as u32) as usize;
        order.swap(i, j);
        covered += len(order[i]);
        if covered >= tail {
            return;
        }
    }
}

/// The pooled sample `Z` as dense ranks (ties share a rank) with the cumulative pooled counts.
struct Pooled {
    n: usize,
    m: usize,
    /// `ranks[k]` is the rank of `Z[k]` among the distinct pooled values.
    ranks: Vec<u32>,
    /// `cm[r] = #{ k : rank(Z[k]) <= r } * m`.
    cm: Vec<i64>,
}

impl Pooled {
    fn new(calibration: &[f64], new: &[f64]) -> Self {
        let (n, m) = (calibration.len(), new.len());
        let mut sorted: Vec<(f64, u32)> = calibration
            .iter()
            .chain(new)
            .enumerate()
            .map(|(k, &x)| (x, k as u32))
            .collect();
        sorted.sort_unstable_by(|a, b| a.0.total_cmp(&b.0));
        let mut ranks = vec![0u32; n + m];
        let mut cm = Vec::new();
        let mut rank = 0u32;
        for (pos, &(x, k)) in sorted.iter().enumerate() {
            // `!=` (not total_cmp) so that -0.0 and 0.0 share a rank
            if pos > 0 && x != sorted[pos - 1].0 {
                cm.push(pos as i64 * m as i64);
                rank += 1;
            }
            ranks[k as usize] = rank;
        }
        cm.push((n + m) as i64 * m as i64);
        Self { n, m, ranks, cm }
    }

    fn total(&self) -> usize {
        self.n + self.m
    }

    fn distinct(&self) -> usize {
        self.cm.len()
    }

    /// `max_r |C_r m - J_r (n + m)|` where `J_r` accumulates `counts` (the new sample's rank
    /// histogram); resets `counts` to zero on the way.
    fn numerator(&self, counts: &mut [u32]) -> u64 {
        let total = self.total() as i64;
        let mut j = 0i64;
        let mut best = 0i64;
        for (&cm, c) in self.cm.iter().zip(counts.iter_mut()) {
            j += i64::from(*c);
            *c = 0;
            best = best.max((cm - j * total).abs());
        }
        best as u64
    }

    /// The numerator of the observed `D` (the new sample is `Z[n..]`).
    fn observed(&self, counts: &mut [u32]) -> u64 {
        for &r in &self.ranks[self.n..] {
            counts[r as usize] += 1;
        }
        self.numerator(counts)
    }

    /// The numerator of `D*` for one permutation: runs `shuffle_tail` on `order` (the
    /// identity) with tail `m`, counting the ranks of the last `m` values of the concatenated
    /// blocks as each position is fixed (the same draws, fused into one pass).
    fn permuted(
        &self,
        order: &mut [u32],
        rng: &mut ChaCha8Rng,
        block: usize,
        counts: &mut [u32],
    ) -> u64 {
        let total = self.total();
        let mut remaining = self.m;
        let mut take_from = |b: u32, remaining: &mut usize| {
            let start = b as usize * block;
            let end = (start + block).min(total);
            let take = (end - start).min(*remaining);
            for &r in &self.ranks[end - take..end] {
                counts[r as usize] += 1;
            }
            *remaining -= take;
        };
        for i in (1..order.len()).rev() {
            let j = rng.random_range(0..=i as u32) as usize;
            order.swap(i, j);
            take_from(order[i], &mut remaining);
            if remaining == 0 {
                break;
            }
        }
        if remaining > 0 {
            // every position down to 1 is fixed and still short: position 0 is in the tail
            take_from(order[0], &mut remaining);
        }
        self.numerator(counts)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ks_distance_exact;

    /// The test done the slow, literal way: materialise Z*, split it, sort-based KS.
    fn literal(test: &BlockPermutationTest, cal: &[f64], new: &[f64]) -> ExactOutcome {
        let z: Vec<f64> = cal.iter().chain(new).copied().collect();
        let blocks: Vec<&[f64]> = z.chunks(test.block).collect();
        let observed = ks_distance_exact(cal, new).expect("valid");
        let mut rng = ChaCha8Rng::seed_from_u64(test.seed);
        let mut exceedances = 0;
        for _ in 0..test.permutations {
            let mut order: Vec<u32> = (0..blocks.len() as u32).collect();
            let len = |b: u32| blocks[b as usize].len();
            shuffle_tail(&mut order, &mut rng, len, new.len());
            let zs: Vec<f64> = order
                .iter()
                .flat_map(|&b| blocks[b as usize].iter().copied())
                .collect();
            let d = ks_distance_exact(&zs[..cal.len()], &zs[cal.len()..]).expect("valid");
            if d.numerator() >= observed.numerator() {
                exceedances += 1;
            }
        }
        ExactOutcome {
            ks: observed,
            exceedances,
            permutations: test.permutations,
        }
    }

    proptest::proptest! {
        #[test]
        fn rank_counting_equals_literal_permutation(
            cal in proptest::collection::vec(-4i8..4, 1..30),
            new in proptest::collection::vec(-4i8..4, 1..30),
            block in 1usize..9,
            seed in 0u64..1000,
        ) {
            // small integer values: many ties, and -0.0 / 0.0 mixed in
            let f = |v: &Vec<i8>| -> Vec<f64> {
                v.iter().enumerate().map(|(k, &x)| if x == 0 && k % 2 == 1 { -0.0 } else { f64::from(x) }).collect()
            };
            let (cal, new) = (f(&cal), f(&new));
            let test = BlockPermutationTest::new(block, 40, seed).expect("valid");
            let fast = test.run_exact(&cal, &new).expect("valid");
            proptest::prop_assert_eq!(fast, literal(&test, &cal, &new));
        }
    }

    fn shuffle(order: &mut [u32], rng: &mut ChaCha8Rng) {
        shuffle_tail(order, rng, |_| 1, usize::MAX);
    }

    #[test]
    fn shuffle_is_a_permutation() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        for k in 0..20u32 {
            let mut order: Vec<u32> = (0..k).collect();
            shuffle(&mut order, &mut rng);
            order.sort_unstable();
            assert_eq!(order, (0..k).collect::<Vec<_>>());
        }
    }

    #[test]
    fn stopped_shuffle_has_the_tail_of_the_full_shuffle() {
        // blocks of 3 values, the last of 2; the tail must hold m = 7 values: two blocks
        // hold at most 6, three at least 8, so exactly 3 positions get fixed
        let len = |b: u32| if b == 9 { 2 } else { 3 };
        for seed in 0..50 {
            let mut full: Vec<u32> = (0..10).collect();
            let mut stopped = full.clone();
            shuffle(&mut full, &mut ChaCha8Rng::seed_from_u64(seed));
            shuffle_tail(&mut stopped, &mut ChaCha8Rng::seed_from_u64(seed), len, 7);
            let fixed = 3;
            assert_eq!(full[10 - fixed..], stopped[10 - fixed..], "seed {seed}");
            let covered: usize = stopped[10 - fixed..].iter().map(|&b| len(b)).sum();
            assert!(covered >= 7);
        }
    }

    #[test]
    fn shuffle_is_uniform_over_three_blocks() {
        // 6 orders of 3 blocks, 60000 draws: each about 10000 (sd ~ 91)
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let mut seen = std::collections::HashMap::new();
        for _ in 0..60_000 {
            let mut order = vec![0u32, 1, 2];
            shuffle(&mut order, &mut rng);
            *seen.entry(order).or_insert(0usize) += 1;
        }
        assert_eq!(seen.len(), 6);
        for (order, count) in seen {
            assert!((9_500..=10_500).contains(&count), "{order:?}: {count}");
        }
    }
}
