//! Quantile table: n = 1000 samples x 50 horizons x 5 levels.

use cpnav_conformal::{CalibratedScores, Miscoverage, ScoreTable};
use criterion::{Criterion, criterion_group, criterion_main};
use rand::{RngExt, SeedableRng};
use std::hint::black_box;

fn table(n: usize, k: usize) -> ScoreTable {
    let mut rng = rand::rngs::ChaCha8Rng::seed_from_u64(7);
    let rows: Vec<Vec<f64>> = (0..n)
        .map(|_| {
            (0..k)
                .map(|t| rng.random::<f64>() * (1.0 + t as f64 * 0.1))
                .collect()
        })
        .collect();
    ScoreTable::from_rows(&rows).expect("valid synthetic table")
}

fn bench(c: &mut Criterion) {
    let t = table(1000, 50);
    let levels: Vec<Miscoverage> = ["0.01", "0.05", "0.1", "0.2", "0.3"]
        .iter()
        .map(|s| s.parse().expect("valid"))
        .collect();
    c.bench_function("quantile_table/sort+table n=1000 K=50 L=5", |b| {
        b.iter(|| {
            let cal = CalibratedScores::new(black_box(&t));
            cal.quantile_table(black_box(&levels)).expect("levels")
        })
    });
    let cal = CalibratedScores::new(&t);
    c.bench_function("quantile_table/table only (presorted)", |b| {
        b.iter(|| cal.quantile_table(black_box(&levels)).expect("levels"))
    });
    c.bench_function("confidence/query", |b| {
        let mut d = 0.0;
        b.iter(|| {
            d = (d + 0.37) % 5.0;
            cal.confidence(black_box(25), black_box(d), Default::default())
        })
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
