//! The faer LSTM returns what burn's own forward pass returns: every shipped weight file, on
//! every sample of its held-out scene, to 1e-5 m (feature `train`, which builds burn:
//! `cargo test --profile equivalence -p cpnav-predict --features train --test lstm_equivalence`;
//! the workspace's `equivalence` profile halves the compile time of burn's dependencies).
#![cfg(feature = "train")]

use cpnav_predict::lstm::{BurnLstm, LstmPredictor};
use cpnav_predict::{Predictor, SampleSpec, Scene, Tracks, eth_ucy_dir, models_dir, samples};

#[test]
fn faer_matches_burn_on_every_shipped_model_and_scene() {
    let mut worst_overall = 0.0f64;
    for scene in Scene::ALL {
        let file = models_dir().join(scene.model_file_name());
        let faer = LstmPredictor::load(&file).unwrap();
        assert_eq!(
            faer,
            LstmPredictor::shipped(scene),
            "{file:?} is the compiled-in model"
        );
        let burn = BurnLstm::load(&file).unwrap();
        let mut n = 0usize;
        let mut worst = 0.0f64;
        for test_file in scene.test_files() {
            let tracks = Tracks::read(eth_ucy_dir().join(test_file)).unwrap();
            let s = samples(&tracks, SampleSpec::default()).expect("spec");
            for chunk in s.chunks(512) {
                let obs: Vec<Vec<[f64; 2]>> = chunk.iter().map(|x| x.observed.clone()).collect();
                let a = faer.predict_batch(&obs, 12).unwrap();
                let b = burn.predict_batch(&obs, 12).unwrap();
                for (p, q) in a.iter().flatten().zip(b.iter().flatten()) {
                    worst = worst.max((p[0] - q[0]).abs()).max((p[1] - q[1]).abs());
                }
                n += chunk.len();
            }
        }
        eprintln!("{scene}: {n} samples, largest difference faer - burn {worst:.3e} m");
        assert!(n >= 364, "{scene}: only {n} samples");
        assert!(worst < 1e-5, "{scene}: faer and burn differ by {worst:e} m");
        worst_overall = worst_overall.max(worst);
    }
    eprintln!("largest difference over all scenes: {worst_overall:.3e} m");
}
