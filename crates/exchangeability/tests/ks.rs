//! The KS distance against hand-worked cases and a brute-force rational oracle.

use cpnav_exchangeability::{ExchangeabilityError, Sample, ks_distance, ks_distance_exact};
use num_rational::Ratio;
use proptest::prelude::*;

/// `(a, b, numerator, denominator)` of `D = sup_x |F_a(x) - F_b(x)|`, each worked by hand.
/// These are also the statistics `scipy.stats.ks_2samp(a, b).statistic` reports.
const CASES: &[(&[f64], &[f64], i64, i64)] = &[
    // disjoint: at x = 3, F_a = 1 and F_b = 0
    (&[1.0, 2.0, 3.0], &[4.0, 5.0, 6.0], 1, 1),
    // x = 1: 1/4 - 0; x = 2: 2/4 - 1/2 = 0; x = 3: 3/4 - 1/2 = 1/4; x = 4: 0  =>  1/4
    (&[1.0, 2.0, 3.0, 4.0], &[2.0, 4.0], 1, 4),
    // ties across samples: x = 1: F_a = 2/3, F_b = 1/3 (a merge that evaluated between the
    // tied 1s would report 2/3); x = 2: 1 - 1  =>  1/3
    (&[1.0, 1.0, 2.0], &[1.0, 2.0, 2.0], 1, 3),
    // the same multiset in another order  =>  0
    (&[0.0, 0.0, 1.0], &[0.0, 1.0, 0.0], 0, 1),
    // -0.0 and 0.0 are the same value  =>  0
    (&[0.0], &[-0.0], 0, 1),
    (&[-0.0, 1.0], &[0.0, 1.0], 0, 1),
    // x = 1: 1/6 - 0; x = 2: 3/6 - 1/2 = 0; x = 3: 1 - 1  =>  1/6
    (&[1.0, 2.0, 2.0, 3.0, 3.0, 3.0], &[2.0, 3.0], 1, 6),
    // x = 4: 0 - 4/10; x = 5: 1 - 5/10 = 1/2; then 1 - 6/10, ...  =>  1/2
    (
        &[5.0],
        &[1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0, 10.0],
        1,
        2,
    ),
    // interleaved: a = {1, 3, 5}, b = {2, 4, 6}; x = 1: 1/3; x = 2: 0; x = 3: 1/3; ...  =>  1/3
    (&[5.0, 1.0, 3.0], &[6.0, 2.0, 4.0], 1, 3),
    // a = {0.1, 0.2, 0.3, 0.4}, b = {0.25, 0.25, 0.35}: x = 0.2: 2/4 - 0 = 1/2;
    // x = 0.25: 2/4 - 2/3 = -1/6; x = 0.3: 3/4 - 2/3 = 1/12; x = 0.35: 3/4 - 1  =>  1/2
    (&[0.4, 0.1, 0.3, 0.2], &[0.25, 0.35, 0.25], 1, 2),
    // one point each, equal  =>  0; different  =>  1
    (&[2.5], &[2.5], 0, 1),
    (&[2.5], &[-2.5], 1, 1),
    // all tied in a, b straddles: x = -1: 0 - 1/2; x = 0: 1 - 1/2  =>  1/2
    (&[0.0, 0.0, 0.0], &[-1.0, 1.0], 1, 2),
];

#[test]
fn hand_checked_values() {
    for &(a, b, num, den) in CASES {
        let d = ks_distance_exact(a, b).expect("valid samples");
        let got = Ratio::new(d.numerator() as i64, d.denominator() as i64);
        assert_eq!(got, Ratio::new(num, den), "a = {a:?}, b = {b:?}");
        assert_eq!(ks_distance(a, b).expect("valid"), num as f64 / den as f64);
        // symmetric
        assert_eq!(ks_distance(b, a).expect("valid"), num as f64 / den as f64);
    }
}

#[test]
fn rejects_empty_and_non_finite_samples_naming_them() {
    assert_eq!(
        ks_distance(&[], &[1.0]),
        Err(ExchangeabilityError::EmptySample {
            sample: Sample::Calibration
        })
    );
    assert_eq!(
        ks_distance(&[1.0], &[]),
        Err(ExchangeabilityError::EmptySample {
            sample: Sample::New
        })
    );
    let err = ks_distance(&[1.0, 2.0], &[0.0, 1.0, f64::INFINITY]).unwrap_err();
    assert_eq!(
        err,
        ExchangeabilityError::NonFiniteScore {
            sample: Sample::New,
            index: 2,
            value: f64::INFINITY
        }
    );
    assert_eq!(
        err.to_string(),
        "new score 2 (0-based) is inf: scores must be finite"
    );
    assert!(matches!(
        ks_distance(&[f64::NAN], &[1.0]),
        Err(ExchangeabilityError::NonFiniteScore {
            sample: Sample::Calibration,
            index: 0,
            ..
        })
    ));
}

/// Brute force: evaluate `|F_a(x) - F_b(x)|` as an exact rational at every pooled point.
fn oracle(a: &[f64], b: &[f64]) -> Ratio<i64> {
    let cdf = |s: &[f64], x: f64| {
        Ratio::new(s.iter().filter(|&&v| v <= x).count() as i64, s.len() as i64)
    };
    a.iter()
        .chain(b)
        .map(|&x| {
            let d = cdf(a, x) - cdf(b, x);
            if d < Ratio::from_integer(0) { -d } else { d }
        })
        .max()
        .unwrap_or_else(|| Ratio::from_integer(0))
}

/// Scores with many ties: a few small integers, some scaled, with -0.0 mixed in.
fn tied_sample() -> impl Strategy<Value = Vec<f64>> {
    prop::collection::vec((-5i32..5, prop::bool::ANY), 1..60).prop_map(|v| {
        v.into_iter()
            .map(|(k, neg_zero)| {
                if k == 0 && neg_zero {
                    -0.0
                } else {
                    f64::from(k) * 0.1
                }
            })
            .collect()
    })
}

proptest! {
    #[test]
    fn equals_rational_oracle_with_ties(a in tied_sample(), b in tied_sample()) {
        let d = ks_distance_exact(&a, &b).expect("valid");
        let exact = Ratio::new(d.numerator() as i64, d.denominator() as i64);
        prop_assert_eq!(exact, oracle(&a, &b));
    }

    #[test]
    fn equals_rational_oracle_continuous(
        a in prop::collection::vec(-1e6f64..1e6, 1..80),
        b in prop::collection::vec(-1e6f64..1e6, 1..80),
    ) {
        let d = ks_distance_exact(&a, &b).expect("valid");
        let exact = Ratio::new(d.numerator() as i64, d.denominator() as i64);
        let want = oracle(&a, &b);
        prop_assert_eq!(exact, want);
        prop_assert_eq!(d.value(), *want.numer() as f64 / *want.denom() as f64);
    }

    #[test]
    fn invariant_under_reordering_and_monotone_maps(a in tied_sample(), b in tied_sample()) {
        let d = ks_distance_exact(&a, &b).expect("valid");
        let mut ar = a.clone();
        ar.reverse();
        let shifted: Vec<f64> = b.iter().map(|x| 3.0 * x + 7.0).collect();
        let shifted_a: Vec<f64> = ar.iter().map(|x| 3.0 * x + 7.0).collect();
        prop_assert_eq!(ks_distance_exact(&shifted_a, &shifted).expect("valid"), d);
    }
}
