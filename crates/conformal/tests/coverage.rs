//! Statistical coverage of split CP on synthetic exchangeable data (fixed seeds).
//!
//! Split CP guarantees `1 - a <= P(R_test <= C) <= 1 - a + 1/(n+1)` for continuous scores. Over
//! `reps` independent repetitions, each with its own calibration set and `m` test scores, the
//! average empirical coverage must lie within that band widened by a binomial tolerance: the
//! per-repetition coverage has standard deviation at most `sqrt(p(1-p)/m + Var(coverage | cal))`;
//! we use 4 standard errors of the mean over repetitions, estimated from the repetitions.
//! The short version runs always; `--features long-tests` runs many more repetitions.

use cpnav_conformal::{CalibratedScores, Miscoverage, ScoreTable};
use rand::{SeedableRng, rngs::ChaCha8Rng};
use rand_distr::{Distribution, Exp, LogNormal};

fn coverage_run<D: Distribution<f64>>(
    dist: &D,
    n: usize,
    m: usize,
    reps: usize,
    a: Miscoverage,
    seed: u64,
) -> (f64, f64) {
    let mut covs = Vec::with_capacity(reps);
    for rep in 0..reps {
        // one stream per repetition, derived from (seed, rep)
        let mut rng =
            ChaCha8Rng::seed_from_u64(seed.wrapping_mul(1_000_003).wrapping_add(rep as u64));
        let rows: Vec<[f64; 2]> = (0..n)
            .map(|_| [dist.sample(&mut rng), 2.0 * dist.sample(&mut rng)])
            .collect();
        let cal = CalibratedScores::new(&ScoreTable::from_rows(&rows).expect("valid"));
        let q = cal.quantiles(a);
        let mut covered = 0usize;
        for _ in 0..m {
            let test = [dist.sample(&mut rng), 2.0 * dist.sample(&mut rng)];
            covered += usize::from(q[0].covers(test[0]));
            covered += usize::from(q[1].covers(test[1]));
        }
        covs.push(covered as f64 / (2 * m) as f64);
    }
    let mean = covs.iter().sum::<f64>() / reps as f64;
    let var = covs.iter().map(|c| (c - mean).powi(2)).sum::<f64>() / (reps as f64 - 1.0);
    (mean, (var / reps as f64).sqrt())
}

/// `k / (n + 1)` with `k = ceil((n + 1)(1 - a))` for the decimal `a_text`, in integers (not
/// the crate's rank): the exact expected coverage of split CP on continuous scores.
fn exact_coverage(n: usize, a_text: &str) -> f64 {
    let decimals = a_text.split_once('.').map_or(0, |(_, f)| f.len()) as u32;
    let den = 10usize.pow(decimals);
    let num: usize = a_text.replace('.', "").parse().expect("a decimal");
    let k = ((n + 1) * (den - num)).div_ceil(den);
    k.min(n + 1) as f64 / (n as f64 + 1.0)
}

fn check_band(n: usize, m: usize, reps: usize, a_text: &str, seed: u64) {
    let a: Miscoverage = a_text.parse().expect("valid");
    let lower = 1.0 - a.value();
    let upper = 1.0 - a.value() + 1.0 / (n as f64 + 1.0);
    let exact = exact_coverage(n, a_text);
    for (name, mean, se) in [
        (
            "exp",
            coverage_run(&Exp::new(1.0).expect("rate"), n, m, reps, a, seed),
        ),
        (
            "lognormal",
            coverage_run(
                &LogNormal::new(0.0, 1.0).expect("sd"),
                n,
                m,
                reps,
                a,
                seed + 1,
            ),
        ),
    ]
    .map(|(name, (mean, se))| (name, mean, se))
    {
        let tol = 4.0 * se;
        assert!(
            mean >= lower - tol && mean <= upper + tol,
            "{name}: n={n} a={a_text}: mean coverage {mean:.4} outside [{lower:.4} - {tol:.4}, {upper:.4} + {tol:.4}]"
        );
        // and the exact value inside the theorem's band: a rank off by one moves it by
        // 1 / (n + 1), several sd at these sizes but n = 500
        assert!(
            (mean - exact).abs() <= tol,
            "{name}: n={n} a={a_text}: mean coverage {mean:.4}, exactly k/(n+1) = {exact:.4} +- {tol:.4}"
        );
    }
}

#[test]
fn split_cp_coverage_short() {
    check_band(19, 50, 400, "0.05", 1);
    check_band(99, 50, 300, "0.1", 2);
    check_band(500, 50, 100, "0.2", 3);
}

#[cfg(feature = "long-tests")]
#[test]
fn split_cp_coverage_long() {
    for (i, (n, a)) in [
        (19, "0.05"),
        (49, "0.02"),
        (99, "0.1"),
        (199, "0.05"),
        (999, "0.01"),
    ]
    .into_iter()
    .enumerate()
    {
        check_band(n, 200, 3000, a, 100 + i as u64);
    }
}
