//! MovingAI `.map` text: never a panic; a parsed grid is consistent with its header.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
    if let Ok(g) = cpnav_discrete::Grid::parse_movingai(&text, "fuzz.map") {
        assert_eq!(g.len(), g.width() * g.height());
        assert!(g.len() <= cpnav_discrete::MAX_MAP_CELLS);
    }
});
