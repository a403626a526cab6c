//! The exchangeability gate: N = 999 block permutations on n = m = 500 scores.
#![expect(missing_docs, reason = "criterion generates the entry point")]

use cpnav_exchangeability::{BlockPermutationTest, ks_distance};
use criterion::{Criterion, black_box, criterion_group, criterion_main};
use rand::{RngExt, SeedableRng};

fn scores(len: usize, shift: f64, seed: u64) -> Vec<f64> {
    let mut rng = rand::rngs::ChaCha8Rng::seed_from_u64(seed);
    (0..len).map(|_| shift + rng.random::<f64>()).collect()
}

fn bench(c: &mut Criterion) {
    let cal = scores(500, 0.0, 1);
    let new = scores(500, 0.02, 2);
    for block in [1usize, 20] {
        let test = BlockPermutationTest::new(block, 999, 42).expect("valid");
        c.bench_function(&format!("gate/N=999 n=m=500 L={block}"), |b| {
            b.iter(|| test.run(black_box(&cal), black_box(&new)).expect("valid"))
        });
    }
    // heavy ties: scores rounded to 20 distinct values
    let round = |v: &[f64]| -> Vec<f64> { v.iter().map(|x| (x * 20.0).floor()).collect() };
    let (cal_t, new_t) = (round(&cal), round(&new));
    let test = BlockPermutationTest::new(20, 999, 42).expect("valid");
    c.bench_function("gate/N=999 n=m=500 L=20, 20 distinct values", |b| {
        b.iter(|| {
            test.run(black_box(&cal_t), black_box(&new_t))
                .expect("valid")
        })
    });
    c.bench_function("ks_distance/n=m=500 (sort + merge)", |b| {
        b.iter(|| ks_distance(black_box(&cal), black_box(&new)).expect("valid"))
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
