//! Miscoverage text: never a panic; a parsed value is in (0, 1) and its rank is exact.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
    if let Ok(a) = text.parse::<cpnav_conformal::Miscoverage>() {
        let (num, den) = a.ratio();
        assert!(0 < num && num < den);
        for n in [0usize, 1, 19, 1000, usize::MAX / 4] {
            let r = a.rank(n) as u128;
            // r = ceil((n + 1)(den - num) / den)
            let exact = (n as u128 + 1) * (den - num) as u128;
            assert!(r * den as u128 >= exact && (r.saturating_sub(1)) * (den as u128) < exact);
        }
    }
});
