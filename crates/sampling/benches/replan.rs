//! One ACP-RRT replan on the paper's setup (H = 50, three moving obstacles): predict the
//! obstacles (constant velocity) and grow the tree with the scenario's iteration budget
//! (1500) against them, inflated by the 50 conformal radii at the scheduled confidences. The
//! radii are issued once, before the timed loop (issuing them is a table lookup, timed by
//! cpnav-conformal's benches). Target: median <= 5 ms, read off criterion's report (a
//! benchmark measures; nothing asserts it).

use cpnav_predict::{ConstantVelocity, Predictor};
use cpnav_sampling::{
    ConformalLayer, IterationBudget, PlanStatus, PredictedObstacle, Problem, load_scenario, plan,
    rng_from_seed, simulate_obstacles,
};
use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use std::path::Path;

fn replan(c: &mut Criterion) {
    let path =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../datasets/scenarios/acp-rrt-paper.toml");
    let scenario = load_scenario(&path).expect("scenario");
    let h = scenario.planner.horizon;
    let truth = simulate_obstacles(&scenario, 1, scenario.max_steps).expect("truth");
    let mut layer = ConformalLayer::new(
        &scenario.calibration,
        &scenario.schedule,
        h,
        scenario.miscoverage,
        &scenario.acp,
        None,
    )
    .expect("layer");
    let t = 0;
    let raw: Vec<Vec<[f64; 2]>> = truth
        .iter()
        .map(|tr| {
            ConstantVelocity
                .predict(tr.history_until(t), h)
                .expect("cv")
        })
        .collect();
    let radii = layer.issue(t, scenario.start, &raw).expect("radii");
    let mut group = c.benchmark_group("replan");
    group.bench_function("acp_rrt_h50_3obstacles", |b| {
        let mut seed = 0u64;
        b.iter(|| {
            seed += 1;
            let predicted: Vec<PredictedObstacle> = scenario
                .obstacles
                .iter()
                .zip(&truth)
                .map(|(o, tr)| {
                    let mut positions = vec![tr.at(t)];
                    positions.extend(
                        ConstantVelocity
                            .predict(tr.history_until(t), h)
                            .expect("cv"),
                    );
                    PredictedObstacle {
                        radius: o.radius,
                        positions,
                    }
                })
                .collect();
            let problem = Problem {
                world: &scenario.world,
                footprint: &scenario.robot.footprint,
                v_max: scenario.robot.v_max,
                start: scenario.start,
                goal: scenario.goal,
                obstacles: &predicted,
                radii: &radii,
                schedule: scenario.schedule,
            };
            let result = plan(
                &problem,
                &scenario.planner.rrt,
                &mut IterationBudget(scenario.planner.iterations),
                &mut rng_from_seed(seed),
            );
            black_box(result.status == PlanStatus::ReachedGoal)
        })
    });
    group.finish();
}

criterion_group!(benches, replan);
criterion_main!(benches);
