//! TrajNet++ ndjson: never a panic.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(t) = cpnav_predict::TrajNet::from_reader(data, "fuzz.ndjson") {
        assert!(
            t.tracks
                .rows()
                .all(|r| r.position[0].is_finite() && r.position[1].is_finite())
        );
    }
});
