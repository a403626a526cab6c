//! Inference time per frame: one frame's pedestrians (8 observed -> 12 predicted positions).

use cpnav_predict::lstm::{Architecture, LstmPredictor};
use cpnav_predict::{ConstantVelocity, LinearFit, Predictor};
use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;

fn histories(n: usize) -> Vec<Vec<[f64; 2]>> {
    (0..n)
        .map(|i| {
            (0..8)
                .map(|t| {
                    [
                        i as f64 + 0.4 * t as f64,
                        0.1 * (t * t) as f64 / (1 + i) as f64,
                    ]
                })
                .collect()
        })
        .collect()
}

fn bench(c: &mut Criterion) {
    let lstm = LstmPredictor::untrained(Architecture::default(), 1);
    for n in [1usize, 10, 40] {
        let h = histories(n);
        let mut g = c.benchmark_group(format!("frame_of_{n}_pedestrians"));
        g.bench_function("lstm_h64", |b| {
            b.iter(|| lstm.predict_batch(black_box(&h), 12).unwrap())
        });
        g.bench_function("cv", |b| {
            b.iter(|| ConstantVelocity.predict_batch(black_box(&h), 12).unwrap())
        });
        g.bench_function("linear", |b| {
            b.iter(|| LinearFit.predict_batch(black_box(&h), 12).unwrap())
        });
        g.finish();
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
