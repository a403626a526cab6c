//! Size and power of the block-permutation gate, measured over many seeds.
//!
//! Every repetition draws its data from its own `ChaCha8Rng` stream (seeded from the
//! experiment's base seed plus the repetition number) and runs the test with its own
//! permutation seed, so every rate below is reproducible exactly.
//! The short versions always run (well under a second each in the dev profile); the
//! `long-tests` feature runs more repetitions and permutations with tighter tolerances.

use cpnav_exchangeability::{BlockPermutationTest, ExchangeabilityGate, GateConfig, GateDecision};
use rand::rngs::ChaCha8Rng;
use rand::{RngExt, SeedableRng};
use rand_distr::StandardNormal;

fn rng(base: u64, rep: u64) -> ChaCha8Rng {
    ChaCha8Rng::seed_from_u64(base.wrapping_mul(1_000_003).wrapping_add(rep))
}

fn normals(rng: &mut ChaCha8Rng, len: usize, mean: f64) -> Vec<f64> {
    (0..len)
        .map(|_| mean + rng.sample::<f64, _>(StandardNormal))
        .collect()
}

/// A stationary Gaussian AR(1) series with unit marginal variance.
fn ar1(rng: &mut ChaCha8Rng, len: usize, phi: f64) -> Vec<f64> {
    let innovation = (1.0 - phi * phi).sqrt();
    let mut x: f64 = rng.sample(StandardNormal);
    (0..len)
        .map(|_| {
            let v = x;
            x = phi * x + innovation * rng.sample::<f64, _>(StandardNormal);
            v
        })
        .collect()
}

/// Binomial standard deviation of a rate `p` over `reps` trials.
fn sd(p: f64, reps: usize) -> f64 {
    (p * (1.0 - p) / reps as f64).sqrt()
}

#[cfg(not(feature = "long-tests"))]
const REPS: usize = 400;
#[cfg(feature = "long-tests")]
const REPS: usize = 4000;

#[cfg(not(feature = "long-tests"))]
const PERMUTATIONS: usize = 199;
#[cfg(feature = "long-tests")]
const PERMUTATIONS: usize = 999;

/// Rejection rate of the test over `REPS` repetitions of `data(rep) -> (cal, new)`.
fn rejection_rate(
    level: f64,
    block: usize,
    mut data: impl FnMut(u64) -> (Vec<f64>, Vec<f64>),
) -> f64 {
    let mut rejections = 0usize;
    for rep in 0..REPS as u64 {
        let (cal, new) = data(rep);
        let test = BlockPermutationTest::new(block, PERMUTATIONS, rep).expect("valid");
        if test.run(&cal, &new).expect("valid").reject(level) {
            rejections += 1;
        }
    }
    rejections as f64 / REPS as f64
}

/// Under an i.i.d. null, the gate (W0 = m new scores pushed one by one) rejects at rate
/// alpha_gate = 0.1 within 3 binomial sd. n = 150, m = 101 are coprime so the KS statistic is
/// nearly continuous (its lattice is 1/(n m)) and the size is close to nominal, not just below.
#[test]
fn iid_null_size_is_nominal() {
    let level = 0.1;
    let (n, m) = (150, 101);
    let mut rejections = 0usize;
    for rep in 0..REPS as u64 {
        let mut r = rng(1, rep);
        let cal = normals(&mut r, n, 0.0);
        let new = normals(&mut r, m, 0.0);
        let config = GateConfig::new(m, level, 1, PERMUTATIONS, rep).expect("valid");
        let mut gate = ExchangeabilityGate::new(cal, config).expect("valid");
        for &s in &new {
            gate.push(s).expect("finite");
        }
        match gate.decision() {
            GateDecision::NotExchangeable(_) => rejections += 1,
            GateDecision::Exchangeable(_) => {}
            GateDecision::Undecided { .. } => panic!("gate undecided after W0 scores"),
        }
    }
    let rate = rejections as f64 / REPS as f64;
    let tol = 3.0 * sd(level, REPS);
    eprintln!(
        "iid null: n = {n}, m = {m}, L = 1, N = {PERMUTATIONS}, {REPS} seeds: size {rate:.4} (level {level}, tol {tol:.4})"
    );
    assert!(
        (rate - level).abs() <= tol,
        "size {rate} not within {level} +- {tol}"
    );
}

/// i.i.d. null with blocks (L = 10): block permutation is still a valid test.
#[test]
fn iid_null_size_with_blocks_is_nominal() {
    let level = 0.1;
    let rate = rejection_rate(level, 10, |rep| {
        let mut r = rng(2, rep);
        (normals(&mut r, 150, 0.0), normals(&mut r, 101, 0.0))
    });
    let tol = 3.0 * sd(level, REPS);
    eprintln!(
        "iid null: n = 150, m = 101, L = 10, N = {PERMUTATIONS}, {REPS} seeds: size {rate:.4} (tol {tol:.4})"
    );
    assert!(
        (rate - level).abs() <= tol,
        "size {rate} not within {level} +- {tol}"
    );
}

/// AR(1) with phi = 0.8, one series split into calibration (first n = 300) and new (last
/// m = 200): blocks of L = 50 keep the size near nominal, L = 20 is somewhat liberal, and L = 1
/// (the i.i.d. permutation test) rejects far too often.
///
/// Measured with the long run (4000 seeds, N = 999): L = 1 0.6245, L = 20 0.142, L = 50 0.114;
/// the short run (400 seeds, N = 199): 0.6425, 0.125, 0.090.
/// Blocks cut the dependence at their edges, which makes the permuted null slightly too narrow
/// (see `ar1_size_by_block_length`); the tolerance for L = 50 is 3 binomial sd plus a bias
/// allowance of 0.015.
#[test]
fn ar1_block_permutation_keeps_size_where_block_1_does_not() {
    let level = 0.1;
    let (n, m, phi) = (300, 200, 0.8);
    let series = |rep| {
        let mut r = rng(3, rep);
        let z = ar1(&mut r, n + m, phi);
        (z[..n].to_vec(), z[n..].to_vec())
    };
    let long_blocks = rejection_rate(level, 50, series);
    let blocks = rejection_rate(level, 20, series);
    let naive = rejection_rate(level, 1, series);
    eprintln!(
        "AR(1) phi = {phi}: n = {n}, m = {m}, N = {PERMUTATIONS}, {REPS} seeds: size L=50 {long_blocks:.4}, L=20 {blocks:.4}, L=1 {naive:.4}"
    );
    let tol = 3.0 * sd(level, REPS) + 0.015;
    assert!(
        (long_blocks - level).abs() <= tol,
        "L=50 size {long_blocks} not within {level} +- {tol}"
    );
    assert!(blocks <= 0.2, "L=20 size {blocks}");
    assert!(
        naive >= 0.45,
        "L=1 size {naive} should be far above {level}"
    );
}

/// A 0.5 sd mean shift with n = m = 200 (i.i.d. normal) is rejected most of the time.
#[test]
fn half_sd_mean_shift_has_high_power() {
    let level = 0.05;
    let power = rejection_rate(level, 1, |rep| {
        let mut r = rng(4, rep);
        (normals(&mut r, 200, 0.0), normals(&mut r, 200, 0.5))
    });
    let blocked = rejection_rate(level, 10, |rep| {
        let mut r = rng(5, rep);
        (normals(&mut r, 200, 0.0), normals(&mut r, 200, 0.5))
    });
    eprintln!(
        "0.5 sd shift, n = m = 200, level {level}, N = {PERMUTATIONS}, {REPS} seeds: power L=1 {power:.4}, L=10 {blocked:.4}"
    );
    assert!(power >= 0.9, "power {power}");
    assert!(blocked >= 0.9, "power with L = 10 {blocked}");
}

/// Same seed, same p-value bit for bit; different seeds give different p-values.
#[test]
fn seed_determines_p_value() {
    let mut r = rng(6, 0);
    let cal = normals(&mut r, 120, 0.0);
    let new = normals(&mut r, 80, 0.1);
    let p = |block, seed| {
        BlockPermutationTest::new(block, 499, seed)
            .expect("valid")
            .run(&cal, &new)
            .expect("valid")
            .p_value
    };
    for block in [1, 7] {
        let first = p(block, 12345);
        assert_eq!(first.to_bits(), p(block, 12345).to_bits());
        let distinct: std::collections::BTreeSet<u64> =
            (0..20).map(|seed| p(block, seed).to_bits()).collect();
        assert!(
            distinct.len() >= 10,
            "block {block}: only {} distinct p-values",
            distinct.len()
        );
    }
}

/// The AR(1) size as a function of the block length (long run only): the size falls towards
/// nominal as `L` grows past the dependence range (integrated autocorrelation time
/// `(1 + phi) / (1 - phi) = 9` lags). Blocks cut the dependence at their edges, so the permuted
/// null is a little too narrow, by a factor of about `1 - 2 phi / (L (1 - phi^2))` in variance:
/// the size approaches alpha_gate from above as `L` grows.
#[cfg(feature = "long-tests")]
#[test]
fn ar1_size_by_block_length() {
    let level = 0.1;
    let phi = 0.8;
    for (n, m, blocks) in [
        (300, 200, &[1usize, 5, 10, 20, 25, 50][..]),
        (500, 500, &[1, 20, 50, 100][..]),
    ] {
        let series = |rep| {
            let mut r = rng(7, rep);
            let z = ar1(&mut r, n + m, phi);
            (z[..n].to_vec(), z[n..].to_vec())
        };
        let mut sizes = Vec::new();
        for &block in blocks {
            let size = rejection_rate(level, block, series);
            eprintln!(
                "AR(1) phi = {phi}: n = {n}, m = {m}, N = {PERMUTATIONS}, {REPS} seeds: L = {block} size {size:.4}"
            );
            sizes.push(size);
        }
        assert!(sizes[0] > 0.5, "L = 1 size {}", sizes[0]);
        // larger blocks, smaller size (up to 3 sd of noise)
        for w in sizes.windows(2) {
            assert!(w[1] <= w[0] + 3.0 * sd(level, REPS), "{sizes:?}");
        }
        assert!((sizes[sizes.len() - 1] - level).abs() <= 0.04, "{sizes:?}");
    }
}
