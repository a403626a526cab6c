//! Benchmarks of a crowd run's hot paths on real data: 30 steps (the 15-step warm-up and 15
//! planning steps) of ETH from sample 200 with constant velocity, per planner. A whole
//! benchmark run (`cargo xtask crowd`) is about 13 runs of up to 100 steps per planner and
//! predictor, so these numbers times ~40 give its planning cost without the GIFs. The last
//! cases are ACP-MPC with ECP-MPC's egocentric score (a radius per position), ECP-MPC itself
//! (the reference, with its own regions) and ACP-MPC with the normalized score and clear
//! depth 12 (a scale per pedestrian, a clearance check per sequence).

use cpnav_conformal::Miscoverage;
use cpnav_crowd::{Crowd, CrowdPlanner, CrowdScore, CrowdSettings, SceneSpec, run_crowd};
use cpnav_predict::{ConstantVelocity, PredictionSource, Scene};
use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use std::hint::black_box;

fn runs(c: &mut Criterion) {
    let crowd = Crowd::load(SceneSpec::of(Scene::Eth)).expect("ETH tracks");
    let a = Miscoverage::new(0.1).expect("a");
    let mut group = c.benchmark_group("eth-200-30-steps");
    group.sample_size(10);
    let cases = CrowdPlanner::ALL
        .into_iter()
        .map(|p| (p, CrowdScore::Max))
        .chain([
            (CrowdPlanner::AcpMpc, CrowdScore::Egocentric),
            (CrowdPlanner::EcpMpc, CrowdScore::Egocentric),
            (CrowdPlanner::AcpMpc, CrowdScore::Normalized),
        ]);
    for (planner, score) in cases {
        let mut settings = CrowdSettings::new(planner, a, "cv");
        settings.max_steps = Some(30);
        settings.score = score;
        if score == CrowdScore::Normalized {
            settings.options.mpc.clear_depth = 12;
        }
        group.bench_with_input(
            BenchmarkId::from_parameter(score.tag(planner)),
            &settings,
            |b, s| {
                b.iter(|| {
                    let source = PredictionSource::Model {
                        predictor: &ConstantVelocity,
                        observe: 8,
                    };
                    black_box(
                        run_crowd(&crowd, 200, source, s)
                            .expect("run")
                            .collision_steps,
                    )
                });
            },
        );
    }
    group.finish();
}

criterion_group!(benches, runs);
criterion_main!(benches);
