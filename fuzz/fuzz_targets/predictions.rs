//! Trajectron++ predictions CSV: never a panic.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(p) = cpnav_predict::ExternalPredictions::from_reader(data, "fuzz.csv") {
        let _ = p.get(0, 0, 3);
        let _ = p.len();
    }
});
