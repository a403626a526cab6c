//! The block-permutation p-value against exact enumeration of all block orders.

use cpnav_exchangeability::{BlockPermutationTest, ks_distance_exact};

/// All permutations of `0..k` (Heap's algorithm).
fn all_orders(k: usize) -> Vec<Vec<usize>> {
    fn heap(k: usize, a: &mut Vec<usize>, out: &mut Vec<Vec<usize>>) {
        if k <= 1 {
            out.push(a.clone());
            return;
        }
        for i in 0..k {
            heap(k - 1, a, out);
            let j = if k.is_multiple_of(2) { i } else { 0 };
            a.swap(j, k - 1);
        }
    }
    let mut a: Vec<usize> = (0..k).collect();
    let mut out = Vec::new();
    heap(k, &mut a, &mut out);
    out
}

/// The exact null tail `P(D* >= D)` when the block order is uniform over all `k!` orders.
fn exact_tail(cal: &[f64], new: &[f64], block: usize) -> f64 {
    let z: Vec<f64> = cal.iter().chain(new).copied().collect();
    let blocks: Vec<&[f64]> = z.chunks(block).collect();
    let d = ks_distance_exact(cal, new).unwrap().numerator();
    let orders = all_orders(blocks.len());
    let hits = orders
        .iter()
        .filter(|order| {
            let zs: Vec<f64> = order
                .iter()
                .flat_map(|&b| blocks[b].iter().copied())
                .collect();
            ks_distance_exact(&zs[..cal.len()], &zs[cal.len()..])
                .unwrap()
                .numerator()
                >= d
        })
        .count();
    hits as f64 / orders.len() as f64
}

/// With many permutations the Monte Carlo p-value converges to the exact tail probability:
/// `p = (1 + X) / (N + 1)`, `X ~ Binomial(N, q)`, so `|p - q| <= 4 sd + 1 / (N + 1)`.
#[test]
fn p_value_converges_to_exact_enumeration() {
    const N: usize = 20_000;
    let cases: &[(&[f64], &[f64], usize)] = &[
        // L = 1: all 8! orders, i.e. the 70 equally likely splits
        (&[0.3, 1.2, 0.7, 2.0], &[1.5, 2.5, 0.9, 3.1], 1),
        // ties across the samples
        (&[1.0, 1.0, 2.0, 3.0], &[1.0, 2.0, 2.0, 4.0], 1),
        // L = 2: 4 blocks, 24 orders
        (&[0.3, 1.2, 0.7, 2.0], &[1.5, 2.5, 0.9, 3.1], 2),
        // L = 2 with a shorter last block (sizes 2, 2, 2, 2, 1), n != m
        (&[0.1, 0.5, 0.4, 0.2, 0.9], &[0.8, 0.6, 1.4, 1.1], 2),
        // L = 3 with a shorter last block (3, 3, 1)
        (&[0.1, 0.5, 0.4], &[0.2, 0.9, 0.8, 1.6], 3),
    ];
    for (seed, &(cal, new, block)) in cases.iter().enumerate() {
        let q = exact_tail(cal, new, block);
        let p = BlockPermutationTest::new(block, N, seed as u64)
            .unwrap()
            .run(cal, new)
            .unwrap()
            .p_value;
        let tol = 4.0 * (q * (1.0 - q) / N as f64).sqrt() + 1.0 / (N as f64 + 1.0);
        assert!(
            (p - q).abs() <= tol,
            "cal {cal:?} new {new:?} L {block}: p {p}, exact {q}, tol {tol}"
        );
    }
}

#[test]
fn identical_samples_give_p_one() {
    // D = 0, and every D* >= 0: the tie D* == D must always count
    let s = [0.5, 0.1, 0.5, 0.3, 0.1];
    let out = BlockPermutationTest::new(1, 999, 4)
        .unwrap()
        .run(&s, &s)
        .unwrap();
    assert_eq!((out.ks, out.p_value), (0.0, 1.0));
}

#[test]
fn one_block_means_no_permutation() {
    // L >= n + m: the only order is the identity, D* = D every time
    let out = BlockPermutationTest::new(10, 99, 0)
        .unwrap()
        .run(&[1.0, 2.0, 3.0], &[7.0, 8.0])
        .unwrap();
    assert_eq!((out.ks, out.p_value), (1.0, 1.0));
}

#[test]
fn p_value_bounds_and_exact_counts() {
    let test = BlockPermutationTest::new(3, 250, 8).unwrap();
    let cal: Vec<f64> = (0..40).map(|k| f64::from(k * 13 % 40)).collect();
    let new: Vec<f64> = (0..25).map(|k| 10.0 + f64::from(k * 7 % 25)).collect();
    let exact = test.run_exact(&cal, &new).unwrap();
    let out = test.run(&cal, &new).unwrap();
    assert_eq!(exact.outcome(), out);
    assert_eq!(out.p_value, (1 + exact.exceedances) as f64 / 251.0);
    assert!(out.p_value >= 1.0 / 251.0 && out.p_value <= 1.0);
    assert_eq!(exact.ks, ks_distance_exact(&cal, &new).unwrap());
    assert_eq!((out.n_calibration, out.n_new), (40, 25));
}

#[test]
fn gate_permutations_u64_max_is_refused_not_a_hang() {
    use cpnav_exchangeability::{
        BlockPermutationTest, ExchangeabilityError, MAX_PERMUTATION_WORK, MAX_PERMUTATIONS,
    };
    let e = BlockPermutationTest::new(1, usize::MAX, 0).unwrap_err();
    assert!(matches!(
        e,
        ExchangeabilityError::TooManyPermutations { .. }
    ));
    assert!(BlockPermutationTest::new(1, MAX_PERMUTATIONS, 0).is_ok());
    // within the count cap, the work cap bounds permutations x pooled scores
    let big = vec![1.0; 1000];
    let t = BlockPermutationTest::new(1, MAX_PERMUTATIONS, 0).unwrap();
    let e = t.run(&big, &big).unwrap_err();
    assert!(
        matches!(e, ExchangeabilityError::TooMuchWork { max, .. } if max == MAX_PERMUTATION_WORK),
        "{e}"
    );
}

#[test]
fn the_power_warning_advises_only_a_supported_permutation_count() {
    let test = BlockPermutationTest::new(1, 9, 0).expect("valid");
    let w = test.cannot_reject(0.05, 200).expect("p >= 1/10 >= 0.05");
    assert!(w.contains("use at least 20 permutations"), "{w}");
    // 1 / 1e-7 = 1e7 permutations would be needed, above MAX_PERMUTATIONS (1e6)
    let w = test.cannot_reject(1e-7, 200).expect("cannot reject");
    assert!(
        w.contains("needs 10000000 permutations, more than the 1000000 supported"),
        "{w}"
    );
}

#[test]
fn extreme_public_fields_give_answers_not_overflows() {
    // 1 + usize::MAX exceedances and permutations + 1 overflowed in debug builds
    let o = BlockPermutationTest::new(1, 99, 0)
        .unwrap()
        .run_exact(&[0.1, 0.2, 0.3], &[0.4, 0.5])
        .unwrap();
    let huge = cpnav_exchangeability::ExactOutcome {
        exceedances: usize::MAX,
        permutations: usize::MAX,
        ..o
    };
    assert_eq!(huge.p_value(), 1.0);
    let t = BlockPermutationTest {
        block: 1,
        permutations: usize::MAX,
        seed: 0,
    };
    assert!(t.cannot_reject(1e-30, 10).is_some());
}
