//! Closed-loop smoke test on the shipped paper scenario (smaller budget), with a fixed seed.

use cpnav_sampling::{
    ConstantVelocity, CpMode, PlanStatus, PlannerKind, RunOptions, load_scenario, run_closed_loop,
};
use std::path::Path;

fn scenario() -> cpnav_sampling::Scenario {
    let path =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../datasets/scenarios/acp-rrt-paper.toml");
    let mut s = load_scenario(&path).expect("paper scenario");
    s.planner.iterations = 400;
    s.max_steps = 100;
    s
}

#[test]
fn acp_rrt_closed_loop_smoke() {
    let s = scenario();
    let options = RunOptions {
        timings: false,
        ..RunOptions::default()
    };
    let r = run_closed_loop(&s, PlannerKind::AcpRrt, 3, &ConstantVelocity, options).expect("run");
    assert!(r.reached, "did not reach the goal in {} steps", r.steps);
    assert_eq!(r.log.len(), r.steps);
    assert_eq!(r.next_step_confidence.len(), r.steps);
    assert!(r.replan_time.is_none());
    // the shifted obstacles make the gate reject at the end of its warm-up
    let warmup = s.gate.expect("gate").warmup as i64;
    assert_eq!(r.gate.switched_at, Some(warmup));
    for st in &r.log {
        assert_eq!(st.mode == CpMode::Adaptive, st.t >= warmup, "step {}", st.t);
        // a regular plan keeps the next step at the confidence c(0) the schedule demands
        if st.plan != PlanStatus::NoMotion && st.inflation_scale == 1.0 {
            assert!(
                st.next_step_confidence >= s.schedule.start - 1e-12,
                "step {}: next-step confidence {}",
                st.t,
                st.next_step_confidence
            );
        }
    }
    assert!(r.miscoverage.samples[0] >= r.steps - 1);
}

#[test]
fn same_seed_same_report() {
    let s = scenario();
    let options = RunOptions {
        timings: false,
        ..RunOptions::default()
    };
    for kind in [PlannerKind::AcpRrt, PlannerKind::Rrt] {
        let a = run_closed_loop(&s, kind, 11, &ConstantVelocity, options).expect("run");
        let b = run_closed_loop(&s, kind, 11, &ConstantVelocity, options).expect("run");
        assert_eq!(
            serde_json::to_string(&a).expect("json"),
            serde_json::to_string(&b).expect("json")
        );
        let c = run_closed_loop(&s, kind, 12, &ConstantVelocity, options).expect("run");
        assert_ne!(a.log, c.log, "different seeds should differ");
    }
}

#[test]
fn baseline_uses_no_gate_and_no_inflation() {
    let s = scenario();
    let r = run_closed_loop(
        &s,
        PlannerKind::Rrt,
        3,
        &ConstantVelocity,
        RunOptions {
            timings: false,
            ..RunOptions::default()
        },
    )
    .expect("run");
    assert_eq!(r.gate.switched_at, None);
    assert!(r.log.iter().all(|st| st.mode == CpMode::Calibrated));
}
