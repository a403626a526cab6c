//! The shipped LSTMs' documented leave-one-scene-out ADE/FDE (docs/predict.md), recomputed by
//! the faer predictor on every sample of each held-out scene, to 1e-4 m.

use cpnav_predict::lstm::LstmPredictor;
use cpnav_predict::{SampleSpec, Scene, Tracks, eth_ucy_dir, evaluate, samples};

/// (scene, samples, ADE m, FDE m) as documented.
const DOCUMENTED: [(Scene, usize, f64, f64); 5] = [
    (Scene::Eth, 364, 1.0046, 2.0637),
    (Scene::Hotel, 1197, 0.3331, 0.6503),
    (Scene::Univ, 24334, 0.5091, 1.1169),
    (Scene::Zara1, 2356, 0.4750, 1.0804),
    (Scene::Zara2, 5910, 0.3343, 0.7525),
];

#[test]
fn shipped_models_reproduce_the_documented_ade_fde() {
    let mut failures = Vec::new();
    for (scene, n, ade, fde) in DOCUMENTED {
        let mut all = Vec::new();
        for f in scene.test_files() {
            let tracks = Tracks::read(eth_ucy_dir().join(f)).unwrap();
            all.extend(samples(&tracks, SampleSpec::default()).expect("spec"));
        }
        let e = evaluate(&all, &LstmPredictor::shipped(scene)).unwrap();
        eprintln!(
            "{scene}: {} samples, ADE {:.5} FDE {:.5}",
            e.samples, e.ade, e.fde
        );
        if e.samples != n || (e.ade - ade).abs() > 1e-4 || (e.fde - fde).abs() > 1e-4 {
            failures.push(format!(
                "{scene}: {} samples ADE {:.5} FDE {:.5}, documented {n} {ade} {fde}",
                e.samples, e.ade, e.fde
            ));
        }
    }
    assert!(failures.is_empty(), "{failures:#?}");
}
