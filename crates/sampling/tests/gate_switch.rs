//! The conformal layer switches from calibrated CP to ACP exactly when the block-permutation
//! test of the first batch of horizon-1 scores rejects (at level alpha_gate / 2, the first
//! share of the gate's alpha spending), and its radii follow the mode.

use cpnav_conformal::online::GateSettings;
use cpnav_conformal::{Miscoverage, ScoreTable};
use cpnav_exchangeability::BlockPermutationTest;
use cpnav_sampling::{AcpConfig, ConfidenceSchedule, ConformalLayer, CpMode};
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

fn layer(table: &ScoreTable, gate: GateSettings) -> ConformalLayer {
    let schedule = ConfidenceSchedule::new(0.9, 0.9, H as f64).expect("schedule");
    ConformalLayer::new(
        table,
        &schedule,
        H,
        Miscoverage::new(0.1).expect("a"),
        &AcpConfig::default(),
        Some(gate),
    )
    .expect("layer")
}

/// Feeds horizon-1 scores `scores[t]` (one obstacle predicted at the origin, observed at
/// `(r, 0)`); returns the step of the switch and the layer.
fn run(scores: &[f64], table: &ScoreTable, gate: GateSettings) -> (Option<i64>, ConformalLayer) {
    let mut l = layer(table, gate);
    let mut switched = None;
    for (t, &r) in scores.iter().enumerate() {
        let t = t as i64;
        let pred = vec![vec![[0.0, 0.0]; H]];
        let issued = l.issue(t, [50.0, 50.0], &pred).expect("issue");
        l.remember(t, pred, issued);
        let before = l.mode();
        l.observe(t + 1, &[[r, 0.0]]).expect("observe");
        if before == CpMode::Calibrated && l.mode() == CpMode::Adaptive {
            assert!(switched.is_none(), "switched twice");
            switched = Some(t + 1);
        }
    }
    (switched, l)
}

#[test]
fn switches_exactly_when_the_first_batch_test_rejects() {
    let table = calibration(200, 1);
    let (mut rejected, mut kept) = (0, 0);
    for case in 0..12u64 {
        let warmup = 10 + case as usize % 5;
        let gate = GateSettings {
            horizon: 1,
            window: warmup,
            level: 0.1,
            block: Some(2),
            permutations: 199,
            seed: 100 + case,
        };
        // half the streams come from the calibration law, half are shifted up
        let mut rng = ChaCha8Rng::seed_from_u64(1000 + case);
        let shift = if case % 2 == 0 {
            0.0
        } else {
            0.1 * case as f64
        };
        let scores: Vec<f64> = (0..warmup)
            .map(|_| rng.random_range(0.0..1.0) + shift)
            .collect();
        let (switched, l) = run(&scores, &table, gate);
        // the oracle: the first test uses seed + 1 at level alpha_gate / 2
        let oracle = BlockPermutationTest::new(2, 199, gate.seed + 1)
            .expect("test")
            .run(&table.column(1), &scores)
            .expect("run");
        let state = l.gate_state().expect("gate");
        assert_eq!(state.tests, 1);
        assert_eq!(state.last, Some((oracle.ks, oracle.p_value)));
        if oracle.reject(0.05) {
            rejected += 1;
            assert_eq!(switched, Some(warmup as i64), "case {case}");
        } else {
            kept += 1;
            assert_eq!(switched, None, "case {case}");
            assert_eq!(l.mode(), CpMode::Calibrated);
        }
    }
    assert!(rejected >= 3 && kept >= 3, "{rejected} / {kept}");
}

#[test]
fn radii_follow_the_mode_and_acp_learns_from_the_issued_radius() {
    let table = calibration(200, 2);
    let gate = GateSettings {
        horizon: 1,
        window: 5,
        level: 0.1,
        block: Some(1),
        permutations: 199,
        seed: 7,
    };
    let mut l = layer(&table, gate);
    let pred = vec![vec![[0.0, 0.0]; H]];
    let calibrated = l.issue(0, [9.0, 9.0], &pred).expect("issue");
    // the calibrated radius of horizon k is the 0.9 conformal quantile of column k
    let q = |k: usize| {
        cpnav_conformal::CalibratedScores::new(&table)
            .quantile(k, Miscoverage::new(0.1).expect("a"))
            .to_f64()
    };
    assert_eq!(calibrated, vec![q(1), q(2), q(3)]);
    l.remember(0, pred.clone(), calibrated);
    let (switched, l) = run(&[5.0; 8], &table, gate);
    assert_eq!(switched, Some(5));
    assert_eq!(l.mode(), CpMode::Adaptive);
    // every score so far missed: lambda grew above 1 on every horizon that got feedback
    let m = l.miscoverage();
    assert!(m.issued.realized[0].expect("scored") > 0.9);
    // confidence 0.9 is miscoverage 0.1 exactly (not 1 - 0.9 in floating point)
    assert_eq!(m.horizon_targets, vec![0.1; H]);
}
