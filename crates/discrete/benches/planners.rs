//! Benchmarks of the setups (each query = field build + heuristic + search):
//!
//! - `query64/{cp-sipp,st-astar}/N`: 64 x 64 empty map, 8-connected, H = 200, N = 10/50/100
//!   straight-line obstacles (radius 0.5, velocities uniform in [-0.3, 0.3] cells/step),
//!   100 calibration scores per horizon, start (1, 1), goal (62, 62).
//! - `berlin/cp-sipp`: `Berlin_1_256`, 200 obstacles (reflected at the borders), H = 1000.
//! - `field/...`: the eager (whole) field build alone, scaling in obstacles, horizon and map
//!   size. The queries use the lazy field (cells computed on first use); `-eager` variants
//!   build the whole field first.
//!
//! Before measuring, each setup prints one line with the arrival time, expansions and the
//! field's stamped cell-times, so the expansion comparison comes from the same instances.
//!
//! The instances come from `setups/` (shared with `examples/make_example_scenario.rs`, whose
//! `--berlin DIR` writes the Berlin instance as scenario files for whole-process timings).

mod setups;

use cpnav_conformal::{CalibratedScores, ConfidenceForm, ConfidenceLevels, ScoreTable};
use cpnav_discrete::{
    ConfidenceField, Connectivity, FieldMode, GoalMode, Grid, MinConfidence, Planner, Problem,
    plan, plan_with,
};
use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use rand::rngs::ChaCha8Rng;
use setups::{Berlin, instance_rng, obstacles, score_rows};
use std::hint::black_box;

fn scores(horizon: usize, rng: &mut ChaCha8Rng) -> CalibratedScores {
    CalibratedScores::new(&ScoreTable::from_rows(&score_rows(horizon, rng)).expect("valid scores"))
}

fn problem(
    grid: Grid,
    start: (usize, usize),
    goal: (usize, usize),
    count: usize,
    horizon: usize,
    seed: u64,
) -> Problem {
    let mut rng = instance_rng(seed);
    let obstacles = obstacles(&grid, count, horizon, start, &mut rng);
    Problem {
        grid,
        connectivity: Connectivity::Eight,
        start,
        goal,
        robot_radius: 0.0,
        horizon,
        scores: scores(horizon, &mut rng),
        levels: ConfidenceLevels::new(&[0.95, 0.9, 0.8]).expect("valid levels"),
        min_confidence: MinConfidence::Value(0.8),
        gamma: 0.0,
        goal_mode: GoalMode::Arrive,
        obstacles,
        form: ConfidenceForm::FiniteSample,
    }
}

fn empty64(count: usize, horizon: usize) -> Problem {
    problem(
        Grid::open(64, 64).expect("grid"),
        (1, 1),
        (62, 62),
        count,
        horizon,
        42 + count as u64,
    )
}

fn berlin() -> Problem {
    let grid = Grid::read_movingai(Berlin::map_path()).expect("Berlin map");
    problem(
        grid,
        Berlin::START,
        Berlin::GOAL,
        Berlin::OBSTACLES,
        Berlin::HORIZON,
        Berlin::SEED,
    )
}

fn describe(name: &str, p: &Problem) {
    let index = ConfidenceField::build_with(p, Some(2), FieldMode::Lazy);
    eprintln!("{name} lazy index build: {:.2} ms", index.build_ms());
    for (planner, mode) in [
        (Planner::CpSipp, FieldMode::Lazy),
        (Planner::SpaceTimeAStar, FieldMode::Lazy),
        (Planner::CpSipp, FieldMode::Eager),
    ] {
        let out = plan_with(p, planner, mode).expect("valid problem");
        eprintln!(
            "{name} {} {mode:?}: arrival {:?}, expanded {}, generated {}, field {:.2} ms ({} stamped, {} runs), search {:.2} ms",
            planner.name(),
            out.path.as_ref().map(|p| p.len() - 1),
            out.expanded,
            out.generated,
            out.field_ms,
            out.field_stamped,
            out.field_runs,
            out.search_ms
        );
    }
}

fn query64(c: &mut Criterion) {
    let mut group = c.benchmark_group("query64");
    for count in [10, 50, 100] {
        let p = empty64(count, 200);
        describe(&format!("query64/{count}"), &p);
        for planner in [Planner::CpSipp, Planner::SpaceTimeAStar] {
            group.bench_with_input(BenchmarkId::new(planner.name(), count), &p, |b, p| {
                b.iter(|| plan(black_box(p), planner).expect("valid"))
            });
        }
        group.bench_with_input(BenchmarkId::new("cp-sipp-eager", count), &p, |b, p| {
            b.iter(|| plan_with(black_box(p), Planner::CpSipp, FieldMode::Eager).expect("valid"))
        });
    }
    group.finish();
}

fn berlin_bench(c: &mut Criterion) {
    let p = berlin();
    describe("berlin/200", &p);
    let mut group = c.benchmark_group("berlin");
    group.sample_size(10);
    group.bench_function("cp-sipp/200", |b| {
        b.iter(|| plan(black_box(&p), Planner::CpSipp).expect("valid"))
    });
    group.bench_function("st-astar/200", |b| {
        b.iter(|| plan(black_box(&p), Planner::SpaceTimeAStar).expect("valid"))
    });
    group.bench_function("cp-sipp-eager/200", |b| {
        b.iter(|| plan_with(black_box(&p), Planner::CpSipp, FieldMode::Eager).expect("valid"))
    });
    group.finish();
}

fn field_scaling(c: &mut Criterion) {
    let mut group = c.benchmark_group("field");
    let run = |group: &mut criterion::BenchmarkGroup<'_, _>, id: String, p: Problem| {
        let f = ConfidenceField::build(&p, Some(2));
        eprintln!(
            "field/{id}: {} stamped cell-times, {} runs, {:.2} ms",
            f.stamped(),
            f.run_count(),
            f.build_ms()
        );
        group.bench_function(id, |b| {
            b.iter(|| ConfidenceField::build(black_box(&p), Some(2)))
        });
    };
    for count in [25, 50, 100, 200] {
        run(
            &mut group,
            format!("obstacles/{count}"),
            empty64(count, 200),
        );
    }
    for horizon in [100, 400, 800] {
        run(
            &mut group,
            format!("horizon/{horizon}"),
            empty64(100, horizon),
        );
    }
    for side in [128, 256] {
        let grid = Grid::open(side, side).expect("grid");
        let p = problem(grid, (1, 1), (side - 2, side - 2), 100, 200, 142);
        run(&mut group, format!("side/{side}"), p);
    }
    group.finish();
}

criterion_group!(benches, query64, berlin_bench, field_scaling);
criterion_main!(benches);
