//! LSTM inference per frame on real ETH/UCY frames: every pedestrian present with 8 observed
//! positions, predicted 12 steps ahead in one batch, as the crowd loop does every step.
//!
//! `cargo bench -p cpnav-predict --bench inference` times the faer predictor (and CV and the
//! linear fit); `--features train` adds burn's forward pass of the same weights, so the two
//! are compared in one run.

use cpnav_predict::lstm::LstmPredictor;
use cpnav_predict::{ConstantVelocity, LinearFit, Predictor, Scene, Tracks, eth_ucy_dir};
use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;

/// The histories of the frame of `file` with the most pedestrians that have 8 observed
/// positions, and their count.
fn busiest_frame(file: &str) -> Vec<Vec<[f64; 2]>> {
    let tracks = Tracks::read(eth_ucy_dir().join(file)).expect("bundled tracks");
    tracks
        .frames()
        .map(|f| {
            tracks
                .pedestrians_at(f)
                .iter()
                .filter_map(|&(ped, _)| tracks.history(ped, f, 8, 10))
                .collect::<Vec<_>>()
        })
        .max_by_key(Vec::len)
        .unwrap_or_default()
}

fn bench(c: &mut Criterion) {
    for (scene, file) in [
        (Scene::Hotel, "biwi_hotel.txt"),
        (Scene::Univ, "students003.txt"),
    ] {
        let frame = busiest_frame(file);
        let faer = LstmPredictor::shipped(scene).with_parallel(false);
        let faer_pool = LstmPredictor::shipped(scene);
        let mut g = c.benchmark_group(format!("{}_frame_of_{}", scene.name(), frame.len()));
        g.bench_function("lstm_faer", |b| {
            b.iter(|| faer.predict_batch(black_box(&frame), 12).unwrap())
        });
        // the default: a large batch in parts on rayon's pool (`RAYON_NUM_THREADS`)
        g.bench_function("lstm_faer_pool", |b| {
            b.iter(|| faer_pool.predict_batch(black_box(&frame), 12).unwrap())
        });
        #[cfg(feature = "train")]
        {
            let file = cpnav_predict::models_dir().join(scene.model_file_name());
            let burn = cpnav_predict::lstm::BurnLstm::load(file).expect("shipped model");
            g.bench_function("lstm_burn", |b| {
                b.iter(|| burn.predict_batch(black_box(&frame), 12).unwrap())
            });
        }
        g.bench_function("cv", |b| {
            b.iter(|| {
                ConstantVelocity
                    .predict_batch(black_box(&frame), 12)
                    .unwrap()
            })
        });
        g.bench_function("linear", |b| {
            b.iter(|| LinearFit.predict_batch(black_box(&frame), 12).unwrap())
        });
        g.finish();
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
