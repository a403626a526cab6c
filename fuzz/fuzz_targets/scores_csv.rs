//! Scores CSV: never a panic; a parsed table is rectangular, finite and >= 0, and its
//! quantiles are order statistics of its columns.
#![no_main]
use cpnav_conformal::{CalibratedScores, Miscoverage, Quantile, ScoreTable};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(t) = ScoreTable::from_csv_reader(data, "fuzz.csv") {
        assert!(t.samples() >= 1 && t.horizons() >= 1);
        assert!(
            t.rows()
                .all(|r| r.len() == t.horizons() && r.iter().all(|x| x.is_finite() && *x >= 0.0))
        );
        let a = Miscoverage::new(0.1).unwrap();
        let cal = CalibratedScores::new(&t);
        for (h, q) in cal.quantiles(a).iter().enumerate() {
            if let Quantile::Finite(q) = q {
                assert!(t.column(h + 1).contains(q));
            }
        }
    }
});
