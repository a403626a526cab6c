//! The paper's calibration-free ACP and Gibbs & Candes' ACI track the target miscoverage.
//!
//! Setup (fixed seeds): T = 20000 steps, step size kappa = 0.01 (ACP) and 0.005 (ACI),
//! target a = 0.1. Stationary stream: scores ~ |N(0, 1)|, base = 1. Change point: at t = T/2
//! the score scale jumps from 1 to 3 (a distribution shift that breaks exchangeability).
//! Theorem 2: |mean(e) - a| = O(kappa) + O(T^{-1/2}); we require it within 0.01.

use cpnav_conformal::{AdaptiveConformalInference, AdaptiveCp, Miscoverage, Quantile};
use rand::{SeedableRng, rngs::ChaCha8Rng};
use rand_distr::{Distribution, Normal};

const T: usize = 20_000;

fn stream(seed: u64, shift: bool) -> Vec<f64> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let normal = Normal::<f64>::new(0.0, 1.0).expect("sd");
    (0..T)
        .map(|t| {
            let scale = if shift && t >= T / 2 { 3.0 } else { 1.0 };
            scale * normal.sample(&mut rng).abs()
        })
        .collect()
}

fn acp_rate(scores: &[f64]) -> f64 {
    let mut acp = AdaptiveCp::new(Miscoverage::new(0.1).expect("ok"), 0.01).expect("ok");
    for &s in scores {
        acp.update(s, 1.0).expect("finite");
    }
    acp.realized_miscoverage()
}

fn aci_rate(scores: &[f64]) -> f64 {
    let mut aci = AdaptiveConformalInference::new(Miscoverage::new(0.1).expect("ok"), 0.005, &[])
        .expect("ok");
    for &s in scores {
        aci.update(s).expect("finite");
    }
    aci.realized_miscoverage()
}

#[test]
fn acp_tracks_target_on_a_stationary_stream() {
    for seed in 0..3 {
        let rate = acp_rate(&stream(seed, false));
        eprintln!("ACP stationary seed {seed}: realized {rate:.4} (target 0.1, kappa 0.01, T {T})");
        assert!((rate - 0.1).abs() <= 0.01, "seed {seed}: realized {rate}");
    }
}

#[test]
fn acp_tracks_target_through_a_change_point() {
    for seed in 10..13 {
        let rate = acp_rate(&stream(seed, true));
        eprintln!(
            "ACP change point seed {seed}: realized {rate:.4} (target 0.1, kappa 0.01, T {T})"
        );
        assert!((rate - 0.1).abs() <= 0.01, "seed {seed}: realized {rate}");
    }
}

#[test]
fn aci_tracks_target_on_both_streams() {
    for seed in 20..22 {
        for shift in [false, true] {
            let rate = aci_rate(&stream(seed, shift));
            eprintln!(
                "ACI seed {seed} shift {shift}: realized {rate:.4} (target 0.1, step 0.005, T {T})"
            );
            assert!(
                (rate - 0.1).abs() <= 0.01,
                "seed {seed} shift {shift}: realized {rate}"
            );
        }
    }
}

#[test]
fn a_fixed_calibrated_threshold_drifts_after_the_change_point() {
    // the calibrated 90% quantile of |N(0,1)| is ~1.645: after the shift it misses far more
    let scores = stream(30, true);
    let misses = scores.iter().filter(|&&s| s > 1.645).count() as f64 / T as f64;
    eprintln!("fixed calibrated threshold after the change point: realized {misses:.4}");
    assert!(misses > 0.3, "fixed threshold miscoverage {misses}");
}

#[test]
fn lambda_stays_clamped_and_bad_input_changes_nothing() {
    let a = Miscoverage::new(0.1).expect("ok");
    let mut acp = AdaptiveCp::with_bounds(a, 1.0, 1.0, 0.5, 2.0).expect("ok");
    for _ in 0..100 {
        acp.update(1e9, 1.0).expect("finite");
        assert!(acp.lambda() <= 2.0);
    }
    let before = (acp.lambda(), acp.steps());
    assert!(acp.update(f64::NAN, 1.0).is_err());
    assert!(acp.update(1.0, f64::INFINITY).is_err());
    assert_eq!(before, (acp.lambda(), acp.steps()));
    for bad in [
        (0.0, 1.0, 0.5, 2.0),
        (1.0, 3.0, 0.5, 2.0),
        (1.0, 1.0, 0.0, 2.0),
        (1.0, 1.0, 2.0, 1.0),
        (f64::NAN, 1.0, 0.5, 2.0),
    ] {
        assert!(
            AdaptiveCp::with_bounds(a, bad.0, bad.1, bad.2, bad.3).is_err(),
            "{bad:?}"
        );
    }
}

#[test]
fn aci_starts_at_the_exact_split_rank() {
    // 9 scores at a = 0.7: rank ceil(10 x 0.3) = 3, where the float product gives 4
    let history: Vec<f64> = (1..=9).map(f64::from).collect();
    let aci =
        AdaptiveConformalInference::new(Miscoverage::new(0.7).unwrap(), 0.05, &history).unwrap();
    assert_eq!(aci.threshold(), Quantile::Finite(3.0));
}

#[test]
fn aci_issues_the_working_level_s_order_statistic_at_every_step() {
    // the tolerance tests above are met by any threshold rule (Gibbs and Candes' bound,
    // (max(a_1, 1 - a_1) + g) / (g T), is below 0.01 here): this recomputes each threshold
    // from a sorted copy of the history, the level a_t by its update, the rank as the docs
    // give it (exact at the target, ceil((n + 1)(1 - a_t)) off it)
    let a = Miscoverage::new(0.1).expect("ok");
    let step = 0.05;
    let scores = &stream(40, true)[..3000];
    let mut aci = AdaptiveConformalInference::new(a, step, &[]).expect("ok");
    let (mut history, mut level, mut misses) = (Vec::<f64>::new(), 0.1_f64, 0usize);
    let mut finite = 0;
    for &s in scores {
        let n = history.len();
        let want = if level >= 1.0 {
            Quantile::Finite(f64::NEG_INFINITY)
        } else if level <= 0.0 {
            Quantile::Infinite
        } else {
            let rank = if level == 0.1 {
                // ceil((n + 1) 9 / 10) in integers
                ((n + 1) * 9).div_ceil(10)
            } else {
                ((n as f64 + 1.0) * (1.0 - level)).ceil() as usize
            };
            if rank > n {
                Quantile::Infinite
            } else {
                Quantile::Finite(history[rank - 1])
            }
        };
        assert_eq!(aci.threshold(), want, "step {n}, a_t {level}");
        finite += usize::from(want.is_finite());
        let miss = want.to_f64() < s;
        assert_eq!(aci.update(s).expect("finite"), miss, "step {n}");
        misses += usize::from(miss);
        level += step * (0.1 - if miss { 1.0 } else { 0.0 });
        assert_eq!(aci.working_miscoverage(), level, "step {n}");
        let at = history.partition_point(|&x| x < s);
        history.insert(at, s);
    }
    assert_eq!(
        aci.realized_miscoverage(),
        misses as f64 / scores.len() as f64
    );
    assert!(finite > 2000, "{finite} finite thresholds");
}

#[test]
fn acp_thresholds_are_lambda_times_a_changing_base() {
    // base 1 everywhere above would hide a base used wrongly (lambda / base, or ignored)
    let a = Miscoverage::new(0.1).expect("ok");
    let mut acp = AdaptiveCp::new(a, 0.05).expect("ok");
    let scores = stream(41, true);
    let mut lambda = 1.0_f64;
    for (t, &s) in scores.iter().take(2000).enumerate() {
        let base = 0.5 + (t % 7) as f64 * 0.25;
        assert_eq!(acp.threshold(base), lambda * base, "step {t}");
        let miss = s > lambda * base;
        assert_eq!(acp.update(s, base).expect("finite"), miss, "step {t}");
        let e: f64 = if miss { 1.0 } else { 0.0 };
        lambda = (lambda * (0.05 * (e - 0.1)).exp()).clamp(0.01, 100.0);
        assert_eq!(acp.lambda(), lambda, "step {t}");
    }
}
