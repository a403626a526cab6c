//! Online conformal over long streams: every region that keeps its known scores sorted (ACI,
//! ACP on the running base) inserts each arriving score into a sorted multiset, so a stream of
//! `n` samples and `K` horizons costs `n K` insertions into sets of up to `n`.

use cpnav_conformal::online::{AcpBase, AcpSettings, Method, replay};
use cpnav_conformal::{AdaptiveConformalInference, Miscoverage};
use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use rand::{RngExt, SeedableRng};
use std::hint::black_box;

/// `n` samples one step apart with `k` horizons of drifting scores.
fn stream(n: usize, k: usize) -> (Vec<i64>, Vec<Vec<f64>>) {
    let mut rng = rand::rngs::ChaCha8Rng::seed_from_u64(11);
    let rows = (0..n)
        .map(|j| {
            let scale = 1.0 + (j as f64 / n as f64);
            (1..=k)
                .map(|h| rng.random::<f64>() * scale * h as f64)
                .collect()
        })
        .collect();
    ((0..n as i64).collect(), rows)
}

fn bench(c: &mut Criterion) {
    let a = Miscoverage::new(0.1).expect("a");
    let mut group = c.benchmark_group("online_replay");
    group.sample_size(10);
    for n in [2_000, 20_000] {
        let (times, rows) = stream(n, 12);
        group.bench_with_input(BenchmarkId::new("aci K=12", n), &n, |b, _| {
            b.iter(|| replay(&times, &rows, 50, Method::Aci { step: 0.05 }, a, 1).expect("replay"))
        });
        let running = Method::Acp(AcpSettings {
            base: AcpBase::Running,
            ..AcpSettings::default()
        });
        group.bench_with_input(BenchmarkId::new("acp running K=12", n), &n, |b, _| {
            b.iter(|| replay(&times, &rows, 50, running, a, 1).expect("replay"))
        });
    }
    group.finish();
    let mut group = c.benchmark_group("aci_updates");
    group.sample_size(10);
    for n in [10_000, 100_000] {
        let (_, rows) = stream(n, 1);
        group.bench_with_input(
            BenchmarkId::new("AdaptiveConformalInference", n),
            &n,
            |b, _| {
                b.iter(|| {
                    let mut aci = AdaptiveConformalInference::new(a, 0.05, &[]).expect("aci");
                    for r in &rows {
                        black_box(aci.update(r[0]).expect("score"));
                    }
                    aci.realized_miscoverage()
                })
            },
        );
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
