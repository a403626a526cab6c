//! The conformal state switches from calibrated CP to ACP exactly when the exchangeability
//! test on the warm-up batch rejects, and never otherwise.

use cpnav_conformal::{Miscoverage, ScoreTable};
use cpnav_exchangeability::GateConfig;
use cpnav_sampling::{AcpConfig, ConformalState, CpMode, GateStatus, exchangeability_gate};
use rand::rngs::ChaCha8Rng;
use rand::{RngExt, SeedableRng};

const H: usize = 3;

fn calibration(n: usize, seed: u64) -> ScoreTable {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let rows: Vec<[f64; H]> = (0..n)
        .map(|_| {
            let x: f64 = rng.random_range(0.0..1.0);
            [x, 2.0 * x, 3.0 * x]
        })
        .collect();
    ScoreTable::from_rows(&rows).expect("table")
}

/// Feeds horizon-1 scores `scores[t]` through the state; returns the step of the switch.
fn run(scores: &[f64], config: GateConfig, table: &ScoreTable) -> (Option<i64>, ConformalState) {
    let gate = exchangeability_gate(table.column(1), config).expect("gate");
    let mut state = ConformalState::new(
        table,
        H,
        Miscoverage::new(0.1).expect("a"),
        &AcpConfig::default(),
        Some((gate, 1)),
    )
    .expect("state");
    let mut switched = None;
    for (t, &r) in scores.iter().enumerate() {
        let t = t as i64;
        state
            .record_predictions(t, vec![vec![[0.0, 0.0]; H]])
            .expect("record");
        let before = state.mode();
        state.observe(t + 1, &[[r, 0.0]]).expect("observe");
        if before == CpMode::Calibrated && state.mode() == CpMode::Adaptive {
            assert!(switched.is_none(), "switched twice");
            switched = Some(t + 1);
        }
    }
    (switched, state)
}

#[test]
fn switches_exactly_when_the_permutation_test_rejects() {
    let table = calibration(200, 1);
    let mut rejected_cases = 0;
    let mut kept_cases = 0;
    for case in 0..12u64 {
        let warmup = 10 + case as usize % 5;
        let config = GateConfig::new(warmup, 0.05, 2, 199, 100 + case).expect("config");
        // half the streams come from the calibration law, half are shifted up by `case / 10`
        let mut rng = ChaCha8Rng::seed_from_u64(1000 + case);
        let shift = if case % 2 == 0 {
            0.0
        } else {
            0.1 * case as f64
        };
        let scores: Vec<f64> = (0..40)
            .map(|_| rng.random_range(0.0..1.0) + shift)
            .collect();
        let (switched, state) = run(&scores, config, &table);
        let oracle = config
            .test()
            .run(&table.column(1), &scores[..warmup])
            .expect("test");
        if oracle.reject(0.05) {
            rejected_cases += 1;
            // the warm-up batch is complete at the observation of step `warmup`
            assert_eq!(switched, Some(warmup as i64), "case {case}");
            assert!(matches!(
                state.gate_status(),
                Some(GateStatus::NotExchangeable { .. })
            ));
        } else {
            kept_cases += 1;
            assert_eq!(switched, None, "case {case}");
            assert_eq!(state.mode(), CpMode::Calibrated);
        }
        match state.gate_status() {
            Some(
                GateStatus::NotExchangeable { ks, p_value }
                | GateStatus::Exchangeable { ks, p_value },
            ) => {
                assert_eq!(ks, oracle.ks);
                assert_eq!(p_value, oracle.p_value);
            }
            other => panic!("gate undecided after 40 scores: {other:?}"),
        }
        assert_eq!(state.gate_decided_at(), Some(warmup as i64));
    }
    assert!(
        rejected_cases >= 3 && kept_cases >= 3,
        "{rejected_cases} / {kept_cases}"
    );
}

#[test]
fn radii_follow_the_mode() {
    let table = calibration(200, 2);
    let config = GateConfig::new(5, 0.05, 1, 199, 7).expect("config");
    let (switched, state) = run(&[5.0; 8], config, &table);
    assert_eq!(switched, Some(5));
    // after the switch the radius is the ACP threshold, not the calibrated quantile
    assert_eq!(state.radius(2, 0.9), state.acp_radius(2, 0.9));
    assert_ne!(state.radius(2, 0.9), state.calibrated_radius(2, 0.9));
    assert_eq!(state.radius(0, 0.9), 0.0);
}
