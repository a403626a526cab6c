//! The numeric CSV reader behind streams and gate files: never a panic; rows match the
//! header and every value passes the check.
#![no_main]
use libfuzzer_sys::fuzz_target;
use std::path::Path;

fuzz_target!(|data: &[u8]| {
    if let Ok(csv) =
        cpnav_conformal::read_numeric_csv(data, Path::new("fuzz.csv"), |x| x >= 0.0, ">= 0")
    {
        assert_eq!(csv.rows.len(), csv.lines.len());
        for row in &csv.rows {
            assert_eq!(row.len(), csv.header.len());
            assert!(row.iter().all(|x| x.is_finite() && *x >= 0.0));
        }
    }
});
