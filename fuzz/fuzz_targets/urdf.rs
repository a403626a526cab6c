//! URDF text: never a panic; a footprint is a finite polygon around finite points.
#![no_main]
use libfuzzer_sys::fuzz_target;
use std::path::Path;

fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
    if let Ok(fp) = cpnav_sampling::footprint_from_urdf_text(&text, Path::new("fuzz.urdf"), None) {
        assert!(fp.bounding_radius().is_finite());
        if let Some(v) = fp.vertices() {
            assert!(v.len() >= 3 && v.iter().all(|p| p[0].is_finite() && p[1].is_finite()));
        }
    }
});
