//! The gate's state machine and input validation.

use cpnav_exchangeability::{
    BlockPermutationTest, ExchangeabilityError, ExchangeabilityGate, GateConfig, GateDecision,
    MAX_PERMUTATION_WORK, MAX_POOLED, Sample,
};

fn calibration() -> Vec<f64> {
    (0..60).map(|k| f64::from(k % 17) * 0.25).collect()
}

#[test]
fn undecided_until_warmup_then_fixed() {
    let config = GateConfig::new(5, 0.1, 2, 299, 9).expect("valid");
    let mut gate = ExchangeabilityGate::new(calibration(), config).expect("valid");
    assert_eq!(
        gate.decision(),
        &GateDecision::Undecided {
            collected: 0,
            needed: 5
        }
    );
    let batch = [0.5, 3.0, 1.25, 2.0, 0.75];
    for (k, &s) in batch[..4].iter().enumerate() {
        assert_eq!(
            gate.push(s).expect("finite"),
            &GateDecision::Undecided {
                collected: k + 1,
                needed: 5
            }
        );
        assert!(gate.uses_calibrated_cp());
    }
    let decided = gate.push(batch[4]).expect("finite").clone();
    // exactly the test on (calibration, batch) with the gate's settings
    let expected = BlockPermutationTest::new(2, 299, 9)
        .expect("valid")
        .run(&calibration(), &batch)
        .expect("valid");
    assert_eq!(decided.outcome(), Some(&expected));
    assert_eq!(expected.n_new, 5);
    assert_eq!(expected.n_calibration, 60);
    assert_eq!(
        decided,
        if expected.reject(0.1) {
            GateDecision::NotExchangeable(expected)
        } else {
            GateDecision::Exchangeable(expected)
        }
    );
    assert_eq!(gate.warmup_batch(), &batch);
    // later pushes, even wildly shifted ones, do not change the decision
    for s in [100.0, 200.0, 300.0, 400.0, 500.0, 600.0] {
        assert_eq!(gate.push(s).expect("finite"), &decided);
    }
    assert_eq!(gate.decision(), &decided);
    assert_eq!(gate.warmup_batch(), &batch);
    assert_eq!(gate.pushed(), 11);
}

#[test]
fn exchangeable_batch_keeps_calibrated_cp() {
    // the batch is a sub-multiset spread over the calibration range: D small, p large
    let config = GateConfig::new(6, 0.05, 1, 199, 1).expect("valid");
    let mut gate = ExchangeabilityGate::new(calibration(), config).expect("valid");
    for s in [0.0, 1.0, 2.0, 3.0, 0.5, 2.5] {
        gate.push(s).expect("finite");
    }
    let GateDecision::Exchangeable(outcome) = *gate.decision() else {
        panic!("expected exchangeable, got {:?}", gate.decision());
    };
    assert!(outcome.p_value >= 0.05);
    assert!(gate.uses_calibrated_cp());
}

#[test]
fn shifted_batch_switches_to_adaptive_cp() {
    let config = GateConfig::new(20, 0.05, 4, 499, 3).expect("valid");
    let mut gate = ExchangeabilityGate::new(calibration(), config).expect("valid");
    for k in 0..20 {
        gate.push(10.0 + f64::from(k)).expect("finite");
    }
    let GateDecision::NotExchangeable(outcome) = *gate.decision() else {
        panic!("expected a rejection, got {:?}", gate.decision());
    };
    assert_eq!(outcome.ks, 1.0);
    assert!(outcome.p_value < 0.05);
    assert!(!gate.uses_calibrated_cp());
    // and it stays that way
    gate.push(1.0).expect("finite");
    assert!(!gate.uses_calibrated_cp());
}

#[test]
fn non_finite_push_errors_and_changes_nothing() {
    let config = GateConfig::new(3, 0.1, 1, 99, 5).expect("valid");
    let mut gate = ExchangeabilityGate::new(calibration(), config).expect("valid");
    gate.push(1.0).expect("finite");
    for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        let err = gate.push(bad).unwrap_err();
        assert!(matches!(
            err,
            ExchangeabilityError::NonFiniteScore {
                sample: Sample::New,
                index: 1,
                ..
            }
        ));
        assert_eq!(
            gate.decision(),
            &GateDecision::Undecided {
                collected: 1,
                needed: 3
            }
        );
        assert_eq!(gate.warmup_batch(), &[1.0]);
        assert_eq!(gate.pushed(), 1);
    }
    // a NaN at what would be the W0-th score does not trigger the test either
    gate.push(2.0).expect("finite");
    assert!(gate.push(f64::NAN).is_err());
    assert!(!gate.decision().is_decided());
    assert!(gate.push(3.0).expect("finite").is_decided());
    // nor does one after the decision change it
    let decided = gate.decision().clone();
    assert!(gate.push(f64::NAN).is_err());
    assert_eq!(gate.decision(), &decided);
    assert_eq!(gate.pushed(), 3);
}

#[test]
fn warmup_of_one_decides_on_first_push() {
    let config = GateConfig::new(1, 0.5, 1, 9, 0).expect("valid");
    let mut gate = ExchangeabilityGate::new(vec![1.0, 2.0], config).expect("valid");
    assert!(gate.push(1.5).expect("finite").is_decided());
}

#[test]
fn invalid_configurations_are_errors() {
    use ExchangeabilityError as E;
    assert_eq!(GateConfig::new(0, 0.1, 1, 9, 0), Err(E::ZeroWarmup));
    assert_eq!(GateConfig::new(5, 0.1, 0, 9, 0), Err(E::ZeroBlock));
    assert_eq!(GateConfig::new(5, 0.1, 1, 0, 0), Err(E::ZeroPermutations));
    for level in [0.0, 1.0, -0.1, 1.5, f64::INFINITY] {
        assert_eq!(
            GateConfig::new(5, level, 1, 9, 0),
            Err(E::LevelOutOfRange(level))
        );
    }
    assert!(matches!(
        GateConfig::new(5, f64::NAN, 1, 9, 0),
        Err(E::LevelOutOfRange(l)) if l.is_nan()
    ));
    // a hand-built config is validated by the gate
    let bad = GateConfig {
        warmup: 5,
        level: 0.1,
        block: 0,
        permutations: 9,
        seed: 0,
    };
    assert_eq!(
        ExchangeabilityGate::new(calibration(), bad).unwrap_err(),
        E::ZeroBlock
    );
    let good = GateConfig::new(5, 0.1, 1, 9, 0).expect("valid");
    assert_eq!(
        ExchangeabilityGate::new(Vec::new(), good).unwrap_err(),
        E::EmptySample {
            sample: Sample::Calibration
        }
    );
    // (NaN != NaN, so match on the fields)
    assert!(matches!(
        ExchangeabilityGate::new(vec![0.0, 1.0, f64::NAN], good),
        Err(E::NonFiniteScore { sample: Sample::Calibration, index: 2, value }) if value.is_nan()
    ));
    assert_eq!(BlockPermutationTest::new(0, 9, 0), Err(E::ZeroBlock));
    assert_eq!(BlockPermutationTest::new(1, 0, 0), Err(E::ZeroPermutations));
    let hand_built = BlockPermutationTest {
        block: 0,
        permutations: 9,
        seed: 0,
    };
    assert_eq!(hand_built.run(&[1.0], &[2.0]), Err(E::ZeroBlock));
}

#[test]
fn decisions_serialize_with_a_state_tag() {
    let undecided = GateDecision::Undecided {
        collected: 2,
        needed: 5,
    };
    assert_eq!(
        serde_json::to_string(&undecided).unwrap(),
        r#"{"state":"undecided","collected":2,"needed":5}"#
    );
    let outcome = BlockPermutationTest::new(1, 9, 0)
        .unwrap()
        .run(&[1.0, 2.0], &[1.0, 2.0])
        .unwrap();
    assert_eq!(
        serde_json::to_string(&GateDecision::Exchangeable(outcome)).unwrap(),
        r#"{"state":"exchangeable","ks":0.0,"p_value":1.0,"n_calibration":2,"n_new":2}"#
    );
}

#[test]
fn a_huge_warmup_reserves_nothing_and_waits_for_its_scores() {
    // the count is the caller's choice: building the gate must not allocate it up front
    // (2^29 scores would be 4 GiB; one permutation keeps the test's work within its cap)
    let config = GateConfig::new(1 << 29, 0.05, 1, 1, 0).expect("valid");
    let mut gate = ExchangeabilityGate::new(calibration(), config).expect("gate");
    for k in 0..10 {
        gate.push(f64::from(k)).expect("push");
    }
    assert_eq!(
        *gate.decision(),
        GateDecision::Undecided {
            collected: 10,
            needed: 1 << 29
        }
    );
    // one whose test could never run (2^40 pooled scores) is refused
    let config = GateConfig::new(1 << 40, 0.05, 1, 1, 0).expect("valid");
    assert!(matches!(
        ExchangeabilityGate::new(calibration(), config),
        Err(ExchangeabilityError::TooManyScores { .. })
    ));
}

#[test]
fn a_gate_whose_decisive_test_would_be_refused_is_refused_when_built() {
    // 1e6 permutations x (2000 + 1000) pooled scores = 3e9 > MAX_PERMUTATION_WORK: before,
    // the 1000th push failed with TooMuchWork, and every one after it, undecided for good
    let config = GateConfig::new(1000, 0.05, 1, 1_000_000, 0).expect("valid settings");
    let err = ExchangeabilityGate::new(vec![0.5; 2000], config).expect_err("refused");
    assert!(
        matches!(
            err,
            ExchangeabilityError::TooMuchWork {
                permutations: 1_000_000,
                pooled: 3000,
                max: MAX_PERMUTATION_WORK
            }
        ),
        "{err}"
    );
    // a warm-up that would push the pooled size past MAX_POOLED
    let config = GateConfig::new(usize::MAX, 0.05, 1, 1, 0).expect("valid settings");
    let err = ExchangeabilityGate::new(vec![0.5; 2], config).expect_err("refused");
    assert!(
        matches!(
            err,
            ExchangeabilityError::TooManyScores {
                max: MAX_POOLED,
                ..
            }
        ),
        "{err}"
    );
    // at the cap (333,333 x 3000 = 999,999,000), it is built
    let config = GateConfig::new(1000, 0.05, 1, 333_333, 0).expect("valid settings");
    ExchangeabilityGate::new(vec![0.5; 2000], config).expect("within the cap");
}
