//! MovingAI `.scen` text: never a panic; every entry's length is finite and >= 0.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
    if let Ok(entries) = cpnav_discrete::parse_scen(&text, "fuzz.scen") {
        assert!(
            entries
                .iter()
                .all(|e| e.optimal_length.is_finite() && e.optimal_length >= 0.0)
        );
    }
});
