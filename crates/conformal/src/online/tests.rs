use super::*;
use proptest::prelude::*;

fn a(x: f64) -> Miscoverage {
    Miscoverage::new(x).unwrap()
}

/// An independent oracle of ACI under delay: at every issue time, first apply (in arrival
/// order) every feedback whose arrival is <= now, then take the quantile.
fn aci_oracle(
    target: f64,
    step: f64,
    calibration: &[f64],
    scores: &[f64],
    delay: i64,
    h: usize,
) -> Vec<f64> {
    let mut working = target;
    let mut known: Vec<f64> = calibration.to_vec();
    let mut radii = Vec::new();
    let mut applied = 0usize;
    for t in 0..scores.len() {
        // sample i's score arrives at i + h * delay
        while applied < t && (applied as i64) + (h as i64) * delay <= t as i64 {
            let err = if scores[applied] > radii[applied] {
                1.0
            } else {
                0.0
            };
            working += step * (target - err);
            known.push(scores[applied]);
            applied += 1;
        }
        known.sort_by(f64::total_cmp);
        let r = if working <= 0.0 {
            f64::INFINITY
        } else if working >= 1.0 {
            0.0
        } else {
            let m = known.len() as f64;
            let rank = ((m + 1.0) * (1.0 - working)).ceil() as usize;
            known
                .get(rank.wrapping_sub(1))
                .copied()
                .unwrap_or(f64::INFINITY)
        };
        radii.push(r);
    }
    radii
}

proptest! {
    #[test]
    fn delayed_feedback_matches_an_independent_oracle_and_never_arrives_early(
        scores in proptest::collection::vec(0.0..5.0f64, 5..80),
        calibration in proptest::collection::vec(0.0..5.0f64, 0..20),
        h in 1usize..5,
        delay in 1i64..4,
        step in 0.01..0.5f64,
    ) {
        let mut oc = OnlineConformal::new(Method::Aci { step }, &[a(0.2)], 4, delay).unwrap();
        oc.calibrate(h, &calibration).unwrap();
        // every score recorded up front: the bank must hold each until its arrival
        let mut got = Vec::new();
        for (t, _) in scores.iter().enumerate() {
            let t = t as i64;
            oc.advance(t).unwrap();
            // scored so far at horizon h = predictions with arrival <= t
            let expected = scores.len().min(
                (0..t).filter(|i| i + h as i64 * delay <= t).count(),
            );
            prop_assert_eq!(oc.tallies()[0][h - 1].scored, expected);
            let issued = oc.issue(t).unwrap();
            got.push(issued.radii[0][h - 1]);
            // the score of this prediction exists only at t + h * delay: recorded now, held
            oc.record(t, h, scores[t as usize]).unwrap();
        }
        let want = aci_oracle(0.2, step, &calibration, &scores, delay, h);
        prop_assert_eq!(got.len(), want.len());
        for (x, y) in got.iter().zip(&want) {
            prop_assert!(x == y, "{:?} vs {:?}", got, want);
        }
    }

    #[test]
    fn acp_time_average_obeys_its_identity_and_bound(
        scores in proptest::collection::vec(0.0..3.0f64, 1..300),
        step in 0.01..0.3f64,
        target in 0.05..0.5f64,
    ) {
        let settings = AcpSettings { step, lambda0: 1.0, lambda_min: 1e-3, lambda_max: 1e3, base: AcpBase::External };
        let t = (target * 100.0).round() / 100.0;
        let mut r = AcpRegion::new(a(t), settings).unwrap();
        for &s in &scores {
            let issued = r.radius_with(1.0);
            r.update(s, issued).unwrap();
        }
        let lhs = r.realized_miscoverage() - t;
        prop_assert!((lhs - r.identity_rhs()).abs() < 1e-9, "{} vs {}", lhs, r.identity_rhs());
        // the bounds (1e-3, 1e3) are 6.9 in log from lambda_1 = 1: fewer than 6.9 / step
        // updates cannot reach them, and then the bound holds
        if scores.len() as f64 * step * 0.95 < 1e3f64.ln() {
            prop_assert!(r.clipped() == 0.0, "{}", r.clipped());
        }
        if r.clipped() == 0.0 {
            prop_assert!(lhs.abs() <= r.miscoverage_bound(scores.len()) + 1e-12);
        }
    }

    #[test]
    fn aci_time_average_obeys_the_gibbs_candes_bound(
        scores in proptest::collection::vec(0.0..3.0f64, 1..300),
        step in 0.005..0.5f64,
    ) {
        let mut oc = OnlineConformal::new(Method::Aci { step }, &[a(0.1)], 1, 1).unwrap();
        for (t, &s) in scores.iter().enumerate() {
            oc.advance(t as i64).unwrap();
            oc.issue(t as i64).unwrap();
            // no delay beyond one step: recorded as arriving at t + 1
            oc.record(t as i64, 1, s).unwrap();
        }
        oc.advance(scores.len() as i64).unwrap();
        let tally = &oc.tallies()[0][0];
        let t = tally.scored as f64;
        let bound = (0.9f64.max(0.1) + step) / (step * t);
        prop_assert!((tally.realized().unwrap() - 0.1).abs() <= bound + 1e-12);
    }
}

#[test]
fn split_is_the_exact_conformal_quantile_of_the_calibration() {
    let mut oc = OnlineConformal::new(Method::Split, &[a(0.2), a(0.5)], 2, 10).unwrap();
    let cal: Vec<f64> = (1..=9).map(f64::from).collect();
    oc.calibrate(1, &cal).unwrap();
    // n = 9: rank ceil(10 * 0.8) = 8 and ceil(10 * 0.5) = 5
    let issued = oc.issue(0).unwrap();
    assert_eq!(issued.radii[0][0], 8.0);
    assert_eq!(issued.radii[1][0], 5.0);
    assert_eq!(issued.radii[0][1], f64::INFINITY); // horizon 2 has no calibration yet
    // feedback does not move split
    oc.record(0, 1, 100.0).unwrap();
    oc.advance(10).unwrap();
    assert_eq!(oc.tallies()[0][0].misses, 1);
    assert_eq!(oc.issue(10).unwrap().radii[0][0], 8.0);
}

#[test]
fn warmup_scores_only_calibrate_when_they_arrive() {
    let mut oc = OnlineConformal::new(Method::Split, &[a(0.5)], 1, 10).unwrap();
    // warm-up predictions at 0 and 10 (never issued), scores arrive at 10 and 20
    oc.record(0, 1, 1.0).unwrap();
    oc.record(10, 1, 3.0).unwrap();
    oc.advance(10).unwrap();
    // one known score: rank ceil(2 * 0.5) = 1
    assert_eq!(oc.issue(15).unwrap().radii[0][0], 1.0);
    oc.advance(20).unwrap();
    // two: rank ceil(3 * 0.5) = 2
    assert_eq!(oc.issue(25).unwrap().radii[0][0], 3.0);
    assert_eq!(oc.tallies()[0][0].scored, 0);
}

#[test]
fn order_errors_are_refused() {
    let mut oc = OnlineConformal::new(Method::Split, &[a(0.1)], 2, 1).unwrap();
    oc.advance(5).unwrap();
    assert!(oc.advance(4).is_err());
    assert!(oc.issue(4).is_err());
    oc.issue(5).unwrap();
    assert!(oc.issue(5).is_err());
    assert!(oc.record(5, 3, 1.0).is_err());
    assert!(oc.record(5, 1, f64::NAN).is_err());
    assert!(oc.record(5, 1, -1.0).is_err());
    assert!(OnlineConformal::new(Method::Aci { step: 0.0 }, &[a(0.1)], 2, 1).is_err());
    assert!(OnlineConformal::new(Method::Split, &[], 2, 1).is_err());
    assert!(OnlineConformal::new(Method::Split, &[a(0.1)], 0, 1).is_err());
    let ext = AcpSettings {
        base: AcpBase::External,
        ..AcpSettings::default()
    };
    let mut oc = OnlineConformal::new(Method::Acp(ext), &[a(0.1)], 1, 1).unwrap();
    assert!(oc.issue(0).is_err(), "an external base must be set first");
    oc.set_base(0, 1, 2.0).unwrap();
    assert_eq!(oc.issue(0).unwrap().radii[0][0], 2.0);
}

#[test]
fn a_repeated_or_premature_score_is_refused_not_counted_twice() {
    // K = 2, delay 1: the prediction of t = 0 is issued, its horizon-1 score arrives at 1
    let mut oc = OnlineConformal::new(Method::Aci { step: 0.1 }, &[a(0.5)], 2, 1).unwrap();
    oc.calibrate(1, &[1.0, 2.0, 3.0]).unwrap();
    oc.calibrate(2, &[1.0, 2.0, 3.0]).unwrap();
    oc.advance(0).unwrap();
    oc.issue(0).unwrap();
    oc.advance(1).unwrap();
    oc.record(0, 1, 5.0).unwrap();
    assert_eq!(oc.tallies()[0][0].scored, 1);
    // the same horizon again while the prediction is open: refused when delivered
    let e = oc.record(0, 1, 5.0).unwrap_err().to_string();
    assert!(e.contains("delivered already"), "{e}");
    assert_eq!(oc.tallies()[0][0].scored, 1);
    // horizon 2 closes it; any later score of it is a repeat, not calibration
    oc.advance(2).unwrap();
    oc.record(0, 2, 1.0).unwrap();
    assert_eq!(oc.tallies()[0][1].scored, 1);
    let e = oc.record(0, 2, 1.0).unwrap_err().to_string();
    assert!(e.contains("a repeat"), "{e}");
    // a prediction after the clock does not exist yet
    let e = oc.record(7, 1, 1.0).unwrap_err().to_string();
    assert!(e.contains("not made yet"), "{e}");
}

/// A deterministic pseudo-random stream in [0, 1).
fn lcg(seed: u64, n: usize) -> Vec<f64> {
    let mut x = seed
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    (0..n)
        .map(|_| {
            x = x
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (x >> 11) as f64 / (1u64 << 53) as f64
        })
        .collect()
}

fn run(method: Method, cal: &[f64], stream: &[f64]) -> OnlineConformal {
    let mut oc = OnlineConformal::new(method, &[a(0.1)], 1, 1).unwrap();
    oc.calibrate(1, cal).unwrap();
    for (t, &s) in stream.iter().enumerate() {
        let t = t as i64;
        oc.advance(t).unwrap();
        oc.issue(t).unwrap();
        oc.record(t, 1, s).unwrap();
    }
    oc.advance(stream.len() as i64).unwrap();
    oc
}

#[test]
fn gate_switches_on_a_shift_and_acp_then_tracks_the_target() {
    let cal: Vec<f64> = lcg(1, 300);
    // after the shift the scores are three times larger: split's 0.9 quantile covers ~30%
    let shifted: Vec<f64> = lcg(2, 2000).iter().map(|x| 3.0 * x).collect();
    let gate = GateSettings {
        window: 50,
        level: 0.05,
        block: Some(1),
        permutations: 199,
        seed: 3,
        horizon: 1,
    };
    let oc = run(
        Method::Gate {
            gate,
            acp: AcpSettings::default(),
        },
        &cal,
        &shifted,
    );
    let st = oc.gate_state().unwrap();
    assert_eq!(
        st.switched_at,
        Some(50),
        "first batch of 50 known scores rejects"
    );
    assert!(oc.adaptive());
    let realized = oc.tallies()[0][0].realized().unwrap();
    assert!((realized - 0.1).abs() < 0.04, "{realized}");
    let split = run(Method::Split, &cal, &shifted);
    assert!(split.tallies()[0][0].realized().unwrap() > 0.6);
}

#[test]
fn gate_rarely_switches_on_exchangeable_scores() {
    // level 0.1 spent over batches: the chance of ever switching is <= 0.1
    let mut switched = 0;
    let runs = 60;
    for seed in 0..runs {
        let all = lcg(100 + seed, 700);
        let gate = GateSettings {
            window: 100,
            level: 0.1,
            block: None,
            permutations: 199,
            seed,
            horizon: 1,
        };
        let oc = run(
            Method::Gate {
                gate,
                acp: AcpSettings::default(),
            },
            &all[..200],
            &all[200..],
        );
        switched += usize::from(oc.gate_state().unwrap().switched_at.is_some());
    }
    // binomial(60, 0.1): mean 6, P(X > 14) < 0.001
    assert!(switched <= 14, "{switched} of {runs} switched");
}

#[test]
fn acp_and_pid_track_the_target_on_a_drifting_stream() {
    // scores whose scale doubles halfway: split under-covers after the drift
    let raw = lcg(7, 4000);
    let stream: Vec<f64> = raw
        .iter()
        .enumerate()
        .map(|(t, x)| if t < 2000 { *x } else { 2.0 * x })
        .collect();
    let cal = lcg(8, 200);
    for method in [
        Method::Acp(AcpSettings::default()),
        Method::Pid(PidSettings::default()),
        Method::Aci { step: 0.05 },
    ] {
        let oc = run(method, &cal, &stream);
        let r = oc.tallies()[0][0].realized().unwrap();
        assert!((r - 0.1).abs() < 0.02, "{}: {r}", method.name());
    }
    let split = run(Method::Split, &cal, &stream);
    assert!(split.tallies()[0][0].realized().unwrap() > 0.25);
}

#[test]
fn a_warm_up_too_short_for_a_finite_quantile_is_refused_for_the_methods_that_rest_on_it() {
    let times: Vec<i64> = (0..100).collect();
    let rows: Vec<Vec<f64>> = lcg(3, 100).into_iter().map(|x| vec![x]).collect();
    let a = Miscoverage::new(0.1).expect("a");
    assert_eq!(a.min_samples(), 9);
    let running = AcpSettings {
        base: AcpBase::Running,
        ..AcpSettings::default()
    };
    for method in [
        Method::Split,
        Method::Pid(PidSettings::default()),
        Method::Acp(AcpSettings::default()),
        Method::Gate {
            gate: GateSettings::default(),
            acp: AcpSettings::default(),
        },
    ] {
        match replay(&times, &rows, 8, method, a, 1) {
            Err(ConformalError::WarmupTooShort {
                warmup: 8,
                needed: 9,
                ..
            }) => {}
            other => panic!("{}: {other:?}", method.name()),
        }
    }
    // with 9 the split quantile is finite from the first scored sample on
    let split = replay(&times, &rows, 9, Method::Split, a, 1).expect("9 is enough");
    assert_eq!(split.infinite, vec![0]);
    // ACI and ACP on a running base need no calibration
    for method in [Method::Aci { step: 0.05 }, Method::Acp(running)] {
        assert!(
            replay(&times, &rows, 0, method, a, 1).is_ok(),
            "{}",
            method.name()
        );
    }
}

#[test]
fn a_count_of_horizons_beyond_the_cap_is_an_error_not_an_allocation() {
    for horizons in [MAX_HORIZONS + 1, 1 << 40, usize::MAX] {
        let e = OnlineConformal::new(Method::Split, &[a(0.1)], horizons, 1).expect_err("too many");
        assert!(e.to_string().contains("horizons"), "{e}");
        let row = vec![a(0.1); MAX_HORIZONS + 1];
        assert!(OnlineConformal::per_horizon(Method::Split, &row, 1).is_err());
    }
    assert!(OnlineConformal::new(Method::Split, &[a(0.1)], MAX_HORIZONS, 1).is_ok());
}

#[test]
fn the_hindsight_radius_uses_the_exact_rank() {
    // 10 scored samples 1..=10 after a warm-up of 5; at a = 0.7 the rank is
    // ceil(10 * 0.3) = 3 exactly, where the float product 10 * (1 - 0.7) gives 4
    let times: Vec<i64> = (0..15).collect();
    let rows: Vec<Vec<f64>> = (0..15)
        .map(|j| vec![if j < 5 { 0.5 } else { (j - 4) as f64 }])
        .collect();
    let r = replay(&times, &rows, 5, Method::Aci { step: 0.05 }, a(0.7), 1).unwrap();
    assert_eq!(r.hindsight_radius, vec![3.0]);
    let r = replay(&times, &rows, 5, Method::Aci { step: 0.05 }, a(0.1), 1).unwrap();
    assert_eq!(r.hindsight_radius, vec![9.0]);
}

fn auto_gate(window: usize, permutations: usize) -> Method {
    Method::Gate {
        gate: GateSettings {
            window,
            level: 0.05,
            block: None,
            permutations,
            seed: 3,
            horizon: 1,
        },
        acp: AcpSettings::default(),
    }
}

#[test]
fn a_score_the_gate_cannot_take_yet_changes_nothing_and_is_kept() {
    // three reference scores are too few for the automatic block length (8): the score that
    // completes the first batch of 5 is refused; it counted, closed its prediction and moved
    // the test count before, and a second try was "a repeat"
    let mut oc = OnlineConformal::new(auto_gate(5, 99), &[a(0.1)], 1, 1).unwrap();
    oc.calibrate(1, &[0.1, 0.2, 0.3]).unwrap();
    oc.advance(0).unwrap();
    for t in 0..5 {
        oc.issue(t).unwrap();
        oc.advance(t + 1).unwrap();
        if t < 4 {
            oc.record(t, 1, 0.5).unwrap();
        }
    }
    let before = (oc.tallies()[0][0].clone(), oc.gate_state());
    let e = oc.record(4, 1, 0.5).unwrap_err();
    assert!(
        matches!(&e, ConformalError::Gate(m) if m.contains("calibrate with more scores")),
        "{e}"
    );
    assert_eq!((oc.tallies()[0][0].clone(), oc.gate_state()), before);
    // the same score again is refused for the same reason, not as a repeat
    let again = oc.record(4, 1, 0.5).unwrap_err();
    assert_eq!(again.to_string(), e.to_string());
    // with enough reference scores it is taken, and the gate tests its first batch
    oc.calibrate(1, &[0.15, 0.25, 0.35, 0.12, 0.22]).unwrap();
    oc.record(4, 1, 0.5).unwrap();
    let t = &oc.tallies()[0][0];
    assert_eq!((t.scored, before.0.scored + 1), (5, 5));
    assert_eq!(oc.gate_state().unwrap().tests, 1);
}

#[test]
fn a_kept_score_waits_for_the_next_delivery_after_a_refused_advance() {
    // with a delay the refusal comes from advance: the clock moves, the score is kept
    let mut oc = OnlineConformal::new(auto_gate(2, 99), &[a(0.1)], 1, 1).unwrap();
    oc.calibrate(1, &[0.1, 0.2]).unwrap();
    oc.advance(0).unwrap();
    oc.issue(0).unwrap();
    oc.record(0, 1, 0.5).unwrap();
    oc.advance(1).unwrap();
    oc.issue(1).unwrap();
    oc.record(1, 1, 0.5).unwrap();
    assert!(matches!(oc.advance(2), Err(ConformalError::Gate(_))));
    assert_eq!(oc.tallies()[0][0].scored, 1);
    assert!(matches!(oc.advance(3), Err(ConformalError::Gate(_))));
    oc.calibrate(1, &[0.3; 6]).unwrap();
    assert_eq!(oc.advance(3).unwrap(), 1);
    assert_eq!(oc.tallies()[0][0].scored, 2);
    assert_eq!(oc.gate_state().unwrap().tests, 1);
}

#[test]
fn the_gate_reference_stops_where_a_test_would_pass_the_work_cap() {
    // 10^6 permutations and batches of 100: a test may pool 1000 scores, so the reference
    // keeps the first 900 of 2000 (a test of all of them was refused in mid-stream)
    let method = auto_gate(100, 1_000_000);
    let mut oc = OnlineConformal::new(method, &[a(0.1)], 1, 1).unwrap();
    oc.calibrate(1, &lcg(5, 2000)).unwrap();
    oc.advance(0).unwrap();
    for t in 0..100 {
        oc.issue(t).unwrap();
        oc.advance(t + 1).unwrap();
        oc.record(t, 1, 0.5).unwrap();
    }
    assert_eq!(oc.gate_state().unwrap().tests, 1);
    // one reference score with a batch is already too much work: refused when built
    let e = OnlineConformal::new(auto_gate(1000, 1_000_000), &[a(0.1)], 1, 1).unwrap_err();
    assert!(e.to_string().contains("gate.permutations"), "{e}");
}
