//! Property tests of the conformal core against independent oracles.

use cpnav_conformal::{
    CalibratedScores, ConfidenceForm, Miscoverage, Quantile, ScoreTable, split_conformal_quantile,
    weighted_quantile,
};
use num_bigint::BigInt;
use num_rational::BigRational;
use proptest::prelude::*;

/// Oracle: ceil((n+1)(1-a)) with a = digits / 10^decimals, in exact rationals.
fn rational_rank(n: usize, digits: u64, decimals: u32) -> usize {
    let a = BigRational::new(BigInt::from(digits), BigInt::from(10u64.pow(decimals)));
    let one = BigRational::from_integer(BigInt::from(1));
    let r = (BigRational::from_integer(BigInt::from(n + 1)) * (one - a)).ceil();
    r.to_integer().try_into().expect("small rank")
}

/// The decimal text of digits / 10^decimals, e.g. (5, 2) -> "0.05".
fn decimal_text(digits: u64, decimals: u32) -> String {
    format!("0.{:0>width$}", digits, width = decimals as usize)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]

    #[test]
    fn integer_rank_equals_exact_rational_rank(
        n in 0usize..=5000,
        decimals in 1u32..=6,
        raw in 1u64..1_000_000,
    ) {
        let den = 10u64.pow(decimals);
        let digits = 1 + raw % (den - 1);
        let text = decimal_text(digits, decimals);
        let a: Miscoverage = text.parse().expect("valid miscoverage");
        prop_assert_eq!(a.rank(n), rational_rank(n, digits, decimals), "n={} a={}", n, text);
        // the f64 constructor reads the same decimal
        let from_float = Miscoverage::new(text.parse::<f64>().expect("float")).expect("valid");
        prop_assert_eq!(from_float, a);
    }

    #[test]
    fn quantiles_are_monotone_in_miscoverage(
        scores in prop::collection::vec(0.0f64..100.0, 1..200),
        a in 1u64..999, b in 1u64..999,
    ) {
        let (lo, hi) = (a.min(b), a.max(b));
        let q_lo = split_conformal_quantile(&scores, Miscoverage::from_ratio(lo, 1000).expect("ok")).expect("ok");
        let q_hi = split_conformal_quantile(&scores, Miscoverage::from_ratio(hi, 1000).expect("ok")).expect("ok");
        // smaller miscoverage -> larger (or equal) quantile
        prop_assert!(q_lo.to_f64() >= q_hi.to_f64());
    }

    #[test]
    fn quantile_is_the_rank_th_order_statistic(
        scores in prop::collection::vec(0.0f64..10.0, 1..100),
        num in 1u64..100,
    ) {
        let a = Miscoverage::from_ratio(num, 100).expect("ok");
        let mut sorted = scores.clone();
        sorted.sort_by(f64::total_cmp);
        // the rank from the exact rational oracle, not the crate's own
        let r = rational_rank(scores.len(), num * 10, 3);
        let expected = if r > scores.len() { Quantile::Infinite } else { Quantile::Finite(sorted[r - 1]) };
        prop_assert_eq!(split_conformal_quantile(&scores, a).expect("ok"), expected);
        // the quantile covers at least ceil((n+1)(1-a)) of the calibration scores
        if let Quantile::Finite(q) = expected {
            prop_assert!(scores.iter().filter(|&&x| x <= q).count() >= r);
        }
    }

    #[test]
    fn weighted_cp_with_equal_weights_is_split_cp(
        scores in prop::collection::vec(0.0f64..10.0, 1..300),
        num in 1u64..1000,
        w in 0.01f64..100.0,
    ) {
        let a = Miscoverage::from_ratio(num, 1000).expect("ok");
        let weights = vec![w; scores.len()];
        prop_assert_eq!(
            weighted_quantile(&scores, &weights, w, a).expect("ok"),
            split_conformal_quantile(&scores, a).expect("ok")
        );
    }

    #[test]
    fn weighted_cp_is_the_exact_weighted_quantile(
        cells in prop::collection::vec((0u32..40, 1u64..=20), 1..200),
        test_weight in 0u64..=20,
        num in 1u64..1000,
    ) {
        // integer scores (ties on purpose) and unequal integer weights: the oracle is exact,
        // the smallest score s with 1000 W(<= s) >= (1000 - num) (sum w + w_test), else +inf
        let scores: Vec<f64> = cells.iter().map(|&(x, _)| f64::from(x) / 4.0).collect();
        let weights: Vec<f64> = cells.iter().map(|&(_, w)| w as f64).collect();
        let total: u64 = cells.iter().map(|&(_, w)| w).sum::<u64>() + test_weight;
        let mut values: Vec<u32> = cells.iter().map(|&(x, _)| x).collect();
        values.sort_unstable();
        values.dedup();
        let want = values
            .iter()
            .find(|&&v| {
                let below: u64 = cells.iter().filter(|&&(x, _)| x <= v).map(|&(_, w)| w).sum();
                1000 * u128::from(below) >= u128::from(1000 - num) * u128::from(total)
            })
            .map_or(Quantile::Infinite, |&v| Quantile::Finite(f64::from(v) / 4.0));
        let a = Miscoverage::from_ratio(num, 1000).expect("ok");
        prop_assert_eq!(
            weighted_quantile(&scores, &weights, test_weight as f64, a).expect("ok"),
            want
        );
    }

    #[test]
    fn confidence_is_a_count_and_radius_is_its_inverse(
        rows in prop::collection::vec(prop::collection::vec(0.0f64..5.0, 3), 1..60),
        free in -1.0f64..6.0,
        tie in any::<Option<prop::sample::Index>>(),
        t in 0usize..6,
        level in 0.01f64..1.0,
    ) {
        let table = ScoreTable::from_rows(&rows).expect("valid");
        let cal = CalibratedScores::new(&table);
        let col = table.column(t.max(1));
        // half the time the clearance equals one of the scores: a score equal to the
        // clearance is covered (`<=`), which continuous draws never tried
        let d = tie.map_or(free, |i| col[i.index(col.len())]);
        let count = col.iter().filter(|&&x| x <= d).count();
        for form in [ConfidenceForm::FiniteSample, ConfidenceForm::Paper] {
            let c = cal.confidence(t, d, form);
            prop_assert_eq!(c, count as f64 / form.denominator(rows.len()) as f64);
            // d >= radius(level)  <=>  c(d) >= level
            let r = cal.radius(t, level, form);
            prop_assert_eq!(r.is_finite() && d >= r.to_f64(), c >= level, "d={} r={:?} c={} level={}", d, r, c, level);
        }
    }
}

#[test]
fn extreme_public_values_give_answers_not_overflows() {
    use cpnav_conformal::online::{Method, OnlineConformal, Tally};
    use cpnav_conformal::{ConfidenceForm, Miscoverage, min_count};
    // k + 1 past n = usize::MAX overflowed (a level above 1 is never reached)
    assert_eq!(min_count(2.0, usize::MAX, ConfidenceForm::Paper), None);
    assert_eq!(min_count(0.5, 9, ConfidenceForm::Paper), Some(5));
    // more infinite radii than issued (public fields) underflowed
    let t = Tally {
        issued: 0,
        infinite: 1,
        ..Tally::default()
    };
    assert_eq!(t.mean_radius(), None);
    // 10^6 levels x 2 horizons: every region is allocated up front
    let levels = vec![Miscoverage::new(0.1).unwrap(); 1_000_000];
    let e = OnlineConformal::new(Method::Split, &levels, 2, 1).unwrap_err();
    assert!(e.to_string().contains("MAX_REGIONS"), "{e}");
}
