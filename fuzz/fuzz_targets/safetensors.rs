//! LSTM model bytes (safetensors): never a panic; a loaded model predicts without panicking
//! (a non-finite prediction is an error value).
#![no_main]
use cpnav_predict::Predictor;
use cpnav_predict::lstm::LstmPredictor;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(m) = LstmPredictor::from_bytes(data, "fuzz.safetensors") {
        let history: Vec<[f64; 2]> = (0..8).map(|k| [0.4 * k as f64, 0.1 * k as f64]).collect();
        if let Ok(p) = m.predict(&history, 12) {
            assert_eq!(p.len(), 12);
            assert!(p.iter().all(|q| q[0].is_finite() && q[1].is_finite()));
        }
    }
});
