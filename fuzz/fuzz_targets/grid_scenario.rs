//! Grid scenario TOML: never a panic; a parsed problem is valid. Inputs that name files
//! under /dev or /proc are skipped (the readers' caps are tested elsewhere).
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
    if text.contains("/dev") || text.contains("/proc") || text.contains("/sys") {
        return;
    }
    let base = std::env::temp_dir().join("cpnav-fuzz-empty");
    if let Ok(p) = cpnav_discrete::parse_scenario(&text, "fuzz.toml", &base, Default::default()) {
        p.validate().expect("a parsed scenario is valid");
    }
});
