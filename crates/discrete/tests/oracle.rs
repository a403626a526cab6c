//! Property tests against an independent brute-force space-time Dijkstra (`common::Spec`):
//! st-astar's cost is the optimum for every gamma (and its tie-break the lexicographic
//! optimum), cp-sipp's arrival is the earliest, both return legal admissible plans, and they
//! agree with the oracle on when no plan exists; `"auto"` picks the highest feasible level.

mod common;

use common::Spec;
use cpnav_discrete::{ConfidenceField, FieldMode, Interval, Planner, plan, plan_with};
use proptest::prelude::*;

fn point(w: usize, h: usize) -> impl Strategy<Value = [f64; 2]> {
    (-1.5..(w as f64 + 0.5), -1.5..(h as f64 + 0.5)).prop_map(|(x, y)| [x, y])
}

fn obstacle(w: usize, h: usize) -> impl Strategy<Value = (f64, Vec<[f64; 2]>)> {
    (0.0..1.2f64, prop::collection::vec(point(w, h), 1..8))
}

prop_compose! {
    fn spec(max_side: usize, max_obstacles: usize, max_horizon: usize)(w in 2usize..max_side, h in 2usize..max_side)
        (blocked in prop::collection::vec(prop::collection::vec(prop::bool::weighted(0.2), w), h),
         start in (0..w, 0..h), goal in (0..w, 0..h),
         eight in any::<bool>(), robot in prop::sample::select(vec![0.0, 0.2, 0.5]),
         horizon in 0usize..max_horizon,
         k in 1usize..4, n in prop_oneof![1usize..4, 8usize..30],
         scores_seed in prop::collection::vec(0.0..1.2f64, 120),
         levels in prop::collection::btree_set(0usize..7, 1..4),
         c_min_pick in 0usize..6, c_min_free in 0.0..1.0f64,
         gamma_pick in 0usize..4, gamma_free in 0.0..1.0f64,
         stay in any::<bool>(), paper in prop::bool::weighted(0.2),
         obstacles in prop::collection::vec(obstacle(w, h), 0..max_obstacles),
         w in Just(w), h in Just(h))
        -> Spec
    {
        let mut blocked = blocked;
        blocked[start.1][start.0] = false;
        blocked[goal.1][goal.0] = false;
        let scores: Vec<Vec<f64>> = (0..n).map(|j| (0..k).map(|t| scores_seed[(j * 4 + t) % 120]).collect()).collect();
        const LEVELS: [f64; 7] = [0.3, 0.5, 0.6, 0.75, 0.8, 0.9, 0.95];
        let levels: Vec<f64> = levels.into_iter().map(|i| LEVELS[i]).collect();
        let c_min = match c_min_pick {
            0 | 1 => None,
            2 => Some(c_min_free),
            _ => Some(levels[c_min_pick % levels.len()]),
        };
        let gamma = match gamma_pick { 0 | 1 => 0.0, 2 => 1.0, _ => gamma_free };
        Spec { width: w, height: h, blocked, eight, start, goal, robot_radius: robot, horizon,
               scores, levels, c_min, gamma, stay, paper, obstacles }
    }
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-9 * a.abs().max(b.abs()).max(1.0)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 1000, ..ProptestConfig::default() })]

    #[test]
    fn planners_agree_with_the_brute_force_oracle(spec in spec(7, 4, 18)) {
        check(&spec)?;
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 60, ..ProptestConfig::default() })]

    #[test]
    fn planners_agree_with_the_oracle_on_larger_instances(spec in spec(12, 9, 40)) {
        check(&spec)?;
    }
}

fn check(spec: &Spec) -> Result<(), TestCaseError> {
    let problem = spec.problem();
    if !spec.start_ok() {
        // the start collides at t = 0: bad input for both planners
        prop_assert!(plan(&problem, Planner::SpaceTimeAStar).is_err());
        prop_assert!(plan(&problem, Planner::CpSipp).is_err());
        return Ok(());
    }
    let c_min = spec.resolved_c_min();
    let oracle = spec.oracle(c_min);
    let earliest = spec.earliest_arrival(c_min);
    prop_assert_eq!(oracle.is_some(), earliest.is_some());

    let st = plan(&problem, Planner::SpaceTimeAStar).unwrap();
    prop_assert_eq!(st.min_confidence, c_min);
    match (&st.path, oracle) {
        (None, None) => {}
        (Some(path), Some((j, s, _))) => {
            let (pj, ps) = spec.check_plan(path, c_min).map_err(TestCaseError::fail)?;
            prop_assert!(close(pj, j), "st-astar J {pj} vs oracle {j}");
            let report = st.report.as_ref().unwrap();
            prop_assert!(report.fault.is_none(), "{:?}", report.fault);
            prop_assert!(close(report.cost, pj));
            if spec.gamma == 0.0 {
                // ties toward higher confidence: the lexicographic (k, S) optimum
                prop_assert_eq!(pj, j);
                prop_assert!(close(ps, s), "st-astar S {ps} vs oracle {s}");
            }
        }
        (a, b) => prop_assert!(false, "st-astar {:?} vs oracle {:?}", a, b),
    }

    let sipp = plan(&problem, Planner::CpSipp).unwrap();
    // the eager field gives the same plan as the lazy one
    let eager = plan_with(&problem, Planner::CpSipp, FieldMode::Eager).unwrap();
    prop_assert_eq!(&eager.path, &sipp.path);
    prop_assert_eq!(sipp.min_confidence, c_min);
    match (&sipp.path, earliest) {
        (None, None) => {}
        (Some(path), Some(k)) => {
            spec.check_plan(path, c_min).map_err(TestCaseError::fail)?;
            prop_assert_eq!(path.len() - 1, k, "cp-sipp arrival vs oracle");
            prop_assert!(sipp.report.as_ref().unwrap().fault.is_none());
            if spec.gamma == 0.0 {
                prop_assert_eq!(st.path.as_ref().unwrap().len(), path.len());
            }
        }
        (a, b) => prop_assert!(false, "cp-sipp {:?} vs oracle {:?}", a, b),
    }

    // the reported per-step confidences and the union bound match a recomputation
    if let Some(report) = &sipp.report {
        let mut total = 0.0;
        for step in report.steps.iter().skip(1) {
            let c = spec.confidence(step.x, step.y, step.t);
            prop_assert_eq!(step.confidence, c);
            prop_assert_eq!(step.level, spec.level(step.x, step.y, step.t));
            total += 1.0 - c;
        }
        prop_assert!(close(report.violation_bound, total.min(1.0)));
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 300, ..ProptestConfig::default() })]

    /// The field's level code of every `(cell, t)` and its safe intervals at every level agree
    /// with a direct evaluation of the semantics.
    #[test]
    fn field_codes_and_safe_intervals_match_a_direct_evaluation(spec in spec(9, 6, 25)) {
        let problem = spec.problem();
        let mut levels = spec.levels.clone();
        levels.sort_by(|a, b| b.total_cmp(a));
        let m = levels.len();
        for mode in [FieldMode::Eager, FieldMode::Lazy] {
        let field = ConfidenceField::build_with(&problem, Some(m - 1), mode);
        for y in 0..spec.height {
            for x in 0..spec.width {
                let cell = y * spec.width + x;
                for (l, &c) in levels.iter().enumerate() {
                    let mut want = Vec::new();
                    for t in 1..=spec.horizon {
                        let ok = spec.admissible(x, y, t, c);
                        prop_assert_eq!(field.admissible(cell, t, l), ok, "({}, {}) t {} level {}", x, y, t, c);
                        match (ok, want.last_mut()) {
                            (true, Some(Interval { end, .. })) if *end + 1 == t as u32 => *end = t as u32,
                            (true, _) => want.push(Interval { start: t as u32, end: t as u32 }),
                            _ => {}
                        }
                    }
                    prop_assert_eq!(field.safe_intervals(cell, l), want);
                }
            }
        }
        }
    }
}
