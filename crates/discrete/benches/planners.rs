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

use cpnav_conformal::{CalibratedScores, ConfidenceForm, ConfidenceLevels, ScoreTable};
use cpnav_discrete::{
    ConfidenceField, Connectivity, DiscObstacle, FieldMode, GoalMode, Grid, MinConfidence, Planner,
    Problem, plan, plan_with,
};
use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use rand::rngs::ChaCha8Rng;
use rand::{RngExt, SeedableRng};
use rand_distr::{Distribution, Normal};
use std::hint::black_box;
use std::path::PathBuf;

/// 100 scores per horizon `1..=horizon`: `R = |e|`, `e ~ N(0, s_t^2 I)`, `s_t = 0.05 sqrt(t)`.
fn scores(horizon: usize, rng: &mut ChaCha8Rng) -> CalibratedScores {
    let rows: Vec<Vec<f64>> = (0..100)
        .map(|_| {
            (1..=horizon)
                .map(|t| {
                    let s = 0.05 * (t as f64).sqrt();
                    let n = Normal::new(0.0, s).expect("positive sigma");
                    n.sample(rng).hypot(n.sample(rng))
                })
                .collect()
        })
        .collect();
    CalibratedScores::new(&ScoreTable::from_rows(&rows).expect("valid scores"))
}

/// Straight-line obstacles with velocities in [-0.3, 0.3]^2, reflected at the map borders,
/// starting on passable cells at least 2 cells from the start.
fn obstacles(
    grid: &Grid,
    count: usize,
    horizon: usize,
    start: (usize, usize),
    rng: &mut ChaCha8Rng,
) -> Vec<DiscObstacle> {
    let (w, h) = (grid.width() as f64 - 1.0, grid.height() as f64 - 1.0);
    let reflect = |x: f64, hi: f64| {
        let period = 2.0 * hi;
        let m = x.rem_euclid(period);
        if m > hi { period - m } else { m }
    };
    let mut out = Vec::with_capacity(count);
    while out.len() < count {
        let x0 = rng.random_range(0.0..w);
        let y0 = rng.random_range(0.0..h);
        if !grid.is_passable(x0.round() as i64, y0.round() as i64)
            || (x0 - start.0 as f64).hypot(y0 - start.1 as f64) < 2.0
        {
            continue;
        }
        let vx = rng.random_range(-0.3..0.3);
        let vy = rng.random_range(-0.3..0.3);
        let path = (0..=horizon)
            .map(|t| {
                let t = t as f64;
                [reflect(x0 + vx * t, w), reflect(y0 + vy * t, h)]
            })
            .collect();
        out.push(DiscObstacle { radius: 0.5, path });
    }
    out
}

fn problem(
    grid: Grid,
    start: (usize, usize),
    goal: (usize, usize),
    count: usize,
    horizon: usize,
    seed: u64,
) -> Problem {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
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
    let path =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../datasets/movingai/Berlin_1_256.map");
    let grid = Grid::read_movingai(path).expect("Berlin map");
    // a row of Berlin_1_256-even-1.scen: (87, 83) -> (107, 246), octile length 171.28
    problem(grid, (87, 83), (107, 246), 200, 1000, 7)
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
