//! `plan` on small fuzzed grid problems: never a panic, and every returned plan passes the
//! independent checker of `crates/discrete/tests/common` (legal moves, admissible at c_min,
//! the goal rule, its cost), st-astar's cost is the brute-force optimum, cp-sipp's arrival
//! is the earliest, and both agree with the oracle on when no plan exists.
#![no_main]
use cpnav_discrete::{Planner, plan};
use libfuzzer_sys::arbitrary::{Result, Unstructured};
use libfuzzer_sys::fuzz_target;

#[path = "../../crates/discrete/tests/common/mod.rs"]
#[allow(dead_code)]
mod common;

use common::Spec;

fn unit(u: &mut Unstructured<'_>) -> Result<f64> {
    Ok(u.int_in_range(0u16..=1000)? as f64 / 1000.0)
}

fn spec(u: &mut Unstructured<'_>) -> Result<Spec> {
    let width = u.int_in_range(1usize..=7)?;
    let height = u.int_in_range(1usize..=7)?;
    let mut blocked = vec![vec![false; width]; height];
    for row in &mut blocked {
        for b in row.iter_mut() {
            *b = u.ratio(1u8, 5)?;
        }
    }
    let start = (
        u.int_in_range(0..=width - 1)?,
        u.int_in_range(0..=height - 1)?,
    );
    let goal = (
        u.int_in_range(0..=width - 1)?,
        u.int_in_range(0..=height - 1)?,
    );
    blocked[start.1][start.0] = false;
    blocked[goal.1][goal.0] = false;
    let k = u.int_in_range(1usize..=3)?;
    let n = u.int_in_range(1usize..=12)?;
    let mut scores = Vec::with_capacity(n);
    for _ in 0..n {
        let mut row = Vec::with_capacity(k);
        for _ in 0..k {
            row.push(1.5 * unit(u)?);
        }
        scores.push(row);
    }
    const LEVELS: [f64; 7] = [0.3, 0.5, 0.6, 0.75, 0.8, 0.9, 0.95];
    let mut levels: Vec<f64> = LEVELS
        .iter()
        .copied()
        .filter(|_| u.ratio(1u8, 3).unwrap_or(false))
        .collect();
    if levels.is_empty() {
        levels.push(LEVELS[u.int_in_range(0..=6)?]);
    }
    let c_min = match u.int_in_range(0u8..=3)? {
        0 => None,
        1 => Some(unit(u)?),
        _ => Some(*u.choose(&levels)?),
    };
    let gamma = match u.int_in_range(0u8..=3)? {
        0 | 1 => 0.0,
        2 => 1.0,
        _ => unit(u)?,
    };
    let mut obstacles = Vec::new();
    for _ in 0..u.int_in_range(0usize..=3)? {
        let radius = 1.2 * unit(u)?;
        let mut path = Vec::new();
        for _ in 0..u.int_in_range(1usize..=6)? {
            let x = -1.5 + (width as f64 + 2.0) * unit(u)?;
            let y = -1.5 + (height as f64 + 2.0) * unit(u)?;
            path.push([x, y]);
        }
        obstacles.push((radius, path));
    }
    Ok(Spec {
        width,
        height,
        blocked,
        eight: u.arbitrary()?,
        start,
        goal,
        robot_radius: [0.0, 0.2, 0.5][u.int_in_range(0usize..=2)?],
        horizon: u.int_in_range(0usize..=16)?,
        scores,
        levels,
        c_min,
        gamma,
        stay: u.arbitrary()?,
        paper: u.ratio(1u8, 5)?,
        obstacles,
    })
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-9 * a.abs().max(b.abs()).max(1.0)
}

fuzz_target!(|data: &[u8]| {
    let Ok(spec) = spec(&mut Unstructured::new(data)) else {
        return;
    };
    let problem = spec.problem();
    if !spec.start_ok() {
        assert!(plan(&problem, Planner::SpaceTimeAStar).is_err());
        assert!(plan(&problem, Planner::CpSipp).is_err());
        return;
    }
    let c_min = spec.resolved_c_min();
    let oracle = spec.oracle(c_min);
    let earliest = spec.earliest_arrival(c_min);
    let st = plan(&problem, Planner::SpaceTimeAStar).expect("a valid problem plans");
    assert_eq!(st.min_confidence, c_min);
    match (&st.path, oracle) {
        (None, None) => {}
        (Some(path), Some((j, _, _))) => {
            let (pj, _) = spec
                .check_plan(path, c_min)
                .unwrap_or_else(|e| panic!("st-astar plan: {e}"));
            assert!(close(pj, j), "st-astar J {pj} vs oracle {j}");
            let report = st.report.as_ref().unwrap();
            assert!(report.fault.is_none(), "{:?}", report.fault);
        }
        (a, b) => panic!("st-astar {a:?} vs oracle {b:?}"),
    }
    let sipp = plan(&problem, Planner::CpSipp).expect("a valid problem plans");
    assert_eq!(sipp.min_confidence, c_min);
    match (&sipp.path, earliest) {
        (None, None) => {}
        (Some(path), Some(k)) => {
            spec.check_plan(path, c_min)
                .unwrap_or_else(|e| panic!("cp-sipp plan: {e}"));
            assert_eq!(path.len() - 1, k, "cp-sipp arrival vs earliest");
            assert!(sipp.report.as_ref().unwrap().fault.is_none());
        }
        (a, b) => panic!("cp-sipp {a:?} vs oracle {b:?}"),
    }
});
